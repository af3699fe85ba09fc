//! The paper's parameter study: about 800 laryngoscopy simulations.
//!
//! Rodrigues, Gillies and Charters ran "about 800 simulations in all" over
//! their material models, the peak forces of their Fig. 6, the easy and the
//! difficult case and the tongue stiffness. [`StudyGrid::paper`] is that
//! study as a grid:
//!
//! * 5 material configurations ([`PAPER_MATERIALS`]): linear, Mooney-Rivlin,
//!   viscoelastic τ = 1, 11, 111 s;
//! * 8 peak forces ([`laryngoscopy::model::loading::PAPER_PEAK_FORCES_N`], 20–52 N);
//! * 2 cases ([`StudyCase`]): easy, and the 1.5 cm prosthesis;
//! * 10 stiffnesses ([`paper_stiffnesses_pa`]): 1e6, 2e6, …, 1e7 dyn/cm²
//!   = 1e5 … 1e6 Pa,
//!
//! 5 × 8 × 2 × 10 = 800 runs, each the paper's 17-s load curve (peak at
//! 11 s) in 1-s steps, read at the peak (11 s). [`run_study`] runs a list of
//! [`StudyRun`]s on several threads (each thread builds its own
//! [`Model`]s); a run that fails (no convergence) is recorded, not fatal.
//! [`spread_subset`] picks a representative subset for quick checks,
//! [`every_nth`] shards the grid.
//!
//! The comparison with the paper (finer stiffness steps, the viscoelastic
//! readings, the ranges, figures and REPRODUCTION.md) is `larynx reproduce`
//! (`src/bin/larynx/reproduce/`).
//!
//! ```no_run
//! use laryngoscopy::study::{run_study, StudyGrid, StudySettings};
//! let runs = StudyGrid::paper().runs();
//! let report = run_study(&runs, &StudySettings::default()).unwrap();
//! println!("{} runs, {} failed, {:.1} s", report.results.len(), report.failures(), report.wall_s);
//! ```

use laryngoscopy::error::{Error, Result};
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::{paper_curve, DURATION, PAPER_PEAK_FORCES_N, PEAK_TIME};
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// One of the paper's material configurations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialConfig {
    /// Short name (`linear`, `mooney-rivlin`, `visco-1`, `visco-11`, `visco-111`).
    pub name: &'static str,
    /// Display label.
    pub label: &'static str,
    /// Constitutive model.
    pub kind: MaterialKind,
    /// Relaxation time τ, s (used by the viscoelastic model only).
    pub relaxation_time_s: f64,
}

/// The paper's five material configurations.
pub const PAPER_MATERIALS: [MaterialConfig; 5] = [
    MaterialConfig {
        name: "linear",
        label: "linear",
        kind: MaterialKind::Linear,
        relaxation_time_s: 11.0,
    },
    MaterialConfig {
        name: "mooney-rivlin",
        label: "Mooney-Rivlin",
        kind: MaterialKind::MooneyRivlin,
        relaxation_time_s: 11.0,
    },
    MaterialConfig {
        name: "visco-1",
        label: "viscoelastic τ = 1 s",
        kind: MaterialKind::Viscoelastic,
        relaxation_time_s: 1.0,
    },
    MaterialConfig {
        name: "visco-11",
        label: "viscoelastic τ = 11 s",
        kind: MaterialKind::Viscoelastic,
        relaxation_time_s: 11.0,
    },
    MaterialConfig {
        name: "visco-111",
        label: "viscoelastic τ = 111 s",
        kind: MaterialKind::Viscoelastic,
        relaxation_time_s: 111.0,
    },
];

/// The paper's clinical cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StudyCase {
    /// Normal subject.
    Easy,
    /// 1.5 cm prosthesis on the upper incisors.
    Difficult,
}

impl StudyCase {
    /// Both cases.
    pub const ALL: [StudyCase; 2] = [StudyCase::Easy, StudyCase::Difficult];

    /// Prosthesis thickness, m (0 or 0.015).
    pub fn prosthesis_thickness_m(self) -> f64 {
        match self {
            StudyCase::Easy => 0.0,
            StudyCase::Difficult => 0.015,
        }
    }

    /// `easy` or `difficult`.
    pub fn name(self) -> &'static str {
        match self {
            StudyCase::Easy => "easy",
            StudyCase::Difficult => "difficult",
        }
    }
}

/// The paper's stiffness range as 10 values: 1e6, 2e6, …, 1e7 dyn/cm², in Pa
/// (1 dyn/cm² = 0.1 Pa).
pub fn paper_stiffnesses_pa() -> Vec<f64> {
    (1..=10).map(|k| f64::from(k) * 1e5).collect()
}

/// One simulation of a study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyRun {
    /// Position in the grid (row-major: material, force, case, stiffness).
    pub index: usize,
    /// Material configuration.
    pub material: MaterialConfig,
    /// Peak blade force at 11 s, N.
    pub peak_force_n: f64,
    /// Easy or difficult.
    pub case: StudyCase,
    /// Young's modulus, Pa.
    pub stiffness_pa: f64,
}

impl StudyRun {
    /// A guess at the run's cost, larger for longer runs, used only to hand
    /// the runs out longest first ([`StudySettings::longest_first`]): the
    /// load over the stiffness, the tongue's compliance at the peak. The
    /// soft, heavily loaded runs deform most, need the most Newton
    /// iterations, and the ones whose view runs past the cords end in a
    /// collapse, whose increment cutting makes them the longest by far
    /// (measured, `larynx bench`: the slowest 10 % of the runs hold more
    /// than half of the work).
    pub fn cost_guess(&self) -> f64 {
        self.peak_force_n / self.stiffness_pa
    }

    /// The model parameters of this run (other fields: the model's defaults).
    pub fn parameters(&self, base: &ModelParameters) -> ModelParameters {
        ModelParameters {
            material: self.material.kind,
            relaxation_time_s: self.material.relaxation_time_s,
            stiffness_pa: self.stiffness_pa,
            prosthesis_thickness_m: self.case.prosthesis_thickness_m(),
            ..base.clone()
        }
    }
}

/// A full-factorial grid of runs.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyGrid {
    /// Material configurations.
    pub materials: Vec<MaterialConfig>,
    /// Peak forces, N.
    pub peak_forces_n: Vec<f64>,
    /// Cases.
    pub cases: Vec<StudyCase>,
    /// Stiffnesses, Pa.
    pub stiffnesses_pa: Vec<f64>,
}

impl StudyGrid {
    /// The paper's 800-run study (module documentation).
    pub fn paper() -> Self {
        Self {
            materials: PAPER_MATERIALS.to_vec(),
            peak_forces_n: PAPER_PEAK_FORCES_N.to_vec(),
            cases: StudyCase::ALL.to_vec(),
            stiffnesses_pa: paper_stiffnesses_pa(),
        }
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.materials.len()
            * self.peak_forces_n.len()
            * self.cases.len()
            * self.stiffnesses_pa.len()
    }

    /// All runs, row-major (material, force, case, stiffness).
    pub fn runs(&self) -> Vec<StudyRun> {
        let mut v = Vec::with_capacity(self.len());
        for &material in &self.materials {
            for &peak_force_n in &self.peak_forces_n {
                for &case in &self.cases {
                    for &stiffness_pa in &self.stiffnesses_pa {
                        v.push(StudyRun {
                            index: v.len(),
                            material,
                            peak_force_n,
                            case,
                            stiffness_pa,
                        });
                    }
                }
            }
        }
        v
    }
}

/// Every `stride`-th run of `runs`, starting at `offset` (for sharding a
/// study over processes; `stride` 1 = all). Note that a stride sharing a
/// factor with the grid's dimensions samples only part of them: for a
/// representative subset use [`spread_subset`].
pub fn every_nth(runs: &[StudyRun], stride: usize, offset: usize) -> Vec<StudyRun> {
    let stride = stride.max(1);
    runs.iter()
        .skip(offset % stride)
        .step_by(stride)
        .copied()
        .collect()
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// `n` distinct runs spread over the whole grid (in grid order): the first
/// `n` of the sequence k·P mod N, P the integer nearest N/φ (φ the golden
/// ratio) that is coprime with N. The golden-ratio stride covers every
/// material, force, case and stiffness of [`StudyGrid::paper`] in roughly
/// equal shares (a plain stride would not: every 20th run of the paper's
/// grid is the easy case at the softest tongue).
pub fn spread_subset(runs: &[StudyRun], n: usize) -> Vec<StudyRun> {
    let total = runs.len();
    if n >= total {
        return runs.to_vec();
    }
    let phi = 0.5 * (1.0 + 5f64.sqrt());
    let mut p = ((total as f64 / phi).round() as usize).max(1);
    while gcd(p, total) != 1 {
        p += 1;
    }
    let mut idx: Vec<usize> = (0..n).map(|k| (k * p) % total).collect();
    idx.sort_unstable();
    idx.into_iter().map(|k| runs[k]).collect()
}

/// How each run is simulated and how many threads run them.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySettings {
    /// The patient (default: the paper's subject).
    pub patient: Patient,
    /// Parameters not set by the grid (Poisson's ratio, C01/C10, g∞, mesh).
    pub base: ModelParameters,
    /// Output times, s (default 1, 2, …, 17).
    pub times: Vec<f64>,
    /// Time at which the view is read, s (default 11 s, the peak).
    pub view_time_s: f64,
    /// Samples per second of the load curve.
    pub curve_samples_per_second: usize,
    /// Worker threads (default: the available cores).
    pub threads: usize,
    /// Hand the runs to the threads in decreasing [`StudyRun::cost_guess`]
    /// (default true), so that the long runs do not come last and leave a
    /// thread idle at the end; false: in the order given. The results are
    /// in the order given either way, and each run is the same.
    pub longest_first: bool,
}

impl Default for StudySettings {
    fn default() -> Self {
        Self {
            patient: Patient::default(),
            base: ModelParameters::default(),
            times: (1..=DURATION as usize).map(|k| k as f64).collect(),
            view_time_s: PEAK_TIME,
            curve_samples_per_second: 20,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            longest_first: true,
        }
    }
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyResult {
    /// The run.
    pub run: StudyRun,
    /// Outputs at the view time (None if the run failed before it).
    pub at_view_time: Option<Outputs>,
    /// Newton iterations of the whole run (up to the failure).
    pub newton_iterations: usize,
    /// Numeric factorisations of the whole run.
    pub factorizations: usize,
    /// Wall time of the run (model construction included), s.
    pub wall_s: f64,
    /// Why the run failed, if it did (it is not retried).
    pub error: Option<String>,
    /// Whether the error is the tongue giving way past the cords
    /// ([`Error::Collapse`], a result of the model), not a numerical failure.
    pub collapsed: bool,
}

/// Results of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyReport {
    /// One result per run, in the order of the runs given.
    pub results: Vec<StudyResult>,
    /// Wall time of the whole study, s.
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
}

impl StudyReport {
    /// Runs that failed (named collapses included).
    pub fn failures(&self) -> usize {
        self.results.iter().filter(|r| r.error.is_some()).count()
    }

    /// Runs that ended in a named collapse ([`StudyResult::collapsed`]).
    pub fn collapses(&self) -> usize {
        self.results.iter().filter(|r| r.collapsed).count()
    }

    /// Runs that failed numerically (errors other than a named collapse).
    pub fn numerical_failures(&self) -> usize {
        self.failures() - self.collapses()
    }

    /// Share of Σ run times spent in the runs that ended in a named collapse.
    pub fn collapse_share(&self) -> f64 {
        let collapsed: f64 = self
            .results
            .iter()
            .filter(|r| r.collapsed)
            .map(|r| r.wall_s)
            .sum();
        collapsed / self.total_run_s().max(f64::MIN_POSITIVE)
    }

    /// Median wall time of one run, s.
    pub fn median_run_s(&self) -> f64 {
        let mut v: Vec<f64> = self.results.iter().map(|r| r.wall_s).collect();
        v.sort_by(f64::total_cmp);
        match v.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => v[n / 2],
            n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        }
    }

    /// Sum of the runs' wall times (the single-thread work), s.
    pub fn total_run_s(&self) -> f64 {
        self.results.iter().map(|r| r.wall_s).sum()
    }

    /// Newton iterations of all runs.
    pub fn newton_iterations(&self) -> usize {
        self.results.iter().map(|r| r.newton_iterations).sum()
    }

    /// CSV `index,material,peak_force_n,case,stiffness_pa,view_m,view_beyond_cords,newton_iterations,factorizations,wall_s,error`
    /// (view and its flag empty for a run that failed before the view time;
    /// the error message quoted if it holds a comma or a line break).
    pub fn csv(&self) -> crate::error::CliResult<Vec<u8>> {
        crate::cli::csv_bytes(self.results.iter().map(|r| StudyCsvRow {
            index: r.run.index,
            material: r.run.material.name,
            peak_force_n: r.run.peak_force_n,
            case: r.run.case.name(),
            stiffness_pa: r.run.stiffness_pa,
            view_m: r.at_view_time.map(|o| o.view_m),
            view_beyond_cords: r.at_view_time.map(|o| o.view_beyond_cords),
            newton_iterations: r.newton_iterations,
            factorizations: r.factorizations,
            wall_s: r.wall_s,
            error: r.error.as_deref().unwrap_or(""),
        }))
    }
}

/// One row of the study's CSV (the field names are the columns).
#[derive(Debug, serde::Serialize)]
struct StudyCsvRow<'a> {
    index: usize,
    material: &'a str,
    peak_force_n: f64,
    case: &'a str,
    stiffness_pa: f64,
    view_m: Option<f64>,
    view_beyond_cords: Option<bool>,
    newton_iterations: usize,
    factorizations: usize,
    wall_s: f64,
    error: &'a str,
}

/// Runs one simulation: the paper's curve for the run's peak force through
/// `settings.times`, the outputs kept at `settings.view_time_s`. Errors only
/// for invalid settings; a run that does not converge is a result with
/// `error` set.
pub fn run_one(run: &StudyRun, settings: &StudySettings) -> Result<StudyResult> {
    let curve = paper_curve(run.peak_force_n, settings.curve_samples_per_second)?;
    let params = run.parameters(&settings.base);
    params.validate()?;
    let t0 = Instant::now();
    let mut model = Model::new(settings.patient.clone(), params)?;
    let mut at = None;
    let mut error = None;
    let mut collapsed = false;
    let mut iterations = 0;
    for &t in &settings.times {
        match model.step(t, curve.eval(t)) {
            Ok(o) => {
                iterations += o.newton_iterations;
                if (t - settings.view_time_s).abs() < 1e-9 {
                    at = Some(*o);
                }
            }
            Err(e @ (Error::InvalidParameter { .. } | Error::Definition(_))) => return Err(e),
            Err(e) => {
                collapsed = matches!(e, Error::Collapse { .. });
                error = Some(format!("t = {t} s: {e}"));
                break;
            }
        }
    }
    Ok(StudyResult {
        run: *run,
        at_view_time: at,
        newton_iterations: iterations,
        factorizations: model.factorizations(),
        wall_s: t0.elapsed().as_secs_f64(),
        error,
        collapsed,
    })
}

/// Runs `runs` on `settings.threads` threads (work shared through one
/// counter, so a slow run does not hold up a thread's whole share).
///
/// Errors: invalid settings (no times, a view time that is not one of the
/// times, zero threads, invalid parameters).
pub fn run_study(runs: &[StudyRun], settings: &StudySettings) -> Result<StudyReport> {
    if settings.threads == 0 {
        return Err(Error::invalid("threads", 0, "an integer ≥ 1"));
    }
    if !settings
        .times
        .iter()
        .any(|&t| (t - settings.view_time_s).abs() < 1e-9)
    {
        return Err(Error::invalid(
            "view_time_s",
            settings.view_time_s,
            "one of the output times",
        ));
    }
    let threads = settings.threads.min(runs.len().max(1));
    // the order in which the threads take the runs
    let mut order: Vec<usize> = (0..runs.len()).collect();
    if settings.longest_first {
        order.sort_by(|&a, &b| runs[b].cost_guess().total_cmp(&runs[a].cost_guess()));
    }
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<Result<StudyResult>>>> =
        Mutex::new((0..runs.len()).map(|_| None).collect());
    let t0 = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= runs.len() {
                    break;
                }
                let k = order[i];
                let r = run_one(&runs[k], settings);
                let stop = r.is_err();
                slots.lock().expect("no panic while holding the lock")[k] = Some(r);
                if stop {
                    // Invalid settings fail every run alike: stop early.
                    next.store(runs.len(), Ordering::Relaxed);
                    break;
                }
            });
        }
    });
    let wall_s = t0.elapsed().as_secs_f64();
    let slots = slots.into_inner().expect("threads joined");
    let mut results = Vec::with_capacity(runs.len());
    for s in slots {
        match s {
            Some(Ok(r)) => results.push(r),
            Some(Err(e)) => return Err(e),
            None => {
                return Err(Error::Definition(
                    "study stopped early after an invalid run".into(),
                ))
            }
        }
    }
    Ok(StudyReport {
        results,
        wall_s,
        threads,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_has_800_distinct_runs() {
        let g = StudyGrid::paper();
        assert_eq!(g.len(), 800);
        let runs = g.runs();
        assert_eq!(runs.len(), 800);
        assert!(runs.iter().enumerate().all(|(k, r)| r.index == k));
        let s = paper_stiffnesses_pa();
        assert_eq!(s.len(), 10);
        assert!((s[0] - 1e5).abs() < 1e-6 && (s[9] - 1e6).abs() < 1e-6);
        assert_eq!(every_nth(&runs, 10, 0).len(), 80);
        assert_eq!(every_nth(&runs, 1, 0).len(), 800);
        // A spread subset of 80 covers every level of every factor.
        let sub = spread_subset(&runs, 80);
        assert_eq!(sub.len(), 80);
        assert!(sub.windows(2).all(|w| w[0].index < w[1].index));
        for m in PAPER_MATERIALS {
            let k = sub.iter().filter(|r| r.material.name == m.name).count();
            assert!((14..=18).contains(&k), "{} runs of {}", k, m.name);
        }
        for &f in PAPER_PEAK_FORCES_N {
            assert!(sub.iter().any(|r| r.peak_force_n == f));
        }
        for c in StudyCase::ALL {
            assert!(sub.iter().filter(|r| r.case == c).count() >= 30);
        }
        for s in paper_stiffnesses_pa() {
            assert!(sub.iter().any(|r| r.stiffness_pa == s));
        }
    }

    #[test]
    fn run_parameters_follow_the_grid() {
        let r = StudyGrid::paper().runs()[799];
        let p = r.parameters(&ModelParameters::default());
        assert_eq!(p.material, MaterialKind::Viscoelastic);
        assert_eq!(p.relaxation_time_s, 111.0);
        assert_eq!(p.prosthesis_thickness_m, 0.015);
        assert!((p.stiffness_pa - 1e6).abs() < 1e-6);
        assert_eq!(r.peak_force_n, 52.0);
    }

    #[test]
    fn settings_are_checked() {
        let runs = every_nth(&StudyGrid::paper().runs(), 400, 0);
        let bad = StudySettings {
            view_time_s: 11.5,
            ..StudySettings::default()
        };
        assert!(run_study(&runs, &bad).is_err());
        let bad = StudySettings {
            threads: 0,
            ..StudySettings::default()
        };
        assert!(run_study(&runs, &bad).is_err());
    }

    /// Handing the runs out longest first changes only which thread takes
    /// which run: the results come back in the order given, each the same
    /// number for number as in grid order.
    #[test]
    fn longest_first_scheduling_keeps_the_order_and_the_results() {
        let all = StudyGrid::paper().runs();
        // stiff runs, then the softest: the guess puts the last first
        let runs = [all[9], all[19], all[290], all[0]];
        let costs: Vec<f64> = runs.iter().map(StudyRun::cost_guess).collect();
        assert!(costs[3] > costs[0] && costs[2] > costs[0], "{costs:?}");
        let go = |longest_first| {
            run_study(
                &runs,
                &StudySettings {
                    threads: 2,
                    longest_first,
                    ..StudySettings::default()
                },
            )
            .unwrap()
        };
        let (a, b) = (go(true), go(false));
        for (x, y) in a.results.iter().zip(&b.results) {
            assert_eq!(x.run, y.run);
            assert_eq!(x.at_view_time, y.at_view_time);
            assert_eq!(x.newton_iterations, y.newton_iterations);
            assert_eq!(x.error, y.error);
        }
        let order: Vec<usize> = a.results.iter().map(|r| r.run.index).collect();
        assert_eq!(order, vec![9, 19, 290, 0]);
    }
}
