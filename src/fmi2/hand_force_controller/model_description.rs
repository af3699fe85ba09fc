//! The `HandForceController` unit's model description: its constants and
//! the variable table of [`super::variables`], put together as a
//! [`UnitDescription`] ([`unit_description`]) and written by the generic
//! generator ([`model_description_xml`]); the checked-in copy is
//! `modelDescription/HandForceController.xml`.
//!
//! # ModelStructure
//! * `<Outputs>`: `force_demand`, `view_error` and `at_force_limit` are
//!   functions of the input `view` at the same instant (direct
//!   feedthrough), so each lists `view` (`dependent`). `blade_force` is the
//!   state of the rate-limited lag: at a communication point it does not
//!   depend on the input set there (only on the views held over earlier
//!   steps), so it lists no dependency (`dependencies=""`). That is what
//!   lets a master close the loop tongue `view` → controller `view`,
//!   controller `blade_force` → tongue `blade_force` without an algebraic
//!   loop (the tongue's outputs depend on its `blade_force` directly).
//! * `<InitialUnknowns>`: the four outputs (`initial="calculated"`), each
//!   depending on all knowns.

use super::variables::{rows, VariableId};
use crate::fmi2::generic::description::{
    self, BaseUnit, Capabilities, DefaultExperiment, DependencyKind, DisplayUnit, ModelStructure,
    NamingConvention, UnitDefinition, UnitDescription,
};
use crate::fmi2::generic::logging::LOG_CATEGORIES;

/// The GUID of the unit's model description, checked by `fmi2Instantiate`
/// and written into its serialised FMU states. Change it (a new random
/// UUID in braces) whenever the variable table changes in a way an
/// importer can see, then update [`GUID_INTERFACE_FINGERPRINT`] and
/// regenerate `modelDescription/HandForceController.xml`
/// (`LARYNX_BLESS=1 cargo test --test model_description`).
pub const GUID: &str = "{998a465d-577a-4c26-aa09-3706cfddd99c}";

/// [`super::variables::interface_fingerprint`] of the table [`GUID`] was
/// issued for.
pub const GUID_INTERFACE_FINGERPRINT: u64 = 0x9c01_6e59_af93_77c9;

/// `modelName` and the `modelIdentifier` of `<CoSimulation>`: the archive's
/// library is `binaries/linux64/HandForceController.so`.
pub const MODEL_IDENTIFIER: &str = "HandForceController";

/// The `description` of the model.
pub const MODEL_DESCRIPTION: &str = "The anaesthetist's hand during laryngoscopy: a PI \
controller on the view of the vocal cords (with anti-windup) whose demand drives the blade \
force through a rate-limited first-order neuromuscular lag; couple it with Laryngoscopy.fmu \
(view in, blade_force out)";

/// The capability flags (Co-Simulation only).
pub const CAPABILITIES: Capabilities = Capabilities {
    needs_execution_tool: false,
    can_be_instantiated_only_once_per_process: false,
    can_not_use_memory_management_functions: true,
    can_get_and_set_fmu_state: true,
    can_serialize_fmu_state: true,
    provides_directional_derivative: false,
    me_provides_directional_derivative: false,
    can_handle_variable_communication_step_size: true,
};

/// Every unit the variables use.
pub const UNITS: &[UnitDefinition] = &[
    UnitDefinition {
        name: "N",
        base: BaseUnit {
            kg: 1,
            m: 1,
            s: -2,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "N/(m.s)",
        base: BaseUnit {
            kg: 1,
            s: -3,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "N/m",
        base: BaseUnit {
            kg: 1,
            s: -2,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "N/s",
        base: BaseUnit {
            kg: 1,
            m: 1,
            s: -3,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
    UnitDefinition {
        name: "m",
        base: BaseUnit {
            m: 1,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[DisplayUnit {
            name: "cm",
            factor: 100.0,
        }],
    },
    UnitDefinition {
        name: "s",
        base: BaseUnit {
            s: 1,
            ..BaseUnit::DIMENSIONLESS
        },
        display_units: &[],
    },
];

/// 20 s in steps of 0.1 s: longer than the paper's 17-s manoeuvre, so the
/// loop settles.
pub const DEFAULT_EXPERIMENT: DefaultExperiment = DefaultExperiment {
    start_time: 0.0,
    stop_time: 20.0,
    step_size: 0.1,
};

/// The `<ModelStructure>` (module documentation).
fn model_structure(variables: &[description::Variable]) -> ModelStructure {
    let view = VariableId::View as u32;
    ModelStructure::standard(variables, |v| {
        if v.value_reference == VariableId::BladeForce as u32 {
            Some(Vec::new())
        } else {
            Some(vec![(view, DependencyKind::Dependent)])
        }
    })
}

/// The model description with the given GUID (the FMU's is [`GUID`]).
pub fn unit_description(guid: &str) -> UnitDescription {
    let variables = rows();
    UnitDescription {
        model_name: MODEL_IDENTIFIER,
        model_identifier: MODEL_IDENTIFIER,
        guid: guid.to_string(),
        description: MODEL_DESCRIPTION,
        version: env!("CARGO_PKG_VERSION"),
        license: env!("CARGO_PKG_LICENSE"),
        generation_tool: crate::fmi2::model_description::generation_tool(),
        naming_convention: NamingConvention::Flat,
        number_of_event_indicators: 0,
        co_simulation: true,
        model_exchange: false,
        capabilities: CAPABILITIES,
        units: UNITS,
        type_definitions: &[],
        log_categories: LOG_CATEGORIES,
        default_experiment: Some(DEFAULT_EXPERIMENT),
        model_structure: model_structure(&variables),
        variables,
    }
}

/// The complete `modelDescription.xml` with the given GUID (the FMU's is
/// [`GUID`]).
pub fn model_description_xml(guid: &str) -> String {
    description::model_description_xml(&unit_description(guid))
}
