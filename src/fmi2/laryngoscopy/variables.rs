//! The model variables of the FMU: one static table, [`VARIABLES`], from
//! which `modelDescription.xml` is generated and through which the C layer
//! maps a value reference of `fmi2Get*`/`fmi2Set*` to a field of the model.
//! Each [`Variable`] is a generic row of
//! [`crate::fmi2::generic::description`] (where the attribute types
//! [`VariableType`], [`Causality`], [`Variability`] and [`Initial`] live,
//! re-exported here) with the unit's [`VariableId`]; [`rows`] hands the rows
//! to [`crate::fmi2::model_description::unit_description`].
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
//! Values crossing the FMI API are in SI units
//! ([`description::Variable::unit`]); the display unit
//! ([`description::Variable::display_unit`]) is only a hint to the
//! importer's user interface (cm for lengths, deg for angles, kPa for
//! stresses, dyn/cm² for the stiffness as in the paper).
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

use super::settings::{FmuSettings, BLADE_FORCE};
use crate::model::exchange::{state_count, COMPONENTS, COMPONENT_NAMES, STATE_NOMINAL};
use crate::model::{Declaration, MaterialKind, ModelParameters, OutputDeclaration, Outputs};
use std::fmt::Write as _;
use std::sync::LazyLock;

use crate::fmi2::generic::description::{self, interface_fingerprint as fingerprint};
pub use crate::fmi2::generic::description::{
    Causality, EnumerationItem, EnumerationType, Initial, Variability, VariableType,
};
pub use crate::fmi2::generic::BaseType;

pub use crate::model::Value;

/// Every variable of the FMU; the discriminant is its value reference
/// (module documentation). A `match` on it is checked for exhaustiveness,
/// so the C layer cannot forget a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum VariableId {
    /// Input `blade_force`, N.
    BladeForce = BLADE_FORCE.value_reference,
    /// Output `view`, m.
    View = Outputs::VIEW.value_reference,
    /// Output `blade_tip_displacement`, m.
    BladeTipDisplacement = Outputs::BLADE_TIP_DISPLACEMENT.value_reference,
    /// Output `tongue_max_displacement`, m.
    TongueMaxDisplacement = Outputs::TONGUE_MAX_DISPLACEMENT.value_reference,
    /// Output `blade_angle`, rad.
    BladeAngle = Outputs::BLADE_ANGLE.value_reference,
    /// Output `contact_force`, N.
    ContactForce = Outputs::CONTACT_FORCE.value_reference,
    /// Output `max_von_mises`, Pa.
    MaxVonMises = Outputs::MAX_VON_MISES.value_reference,
    /// Output `volume_ratio`, 1.
    VolumeRatio = Outputs::VOLUME_RATIO.value_reference,
    /// Output `newton_iterations`.
    NewtonIterations = Outputs::NEWTON_ITERATIONS.value_reference,
    /// Output `converged`.
    Converged = Outputs::CONVERGED.value_reference,
    /// Output `view_beyond_cords`.
    ViewBeyondCords = Outputs::VIEW_BEYOND_CORDS.value_reference,
    /// Output `view_limited_by_wall`.
    ViewLimitedByWall = Outputs::VIEW_LIMITED_BY_WALL.value_reference,
    /// Output `blade_lateral_angle`, rad.
    BladeLateralAngle = Outputs::BLADE_LATERAL_ANGLE.value_reference,
    /// Parameter `material` (an Integer in [1, 4], [`MATERIAL_ITEMS`]).
    Material = ModelParameters::MATERIAL.value_reference,
    /// Parameter `stiffness`, Pa.
    Stiffness = ModelParameters::STIFFNESS.value_reference,
    /// Parameter `poisson_ratio`, 1.
    PoissonRatio = ModelParameters::POISSON_RATIO.value_reference,
    /// Parameter `mooney_rivlin_c01_ratio`, 1.
    MooneyRivlinC01Ratio = ModelParameters::C01_RATIO.value_reference,
    /// Parameter `relaxation_time`, s.
    RelaxationTime = ModelParameters::RELAXATION_TIME.value_reference,
    /// Parameter `relaxation_long_term_ratio`, 1.
    RelaxationLongTermRatio = ModelParameters::LONG_TERM_RATIO.value_reference,
    /// Parameter `prosthesis_thickness`, m.
    ProsthesisThickness = ModelParameters::PROSTHESIS_THICKNESS.value_reference,
    /// Parameter `use_builtin_load_curve`.
    UseBuiltinLoadCurve = FmuSettings::USE_BUILTIN_LOAD_CURVE.value_reference,
    /// Parameter `peak_force`, N.
    PeakForce = FmuSettings::PEAK_FORCE.value_reference,
    /// Parameter `patient_file`.
    PatientFile = FmuSettings::PATIENT_FILE.value_reference,
    /// Parameter `mesh_refinement`.
    MeshRefinement = ModelParameters::MESH_REFINEMENT.value_reference,
    /// Parameter `max_increment_halvings`.
    MaxIncrementHalvings = FmuSettings::MAX_INCREMENT_HALVINGS.value_reference,
    /// Parameter `linearised_steps` (haptic stepping).
    LinearisedSteps = FmuSettings::LINEARISED_STEPS.value_reference,
    /// Parameter `linearised_force_window`, N.
    LinearisedForceWindow = FmuSettings::LINEARISED_FORCE_WINDOW.value_reference,
    /// Parameter `max_step_iterations` (the work budget of a step).
    MaxStepIterations = FmuSettings::MAX_STEP_ITERATIONS.value_reference,
    /// Parameter `modulus_basis` (1 instantaneous, 2 long-term).
    ModulusBasis = ModelParameters::MODULUS_BASIS.value_reference,
    /// Parameter `yeoh_c20`, Pa.
    YeohC20 = ModelParameters::YEOH_C20.value_reference,
    /// Parameter `relaxation_strength`, 1.
    RelaxationStrength = ModelParameters::RELAXATION_STRENGTH.value_reference,
    /// Parameter `incisor_offset`, m.
    IncisorOffset = ModelParameters::INCISOR_OFFSET.value_reference,
    /// Parameter `added_ligament_stiffness`, N/m.
    AddedLigamentStiffness = ModelParameters::ADDED_LIGAMENT_STIFFNESS.value_reference,
    /// Parameter `blade_friction_coefficient`, 1.
    BladeFrictionCoefficient = ModelParameters::BLADE_FRICTION_COEFFICIENT.value_reference,
    /// Parameter `friction_regularisation_velocity`, m/s.
    FrictionRegularisationVelocity =
        ModelParameters::FRICTION_REGULARISATION_VELOCITY.value_reference,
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

/// One ScalarVariable of this unit: the generic row of
/// [`crate::fmi2::generic::description::Variable`] (value reference, name,
/// type, causality, ..., read through `Deref`) with the unit's own identity
/// ([`VariableId`] and the member of a family), which the C layer matches
/// on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Identity; its discriminant is the value reference (of a family: of
    /// its first member).
    pub id: VariableId,
    /// The member of a family (state k), 0 otherwise; added to the value
    /// reference.
    pub member: u32,
    /// The row of `modelDescription.xml`.
    pub row: description::Variable,
}

impl std::ops::Deref for Variable {
    type Target = description::Variable;
    fn deref(&self) -> &description::Variable {
        &self.row
    }
}

impl Variable {
    /// The value reference.
    pub const fn value_reference(&self) -> u32 {
        self.row.value_reference
    }

    /// For a state derivative, the index of its state.
    pub fn derivative_of(&self) -> Option<usize> {
        (self.id == VariableId::StateDerivative)
            .then(|| SCALAR_VARIABLES.len() + self.member as usize + 1)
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

/// The values of the Integer parameter `material` (documentation: the
/// table of `documentation/index.html` and fmu/README.md); each value is
/// [`MaterialKind::code`]. `material` was an Enumeration of these items
/// until libcosim, which sets no Enumeration, needed to choose it.
pub const MATERIAL_ITEMS: &[EnumerationItem] = &[
    EnumerationItem {
        name: "linear",
        value: 1,
        description: "Small-strain linear elastic (stiffness, poisson_ratio): infinitesimal \
                      strain, a rigid rotation strains it",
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
    EnumerationItem {
        name: "st_venant_kirchhoff",
        value: 4,
        description: "St Venant-Kirchhoff (stiffness, poisson_ratio), finite strain, uncoupled: \
                      Hooke's law between PK2 stress and the isochoric Green-Lagrange strain, \
                      volume change through kappa/2 (J - 1)^2; the paper's MARC linear elastic \
                      in its large-displacement analysis",
    },
];

/// The enumeration types of the unit: none (`material` is an Integer).
pub const TYPE_DEFINITIONS: &[EnumerationType] = &[];

/// The variable of a parameter's declaration (causality `parameter`,
/// variability `fixed`, `initial="exact"`).
const fn parameter(id: VariableId, d: Declaration) -> Variable {
    declared(
        id,
        Causality::Parameter,
        Variability::Fixed,
        Some(Initial::Exact),
        d,
    )
}

/// The variable of the input's declaration (continuous, no `initial`).
const fn input(id: VariableId, d: Declaration) -> Variable {
    declared(id, Causality::Input, Variability::Continuous, None, d)
}

const fn declared(
    id: VariableId,
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
    d: Declaration,
) -> Variable {
    assert!(
        id as u32 == d.value_reference,
        "the VariableId is the declaration's"
    );
    Variable {
        id,
        member: 0,
        row: description::Variable::of_declaration(&d, causality, variability, initial),
    }
}

/// The variable of an output's declaration (`initial="calculated"`; a Real
/// is continuous, the others discrete).
const fn output(id: VariableId, d: OutputDeclaration) -> Variable {
    assert!(
        id as u32 == d.value_reference,
        "the VariableId is the declaration's"
    );
    Variable {
        id,
        member: 0,
        row: description::Variable::of_output(&d),
    }
}

/// The hand-written variables (inputs, outputs, parameters), sorted by
/// value reference; [`VARIABLES`] appends the generated state families.
/// Each row is built from the one declaration of its variable: the input
/// [`BLADE_FORCE`], the outputs of [`Outputs`], the parameters of
/// [`ModelParameters`] and [`FmuSettings`] (whose `Default`s are the
/// start values and whose `validate` checks the declared ranges). The
/// start values are the paper's Fig. 19 case: Mooney-Rivlin, 3e6 dyn/cm²,
/// no prosthesis, driven by the built-in 35 N load curve: with the start
/// values the default experiment is the paper's easy case, and a master
/// that drives the input `blade_force` sets `use_builtin_load_curve =
/// false`. Where a range is open, the bound given in the XML is the end
/// point and the end point itself is refused, as the description says.
pub const SCALAR_VARIABLES: &[Variable] = &[
    input(VariableId::BladeForce, BLADE_FORCE),
    output(VariableId::View, Outputs::VIEW),
    output(
        VariableId::BladeTipDisplacement,
        Outputs::BLADE_TIP_DISPLACEMENT,
    ),
    output(
        VariableId::TongueMaxDisplacement,
        Outputs::TONGUE_MAX_DISPLACEMENT,
    ),
    output(VariableId::BladeAngle, Outputs::BLADE_ANGLE),
    output(VariableId::ContactForce, Outputs::CONTACT_FORCE),
    output(VariableId::MaxVonMises, Outputs::MAX_VON_MISES),
    output(VariableId::VolumeRatio, Outputs::VOLUME_RATIO),
    output(VariableId::NewtonIterations, Outputs::NEWTON_ITERATIONS),
    output(VariableId::Converged, Outputs::CONVERGED),
    output(VariableId::ViewBeyondCords, Outputs::VIEW_BEYOND_CORDS),
    output(VariableId::ViewLimitedByWall, Outputs::VIEW_LIMITED_BY_WALL),
    output(VariableId::BladeLateralAngle, Outputs::BLADE_LATERAL_ANGLE),
    parameter(VariableId::Material, ModelParameters::MATERIAL),
    parameter(VariableId::Stiffness, ModelParameters::STIFFNESS),
    parameter(VariableId::PoissonRatio, ModelParameters::POISSON_RATIO),
    parameter(VariableId::MooneyRivlinC01Ratio, ModelParameters::C01_RATIO),
    parameter(VariableId::RelaxationTime, ModelParameters::RELAXATION_TIME),
    parameter(
        VariableId::RelaxationLongTermRatio,
        ModelParameters::LONG_TERM_RATIO,
    ),
    parameter(
        VariableId::ProsthesisThickness,
        ModelParameters::PROSTHESIS_THICKNESS,
    ),
    parameter(
        VariableId::UseBuiltinLoadCurve,
        FmuSettings::USE_BUILTIN_LOAD_CURVE,
    ),
    parameter(VariableId::PeakForce, FmuSettings::PEAK_FORCE),
    parameter(VariableId::PatientFile, FmuSettings::PATIENT_FILE),
    parameter(VariableId::MeshRefinement, ModelParameters::MESH_REFINEMENT),
    parameter(
        VariableId::MaxIncrementHalvings,
        FmuSettings::MAX_INCREMENT_HALVINGS,
    ),
    parameter(VariableId::LinearisedSteps, FmuSettings::LINEARISED_STEPS),
    parameter(
        VariableId::LinearisedForceWindow,
        FmuSettings::LINEARISED_FORCE_WINDOW,
    ),
    parameter(
        VariableId::MaxStepIterations,
        FmuSettings::MAX_STEP_ITERATIONS,
    ),
    parameter(VariableId::ModulusBasis, ModelParameters::MODULUS_BASIS),
    parameter(VariableId::YeohC20, ModelParameters::YEOH_C20),
    parameter(
        VariableId::RelaxationStrength,
        ModelParameters::RELAXATION_STRENGTH,
    ),
    parameter(VariableId::IncisorOffset, ModelParameters::INCISOR_OFFSET),
    parameter(
        VariableId::AddedLigamentStiffness,
        ModelParameters::ADDED_LIGAMENT_STIFFNESS,
    ),
    parameter(
        VariableId::BladeFrictionCoefficient,
        ModelParameters::BLADE_FRICTION_COEFFICIENT,
    ),
    parameter(
        VariableId::FrictionRegularisationVelocity,
        ModelParameters::FRICTION_REGULARISATION_VELOCITY,
    ),
];

/// The declaration of every settable scalar (the input and the
/// parameters), in value-reference order.
pub fn declarations() -> impl Iterator<Item = &'static Declaration> {
    std::iter::once(&BLADE_FORCE)
        .chain(ModelParameters::DECLARATIONS)
        .chain(FmuSettings::DECLARATIONS)
}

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
        let vr = VariableId::ContinuousState as u32 + k as u32;
        out.push(Variable {
            id: VariableId::ContinuousState,
            member: k as u32,
            row: description::Variable::new(
                vr,
                Box::leak(state_name(k).into_boxed_str()),
                VariableType::Real,
                Causality::Local,
                Variability::Continuous,
                STATE_DESCRIPTION,
            )
            .with_initial(Initial::Exact)
            .with_start(Value::Real(0.0))
            .with_unit("Pa")
            .with_display_unit("kPa")
            .with_nominal(STATE_NOMINAL),
        });
    }
    for k in 0..n {
        out.push(Variable {
            id: VariableId::StateDerivative,
            member: k as u32,
            row: description::Variable::new(
                VariableId::StateDerivative as u32 + k as u32,
                Box::leak(format!("der({})", state_name(k)).into_boxed_str()),
                VariableType::Real,
                Causality::Local,
                Variability::Continuous,
                DERIVATIVE_DESCRIPTION,
            )
            .with_initial(Initial::Calculated)
            .with_unit("Pa/s")
            .with_derivative_of(VariableId::ContinuousState as u32 + k as u32),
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

/// The [`MaterialKind`] of a value of the Integer `material`.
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
    fingerprint(VARIABLES.iter().map(|v| &v.row), TYPE_DEFINITIONS)
}

/// The generic rows of [`VARIABLES`], in `<ModelVariables>` order.
pub fn rows() -> Vec<description::Variable> {
    VARIABLES.iter().map(|v| v.row).collect()
}

/// The variables as a Markdown table (for the FMU's documentation): name,
/// value reference, type, causality, variability, initial, start, unit,
/// display unit, bounds and description, in `<ModelVariables>` order
/// (each generated family as one row naming its first and last member),
/// followed by the values of the Integer `material`.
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
    out.push_str(
        "\nValues of the Integer `material`:\n\n| Name | Value | Description |\n|---|---:|---|\n",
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
        // `material` is an Integer.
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
