//! The model description of a unit, as data, and the one generator of its
//! FMI 2.0 `modelDescription.xml`: serde structs serialised by
//! `quick_xml::se`, never hand-written XML.
//!
//! A unit describes itself by a [`UnitDescription`]: its names, GUID,
//! capability flags ([`Capabilities`]), unit definitions
//! ([`UnitDefinition`]), enumeration types ([`EnumerationType`]), log
//! categories, default experiment, its variables ([`Variable`], one row per
//! ScalarVariable, keyed by value reference and name) and its
//! `<ModelStructure>` ([`ModelStructure`]). [`model_description_xml`] writes
//! it. Nothing here knows any unit: a new unit supplies only data.
//!
//! # Indices and value references
//! The rows are written in the order given, so the 1-based position of a row
//! in [`UnitDescription::variables`] is its ScalarVariable index. Everything
//! that points at a variable ([`Variable::derivative`], the [`Unknown`]s and
//! their dependencies) names it by value reference; the generator turns
//! value references into indices. The value references of a description
//! must therefore be unique (no aliases), which the generator checks.

use crate::fmi2::generic::logging::LogCategory;
use crate::fmi2::generic::BaseType;
pub use crate::model::Value;
use crate::model::{Declaration, Kind, OutputDeclaration};
use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;
use serde::Serialize;
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;

/// The type element of a ScalarVariable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VariableType {
    /// `<Real>`.
    Real,
    /// `<Integer>`.
    Integer,
    /// `<Boolean>`.
    Boolean,
    /// `<String>`.
    String,
    /// `<Enumeration declaredType=...>`: the name of an
    /// [`EnumerationType`] of [`UnitDescription::type_definitions`].
    Enumeration {
        /// Name of the enumeration type.
        declared_type: &'static str,
    },
}

impl VariableType {
    /// The element name in `modelDescription.xml`.
    pub const fn as_str(self) -> &'static str {
        match self {
            VariableType::Real => "Real",
            VariableType::Integer => "Integer",
            VariableType::Boolean => "Boolean",
            VariableType::String => "String",
            VariableType::Enumeration { .. } => "Enumeration",
        }
    }

    /// The type element of a declared [`Kind`].
    pub const fn of_kind(kind: Kind) -> VariableType {
        match kind {
            Kind::Real => VariableType::Real,
            Kind::Integer => VariableType::Integer,
            Kind::Boolean => VariableType::Boolean,
            Kind::String => VariableType::String,
            Kind::Enumeration(declared_type) => VariableType::Enumeration { declared_type },
        }
    }

    /// The API family the variable is accessed through.
    pub const fn base_type(self) -> BaseType {
        match self {
            VariableType::Real => BaseType::Real,
            VariableType::Integer | VariableType::Enumeration { .. } => BaseType::Integer,
            VariableType::Boolean => BaseType::Boolean,
            VariableType::String => BaseType::String,
        }
    }
}

/// FMI 2.0 causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Causality {
    /// Independent parameter, set by the importer before initialisation.
    Parameter,
    /// Parameter computed by the FMU from other parameters.
    CalculatedParameter,
    /// Input, set by the importer.
    Input,
    /// Output, computed by the FMU.
    Output,
    /// Local variable (exposed for inspection only).
    Local,
    /// The independent variable (time).
    Independent,
}

impl Causality {
    /// The attribute value in `modelDescription.xml`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

/// FMI 2.0 variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialisation.
    Fixed,
    /// Changes only at events (ME) or communication points (CS) when set by
    /// the importer.
    Tunable,
    /// Changes only at events (ME) or communication points (CS).
    Discrete,
    /// May change at any time (Real only).
    Continuous,
}

impl Variability {
    /// The attribute value in `modelDescription.xml`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI 2.0 `initial` attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Initial {
    /// Initialised with the start value.
    Exact,
    /// The start value is a guess of an iteration.
    Approx,
    /// Computed from other variables during initialisation (no start value).
    Calculated,
}

impl Initial {
    /// The attribute value in `modelDescription.xml`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// One ScalarVariable of `modelDescription.xml`, keyed by its value
/// reference and name. The generator writes what is given: the FMI 2.0
/// combinations (an input has a `start` and no `initial`, an output
/// `initial="calculated"` and no `start`, ...) are the unit's to respect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Value reference (unique within the description).
    pub value_reference: u32,
    /// Name (unique within the description).
    pub name: &'static str,
    /// Type element.
    pub kind: VariableType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// The `initial` attribute; `None` leaves it out (required for inputs).
    pub initial: Option<Initial>,
    /// Start value, of the variable's type (an Enumeration's is an
    /// [`Value::Integer`]).
    pub start: Option<Value>,
    /// Unit (Real only), a [`UnitDefinition::name`].
    pub unit: Option<&'static str>,
    /// Display unit (Real only), a [`DisplayUnit`] of [`Variable::unit`].
    pub display_unit: Option<&'static str>,
    /// Lower bound (Real, Integer and Enumeration only).
    pub min: Option<Value>,
    /// Upper bound (Real, Integer and Enumeration only).
    pub max: Option<Value>,
    /// Nominal value (Real only).
    pub nominal: Option<f64>,
    /// Description.
    pub description: &'static str,
    /// For a state derivative, the value reference of its continuous state
    /// (written as the `derivative` attribute, the state's index).
    pub derivative: Option<u32>,
}

impl Variable {
    /// A row with the given identity, type, causality, variability and
    /// description, and every optional attribute left out (set them with the
    /// `with_*` methods).
    pub const fn new(
        value_reference: u32,
        name: &'static str,
        kind: VariableType,
        causality: Causality,
        variability: Variability,
        description: &'static str,
    ) -> Variable {
        Variable {
            value_reference,
            name,
            kind,
            causality,
            variability,
            initial: None,
            start: None,
            unit: None,
            display_unit: None,
            min: None,
            max: None,
            nominal: None,
            description,
            derivative: None,
        }
    }

    /// With an `initial` attribute.
    pub const fn with_initial(mut self, initial: Initial) -> Variable {
        self.initial = Some(initial);
        self
    }

    /// With a start value.
    pub const fn with_start(mut self, start: Value) -> Variable {
        self.start = Some(start);
        self
    }

    /// With a unit (and no display unit).
    pub const fn with_unit(mut self, unit: &'static str) -> Variable {
        self.unit = Some(unit);
        self
    }

    /// With a display unit.
    pub const fn with_display_unit(mut self, display_unit: &'static str) -> Variable {
        self.display_unit = Some(display_unit);
        self
    }

    /// With bounds (`None` leaves a bound out).
    pub const fn with_range(mut self, min: Option<Value>, max: Option<Value>) -> Variable {
        self.min = min;
        self.max = max;
        self
    }

    /// With a nominal value.
    pub const fn with_nominal(mut self, nominal: f64) -> Variable {
        self.nominal = Some(nominal);
        self
    }

    /// As the derivative of the continuous state with value reference
    /// `state`.
    pub const fn with_derivative_of(mut self, state: u32) -> Variable {
        self.derivative = Some(state);
        self
    }

    /// The API family the variable is accessed through.
    pub const fn base_type(&self) -> BaseType {
        self.kind.base_type()
    }

    /// The row of a parameter's or an input's one declaration: its name,
    /// value reference, type, unit, display unit, start, declared bounds
    /// and description, with the given causality, variability and
    /// `initial`.
    pub const fn of_declaration(
        d: &Declaration,
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
    ) -> Variable {
        Variable {
            value_reference: d.value_reference,
            name: d.name,
            kind: VariableType::of_kind(d.kind),
            causality,
            variability,
            initial,
            start: Some(d.start),
            unit: d.unit,
            display_unit: d.display_unit,
            min: d.xml_min(),
            max: d.xml_max(),
            nominal: None,
            description: d.description,
            derivative: None,
        }
    }

    /// The row of an output's declaration: `initial="calculated"`, no
    /// start; a Real is continuous, the others discrete.
    pub const fn of_output(d: &OutputDeclaration) -> Variable {
        Variable {
            value_reference: d.value_reference,
            name: d.name,
            kind: VariableType::of_kind(d.kind),
            causality: Causality::Output,
            variability: match d.kind {
                Kind::Real => Variability::Continuous,
                _ => Variability::Discrete,
            },
            initial: Some(Initial::Calculated),
            start: None,
            unit: d.unit,
            display_unit: d.display_unit,
            min: d.min,
            max: None,
            nominal: None,
            description: d.description,
            derivative: None,
        }
    }
}

/// Whether `v` belongs to `<InitialUnknowns>` (FMI 2.0, section 2.2.8): an
/// output with `initial` = `approx` or `calculated` (an output without an
/// `initial` attribute defaults to `calculated`), a `calculatedParameter`,
/// or — when `state_or_derivative`, i.e. `v` is a continuous state or a state
/// derivative — one with `initial` = `approx` or `calculated`.
pub fn is_initial_unknown(v: &Variable, state_or_derivative: bool) -> bool {
    match v.causality {
        Causality::Output => !matches!(v.initial, Some(Initial::Exact)),
        Causality::CalculatedParameter => true,
        _ if state_or_derivative => !matches!(v.initial, Some(Initial::Exact)),
        _ => false,
    }
}

/// The SI base-unit exponents, factor and offset of a unit (value in SI =
/// `factor` × value + `offset`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseUnit {
    /// Exponent of kg.
    pub kg: i32,
    /// Exponent of m.
    pub m: i32,
    /// Exponent of s.
    pub s: i32,
    /// Exponent of A.
    pub a: i32,
    /// Exponent of K.
    pub k: i32,
    /// Exponent of mol.
    pub mol: i32,
    /// Exponent of cd.
    pub cd: i32,
    /// Exponent of rad.
    pub rad: i32,
    /// Factor (1 is left out of the XML).
    pub factor: f64,
    /// Offset (0 is left out of the XML).
    pub offset: f64,
}

impl BaseUnit {
    /// All exponents zero, factor 1, offset 0 (a dimensionless unit); the
    /// base of struct-update literals (`BaseUnit { m: 1,
    /// ..BaseUnit::DIMENSIONLESS }`).
    pub const DIMENSIONLESS: BaseUnit = BaseUnit {
        kg: 0,
        m: 0,
        s: 0,
        a: 0,
        k: 0,
        mol: 0,
        cd: 0,
        rad: 0,
        factor: 1.0,
        offset: 0.0,
    };
}

impl Default for BaseUnit {
    fn default() -> Self {
        BaseUnit::DIMENSIONLESS
    }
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

/// One `<Item>` of an enumeration type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnumerationItem {
    /// Item name.
    pub name: &'static str,
    /// Item value (unique in the enumeration).
    pub value: i32,
    /// Description.
    pub description: &'static str,
}

/// A `<SimpleType>` of `<TypeDefinitions>` with an `<Enumeration>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnumerationType {
    /// Name, as in [`VariableType::Enumeration`]'s `declared_type`.
    pub name: &'static str,
    /// Description.
    pub description: &'static str,
    /// The items.
    pub items: &'static [EnumerationItem],
}

/// The capability flags of the interfaces. The C layer must honour every
/// flag that is `true`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capabilities {
    /// `needsExecutionTool` (both).
    pub needs_execution_tool: bool,
    /// `canBeInstantiatedOnlyOncePerProcess` (both).
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canNotUseMemoryManagementFunctions` (both).
    pub can_not_use_memory_management_functions: bool,
    /// `canGetAndSetFMUstate` (both): `fmi2GetFMUstate`, `fmi2SetFMUstate`,
    /// `fmi2FreeFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate` (both): `fmi2SerializedFMUstateSize`,
    /// `fmi2SerializeFMUstate`, `fmi2DeSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative` of `<CoSimulation>`.
    pub provides_directional_derivative: bool,
    /// `providesDirectionalDerivative` of `<ModelExchange>`.
    pub me_provides_directional_derivative: bool,
    /// `canHandleVariableCommunicationStepSize` (Co-Simulation only).
    pub can_handle_variable_communication_step_size: bool,
}

/// The `<DefaultExperiment>`: start, stop and step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    /// Start time, s.
    pub start_time: f64,
    /// Stop time, s.
    pub stop_time: f64,
    /// Communication step, s.
    pub step_size: f64,
}

/// FMI 2.0 `dependenciesKind` of one dependency of an [`Unknown`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DependencyKind {
    /// Nonlinear (or unknown) dependency.
    Dependent,
    /// Linear with a constant factor.
    Constant,
    /// Linear with a factor fixed after initialisation.
    Fixed,
    /// Linear with a factor that changes only when tunable parameters do.
    Tunable,
    /// Linear with a factor that changes only at events.
    Discrete,
}

impl DependencyKind {
    /// The word in `dependenciesKind`.
    pub const fn as_str(self) -> &'static str {
        match self {
            DependencyKind::Dependent => "dependent",
            DependencyKind::Constant => "constant",
            DependencyKind::Fixed => "fixed",
            DependencyKind::Tunable => "tunable",
            DependencyKind::Discrete => "discrete",
        }
    }
}

/// One `<Unknown>` of `<ModelStructure>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknown {
    /// The value reference of the unknown.
    pub value_reference: u32,
    /// The knowns it depends on, by value reference, each with its kind;
    /// `None` leaves `dependencies` out (it depends on all knowns).
    pub dependencies: Option<Vec<(u32, DependencyKind)>>,
}

/// The `<ModelStructure>`; an empty list is left out.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ModelStructure {
    /// `<Outputs>`: every output, in index order.
    pub outputs: Vec<Unknown>,
    /// `<Derivatives>`: every state derivative, in index order.
    pub derivatives: Vec<Unknown>,
    /// `<InitialUnknowns>`, in index order.
    pub initial_unknowns: Vec<Unknown>,
}

impl ModelStructure {
    /// The structure FMI 2.0 prescribes for `variables` (section 2.2.8), in
    /// their order: an `<Outputs>` entry per output, with the dependencies
    /// `output_dependencies` gives it; a `<Derivatives>` entry per variable
    /// with a [`Variable::derivative`] and an `<InitialUnknowns>` entry per
    /// [`is_initial_unknown`] variable (its continuous states being those the
    /// derivatives name), both without `dependencies` (all knowns).
    pub fn standard(
        variables: &[Variable],
        output_dependencies: impl Fn(&Variable) -> Option<Vec<(u32, DependencyKind)>>,
    ) -> ModelStructure {
        let states: HashSet<u32> = variables.iter().filter_map(|v| v.derivative).collect();
        let all_knowns = |v: &Variable| Unknown {
            value_reference: v.value_reference,
            dependencies: None,
        };
        ModelStructure {
            outputs: variables
                .iter()
                .filter(|v| v.causality == Causality::Output)
                .map(|v| Unknown {
                    value_reference: v.value_reference,
                    dependencies: output_dependencies(v),
                })
                .collect(),
            derivatives: variables
                .iter()
                .filter(|v| v.derivative.is_some())
                .map(all_knowns)
                .collect(),
            initial_unknowns: variables
                .iter()
                .filter(|v| {
                    let state_or_derivative =
                        v.derivative.is_some() || states.contains(&v.value_reference);
                    is_initial_unknown(v, state_or_derivative)
                })
                .map(all_knowns)
                .collect(),
        }
    }
}

/// The `variableNamingConvention`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NamingConvention {
    /// `flat`.
    Flat,
    /// `structured`.
    Structured,
}

impl NamingConvention {
    /// The attribute value.
    pub const fn as_str(self) -> &'static str {
        match self {
            NamingConvention::Flat => "flat",
            NamingConvention::Structured => "structured",
        }
    }
}

/// Everything `modelDescription.xml` says of one unit.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitDescription {
    /// `modelName`.
    pub model_name: &'static str,
    /// `modelIdentifier` of both interfaces (the shared library's name).
    pub model_identifier: &'static str,
    /// `guid`, checked by `fmi2Instantiate`.
    pub guid: String,
    /// `description`.
    pub description: &'static str,
    /// `version`.
    pub version: &'static str,
    /// `license`.
    pub license: &'static str,
    /// `generationTool`.
    pub generation_tool: String,
    /// `variableNamingConvention`.
    pub naming_convention: NamingConvention,
    /// `numberOfEventIndicators`.
    pub number_of_event_indicators: u32,
    /// Whether `<CoSimulation>` is declared.
    pub co_simulation: bool,
    /// Whether `<ModelExchange>` is declared.
    pub model_exchange: bool,
    /// The flags of both interfaces.
    pub capabilities: Capabilities,
    /// `<UnitDefinitions>` (left out when empty).
    pub units: &'static [UnitDefinition],
    /// `<TypeDefinitions>`: the enumeration types (left out when empty).
    pub type_definitions: &'static [EnumerationType],
    /// `<LogCategories>` (left out when empty).
    pub log_categories: &'static [LogCategory],
    /// `<DefaultExperiment>`.
    pub default_experiment: Option<DefaultExperiment>,
    /// `<ModelVariables>`, in index order.
    pub variables: Vec<Variable>,
    /// `<ModelStructure>`.
    pub model_structure: ModelStructure,
}

impl UnitDescription {
    /// The 1-based ScalarVariable index of the variable with value reference
    /// `vr`.
    pub fn index_of(&self, vr: u32) -> Option<usize> {
        self.variables
            .iter()
            .position(|v| v.value_reference == vr)
            .map(|i| i + 1)
    }

    /// [`interface_fingerprint`] of this description.
    pub fn interface_fingerprint(&self) -> u64 {
        interface_fingerprint(&self.variables, self.type_definitions)
    }
}

/// A 64-bit FNV-1a fingerprint of what an importer sees of a variable
/// table: per variable the name, value reference, type (and declared type),
/// causality, variability and start value, and the items of the
/// enumeration types. A unit's GUID must change whenever this changes.
pub fn interface_fingerprint<'a>(
    variables: impl IntoIterator<Item = &'a Variable>,
    types: &[EnumerationType],
) -> u64 {
    let mut text = String::new();
    for v in variables {
        let declared = match v.kind {
            VariableType::Enumeration { declared_type } => declared_type,
            _ => "",
        };
        let start = v.start.map(|s| s.to_string()).unwrap_or_default();
        let _ = writeln!(
            text,
            "{} {} {} {} {} {} {:?}",
            v.value_reference,
            v.name,
            v.kind.as_str(),
            declared,
            v.causality.as_str(),
            v.variability.as_str(),
            start
        );
    }
    for t in types {
        for item in t.items {
            let _ = writeln!(text, "{} {} {}", t.name, item.name, item.value);
        }
    }
    text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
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
    #[serde(rename = "CoSimulation", skip_serializing_if = "Option::is_none")]
    co_simulation: Option<CoSimulationXml>,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none")]
    unit_definitions: Option<UnitDefinitionsXml>,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none")]
    type_definitions: Option<TypeDefinitionsXml>,
    #[serde(rename = "LogCategories", skip_serializing_if = "Option::is_none")]
    log_categories: Option<LogCategoriesXml>,
    #[serde(rename = "DefaultExperiment", skip_serializing_if = "Option::is_none")]
    default_experiment: Option<DefaultExperimentXml>,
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

/// Zero exponents, factor 1 and offset 0 are left out (the schema's
/// defaults).
#[derive(Serialize)]
struct BaseUnitXml {
    #[serde(rename = "@kg", skip_serializing_if = "Option::is_none")]
    kg: Option<i32>,
    #[serde(rename = "@m", skip_serializing_if = "Option::is_none")]
    m: Option<i32>,
    #[serde(rename = "@s", skip_serializing_if = "Option::is_none")]
    s: Option<i32>,
    #[serde(rename = "@A", skip_serializing_if = "Option::is_none")]
    a: Option<i32>,
    #[serde(rename = "@K", skip_serializing_if = "Option::is_none")]
    k: Option<i32>,
    #[serde(rename = "@mol", skip_serializing_if = "Option::is_none")]
    mol: Option<i32>,
    #[serde(rename = "@cd", skip_serializing_if = "Option::is_none")]
    cd: Option<i32>,
    #[serde(rename = "@rad", skip_serializing_if = "Option::is_none")]
    rad: Option<i32>,
    #[serde(rename = "@factor", skip_serializing_if = "Option::is_none")]
    factor: Option<f64>,
    #[serde(rename = "@offset", skip_serializing_if = "Option::is_none")]
    offset: Option<f64>,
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
// From the description to the structs.

fn nonzero(e: i32) -> Option<i32> {
    (e != 0).then_some(e)
}

fn real(name: &str, v: Option<Value>) -> Option<f64> {
    match v {
        Some(Value::Real(x)) => Some(x),
        None => None,
        Some(other) => panic!("Real variable {name} with the value {other:?}"),
    }
}

fn integer(name: &str, v: Option<Value>) -> Option<i32> {
    match v {
        Some(Value::Integer(i)) => Some(i),
        None => None,
        Some(other) => panic!("Integer variable {name} with the value {other:?}"),
    }
}

/// Value reference → 1-based ScalarVariable index.
struct Indices(HashMap<u32, usize>);

impl Indices {
    fn new(variables: &[Variable]) -> Indices {
        let mut map = HashMap::with_capacity(variables.len());
        for (i, v) in variables.iter().enumerate() {
            let previous = map.insert(v.value_reference, i + 1);
            assert!(
                previous.is_none(),
                "value reference {} is not unique ({})",
                v.value_reference,
                v.name
            );
        }
        Indices(map)
    }

    fn of(&self, vr: u32) -> usize {
        *self
            .0
            .get(&vr)
            .unwrap_or_else(|| panic!("no variable has the value reference {vr}"))
    }
}

fn type_element(v: &Variable, indices: &Indices) -> TypeXml {
    let name = v.name;
    match v.kind {
        VariableType::Real => TypeXml::Real(RealXml {
            unit: v.unit,
            display_unit: v.display_unit,
            min: real(name, v.min),
            max: real(name, v.max),
            nominal: v.nominal,
            start: real(name, v.start),
            derivative: v.derivative.map(|s| indices.of(s)),
        }),
        VariableType::Integer => TypeXml::Integer(IntegerXml {
            min: integer(name, v.min),
            max: integer(name, v.max),
            start: integer(name, v.start),
        }),
        VariableType::Boolean => TypeXml::Boolean(BooleanXml {
            start: match v.start {
                Some(Value::Boolean(b)) => Some(b),
                None => None,
                Some(_) => panic!("Boolean variable {name} with a non-Boolean start"),
            },
        }),
        VariableType::String => TypeXml::String(StringXml {
            start: match v.start {
                Some(Value::String(s)) => Some(s),
                None => None,
                Some(_) => panic!("String variable {name} with a non-String start"),
            },
        }),
        VariableType::Enumeration { declared_type } => TypeXml::Enumeration(EnumerationXml {
            declared_type,
            min: integer(name, v.min),
            max: integer(name, v.max),
            start: integer(name, v.start),
        }),
    }
}

fn scalar_variable(v: &Variable, indices: &Indices) -> ScalarVariableXml {
    ScalarVariableXml {
        name: v.name,
        value_reference: v.value_reference,
        description: v.description,
        causality: v.causality.as_str(),
        variability: v.variability.as_str(),
        initial: v.initial.map(Initial::as_str),
        value: type_element(v, indices),
    }
}

fn unknowns(list: &[Unknown], indices: &Indices) -> Option<UnknownsXml> {
    let join = |words: Vec<String>| words.join(" ");
    (!list.is_empty()).then(|| UnknownsXml {
        unknowns: list
            .iter()
            .map(|u| UnknownXml {
                index: indices.of(u.value_reference),
                dependencies: u.dependencies.as_ref().map(|d| {
                    join(
                        d.iter()
                            .map(|(vr, _)| indices.of(*vr).to_string())
                            .collect(),
                    )
                }),
                dependencies_kind: u
                    .dependencies
                    .as_ref()
                    .map(|d| join(d.iter().map(|(_, k)| k.as_str().to_string()).collect())),
            })
            .collect(),
    })
}

fn document(d: &UnitDescription) -> FmiModelDescription {
    let c = d.capabilities;
    let indices = Indices::new(&d.variables);
    let nonempty = |empty: bool| !empty;
    FmiModelDescription {
        fmi_version: "2.0",
        model_name: d.model_name,
        guid: d.guid.clone(),
        description: d.description,
        version: d.version,
        license: d.license,
        generation_tool: d.generation_tool.clone(),
        variable_naming_convention: d.naming_convention.as_str(),
        number_of_event_indicators: d.number_of_event_indicators,
        model_exchange: d.model_exchange.then_some(ModelExchangeXml {
            model_identifier: d.model_identifier,
            needs_execution_tool: c.needs_execution_tool,
            can_be_instantiated_only_once_per_process: c.can_be_instantiated_only_once_per_process,
            can_not_use_memory_management_functions: c.can_not_use_memory_management_functions,
            can_get_and_set_fmu_state: c.can_get_and_set_fmu_state,
            can_serialize_fmu_state: c.can_serialize_fmu_state,
            provides_directional_derivative: c.me_provides_directional_derivative,
        }),
        co_simulation: d.co_simulation.then_some(CoSimulationXml {
            model_identifier: d.model_identifier,
            needs_execution_tool: c.needs_execution_tool,
            can_handle_variable_communication_step_size: c
                .can_handle_variable_communication_step_size,
            can_be_instantiated_only_once_per_process: c.can_be_instantiated_only_once_per_process,
            can_not_use_memory_management_functions: c.can_not_use_memory_management_functions,
            can_get_and_set_fmu_state: c.can_get_and_set_fmu_state,
            can_serialize_fmu_state: c.can_serialize_fmu_state,
            provides_directional_derivative: c.provides_directional_derivative,
        }),
        unit_definitions: nonempty(d.units.is_empty()).then(|| UnitDefinitionsXml {
            units: d
                .units
                .iter()
                .map(|u| UnitXml {
                    name: u.name,
                    base_unit: BaseUnitXml {
                        kg: nonzero(u.base.kg),
                        m: nonzero(u.base.m),
                        s: nonzero(u.base.s),
                        a: nonzero(u.base.a),
                        k: nonzero(u.base.k),
                        mol: nonzero(u.base.mol),
                        cd: nonzero(u.base.cd),
                        rad: nonzero(u.base.rad),
                        factor: (u.base.factor != 1.0).then_some(u.base.factor),
                        offset: (u.base.offset != 0.0).then_some(u.base.offset),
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
        }),
        type_definitions: nonempty(d.type_definitions.is_empty()).then(|| TypeDefinitionsXml {
            simple_types: d
                .type_definitions
                .iter()
                .map(|t| SimpleTypeXml {
                    name: t.name,
                    description: t.description,
                    enumeration: EnumerationTypeXml {
                        items: t
                            .items
                            .iter()
                            .map(|i| ItemXml {
                                name: i.name,
                                value: i.value,
                                description: i.description,
                            })
                            .collect(),
                    },
                })
                .collect(),
        }),
        log_categories: nonempty(d.log_categories.is_empty()).then(|| LogCategoriesXml {
            categories: d
                .log_categories
                .iter()
                .map(|c| CategoryXml {
                    name: c.name,
                    description: c.description,
                })
                .collect(),
        }),
        default_experiment: d.default_experiment.map(|e| DefaultExperimentXml {
            start_time: e.start_time,
            stop_time: e.stop_time,
            step_size: e.step_size,
        }),
        model_variables: ModelVariablesXml {
            variables: d
                .variables
                .iter()
                .map(|v| scalar_variable(v, &indices))
                .collect(),
        },
        model_structure: ModelStructureXml {
            outputs: unknowns(&d.model_structure.outputs, &indices),
            derivatives: unknowns(&d.model_structure.derivatives, &indices),
            initial_unknowns: unknowns(&d.model_structure.initial_unknowns, &indices),
        },
    }
}

/// The complete FMI 2.0 `modelDescription.xml` of `d`: UTF-8, an XML
/// declaration, two-space indentation and a final newline. Deterministic
/// (no generation date), so that a checked-in copy can be compared byte for
/// byte.
///
/// # Panics
/// On a description that cannot be written: a value reference used twice, a
/// derivative or an unknown naming a value reference that is no variable, a
/// start or bound of another type than its variable.
pub fn model_description_xml(d: &UnitDescription) -> String {
    let mut buffer = Vec::new();
    let mut writer = Writer::new_with_indent(&mut buffer, b' ', 2);
    writer
        .write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .expect("writing to a Vec cannot fail");
    writer
        .write_serializable("fmiModelDescription", &document(d))
        .expect("the model description is serialisable");
    buffer.push(b'\n');
    String::from_utf8(buffer).expect("quick-xml writes UTF-8")
}

#[cfg(test)]
mod tests {
    use super::*;
    use quick_xml::events::{BytesStart, Event};
    use quick_xml::{Reader, XmlVersion};

    const CAPABILITIES: Capabilities = Capabilities {
        needs_execution_tool: false,
        can_be_instantiated_only_once_per_process: false,
        can_not_use_memory_management_functions: true,
        can_get_and_set_fmu_state: false,
        can_serialize_fmu_state: false,
        provides_directional_derivative: false,
        me_provides_directional_derivative: false,
        can_handle_variable_communication_step_size: true,
    };

    /// A made-up unit: a gain with an input, an output and a parameter,
    /// nothing but data.
    const VARIABLES: &[Variable] = &[
        Variable::new(
            1,
            "u",
            VariableType::Real,
            Causality::Input,
            Variability::Continuous,
            "Input",
        )
        .with_start(Value::Real(0.0))
        .with_unit("m"),
        Variable::new(
            2,
            "y",
            VariableType::Real,
            Causality::Output,
            Variability::Continuous,
            "Output",
        )
        .with_initial(Initial::Calculated)
        .with_unit("N"),
        Variable::new(
            3,
            "k",
            VariableType::Real,
            Causality::Parameter,
            Variability::Fixed,
            "Gain",
        )
        .with_initial(Initial::Exact)
        .with_start(Value::Real(2.0))
        .with_range(Some(Value::Real(0.0)), None),
    ];

    const UNITS: &[UnitDefinition] = &[
        UnitDefinition {
            name: "m",
            base: BaseUnit {
                m: 1,
                ..BaseUnit::DIMENSIONLESS
            },
            display_units: &[],
        },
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
    ];

    fn tiny() -> UnitDescription {
        UnitDescription {
            model_name: "Tiny",
            model_identifier: "Tiny",
            guid: "{00000000-0000-4000-8000-000000000001}".to_string(),
            description: "A gain",
            version: "0.1",
            license: "MIT",
            generation_tool: "test".to_string(),
            naming_convention: NamingConvention::Flat,
            number_of_event_indicators: 0,
            co_simulation: true,
            model_exchange: false,
            capabilities: CAPABILITIES,
            units: UNITS,
            type_definitions: &[],
            log_categories: &[],
            default_experiment: Some(DefaultExperiment {
                start_time: 0.0,
                stop_time: 1.0,
                step_size: 0.1,
            }),
            variables: VARIABLES.to_vec(),
            model_structure: ModelStructure::standard(VARIABLES, |_| {
                Some(vec![(1, DependencyKind::Dependent)])
            }),
        }
    }

    fn attr(e: &BytesStart, name: &str) -> Option<String> {
        e.attributes()
            .map(|a| a.expect("well-formed attribute"))
            .find(|a| a.key.as_ref() == name)
            .map(|a| {
                a.normalized_value(XmlVersion::Explicit1_0)
                    .expect("a well-formed value")
                    .into_owned()
            })
    }

    #[test]
    fn a_second_unit_needs_only_data() {
        let d = tiny();
        let xml = model_description_xml(&d);
        let mut reader = Reader::from_str(&xml);
        let mut stack: Vec<String> = Vec::new();
        let mut variables = Vec::new();
        let mut outputs = Vec::new();
        let mut initial_unknowns = Vec::new();
        let mut co_simulation = None;
        let mut elements = HashSet::new();
        loop {
            let (e, empty) = match reader.read_event().expect("the XML parses") {
                Event::Start(e) => (e, false),
                Event::Empty(e) => (e, true),
                Event::End(_) => {
                    stack.pop();
                    continue;
                }
                Event::Eof => break,
                _ => continue,
            };
            let name = e.name().as_ref().to_string();
            let parent = stack.last().map(String::as_str);
            match (parent, name.as_str()) {
                (_, "ScalarVariable") => variables.push((
                    attr(&e, "name").unwrap(),
                    attr(&e, "valueReference").unwrap(),
                    attr(&e, "causality").unwrap(),
                )),
                (Some("Outputs"), "Unknown") => outputs.push((
                    attr(&e, "index").unwrap(),
                    attr(&e, "dependencies"),
                    attr(&e, "dependenciesKind"),
                )),
                (Some("InitialUnknowns"), "Unknown") => {
                    initial_unknowns.push(attr(&e, "index").unwrap())
                }
                (_, "CoSimulation") => co_simulation = attr(&e, "modelIdentifier"),
                _ => {}
            }
            elements.insert(name.clone());
            if !empty {
                stack.push(name);
            }
        }
        let owned = |a: &str, b: &str, c: &str| (a.to_string(), b.to_string(), c.to_string());
        assert_eq!(
            variables,
            vec![
                owned("u", "1", "input"),
                owned("y", "2", "output"),
                owned("k", "3", "parameter"),
            ],
            "{xml}"
        );
        assert_eq!(
            outputs,
            vec![(
                "2".to_string(),
                Some("1".to_string()),
                Some("dependent".to_string())
            )],
            "{xml}"
        );
        assert_eq!(initial_unknowns, vec!["2".to_string()], "{xml}");
        assert_eq!(co_simulation.as_deref(), Some("Tiny"), "{xml}");
        // Left out: the interface not declared and the empty sections.
        for absent in [
            "ModelExchange",
            "TypeDefinitions",
            "LogCategories",
            "Derivatives",
        ] {
            assert!(!elements.contains(absent), "{absent} in {xml}");
        }
        assert!(xml.contains(r#"<BaseUnit kg="1" m="1" s="-2"/>"#), "{xml}");
        assert!(xml.contains(r#"<Real min="0" start="2"/>"#), "{xml}");
        assert_eq!(d.index_of(3), Some(3));
        assert_ne!(d.interface_fingerprint(), 0);
    }

    #[test]
    #[should_panic(expected = "not unique")]
    fn duplicate_value_references_are_refused() {
        let mut d = tiny();
        d.variables[2].value_reference = 1;
        model_description_xml(&d);
    }
}
