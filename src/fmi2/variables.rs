//! The model variables of the FMU: one static table, [`VARIABLES`], from
//! which `modelDescription.xml` is generated and through which the C layer
//! maps a value reference of `fmi2Get*`/`fmi2Set*` to a field of the model.
//!
//! # Value references
//! Value references are unique over all types (FMI 2.0 only requires them
//! unique per base type; unique overall is simpler and excludes accidental
//! aliases) and stable: a published value reference is never given to another
//! variable, and that of a removed variable stays retired. They are grouped
//! by causality, leaving room to grow in each group:
//!
//! | Range     | Causality                                   |
//! |-----------|---------------------------------------------|
//! | 1–99      | `input`                                     |
//! | 100–199   | `output`                                    |
//! | 200–299   | `parameter` (variability `fixed`)           |
//! | 1000–4999 | `local` continuous states (Model Exchange)  |
//! | 5000–8999 | `local` state derivatives (Model Exchange)  |
//!
//! The states and their derivatives are two *families* of generated rows
//! (one per state, [`crate::model::exchange::state_count`] of each): the
//! value reference of member k is [`VariableId::ContinuousState`] + k
//! (resp. [`VariableId::StateDerivative`] + k), named `q[z].c` and
//! `der(q[z].c)` for zone z and Voigt component c (`xx`, `yy`, `zz`, `xy`,
//! `yz`, `xz`); see [`crate::model::exchange`] for what they are.
//!
//! The value reference of each variable is the discriminant of its
//! [`VariableId`] (`VariableId::Stiffness as u32 == 201`), written once,
//! plus its [`Variable::member`] within a family (0 for the others).
//! [`VARIABLES`] (the hand-written [`SCALAR_VARIABLES`] followed by the
//! generated families) is sorted by value reference, which is also the order of
//! `<ModelVariables>`: the 1-based position of a variable in [`VARIABLES`] is
//! its ScalarVariable index in `<ModelStructure>` ([`Variable::index`]).
//!
//! Whenever this table changes in a way an importer can see (a variable
//! added, removed or renamed, a value reference, type, causality,
//! variability or start value changed),
//! [`crate::fmi2::model_description::GUID`] must change
//! too; `tests/model_description.rs` enforces it through
//! [`interface_fingerprint`].
//!
//! # Units
//! Values crossing the FMI API are in SI units ([`Variable::unit`]); the
//! display unit ([`Variable::display_unit`]) is only a hint to the importer's
//! user interface (cm for lengths, deg for angles, kPa for stresses, dyn/cm²
//! for the stiffness as in the paper).
//!
//! # The FMI 2.0 rules followed
//! * An `input` has a `start` and no `initial` attribute.
//! * An `output` has `initial="calculated"` and no `start`.
//! * A `parameter` has variability `fixed` (every parameter here changes the
//!   mesh or the material, which are built at initialisation; FMI 2.0 has no
//!   structural parameters), `initial="exact"` and a `start`.
//! * Integer, Boolean, String and Enumeration variables are never
//!   `continuous`.
//! * A continuous state is `local`, `continuous`, `initial="exact"` with a
//!   `start` (0: the relaxed tongue) and a `nominal`; its derivative is
//!   `local`, `continuous`, `initial="calculated"`, no `start`, with the
//!   `derivative` attribute naming the state's index.

use crate::model::exchange::{state_count, COMPONENTS, COMPONENT_NAMES, STATE_NOMINAL};
use crate::model::MaterialKind;
use std::fmt::Write as _;
use std::sync::LazyLock;

/// The `fmi2Get*`/`fmi2Set*` family through which a variable is accessed
/// (an Enumeration is read and written with `fmi2GetInteger` and
/// `fmi2SetInteger`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BaseType {
    /// `fmi2Real`: `fmi2GetReal`, `fmi2SetReal`.
    Real,
    /// `fmi2Integer`: `fmi2GetInteger`, `fmi2SetInteger` (Integer and
    /// Enumeration variables).
    Integer,
    /// `fmi2Boolean`: `fmi2GetBoolean`, `fmi2SetBoolean`.
    Boolean,
    /// `fmi2String`: `fmi2GetString`, `fmi2SetString`.
    String,
}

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
    /// `<Enumeration declaredType=...>`: the name of a `SimpleType` of
    /// `<TypeDefinitions>` (here always [`MATERIAL_TYPE`]).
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

/// A start value or a bound, of the variable's base type (an Enumeration's
/// values are [`Value::Integer`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A Real value, in the variable's unit.
    Real(f64),
    /// An Integer or Enumeration value.
    Integer(i32),
    /// A Boolean value.
    Boolean(bool),
    /// A String value.
    String(&'static str),
}

impl Value {
    /// The base type of the value.
    pub const fn base_type(self) -> BaseType {
        match self {
            Value::Real(_) => BaseType::Real,
            Value::Integer(_) => BaseType::Integer,
            Value::Boolean(_) => BaseType::Boolean,
            Value::String(_) => BaseType::String,
        }
    }
}

impl std::fmt::Display for Value {
    /// The value as written in `modelDescription.xml` (a Real in Rust's
    /// shortest round-trip form, a Boolean as `true`/`false`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Boolean(b) => write!(f, "{b}"),
            Value::String(s) => f.write_str(s),
        }
    }
}

/// Every variable of the FMU; the discriminant is its value reference
/// (module documentation). A `match` on it is checked for exhaustiveness,
/// so the C layer cannot forget a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum VariableId {
    /// Input `blade_force`, N.
    BladeForce = 1,
    /// Output `view`, m.
    View = 100,
    /// Output `blade_tip_displacement`, m.
    BladeTipDisplacement = 101,
    /// Output `tongue_max_displacement`, m.
    TongueMaxDisplacement = 102,
    /// Output `blade_angle`, rad.
    BladeAngle = 103,
    /// Output `contact_force`, N.
    ContactForce = 104,
    /// Output `max_von_mises`, Pa.
    MaxVonMises = 105,
    /// Output `volume_ratio`, 1.
    VolumeRatio = 106,
    /// Output `newton_iterations`.
    NewtonIterations = 107,
    /// Output `converged`.
    Converged = 108,
    /// Output `view_beyond_cords`.
    ViewBeyondCords = 109,
    /// Parameter `material` (enumeration [`MATERIAL_TYPE`]).
    Material = 200,
    /// Parameter `stiffness`, Pa.
    Stiffness = 201,
    /// Parameter `poisson_ratio`, 1.
    PoissonRatio = 202,
    /// Parameter `mooney_rivlin_c01_ratio`, 1.
    MooneyRivlinC01Ratio = 203,
    /// Parameter `relaxation_time`, s.
    RelaxationTime = 204,
    /// Parameter `relaxation_long_term_ratio`, 1.
    RelaxationLongTermRatio = 205,
    /// Parameter `prosthesis_thickness`, m.
    ProsthesisThickness = 206,
    /// Parameter `use_builtin_load_curve`.
    UseBuiltinLoadCurve = 207,
    /// Parameter `peak_force`, N.
    PeakForce = 208,
    /// Parameter `patient_file`.
    PatientFile = 209,
    /// Parameter `mesh_refinement`.
    MeshRefinement = 210,
    /// Parameter `max_increment_halvings`.
    MaxIncrementHalvings = 211,
    /// Parameter `linearised_steps` (haptic stepping).
    LinearisedSteps = 212,
    /// Parameter `linearised_force_window`, N.
    LinearisedForceWindow = 213,
    /// The family of continuous states `q[z].c` (Model Exchange), Pa:
    /// value references 1000 + k.
    ContinuousState = 1000,
    /// The family of state derivatives `der(q[z].c)`, Pa/s: value
    /// references 5000 + k.
    StateDerivative = 5000,
}

impl VariableId {
    /// The value reference.
    pub const fn value_reference(self) -> u32 {
        self as u32
    }

    /// The table row of this variable (of a family: its first member).
    pub fn variable(self) -> &'static Variable {
        VARIABLES
            .iter()
            .find(|v| v.id == self)
            .expect("every VariableId has a row in VARIABLES")
    }

    /// Whether this is a generated family (states, derivatives).
    pub const fn is_family(self) -> bool {
        matches!(
            self,
            VariableId::ContinuousState | VariableId::StateDerivative
        )
    }
}

/// One ScalarVariable of `modelDescription.xml`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Identity; its discriminant is the value reference (of a family: of
    /// its first member).
    pub id: VariableId,
    /// The member of a family (state k), 0 otherwise; added to the value
    /// reference.
    pub member: u32,
    /// Name (flat naming convention).
    pub name: &'static str,
    /// Type element.
    pub kind: VariableType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// The `initial` attribute, written explicitly wherever FMI 2.0 allows
    /// it; `None` for inputs (where it is not allowed).
    pub initial: Option<Initial>,
    /// Start value: present exactly for inputs and for `initial="exact"` or
    /// `"approx"`.
    pub start: Option<Value>,
    /// Unit (Real only), a `<Unit>` of
    /// [`crate::fmi2::model_description::UNITS`].
    pub unit: Option<&'static str>,
    /// Display unit (Real only), a `<DisplayUnit>` of [`Variable::unit`].
    pub display_unit: Option<&'static str>,
    /// Lower bound (Real, Integer and Enumeration only).
    pub min: Option<Value>,
    /// Upper bound (Real, Integer and Enumeration only).
    pub max: Option<Value>,
    /// Nominal value (Real only; the continuous states).
    pub nominal: Option<f64>,
    /// Description.
    pub description: &'static str,
}

impl Variable {
    /// The value reference.
    pub const fn value_reference(&self) -> u32 {
        self.id.value_reference() + self.member
    }

    /// For a state derivative, the index of its state.
    pub fn derivative_of(&self) -> Option<usize> {
        (self.id == VariableId::StateDerivative)
            .then(|| SCALAR_VARIABLES.len() + self.member as usize + 1)
    }

    /// The API family the variable is accessed through.
    pub const fn base_type(&self) -> BaseType {
        self.kind.base_type()
    }

    /// The 1-based ScalarVariable index: the position in `<ModelVariables>`,
    /// used by `<ModelStructure>`.
    pub fn index(&self) -> usize {
        let n = SCALAR_VARIABLES.len();
        match self.id {
            VariableId::ContinuousState => n + self.member as usize + 1,
            VariableId::StateDerivative => n + state_count() + self.member as usize + 1,
            _ => {
                SCALAR_VARIABLES
                    .iter()
                    .position(|v| v.id == self.id)
                    .expect("a Variable is a row of VARIABLES")
                    + 1
            }
        }
    }
}

/// Name of the enumeration type of the `material` parameter.
pub const MATERIAL_TYPE: &str = "Material";

/// Description of the [`MATERIAL_TYPE`] enumeration.
pub const MATERIAL_TYPE_DESCRIPTION: &str = "Constitutive model of the tongue";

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

/// The items of [`MATERIAL_TYPE`]; each value is [`MaterialKind::code`].
pub const MATERIAL_ITEMS: &[EnumerationItem] = &[
    EnumerationItem {
        name: "linear",
        value: 1,
        description: "Small-strain linear elastic (stiffness, poisson_ratio)",
    },
    EnumerationItem {
        name: "mooney_rivlin",
        value: 2,
        description:
            "Uncoupled Mooney-Rivlin, C10 + C01 = mu/2, C01 = mooney_rivlin_c01_ratio * C10",
    },
    EnumerationItem {
        name: "viscoelastic",
        value: 3,
        description:
            "Mooney-Rivlin with one Prony term (relaxation_time, relaxation_long_term_ratio)",
    },
];

/// The default material, Mooney-Rivlin (the paper's Fig. 19), as its
/// enumeration value.
const MATERIAL_START: i32 = 2;

const fn input(
    id: VariableId,
    name: &'static str,
    unit: &'static str,
    start: f64,
    (min, max): (f64, f64),
    description: &'static str,
) -> Variable {
    Variable {
        id,
        member: 0,
        nominal: None,
        name,
        kind: VariableType::Real,
        causality: Causality::Input,
        variability: Variability::Continuous,
        initial: None,
        start: Some(Value::Real(start)),
        unit: Some(unit),
        display_unit: None,
        min: Some(Value::Real(min)),
        max: Some(Value::Real(max)),
        description,
    }
}

const fn real_output(
    id: VariableId,
    name: &'static str,
    unit: &'static str,
    display_unit: Option<&'static str>,
    min: Option<f64>,
    description: &'static str,
) -> Variable {
    Variable {
        id,
        member: 0,
        nominal: None,
        name,
        kind: VariableType::Real,
        causality: Causality::Output,
        variability: Variability::Continuous,
        initial: Some(Initial::Calculated),
        start: None,
        unit: Some(unit),
        display_unit,
        min: match min {
            Some(m) => Some(Value::Real(m)),
            None => None,
        },
        max: None,
        description,
    }
}

const fn discrete_output(
    id: VariableId,
    name: &'static str,
    kind: VariableType,
    min: Option<Value>,
    description: &'static str,
) -> Variable {
    Variable {
        id,
        member: 0,
        nominal: None,
        name,
        kind,
        causality: Causality::Output,
        variability: Variability::Discrete,
        initial: Some(Initial::Calculated),
        start: None,
        unit: None,
        display_unit: None,
        min,
        max: None,
        description,
    }
}

const fn parameter(
    id: VariableId,
    name: &'static str,
    kind: VariableType,
    start: Value,
    description: &'static str,
) -> Variable {
    Variable {
        id,
        member: 0,
        nominal: None,
        name,
        kind,
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Some(Initial::Exact),
        start: Some(start),
        unit: None,
        display_unit: None,
        min: None,
        max: None,
        description,
    }
}

#[allow(clippy::too_many_arguments)]
const fn real_parameter(
    id: VariableId,
    name: &'static str,
    unit: &'static str,
    display_unit: Option<&'static str>,
    start: f64,
    min: f64,
    max: Option<f64>,
    description: &'static str,
) -> Variable {
    let mut v = parameter(
        id,
        name,
        VariableType::Real,
        Value::Real(start),
        description,
    );
    v.unit = Some(unit);
    v.display_unit = display_unit;
    v.min = Some(Value::Real(min));
    v.max = match max {
        Some(m) => Some(Value::Real(m)),
        None => None,
    };
    v
}

/// The hand-written variables (inputs, outputs, parameters), sorted by
/// value reference; [`VARIABLES`] appends the generated state families.
/// The parameters' starts are the defaults of
/// [`crate::model::ModelParameters`] (the paper's Fig. 19 case: Mooney-Rivlin,
/// 3e6 dyn/cm², no prosthesis, driven by the built-in 35 N load curve:
/// with the start values the default experiment is the paper's easy case,
/// and a master that drives the input `blade_force` sets
/// `use_builtin_load_curve = false`); their bounds are those of
/// [`crate::model::ModelParameters::validate`] (where that range is open, the
/// bound given here is the closed one and the end point itself is rejected
/// at initialisation, as the description says).
pub const SCALAR_VARIABLES: &[Variable] = &[
    input(
        VariableId::BladeForce,
        "blade_force",
        "N",
        0.0,
        (0.0, 1.0e4),
        "Blade load at the current communication point, N: the total of the two follower \
         face loads on the middle of the blade, normal to its face, pushing the tongue down. \
         Ignored while use_builtin_load_curve is true (its start value): a master driving \
         this input must set use_builtin_load_curve = false",
    ),
    real_output(
        VariableId::View,
        "view",
        "m",
        Some("cm"),
        None,
        "View of the vocal cords, m: signed distance from the posterior commissure to where \
         the line of sight meets the cords line (positive: length of cords visible; \
         negative: only the back of the larynx is seen; +inf: unobstructed)",
    ),
    real_output(
        VariableId::BladeTipDisplacement,
        "blade_tip_displacement",
        "m",
        Some("cm"),
        Some(0.0),
        "Displacement of the blade tip from its initial position, m",
    ),
    real_output(
        VariableId::TongueMaxDisplacement,
        "tongue_max_displacement",
        "m",
        Some("cm"),
        Some(0.0),
        "Largest nodal displacement of the tongue, m",
    ),
    real_output(
        VariableId::BladeAngle,
        "blade_angle",
        "rad",
        Some("deg"),
        None,
        "Rotation of the blade about its pivot near the hyoid, rad (positive into the tongue)",
    ),
    real_output(
        VariableId::ContactForce,
        "contact_force",
        "N",
        None,
        Some(0.0),
        "Total blade-tongue contact force, N",
    ),
    real_output(
        VariableId::MaxVonMises,
        "max_von_mises",
        "Pa",
        Some("kPa"),
        Some(0.0),
        "Largest Gauss-point von Mises stress in the tongue, Pa",
    ),
    real_output(
        VariableId::VolumeRatio,
        "volume_ratio",
        "1",
        None,
        Some(0.0),
        "Tongue volume over its initial volume (nearly incompressible tissue: close to 1)",
    ),
    discrete_output(
        VariableId::NewtonIterations,
        "newton_iterations",
        VariableType::Integer,
        Some(Value::Integer(0)),
        "Newton iterations of the last solved load increment",
    ),
    discrete_output(
        VariableId::Converged,
        "converged",
        VariableType::Boolean,
        None,
        "The last load increment converged",
    ),
    discrete_output(
        VariableId::ViewBeyondCords,
        "view_beyond_cords",
        VariableType::Boolean,
        None,
        "The line of sight passes beyond the anterior commissure (view longer than the cords: \
         the paper's collapsed tongue); also true when unobstructed",
    ),
    parameter(
        VariableId::Material,
        "material",
        VariableType::Enumeration {
            declared_type: MATERIAL_TYPE,
        },
        Value::Integer(MATERIAL_START),
        "Constitutive model of the tongue: 1 linear, 2 Mooney-Rivlin, 3 viscoelastic",
    ),
    real_parameter(
        VariableId::Stiffness,
        "stiffness",
        "Pa",
        Some("dyn/cm2"),
        3.0e5,
        0.0,
        Some(1.0e9),
        "Small-strain Young's modulus of the tongue, Pa, > 0 (the paper's stiffness: 0 to \
         14e6 dyn/cm2 = 1.4e6 Pa; Fig. 19: 3e6 dyn/cm2 = 3e5 Pa); the instantaneous modulus \
         of the viscoelastic model",
    ),
    real_parameter(
        VariableId::PoissonRatio,
        "poisson_ratio",
        "1",
        None,
        0.49,
        -1.0,
        Some(0.5),
        "Poisson's ratio of the tongue, in (-1, 0.5) (paper: 0.49)",
    ),
    real_parameter(
        VariableId::MooneyRivlinC01Ratio,
        "mooney_rivlin_c01_ratio",
        "1",
        None,
        0.1,
        0.0,
        Some(100.0),
        "C01/C10 of the Mooney-Rivlin model (materials 2 and 3)",
    ),
    real_parameter(
        VariableId::RelaxationTime,
        "relaxation_time",
        "s",
        None,
        11.0,
        0.0,
        Some(1.0e6),
        "Relaxation time of the viscoelastic model, s, > 0 (paper: 1, 11 or 111 s; material 3)",
    ),
    real_parameter(
        VariableId::RelaxationLongTermRatio,
        "relaxation_long_term_ratio",
        "1",
        None,
        0.7,
        0.0,
        Some(1.0),
        "Long-term ratio g_inf of the relaxation function g_inf + (1 - g_inf) exp(-t/tau) \
         (material 3)",
    ),
    real_parameter(
        VariableId::ProsthesisThickness,
        "prosthesis_thickness",
        "m",
        Some("cm"),
        0.0,
        0.0,
        Some(0.05),
        "Thickness of a prosthesis on the upper incisors, m: 0 for the easy case, 0.015 for \
         the paper's difficult case",
    ),
    parameter(
        VariableId::UseBuiltinLoadCurve,
        "use_builtin_load_curve",
        VariableType::Boolean,
        Value::Boolean(true),
        "true (the start value): the blade load is the paper's load curve, peak_force * f(t) \
         at the communication time t, rising to the peak at 11 s and back to 0 at 17 s, and \
         the input blade_force is ignored, so that a run with no input connected is the \
         paper's 17-s manoeuvre; false: the load is the input blade_force. A master that \
         drives blade_force must set use_builtin_load_curve = false",
    ),
    real_parameter(
        VariableId::PeakForce,
        "peak_force",
        "N",
        None,
        35.0,
        0.0,
        None,
        "Peak of the built-in load curve, N, > 0 (paper, Fig. 19: 35 N, the start value: the \
         easy case; its range: 20 to 52 N); used only when use_builtin_load_curve is true",
    ),
    parameter(
        VariableId::PatientFile,
        "patient_file",
        VariableType::String,
        Value::String(""),
        "Patient file (JSON, SI units, as printed by `larynx patient`); empty: the embedded \
         default subject of the paper",
    ),
    {
        let mut v = parameter(
            VariableId::MeshRefinement,
            "mesh_refinement",
            VariableType::Integer,
            Value::Integer(1),
            "Mesh refinement factor of the tongue (1: 7 x 8 x 5 = 280 bricks; each factor \
             multiplies the divisions in every direction)",
        );
        v.min = Some(Value::Integer(1));
        v.max = Some(Value::Integer(6));
        v
    },
    {
        let mut v = parameter(
            VariableId::MaxIncrementHalvings,
            "max_increment_halvings",
            VariableType::Integer,
            Value::Integer(MAX_INCREMENT_HALVINGS_START),
            "Co-Simulation: most successive halvings of the load increment within one \
             fmi2DoStep (the solver's increment cutting; the smallest increment is the \
             communication step / 2^n). A step that would need more returns fmi2Discard with \
             the last communication point's state kept, so that the master can retry with \
             smaller steps. 0: every step in one increment",
        );
        v.min = Some(Value::Integer(0));
        v.max = Some(Value::Integer(30));
        v
    },
    {
        let mut v = parameter(
            VariableId::LinearisedSteps,
            "linearised_steps",
            VariableType::Integer,
            Value::Integer(0),
            "Co-Simulation, haptic-rate stepping: at most this many consecutive steps are the              linearisation about the last fully solved equilibrium, u = u_r + du/dF (F - F_r),              outputs to first order likewise (from the finite-element tangent; microseconds              per step), before a step is solved in full again; a step whose blade force is              farther than linearised_force_window from F_r is always solved in full. Elastic              materials only (a viscoelastic tongue is always solved). 0: every step is solved              in full",
        );
        v.min = Some(Value::Integer(0));
        v.max = Some(Value::Integer(100_000));
        v
    },
    real_parameter(
        VariableId::LinearisedForceWindow,
        "linearised_force_window",
        "N",
        None,
        0.5,
        0.0,
        Some(1e4),
        "Haptic-rate stepping: the largest |F - F_r| a linearised step may take (see \
         linearised_steps), N",
    ),
];

/// Start of `max_increment_halvings`: the solver's default
/// ([`crate::engine::solver::SolverSettings::max_cuts`]).
pub const MAX_INCREMENT_HALVINGS_START: i32 = 12;

/// Description of every continuous state.
pub const STATE_DESCRIPTION: &str =
    "Model Exchange state: viscous variable Q = S0 - H of a tongue zone (Voigt component), Pa";

/// Description of every state derivative.
pub const DERIVATIVE_DESCRIPTION: &str = "Time derivative of the Model Exchange state, Pa/s";

/// The name of state k: `q[z].c`.
pub fn state_name(k: usize) -> String {
    format!("q[{}].{}", k / COMPONENTS, COMPONENT_NAMES[k % COMPONENTS])
}

fn family() -> Vec<Variable> {
    let n = state_count();
    let mut out = Vec::with_capacity(2 * n);
    for k in 0..n {
        out.push(Variable {
            id: VariableId::ContinuousState,
            member: k as u32,
            name: Box::leak(state_name(k).into_boxed_str()),
            kind: VariableType::Real,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: Some(Initial::Exact),
            start: Some(Value::Real(0.0)),
            unit: Some("Pa"),
            display_unit: Some("kPa"),
            min: None,
            max: None,
            nominal: Some(STATE_NOMINAL),
            description: STATE_DESCRIPTION,
        });
    }
    for k in 0..n {
        out.push(Variable {
            id: VariableId::StateDerivative,
            member: k as u32,
            name: Box::leak(format!("der({})", state_name(k)).into_boxed_str()),
            kind: VariableType::Real,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            start: None,
            unit: Some("Pa/s"),
            display_unit: None,
            min: None,
            max: None,
            nominal: None,
            description: DERIVATIVE_DESCRIPTION,
        });
    }
    out
}

/// Every variable of the FMU, sorted by value reference (= the order of
/// `<ModelVariables>`): [`SCALAR_VARIABLES`], then the continuous states,
/// then their derivatives (built once; the generated names live for the
/// whole process).
pub static VARIABLES: LazyLock<Vec<Variable>> = LazyLock::new(|| {
    let mut v = SCALAR_VARIABLES.to_vec();
    v.extend(family());
    v
});

/// The variable named `name`.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}

/// The variable that `fmi2Get<base>`/`fmi2Set<base>` address with value
/// reference `vr`; `None` when there is no such variable or it is of another
/// base type (e.g. `fmi2SetReal` on the value reference of a Boolean).
pub fn by_value_reference(base: BaseType, vr: u32) -> Option<&'static Variable> {
    const _: () = assert!(
        VariableId::ContinuousState as usize + state_count()
            <= VariableId::StateDerivative as usize,
        "the state and derivative value-reference ranges overlap"
    );
    let n = state_count() as u32;
    let s = VariableId::ContinuousState as u32;
    let d = VariableId::StateDerivative as u32;
    let family = if (s..s + n).contains(&vr) {
        Some(SCALAR_VARIABLES.len() + (vr - s) as usize)
    } else if (d..d + n).contains(&vr) {
        Some(SCALAR_VARIABLES.len() + n as usize + (vr - d) as usize)
    } else {
        None
    };
    match family {
        Some(i) => Some(&VARIABLES[i]).filter(|v| v.base_type() == base),
        None => SCALAR_VARIABLES
            .iter()
            .position(|v| v.value_reference() == vr && v.base_type() == base)
            .map(|i| &VARIABLES[i]),
    }
}

/// The variables of one causality, in `<ModelVariables>` order.
pub fn with_causality(causality: Causality) -> impl Iterator<Item = &'static Variable> {
    VARIABLES.iter().filter(move |v| v.causality == causality)
}

/// The start value of `id` (every input and parameter has one).
pub fn start(id: VariableId) -> Option<Value> {
    id.variable().start
}

/// The [`MaterialKind`] of an enumeration value of [`MATERIAL_TYPE`].
pub fn material_from_value(value: i32) -> crate::Result<MaterialKind> {
    MaterialKind::from_code(value)
}

/// A 64-bit FNV-1a fingerprint of what an importer sees of the variable
/// table: per variable the name, value reference, type (and declared type),
/// causality, variability and start value, and the items of the
/// enumeration type. The GUID of `modelDescription.xml` must change
/// whenever this changes. Start values are in it because the binary holds
/// them too (`fmi2Instantiate` starts from them, and FMI 2.0 lets an
/// importer rely on the XML's start without setting it): an XML with other
/// starts than the binary's is not compatible with it.
pub fn interface_fingerprint() -> u64 {
    let mut text = String::new();
    for v in VARIABLES.iter() {
        let declared = match v.kind {
            VariableType::Enumeration { declared_type } => declared_type,
            _ => "",
        };
        let start = v.start.map(|s| s.to_string()).unwrap_or_default();
        let _ = writeln!(
            text,
            "{} {} {} {} {} {} {:?}",
            v.value_reference(),
            v.name,
            v.kind.as_str(),
            declared,
            v.causality.as_str(),
            v.variability.as_str(),
            start
        );
    }
    for item in MATERIAL_ITEMS {
        let _ = writeln!(text, "{MATERIAL_TYPE} {} {}", item.name, item.value);
    }
    text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The variables as a Markdown table (for the FMU's documentation): name,
/// value reference, type, causality, variability, initial, start, unit,
/// display unit, bounds and description, in `<ModelVariables>` order
/// (each generated family as one row naming its first and last member),
/// followed by the items of the `Material` enumeration.
pub fn markdown_table() -> String {
    let cell = |s: &str| s.replace('|', "\\|");
    let opt = |v: Option<Value>| v.map(|x| x.to_string()).unwrap_or_default();
    let mut out = String::from(
        "| Name | VR | Type | Causality | Variability | Initial | Start | Unit | Display unit | Min | Max | Description |\n\
         |---|---:|---|---|---|---|---:|---|---|---:|---:|---|\n",
    );
    let n = state_count();
    for v in VARIABLES.iter() {
        if v.id.is_family() && v.member != 0 {
            continue;
        }
        let (name, vr) = if v.id.is_family() {
            let last = &VARIABLES[v.index() - 1 + n - 1];
            (
                format!("{}` … `{}", v.name, last.name),
                format!("{}–{}", v.value_reference(), last.value_reference()),
            )
        } else {
            (v.name.to_string(), v.value_reference().to_string())
        };
        let kind = match v.kind {
            VariableType::Enumeration { declared_type } => format!("Enumeration ({declared_type})"),
            k => k.as_str().to_string(),
        };
        let start = match v.start {
            Some(Value::String(s)) => format!("\"{}\"", cell(s)),
            s => opt(s),
        };
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            name,
            vr,
            kind,
            v.causality.as_str(),
            v.variability.as_str(),
            v.initial.map(Initial::as_str).unwrap_or(""),
            start,
            v.unit.unwrap_or(""),
            v.display_unit.unwrap_or(""),
            opt(v.min),
            opt(v.max),
            cell(v.description),
        );
    }
    let _ = write!(
        out,
        "\nEnumeration `{MATERIAL_TYPE}` ({}):\n\n| Item | Value | Description |\n|---|---:|---|\n",
        MATERIAL_TYPE_DESCRIPTION
    );
    for item in MATERIAL_ITEMS {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} |",
            item.name,
            item.value,
            cell(item.description)
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorted_by_value_reference_and_lookups_round_trip() {
        for w in VARIABLES.windows(2) {
            assert!(w[0].value_reference() < w[1].value_reference());
        }
        for (i, v) in VARIABLES.iter().enumerate() {
            assert_eq!(v.index(), i + 1);
            assert_eq!(by_name(v.name), Some(v));
            assert_eq!(
                by_value_reference(v.base_type(), v.value_reference()),
                Some(v)
            );
            if !v.id.is_family() || v.member == 0 {
                assert_eq!(v.id.variable(), v);
            }
        }
        // fmi2SetReal on a Boolean's value reference addresses nothing.
        let converged = VariableId::Converged.value_reference();
        assert!(by_value_reference(BaseType::Real, converged).is_none());
        assert!(by_value_reference(BaseType::Boolean, converged).is_some());
        // The enumeration is accessed through fmi2SetInteger.
        let material = VariableId::Material.value_reference();
        assert!(by_value_reference(BaseType::Integer, material).is_some());
        assert_eq!(material_from_value(2).unwrap(), MaterialKind::MooneyRivlin);
    }

    #[test]
    fn markdown_lists_every_variable() {
        let md = markdown_table();
        for v in SCALAR_VARIABLES {
            assert!(md.contains(&format!("| `{}` | {} |", v.name, v.value_reference())));
        }
        assert!(
            md.contains("| `q[0].xx` … `q[559].xz` | 1000–4359 |"),
            "{md}"
        );
        assert!(md.contains("| `viscoelastic` | 3 |"));
    }
}
