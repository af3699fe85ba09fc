//! Weighted, bounded least squares of model parameters to the trials: the
//! residuals r = (model − measured)/σ of every observed sample of the fitted
//! trials and of every clinical observation, minimised by
//! Levenberg-Marquardt (the `levenberg-marquardt` crate on nalgebra), the
//! Jacobian by forward differences in the optimiser's coordinates (every
//! perturbed run in parallel, rayon), the covariance from a
//! physical-coordinate Jacobian at the optimum.

use super::effects::{ParamSpec, Scale};
use super::simulate::{simulate_observation, simulate_trial};
use super::trial::{ClinicalObservation, Observable, Role, Trial};
use laryngoscopy::error::Result;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::ModelParameters;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Residual given to a sample whose run failed (in σ): large enough that
/// the optimiser rejects the step that led there.
pub const FAILED_RUN_RESIDUAL: f64 = 1.0e3;

/// A trial ready to be fitted: its patient and the σ of each observed column.
#[derive(Debug, Clone)]
pub struct PreparedTrial {
    /// The trial.
    pub trial: Trial,
    /// Its patient.
    pub patient: Patient,
    /// σ per observed column (given, or estimated), with whether it was given.
    pub sigma: Vec<(Observable, f64, bool)>,
}

/// A clinical observation ready to be fitted.
#[derive(Debug, Clone)]
pub struct PreparedObservation {
    /// The observation.
    pub obs: ClinicalObservation,
    /// Its patient.
    pub patient: Patient,
}

/// The data of a fit.
#[derive(Debug, Clone)]
pub struct Data {
    /// Trials (fitted and held out).
    pub trials: Vec<PreparedTrial>,
    /// Clinical observations (always fitted).
    pub observations: Vec<PreparedObservation>,
    /// Longest model step, s.
    pub max_dt: f64,
}

/// The model's residuals on the data for one parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Per trial, per observed column (order of `sigma`): the normalised
    /// residual of each sample (None where the sample is missing).
    pub trial_residuals: Vec<Vec<Vec<Option<f64>>>>,
    /// Per trial, per observed column: the model's value at each sample.
    pub trial_predictions: Vec<Vec<Vec<f64>>>,
    /// Per observation: normalised residual and the model's view.
    pub observation_residuals: Vec<(f64, f64)>,
    /// Runs that failed (trial or observation name and the error).
    pub failures: Vec<String>,
}

impl Data {
    /// Runs every trial and observation at `params`.
    pub fn evaluate(&self, params: &ModelParameters) -> Evaluation {
        let n = self.trials.len();
        let runs: Vec<std::result::Result<Vec<Vec<f64>>, String>> =
            (0..n + self.observations.len())
                .into_par_iter()
                .map(|k| {
                    if k < n {
                        let t = &self.trials[k];
                        simulate_trial(params, &t.patient, &t.trial, self.max_dt)
                            .map(|out| {
                                t.sigma
                                    .iter()
                                    .map(|&(o, _, _)| out.iter().map(|x| o.of(x)).collect())
                                    .collect()
                            })
                            .map_err(|e| format!("{}: {e}", t.trial.name))
                    } else {
                        let o = &self.observations[k - n];
                        simulate_observation(params, &o.patient, &o.obs, self.max_dt)
                            .map(|v| vec![vec![v]])
                            .map_err(|e| format!("{}: {e}", o.obs.name))
                    }
                })
                .collect();
        let mut ev = Evaluation {
            trial_residuals: vec![],
            trial_predictions: vec![],
            observation_residuals: vec![],
            failures: vec![],
        };
        for (k, run) in runs.into_iter().enumerate() {
            if k < n {
                let t = &self.trials[k];
                let (res, pred) = match run {
                    Ok(pred) => {
                        let res = t
                            .sigma
                            .iter()
                            .zip(&pred)
                            .map(|(&(o, s, _), p)| {
                                t.trial.observed[&o]
                                    .iter()
                                    .zip(p)
                                    .map(|(m, p)| m.map(|m| (p - m) / s))
                                    .collect()
                            })
                            .collect();
                        (res, pred)
                    }
                    Err(e) => {
                        ev.failures.push(e);
                        let res = t
                            .sigma
                            .iter()
                            .map(|&(o, _, _)| {
                                t.trial.observed[&o]
                                    .iter()
                                    .map(|m| m.map(|_| FAILED_RUN_RESIDUAL))
                                    .collect()
                            })
                            .collect();
                        let pred = t
                            .sigma
                            .iter()
                            .map(|_| vec![f64::NAN; t.trial.time.len()])
                            .collect();
                        (res, pred)
                    }
                };
                ev.trial_residuals.push(res);
                ev.trial_predictions.push(pred);
            } else {
                let o = &self.observations[k - n].obs;
                match run {
                    Ok(v) => {
                        let v = v[0][0];
                        ev.observation_residuals.push(((v - o.view) / o.sigma, v));
                    }
                    Err(e) => {
                        ev.failures.push(e);
                        ev.observation_residuals
                            .push((FAILED_RUN_RESIDUAL, f64::NAN));
                    }
                }
            }
        }
        ev
    }

    /// Number of fitted residuals.
    pub fn fitted_count(&self) -> usize {
        self.trials
            .iter()
            .filter(|t| t.trial.sidecar.role == Role::Fit)
            .map(|t| t.trial.samples())
            .sum::<usize>()
            + self.observations.len()
    }
}

impl Evaluation {
    /// The fitted residuals as one vector (fitted trials, then observations).
    pub fn fitted_vector(&self, data: &Data) -> Vec<f64> {
        let mut r = vec![];
        for (t, res) in data.trials.iter().zip(&self.trial_residuals) {
            if t.trial.sidecar.role == Role::Fit {
                r.extend(res.iter().flatten().flatten());
            }
        }
        r.extend(self.observation_residuals.iter().map(|r| r.0));
        r
    }

    /// χ² of the fitted residuals.
    pub fn chi2(&self, data: &Data) -> f64 {
        self.fitted_vector(data).iter().map(|r| r * r).sum()
    }

    /// χ² and count of the held-out trials' residuals.
    pub fn holdout_chi2(&self, data: &Data) -> (f64, usize) {
        let mut c = 0.0;
        let mut n = 0;
        for (t, res) in data.trials.iter().zip(&self.trial_residuals) {
            if t.trial.sidecar.role == Role::Holdout {
                for r in res.iter().flatten().flatten() {
                    c += r * r;
                    n += 1;
                }
            }
        }
        (c, n)
    }
}

/// Optimiser coordinate u of a physical value.
fn to_u(s: &ParamSpec, p: f64) -> f64 {
    let (lo, hi) = s.bounds;
    match s.scale {
        Scale::Log => (p.clamp(lo, hi) / s.typical).ln(),
        Scale::Linear => (2.0 * (p.clamp(lo, hi) - lo) / (hi - lo) - 1.0)
            .clamp(-1.0, 1.0)
            .asin(),
    }
}

/// Physical value of an optimiser coordinate (always inside the bounds).
fn to_p(s: &ParamSpec, u: f64) -> f64 {
    let (lo, hi) = s.bounds;
    match s.scale {
        Scale::Log => (s.typical * u.exp()).clamp(lo, hi),
        Scale::Linear => lo + (hi - lo) * (1.0 + u.sin()) / 2.0,
    }
}

/// A fit's result.
#[derive(Debug, Clone)]
pub struct FitResult {
    /// The fitted parameters.
    pub specs: Vec<ParamSpec>,
    /// Their values.
    pub values: Vec<f64>,
    /// Standard errors (from the covariance; NaN if singular).
    pub std_errors: Vec<f64>,
    /// Correlation matrix of the parameters.
    pub correlation: DMatrix<f64>,
    /// The model parameters at the optimum.
    pub params: ModelParameters,
    /// The evaluation at the optimum.
    pub evaluation: Evaluation,
    /// χ² of the fitted residuals.
    pub chi2: f64,
    /// Number of fitted residuals.
    pub n: usize,
    /// χ² and count of the held-out residuals.
    pub holdout: (f64, usize),
    /// Model evaluations (each runs every trial) and wall time, s.
    pub evaluations: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// The optimiser's termination, in words.
    pub termination: String,
}

impl FitResult {
    /// χ²/(n − k).
    pub fn reduced_chi2(&self) -> f64 {
        self.chi2 / (self.n as f64 - self.values.len() as f64).max(1.0)
    }

    /// BIC = χ² + k ln n (Gaussian errors of known σ, up to a constant).
    pub fn bic(&self) -> f64 {
        self.chi2 + self.values.len() as f64 * (self.n as f64).ln()
    }

    /// The 95 % interval of parameter `i`.
    pub fn interval(&self, i: usize) -> (f64, f64) {
        let h = 1.96 * self.std_errors[i];
        (self.values[i] - h, self.values[i] + h)
    }

    /// The index of a parameter by FMU name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.specs.iter().position(|s| s.name == name)
    }
}

struct Problem<'a> {
    data: &'a Data,
    base: &'a ModelParameters,
    specs: &'a [ParamSpec],
    u: DVector<f64>,
    residuals: Option<DVector<f64>>,
    evaluations: &'a AtomicUsize,
}

impl Problem<'_> {
    fn params_at(&self, u: &[f64]) -> Result<ModelParameters> {
        let mut p = self.base.clone();
        for (s, &u) in self.specs.iter().zip(u) {
            s.apply(&mut p, to_p(s, u))?;
        }
        Ok(p)
    }

    fn residuals_at(&self, u: &[f64]) -> Option<DVector<f64>> {
        let p = self.params_at(u).ok()?;
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        Some(DVector::from_vec(
            self.data.evaluate(&p).fitted_vector(self.data),
        ))
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, u: &DVector<f64>) {
        self.u.copy_from(u);
        self.residuals = self.residuals_at(u.as_slice());
    }

    fn params(&self) -> DVector<f64> {
        self.u.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.residuals.clone()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r0 = self.residuals.as_ref()?;
        let h = 1e-3;
        let cols: Vec<Option<DVector<f64>>> = (0..self.specs.len())
            .into_par_iter()
            .map(|j| {
                let mut u = self.u.as_slice().to_vec();
                // step away from the sine map's turning points
                let step = if self.specs[j].scale == Scale::Linear && u[j].cos() < 0.0 {
                    -h
                } else {
                    h
                };
                u[j] += step;
                self.residuals_at(&u).map(|r| (r - r0) / step)
            })
            .collect();
        let mut jac = DMatrix::zeros(r0.len(), self.specs.len());
        for (j, c) in cols.into_iter().enumerate() {
            jac.set_column(j, &c?);
        }
        Some(jac)
    }
}

/// Fits `specs` (starting from `start`, physical values) on top of `base`.
pub fn fit(
    data: &Data,
    base: &ModelParameters,
    specs: &[ParamSpec],
    start: &[f64],
) -> Result<FitResult> {
    let t0 = Instant::now();
    let evaluations = AtomicUsize::new(0);
    let u0: Vec<f64> = specs.iter().zip(start).map(|(s, &p)| to_u(s, p)).collect();
    let mut problem = Problem {
        data,
        base,
        specs,
        u: DVector::from_vec(u0.clone()),
        residuals: None,
        evaluations: &evaluations,
    };
    problem.params_at(&u0)?; // a parameter the model does not have is an error here
    problem.set_params(&DVector::from_vec(u0));
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(20)
        .with_ftol(1e-6)
        .with_xtol(1e-6)
        .minimize(problem);
    let values: Vec<f64> = specs
        .iter()
        .zip(problem.u.iter())
        .map(|(s, &u)| to_p(s, u))
        .collect();
    let mut params = base.clone();
    for (s, &v) in specs.iter().zip(&values) {
        s.apply(&mut params, v)?;
    }
    let evaluation = data.evaluate(&params);
    evaluations.fetch_add(1, Ordering::Relaxed);
    let (std_errors, correlation) =
        covariance(data, base, specs, &values, &evaluation, &evaluations)?;
    let chi2 = evaluation.chi2(data);
    let holdout = evaluation.holdout_chi2(data);
    Ok(FitResult {
        specs: specs.to_vec(),
        values,
        std_errors,
        correlation,
        params,
        holdout,
        n: data.fitted_count(),
        chi2,
        evaluation,
        evaluations: evaluations.load(Ordering::Relaxed),
        seconds: t0.elapsed().as_secs_f64(),
        termination: format!(
            "{:?} after {} evaluations",
            report.termination, report.number_of_evaluations
        ),
    })
}

/// Physical-coordinate Jacobian of the fitted residuals at `values`:
/// forward differences of 1e-3 × the typical size (inward at a bound).
pub fn physical_jacobian(
    data: &Data,
    base: &ModelParameters,
    specs: &[ParamSpec],
    values: &[f64],
    at: &Evaluation,
    steps: &[f64],
    evaluations: &AtomicUsize,
) -> Result<DMatrix<f64>> {
    let r0 = DVector::from_vec(at.fitted_vector(data));
    let cols: Vec<Result<DVector<f64>>> = (0..specs.len())
        .into_par_iter()
        .map(|j| {
            let s = &specs[j];
            let mut h = steps[j];
            if values[j] + h > s.bounds.1 {
                h = -h;
            }
            let mut p = base.clone();
            for (k, (sk, &v)) in specs.iter().zip(values).enumerate() {
                sk.apply(&mut p, if k == j { v + h } else { v })?;
            }
            evaluations.fetch_add(1, Ordering::Relaxed);
            let r = DVector::from_vec(data.evaluate(&p).fitted_vector(data));
            Ok((r - &r0) / h)
        })
        .collect();
    let mut jac = DMatrix::zeros(r0.len(), specs.len());
    for (j, c) in cols.into_iter().enumerate() {
        jac.set_column(j, &c?);
    }
    Ok(jac)
}

/// Standard errors and correlations from the Fisher information JᵀJ
/// (σ known), scaled by the reduced χ² when it exceeds 1 (a misfit widens
/// the intervals instead of hiding).
fn covariance(
    data: &Data,
    base: &ModelParameters,
    specs: &[ParamSpec],
    values: &[f64],
    at: &Evaluation,
    evaluations: &AtomicUsize,
) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let steps: Vec<f64> = specs
        .iter()
        .zip(values)
        .map(|(s, &v)| 1e-3 * v.abs().max(s.typical))
        .collect();
    let jac = physical_jacobian(data, base, specs, values, at, &steps, evaluations)?;
    let chi2 = at.chi2(data);
    let dof = (data.fitted_count() as f64 - specs.len() as f64).max(1.0);
    Ok(covariance_of(&jac, (chi2 / dof).max(1.0)))
}

/// Standard errors and correlation matrix of (JᵀJ)⁻¹ × `scale`.
pub fn covariance_of(jac: &DMatrix<f64>, scale: f64) -> (Vec<f64>, DMatrix<f64>) {
    let k = jac.ncols();
    let fisher = jac.transpose() * jac;
    match fisher.clone().try_inverse() {
        Some(cov) => {
            let cov = cov * scale;
            let se: Vec<f64> = (0..k).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
            let corr = DMatrix::from_fn(k, k, |i, j| cov[(i, j)] / (se[i] * se[j]));
            (se, corr)
        }
        None => (vec![f64::NAN; k], DMatrix::from_element(k, k, f64::NAN)),
    }
}
