//! The definition of a boundary-value problem: mesh, materials, constraints,
//! loads, springs and rigid bodies. A [`Problem`] is plain data; the
//! [`crate::engine::solver::Solver`] turns it into a fixed sparsity pattern and solves it.

use crate::engine::element::Formulation;
use crate::engine::material::Material;
use crate::engine::mesh::{Face, Mesh, Point};
use crate::engine::rigid::{PointKinematics, RigidBody, MAX_BODY_DOFS};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// A scalar function of time that scales a load or prescribed value:
/// piecewise linear through its points, constant beyond them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Curve {
    /// (time, factor) pairs, strictly increasing in time.
    pub points: Vec<(f64, f64)>,
}

impl Curve {
    /// Factor 1 at all times.
    pub fn constant() -> Self {
        Self {
            points: vec![(0.0, 1.0)],
        }
    }

    /// 0 at t = 0 rising linearly to 1 at `t_ramp`, then held.
    pub fn ramp(t_ramp: f64) -> Self {
        Self {
            points: vec![(0.0, 0.0), (t_ramp, 1.0)],
        }
    }

    /// A table of (time, factor) points; times must increase strictly.
    pub fn table(points: Vec<(f64, f64)>) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::invalid(
                "curve",
                "no points",
                "at least one (time, value) point",
            ));
        }
        for w in points.windows(2) {
            if !(w[1].0 > w[0].0) {
                return Err(Error::invalid(
                    "curve time",
                    w[1].0,
                    format!("strictly greater than {}", w[0].0),
                ));
            }
        }
        if points.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
            return Err(Error::invalid(
                "curve",
                "non-finite point",
                "finite times and values",
            ));
        }
        Ok(Self { points })
    }

    /// Value at time t.
    pub fn eval(&self, t: f64) -> f64 {
        let p = &self.points;
        if t <= p[0].0 {
            return p[0].1;
        }
        if t >= p[p.len() - 1].0 {
            return p[p.len() - 1].1;
        }
        let k = p.partition_point(|q| q.0 <= t);
        let (a, b) = (p[k - 1], p[k]);
        a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
    }
}

/// Prescribed displacement components: u = value · curve(t).
#[derive(Debug, Clone, PartialEq)]
pub struct Dirichlet {
    /// (node, component 0..3, value) triples.
    pub dofs: Vec<(usize, usize, f64)>,
    /// Time scaling.
    pub curve: Curve,
}

impl Dirichlet {
    /// Fixes the given components of the given nodes at zero.
    pub fn fixed(nodes: &[usize], components: &[usize]) -> Self {
        Self {
            dofs: nodes
                .iter()
                .flat_map(|&n| components.iter().map(move |&c| (n, c, 0.0)))
                .collect(),
            curve: Curve::constant(),
        }
    }

    /// Prescribes u(X) = `field`(X) · curve(t) on all three components of the nodes.
    pub fn field(
        mesh: &Mesh,
        nodes: &[usize],
        field: impl Fn(&Point) -> Vector3<f64>,
        curve: Curve,
    ) -> Self {
        let mut dofs = Vec::with_capacity(3 * nodes.len());
        for &n in nodes {
            let v = field(&mesh.nodes[n]);
            for c in 0..3 {
                dofs.push((n, c, v[c]));
            }
        }
        Self { dofs, curve }
    }
}

/// A prescribed angle of a rigid body: angle `axis` of body `body` is
/// `value · curve(t)`.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyDirichlet {
    /// Index of the rigid body.
    pub body: usize,
    /// Index of the body's rotation axis (its angle dof).
    pub axis: usize,
    /// Prescribed angle at curve value 1 (rad).
    pub value: f64,
    /// Time scaling.
    pub curve: Curve,
}

/// A load on element faces.
#[derive(Debug, Clone, PartialEq)]
pub enum SurfaceLoadKind {
    /// Normal pressure (positive pushes into the body). A follower pressure
    /// acts on the deformed face (its tangent is not symmetric); a dead one
    /// on the reference face.
    Pressure {
        /// Pressure magnitude in Pa.
        magnitude: f64,
        /// Follow the deformed normal and area.
        follower: bool,
    },
    /// A dead traction vector per unit reference area (Pa).
    Traction(Vector3<f64>),
}

/// Distributed load over a face set.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceLoad {
    /// The loaded faces.
    pub faces: Vec<Face>,
    /// Pressure or traction.
    pub kind: SurfaceLoadKind,
    /// Time scaling.
    pub curve: Curve,
}

/// A dead force on nodes (the same vector on each listed node).
#[derive(Debug, Clone, PartialEq)]
pub struct NodalLoad {
    /// Loaded nodes.
    pub nodes: Vec<usize>,
    /// Force per node in N.
    pub force: Vector3<f64>,
    /// Time scaling.
    pub curve: Curve,
}

/// Where a spring or force attaches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Anchor {
    /// A fixed point in space.
    Ground(Point),
    /// A mesh node.
    Node(usize),
    /// A point of a rigid body, given by its reference position.
    Body {
        /// Index into [`Problem::bodies`].
        body: usize,
        /// Reference position of the body point.
        point: Point,
    },
}

/// Constitutive law of a spring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpringKind {
    /// ψ = ½ k |**d** − **d**₀|², **d** = **x**_b − **x**_a: a linear spring in
    /// every direction (three orthogonal springs).
    Linear,
    /// ψ = ½ k (|**d**| − L₀)²: an axial (truss) spring along the current line
    /// between its ends; `rest_length = None` takes the initial distance.
    Axial {
        /// Rest length L₀ (m), or the initial distance.
        rest_length: Option<f64>,
    },
}

/// A spring between two anchors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spring {
    /// First end.
    pub a: Anchor,
    /// Second end.
    pub b: Anchor,
    /// Stiffness k in N/m.
    pub stiffness: f64,
    /// Linear or axial.
    pub kind: SpringKind,
}

/// A force on a rigid-body point, optionally turning with the body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyForce {
    /// Index into [`Problem::bodies`].
    pub body: usize,
    /// Reference position of the point of application.
    pub point: Point,
    /// Force in N (in the reference orientation if `follower`).
    pub force: Vector3<f64>,
    /// Rotate the force with the body (a face load on the blade).
    pub follower: bool,
    /// Time scaling.
    pub curve: Curve,
}

/// The kinematic state an [`Interaction`] sees: current time, displacements of
/// every node and angles of every rigid body, and the last converged state
/// with the time step to it (for rate-dependent interactions such as
/// [`crate::engine::contact::FrictionalArcContact`]).
pub struct Configuration<'a> {
    /// Time of the configuration.
    pub time: f64,
    /// Reference mesh.
    pub mesh: &'a Mesh,
    /// Rigid bodies.
    pub bodies: &'a [RigidBody],
    /// Global degree-of-freedom vector: 3 displacements per node, then the angles of each body.
    pub u: &'a [f64],
    /// Offsets of each body's angles in `u`.
    pub body_offsets: &'a [usize],
    /// The dof vector of the last converged state (the start of the
    /// current increment), laid out like `u`. Outside an increment (the
    /// pattern, outputs, a linearisation about a converged state) it is `u`.
    pub u_old: &'a [f64],
    /// Time step Δt from `u_old` to `u` (s); 0 for zero-time steps
    /// (initialisation, the difficult case's insertion) and outside an
    /// increment, where rate-dependent interactions contribute no rate.
    pub dt: f64,
}

/// Kinematics of an anchor: position, its global dofs and derivatives.
#[derive(Debug, Clone, Copy)]
pub struct AnchorKinematics {
    /// Current position.
    pub x: Point,
    /// Global dof indices it depends on (first `n` valid).
    pub dofs: [usize; MAX_BODY_DOFS],
    /// Number of dofs (0 ground, 3 node, 1-6 body: angles, then translations).
    pub n: usize,
    /// ∂**x**/∂q_j.
    pub jac: [Vector3<f64>; MAX_BODY_DOFS],
    /// ∂²**x**/∂q_i∂q_j (zero for nodes).
    pub hess: [[Vector3<f64>; MAX_BODY_DOFS]; MAX_BODY_DOFS],
}

impl Configuration<'_> {
    /// Current position of a node.
    pub fn node_position(&self, n: usize) -> Point {
        self.mesh.nodes[n] + Vector3::new(self.u[3 * n], self.u[3 * n + 1], self.u[3 * n + 2])
    }

    /// The dofs of a body: its angles, then its translations (if any).
    pub fn body_angles(&self, b: usize) -> &[f64] {
        let o = self.body_offsets[b];
        &self.u[o..o + self.bodies[b].n_dofs()]
    }

    /// Position and derivatives of an anchor.
    pub fn anchor(&self, a: &Anchor) -> AnchorKinematics {
        let zero = [Vector3::zeros(); MAX_BODY_DOFS];
        match *a {
            Anchor::Ground(p) => AnchorKinematics {
                x: p,
                dofs: [0; MAX_BODY_DOFS],
                n: 0,
                jac: zero,
                hess: [zero; MAX_BODY_DOFS],
            },
            Anchor::Node(n) => {
                let mut dofs = [0; MAX_BODY_DOFS];
                let mut jac = zero;
                for i in 0..3 {
                    dofs[i] = 3 * n + i;
                    jac[i] = Vector3::ith(i, 1.0);
                }
                AnchorKinematics {
                    x: self.node_position(n),
                    dofs,
                    n: 3,
                    jac,
                    hess: [zero; MAX_BODY_DOFS],
                }
            }
            Anchor::Body { body, point } => {
                let k: PointKinematics = self.bodies[body].point(self.body_angles(body), &point);
                let o = self.body_offsets[body];
                let mut dofs = [0; MAX_BODY_DOFS];
                for (j, d) in dofs.iter_mut().enumerate().take(k.n) {
                    *d = o + j;
                }
                AnchorKinematics {
                    x: k.x,
                    dofs,
                    n: k.n,
                    jac: k.jac,
                    hess: k.hess,
                }
            }
        }
    }
}

/// Local contribution of an interaction: energy, internal force and tangent
/// over its own dof list (`force[i]` = ∂Π/∂q_i; `tangent` row-major m×m).
pub struct LocalContribution<'a> {
    /// Potential energy (for external loads: minus the work).
    pub energy: &'a mut f64,
    /// Generalised internal force (residual contribution) per local dof.
    pub force: &'a mut [f64],
    /// ∂force/∂q, row-major, if requested.
    pub tangent: Option<&'a mut [f64]>,
}

/// Anything that adds force and stiffness to a fixed set of degrees of
/// freedom: springs, forces on rigid bodies, and (in the laryngoscopy model)
/// contact. The set of dofs is fixed when the solver is built, so the sparsity
/// pattern never changes.
pub trait Interaction: Send + Sync + std::fmt::Debug {
    /// The global dofs this interaction couples (3 per node, body angles at
    /// their offsets), given the configuration at t = 0.
    fn dofs(&self, config: &Configuration) -> Vec<usize>;
    /// Whether its tangent is symmetric.
    fn symmetric(&self) -> bool {
        true
    }
    /// Whether its tangent is symmetric in this problem (defaults to
    /// [`Interaction::symmetric`]; an interaction may know better once it
    /// sees the configuration, e.g. a follower force on a hinge).
    fn symmetric_in(&self, _config: &Configuration) -> bool {
        self.symmetric()
    }
    /// Adds energy, force and tangent at the given configuration. `force`
    /// and `tangent` are zeroed by the caller and ordered like [`Interaction::dofs`].
    fn evaluate(&self, config: &Configuration, out: LocalContribution);
}

/// Dof list of up to two anchors and the position of each anchor's dofs in it.
fn pair_dofs(ka: &AnchorKinematics, kb: &AnchorKinematics) -> Vec<usize> {
    let mut v = Vec::with_capacity(ka.n + kb.n);
    v.extend_from_slice(&ka.dofs[..ka.n]);
    v.extend_from_slice(&kb.dofs[..kb.n]);
    v
}

/// Adds the contribution of an energy ψ(**x**_a, **x**_b) = φ(**d**), **d** =
/// **x**_b − **x**_a, with force **f** = ∂φ/∂**d** and stiffness **H** =
/// ∂²φ/∂**d**² to local arrays ordered [dofs of a, dofs of b].
fn add_pair(
    ka: &AnchorKinematics,
    kb: &AnchorKinematics,
    f: &Vector3<f64>,
    h: &Matrix3<f64>,
    force: &mut [f64],
    tangent: Option<&mut [f64]>,
) {
    let m = ka.n + kb.n;
    // ∂d/∂q_i as columns: −jac_a then +jac_b
    let col = |i: usize| {
        if i < ka.n {
            -ka.jac[i]
        } else {
            kb.jac[i - ka.n]
        }
    };
    for (i, fi) in force.iter_mut().enumerate().take(m) {
        *fi += col(i).dot(f);
    }
    if let Some(t) = tangent {
        for i in 0..m {
            let hi = h * col(i);
            for j in 0..m {
                t[i * m + j] += col(j).dot(&hi);
            }
        }
        for i in 0..ka.n {
            for j in 0..ka.n {
                t[i * m + j] -= ka.hess[i][j].dot(f);
            }
        }
        for i in 0..kb.n {
            for j in 0..kb.n {
                t[(ka.n + i) * m + ka.n + j] += kb.hess[i][j].dot(f);
            }
        }
    }
}

impl Interaction for Spring {
    fn dofs(&self, c: &Configuration) -> Vec<usize> {
        pair_dofs(&c.anchor(&self.a), &c.anchor(&self.b))
    }

    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        let (ka, kb) = (c.anchor(&self.a), c.anchor(&self.b));
        let d = kb.x - ka.x;
        let k = self.stiffness;
        let (energy, f, h) = match self.kind {
            SpringKind::Linear => {
                let d0 = reference_position(c, &self.b) - reference_position(c, &self.a);
                let e = d - d0;
                (0.5 * k * e.norm_squared(), e * k, Matrix3::identity() * k)
            }
            SpringKind::Axial { rest_length } => {
                let l0 = rest_length.unwrap_or_else(|| {
                    (reference_position(c, &self.b) - reference_position(c, &self.a)).norm()
                });
                let l = d.norm();
                if l < 1e-300 {
                    (0.5 * k * l0 * l0, Vector3::zeros(), Matrix3::identity() * k)
                } else {
                    let n = d / l;
                    let nn = n * n.transpose();
                    let h = nn * k + (Matrix3::identity() - nn) * (k * (1.0 - l0 / l));
                    (0.5 * k * (l - l0).powi(2), n * (k * (l - l0)), h)
                }
            }
        };
        *out.energy += energy;
        add_pair(&ka, &kb, &f, &h, out.force, out.tangent);
    }
}

fn reference_position(c: &Configuration, a: &Anchor) -> Point {
    match *a {
        Anchor::Ground(p) => p,
        Anchor::Node(n) => c.mesh.nodes[n],
        Anchor::Body { point, .. } => point,
    }
}

impl Interaction for BodyForce {
    fn dofs(&self, c: &Configuration) -> Vec<usize> {
        let o = c.body_offsets[self.body];
        (o..o + c.bodies[self.body].n_dofs()).collect()
    }

    fn symmetric(&self) -> bool {
        !self.follower
    }

    /// On a hinge (one axis **a**) a follower force has the constant
    /// generalised force **a** · (**r**₀ × **F**₀) (since **R**ᵀ**a** = **a**),
    /// so its tangent vanishes and is trivially symmetric.
    fn symmetric_in(&self, config: &Configuration) -> bool {
        !self.follower || config.bodies[self.body].n_dofs() == 1
    }

    fn evaluate(&self, c: &Configuration, out: LocalContribution) {
        let body = &c.bodies[self.body];
        let q = c.body_angles(self.body);
        let s = self.curve.eval(c.time);
        let p = body.point(q, &self.point);
        let n = p.n;
        if self.follower {
            // F(θ) = R(θ) F₀; generalised force Q_i = ∂x/∂θ_i · R F₀
            let dir = body.direction(q, &(self.force * s));
            *out.energy -= 0.0; // non-conservative: no potential
            for i in 0..n {
                out.force[i] -= p.jac[i].dot(&dir.x);
            }
            if let Some(t) = out.tangent {
                for i in 0..n {
                    for j in 0..n {
                        t[i * n + j] -= p.hess[i][j].dot(&dir.x) + p.jac[i].dot(&dir.jac[j]);
                    }
                }
            }
        } else {
            let f = self.force * s;
            *out.energy -= f.dot(&(p.x - self.point));
            for i in 0..n {
                out.force[i] -= p.jac[i].dot(&f);
            }
            if let Some(t) = out.tangent {
                for i in 0..n {
                    for j in 0..n {
                        t[i * n + j] -= p.hess[i][j].dot(&f);
                    }
                }
            }
        }
    }
}

/// A complete boundary-value problem.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The mesh.
    pub mesh: Mesh,
    /// The materials used.
    pub materials: Vec<Arc<dyn Material>>,
    /// Material index of every element.
    pub element_material: Vec<usize>,
    /// Element technology.
    pub formulation: Formulation,
    /// Prescribed displacements.
    pub dirichlet: Vec<Dirichlet>,
    /// Nodal forces.
    pub nodal_loads: Vec<NodalLoad>,
    /// Pressures and tractions.
    pub surface_loads: Vec<SurfaceLoad>,
    /// Rigid bodies (their angles follow the nodal dofs in the global vector).
    pub bodies: Vec<RigidBody>,
    /// Prescribed body angles.
    pub body_dirichlet: Vec<BodyDirichlet>,
    /// Springs, body forces and any other interactions.
    pub interactions: Vec<Arc<dyn Interaction>>,
}

impl Problem {
    /// A problem on `mesh` with one material for every element and nothing else.
    pub fn new(mesh: Mesh, material: Arc<dyn Material>) -> Self {
        let n = mesh.n_elements();
        Self {
            mesh,
            materials: vec![material],
            element_material: vec![0; n],
            formulation: Formulation::MeanDilatation,
            dirichlet: vec![],
            nodal_loads: vec![],
            surface_loads: vec![],
            bodies: vec![],
            body_dirichlet: vec![],
            interactions: vec![],
        }
    }

    /// Offsets of the body angles in the global dof vector.
    pub fn body_offsets(&self) -> Vec<usize> {
        let mut o = 3 * self.mesh.n_nodes();
        self.bodies
            .iter()
            .map(|b| {
                let v = o;
                o += b.n_dofs();
                v
            })
            .collect()
    }

    /// Total number of degrees of freedom (free and prescribed).
    pub fn n_dofs(&self) -> usize {
        3 * self.mesh.n_nodes() + self.bodies.iter().map(RigidBody::n_dofs).sum::<usize>()
    }

    /// Adds an interaction (spring, body force, contact…).
    pub fn add(&mut self, i: impl Interaction + 'static) {
        self.interactions.push(Arc::new(i));
    }

    /// Checks indices and parameters.
    pub fn validate(&self) -> Result<()> {
        self.mesh.validate()?;
        let nn = self.mesh.n_nodes();
        if self.element_material.len() != self.mesh.n_elements() {
            return Err(Error::Definition(
                "one material index per element is required".into(),
            ));
        }
        if self
            .element_material
            .iter()
            .any(|&m| m >= self.materials.len())
        {
            return Err(Error::Definition(
                "element material index out of range".into(),
            ));
        }
        for d in &self.dirichlet {
            if d.dofs
                .iter()
                .any(|&(n, c, v)| n >= nn || c >= 3 || !v.is_finite())
            {
                return Err(Error::Definition(
                    "Dirichlet condition on a missing node or component".into(),
                ));
            }
        }
        for l in &self.nodal_loads {
            if l.nodes.iter().any(|&n| n >= nn) {
                return Err(Error::Definition("nodal load on a missing node".into()));
            }
        }
        for d in &self.body_dirichlet {
            let (b, j) = (d.body, d.axis);
            if b >= self.bodies.len() || j >= self.bodies[b].n_dofs() || !d.value.is_finite() {
                return Err(Error::Definition(
                    "prescribed angle of a missing body or axis".into(),
                ));
            }
        }
        Ok(())
    }
}
