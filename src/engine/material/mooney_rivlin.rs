//! Uncoupled Mooney-Rivlin (and neo-Hookean) hyperelasticity.
//!
//! # Energy
//! ψ(**C**) = ψ_iso(**C̄**) + U(J), with the isochoric part
//!
//! ```text
//! ψ_iso = C₁₀ (Ī₁ − 3) + C₀₁ (Ī₂ − 3),   Ī₁ = J^{-2/3} I₁,   Ī₂ = J^{-4/3} I₂,
//! I₁ = tr C,   I₂ = ½ (I₁² − C : C),   J = det F.
//! ```
//!
//! C₀₁ = 0 is the neo-Hookean model. The small-strain shear modulus is
//! μ = 2(C₁₀ + C₀₁). [`Material::isochoric`] returns ψ_iso, **S**_iso and
//! ℂ_iso only; U(J) is the [`Volumetric`] function evaluated by the element.
//!
//! # Stress
//! Following Holzapfel (2000), *Nonlinear Solid Mechanics*, §6.6, with the
//! fictitious stress **S̄** = 2 ∂ψ_iso/∂**C̄**:
//!
//! ```text
//! S_iso = J^{-2/3} DEV S̄ = J^{-2/3} [S̄ − ⅓ (S̄ : C) C⁻¹],
//!    S̄ = 2 [(C₁₀ + Ī₁ C₀₁) I − C₀₁ C̄].
//! ```
//!
//! With a = 2 C₁₀ J^{-2/3} and b = 2 C₀₁ J^{-4/3} this is
//!
//! ```text
//! S_iso = X − ⅓ (X : C) C⁻¹,   X = J^{-2/3} S̄ = a I + b (I₁ I − C),   X : C = a I₁ + 2b I₂.
//! ```
//!
//! # Tangent
//! Holzapfel's (6.168),
//!
//! ```text
//! ℂ_iso = ℙ : ℂ̄ : ℙᵀ + ⅔ (X : C) ℙ̃ − ⅔ (C⁻¹ ⊗ S_iso + S_iso ⊗ C⁻¹),
//!     ℙ = 𝕀 − ⅓ C⁻¹ ⊗ C,   ℙ̃ = C⁻¹ ⊙ C⁻¹ − ⅓ C⁻¹ ⊗ C⁻¹,
//!     ℂ̄ = 4 J^{-4/3} ∂²ψ_iso/∂C̄∂C̄ = 4 C₀₁ J^{-4/3} (I ⊗ I − 𝕀),
//! ```
//!
//! expands for this energy (equivalently: differentiate **S**_iso directly
//! in I₁, I₂ and J, with ∂C⁻¹/∂C = −C⁻¹ ⊙ C⁻¹ and ∂J/∂C = ½ J C⁻¹) to
//!
//! ```text
//! ℂ_iso = −⅔ (G ⊗ C⁻¹ + C⁻¹ ⊗ G) + (2/9) (G : C) C⁻¹ ⊗ C⁻¹
//!         + ⅔ (X : C) C⁻¹ ⊙ C⁻¹ + 2b (I ⊗ I − 𝕀),
//!     G = a I + 2b (I₁ I − C),   G : C = a I₁ + 4b I₂,
//! ```
//!
//! which is what is implemented: a few outer products of 6-vectors, no 6×6
//! matrix products and no heap allocation. (A ⊙ A)_{ijkl} =
//! ½ (A_ik A_jl + A_il A_jk) ([`tensor::odot`]) and 𝕀 = I ⊙ I
//! ([`tensor::sym_identity`]) in the Voigt convention of [`crate::engine::material`].

use nalgebra::{Matrix3, Matrix6, Vector6};
use serde::{Deserialize, Serialize};

use super::tensor::{self, identity_voigt, sym_identity, to_voigt_stress};
use super::volumetric::{bulk_modulus, shear_modulus};
use super::{IsoResponse, Material, Stress, TimeStep, Volumetric, VolumetricKind};
use crate::error::{check_range, Error, Result};

/// Uncoupled Mooney-Rivlin material ψ = C₁₀(Ī₁ − 3) + C₀₁(Ī₂ − 3) + U(J).
///
/// (De)serialises as `{ c10, c01, volumetric: { bulk_modulus, kind } }`;
/// deserialisation goes through [`MooneyRivlin::new`] (validated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MooneyRivlinDef", into = "MooneyRivlinDef")]
pub struct MooneyRivlin {
    c10: f64,
    c01: f64,
    volumetric: Volumetric,
}

/// Serialised form of [`MooneyRivlin`].
#[derive(Debug, Clone, Serialize, Deserialize)]
struct MooneyRivlinDef {
    c10: f64,
    c01: f64,
    volumetric: Volumetric,
}

impl TryFrom<MooneyRivlinDef> for MooneyRivlin {
    type Error = Error;
    fn try_from(d: MooneyRivlinDef) -> Result<Self> {
        Self::new(d.c10, d.c01, d.volumetric)
    }
}

impl From<MooneyRivlin> for MooneyRivlinDef {
    fn from(m: MooneyRivlin) -> Self {
        Self {
            c10: m.c10,
            c01: m.c01,
            volumetric: m.volumetric,
        }
    }
}

impl MooneyRivlin {
    /// Material with constants `c10` ≥ 0, `c01` ≥ 0 (Pa), C₁₀ + C₀₁ > 0, and
    /// the volumetric function `volumetric` (bulk modulus κ > 0).
    pub fn new(c10: f64, c01: f64, volumetric: Volumetric) -> Result<Self> {
        check_range("c10", c10, 0.0, f64::INFINITY, (false, true))?;
        check_range("c01", c01, 0.0, f64::INFINITY, (false, true))?;
        // Both are finite and ≥ 0 here, so this rejects exactly c10 = c01 = 0.
        if c10 + c01 <= 0.0 {
            return Err(Error::invalid(
                "c10 + c01",
                c10 + c01,
                "a positive number (c10 and c01 must not both be zero)",
            ));
        }
        check_range(
            "bulk_modulus",
            volumetric.bulk_modulus,
            0.0,
            f64::INFINITY,
            (true, true),
        )?;
        Ok(Self {
            c10,
            c01,
            volumetric,
        })
    }

    /// Material matching the small-strain moduli of Young's modulus `e` > 0
    /// and Poisson's ratio −1 < `nu` < ½, with C₀₁ = R C₁₀,
    /// R = `c01_ratio` ≥ 0 (R = 0 is neo-Hookean):
    ///
    /// ```text
    /// μ = E / (2(1 + ν)) = 2(C₁₀ + C₀₁),   C₁₀ = μ / (2(1 + R)),   C₀₁ = R C₁₀,
    /// κ = E / (3(1 − 2ν)).
    /// ```
    ///
    /// In the incompressible limit ν → ½ this is μ = E/3, i.e. the relation
    /// E = 6(C₁₀ + C₀₁) used for the tongue tissue of Rodrigues et al.
    pub fn from_young(e: f64, nu: f64, c01_ratio: f64, kind: VolumetricKind) -> Result<Self> {
        check_range("youngs_modulus", e, 0.0, f64::INFINITY, (true, true))?;
        check_range("poisson_ratio", nu, -1.0, 0.5, (true, true))?;
        check_range("c01_ratio", c01_ratio, 0.0, f64::INFINITY, (false, true))?;
        let c10 = 0.5 * shear_modulus(e, nu) / (1.0 + c01_ratio);
        Self::new(
            c10,
            c01_ratio * c10,
            Volumetric {
                bulk_modulus: bulk_modulus(e, nu),
                kind,
            },
        )
    }

    /// Neo-Hookean material ψ = ½ μ (Ī₁ − 3) + U(J): shear modulus `mu` > 0,
    /// bulk modulus `kappa` > 0 (Pa).
    pub fn neo_hookean(mu: f64, kappa: f64, kind: VolumetricKind) -> Result<Self> {
        check_range("shear_modulus", mu, 0.0, f64::INFINITY, (true, true))?;
        check_range("bulk_modulus", kappa, 0.0, f64::INFINITY, (true, true))?;
        Self::new(
            0.5 * mu,
            0.0,
            Volumetric {
                bulk_modulus: kappa,
                kind,
            },
        )
    }

    /// C₁₀ in Pa.
    pub fn c10(&self) -> f64 {
        self.c10
    }

    /// C₀₁ in Pa.
    pub fn c01(&self) -> f64 {
        self.c01
    }

    /// The quantities both the stress and the tangent paths need: **C**,
    /// **C**⁻¹, I₁, I₂, the energy and the coefficients a = 2C₁₀J^{-2/3},
    /// b = 2C₀₁J^{-4/3}, x_c = a I₁ + 2b I₂; `None` for J ≤ 0 or a singular
    /// **C**.
    fn invariants(&self, f: &Matrix3<f64>) -> Option<Invariants> {
        let j = f.determinant();
        let c = f.transpose() * f;
        let cinv = match c.try_inverse() {
            Some(ci) if j > 0.0 => ci,
            _ => return None,
        };
        let i1 = c.trace();
        let i2 = 0.5 * (i1 * i1 - c.component_mul(&c).sum());
        let j_m23 = j_minus_two_thirds(j);
        let j_m43 = j_m23 * j_m23; // J^{-4/3}
        let energy = self.c10 * (j_m23 * i1 - 3.0) + self.c01 * (j_m43 * i2 - 3.0);
        let a = 2.0 * self.c10 * j_m23;
        let b = 2.0 * self.c01 * j_m43;
        Some(Invariants {
            c,
            cinv,
            i1,
            i2,
            energy,
            a,
            b,
            x_c: a * i1 + 2.0 * b * i2,
        })
    }

    /// Isochoric energy and stress alone (the terms of
    /// [`MooneyRivlin::isochoric_response`] without the tangent).
    pub fn isochoric_energy_stress(&self, f: &Matrix3<f64>) -> (f64, Stress) {
        let Some(Invariants {
            c,
            cinv,
            i1,
            energy,
            a,
            b,
            x_c,
            ..
        }) = self.invariants(f)
        else {
            return (f64::NAN, Vector6::repeat(f64::NAN));
        };
        // S = a I + b (I₁ I − C) − (x_c/3) C⁻¹
        let diag = a + b * i1;
        let stress = Vector6::new(
            diag - b * c[(0, 0)] - x_c / 3.0 * cinv[(0, 0)],
            diag - b * c[(1, 1)] - x_c / 3.0 * cinv[(1, 1)],
            diag - b * c[(2, 2)] - x_c / 3.0 * cinv[(2, 2)],
            -b * c[(0, 1)] - x_c / 3.0 * cinv[(0, 1)],
            -b * c[(1, 2)] - x_c / 3.0 * cinv[(1, 2)],
            -b * c[(0, 2)] - x_c / 3.0 * cinv[(0, 2)],
        );
        (energy, stress)
    }

    /// Isochoric energy, stress and tangent at deformation gradient `f` (see
    /// the module documentation). For J = det **F** ≤ 0 every entry is NaN,
    /// which the solver treats as divergence.
    pub fn isochoric_response(&self, f: &Matrix3<f64>) -> IsoResponse {
        let Some(Invariants {
            c,
            cinv,
            i1,
            i2,
            energy,
            a,
            b,
            x_c,
        }) = self.invariants(f)
        else {
            return nan_response();
        };
        let eye = identity_voigt();
        let ci = to_voigt_stress(&cinv);
        // I₁ I − C in Voigt form.
        let k = eye * i1 - to_voigt_stress(&c);
        let x = eye * a + k * b;
        let g = eye * a + k * (2.0 * b);
        let g_c = a * i1 + 4.0 * b * i2;

        let stress = x - ci * (x_c / 3.0);
        let tangent: Matrix6<f64> = -(g * ci.transpose() + ci * g.transpose()) * (2.0 / 3.0)
            + ci * ci.transpose() * (2.0 / 9.0 * g_c)
            + tensor::odot(&cinv) * (2.0 / 3.0 * x_c)
            + (eye * eye.transpose() - sym_identity()) * (2.0 * b);
        IsoResponse {
            energy,
            stress,
            tangent,
        }
    }
}

/// See [`MooneyRivlin::invariants`].
struct Invariants {
    c: Matrix3<f64>,
    cinv: Matrix3<f64>,
    i1: f64,
    i2: f64,
    energy: f64,
    a: f64,
    b: f64,
    x_c: f64,
}

/// J^{-2/3}. Near J = 1 (nearly incompressible tissue) by Newton's method
/// for y = J^{-1/3} (y ← y (4 − J y³)/3) from the second-order series
/// 1 − x/3 + 2x²/9, x = J − 1: three iterations reach rounding for
/// |x| ≤ 1/4 (the error squares each time from below 3e-3), several times
/// cheaper than `cbrt`; elsewhere `cbrt`.
#[inline]
pub(super) fn j_minus_two_thirds(j: f64) -> f64 {
    let x = j - 1.0;
    if x.abs() <= 0.25 {
        let mut y = 1.0 - x / 3.0 + 2.0 / 9.0 * x * x;
        for _ in 0..3 {
            y *= (4.0 - j * y * y * y) / 3.0;
        }
        y * y
    } else {
        j.cbrt().powi(-2)
    }
}

/// The response returned for an inverted or degenerate element.
fn nan_response() -> IsoResponse {
    IsoResponse {
        energy: f64::NAN,
        stress: Vector6::repeat(f64::NAN),
        tangent: Matrix6::repeat(f64::NAN),
    }
}

impl Material for MooneyRivlin {
    fn name(&self) -> &'static str {
        "mooney-rivlin"
    }

    fn volumetric(&self) -> &Volumetric {
        &self.volumetric
    }

    /// μ = 2(C₁₀ + C₀₁).
    fn shear_modulus(&self) -> f64 {
        2.0 * (self.c10 + self.c01)
    }

    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> IsoResponse {
        self.isochoric_response(f)
    }

    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> (f64, Stress) {
        self.isochoric_energy_stress(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::material::tensor::{from_voigt_stress, to_voigt_strain};
    use nalgebra::Rotation3;

    /// The Newton J^{-2/3} agrees with `cbrt` to a few ulps over its range
    /// and switches to `cbrt` outside it.
    #[test]
    fn j_minus_two_thirds_matches_cbrt() {
        for k in 0..=2000 {
            let j = 0.7 + 0.6 * k as f64 / 2000.0;
            let exact = j.cbrt().powi(-2);
            let got = j_minus_two_thirds(j);
            assert!(
                (got - exact).abs() <= 8.0 * f64::EPSILON * exact,
                "J = {j}: {got} vs {exact}"
            );
        }
    }

    fn field_of(r: Result<MooneyRivlin>) -> String {
        match r {
            Err(Error::InvalidParameter { field, .. }) => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    /// A rotated, sheared, stretched deformation with J = 1.1.
    fn sample_f() -> Matrix3<f64> {
        let r = Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), 0.3);
        let u: Matrix3<f64> = Matrix3::new(1.2, 0.15, -0.05, 0.0, 0.9, 0.2, 0.1, 0.0, 1.0);
        let u = u * (1.1 / u.determinant()).cbrt();
        r.matrix() * u
    }

    #[test]
    fn validation_names_the_field() {
        let vol = Volumetric::quadratic(1e5);
        assert_eq!(field_of(MooneyRivlin::new(-1.0, 0.0, vol)), "c10");
        assert_eq!(field_of(MooneyRivlin::new(f64::NAN, 1.0, vol)), "c10");
        assert_eq!(field_of(MooneyRivlin::new(1.0, -1e-9, vol)), "c01");
        assert_eq!(field_of(MooneyRivlin::new(0.0, 0.0, vol)), "c10 + c01");
        let bad = Volumetric::quadratic(0.0);
        assert_eq!(field_of(MooneyRivlin::new(1.0, 0.0, bad)), "bulk_modulus");
        assert!(MooneyRivlin::new(0.0, 1.0, vol).is_ok());
        let q = VolumetricKind::Quadratic;
        assert_eq!(
            field_of(MooneyRivlin::from_young(0.0, 0.4, 0.0, q)),
            "youngs_modulus"
        );
        assert_eq!(
            field_of(MooneyRivlin::from_young(1.0, 0.5, 0.0, q)),
            "poisson_ratio"
        );
        assert_eq!(
            field_of(MooneyRivlin::from_young(1.0, 0.4, -0.1, q)),
            "c01_ratio"
        );
        assert_eq!(
            field_of(MooneyRivlin::neo_hookean(0.0, 1.0, q)),
            "shear_modulus"
        );
        assert_eq!(
            field_of(MooneyRivlin::neo_hookean(1.0, -1.0, q)),
            "bulk_modulus"
        );
    }

    #[test]
    fn from_young_moduli() {
        // Tolerance 1e-12 relative: closed-form parameter conversions.
        let (e, nu) = (6000.0, 0.49);
        let m = MooneyRivlin::from_young(e, nu, 0.5, VolumetricKind::LogSquared).unwrap();
        let mu = e / (2.0 * (1.0 + nu));
        assert!((m.shear_modulus() - mu).abs() < 1e-12 * mu);
        assert!((m.c01() - 0.5 * m.c10()).abs() < 1e-12 * m.c10());
        let kappa = e / (3.0 * (1.0 - 2.0 * nu));
        assert!((m.volumetric().bulk_modulus - kappa).abs() < 1e-12 * kappa);
        assert_eq!(m.volumetric().kind, VolumetricKind::LogSquared);
        // Incompressible limit: E = 6(C10 + C01), to O(1/2 − ν).
        let m = MooneyRivlin::from_young(e, 0.5 - 1e-9, 1.0, VolumetricKind::Quadratic).unwrap();
        assert!((6.0 * (m.c10() + m.c01()) - e).abs() < 1e-8 * e);
    }

    #[test]
    fn neo_hookean_reduction() {
        // Tolerance 1e-12 relative (rounding only): with C01 = 0 the stress
        // must be the classical μ J^{-2/3} (I − ⅓ I₁ C⁻¹), energy ½μ(Ī₁ − 3).
        let (e, nu) = (15e3, 0.45);
        let kind = VolumetricKind::SimoTaylor;
        let m = MooneyRivlin::from_young(e, nu, 0.0, kind).unwrap();
        let mu = e / (2.0 * (1.0 + nu));
        let nh = MooneyRivlin::neo_hookean(mu, e / (3.0 * (1.0 - 2.0 * nu)), kind).unwrap();
        assert!((m.c10() - nh.c10()).abs() < 1e-12 * nh.c10());
        assert_eq!(nh.c01(), 0.0);
        let f = sample_f();
        let c = f.transpose() * f;
        let j23 = f.determinant().powf(-2.0 / 3.0);
        let s = (Matrix3::identity() - c.try_inverse().unwrap() * (c.trace() / 3.0)) * (mu * j23);
        let r = nh.isochoric_response(&f);
        assert!((r.stress - to_voigt_stress(&s)).norm() < 1e-12 * r.stress.norm());
        let psi = 0.5 * mu * (j23 * c.trace() - 3.0);
        assert!((r.energy - psi).abs() < 1e-12 * psi.abs());
    }

    #[test]
    fn isochoric_stress_is_deviatoric_and_scale_invariant() {
        // Tolerances 1e-12 relative (rounding only): C : S_iso = 0 exactly,
        // and ψ_iso(α²C) = ψ_iso(C) implies S_iso(αF) = α⁻² S_iso(F) and
        // ℂ_iso(αF) = α⁻⁴ ℂ_iso(F).
        let m = MooneyRivlin::new(1000.0, 700.0, Volumetric::quadratic(1e5)).unwrap();
        let f = sample_f();
        let r = m.isochoric_response(&f);
        let c = f.transpose() * f;
        let c_s = to_voigt_stress(&c).dot(&to_voigt_strain(&from_voigt_stress(&r.stress)));
        assert!(c_s.abs() < 1e-12 * r.stress.norm() * c.norm());
        let alpha = 0.93;
        let ra = m.isochoric_response(&(f * alpha));
        assert!((ra.energy - r.energy).abs() < 1e-12 * r.energy.abs());
        assert!((ra.stress * alpha.powi(2) - r.stress).norm() < 1e-12 * r.stress.norm());
        assert!((ra.tangent * alpha.powi(4) - r.tangent).norm() < 1e-12 * r.tangent.norm());
        // Major symmetry of the hyperelastic tangent.
        assert!((r.tangent - r.tangent.transpose()).norm() < 1e-12 * r.tangent.norm());
    }

    #[test]
    fn reference_state_and_small_strain_limit() {
        // At F = I: ψ_iso = 0, S_iso = 0 (to 1e-12 μ, rounding of 1 − ⅓·3)
        // and ℂ_iso = 2μ (𝕀 − ⅓ I ⊗ I), μ = 2(C10 + C01) (1e-12 relative).
        let m = MooneyRivlin::new(1000.0, 700.0, Volumetric::quadratic(1e5)).unwrap();
        let mu = m.shear_modulus();
        let r = m.isochoric_response(&Matrix3::identity());
        assert!(r.energy.abs() < 1e-12 * mu);
        assert!(r.stress.norm() < 1e-12 * mu);
        let eye = identity_voigt();
        let expected = (sym_identity() - eye * eye.transpose() / 3.0) * (2.0 * mu);
        assert!((r.tangent - expected).norm() < 1e-12 * expected.norm());
    }

    #[test]
    fn inverted_element_gives_nan() {
        let m = MooneyRivlin::new(1000.0, 700.0, Volumetric::quadratic(1e5)).unwrap();
        let f = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -0.5));
        let r = m.isochoric_response(&f);
        assert!(r.energy.is_nan() && r.stress[0].is_nan() && r.tangent[(0, 0)].is_nan());
        assert!(m.isochoric_response(&Matrix3::zeros()).energy.is_nan());
    }

    #[test]
    fn serde_round_trip_validates() {
        let m = MooneyRivlin::from_young(6000.0, 0.49, 0.5, VolumetricKind::SimoTaylor).unwrap();
        let s = serde_json::to_string(&m).unwrap();
        // Tolerance 1 ulp: serde_json without its `float_roundtrip` feature
        // may parse the last digit of a float one ulp off.
        let back = serde_json::from_str::<MooneyRivlin>(&s).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= f64::EPSILON * b.abs();
        assert!(close(back.c10(), m.c10()) && close(back.c01(), m.c01()));
        let (kb, km) = (back.volumetric(), m.volumetric());
        assert!(close(kb.bulk_modulus, km.bulk_modulus) && kb.kind == km.kind);
        let bad = r#"{"c10":-1.0,"c01":0.0,"volumetric":{"bulk_modulus":1.0,"kind":"quadratic"}}"#;
        let err = serde_json::from_str::<MooneyRivlin>(bad).unwrap_err();
        assert!(err.to_string().contains("c10"), "{err}");
    }
}
