//! Strain stiffening: Yeoh's second-order term added to the isochoric energy
//! of any base material.
//!
//! # Energy
//! [`Stiffened`] adds to the isochoric energy of its base material
//!
//! ```text
//! ψ_Y = C₂₀ (Ī₁ − 3)²,   Ī₁ = J^{-2/3} tr C,
//! ```
//!
//! the second-order term of Yeoh's (1993) series ψ = Σ Cᵢ₀ (Ī₁ − 3)ⁱ. With a
//! neo-Hookean base (C₁₀) it is the Yeoh model C₁₀ (Ī₁ − 3) + C₂₀ (Ī₁ − 3)²;
//! with a Mooney-Rivlin or St Venant–Kirchhoff base the term is added to
//! theirs. Its small-strain stiffness is zero (ψ_Y is of fourth order in
//! the strain), so the shear and bulk moduli and the volumetric function are
//! the base's: C₂₀ only stiffens the tissue as it strains. Source of the
//! magnitude: Gérard et al. (2005), *Non-linear elastic properties of the
//! lingual and facial tissues assessed by indentation technique*, Med Eng
//! Phys 27:884–892, fit Yeoh's model to indentation of cadaver tongue
//! tissue: C₁₀ = 1037 Pa, C₂₀ = 486 Pa.
//!
//! # Stress and tangent (finite strain)
//! With q = Ī₁ − 3 written as a function of the Green-Lagrange strain **E**,
//! g = ∂q/∂**E** and 𝔾 = ∂²q/∂**E**∂**E**,
//!
//! ```text
//! S_Y = ∂ψ_Y/∂E = 2 C₂₀ q g,   ℂ_Y = ∂S_Y/∂E = 2 C₂₀ (g ⊗ g + q 𝔾),
//! ```
//!
//! and, with **N** = ∂Ī₁/∂**C** = J^{-2/3} (**I** − ⅓ I₁ **C**⁻¹) (so g = 2**N**),
//! ∂J^{-2/3}/∂**C** = −⅓ J^{-2/3} **C**⁻¹ and ∂**C**⁻¹/∂**C** = −**C**⁻¹ ⊙ **C**⁻¹,
//!
//! ```text
//! 𝔾 = 4 ∂N/∂C = 4 [ −⅓ (N ⊗ C⁻¹ + C⁻¹ ⊗ N) − (1/9) Ī₁ C⁻¹ ⊗ C⁻¹ + ⅓ Ī₁ C⁻¹ ⊙ C⁻¹ ],
//! ```
//!
//! which has major symmetry. **S**_Y is deviatoric (**C** : **N** = 0), as an
//! isochoric stress must be. At **F** = **I**: q = 0, **N** = 0, so
//! **S**_Y = 0 and ℂ_Y = 0.
//!
//! # Small strain (the linear material)
//! The small-strain linear material ([`super::LinearElastic`],
//! [`Kinematics::Small`]) has no Ī₁. For **F** = **I** + **ε** (symmetric),
//! **C** = **I** + 2**ε** + **ε**², and to the leading (second) order
//! Ī₁ − 3 = 2 dev **ε** : dev **ε** + O(ε³): the small-strain limit, used for
//! that material (its own energy μ dev **ε** : dev **ε** is likewise
//! ½ μ (Ī₁ − 3) in that limit, the neo-Hookean C₁₀ = μ/2):
//!
//! ```text
//! q = 2 dev ε : dev ε,   g = 4 dev ε,   𝔾 = 4 (𝕀 − ⅓ I ⊗ I),
//! ψ_Y = C₂₀ q²,   σ_Y = 8 C₂₀ q dev ε,   ℂ_Y = 2 C₂₀ (g ⊗ g + q 𝔾),
//! ```
//!
//! with the same (small-strain, B-bar) element as the base; ε = sym(**F** − **I**)
//! as in [`super::LinearElastic`].

use nalgebra::{Matrix3, Matrix6, Vector6};

use super::mooney_rivlin::j_minus_two_thirds;
use super::tensor::{identity_voigt, odot, sym_identity, to_voigt_strain, to_voigt_stress};
use super::{IsoResponse, Kinematics, Material, Stress, Tangent, TimeStep, Volumetric};
use crate::error::{check_range, Result};

/// A base material with Yeoh's second-order term C₂₀ (Ī₁ − 3)² added to
/// its isochoric energy (module documentation). Its kinematics, volumetric
/// function, moduli and history are the base's.
#[derive(Debug, Clone)]
pub struct Stiffened<M> {
    base: M,
    c20: f64,
}

impl<M: Material> Stiffened<M> {
    /// `base` stiffened by `c20` ≥ 0 (Pa).
    pub fn new(base: M, c20: f64) -> Result<Self> {
        check_range("c20", c20, 0.0, f64::INFINITY, (false, true))?;
        Ok(Self { base, c20 })
    }

    /// The base material.
    pub fn base(&self) -> &M {
        &self.base
    }

    /// C₂₀ in Pa.
    pub fn c20(&self) -> f64 {
        self.c20
    }

    /// q = Ī₁ − 3 (or its small-strain limit), g = ∂q/∂E and, if
    /// `with_tangent`, 𝔾 = ∂²q/∂E² (module documentation); NaN for an
    /// inverted or degenerate **F**.
    fn measure(&self, f: &Matrix3<f64>, with_tangent: bool) -> (f64, Stress, Option<Tangent>) {
        match self.base.kinematics() {
            Kinematics::Finite => {
                let j = f.determinant();
                let c = f.transpose() * f;
                let cinv = match c.try_inverse() {
                    Some(ci) if j > 0.0 => ci,
                    _ => {
                        return (
                            f64::NAN,
                            Vector6::repeat(f64::NAN),
                            with_tangent.then(|| Matrix6::repeat(f64::NAN)),
                        )
                    }
                };
                let j_m23 = j_minus_two_thirds(j);
                let i1 = c.trace();
                let i1_bar = j_m23 * i1;
                let ci = to_voigt_stress(&cinv);
                let n = (identity_voigt() - ci * (i1 / 3.0)) * j_m23;
                let big_g = with_tangent.then(|| {
                    ((n * ci.transpose() + ci * n.transpose()) * (-1.0 / 3.0)
                        - ci * ci.transpose() * (i1_bar / 9.0)
                        + odot(&cinv) * (i1_bar / 3.0))
                        * 4.0
                });
                (i1_bar - 3.0, n * 2.0, big_g)
            }
            Kinematics::Small => {
                let grad_u = f - Matrix3::identity();
                let eps = 0.5 * (grad_u + grad_u.transpose());
                let dev = eps - Matrix3::identity() * (eps.trace() / 3.0);
                let d = to_voigt_stress(&dev);
                let q = 2.0 * d.dot(&to_voigt_strain(&dev));
                let big_g = with_tangent.then(|| {
                    let m = identity_voigt();
                    (sym_identity() - m * m.transpose() / 3.0) * 4.0
                });
                (q, d * 4.0, big_g)
            }
        }
    }

    /// The Yeoh term alone: energy, stress and tangent.
    pub fn term(&self, f: &Matrix3<f64>) -> IsoResponse {
        let (q, g, big_g) = self.measure(f, true);
        let big_g = big_g.expect("asked for the tangent");
        IsoResponse {
            energy: self.c20 * q * q,
            stress: g * (2.0 * self.c20 * q),
            tangent: (g * g.transpose() + big_g * q) * (2.0 * self.c20),
        }
    }
}

impl<M: Material> Material for Stiffened<M> {
    fn name(&self) -> &'static str {
        "yeoh-stiffened"
    }

    fn kinematics(&self) -> Kinematics {
        self.base.kinematics()
    }

    fn volumetric(&self) -> &Volumetric {
        self.base.volumetric()
    }

    /// The base's: the Yeoh term has no small-strain stiffness.
    fn shear_modulus(&self) -> f64 {
        self.base.shear_modulus()
    }

    fn history_len(&self) -> usize {
        self.base.history_len()
    }

    fn init_history(&self, history: &mut [f64]) {
        self.base.init_history(history)
    }

    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> IsoResponse {
        let b = self.base.isochoric(f, step, history_old, history_new);
        let y = self.term(f);
        IsoResponse {
            energy: b.energy + y.energy,
            stress: b.stress + y.stress,
            tangent: b.tangent + y.tangent,
        }
    }

    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> (f64, Stress) {
        let (e, s) = self
            .base
            .isochoric_stress(f, step, history_old, history_new);
        let (q, g, _) = self.measure(f, false);
        (e + self.c20 * q * q, s + g * (2.0 * self.c20 * q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::material::tensor::cauchy_from_pk2;
    use crate::engine::material::{
        LinearElastic, MooneyRivlin, UncoupledStVenantKirchhoff, VolumetricKind,
    };

    /// Gérard et al. (2005): C₁₀ = 1037 Pa, C₂₀ = 486 Pa (neo-Hookean base).
    fn gerard() -> Stiffened<MooneyRivlin> {
        let base = MooneyRivlin::new(
            1037.0,
            0.0,
            crate::engine::material::Volumetric {
                bulk_modulus: 1e6,
                kind: VolumetricKind::Quadratic,
            },
        )
        .unwrap();
        Stiffened::new(base, 486.0).unwrap()
    }

    fn iso_cauchy(m: &dyn Material, f: &Matrix3<f64>) -> Matrix3<f64> {
        let mut h = vec![0.0; m.history_len()];
        let old = h.clone();
        cauchy_from_pk2(
            f,
            &m.isochoric(f, TimeStep { dt: 0.0 }, &old, &mut h).stress,
        )
    }

    /// Incompressible simple shear F = I + γ e₁⊗e₂ (J = 1, Ī₁ − 3 = γ²):
    /// σ₁₂ = 2 ψ'(Ī₁) γ = 2 (C₁₀ + 2 C₂₀ γ²) γ. Tolerance 1e-12 relative
    /// (closed forms, rounding only).
    #[test]
    fn simple_shear_is_yeoh() {
        let m = gerard();
        for gamma in [0.05, 0.3, 0.8] {
            let mut f = Matrix3::identity();
            f[(0, 1)] = gamma;
            let s = iso_cauchy(&m, &f);
            let expected = 2.0 * (1037.0 + 2.0 * 486.0 * gamma * gamma) * gamma;
            assert!(
                (s[(0, 1)] - expected).abs() < 1e-12 * expected,
                "γ = {gamma}: {} vs {expected}",
                s[(0, 1)]
            );
        }
    }

    /// Incompressible uniaxial stretch λ (F = diag(λ, λ^{-1/2}, λ^{-1/2})):
    /// σ₁₁ − σ₂₂ = 2 ψ'(Ī₁) (λ² − 1/λ), ψ' = C₁₀ + 2 C₂₀ (λ² + 2/λ − 3); the
    /// uniaxial stress of the incompressible material (σ₂₂ = 0). Tolerance
    /// 1e-12 relative.
    #[test]
    fn uniaxial_stress_is_yeoh() {
        let m = gerard();
        for l in [0.7_f64, 1.1, 1.5, 2.0] {
            let f = Matrix3::from_diagonal(&nalgebra::Vector3::new(l, l.powf(-0.5), l.powf(-0.5)));
            let s = iso_cauchy(&m, &f);
            let i1 = l * l + 2.0 / l;
            let expected = 2.0 * (1037.0 + 2.0 * 486.0 * (i1 - 3.0)) * (l * l - 1.0 / l);
            let got = s[(0, 0)] - s[(1, 1)];
            assert!(
                (got - expected).abs() < 1e-12 * expected.abs(),
                "λ = {l}: {got} vs {expected}"
            );
        }
    }

    /// C₂₀ = 0 leaves every base bit-identical (energy, stress, tangent,
    /// stress-only path); the Yeoh term vanishes with its tangent at F = I;
    /// the moduli are the base's; a negative C₂₀ is refused naming `c20`.
    #[test]
    fn zero_c20_is_the_base() {
        let f = Matrix3::new(1.05, 0.2, 0.0, 0.0, 0.97, 0.1, 0.0, 0.03, 0.985);
        let vol = crate::engine::material::Volumetric {
            bulk_modulus: 5e6,
            kind: VolumetricKind::Quadratic,
        };
        let bases: Vec<std::sync::Arc<dyn Material>> = vec![
            std::sync::Arc::new(LinearElastic::new(3e5, 0.49).unwrap()),
            std::sync::Arc::new(MooneyRivlin::new(5e4, 5e3, vol).unwrap()),
            std::sync::Arc::new(UncoupledStVenantKirchhoff::new(3e5, 0.49).unwrap()),
        ];
        for base in bases {
            let step = TimeStep { dt: 0.0 };
            let b = base.isochoric(&f, step, &[], &mut []);
            let bs = base.isochoric_stress(&f, step, &[], &mut []);
            let name = base.name();
            let shear = base.shear_modulus();
            let s = Stiffened::new(base, 0.0).unwrap();
            assert_eq!(s.isochoric(&f, step, &[], &mut []), b, "{name}");
            assert_eq!(s.isochoric_stress(&f, step, &[], &mut []), bs, "{name}");
            let s = Stiffened::new(s.base, 486.0).unwrap();
            let y = s.term(&Matrix3::identity());
            assert!(y.energy == 0.0 && y.stress.norm() < 1e-12 && y.tangent.norm() < 1e-9);
            assert_eq!(s.shear_modulus(), shear);
        }
        match Stiffened::new(LinearElastic::new(1.0, 0.3).unwrap(), -1.0) {
            Err(crate::error::Error::InvalidParameter { field, .. }) => assert_eq!(field, "c20"),
            other => panic!("expected an error, got {other:?}"),
        }
    }

    /// Small strain: the term is the small-strain limit of the finite one
    /// (q = 2 dev ε : dev ε against Ī₁ − 3 of F = I + ε): relative difference
    /// of q O(ε) ≈ 1e-3 at ε ≈ 1e-3.
    #[test]
    fn small_strain_limit() {
        let eps = 1e-3 * Matrix3::new(1.0, 2.0, -0.5, 2.0, -1.5, 0.7, -0.5, 0.7, 0.4);
        let f = Matrix3::identity() + eps;
        let lin = Stiffened::new(LinearElastic::new(3e5, 0.49).unwrap(), 486.0).unwrap();
        let vol = crate::engine::material::Volumetric {
            bulk_modulus: 5e6,
            kind: VolumetricKind::Quadratic,
        };
        let fin = Stiffened::new(MooneyRivlin::new(5e4, 0.0, vol).unwrap(), 486.0).unwrap();
        let (q_small, _, _) = lin.measure(&f, false);
        let (q_finite, _, _) = fin.measure(&f, false);
        assert!(
            (q_small - q_finite).abs() < 1e-2 * q_finite,
            "{q_small} {q_finite}"
        );
    }
}
