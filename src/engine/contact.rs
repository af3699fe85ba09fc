//! Penalty contact with rigid surfaces, frictionless or with regularised
//! Coulomb friction, solved monolithically with the tissue and the blade's
//! rotation in the same Newton iteration.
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
//!   turning about a fixed pivot (the blade; a hinge, or one to three axes,
//!   see "Bodies with several axes" below): in the body frame the surface is
//!   { |(ξ − c)ₓ₂| = R, φ ∈ [φ₀, φ₁], |ξ_y| ≤ w/2 }, axis ∥ y, with the
//!   admissible side inside (tongue nodes under the concave blade) or outside
//!   (the incisor point above it).
//! * [`FrictionalArcContact`]: an [`ArcContact`] with regularised Coulomb
//!   friction (the blade-tongue friction, see "Friction" below).
//! * [`PlaneContact`]: nodes against a fixed plane (the bony limit of the
//!   mandible).
//!
//! # Bodies with several axes
//!
//! Everything is computed in the body frame, ξ = p + Q(θ)(x − p) with
//! Q = **R**(θ)ᵀ, **R** = **R**(**a**₁, θ₁)…**R**(**a**_n, θ_n) (n = 1 to 3,
//! [`RigidBody`]), and carried to the local dofs q = [x (0 or 3), θ₁…θ_n]
//! by the chain rule (`BodyFrame::jet`): for f(ξ) with gradient **g** and
//! Hessian **H** in ξ,
//!
//! ∇_x f = Qᵀ**g**, ∇_θk f = **g**·ξ_k, ∇²_xx f = Qᵀ**H**Q,
//! ∇²_xθk f = Qᵀ**H**ξ_k + (∂Q/∂θ_k)ᵀ**g**, ∇²_θkθl f = ξ_kᵀ**H**ξ_l + **g**·ξ_kl,
//!
//! with ξ_k = (∂**R**/∂θ_k)ᵀ(x − p), ξ_kl = (∂²**R**/∂θ_k∂θ_l)ᵀ(x − p) and
//! ∂Q/∂θ_k = (∂**R**/∂θ_k)ᵀ (the derivatives of **R** from
//! [`RigidBody::direction`], column by column). The gap g, the edge weight w
//! and hence ψ = ½ k w ⟨−g⟩² and the friction's J = ∂ξ/∂q = [Q, ξ_1…ξ_n]
//! follow with every angle. A translating body (dofs [θ₁…θ_n, t₁…t_m],
//! [`RigidBody::with_translations`]) has ξ = p + Q(θ)(x − p − t),
//! t = Σ t_a e_a, and the same chain rule with the translation columns
//! ξ_a = −Q e_a, ∂²ξ/∂x∂t_a = 0, ξ_ka = −(∂Q/∂θ_k) e_a, ξ_ab = 0 (so the
//! incisor point, a ground point, now has a gap that the translation
//! changes). On a hinge the same quantities are formed as
//! before (Q = R(**a**, −θ), ξ_θ = −**a** × ρ, ξ_θθ = **a** × (**a** × ρ),
//! ρ = Q(x − p)), so one-axis results are bit for bit those of the hinge-only
//! code.
//!
//! # Edges of the arc strip
//!
//! A strip that ends abruptly makes the energy discontinuous: a penetrating
//! node that crosses an edge loses ½ k g² at once, Newton cycles on nodes
//! that sit at the edge, and the response jumps when the width moves an
//! edge across a row of nodes. The penalty therefore fades over a band of
//! width b ([`ArcContact::edge_band`]) inside the lateral edges and the
//! angular ends (h = w/2 the half width):
//!
//! ψ = ½ k w ⟨−g⟩²,  w = S(t_y) S(t₀) S(t₁),
//! t_y = (h − |ξ_y|)/b,  t₀ = (φ − φ₀)/β,  t₁ = (φ₁ − φ)/β,  β = b/R,
//!
//! with the C² smoothstep S(t) = t³(10 − 15t + 6t²) on [0, 1] (0 below, 1
//! above; S′, S″ vanish at both ends). ξ_y and φ = atan2((ξ − c)ₓ, −(ξ − c)_z)
//! are functions of the node position and the blade angle, so the force and
//! tangent carry the derivatives of w:
//!
//! ∇ψ = k w g ∇g + ½ k g² ∇w,
//! ∇²ψ = k w (∇g ∇gᵀ + g ∇²g) + k g (∇g ∇wᵀ + ∇w ∇gᵀ) + ½ k g² ∇²w,
//!
//! the exact second derivative of an energy, hence symmetric. ψ is C¹ in the
//! dofs (the kink ⟨−g⟩² at g = 0 is the usual one of penalty contact) and its
//! Hessian is continuous across the band's boundaries. Inside the band the
//! contact is softer (penetration up to F/(k w)); the strip acts as if its
//! edge were rounded over b, and the effective half width is about h − b/2.
//! The force reported by [`ArcContact::gap`] is ∂ψ/∂(−g) = k w ⟨−g⟩; the
//! tangential part ½ k g² ∇w pushes a penetrating point out of the band, a
//! term of order g/b relative to the normal force.
//!
//! Known limit: in (g, t_y) the faded energy is not convex (the determinant
//! of its Hessian is k² g² (w w″/2 − w′²)/b² < 0 near the edge), so a
//! loaded row of nodes far into the band, where w is small, can be squeezed
//! out sideways. With the default 2.5 mm band a 31.1 to 31.9 mm blade (the
//! rows at |y| = 15 mm at t_y ≈ 0.2 to 0.4) does not converge at about 8 s
//! of the paper's curve, with full Newton too; a 7.5 mm band converged at
//! every width tried but changes the default runs.
//!
//! Measured on `calibrated-v3` (Mooney-Rivlin, 3e6 dyn/cm², 35 N, blade
//! widths 18 to 36 mm in 1-mm steps, session 11; the code is on the branch
//! `edge-shapes13`), two other edge laws do not remove the limit, because
//! the penalty is a constraint rather than a load distribution: any weight
//! above about 0.05 already holds a row of nodes fully, so a row enters the
//! contact over a fraction of the band wherever the edge crosses it (the
//! row at |y| = 15 mm between widths of about 27 and 31 mm moves the view
//! by 0.27 cm):
//! * a rounded surface at full penalty, ψ = ½ k ⟨−(g + δ)⟩², δ = b⟨s⟩³:
//!   converges from 18.5 to 32 mm, but the edge row slides off the
//!   rounding, at 18.5 mm so far that the tongue gives way (view 2.11 cm
//!   against 1.39 at 20 mm);
//! * a normal-only force f = k w ⟨−g⟩ ∇g (the covered fraction of a node's
//!   tributary strip, band centred on the edge, no squeezing term):
//!   converges at every width, the 2 cm blade's views unchanged, but the
//!   row's entry jumps by 0.1 to 0.14 cm per mm near 23 or 28 to 30 mm
//!   (depending on the band), and its exact tangent is non-symmetric (LU
//!   instead of Cholesky, about 1.5× the run time);
//! * the lateral fade read at the point's reference y (a constant weight
//!   per node, so no squeezing term: each point's energy is convex in its
//!   gap), on today's default (session 12, branch `fade13`, 0.5-mm steps):
//!   converges at every width from 18 to 36 mm, the views within 0.001 cm
//!   of the current-y fade's up to 29 mm (1.393 cm at 20 mm; 0.006 cm at
//!   30 mm), but
//!   the row at |Y| = 15 mm enters between 30 and 30.5 mm with a weight of
//!   0.9 % (1.370 → 1.206 cm; 1.093 at 33 mm); with 2 × 2 face points too,
//!   every width converges and the largest change is 0.073 cm per mm
//!   (1.280 → 1.207 cm from 27 to 28 mm; 1.350 cm at 20 mm). A row
//!   engages once w k is comparable with the tongue's local stiffness
//!   (w of about 1 % at k = 2e5 N/m), so a smoothstep band engages it over
//!   about a fifth of its width; spreading the entry over the node spacing
//!   needs a band as wide as the spacing with a weight profile that rises
//!   through 0.1–10 % over most of it, which also moves the 2 cm blade's
//!   rows at |y| = 7.5 mm (a refit).
//!
//! # The penalty's kink
//!
//! ψ = ½ k ⟨−g⟩² is C¹: its stiffness jumps from 0 to k at g = 0, and a
//! point whose equilibrium lies at zero gap (the edge of the contact zone)
//! can make Newton cycle between the two sides without converging, at any
//! increment size. [`ArcContact::smoothing`] δ₀ > 0 rounds the kink: with
//! p = ⟨−g⟩, P = k p³/(6δ₀) for p < δ₀ and k(½p² − ½δ₀p + δ₀²/6) beyond,
//! C² at δ₀, so the force is k(p − δ₀/2) in deep contact (the surface acts
//! δ₀/2 further in). Measured on `calibrated-v3` (session 11): a 31 mm
//! blade stalls at 2.83 s with the plain law and converges with δ₀ = 1 µm
//! (view 1.356 cm against 1.364 at 30 mm) and 10 µm; 31.5 and 32 mm still
//! fail with δ₀ up to 0.1 mm (the faded band's squeezing above). The
//! calibrated default has δ₀ = 1 µm (session 12; the same scan on it: every
//! width from 18 to 31 mm converges, 0.004 cm or less per 0.5 mm; 31.5 to
//! 32.5 mm fail; 33 mm gives 1.093 cm against 1.356 at 31). The rounding
//! costs stiffness at zero gap: a point resting at g = 0 carries none, and
//! within the first δ₀ of penetration almost none, so an unloaded blade
//! may rest anywhere within about δ₀ of penetration (its rest angle fixed
//! to about δ₀ over the 6-cm lever, 1.7e-5 rad; its contact force to about
//! 1e-9 N), and a model whose blade is held at t = 0 only by points at
//! zero gap has a singular first tangent (the tooth-pivot prototype's
//! difficult case on the default, tests/difficult_case.rs). A rounding
//! centred on g = 0 (force k(p + δ₀/2)²/(2δ₀) for |p| ≤ δ₀/2, kp beyond:
//! stiffness k/2 at zero gap, no offset in deep contact) removes the
//! singular tangent (the prototype's difficult blade angle −14.184°, as
//! with the plain law) and moves Fig. 19's view by 9e-7 m (session 12,
//! branch `fade13`, `LARYNX_CENTRED=1`); not adopted yet (it changes the
//! default's pinned numbers).
//!
//! # Contact over faces
//!
//! A contact point may also be a point of a mesh face,
//! x = Σ N_a x_a ([`ContactPoint::Face`], N_a the bilinear shape values at
//! the point): the gap, weight and energy are those of a point at x, and
//! since ∂x/∂x_a = N_a I the force on node a is N_a ∇_x ψ and the tangent's
//! node blocks are N_a N_b ∇²_xx ψ (N_a ∇²_xθ ψ against the body's dofs).
//! The model places q × q Gauss points on each dorsum face
//! (`blade.contact_face_points`), each with the penalty share w_a w_b / 4 of
//! a node's, so that the blade's edge crosses a row of contact points every
//! 1/q of the node spacing. Measured on `calibrated-v3` as above (session
//! 11), with the 2.5 mm faded band:
//!
//! | contact | widths 18–36 mm that fail | largest view change per mm | 29 → 30 → 31 mm |
//! |---|---|---|---|
//! | nodes | 31–32 | 0.009 cm where converged | 1.373, 1.364, fails |
//! | 2 × 2 per face | none | 0.063 cm (20 → 21, 29 → 30) | 1.258, 1.195, 1.148 |
//! | 3 × 3 per face | 34 | 0.083 cm (25 → 26) | 1.165, 1.156, 1.143 |
//! | 4 × 4 per face | 21 | 0.069 cm (22 → 23) | 1.171, 1.149, 1.143 |
//!
//! and at refinement 2, 29 to 32 mm: nodes 1.151, 1.146, 1.140 cm, then no
//! convergence at 32 mm; 2 × 2 per face 1.115, 1.106, 1.076, 1.050 cm. With
//! the band at 1.25 mm every width converges with 3 × 3 points but the view
//! drops by 0.16 cm from 24 to 25 mm, and at 5 mm four widths fail. Contact
//! over faces is therefore an option, not the default: it removes the
//! stall of a wide blade (2 × 2 converges at every width tried), while no
//! variant keeps the view within 0.05 cm per mm at refinement 1. Friction
//! acts on node contact only.
//!
//! # Friction
//!
//! [`FrictionalArcContact`] adds a velocity-regularised Coulomb law (Oden
//! and Martins 1985) to the normal penalty: on a point in contact the blade
//! exerts, in its body frame,
//!
//! f_t = −μ f_n v_t/√(|v_t|² + ε_v²),  f_n = k w ⟨−g⟩ (the normal force with the edge weight),
//! v_t = P_t (ξ(q) − ξ(q_old))/Δt,  P_t = I − n nᵀ,
//!
//! ξ = p + R(θ)ᵀ(x − p) the point in the body frame, q_old the last
//! converged configuration ([`Configuration::u_old`]), Δt the increment
//! ([`Configuration::dt`]), n the surface's radial normal at the current ξ
//! (so v_t is the slip on the surface, backward Euler over the increment).
//! The force goes back to global coordinates as R(θ) f_t on the node and its
//! reaction turns the blade: the generalised force is r = Jᵀ T, J = ∂ξ/∂q =
//! [R(θ)ᵀ, ∂ξ/∂θ], T = −f_t, whose angle entry is the friction moment about
//! the pivot. |f_t| < μ f_n always and → μ f_n for |v_t| ≫ ε_v; below ε_v
//! the point sticks elastically with the tangential stiffness
//! μ f_n/(ε_v Δt).
//!
//! * Zero-time steps (Δt = 0: the initial state, the difficult case's
//!   insertion under the prosthesis, the Model Exchange equilibria) have no
//!   slip rate: friction is off there, and the contact is exactly the
//!   frictionless one. So it is with μ = 0.
//! * Friction is not conservative: it adds no energy. The solver uses no
//!   energy functional (its line search works on the slope Δu · R(u + ηΔu)
//!   and its convergence test on ηΔu · R, both from the residual), so
//!   nothing else changes.
//! * The exact tangent (see [`FrictionalArcContact::evaluate`]) is not
//!   symmetric, so with μ > 0 the interaction reports itself unsymmetric and
//!   the solver factorises with sparse LU.
//! * Known limits: the slip is measured at the current normal and tangent
//!   plane (no objective transport of the old point over a large rotation
//!   within one increment); the regularisation makes the law rate dependent
//!   for slips not fast against ε_v (measured in `tests/contact_friction.rs`:
//!   at μ = 0.3 the hysteresis loops of 10-s and 20-s ramps differ by 15 %
//!   with ε_v = 1e-4 m/s and by 2.5 % with ε_v = 1e-6 m/s: the slip rates
//!   of this manoeuvre are of order 1e-4 m/s, an estimate from the blade
//!   turning by about 3 mrad per 1-s step, its surface some centimetres from
//!   the pivot, not a measured slip).

use crate::engine::mesh::Point;
use crate::engine::problem::{Configuration, Interaction, LocalContribution};
use crate::engine::rigid::{PointKinematics, RigidBody, MAX_BODY_DOFS};
use nalgebra::{Matrix3, Vector3};

/// Which side of the arc surface is admissible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Points must stay at radius ≤ R (concave side).
    Inside,
    /// Points must stay at radius ≥ R (convex side).
    Outside,
}

/// The point of an [`ArcContact`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactPoint {
    /// A fixed point in space (the incisor point).
    Ground(Point),
    /// A mesh node.
    Node(usize),
    /// A point of a mesh face, x = Σ N_a x_a over the face's four nodes with
    /// the bilinear shape values N_a at the point (Σ N_a = 1): a quadrature
    /// point of the face, so that the contact is integrated over the face
    /// (module documentation, "Contact over faces").
    Face {
        /// The face's nodes.
        nodes: [usize; 4],
        /// N_a at the point.
        shape: [f64; 4],
    },
}

impl ContactPoint {
    /// The current position at the dof vector `u`.
    pub fn position(&self, mesh: &crate::engine::mesh::Mesh, u: &[f64]) -> Point {
        let node = |n: usize| mesh.nodes[n] + Vector3::new(u[3 * n], u[3 * n + 1], u[3 * n + 2]);
        match *self {
            ContactPoint::Ground(p) => p,
            ContactPoint::Node(n) => node(n),
            ContactPoint::Face { nodes, shape } => {
                let mut x = Point::zeros();
                for (n, w) in nodes.iter().zip(shape) {
                    x += node(*n) * w;
                }
                x
            }
        }
    }

    /// The point's own dofs (0 for a ground point, 3 for a node, 12 for a
    /// face point).
    fn dofs(&self) -> Vec<usize> {
        let node = |n: usize| [3 * n, 3 * n + 1, 3 * n + 2];
        match *self {
            ContactPoint::Ground(_) => vec![],
            ContactPoint::Node(n) => node(n).to_vec(),
            ContactPoint::Face { nodes, .. } => nodes.iter().flat_map(|&n| node(n)).collect(),
        }
    }
}

/// Contact of one point (node, face point or fixed point) with the arc strip of a hinged body.
#[derive(Debug, Clone, PartialEq)]
pub struct ArcContact {
    /// The contact point: a node, a face point or a ground point.
    pub point: ContactPoint,
    /// Index of the rigid body (one to three rotation axes).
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
    /// Width b (m) of the band at the strip's lateral edges and, as arc
    /// length b/R in angle, at its angular ends over which the penalty fades
    /// smoothly to zero (see the module documentation); 0 gives hard edges.
    pub edge_band: f64,
    /// Width δ₀ (m) over which the penalty's kink at g = 0 is rounded
    /// (module documentation, "The penalty's kink"); 0 gives the plain
    /// law ½ k ⟨−g⟩².
    pub smoothing: f64,
}

/// The penalty energy P(p) of a penetration p = −g ≥ 0 with its kink
/// rounded over δ₀ > 0, and its first two derivatives: k p³/(6δ₀) for
/// p < δ₀ and k (½ p² − ½ δ₀ p + δ₀²/6) beyond (C² at δ₀). Called only with
/// δ₀ > 0: the plain law ½ k p² keeps its own arithmetic at each caller, so
/// that unsmoothed results stay bit for bit those before the option.
fn penalty_energy(k: f64, p: f64, d0: f64) -> (f64, f64, f64) {
    debug_assert!(d0 > 0.0);
    if p < d0 {
        (
            k * p * p * p / (6.0 * d0),
            k * p * p / (2.0 * d0),
            k * p / d0,
        )
    } else {
        (
            k * (0.5 * p * p - 0.5 * d0 * p + d0 * d0 / 6.0),
            k * (p - 0.5 * d0),
            k,
        )
    }
}

/// Gap, edge weight and contact force of a contact point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapInfo {
    /// Signed gap (m), ≥ 0 admissible; +∞ outside the footprint (where the
    /// edge weight is zero).
    pub gap: f64,
    /// Edge weight w ∈ (0, 1] of an [`ArcContact`] (1 away from the strip's
    /// edges and for a [`PlaneContact`]); 0 outside the footprint.
    pub weight: f64,
    /// Contact force magnitude k w ⟨−g⟩ (N), the derivative of the penalty
    /// energy with respect to the penetration −g.
    pub force: f64,
}

/// Most local dofs of an arc contact: 3 point dofs and the body's dofs
/// (3 angles, 3 translations).
const MAX_LOCAL: usize = 3 + MAX_BODY_DOFS;

/// A scalar function of the local dofs q = [point dofs (0 or 3), body
/// dofs (1 to 6)] with its gradient and Hessian (m × m, row-major, m ≤ 9).
#[derive(Debug, Clone, Copy)]
struct Jet {
    v: f64,
    g: [f64; MAX_LOCAL],
    h: [f64; MAX_LOCAL * MAX_LOCAL],
}

impl Jet {
    fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; MAX_LOCAL],
            h: [0.0; MAX_LOCAL * MAX_LOCAL],
        }
    }

    /// a f + c.
    fn affine(&self, a: f64, c: f64) -> Self {
        Self {
            v: a * self.v + c,
            g: self.g.map(|x| a * x),
            h: self.h.map(|x| a * x),
        }
    }

    /// The product f·o: ∇(fo) = f∇o + o∇f, ∇²(fo) = f∇²o + o∇²f + ∇f∇oᵀ + ∇o∇fᵀ.
    fn mul(&self, o: &Jet, m: usize) -> Self {
        let mut r = Self::constant(self.v * o.v);
        for i in 0..m {
            r.g[i] = self.v * o.g[i] + o.v * self.g[i];
            for j in 0..m {
                r.h[i * m + j] = self.v * o.h[i * m + j]
                    + o.v * self.h[i * m + j]
                    + self.g[i] * o.g[j]
                    + o.g[i] * self.g[j];
            }
        }
        r
    }

    /// The smoothstep of f: S(f), ∇S = S′∇f, ∇²S = S″∇f∇fᵀ + S′∇²f.
    fn smoothstep(&self, m: usize) -> Self {
        let (s, ds, dds) = smoothstep(self.v);
        let mut r = Self::constant(s);
        if ds == 0.0 && dds == 0.0 {
            return r;
        }
        for i in 0..m {
            r.g[i] = ds * self.g[i];
            for j in 0..m {
                r.h[i * m + j] = dds * self.g[i] * self.g[j] + ds * self.h[i * m + j];
            }
        }
        r
    }
}

/// The C² smoothstep S(t) = t³(10 − 15t + 6t²) on [0, 1] (0 below, 1
/// above) with S′ = 30t²(1 − t)² and S″ = 60t(1 − t)(1 − 2t): S′ and S″
/// vanish at both ends, so the weighted energy has a continuous Hessian.
fn smoothstep(t: f64) -> (f64, f64, f64) {
    if t <= 0.0 {
        (0.0, 0.0, 0.0)
    } else if t >= 1.0 {
        (1.0, 0.0, 0.0)
    } else {
        let u = 1.0 - t;
        (
            t * t * t * (10.0 - 15.0 * t + 6.0 * t * t),
            30.0 * t * t * u * u,
            60.0 * t * u * (1.0 - 2.0 * t),
        )
    }
}

/// Gap and edge weight of a point, each with its derivatives over
/// [point dofs (0 or 3), body angles].
struct ArcGeometry {
    gap: Jet,
    weight: Jet,
    m: usize,
    /// The body-frame map at the point.
    frame: BodyFrame,
    /// Body-frame position ξ of the point.
    xi: Vector3<f64>,
    /// Unit outward radial direction of the surface at ξ (in xz).
    normal: Vector3<f64>,
    /// Radial distance |(ξ − c)ₓ₂| of the point from the axis.
    dist: f64,
}

/// The body-frame map ξ(x, θ) = p + Q(θ)(x − p), Q = R(θ)ᵀ (on a hinge
/// Q = R(−θ)), and its derivatives, to carry a function's ξ-derivatives to
/// the local dofs.
struct BodyFrame {
    q: Matrix3<f64>,
    /// ∂Q/∂θ_k = (∂R/∂θ_k)ᵀ, the mixed derivative ∂²ξ/∂x∂θ_k.
    dq: [Matrix3<f64>; MAX_BODY_DOFS],
    /// ξ_k = ∂ξ/∂θ_k = (∂R/∂θ_k)ᵀ (x − p).
    xi_t: [Vector3<f64>; MAX_BODY_DOFS],
    /// ξ_kl = ∂²ξ/∂θ_k∂θ_l = (∂²R/∂θ_k∂θ_l)ᵀ (x − p).
    xi_tt: [[Vector3<f64>; MAX_BODY_DOFS]; MAX_BODY_DOFS],
    /// Point dofs (0 or 3).
    np: usize,
    /// Body dofs (1 to 3 angles, then 0 to 3 translations).
    nb: usize,
}

impl BodyFrame {
    /// Number of local dofs m = np + nb.
    fn m(&self) -> usize {
        self.np + self.nb
    }

    /// f(ξ) with ∇_ξ f = `gx` and ∇²_ξ f = `hx` as a jet over q = [x, θ]:
    /// ∇_x f = Qᵀ∇_ξ f, ∇_θk f = ∇_ξ f · ξ_k, ∇²_xx f = Qᵀ ∇²_ξ f Q,
    /// ∇²_xθk f = Qᵀ ∇²_ξ f ξ_k + (∂Q/∂θ_k)ᵀ ∇_ξ f,
    /// ∇²_θkθl f = ξ_kᵀ ∇²_ξ f ξ_l + ∇_ξ f · ξ_kl.
    fn jet(&self, v: f64, gx: &Vector3<f64>, hx: &Matrix3<f64>) -> Jet {
        let np = self.np;
        let m = self.m();
        let mut r = Jet::constant(v);
        if np == 3 {
            let g = self.q.transpose() * gx;
            let hxx = self.q.transpose() * hx * self.q;
            for i in 0..3 {
                r.g[i] = g[i];
                for j in 0..3 {
                    r.h[i * m + j] = hxx[(i, j)];
                }
            }
            for k in 0..self.nb {
                let hxt = self.q.transpose() * (hx * self.xi_t[k]) + self.dq[k].transpose() * gx;
                for i in 0..3 {
                    r.h[i * m + 3 + k] = hxt[i];
                    r.h[(3 + k) * m + i] = hxt[i];
                }
            }
        }
        for k in 0..self.nb {
            r.g[np + k] = gx.dot(&self.xi_t[k]);
            for l in 0..self.nb {
                r.h[(np + k) * m + np + l] =
                    self.xi_t[k].dot(&(hx * self.xi_t[l])) + gx.dot(&self.xi_tt[k][l]);
            }
        }
        r
    }
}

impl ArcContact {
    /// The edge weight w = S(t_y) S(t₀) S(t₁) of a point at body-frame
    /// lateral coordinate ξ_y and angle φ, with
    /// t_y = (h − |ξ_y|)/b (h the half width), t₀ = (φ − φ₀)R/b, t₁ = (φ₁ − φ)R/b,
    /// b = [`ArcContact::edge_band`]; `None` where it is zero.
    fn weight(&self, frame: &BodyFrame, d: &Vector3<f64>, r2: f64) -> Option<Jet> {
        let m = frame.m();
        let phi = d.x.atan2(-d.z);
        let b = self.edge_band;
        if b <= 0.0 {
            // hard edges
            let inside = phi >= self.range.0 && phi <= self.range.1 && d.y.abs() <= self.half_width;
            return inside.then(|| Jet::constant(1.0));
        }
        let beta = b / self.radius;
        let ty = (self.half_width - d.y.abs()) / b;
        let (t0, t1) = ((phi - self.range.0) / beta, (self.range.1 - phi) / beta);
        if ty <= 0.0 || t0 <= 0.0 || t1 <= 0.0 {
            return None;
        }
        let mut w = Jet::constant(1.0);
        if ty < 1.0 {
            // ∇_ξ ξ_y = e_y, ∇²_ξ ξ_y = 0
            let y = frame.jet(d.y, &Vector3::y(), &Matrix3::zeros());
            let sy = if d.y < 0.0 { -1.0 } else { 1.0 };
            w = y.affine(-sy / b, self.half_width / b).smoothstep(m);
        }
        if t0 < 1.0 || t1 < 1.0 {
            // φ = atan2(d_x, −d_z): ∇_ξ φ = (−d_z, 0, d_x)/r²,
            // ∇²_ξ φ = [[2d_x d_z, d_z² − d_x²], [d_z² − d_x², −2d_x d_z]]/r⁴ in (x, z)
            let r4 = r2 * r2;
            let gx = Vector3::new(-d.z, 0.0, d.x) / r2;
            let off = (d.z * d.z - d.x * d.x) / r4;
            let dia = 2.0 * d.x * d.z / r4;
            let hx = Matrix3::new(dia, 0.0, off, 0.0, 0.0, 0.0, off, 0.0, -dia);
            let p = frame.jet(phi, &gx, &hx);
            if t0 < 1.0 {
                w = w.mul(&p.affine(1.0 / beta, -self.range.0 / beta).smoothstep(m), m);
            }
            if t1 < 1.0 {
                w = w.mul(&p.affine(-1.0 / beta, self.range.1 / beta).smoothstep(m), m);
            }
        }
        (w.v > 0.0).then_some(w)
    }

    /// The body-frame map at a point x: on a hinge (one axis **a**) Q =
    /// R(**a**, −θ), ∂Q/∂θ = −\[**a**\]× Q, ξ_θ = −**a** × ρ and ξ_θθ =
    /// **a** × (**a** × ρ) with ρ = Q (x − p − t); with two or three axes Q = Rᵀ
    /// and the derivatives of **R** from [`RigidBody::direction`] applied to
    /// the unit vectors (its columns). A translating body
    /// ([`RigidBody::with_translations`], ξ = p + Q(θ)(x − p − t),
    /// t = Σ t_a e_a) adds, for each translation dof t_a after the angles,
    /// ∂ξ/∂t_a = −Q e_a, ∂²ξ/∂x∂t_a = 0, ∂²ξ/∂θ_k∂t_a = −(∂Q/∂θ_k) e_a and
    /// ∂²ξ/∂t_a∂t_b = 0; without translations the map is bit for bit the
    /// fixed-pivot one.
    fn frame(body: &RigidBody, q: &[f64], x: &Point, np: usize) -> (BodyFrame, Vector3<f64>) {
        let p = body.pivot;
        let na = body.n_angles();
        let nb = body.n_dofs();
        let zero = Vector3::zeros();
        let mut frame = BodyFrame {
            q: Matrix3::zeros(),
            dq: [Matrix3::zeros(); MAX_BODY_DOFS],
            xi_t: [zero; MAX_BODY_DOFS],
            xi_tt: [[zero; MAX_BODY_DOFS]; MAX_BODY_DOFS],
            np,
            nb,
        };
        let r0 = if body.translations.is_empty() {
            x - p
        } else {
            x - p - body.translation(q)
        };
        let rho = if na == 1 {
            let a = body.axes[0];
            let theta = q[0];
            // body-frame position ξ = p + Q (x − p − t), Q = R(−θ)
            let q_mat = body.rotation(&[-theta]);
            let rho = q_mat * r0;
            // ∂Q/∂θ = −[a]× Q
            let skew = Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0);
            frame.q = q_mat;
            frame.dq[0] = -skew * q_mat;
            frame.xi_t[0] = -a.cross(&rho); // ∂ξ/∂θ
            frame.xi_tt[0][0] = a.cross(&a.cross(&rho)); // ∂²ξ/∂θ²
            rho
        } else {
            let cols: [PointKinematics; 3] =
                [0, 1, 2].map(|i| body.direction(q, &Vector3::ith(i, 1.0)));
            let q_mat = Matrix3::from_columns(&[cols[0].x, cols[1].x, cols[2].x]).transpose();
            frame.q = q_mat;
            for k in 0..na {
                let dr = Matrix3::from_columns(&[cols[0].jac[k], cols[1].jac[k], cols[2].jac[k]]);
                frame.dq[k] = dr.transpose();
                frame.xi_t[k] = dr.tr_mul(&r0);
                for l in 0..na {
                    let ddr = Matrix3::from_columns(&[
                        cols[0].hess[k][l],
                        cols[1].hess[k][l],
                        cols[2].hess[k][l],
                    ]);
                    frame.xi_tt[k][l] = ddr.tr_mul(&r0);
                }
            }
            q_mat * r0
        };
        for (a, e) in body.translations.iter().enumerate() {
            let j = na + a;
            frame.xi_t[j] = -(frame.q * e);
            for k in 0..na {
                let m = -(frame.dq[k] * e);
                frame.xi_tt[k][j] = m;
                frame.xi_tt[j][k] = m;
            }
        }
        (frame, rho)
    }

    fn geometry(&self, c: &Configuration) -> Option<ArcGeometry> {
        let body = &c.bodies[self.body];
        // a face point's jet is over its position x (3), carried to the
        // face's nodes in `evaluate`
        let x = self.point.position(c.mesh, c.u);
        let np = if matches!(self.point, ContactPoint::Ground(_)) {
            0
        } else {
            3
        };
        let (frame, rho) = Self::frame(body, c.body_angles(self.body), &x, np);
        let xi = body.pivot + rho;
        let d = xi - self.centre;
        let dp = Vector3::new(d.x, 0.0, d.z);
        let dist = dp.norm();
        if dist < 1e-12 {
            return None;
        }
        let weight = self.weight(&frame, &d, dist * dist)?;
        let n = dp / dist;
        let s = match self.side {
            Side::Inside => -1.0,
            Side::Outside => 1.0,
        };
        // g = s (|d_xz| − R): ∇_ξ g = s n, ∇²_ξ g = s (P_xz − n nᵀ)/|d_xz|
        let proj = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let h = (proj - n * n.transpose()) / dist;
        let gap = frame.jet(s * (dist - self.radius), &(n * s), &(h * s));
        Some(ArcGeometry {
            gap,
            weight,
            m: frame.m(),
            frame,
            xi,
            normal: n,
            dist,
        })
    }

    /// The body-frame position ξ = p + R(θ)ᵀ(x − p − t) of the point at the
    /// dof vector `u` (the body's dofs at its offset in it).
    fn body_frame_position(&self, c: &Configuration, u: &[f64]) -> Option<Vector3<f64>> {
        let body = &c.bodies[self.body];
        let o = c.body_offsets[self.body];
        let angles = &u[o..o + body.n_dofs()];
        let x = self.point.position(c.mesh, u);
        let p = body.pivot;
        let r0 = if body.translations.is_empty() {
            x - p
        } else {
            x - p - body.translation(angles)
        };
        if body.n_angles() == 1 {
            Some(p + body.rotation(&[-angles[0]]) * r0)
        } else {
            Some(p + body.rotation(angles).tr_mul(&r0))
        }
    }

    /// The contact force w P′(⟨−g⟩) (k w ⟨−g⟩ when not smoothed).
    fn normal_force(&self, w: f64, g: f64) -> f64 {
        if self.smoothing > 0.0 {
            w * penalty_energy(self.penalty, (-g).max(0.0), self.smoothing).1
        } else {
            self.penalty * w * (-g).max(0.0)
        }
    }

    /// Gap, edge weight and contact force at a configuration.
    pub fn gap(&self, c: &Configuration) -> GapInfo {
        match self.geometry(c) {
            Some(g) => GapInfo {
                gap: g.gap.v,
                weight: g.weight.v,
                force: self.normal_force(g.weight.v, g.gap.v),
            },
            None => GapInfo {
                gap: f64::INFINITY,
                weight: 0.0,
                force: 0.0,
            },
        }
    }
}

impl Interaction for ArcContact {
    fn dofs(&self, c: &Configuration) -> Vec<usize> {
        let mut v = self.point.dofs();
        let o = c.body_offsets[self.body];
        v.extend(o..o + c.bodies[self.body].n_dofs());
        v
    }

    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        let Some(geo) = self.geometry(c) else { return };
        let g = &geo.gap;
        // g = 0 counts as active (zero force, full stiffness), so that a
        // surface that starts touching resists from the first iteration.
        if g.v > 0.0 {
            return;
        }
        let k = self.penalty;
        let m = geo.m;
        let pen = if self.smoothing > 0.0 {
            // P(p), p = −g ([`penalty_energy`]):
            // ∇P = −P′ ∇g, ∇²P = P″ ∇g ∇gᵀ − P′ ∇²g
            let (e0, e1, e2) = penalty_energy(k, -g.v, self.smoothing);
            let mut pen = Jet::constant(e0);
            for i in 0..m {
                pen.g[i] = -e1 * g.g[i];
                for j in 0..m {
                    pen.h[i * m + j] = e2 * g.g[i] * g.g[j] - e1 * g.h[i * m + j];
                }
            }
            pen
        } else {
            // P = ½ k g²: ∇P = k g ∇g, ∇²P = k (∇g ∇gᵀ + g ∇²g)
            let mut pen = Jet::constant(0.5 * k * g.v * g.v);
            for i in 0..m {
                pen.g[i] = k * g.v * g.g[i];
                for j in 0..m {
                    pen.h[i * m + j] = k * (g.g[i] * g.g[j] + g.v * g.h[i * m + j]);
                }
            }
            pen
        };
        // ψ = w P
        let psi = pen.mul(&geo.weight, m);
        *out.energy += psi.v;
        let ContactPoint::Face { shape, .. } = self.point else {
            for i in 0..m {
                out.force[i] += psi.g[i];
            }
            if let Some(t) = out.tangent {
                for i in 0..m * m {
                    t[i] += psi.h[i];
                }
            }
            return;
        };
        // a face point x = Σ N_a x_a: ∂/∂x_a = N_a ∂/∂x, so jet entry i over
        // [x, body] spreads to the local dofs [x_1..x_4, body] as
        // (local dof, factor) pairs: x_i to (3a + i, N_a), body dof i − 3
        // to (9 + i, 1)
        let big = 12 + (m - 3);
        let spread = |i: usize| -> ([(usize, f64); 4], usize) {
            if i < 3 {
                (std::array::from_fn(|a| (3 * a + i, shape[a])), 4)
            } else {
                ([(9 + i, 1.0); 4], 1)
            }
        };
        for i in 0..m {
            let (si, ni) = spread(i);
            for &(d, f) in &si[..ni] {
                out.force[d] += f * psi.g[i];
            }
        }
        if let Some(t) = out.tangent {
            for i in 0..m {
                let (si, ni) = spread(i);
                for j in 0..m {
                    let h = psi.h[i * m + j];
                    if h == 0.0 {
                        continue;
                    }
                    let (sj, nj) = spread(j);
                    for &(di, fi) in &si[..ni] {
                        for &(dj, fj) in &sj[..nj] {
                            t[di * big + dj] += fi * fj * h;
                        }
                    }
                }
            }
        }
    }
}

/// An [`ArcContact`] with regularised Coulomb friction between the point and
/// the arc surface (see the module documentation, "Friction"): the normal
/// penalty contact of `contact` plus the tangential force
/// f_t = −μ f_n v_t/√(|v_t|² + ε_v²) in the body frame.
///
/// Rate-dependent through the increment: it reads the last converged state
/// [`Configuration::u_old`] and the time step [`Configuration::dt`]; with
/// Δt = 0 (or μ = 0) it is exactly the frictionless `contact`. It has no
/// energy (non-conservative) and, for μ > 0, a non-symmetric tangent.
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionalArcContact {
    /// The normal contact (geometry, penalty, edge band).
    pub contact: ArcContact,
    /// Friction coefficient μ ≥ 0 (0: frictionless).
    pub coefficient: f64,
    /// Regularisation velocity ε_v > 0 (m/s): below it the contact sticks
    /// elastically, far above it the tangential force is μ f_n.
    pub regularisation_velocity: f64,
}

/// The friction part of a [`FrictionalArcContact`] at a configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionInfo {
    /// Normal force f_n = k w ⟨−g⟩ (N).
    pub normal_force: f64,
    /// Slip velocity v_t relative to the surface, in the body frame (m/s).
    pub slip_velocity: Vector3<f64>,
    /// Friction force on the point in global coordinates (N).
    pub force: Vector3<f64>,
}

impl FrictionalArcContact {
    /// The friction force and the slip velocity at a configuration (zero
    /// without contact, with Δt = 0 or μ = 0).
    pub fn friction(&self, c: &Configuration) -> FrictionInfo {
        let zero = FrictionInfo {
            normal_force: 0.0,
            slip_velocity: Vector3::zeros(),
            force: Vector3::zeros(),
        };
        let Some(geo) = self.contact.geometry(c) else {
            return zero;
        };
        let f_n = self.contact.normal_force(geo.weight.v, geo.gap.v);
        let Some(fr) = self.slip(c, &geo) else {
            return FrictionInfo {
                normal_force: f_n,
                ..zero
            };
        };
        let t = fr.v * (self.coefficient * f_n / fr.s);
        let body = &c.bodies[self.contact.body];
        FrictionInfo {
            normal_force: f_n,
            slip_velocity: fr.v,
            // the force on the point, −T, back in global coordinates
            force: -(body.rotation(c.body_angles(self.contact.body)) * t),
        }
    }

    /// The slip of the point over the increment; `None` where friction is
    /// off (μ = 0, Δt = 0, no contact, no old position).
    fn slip(&self, c: &Configuration, geo: &ArcGeometry) -> Option<Slip> {
        if !(self.coefficient > 0.0) || !(c.dt > 0.0) || geo.gap.v > 0.0 {
            return None;
        }
        let xi_old = self.contact.body_frame_position(c, c.u_old)?;
        let dxi = geo.xi - xi_old;
        let n = geo.normal;
        let dn = n.dot(&dxi);
        let v = (dxi - n * dn) / c.dt;
        let eps = self.regularisation_velocity;
        Some(Slip {
            dxi,
            dn,
            v,
            s: (v.norm_squared() + eps * eps).sqrt(),
        })
    }
}

/// The slip of a frictional contact point over an increment (body frame).
struct Slip {
    /// Δξ = ξ − ξ_old.
    dxi: Vector3<f64>,
    /// n · Δξ.
    dn: f64,
    /// v_t = P_t Δξ/Δt.
    v: Vector3<f64>,
    /// √(|v_t|² + ε_v²).
    s: f64,
}

impl Interaction for FrictionalArcContact {
    fn dofs(&self, c: &Configuration) -> Vec<usize> {
        self.contact.dofs(c)
    }

    /// Symmetric only without friction.
    fn symmetric(&self) -> bool {
        !(self.coefficient > 0.0)
    }

    /// The normal contact's force and tangent, plus the friction's:
    /// generalised force r = Jᵀ T with J = ∂ξ/∂q = [Q, ξ_θ] and
    /// T = μ f_n v_t/s, s = √(|v_t|² + ε_v²) (the resistance, −f_t in the
    /// body frame), and the exact (non-symmetric) tangent
    /// ∂r_i/∂q_j = J_iᵀ ∂T/∂q_j + (∂J_i/∂q_j)ᵀ T,
    /// ∂T/∂q = μ (v_t/s) ∇f_n ᵀ + μ f_n (I/s − v_t v_tᵀ/s³) (∂v_t/∂ξ) J,
    /// ∂v_t/∂ξ = (P_t − (n·Δξ) N − n (N Δξ)ᵀ)/Δt, N = ∂n/∂ξ = (P_xz − n nᵀ)/|d_xz|,
    /// ∇f_n = −k (w ∇g + g ∇w) (with the kink rounded, f_n = w P′ and
    /// ∇f_n = P′ ∇w − w P″ ∇g). No energy is added.
    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        let LocalContribution {
            energy,
            force,
            tangent,
        } = out;
        let mut tangent = tangent;
        self.contact.evaluate(
            c,
            LocalContribution {
                energy,
                force,
                tangent: tangent.as_deref_mut(),
            },
        );
        // friction acts on node and ground points only (the model refuses it
        // with contact over faces)
        if !(self.coefficient > 0.0)
            || !(c.dt > 0.0)
            || matches!(self.contact.point, ContactPoint::Face { .. })
        {
            return;
        }
        let Some(geo) = self.contact.geometry(c) else {
            return;
        };
        let Some(sl) = self.slip(c, &geo) else {
            return;
        };
        let (g, w) = (&geo.gap, &geo.weight);
        let m = geo.m;
        let np = geo.frame.np;
        let k = self.contact.penalty;
        let mu = self.coefficient;
        let mut dfn = [0.0; MAX_LOCAL];
        let f_n = if self.contact.smoothing > 0.0 {
            // f_n = w P′(p), ∇f_n = P′ ∇w − w P″ ∇g
            let (_, e1, e2) = penalty_energy(k, -g.v, self.contact.smoothing);
            for (i, d) in dfn.iter_mut().enumerate().take(m) {
                *d = e1 * w.g[i] - w.v * e2 * g.g[i];
            }
            w.v * e1
        } else {
            for (i, d) in dfn.iter_mut().enumerate().take(m) {
                *d = -k * (w.v * g.g[i] + g.v * w.g[i]);
            }
            -k * w.v * g.v
        };
        let t = sl.v * (mu * f_n / sl.s);
        // columns of J = ∂ξ/∂q
        let frame = &geo.frame;
        let col = |j: usize| -> Vector3<f64> {
            if j < np {
                frame.q.column(j).into_owned()
            } else {
                frame.xi_t[j - np]
            }
        };
        for (i, f) in force.iter_mut().enumerate().take(m) {
            *f += col(i).dot(&t);
        }
        let Some(kt) = tangent else { return };
        let n = geo.normal;
        let proj_xz = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let nmat = (proj_xz - n * n.transpose()) / geo.dist;
        let p_t = Matrix3::identity() - n * n.transpose();
        let dv_dxi = (p_t - nmat * sl.dn - n * (nmat * sl.dxi).transpose()) / c.dt;
        let dt_dv =
            (Matrix3::identity() / sl.s - sl.v * sl.v.transpose() / sl.s.powi(3)) * (mu * f_n);
        let b = dt_dv * dv_dxi;
        let dt_dfn = sl.v * (mu / sl.s);
        // (∂J/∂q)ᵀ T: ∂²ξ/∂x_i∂θ_k = (∂Q/∂θ_k) e_i, ∂²ξ/∂θ_k∂θ_l = ξ_kl
        for j in 0..m {
            let dtj = dt_dfn * dfn[j] + b * col(j);
            for i in 0..m {
                kt[i * m + j] += col(i).dot(&dtj);
            }
        }
        for k in 0..frame.nb {
            let dqt = frame.dq[k].transpose() * t;
            for i in 0..np {
                kt[i * m + np + k] += dqt[i];
                kt[(np + k) * m + i] += dqt[i];
            }
            for l in 0..frame.nb {
                kt[(np + k) * m + np + l] += frame.xi_tt[k][l].dot(&t);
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
            weight: 1.0,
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
                point: ContactPoint::Node(node),
                body: 0,
                centre,
                radius: r_node, // adjusted below to penetrate by 2 mm
                range: (-1.5, 1.5),
                half_width: 0.05,
                side: Side::Inside,
                penalty: 1e4,
                edge_band: 0.0,
                smoothing: 0.0,
            },
            ArcContact {
                point: ContactPoint::Ground(Point::new(-0.01, 0.0, -0.001)),
                body: 0,
                centre,
                radius: 0.0515,
                range: (-1.5, 1.5),
                half_width: 0.05,
                side: Side::Outside,
                penalty: 1e4,
                edge_band: 0.0,
                smoothing: 0.0,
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
                    u_old: &u,
                    dt: 0.0,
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
                    u_old: u,
                    dt: 0.0,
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
                u_old: &u,
                dt: 0.0,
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
