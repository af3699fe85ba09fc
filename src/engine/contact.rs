//! Frictionless penalty contact with rigid surfaces, solved monolithically
//! with the tissue and the blade's rotation in the same Newton iteration.
//!
//! For a contact point with signed gap g (g ≥ 0 admissible) the penalty
//! energy is ψ = ½ k ⟨−g⟩², so the contact pressure force is k⟨−g⟩ along the
//! surface normal and the interpenetration at equilibrium is F/k: with the
//! default penalties (2e5 N/m per node) and nodal forces of a few newtons it
//! stays below 0.1 mm, which the model checks and reports. The gap and its
//! first and second derivatives with respect to the node's displacement and
//! the blade's angle are exact, so Newton keeps its quadratic rate once the
//! active set has settled.
//!
//! * [`ArcContact`]: points against a circular-cylinder strip of a rigid body
//!   hinged about a fixed pivot (the blade): in the body frame the surface is
//!   { |(ξ − c)ₓ₂| = R, φ ∈ [φ₀, φ₁], |ξ_y| ≤ w/2 }, axis ∥ y, with the
//!   admissible side inside (tongue nodes under the concave blade) or outside
//!   (the incisor point above it).
//! * [`PlaneContact`]: nodes against a fixed plane (the bony limit of the
//!   mandible).

use crate::engine::mesh::Point;
use crate::engine::problem::{Anchor, Configuration, Interaction, LocalContribution};
use nalgebra::{Matrix3, Vector3};

/// Which side of the arc surface is admissible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Points must stay at radius ≤ R (concave side).
    Inside,
    /// Points must stay at radius ≥ R (convex side).
    Outside,
}

/// Contact of one point (node or fixed point) with the arc strip of a hinged body.
#[derive(Debug, Clone, PartialEq)]
pub struct ArcContact {
    /// The contact point: a node or a ground point.
    pub point: Anchor,
    /// Index of the rigid body (must have exactly one rotation axis).
    pub body: usize,
    /// Centre of the arc in the body's reference frame (y ignored).
    pub centre: Point,
    /// Radius of the surface.
    pub radius: f64,
    /// Angular range [φ₀, φ₁] (radians, from −z towards +x about the centre).
    pub range: (f64, f64),
    /// Half width of the strip in y.
    pub half_width: f64,
    /// Admissible side.
    pub side: Side,
    /// Penalty stiffness k (N/m).
    pub penalty: f64,
}

/// Gap, contact force and whether the point is inside the strip's footprint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapInfo {
    /// Signed gap (m), ≥ 0 admissible; +∞ outside the footprint.
    pub gap: f64,
    /// Contact force magnitude k⟨−g⟩ (N).
    pub force: f64,
}

struct ArcGeometry {
    gap: f64,
    /// ∂g/∂q over [point dofs (0 or 3), angle]
    grad: [f64; 4],
    /// ∂²g/∂q² (4×4, row-major)
    hess: [f64; 16],
    m: usize,
}

impl ArcContact {
    fn geometry(&self, c: &Configuration) -> Option<ArcGeometry> {
        let body = &c.bodies[self.body];
        debug_assert_eq!(body.n_dofs(), 1, "ArcContact needs a hinged body");
        let a = body.axes[0];
        let theta = c.body_angles(self.body)[0];
        let (x, np) = match self.point {
            Anchor::Node(n) => (c.node_position(n), 3),
            Anchor::Ground(p) => (p, 0),
            Anchor::Body { .. } => return None,
        };
        let p = body.pivot;
        // body-frame position ξ = p + Q (x − p), Q = R(−θ)
        let q_mat = body.rotation(&[-theta]);
        let rho = q_mat * (x - p);
        let xi = p + rho;
        let d = xi - self.centre;
        let dp = Vector3::new(d.x, 0.0, d.z);
        let dist = dp.norm();
        if dist < 1e-12 {
            return None;
        }
        let phi = d.x.atan2(-d.z);
        if phi < self.range.0 || phi > self.range.1 || d.y.abs() > self.half_width {
            return None;
        }
        let n = dp / dist;
        let s = match self.side {
            Side::Inside => -1.0,
            Side::Outside => 1.0,
        };
        let gap = s * (dist - self.radius);
        // derivatives of ξ
        let xi_t = -a.cross(&rho); // ∂ξ/∂θ
        let xi_tt = a.cross(&a.cross(&rho)); // ∂²ξ/∂θ²
        let proj = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let h = (proj - n * n.transpose()) / dist; // ∇²_ξ dist
        let mut grad = [0.0; 4];
        let mut hess = [0.0; 16];
        let m = np + 1;
        if np == 3 {
            let gx = q_mat.transpose() * n;
            let hxx = q_mat.transpose() * h * q_mat;
            // ∂Q/∂θ = −[a]× Q
            let skew = Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0);
            let dq = -skew * q_mat;
            let hxt = q_mat.transpose() * (h * xi_t) + dq.transpose() * n;
            for i in 0..3 {
                grad[i] = s * gx[i];
                for j in 0..3 {
                    hess[i * m + j] = s * hxx[(i, j)];
                }
                hess[i * m + 3] = s * hxt[i];
                hess[3 * m + i] = s * hxt[i];
            }
        }
        grad[np] = s * n.dot(&xi_t);
        hess[np * m + np] = s * (xi_t.dot(&(h * xi_t)) + n.dot(&xi_tt));
        Some(ArcGeometry { gap, grad, hess, m })
    }

    /// Gap and contact force at a configuration.
    pub fn gap(&self, c: &Configuration) -> GapInfo {
        match self.geometry(c) {
            Some(g) => GapInfo {
                gap: g.gap,
                force: self.penalty * (-g.gap).max(0.0),
            },
            None => GapInfo {
                gap: f64::INFINITY,
                force: 0.0,
            },
        }
    }
}

impl Interaction for ArcContact {
    fn dofs(&self, c: &Configuration) -> Vec<usize> {
        let mut v = match self.point {
            Anchor::Node(n) => vec![3 * n, 3 * n + 1, 3 * n + 2],
            _ => vec![],
        };
        v.push(c.body_offsets[self.body]);
        v
    }

    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        let Some(g) = self.geometry(c) else { return };
        // g = 0 counts as active (zero force, full stiffness), so that a
        // surface that starts touching resists from the first iteration.
        if g.gap > 0.0 {
            return;
        }
        let k = self.penalty;
        let m = g.m;
        *out.energy += 0.5 * k * g.gap * g.gap;
        for i in 0..m {
            out.force[i] += k * g.gap * g.grad[i];
        }
        if let Some(t) = out.tangent {
            for i in 0..m {
                for j in 0..m {
                    t[i * m + j] += k * (g.grad[i] * g.grad[j] + g.gap * g.hess[i * m + j]);
                }
            }
        }
    }
}

/// Nodes against a fixed plane: gap g = (x − p) · n ≥ 0, n the unit normal
/// pointing into the admissible half-space.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneContact {
    /// The node.
    pub node: usize,
    /// A point of the plane.
    pub point: Point,
    /// Unit normal towards the admissible side.
    pub normal: Vector3<f64>,
    /// Penalty stiffness (N/m).
    pub penalty: f64,
}

impl PlaneContact {
    /// Gap and contact force at a configuration.
    pub fn gap(&self, c: &Configuration) -> GapInfo {
        let g = (c.node_position(self.node) - self.point).dot(&self.normal);
        GapInfo {
            gap: g,
            force: self.penalty * (-g).max(0.0),
        }
    }
}

impl Interaction for PlaneContact {
    fn dofs(&self, _c: &Configuration) -> Vec<usize> {
        vec![3 * self.node, 3 * self.node + 1, 3 * self.node + 2]
    }

    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        let g = self.gap(c).gap;
        if g > 0.0 {
            return;
        }
        let k = self.penalty;
        *out.energy += 0.5 * k * g * g;
        for i in 0..3 {
            out.force[i] += k * g * self.normal[i];
        }
        if let Some(t) = out.tangent {
            for i in 0..3 {
                for j in 0..3 {
                    t[i * 3 + j] += k * self.normal[i] * self.normal[j];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::mesh::StructuredBlock;
    use crate::engine::rigid::RigidBody;

    /// Central differences of energy → force and force → tangent for a node
    /// penetrating the arc from inside, and for a ground point from outside.
    #[test]
    fn arc_contact_force_and_tangent_match_finite_differences() {
        let mesh = StructuredBlock::boxed([0.02; 3], [1, 1, 1])
            .build()
            .unwrap();
        let body =
            RigidBody::new("blade", Point::new(0.08, 0.0, 0.03), vec![Vector3::y()]).unwrap();
        let bodies = vec![body];
        let offsets = vec![3 * mesh.n_nodes()];
        let centre = Point::new(0.0, 0.0, 0.05);
        let node = 6; // (0.02, 0.02, 0.02)
        let x = mesh.nodes[node];
        let r_node = ((x.x - centre.x).powi(2) + (x.z - centre.z).powi(2)).sqrt();
        let cases = [
            ArcContact {
                point: Anchor::Node(node),
                body: 0,
                centre,
                radius: r_node, // adjusted below to penetrate by 2 mm
                range: (-1.5, 1.5),
                half_width: 0.05,
                side: Side::Inside,
                penalty: 1e4,
            },
            ArcContact {
                point: Anchor::Ground(Point::new(-0.01, 0.0, -0.001)),
                body: 0,
                centre,
                radius: 0.0515,
                range: (-1.5, 1.5),
                half_width: 0.05,
                side: Side::Outside,
                penalty: 1e4,
            },
        ];
        for mut contact in cases {
            let mut u = vec![0.0; 3 * mesh.n_nodes() + 1];
            u[3 * node] = 0.001;
            u[3 * node + 2] = -0.0005;
            u[3 * mesh.n_nodes()] = 0.05;
            {
                // place the surface 2 mm past the point in the deformed configuration
                let c = Configuration {
                    time: 0.0,
                    mesh: &mesh,
                    bodies: &bodies,
                    u: &u,
                    body_offsets: &offsets,
                };
                let g0 = contact.gap(&c).gap;
                let dist = match contact.side {
                    Side::Inside => contact.radius - g0,
                    Side::Outside => contact.radius + g0,
                };
                contact.radius = match contact.side {
                    Side::Inside => dist - 0.002,
                    Side::Outside => dist + 0.002,
                };
            }
            let cfg = |u: &[f64]| -> (f64, Vec<f64>, Vec<f64>) {
                let c = Configuration {
                    time: 0.0,
                    mesh: &mesh,
                    bodies: &bodies,
                    u,
                    body_offsets: &offsets,
                };
                let m = contact.dofs(&c).len();
                let mut e = 0.0;
                let mut f = vec![0.0; m];
                let mut k = vec![0.0; m * m];
                contact.evaluate(
                    &c,
                    LocalContribution {
                        energy: &mut e,
                        force: &mut f,
                        tangent: Some(&mut k),
                    },
                );
                (e, f, k)
            };
            let c0 = Configuration {
                time: 0.0,
                mesh: &mesh,
                bodies: &bodies,
                u: &u,
                body_offsets: &offsets,
            };
            let dofs = contact.dofs(&c0);
            assert!(contact.gap(&c0).gap < 0.0, "case must be in contact");
            let (_, f, k) = cfg(&u);
            let h = 1e-8;
            let (mut fmax, mut kmax, mut ef, mut ek) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for (j, &dj) in dofs.iter().enumerate() {
                let mut up = u.clone();
                let mut um = u.clone();
                up[dj] += h;
                um[dj] -= h;
                let (ep, fp, _) = cfg(&up);
                let (em, fm, _) = cfg(&um);
                ef = ef.max(((ep - em) / (2.0 * h) - f[j]).abs());
                fmax = fmax.max(f[j].abs());
                for i in 0..dofs.len() {
                    let fd = (fp[i] - fm[i]) / (2.0 * h);
                    ek = ek.max((fd - k[i * dofs.len() + j]).abs());
                    kmax = kmax.max(k[i * dofs.len() + j].abs());
                }
            }
            assert!(ef < 1e-6 * fmax, "force vs energy: {ef:e} of {fmax:e}");
            assert!(ek < 1e-6 * kmax, "tangent vs force: {ek:e} of {kmax:e}");
        }
    }
}
