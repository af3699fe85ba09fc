//! Runs the grid: one [`Model`] per run, the runs spread over a rayon pool
//! (the longest first, handed out in that order as workers free up), a
//! progress bar on a terminal, a record per run whatever happens (a run that
//! does not converge, errs or panics is a `failed` row with its reason).

use super::grid::Run;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::{paper_curve, PEAK_TIME};
use laryngoscopy::model::{Model, ModelParameters};
use rayon::iter::{ParallelBridge, ParallelIterator};
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::time::Instant;

/// Status of a run.
pub const CONVERGED: &str = "converged";
/// Converged, but the view exceeds the cords' length (the paper's collapsed tongue).
pub const COLLAPSED: &str = "collapsed";
/// Did not reach the peak.
pub const FAILED: &str = "failed";

/// One run's result: a row of `runs.csv` (the field names are the columns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Configuration name.
    pub config: String,
    /// `easy` or `difficult`.
    pub case: String,
    /// Tongue stiffness, dyn/cm².
    pub stiffness_dyn_cm2: f64,
    /// Peak force (at 11 s), N.
    pub peak_force_n: f64,
    /// View of the cords at the peak, cm (empty if failed).
    pub view_cm: Option<f64>,
    /// Blade angle at the peak, degrees (empty if failed).
    pub blade_angle_deg: Option<f64>,
    /// `converged`, `collapsed` or `failed`.
    pub status: String,
    /// Why it failed (empty otherwise).
    pub reason: String,
    /// Newton iterations up to the peak (or the failure).
    pub newton_iterations: usize,
    /// Wall time of the run (model construction included), s.
    pub run_time_s: f64,
}

impl Record {
    /// Whether the run reached the peak (converged or collapsed).
    pub fn reached_peak(&self) -> bool {
        self.status != FAILED && self.view_cm.is_some()
    }
}

/// Runs one simulation up to the peak; never fails (a failure is a record).
pub fn run_one(run: &Run, patient: &Patient, base: &ModelParameters) -> Record {
    let t0 = Instant::now();
    let mut rec = Record {
        config: run.config.name.to_string(),
        case: run.case.name().to_string(),
        stiffness_dyn_cm2: run.stiffness_dyn,
        peak_force_n: run.peak_force_n,
        view_cm: None,
        blade_angle_deg: None,
        status: FAILED.to_string(),
        reason: String::new(),
        newton_iterations: 0,
        run_time_s: 0.0,
    };
    let body = || -> Result<(f64, f64, bool, usize, String), String> {
        let params = run.config.parameters(base, run.case, run.stiffness_dyn);
        params.validate().map_err(|e| e.to_string())?;
        let curve = paper_curve(run.peak_force_n, 20).map_err(|e| e.to_string())?;
        let mut model = Model::new(patient.clone(), params).map_err(|e| e.to_string())?;
        let mut iterations = 0;
        let mut last = None;
        for t in run.config.steps.times() {
            match model.step(t, curve.eval(t)) {
                Ok(o) => {
                    iterations += o.newton_iterations;
                    last = Some(*o);
                }
                // the tongue gave way past the cords: a named collapse, read
                // at its last equilibrium
                Err(e @ laryngoscopy::error::Error::Collapse { .. }) => {
                    let o = last.ok_or("no step")?;
                    return Ok((
                        o.view_m * 100.0,
                        o.blade_angle_rad.to_degrees(),
                        true,
                        iterations,
                        e.to_string(),
                    ));
                }
                Err(e) => return Err(format!("t = {t} s ({iterations} iterations): {e}")),
            }
        }
        let o = last.ok_or("no step")?;
        debug_assert!((o.time_s - PEAK_TIME).abs() < 1e-9);
        Ok((
            o.view_m * 100.0,
            o.blade_angle_rad.to_degrees(),
            o.view_beyond_cords,
            iterations,
            String::new(),
        ))
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(body));
    match outcome {
        Ok(Ok((view, angle, beyond, iterations, why))) => {
            rec.reason = why;
            rec.newton_iterations = iterations;
            rec.view_cm = Some(view);
            rec.blade_angle_deg = Some(angle);
            rec.status = if beyond { COLLAPSED } else { CONVERGED }.to_string();
        }
        Ok(Err(why)) => rec.reason = why,
        Err(panic) => {
            let why = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            rec.reason = format!("panicked: {why}");
        }
    }
    rec.run_time_s = t0.elapsed().as_secs_f64();
    rec
}

/// The records of a study, in the order of the runs, and its wall time.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// One record per run, in the order of the runs given.
    pub records: Vec<Record>,
    /// Wall time of the whole study, s.
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
}

impl Outcome {
    /// Runs that failed.
    pub fn failures(&self) -> usize {
        self.records.iter().filter(|r| r.status == FAILED).count()
    }

    /// Median run time, s.
    pub fn median_run_s(&self) -> f64 {
        let mut v: Vec<f64> = self.records.iter().map(|r| r.run_time_s).collect();
        v.sort_by(f64::total_cmp);
        match v.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => v[n / 2],
            n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        }
    }

    /// Sum of the run times (the single-thread work), s.
    pub fn total_run_s(&self) -> f64 {
        self.records.iter().map(|r| r.run_time_s).sum()
    }
}

/// Runs every run on `threads` workers, the longest (by
/// [`Run::cost_estimate`]) first; `progress`: a bar on standard error
/// (drawn only if it is a terminal).
pub fn run_all(
    runs: &[Run],
    patient: &Patient,
    base: &ModelParameters,
    threads: usize,
    progress: bool,
) -> Result<Outcome, String> {
    use std::io::IsTerminal;
    let threads = threads.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| runs[b].cost_estimate().total_cmp(&runs[a].cost_estimate()));
    let bar = if progress && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(runs.len() as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs, ETA {eta} {msg}",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let slots: Mutex<Vec<Option<Record>>> = Mutex::new(vec![None; runs.len()]);
    let failed = std::sync::atomic::AtomicUsize::new(0);
    let t0 = Instant::now();
    pool.install(|| {
        // par_bridge hands the items out in the iterator's order as the
        // workers ask for them: the longest runs go first.
        order.iter().par_bridge().for_each(|&k| {
            let rec = run_one(&runs[k], patient, base);
            if rec.status == FAILED {
                let n = failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                bar.set_message(format!("{n} failed"));
            }
            slots.lock().unwrap_or_else(|e| e.into_inner())[k] = Some(rec);
            bar.inc(1);
        });
    });
    bar.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let records = slots
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.expect("every run recorded"))
        .collect();
    Ok(Outcome {
        records,
        wall_s,
        threads,
    })
}

#[cfg(test)]
mod tests {
    use super::super::grid::{configuration, Case, Configuration, Steps};
    use super::*;

    /// A run that cannot run (an invalid parameter) is a `failed` record
    /// with its reason, and the other runs of the study go on.
    #[test]
    fn reproduce_a_failed_run_is_recorded_not_fatal() {
        static BAD: Configuration = Configuration {
            name: "bad",
            label: "bad",
            model: super::super::grid::PaperModel::None,
            reading: "test",
            steps: Steps::Seconds,
            set: |p| p.poisson_ratio = 0.7,
        };
        let good = configuration("linear").unwrap();
        let runs = [
            Run {
                config: &BAD,
                case: Case::Easy,
                stiffness_dyn: 3e6,
                peak_force_n: 35.0,
            },
            Run {
                config: good,
                case: Case::Easy,
                stiffness_dyn: 3e6,
                peak_force_n: 5.0,
            },
        ];
        let o = run_all(
            &runs,
            &Patient::default(),
            &ModelParameters::default(),
            2,
            false,
        )
        .unwrap();
        assert_eq!(o.records.len(), 2);
        assert_eq!(o.records[0].status, FAILED);
        assert!(
            o.records[0].reason.contains("poisson"),
            "{}",
            o.records[0].reason
        );
        assert!(o.records[0].view_cm.is_none());
        assert_eq!(o.records[1].status, CONVERGED);
        assert!(o.records[1].view_cm.is_some() && o.records[1].blade_angle_deg.is_some());
        assert_eq!(o.failures(), 1);
    }
}
