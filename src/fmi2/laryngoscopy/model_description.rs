//! The generator of the FMU's `modelDescription.xml` (FMI 2.0), from the
//! variable table of [`crate::fmi2::variables`] and the constants of this
//! module: serde structs serialised by `quick_xml::se`, never hand-written
//! XML.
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

use crate::fmi2::variables::{
    Causality, Value, Variable, VariableId, VariableType, MATERIAL_ITEMS, MATERIAL_TYPE,
    MATERIAL_TYPE_DESCRIPTION, VARIABLES,
};
use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;
use serde::Serialize;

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
pub const GUID: &str = "{fb923bab-78cd-4073-bf07-1758e39f66f1}";

/// [`crate::fmi2::variables::interface_fingerprint`] of the variable table
/// that [`GUID`] was issued for.
pub const GUID_INTERFACE_FINGERPRINT: u64 = 0xb090_9621_b23c_5b3b;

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

/// The capability flags of the interfaces, set in one place. The C layer
/// must honour every flag that is `true`; each is covered by its tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capabilities {
    /// `needsExecutionTool` (both): the FMU needs no external tool.
    pub needs_execution_tool: bool,
    /// `canBeInstantiatedOnlyOncePerProcess` (both): false, as the FMU has
    /// no global mutable state.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canNotUseMemoryManagementFunctions` (both): the FMU allocates with
    /// Rust's allocator, never with the importer's callbacks.
    pub can_not_use_memory_management_functions: bool,
    /// `canGetAndSetFMUstate` (both): `fmi2GetFMUstate`, `fmi2SetFMUstate`,
    /// `fmi2FreeFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate` (both): `fmi2SerializedFMUstateSize`,
    /// `fmi2SerializeFMUstate`, `fmi2DeSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative` of `<CoSimulation>`:
    /// `fmi2GetDirectionalDerivative` of the outputs with respect to the
    /// input, from the FE tangent.
    pub provides_directional_derivative: bool,
    /// `providesDirectionalDerivative` of `<ModelExchange>`: false, as Model
    /// Exchange would also need the derivatives of the state derivatives
    /// with respect to the states, which are not implemented (the
    /// outputs-by-input product still works in Model Exchange).
    pub me_provides_directional_derivative: bool,
    /// `canHandleVariableCommunicationStepSize` (Co-Simulation only).
    pub can_handle_variable_communication_step_size: bool,
}

/// The capability flags of this FMU.
pub const CAPABILITIES: Capabilities = Capabilities {
    needs_execution_tool: false,
    can_be_instantiated_only_once_per_process: false,
    can_not_use_memory_management_functions: true,
    can_get_and_set_fmu_state: true,
    can_serialize_fmu_state: true,
    provides_directional_derivative: true,
    me_provides_directional_derivative: false,
    can_handle_variable_communication_step_size: true,
};

/// The SI base-unit exponents (and factor, offset) of a unit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaseUnit {
    /// Exponent of kg.
    pub kg: i32,
    /// Exponent of m.
    pub m: i32,
    /// Exponent of s.
    pub s: i32,
    /// Exponent of rad.
    pub rad: i32,
}

impl BaseUnit {
    /// All exponents zero (a dimensionless unit).
    pub const DIMENSIONLESS: BaseUnit = BaseUnit {
        kg: 0,
        m: 0,
        s: 0,
        rad: 0,
    };
}

/// A display unit of a [`UnitDefinition`]: display value = `factor` × value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisplayUnit {
    /// Name (unique within its unit).
    pub name: &'static str,
    /// Factor from the unit to the display unit.
    pub factor: f64,
}

/// A `<Unit>` of `<UnitDefinitions>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitDefinition {
    /// Name, as used in the variables' `unit` attribute.
    pub name: &'static str,
    /// SI base-unit exponents.
    pub base: BaseUnit,
    /// Display units.
    pub display_units: &'static [DisplayUnit],
}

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
        },
        display_units: &[DisplayUnit {
            name: "cm",
            factor: 100.0,
        }],
    },
    UnitDefinition {
        name: "Pa/s",
        base: BaseUnit {
            kg: 1,
            m: -1,
            s: -3,
            rad: 0,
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
        },
        display_units: &[],
    },
];

pub use crate::fmi2::generic::logging::{LogCategory, LOG_CATEGORIES};

/// The `<DefaultExperiment>`: start, stop and step of the standard case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    /// Start time, s.
    pub start_time: f64,
    /// Stop time, s.
    pub stop_time: f64,
    /// Communication step, s.
    pub step_size: f64,
}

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

// ---------------------------------------------------------------------------
// The XML document as serde structs (field order = attribute and element
// order of the FMI 2.0 schema; attributes first).

#[derive(Serialize)]
struct FmiModelDescription {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@license")]
    license: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    variable_naming_convention: &'static str,
    #[serde(rename = "@numberOfEventIndicators")]
    number_of_event_indicators: u32,
    #[serde(rename = "ModelExchange", skip_serializing_if = "Option::is_none")]
    model_exchange: Option<ModelExchangeXml>,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulationXml,
    #[serde(rename = "UnitDefinitions")]
    unit_definitions: UnitDefinitionsXml,
    #[serde(rename = "TypeDefinitions")]
    type_definitions: TypeDefinitionsXml,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategoriesXml,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefaultExperimentXml,
    #[serde(rename = "ModelVariables")]
    model_variables: ModelVariablesXml,
    #[serde(rename = "ModelStructure")]
    model_structure: ModelStructureXml,
}

#[derive(Serialize)]
struct ModelExchangeXml {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    provides_directional_derivative: bool,
}

#[derive(Serialize)]
struct CoSimulationXml {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    can_handle_variable_communication_step_size: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    can_not_use_memory_management_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    provides_directional_derivative: bool,
}

#[derive(Serialize)]
struct UnitDefinitionsXml {
    #[serde(rename = "Unit")]
    units: Vec<UnitXml>,
}

#[derive(Serialize)]
struct UnitXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit")]
    base_unit: BaseUnitXml,
    #[serde(rename = "DisplayUnit")]
    display_units: Vec<DisplayUnitXml>,
}

/// Zero exponents are left out (the schema's default is 0).
#[derive(Serialize)]
struct BaseUnitXml {
    #[serde(rename = "@kg", skip_serializing_if = "Option::is_none")]
    kg: Option<i32>,
    #[serde(rename = "@m", skip_serializing_if = "Option::is_none")]
    m: Option<i32>,
    #[serde(rename = "@s", skip_serializing_if = "Option::is_none")]
    s: Option<i32>,
    #[serde(rename = "@rad", skip_serializing_if = "Option::is_none")]
    rad: Option<i32>,
}

#[derive(Serialize)]
struct DisplayUnitXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@factor")]
    factor: f64,
}

#[derive(Serialize)]
struct TypeDefinitionsXml {
    #[serde(rename = "SimpleType")]
    simple_types: Vec<SimpleTypeXml>,
}

#[derive(Serialize)]
struct SimpleTypeXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "Enumeration")]
    enumeration: EnumerationTypeXml,
}

#[derive(Serialize)]
struct EnumerationTypeXml {
    #[serde(rename = "Item")]
    items: Vec<ItemXml>,
}

#[derive(Serialize)]
struct ItemXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@value")]
    value: i32,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct LogCategoriesXml {
    #[serde(rename = "Category")]
    categories: Vec<CategoryXml>,
}

#[derive(Serialize)]
struct CategoryXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct DefaultExperimentXml {
    #[serde(rename = "@startTime")]
    start_time: f64,
    #[serde(rename = "@stopTime")]
    stop_time: f64,
    #[serde(rename = "@stepSize")]
    step_size: f64,
}

#[derive(Serialize)]
struct ModelVariablesXml {
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarVariableXml>,
}

#[derive(Serialize)]
struct ScalarVariableXml {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
    #[serde(rename = "$value")]
    value: TypeXml,
}

/// The type element of a ScalarVariable; the variant name is the tag.
#[derive(Serialize)]
enum TypeXml {
    Real(RealXml),
    Integer(IntegerXml),
    Boolean(BooleanXml),
    String(StringXml),
    Enumeration(EnumerationXml),
}

#[derive(Serialize)]
struct RealXml {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none")]
    display_unit: Option<&'static str>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<f64>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<f64>,
    #[serde(rename = "@nominal", skip_serializing_if = "Option::is_none")]
    nominal: Option<f64>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<f64>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<usize>,
}

#[derive(Serialize)]
struct IntegerXml {
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<i32>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<i32>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<i32>,
}

#[derive(Serialize)]
struct BooleanXml {
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<bool>,
}

#[derive(Serialize)]
struct StringXml {
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<&'static str>,
}

#[derive(Serialize)]
struct EnumerationXml {
    #[serde(rename = "@declaredType")]
    declared_type: &'static str,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<i32>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<i32>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<i32>,
}

#[derive(Serialize)]
struct ModelStructureXml {
    #[serde(rename = "Outputs", skip_serializing_if = "Option::is_none")]
    outputs: Option<UnknownsXml>,
    #[serde(rename = "Derivatives", skip_serializing_if = "Option::is_none")]
    derivatives: Option<UnknownsXml>,
    #[serde(rename = "InitialUnknowns", skip_serializing_if = "Option::is_none")]
    initial_unknowns: Option<UnknownsXml>,
}

#[derive(Serialize)]
struct UnknownsXml {
    #[serde(rename = "Unknown")]
    unknowns: Vec<UnknownXml>,
}

#[derive(Serialize)]
struct UnknownXml {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
    #[serde(rename = "@dependenciesKind", skip_serializing_if = "Option::is_none")]
    dependencies_kind: Option<String>,
}

// ---------------------------------------------------------------------------
// From the table to the structs.

fn nonzero(e: i32) -> Option<i32> {
    (e != 0).then_some(e)
}

fn real(v: Option<Value>) -> Option<f64> {
    match v {
        Some(Value::Real(x)) => Some(x),
        None => None,
        Some(other) => panic!("a Real variable with the value {other:?}"),
    }
}

fn integer(v: Option<Value>) -> Option<i32> {
    match v {
        Some(Value::Integer(i)) => Some(i),
        None => None,
        Some(other) => panic!("an Integer variable with the value {other:?}"),
    }
}

fn type_element(v: &Variable) -> TypeXml {
    match v.kind {
        VariableType::Real => TypeXml::Real(RealXml {
            unit: v.unit,
            display_unit: v.display_unit,
            min: real(v.min),
            max: real(v.max),
            nominal: v.nominal,
            start: real(v.start),
            derivative: v.derivative_of(),
        }),
        VariableType::Integer => TypeXml::Integer(IntegerXml {
            min: integer(v.min),
            max: integer(v.max),
            start: integer(v.start),
        }),
        VariableType::Boolean => TypeXml::Boolean(BooleanXml {
            start: match v.start {
                Some(Value::Boolean(b)) => Some(b),
                None => None,
                Some(_) => panic!("Boolean variable {} with a non-Boolean start", v.name),
            },
        }),
        VariableType::String => TypeXml::String(StringXml {
            start: match v.start {
                Some(Value::String(s)) => Some(s),
                None => None,
                Some(_) => panic!("String variable {} with a non-String start", v.name),
            },
        }),
        VariableType::Enumeration { declared_type } => TypeXml::Enumeration(EnumerationXml {
            declared_type,
            min: integer(v.min),
            max: integer(v.max),
            start: integer(v.start),
        }),
    }
}

fn scalar_variable(v: &Variable) -> ScalarVariableXml {
    ScalarVariableXml {
        name: v.name,
        value_reference: v.value_reference(),
        description: v.description,
        causality: v.causality.as_str(),
        variability: v.variability.as_str(),
        initial: v.initial.map(|i| i.as_str()),
        value: type_element(v),
    }
}

/// A space-separated list of 1-based indices.
fn index_list(vars: &[&Variable]) -> String {
    vars.iter()
        .map(|v| v.index().to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

fn model_structure() -> ModelStructureXml {
    let knowns: Vec<&Variable> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Input || v.id == VariableId::ContinuousState)
        .collect();
    let deps = index_list(&knowns);
    let kinds = vec!["dependent"; knowns.len()].join(" ");
    let outputs: Vec<UnknownXml> = VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .map(|v| UnknownXml {
            index: v.index(),
            dependencies: Some(deps.clone()),
            dependencies_kind: Some(kinds.clone()),
        })
        .collect();
    let derivatives: Vec<UnknownXml> = VARIABLES
        .iter()
        .filter(|v| v.id == VariableId::StateDerivative)
        .map(|v| UnknownXml {
            index: v.index(),
            dependencies: None,
            dependencies_kind: None,
        })
        .collect();
    let initial_unknowns: Vec<UnknownXml> = VARIABLES
        .iter()
        .filter(|v| is_initial_unknown(v))
        .map(|v| UnknownXml {
            index: v.index(),
            dependencies: None,
            dependencies_kind: None,
        })
        .collect();
    let nonempty = |u: Vec<UnknownXml>| (!u.is_empty()).then_some(UnknownsXml { unknowns: u });
    ModelStructureXml {
        outputs: nonempty(outputs),
        derivatives: nonempty(derivatives),
        initial_unknowns: nonempty(initial_unknowns),
    }
}

/// Whether `v` belongs to `<InitialUnknowns>` (FMI 2.0, section 2.2.8): an
/// output with `initial` = `approx` or `calculated` (an output without an
/// `initial` attribute defaults to `calculated`), a `calculatedParameter`,
/// or a continuous state or state derivative with `initial` = `approx` or
/// `calculated` (the derivatives; the states are `exact`).
pub fn is_initial_unknown(v: &Variable) -> bool {
    use crate::fmi2::variables::Initial;
    match v.causality {
        Causality::Output => !matches!(v.initial, Some(Initial::Exact)),
        Causality::CalculatedParameter => true,
        _ if v.id.is_family() => !matches!(v.initial, Some(Initial::Exact)),
        _ => false,
    }
}

fn document(guid: &str) -> FmiModelDescription {
    let c = CAPABILITIES;
    FmiModelDescription {
        fmi_version: "2.0",
        model_name: MODEL_IDENTIFIER,
        guid: guid.to_string(),
        description: MODEL_DESCRIPTION,
        version: env!("CARGO_PKG_VERSION"),
        license: env!("CARGO_PKG_LICENSE"),
        generation_tool: generation_tool(),
        variable_naming_convention: "flat",
        number_of_event_indicators: 0,
        model_exchange: SUPPORTS_MODEL_EXCHANGE.then_some(ModelExchangeXml {
            model_identifier: MODEL_IDENTIFIER,
            needs_execution_tool: c.needs_execution_tool,
            can_be_instantiated_only_once_per_process: c.can_be_instantiated_only_once_per_process,
            can_not_use_memory_management_functions: c.can_not_use_memory_management_functions,
            can_get_and_set_fmu_state: c.can_get_and_set_fmu_state,
            can_serialize_fmu_state: c.can_serialize_fmu_state,
            provides_directional_derivative: c.me_provides_directional_derivative,
        }),
        co_simulation: CoSimulationXml {
            model_identifier: MODEL_IDENTIFIER,
            needs_execution_tool: c.needs_execution_tool,
            can_handle_variable_communication_step_size: c
                .can_handle_variable_communication_step_size,
            can_be_instantiated_only_once_per_process: c.can_be_instantiated_only_once_per_process,
            can_not_use_memory_management_functions: c.can_not_use_memory_management_functions,
            can_get_and_set_fmu_state: c.can_get_and_set_fmu_state,
            can_serialize_fmu_state: c.can_serialize_fmu_state,
            provides_directional_derivative: c.provides_directional_derivative,
        },
        unit_definitions: UnitDefinitionsXml {
            units: UNITS
                .iter()
                .map(|u| UnitXml {
                    name: u.name,
                    base_unit: BaseUnitXml {
                        kg: nonzero(u.base.kg),
                        m: nonzero(u.base.m),
                        s: nonzero(u.base.s),
                        rad: nonzero(u.base.rad),
                    },
                    display_units: u
                        .display_units
                        .iter()
                        .map(|d| DisplayUnitXml {
                            name: d.name,
                            factor: d.factor,
                        })
                        .collect(),
                })
                .collect(),
        },
        type_definitions: TypeDefinitionsXml {
            simple_types: vec![SimpleTypeXml {
                name: MATERIAL_TYPE,
                description: MATERIAL_TYPE_DESCRIPTION,
                enumeration: EnumerationTypeXml {
                    items: MATERIAL_ITEMS
                        .iter()
                        .map(|i| ItemXml {
                            name: i.name,
                            value: i.value,
                            description: i.description,
                        })
                        .collect(),
                },
            }],
        },
        log_categories: LogCategoriesXml {
            categories: LOG_CATEGORIES
                .iter()
                .map(|c| CategoryXml {
                    name: c.name,
                    description: c.description,
                })
                .collect(),
        },
        default_experiment: DefaultExperimentXml {
            start_time: DEFAULT_EXPERIMENT.start_time,
            stop_time: DEFAULT_EXPERIMENT.stop_time,
            step_size: DEFAULT_EXPERIMENT.step_size,
        },
        model_variables: ModelVariablesXml {
            variables: VARIABLES.iter().map(scalar_variable).collect(),
        },
        model_structure: model_structure(),
    }
}

/// The complete FMI 2.0 `modelDescription.xml` with the given GUID (the
/// FMU's is [`GUID`]): UTF-8, an XML declaration, two-space indentation and
/// a final newline. Deterministic (no generation date), so that the
/// checked-in copy can be compared byte for byte.
pub fn model_description_xml(guid: &str) -> String {
    let mut buffer = Vec::new();
    let mut writer = Writer::new_with_indent(&mut buffer, b' ', 2);
    writer
        .write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .expect("writing to a Vec cannot fail");
    writer
        .write_serializable("fmiModelDescription", &document(guid))
        .expect("the model description is serialisable");
    buffer.push(b'\n');
    String::from_utf8(buffer).expect("quick-xml writes UTF-8")
}
