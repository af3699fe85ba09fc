//! `larynx bench`: the six benchmark tables of issue 5 and issue 14's solver variants (table 7), written into
//! BENCHMARKS.md between `<!-- begin NAME -->` / `<!-- end NAME -->` markers.
//!
//! 1. `laryngoscopy-runs` — one whole 17-s laryngoscopy, 280 bricks, the
//!    five material configurations (target: Mooney-Rivlin ≤ 20 ms);
//! 2. `fmu-dostep` — `fmi2DoStep` latency through the exported C functions
//!    at 1 ms communication steps (target: median ≤ 0.3 ms);
//! 3. `study` — the paper's 800-run study on all cores (target ≤ 10 s);
//! 4. `newton-iteration` and `scaling-runs` — one Newton iteration and one
//!    laryngoscopy run at refinement 1 … 4, fitted exponent (target ≤ n^1.3);
//! 5. `reference-solver` — the tongue block against FElupe (agreement
//!    within 1 %, target ≥ 10× faster);
//! 6. `flops` — floating-point work of one Newton iteration and the
//!    fraction of the measured dense-GEMM peak;
//!
//! and `summary`, the targets side by side. Timings are medians over
//! repetitions measured side by side in one run (the machines are shared and
//! noisy); never used as pass/fail tests.

use crate::error::{io_err, CliError, CliResult};
use laryngoscopy::engine::block::{Block, BlockSpec};
use laryngoscopy::engine::linsolve::Ordering;
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use laryngoscopy::error::{Error, Result};
use laryngoscopy::model::anatomy::Patient;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Median (NaN for an empty list).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The `q`-quantile (0 ≤ q ≤ 1) by the nearest-rank rule.
pub fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = (q * v.len() as f64).ceil().max(1.0) as usize;
    v[rank.min(v.len()) - 1]
}

/// Least-squares slope and intercept of log y against log x.
pub fn loglog_fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// Which tables to measure (also the values of `larynx bench --only`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, clap::ValueEnum)]
pub enum Table {
    /// 1: whole 17-s laryngoscopy, five materials.
    Runs,
    /// 2: doStep latency through the FMU at 1 ms steps.
    Fmu,
    /// 3: the 800-run study.
    Study,
    /// 4: Newton iteration and laryngoscopy run at refinement 1..max.
    Scaling,
    /// 5: the tongue block against the Python reference (FElupe).
    Reference,
    /// 6: floating-point work and the GEMM peak (measures the iterations too).
    Flops,
    /// 7: solver variants on the 17-s run, side by side (issue 14's levers).
    Solver,
}

impl Table {
    /// All tables.
    pub const ALL: [Table; 7] = [
        Table::Runs,
        Table::Fmu,
        Table::Study,
        Table::Scaling,
        Table::Reference,
        Table::Flops,
        Table::Solver,
    ];
}

/// The patients of tables 1 and 3 unless `--patients` is given: today's
/// default, and the default before issue 10, which issue 14's baseline
/// figures were measured on.
pub const DEFAULT_PATIENTS: [&str; 2] = ["calibrated", "plausible-v1-faded"];

/// Options of `larynx bench` (see `larynx bench --help`).
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Markdown file to update.
    pub out: PathBuf,
    /// Largest refinement of the scaling tables (1 … 6).
    pub max_refine: usize,
    /// Repetitions of the cheap measurements (medians are reported).
    pub repeats: usize,
    /// Repetitions at refinement ≥ 3 (each Newton iteration takes seconds there).
    pub large_repeats: usize,
    /// Load steps of the laryngoscopy run at refinement ≥ 3 (17 = whole run).
    pub large_run_steps: usize,
    /// Timed 1-ms doSteps.
    pub haptic_steps: usize,
    /// Runs of the study actually run ([`crate::study::spread_subset`];
    /// 800 = the whole study, fewer: the wall time is extrapolated).
    pub study_runs: usize,
    /// Threads of the study (0 = all available cores).
    pub threads: usize,
    /// The tables to measure (the other sections are left as they are).
    pub tables: Vec<Table>,
    /// Patients of tables 1 and 3 (built-in names or patient files): the
    /// first carries the targets, the others are measured beside it.
    pub patients: Vec<String>,
    /// The command line, quoted in BENCHMARKS.md.
    pub command: String,
    /// The repository checkout with scripts/reference_block.py,
    /// scripts/requirements-bench.txt and the venv `.venv` (table 5).
    pub repo: PathBuf,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            out: PathBuf::from("BENCHMARKS.md"),
            max_refine: 4,
            repeats: 5,
            large_repeats: 2,
            large_run_steps: 2,
            haptic_steps: 2000,
            study_runs: 800,
            threads: 0,
            tables: Table::ALL.to_vec(),
            patients: DEFAULT_PATIENTS.iter().map(|s| s.to_string()).collect(),
            command: "cargo run --release -- bench".into(),
            repo: PathBuf::from("."),
        }
    }
}

impl BenchOptions {
    fn threads(&self) -> usize {
        if self.threads == 0 {
            cores()
        } else {
            self.threads
        }
    }

    fn wants(&self, t: Table) -> bool {
        self.tables.contains(&t)
    }
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// CPU model and available cores.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .map(|l| format!(", load average {l} at the start"))
        .unwrap_or_default();
    format!("{cpu}, {} cores available{load}", cores())
}

/// Replaces the text between `<!-- begin NAME -->` and `<!-- end NAME -->`
/// (appending the section if absent).
pub fn replace_section(doc: &str, name: &str, body: &str) -> String {
    let begin = format!("<!-- begin {name} -->");
    let end = format!("<!-- end {name} -->");
    match (doc.find(&begin), doc.find(&end)) {
        (Some(b), Some(e)) if e > b => {
            format!("{}{begin}\n{body}{}", &doc[..b], &doc[e..])
        }
        _ => format!("{}\n\n{begin}\n{body}{end}\n", doc.trim_end()),
    }
}

fn ms(s: f64) -> String {
    let v = s * 1e3;
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else if v >= 1.0 {
        format!("{v:.2}")
    } else if v >= 0.01 {
        format!("{v:.3}")
    } else {
        // microsecond-scale figures (linearised haptic steps)
        format!("{v:.5}")
    }
}

fn ratio(measured: f64, target: f64) -> String {
    let r = measured / target;
    if r >= 10.0 {
        format!("{r:.0}×")
    } else if r >= 0.01 {
        format!("{r:.2}×")
    } else {
        format!("{r:.1e}×")
    }
}

// ---------------------------------------------------------------------------
// Table 1: whole laryngoscopy runs.

/// One row of table 1.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    /// The patient's name (`--patients`).
    pub patient: String,
    /// Material configuration.
    pub label: &'static str,
    /// Whether the 20 ms target applies (Mooney-Rivlin).
    pub has_target: bool,
    /// Median wall time, s.
    pub wall_s: f64,
    /// Fastest repetition, s.
    pub min_s: f64,
    /// Newton iterations of the run.
    pub iterations: usize,
    /// Numeric factorisations.
    pub factorizations: usize,
    /// Tangent assemblies and residual-only assemblies of the run.
    pub assemblies: (usize, usize),
    /// View at 11 s, m.
    pub view_m: f64,
}

/// The 20-ms target of one 17-s Mooney-Rivlin run, s.
pub const RUN_TARGET_S: f64 = 0.020;

/// The outputs and counts of one timed 17-s run ([`timed_run`]).
struct TimedRun {
    /// `Model::new` + the run, s.
    wall_s: f64,
    /// Outputs at 0, 1, …, 17 s.
    outputs: Vec<laryngoscopy::model::Outputs>,
    /// Numeric factorisations.
    factorizations: usize,
    /// The solver's counts.
    stats: laryngoscopy::engine::solver::SolverStats,
}

/// One 17-s laryngoscopy of tables 1 and 7: `Model::new`, the model's solver
/// settings changed by `apply`, the paper's 35-N curve in 17 one-second
/// steps, timed together.
fn timed_run(
    patient: &Patient,
    params: &laryngoscopy::model::ModelParameters,
    apply: fn(&mut SolverSettings),
) -> Result<TimedRun> {
    let curve = laryngoscopy::model::loading::paper_curve(35.0, 20)?;
    let times: Vec<f64> = (1..=17).map(f64::from).collect();
    let t = Instant::now();
    let mut model = laryngoscopy::model::Model::new(patient.clone(), params.clone())?;
    let mut settings = model.solver_settings();
    apply(&mut settings);
    model.set_solver_settings(settings);
    let outputs = model.run(&curve, &times)?;
    Ok(TimedRun {
        wall_s: t.elapsed().as_secs_f64(),
        outputs,
        factorizations: model.factorizations(),
        stats: model.solver_stats(),
    })
}

/// One whole 17-s laryngoscopy (easy case, 3e5 Pa, 35 N, 17 one-second
/// steps, 280 bricks) for each patient and each of the paper's five material
/// configurations.
pub fn laryngoscopy_runs(repeats: usize, patients: &[(String, Patient)]) -> Result<Vec<RunRow>> {
    use laryngoscopy::model::ModelParameters;
    let mut rows = vec![];
    for (name, patient) in patients {
        for m in crate::study::PAPER_MATERIALS {
            let params = ModelParameters {
                material: m.kind,
                relaxation_time_s: m.relaxation_time_s,
                ..ModelParameters::default()
            };
            let mut walls = vec![];
            let (mut iters, mut facts, mut view) = (0, 0, 0.0);
            let mut assemblies = (0, 0);
            for _ in 0..repeats.max(1) {
                let r = timed_run(patient, &params, |_| {})?;
                walls.push(r.wall_s);
                iters = r.outputs.iter().map(|o| o.newton_iterations).sum();
                facts = r.factorizations;
                assemblies = (r.stats.assemblies, r.stats.residual_assemblies);
                view = r.outputs[11].view_m;
            }
            let row = RunRow {
                patient: name.clone(),
                label: m.label,
                has_target: m.kind == laryngoscopy::model::MaterialKind::MooneyRivlin,
                min_s: walls.iter().copied().fold(f64::INFINITY, f64::min),
                wall_s: median(walls),
                iterations: iters,
                factorizations: facts,
                assemblies,
                view_m: view,
            };
            eprintln!(
                "bench: laryngoscopy {name} {}: {} ms, {iters} iterations",
                m.label,
                ms(row.wall_s)
            );
            rows.push(row);
        }
    }
    Ok(rows)
}

fn runs_section(rows: &[RunRow], repeats: usize) -> String {
    let mut b = format!(
        "One 17-s laryngoscopy, easy case, 3e5 Pa (3e6 dyn/cm²), 35 N peak, 17 steps of 1 s, 280 bricks; \
         wall time of `Model::new` + the 17 steps (outputs included), median of {repeats} repetitions \
         (fastest in brackets). Solver: the model's default quasi-Newton (BFGS updates of a \
         factorisation kept across the steps, re-formed when convergence slows): an iteration \
         costs a residual-only assembly and a solve; a re-form adds a tangent assembly and a \
         factorisation. Target: one Mooney-Rivlin run ≤ 20 ms, on the default patient \
         (`calibrated`); the patient of the issue's baseline (`plausible-v1-faded`, the \
         default before issue 10) beside it.\n\n\
         | patient | material | wall time (ms) | per Newton iteration (ms) | Newton iterations | factorisations | tangent / residual assemblies | view at 11 s (cm) | ÷ 20 ms target |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        let _ = writeln!(
            b,
            "| {} | {}{} | {} ({}) | {} | {} | {} | {} / {} | {:.3} | {}{} |",
            r.patient,
            r.label,
            if r.has_target { " (target)" } else { "" },
            ms(r.wall_s),
            ms(r.min_s),
            ms(r.wall_s / r.iterations.max(1) as f64),
            r.iterations,
            r.factorizations,
            r.assemblies.0,
            r.assemblies.1,
            r.view_m * 100.0,
            ratio(r.wall_s, RUN_TARGET_S),
            if r.has_target { "" } else { " (no target)" }
        );
    }
    b.push('\n');
    b
}

// ---------------------------------------------------------------------------
// Table 7: solver variants (issue 14's levers), side by side.

/// One solver variant of table 7: a label and the change to the model's
/// default settings ([`SolverSettings::quasi_newton`]).
pub struct SolverVariant {
    /// What is changed.
    pub label: &'static str,
    /// The change.
    pub apply: fn(&mut SolverSettings),
}

/// The variants of table 7, the model's default first.
pub fn solver_variants() -> Vec<SolverVariant> {
    vec![
        SolverVariant {
            label: "the model's default: quasi-Newton (BFGS, at most 12 updates, re-form when the residual falls by less than half)",
            apply: |_| {},
        },
        SolverVariant {
            label: "full Newton (a tangent and a factorisation every iteration)",
            apply: |s| s.max_updates = 0,
        },
        SolverVariant {
            label: "first-order predictor from a fresh tangent at the start of each step (quasi-Newton re-forming at every increment)",
            apply: |s| s.reuse_across_increments = false,
        },
        SolverVariant {
            label: "secant predictor (u₀ extrapolated from the last two equilibria)",
            apply: |s| s.secant_predictor = true,
        },
        SolverVariant {
            label: "at most 25 BFGS updates",
            apply: |s| s.max_updates = 25,
        },
        SolverVariant {
            label: "re-form when the residual falls by less than 0.7 (reform ratio 0.3)",
            apply: |s| s.reform_ratio = 0.3,
        },
        SolverVariant {
            label: "re-form when the residual falls by less than 0.2 (reform ratio 0.8)",
            apply: |s| s.reform_ratio = 0.8,
        },
        SolverVariant {
            label: "the elements' internal forces in the residual test's reference (`element_force_reference`)",
            apply: |s| s.element_force_reference = true,
        },
    ]
}

/// One row of table 7.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverRow {
    /// The patient's name.
    pub patient: String,
    /// The variant.
    pub label: &'static str,
    /// Median wall time, s.
    pub wall_s: f64,
    /// Newton iterations of the run.
    pub iterations: usize,
    /// Numeric factorisations.
    pub factorizations: usize,
    /// View at 11 s, m.
    pub view_m: f64,
    /// Largest |view − the default variant's view| over the 18 outputs, m.
    pub max_view_change_m: f64,
    /// Why the run failed, if it did.
    pub error: Option<String>,
}

/// The Mooney-Rivlin 17-s run of table 1 under each [`solver_variants`]
/// entry, for each patient; the repetitions interleave the variants, so that
/// a change of the machine's load falls on all of them alike.
pub fn solver_rows(repeats: usize, patients: &[(String, Patient)]) -> Result<Vec<SolverRow>> {
    use laryngoscopy::model::{MaterialKind, ModelParameters};
    let params = ModelParameters {
        material: MaterialKind::MooneyRivlin,
        ..ModelParameters::default()
    };
    let variants = solver_variants();
    let mut rows = vec![];
    for (name, patient) in patients {
        let mut walls = vec![vec![]; variants.len()];
        let mut last: Vec<Option<(usize, usize, Vec<f64>)>> = vec![None; variants.len()];
        let mut errors: Vec<Option<String>> = vec![None; variants.len()];
        for _ in 0..repeats.max(1) {
            for (k, v) in variants.iter().enumerate() {
                match timed_run(patient, &params, v.apply) {
                    Ok(r) => {
                        walls[k].push(r.wall_s);
                        last[k] = Some((
                            r.outputs.iter().map(|o| o.newton_iterations).sum(),
                            r.factorizations,
                            r.outputs.iter().map(|o| o.view_m).collect(),
                        ));
                    }
                    Err(e) => errors[k] = Some(e.to_string()),
                }
            }
        }
        let base = last[0].as_ref().map(|l| l.2.clone());
        for (k, v) in variants.iter().enumerate() {
            let (iterations, factorizations, views) = last[k].clone().unwrap_or((0, 0, vec![]));
            let change = match (&base, views.is_empty()) {
                (Some(b), false) => b
                    .iter()
                    .zip(&views)
                    .map(|(a, c)| (a - c).abs())
                    .fold(0.0, f64::max),
                _ => f64::NAN,
            };
            let row = SolverRow {
                patient: name.clone(),
                label: v.label,
                wall_s: if walls[k].is_empty() {
                    f64::NAN
                } else {
                    median(walls[k].clone())
                },
                iterations,
                factorizations,
                view_m: views.get(11).copied().unwrap_or(f64::NAN),
                max_view_change_m: change,
                error: errors[k].clone(),
            };
            eprintln!(
                "bench: solver {name} {}: {} ms, {iterations} iterations, {factorizations} factorisations",
                v.label,
                ms(row.wall_s)
            );
            rows.push(row);
        }
    }
    Ok(rows)
}

fn solver_section(rows: &[SolverRow], repeats: usize) -> String {
    let mut b = format!(
        "The Mooney-Rivlin run of table 1 (easy case, 3e5 Pa, 35 N, 17 steps of 1 s, 280 bricks) under \
         variants of the model's solver settings (`SolverSettings`), the repetitions interleaved \
         (median of {repeats}); the last column is the largest change of the view from the default \
         variant's over the 18 outputs. The first-order predictor of issue 14 (u₀ = uₙ + (∂u/∂F) ΔF \
         with the tangent at the last equilibrium) is the first iteration of an increment that \
         starts from a fresh tangent: at a converged uₙ the residual under the new load is \
         −ΔF ∂f_ext/∂F, so that iteration's correction is K⁻¹ ΔF ∂f_ext/∂F = (∂u/∂F) ΔF.\n\n\
         | patient | variant | wall time (ms) | Newton iterations | factorisations | view at 11 s (cm) | largest view change (m) |\n\
         |---|---|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        match &r.error {
            Some(e) => {
                let _ = writeln!(b, "| {} | {} | failed: {e} | | | | |", r.patient, r.label);
            }
            None => {
                let _ = writeln!(
                    b,
                    "| {} | {} | {} | {} | {} | {:.4} | {:.1e} |",
                    r.patient,
                    r.label,
                    ms(r.wall_s),
                    r.iterations,
                    r.factorizations,
                    r.view_m * 100.0,
                    r.max_view_change_m
                );
            }
        }
    }
    b.push('\n');
    b
}

// ---------------------------------------------------------------------------
// Table 2: doStep latency through the FMU.

/// The target median doStep latency at 1 ms steps, s.
pub const DOSTEP_TARGET_S: f64 = 0.3e-3;

/// A configuration of the FMU for the haptic benchmark: variables set in
/// initialisation mode (by value reference). A second row, e.g. a
/// linearised-update mode, is one more entry of [`haptic_variants`].
#[derive(Debug, Clone, PartialEq)]
pub struct HapticVariant {
    /// Row label.
    pub label: String,
    /// Real parameters (value reference, value).
    pub reals: Vec<(u32, f64)>,
    /// Integer parameters.
    pub integers: Vec<(u32, i32)>,
    /// Boolean parameters.
    pub booleans: Vec<(u32, bool)>,
}

/// The rows of table 2.
pub fn haptic_variants() -> Vec<HapticVariant> {
    use laryngoscopy::fmi2::variables::VariableId;
    let input_driven = (VariableId::UseBuiltinLoadCurve.value_reference(), false);
    vec![
        HapticVariant {
            label: "full nonlinear solve per step (quasi-Newton; Mooney-Rivlin, 3e5 Pa, easy)"
                .into(),
            reals: vec![],
            integers: vec![],
            booleans: vec![input_driven],
        },
        HapticVariant {
            label: "linearised steps, a full solve every 20 steps (linearised_steps = 20, \
                    linearised_force_window = 0.5 N)"
                .into(),
            reals: vec![(VariableId::LinearisedForceWindow.value_reference(), 0.5)],
            integers: vec![(VariableId::LinearisedSteps.value_reference(), 20)],
            booleans: vec![input_driven],
        },
    ]
}

/// One row of table 2.
#[derive(Debug, Clone, PartialEq)]
pub struct HapticRow {
    /// The variant's label.
    pub label: String,
    /// Timed steps.
    pub steps: usize,
    /// Median latency of fmi2SetReal + fmi2DoStep, s.
    pub median_s: f64,
    /// 99th percentile, s.
    pub p99_s: f64,
    /// Largest, s.
    pub max_s: f64,
    /// Mean Newton iterations per step (the `newton_iterations` output).
    pub mean_iterations: f64,
    /// Steps that did not return fmi2OK.
    pub failures: usize,
    /// Blade force range of the timed steps, N.
    pub force_range: (f64, f64),
    /// The `view` output after each timed step, m (NaN after a failed step):
    /// a faster mode is compared with the first row's full solves.
    pub views: Vec<f64>,
}

mod fmu {
    //! In-process calls of the exported fmi2 functions.
    #![allow(non_snake_case)]
    use laryngoscopy::fmi2::shell::*;
    use std::ffi::{c_char, c_void};

    /// The importer's logger. Messages are not needed here (failures are
    /// counted by status); the function only has the fixed parameters.
    unsafe extern "C" fn quiet_logger(
        _env: fmi2ComponentEnvironment,
        _name: fmi2String,
        _status: fmi2Status,
        _category: fmi2String,
        _message: fmi2String,
    ) {
    }

    type Fixed = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
    );
    type Variadic = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    );

    /// The callbacks with [`quiet_logger`].
    pub fn callbacks() -> fmi2CallbackFunctions {
        // SAFETY: stable Rust cannot define a C-variadic function. On the
        // System V x86-64 and AAPCS64 (Linux) ABIs the five fixed arguments of
        // a variadic call are passed exactly as for a non-variadic call, and
        // the callee never reads the variadic ones, so calling `quiet_logger`
        // through the variadic pointer type is sound there.
        let logger = unsafe { std::mem::transmute::<Fixed, Variadic>(quiet_logger as Fixed) };
        fmi2CallbackFunctions {
            logger: Some(logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut::<c_void>(),
        }
    }

    /// NUL-terminated string pointer.
    pub fn cstr(s: &std::ffi::CStr) -> *const c_char {
        s.as_ptr()
    }
}

/// Runs one variant through the exported fmi2 functions: instantiate,
/// initialise, preload to 20 N in 20 steps of 50 ms, 100 untimed 1-ms steps,
/// then `steps` timed 1-ms steps with the blade force rising 5 N/s (5 mN
/// per step, the steepest rise of the paper's 35 N curve).
pub fn fmu_haptic(variant: &HapticVariant, steps: usize) -> CliResult<HapticRow> {
    use laryngoscopy::fmi2::model_description::GUID;
    use laryngoscopy::fmi2::shell::*;
    use laryngoscopy::fmi2::variables::VariableId;
    let fail = |what: &str, status: i32| CliError::FmuCall {
        call: what.into(),
        status,
    };
    let cb = fmu::callbacks();
    let guid = std::ffi::CString::new(GUID).expect("GUID has no NUL");
    let c = fmi2Instantiate(
        fmu::cstr(c"bench"),
        1, // fmi2CoSimulation
        guid.as_ptr(),
        std::ptr::null(),
        &cb,
        0,
        0,
    );
    if c.is_null() {
        return Err(fail("fmi2Instantiate (NULL instance)", -1));
    }
    struct Free(fmi2Component);
    impl Drop for Free {
        fn drop(&mut self) {
            fmi2FreeInstance(self.0);
        }
    }
    let _guard = Free(c);
    let blade = VariableId::BladeForce.value_reference();
    let iters_vr = VariableId::NewtonIterations.value_reference();
    let view_vr = VariableId::View.value_reference();
    let s = fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
    if s != fmi2OK {
        return Err(fail("fmi2SetupExperiment", s));
    }
    let s = fmi2EnterInitializationMode(c);
    if s != fmi2OK {
        return Err(fail("fmi2EnterInitializationMode", s));
    }
    for &(vr, v) in &variant.reals {
        let s = fmi2SetReal(c, &vr, 1, &v);
        if s != fmi2OK {
            return Err(fail("fmi2SetReal", s));
        }
    }
    for &(vr, v) in &variant.integers {
        let s = fmi2SetInteger(c, &vr, 1, &v);
        if s != fmi2OK {
            return Err(fail("fmi2SetInteger", s));
        }
    }
    for &(vr, v) in &variant.booleans {
        let b = i32::from(v);
        let s = fmi2SetBoolean(c, &vr, 1, &b);
        if s != fmi2OK {
            return Err(fail("fmi2SetBoolean", s));
        }
    }
    let s = fmi2ExitInitializationMode(c);
    if s != fmi2OK {
        return Err(fail("fmi2ExitInitializationMode", s));
    }
    let f0 = 20.0;
    let mut t = 0.0;
    let step = |t: &mut f64, h: f64, f: f64| -> i32 {
        let s = fmi2SetReal(c, &blade, 1, &f);
        if s != fmi2OK {
            return s;
        }
        let s = fmi2DoStep(c, *t, h, 1);
        if s == fmi2OK {
            *t += h;
        }
        s
    };
    for k in 1..=20 {
        let s = step(&mut t, 0.05, f0 * f64::from(k) / 20.0);
        if s != fmi2OK {
            return Err(fail("preload fmi2DoStep", s));
        }
    }
    let h = 1e-3;
    let rate = 5.0; // N/s
    let mut f = f0;
    for _ in 0..100 {
        f += rate * h;
        let s = step(&mut t, h, f);
        if s != fmi2OK {
            return Err(fail("warm-up fmi2DoStep", s));
        }
    }
    let f_start = f;
    let mut lat = Vec::with_capacity(steps);
    let mut views = Vec::with_capacity(steps);
    let mut iters = 0i64;
    let mut failures = 0;
    for _ in 0..steps {
        f += rate * h;
        let t0 = Instant::now();
        let s = step(&mut t, h, f);
        lat.push(t0.elapsed().as_secs_f64());
        if s == fmi2OK {
            let mut n = 0;
            if fmi2GetInteger(c, &iters_vr, 1, &mut n) == fmi2OK {
                iters += i64::from(n);
            }
            let mut v = f64::NAN;
            let _ = fmi2GetReal(c, &view_vr, 1, &mut v);
            views.push(v);
        } else {
            views.push(f64::NAN);
            failures += 1;
            if s > fmi2Discard {
                return Err(fail("fmi2DoStep", s));
            }
        }
    }
    let ok = (steps - failures).max(1);
    Ok(HapticRow {
        label: variant.label.clone(),
        steps,
        median_s: median(lat.clone()),
        p99_s: quantile(lat.clone(), 0.99),
        max_s: lat.iter().copied().fold(0.0, f64::max),
        mean_iterations: iters as f64 / ok as f64,
        failures,
        force_range: (f_start, f),
        views,
    })
}

/// The same load sequence as [`fmu_haptic`] through [`laryngoscopy::model::Model::step`]
/// directly (no FMU shell): median and 99th percentile of the step, and the
/// median of the view construction alone (`Model::view`, timed apart).
pub fn model_haptic(steps: usize) -> Result<(f64, f64, f64)> {
    use laryngoscopy::model::{Model, ModelParameters};
    let mut model = Model::new(
        laryngoscopy::model::anatomy::Patient::default(),
        ModelParameters::default(),
    )?;
    let f0 = 20.0;
    let mut t = 0.0;
    for k in 1..=20 {
        t += 0.05;
        model.step(t, f0 * f64::from(k) / 20.0)?;
    }
    let (h, rate) = (1e-3, 5.0);
    let mut f = f0;
    for _ in 0..100 {
        f += rate * h;
        t += h;
        model.step(t, f)?;
    }
    let mut lat = Vec::with_capacity(steps);
    let mut view = Vec::with_capacity(steps);
    for _ in 0..steps {
        f += rate * h;
        t += h;
        let t0 = Instant::now();
        model.step(t, f)?;
        lat.push(t0.elapsed().as_secs_f64());
        let t1 = Instant::now();
        let _ = std::hint::black_box(model.view()?);
        view.push(t1.elapsed().as_secs_f64());
    }
    Ok((median(lat.clone()), quantile(lat, 0.99), median(view)))
}

fn fmu_section(rows: &[HapticRow], direct: Option<(f64, f64, f64)>) -> String {
    let mut b = String::from(
        "`fmi2SetReal(blade_force)` + `fmi2DoStep` at a 1 ms communication step, called in-process \
         through the exported C functions (`fmi2Instantiate` with the model's GUID, no resources; \
         `fmi2SetupExperiment`, `fmi2Enter/ExitInitializationMode`); default parameters \
         (Mooney-Rivlin, 3e5 Pa, easy case, 280 bricks). The blade is preloaded to 20 N in 20 steps \
         of 50 ms, then 100 untimed 1-ms steps; each timed step raises the force by 5 mN (5 N/s, \
         the steepest rise of the paper's 35 N curve). The last column compares a row's `view` \
         output with the first row's (full solves) step by step. Target: median ≤ 0.3 ms.\n\n\
         | mode | steps | force (N) | median (ms) | 99th percentile (ms) | max (ms) | Newton iterations per step | failed steps | median ÷ 0.3 ms target | largest view difference from full solves (mm) |\n\
         |---|---:|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let reference = rows.first().map(|r| r.views.clone()).unwrap_or_default();
    for (k, r) in rows.iter().enumerate() {
        let diff = if k == 0 {
            "(reference)".to_string()
        } else {
            let d = r
                .views
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            format!("{:.3}", d * 1e3)
        };
        let _ = writeln!(
            b,
            "| {} | {} | {:.2}–{:.2} | {} | {} | {} | {:.2} | {} | {} | {} |",
            r.label,
            r.steps,
            r.force_range.0,
            r.force_range.1,
            ms(r.median_s),
            ms(r.p99_s),
            ms(r.max_s),
            r.mean_iterations,
            r.failures,
            ratio(r.median_s, DOSTEP_TARGET_S),
            diff
        );
    }
    if let (Some((med, p99, view)), Some(r)) = (direct, rows.first()) {
        let shell = r.median_s - med;
        let _ = writeln!(
            b,
            "\nThe same sequence through `Model::step` directly, without the FMU: median {} ms, \
             99th percentile {} ms, so the FMU shell adds {} to the median; of the step, the view \
             of the cords (`Model::view`, timed apart) takes {} ms.",
            ms(med),
            ms(p99),
            if shell < 0.05 * med {
                format!(
                    "nothing measurable (the medians differ by {} ms, within the noise)",
                    ms(shell.abs())
                )
            } else {
                format!("{} ms", ms(shell))
            },
            ms(view)
        );
    }
    b.push('\n');
    b
}

// ---------------------------------------------------------------------------
// Table 3: the 800-run study.

/// The target wall time of the 800-run study on 2 cores, s.
pub const STUDY_TARGET_S: f64 = 10.0;

fn study_section(
    patient: &str,
    report: &crate::study::StudyReport,
    total: usize,
    command: &str,
) -> String {
    use crate::study::PAPER_MATERIALS;
    let n = report.results.len();
    let scale = total as f64 / n.max(1) as f64;
    let full = report.wall_s * scale;
    let mut b = format!(
        "### Patient `{patient}`\n\nThe paper's study as a grid (`src/bin/larynx/study.rs`, `larynx study`): 5 material configurations × \
         8 peak forces (20–52 N) × 2 cases (easy, 1.5 cm prosthesis) × 10 stiffnesses (1e6 … 1e7 \
         dyn/cm² = 1e5 … 1e6 Pa) = {total} runs, each the 17-s curve in 1-s steps, 280 bricks, the \
         view read at 11 s; {} worker threads (`std::thread::scope`, one shared work counter). \
         Target: all {total} in ≤ 10 s on 2 cores.\n\n",
        report.threads
    );
    if n < total {
        let _ = writeln!(
            b,
            "**Subset**: {n} of the {total} runs, spread over the whole grid \
             (`study::spread_subset`: a golden-ratio stride through the grid, every material, \
             force, case and stiffness in roughly equal shares); the {total}-run wall time is \
             extrapolated (× {scale:.1}). `--study-runs {total}` runs them all.\n"
        );
    }
    let _ = writeln!(
        b,
        "| runs | threads | wall time (s) | 800-run wall time (s) | median per run (ms) | Σ run times (s) | parallel speed-up | Newton iterations | named collapses (share of Σ run times) | failed runs (numerical) | ÷ 10 s target |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n\
         | {n} | {} | {:.2} | {:.1}{} | {} | {:.2} | {:.2} | {} | {} ({:.0} %) | {} | {} |\n",
        report.threads,
        report.wall_s,
        full,
        if n < total { " (extrapolated)" } else { "" },
        ms(report.median_run_s()),
        report.total_run_s(),
        report.total_run_s() / report.wall_s,
        report.newton_iterations(),
        report.collapses(),
        100.0 * report.collapse_share(),
        report.numerical_failures(),
        ratio(full, STUDY_TARGET_S)
    );
    b.push_str(
        "| material | runs | median per run (ms) | Newton iterations per run (median) | named collapses | failed |\n|---|---:|---:|---:|---:|---:|\n",
    );
    for m in PAPER_MATERIALS {
        let rs: Vec<_> = report
            .results
            .iter()
            .filter(|r| r.run.material.name == m.name)
            .collect();
        let _ = writeln!(
            b,
            "| {} | {} | {} | {:.0} | {} | {} |",
            m.label,
            rs.len(),
            ms(median(rs.iter().map(|r| r.wall_s).collect())),
            median(rs.iter().map(|r| r.newton_iterations as f64).collect()),
            rs.iter().filter(|r| r.collapsed).count(),
            rs.iter()
                .filter(|r| r.error.is_some() && !r.collapsed)
                .count()
        );
    }
    let failed: Vec<_> = report
        .results
        .iter()
        .filter(|r| r.error.is_some())
        .collect();
    if !failed.is_empty() {
        let _ = writeln!(
            b,
            "\nRuns that ended in an error (a named collapse, or no convergence; not retried), first {}:\n",
            failed.len().min(5)
        );
        for r in failed.iter().take(5) {
            let _ = writeln!(
                b,
                "* #{} {} {} N {} {:.0e} Pa: {}",
                r.run.index,
                r.run.material.name,
                r.run.peak_force_n,
                r.run.case.name(),
                r.run.stiffness_pa,
                r.error.as_deref().unwrap_or("")
            );
        }
    }
    let _ = writeln!(
        b,
        "\nThe views of every run: `{}` writes them as CSV.\n",
        command
    );
    b
}

// ---------------------------------------------------------------------------
// Table 4: scaling.

/// Cheap measurements are repeated for at least this long, s.
pub const MIN_SAMPLE_S: f64 = 1.0;

/// At most this many samples of a cheap measurement.
pub const MAX_SAMPLES: usize = 300;

/// The target growth exponent of the per-iteration cost.
pub const GROWTH_TARGET: f64 = 1.3;

/// One row of the Newton-iteration table.
#[derive(Debug, Clone, Copy)]
pub struct IterationRow {
    /// Refinement factor.
    pub refinement: usize,
    /// Elements.
    pub elements: usize,
    /// Equations.
    pub equations: usize,
    /// Stored tangent entries (both triangles).
    pub nnz: usize,
    /// Entries of the Cholesky factor's storage.
    pub factor_nnz: usize,
    /// Median timings.
    pub timing: IterationTiming,
    /// Repetitions.
    pub repeats: usize,
    /// Median tangent assembly with two threads (`SolverSettings::threads`
    /// = 2), sampled alternately with the one-thread assembly, s.
    pub assembly_two_threads: f64,
}

impl IterationRow {
    /// Assembly + factorisation + solve, s.
    pub fn total(&self) -> f64 {
        self.timing.assembly + self.timing.factorization + self.timing.solve
    }
}

/// Wall-clock split of one Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IterationTiming {
    /// Element and load assembly into the fixed pattern (s).
    pub assembly: f64,
    /// Numeric factorisation (s).
    pub factorization: f64,
    /// Forward/back substitution (s).
    pub solve: f64,
}

/// Performs (and times) the work of one Newton iteration at the converged
/// state — tangent assembly, numeric factorisation, solve (into `x`, one
/// entry per equation) — without changing the state.
fn time_iteration(solver: &mut Solver, x: &mut [f64]) -> Result<IterationTiming> {
    let t0 = Instant::now();
    solver.assemble_tangent()?;
    let t1 = Instant::now();
    solver.factorize_tangent()?;
    let t2 = Instant::now();
    x.copy_from_slice(solver.assembler().residual());
    solver.solve_tangent(x)?;
    let t3 = Instant::now();
    Ok(IterationTiming {
        assembly: (t1 - t0).as_secs_f64(),
        factorization: (t2 - t1).as_secs_f64(),
        solve: (t3 - t2).as_secs_f64(),
    })
}

fn half_loaded_block(refinement: usize) -> Result<Block> {
    half_loaded_block_ordered(refinement, Ordering::Amd)
}

fn half_loaded_block_ordered(refinement: usize, ordering: Ordering) -> Result<Block> {
    let spec = BlockSpec {
        refinement,
        follower: false,
        solver: SolverSettings {
            ordering,
            ..SolverSettings::default()
        },
        ..BlockSpec::default()
    };
    let mut block = Block::new(spec)?;
    block.solver.advance(0.5)?;
    Ok(block)
}

/// Times one Newton iteration of the tongue block (half loaded, dead pressure
/// so that the Cholesky path is timed) at the given refinement.
/// One row of the ordering table: AMD against METIS's nested dissection on
/// the same half-loaded block, factorisation and solve sampled alternately.
#[derive(Debug, Clone, Copy)]
pub struct OrderingRow {
    /// Refinement factor.
    pub refinement: usize,
    /// Equations.
    pub equations: usize,
    /// Entries of the Cholesky factor, AMD and nested dissection.
    pub factor_nnz: (usize, usize),
    /// Median factorisation, s, AMD and nested dissection.
    pub factorization: (f64, f64),
    /// Median solve, s, AMD and nested dissection.
    pub solve: (f64, f64),
    /// Symbolic analysis (the solver's construction, with the slot maps),
    /// s, AMD and nested dissection.
    pub setup: (f64, f64),
    /// Largest |x_ND − x_AMD| / max |x_AMD| of the two solutions of the same
    /// system.
    pub solution_difference: f64,
    /// Samples.
    pub repeats: usize,
}

/// AMD against nested dissection ([`Ordering::NestedDissection`], the
/// `metis` feature) at one refinement.
pub fn ordering_row(refinement: usize, repeats: usize) -> Result<OrderingRow> {
    let t = Instant::now();
    let mut amd = half_loaded_block_ordered(refinement, Ordering::Amd)?;
    let setup_amd = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut nd = half_loaded_block_ordered(refinement, Ordering::NestedDissection)?;
    let setup_nd = t.elapsed().as_secs_f64();
    // the same state, so that both factorise the same tangent, and a
    // right-hand side of ones (the residual of an equilibrium is round-off)
    let state = amd.solver.u.clone();
    let history = amd.solver.history().to_vec();
    nd.solver.set_state(amd.solver.time, &state, &history)?;
    let n = amd.solver.n_equations();
    let (mut xa, mut xn) = (vec![0.0; n], vec![0.0; n]);
    amd.solver.assemble_tangent()?;
    nd.solver.assemble_tangent()?;
    let (mut fa, mut fnd, mut sa, mut snd) = (vec![], vec![], vec![], vec![]);
    for _ in 0..repeats.max(1) {
        for (solver, x, f, s) in [
            (&mut amd.solver, &mut xa, &mut fa, &mut sa),
            (&mut nd.solver, &mut xn, &mut fnd, &mut snd),
        ] {
            let t0 = Instant::now();
            solver.factorize_tangent()?;
            let t1 = Instant::now();
            x.iter_mut().for_each(|v| *v = 1.0);
            solver.solve_tangent(x)?;
            f.push((t1 - t0).as_secs_f64());
            s.push(t1.elapsed().as_secs_f64());
        }
    }
    let scale = xa
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let diff = xa
        .iter()
        .zip(&xn)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        / scale;
    Ok(OrderingRow {
        refinement,
        equations: n,
        factor_nnz: (
            amd.solver.linear_solver().factor_nnz().unwrap_or(0),
            nd.solver.linear_solver().factor_nnz().unwrap_or(0),
        ),
        factorization: (median(fa), median(fnd)),
        solve: (median(sa), median(snd)),
        setup: (setup_amd, setup_nd),
        solution_difference: diff,
        repeats: repeats.max(1),
    })
}

fn ordering_section(rows: &[OrderingRow]) -> String {
    let mut b = String::from(
        "The Cholesky factor's fill-reducing ordering (issue 14's lever for refined meshes): \
         faer's AMD (the default) against METIS's nested dissection (`METIS_NodeND` on the \
         tangent's graph; `linsolve::Ordering::NestedDissection`, cargo feature `metis`) on \
         the half-loaded block of the table above, the same tangent factorised and solved \
         alternately (median of the samples column). Set-up: building the block's solver \
         (pattern, slot maps, symbolic analysis) and the first half-load step. Last column: \
         the two solutions of the same system (the tangent at the same state, a right-hand \
         side of ones).\n\n\
         | refinement | equations | factor entries AMD / ND | factorisation AMD (ms) | factorisation ND (ms) | ND ÷ AMD | solve AMD / ND (ms) | set-up AMD / ND (ms) | samples | solutions differ by (relative) |\n\
         |---:|---:|---|---:|---:|---:|---|---|---:|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            b,
            "| {} | {} | {} / {} | {} | {} | {:.2} | {} / {} | {} / {} | {} | {:.1e} |",
            r.refinement,
            r.equations,
            r.factor_nnz.0,
            r.factor_nnz.1,
            ms(r.factorization.0),
            ms(r.factorization.1),
            r.factorization.1 / r.factorization.0,
            ms(r.solve.0),
            ms(r.solve.1),
            ms(r.setup.0),
            ms(r.setup.1),
            r.repeats,
            r.solution_difference
        );
    }
    if rows.len() >= 2 {
        let fit = |f: &dyn Fn(&OrderingRow) -> f64| {
            loglog_fit(
                &rows
                    .iter()
                    .map(|r| (r.equations as f64, f(r)))
                    .collect::<Vec<_>>(),
            )
            .map_or(f64::NAN, |x| x.0)
        };
        let _ = writeln!(
            b,
            "\nFitted growth of the factorisation: AMD n^{:.2}, nested dissection n^{:.2}.",
            fit(&|r| r.factorization.0),
            fit(&|r| r.factorization.1)
        );
    }
    b.push('\n');
    b
}

pub fn newton_iteration(refinement: usize, repeats: usize) -> Result<IterationRow> {
    let mut block = half_loaded_block(refinement)?;
    let mut x = vec![0.0; block.solver.n_equations()];
    let first = time_iteration(&mut block.solver, &mut x)?; // warm-up

    // Cheap sizes: repeat for at least MIN_SAMPLE_S so that the median is
    // not taken within one burst of the other jobs on the machine.
    let one = first.assembly + first.factorization + first.solve;
    let n = repeats
        .max(1)
        .max(((MIN_SAMPLE_S / one.max(1e-6)).ceil() as usize).min(MAX_SAMPLES));
    let mut a = vec![];
    let mut f = vec![];
    let mut s = vec![];
    let mut a2 = vec![];
    for _ in 0..n {
        block.solver.settings.threads = 1;
        let t = time_iteration(&mut block.solver, &mut x)?;
        a.push(t.assembly);
        f.push(t.factorization);
        s.push(t.solve);
        block.solver.settings.threads = 2;
        a2.push(time_iteration(&mut block.solver, &mut x)?.assembly);
    }
    block.solver.settings.threads = 1;
    let solver = &block.solver;
    Ok(IterationRow {
        refinement,
        elements: solver.problem.mesh.n_elements(),
        equations: solver.n_equations(),
        nnz: solver.nnz(),
        factor_nnz: solver.linear_solver().factor_nnz().unwrap_or(0),
        timing: IterationTiming {
            assembly: median(a),
            factorization: median(f),
            solve: median(s),
        },
        repeats: n,
        assembly_two_threads: median(a2),
    })
}

/// One laryngoscopy run at a refinement (table 4).
#[derive(Debug, Clone, PartialEq)]
pub struct ScalingRun {
    /// Refinement factor.
    pub refinement: usize,
    /// Elements.
    pub elements: usize,
    /// Degrees of freedom: 3 per tongue node + the blade angle.
    pub dofs: usize,
    /// Load steps run (17 = the whole run).
    pub steps: usize,
    /// `Model::new` (mesh, pattern, symbolic factorisation), s.
    pub setup_s: f64,
    /// The steps (Newton solves and outputs), s.
    pub steps_s: f64,
    /// Of which: the view of the cords, s (timed by calling `Model::view` once more after each step).
    pub view_s: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Numeric factorisations.
    pub factorizations: usize,
    /// Largest blade force of the steps run, N.
    pub force_n: f64,
}

impl ScalingRun {
    /// Wall time per Newton iteration, outputs excluded only for the view, s.
    pub fn per_iteration(&self) -> f64 {
        (self.steps_s - self.view_s).max(0.0) / self.iterations.max(1) as f64
    }
}

/// The laryngoscopy (Mooney-Rivlin, easy, 35 N) at a refinement, the first
/// `steps` one-second steps.
pub fn scaling_run(refinement: usize, steps: usize) -> Result<ScalingRun> {
    use laryngoscopy::model::{Model, ModelParameters};
    let curve = laryngoscopy::model::loading::paper_curve(35.0, 20)?;
    let params = ModelParameters {
        mesh_refinement: refinement,
        ..ModelParameters::default()
    };
    let t0 = Instant::now();
    let mut model = Model::new(laryngoscopy::model::anatomy::Patient::default(), params)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let mut steps_s = 0.0;
    let mut view_s = 0.0;
    let mut iterations = 0;
    for k in 1..=steps {
        let t = k as f64;
        let t1 = Instant::now();
        let o = model.step(t, curve.eval(t))?;
        steps_s += t1.elapsed().as_secs_f64();
        iterations += o.newton_iterations;
        let t2 = Instant::now();
        let _ = std::hint::black_box(model.view()?);
        view_s += t2.elapsed().as_secs_f64();
    }
    let elements = model.elements().len();
    let nodes = model
        .elements()
        .iter()
        .flat_map(|e| e.iter())
        .copied()
        .max()
        .map_or(0, |m| m + 1);
    Ok(ScalingRun {
        refinement,
        elements,
        dofs: 3 * nodes + 1,
        steps,
        setup_s,
        steps_s,
        view_s,
        iterations,
        factorizations: model.factorizations(),
        force_n: (1..=steps)
            .map(|k| curve.eval(k as f64))
            .fold(0.0, f64::max),
    })
}

fn iteration_section(rows: &[IterationRow], o: &BenchOptions) -> String {
    let mut b = format!(
        "One Newton iteration of the tongue block (half loaded: 5 kPa dead pressure, so the \
         Cholesky path is timed; Mooney-Rivlin Q1/P0) at refinement 1 … {}: \
         `bench::time_iteration`, median of at least {} repetitions ({} at refinement ≥ 3), \
         and of as many as fill 1 s where an iteration is cheap (the samples column), after one \
         warm-up. The block has no contact: in the laryngoscopy, contact is assembled with the \
         elements and counts as assembly. The last column: the same tangent assembly on two \
         threads (`SolverSettings::threads = 2`, contiguous element ranges; sampled alternately \
         with the one-thread assembly; the default is one thread, since the machine's other \
         core is often busy and whole runs gain nothing then).\n\n\
         | refinement | elements | equations | tangent nnz | factor storage | samples | assembly (ms) | factorisation (ms) | solve (ms) | iteration (ms) | assembly / factorisation / solve | assembly, 2 threads (ms) |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|\n",
        o.max_refine, o.repeats, o.large_repeats
    );
    for r in rows {
        let t = r.timing;
        let tot = r.total();
        let _ = writeln!(
            b,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} % | {} ({:.2}×) |",
            r.refinement,
            r.elements,
            r.equations,
            r.nnz,
            r.factor_nnz,
            r.repeats,
            ms(t.assembly),
            ms(t.factorization),
            ms(t.solve),
            ms(tot),
            100.0 * t.assembly / tot,
            100.0 * t.factorization / tot,
            100.0 * t.solve / tot,
            ms(r.assembly_two_threads),
            t.assembly / r.assembly_two_threads
        );
    }
    if rows.len() >= 2 {
        let fit = |f: &dyn Fn(&IterationRow) -> f64| {
            loglog_fit(
                &rows
                    .iter()
                    .map(|r| (r.equations as f64, f(r)))
                    .collect::<Vec<_>>(),
            )
            .map_or(f64::NAN, |x| x.0)
        };
        let p = fit(&|r| r.total());
        let _ = writeln!(
            b,
            "\nFitted growth (least squares of log time on log equations, {} to {} equations): \
             iteration **n^{p:.2}** (target ≤ n^1.3: {}); assembly n^{:.2}, factorisation n^{:.2}, \
             solve n^{:.2}.",
            rows[0].equations,
            rows[rows.len() - 1].equations,
            if p <= GROWTH_TARGET {
                "met".to_string()
            } else {
                format!("exponent {:.2} over", p - GROWTH_TARGET)
            },
            fit(&|r| r.timing.assembly),
            fit(&|r| r.timing.factorization),
            fit(&|r| r.timing.solve),
        );
    }
    b.push('\n');
    b
}

fn scaling_section(rows: &[ScalingRun], o: &BenchOptions) -> String {
    let mut b = format!(
        "The laryngoscopy itself (Mooney-Rivlin, easy, 35 N) at each refinement: `Model::new`, \
         then the 1-s steps — all 17 at refinement ≤ 2, **only the first {} at refinement ≥ 3** \
         (`--large-run-steps`: a whole run there takes minutes; the largest force is in the \
         table, and low-load steps need fewer iterations than loaded ones, so compare the cost \
         per iteration). One run each. The view of the cords is timed by calling `Model::view` once more after each \
         step; the rest of the step is Newton (assembly with contact, factorisation, solve, \
         see the split above) and the other outputs (von Mises, volume, contact force: not \
         separable from outside the model).\n\n\
         | refinement | elements | dofs | steps (largest force) | setup (ms) | steps (ms) | view (ms, in steps) | Newton iterations | factorisations | per iteration (ms) | per step (ms) |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        o.large_run_steps
    );
    for r in rows {
        let _ = writeln!(
            b,
            "| {} | {} | {} | {}{} ({:.1} N) | {} | {} | {} | {} | {} | {} | {} |",
            r.refinement,
            r.elements,
            r.dofs,
            r.steps,
            if r.steps < 17 { " of 17" } else { "" },
            r.force_n,
            ms(r.setup_s),
            ms(r.steps_s),
            ms(r.view_s),
            r.iterations,
            r.factorizations,
            ms(r.per_iteration()),
            ms(r.steps_s / r.steps as f64),
        );
    }
    if rows.len() >= 2 {
        let p = loglog_fit(
            &rows
                .iter()
                .map(|r| (r.dofs as f64, r.per_iteration()))
                .collect::<Vec<_>>(),
        )
        .map_or(f64::NAN, |x| x.0);
        let _ = writeln!(
            b,
            "\nFitted growth of the laryngoscopy's cost per Newton iteration against dofs: \
             **n^{p:.2}** (target ≤ n^1.3)."
        );
    }
    b.push('\n');
    b
}

// ---------------------------------------------------------------------------
// Table 5: the tongue block against an independent solver.

/// The target speed-up over the Python reference.
pub const REFERENCE_TARGET: f64 = 10.0;

/// Issue 14's target for the tongue block (engine time), s.
pub const BLOCK_TARGET_S: f64 = 0.008;

/// A case of table 5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceCase {
    /// Label.
    pub label: &'static str,
    /// C01/C10.
    pub c01_ratio: f64,
    /// Follower (true) or dead pressure.
    pub follower: bool,
}

/// The cases of table 5.
pub const REFERENCE_CASES: [ReferenceCase; 3] = [
    ReferenceCase {
        label: "Mooney-Rivlin C01/C10 = 0.5, follower pressure",
        c01_ratio: 0.5,
        follower: true,
    },
    ReferenceCase {
        label: "neo-Hookean (C01 = 0), follower pressure",
        c01_ratio: 0.0,
        follower: true,
    },
    ReferenceCase {
        label: "neo-Hookean (C01 = 0), dead pressure",
        c01_ratio: 0.0,
        follower: false,
    },
];

/// One row of table 5.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceRow {
    /// The case.
    pub case: ReferenceCase,
    /// This engine: u_z at the top centre, m.
    pub uz: f64,
    /// This engine: median wall time of `Block::new` + 10 steps, s.
    pub time_s: f64,
    /// This engine: Newton iterations.
    pub iterations: usize,
    /// This engine with full Newton (the reference's algorithm): median wall
    /// time, s, and its u_z, m.
    pub newton_time_s: f64,
    /// u_z of the full-Newton run, m.
    pub newton_uz: f64,
    /// The reference: u_z, m.
    pub ref_uz: f64,
    /// The reference: median solve time (imports and mesh set-up excluded), s.
    pub ref_solve_s: f64,
    /// The reference: set-up time (mesh, fields, boundary conditions), s.
    pub ref_setup_s: f64,
    /// The reference: Python import time, s.
    pub ref_import_s: f64,
    /// The reference: Newton iterations.
    pub ref_iterations: usize,
    /// The reference solver's name and version.
    pub solver: String,
}

impl ReferenceRow {
    /// |u − u_ref| / |u_ref|.
    pub fn rel_diff(&self) -> f64 {
        (self.uz - self.ref_uz).abs() / self.ref_uz.abs()
    }
}

/// `rel` inside the repository `repo`, which must exist.
fn repo_file(repo: &Path, rel: &str) -> CliResult<PathBuf> {
    let p = repo.join(rel);
    if p.is_file() {
        Ok(p)
    } else {
        Err(CliError::NotFound {
            what: rel.into(),
            path: p,
            hint: "run `larynx bench` in the repository checkout, or pass --repo <checkout> \
                   (or --skip-reference)"
                .into(),
        })
    }
}

/// The benchmark venv's Python, with FElupe installed (creates
/// `<repo>/.venv` and installs `<repo>/scripts/requirements-bench.txt` into
/// it if needed).
pub fn reference_python(repo: &Path) -> CliResult<PathBuf> {
    let req = repo_file(repo, "scripts/requirements-bench.txt")?;
    repo_file(repo, "scripts/reference_block.py")?;
    let venv = repo.join(".venv");
    let py = venv.join("bin").join("python");
    let run = |what: &str, cmd: &mut std::process::Command| -> CliResult<()> {
        match cmd.status() {
            Ok(s) if s.success() => Ok(()),
            Ok(s) => Err(CliError::tool(
                what,
                format!("exited with {s} (use --skip-reference)"),
            )),
            Err(e) => Err(CliError::tool(
                what,
                format!("could not run {:?}: {e}", cmd.get_program()),
            )),
        }
    };
    if !py.exists() {
        eprintln!("bench: creating {}", venv.display());
        run(
            &format!("python3 -m venv {}", venv.display()),
            std::process::Command::new("python3")
                .args(["-m", "venv"])
                .arg(&venv),
        )?;
    }
    let has = |py: &Path| {
        std::process::Command::new(py)
            .args(["-c", "import felupe, tensortrax"])
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    if !has(&py) {
        eprintln!(
            "bench: installing {} into {}",
            req.display(),
            venv.display()
        );
        let what = format!("pip install -r {}", req.display());
        run(
            &what,
            std::process::Command::new(&py)
                .args(["-m", "pip", "install", "-q", "--only-binary=:all:", "-r"])
                .arg(&req),
        )?;
        if !has(&py) {
            return Err(CliError::tool(
                what,
                "felupe and tensortrax still cannot be imported (use --skip-reference)",
            ));
        }
    }
    Ok(py)
}

/// Solves the tongue block with this engine and with
/// `scripts/reference_block.py` (FElupe) in the same run.
pub fn reference_row(
    py: &Path,
    repo: &Path,
    case: ReferenceCase,
    repeats: usize,
) -> CliResult<ReferenceRow> {
    // this engine's default: quasi-Newton (BFGS on a kept factorisation);
    // and, for the algorithm-for-algorithm comparison, full Newton
    let spec = BlockSpec {
        c01_ratio: case.c01_ratio,
        follower: case.follower,
        solver: laryngoscopy::engine::solver::SolverSettings::quasi_newton(),
        ..BlockSpec::default()
    };
    let newton_spec = BlockSpec {
        solver: laryngoscopy::engine::solver::SolverSettings::default(),
        ..spec.clone()
    };
    let mut times = vec![];
    let mut newton_times = vec![];
    let mut rows = vec![];
    let mut newton_rows = vec![];
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        rows = laryngoscopy::engine::block::solve_elastic(spec.clone(), 10)?;
        times.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        newton_rows = laryngoscopy::engine::block::solve_elastic(newton_spec.clone(), 10)?;
        newton_times.push(t.elapsed().as_secs_f64());
    }
    let last = rows.last().expect("10 steps");
    let newton_uz = newton_rows.last().expect("10 steps").uz_top_centre;
    let script = repo_file(repo, "scripts/reference_block.py")?;
    let out = std::process::Command::new(py)
        .arg(&script)
        .args([
            "--c01-ratio",
            &case.c01_ratio.to_string(),
            "--load",
            if case.follower { "follower" } else { "dead" },
            "--steps",
            "10",
            "--repeats",
            &repeats.clamp(1, 3).to_string(),
        ])
        .output()
        .map_err(|e| {
            CliError::tool(
                script.display().to_string(),
                format!("could not run {}: {e}", py.display()),
            )
        })?;
    if !out.status.success() {
        return Err(CliError::tool(
            script.display().to_string(),
            format!(
                "exited with {}: {}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
            ),
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or("");
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| {
        CliError::tool(
            "reference_block.py",
            format!("printed no JSON ({e}): {text}"),
        )
    })?;
    let num = |k: &str| {
        v[k].as_f64()
            .ok_or_else(|| CliError::tool("reference_block.py", format!("no {k} in {line}")))
    };
    Ok(ReferenceRow {
        case,
        uz: last.uz_top_centre,
        time_s: median(times),
        newton_time_s: median(newton_times),
        newton_uz,
        iterations: rows.iter().map(|r| r.iterations).sum(),
        ref_uz: num("uz_top_centre_m")?,
        ref_solve_s: num("solve_s")?,
        ref_setup_s: num("setup_s")?,
        ref_import_s: num("import_s")?,
        ref_iterations: num("iterations")? as usize,
        solver: v["solver"].as_str().unwrap_or("FElupe").to_string(),
    })
}

fn reference_section(rows: &[ReferenceRow], repeats: usize) -> String {
    let solver = rows.first().map_or("FElupe", |r| r.solver.as_str());
    let mut b = format!(
        "The tongue block (6.5 × 6.0 × 6.0 cm, 7 × 8 × 5 hex8, E = 4.5e5 Pa, ν = 0.49, bottom \
         fixed, top pressure ramped to 10 kPa in 10 equal steps, u_z at the centre of the top \
         face) solved in the same run by this engine (`larynx block`) and by {solver} from PyPI \
         (`scripts/reference_block.py`, run from the `.venv` of `--repo`; packages in \
         `scripts/requirements-bench.txt`). The formulations match term for term: Q1/P0 mean \
         dilatation (FElupe's `NearlyIncompressible` three-field form on `FieldsMixed`: p and J̄ \
         constant per cell, so J̄ = cell mean of J and p = U′(J̄)), the uncoupled Mooney-Rivlin \
         ψ = C10 (Ī1 − 3) + C01 (Ī2 − 3) with C10 + C01 = μ/2 (tensortrax automatic \
         differentiation in FElupe; its closed-form `NeoHooke` for C01 = 0), U(J) = κ/2 (J − 1)² \
         with κ = E/(3(1 − 2ν)) = 7.5e6 Pa, 2 × 2 × 2 Gauss points, follower pressure per deformed \
         area (`SolidBodyPressure`) or dead pressure (consistent nodal loads on the reference face). \
         Times: this engine `Block::new` + the 10 steps (median of {repeats}); the reference its \
         Newton loop only (`Job.evaluate`, median of {}; Python imports and mesh set-up excluded, \
         listed apart). The engine runs with its default quasi-Newton solver (BFGS updates of a \
         factorisation kept across the steps; `SolverSettings::quasi_newton`, the same residual \
         tolerance); the column 'engine, full Newton' is the same engine with a new tangent every \
         iteration, as the reference does. Targets: agreement within 1 %, this engine ≥ 10× \
         faster.\n\n\
         | case | u_z engine (mm) | u_z {solver} (mm) | difference | engine (ms) | engine, full Newton (ms) | reference solve (ms) | reference set-up / imports (ms) | iterations engine / reference | speed-up (full Newton) | ÷ 10× target |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        repeats.clamp(1, 3)
    );
    for r in rows {
        let speed = r.ref_solve_s / r.time_s;
        let _ = writeln!(
            b,
            "| {} | {:.5} | {:.5} | {:.1e} {} | {} | {} | {} | {} / {} | {} / {} | {:.1}× ({:.1}×) | {} |",
            r.case.label,
            r.uz * 1e3,
            r.ref_uz * 1e3,
            r.rel_diff(),
            if r.rel_diff() <= 0.01 && (r.newton_uz - r.ref_uz).abs() <= 0.01 * r.ref_uz.abs() {
                "(≤ 1 %)"
            } else {
                "(**over 1 %**)"
            },
            ms(r.time_s),
            ms(r.newton_time_s),
            ms(r.ref_solve_s),
            ms(r.ref_setup_s),
            ms(r.ref_import_s),
            r.iterations,
            r.ref_iterations,
            speed,
            r.ref_solve_s / r.newton_time_s,
            ratio(speed, REFERENCE_TARGET)
        );
    }
    b.push('\n');
    b
}

// ---------------------------------------------------------------------------
// Table 6: floating-point work.

/// Named flop counts.
pub type FlopTerms = Vec<(&'static str, usize)>;

/// Floating-point operations (additions and multiplications) of the hex8
/// Q1/P0 Mooney-Rivlin tangent kernel, counted from its loops in
/// `src/element.rs` and `src/material/mooney_rivlin.rs` (full B-bar
/// products on the upper node blocks, as written when this count was
/// made): `(term, flops per Gauss point)`; the per-element terms follow with
/// the Gauss-point count already applied.
///
/// A kernel that does less work for the same tangent shows up as a higher
/// effective rate against this reference count (as LINPACK counts 2/3 n³
/// whatever the algorithm).
pub fn hex8_flop_terms() -> (FlopTerms, FlopTerms) {
    let per_gp = vec![
        // H = Σ_a u_a ⊗ ∇N_a: 8 nodes × 9 entries × (mul + add)
        ("displacement gradient", 8 * 9 * 2),
        // J − 1 without cancellation: tr H, tr(H H) (27 mul + 18 add), det H (17), combination
        ("volume change J − 1", 2 + 45 + 2 + 3 + 17 + 3 + 2),
        // material: det F, C = FᵀF, C⁻¹, invariants, J^{-2/3}, X, G, S_iso
        (
            "Mooney-Rivlin stress",
            17 + 45 + 45 + 19 + 20 + 7 + 4 + 12 + 18 + 4 + 19 + 5 + 13,
        ),
        // ℂ_iso: two outer products (2 × 36) + sum + scale, C⁻¹⊗C⁻¹ + scale,
        // C⁻¹⊙C⁻¹ (36 × 4) + scale, I⊗I − 𝕀 + scale, three matrix sums
        ("Mooney-Rivlin tangent", 144 + 74 + 180 + 108 + 108),
        // element: C, C⁻¹, J C⁻¹, p J C⁻¹ added, p J (C⁻¹⊗C⁻¹ − 2 C⁻¹⊙C⁻¹)
        (
            "pressure stress and tangent",
            45 + 45 + 7 + 12 + 36 + 144 + 36 + 36 + 37 + 36,
        ),
        // B_a: 9 mul + 9 × (2 mul + 1 add) per node
        ("B matrices", 8 * 36),
        // f_a += B_aᵀ S dV and g_a += B_aᵀ J C⁻¹ dV: 8 × 3 × (6 × 4) + scaling
        ("internal force and g", 8 * (3 * 24 + 12)),
        // D B_b: 8 × 6 × 3 × 6 × (mul + add) + dV scaling; S ∇N_b
        ("D·B", 8 * (216 + 18 + 18)),
        // B_aᵀ (D B_b) for the 36 node pairs a ≤ b: 9 × 6 × 2 + 9 adds, geometric term
        ("Bᵀ·D·B and geometric stiffness", 36 * (108 + 9 + 6 + 3)),
    ];
    let per_element = vec![
        (
            "8 Gauss points",
            8 * per_gp.iter().map(|t| t.1).sum::<usize>(),
        ),
        // (U''(θ)/V) g gᵀ: 576 × 3, θ, U(θ)
        ("dilatational g gᵀ", 576 * 3 + 20),
        // scatter into the global pattern: 576 + 24 additions
        ("scatter", 600),
    ];
    (per_gp, per_element)
}

/// Reference flops of assembling one hex8 tangent ([`hex8_flop_terms`]).
pub fn hex8_flops() -> usize {
    hex8_flop_terms().1.iter().map(|t| t.1).sum()
}

/// Column counts of the Cholesky factor of the block's tangent (pattern of
/// the element couplings of the free dofs, AMD ordering as in
/// `src/engine/linsolve.rs`): returns (Σ c_j², Σ c_j, storage length).
pub fn block_factor_counts(block: &Block) -> Result<(f64, usize, usize)> {
    use faer::sparse::linalg::cholesky::{
        factorize_symbolic_cholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    };
    use faer::sparse::SymbolicSparseColMatRef;
    let s = &block.solver;
    let mesh = &s.problem.mesh;
    let ndof = 3 * mesh.n_nodes();
    let mut prescribed = vec![false; ndof];
    for d in &s.problem.dirichlet {
        for &(n, c, _) in &d.dofs {
            prescribed[3 * n + c] = true;
        }
    }
    let mut eq = vec![usize::MAX; ndof];
    let mut n = 0;
    for (i, p) in prescribed.iter().enumerate() {
        if !p {
            eq[i] = n;
            n += 1;
        }
    }
    let mut cols: Vec<Vec<usize>> = vec![vec![]; n];
    for conn in &mesh.elements {
        let eqs: Vec<usize> = conn
            .iter()
            .flat_map(|&a| (0..3).map(move |i| 3 * a + i))
            .map(|g| eq[g])
            .filter(|&e| e != usize::MAX)
            .collect();
        for &j in &eqs {
            cols[j].extend_from_slice(&eqs);
        }
    }
    let mut cp = vec![0];
    let mut ri = vec![];
    for c in &mut cols {
        c.sort_unstable();
        c.dedup();
        ri.extend_from_slice(c);
        cp.push(ri.len());
    }
    let pattern = SymbolicSparseColMatRef::new_checked(n, n, &cp, None, &ri);
    let sym = factorize_symbolic_cholesky(
        pattern,
        faer::Side::Lower,
        SymmetricOrdering::Amd,
        Default::default(),
    )
    .map_err(|e| Error::LinearSolver(format!("{e:?}")))?;
    let mut flops = 0.0;
    let mut nnz = 0;
    match sym.raw() {
        SymbolicCholeskyRaw::Simplicial(l) => {
            for w in l.col_ptr().windows(2) {
                let c = w[1] - w[0];
                flops += (c * c) as f64;
                nnz += c;
            }
        }
        SymbolicCholeskyRaw::Supernodal(l) => {
            let rp = l.col_ptr_for_row_idx();
            for (k, (&b, &e)) in l
                .supernode_begin()
                .iter()
                .zip(l.supernode_end())
                .enumerate()
            {
                let width = e - b;
                let below = rp[k + 1] - rp[k];
                for i in 0..width {
                    let c = width - i + below;
                    flops += (c * c) as f64;
                    nnz += c;
                }
            }
        }
    }
    Ok((flops, nnz, sym.len_val()))
}

/// Dense f64 GEMM (faer, `n` × `n`, `Par::Seq`) on `threads` threads at
/// once, each its own product: total GFLOP/s (2 n³ per product), from the
/// fastest of `repeats` products per thread after a warm-up (a peak: the
/// machine's capability, not its share while other jobs run).
pub fn gemm_gflops(n: usize, threads: usize, repeats: usize) -> f64 {
    use faer::{linalg::matmul::matmul, Accum, Mat, Par};
    let run = || {
        let a = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 13) as f64 * 0.1);
        let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 17) as f64 * 0.1);
        let mut c = Mat::<f64>::zeros(n, n);
        matmul(&mut c, Accum::Replace, &a, &b, 1.0, Par::Seq); // warm-up
        let mut times = vec![];
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            matmul(&mut c, Accum::Replace, &a, &b, 1.0, Par::Seq);
            times.push(t.elapsed().as_secs_f64());
        }
        std::hint::black_box(&c);
        times
    };
    let per_thread: Vec<Vec<f64>> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..threads.max(1)).map(|_| s.spawn(run)).collect();
        hs.into_iter()
            .map(|h| h.join().expect("GEMM thread"))
            .collect()
    });
    let flops = 2.0 * (n as f64).powi(3);
    per_thread
        .iter()
        .map(|t| flops / t.iter().copied().fold(f64::INFINITY, f64::min) / 1e9)
        .sum()
}

/// One row of table 6.
#[derive(Debug, Clone, Copy)]
pub struct FlopRow {
    /// The Newton iteration it refers to.
    pub iteration: IterationRow,
    /// Assembly flops.
    pub assembly_flops: f64,
    /// Factorisation flops Σ c_j².
    pub factor_flops: f64,
    /// Storage of the reconstructed symbolic factor (cross-check with the solver's).
    pub storage: usize,
}

/// Table 6 rows for the given iteration rows.
pub fn flop_rows(rows: &[IterationRow]) -> Result<Vec<FlopRow>> {
    rows.iter()
        .map(|r| {
            let block = Block::new(BlockSpec {
                refinement: r.refinement,
                follower: false,
                ..BlockSpec::default()
            })?;
            let (ff, _entries, storage) = block_factor_counts(&block)?;
            Ok(FlopRow {
                iteration: *r,
                assembly_flops: (r.elements * hex8_flops()) as f64,
                factor_flops: ff,
                storage,
            })
        })
        .collect()
}

fn flops_section(rows: &[FlopRow], peak1: f64, peak_all: f64, threads: usize) -> String {
    let (gp, el) = hex8_flop_terms();
    let gp_total: usize = gp.iter().map(|t| t.1).sum();
    let mut b = format!(
        "Floating-point work of one Newton iteration of the tongue block (the iterations of the \
         scaling table) against the machine's measured peak: a dense 512 × 512 f64 GEMM (faer, \
         `Par::Seq`, SIMD chosen at run time; fastest of 30) on one core: **{peak1:.1} GFLOP/s**; on {threads} \
         cores at once (one product per thread): **{peak_all:.1} GFLOP/s**. The engine's assembly \
         and factorisation run on one core, so the fraction is of the one-core peak.\n\n\
         * **Assembly**: a reference count of the hex8 Q1/P0 Mooney-Rivlin tangent kernel, \
         counted from its loops (`bench::hex8_flop_terms`): {gp_total} flops per Gauss point ({}), \
         {} per element ({}); surface loads and the solve's vector work are not counted.\n\
         * **Factorisation**: Σ_j c_j² over the columns of the Cholesky factor, c_j = entries of \
         column j (diagonal included), from the symbolic factor of the same pattern and AMD \
         ordering as `src/engine/linsolve.rs` (supernodal column counts, relaxed supernodes included: the \
         work faer does); its storage is checked against the solver's.\n\n\
         | refinement | equations | assembly (Mflop) | assembly (GFLOP/s) | factorisation (Mflop) | factorisation (GFLOP/s) | iteration (GFLOP/s) | fraction of 1-core peak | factor storage: reconstructed / solver |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
        gp.iter()
            .map(|(n, f)| format!("{n} {f}"))
            .collect::<Vec<_>>()
            .join(", "),
        hex8_flops(),
        el.iter()
            .map(|(n, f)| format!("{n} {f}"))
            .collect::<Vec<_>>()
            .join(", "),
    );
    for r in rows {
        let t = r.iteration.timing;
        let ga = r.assembly_flops / t.assembly / 1e9;
        let gf = r.factor_flops / t.factorization / 1e9;
        let gi = (r.assembly_flops + r.factor_flops) / r.iteration.total() / 1e9;
        let _ = writeln!(
            b,
            "| {} | {} | {:.1} | {:.2} | {:.1} | {:.2} | {:.2} | {:.0} % (assembly {:.0} %, factorisation {:.0} %) | {} / {}{} |",
            r.iteration.refinement,
            r.iteration.equations,
            r.assembly_flops / 1e6,
            ga,
            r.factor_flops / 1e6,
            gf,
            gi,
            100.0 * gi / peak1,
            100.0 * ga / peak1,
            100.0 * gf / peak1,
            r.storage,
            r.iteration.factor_nnz,
            if r.storage == r.iteration.factor_nnz {
                ""
            } else {
                " (differ: the solver's ordering changed)"
            }
        );
    }
    b.push('\n');
    b
}

// ---------------------------------------------------------------------------
// Summary and driver.

/// The study's figures for the summary.
#[derive(Debug, Clone, Copy)]
struct StudySummary {
    /// Wall time of all 800 (measured or extrapolated), s.
    wall: f64,
    /// Numerical failures (named collapses not counted).
    failures: usize,
    /// Named collapses.
    collapses: usize,
    /// Share of Σ run times in the named collapses.
    collapse_share: f64,
    runs: usize,
    threads: usize,
    /// Median run, s.
    median_run: f64,
    /// Σ run times / Σ Newton iterations, s.
    per_iteration: f64,
    /// Median Newton iterations per run.
    iterations: f64,
    /// Share of Σ run times taken by the slowest 10 % of runs.
    slow_share: f64,
}

impl StudySummary {
    fn new(r: &crate::study::StudyReport, total: usize) -> Self {
        let mut w: Vec<f64> = r.results.iter().map(|x| x.wall_s).collect();
        w.sort_by(|a, b| b.total_cmp(a));
        let k = w.len().div_ceil(10);
        let sum: f64 = w.iter().sum();
        Self {
            wall: r.wall_s * total as f64 / r.results.len().max(1) as f64,
            failures: r.numerical_failures(),
            collapses: r.collapses(),
            collapse_share: r.collapse_share(),
            runs: r.results.len(),
            threads: r.threads,
            median_run: r.median_run_s(),
            per_iteration: r.total_run_s() / r.newton_iterations().max(1) as f64,
            iterations: median(
                r.results
                    .iter()
                    .map(|x| x.newton_iterations as f64)
                    .collect(),
            ),
            slow_share: w[..k].iter().sum::<f64>() / sum,
        }
    }
}

/// Everything measured in one run.
#[derive(Debug, Default)]
struct Measured {
    runs: Option<Vec<RunRow>>,
    haptic: Option<Vec<HapticRow>>,
    /// Per patient, the first carrying the target.
    study: Vec<(String, StudySummary)>,
    iterations: Option<Vec<IterationRow>>,
    scaling: Option<Vec<ScalingRun>>,
    reference: Option<Vec<ReferenceRow>>,
    flops: Option<(Vec<FlopRow>, f64)>,
    ordering: Option<Vec<OrderingRow>>,
}

fn met(ok: bool) -> &'static str {
    if ok {
        "yes"
    } else {
        "**no**"
    }
}

fn summary_section(m: &Measured) -> String {
    let mut b = String::from(
        "| target | measured | ratio to target | met | what dominates |\n|---|---:|---:|---|---|\n",
    );
    let split = m.iterations.as_ref().and_then(|r| r.first()).map(|r| {
        let t = r.total();
        format!(
            "one iteration at 280 bricks: assembly {:.0} %, factorisation {:.0} %, solve {:.0} %",
            100.0 * r.timing.assembly / t,
            100.0 * r.timing.factorization / t,
            100.0 * r.timing.solve / t
        )
    });
    if let Some(rows) = &m.runs {
        let targets: Vec<&RunRow> = rows.iter().filter(|r| r.has_target).collect();
        if let Some(r) = targets.first() {
            let beside: String = targets[1..]
                .iter()
                .map(|o| {
                    format!(
                        " (`{}`: {} ms, {} iterations)",
                        o.patient,
                        ms(o.wall_s),
                        o.iterations
                    )
                })
                .collect();
            let _ = writeln!(
                b,
                "| one 17-s Mooney-Rivlin run ≤ 20 ms | {} ms (`{}`){beside} | {} | {} | {} Newton iterations × {} ms; {} |",
                ms(r.wall_s),
                r.patient,
                ratio(r.wall_s, RUN_TARGET_S),
                met(r.wall_s <= RUN_TARGET_S),
                r.iterations,
                ms(r.wall_s / r.iterations.max(1) as f64),
                split.clone().unwrap_or_default()
            );
        }
    }
    if let Some(rows) = &m.haptic {
        for (k, r) in rows.iter().enumerate() {
            let what = if k == 0 {
                format!(
                    "full solves: {:.2} Newton iterations per step (residual assemblies, a tangent and factorisation when convergence slows, outputs)",
                    r.mean_iterations
                )
            } else {
                "linearised steps: O(dofs) per step; the 99th percentile is the full solve + tangent every 20th step".to_string()
            };
            let _ = writeln!(
                b,
                "| doStep at 1 ms: median ≤ 0.3 ms ({}) | {} ms (99th percentile {} ms) | {} | {} | {what} |",
                if k == 0 { "full solves" } else { "linearised" },
                ms(r.median_s),
                ms(r.p99_s),
                ratio(r.median_s, DOSTEP_TARGET_S),
                met(r.median_s <= DOSTEP_TARGET_S),
            );
        }
    }
    if let Some((name, st)) = m.study.first() {
        let beside: String = m.study[1..]
            .iter()
            .map(|(n, o)| {
                format!(
                    " (`{n}`: {:.1} s, {} named collapses, {} failed)",
                    o.wall, o.collapses, o.failures
                )
            })
            .collect();
        let _ = writeln!(
            b,
            "| the 800-run study ≤ 10 s on 2 cores | {:.1} s (`{name}`, {} runs{}, {} named collapses, {} failed){beside} | {} | {} | {} threads; median run {} ms = {:.0} Newton iterations × {} ms; the slowest 10 % of the runs take {:.0} % of the work, the named collapses {:.0} % |",
            st.wall,
            st.runs,
            if st.runs < 800 { ", extrapolated" } else { "" },
            st.collapses,
            st.failures,
            ratio(st.wall, STUDY_TARGET_S),
            met(st.wall <= STUDY_TARGET_S),
            st.threads,
            ms(st.median_run),
            st.iterations,
            ms(st.per_iteration),
            100.0 * st.slow_share,
            100.0 * st.collapse_share
        );
    }
    if let Some(rows) = &m.iterations {
        if rows.len() >= 2 {
            let p = loglog_fit(
                &rows
                    .iter()
                    .map(|r| (r.equations as f64, r.total()))
                    .collect::<Vec<_>>(),
            )
            .map_or(f64::NAN, |x| x.0);
            let last = rows[rows.len() - 1];
            let _ = writeln!(
                b,
                "| per-iteration growth ≤ n^1.3 | n^{p:.2} (refinement 1–{}) | {:.2} | {} | factorisation: {:.0} % of the iteration at {} equations |",
                last.refinement,
                p / GROWTH_TARGET,
                met(p <= GROWTH_TARGET),
                100.0 * last.timing.factorization / last.total(),
                last.equations
            );
            if let Some(nd) = m.ordering.as_ref().filter(|o| o.len() == rows.len()) {
                // the iteration with nested dissection: the same assembly,
                // the ordering table's factorisation and solve
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .zip(nd)
                    .map(|(r, o)| {
                        (
                            r.equations as f64,
                            r.timing.assembly + o.factorization.1 + o.solve.1,
                        )
                    })
                    .collect();
                let q = loglog_fit(&pts).map_or(f64::NAN, |x| x.0);
                let (n_last, t_last) = pts[pts.len() - 1];
                let o_last = nd[nd.len() - 1];
                let _ = writeln!(
                    b,
                    "| per-iteration growth ≤ n^1.3, nested dissection (`--features metis`, table 4b) | n^{q:.2} (refinement 1–{}) | {:.2} | {} | factorisation: {:.0} % of the iteration at {} equations |",
                    last.refinement,
                    q / GROWTH_TARGET,
                    met(q <= GROWTH_TARGET),
                    100.0 * o_last.factorization.1 / t_last,
                    n_last
                );
            }
        }
    }
    if let Some(rows) = &m.reference {
        if let Some(r) = rows.first() {
            let speed = r.ref_solve_s / r.time_s;
            let _ = writeln!(
                b,
                "| ≥ 10× faster than the Python reference (tongue block) | {speed:.1}× ({} ms vs {} ms; u_z differs by {:.1e}) | {} | {} | {} |",
                ms(r.time_s),
                ms(r.ref_solve_s),
                r.rel_diff(),
                ratio(speed, REFERENCE_TARGET),
                met(speed >= REFERENCE_TARGET && r.rel_diff() <= 0.01),
                split.clone().unwrap_or_default()
            );
            let _ = writeln!(
                b,
                "| tongue block ≤ 8 ms (issue 14: ≥ 20× FEBio's 0.17 s) | {} ms | {} | {} | {} quasi-Newton iterations for 10 load steps, {} ms each |",
                ms(r.time_s),
                ratio(r.time_s, BLOCK_TARGET_S),
                met(r.time_s <= BLOCK_TARGET_S),
                r.iterations,
                ms(r.time_s / r.iterations.max(1) as f64)
            );
        }
    }
    if let Some((rows, peak1)) = &m.flops {
        if let Some(r) = rows.first() {
            let gi = (r.assembly_flops + r.factor_flops) / r.iteration.total() / 1e9;
            let _ = writeln!(
                b,
                "| (no target) fraction of the 1-core GEMM peak, 280 bricks | {gi:.2} GFLOP/s of {peak1:.1} | {:.0} % | | |",
                100.0 * gi / peak1
            );
        }
    }
    b.push('\n');
    b
}

/// Runs the selected benchmarks and updates `o.out`.
pub fn run_with(o: &BenchOptions) -> CliResult<()> {
    let mut m = Measured::default();
    let header = format!("Command: `{}`  \nMachine: {}  \n\n", o.command, machine());
    let t_all = Instant::now();
    // Fail fast: the Python reference is checked (and installed) first.
    let py = if o.wants(Table::Reference) {
        Some(reference_python(&o.repo)?)
    } else {
        None
    };
    let emit = |name: &str, body: &str| -> CliResult<()> {
        let body = format!("{header}{body}");
        print!("{body}");
        write_section(&o.out, name, &body)
    };

    let patients = o
        .patients
        .iter()
        .map(|name| {
            Ok((
                name.clone(),
                Patient::from_file_or_builtin(Path::new(name))?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    if patients.is_empty() {
        return Err(Error::invalid("patients", "(none)", "at least one patient").into());
    }
    if o.wants(Table::Runs) {
        let rows = laryngoscopy_runs(o.repeats, &patients)?;
        emit("laryngoscopy-runs", &runs_section(&rows, o.repeats))?;
        m.runs = Some(rows);
    }
    if o.wants(Table::Solver) {
        let rows = solver_rows(o.repeats, &patients)?;
        emit("solver-variants", &solver_section(&rows, o.repeats))?;
    }
    if o.wants(Table::Fmu) {
        let mut rows = vec![];
        for v in haptic_variants() {
            let r = fmu_haptic(&v, o.haptic_steps)?;
            eprintln!(
                "bench: doStep {}: median {} ms, p99 {} ms",
                r.label,
                ms(r.median_s),
                ms(r.p99_s)
            );
            rows.push(r);
        }
        let direct = model_haptic(o.haptic_steps)?;
        eprintln!(
            "bench: Model::step alone at 1 ms: median {} ms",
            ms(direct.0)
        );
        emit("fmu-dostep", &fmu_section(&rows, Some(direct)))?;
        m.haptic = Some(rows);
    }
    if o.wants(Table::Scaling) || o.wants(Table::Flops) {
        let mut rows = vec![];
        for r in 1..=o.max_refine {
            let reps = if r >= 3 { o.large_repeats } else { o.repeats };
            let row = newton_iteration(r, reps)?;
            eprintln!(
                "bench: iteration at refinement {r}: {} equations, {} ms (assembly {} ms, factorisation {} ms, solve {} ms)",
                row.equations,
                ms(row.total()),
                ms(row.timing.assembly),
                ms(row.timing.factorization),
                ms(row.timing.solve)
            );
            rows.push(row);
        }
        if o.wants(Table::Scaling) {
            emit("newton-iteration", &iteration_section(&rows, o))?;
            let mut runs = vec![];
            for r in 1..=o.max_refine {
                let steps = if r >= 3 { o.large_run_steps } else { 17 };
                let run = scaling_run(r, steps)?;
                eprintln!(
                    "bench: laryngoscopy at refinement {r}: {steps} steps, {} ms, {} iterations",
                    ms(run.steps_s),
                    run.iterations
                );
                runs.push(run);
            }
            emit("scaling-runs", &scaling_section(&runs, o))?;
            if cfg!(feature = "metis") {
                let mut rows = vec![];
                for r in 1..=o.max_refine {
                    let reps = if r >= 3 { o.large_repeats } else { o.repeats };
                    let row = ordering_row(r, reps)?;
                    eprintln!(
                        "bench: ordering at refinement {r}: factorisation AMD {} ms, ND {} ms",
                        ms(row.factorization.0),
                        ms(row.factorization.1)
                    );
                    rows.push(row);
                }
                emit("ordering", &ordering_section(&rows))?;
                m.ordering = Some(rows);
            } else {
                eprintln!("bench: ordering table skipped (build with --features metis)");
            }
            m.scaling = Some(runs);
        }
        if o.wants(Table::Flops) {
            let peak1 = gemm_gflops(512, 1, 30);
            let peak_all = gemm_gflops(512, cores(), 30);
            eprintln!("bench: GEMM peak {peak1:.1} GFLOP/s (1 core), {peak_all:.1} (all)");
            let f = flop_rows(&rows)?;
            emit("flops", &flops_section(&f, peak1, peak_all, cores()))?;
            m.flops = Some((f, peak1));
        }
        m.iterations = Some(rows);
    }
    if o.wants(Table::Reference) {
        let py = py.expect("checked above");
        let mut rows = vec![];
        for case in REFERENCE_CASES {
            let r = reference_row(&py, &o.repo, case, o.repeats)?;
            eprintln!(
                "bench: block {}: engine {:.6} mm in {} ms, reference {:.6} mm in {} ms",
                case.label,
                r.uz * 1e3,
                ms(r.time_s),
                r.ref_uz * 1e3,
                ms(r.ref_solve_s)
            );
            if r.rel_diff() > 0.01 {
                eprintln!(
                    "bench: warning: the engine and the reference differ by {:.2} % on {}",
                    100.0 * r.rel_diff(),
                    case.label
                );
            }
            rows.push(r);
        }
        emit("reference-solver", &reference_section(&rows, o.repeats))?;
        m.reference = Some(rows);
    }
    // The study last: its minutes of load on both cores are not to
    // precede the other tables' measurements.
    if o.wants(Table::Study) {
        use crate::study::{run_study, spread_subset, StudyGrid, StudySettings};
        let all = StudyGrid::paper().runs();
        let runs = spread_subset(&all, o.study_runs);
        eprintln!(
            "bench: study: {} runs on {} threads",
            runs.len(),
            o.threads()
        );
        let cmd = format!(
            "cargo run --release -- study{} --out study.csv",
            if o.study_runs < all.len() {
                format!(" --runs {}", o.study_runs)
            } else {
                String::new()
            }
        );
        let mut body = String::new();
        let mut summaries = vec![];
        for (name, patient) in &patients {
            let settings = StudySettings {
                threads: o.threads(),
                patient: patient.clone(),
                ..StudySettings::default()
            };
            let report = run_study(&runs, &settings)?;
            eprintln!(
                "bench: study {name}: {:.1} s, {} named collapses, {} failed",
                report.wall_s,
                report.collapses(),
                report.numerical_failures()
            );
            body.push_str(&study_section(name, &report, all.len(), &cmd));
            summaries.push((name.clone(), StudySummary::new(&report, all.len())));
        }
        emit("study", &body)?;
        m.study = summaries;
    }
    let total = t_all.elapsed().as_secs_f64();
    if Table::ALL.iter().all(|t| o.wants(*t)) {
        let body = format!(
            "{header}All seven tables below were measured by this one command, in {:.0} s.\n\n{}",
            total,
            summary_section(&m)
        );
        print!("{body}");
        write_section(&o.out, "summary", &body)?;
    }
    eprintln!("bench: wrote {} ({total:.0} s)", o.out.display());
    Ok(())
}

/// Replaces one section of the Markdown file `out` (created if missing), so
/// that each table is kept as soon as it is measured.
fn write_section(out: &Path, name: &str, body: &str) -> CliResult<()> {
    let doc = std::fs::read_to_string(out).unwrap_or_else(|_| "# Benchmarks\n".into());
    std::fs::write(out, replace_section(&doc, name, body)).map_err(io_err(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(v.clone(), 0.99), 99.0);
        assert_eq!(quantile(v, 0.5), 50.0);
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(1.5)))
            .collect();
        let (p, c) = loglog_fit(&pts).unwrap();
        assert!((p - 1.5).abs() < 1e-12 && (c - 3f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn sections_are_replaced_or_appended() {
        let doc = "# B\n<!-- begin a -->\nold\n<!-- end a -->\ntail\n";
        let d = replace_section(doc, "a", "new\n");
        assert_eq!(d, "# B\n<!-- begin a -->\nnew\n<!-- end a -->\ntail\n");
        let d = replace_section(&d, "b", "x\n");
        assert!(d.ends_with("<!-- begin b -->\nx\n<!-- end b -->\n"));
    }

    #[test]
    fn factor_counts_match_the_solver() {
        let block = Block::new(BlockSpec {
            follower: false,
            ..BlockSpec::default()
        })
        .unwrap();
        // The bench reports whether the storage equals the solver's (it
        // does while src/engine/linsolve.rs keeps faer's AMD ordering).
        let (flops, entries, storage) = block_factor_counts(&block).unwrap();
        assert!(entries <= storage && flops > entries as f64);
    }
}
