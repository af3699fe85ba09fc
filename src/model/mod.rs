//! The laryngoscopy model: the tongue of [`crate::model::anatomy::Patient`] meshed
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
//!   pushing the tongue down; penalty contact with every dorsum node,
//!   frictionless by default (`blade_friction_coefficient` > 0 adds
//!   regularised Coulomb friction,
//!   [`crate::engine::contact::FrictionalArcContact`]; the incisor contact
//!   stays frictionless); seven low-stiffness axial springs from the blade edges to the
//!   tongue periphery (they carry the blade when the load is zero);
//! * the incisor limit: penalty contact of the blade's sight-side surface
//!   with the upper-incisor point (or the prosthesis tip).
//!
//! The paper's loads also push the tongue "to the left"; a hinge in the
//! sagittal plane cannot carry a lateral load, so this model applies the
//! loads normal to the blade face only (a lateral degree of freedom of the
//! blade and its flange are listed extensions).
//!
//! # Rooms
//! * [`anatomy`] — the patient (JSON, units in the field names);
//! * [`loading`] — the load curves;
//! * [`view`] — the view of the cords;
//! * `parameters` — [`ModelParameters`] and the material, each field declared
//!   once with its FMU variable (name, value reference, unit, start, range);
//! * `build` — [`Model::new`]: the mesh, the boundary conditions, the blade;
//! * `step` — [`Model::step`], linearised (haptic) stepping, the output
//!   derivatives;
//! * `state` — snapshots: get, set, serialise (postcard), restore;
//! * `outputs` — [`Outputs`], declared once (the FMU getters, the CSV
//!   columns, the VTU field data), computed from a converged state;
//! * `frame` — [`Frame`]: fields and documents for export and figures, VTU
//!   files, the larynx shells;
//! * [`exchange`] — the Model Exchange form (continuous states).

mod build;
mod frame;
mod outputs;
mod parameters;
mod state;
mod step;

pub mod anatomy;
pub mod exchange;
pub mod loading;
pub mod view;

pub use build::BladeReactions;
pub use frame::{
    element_max_principal_stresses, larynx_shells, write_frame_vtu, DeformationSnapshot, Frame,
    BLADE_SHELLS,
};
pub use outputs::{Combine, OutputColumn, OutputDeclaration, Outputs};
pub(crate) use parameters::declare_settings;
pub use parameters::{
    Declaration, Field, Kind, MaterialKind, ModelParameters, ModulusBasis, Range, Scalar, Value,
};
pub(crate) use step::Linearisation;
pub use step::LinearisedStepping;

use crate::engine::contact::ArcContact;
use crate::engine::mesh::Point;
use crate::engine::solver::{Solver, SolverMemory};
use crate::error::Result;
use crate::model::anatomy::Patient;
use crate::model::view::{line_of_sight, Cords, Obstacle, ObstacleKind};
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Indices into the structured tongue block.
#[derive(Debug, Clone)]
struct Grid {
    n: [usize; 3],
}

impl Grid {
    fn id(&self, i: usize, j: usize, k: usize) -> usize {
        i + (self.n[0] + 1) * (j + (self.n[1] + 1) * k)
    }

    /// The nodes of the face [i, i + 1] × [j, j + 1] of layer k, in cyclic
    /// order (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1).
    fn face(&self, i: usize, j: usize, k: usize) -> [usize; 4] {
        [
            self.id(i, j, k),
            self.id(i + 1, j, k),
            self.id(i + 1, j + 1, k),
            self.id(i, j + 1, k),
        ]
    }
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
    pub(crate) scales: crate::engine::solver::ConvergenceScales,
    /// Start of the last step (its Δt enters the viscoelastic tangent).
    pub(crate) step_start: f64,
    pub(crate) force: f64,
    pub(crate) u: Vec<f64>,
    pub(crate) history: Vec<f64>,
    /// The equilibrium of the last full solve, when linearised stepping is on.
    #[serde(default)]
    pub(crate) linearisation: Option<Linearisation>,
    /// Time of the first equilibrium whose view (the eye point's or the
    /// bare incisors') ran past the cords, if any: the tongue has given way
    /// (see [`crate::error::Error::Collapse`]). It stays set when a later
    /// view over the folded tongue comes back below the cords.
    #[serde(default)]
    pub(crate) past_cords_since: Option<f64>,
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
        // the mid-line of the blade (y = 0), with the yaw if any, projected
        // on the sagittal plane
        let body = self.blade_body().expect("valid axes");
        let angles = self.blade_angles();
        (0..samples)
            .map(|k| {
                let deg =
                    bl.start_deg + (bl.end_deg - bl.start_deg) * k as f64 / (samples - 1) as f64;
                let p = p3(self.patient.arc_point(deg, bl.radius_m + radius_offset));
                let x = body.point(angles, &p).x;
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
    pub fn view(&self) -> Result<crate::model::view::View> {
        self.view_from(self.incisor)
    }

    /// The line of sight of the current state from the bare upper incisors
    /// (`incisor_point_m`, the easy case's eye) whatever the eye point in
    /// use; `None` where that is the eye point in use (no prosthesis, no
    /// incisor offset). The collapse test reads it: a prosthesis moves the
    /// eye, so that its view can stay below the cords while the tongue gives
    /// way under the blade.
    pub fn bare_incisor_view(&self) -> Result<Option<crate::model::view::View>> {
        let bare = self.patient.incisor_point_m;
        if bare == self.incisor {
            return Ok(None);
        }
        self.view_from(bare).map(Some)
    }

    fn view_from(&self, eye: [f64; 2]) -> Result<crate::model::view::View> {
        let blade = self.blade_profile(self.patient.blade.thickness_m, 200);
        let tongue = self.dorsum_midline();
        let i = Vector2::new(eye[0], eye[1]);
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The directional derivative ∂view/∂F from the FE tangent matches a
    /// central difference (±0.002 N) of two full non-linear solves (elastic
    /// material, so the state depends on the current force only): relative
    /// 1e-3. The step is small because the view is only piecewise smooth
    /// in F: the sight line's tangent point moves from one dorsum segment
    /// to the next (paper §3, tangents at the joints). With the calibrated
    /// default such a joint lies within 0.01 N of 20 N, where ±0.05 N gives
    /// 8.53e-4 against the tangent's 8.417e-4 and ±0.002 N gives 8.417e-4
    /// (the blade angle and the contact force, smooth, agree at every step).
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
        let (op, _) = solve(20.002);
        let (om, _) = solve(19.998);
        for (name, a, b) in [
            ("view", d.view_m, (op.view_m - om.view_m) / 0.004),
            (
                "blade_angle",
                d.blade_angle_rad,
                (op.blade_angle_rad - om.blade_angle_rad) / 0.004,
            ),
            (
                "contact_force",
                d.contact_force_n,
                (op.contact_force_n - om.contact_force_n) / 0.004,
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
