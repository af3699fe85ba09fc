//! Isotropic linear elasticity (small strain), in the deviatoric/volumetric
//! split used by every material of this crate.
//!
//! With the infinitesimal strain **ε** = sym(**F** − **I**) = sym(∇**u**)
//! (the element passes **F** = **I** + ∇**u**), the strain energy is
//!
//! ```text
//! ψ(ε) = μ dev ε : dev ε + ½ κ (tr ε)²,   dev ε = ε − ⅓ (tr ε) I,
//! μ = E / (2(1 + ν)),   κ = E / (3(1 − 2ν)).
//! ```
//!
//! [`Material::isochoric`] returns the deviatoric part only,
//!
//! ```text
//! ψ_dev = μ dev ε : dev ε,   σ_dev = 2μ dev ε,   ℂ_dev = 2μ (𝕀 − ⅓ I ⊗ I),
//! ```
//!
//! (𝕀 = [`tensor::sym_identity`] in Voigt form, so that ℂ_dev applied to the
//! engineering-shear strain vector gives 2μ dev ε), and the volumetric part
//! U(θ) = ½ κ (θ − 1)², θ = 1 + tr **ε**, is the quadratic [`Volumetric`]
//! evaluated by the element. Summed ([`super::full_response`]) they give
//! Hooke's law exactly:
//!
//! ```text
//! σ = λ (tr ε) I + 2μ ε,   λ = κ − ⅔ μ = E ν / ((1 + ν)(1 − 2ν)).
//! ```

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::tensor::{identity_voigt, sym_identity, to_voigt_strain, to_voigt_stress};
use super::volumetric::{bulk_modulus, shear_modulus};
use super::{IsoResponse, Kinematics, Material, TimeStep, Volumetric};
use crate::error::{check_range, Result};

/// Isotropic linear-elastic material for the small-strain kinematics.
///
/// The volumetric part is always the quadratic U(θ) = ½ κ (θ − 1)² with
/// κ = E / (3(1 − 2ν)), so it is not stored in the serialised form: a
/// `LinearElastic` (de)serialises as `{ youngs_modulus, poisson_ratio }` and
/// deserialisation goes through [`LinearElastic::new`] (validated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "LinearElasticDef", into = "LinearElasticDef")]
pub struct LinearElastic {
    youngs_modulus: f64,
    poisson_ratio: f64,
    volumetric: Volumetric,
}

/// Serialised form of [`LinearElastic`].
#[derive(Debug, Clone, Serialize, Deserialize)]
struct LinearElasticDef {
    youngs_modulus: f64,
    poisson_ratio: f64,
}

impl TryFrom<LinearElasticDef> for LinearElastic {
    type Error = crate::error::Error;
    fn try_from(d: LinearElasticDef) -> Result<Self> {
        Self::new(d.youngs_modulus, d.poisson_ratio)
    }
}

impl From<LinearElastic> for LinearElasticDef {
    fn from(m: LinearElastic) -> Self {
        Self {
            youngs_modulus: m.youngs_modulus,
            poisson_ratio: m.poisson_ratio,
        }
    }
}

impl LinearElastic {
    /// Material with Young's modulus `e` > 0 (Pa) and Poisson's ratio
    /// −1 < `nu` < ½.
    pub fn new(e: f64, nu: f64) -> Result<Self> {
        check_range("youngs_modulus", e, 0.0, f64::INFINITY, (true, true))?;
        check_range("poisson_ratio", nu, -1.0, 0.5, (true, true))?;
        Ok(Self {
            youngs_modulus: e,
            poisson_ratio: nu,
            volumetric: Volumetric::quadratic(bulk_modulus(e, nu)),
        })
    }

    /// Young's modulus E in Pa.
    pub fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }

    /// Poisson's ratio ν.
    pub fn poisson_ratio(&self) -> f64 {
        self.poisson_ratio
    }

    /// First Lamé parameter λ = κ − ⅔ μ = Eν / ((1 + ν)(1 − 2ν)).
    pub fn lame_lambda(&self) -> f64 {
        self.volumetric.bulk_modulus - 2.0 / 3.0 * self.shear_modulus()
    }
}

impl Material for LinearElastic {
    fn name(&self) -> &'static str {
        "linear-elastic"
    }

    fn kinematics(&self) -> Kinematics {
        Kinematics::Small
    }

    fn volumetric(&self) -> &Volumetric {
        &self.volumetric
    }

    fn shear_modulus(&self) -> f64 {
        shear_modulus(self.youngs_modulus, self.poisson_ratio)
    }

    /// Deviatoric response at **F** = **I** + ∇**u**: the Cauchy stress
    /// 2μ dev **ε** and its (constant) tangent. Time and history are unused.
    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> IsoResponse {
        let mu = self.shear_modulus();
        let grad_u = f - Matrix3::identity();
        let eps = 0.5 * (grad_u + grad_u.transpose());
        let dev = eps - Matrix3::identity() * (eps.trace() / 3.0);
        // μ dev ε : dev ε, with engineering shears in the strain vector.
        let energy = mu * to_voigt_stress(&dev).dot(&to_voigt_strain(&dev));
        let m = identity_voigt();
        IsoResponse {
            energy,
            stress: to_voigt_stress(&dev) * (2.0 * mu),
            tangent: (sym_identity() - m * m.transpose() / 3.0) * (2.0 * mu),
        }
    }

    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> (f64, super::Stress) {
        let mu = self.shear_modulus();
        let grad_u = f - Matrix3::identity();
        let eps = 0.5 * (grad_u + grad_u.transpose());
        let dev = eps - Matrix3::identity() * (eps.trace() / 3.0);
        let s = to_voigt_stress(&dev);
        (mu * s.dot(&to_voigt_strain(&dev)), s * (2.0 * mu))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::material::full_response;
    use crate::error::Error;

    fn field_of(r: Result<LinearElastic>) -> String {
        match r {
            Err(Error::InvalidParameter { field, .. }) => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    fn grad_u() -> Matrix3<f64> {
        1e-3 * Matrix3::new(1.0, 2.0, -0.5, 0.3, -1.5, 0.7, -0.2, 1.1, 0.4)
    }

    #[test]
    fn validation_names_the_field() {
        assert_eq!(field_of(LinearElastic::new(0.0, 0.3)), "youngs_modulus");
        assert_eq!(field_of(LinearElastic::new(-1.0, 0.3)), "youngs_modulus");
        assert_eq!(
            field_of(LinearElastic::new(f64::NAN, 0.3)),
            "youngs_modulus"
        );
        assert_eq!(field_of(LinearElastic::new(1.0, 0.5)), "poisson_ratio");
        assert_eq!(field_of(LinearElastic::new(1.0, -1.0)), "poisson_ratio");
        assert_eq!(
            field_of(LinearElastic::new(1.0, f64::INFINITY)),
            "poisson_ratio"
        );
        assert!(LinearElastic::new(1.0, 0.499).is_ok());
        assert!(LinearElastic::new(1.0, -0.99).is_ok());
    }

    #[test]
    fn moduli() {
        // Tolerance 1e-12 relative: closed-form expressions, rounding only.
        let m = LinearElastic::new(6000.0, 0.25).unwrap();
        assert_eq!(m.kinematics(), Kinematics::Small);
        assert!((m.shear_modulus() - 2400.0).abs() < 1e-12 * 2400.0);
        assert!((m.volumetric().bulk_modulus - 4000.0).abs() < 1e-12 * 4000.0);
        assert!((m.lame_lambda() - 2400.0).abs() < 1e-12 * 2400.0);
        assert_eq!(
            m.volumetric().kind,
            crate::engine::material::VolumetricKind::Quadratic
        );
    }

    #[test]
    fn full_response_is_hookes_law() {
        // Tolerance 1e-12 relative to |σ|: both sides are the same linear
        // map evaluated in a different order, so only rounding differs.
        let (e, nu) = (15e3, 0.45);
        let m = LinearElastic::new(e, nu).unwrap();
        let mu = e / (2.0 * (1.0 + nu));
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let h = grad_u();
        let eps = 0.5 * (h + h.transpose());
        let sigma = Matrix3::identity() * (lambda * eps.trace()) + eps * (2.0 * mu);
        let r = full_response(
            &m,
            &(Matrix3::identity() + h),
            TimeStep { dt: 0.0 },
            &[],
            &mut [],
        );
        let expected = to_voigt_stress(&sigma);
        assert!((r.stress - expected).norm() < 1e-12 * expected.norm());
        // Tangent: D · ε_voigt = σ and D is Hooke's matrix.
        let eps_v = to_voigt_strain(&eps);
        assert!((r.tangent * eps_v - expected).norm() < 1e-12 * expected.norm());
        let mut hooke = nalgebra::Matrix6::zeros();
        for i in 0..3 {
            for j in 0..3 {
                hooke[(i, j)] = lambda;
            }
            hooke[(i, i)] += 2.0 * mu;
            hooke[(i + 3, i + 3)] = mu;
        }
        assert!((r.tangent - hooke).norm() < 1e-12 * hooke.norm());
        // Energy ψ = ½ σ : ε for a quadratic energy.
        let psi = 0.5 * expected.dot(&eps_v);
        assert!((r.energy - psi).abs() < 1e-12 * psi);
    }

    #[test]
    fn deviatoric_part_is_traceless_and_zero_at_identity() {
        // Tolerance 1e-12 relative to |σ_dev| (rounding only).
        let m = LinearElastic::new(15e3, 0.3).unwrap();
        let r = m.isochoric(
            &(Matrix3::identity() + grad_u()),
            TimeStep { dt: 0.0 },
            &[],
            &mut [],
        );
        let tr = r.stress[0] + r.stress[1] + r.stress[2];
        assert!(tr.abs() < 1e-12 * r.stress.norm());
        // A pure dilatation has no deviatoric response.
        let r = m.isochoric(
            &(Matrix3::identity() * 1.01),
            TimeStep { dt: 0.0 },
            &[],
            &mut [],
        );
        assert!(r.stress.norm() < 1e-12 * m.shear_modulus() * 0.01);
        assert!(r.energy.abs() < 1e-12 * m.shear_modulus() * 1e-4);
        let r = m.isochoric(&Matrix3::identity(), TimeStep { dt: 0.0 }, &[], &mut []);
        assert_eq!(r.stress.norm(), 0.0);
        assert_eq!(r.energy, 0.0);
    }

    #[test]
    fn serde_round_trip_validates() {
        let m = LinearElastic::new(15e3, 0.3).unwrap();
        let s = serde_json::to_string(&m).unwrap();
        assert_eq!(s, r#"{"youngs_modulus":15000.0,"poisson_ratio":0.3}"#);
        assert_eq!(serde_json::from_str::<LinearElastic>(&s).unwrap(), m);
        let bad = r#"{"youngs_modulus":15000.0,"poisson_ratio":0.5}"#;
        let err = serde_json::from_str::<LinearElastic>(bad).unwrap_err();
        assert!(err.to_string().contains("poisson_ratio"), "{err}");
    }
}
