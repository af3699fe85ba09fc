//! Weighted, bounded least squares of model parameters to the trials: the
//! residuals r = (model − measured)/σ of every observed sample of the fitted
//! trials and of every clinical observation, minimised by
//! Levenberg-Marquardt (the `levenberg-marquardt` crate on nalgebra), the
//! Jacobian by forward differences in the optimiser's coordinates (every
//! perturbed run in parallel, rayon), the covariance from a
//! physical-coordinate Jacobian at the optimum.
//!
//! # Cost
//! A fit costs model runs: every evaluation runs each fitted trial once
//! (held-out trials are run only once, at the optimum: they are scored, not
//! fitted), a Levenberg-Marquardt iteration k + 1 evaluations for k
//! parameters, the covariance k more. [`Work`] counts the runs and the
//! solver's work in them (Newton iterations, tangent and residual
//! assemblies, increment cuts), and [`FitResult::work`] reports them.
//!
//! # Stopping a candidate that cannot matter
//! A fit may be given a target: the χ² above which its result cannot change
//! the verdict ([`fit`]'s `target`). At every Jacobian after the first, the
//! Gauss-Newton minimum of the linearised residuals r + J δ (unconstrained
//! in the optimiser's coordinates) is χ²_GN; the fit stops when even twice
//! the predicted reduction would leave it above the target,
//! χ²_now − 2 (χ²_now − χ²_GN) > χ²_target. This is a safety factor, not
//! a bound: a strongly non-linear model could still get below it, and the
//! report says which fits were stopped (their score then does not pass).

use super::effects::{ParamSpec, Scale};
use super::simulate::{simulate_observation_counted, simulate_trial_counted};
use super::trial::{ClinicalObservation, Observable, Role, Trial};
use laryngoscopy::engine::solver::SolverStats;
use laryngoscopy::error::Result;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::ModelParameters;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Jacobians a fit computes before it may be stopped for its target.
pub const MIN_JACOBIANS_BEFORE_STOP: usize = 2;

/// Which runs an evaluation makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// The fitted trials and the observations (the residuals of a fit).
    Fitted,
    /// The held-out trials only.
    Holdout,
}

impl Scope {
    fn runs(self, role: Role) -> bool {
        match self {
            Scope::Fitted => role == Role::Fit,
            Scope::Holdout => role == Role::Holdout,
        }
    }
}

/// The solver's work in model runs, summed over threads.
#[derive(Debug, Default)]
pub struct Work {
    evaluations: AtomicUsize,
    runs: AtomicUsize,
    failed_runs: AtomicUsize,
    newton_iterations: AtomicUsize,
    tangent_assemblies: AtomicUsize,
    residual_assemblies: AtomicUsize,
    cuts: AtomicUsize,
}

/// What [`Work`] counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct WorkCount {
    /// Evaluations (each runs every fitted trial and observation).
    pub evaluations: usize,
    /// Model runs (one trial or observation each).
    pub runs: usize,
    /// Runs that failed.
    pub failed_runs: usize,
    /// Newton iterations.
    pub newton_iterations: usize,
    /// Tangent assemblies (each followed by a factorisation).
    pub tangent_assemblies: usize,
    /// Residual-only assemblies (quasi-Newton iterations, line searches).
    pub residual_assemblies: usize,
    /// Increment cuts (halvings of a step that did not converge).
    pub cuts: usize,
}

impl Work {
    /// Adds one run.
    pub fn add(&self, stats: &SolverStats, failed: bool) {
        let r = Ordering::Relaxed;
        self.runs.fetch_add(1, r);
        self.failed_runs.fetch_add(usize::from(failed), r);
        self.newton_iterations.fetch_add(stats.iterations, r);
        self.tangent_assemblies.fetch_add(stats.assemblies, r);
        self.residual_assemblies
            .fetch_add(stats.residual_assemblies, r);
        self.cuts.fetch_add(stats.cuts, r);
    }

    /// Counts one evaluation.
    pub fn evaluation(&self) {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
    }

    /// The counts so far.
    pub fn count(&self) -> WorkCount {
        let r = Ordering::Relaxed;
        WorkCount {
            evaluations: self.evaluations.load(r),
            runs: self.runs.load(r),
            failed_runs: self.failed_runs.load(r),
            newton_iterations: self.newton_iterations.load(r),
            tangent_assemblies: self.tangent_assemblies.load(r),
            residual_assemblies: self.residual_assemblies.load(r),
            cuts: self.cuts.load(r),
        }
    }
}

impl WorkCount {
    /// The counts in words, for progress lines.
    pub fn words(&self) -> String {
        format!(
            "{} evaluations, {} runs ({} failed), {} Newton iterations, {} tangents, {} residual assemblies, {} cuts",
            self.evaluations,
            self.runs,
            self.failed_runs,
            self.newton_iterations,
            self.tangent_assemblies,
            self.residual_assemblies,
            self.cuts
        )
    }
}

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
    /// Runs the trials and observations of `scope` at `params`, adding their
    /// work to `work`. A trial outside the scope gets no residuals (None)
    /// and NaN predictions; an observation outside it (NaN, NaN).
    pub fn evaluate_in(
        &self,
        params: &ModelParameters,
        scope: Scope,
        work: Option<&Work>,
    ) -> Evaluation {
        type Run = Option<std::result::Result<Vec<Vec<f64>>, String>>;
        let n = self.trials.len();
        let runs: Vec<Run> = (0..n + self.observations.len())
            .into_par_iter()
            .map(|k| {
                let (run, stats) = if k < n {
                    let t = &self.trials[k];
                    if !scope.runs(t.trial.sidecar.role) {
                        return None;
                    }
                    let (out, stats) =
                        simulate_trial_counted(params, &t.patient, &t.trial, self.max_dt);
                    let run = out
                        .map(|out| {
                            t.sigma
                                .iter()
                                .map(|&(o, _, _)| out.iter().map(|x| o.of(x)).collect())
                                .collect()
                        })
                        .map_err(|e| format!("{}: {e}", t.trial.name));
                    (run, stats)
                } else {
                    if !scope.runs(Role::Fit) {
                        return None;
                    }
                    let o = &self.observations[k - n];
                    let (v, stats) =
                        simulate_observation_counted(params, &o.patient, &o.obs, self.max_dt);
                    let run = v
                        .map(|v| vec![vec![v]])
                        .map_err(|e| format!("{}: {e}", o.obs.name));
                    (run, stats)
                };
                if let Some(w) = work {
                    w.add(&stats, run.is_err());
                }
                Some(run)
            })
            .collect();
        let mut ev = Evaluation {
            trial_residuals: vec![],
            trial_predictions: vec![],
            observation_residuals: vec![],
            failures: vec![],
        };
        for (k, run) in runs.into_iter().enumerate() {
            let Some(run) = run else {
                if k < n {
                    let t = &self.trials[k];
                    ev.trial_residuals.push(
                        t.sigma
                            .iter()
                            .map(|&(o, _, _)| vec![None; t.trial.observed[&o].len()])
                            .collect(),
                    );
                    ev.trial_predictions.push(
                        t.sigma
                            .iter()
                            .map(|_| vec![f64::NAN; t.trial.time.len()])
                            .collect(),
                    );
                } else {
                    ev.observation_residuals.push((f64::NAN, f64::NAN));
                }
                continue;
            };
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
    /// This evaluation's fitted trials and observations with the held-out
    /// trials of `holdout` (an evaluation of [`Scope::Holdout`] at the same
    /// parameters); the failures of both.
    pub fn with_holdout(mut self, holdout: Evaluation, data: &Data) -> Evaluation {
        for (k, t) in data.trials.iter().enumerate() {
            if t.trial.sidecar.role == Role::Holdout {
                self.trial_residuals[k] = holdout.trial_residuals[k].clone();
                self.trial_predictions[k] = holdout.trial_predictions[k].clone();
            }
        }
        self.failures.extend(holdout.failures);
        self
    }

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
    /// Standard errors (from the covariance; NaN if singular, or when the
    /// fit was stopped).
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
    /// χ² and count of the held-out residuals (NaN χ² when the fit was
    /// stopped: they are not run).
    pub holdout: (f64, usize),
    /// Model evaluations (each runs every fitted trial).
    pub evaluations: usize,
    /// Levenberg-Marquardt iterations (Jacobians computed).
    pub lm_iterations: usize,
    /// The solver's work in every run of the fit.
    pub work: WorkCount,
    /// Wall time, s.
    pub seconds: f64,
    /// Wall time of the covariance and the held-out runs at the end, s.
    pub seconds_final: f64,
    /// The optimiser's termination, in words.
    pub termination: String,
    /// Why the fit was stopped before convergence (its target could not be
    /// reached), if it was.
    pub stopped: Option<String>,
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

    /// The fit's work in words (progress lines and the report).
    pub fn work_words(&self) -> String {
        format!(
            "{} LM iterations, {}",
            self.lm_iterations,
            self.work.words()
        )
    }
}

/// Evaluations kept by a fit, newest last (the optimiser asks again for the
/// residuals of a point it has seen when it rejects a step or stops).
const CACHE: usize = 8;

struct Problem<'a> {
    data: &'a Data,
    base: &'a ModelParameters,
    specs: &'a [ParamSpec],
    u: DVector<f64>,
    residuals: Option<DVector<f64>>,
    work: &'a Work,
    cache: Mutex<Vec<(Vec<f64>, Evaluation)>>,
    jacobians: AtomicUsize,
    target: Option<f64>,
    stopped: Mutex<Option<String>>,
}

impl Problem<'_> {
    fn params_at(&self, u: &[f64]) -> Result<ModelParameters> {
        let mut p = self.base.clone();
        for (s, &u) in self.specs.iter().zip(u) {
            s.apply(&mut p, to_p(s, u))?;
        }
        Ok(p)
    }

    /// The fitted trials' evaluation at `u` (from the cache if seen).
    fn evaluation_at(&self, u: &[f64]) -> Option<Evaluation> {
        if let Some((_, e)) = self
            .cache
            .lock()
            .expect("cache lock")
            .iter()
            .find(|(v, _)| v.as_slice() == u)
        {
            return Some(e.clone());
        }
        let p = self.params_at(u).ok()?;
        self.work.evaluation();
        let e = self.data.evaluate_in(&p, Scope::Fitted, Some(self.work));
        let mut c = self.cache.lock().expect("cache lock");
        if c.len() >= CACHE {
            c.remove(0);
        }
        c.push((u.to_vec(), e.clone()));
        Some(e)
    }

    fn residuals_at(&self, u: &[f64]) -> Option<DVector<f64>> {
        self.evaluation_at(u)
            .map(|e| DVector::from_vec(e.fitted_vector(self.data)))
    }

    /// Whether the fit should stop at residuals `r` with Jacobian `jac`
    /// (module documentation); records why.
    fn should_stop(&self, r: &DVector<f64>, jac: &DMatrix<f64>) -> bool {
        let Some(target) = self.target else {
            return false;
        };
        if self.jacobians.load(Ordering::Relaxed) < MIN_JACOBIANS_BEFORE_STOP {
            return false;
        }
        let now = r.norm_squared();
        let Ok(delta) = jac.clone().svd(true, true).solve(&(-r), 1e-12) else {
            return false;
        };
        let gn = (r + jac * delta).norm_squared();
        let reach = now - 2.0 * (now - gn);
        if reach > target {
            *self.stopped.lock().expect("stop lock") = Some(format!(
                "stopped after {} LM iterations: chi2 {now:.1}, Gauss-Newton prediction {gn:.1}, \
                 twice its reduction reaches {reach:.1} > {target:.1} needed to matter",
                self.jacobians.load(Ordering::Relaxed)
            ));
            true
        } else {
            false
        }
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
        self.jacobians.fetch_add(1, Ordering::Relaxed);
        if self.should_stop(r0, &jac) {
            return None;
        }
        Some(jac)
    }
}

/// Fits `specs` (starting from `start`, physical values) on top of `base`.
/// With a `target` χ² (of the fitted residuals), the fit stops once it
/// cannot get below it (module documentation): no covariance, no held-out
/// runs.
pub fn fit(
    data: &Data,
    base: &ModelParameters,
    specs: &[ParamSpec],
    start: &[f64],
    target: Option<f64>,
) -> Result<FitResult> {
    let t0 = Instant::now();
    let work = Work::default();
    let u0: Vec<f64> = specs.iter().zip(start).map(|(s, &p)| to_u(s, p)).collect();
    let mut problem = Problem {
        data,
        base,
        specs,
        u: DVector::from_vec(u0.clone()),
        residuals: None,
        work: &work,
        cache: Mutex::new(vec![]),
        jacobians: AtomicUsize::new(0),
        target,
        stopped: Mutex::new(None),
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
    let fitted = problem
        .evaluation_at(problem.u.as_slice())
        .unwrap_or_else(|| data.evaluate_in(&params, Scope::Fitted, Some(&work)));
    let stopped = problem.stopped.lock().expect("stop lock").clone();
    let lm_iterations = problem.jacobians.load(Ordering::Relaxed);
    let t_final = Instant::now();
    let k = specs.len();
    let (evaluation, std_errors, correlation) = if stopped.is_some() {
        (
            fitted,
            vec![f64::NAN; k],
            DMatrix::from_element(k, k, f64::NAN),
        )
    } else {
        let (evaluation, cov) = rayon::join(
            || {
                let holdout = data.evaluate_in(&params, Scope::Holdout, Some(&work));
                fitted.clone().with_holdout(holdout, data)
            },
            || covariance(data, base, specs, &values, &fitted, &work),
        );
        let (se, corr) = cov?;
        (evaluation, se, corr)
    };
    let chi2 = evaluation.chi2(data);
    let mut holdout = evaluation.holdout_chi2(data);
    if stopped.is_some() {
        holdout.0 = f64::NAN;
        holdout.1 = data
            .trials
            .iter()
            .filter(|t| t.trial.sidecar.role == Role::Holdout)
            .map(|t| t.trial.samples())
            .sum();
    }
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
        evaluations: work.count().evaluations,
        lm_iterations,
        work: work.count(),
        seconds: t0.elapsed().as_secs_f64(),
        seconds_final: t_final.elapsed().as_secs_f64(),
        termination: format!(
            "{:?} after {} evaluations",
            report.termination, report.number_of_evaluations
        ),
        stopped,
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
    work: &Work,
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
            work.evaluation();
            let r = DVector::from_vec(
                data.evaluate_in(&p, Scope::Fitted, Some(work))
                    .fitted_vector(data),
            );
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
    work: &Work,
) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let steps: Vec<f64> = specs
        .iter()
        .zip(values)
        .map(|(s, &v)| 1e-3 * v.abs().max(s.typical))
        .collect();
    let jac = physical_jacobian(data, base, specs, values, at, &steps, work)?;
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
