//! Rigid bodies rotating about a pivot, optionally translating.
//!
//! A body has one to three rotation axes through its pivot **p**, fixed in
//! space, applied in sequence: **R**(θ) = **R**(**a**₁, θ₁) **R**(**a**₂, θ₂)
//! **R**(**a**₃, θ₃) (one axis: a hinge; three orthogonal axes: a
//! spherical joint in Cardan angles). A body point with reference position
//! **X** is at **x**(θ) = **p** + **R**(θ)(**X** − **p**). Its first and second
//! derivatives follow from ∂**R**(**a**, θ)/∂θ = \[**a**\]× **R**(**a**, θ):
//!
//! ∂**x**/∂θ_j = **R**₁…**R**_{j−1} \[**a**_j\]× **R**_j…**R**_n **r**₀,
//! and the second derivatives insert a second \[**a**_i\]× in the same way.
//! These give the exact Newton tangent of anything attached to the body.
//!
//! # Translation
//!
//! A body may also translate along up to three fixed directions **e**_a
//! ([`RigidBody::with_translations`]): its dofs are then
//! q = [θ₁…θ_n, t₁…t_m] (the angles first, so `q[0]` stays the first
//! angle) and a body point is at
//!
//! **x**(q) = **p** + **t** + **R**(θ)(**X** − **p**),  **t** = Σ_a t_a **e**_a,
//!
//! with ∂**x**/∂t_a = **e**_a and every second derivative involving a t_a
//! zero. **p** is then the body's reference point (the pivot at t = 0); the
//! rotation is still about the moving point **p** + **t**. A rotated
//! direction **R v** does not depend on **t**.

use crate::engine::mesh::Point;
use crate::engine::problem::{Configuration, Interaction, LocalContribution};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// At most three rotation angles per body.
pub const MAX_AXES: usize = 3;

/// At most three translation directions per body.
pub const MAX_TRANSLATIONS: usize = 3;

/// At most six dofs per body: the angles, then the translations.
pub const MAX_BODY_DOFS: usize = MAX_AXES + MAX_TRANSLATIONS;

/// A rigid body with a fixed pivot.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBody {
    /// Name for reports.
    pub name: String,
    /// The fixed point of rotation.
    pub pivot: Point,
    /// Rotation axes (unit vectors, spatial), applied left to right.
    pub axes: Vec<Vector3<f64>>,
    /// Translation directions **e**_a (unit vectors, spatial; none: the
    /// pivot is fixed), whose dofs follow the angles.
    pub translations: Vec<Vector3<f64>>,
}

/// Position of a body point and its derivatives with respect to the angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointKinematics {
    /// Current position.
    pub x: Point,
    /// ∂**x**/∂q_j, one column per body dof (angles, then translations).
    pub jac: [Vector3<f64>; MAX_BODY_DOFS],
    /// ∂²**x**/∂q_i∂q_j (symmetric; zero in every translation row).
    pub hess: [[Vector3<f64>; MAX_BODY_DOFS]; MAX_BODY_DOFS],
    /// Number of body dofs.
    pub n: usize,
}

fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

impl RigidBody {
    /// A body with the given pivot and axes (normalised; 1 to 3 of them).
    pub fn new(name: impl Into<String>, pivot: Point, axes: Vec<Vector3<f64>>) -> Result<Self> {
        if axes.is_empty() || axes.len() > MAX_BODY_DOFS {
            return Err(Error::invalid(
                "rigid body axes",
                axes.len(),
                "1 to 3 rotation axes",
            ));
        }
        Ok(Self {
            name: name.into(),
            pivot,
            axes: unit_vectors("rigid body axis", axes)?,
            translations: vec![],
        })
    }

    /// The body with translation dofs along `directions` (normalised; 0 to
    /// 3 of them), after its angles (see the module documentation).
    pub fn with_translations(mut self, directions: Vec<Vector3<f64>>) -> Result<Self> {
        if directions.len() > MAX_TRANSLATIONS {
            return Err(Error::invalid(
                "rigid body translations",
                directions.len(),
                "0 to 3 translation directions",
            ));
        }
        self.translations = unit_vectors("rigid body translation", directions)?;
        Ok(self)
    }

    /// Number of degrees of freedom: the angles, then the translations.
    pub fn n_dofs(&self) -> usize {
        self.axes.len() + self.translations.len()
    }

    /// Number of rotation angles (the first dofs).
    pub fn n_angles(&self) -> usize {
        self.axes.len()
    }

    /// The translation **t** = Σ_a t_a **e**_a at the dofs `q` (zero without
    /// translation dofs).
    pub fn translation(&self, q: &[f64]) -> Vector3<f64> {
        let na = self.axes.len();
        self.translations
            .iter()
            .enumerate()
            .fold(Vector3::zeros(), |t, (a, e)| t + e * q[na + a])
    }

    fn factors(&self, q: &[f64]) -> [Matrix3<f64>; MAX_AXES] {
        let mut r = [Matrix3::identity(); MAX_AXES];
        for (j, a) in self.axes.iter().enumerate() {
            r[j] = *Rotation3::from_axis_angle(&Unit::new_unchecked(*a), q[j]).matrix();
        }
        r
    }

    /// The rotation **R**(θ).
    pub fn rotation(&self, q: &[f64]) -> Matrix3<f64> {
        let r = self.factors(q);
        r[0] * r[1] * r[2]
    }

    /// Current position of the body point with reference position `x_ref`,
    /// **x** = **p** + **t** + **R**(**X** − **p**), and its first and second
    /// derivatives.
    pub fn point(&self, q: &[f64], x_ref: &Point) -> PointKinematics {
        let mut k = self.vector(q, &(x_ref - self.pivot), true);
        if !self.translations.is_empty() {
            k.x += self.translation(q);
            let na = self.axes.len();
            for (a, e) in self.translations.iter().enumerate() {
                k.jac[na + a] = *e;
            }
        }
        k
    }

    /// Rotated body-fixed vector **R v** (no pivot offset, no translation)
    /// and its derivatives (zero with respect to the translations).
    pub fn direction(&self, q: &[f64], v: &Vector3<f64>) -> PointKinematics {
        self.vector(q, v, false)
    }

    fn vector(&self, q: &[f64], r0: &Vector3<f64>, add_pivot: bool) -> PointKinematics {
        let na = self.axes.len();
        let r = self.factors(q);
        let s: Vec<Matrix3<f64>> = self.axes.iter().map(skew).collect();
        // product of factors with skew matrices inserted before factor i and j
        let chain = |ins: &[usize]| -> Vector3<f64> {
            let mut m = Matrix3::identity();
            for k in 0..MAX_AXES {
                for &i in ins {
                    if i == k {
                        m *= s[k];
                    }
                }
                m *= r[k];
            }
            m * r0
        };
        let mut out = PointKinematics {
            x: chain(&[])
                + if add_pivot {
                    self.pivot
                } else {
                    Vector3::zeros()
                },
            jac: [Vector3::zeros(); MAX_BODY_DOFS],
            hess: [[Vector3::zeros(); MAX_BODY_DOFS]; MAX_BODY_DOFS],
            n: self.n_dofs(),
        };
        for i in 0..na {
            out.jac[i] = chain(&[i]);
            for j in i..na {
                let h = chain(&[i, j]);
                out.hess[i][j] = h;
                out.hess[j][i] = h;
            }
        }
        out
    }
}

/// Normalised copies of non-zero finite vectors (`what` names them in the error).
fn unit_vectors(what: &str, v: Vec<Vector3<f64>>) -> Result<Vec<Vector3<f64>>> {
    let mut unit = Vec::with_capacity(v.len());
    for a in v {
        let n = a.norm();
        if !(n > 0.0 && n.is_finite()) {
            return Err(Error::invalid(
                what,
                format!("{a:?}"),
                "a non-zero finite vector",
            ));
        }
        unit.push(a / n);
    }
    Ok(unit)
}

/// A torsional spring on one angle of a rigid body, to its rest angle 0:
/// energy ψ = ½ k θ_j², generalised force k θ_j, stiffness k (N·m/rad). The
/// restraint of the laryngoscope blade's lateral rotation (the hand and
/// wrist that hold the handle).
#[derive(Debug, Clone, PartialEq)]
pub struct TorsionalSpring {
    /// Index of the body.
    pub body: usize,
    /// Which of its angles (0-based axis index).
    pub axis: usize,
    /// Stiffness k ≥ 0, N·m/rad.
    pub stiffness: f64,
}

impl Interaction for TorsionalSpring {
    fn dofs(&self, c: &Configuration) -> Vec<usize> {
        vec![c.body_offsets[self.body] + self.axis]
    }

    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        let theta = c.body_angles(self.body)[self.axis];
        let k = self.stiffness;
        *out.energy += 0.5 * k * theta * theta;
        out.force[0] += k * theta;
        if let Some(t) = out.tangent {
            t[0] += k;
        }
    }
}

/// A viscous torsional damper on one angle of a rigid body, backward Euler
/// over the increment: moment M = c (θ_j − θ_j,old)/Δt, stiffness c/Δt
/// (c in N·m·s/rad, θ_old the last converged angle,
/// [`Configuration::u_old`], Δt = [`Configuration::dt`]). Off for Δt = 0
/// (no rate) and for c = 0. Dissipative: it adds no energy. The viscous
/// part of the hand and wrist that hold the blade against a sideways
/// swing; it also lets a quasi-static run pass a fold of the yaw
/// equilibrium (a snap) in short increments, the damping carrying the
/// out-of-balance moment while the yaw moves (docs/lateral-path.md).
#[derive(Debug, Clone, PartialEq)]
pub struct TorsionalDamper {
    /// Index of the body.
    pub body: usize,
    /// Which of its angles (0-based axis index).
    pub axis: usize,
    /// Damping coefficient c ≥ 0, N·m·s/rad.
    pub damping: f64,
}

impl TorsionalDamper {
    /// The damping moment c (θ − θ_old)/Δt at a configuration, N·m (0 for Δt = 0).
    pub fn moment(&self, c: &Configuration) -> f64 {
        if !(c.dt > 0.0) {
            return 0.0;
        }
        let d = c.body_offsets[self.body] + self.axis;
        self.damping * (c.u[d] - c.u_old[d]) / c.dt
    }
}

impl Interaction for TorsionalDamper {
    fn dofs(&self, c: &Configuration) -> Vec<usize> {
        vec![c.body_offsets[self.body] + self.axis]
    }

    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        if !(c.dt > 0.0) || !(self.damping > 0.0) {
            return;
        }
        out.force[0] += self.moment(c);
        if let Some(t) = out.tangent {
            t[0] += self.damping / c.dt;
        }
    }
}

/// Diagnostics of a rigid body's equilibrium in a converged (or last
/// converged) state: how well its moments balance, how stiff the rest of
/// the model holds each of its angles, and how its contacts carry the load
/// (see `docs/lateral-path.md`, where they are used to find why the
/// blade's lateral path stalls).
#[derive(Debug, Clone, PartialEq)]
pub struct BodyDiagnostics {
    /// ‖**R**‖ over the free dofs, N (mixed with N·m on the angles).
    pub residual: f64,
    /// The moments applied by the loads on each angle, N·m (the scale of
    /// [`BodyDiagnostics::moment_residual`]).
    pub applied_moment: Vec<f64>,
    /// The body's rows of the residual: applied minus resisting moment on
    /// each angle, N·m.
    pub moment_residual: Vec<f64>,
    /// The condensed (Schur-complement) stiffness of the body's angles,
    /// n × n row-major, N·m/rad: **S** = **C**⁻¹ with C_ij = δθ_i for a unit
    /// moment on angle j, **K** δ**u** = **e**_j, every tissue dof free (the
    /// tissue relaxed). Its smallest eigenvalue (of the symmetric part) is
    /// the stiffness of the softest rotation; near 0 the body's angles are
    /// nearly a zero-energy mode and Newton's steps along it are ill
    /// conditioned.
    pub condensed_stiffness: Vec<f64>,
    /// Contact points of the body in contact (g ≤ 0).
    pub active: usize,
    /// Of those, the points inside the edge band (weight w < 1).
    pub in_band: usize,
    /// The smallest edge weight of a point in contact (1 without one in the band).
    pub min_weight: f64,
    /// Total normal contact force k w ⟨−g⟩, N.
    pub contact_force: f64,
    /// The part of it carried by points in the band, N.
    pub band_force: f64,
    /// Mean lateral coordinate ξ_y of the contact force (force-weighted, in
    /// the body frame), m.
    pub force_centre_y: f64,
}

impl BodyDiagnostics {
    /// Eigenvalues (ascending) of the symmetric part of the condensed
    /// stiffness (one or two angles; more are not needed here).
    pub fn stiffness_eigenvalues(&self) -> Vec<f64> {
        let s = &self.condensed_stiffness;
        match s.len() {
            1 => vec![s[0]],
            4 => {
                let (a, b, d) = (s[0], 0.5 * (s[1] + s[2]), s[3]);
                let m = 0.5 * (a + d);
                let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
                vec![m - r, m + r]
            }
            _ => vec![],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The damper's moment is c (ψ − ψ_old)/Δt, its tangent the derivative
    /// of the moment (central differences), and it is off at Δt = 0.
    #[test]
    fn damper_moment_and_tangent() {
        let mesh = crate::engine::mesh::StructuredBlock::boxed([0.01; 3], [1, 1, 1])
            .build()
            .unwrap();
        let body = RigidBody::new(
            "b",
            Point::new(0.0, 0.0, 0.0),
            vec![Vector3::y(), Vector3::z()],
        )
        .unwrap();
        let bodies = vec![body];
        let o = 3 * mesh.n_nodes();
        let offsets = vec![o];
        let damper = TorsionalDamper {
            body: 0,
            axis: 1,
            damping: 0.5,
        };
        let mut u_old = vec![0.0; o + 2];
        u_old[o + 1] = -0.01;
        let eval = |u: &[f64], dt: f64| -> (f64, f64) {
            let c = Configuration {
                time: 1.0,
                mesh: &mesh,
                bodies: &bodies,
                u,
                body_offsets: &offsets,
                u_old: &u_old,
                dt,
            };
            assert_eq!(damper.dofs(&c), vec![o + 1]);
            let (mut e, mut f, mut k) = (0.0, [0.0], [0.0]);
            damper.evaluate(
                &c,
                LocalContribution {
                    energy: &mut e,
                    force: &mut f,
                    tangent: Some(&mut k),
                },
            );
            assert_eq!(e, 0.0);
            (f[0], k[0])
        };
        let mut u = u_old.clone();
        u[o + 1] = 0.03;
        let (f, k) = eval(&u, 0.25);
        assert!((f - 0.5 * 0.04 / 0.25).abs() < 1e-15, "{f}");
        let h = 1e-7;
        let (mut up, mut um) = (u.clone(), u.clone());
        up[o + 1] += h;
        um[o + 1] -= h;
        let fd = (eval(&up, 0.25).0 - eval(&um, 0.25).0) / (2.0 * h);
        assert!((fd - k).abs() < 1e-6 * k, "{fd} vs {k}");
        assert_eq!(eval(&u, 0.0), (0.0, 0.0));
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let body = RigidBody::new(
            "b",
            Point::new(0.1, -0.2, 0.3),
            vec![Vector3::z(), Vector3::new(1.0, 1.0, 0.0), Vector3::x()],
        )
        .unwrap();
        let q = [0.3, -0.7, 0.2];
        let xr = Point::new(1.0, 2.0, -0.5);
        let k = body.point(&q, &xr);
        let h = 1e-6;
        for j in 0..3 {
            let (mut qp, mut qm) = (q, q);
            qp[j] += h;
            qm[j] -= h;
            let (kp, km) = (body.point(&qp, &xr), body.point(&qm, &xr));
            let fd = (kp.x - km.x) / (2.0 * h);
            assert!((fd - k.jac[j]).norm() < 1e-8, "jac {j}");
            for i in 0..3 {
                let fd2 = (kp.jac[i] - km.jac[i]) / (2.0 * h);
                assert!((fd2 - k.hess[i][j]).norm() < 1e-8, "hess {i}{j}");
            }
        }
        // distance to the pivot is preserved
        assert!(((k.x - body.pivot).norm() - (xr - body.pivot).norm()).abs() < 1e-12);
    }
}
