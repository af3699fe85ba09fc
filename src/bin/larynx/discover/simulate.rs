//! The model's prediction of a trial or a clinical observation: the same
//! in-process [`Model`] that the FMU wraps, driven by the trial's force
//! samples (linear between samples, as an FMI master that sets
//! `blade_force` at each communication point and the FMU's `doStep`
//! interpolate it), read at the sample times.

use super::trial::{ClinicalObservation, Observable, Trial};
use laryngoscopy::engine::solver::SolverStats;
use laryngoscopy::error::Result;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::{paper_curve, PEAK_TIME};
use laryngoscopy::model::{Model, ModelParameters, Outputs};

/// The model's outputs at every sample of `trial` (index 0: at its first
/// time), with steps no longer than `max_dt` s (a longer sample interval
/// is split, the force linear over it). The model starts relaxed at t = 0,
/// F = 0, and is loaded to the first sample over its first step.
pub fn simulate_trial(
    params: &ModelParameters,
    patient: &Patient,
    trial: &Trial,
    max_dt: f64,
) -> Result<Vec<Outputs>> {
    simulate_trial_counted(params, patient, trial, max_dt).0
}

/// [`simulate_trial`] with the solver's work of the run (also of a run
/// that failed: up to its failure).
pub fn simulate_trial_counted(
    params: &ModelParameters,
    patient: &Patient,
    trial: &Trial,
    max_dt: f64,
) -> (Result<Vec<Outputs>>, SolverStats) {
    let mut p = params.clone();
    p.prosthesis_thickness_m = trial.sidecar.prosthesis_thickness;
    let mut model = match Model::new(patient.clone(), p) {
        Ok(m) => m,
        Err(e) => return (Err(e), SolverStats::default()),
    };
    let out = run_trial(&mut model, trial, max_dt);
    (out, model.solver_stats())
}

fn run_trial(model: &mut Model, trial: &Trial, max_dt: f64) -> Result<Vec<Outputs>> {
    let mut out = Vec::with_capacity(trial.time.len());
    let (mut t0, mut f0) = (0.0, 0.0);
    for (&t, &f) in trial.time.iter().zip(&trial.force) {
        if t > t0 {
            let n = ((t - t0) / max_dt).ceil().max(1.0) as usize;
            for k in 1..=n {
                let s = k as f64 / n as f64;
                let tk = if k == n { t } else { t0 + s * (t - t0) };
                model.step(tk, f0 + s * (f - f0))?;
            }
        } else if f != f0 {
            model.step(t, f)?;
        }
        out.push(*model.outputs());
        (t0, f0) = (t, f);
    }
    Ok(out)
}

/// The view at the peak (11 s) of the paper's 17-s curve scaled to the
/// observation's force, in steps of `max_dt` s, with the solver's work of
/// the run.
pub fn simulate_observation_counted(
    params: &ModelParameters,
    patient: &Patient,
    obs: &ClinicalObservation,
    max_dt: f64,
) -> (Result<f64>, SolverStats) {
    let mut p = params.clone();
    p.prosthesis_thickness_m = obs.prosthesis_thickness;
    let mut model = match Model::new(patient.clone(), p) {
        Ok(m) => m,
        Err(e) => return (Err(e), SolverStats::default()),
    };
    let v = run_observation(&mut model, obs, max_dt);
    (v, model.solver_stats())
}

fn run_observation(model: &mut Model, obs: &ClinicalObservation, max_dt: f64) -> Result<f64> {
    let curve = paper_curve(obs.force, 100)?;
    let n = (PEAK_TIME / max_dt).ceil().max(1.0) as usize;
    for k in 1..=n {
        let t = PEAK_TIME * k as f64 / n as f64;
        model.step(t, curve.eval(t))?;
    }
    Ok(Observable::View.of(model.outputs()))
}
