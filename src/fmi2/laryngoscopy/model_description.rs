//! The laryngoscopy unit's model description: the constants of this module
//! and the variable table of [`crate::fmi2::variables`], put together as a
//! [`UnitDescription`] ([`unit_description`]) and written by the generic
//! generator [`crate::fmi2::generic::description::model_description_xml`]
//! ([`model_description_xml`]).
//!
//! Everything the C layer must agree with is a constant here: [`GUID`]
//! (checked by `fmi2Instantiate`), [`MODEL_IDENTIFIER`] (the name of the
//! shared library), [`CAPABILITIES`] (the flags of `<CoSimulation>` and
//! `<ModelExchange>`, set in one place), [`LOG_CATEGORIES`] (honoured by
//! `fmi2SetDebugLogging`), [`UNITS`] and [`DEFAULT_EXPERIMENT`].
//!
//! # ModelStructure (FMI 2.0, section 2.2.8)
//! * `<Outputs>`: one `<Unknown>` per variable with causality `output`, in
//!   ScalarVariable-index order. Every output is computed by the
//!   finite-element solution at the communication point, which depends on
//!   the blade load, so each lists the input `blade_force` as its dependency
//!   (`dependenciesKind="dependent"`: nonlinear). This includes the discrete
//!   outputs (`newton_iterations`, `converged`, `view_beyond_cords`), which
//!   are results of the same solve. Declaring a direct dependency is the
//!   conservative choice: a master may treat it as a possible algebraic
//!   loop, but never misses one.
//!   In Model Exchange the outputs also depend on the continuous states
//!   (the equilibrium is solved at the current states), so the states are
//!   listed too, also `dependent`.
//! * `<Derivatives>`: one `<Unknown>` per state derivative (`der(q[z].c)`,
//!   see [`crate::model::exchange`]), in index order, without a
//!   `dependencies` attribute: each depends on all the states and the input
//!   through the finite-element equilibrium.
//! * `<InitialUnknowns>`: exactly the set the standard requires, in index
//!   order: the outputs with `initial` = `approx` or `calculated` (here all of
//!   them), the `calculatedParameter`s (none), and the continuous states and
//!   state derivatives with `initial` = `approx` or `calculated` (the
//!   derivatives; the states are `exact`). No `dependencies` attribute:
//!   each depends on all the knowns of Initialization Mode (the input, the
//!   states' start values and every parameter), as the FE solution does.

use crate::fmi2::generic::description::{self, DependencyKind, ModelStructure, NamingConvention};
pub use crate::fmi2::generic::description::{
    BaseUnit, Capabilities, DefaultExperiment, DisplayUnit, UnitDefinition, UnitDescription,
};
use crate::fmi2::variables::{rows, Causality, Variable, VariableId, TYPE_DEFINITIONS, VARIABLES};

/// The GUID of the model description, checked by `fmi2Instantiate` and
/// written into serialised FMU states.
///
/// **Change it (to a new random UUID, in braces) whenever the variable
/// table changes in a way an importer can see**: a variable added, removed
/// or renamed, a value reference, type, causality, variability or start
/// value changed, or the enumeration items changed; then update
/// [`GUID_INTERFACE_FINGERPRINT`] and regenerate `modelDescription.xml`
/// (`LARYNX_BLESS=1 cargo test --test model_description`). The test fails
/// until both are done.
pub const GUID: &str = "{229d4123-dfc8-4b48-8ddd-4870d3f702e4}";

/// [`crate::fmi2::variables::interface_fingerprint`] of the variable table
/// that [`GUID`] was issued for.
pub const GUID_INTERFACE_FINGERPRINT: u64 = 0xb9ea_499b_dc02_7e02;

/// Whether `<ModelExchange>` is declared: true, Model Exchange is
/// implemented in the same FMU (see [`crate::model::exchange`]).
pub const SUPPORTS_MODEL_EXCHANGE: bool = true;

/// [`GUID`], as a function.
pub fn guid() -> &'static str {
    GUID
}

/// `modelName`, and the `modelIdentifier` of both interfaces: the shared
/// library is `binaries/linux64/Laryngoscopy.so` and the C functions carry no
/// prefix.
pub const MODEL_IDENTIFIER: &str = "Laryngoscopy";

/// The `description` of the model.
pub const MODEL_DESCRIPTION: &str = "Finite-element model of the tongue during rigid \
laryngoscopy (Rodrigues, Gillies and Charters): a nearly incompressible tongue compressed by \
a hinged rigid blade, with the view of the vocal cords as output";

/// The capability flags of this FMU, set in one place. The C layer must
/// honour every flag that is `true`; each is covered by its tests.
pub const CAPABILITIES: Capabilities = Capabilities {
    // The FMU needs no external tool.
    needs_execution_tool: false,
    // The FMU has no global mutable state.
    can_be_instantiated_only_once_per_process: false,
    // The FMU allocates with Rust's allocator, never with the importer's
    // callbacks.
    can_not_use_memory_management_functions: true,
    can_get_and_set_fmu_state: true,
    can_serialize_fmu_state: true,
    // Co-Simulation: the outputs with respect to the input, from the FE
    // tangent.
    provides_directional_derivative: true,
    // Model Exchange would also need the derivatives of the state
    // derivatives with respect to the states, which are not implemented (the
    // outputs-by-input product still works in Model Exchange).
    me_provides_directional_derivative: false,
    can_handle_variable_communication_step_size: true,
};

/// Every unit the variables use, with their display units.
pub const UNITS: &[UnitDefinition] = &[
    UnitDefinition {
        name: "1",
        base: BaseUnit::DIMENSIONLESS,
        display_units: &[],
    },
    UnitDefinition {
        name: "N",
        base: BaseUnit {
            kg: 1,
            m: 1,
            s: -2,
            rad: 0,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "N/m",
        base: BaseUnit {
            kg: 1,
            m: 0,
            s: -2,
            rad: 0,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "Pa",
        base: BaseUnit {
            kg: 1,
            m: -1,
            s: -2,
            rad: 0,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[
            // 1 Pa = 10 dyn/cm² (1 dyn = 1e-5 N, 1 cm² = 1e-4 m²).
            DisplayUnit {
                name: "dyn/cm2",
                factor: 10.0,
            },
            DisplayUnit {
                name: "kPa",
                factor: 0.001,
            },
        ],
    },
    UnitDefinition {
        name: "m",
        base: BaseUnit {
            kg: 0,
            m: 1,
            s: 0,
            rad: 0,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[DisplayUnit {
            name: "cm",
            factor: 100.0,
        }],
    },
    UnitDefinition {
        name: "m/s",
        base: BaseUnit {
            kg: 0,
            m: 1,
            s: -1,
            rad: 0,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "Pa/s",
        base: BaseUnit {
            kg: 1,
            m: -1,
            s: -3,
            rad: 0,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "rad",
        base: BaseUnit {
            kg: 0,
            m: 0,
            s: 0,
            rad: 1,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[DisplayUnit {
            name: "deg",
            factor: 57.29577951308232,
        }],
    },
    UnitDefinition {
        name: "s",
        base: BaseUnit {
            kg: 0,
            m: 0,
            s: 1,
            rad: 0,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
];

pub use crate::fmi2::generic::logging::{LogCategory, LOG_CATEGORIES};

/// The paper's 17-s manoeuvre (peak at 11 s), in 1-s communication steps.
pub const DEFAULT_EXPERIMENT: DefaultExperiment = DefaultExperiment {
    start_time: 0.0,
    stop_time: crate::model::loading::DURATION,
    step_size: 1.0,
};

/// The `generationTool` attribute: `laryngoscopy <crate version>`.
pub fn generation_tool() -> String {
    format!("{} {}", env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
}

/// Whether `v` belongs to `<InitialUnknowns>`
/// ([`description::is_initial_unknown`], the continuous states and their
/// derivatives being the two families).
pub fn is_initial_unknown(v: &Variable) -> bool {
    description::is_initial_unknown(v, v.id.is_family())
}

/// The `<ModelStructure>` of `variables` (module documentation): the
/// standard one, where every output depends, `dependent`, on the input and
/// the continuous states.
fn model_structure(variables: &[description::Variable]) -> ModelStructure {
    let knowns: Vec<(u32, DependencyKind)> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Input || v.id == VariableId::ContinuousState)
        .map(|v| (v.value_reference(), DependencyKind::Dependent))
        .collect();
    ModelStructure::standard(variables, |_| Some(knowns.clone()))
}

/// The model description of the unit with the given GUID (the FMU's is
/// [`GUID`]).
pub fn unit_description(guid: &str) -> UnitDescription {
    let variables = rows();
    UnitDescription {
        model_name: MODEL_IDENTIFIER,
        model_identifier: MODEL_IDENTIFIER,
        guid: guid.to_string(),
        description: MODEL_DESCRIPTION,
        version: env!("CARGO_PKG_VERSION"),
        license: env!("CARGO_PKG_LICENSE"),
        generation_tool: generation_tool(),
        naming_convention: NamingConvention::Flat,
        number_of_event_indicators: 0,
        co_simulation: true,
        model_exchange: SUPPORTS_MODEL_EXCHANGE,
        capabilities: CAPABILITIES,
        units: UNITS,
        type_definitions: TYPE_DEFINITIONS,
        log_categories: LOG_CATEGORIES,
        default_experiment: Some(DEFAULT_EXPERIMENT),
        model_structure: model_structure(&variables),
        variables,
    }
}

/// The complete FMI 2.0 `modelDescription.xml` with the given GUID (the
/// FMU's is [`GUID`]): [`unit_description`] written by
/// [`description::model_description_xml`] (UTF-8, an XML declaration,
/// two-space indentation and a final newline; deterministic, so that the
/// checked-in copy can be compared byte for byte).
pub fn model_description_xml(guid: &str) -> String {
    description::model_description_xml(&unit_description(guid))
}
