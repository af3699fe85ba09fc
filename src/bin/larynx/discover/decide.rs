//! Scoring a candidate effect against the current model, the identifiability
//! of candidate pairs under the data's protocol, detection thresholds, and
//! the rule that names an effect or says why it does not.
//!
//! # The rule
//! A candidate *passes* when its refit (the current model plus the effect,
//! every parameter free) improves the fit by ΔBIC ≥ [`MIN_DELTA_BIC`], the
//! 95 % interval of its switch parameter excludes the null value, the
//! held-out χ² (if any trial is held out) does not grow, it explains at
//! least [`MIN_SHARE`] of the current model's excess χ² (χ² − degrees of
//! freedom: an effect that removes a sliver of a large misfit is not *the*
//! missing effect), and no run failed.
//! Then, in order:
//! * no candidate passes: "nothing named" if the current model's reduced χ²
//!   is at most [`MAX_REDUCED_CHI2`], else "unexplained residual remains";
//! * the best passing candidate (largest ΔBIC) correlates with a base
//!   parameter by |ρ| > [`MAX_CORRELATION`]: "not identifiable" (it is
//!   confounded with that parameter under this protocol);
//! * the runner-up also passes and either leads by less than
//!   [`MIN_LEAD_BIC`] or the pair is confounded (|ρ| > [`MAX_CORRELATION`]
//!   in the identifiability matrix): "ambiguous between A and B", with the
//!   protocol that would separate them;
//! * otherwise the best candidate is named.

use super::effects::Effect;
use super::fit::FitResult;
use nalgebra::DMatrix;
use serde::Serialize;

/// Smallest BIC improvement that names an effect ("very strong" evidence,
/// Kass and Raftery 1995).
pub const MIN_DELTA_BIC: f64 = 10.0;
/// Smallest lead in ΔBIC of the best candidate over a passing runner-up.
pub const MIN_LEAD_BIC: f64 = 10.0;
/// Parameters correlated beyond this are confounded.
pub const MAX_CORRELATION: f64 = 0.95;
/// Smallest share of the current excess χ² that a named effect explains.
pub const MIN_SHARE: f64 = 0.25;
/// Reduced χ² at or below which the current model explains the data.
pub const MAX_REDUCED_CHI2: f64 = 1.2;

/// The score of one candidate's refit.
#[derive(Debug, Clone, Serialize)]
pub struct Score {
    /// The candidate.
    pub effect: &'static str,
    /// χ² before − after.
    pub delta_chi2: f64,
    /// BIC before − after.
    pub delta_bic: f64,
    /// Value and 95 % interval of its switch parameter.
    pub switch: (f64, (f64, f64)),
    /// Whether the interval excludes the null.
    pub excludes_null: bool,
    /// Held-out χ² before and after (None without held-out trials).
    pub holdout: Option<(f64, f64)>,
    /// Largest |ρ| of its parameters with a base parameter, and which.
    pub base_correlation: (f64, &'static str),
    /// Runs that failed in the refit.
    pub failures: usize,
    /// Reduced χ² after.
    pub reduced_chi2: f64,
    /// Δχ² over the current model's excess χ² (χ² − degrees of freedom).
    pub explained_share: f64,
    /// Whether it passes (module documentation).
    pub passes: bool,
    /// Wall time of the refit, s, and its model evaluations.
    pub seconds: f64,
    /// Model evaluations of the refit.
    pub evaluations: usize,
    /// Levenberg-Marquardt iterations of the refit.
    pub lm_iterations: usize,
    /// The solver's work in the refit's model runs.
    pub work: super::fit::WorkCount,
    /// Why the refit was stopped early (it could not change the verdict).
    pub stopped: Option<String>,
}

/// Scores the refit `with` of `effect` against the current fit `current`
/// (whose parameters are the base ones for this comparison).
pub fn score(effect: &Effect, current: &FitResult, with: &FitResult) -> Score {
    let i = with
        .index(effect.switch().name)
        .expect("the switch is fitted");
    let null = effect.switch().null.unwrap_or(0.0);
    let (lo, hi) = with.interval(i);
    let excludes_null = lo.is_finite() && hi.is_finite() && (lo > null || hi < null);
    let holdout = (current.holdout.1 > 0).then_some((current.holdout.0, with.holdout.0));
    let mut base_correlation = (0.0, "");
    for (k, s) in with.specs.iter().enumerate() {
        if effect.params.iter().any(|p| p.name == s.name) {
            continue;
        }
        for (j, _) in effect.params.iter().enumerate() {
            let jj = with.index(effect.params[j].name).expect("fitted");
            let r = with.correlation[(k, jj)].abs();
            if r.is_nan() || r > base_correlation.0 {
                base_correlation = (if r.is_nan() { 1.0 } else { r }, s.name);
            }
        }
    }
    let delta_chi2 = current.chi2 - with.chi2;
    let delta_bic = current.bic() - with.bic();
    let failures = with.evaluation.failures.len();
    let holdout_ok = holdout.is_none_or(|(b, a)| a <= b * (1.0 + 1e-9));
    let excess = current.chi2 - (current.n as f64 - current.values.len() as f64);
    let explained_share = if excess > 0.0 {
        delta_chi2 / excess
    } else {
        f64::INFINITY
    };
    Score {
        effect: effect.name,
        delta_chi2,
        delta_bic,
        switch: (with.values[i], (lo, hi)),
        excludes_null,
        holdout,
        base_correlation,
        failures,
        reduced_chi2: with.reduced_chi2(),
        explained_share,
        passes: delta_bic >= MIN_DELTA_BIC
            && excludes_null
            && holdout_ok
            && explained_share >= MIN_SHARE
            && failures == 0,
        seconds: with.seconds,
        evaluations: with.evaluations,
        lm_iterations: with.lm_iterations,
        work: with.work,
        stopped: with.stopped.clone(),
    }
}

/// The largest χ² (of the fitted residuals) at which a refit of `effect`
/// (with `k` parameters in all) can still change the verdict, given the
/// refits `done` before it in this iteration:
/// * if one of them passes and is not confounded with `effect` in the
///   identifiability matrix (|ρ| ≤ [`MAX_CORRELATION`]), the refit matters
///   only if it comes within [`MIN_LEAD_BIC`] of the best such one:
///   BIC ≤ BIC_best + MIN_LEAD_BIC;
/// * otherwise it matters if it can pass: BIC ≤ BIC_current − [`MIN_DELTA_BIC`].
///
/// χ²_target = BIC_target − k ln n. (A fit that stays above it is stopped,
/// [`super::fit`]; its score does not pass.)
pub fn target_chi2(
    current: &FitResult,
    effect: &Effect,
    k: usize,
    done: &[(Effect, FitResult, Score)],
    ident: Option<&Identifiability>,
) -> f64 {
    let ln_n = (current.n as f64).ln();
    let best = done
        .iter()
        .filter(|(e, _, s)| {
            s.passes
                && ident
                    .and_then(|i| i.correlation(e.name, effect.name))
                    .is_some_and(|r| r <= MAX_CORRELATION)
        })
        .map(|(_, f, _)| f.bic())
        .min_by(f64::total_cmp);
    let bic = match best {
        Some(b) => b + MIN_LEAD_BIC,
        None => current.bic() - MIN_DELTA_BIC,
    };
    bic - k as f64 * ln_n
}

/// The outcome of one iteration.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Verdict {
    /// An effect is named (index into the scores).
    Named {
        /// The effect.
        effect: &'static str,
    },
    /// Nothing passes and the model explains the data.
    NothingNamed {
        /// The reduced χ² of the current model.
        reduced_chi2: f64,
    },
    /// Nothing passes and the residual is larger than the noise.
    Unexplained {
        /// The reduced χ² of the current model.
        reduced_chi2: f64,
    },
    /// The best candidate is confounded with a base parameter.
    NotIdentifiable {
        /// The effect.
        effect: &'static str,
        /// The base parameter.
        with: &'static str,
        /// |ρ|.
        correlation: f64,
    },
    /// Two candidates explain the data about equally well.
    Ambiguous {
        /// The best.
        a: &'static str,
        /// The runner-up.
        b: &'static str,
        /// ΔBIC of each.
        delta_bic: (f64, f64),
        /// Their correlation under the protocol (if computed).
        correlation: Option<f64>,
        /// The experiment that would separate them.
        separating_protocol: String,
    },
}

impl Verdict {
    /// The verdict in words, as printed last by `larynx discover`.
    pub fn words(&self) -> String {
        match self {
            Verdict::Named { effect } => format!("named: {effect}"),
            Verdict::NothingNamed { reduced_chi2 } => format!(
                "nothing named: the model explains the data (reduced chi2 {reduced_chi2:.2})"
            ),
            Verdict::Unexplained { reduced_chi2 } => format!(
                "unexplained residual remains (reduced chi2 {reduced_chi2:.2}; no candidate passes)"
            ),
            Verdict::NotIdentifiable {
                effect,
                with,
                correlation,
            } => format!(
                "not identifiable: {effect} is confounded with {with} (|rho| = {correlation:.3})"
            ),
            Verdict::Ambiguous {
                a,
                b,
                separating_protocol,
                ..
            } => {
                format!("ambiguous between {a} and {b}; to separate them: {separating_protocol}")
            }
        }
    }
}

/// Pairwise identifiability of the candidates under the data's protocol:
/// the correlation matrix of (base parameters, one switch per candidate)
/// from the Fisher information of secant sensitivities (each effect
/// switched on at its typical size at the current fit).
#[derive(Debug, Clone)]
pub struct Identifiability {
    /// Names: base parameters, then candidates.
    pub names: Vec<&'static str>,
    /// Correlation matrix (NaN where singular).
    pub correlation: DMatrix<f64>,
    /// Per candidate: the detection threshold of its switch parameter (the
    /// size at which the expected ΔBIC, linearised, reaches
    /// [`MIN_DELTA_BIC`]) in its unit; ∞ when the data do not see it.
    pub thresholds: Vec<(&'static str, f64, &'static str)>,
    /// Per candidate: the score test (linearised refit) at the current fit.
    pub screening: Vec<Screen>,
    /// The model runs of the score test.
    pub work: super::fit::WorkCount,
}

/// The linearised refit of a candidate (a score test): the current
/// residual r projected on the candidate's secant sensitivity c after the
/// base parameters are refitted (c⊥ = (I − B(BᵀB)⁻¹Bᵀ) c): the step
/// a = −c⊥·r/|c⊥|² (0 if it has the wrong sign for an effect bounded at its
/// null), Δχ² ≈ (c⊥·r)²/|c⊥|² and ΔBIC ≈ Δχ² − k ln n. Only the best
/// candidates by this estimate are refitted in full ([`MAX_REFITS`]).
#[derive(Debug, Clone, Serialize)]
pub struct Screen {
    /// The candidate.
    pub effect: &'static str,
    /// The linearised step of its switch parameter.
    pub step: f64,
    /// The linearised Δχ².
    pub delta_chi2: f64,
    /// The linearised ΔBIC.
    pub delta_bic: f64,
    /// Whether it is refitted in full.
    pub refit: bool,
}

/// At most this many candidates (the best by the score test, with a
/// linearised ΔBIC ≥ 0) are refitted per iteration: the best, to name it,
/// and the runner-up, to tell whether the choice is ambiguous.
pub const MAX_REFITS: usize = 2;

impl Identifiability {
    /// |ρ| between two names (None if either is absent).
    pub fn correlation(&self, a: &str, b: &str) -> Option<f64> {
        let i = self.names.iter().position(|n| *n == a)?;
        let j = self.names.iter().position(|n| *n == b)?;
        Some(self.correlation[(i, j)].abs())
    }
}

/// The decision of one iteration from the candidates' scores.
pub fn decide(
    scores: &[Score],
    library: &[Effect],
    current_reduced_chi2: f64,
    ident: Option<&Identifiability>,
) -> Verdict {
    let mut passing: Vec<&Score> = scores.iter().filter(|s| s.passes).collect();
    passing.sort_by(|a, b| b.delta_bic.total_cmp(&a.delta_bic));
    let Some(best) = passing.first() else {
        return if current_reduced_chi2 <= MAX_REDUCED_CHI2 {
            Verdict::NothingNamed {
                reduced_chi2: current_reduced_chi2,
            }
        } else {
            Verdict::Unexplained {
                reduced_chi2: current_reduced_chi2,
            }
        };
    };
    if best.base_correlation.0 > MAX_CORRELATION {
        return Verdict::NotIdentifiable {
            effect: best.effect,
            with: best.base_correlation.1,
            correlation: best.base_correlation.0,
        };
    }
    if let Some(second) = passing.get(1) {
        let rho = ident.and_then(|i| i.correlation(best.effect, second.effect));
        if best.delta_bic - second.delta_bic < MIN_LEAD_BIC
            || rho.is_some_and(|r| r > MAX_CORRELATION)
        {
            let need = |n: &str| {
                library
                    .iter()
                    .find(|e| e.name == n)
                    .map(|e| e.needs)
                    .unwrap_or("")
            };
            return Verdict::Ambiguous {
                a: best.effect,
                b: second.effect,
                delta_bic: (best.delta_bic, second.delta_bic),
                correlation: rho,
                separating_protocol: format!(
                    "{} needs {}; {} needs {}",
                    best.effect,
                    need(best.effect),
                    second.effect,
                    need(second.effect)
                ),
            };
        }
    }
    Verdict::Named {
        effect: best.effect,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discover::effects::LIBRARY;

    fn s(effect: &'static str, delta_bic: f64, passes: bool) -> Score {
        Score {
            effect,
            delta_chi2: delta_bic + 2.0,
            delta_bic,
            switch: (0.3, (0.2, 0.4)),
            excludes_null: passes,
            holdout: None,
            base_correlation: (0.3, "stiffness"),
            failures: 0,
            reduced_chi2: 1.0,
            explained_share: 0.9,
            passes,
            seconds: 0.0,
            evaluations: 0,
            lm_iterations: 0,
            work: Default::default(),
            stopped: None,
        }
    }

    #[test]
    fn the_rule_names_only_a_clear_winner() {
        let named = decide(
            &[s("relaxation", 200.0, true), s("friction", 20.0, true)],
            &LIBRARY,
            5.0,
            None,
        );
        assert_eq!(
            named,
            Verdict::Named {
                effect: "relaxation"
            }
        );
        let amb = decide(
            &[s("relaxation", 200.0, true), s("friction", 195.0, true)],
            &LIBRARY,
            5.0,
            None,
        );
        assert!(
            matches!(
                amb,
                Verdict::Ambiguous {
                    a: "relaxation",
                    b: "friction",
                    ..
                }
            ),
            "{amb:?}"
        );
        let none = decide(&[s("relaxation", 5.0, false)], &LIBRARY, 1.05, None);
        assert!(matches!(none, Verdict::NothingNamed { .. }));
        let unexplained = decide(&[s("relaxation", 5.0, false)], &LIBRARY, 3.0, None);
        assert!(matches!(unexplained, Verdict::Unexplained { .. }));
        let mut c = s("ligament", 50.0, true);
        c.base_correlation = (0.99, "stiffness");
        let ni = decide(&[c], &LIBRARY, 3.0, None);
        assert!(matches!(
            ni,
            Verdict::NotIdentifiable {
                effect: "ligament",
                with: "stiffness",
                ..
            }
        ));
    }
}
