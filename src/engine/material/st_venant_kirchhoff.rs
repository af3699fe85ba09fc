//! St Venant–Kirchhoff hyperelasticity: Hooke's law between the Green-Lagrange
//! strain and the second Piola-Kirchhoff stress (the "linear elastic" material
//! of a total-Lagrangian large-displacement analysis, e.g. MARC's).
//!
//! # Energy, stress, tangent
//! With **E** = ½(**F**ᵀ**F** − **I**) = ½(**H** + **H**ᵀ + **H**ᵀ**H**),
//! **H** = **F** − **I**,
//!
//! ```text
//! ψ_SVK(E) = ½ λ (tr E)² + μ E : E,
//! S_SVK    = λ (tr E) I + 2μ E,
//! ℂ_SVK    = λ I ⊗ I + 2μ 𝕀,
//! μ = E_Y / (2(1 + ν)),   λ = E_Y ν / ((1 + ν)(1 − 2ν)),   κ = λ + ⅔ μ,
//! ```
//!
//! (E_Y Young's modulus). ψ depends on **C** only, so a rigid rotation gives
//! zero stress (unlike the small-strain [`super::LinearElastic`]); at small
//! strain it is Hooke's law.
//!
//! # The split into the crate's two parts
//! ψ_SVK is *coupled*: (tr **E**)² is not a function of J alone. The crate's
//! materials give the element a Gauss-point part ([`Material::isochoric`])
//! and a volumetric function U(J) ([`Volumetric`]) that the element evaluates
//! either at each Gauss point (displacement formulation) or once on the mean
//! dilatation θ (Q1/P0, [`crate::engine::element::Formulation::MeanDilatation`]).
//! The element's force and tangent are the exact derivatives of
//! ∫ ψ_gp(**C**) dV + (V U(θ) or ∫ U(J) dV) for *any* Gauss-point energy of
//! **C**: nothing in them assumes that ψ_gp depends on **C̄** only. So SVK
//! supplies U(J), SVK's own energy of a pure dilatation (U(1) = U'(1) = 0,
//! U''(1) = κ), and the rest at the Gauss point:
//!
//! ```text
//! U(J)  = 9κ/8 (J^{2/3} − 1)²     (VolumetricKind::StVenantKirchhoff: ψ_SVK of F = J^{1/3} I),
//! ψ_gp  = ψ_SVK(E) − U(J),
//! S_gp  = S_SVK − J U'(J) C⁻¹,
//! ℂ_gp  = ℂ_SVK − [J (U' + J U'') C⁻¹ ⊗ C⁻¹ − 2 J U' C⁻¹ ⊙ C⁻¹],
//! ```
//!
//! and then:
//! * displacement formulation ([`super::full_response`]): ψ_gp + U(J) = ψ_SVK
//!   exactly: the element is plain SVK;
//! * mean dilatation: Π_e = ∫ (ψ_SVK − U(J)) dV + V U(θ): SVK with its
//!   dilatational energy moved onto the element's mean θ (a three-field
//!   element in the sense of Simo, Taylor and Pister 1985, but not the F-bar
//!   one). It equals SVK exactly whenever J is uniform in the element (every
//!   homogeneous deformation, a rigid rotation included), and at small strain,
//!   where ψ_gp → μ dev ε : dev ε, it is the B-bar linear element
//!   ([`super::LinearElastic`]).
//!
//! Why U is SVK's own dilatation and not the quadratic κ/2 (J − 1)²: ψ_gp
//! is then exactly zero under any pure dilatation, and (to leading order)
//! its stiffness against a change of J at fixed **C̄** is ≈ λ (Ī₁ − 3)/2 ≥ 0.
//! With the quadratic U the same stiffness is
//! κ (J^{-2/3} − (J^{2/3} − 1) J^{-4/3}/2 − 1) ≈ −κ (J − 1) under pure
//! dilatation: *negative* for J > 1, of order κ|J − 1| ≈ 2.5 μ at J = 1.05
//! (ν = 0.49), on the modes that vary J between the Gauss points at fixed θ,
//! which the mean dilatation leaves to ψ_gp alone.
//!
//! Neither choice makes this coupled form usable in the laryngoscopy model:
//! with either U, Newton's method stalls in the 35 N, 3e6 dyn/cm² run at
//! 3.9–4.0 s (6.5 N; residual 7e-5 of the reference after 19 increment
//! cuts), and at 6 N the tongue is already 5 % softer than the linear and
//! Mooney-Rivlin tongues. ψ_gp still holds κ-sized terms that θ does not
//! control: to second order ψ_gp ≈ μ |dev ε|² + κ tr ε · ½(Ī₁ − 3), linear
//! in the Gauss-point tr ε with a coefficient κ |dev ε|², which drives the
//! J-modes that the mean dilatation leaves free. The model therefore uses
//! [`UncoupledStVenantKirchhoff`] (SVK on the isochoric Green strain), whose
//! κ enters through U(J) only; this type is exact SVK for the displacement
//! formulation and for homogeneous deformations.
//!
//! The λ (tr **E**)² of SVK constrains tr **E** = ½(I₁ − 3), not J − 1:
//! under an isochoric shear γ it adds λ γ⁴/8 (real SVK stiffening, ≈ 49 μ γ⁴/8
//! at ν = 0.49), which no choice of element removes.
//!
//! SVK is unstable in strong compression: in uniaxial compression (ν = 0)
//! the nominal stress E_Y λ(λ² − 1)/2 is largest in magnitude at the stretch
//! λ = 1/√3 ≈ 0.58 and falls beyond it; the tongue's strains stay far from it.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::tensor::{identity_voigt, odot, sym_identity, to_voigt_strain, to_voigt_stress};
use super::volumetric::{bulk_modulus, shear_modulus};
use super::{IsoResponse, Material, Stress, TimeStep, Volumetric, VolumetricKind};
use crate::error::{check_range, Result};

/// St Venant–Kirchhoff material (E, ν) for the finite-strain kinematics.
///
/// (De)serialises as `{ youngs_modulus, poisson_ratio }`; deserialisation
/// goes through [`StVenantKirchhoff::new`] (validated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StVenantKirchhoffDef", into = "StVenantKirchhoffDef")]
pub struct StVenantKirchhoff {
    youngs_modulus: f64,
    poisson_ratio: f64,
    mu: f64,
    lambda: f64,
    volumetric: Volumetric,
}

/// Serialised form of [`StVenantKirchhoff`].
#[derive(Debug, Clone, Serialize, Deserialize)]
struct StVenantKirchhoffDef {
    youngs_modulus: f64,
    poisson_ratio: f64,
}

impl TryFrom<StVenantKirchhoffDef> for StVenantKirchhoff {
    type Error = crate::error::Error;
    fn try_from(d: StVenantKirchhoffDef) -> Result<Self> {
        Self::new(d.youngs_modulus, d.poisson_ratio)
    }
}

impl From<StVenantKirchhoff> for StVenantKirchhoffDef {
    fn from(m: StVenantKirchhoff) -> Self {
        Self {
            youngs_modulus: m.youngs_modulus,
            poisson_ratio: m.poisson_ratio,
        }
    }
}

impl StVenantKirchhoff {
    /// Material with Young's modulus `e` > 0 (Pa, finite) and Poisson's ratio
    /// −1 < `nu` < ½; errors name `youngs_modulus` or `poisson_ratio` and the
    /// allowed range.
    pub fn new(e: f64, nu: f64) -> Result<Self> {
        check_range("youngs_modulus", e, 0.0, f64::INFINITY, (true, true))?;
        check_range("poisson_ratio", nu, -1.0, 0.5, (true, true))?;
        let mu = shear_modulus(e, nu);
        let kappa = bulk_modulus(e, nu);
        Ok(Self {
            youngs_modulus: e,
            poisson_ratio: nu,
            mu,
            lambda: kappa - 2.0 / 3.0 * mu,
            volumetric: Volumetric {
                bulk_modulus: kappa,
                kind: VolumetricKind::StVenantKirchhoff,
            },
        })
    }

    /// Young's modulus in Pa.
    pub fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }

    /// Poisson's ratio ν.
    pub fn poisson_ratio(&self) -> f64 {
        self.poisson_ratio
    }

    /// First Lamé parameter λ = κ − ⅔ μ = E ν / ((1 + ν)(1 − 2ν)).
    pub fn lame_lambda(&self) -> f64 {
        self.lambda
    }

    /// The Green-Lagrange strain ½(**H** + **H**ᵀ + **H**ᵀ**H**) and J − 1
    /// = I₁(**H**) + I₂(**H**) + I₃(**H**), both from **H** = **F** − **I**
    /// without the cancellation of forming **C** − **I** or det **F** − 1.
    fn strain(f: &Matrix3<f64>) -> (Matrix3<f64>, f64) {
        let h = f - Matrix3::identity();
        let e = 0.5 * (h + h.transpose() + h.transpose() * h);
        let tr = h.trace();
        let jm1 = tr + 0.5 * (tr * tr - (h * h).trace()) + h.determinant();
        (e, jm1)
    }

    /// ψ_SVK, **S**_SVK of the full (coupled) St Venant–Kirchhoff energy at
    /// **F** (module documentation), without the split.
    pub fn svk_energy_stress(&self, f: &Matrix3<f64>) -> (f64, Stress) {
        let (e, _) = Self::strain(f);
        let tr = e.trace();
        let s = Matrix3::identity() * (self.lambda * tr) + e * (2.0 * self.mu);
        let ev = to_voigt_stress(&e);
        let energy = 0.5 * self.lambda * tr * tr + self.mu * ev.dot(&to_voigt_strain(&e));
        (energy, to_voigt_stress(&s))
    }

    /// The Gauss-point part: ψ_SVK − U(J), **S**_SVK − J U' **C**⁻¹, and
    /// (if `tangent`) ℂ_gp; NaN when **F** is inverted or singular.
    fn gauss_point_part(&self, f: &Matrix3<f64>, tangent: bool) -> IsoResponse {
        let (e, jm1) = Self::strain(f);
        let j = 1.0 + jm1;
        let c = f.transpose() * f;
        let cinv = match c.try_inverse() {
            Some(ci) if j > 0.0 => ci,
            _ => {
                return IsoResponse {
                    energy: f64::NAN,
                    stress: Stress::repeat(f64::NAN),
                    tangent: super::Tangent::repeat(f64::NAN),
                }
            }
        };
        let tr = e.trace();
        let ev = to_voigt_stress(&e);
        let (u, du, ddu) = self.volumetric.eval_jm1(jm1);
        let m = identity_voigt();
        let ci = to_voigt_stress(&cinv);
        let energy = 0.5 * self.lambda * tr * tr + self.mu * ev.dot(&to_voigt_strain(&e)) - u;
        let stress = m * (self.lambda * tr) + ev * (2.0 * self.mu) - ci * (j * du);
        let tangent = if tangent {
            m * m.transpose() * self.lambda + sym_identity() * (2.0 * self.mu)
                - (ci * ci.transpose() * (j * (du + j * ddu)) - odot(&cinv) * (2.0 * j * du))
        } else {
            super::Tangent::zeros()
        };
        IsoResponse {
            energy,
            stress,
            tangent,
        }
    }
}

impl Material for StVenantKirchhoff {
    fn name(&self) -> &'static str {
        "st-venant-kirchhoff"
    }

    fn volumetric(&self) -> &Volumetric {
        &self.volumetric
    }

    /// μ = E / (2(1 + ν)).
    fn shear_modulus(&self) -> f64 {
        self.mu
    }

    /// The Gauss-point part ψ_SVK − U(J) and its derivatives (module
    /// documentation); time and history are unused.
    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> IsoResponse {
        self.gauss_point_part(f, true)
    }

    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> (f64, Stress) {
        let r = self.gauss_point_part(f, false);
        (r.energy, r.stress)
    }
}

/// St Venant–Kirchhoff on the isochoric Green strain, uncoupled
/// (the material of the model's code 4):
///
/// ```text
/// ψ = μ Ē : Ē + U(J),   Ē = ½ (C̄ − I),   C̄ = J^{-2/3} C,   U(J) = κ/2 (J − 1)²,
/// S̄ = 2 ∂ψ_iso/∂C̄ = 2μ Ē,   S_iso = J^{-2/3} [S̄ − ⅓ (S̄ : C) C⁻¹],
/// ℂ_iso = ℙ : ℂ̄ : ℙᵀ + ⅔ (J^{-2/3} S̄ : C) ℙ̃ − ⅔ (C⁻¹ ⊗ S_iso + S_iso ⊗ C⁻¹),
///   ℂ̄ = 2 J^{-4/3} ∂S̄/∂C̄ = 2μ J^{-4/3} 𝕀,   ℙ = 𝕀 − ⅓ C⁻¹ ⊗ C,
///   ℙ̃ = C⁻¹ ⊙ C⁻¹ − ⅓ C⁻¹ ⊗ C⁻¹   (Holzapfel 2000, (6.168)).
/// ```
///
/// Hooke's law between the (isochoric) Green strain and the PK2 stress in
/// shear, the volume change carried by U(J) alone: the split every other
/// material of the crate has, so the Q1/P0 element treats it exactly as it
/// treats Mooney-Rivlin. It is [`StVenantKirchhoff`] at small strain (both
/// are Hooke's law) and under every rigid rotation (both are functions of
/// **C**), and differs from it at finite strain only through the volumetric
/// coupling: SVK's λ (tr **E**)² constrains tr **E** = ½(I₁ − 3) (which an
/// isochoric shear γ changes by γ²/2, adding λγ⁴/8), this one J − 1.
///
/// Why the model uses this one: the coupled SVK in the mean-dilatation
/// element leaves κ-sized terms at the Gauss points (module documentation)
/// that are not controlled by θ; in the laryngoscopy run (35 N, 3e6
/// dyn/cm²) they made the tongue 5 % softer than the linear and
/// Mooney-Rivlin ones already at 6 N and Newton's method stalled at 3.9 s
/// (6.5 N), with either U. Without them the run converges like
/// Mooney-Rivlin's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StVenantKirchhoffDef", into = "StVenantKirchhoffDef")]
pub struct UncoupledStVenantKirchhoff {
    youngs_modulus: f64,
    poisson_ratio: f64,
    mu: f64,
    volumetric: Volumetric,
}

impl TryFrom<StVenantKirchhoffDef> for UncoupledStVenantKirchhoff {
    type Error = crate::error::Error;
    fn try_from(d: StVenantKirchhoffDef) -> Result<Self> {
        Self::new(d.youngs_modulus, d.poisson_ratio)
    }
}

impl From<UncoupledStVenantKirchhoff> for StVenantKirchhoffDef {
    fn from(m: UncoupledStVenantKirchhoff) -> Self {
        Self {
            youngs_modulus: m.youngs_modulus,
            poisson_ratio: m.poisson_ratio,
        }
    }
}

impl UncoupledStVenantKirchhoff {
    /// Material with Young's modulus `e` > 0 (Pa, finite) and Poisson's ratio
    /// −1 < `nu` < ½ (μ = E/(2(1 + ν)), κ = E/(3(1 − 2ν))); errors name
    /// `youngs_modulus` or `poisson_ratio` and the allowed range.
    pub fn new(e: f64, nu: f64) -> Result<Self> {
        check_range("youngs_modulus", e, 0.0, f64::INFINITY, (true, true))?;
        check_range("poisson_ratio", nu, -1.0, 0.5, (true, true))?;
        Ok(Self {
            youngs_modulus: e,
            poisson_ratio: nu,
            mu: shear_modulus(e, nu),
            volumetric: Volumetric::quadratic(bulk_modulus(e, nu)),
        })
    }

    fn response(&self, f: &Matrix3<f64>, tangent: bool) -> IsoResponse {
        let c = f.transpose() * f;
        let j = f.determinant();
        let cinv = match c.try_inverse() {
            Some(ci) if j > 0.0 && j.is_finite() => ci,
            _ => {
                return IsoResponse {
                    energy: f64::NAN,
                    stress: Stress::repeat(f64::NAN),
                    tangent: super::Tangent::repeat(f64::NAN),
                }
            }
        };
        let j23 = j.cbrt().powi(-2);
        let ebar = (c * j23 - Matrix3::identity()) * 0.5;
        let eb = to_voigt_stress(&ebar);
        let energy = self.mu * eb.dot(&to_voigt_strain(&ebar));
        let sbar = ebar * (2.0 * self.mu);
        let sbar_c = (sbar.transpose() * c).trace();
        let ci = to_voigt_stress(&cinv);
        let s_iso = (to_voigt_stress(&sbar) - ci * (sbar_c / 3.0)) * j23;
        let d = if tangent {
            let one = super::Tangent::identity();
            let c_eng = to_voigt_strain(&c);
            let p_left = one - ci * c_eng.transpose() / 3.0;
            let p_right = one - c_eng * ci.transpose() / 3.0;
            let p_tilde = odot(&cinv) - ci * ci.transpose() / 3.0;
            p_left * sym_identity() * p_right * (2.0 * self.mu * j23 * j23)
                + p_tilde * (2.0 / 3.0 * j23 * sbar_c)
                - (ci * s_iso.transpose() + s_iso * ci.transpose()) * (2.0 / 3.0)
        } else {
            super::Tangent::zeros()
        };
        IsoResponse {
            energy,
            stress: s_iso,
            tangent: d,
        }
    }
}

impl Material for UncoupledStVenantKirchhoff {
    fn name(&self) -> &'static str {
        "st-venant-kirchhoff-uncoupled"
    }

    fn volumetric(&self) -> &Volumetric {
        &self.volumetric
    }

    /// μ = E / (2(1 + ν)).
    fn shear_modulus(&self) -> f64 {
        self.mu
    }

    /// ψ_iso = μ Ē : Ē, **S**_iso, ℂ_iso (the type's documentation); time
    /// and history are unused.
    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> IsoResponse {
        self.response(f, true)
    }

    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        _step: TimeStep,
        _history_old: &[f64],
        _history_new: &mut [f64],
    ) -> (f64, Stress) {
        let r = self.response(f, false);
        (r.energy, r.stress)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::element::{hex8_kernel, ElementGeometry, ElementOutput, Formulation, Want};
    use crate::engine::material::tensor::from_voigt_strain;
    use crate::engine::material::{full_response, Kinematics, LinearElastic};
    use crate::error::Error;
    use nalgebra::{Matrix6, Rotation3, Unit, Vector3, Vector6};

    /// Tongue-like moduli: E = 6 kPa, ν = 0.49 (κ/μ ≈ 50).
    const E: f64 = 6e3;
    const NU: f64 = 0.49;
    const DT0: TimeStep = TimeStep { dt: 0.0 };

    fn svk() -> StVenantKirchhoff {
        StVenantKirchhoff::new(E, NU).unwrap()
    }

    fn field_of(r: Result<StVenantKirchhoff>) -> String {
        match r {
            Err(Error::InvalidParameter { field, .. }) => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    /// Rotation × isochoric shear-stretch × J^{1/3}, J = 0.9, 1, 1.15.
    fn deformations() -> Vec<Matrix3<f64>> {
        let axis = Unit::new_normalize(Vector3::new(1.0, 2.0, 3.0));
        let rot = *Rotation3::from_axis_angle(&axis, 0.4).matrix();
        let q: Matrix3<f64> = Matrix3::new(1.0, 0.3, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
            * Matrix3::from_diagonal(&Vector3::new(1.2, 0.9, 0.95));
        let q = q / q.determinant().cbrt();
        [0.9_f64, 1.0, 1.15]
            .iter()
            .map(|j| rot * q * j.cbrt())
            .collect()
    }

    fn eval(m: &StVenantKirchhoff, f: &Matrix3<f64>, full: bool) -> IsoResponse {
        if full {
            full_response(m, f, DT0, &[], &mut [])
        } else {
            m.isochoric(f, DT0, &[], &mut [])
        }
    }

    #[test]
    fn validation_names_the_field() {
        assert_eq!(field_of(StVenantKirchhoff::new(0.0, 0.3)), "youngs_modulus");
        assert_eq!(
            field_of(StVenantKirchhoff::new(f64::INFINITY, 0.3)),
            "youngs_modulus"
        );
        assert_eq!(field_of(StVenantKirchhoff::new(1.0, 0.5)), "poisson_ratio");
        assert_eq!(field_of(StVenantKirchhoff::new(1.0, -1.0)), "poisson_ratio");
        let m = svk();
        assert_eq!(m.kinematics(), Kinematics::Finite);
        // Tolerance 1e-12 relative: closed forms, rounding only.
        let lambda = E * NU / ((1.0 + NU) * (1.0 - 2.0 * NU));
        assert!((m.lame_lambda() - lambda).abs() < 1e-12 * lambda);
        assert!((m.shear_modulus() - E / (2.0 * (1.0 + NU))).abs() < 1e-12 * E);
    }

    /// The full response (the Gauss-point part plus U(J)) is ψ_SVK and
    /// S_SVK themselves: 1e-12 relative (the split only adds and subtracts
    /// U, so rounding of κ (J − 1) against |S| is all that differs).
    #[test]
    fn full_response_is_the_svk_energy_and_stress() {
        let m = svk();
        for f in deformations() {
            let r = eval(&m, &f, true);
            let (psi, s) = m.svk_energy_stress(&f);
            assert!(
                (r.energy - psi).abs() < 1e-12 * psi.abs(),
                "{} {psi}",
                r.energy
            );
            assert!((r.stress - s).norm() < 1e-12 * s.norm());
            // ℂ = λ I ⊗ I + 2μ 𝕀, independent of F.
            let m6 = identity_voigt();
            let c = m6 * m6.transpose() * m.lame_lambda() + sym_identity() * (2.0 * m.mu);
            assert!((r.tangent - c).norm() < 1e-12 * c.norm());
        }
    }

    /// Central finite differences in the Voigt Green strain (as
    /// `tests/material_tangents.rs`: **F** rebuilt from **C** = **I** + 2**E**
    /// by Cholesky, the analytic values at the rotated **F**): stress
    /// against energy and tangent against stress, relative error < 1e-6
    /// with h = 1e-5 (O(h²) truncation, observed ≈ 1e-9), for the
    /// Gauss-point part and the full response.
    #[test]
    fn stress_and_tangent_match_finite_differences() {
        const H: f64 = 1e-5;
        let m = svk();
        for full in [false, true] {
            for f0 in deformations() {
                let e0 = to_voigt_strain(&(0.5 * (f0.transpose() * f0 - Matrix3::identity())));
                let at = |e: &Vector6<f64>| {
                    let c = Matrix3::identity() + from_voigt_strain(e) * 2.0;
                    c.cholesky().unwrap().l().transpose()
                };
                let exact = eval(&m, &f0, full);
                let (mut s_fd, mut d_fd) = (Vector6::zeros(), Matrix6::zeros());
                for j in 0..6 {
                    let d = Vector6::ith(j, H);
                    let p = eval(&m, &at(&(e0 + d)), full);
                    let q = eval(&m, &at(&(e0 - d)), full);
                    s_fd[j] = (p.energy - q.energy) / (2.0 * H);
                    d_fd.set_column(j, &((p.stress - q.stress) / (2.0 * H)));
                }
                let es = (s_fd - exact.stress).norm() / exact.stress.norm();
                let ed = (d_fd - exact.tangent).norm() / exact.tangent.norm();
                assert!(
                    es < 1e-6 && ed < 1e-6,
                    "full = {full}, J = {}: stress {es:e}, tangent {ed:e}",
                    f0.determinant()
                );
                let t = exact.tangent;
                assert!((t - t.transpose()).norm() < 1e-12 * t.norm());
                // the stress-only path is the same numbers
                if !full {
                    let (e2, s2) = m.isochoric_stress(&f0, DT0, &[], &mut []);
                    assert_eq!((e2, s2), (exact.energy, exact.stress));
                }
            }
        }
    }

    /// At small strain (|∇u| ≈ 1e-6) SVK is the small-strain linear
    /// material: relative difference of the full stresses < 1e-4 (it is
    /// O(|∇u| λ/μ) ≈ 5e-5 from the quadratic term of E, the rest is
    /// rounding), and so are the tangents (< 1e-12: both are Hooke's
    /// matrix at the reference configuration).
    #[test]
    fn agrees_with_linear_elastic_at_small_strain() {
        let m = svk();
        let lin = LinearElastic::new(E, NU).unwrap();
        let h = 1e-6 * Matrix3::new(1.0, 2.0, -0.5, 0.3, -1.5, 0.7, -0.2, 1.1, 0.4);
        let f = Matrix3::identity() + h;
        let a = eval(&m, &f, true);
        let b = full_response(&lin, &f, DT0, &[], &mut []);
        let rel = (a.stress - b.stress).norm() / b.stress.norm();
        assert!(rel < 1e-4, "relative stress difference {rel:e}");
        assert!((a.tangent - b.tangent).norm() < 1e-12 * b.tangent.norm());
        // ...and at 10 % strain they differ by far more than that.
        let f = Matrix3::identity() + h * 1e5;
        let a = eval(&m, &f, true);
        let b = full_response(&lin, &f, DT0, &[], &mut []);
        assert!((a.stress - b.stress).norm() > 0.05 * b.stress.norm());
    }

    /// A rigid rotation of 30° about an oblique axis: SVK's stress is zero
    /// (to 1e-12 μ: rounding of **E** ≈ 1e-16 times κ/μ), the small-strain
    /// material's is not (ε = sym(**R** − **I**) ≠ 0: above 0.1 μ).
    #[test]
    fn rigid_rotation_is_stress_free_for_svk_only() {
        let m = svk();
        let lin = LinearElastic::new(E, NU).unwrap();
        let axis = Unit::new_normalize(Vector3::new(0.3, -1.0, 0.5));
        let r = *Rotation3::from_axis_angle(&axis, 30f64.to_radians()).matrix();
        let a = eval(&m, &r, true);
        assert!(a.stress.norm() < 1e-12 * m.mu, "{:e}", a.stress.norm());
        assert!(a.energy.abs() < 1e-12 * m.mu);
        let b = full_response(&lin, &r, DT0, &[], &mut []);
        assert!(
            b.stress.norm() > 0.1 * lin.shear_modulus(),
            "{:e}",
            b.stress.norm()
        );
    }

    fn cube() -> [crate::engine::mesh::Point; 8] {
        // a 2 cm cube centred at the origin
        crate::engine::reference_cell::HEX_NODE_COORDS
            .map(|x| crate::engine::mesh::Point::new(x[0], x[1], x[2]) * 0.01)
    }

    /// The Q1/P0 mean-dilatation element with SVK: for a homogeneous
    /// deformation (J uniform, θ = J) its energy is V ψ_SVK (1e-12
    /// relative), and a rigid 30° rotation gives zero nodal forces (below
    /// 1e-12 of μ × the face area), which the small-strain (B-bar) element
    /// does not (above 1e-3 of it).
    #[test]
    fn mean_dilatation_element_is_svk_for_homogeneous_deformations() {
        let x = cube();
        let geom = ElementGeometry::new(&x).unwrap();
        let m = svk();
        let run = |mat: &dyn Material, f: &Matrix3<f64>| {
            let mut u = [[0.0; 3]; 8];
            for (a, p) in x.iter().enumerate() {
                let d = (f - Matrix3::identity()) * p;
                u[a] = [d.x, d.y, d.z];
            }
            let mut out = ElementOutput::default();
            hex8_kernel(
                &geom,
                &u,
                mat,
                Formulation::MeanDilatation,
                DT0,
                &[],
                &mut [],
                Want::Tangent,
                &mut out,
            )
            .unwrap();
            out
        };
        for f in deformations() {
            let out = run(&m, &f);
            let psi = m.svk_energy_stress(&f).0;
            let expected = psi * geom.volume;
            assert!((out.energy - expected).abs() < 1e-12 * expected.abs());
        }
        let axis = Unit::new_normalize(Vector3::new(0.3, -1.0, 0.5));
        let r = *Rotation3::from_axis_angle(&axis, 30f64.to_radians()).matrix();
        let scale = m.mu * 1e-4;
        let force = |o: &ElementOutput| o.force.iter().map(|v| v * v).sum::<f64>().sqrt();
        let out = run(&m, &r);
        assert!(force(&out) < 1e-12 * scale, "{:e}", force(&out));
        let lin = LinearElastic::new(E, NU).unwrap();
        let out = run(&lin, &r);
        assert!(force(&out) > 1e-3 * scale, "{:e}", force(&out));
    }

    /// The mean-dilatation element's tangent against central differences of
    /// its force (h = 1e-7 of the element size) at a non-homogeneous
    /// deformation (|∇u| ≈ 0.15): relative error < 1e-6.
    #[test]
    fn mean_dilatation_element_tangent_matches_finite_differences() {
        let x = cube();
        let geom = ElementGeometry::new(&x).unwrap();
        let m = svk();
        let mut u = [[0.0; 3]; 8];
        for (a, ua) in u.iter_mut().enumerate() {
            for (i, v) in ua.iter_mut().enumerate() {
                *v = 0.003 * (((a * 3 + i) as f64 * 1.7).sin());
            }
        }
        let eval = |u: &[[f64; 3]; 8]| {
            let mut out = ElementOutput::default();
            hex8_kernel(
                &geom,
                u,
                &m,
                Formulation::MeanDilatation,
                DT0,
                &[],
                &mut [],
                Want::Tangent,
                &mut out,
            )
            .unwrap();
            out
        };
        let k = eval(&u).stiffness;
        let h = 1e-9;
        let mut err: f64 = 0.0;
        let norm = k.iter().map(|v| v * v).sum::<f64>().sqrt();
        for a in 0..8 {
            for i in 0..3 {
                let (mut up, mut um) = (u, u);
                up[a][i] += h;
                um[a][i] -= h;
                let (fp, fm) = (eval(&up).force, eval(&um).force);
                for r in 0..24 {
                    let fd = (fp[r] - fm[r]) / (2.0 * h);
                    err += (fd - k[r * 24 + 3 * a + i]).powi(2);
                }
            }
        }
        assert!(err.sqrt() < 1e-6 * norm, "{:e}", err.sqrt() / norm);
    }

    /// The uncoupled SVK: the FD check of stress and tangent (as above,
    /// < 1e-6), zero stress under a rigid 30° rotation (< 1e-12 μ), the
    /// small-strain limit Hooke's law (< 1e-4 relative at |∇u| ≈ 1e-6, the
    /// tangent < 1e-5: its deviation is O(|∇u|) in ℂ_iso, times κ/μ in the
    /// full one).
    #[test]
    fn uncoupled_svk_is_verified() {
        const H: f64 = 1e-5;
        let m = UncoupledStVenantKirchhoff::new(E, NU).unwrap();
        for full in [false, true] {
            for f0 in deformations() {
                let ev = |f: &Matrix3<f64>| {
                    if full {
                        full_response(&m, f, DT0, &[], &mut [])
                    } else {
                        m.isochoric(f, DT0, &[], &mut [])
                    }
                };
                let e0 = to_voigt_strain(&(0.5 * (f0.transpose() * f0 - Matrix3::identity())));
                let at = |e: &Vector6<f64>| {
                    let c = Matrix3::identity() + from_voigt_strain(e) * 2.0;
                    c.cholesky().unwrap().l().transpose()
                };
                let exact = ev(&f0);
                let (mut s_fd, mut d_fd) = (Vector6::zeros(), Matrix6::zeros());
                for j in 0..6 {
                    let d = Vector6::ith(j, H);
                    let p = ev(&at(&(e0 + d)));
                    let q = ev(&at(&(e0 - d)));
                    s_fd[j] = (p.energy - q.energy) / (2.0 * H);
                    d_fd.set_column(j, &((p.stress - q.stress) / (2.0 * H)));
                }
                let es = (s_fd - exact.stress).norm() / exact.stress.norm();
                let ed = (d_fd - exact.tangent).norm() / exact.tangent.norm();
                assert!(es < 1e-6 && ed < 1e-6, "full = {full}: {es:e} {ed:e}");
                let t = exact.tangent;
                assert!((t - t.transpose()).norm() < 1e-12 * t.norm());
                // deviatoric: C : S_iso = 0
                let c = to_voigt_strain(&(f0.transpose() * f0));
                if !full {
                    assert!(c.dot(&exact.stress).abs() < 1e-12 * exact.stress.norm() * c.norm());
                }
            }
        }
        let axis = Unit::new_normalize(Vector3::new(0.3, -1.0, 0.5));
        let r = *Rotation3::from_axis_angle(&axis, 30f64.to_radians()).matrix();
        let a = full_response(&m, &r, DT0, &[], &mut []);
        assert!(a.stress.norm() < 1e-12 * m.mu, "{:e}", a.stress.norm());
        let lin = LinearElastic::new(E, NU).unwrap();
        let h = 1e-6 * Matrix3::new(1.0, 2.0, -0.5, 0.3, -1.5, 0.7, -0.2, 1.1, 0.4);
        let f = Matrix3::identity() + h;
        let a = full_response(&m, &f, DT0, &[], &mut []);
        let b = full_response(&lin, &f, DT0, &[], &mut []);
        assert!((a.stress - b.stress).norm() < 1e-4 * b.stress.norm());
        let dt = (a.tangent - b.tangent).norm() / b.tangent.norm();
        assert!(dt < 1e-5, "tangent {dt:e}");
    }

    #[test]
    fn serde_round_trip_validates() {
        let m = StVenantKirchhoff::new(15e3, 0.3).unwrap();
        let s = serde_json::to_string(&m).unwrap();
        assert_eq!(s, r#"{"youngs_modulus":15000.0,"poisson_ratio":0.3}"#);
        assert_eq!(serde_json::from_str::<StVenantKirchhoff>(&s).unwrap(), m);
        let bad = r#"{"youngs_modulus":-1.0,"poisson_ratio":0.3}"#;
        let err = serde_json::from_str::<StVenantKirchhoff>(bad).unwrap_err();
        assert!(err.to_string().contains("youngs_modulus"), "{err}");
    }
}
