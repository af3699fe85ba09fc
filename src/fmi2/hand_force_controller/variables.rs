//! The variables of the `HandForceController` unit, each declared once: the
//! input [`VIEW`], the outputs ([`BLADE_FORCE`], [`FORCE_DEMAND`],
//! [`VIEW_ERROR`], [`AT_FORCE_LIMIT`]) and the parameters
//! ([`ControllerSettings`], whose `Default` is the start values and whose
//! `validate`/`set` check the declared ranges). [`VARIABLES`], the rows of
//! `modelDescription.xml` and of the documentation's table, and the C
//! layer's lookups by value reference read these declarations.
//!
//! # Value references
//! Grouped by causality as in the laryngoscopy unit, unique over all types
//! and stable: 1 the input, 100–103 the outputs, 200–206 the parameters.
//!
//! # Variability
//! `target_view`, `proportional_gain` and `integral_gain` are `tunable`: a
//! master may change the target or the gains at a communication point (the
//! state is kept). `force_limit`, `force_rate_limit`,
//! `neuromuscular_time_constant` and `initial_force` are `fixed`: they
//! describe the hand and its start.
//!
//! # Sources of the start values
//! * `target_view` 0.016 m: the paper's easy view, 1.6 cm of cords seen
//!   (Rodrigues, Gillies and Charters).
//! * `force_limit` 52 N: the top of the paper's range of blade forces, 20 to
//!   52 N.
//! * `force_rate_limit` 10 N/s: about the slope of the paper's load curve,
//!   which rises to ~50 N within ~5 to 11 s (Fig. 7; the laryngoscopy unit's
//!   built-in curve reaches its peak at 11 s).
//! * `neuromuscular_time_constant` 0.1 s: the neuromuscular lag of
//!   human-operator models (McRuer and Jex 1967, "A review of
//!   quasi-linear pilot models", IEEE Trans. Human Factors in Electronics
//!   HFE-8: ≈ 0.1 s).
//! * `proportional_gain` 800 N/m and `integral_gain` 1200 N/(m·s): a design
//!   rule on the tongue's measured plant gain, not a fit. At the coupled
//!   operating point (scripts/couple.py: the calibrated patient,
//!   Mooney-Rivlin at 4e6 dyn/cm², view near its 1.6 cm target) the view
//!   grows by k = 6.1e-4 m per newton (`larynx simulate --case easy
//!   --patient calibrated --stiffness 4e6 --stiffness-unit dyn-per-cm2
//!   --peak-force 52 --dt 0.5`: 1.346 cm at 43.0 N, 1.643 cm at 47.9 N).
//!   The rule: a proportional loop gain k·Kp = 0.5 (a shortfall asks at once
//!   for half the force that would close it: no overshoot from P alone,
//!   robust to a factor 2 in k), and a closed-loop integral time constant
//!   (1 + k·Kp)/(k·Ki) = 2 s, so that the view settles well within the
//!   paper's 11-s manoeuvre once the rate-limited force has risen. Kp =
//!   0.5/k = 820 and Ki = 1.5/(2 s · k) = 1230, rounded down to 800 and
//!   1200. (The first start values, 500 and 250, were chosen without the
//!   plant: an integral time constant of 12 s, the easy view still 2 mm
//!   short after 20 s.)
//! * `initial_force` 0 N: the blade at rest on the tongue, as the paper's
//!   load curve starts.
//! * the input `view` 0 m: a start value only (the tongue unit's output
//!   overrides it in a coupled run).

use crate::controller::Parameters;
use crate::fmi2::generic::description::{self, interface_fingerprint as fingerprint};
pub use crate::fmi2::generic::description::{Causality, Initial, Variability, VariableType};
pub use crate::fmi2::generic::BaseType;
use crate::model::{declare_settings, Declaration, Kind, OutputDeclaration, Value};
use std::fmt::Write as _;

/// The input `view`.
pub const VIEW: Declaration = Declaration::unbounded_real(
    "view",
    1,
    "m",
    Some("cm"),
    0.0,
    "View of the vocal cords, m: connect the tongue unit's output view (Laryngoscopy.fmu). \
     Held over each communication step. Every finite value is accepted",
);

/// The output `blade_force`.
pub const BLADE_FORCE: OutputDeclaration = OutputDeclaration::real(
    "blade_force",
    100,
    "N",
    None,
    Some(0.0),
    "Hand force on the blade, N, in [0, force_limit]: the rate-limited first-order \
     neuromuscular lag of force_demand. Connect it to the tongue unit's input blade_force \
     (with use_builtin_load_curve = false there)",
);

/// The output `force_demand`.
pub const FORCE_DEMAND: OutputDeclaration = OutputDeclaration::real(
    "force_demand",
    101,
    "N",
    None,
    Some(0.0),
    "Saturated PI demand u = clamp(proportional_gain * view_error + I, 0, force_limit), N",
);

/// The output `view_error`.
pub const VIEW_ERROR: OutputDeclaration = OutputDeclaration::real(
    "view_error",
    102,
    "m",
    Some("cm"),
    None,
    "View error e = target_view - view, m (positive: the view is too short)",
);

/// The output `at_force_limit`.
pub const AT_FORCE_LIMIT: OutputDeclaration = OutputDeclaration::discrete(
    "at_force_limit",
    103,
    Kind::Boolean,
    None,
    "The demand is at force_limit (the unclamped demand proportional_gain * view_error + I \
     is at or above it; the integrator is then frozen while view_error > 0)",
);

declare_settings! {
    /// The parameters of the unit (the law's [`Parameters`], with the FMU's
    /// declarations).
    pub struct ControllerSettings {
        /// Target view, m.
        target_view: f64 => TARGET_VIEW = Declaration::real(
            "target_view",
            200,
            "m",
            Some("cm"),
            0.016,
            (-0.05, 0.05),
            (false, false),
            "Target view of the vocal cords, m (start: 1.6 cm, the paper's easy view, Rodrigues \
             et al.); tunable",
        ),
        /// Proportional gain, N/m.
        proportional_gain: f64 => PROPORTIONAL_GAIN = Declaration::real(
            "proportional_gain",
            201,
            "N/m",
            None,
            800.0,
            (0.0, 1.0e6),
            (false, false),
            "Proportional gain Kp of the PI demand, N/m (start 800: loop gain 0.5 on the tongue's \
             plant gain of 6.1e-4 m/N at the coupled operating point, 8 N per cm of missing \
             view); tunable",
        ),
        /// Integral gain, N/(m·s).
        integral_gain: f64 => INTEGRAL_GAIN = Declaration::real(
            "integral_gain",
            202,
            "N/(m.s)",
            None,
            1200.0,
            (0.0, 1.0e6),
            (false, false),
            "Integral gain Ki of the PI demand, dI/dt = Ki * view_error, N/(m.s), with \
             anti-windup by conditional integration (start 1200: a 2-s closed-loop integral \
             time constant on the tongue's plant gain of 6.1e-4 m/N, 12 N/s per cm of missing \
             view); tunable",
        ),
        /// Force limit, N.
        force_limit: f64 => FORCE_LIMIT = Declaration::real(
            "force_limit",
            203,
            "N",
            None,
            52.0,
            (0.0, 1000.0),
            (false, false),
            "Largest hand force, N, in [0, 1000] (0: the hand does not push) (start 52: the top of the paper's 20 to 52 N range, \
             Rodrigues et al.)",
        ),
        /// Rate limit of the force, N/s.
        force_rate_limit: f64 => FORCE_RATE_LIMIT = Declaration::real(
            "force_rate_limit",
            204,
            "N/s",
            None,
            10.0,
            (0.0, 1.0e4),
            (false, false),
            "Largest rate of change of the hand force, |dF/dt|, N/s, in [0, 1e4] (0: the force \
             stays at initial_force) (start 10: about the \
             paper's load curve, which rises to ~50 N within ~5 to 11 s, Rodrigues et al. \
             Fig. 7)",
        ),
        /// Neuromuscular time constant, s.
        neuromuscular_time_constant: f64 => NEUROMUSCULAR_TIME_CONSTANT = Declaration::real(
            "neuromuscular_time_constant",
            205,
            "s",
            None,
            0.1,
            (0.0, 10.0),
            (false, false),
            "Time constant tau of the neuromuscular lag tau dF/dt = u - F, s (start 0.1: the \
             neuromuscular lag of human-operator models, McRuer and Jex 1967); 0: the force \
             follows the demand at the rate limit",
        ),
        /// Initial force, N.
        initial_force: f64 => INITIAL_FORCE = Declaration::real(
            "initial_force",
            206,
            "N",
            None,
            0.0,
            (0.0, 1000.0),
            (false, false),
            "Hand force and integrator at the start, N; must be <= force_limit (checked at \
             fmi2ExitInitializationMode) (start 0: the blade at rest, as the paper's load \
             curve starts)",
        ),
    }
}

impl ControllerSettings {
    /// The law's parameters.
    pub fn parameters(&self) -> Parameters {
        Parameters {
            target_view: self.target_view,
            proportional_gain: self.proportional_gain,
            integral_gain: self.integral_gain,
            force_limit: self.force_limit,
            force_rate_limit: self.force_rate_limit,
            neuromuscular_time_constant: self.neuromuscular_time_constant,
            initial_force: self.initial_force,
        }
    }
}

/// Every variable of the unit; the discriminant is its value reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum VariableId {
    /// Input `view`, m.
    View = VIEW.value_reference,
    /// Output `blade_force`, N.
    BladeForce = BLADE_FORCE.value_reference,
    /// Output `force_demand`, N.
    ForceDemand = FORCE_DEMAND.value_reference,
    /// Output `view_error`, m.
    ViewError = VIEW_ERROR.value_reference,
    /// Output `at_force_limit`.
    AtForceLimit = AT_FORCE_LIMIT.value_reference,
    /// Parameter `target_view`, m.
    TargetView = ControllerSettings::TARGET_VIEW.value_reference,
    /// Parameter `proportional_gain`, N/m.
    ProportionalGain = ControllerSettings::PROPORTIONAL_GAIN.value_reference,
    /// Parameter `integral_gain`, N/(m·s).
    IntegralGain = ControllerSettings::INTEGRAL_GAIN.value_reference,
    /// Parameter `force_limit`, N.
    ForceLimit = ControllerSettings::FORCE_LIMIT.value_reference,
    /// Parameter `force_rate_limit`, N/s.
    ForceRateLimit = ControllerSettings::FORCE_RATE_LIMIT.value_reference,
    /// Parameter `neuromuscular_time_constant`, s.
    NeuromuscularTimeConstant = ControllerSettings::NEUROMUSCULAR_TIME_CONSTANT.value_reference,
    /// Parameter `initial_force`, N.
    InitialForce = ControllerSettings::INITIAL_FORCE.value_reference,
}

/// One ScalarVariable of the unit: its identity and its generic row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Identity; the discriminant is the value reference.
    pub id: VariableId,
    /// The row of `modelDescription.xml`.
    pub row: description::Variable,
}

impl std::ops::Deref for Variable {
    type Target = description::Variable;
    fn deref(&self) -> &description::Variable {
        &self.row
    }
}

const fn checked(id: VariableId, row: description::Variable) -> Variable {
    assert!(
        id as u32 == row.value_reference,
        "the VariableId is the declaration's"
    );
    Variable { id, row }
}

const fn parameter(id: VariableId, d: Declaration, variability: Variability) -> Variable {
    checked(
        id,
        description::Variable::of_declaration(
            &d,
            Causality::Parameter,
            variability,
            Some(Initial::Exact),
        ),
    )
}

const fn output(id: VariableId, d: OutputDeclaration) -> Variable {
    checked(id, description::Variable::of_output(&d))
}

/// Every variable, sorted by value reference (= `<ModelVariables>` order).
pub const VARIABLES: &[Variable] = &[
    checked(
        VariableId::View,
        description::Variable::of_declaration(
            &VIEW,
            Causality::Input,
            Variability::Continuous,
            None,
        ),
    ),
    output(VariableId::BladeForce, BLADE_FORCE),
    output(VariableId::ForceDemand, FORCE_DEMAND),
    output(VariableId::ViewError, VIEW_ERROR),
    output(VariableId::AtForceLimit, AT_FORCE_LIMIT),
    parameter(
        VariableId::TargetView,
        ControllerSettings::TARGET_VIEW,
        Variability::Tunable,
    ),
    parameter(
        VariableId::ProportionalGain,
        ControllerSettings::PROPORTIONAL_GAIN,
        Variability::Tunable,
    ),
    parameter(
        VariableId::IntegralGain,
        ControllerSettings::INTEGRAL_GAIN,
        Variability::Tunable,
    ),
    parameter(
        VariableId::ForceLimit,
        ControllerSettings::FORCE_LIMIT,
        Variability::Fixed,
    ),
    parameter(
        VariableId::ForceRateLimit,
        ControllerSettings::FORCE_RATE_LIMIT,
        Variability::Fixed,
    ),
    parameter(
        VariableId::NeuromuscularTimeConstant,
        ControllerSettings::NEUROMUSCULAR_TIME_CONSTANT,
        Variability::Fixed,
    ),
    parameter(
        VariableId::InitialForce,
        ControllerSettings::INITIAL_FORCE,
        Variability::Fixed,
    ),
];

/// The declarations of the input and the parameters.
pub fn declarations() -> impl Iterator<Item = &'static Declaration> {
    std::iter::once(&VIEW).chain(ControllerSettings::DECLARATIONS.iter())
}

/// The variable named `name`.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}

/// The variable that `fmi2Get<base>`/`fmi2Set<base>` address with value
/// reference `vr` (none for another base type).
pub fn by_value_reference(base: BaseType, vr: u32) -> Option<&'static Variable> {
    VARIABLES
        .iter()
        .find(|v| v.value_reference == vr && v.base_type() == base)
}

/// The generic rows, in `<ModelVariables>` order.
pub fn rows() -> Vec<description::Variable> {
    VARIABLES.iter().map(|v| v.row).collect()
}

/// [`description::interface_fingerprint`] of the table.
pub fn interface_fingerprint() -> u64 {
    fingerprint(VARIABLES.iter().map(|v| &v.row), &[])
}

/// The variables as a Markdown table (for the FMU's documentation).
pub fn markdown_table() -> String {
    let cell = |s: &str| s.replace('|', "\\|");
    let opt = |v: Option<Value>| v.map(|x| x.to_string()).unwrap_or_default();
    let mut out = String::from(
        "| Name | VR | Type | Causality | Variability | Initial | Start | Unit | Display unit | Min | Max | Description |\n\
         |---|---:|---|---|---|---|---:|---|---|---:|---:|---|\n",
    );
    for v in VARIABLES {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            v.name,
            v.value_reference,
            v.kind.as_str(),
            v.causality.as_str(),
            v.variability.as_str(),
            v.initial.map(Initial::as_str).unwrap_or(""),
            opt(v.start),
            v.unit.unwrap_or(""),
            v.display_unit.unwrap_or(""),
            opt(v.min),
            opt(v.max),
            cell(v.description),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_sorted_and_lookups_round_trip() {
        for w in VARIABLES.windows(2) {
            assert!(w[0].value_reference < w[1].value_reference);
        }
        for v in VARIABLES {
            assert_eq!(by_name(v.name), Some(v));
            assert_eq!(
                by_value_reference(v.base_type(), v.value_reference),
                Some(v)
            );
        }
        assert!(by_value_reference(BaseType::Real, 103).is_none());
        assert!(by_value_reference(BaseType::Boolean, 103).is_some());
        assert_eq!(
            ControllerSettings::default().parameters(),
            Parameters {
                target_view: 0.016,
                proportional_gain: 800.0,
                integral_gain: 1200.0,
                force_limit: 52.0,
                force_rate_limit: 10.0,
                neuromuscular_time_constant: 0.1,
                initial_force: 0.0,
            }
        );
        let md = markdown_table();
        for v in VARIABLES {
            assert!(md.contains(&format!("| `{}` | {} |", v.name, v.value_reference)));
        }
    }
}
