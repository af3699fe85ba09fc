//! The parameters of a laryngoscopy simulation and the tongue's material.

use crate::engine::material::{
    LinearElastic, Material, MooneyRivlin, PronyTerm, SimoViscoelastic, Stiffened,
    UncoupledStVenantKirchhoff, VolumetricKind,
};
use crate::error::{check_range, Error, Result};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The tongue's constitutive model (the paper's five configurations are
/// linear, Mooney-Rivlin, and viscoelastic with τ = 1, 11 or 111 s).
///
/// **Which one is the paper's "linear elastic".** The paper ran MARC's
/// linear-elastic material in a large-displacement (total Lagrangian)
/// analysis, where Hooke's law relates the second Piola-Kirchhoff stress to
/// the Green-Lagrange strain: that is St Venant–Kirchhoff (code 4), not the
/// small-strain model (code 1). Code 1 keeps its meaning (small strain,
/// B-bar element; the numbers of the earlier runs); code 4 is the paper's
/// reading. The two agree at small strain and differ under large rotation
/// (a rigid rotation strains the small-strain model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaterialKind {
    /// Small-strain linear elastic (E, ν), B-bar element.
    Linear,
    /// Uncoupled Mooney-Rivlin, C10 + C01 = μ/2, C01 = R C10.
    MooneyRivlin,
    /// Mooney-Rivlin with one Simo Prony term (τ, g∞).
    Viscoelastic,
    /// St Venant–Kirchhoff (E, ν), finite-strain kinematics, Q1/P0 element
    /// (the paper's MARC "linear elastic" in its large-displacement
    /// analysis), in its uncoupled form
    /// ([`crate::engine::material::UncoupledStVenantKirchhoff`]): Hooke's law
    /// between the PK2 stress and the isochoric Green-Lagrange strain,
    /// ψ = μ Ē : Ē + κ/2 (J − 1)². The coupled form λ/2 (tr E)² + μ E : E
    /// ([`crate::engine::material::StVenantKirchhoff`]) is in the engine, but
    /// in the mean-dilatation element it does not converge on this model
    /// (Newton stalls at 6.5 N; its module documentation says why).
    StVenantKirchhoff,
}

impl MaterialKind {
    /// The FMU's Integer value of `material` (1, 2, 3, 4).
    pub fn code(self) -> i32 {
        match self {
            MaterialKind::Linear => 1,
            MaterialKind::MooneyRivlin => 2,
            MaterialKind::Viscoelastic => 3,
            MaterialKind::StVenantKirchhoff => 4,
        }
    }

    /// From the FMU's Integer value of `material`.
    pub fn from_code(c: i32) -> Result<Self> {
        match c {
            1 => Ok(MaterialKind::Linear),
            2 => Ok(MaterialKind::MooneyRivlin),
            3 => Ok(MaterialKind::Viscoelastic),
            4 => Ok(MaterialKind::StVenantKirchhoff),
            _ => Err(Error::invalid(
                "material",
                c,
                "1 (linear), 2 (Mooney-Rivlin), 3 (viscoelastic) or 4 (St Venant-Kirchhoff)",
            )),
        }
    }
}

/// What the `stiffness` parameter is for the viscoelastic model (an FMU
/// Integer: 1 or 2). The elastic materials have one modulus, and both
/// readings are the same for them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ModulusBasis {
    /// 1: `stiffness` is the instantaneous modulus (g(0) = 1); the relaxed
    /// shear modulus is g∞ times its shear modulus. The default.
    #[default]
    Instantaneous,
    /// 2: `stiffness` is the long-term (relaxed) modulus: the tongue relaxes
    /// to the Mooney-Rivlin material of this stiffness and Poisson's ratio;
    /// the instantaneous shear constants are C10/g∞, C01/g∞ (instantaneous
    /// modulus stiffness/g∞ in the incompressible limit), the bulk modulus
    /// (which does not relax) is the one of (stiffness, poisson_ratio).
    LongTerm,
}

impl ModulusBasis {
    /// The FMU's Integer value (1, 2).
    pub fn code(self) -> i32 {
        match self {
            ModulusBasis::Instantaneous => 1,
            ModulusBasis::LongTerm => 2,
        }
    }

    /// From the FMU's Integer value.
    pub fn from_code(c: i32) -> Result<Self> {
        match c {
            1 => Ok(ModulusBasis::Instantaneous),
            2 => Ok(ModulusBasis::LongTerm),
            _ => Err(Error::invalid(
                "modulus_basis",
                c,
                "1 (instantaneous) or 2 (long-term)",
            )),
        }
    }
}

impl Field for ModulusBasis {
    fn to_scalar(&self) -> Scalar {
        Scalar::Integer(self.code())
    }
    fn from_scalar(value: &Scalar, name: &str) -> Result<Self> {
        match value {
            Scalar::Integer(i) => ModulusBasis::from_code(*i),
            v => Err(wrong_type(name, v)),
        }
    }
}

// ---------------------------------------------------------------------------
// The declaration of a scalar setting: written once, read by everything.

/// A start value or a bound of a declared setting, of its base type (an
/// enumeration's values are [`Value::Integer`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A Real value, in the setting's unit.
    Real(f64),
    /// An Integer or Enumeration value.
    Integer(i32),
    /// A Boolean value.
    Boolean(bool),
    /// A String value.
    String(&'static str),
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

/// A value held at run time (a [`Value`] with an owned string).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Scalar {
    /// Real.
    Real(f64),
    /// Integer or Enumeration.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
    /// String.
    String(String),
}

impl From<Value> for Scalar {
    fn from(v: Value) -> Self {
        match v {
            Value::Real(x) => Scalar::Real(x),
            Value::Integer(i) => Scalar::Integer(i),
            Value::Boolean(b) => Scalar::Boolean(b),
            Value::String(s) => Scalar::String(s.to_string()),
        }
    }
}

/// The type of a declared setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Real.
    Real,
    /// Integer.
    Integer,
    /// Boolean.
    Boolean,
    /// String.
    String,
    /// Enumeration of the named type.
    Enumeration(&'static str),
}

/// The values a declared setting accepts.
#[derive(Debug, Clone, Copy)]
pub enum Range {
    /// Every value of the type (Boolean, String).
    Any,
    /// A finite Real between `min` and `max`, each end open (excluded) or
    /// closed: `open = (min excluded, max excluded)`. `declare_max`: whether
    /// `max` is written as the variable's `max` in `modelDescription.xml`
    /// (`min` always is).
    Real {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// (lower open, upper open).
        open: (bool, bool),
        /// `max` is declared in the XML.
        declare_max: bool,
    },
    /// An Integer in [`min`, `max`] (both declared in the XML).
    Integer {
        /// Lower bound.
        min: i32,
        /// Upper bound.
        max: i32,
    },
    /// An enumeration value accepted by `check` (the bounds are those of
    /// the enumeration type; none is declared on the variable).
    Enumeration {
        /// The check (its error names the setting and the items).
        check: fn(i32) -> Result<()>,
    },
}

/// The one declaration of a scalar setting (a parameter, or the input):
/// its FMU name, value reference, type, unit, display unit, start value,
/// accepted range and description. The FMU's variable table
/// ([`crate::fmi2::variables`]), the range check, the struct field and its
/// `Default` all read it.
#[derive(Debug, Clone, Copy)]
pub struct Declaration {
    /// The FMU variable name (also the name errors give).
    pub name: &'static str,
    /// The FMU value reference.
    pub value_reference: u32,
    /// Type.
    pub kind: Kind,
    /// Unit (Real only).
    pub unit: Option<&'static str>,
    /// Display unit (Real only).
    pub display_unit: Option<&'static str>,
    /// Start value (the struct's `Default`).
    pub start: Value,
    /// Accepted values.
    pub range: Range,
    /// Description.
    pub description: &'static str,
}

impl Declaration {
    /// A Real setting in `min`..`max` (`open` ends excluded), both bounds
    /// declared.
    #[allow(clippy::too_many_arguments)]
    pub const fn real(
        name: &'static str,
        value_reference: u32,
        unit: &'static str,
        display_unit: Option<&'static str>,
        start: f64,
        (min, max): (f64, f64),
        open: (bool, bool),
        description: &'static str,
    ) -> Self {
        Self {
            name,
            value_reference,
            kind: Kind::Real,
            unit: Some(unit),
            display_unit,
            start: Value::Real(start),
            range: Range::Real {
                min,
                max,
                open,
                declare_max: true,
            },
            description,
        }
    }

    /// An Integer setting in [`min`, `max`].
    pub const fn integer(
        name: &'static str,
        value_reference: u32,
        start: i32,
        (min, max): (i32, i32),
        description: &'static str,
    ) -> Self {
        Self {
            name,
            value_reference,
            kind: Kind::Integer,
            unit: None,
            display_unit: None,
            start: Value::Integer(start),
            range: Range::Integer { min, max },
            description,
        }
    }

    /// A Boolean or String setting (every value accepted).
    pub const fn any(
        name: &'static str,
        value_reference: u32,
        start: Value,
        description: &'static str,
    ) -> Self {
        Self {
            name,
            value_reference,
            kind: match start {
                Value::Boolean(_) => Kind::Boolean,
                Value::String(_) => Kind::String,
                Value::Real(_) => Kind::Real,
                Value::Integer(_) => Kind::Integer,
            },
            unit: None,
            display_unit: None,
            start,
            range: Range::Any,
            description,
        }
    }

    /// The same declaration with its upper bound checked but not written in
    /// `modelDescription.xml`.
    pub const fn undeclared_max(mut self) -> Self {
        if let Range::Real { min, max, open, .. } = self.range {
            self.range = Range::Real {
                min,
                max,
                open,
                declare_max: false,
            };
        }
        self
    }

    /// A Real setting that accepts every finite value (no bound declared
    /// in `modelDescription.xml`).
    pub const fn unbounded_real(
        name: &'static str,
        value_reference: u32,
        unit: &'static str,
        display_unit: Option<&'static str>,
        start: f64,
        description: &'static str,
    ) -> Self {
        Self::real(
            name,
            value_reference,
            unit,
            display_unit,
            start,
            (f64::NEG_INFINITY, f64::INFINITY),
            (false, false),
            description,
        )
    }

    /// The `min` of `modelDescription.xml` (none for an infinite bound).
    pub const fn xml_min(&self) -> Option<Value> {
        match self.range {
            Range::Real { min, .. } if min.is_finite() => Some(Value::Real(min)),
            Range::Real { .. } => None,
            Range::Integer { min, .. } => Some(Value::Integer(min)),
            Range::Any | Range::Enumeration { .. } => None,
        }
    }

    /// The `max` of `modelDescription.xml` (none for an infinite bound).
    pub const fn xml_max(&self) -> Option<Value> {
        match self.range {
            Range::Real {
                max,
                declare_max: true,
                ..
            } if max.is_finite() => Some(Value::Real(max)),
            Range::Integer { max, .. } => Some(Value::Integer(max)),
            _ => None,
        }
    }

    /// Checks a value: of the declared type and in the range; the error
    /// names the setting and the allowed range.
    pub fn check(&self, value: &Scalar) -> Result<()> {
        let type_ok = matches!(
            (self.kind, value),
            (Kind::Real, Scalar::Real(_))
                | (Kind::Integer | Kind::Enumeration(_), Scalar::Integer(_))
                | (Kind::Boolean, Scalar::Boolean(_))
                | (Kind::String, Scalar::String(_))
        );
        if !type_ok {
            return Err(Error::invalid(
                self.name,
                format!("{value:?}"),
                format!("a value of type {:?}", self.kind),
            ));
        }
        match (self.range, value) {
            (Range::Real { min, max, open, .. }, Scalar::Real(x)) => {
                check_range(self.name, *x, min, max, open).map(|_| ())
            }
            (Range::Integer { min, max }, Scalar::Integer(i)) => {
                if (min..=max).contains(i) {
                    Ok(())
                } else {
                    Err(Error::invalid(
                        self.name,
                        i,
                        format!("an integer in [{min}, {max}]"),
                    ))
                }
            }
            (Range::Enumeration { check }, Scalar::Integer(i)) => check(*i),
            _ => Ok(()),
        }
    }
}

/// A field type of a declared struct: its conversion to and from the
/// [`Scalar`] of its [`Declaration`] (the value is checked before
/// [`Field::from_scalar`]).
pub trait Field: Sized {
    /// The value as a scalar.
    fn to_scalar(&self) -> Scalar;
    /// The field from a checked scalar.
    fn from_scalar(value: &Scalar, name: &str) -> Result<Self>;
}

fn wrong_type(name: &str, value: &Scalar) -> Error {
    Error::invalid(name, format!("{value:?}"), "a value of the declared type")
}

impl Field for f64 {
    fn to_scalar(&self) -> Scalar {
        Scalar::Real(*self)
    }
    fn from_scalar(value: &Scalar, name: &str) -> Result<Self> {
        match value {
            Scalar::Real(x) => Ok(*x),
            v => Err(wrong_type(name, v)),
        }
    }
}

impl Field for usize {
    fn to_scalar(&self) -> Scalar {
        Scalar::Integer(i32::try_from(*self).unwrap_or(i32::MAX))
    }
    fn from_scalar(value: &Scalar, name: &str) -> Result<Self> {
        match value {
            Scalar::Integer(i) => usize::try_from(*i).map_err(|_| wrong_type(name, value)),
            v => Err(wrong_type(name, v)),
        }
    }
}

impl Field for bool {
    fn to_scalar(&self) -> Scalar {
        Scalar::Boolean(*self)
    }
    fn from_scalar(value: &Scalar, name: &str) -> Result<Self> {
        match value {
            Scalar::Boolean(b) => Ok(*b),
            v => Err(wrong_type(name, v)),
        }
    }
}

impl Field for String {
    fn to_scalar(&self) -> Scalar {
        Scalar::String(self.clone())
    }
    fn from_scalar(value: &Scalar, name: &str) -> Result<Self> {
        match value {
            Scalar::String(s) => Ok(s.clone()),
            v => Err(wrong_type(name, v)),
        }
    }
}

impl Field for MaterialKind {
    fn to_scalar(&self) -> Scalar {
        Scalar::Integer(self.code())
    }
    fn from_scalar(value: &Scalar, name: &str) -> Result<Self> {
        match value {
            Scalar::Integer(i) => MaterialKind::from_code(*i),
            v => Err(wrong_type(name, v)),
        }
    }
}

/// Declares a struct of settings, one [`Declaration`] per field, written
/// once: the struct (with serde), an associated const per declaration and
/// their list `DECLARATIONS`, `Default` (the declared starts), `validate`
/// (the declared ranges), and `get`/`set` by FMU name.
///
/// ```text
/// declare_settings! {
///     /// Doc of the struct.
///     pub struct S {
///         /// Doc of the field.
///         field: f64 => FIELD = Declaration::real("name", 201, "Pa", None,
///             3.0e5, (0.0, 1e9), (true, false), "Description"),
///     }
/// }
/// ```
macro_rules! declare_settings {
    (
        $(#[$smeta:meta])*
        pub struct $S:ident {
            $(
                $(#[$fmeta:meta])*
                $field:ident : $ty:ty => $CONST:ident = $decl:expr,
            )*
        }
    ) => {
        $(#[$smeta])*
        #[derive(Debug, Clone, PartialEq, ::serde::Serialize, ::serde::Deserialize)]
        pub struct $S {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        impl $S {
            $(
                #[doc = concat!("The declaration of `", stringify!($field), "`.")]
                pub const $CONST: $crate::model::Declaration = $decl;
            )*

            /// Every declaration, in field order.
            pub const DECLARATIONS: &'static [$crate::model::Declaration] = &[$(Self::$CONST),*];

            /// Checks every field against its declared range (the error
            /// names the field's FMU name and the allowed range).
            pub fn validate(&self) -> $crate::Result<()> {
                $( Self::$CONST.check(&$crate::model::Field::to_scalar(&self.$field))?; )*
                Ok(())
            }

            /// The value of the setting of FMU name `name`.
            pub fn get(&self, name: &str) -> Option<$crate::model::Scalar> {
                $(
                    if name == Self::$CONST.name {
                        return Some($crate::model::Field::to_scalar(&self.$field));
                    }
                )*
                None
            }

            /// Sets the setting of FMU name `name` after checking the value
            /// against its declaration (unchanged on error); `Ok(false)`
            /// when there is no such setting.
            pub fn set(&mut self, name: &str, value: &$crate::model::Scalar) -> $crate::Result<bool> {
                $(
                    if name == Self::$CONST.name {
                        Self::$CONST.check(value)?;
                        self.$field = $crate::model::Field::from_scalar(value, name)?;
                        return Ok(true);
                    }
                )*
                Ok(false)
            }
        }

        impl Default for $S {
            fn default() -> Self {
                Self {
                    $(
                        $field: $crate::model::Field::from_scalar(
                            &$crate::model::Scalar::from(Self::$CONST.start),
                            Self::$CONST.name,
                        )
                        .expect("a declared start value has its field's type"),
                    )*
                }
            }
        }
    };
}
pub(crate) use declare_settings;

declare_settings! {
    /// Parameters of a laryngoscopy simulation (SI units). The defaults are
    /// the paper's Fig. 19 configuration: Mooney-Rivlin, 3e6 dyn/cm² = 3e5
    /// Pa. Each field is declared once, with its FMU variable.
    pub struct ModelParameters {
        /// Constitutive model: an FMU Integer in [1, 4] (not an Enumeration,
        /// so that masters that set Integers only, such as libcosim, can
        /// choose it; fmu/README.md gives the reasons), the meaning of each
        /// value in its description and in [`MaterialKind::code`].
        material: MaterialKind => MATERIAL = Declaration::integer(
            "material",
            200,
            2,
            (1, 4),
            "Constitutive model of the tongue (an Integer): 1 linear (small strain), 2 \
             Mooney-Rivlin (the start value), 3 viscoelastic (Mooney-Rivlin with one Prony \
             term), 4 St Venant-Kirchhoff (the paper's MARC linear elastic in a \
             large-displacement analysis)",
        ),
        /// Small-strain Young's modulus E of the tongue, Pa (the paper's
        /// "stiffness", 0 to 14e6 dyn/cm² = 1.4e6 Pa; Fig. 19: 3e5 Pa). For the
        /// viscoelastic model it is the instantaneous modulus.
        stiffness_pa: f64 => STIFFNESS = Declaration::real(
            "stiffness",
            201,
            "Pa",
            Some("dyn/cm2"),
            3.0e5,
            (100.0, 1.0e9),
            (false, false),
            "Small-strain Young's modulus of the tongue, Pa, in [100, 1e9] (the paper's \
             stiffness: 0 to 14e6 dyn/cm2 = 1.4e6 Pa; Fig. 19: 3e6 dyn/cm2 = 3e5 Pa; 0 is no \
             tongue, so the smallest accepted value is 100 Pa, ten times softer than the softest \
             tongue tissue measured, about 1 kPa); the instantaneous modulus of the \
             viscoelastic model",
        ),
        /// Poisson's ratio: 0.49 (paper §3).
        poisson_ratio: f64 => POISSON_RATIO = Declaration::real(
            "poisson_ratio",
            202,
            "1",
            None,
            0.49,
            (0.0, 0.4999),
            (false, false),
            "Poisson's ratio of the tongue, in [0, 0.4999] (paper: 0.49). 0.5, incompressible, \
             is excluded: the volumetric penalty's bulk modulus E / (3 (1 - 2 nu)) is infinite \
             there; 0.4999 (bulk modulus 1667 E) is the most nearly incompressible value \
             accepted. Negative values (auxetic materials, not soft tissue) are not accepted",
        ),
        /// C01/C10 of the Mooney-Rivlin model: 0.1 (the paper names no value;
        /// fits of vulcanised rubber, the paper's surrogate for the tongue,
        /// give C01/C10 ≈ 0.05–0.3).
        c01_ratio: f64 => C01_RATIO = Declaration::real(
            "mooney_rivlin_c01_ratio",
            203,
            "1",
            None,
            0.1,
            (0.0, 100.0),
            (false, false),
            "C01/C10 of the Mooney-Rivlin model (materials 2 and 3)",
        ),
        /// Relaxation time τ of the viscoelastic model, s (the paper: 1, 11, 111).
        relaxation_time_s: f64 => RELAXATION_TIME = Declaration::real(
            "relaxation_time",
            204,
            "s",
            None,
            11.0,
            (1.0e-3, 1.0e6),
            (false, false),
            "Relaxation time of the viscoelastic model, s, in [1e-3, 1e6] (paper: 1, 11 or 111 s; \
             material 3, or relaxation_strength > 0); 0 is excluded (the relaxation factor \
             exp(-dt/tau) is 0/0 in a zero-time step), 1 ms, well below any communication step, \
             is the smallest accepted value",
        ),
        /// Long-term ratio g∞ of the relaxation function g∞ + (1 − g∞) e^{−t/τ}:
        /// 0.7. The paper's "decay factor of 70% of the peak value" is
        /// ambiguous; Hastings et al. (1996) measured laryngoscopy forces
        /// relaxing monoexponentially *to* about 70 % of the peak, so the
        /// default relaxes the modulus to 70 %.
        long_term_ratio: f64 => LONG_TERM_RATIO = Declaration::real(
            "relaxation_long_term_ratio",
            205,
            "1",
            None,
            0.7,
            (0.0, 1.0),
            (false, false),
            "Long-term ratio g_inf of the relaxation function g_inf + (1 - g_inf) exp(-t/tau) \
             (material 3)",
        ),
        /// Thickness of a prosthesis on the upper incisors, m: 0 (easy case) or
        /// 0.015 (the paper's difficult case).
        prosthesis_thickness_m: f64 => PROSTHESIS_THICKNESS = Declaration::real(
            "prosthesis_thickness",
            206,
            "m",
            Some("cm"),
            0.0,
            (0.0, 0.05),
            (false, false),
            "Thickness of a prosthesis on the upper incisors, m: 0 for the easy case, 0.015 for \
             the paper's difficult case",
        ),
        /// What `stiffness` is for the viscoelastic model: 1 instantaneous
        /// (the default, and the meaning of every earlier run), 2 long-term
        /// ([`ModulusBasis`]). An Integer, not an Enumeration, so that
        /// masters that set Integers only (libcosim) can set it.
        modulus_basis: ModulusBasis => MODULUS_BASIS = Declaration::integer(
            "modulus_basis",
            220,
            1,
            (1, 2),
            "What stiffness is for the viscoelastic model (material 3): 1 (the start value) the \
             instantaneous modulus, relaxing to relaxation_long_term_ratio times it; 2 the \
             long-term modulus: the tongue relaxes to the Mooney-Rivlin material of this \
             stiffness, the instantaneous shear constants are C10 and C01 divided by \
             relaxation_long_term_ratio (which must then be > 0), the bulk modulus does not \
             relax. The elastic materials have one modulus: both values are the same for them",
        ),
        /// Coulomb friction coefficient μ between the tongue and the blade
        /// (0, the default: frictionless, the paper's contact). Regularised
        /// Coulomb law (Oden and Martins 1985) in
        /// [`crate::engine::contact::FrictionalArcContact`]; Co-Simulation
        /// only (Model Exchange refuses μ > 0).
        blade_friction_coefficient: f64 => BLADE_FRICTION_COEFFICIENT = Declaration::real(
            "blade_friction_coefficient",
            225,
            "1",
            None,
            0.0,
            (0.0, 2.0),
            (false, false),
            "Coulomb friction coefficient between the tongue and the blade, in [0, 2]; 0 (the \
             start value) is frictionless, the paper's contact. Regularised Coulomb law (Oden and \
             Martins 1985): tangential force -mu f_n v_t / sqrt(|v_t|^2 + eps_v^2) on each \
             tongue node, f_n its normal penalty force, v_t its slip velocity on the blade over \
             the step (backward Euler); the reaction turns the blade. Off in zero-time steps. \
             Not a value of the paper; Co-Simulation only (Model Exchange refuses mu > 0)",
        ),
        /// Regularisation velocity ε_v of the friction law, m/s (1e-4: a
        /// slip well below 0.1 mm/s sticks elastically). The slip rates of
        /// the 1-s steps of a 10-s ramp to 30 N are of order 1e-4 m/s (an
        /// estimate), so with the default the law is noticeably rate dependent there
        /// (15 % between 10-s and 20-s ramps at μ = 0.3); 1e-6 m/s gives a
        /// nearly rate-independent Coulomb law (2.5 %), with more Newton
        /// iterations (`tests/contact_friction.rs`).
        friction_regularisation_velocity: f64 => FRICTION_REGULARISATION_VELOCITY = Declaration::real(
            "friction_regularisation_velocity",
            226,
            "m/s",
            None,
            1.0e-4,
            (1.0e-9, 1.0),
            (false, false),
            "Regularisation velocity eps_v of the blade friction law, m/s, in [1e-9, 1] (0, the \
             non-smooth Coulomb law, is excluded: its tangent is singular at zero slip) (start \
             1e-4): the tangential force is mu f_n v_t / sqrt(|v_t|^2 + eps_v^2), so slips \
             slower than eps_v stick elastically (Oden and Martins 1985 regularisation); no \
             effect when blade_friction_coefficient = 0",
        ),
        /// Mesh refinement factor (1 = 7 × 8 × 5 = 280 bricks).
        mesh_refinement: usize => MESH_REFINEMENT = Declaration::integer(
            "mesh_refinement",
            210,
            1,
            (1, 6),
            "Mesh refinement factor of the tongue (1: 7 x 8 x 5 = 280 bricks; each factor \
             multiplies the divisions in every direction)",
        ),
        /// Strain stiffening C₂₀ of the tongue, Pa: Yeoh's second-order term
        /// C₂₀ (Ī₁ − 3)² added to the isochoric energy of the selected
        /// material ([`Stiffened`]; for the small-strain material 1 its
        /// small-strain limit Ī₁ − 3 ≈ 2 dev ε : dev ε). 0 (the start value)
        /// is the null value: the material is unchanged. Gérard et al.
        /// (2005), Med Eng Phys 27:884, fit tongue tissue with C₁₀ = 1037
        /// Pa, C₂₀ = 486 Pa.
        yeoh_c20_pa: f64 => YEOH_C20 = Declaration::real(
            "yeoh_c20",
            221,
            "Pa",
            Some("kPa"),
            0.0,
            (0.0, 1.0e7),
            (false, false),
            "Strain stiffening of the tongue, Pa: Yeoh's second-order term C20 (I1bar - 3)^2 \
             added to the isochoric energy of the selected material (material 1: its \
             small-strain limit I1bar - 3 = 2 dev eps : dev eps); 0 (the start value) leaves \
             the material unchanged. Gerard et al. (2005), Med Eng Phys 27:884, fit tongue \
             tissue with C10 = 1037 Pa, C20 = 486 Pa",
        ),
        /// Weight g₁ of one Prony term of relaxation time `relaxation_time`
        /// on the elastic materials 1, 2 and 4 (g∞ = 1 − g₁; the Simo /
        /// Puso–Weiss model of [`SimoViscoelastic`] on the isochoric,
        /// for material 1 the deviatoric, stress). 0 (the start value) is
        /// the null value: no relaxation. Material 3 has its own relaxation
        /// (`relaxation_long_term_ratio`) and refuses a positive value.
        relaxation_strength: f64 => RELAXATION_STRENGTH = Declaration::real(
            "relaxation_strength",
            222,
            "1",
            None,
            0.0,
            (0.0, 1.0),
            (false, false),
            "Weight g1 in [0, 1] of one Prony term of time relaxation_time added to the elastic \
             materials 1, 2 and 4 (long-term ratio 1 - g1; Simo's quasi-linear \
             viscoelasticity on the isochoric stress, as material 3; stiffness stays the \
             instantaneous modulus); 0 (the start value): no relaxation. Material 3 has its \
             own relaxation (relaxation_long_term_ratio) and requires 0",
        ),
        /// Uncertainty of the upper-incisor point, m: the incisor (and the
        /// prosthesis tip) is placed at
        /// `incisor_with_prosthesis(prosthesis_thickness + incisor_offset)`,
        /// i.e. moved along the patient's prosthesis direction. 0 (the start
        /// value) is the null value.
        incisor_offset_m: f64 => INCISOR_OFFSET = Declaration::real(
            "incisor_offset",
            223,
            "m",
            Some("cm"),
            0.0,
            (-0.01, 0.02),
            (false, false),
            "Uncertainty of the upper-incisor point, m: the incisor point (eye point of the \
             view, limit of the blade) is the one of a prosthesis of thickness \
             prosthesis_thickness + incisor_offset, along the patient's prosthesis direction; \
             0 (the start value) is the patient's incisor point",
        ),
        /// Stiffness added to the patient's ligament, N/m (the same springs
        /// from the condyles to the dorsum, created if the patient has none).
        /// 0 (the start value) is the null value.
        added_ligament_stiffness_n_per_m: f64 => ADDED_LIGAMENT_STIFFNESS = Declaration::real(
            "added_ligament_stiffness",
            224,
            "N/m",
            None,
            0.0,
            (0.0, 1.0e5),
            (false, false),
            "Stiffness added to the patient's ligament from the condyles to the dorsum \
             (ligament.stiffness_n_per_m), N/m: the same springs, created if the patient has \
             none; 0 (the start value) is the patient's ligament",
        ),
    }
}

impl ModelParameters {
    /// Whether the tongue relaxes (material 3, or `relaxation_strength` > 0):
    /// its history carries the Prony term of the Model Exchange states.
    pub fn relaxes(&self) -> bool {
        self.material == MaterialKind::Viscoelastic || self.relaxation_strength > 0.0
    }

    /// The incisor point's prosthesis thickness: `prosthesis_thickness +
    /// incisor_offset`, m (see [`crate::model::anatomy::Patient::incisor_with_prosthesis`]).
    pub fn incisor_thickness_m(&self) -> f64 {
        self.prosthesis_thickness_m + self.incisor_offset_m
    }

    /// The tongue's material: the selected one, stiffened by `yeoh_c20`
    /// when it is > 0, with the Prony term of `relaxation_strength` when it
    /// is > 0 (with neither, exactly the selected material).
    pub(super) fn material(&self) -> Result<Arc<dyn Material>> {
        let base = self.base_material()?;
        let stiffened: Arc<dyn Material> = if self.yeoh_c20_pa > 0.0 {
            Arc::new(Stiffened::new(base, self.yeoh_c20_pa)?)
        } else {
            base
        };
        let term = |weight: f64| {
            vec![PronyTerm {
                relaxation_time: self.relaxation_time_s,
                weight,
            }]
        };
        Ok(match self.material {
            MaterialKind::Viscoelastic => {
                if self.relaxation_strength > 0.0 {
                    return Err(Error::invalid(
                        Self::RELAXATION_STRENGTH.name,
                        self.relaxation_strength,
                        "0 with material 3 (viscoelastic): it has its own relaxation \
                         (relaxation_long_term_ratio)",
                    ));
                }
                Arc::new(SimoViscoelastic::new(
                    stiffened,
                    self.long_term_ratio,
                    term(1.0 - self.long_term_ratio),
                )?)
            }
            _ if self.relaxation_strength > 0.0 => Arc::new(SimoViscoelastic::new(
                stiffened,
                1.0 - self.relaxation_strength,
                term(self.relaxation_strength),
            )?),
            _ => stiffened,
        })
    }

    /// The selected material without the candidate effects (material 3: its
    /// instantaneous Mooney-Rivlin material, of the `modulus_basis`).
    fn base_material(&self) -> Result<Arc<dyn Material>> {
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
            MaterialKind::StVenantKirchhoff => Arc::new(UncoupledStVenantKirchhoff::new(
                self.stiffness_pa,
                self.poisson_ratio,
            )?),
            MaterialKind::Viscoelastic => Arc::new(match self.modulus_basis {
                ModulusBasis::Instantaneous => mr()?,
                ModulusBasis::LongTerm => {
                    let g = self.long_term_ratio;
                    if !(g > 0.0) {
                        return Err(Error::invalid(
                            Self::LONG_TERM_RATIO.name,
                            g,
                            "a number in (0, 1] when modulus_basis = 2 (long-term): the \
                             instantaneous moduli are the long-term ones divided by it",
                        ));
                    }
                    let relaxed = mr()?;
                    MooneyRivlin::new(relaxed.c10() / g, relaxed.c01() / g, *relaxed.volumetric())?
                }
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::material::{full_response, TimeStep};
    use nalgebra::Matrix3;

    fn visco(basis: ModulusBasis) -> ModelParameters {
        ModelParameters {
            material: MaterialKind::Viscoelastic,
            modulus_basis: basis,
            ..ModelParameters::default()
        }
    }

    /// The full stress of `m` under `f` held from t = 0⁺ (a step of Δt = 0
    /// to `f`, then one of `hold` s at `f`).
    fn held_stress(m: &dyn Material, f: &Matrix3<f64>, hold: f64) -> nalgebra::Vector6<f64> {
        let mut old = vec![0.0; m.history_len()];
        m.init_history(&mut old);
        let mut new = vec![0.0; m.history_len()];
        full_response(m, f, TimeStep { dt: 0.0 }, &old, &mut new);
        std::mem::swap(&mut old, &mut new);
        full_response(m, f, TimeStep { dt: hold }, &old, &mut new).stress
    }

    fn shear() -> Matrix3<f64> {
        Matrix3::new(1.05, 0.2, 0.0, 0.0, 0.97, 0.1, 0.0, 0.0, 0.985)
    }

    /// modulus_basis = 2: held for t ≫ τ (1e9 s against τ = 11 s, so the
    /// unrelaxed fraction γ = τ/Δt ≈ 1e-8), the viscoelastic tongue is the
    /// Mooney-Rivlin tongue of the same stiffness: full stresses within
    /// 1e-6 relative. Its instantaneous response is that of Mooney-Rivlin
    /// of stiffness / g∞ in shear, so stiffer by 1/g∞ = 1/0.7; with
    /// modulus_basis = 1 (the default) the relaxed one is softer instead.
    #[test]
    fn long_term_basis_relaxes_to_mooney_rivlin_of_the_same_stiffness() {
        let f = shear();
        let mr = ModelParameters::default().material().unwrap();
        let s_mr = held_stress(mr.as_ref(), &f, 0.0);
        let long = visco(ModulusBasis::LongTerm).material().unwrap();
        let s_relaxed = held_stress(long.as_ref(), &f, 1e9);
        let rel = (s_relaxed - s_mr).norm() / s_mr.norm();
        assert!(rel < 1e-6, "relaxed vs Mooney-Rivlin: {rel:e}");
        // the instantaneous shear modulus is μ/g∞; the bulk modulus is MR's
        let g = ModelParameters::default().long_term_ratio;
        assert!((long.shear_modulus() - mr.shear_modulus() / g).abs() < 1e-12 * mr.shear_modulus());
        assert_eq!(long.volumetric(), mr.volumetric());
        let s_instant = held_stress(long.as_ref(), &f, 0.0);
        assert!((s_instant - s_mr).norm() > 0.1 * s_mr.norm());
        // the default basis keeps the instantaneous reading: at t = 0⁺ it is MR
        let inst = visco(ModulusBasis::Instantaneous).material().unwrap();
        let s0 = held_stress(inst.as_ref(), &f, 0.0);
        assert!((s0 - s_mr).norm() < 1e-12 * s_mr.norm());
        let s_inf = held_stress(inst.as_ref(), &f, 1e9);
        assert!((s_inf - s_mr).norm() > 0.1 * s_mr.norm());
    }

    /// The whole model: the viscoelastic tongue with modulus_basis = 2 at
    /// 20 N, held for 2 × 1e6 s (≫ τ = 11 s; the unrelaxed fraction of the
    /// last hold is γ = τ/Δt ≈ 1e-5 of a vanishing stress change), is the
    /// Mooney-Rivlin tongue of the same stiffness at 20 N: views within
    /// 1e-7 m, blade angles within 1e-6 relative; right after loading it
    /// is stiffer (a smaller blade angle by more than 1 %).
    #[test]
    fn long_term_basis_model_relaxes_to_mooney_rivlin() {
        use crate::model::{anatomy::Patient, Model};
        let mut mr = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        let o_mr = *mr.step(1.0, 20.0).unwrap();
        let mut ve = Model::new(Patient::default(), visco(ModulusBasis::LongTerm)).unwrap();
        let o_0 = *ve.step(1.0, 20.0).unwrap();
        assert!(o_0.blade_angle_rad < 0.99 * o_mr.blade_angle_rad);
        ve.step(1.0 + 1e6, 20.0).unwrap();
        let o_inf = *ve.step(1.0 + 2e6, 20.0).unwrap();
        assert!(
            (o_inf.view_m - o_mr.view_m).abs() < 1e-7,
            "{} {}",
            o_inf.view_m,
            o_mr.view_m
        );
        let rel = (o_inf.blade_angle_rad - o_mr.blade_angle_rad).abs() / o_mr.blade_angle_rad;
        assert!(rel < 1e-6, "blade angle {rel:e}");
    }

    /// The isochoric stress of `m` under `f` applied at t = 0⁺ (Δt = 0) and
    /// then held for `hold` s.
    fn held_isochoric(m: &dyn Material, f: &Matrix3<f64>, hold: f64) -> nalgebra::Vector6<f64> {
        let mut old = vec![0.0; m.history_len()];
        m.init_history(&mut old);
        let mut new = vec![0.0; m.history_len()];
        m.isochoric(f, TimeStep { dt: 0.0 }, &old, &mut new);
        std::mem::swap(&mut old, &mut new);
        m.isochoric(f, TimeStep { dt: hold }, &old, &mut new).stress
    }

    /// relaxation_strength g₁ = 0.3, τ = 5 s on materials 1 (small strain)
    /// and 2: at t = 0⁺ the isochoric stress is the elastic material's; a
    /// strain held for 5 s gives (0.7 + 0.3/e) of it (exact for a held
    /// strain: the update multiplies **H** by e^{−Δt/τ}), held for 1e9 s
    /// 0.7 of it; both to 1e-12 relative. The full stress relaxes only in
    /// its isochoric part (the volumetric part is the elastic one). With
    /// g₁ = 0 the material is the elastic one (no history).
    #[test]
    fn relaxation_strength_relaxes_the_elastic_materials() {
        let f = shear();
        for material in [MaterialKind::Linear, MaterialKind::MooneyRivlin] {
            let p = |g: f64| ModelParameters {
                material,
                relaxation_strength: g,
                relaxation_time_s: 5.0,
                ..ModelParameters::default()
            };
            let elastic = p(0.0).material().unwrap();
            assert_eq!(elastic.history_len(), 0);
            let relaxing = p(0.3).material().unwrap();
            assert_eq!(relaxing.kinematics(), elastic.kinematics());
            assert_eq!(relaxing.history_len(), 12);
            let s_e = held_isochoric(elastic.as_ref(), &f, 0.0);
            let s_0 = held_isochoric(relaxing.as_ref(), &f, 0.0);
            assert!((s_0 - s_e).norm() < 1e-12 * s_e.norm(), "{material:?}");
            let s_tau = held_isochoric(relaxing.as_ref(), &f, 5.0);
            let at_tau = 0.7 + 0.3 * (-1.0_f64).exp();
            assert!(
                (s_tau - s_e * at_tau).norm() < 1e-12 * s_e.norm(),
                "{material:?}"
            );
            let s_inf = held_isochoric(relaxing.as_ref(), &f, 1e9);
            assert!(
                (s_inf - s_e * 0.7).norm() < 1e-12 * s_e.norm(),
                "{material:?}"
            );
            let full_e = held_stress(elastic.as_ref(), &f, 1e9);
            let full_inf = held_stress(relaxing.as_ref(), &f, 1e9);
            assert!(
                ((full_e - s_e) - (full_inf - s_inf)).norm() < 1e-9 * full_e.norm(),
                "{material:?}"
            );
        }
    }

    /// yeoh_c20 with material 3: the instantaneous (t = 0⁺) isochoric
    /// stress is that of the stiffened Mooney-Rivlin material 2 (1e-12
    /// relative), and it relaxes to g∞ of it; yeoh_c20 changes the stress
    /// (the shear strain of [`shear`] is finite).
    #[test]
    fn yeoh_c20_is_inside_the_relaxation_of_material_3() {
        let f = shear();
        let c20 = 2e4;
        let mr = ModelParameters {
            yeoh_c20_pa: c20,
            ..ModelParameters::default()
        };
        let ve = ModelParameters {
            material: MaterialKind::Viscoelastic,
            ..mr.clone()
        };
        let s_mr = held_isochoric(mr.material().unwrap().as_ref(), &f, 0.0);
        let plain = held_isochoric(
            ModelParameters::default().material().unwrap().as_ref(),
            &f,
            0.0,
        );
        assert!((s_mr - plain).norm() > 1e-3 * plain.norm());
        let m = ve.material().unwrap();
        let s0 = held_isochoric(m.as_ref(), &f, 0.0);
        assert!((s0 - s_mr).norm() < 1e-12 * s_mr.norm());
        let s_inf = held_isochoric(m.as_ref(), &f, 1e9);
        assert!((s_inf - s_mr * ve.long_term_ratio).norm() < 1e-9 * s_mr.norm());
    }

    /// For the elastic materials the basis changes nothing (bit-identical
    /// stresses), and g∞ = 0 with the long-term basis is refused, naming
    /// `relaxation_long_term_ratio`; a basis code outside 1..2 is refused
    /// naming `modulus_basis` and the allowed range.
    #[test]
    fn basis_is_irrelevant_for_elastic_materials_and_checked() {
        let f = shear();
        for kind in [
            MaterialKind::Linear,
            MaterialKind::MooneyRivlin,
            MaterialKind::StVenantKirchhoff,
        ] {
            let p = |b| ModelParameters {
                material: kind,
                modulus_basis: b,
                ..ModelParameters::default()
            };
            let a = held_stress(
                p(ModulusBasis::Instantaneous).material().unwrap().as_ref(),
                &f,
                1.0,
            );
            let b = held_stress(
                p(ModulusBasis::LongTerm).material().unwrap().as_ref(),
                &f,
                1.0,
            );
            assert_eq!(a, b, "{kind:?}");
        }
        let p = ModelParameters {
            long_term_ratio: 0.0,
            ..visco(ModulusBasis::LongTerm)
        };
        match p.material() {
            Err(Error::InvalidParameter { field, .. }) => {
                assert_eq!(field, "relaxation_long_term_ratio")
            }
            other => panic!("expected an error, got {other:?}"),
        }
        let mut p = ModelParameters::default();
        let e = p.set("modulus_basis", &Scalar::Integer(3)).unwrap_err();
        assert!(
            e.to_string().contains("modulus_basis") && e.to_string().contains("[1, 2]"),
            "{e}"
        );
        assert!(p.set("modulus_basis", &Scalar::Integer(2)).unwrap());
        assert_eq!(p.modulus_basis, ModulusBasis::LongTerm);
        assert_eq!(
            ModelParameters::default().modulus_basis,
            ModulusBasis::Instantaneous
        );
        // material code 4 is St Venant-Kirchhoff; 5 is refused naming the field
        assert_eq!(
            MaterialKind::from_code(4).unwrap(),
            MaterialKind::StVenantKirchhoff
        );
        assert_eq!(MaterialKind::StVenantKirchhoff.code(), 4);
        let e = MaterialKind::from_code(5).unwrap_err();
        assert!(e.to_string().contains("material"), "{e}");
        let svk = ModelParameters {
            material: MaterialKind::StVenantKirchhoff,
            ..ModelParameters::default()
        };
        assert_eq!(
            svk.material().unwrap().name(),
            "st-venant-kirchhoff-uncoupled"
        );
    }
}
