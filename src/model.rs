//! The laryngoscopy model: the tongue of [`crate::anatomy::Patient`] meshed
//! along its curved dorsum, compressed by a rigid hinged blade, with the
//! paper's boundary conditions, and the view of the vocal cords as output.
//!
//! A [`Model`] is safe, pointer-free and `Clone` (a clone is a complete
//! snapshot: get/set state for the FMU). The CLI, the FMU and the studies all
//! drive it through [`Model::step`], which advances to a time with the blade
//! load varying linearly from its last value to a new one, and either
//! succeeds or leaves the model exactly as it was.
//!
//! # Boundary conditions (paper §3)
//! * fixed: the tongue-mandible attachment — the lower part of the front
//!   face and the lower anterior part of the lateral faces;
//! * free: the middle of the inferior base and the hyoid region at the back
//!   of the basal plane;
//! * a ligament: axial springs from the condyles (base of the skull) to the
//!   posterior lateral dorsum (towards the hyoid), on both sides;
//! * the bony limit of the mandible below the base: a rigid plane (penalty);
//! * the blade: a rigid body hinged about a fixed point near the hyoid,
//!   loaded by two follower face loads on its middle, normal to its face,
//!   pushing the tongue down; frictionless penalty contact with every dorsum
//!   node; seven low-stiffness axial springs from the blade edges to the
//!   tongue periphery (they carry the blade when the load is zero);
//! * the incisor limit: penalty contact of the blade's sight-side surface
//!   with the upper-incisor point (or the prosthesis tip).
//!
//! The paper's loads also push the tongue "to the left"; a hinge in the
//! sagittal plane cannot carry a lateral load, so this model applies the
//! loads normal to the blade face only (a lateral degree of freedom of the
//! blade and its flange are listed extensions).

use crate::anatomy::Patient;
use crate::contact::{ArcContact, PlaneContact, Side};
use crate::element::{gauss_point_cauchy, Formulation};
use crate::error::{check_range, Error, Result};
use crate::material::{
    tensor, LinearElastic, Material, MooneyRivlin, PronyTerm, SimoViscoelastic, TimeStep,
    VolumetricKind,
};
use crate::mesh::{Point, StructuredBlock};
use crate::problem::{
    Anchor, BodyForce, Configuration, Curve, Dirichlet, Interaction, Problem, Spring, SpringKind,
};
use crate::rigid::RigidBody;
use crate::solver::{Solver, SolverMemory, SolverSettings};
use crate::view::{line_of_sight, Cords, Obstacle, ObstacleKind};
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The tongue's constitutive model (the paper's five configurations are
/// linear, Mooney-Rivlin, and viscoelastic with τ = 1, 11 or 111 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaterialKind {
    /// Small-strain linear elastic (E, ν), B-bar element.
    Linear,
    /// Uncoupled Mooney-Rivlin, C10 + C01 = μ/2, C01 = R C10.
    MooneyRivlin,
    /// Mooney-Rivlin with one Simo Prony term (τ, g∞).
    Viscoelastic,
}

impl MaterialKind {
    /// The FMU's enumeration value (1, 2, 3).
    pub fn code(self) -> i32 {
        match self {
            MaterialKind::Linear => 1,
            MaterialKind::MooneyRivlin => 2,
            MaterialKind::Viscoelastic => 3,
        }
    }

    /// From the FMU's enumeration value.
    pub fn from_code(c: i32) -> Result<Self> {
        match c {
            1 => Ok(MaterialKind::Linear),
            2 => Ok(MaterialKind::MooneyRivlin),
            3 => Ok(MaterialKind::Viscoelastic),
            _ => Err(Error::invalid(
                "material",
                c,
                "1 (linear), 2 (Mooney-Rivlin) or 3 (viscoelastic)",
            )),
        }
    }
}

/// Parameters of a laryngoscopy simulation (SI units). The defaults are the
/// paper's Fig. 19 configuration: Mooney-Rivlin, 3e6 dyn/cm² = 3e5 Pa.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelParameters {
    /// Constitutive model.
    pub material: MaterialKind,
    /// Small-strain Young's modulus E of the tongue, Pa (the paper's
    /// "stiffness", 0 to 14e6 dyn/cm² = 1.4e6 Pa; Fig. 19: 3e5 Pa). For the
    /// viscoelastic model it is the instantaneous modulus.
    pub stiffness_pa: f64,
    /// Poisson's ratio: 0.49 (paper §3).
    pub poisson_ratio: f64,
    /// C01/C10 of the Mooney-Rivlin model: 0.1 (the paper names no value;
    /// fits of vulcanised rubber, the paper's surrogate for the tongue,
    /// give C01/C10 ≈ 0.05–0.3).
    pub c01_ratio: f64,
    /// Relaxation time τ of the viscoelastic model, s (the paper: 1, 11, 111).
    pub relaxation_time_s: f64,
    /// Long-term ratio g∞ of the relaxation function g∞ + (1 − g∞) e^{−t/τ}:
    /// 0.7. The paper's "decay factor of 70% of the peak value" is
    /// ambiguous; Hastings et al. (1996) measured laryngoscopy forces
    /// relaxing monoexponentially *to* about 70 % of the peak, so the
    /// default relaxes the modulus to 70 %.
    pub long_term_ratio: f64,
    /// Thickness of a prosthesis on the upper incisors, m: 0 (easy case) or
    /// 0.015 (the paper's difficult case).
    pub prosthesis_thickness_m: f64,
    /// Mesh refinement factor (1 = 7 × 8 × 5 = 280 bricks).
    pub mesh_refinement: usize,
}

impl Default for ModelParameters {
    fn default() -> Self {
        Self {
            material: MaterialKind::MooneyRivlin,
            stiffness_pa: 3.0e5,
            poisson_ratio: 0.49,
            c01_ratio: 0.1,
            relaxation_time_s: 11.0,
            long_term_ratio: 0.7,
            prosthesis_thickness_m: 0.0,
            mesh_refinement: 1,
        }
    }
}

impl ModelParameters {
    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<()> {
        check_range("stiffness", self.stiffness_pa, 0.0, 1e9, (true, false))?;
        check_range("poisson_ratio", self.poisson_ratio, -1.0, 0.5, (true, true))?;
        check_range(
            "mooney_rivlin_c01_ratio",
            self.c01_ratio,
            0.0,
            100.0,
            (false, false),
        )?;
        check_range(
            "relaxation_time",
            self.relaxation_time_s,
            0.0,
            1e6,
            (true, false),
        )?;
        check_range(
            "relaxation_long_term_ratio",
            self.long_term_ratio,
            0.0,
            1.0,
            (false, false),
        )?;
        check_range(
            "prosthesis_thickness",
            self.prosthesis_thickness_m,
            0.0,
            0.05,
            (false, false),
        )?;
        if self.mesh_refinement == 0 || self.mesh_refinement > 6 {
            return Err(Error::invalid(
                "mesh_refinement",
                self.mesh_refinement,
                "an integer in [1, 6]",
            ));
        }
        Ok(())
    }

    fn material(&self) -> Result<Arc<dyn Material>> {
        let mr = || {
            MooneyRivlin::from_young(
                self.stiffness_pa,
                self.poisson_ratio,
                self.c01_ratio,
                VolumetricKind::Quadratic,
            )
        };
        Ok(match self.material {
            MaterialKind::Linear => {
                Arc::new(LinearElastic::new(self.stiffness_pa, self.poisson_ratio)?)
            }
            MaterialKind::MooneyRivlin => Arc::new(mr()?),
            MaterialKind::Viscoelastic => Arc::new(SimoViscoelastic::new(
                mr()?,
                self.long_term_ratio,
                vec![PronyTerm {
                    relaxation_time: self.relaxation_time_s,
                    weight: 1.0 - self.long_term_ratio,
                }],
            )?),
        })
    }
}

/// Outputs at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Outputs {
    /// Time, s.
    pub time_s: f64,
    /// Blade load, N.
    pub blade_force_n: f64,
    /// View of the cords, m (positive: length of cords visible).
    pub view_m: f64,
    /// The view exceeds the cords' length (the paper: a collapsed tongue).
    pub view_beyond_cords: bool,
    /// Blade rotation about its pivot, rad (positive into the tongue).
    pub blade_angle_rad: f64,
    /// Displacement of the blade's tip, m.
    pub blade_tip_displacement_m: f64,
    /// Largest nodal displacement of the tongue, m.
    pub tongue_max_displacement_m: f64,
    /// Total blade-tongue contact force, N.
    pub contact_force_n: f64,
    /// Largest Gauss-point von Mises stress, Pa.
    pub max_von_mises_pa: f64,
    /// Tongue volume / initial volume.
    pub volume_ratio: f64,
    /// Largest penetration of a tongue node into the blade, m.
    pub max_penetration_m: f64,
    /// Newton iterations of the last step.
    pub newton_iterations: usize,
    /// The last step converged.
    pub converged: bool,
}

impl Outputs {
    /// `f(self, other)` on each continuous output (time and blade force
    /// included); the discrete outputs are `self`'s.
    fn combine(&self, other: &Outputs, f: impl Fn(f64, f64) -> f64) -> Outputs {
        Outputs {
            time_s: f(self.time_s, other.time_s),
            blade_force_n: f(self.blade_force_n, other.blade_force_n),
            view_m: f(self.view_m, other.view_m),
            blade_angle_rad: f(self.blade_angle_rad, other.blade_angle_rad),
            blade_tip_displacement_m: f(
                self.blade_tip_displacement_m,
                other.blade_tip_displacement_m,
            ),
            tongue_max_displacement_m: f(
                self.tongue_max_displacement_m,
                other.tongue_max_displacement_m,
            ),
            contact_force_n: f(self.contact_force_n, other.contact_force_n),
            max_von_mises_pa: f(self.max_von_mises_pa, other.max_von_mises_pa),
            volume_ratio: f(self.volume_ratio, other.volume_ratio),
            max_penetration_m: f(self.max_penetration_m, other.max_penetration_m),
            ..*self
        }
    }
}

/// Indices into the structured tongue block.
#[derive(Debug, Clone)]
struct Grid {
    n: [usize; 3],
}

impl Grid {
    fn id(&self, i: usize, j: usize, k: usize) -> usize {
        i + (self.n[0] + 1) * (j + (self.n[1] + 1) * k)
    }
}

/// Haptic-rate stepping: between full nonlinear solves, a step whose load
/// is close to that of the last full solve is taken as the linearisation
/// about that equilibrium, **u** = **u**ᵣ + (∂**u**/∂F)(F − Fᵣ), with
/// ∂**u**/∂F from the finite-element tangent at the equilibrium
/// ([`Solver::linear_response`]); every `max_steps`-th step, or when the
/// load has moved further than `max_force_change_n` from Fᵣ, the step is
/// solved in full (a correction from the linearised state, so errors do not
/// accumulate). The outputs of a linearised step are the first-order
/// expansion of the outputs at Fᵣ as well (their derivatives along
/// ∂**u**/∂F, as in [`Model::output_derivatives`]), so such a step costs
/// O(dofs), no element loop; Boolean outputs keep their values at Fᵣ. Elastic materials only: a viscoelastic model is always
/// solved in full, its history depending on the path. Off by default
/// (`max_steps` = 0); `larynx bench` measures the latency and the error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct LinearisedStepping {
    /// Most consecutive linearised steps between full solves (0 = off).
    pub max_steps: usize,
    /// Largest |F − Fᵣ| (N) a linearised step may take.
    pub max_force_change_n: f64,
}

/// The equilibrium a linearised step expands about (part of the state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Linearisation {
    force: f64,
    u: Vec<f64>,
    du_df: Vec<f64>,
    /// The outputs of the equilibrium and their derivatives ∂/∂F.
    outputs: Outputs,
    d_outputs: Outputs,
    steps: usize,
}

/// The laryngoscopy model.
pub struct Model {
    patient: Patient,
    params: ModelParameters,
    pub(crate) solver: Solver,
    pub(crate) state: State,
    grid: Grid,
    incisor: [f64; 2],
    load_ids: [usize; 2],
    load_dirs: [Vector3<f64>; 2],
    load_points: [Point; 2],
    contacts: Vec<ArcContact>,
    blade_tip: Point,
    outputs: Outputs,
    linearised: LinearisedStepping,
}

/// The mutable part of a model: everything a snapshot must hold
/// (serialisable; pointer-free).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    state: State,
    outputs: Outputs,
    /// The solver's algorithmic memory (the kept factorisation), so
    /// that a restored model continues bit for bit as the original.
    #[serde(default)]
    memory: SolverMemory,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct State {
    pub(crate) time: f64,
    /// Convergence scales of the solver (for an exact restore).
    pub(crate) scales: (f64, f64),
    /// Start of the last step (its Δt enters the viscoelastic tangent).
    pub(crate) step_start: f64,
    pub(crate) force: f64,
    pub(crate) u: Vec<f64>,
    pub(crate) history: Vec<f64>,
    /// The equilibrium of the last full solve, when linearised stepping is on.
    #[serde(default)]
    pub(crate) linearisation: Option<Linearisation>,
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("params", &self.params)
            .field("time", &self.state.time)
            .field("outputs", &self.outputs)
            .finish()
    }
}

fn p3(v: [f64; 2]) -> Point {
    Point::new(v[0], 0.0, v[1])
}

impl Model {
    /// Builds the model for a patient and parameters, at t = 0 unloaded.
    pub fn new(patient: Patient, params: ModelParameters) -> Result<Self> {
        patient.validate()?;
        params.validate()?;
        let t = &patient.tongue;
        let r = params.mesh_refinement;
        let n = t.elements.map(|c| c * r);
        let grid = Grid { n };
        let (phi0, phi1) = (t.dorsum_start_deg, patient.dorsum_end_deg());
        let pt = patient.clone();
        let width = t.width_m;
        let mesh = StructuredBlock::mapped(n, move |p| {
            let phi = phi0 + (phi1 - phi0) * p.x;
            let d = pt.arc_point(phi, pt.tongue.dorsum_radius_m);
            let (ba, bp) = (pt.tongue.base_anterior_m, pt.tongue.base_posterior_m);
            let b = [ba[0] + (bp[0] - ba[0]) * p.x, ba[1] + (bp[1] - ba[1]) * p.x];
            Point::new(
                d[0] + (b[0] - d[0]) * p.z,
                (p.y - 0.5) * width,
                d[1] + (b[1] - d[1]) * p.z,
            )
        })
        .build()
        .map_err(|e| {
            Error::invalid(
                "tongue geometry",
                e,
                "a tongue block with positive Jacobians",
            )
        })?;
        let material = params.material()?;
        let mut problem = Problem::new(mesh, material);
        problem.formulation = Formulation::MeanDilatation;
        let frac = |a: usize, b: usize| a as f64 / b as f64;
        let eps = 1e-9;
        // Tongue-mandible attachment.
        let mut fixed = vec![];
        for k in 0..=n[2] {
            for j in 0..=n[1] {
                if frac(k, n[2]) >= 1.0 - t.front_attached_fraction - eps {
                    fixed.push(grid.id(0, j, k));
                }
            }
            for i in 0..=n[0] {
                if frac(i, n[0]) <= t.lateral_attached_length_fraction + eps
                    && frac(k, n[2]) >= 1.0 - t.lateral_attached_depth_fraction - eps
                {
                    fixed.push(grid.id(i, 0, k));
                    fixed.push(grid.id(i, n[1], k));
                }
            }
        }
        fixed.sort_unstable();
        fixed.dedup();
        problem.dirichlet.push(Dirichlet::fixed(&fixed, &[0, 1, 2]));
        // Ligament from the condyles to the posterior lateral dorsum.
        let lig = &patient.ligament;
        for (j, side) in [(0, -1.0), (n[1], 1.0)] {
            let nodes: Vec<usize> = (0..=n[0])
                .filter(|&i| frac(i, n[0]) >= lig.attach_from_fraction - eps)
                .map(|i| grid.id(i, j, 0))
                .collect();
            let condyle = Point::new(lig.condyle_m[0], side * lig.condyle_m[1], lig.condyle_m[2]);
            for &node in &nodes {
                if lig.stiffness_n_per_m > 0.0 {
                    problem.add(Spring {
                        a: Anchor::Ground(condyle),
                        b: Anchor::Node(node),
                        stiffness: lig.stiffness_n_per_m / nodes.len() as f64,
                        kind: SpringKind::Axial { rest_length: None },
                    });
                }
            }
        }
        // Mandible floor below the base.
        let base: Vec<usize> = (0..=n[0])
            .flat_map(|i| (0..=n[1]).map(move |j| (i, j)))
            .map(|(i, j)| grid.id(i, j, n[2]))
            .collect();
        let z_floor = base
            .iter()
            .map(|&b| problem.mesh.nodes[b].z)
            .fold(f64::MIN, f64::max)
            + patient.mandible.clearance_m;
        for &b in &base {
            problem.add(PlaneContact {
                node: b,
                point: Point::new(0.0, 0.0, z_floor),
                normal: -Vector3::z(),
                penalty: patient.mandible.penalty_n_per_m,
            });
        }
        // The blade.
        let bl = &patient.blade;
        problem
            .bodies
            .push(RigidBody::new("blade", p3(bl.pivot_m), vec![Vector3::y()])?);
        let centre = p3(t.dorsum_centre_m);
        let range = (bl.start_deg.to_radians(), bl.end_deg.to_radians());
        let mut contacts = vec![];
        for i in 0..=n[0] {
            for j in 0..=n[1] {
                contacts.push(ArcContact {
                    point: Anchor::Node(grid.id(i, j, 0)),
                    body: 0,
                    centre,
                    radius: bl.radius_m,
                    range,
                    half_width: 0.5 * bl.width_m,
                    side: Side::Inside,
                    penalty: bl.contact_penalty_n_per_m / (r * r) as f64,
                });
            }
        }
        for c in &contacts {
            problem.add(c.clone());
        }
        let incisor = patient.incisor_with_prosthesis(params.prosthesis_thickness_m);
        problem.add(ArcContact {
            point: Anchor::Ground(p3(incisor)),
            body: 0,
            centre,
            radius: bl.radius_m + bl.thickness_m,
            range,
            half_width: f64::INFINITY,
            side: Side::Outside,
            penalty: bl.incisor_penalty_n_per_m,
        });
        // Seven low-stiffness axial springs from the blade edges to the tongue periphery.
        for s in 0..bl.springs {
            let f = (s as f64 + 0.5) / bl.springs as f64;
            let i = ((f * n[0] as f64).round() as usize).min(n[0]);
            let (j, y) = if s % 2 == 0 {
                (0, -0.5 * bl.width_m)
            } else {
                (n[1], 0.5 * bl.width_m)
            };
            let node = grid.id(i, j, 0);
            let phi = phi0 + (phi1 - phi0) * frac(i, n[0]);
            let bp = patient.arc_point(phi, bl.radius_m);
            if bl.spring_stiffness_n_per_m > 0.0 {
                problem.add(Spring {
                    a: Anchor::Body {
                        body: 0,
                        point: Point::new(bp[0], y, bp[1]),
                    },
                    b: Anchor::Node(node),
                    stiffness: bl.spring_stiffness_n_per_m,
                    kind: SpringKind::Axial { rest_length: None },
                });
            }
        }
        // Two follower face loads on the middle of the blade, normal to its face.
        let mut load_ids = [0; 2];
        let mut load_dirs = [Vector3::zeros(); 2];
        let mut load_points = [Point::zeros(); 2];
        for (k, &deg) in bl.load_points_deg.iter().enumerate() {
            let q = p3(patient.arc_point(deg, bl.radius_m));
            let dir = (centre - q).normalize();
            load_ids[k] = problem.interactions.len();
            load_dirs[k] = dir;
            load_points[k] = q;
            problem.add(BodyForce {
                body: 0,
                point: q,
                force: dir * 0.5,
                follower: true,
                curve: Curve::constant(),
            });
        }
        let blade_tip = p3(patient.arc_point(bl.end_deg, bl.radius_m));
        let settings = SolverSettings {
            residual_tolerance: 1e-8,
            ..SolverSettings::quasi_newton()
        };
        let mut solver = Solver::new(problem, settings)?;
        // zero load to start
        Self::set_load(
            &mut solver,
            load_ids,
            load_dirs,
            load_points,
            (0.0, 0.0),
            (1.0, 0.0),
        );
        let state = State {
            time: 0.0,
            scales: solver.convergence_scales(),
            step_start: 0.0,
            force: 0.0,
            u: solver.u.clone(),
            history: solver.history().to_vec(),
            linearisation: None,
        };
        let mut m = Self {
            patient,
            params,
            solver,
            state,
            grid,
            incisor,
            load_ids,
            load_dirs,
            load_points,
            contacts,
            blade_tip,
            outputs: Outputs::default(),
            linearised: LinearisedStepping::default(),
        };
        m.outputs = m.compute_outputs(0, true)?;
        Ok(m)
    }

    /// Turns haptic-rate linearised stepping on or off (see
    /// [`LinearisedStepping`]); takes effect from the next full solve.
    pub fn set_linearised_stepping(&mut self, l: LinearisedStepping) -> Result<()> {
        check_range(
            "linearised_max_force_change",
            l.max_force_change_n,
            0.0,
            1e4,
            (true, true),
        )?;
        self.linearised = l;
        if l.max_steps == 0 {
            self.state.linearisation = None;
        }
        Ok(())
    }

    /// Replaces the nonlinear solver's settings (tolerances, full Newton or
    /// quasi-Newton; the model's default is [`SolverSettings::quasi_newton`]
    /// with a relative residual tolerance of 1e-8).
    pub fn set_solver_settings(&mut self, settings: SolverSettings) {
        self.solver.settings = settings;
    }

    /// The nonlinear solver's cumulative counters (tangent and residual
    /// assemblies, iterations, cuts).
    pub fn solver_stats(&self) -> crate::solver::SolverStats {
        self.solver.stats
    }

    /// The nonlinear solver's settings.
    pub fn solver_settings(&self) -> SolverSettings {
        self.solver.settings
    }

    /// The linearised-stepping settings.
    pub fn linearised_stepping(&self) -> LinearisedStepping {
        self.linearised
    }

    /// ∂**f**_ext/∂F on all dofs: the two face loads act on the blade angle.
    fn load_derivative(&self) -> Result<Vec<f64>> {
        let off = 3 * self.grid_nodes();
        let body = RigidBody::new("blade", p3(self.patient.blade.pivot_m), vec![Vector3::y()])?;
        let theta = self.blade_angle();
        let mut df = vec![0.0; self.state.u.len()];
        for k in 0..2 {
            let p = body.point(&[theta], &self.load_points[k]);
            let dir = body.direction(&[theta], &(self.load_dirs[k] * 0.5));
            df[off] += p.jac[0].dot(&dir.x);
        }
        Ok(df)
    }

    /// Whether linearised stepping applies to this model (on, elastic).
    fn linearising(&self) -> bool {
        self.linearised.max_steps > 0 && self.params.material != MaterialKind::Viscoelastic
    }

    /// A linearised step to (t_end, force_end) if it is allowed; false when
    /// the step must be solved in full.
    fn linearised_step(&mut self, t_end: f64, force_end: f64) -> Result<bool> {
        if !self.linearising() {
            return Ok(false);
        }
        let Some(lin) = &self.state.linearisation else {
            return Ok(false);
        };
        let df = force_end - lin.force;
        if lin.steps >= self.linearised.max_steps || df.abs() > self.linearised.max_force_change_n {
            return Ok(false);
        }
        let mut lin = self.state.linearisation.take().expect("checked above");
        for ((u, a), b) in self.state.u.iter_mut().zip(&lin.u).zip(&lin.du_df) {
            *u = a + b * df;
        }
        if let Err(e) = self
            .solver
            .set_state(t_end, &self.state.u, &self.state.history)
        {
            self.state.linearisation = Some(lin);
            return Err(e);
        }
        lin.steps += 1;
        self.state.step_start = self.state.time;
        self.state.time = t_end;
        self.state.force = force_end;
        // the outputs to first order as well (no element loop); the Boolean
        // outputs keep their values at F_r
        let o = lin.outputs.combine(&lin.d_outputs, |a, b| a + b * df);
        self.outputs = Outputs {
            time_s: t_end,
            blade_force_n: force_end,
            max_penetration_m: o.max_penetration_m.max(0.0),
            newton_iterations: 0,
            converged: true,
            ..o
        };
        self.state.linearisation = Some(lin);
        Ok(true)
    }

    fn set_load(
        solver: &mut Solver,
        ids: [usize; 2],
        dirs: [Vector3<f64>; 2],
        points: [Point; 2],
        a: (f64, f64),
        b: (f64, f64),
    ) {
        let curve = if b.0 > a.0 {
            Curve { points: vec![a, b] }
        } else {
            Curve {
                points: vec![(a.0, b.1)],
            }
        };
        for k in 0..2 {
            solver.problem.interactions[ids[k]] = Arc::new(BodyForce {
                body: 0,
                point: points[k],
                force: dirs[k] * 0.5,
                follower: true,
                curve: curve.clone(),
            });
        }
    }

    /// The patient.
    pub fn patient(&self) -> &Patient {
        &self.patient
    }

    /// The parameters.
    pub fn parameters(&self) -> &ModelParameters {
        &self.params
    }

    /// Time of the current state, s.
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// Blade load of the current state, N.
    pub fn force(&self) -> f64 {
        self.state.force
    }

    /// Outputs of the current state.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// The incisor point in use (with the prosthesis), (x, z) m.
    pub fn incisor(&self) -> [f64; 2] {
        self.incisor
    }

    fn with_solver<T>(&self, f: impl FnOnce(&Solver) -> T) -> T {
        f(&self.solver)
    }

    /// The complete mutable state (time, load, displacements, blade angle,
    /// material history, outputs).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            state: self.state.clone(),
            outputs: self.outputs,
            memory: self.solver.memory(),
        }
    }

    /// Derivatives of the continuous outputs with respect to the blade force
    /// at the current state (per N), for FMI directional derivatives. The
    /// displacement sensitivity comes from the finite-element tangent,
    /// **K** ∂**u**/∂F = ∂**f**_ext/∂F (exact, see
    /// [`Solver::linear_response`]); the outputs, geometric functions of
    /// **u**, are differentiated along it by central differences (step
    /// 1e-3 N). Integer and Boolean outputs get zero.
    pub fn output_derivatives(&mut self) -> Result<Outputs> {
        let df = self.load_derivative()?;
        let dt = (self.state.time - self.state.step_start).max(0.0);
        let du = self.solver.linear_response(dt, &df)?;
        self.outputs_along(&du)
    }

    /// Derivatives of the continuous outputs along a displacement
    /// sensitivity ∂**u**/∂F (central differences, step 1e-3 N).
    fn outputs_along(&mut self, du: &[f64]) -> Result<Outputs> {
        let h = 1e-3;
        let base = self.state.clone();
        let eval = |m: &mut Self, s: f64| -> Result<Outputs> {
            let u: Vec<f64> = base.u.iter().zip(du).map(|(a, b)| a + s * h * b).collect();
            m.solver.set_state(base.time, &u, &base.history)?;
            m.state.u = u;
            m.compute_outputs(0, true)
        };
        let plus = eval(self, 1.0);
        let minus = eval(self, -1.0);
        self.solver.set_state(base.time, &base.u, &base.history)?;
        self.state = base;
        let (p, m) = (plus?, minus?);
        Ok(Outputs {
            time_s: self.state.time,
            blade_force_n: 1.0,
            view_beyond_cords: false,
            newton_iterations: 0,
            converged: true,
            ..p.combine(&m, |a, b| (a - b) / (2.0 * h))
        })
    }

    /// Serialises a snapshot (JSON; the FMU wraps it in its own versioned,
    /// GUID-tagged container).
    pub fn snapshot_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(&self.snapshot()).expect("serialisable")
    }

    /// Restores a snapshot from [`Model::snapshot_bytes`]; checks its sizes.
    pub fn restore_bytes(&mut self, bytes: &[u8]) -> Result<()> {
        let snap: Snapshot = serde_json::from_slice(bytes).map_err(|e| {
            Error::invalid(
                "FMU state",
                format!("{} bytes", bytes.len()),
                format!("a serialised model state ({e})"),
            )
        })?;
        if snap.state.u.len() != self.state.u.len()
            || snap.state.history.len() != self.state.history.len()
        {
            return Err(Error::invalid(
                "FMU state",
                "wrong sizes",
                "a state of a model with the same mesh and material",
            ));
        }
        self.restore(&snap)
    }

    /// Restores a snapshot taken from this model (or one built with the same
    /// patient and parameters).
    pub fn restore(&mut self, snap: &Snapshot) -> Result<()> {
        self.solver
            .set_state(snap.state.time, &snap.state.u, &snap.state.history)?;
        self.solver.set_convergence_scales(snap.state.scales);
        self.solver.set_memory(&snap.memory)?;
        self.state = snap.state.clone();
        self.outputs = snap.outputs;
        Ok(())
    }

    /// Advances to `t_end` with the blade load varying linearly from its
    /// current value to `force_end` (N). On failure (no convergence, bad
    /// input) the model is left exactly as it was.
    pub fn step(&mut self, t_end: f64, force_end: f64) -> Result<&Outputs> {
        check_range("blade_force", force_end, 0.0, 1e4, (false, false))?;
        if !(t_end >= self.state.time) || !t_end.is_finite() {
            return Err(Error::invalid(
                "time",
                t_end,
                format!("a finite time ≥ {}", self.state.time),
            ));
        }
        if self.linearised_step(t_end, force_end)? {
            return Ok(&self.outputs);
        }
        let (t0, f0) = (self.state.time, self.state.force);
        let (ids, dirs, pts) = (self.load_ids, self.load_dirs, self.load_points);
        let s = &mut self.solver;
        Self::set_load(s, ids, dirs, pts, (t0, f0), (t_end, force_end));
        // a transaction: on failure the solver's memory (kept
        // factorisation) is put back with the state, so that the
        // model continues exactly as if the step had not been tried
        s.checkpoint();
        let (iters, u, h) = match s.advance(t_end) {
            Ok(rep) => (rep.iterations(), s.u.clone(), s.history().to_vec()),
            Err(e) => {
                s.set_state(t0, &self.state.u, &self.state.history)?;
                s.set_convergence_scales(self.state.scales);
                s.rollback()?;
                return Err(e);
            }
        };
        let old = std::mem::replace(
            &mut self.state,
            State {
                time: t_end,
                scales: s.convergence_scales(),
                step_start: t0,
                force: force_end,
                u,
                history: h,
                linearisation: None,
            },
        );
        match self.compute_outputs(iters, true) {
            Ok(o) => {
                self.outputs = o;
                self.solver.commit();
                if self.linearising() {
                    // the expansion point of the next linearised steps; a
                    // failure here only means the next step is solved in full
                    let dt = (t_end - t0).max(0.0);
                    self.state.linearisation = None;
                    let lin = self
                        .load_derivative()
                        .and_then(|df| self.solver.linear_response_reform(dt, &df))
                        .and_then(|du_df| Ok((self.outputs_along(&du_df)?, du_df)));
                    self.state.linearisation = lin.ok().map(|(d_outputs, du_df)| Linearisation {
                        force: force_end,
                        u: self.state.u.clone(),
                        du_df,
                        outputs: self.outputs,
                        d_outputs,
                        steps: 0,
                    });
                }
                Ok(&self.outputs)
            }
            Err(e) => {
                self.solver.set_state(old.time, &old.u, &old.history)?;
                self.solver.set_convergence_scales(old.scales);
                self.solver.rollback()?;
                self.state = old;
                Err(e)
            }
        }
    }

    /// Runs the load curve (N) through the given output times, returning the
    /// outputs at t = 0 and at each time.
    pub fn run(&mut self, curve: &Curve, times: &[f64]) -> Result<Vec<Outputs>> {
        let mut out = vec![self.outputs];
        for &t in times {
            out.push(*self.step(t, curve.eval(t))?);
        }
        Ok(out)
    }

    fn configuration_positions(&self) -> Vec<Point> {
        self.with_solver(|s| {
            (0..s.problem.mesh.n_nodes())
                .map(|i| s.problem.mesh.nodes[i] + s.displacement(i))
                .collect()
        })
    }

    /// Blade angle of the current state, rad.
    pub fn blade_angle(&self) -> f64 {
        let nn = self.grid_nodes();
        self.state.u[3 * nn]
    }

    fn grid_nodes(&self) -> usize {
        let n = self.grid.n;
        (n[0] + 1) * (n[1] + 1) * (n[2] + 1)
    }

    /// Current blade profile (sight-side surface), (x, z), `samples` points.
    pub fn blade_profile(&self, radius_offset: f64, samples: usize) -> Vec<Vector2<f64>> {
        let bl = &self.patient.blade;
        let theta = self.blade_angle();
        let body = RigidBody::new("blade", p3(bl.pivot_m), vec![Vector3::y()]).expect("valid axis");
        (0..samples)
            .map(|k| {
                let deg =
                    bl.start_deg + (bl.end_deg - bl.start_deg) * k as f64 / (samples - 1) as f64;
                let p = p3(self.patient.arc_point(deg, bl.radius_m + radius_offset));
                let x = body.point(&[theta], &p).x;
                Vector2::new(x.x, x.z)
            })
            .collect()
    }

    /// Current mid-sagittal dorsum of the tongue, anterior to posterior, (x, z).
    pub fn dorsum_midline(&self) -> Vec<Vector2<f64>> {
        let pos = self.configuration_positions();
        self.midline(&pos, |i| (i, 0))
    }

    /// Mid-sagittal section points of the grid, interpolated at y = 0 when the
    /// lateral count is odd.
    fn midline(&self, pos: &[Point], ik: impl Fn(usize) -> (usize, usize)) -> Vec<Vector2<f64>> {
        let n = self.grid.n;
        (0..=n[0].max(n[2]))
            .filter_map(|m| {
                let (i, k) = ik(m);
                if i > n[0] || k > n[2] {
                    return None;
                }
                let p = if n[1] % 2 == 0 {
                    pos[self.grid.id(i, n[1] / 2, k)]
                } else {
                    (pos[self.grid.id(i, n[1] / 2, k)] + pos[self.grid.id(i, n[1] / 2 + 1, k)])
                        * 0.5
                };
                Some(Vector2::new(p.x, p.z))
            })
            .collect()
    }

    /// Closed outline of the mid-sagittal section of the tongue (current if
    /// `deformed`), (x, z): dorsum, posterior face, base, front face.
    pub fn tongue_outline(&self, deformed: bool) -> Vec<Vector2<f64>> {
        let pos = if deformed {
            self.configuration_positions()
        } else {
            self.with_solver(|s| s.problem.mesh.nodes.clone())
        };
        let n = self.grid.n;
        let mut v = vec![];
        for i in 0..=n[0] {
            v.extend(self.midline(&pos, |_| (i, 0)).into_iter().take(1));
        }
        for k in 1..=n[2] {
            v.extend(self.midline(&pos, |_| (n[0], k)).into_iter().take(1));
        }
        for i in (0..n[0]).rev() {
            v.extend(self.midline(&pos, |_| (i, n[2])).into_iter().take(1));
        }
        for k in (1..n[2]).rev() {
            v.extend(self.midline(&pos, |_| (0, k)).into_iter().take(1));
        }
        v
    }

    /// The cords of the patient.
    pub fn cords(&self) -> Cords {
        let p = self.patient.posterior_larynx_m;
        let d = self.patient.cords_direction();
        Cords {
            posterior: Vector2::new(p[0], p[1]),
            direction: Vector2::new(d[0], d[1]),
            length: self.patient.cords_length_m,
        }
    }

    /// The line of sight of the current state.
    pub fn view(&self) -> Result<crate::view::View> {
        let blade = self.blade_profile(self.patient.blade.thickness_m, 200);
        let tongue = self.dorsum_midline();
        let i = Vector2::new(self.incisor[0], self.incisor[1]);
        line_of_sight(
            i,
            &self.cords(),
            &[
                Obstacle {
                    kind: ObstacleKind::Blade,
                    points: &blade,
                },
                Obstacle {
                    kind: ObstacleKind::Tongue,
                    points: &tongue,
                },
            ],
        )
    }

    fn compute_outputs(&self, iterations: usize, converged: bool) -> Result<Outputs> {
        let view = self.view()?;
        let theta = self.blade_angle();
        let bl = &self.patient.blade;
        let body = RigidBody::new("blade", p3(bl.pivot_m), vec![Vector3::y()])?;
        let tip = body.point(&[theta], &self.blade_tip).x;
        let (vm_e, vr_e) = self.element_fields();
        let vm = vm_e.iter().copied().fold(0.0, f64::max);
        let (mut v, mut v0) = (0.0, 0.0);
        for (e, r) in vr_e.iter().enumerate() {
            let vol = self.solver.element_geometry(e).volume;
            v += r * vol;
            v0 += vol;
        }
        let volume = v / v0;
        let (max_u, contact, penetration) = self.with_solver(|s| {
            let nn = s.problem.mesh.n_nodes();
            let max_u = (0..nn)
                .map(|i| s.displacement(i).norm())
                .fold(0.0, f64::max);
            let offsets = s.body_offsets().to_vec();
            let cfg = Configuration {
                time: s.time,
                mesh: &s.problem.mesh,
                bodies: &s.problem.bodies,
                u: &s.u,
                body_offsets: &offsets,
            };
            let mut contact = 0.0;
            let mut pen: f64 = 0.0;
            for c in &self.contacts {
                let g = c.gap(&cfg);
                contact += g.force;
                if g.gap.is_finite() {
                    pen = pen.max(-g.gap);
                }
            }
            (max_u, contact, pen)
        });
        Ok(Outputs {
            time_s: self.state.time,
            blade_force_n: self.state.force,
            view_m: view.view,
            view_beyond_cords: view.beyond_cords,
            blade_angle_rad: theta,
            blade_tip_displacement_m: (tip - self.blade_tip).norm(),
            tongue_max_displacement_m: max_u,
            contact_force_n: contact,
            max_von_mises_pa: vm,
            volume_ratio: volume,
            max_penetration_m: penetration.max(0.0),
            newton_iterations: iterations,
            converged,
        })
    }
}

/// Unused-import guard for interactions only referenced through traits.
#[allow(dead_code)]
fn _assert_interaction<T: Interaction>() {}

/// Everything needed to draw or export one time step.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The outputs.
    pub outputs: Outputs,
    /// Current node positions of the tongue, m.
    pub positions: Vec<[f64; 3]>,
    /// Nodal displacements, m.
    pub displacements: Vec<[f64; 3]>,
    /// Largest Gauss-point von Mises stress of each element, Pa.
    pub element_von_mises: Vec<f64>,
    /// Volume ratio θ = v/V of each element.
    pub element_volume_ratio: Vec<f64>,
    /// Blade surface (tongue side) as a grid of points, `blade_rows` × 2.
    pub blade_points: Vec<[f64; 3]>,
    /// The lateral-view document (see `scripts/plot_lateral.py`).
    pub lateral: serde_json::Value,
}

/// Number of blade shells along the arc (the paper: 35 thin shells).
pub const BLADE_SHELLS: usize = 35;

impl Model {
    /// Numeric factorisations performed so far by this model's solver.
    pub fn factorizations(&self) -> usize {
        self.solver.linear_solver().n_factorizations
    }

    /// Hexahedral connectivity of the tongue.
    pub fn elements(&self) -> &[[usize; 8]] {
        &self.solver.problem.mesh.elements
    }

    /// Per element: the largest Gauss-point von Mises stress (Pa) and the
    /// volume ratio v/V.
    fn element_fields(&self) -> (Vec<f64>, Vec<f64>) {
        let s = &self.solver;
        let mesh = &s.problem.mesh;
        let mut vm = Vec::with_capacity(mesh.n_elements());
        let mut vr = Vec::with_capacity(mesh.n_elements());
        for e in 0..mesh.n_elements() {
            let mat = &*s.problem.materials[s.problem.element_material[e]];
            let ue = mesh.elements[e].map(|n| {
                let d = s.displacement(n);
                [d.x, d.y, d.z]
            });
            let geom = s.element_geometry(e);
            // dt = 0: the stress of the converged state with its own history
            let gp = gauss_point_cauchy(
                geom,
                &ue,
                mat,
                s.problem.formulation,
                TimeStep { dt: 0.0 },
                s.element_history(e),
            );
            vm.push(
                gp.iter()
                    .map(|(_, sg)| tensor::von_mises(sg))
                    .fold(0.0, f64::max),
            );
            vr.push(
                gp.iter()
                    .zip(geom.dv.iter())
                    .map(|((j, _), dv)| j * dv)
                    .sum::<f64>()
                    / geom.volume,
            );
        }
        (vm, vr)
    }

    /// Everything about the current state for export and figures.
    pub fn frame(&self, title: &str) -> Result<Frame> {
        let s = &self.solver;
        let mesh = &s.problem.mesh;
        let nn = mesh.n_nodes();
        let displacements: Vec<[f64; 3]> = (0..nn)
            .map(|i| {
                let d = s.displacement(i);
                [d.x, d.y, d.z]
            })
            .collect();
        let positions: Vec<[f64; 3]> = (0..nn)
            .map(|i| {
                let x = mesh.nodes[i] + s.displacement(i);
                [x.x, x.y, x.z]
            })
            .collect();
        let (vm, vr) = self.element_fields();
        // blade surface grid: BLADE_SHELLS + 1 rows of two points (y = ±w/2)
        let bl = &self.patient.blade;
        let theta = self.blade_angle();
        let body = RigidBody::new("blade", p3(bl.pivot_m), vec![Vector3::y()])?;
        let mut blade_points = vec![];
        for k in 0..=BLADE_SHELLS {
            let deg = bl.start_deg + (bl.end_deg - bl.start_deg) * k as f64 / BLADE_SHELLS as f64;
            let p = self.patient.arc_point(deg, bl.radius_m);
            for y in [-0.5 * bl.width_m, 0.5 * bl.width_m] {
                let x = body.point(&[theta], &Point::new(p[0], y, p[1])).x;
                blade_points.push([x.x, x.y, x.z]);
            }
        }
        let lateral = self.lateral_document(title)?;
        Ok(Frame {
            outputs: self.outputs,
            positions,
            displacements,
            element_von_mises: vm,
            element_volume_ratio: vr,
            blade_points,
            lateral,
        })
    }

    fn lateral_document(&self, title: &str) -> Result<serde_json::Value> {
        let xy = |v: &[Vector2<f64>]| v.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
        let view = self.view()?;
        let bl = &self.patient.blade;
        // blade band between the tongue side and the sight side, closed
        let inner = self.blade_profile(0.0, 60);
        let outer = self.blade_profile(bl.thickness_m, 60);
        let band: Vec<Vector2<f64>> = inner.iter().chain(outer.iter().rev()).copied().collect();
        let undeformed_band = {
            let mk = |off: f64| -> Vec<Vector2<f64>> {
                (0..60)
                    .map(|k| {
                        let deg = bl.start_deg + (bl.end_deg - bl.start_deg) * k as f64 / 59.0;
                        let p = self.patient.arc_point(deg, bl.radius_m + off);
                        Vector2::new(p[0], p[1])
                    })
                    .collect()
            };
            let (a, b) = (mk(0.0), mk(bl.thickness_m));
            a.iter().chain(b.iter().rev()).copied().collect::<Vec<_>>()
        };
        let cords = self.cords();
        let ant = cords.posterior + cords.direction * cords.length;
        let p = cords.posterior;
        let d = cords.direction;
        let e = Vector2::new(d.y, -d.x); // along the airway, away from the incisors
        let larynx = [
            p - d * 0.004 - e * 0.004,
            p - d * 0.004 + e * 0.03,
            ant + d * 0.004 + e * 0.03,
            ant + d * 0.004 - e * 0.004,
        ];
        let lower_incisor = [
            self.patient.incisor_point_m[0],
            self.patient.incisor_point_m[1] + self.patient.mouth_opening_m,
        ];
        let t = &self.patient.tongue;
        let floor_z =
            t.base_anterior_m[1].max(t.base_posterior_m[1]) + self.patient.mandible.clearance_m;
        // The mandible as an L-shaped band: the symphysis below the lower
        // incisor and the bony floor below the tongue (display only).
        let (x0, x1) = (lower_incisor[0], t.base_posterior_m[0] + 0.01);
        let mandible = [
            lower_incisor,
            [x0 - 0.008, lower_incisor[1]],
            [x0 - 0.008, floor_z + 0.008],
            [x1, floor_z + 0.008],
            [x1, floor_z],
            [x0, floor_z],
        ];
        let sight_end = view.sight_end.unwrap_or(ant);
        Ok(serde_json::json!({
            "title": title,
            "time_s": self.outputs.time_s,
            "view_m": if view.view.is_finite() { view.view } else { cords.length },
            "beyond_cords": view.beyond_cords,
            "tongue_undeformed": xy(&self.tongue_outline(false)),
            "tongue_deformed": xy(&self.tongue_outline(true)),
            "blade_undeformed": xy(&undeformed_band),
            "blade": xy(&band),
            "blade_closed": true,
            "larynx": xy(&larynx),
            "mandible": mandible,
            "cords": [[p.x, p.y], [ant.x, ant.y]],
            "incisor": self.incisor,
            "posterior_larynx": [p.x, p.y],
            "line_of_sight": [self.incisor, [sight_end.x, sight_end.y]],
            "tangent_point": view.tangent_point.map(|q| [q.x, q.y]),
        }))
    }
}

/// Writes a frame's tongue and blade as VTU files `tongue_NNNN.vtu`,
/// `blade_NNNN.vtu` in `dir`; returns their paths.
pub fn write_frame_vtu(
    dir: &std::path::Path,
    index: usize,
    elements: &[[usize; 8]],
    f: &Frame,
) -> Result<(std::path::PathBuf, std::path::PathBuf)> {
    use crate::vtu::{write_unstructured_grid, Cell, DataArray};
    let tongue = dir.join(format!("tongue_{index:04}.vtu"));
    let cells: Vec<Cell> = elements.iter().map(|e| Cell::Hexahedron(*e)).collect();
    write_unstructured_grid(
        &tongue,
        &f.positions,
        &cells,
        &[DataArray::vector("displacement_m", &f.displacements)],
        &[
            DataArray::scalar("von_mises_pa", f.element_von_mises.clone()),
            DataArray::scalar("volume_ratio", f.element_volume_ratio.clone()),
        ],
    )?;
    let blade = dir.join(format!("blade_{index:04}.vtu"));
    let quads: Vec<Cell> = (0..BLADE_SHELLS)
        .map(|k| Cell::Quad([2 * k, 2 * k + 1, 2 * k + 3, 2 * k + 2]))
        .collect();
    write_unstructured_grid(&blade, &f.blade_points, &quads, &[], &[])?;
    Ok((tongue, blade))
}

/// Shells of the larynx around the cords (the paper: 66 shell elements): an
/// elliptic tube of 11 × 6 quads whose axis runs along the airway through the
/// middle of the cords, from 0.5 cm above them to 2.5 cm below; semi-axes
/// half the cords' length + 3 mm (antero-posterior) and 1.2 cm (lateral),
/// a typical adult glottis. Fixed in space (paper §3); used for display.
pub fn larynx_shells(patient: &Patient) -> (Vec<[f64; 3]>, Vec<[usize; 4]>) {
    let p = patient.posterior_larynx_m;
    let d = patient.cords_direction();
    let l = patient.cords_length_m;
    let mid = [p[0] + 0.5 * l * d[0], p[1] + 0.5 * l * d[1]];
    let e = [d[1], -d[0]]; // along the airway, away from the incisors
    let (around, along) = (11, 6);
    let (a_ap, a_lat) = (0.5 * l + 0.003, 0.012);
    let mut pts = vec![];
    for k in 0..=along {
        let s = -0.005 + 0.030 * k as f64 / along as f64;
        for j in 0..around {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / around as f64;
            let (c, sn) = (phi.cos(), phi.sin());
            pts.push([
                mid[0] + s * e[0] + a_ap * c * d[0],
                a_lat * sn,
                mid[1] + s * e[1] + a_ap * c * d[1],
            ]);
        }
    }
    let mut quads = vec![];
    for k in 0..along {
        for j in 0..around {
            let j1 = (j + 1) % around;
            quads.push([
                k * around + j,
                k * around + j1,
                (k + 1) * around + j1,
                (k + 1) * around + j,
            ]);
        }
    }
    (pts, quads)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The directional derivative ∂view/∂F from the FE tangent matches a
    /// central difference (±0.05 N) of two full non-linear solves (elastic
    /// material, so the state depends on the current force only): relative 1e-3.
    #[test]
    fn output_derivatives_match_finite_differences_of_full_solves() {
        let p = ModelParameters::default();
        let solve = |f: f64| {
            let mut m = Model::new(Patient::default(), p.clone()).unwrap();
            m.step(0.5, f).unwrap();
            m.step(1.0, f).unwrap();
            (*m.outputs(), m)
        };
        let (_, mut m) = solve(20.0);
        let d = m.output_derivatives().unwrap();
        let (op, _) = solve(20.05);
        let (om, _) = solve(19.95);
        for (name, a, b) in [
            ("view", d.view_m, (op.view_m - om.view_m) / 0.1),
            (
                "blade_angle",
                d.blade_angle_rad,
                (op.blade_angle_rad - om.blade_angle_rad) / 0.1,
            ),
            (
                "contact_force",
                d.contact_force_n,
                (op.contact_force_n - om.contact_force_n) / 0.1,
            ),
        ] {
            assert!(
                (a - b).abs() <= 1e-3 * b.abs(),
                "{name}: tangent {a:e}, finite difference {b:e}"
            );
        }
        // the derivative left the state untouched
        assert_eq!(m.outputs().blade_force_n, 20.0);
    }

    #[test]
    fn snapshot_bytes_round_trip_exactly() {
        let mut m = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        m.step(1.0, 10.0).unwrap();
        let bytes = m.snapshot_bytes();
        let o1 = *m.step(2.0, 20.0).unwrap();
        m.restore_bytes(&bytes).unwrap();
        let o2 = *m.step(2.0, 20.0).unwrap();
        assert_eq!(o1, o2);
        assert!(m.restore_bytes(b"not a state").is_err());
    }
}
