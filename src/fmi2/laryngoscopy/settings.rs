//! The FMU-only settings of the laryngoscopy unit (the parameters that are
//! not [`ModelParameters`](crate::model::ModelParameters)) and its input,
//! each declared once ([`crate::model::Declaration`]): the variable table,
//! the range checks, the fields and their defaults read these rows.

use crate::model::{declare_settings, Declaration, Value};

/// The start value of `max_step_iterations`: the Newton-iteration budget of
/// one fmi2DoStep. The converged 1-s steps of the pinned reference runs
/// take at most 16 iterations (their `newton_iterations`); a step where
/// the blade meets the incisor (near 150 N) spends 25 on a quasi-Newton
/// increment that fails and then more on its full-Newton retry, over 30
/// even in 5-N steps (30 refused it; tests/failure_time.rs), so 60 leaves
/// that retry room while a step that cannot converge stops after 60
/// iterations, about 0.02 to 0.06 s each on the default mesh
/// (docs/failure_time.md).
pub const STEP_ITERATION_BUDGET: usize = 60;

/// The input `blade_force`.
pub const BLADE_FORCE: Declaration = Declaration::real(
    "blade_force",
    1,
    "N",
    None,
    0.0,
    (0.0, 1.0e4),
    (false, false),
    "Blade load at the current communication point, N: the total of the two follower \
         face loads on the middle of the blade, normal to its face, pushing the tongue down. \
         Ignored while use_builtin_load_curve is true (its start value): a master driving \
         this input must set use_builtin_load_curve = false",
);

declare_settings! {
    /// The FMU-only parameters: the load curve, the patient file, and the
    /// solver's Co-Simulation settings.
    pub struct FmuSettings {
        /// Drive the blade by the paper's load curve (the input is ignored).
        use_builtin_load_curve: bool => USE_BUILTIN_LOAD_CURVE = Declaration::any(
            "use_builtin_load_curve",
            207,
            Value::Boolean(true),
            "true (the start value): the blade load is the paper's load curve, peak_force * f(t) \
             at the communication time t, rising to the peak at 11 s and back to 0 at 17 s, and \
             the input blade_force is ignored, so that a run with no input connected is the \
             paper's 17-s manoeuvre; false: the load is the input blade_force. A master that \
             drives blade_force must set use_builtin_load_curve = false",
        ),
        /// Peak of the built-in load curve, N.
        peak_force: f64 => PEAK_FORCE = Declaration::real(
            "peak_force",
            208,
            "N",
            None,
            35.0,
            (0.0, 1.0e4),
            (false, false),
            "Peak of the built-in load curve, N, in [0, 1e4] (paper, Fig. 19: 35 N, the start \
             value: the easy case; its range: 20 to 52 N; 0: no load; 1e4 N, the largest \
             blade_force accepted); used only when use_builtin_load_curve is true",
        ),
        /// Patient file (empty: the embedded default subject).
        patient_file: String => PATIENT_FILE = Declaration::any(
            "patient_file",
            209,
            Value::String(""),
            "Patient file (JSON, SI units, as printed by `larynx patient`; a relative path is \
             read from the FMU's resources), or the name of a built-in patient when no such \
             file exists (default, calibrated, calibrated-v3, calibrated-v2, calibrated-v1, plausible-v1-faded, plausible-v1: \
             `larynx patient --name NAME`); empty: the embedded default, the calibrated \
             subject of the paper",
        ),
        /// Most successive halvings of the load increment in one step (the
        /// solver's default, [`crate::engine::solver::SolverSettings::max_cuts`]).
        max_increment_halvings: usize => MAX_INCREMENT_HALVINGS = Declaration::integer(
            "max_increment_halvings",
            211,
            12,
            (0, 30),
            "Co-Simulation: most successive halvings of the load increment within one \
             fmi2DoStep (the solver's increment cutting; the smallest increment is the \
             communication step / 2^n). A step that would need more returns fmi2Discard with \
             the last communication point's state kept, so that the master can retry with \
             smaller steps. 0: every step in one increment",
        ),
        /// Work budget of one fmi2DoStep in Newton iterations
        /// ([`crate::engine::solver::SolverSettings::max_step_iterations`]).
        max_step_iterations: usize => MAX_STEP_ITERATIONS = Declaration::integer(
            "max_step_iterations",
            214,
            STEP_ITERATION_BUDGET as i32,
            (1, 1_000_000),
            "Co-Simulation: work budget of one fmi2DoStep, in Newton iterations, counted over \
             every load increment the step tries (converged, diverged and cut). When it is \
             spent the step stops cutting and returns fmi2Discard with the last communication \
             point's state kept and the reason logged, so that a step that cannot converge \
             returns within a bounded time (about 0.02 to 0.06 s per iteration on the default \
             mesh, in proportion to the number of elements on refined ones). Start 60: the \
             converged steps of the reference runs take at most 16, a step where the blade \
             meets the incisor a failed quasi-Newton increment (25) and its full-Newton retry; \
             a Newton iteration count does not grow with mesh_refinement, so the budget is \
             absolute, not scaled",
        ),
        /// Haptic-rate stepping: at most this many linearised steps.
        linearised_steps: usize => LINEARISED_STEPS = Declaration::integer(
            "linearised_steps",
            212,
            0,
            (0, 100_000),
            "Co-Simulation, haptic-rate stepping: at most this many consecutive steps are the \
             linearisation about the last fully solved equilibrium, u = u_r + du/dF (F - F_r), \
             outputs to first order likewise (from the finite-element tangent; microseconds \
             per step), before a step is solved in full again; a step whose blade force is \
             farther than linearised_force_window from F_r is always solved in full. Elastic \
             materials only (a viscoelastic tongue is always solved). 0: every step is solved \
             in full",
        ),
        /// Haptic-rate stepping: the largest |F − F_r| of a linearised step, N.
        linearised_force_window: f64 => LINEARISED_FORCE_WINDOW = Declaration::real(
            "linearised_force_window",
            213,
            "N",
            None,
            0.5,
            (0.0, 1.0e4),
            (false, false),
            "Haptic-rate stepping: the largest |F - F_r| a linearised step may take (see \
             linearised_steps), N, in [0, 1e4] (0: only a step at the force F_r itself is \
             linearised; 1e4, the whole blade_force range: every step up to linearised_steps)",
        ),
    }
}
