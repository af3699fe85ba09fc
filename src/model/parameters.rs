//! The parameters of a laryngoscopy simulation and the tongue's material.

use crate::engine::material::{
    LinearElastic, Material, MooneyRivlin, PronyTerm, SimoViscoelastic, VolumetricKind,
};
use crate::error::{check_range, Error, Result};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The tongue's constitutive model (the paper's five configurations are
/// linear, Mooney-Rivlin, and viscoelastic with τ = 1, 11 or 111 s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaterialKind {
    /// Small-strain linear elastic (E, ν), B-bar element.
    Linear,
    /// Uncoupled Mooney-Rivlin, C10 + C01 = μ/2, C01 = R C10.
    MooneyRivlin,
    /// Mooney-Rivlin with one Simo Prony term (τ, g∞).
    Viscoelastic,
}

impl MaterialKind {
    /// The FMU's enumeration value (1, 2, 3).
    pub fn code(self) -> i32 {
        match self {
            MaterialKind::Linear => 1,
            MaterialKind::MooneyRivlin => 2,
            MaterialKind::Viscoelastic => 3,
        }
    }

    /// From the FMU's enumeration value.
    pub fn from_code(c: i32) -> Result<Self> {
        match c {
            1 => Ok(MaterialKind::Linear),
            2 => Ok(MaterialKind::MooneyRivlin),
            3 => Ok(MaterialKind::Viscoelastic),
            _ => Err(Error::invalid(
                "material",
                c,
                "1 (linear), 2 (Mooney-Rivlin) or 3 (viscoelastic)",
            )),
        }
    }
}

/// Parameters of a laryngoscopy simulation (SI units). The defaults are the
/// paper's Fig. 19 configuration: Mooney-Rivlin, 3e6 dyn/cm² = 3e5 Pa.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelParameters {
    /// Constitutive model.
    pub material: MaterialKind,
    /// Small-strain Young's modulus E of the tongue, Pa (the paper's
    /// "stiffness", 0 to 14e6 dyn/cm² = 1.4e6 Pa; Fig. 19: 3e5 Pa). For the
    /// viscoelastic model it is the instantaneous modulus.
    pub stiffness_pa: f64,
    /// Poisson's ratio: 0.49 (paper §3).
    pub poisson_ratio: f64,
    /// C01/C10 of the Mooney-Rivlin model: 0.1 (the paper names no value;
    /// fits of vulcanised rubber, the paper's surrogate for the tongue,
    /// give C01/C10 ≈ 0.05–0.3).
    pub c01_ratio: f64,
    /// Relaxation time τ of the viscoelastic model, s (the paper: 1, 11, 111).
    pub relaxation_time_s: f64,
    /// Long-term ratio g∞ of the relaxation function g∞ + (1 − g∞) e^{−t/τ}:
    /// 0.7. The paper's "decay factor of 70% of the peak value" is
    /// ambiguous; Hastings et al. (1996) measured laryngoscopy forces
    /// relaxing monoexponentially *to* about 70 % of the peak, so the
    /// default relaxes the modulus to 70 %.
    pub long_term_ratio: f64,
    /// Thickness of a prosthesis on the upper incisors, m: 0 (easy case) or
    /// 0.015 (the paper's difficult case).
    pub prosthesis_thickness_m: f64,
    /// Mesh refinement factor (1 = 7 × 8 × 5 = 280 bricks).
    pub mesh_refinement: usize,
}

impl Default for ModelParameters {
    fn default() -> Self {
        Self {
            material: MaterialKind::MooneyRivlin,
            stiffness_pa: 3.0e5,
            poisson_ratio: 0.49,
            c01_ratio: 0.1,
            relaxation_time_s: 11.0,
            long_term_ratio: 0.7,
            prosthesis_thickness_m: 0.0,
            mesh_refinement: 1,
        }
    }
}

impl ModelParameters {
    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<()> {
        check_range("stiffness", self.stiffness_pa, 0.0, 1e9, (true, false))?;
        check_range("poisson_ratio", self.poisson_ratio, -1.0, 0.5, (true, true))?;
        check_range(
            "mooney_rivlin_c01_ratio",
            self.c01_ratio,
            0.0,
            100.0,
            (false, false),
        )?;
        check_range(
            "relaxation_time",
            self.relaxation_time_s,
            0.0,
            1e6,
            (true, false),
        )?;
        check_range(
            "relaxation_long_term_ratio",
            self.long_term_ratio,
            0.0,
            1.0,
            (false, false),
        )?;
        check_range(
            "prosthesis_thickness",
            self.prosthesis_thickness_m,
            0.0,
            0.05,
            (false, false),
        )?;
        if self.mesh_refinement == 0 || self.mesh_refinement > 6 {
            return Err(Error::invalid(
                "mesh_refinement",
                self.mesh_refinement,
                "an integer in [1, 6]",
            ));
        }
        Ok(())
    }

    pub(super) fn material(&self) -> Result<Arc<dyn Material>> {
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
            MaterialKind::Viscoelastic => Arc::new(SimoViscoelastic::new(
                mr()?,
                self.long_term_ratio,
                vec![PronyTerm {
                    relaxation_time: self.relaxation_time_s,
                    weight: 1.0 - self.long_term_ratio,
                }],
            )?),
        })
    }
}
