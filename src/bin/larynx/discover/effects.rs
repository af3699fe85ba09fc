//! The library of candidate effects: each one or two FMU parameters of the
//! model, absent at a null value, so that the base model is the candidate
//! with its parameters at their nulls (nested models: the likelihood-ratio
//! and BIC comparisons of [`super::decide`] apply).

use laryngoscopy::error::{Error, Result};
use laryngoscopy::model::{ModelParameters, Scalar};

/// How a parameter is moved by the optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear between the bounds (a sine map keeps it inside).
    Linear,
    /// Logarithmic between the (positive) bounds.
    Log,
}

/// One fitted parameter: an FMU parameter of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// The FMU name (`ModelParameters::set`).
    pub name: &'static str,
    /// The unit (SI).
    pub unit: &'static str,
    /// Bounds of the fit.
    pub bounds: (f64, f64),
    /// The value at which the effect is absent (None: a base parameter, or
    /// a parameter that only matters when another is not null).
    pub null: Option<f64>,
    /// Where a fit starts.
    pub start: f64,
    /// Optimiser coordinate.
    pub scale: Scale,
    /// A typical magnitude, for finite differences and reports.
    pub typical: f64,
}

impl ParamSpec {
    /// Sets this parameter on `p`.
    pub fn apply(&self, p: &mut ModelParameters, v: f64) -> Result<()> {
        if p.set(self.name, &Scalar::Real(v))? {
            Ok(())
        } else {
            Err(Error::Unsupported(format!(
                "the model has no FMU parameter `{}`",
                self.name
            )))
        }
    }
}

/// A candidate effect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effect {
    /// Short name, as reported and in `summary.json`.
    pub name: &'static str,
    /// What it is, in words.
    pub description: &'static str,
    /// Its parameters; the first is the one whose null means "absent".
    pub params: &'static [ParamSpec],
    /// What the data must contain to see it.
    pub needs: &'static str,
}

impl Effect {
    /// The parameter whose null value switches the effect off.
    pub fn switch(&self) -> &ParamSpec {
        &self.params[0]
    }
}

/// The base parameter every fit has: the tongue's stiffness (Young's
/// modulus, Pa).
pub const STIFFNESS: ParamSpec = ParamSpec {
    name: "stiffness",
    unit: "Pa",
    bounds: (1.0e4, 1.0e7),
    null: None,
    start: 3.0e5,
    scale: Scale::Log,
    typical: 3.0e5,
};

/// Stress relaxation: one Prony term of weight g₁ and time τ on the base
/// material (Simo 1987; the paper's viscoelastic variants, τ = 1, 11, 111 s).
pub const RELAXATION: Effect = Effect {
    name: "relaxation",
    description: "stress relaxation: a Prony term of weight relaxation_strength and time \
                  relaxation_time on the base material (Simo 1987)",
    params: &[
        ParamSpec {
            name: "relaxation_strength",
            unit: "1",
            bounds: (0.0, 0.9),
            null: Some(0.0),
            start: 0.15,
            scale: Scale::Linear,
            typical: 0.3,
        },
        ParamSpec {
            name: "relaxation_time",
            unit: "s",
            bounds: (0.3, 300.0),
            null: None,
            start: 8.0,
            scale: Scale::Log,
            typical: 10.0,
        },
    ],
    needs: "a hold at constant force (creep) or two loading rates",
};

/// Strain stiffening: Yeoh's second-order term C20 (Ī₁ − 3)² on the base
/// material (a published tongue fit: C20 = 486 Pa, Gérard et al. 2005).
pub const STIFFENING: Effect = Effect {
    name: "stiffening",
    description: "strain stiffening: Yeoh's term yeoh_c20 (I1bar - 3)^2 added to the base \
                  material's energy (tongue: 486 Pa, Gerard et al. 2005)",
    params: &[ParamSpec {
        name: "yeoh_c20",
        unit: "Pa",
        bounds: (0.0, 2.0e5),
        null: Some(0.0),
        start: 2.0e3,
        scale: Scale::Linear,
        typical: 1.0e4,
    }],
    needs: "loads over a wide range (the slope of the angle against force at high force)",
};

/// An offset of the incisor (or prosthesis) point from its nominal place:
/// moves the eye point (and the incisor fulcrum of the blade).
pub const INCISOR_OFFSET: Effect = Effect {
    name: "incisor_offset",
    description: "an offset of the incisor / prosthesis point along the prosthesis direction \
                  (incisor_offset): moves the eye point",
    params: &[ParamSpec {
        name: "incisor_offset",
        unit: "m",
        bounds: (-0.01, 0.02),
        null: Some(0.0),
        start: 0.001,
        scale: Scale::Linear,
        typical: 0.003,
    }],
    needs: "the view and the blade angle observed together",
};

/// Blade-tongue friction: a regularised Coulomb law in the contact.
pub const FRICTION: Effect = Effect {
    name: "friction",
    description: "blade-tongue friction: regularised Coulomb law of coefficient \
                  blade_friction_coefficient in the blade contact",
    params: &[ParamSpec {
        name: "blade_friction_coefficient",
        unit: "1",
        // soft-tissue on steel is about 0.1-0.5; above 0.6 the contact
        // mostly sticks and runs slow down (more Newton iterations)
        bounds: (0.0, 0.6),
        null: Some(0.0),
        start: 0.05,
        scale: Scale::Linear,
        typical: 0.2,
    }],
    needs: "loading and unloading (hysteresis) at two rates with a hold",
};

/// A stiffer hyoid ligament: added to the patient's ligament springs.
pub const LIGAMENT: Effect = Effect {
    name: "ligament",
    description: "a hyoid ligament stiffness (added_ligament_stiffness, N/m) in parallel with \
                  the tongue",
    params: &[ParamSpec {
        name: "added_ligament_stiffness",
        unit: "N/m",
        bounds: (0.0, 5.0e4),
        null: Some(0.0),
        start: 500.0,
        scale: Scale::Linear,
        typical: 2.0e3,
    }],
    needs: "a quantity that separates the ligament's stiffness from the tongue's (it is parallel \
            stiffness: blade angle and view alone do not)",
};

/// Every candidate, in the order they are tried.
pub const LIBRARY: [Effect; 5] = [RELAXATION, STIFFENING, INCISOR_OFFSET, FRICTION, LIGAMENT];

/// A candidate by name.
pub fn by_name(name: &str) -> Option<Effect> {
    LIBRARY.into_iter().find(|e| e.name == name)
}
