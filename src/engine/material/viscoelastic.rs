//! Finite-strain viscoelasticity of Simo (1987) on the isochoric part, with a
//! Prony series of relative weights.
//!
//! # Model
//! Let **S**₀(t) = **S**_iso(**C**(t)) be the isochoric stress of the
//! *instantaneous* elastic material (any elastic [`Material`]: the
//! model's material 3 is a [`MooneyRivlin`]; `relaxation_strength` puts the
//! same single Prony term on the other materials and their Yeoh-stiffened
//! forms) and g(t) the normalised relaxation function. The isochoric
//! stress is the hereditary integral
//!
//! ```text
//! S_iso(t) = ∫₀ᵗ g(t − s) dS₀/ds ds = g∞ S₀(t) + Σᵢ gᵢ Hᵢ(t),
//!    Hᵢ(t) = ∫₀ᵗ exp(−(t − s)/τᵢ) dS₀/ds ds,
//!     g(t) = g∞ + Σᵢ gᵢ exp(−t/τᵢ),   g∞ + Σᵢ gᵢ = 1,
//! ```
//!
//! i.e. Simo's (1987) internal-variable model in the form of Puso and Weiss
//! (1998) (quasi-linear viscoelasticity with a Lagrangian, hence objective,
//! history). The volumetric part U(J) is elastic and does not relax. At
//! t = 0⁺ the response is the elastic one (g(0) = 1); under a strain held
//! for t ≫ maxᵢ τᵢ it relaxes to g∞ **S**₀.
//!
//! Because the **H**ᵢ hold stresses that were deviatoric with respect to
//! earlier configurations, **C** : **S**_iso = 0 holds exactly only for a
//! strain held constant (and to first order in the strain increment
//! otherwise); this is a property of the model, not of the integration.
//!
//! # Small strain
//! For an elastic material of small-strain kinematics
//! ([`crate::engine::material::LinearElastic`]) **S**₀ is its deviatoric
//! Cauchy stress 2μ dev **ε** and **E** below is the infinitesimal strain
//! **ε** = sym(**F** − **I**): the same hereditary integral, on the
//! deviatoric stress of linear viscoelasticity (the volumetric stress
//! κ tr **ε** does not relax), with the same update, tangent and
//! incremental potential. The history is then Cauchy-like and the
//! objectivity remark above is moot (the small-strain model is not
//! objective anyway).
//!
//! # Time integration
//! Over a step [tₙ, tₙ₊₁], Δt = tₙ₊₁ − tₙ, **S**₀ is taken linear in time,
//! for which the convolution is integrated exactly (Taylor, Pister and
//! Goudreau 1970; Puso and Weiss 1998):
//!
//! ```text
//! Hᵢⁿ⁺¹ = aᵢ Hᵢⁿ + γᵢ (S₀ⁿ⁺¹ − S₀ⁿ),
//!    aᵢ = exp(−Δt/τᵢ),
//!    γᵢ = (τᵢ/Δt) (1 − aᵢ) = (1/Δt) ∫ exp(−(tₙ₊₁ − s)/τᵢ) ds  over [tₙ, tₙ₊₁],
//! ```
//!
//! with γᵢ = 1 for Δt = 0. γᵢ is evaluated as −expm1(−x)/x, x = Δt/τᵢ,
//! which is free of cancellation for tiny x (where it equals the series
//! 1 − x/2 + x²/6 − … to rounding). The stress and the consistent
//! (algorithmic) tangent are
//!
//! ```text
//! S_iso = g∞ S₀ⁿ⁺¹ + Σᵢ gᵢ Hᵢⁿ⁺¹,
//! ℂ_iso = ∂S_iso/∂E = (g∞ + Σᵢ gᵢ γᵢ) ℂ₀,
//! ```
//!
//! since **H**ᵢⁿ and **S**₀ⁿ are fixed during the step (ℂ₀ is the tangent of
//! the elastic material).
//!
//! # Energy
//! The reported energy is the incremental potential of the time-discrete
//! update, not the free energy of the continuous model:
//!
//! ```text
//! W(E) = (g∞ + Σᵢ gᵢ γᵢ) ψ₀(C) + [Σᵢ gᵢ (aᵢ Hᵢⁿ − γᵢ S₀ⁿ)] : E,   E = ½ (C − I),
//! ```
//!
//! with ψ₀ the isochoric energy of the elastic material. Because the history
//! is frozen during the step,
//!
//! ```text
//! ∂W/∂E = (g∞ + Σᵢ gᵢ γᵢ) S₀ⁿ⁺¹ + Σᵢ gᵢ (aᵢ Hᵢⁿ − γᵢ S₀ⁿ) = S_iso,
//! ```
//!
//! exactly the algorithmic stress, and ∂²W/∂**E**² is the algorithmic
//! tangent. The time step is thus a minimisation problem (for conservative
//! loads) whose energy, residual and stiffness belong together, so a line
//! search or an energy norm of the Newton iteration stays consistent with
//! the residual. W is defined up to a constant of the step; from the
//! undeformed, relaxed state and for Δt = 0 it equals ψ₀.
//!
//! # History
//! Per quadrature point: the 6 Voigt components (tensor components) of each
//! **H**ᵢ, then the 6 components of **S**₀ⁿ; length 6(n + 1), all zero in the
//! undeformed, relaxed state.

use nalgebra::{Matrix3, Vector6};
use serde::{Deserialize, Serialize};

use super::tensor::to_voigt_strain;
use super::{IsoResponse, Kinematics, Material, MooneyRivlin, TimeStep, Volumetric};
use crate::error::{check_range, Error, Result};

/// Tolerance on g∞ + Σ gᵢ = 1.
const WEIGHT_SUM_TOLERANCE: f64 = 1e-12;

/// One term gᵢ exp(−t/τᵢ) of the Prony series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PronyTerm {
    /// Relaxation time τᵢ > 0 in seconds.
    pub relaxation_time: f64,
    /// Relative weight gᵢ ≥ 0 (fraction of the instantaneous stress).
    pub weight: f64,
}

/// Simo (1987) viscoelasticity on the isochoric part of an elastic
/// material `M` (by default [`MooneyRivlin`], the model's material 3; any
/// elastic [`Material`] without history, e.g. `Arc<dyn Material>`); see the
/// module documentation.
///
/// (De)serialises as `{ elastic, long_term_ratio, terms }` when `M` does;
/// deserialisation goes through [`SimoViscoelastic::new`] (validated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "SimoViscoelasticDef<M>",
    into = "SimoViscoelasticDef<M>",
    bound(
        serialize = "M: Material + Clone + Serialize",
        deserialize = "M: Material + Deserialize<'de>"
    )
)]
pub struct SimoViscoelastic<M = MooneyRivlin> {
    elastic: M,
    long_term_ratio: f64,
    terms: Vec<PronyTerm>,
}

/// Serialised form of [`SimoViscoelastic`].
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SimoViscoelasticDef<M> {
    elastic: M,
    long_term_ratio: f64,
    terms: Vec<PronyTerm>,
}

impl<M: Material> TryFrom<SimoViscoelasticDef<M>> for SimoViscoelastic<M> {
    type Error = Error;
    fn try_from(d: SimoViscoelasticDef<M>) -> Result<Self> {
        Self::new(d.elastic, d.long_term_ratio, d.terms)
    }
}

impl<M> From<SimoViscoelastic<M>> for SimoViscoelasticDef<M> {
    fn from(m: SimoViscoelastic<M>) -> Self {
        Self {
            elastic: m.elastic,
            long_term_ratio: m.long_term_ratio,
            terms: m.terms,
        }
    }
}

/// The factors (aᵢ, γᵢ) of the recursive update for a step `dt` ≥ 0 and a
/// relaxation time `tau` > 0.
#[inline]
fn integration_factors(dt: f64, tau: f64) -> (f64, f64) {
    let x = dt / tau;
    let gamma = if x == 0.0 { 1.0 } else { -(-x).exp_m1() / x };
    ((-x).exp(), gamma)
}

impl<M: Material> SimoViscoelastic<M> {
    /// Viscoelastic material with instantaneous elastic response `elastic`
    /// (an elastic material: no history variables), long-term ratio
    /// g∞ = `long_term_ratio` ∈ [0, 1] and Prony terms (τᵢ > 0, gᵢ ≥ 0) with
    /// g∞ + Σ gᵢ = 1 (to 1e-12). Any number of terms is allowed; with none,
    /// g∞ must be 1 and the material is elastic.
    pub fn new(elastic: M, long_term_ratio: f64, terms: Vec<PronyTerm>) -> Result<Self> {
        if elastic.history_len() != 0 {
            return Err(Error::invalid(
                "elastic",
                elastic.name(),
                "an elastic material (no history variables)",
            ));
        }
        check_range("long_term_ratio", long_term_ratio, 0.0, 1.0, (false, false))?;
        for (i, t) in terms.iter().enumerate() {
            check_range(
                &format!("terms[{i}].relaxation_time"),
                t.relaxation_time,
                0.0,
                f64::INFINITY,
                (true, true),
            )?;
            check_range(
                &format!("terms[{i}].weight"),
                t.weight,
                0.0,
                1.0,
                (false, false),
            )?;
        }
        let sum = long_term_ratio + terms.iter().map(|t| t.weight).sum::<f64>();
        if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
            return Err(Error::invalid(
                "terms[].weight",
                format!("long_term_ratio + Σ weight = {sum}"),
                format!(
                    "weights with long_term_ratio + Σ weight = 1 (to {WEIGHT_SUM_TOLERANCE:e})"
                ),
            ));
        }
        Ok(Self {
            elastic,
            long_term_ratio,
            terms,
        })
    }

    /// Prony series with the relaxation times `taus` and equal weights
    /// gᵢ = (1 − g∞)/n, g∞ = `long_term_ratio`.
    pub fn equal_terms(elastic: M, long_term_ratio: f64, taus: &[f64]) -> Result<Self> {
        check_range("long_term_ratio", long_term_ratio, 0.0, 1.0, (false, false))?;
        let weight = if taus.is_empty() {
            0.0
        } else {
            (1.0 - long_term_ratio) / taus.len() as f64
        };
        let terms = taus
            .iter()
            .map(|&relaxation_time| PronyTerm {
                relaxation_time,
                weight,
            })
            .collect();
        Self::new(elastic, long_term_ratio, terms)
    }

    /// The instantaneous elastic material.
    pub fn elastic(&self) -> &M {
        &self.elastic
    }

    /// Long-term ratio g∞ = g(∞).
    pub fn long_term_ratio(&self) -> f64 {
        self.long_term_ratio
    }

    /// The Prony terms.
    pub fn terms(&self) -> &[PronyTerm] {
        &self.terms
    }

    /// Normalised relaxation function g(t) = g∞ + Σᵢ gᵢ exp(−t/τᵢ), t ≥ 0.
    pub fn relaxation_function(&self, t: f64) -> f64 {
        self.long_term_ratio
            + self
                .terms
                .iter()
                .map(|p| p.weight * (-t / p.relaxation_time).exp())
                .sum::<f64>()
    }

    /// Long-term (fully relaxed) shear modulus g∞ μ₀.
    pub fn long_term_shear_modulus(&self) -> f64 {
        self.long_term_ratio * self.elastic.shear_modulus()
    }

    /// Ratio g∞ + Σᵢ gᵢ γᵢ(Δt) of the algorithmic to the instantaneous
    /// tangent for a step `dt`: 1 for Δt = 0, → g∞ for Δt ≫ maxᵢ τᵢ.
    pub fn algorithmic_ratio(&self, dt: f64) -> f64 {
        self.long_term_ratio
            + self
                .terms
                .iter()
                .map(|p| p.weight * integration_factors(dt, p.relaxation_time).1)
                .sum::<f64>()
    }
}

impl<M: Material> Material for SimoViscoelastic<M> {
    fn name(&self) -> &'static str {
        "simo-viscoelastic"
    }

    /// The elastic material's kinematics.
    fn kinematics(&self) -> Kinematics {
        self.elastic.kinematics()
    }

    /// The elastic volumetric function (the volumetric part does not relax).
    fn volumetric(&self) -> &Volumetric {
        self.elastic.volumetric()
    }

    /// Instantaneous shear modulus μ₀ of the elastic material (2(C₁₀ + C₀₁)
    /// for Mooney-Rivlin).
    fn shear_modulus(&self) -> f64 {
        self.elastic.shear_modulus()
    }

    fn history_len(&self) -> usize {
        6 * (self.terms.len() + 1)
    }

    fn init_history(&self, history: &mut [f64]) {
        debug_assert_eq!(history.len(), self.history_len());
        history.fill(0.0);
    }

    fn isochoric(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> IsoResponse {
        let inst = self.elastic.isochoric(f, step, &[], &mut []);
        let (energy, stress, ratio) =
            self.update(f, step, inst.energy, &inst.stress, history_old, history_new);
        IsoResponse {
            energy,
            stress,
            tangent: inst.tangent * ratio,
        }
    }

    fn isochoric_stress(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> (f64, Vector6<f64>) {
        let (e0, s0) = self.elastic.isochoric_stress(f, step, &[], &mut []);
        let (energy, stress, _) = self.update(f, step, e0, &s0, history_old, history_new);
        (energy, stress)
    }
}

impl<M: Material> SimoViscoelastic<M> {
    /// The history update of one step (module documentation) given the
    /// instantaneous elastic energy ψ₀ and stress **S**₀ at **F**: returns the
    /// incremental energy, the algorithmic stress and the tangent ratio
    /// g∞ + Σᵢ gᵢ γᵢ; writes **H**ᵢⁿ⁺¹ and **S**₀ⁿ⁺¹ into `history_new`.
    fn update(
        &self,
        f: &Matrix3<f64>,
        step: TimeStep,
        psi0: f64,
        s0: &Vector6<f64>,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> (f64, Vector6<f64>, f64) {
        debug_assert!(step.dt >= 0.0, "negative time step {}", step.dt);
        debug_assert_eq!(history_old.len(), self.history_len());
        debug_assert_eq!(history_new.len(), self.history_len());
        let n = self.terms.len();
        let s0_old = Vector6::from_column_slice(&history_old[6 * n..6 * n + 6]);
        let ds0 = s0 - s0_old;

        let mut stress = s0 * self.long_term_ratio;
        let mut ratio = self.long_term_ratio;
        // Σ gᵢ (aᵢ Hᵢⁿ − γᵢ S₀ⁿ): the frozen-history part of the stress.
        let mut frozen = Vector6::zeros();
        for (i, term) in self.terms.iter().enumerate() {
            let (a, gamma) = integration_factors(step.dt, term.relaxation_time);
            let range = 6 * i..6 * i + 6;
            let h_old = Vector6::from_column_slice(&history_old[range.clone()]);
            let h_new = h_old * a + ds0 * gamma;
            history_new[range].copy_from_slice(h_new.as_slice());
            stress += h_new * term.weight;
            ratio += term.weight * gamma;
            frozen += (h_old * a - s0_old * gamma) * term.weight;
        }
        history_new[6 * n..6 * n + 6].copy_from_slice(s0.as_slice());

        // E (finite strain) or ε (small strain): the strain the stress is
        // conjugate to.
        let strain = match self.elastic.kinematics() {
            Kinematics::Finite => 0.5 * (f.transpose() * f - Matrix3::identity()),
            Kinematics::Small => {
                let grad_u = f - Matrix3::identity();
                0.5 * (grad_u + grad_u.transpose())
            }
        };
        (
            ratio * psi0 + frozen.dot(&to_voigt_strain(&strain)),
            stress,
            ratio,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::material::{full_response, VolumetricKind};

    fn elastic() -> MooneyRivlin {
        MooneyRivlin::from_young(6000.0, 0.49, 0.5, VolumetricKind::Quadratic).unwrap()
    }

    /// g∞ = 0.3 and three equal terms at τ = 1, 11, 111 s.
    fn material() -> SimoViscoelastic {
        SimoViscoelastic::equal_terms(elastic(), 0.3, &[1.0, 11.0, 111.0]).unwrap()
    }

    fn sample_f() -> Matrix3<f64> {
        Matrix3::new(1.1, 0.2, 0.0, -0.05, 0.95, 0.1, 0.02, 0.0, 1.05)
    }

    fn field_of(r: Result<SimoViscoelastic>) -> String {
        match r {
            Err(Error::InvalidParameter { field, .. }) => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    fn term(relaxation_time: f64, weight: f64) -> PronyTerm {
        PronyTerm {
            relaxation_time,
            weight,
        }
    }

    /// Runs `f(t)` at the step times `dt, 2dt, …, steps·dt` from the relaxed
    /// state and returns the responses.
    fn run(
        m: &SimoViscoelastic,
        dt: f64,
        steps: usize,
        f: impl Fn(f64) -> Matrix3<f64>,
    ) -> Vec<(f64, IsoResponse)> {
        let mut old = vec![0.0; m.history_len()];
        m.init_history(&mut old);
        let mut new = old.clone();
        (1..=steps)
            .map(|k| {
                let t = k as f64 * dt;
                let r = m.isochoric(&f(t), TimeStep { dt }, &old, &mut new);
                std::mem::swap(&mut old, &mut new);
                (t, r)
            })
            .collect()
    }

    #[test]
    fn validation_names_the_field() {
        let e = elastic();
        let v = |g, t| SimoViscoelastic::new(e.clone(), g, t);
        assert_eq!(field_of(v(-0.1, vec![term(1.0, 1.1)])), "long_term_ratio");
        assert_eq!(field_of(v(1.5, vec![])), "long_term_ratio");
        assert_eq!(field_of(v(f64::NAN, vec![])), "long_term_ratio");
        assert_eq!(
            field_of(v(0.5, vec![term(1.0, 0.25), term(0.0, 0.25)])),
            "terms[1].relaxation_time"
        );
        assert_eq!(
            field_of(v(0.5, vec![term(f64::INFINITY, 0.5)])),
            "terms[0].relaxation_time"
        );
        assert_eq!(
            field_of(v(0.5, vec![term(1.0, 0.6), term(2.0, -0.1)])),
            "terms[1].weight"
        );
        assert_eq!(field_of(v(0.5, vec![term(1.0, 0.4)])), "terms[].weight");
        assert_eq!(field_of(v(0.5, vec![])), "terms[].weight");
        assert_eq!(
            field_of(SimoViscoelastic::equal_terms(e.clone(), 2.0, &[1.0])),
            "long_term_ratio"
        );
        assert_eq!(
            field_of(SimoViscoelastic::equal_terms(e.clone(), 0.3, &[1.0, -1.0])),
            "terms[1].relaxation_time"
        );
        // The sum is checked to 1e-12, not exactly.
        assert!(v(0.5, vec![term(1.0, 0.5 + 5e-13)]).is_ok());
        assert!(v(0.5, vec![term(1.0, 0.5 + 5e-12)]).is_err());
        assert!(v(1.0, vec![]).is_ok());
        assert!(v(0.0, vec![term(1.0, 1.0)]).is_ok());
        // the instantaneous material must be elastic (no history of its own)
        match SimoViscoelastic::new(material(), 1.0, vec![]) {
            Err(Error::InvalidParameter { field, .. }) => assert_eq!(field, "elastic"),
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn accessors_and_relaxation_function() {
        // Tolerance 1e-15 absolute: sums of three numbers of order one.
        let m = material();
        assert_eq!(m.terms().len(), 3);
        assert_eq!(m.history_len(), 24);
        assert_eq!(m.long_term_ratio(), 0.3);
        assert_eq!(m.volumetric(), m.elastic().volumetric());
        assert_eq!(m.shear_modulus(), m.elastic().shear_modulus());
        assert!((m.long_term_shear_modulus() - 0.3 * m.shear_modulus()).abs() < 1e-12);
        for t in m.terms() {
            assert!((t.weight - 0.7 / 3.0).abs() < 1e-15);
        }
        assert!((m.relaxation_function(0.0) - 1.0).abs() < 1e-15);
        assert!((m.relaxation_function(1e6) - 0.3).abs() < 1e-15);
        let g11 =
            0.3 + 0.7 / 3.0 * ((-11.0_f64).exp() + (-1.0_f64).exp() + (-11.0_f64 / 111.0).exp());
        assert!((m.relaxation_function(11.0) - g11).abs() < 1e-15);
        assert!((m.algorithmic_ratio(0.0) - 1.0).abs() < 1e-15);
        assert!((m.algorithmic_ratio(1e12) - 0.3).abs() < 1e-9);
    }

    #[test]
    fn integration_factors_limits() {
        // γ(x) = (1 − e^{−x})/x: exact 1 at 0, 1 − x/2 to O(x²) for tiny x
        // (tolerance 1e-15 absolute, the series remainder is x²/6 ≈ 2e-21),
        // and the closed form for moderate x (tolerance 1e-15).
        assert_eq!(integration_factors(0.0, 2.0), (1.0, 1.0));
        let (a, g) = integration_factors(1e-10, 1.0);
        assert!((g - (1.0 - 0.5e-10)).abs() < 1e-15 && (a - (1.0 - 1e-10)).abs() < 1e-15);
        let (a, g) = integration_factors(1.0, 2.0);
        assert!((a - (-0.5_f64).exp()).abs() < 1e-15);
        assert!((g - 2.0 * (1.0 - (-0.5_f64).exp())).abs() < 1e-15);
        assert_eq!(integration_factors(f64::INFINITY, 1.0), (0.0, 0.0));
    }

    #[test]
    fn no_terms_is_elastic() {
        // Tolerance: exact equality (g∞ = 1, no terms: the same arithmetic).
        let m = SimoViscoelastic::new(elastic(), 1.0, vec![]).unwrap();
        assert_eq!(m.history_len(), 6);
        let f = sample_f();
        let mut new = vec![0.0; 6];
        let r = m.isochoric(&f, TimeStep { dt: 0.7 }, &[0.0; 6], &mut new);
        let e = m.elastic().isochoric_response(&f);
        assert_eq!(r.stress, e.stress);
        assert_eq!(r.tangent, e.tangent);
        assert_eq!(r.energy, e.energy);
        assert_eq!(&new[..], e.stress.as_slice());
    }

    #[test]
    fn zero_step_gives_instantaneous_response() {
        // From the relaxed state a step Δt = 0 reproduces the elastic
        // (instantaneous) stress, tangent and energy, to 1e-12 relative
        // (rounding of g∞ + Σ gᵢ = 1). Tiny Δt differs by O(Δt/τ₁).
        let m = material();
        let f = sample_f();
        let e = m.elastic().isochoric_response(&f);
        for (dt, tol) in [(0.0, 1e-12), (1e-300, 1e-12), (1e-9, 1e-9)] {
            let mut new = vec![0.0; m.history_len()];
            let r = m.isochoric(&f, TimeStep { dt }, &vec![0.0; m.history_len()], &mut new);
            assert!(
                (r.stress - e.stress).norm() < tol * e.stress.norm(),
                "dt = {dt}"
            );
            assert!(
                (r.tangent - e.tangent).norm() < tol * e.tangent.norm(),
                "dt = {dt}"
            );
            assert!(
                (r.energy - e.energy).abs() < tol * e.energy.abs(),
                "dt = {dt}"
            );
            // History: Hᵢ = S₀ for every term, then S₀.
            for chunk in new.chunks_exact(6) {
                let h = Vector6::from_column_slice(chunk);
                assert!((h - e.stress).norm() < tol * e.stress.norm());
            }
        }
    }

    #[test]
    fn zero_stress_at_identity_and_deviatoric_under_held_strain() {
        // Tolerances: 1e-12 μ absolute at F = I (rounding of the deviatoric
        // projection); C : S_iso = 0 to 1e-12 |S||C| under a held strain.
        let m = material();
        let r = run(&m, 0.5, 4, |_| Matrix3::identity());
        for (_, r) in &r {
            assert!(r.stress.norm() < 1e-12 * m.shear_modulus());
            assert!(r.energy.abs() < 1e-12 * m.shear_modulus());
        }
        // Under a held strain every Hᵢ is a multiple of the same S₀, which is
        // deviatoric with respect to the current C. (Along a varying path
        // the Hᵢ carry stresses that were deviatoric with respect to earlier
        // C, so C : S_iso = 0 holds only to first order in the strain
        // increment: a property of the Puso-Weiss form of the model.)
        let f = sample_f();
        let c = f.transpose() * f;
        for (t, r) in run(&m, 0.5, 6, |_| f) {
            let s = crate::engine::material::tensor::from_voigt_stress(&r.stress);
            assert!(
                c.dot(&s).abs() < 1e-12 * r.stress.norm() * c.norm(),
                "t = {t}"
            );
        }
    }

    #[test]
    fn held_strain_relaxes_to_long_term() {
        // Step to F at t = 0⁺ (Δt = 0), then hold for 10⁴ s ≫ τ₃ = 111 s:
        // e^{−10⁴/111} ≈ 1e-39, so S_iso = g∞ S₀ and ℂ_iso = g∞ ℂ₀ to 1e-12
        // relative (rounding only).
        let m = material();
        let f = sample_f();
        let e = m.elastic().isochoric_response(&f);
        let mut old = vec![0.0; m.history_len()];
        let mut new = old.clone();
        let r0 = m.isochoric(&f, TimeStep { dt: 0.0 }, &old, &mut new);
        assert!((r0.stress - e.stress).norm() < 1e-12 * e.stress.norm());
        let mut r = r0;
        for _ in 0..100 {
            std::mem::swap(&mut old, &mut new);
            r = m.isochoric(&f, TimeStep { dt: 100.0 }, &old, &mut new);
        }
        assert!((r.stress - e.stress * 0.3).norm() < 1e-12 * e.stress.norm());
        // The algorithmic tangent belongs to the step, not to the state: for
        // Δt = 100 s it is (g∞ + Σ gᵢγᵢ) ℂ₀ ≈ 0.482 ℂ₀, not g∞ ℂ₀, since
        // γ₃ = 1.11 (1 − e^{−100/111}) ≈ 0.659.
        let ratio = m.algorithmic_ratio(100.0);
        assert!((r.tangent - e.tangent * ratio).norm() < 1e-12 * e.tangent.norm());
        assert!((ratio - 0.482).abs() < 1e-3);
        // Held from the first step of size Δt on: the update reads the jump
        // from S₀ = 0 to S₀(F) as a linear ramp over [0, Δt], so it must
        // reproduce the ramp-then-hold solution with T = Δt at every step
        // time, exactly (1e-12 relative).
        let dt = 0.75;
        let path = run(&m, dt, 40, |_| f);
        for (t, r) in path {
            let expected = 0.3
                + m.terms()
                    .iter()
                    .map(|p| {
                        let tau = p.relaxation_time;
                        p.weight * tau / dt * ((-(t - dt) / tau).exp() - (-t / tau).exp())
                    })
                    .sum::<f64>();
            assert!(
                (r.stress - e.stress * expected).norm() < 1e-12 * e.stress.norm(),
                "t = {t}"
            );
        }
    }

    /// Analytic shear stress τ(t)/(μ γ₀) of the linear viscoelastic solid
    /// g(t) under the ramp γ(t) = γ₀ min(t/T, 1).
    fn ramp_solution(m: &SimoViscoelastic, ramp: f64, t: f64) -> f64 {
        let g_inf = m.long_term_ratio();
        let terms = m.terms().iter().map(|p| (p.weight, p.relaxation_time));
        if t <= ramp {
            // (1/T) ∫₀ᵗ g(u) du
            (g_inf * t
                + terms
                    .map(|(g, tau)| g * tau * (1.0 - (-t / tau).exp()))
                    .sum::<f64>())
                / ramp
        } else {
            // (1/T) ∫_{t−T}^{t} g(u) du
            g_inf
                + terms
                    .map(|(g, tau)| g * tau / ramp * ((-(t - ramp) / tau).exp() - (-t / tau).exp()))
                    .sum::<f64>()
        }
    }

    #[test]
    fn shear_ramp_matches_linear_viscoelastic_solution() {
        // Simple shear F = I + γ(t) e₁⊗e₂, γ₀ = 1e-5, ramp over T = 11 s,
        // then hold. S₁₂ = μγ + O(μγ³), so S₀ is linear in t on each step
        // to 1e-10 relative and the update is exact whenever a step lands
        // on the kink at t = T: relative error < 1e-6 at every step time.
        let m = material();
        let mu = m.shear_modulus();
        let (gamma0, ramp) = (1e-5, 11.0);
        let f = |t: f64| {
            let mut f = Matrix3::identity();
            f[(0, 1)] = gamma0 * (t / ramp).min(1.0);
            f
        };
        for (dt, steps) in [(0.5, 34), (11.0 / 3.0, 6), (0.1, 170), (11.0, 2)] {
            for (t, r) in run(&m, dt, steps, f) {
                let expected = ramp_solution(&m, ramp, t);
                let got = r.stress[3] / (mu * gamma0);
                assert!(
                    (got - expected).abs() < 1e-6 * expected,
                    "dt {dt}, t {t}: {got} vs {expected}"
                );
            }
        }
        // The analytic values at the end of the ramp and 6 s into the hold
        // (to 1e-6, the formula above evaluated to 7 digits; the update
        // matches it to ≈ 5e-11 relative at every step time). Note: the
        // values 0.690843 and 0.595966 quoted in the task description differ
        // from this closed form by 8e-6 and 2.7e-5.
        assert!((ramp_solution(&m, ramp, 11.0) - 0.690_851_0).abs() < 1e-6);
        assert!((ramp_solution(&m, ramp, 17.0) - 0.595_992_7).abs() < 1e-6);
    }

    #[test]
    fn full_response_adds_the_elastic_volumetric_part() {
        // The volumetric part does not relax: full − isochoric is the same
        // as for the elastic material (1e-12 relative, rounding only).
        let m = material();
        let f = sample_f();
        let old: Vec<f64> = (0..m.history_len())
            .map(|i| 10.0 * (i as f64).sin())
            .collect();
        let mut new = vec![0.0; m.history_len()];
        let step = TimeStep { dt: 0.3 };
        let iso = m.isochoric(&f, step, &old, &mut new);
        let full = full_response(&m, &f, step, &old, &mut new);
        let e = m.elastic();
        let e_vol =
            full_response(e, &f, step, &[], &mut []).stress - e.isochoric_response(&f).stress;
        assert!((full.stress - iso.stress - e_vol).norm() < 1e-12 * full.stress.norm());
    }

    #[test]
    fn serde_round_trip_validates() {
        let m = material();
        let s = serde_json::to_string(&m).unwrap();
        // Tolerance 1 ulp: serde_json without its `float_roundtrip` feature
        // may parse the last digit of a float one ulp off.
        let back = serde_json::from_str::<SimoViscoelastic>(&s).unwrap();
        assert_eq!(back.terms().len(), 3);
        assert_eq!(back.long_term_ratio(), m.long_term_ratio());
        let kappa = m.volumetric().bulk_modulus;
        assert!((back.volumetric().bulk_modulus - kappa).abs() <= f64::EPSILON * kappa);
        for (a, b) in back.terms().iter().zip(m.terms()) {
            assert!((a.weight - b.weight).abs() <= f64::EPSILON);
            assert_eq!(a.relaxation_time, b.relaxation_time);
        }
        let bad = s.replace("\"long_term_ratio\":0.3", "\"long_term_ratio\":0.4");
        assert_ne!(bad, s);
        let err = serde_json::from_str::<SimoViscoelastic>(&bad).unwrap_err();
        assert!(err.to_string().contains("terms[].weight"), "{err}");
    }
}
