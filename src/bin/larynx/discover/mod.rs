//! `larynx discover`: finds where the model and measured trials disagree,
//! names the missing effect from a library of candidates, adds it and shows
//! the gap shrink; `larynx synth` makes trials with hidden effects to prove
//! it on.
//!
//! # The workflow
//! 1. Calibrate the base model (a material, its stiffness) to every fitted
//!    trial and clinical observation ([`fit`]: weighted bounded least
//!    squares, Levenberg-Marquardt, forward-difference Jacobians with every
//!    run in parallel).
//! 2. Locate the disagreement ([`diagnostics`]): residuals by trial, phase,
//!    force and time, Ljung-Box whiteness, the reduced χ² with the given
//!    noise (or the noise estimated from second differences).
//! 3. Refit with each candidate of [`effects::LIBRARY`] added and score it
//!    ([`decide::score`]: Δχ², ΔBIC, the interval of its parameter, the
//!    held-out error, its correlation with the base parameters); the
//!    identifiability of every candidate pair under the data's protocol and
//!    each candidate's detection threshold ([`identifiability`]).
//! 4. Name an effect only on strong evidence ([`decide::decide`]), add it,
//!    repeat until nothing passes.
//! 5. Report ([`report`]): `report.md`, `summary.json`, `start_values.json`
//!    (FMU start values of the final model), PNG overlays and residuals.
//!
//! It uses the library's [`laryngoscopy::model::Model`] in-process, the same
//! model the FMU wraps, so the final parameter set runs in any FMI tool.

pub mod decide;
pub mod diagnostics;
pub mod effects;
pub mod fit;
pub mod report;
pub mod simulate;
pub mod synth;
pub mod trial;

use crate::cli::MaterialArg;
use crate::error::{CliError, CliResult};
use crate::ranges::{int, real, End::Closed, End::Open};
use decide::{decide, score, Identifiability, Score, Verdict};
use effects::{Effect, ParamSpec, LIBRARY, STIFFNESS};
use fit::{fit, Data, FitResult, PreparedObservation, PreparedTrial};
use laryngoscopy::error::Error;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::{MaterialKind, ModelParameters};
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};
use std::time::Instant;
use trial::DataSet;

/// Arguments of `larynx discover`.
#[derive(Debug, clap::Args)]
pub struct DiscoverArgs {
    /// The base model's material (its stiffness is always fitted).
    #[arg(long, value_enum, default_value_t = MaterialArg::Linear)]
    pub base: MaterialArg,
    /// Folder of trials (<stem>.csv + <stem>.json) and observations.json.
    #[arg(long)]
    pub data: PathBuf,
    /// Output folder: report.md, summary.json, start_values.json, *.png
    /// (written only when the workflow has finished).
    #[arg(long)]
    pub out: PathBuf,
    /// Patient file or built-in name for trials whose sidecar names none.
    #[arg(long, default_value = "default")]
    pub patient: PathBuf,
    /// Candidate effects to try (comma separated; default: the whole library).
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// Mesh refinement of the fitted model.
    #[arg(long, default_value_t = 1, value_parser = int(1..=6))]
    pub refine: usize,
    /// Longest model step, s (a longer sample interval is split).
    #[arg(long, default_value_t = 0.5, value_parser = real(Closed(0.01), Closed(10.0)))]
    pub max_dt: f64,
    /// Starting stiffness, Pa (SI; 1e5 Pa = 1e6 dyn/cm²).
    #[arg(long, default_value_t = 3.0e5, value_parser = real(Open(0.0), Closed(1e8)))]
    pub start_stiffness: f64,
    /// At most this many effects are named.
    #[arg(long, default_value_t = 3, value_parser = int(1..=5))]
    pub max_effects: usize,
    /// Do not draw the PNG figures.
    #[arg(long)]
    pub no_figures: bool,
}

/// One iteration of the workflow.
#[derive(Debug, Clone)]
pub struct Iteration {
    /// The model before (the current fit).
    pub before: FitResult,
    /// Every candidate's refit and score.
    pub candidates: Vec<(Effect, FitResult, Score)>,
    /// Identifiability of the candidate pairs at `before`.
    pub identifiability: Option<Identifiability>,
    /// The verdict.
    pub verdict: Verdict,
}

/// The whole result.
#[derive(Debug, Clone)]
pub struct Discovery {
    /// The base model's material.
    pub material: MaterialKind,
    /// The data.
    pub data: Data,
    /// The iterations, in order.
    pub iterations: Vec<Iteration>,
    /// The final fit.
    pub last: FitResult,
    /// The first (base) fit.
    pub base: FitResult,
    /// Wall time, s.
    pub seconds: f64,
}

impl Discovery {
    /// The named effects in order, with the fit after each.
    pub fn named(&self) -> Vec<(&Iteration, &Effect, &FitResult)> {
        self.iterations
            .iter()
            .filter_map(|it| match it.verdict {
                Verdict::Named { effect } => it
                    .candidates
                    .iter()
                    .find(|(e, _, _)| e.name == effect)
                    .map(|(e, f, _)| (it, e, f)),
                _ => None,
            })
            .collect()
    }

    /// The final verdict (of the last iteration; "named" if the limit
    /// stopped it after naming).
    pub fn final_verdict(&self) -> Option<&Verdict> {
        self.iterations.last().map(|it| &it.verdict)
    }
}

/// Reads and prepares the data: patients, and the σ of every observed column.
pub fn prepare(ds: DataSet, default_patient: &Path, max_dt: f64) -> CliResult<Data> {
    let load = |p: Option<PathBuf>| -> CliResult<Patient> {
        Ok(Patient::from_file_or_builtin(
            p.as_deref().unwrap_or(default_patient),
        )?)
    };
    let mut trials = vec![];
    for t in ds.trials {
        let patient = load(DataSet::patient_path(&t))?;
        let mut sigma = vec![];
        for (&o, col) in &t.observed {
            let (s, given) = match t.given_noise(o) {
                Some(s) => (s, true),
                None => {
                    let v: Vec<f64> = col.iter().flatten().copied().collect();
                    let s = diagnostics::estimate_noise(&v).ok_or_else(|| CliError::Data {
                        file: t.path.clone(),
                        row: None,
                        column: Some(o.name().into()),
                        reason: "fewer than 5 samples: give its noise in the sidecar".into(),
                    })?;
                    let range = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                        - v.iter().cloned().fold(f64::INFINITY, f64::min);
                    (s.max(1e-6 * range).max(1e-12), false)
                }
            };
            sigma.push((o, s, given));
        }
        trials.push(PreparedTrial {
            trial: t,
            patient,
            sigma,
        });
    }
    let observations = ds
        .observations
        .into_iter()
        .map(|obs| {
            let patient = load(obs.patient_file.as_ref().map(PathBuf::from))?;
            Ok(PreparedObservation { obs, patient })
        })
        .collect::<CliResult<Vec<_>>>()?;
    Ok(Data {
        trials,
        observations,
        max_dt,
    })
}

/// Secant sensitivities of every candidate (switched on at its typical size)
/// and of the base parameters at the current fit: their correlation matrix
/// and the detection threshold of each candidate.
pub fn identifiability(
    data: &Data,
    current: &FitResult,
    candidates: &[Effect],
) -> laryngoscopy::error::Result<Identifiability> {
    let work = fit::Work::default();
    let base_steps: Vec<f64> = current
        .specs
        .iter()
        .zip(&current.values)
        .map(|(s, &v)| 1e-3 * v.abs().max(s.typical))
        .collect();
    let base_jac = fit::physical_jacobian(
        data,
        &current.params,
        &current.specs,
        &current.values,
        &current.evaluation,
        &base_steps,
        &work,
    )?;
    let r0 = DVector::from_vec(current.evaluation.fitted_vector(data));
    let cols: Vec<laryngoscopy::error::Result<DVector<f64>>> = {
        use rayon::prelude::*;
        candidates
            .par_iter()
            .map(|e| {
                let mut p = current.params.clone();
                let sw = e.switch();
                for s in &e.params[1..] {
                    s.apply(&mut p, s.start)?;
                }
                sw.apply(&mut p, sw.typical)?;
                let r = DVector::from_vec(
                    data.evaluate_in(&p, fit::Scope::Fitted, Some(&work))
                        .fitted_vector(data),
                );
                Ok((r - &r0) / sw.typical)
            })
            .collect()
    };
    let nb = base_jac.ncols();
    let mut jac = DMatrix::zeros(r0.len(), nb + candidates.len());
    for j in 0..nb {
        jac.set_column(j, &base_jac.column(j));
    }
    let mut thresholds = vec![];
    let mut screening = vec![];
    // the projector out of the base columns (the base refits)
    let bt = base_jac.transpose();
    let gram = (&bt * &base_jac).try_inverse();
    let project = |v: &DVector<f64>| match &gram {
        Some(g) => v - &base_jac * (g * (&bt * v)),
        None => v.clone(),
    };
    let r_perp = project(&r0);
    let n = data.fitted_count() as f64;
    for (k, c) in cols.into_iter().enumerate() {
        let c = c?;
        let perp = project(&c);
        let e = &candidates[k];
        let penalty = e.params.len() as f64 * n.ln();
        let norm2 = perp.norm_squared();
        thresholds.push((
            e.name,
            if norm2 > 0.0 {
                ((decide::MIN_DELTA_BIC + penalty) / norm2).sqrt()
            } else {
                f64::INFINITY
            },
            e.switch().unit,
        ));
        let dot = perp.dot(&r_perp);
        let mut step = if norm2 > 0.0 { -dot / norm2 } else { 0.0 };
        let sw = e.switch();
        let null = sw.null.unwrap_or(0.0);
        if (null <= sw.bounds.0 && step < 0.0) || (null >= sw.bounds.1 && step > 0.0) {
            step = 0.0;
        }
        let dchi2 = if norm2 > 0.0 {
            step * step * norm2
        } else {
            0.0
        };
        screening.push(decide::Screen {
            effect: e.name,
            step,
            delta_chi2: dchi2,
            delta_bic: dchi2 - penalty,
            refit: false,
        });
        jac.set_column(nb + k, &c);
    }
    let mut order: Vec<usize> = (0..screening.len()).collect();
    order.sort_by(|&a, &b| screening[b].delta_bic.total_cmp(&screening[a].delta_bic));
    for &k in order.iter().take(decide::MAX_REFITS) {
        if screening[k].delta_bic >= 0.0 {
            screening[k].refit = true;
        }
    }
    let (_, correlation) = fit::covariance_of(&jac, 1.0);
    let mut names: Vec<&'static str> = current.specs.iter().map(|s| s.name).collect();
    names.extend(candidates.iter().map(|e| e.name));
    Ok(Identifiability {
        names,
        correlation,
        thresholds,
        screening,
        work: work.count(),
    })
}

/// Runs the workflow on prepared data. `progress` gets a line per fit.
pub fn discover(
    data: Data,
    material: MaterialKind,
    refine: usize,
    start_stiffness: f64,
    library: &[Effect],
    max_effects: usize,
    progress: &mut dyn FnMut(&str),
) -> CliResult<Discovery> {
    let t0 = Instant::now();
    let base_params = ModelParameters {
        material,
        mesh_refinement: refine,
        ..ModelParameters::default()
    };
    let mut specs: Vec<ParamSpec> = vec![STIFFNESS];
    let base = fit(&data, &base_params, &specs, &[start_stiffness], None)?;
    progress(&format!(
        "base fit ({}): stiffness {:.4e} Pa, reduced chi2 {:.3}, {:.1} s ({})",
        report::material_name(material),
        base.values[0],
        base.reduced_chi2(),
        base.seconds,
        base.work_words()
    ));
    let mut current = base.clone();
    let mut remaining: Vec<Effect> = library.to_vec();
    let mut iterations = vec![];
    loop {
        let t_score = Instant::now();
        let ident = identifiability(&data, &current, &remaining)?;
        progress(&format!(
            "  score test: {:.1} s ({})",
            t_score.elapsed().as_secs_f64(),
            ident.work.words()
        ));
        for sc in &ident.screening {
            progress(&format!(
                "  score test {:<15} linearised dBIC {:>10.1}  {}",
                sc.effect,
                sc.delta_bic,
                if sc.refit { "refit" } else { "screened out" }
            ));
        }
        // the refits in the score test's order (most promising first), so
        // that a later one can be stopped once it cannot change the verdict
        let mut order: Vec<&decide::Screen> = ident.screening.iter().filter(|s| s.refit).collect();
        order.sort_by(|a, b| b.delta_bic.total_cmp(&a.delta_bic));
        let mut candidates: Vec<(Effect, FitResult, Score)> = vec![];
        for screen in order {
            let Some(e) = remaining.iter().find(|e| e.name == screen.effect) else {
                continue;
            };
            let mut s = specs.clone();
            let mut start = current.values.clone();
            // the switch starts at the score test's linearised step when
            // it lies inside the bounds (fewer iterations), else at its start
            let step = screen.step;
            for (k, p) in e.params.iter().enumerate() {
                s.push(*p);
                let from_step = p.null.unwrap_or(0.0) + step;
                let inside = from_step > p.bounds.0 && from_step < p.bounds.1 && step != 0.0;
                start.push(if k == 0 && inside { from_step } else { p.start });
            }
            let target = decide::target_chi2(&current, e, s.len(), &candidates, Some(&ident));
            let f = fit(&data, &base_params, &s, &start, Some(target))?;
            let sc = score(e, &current, &f);
            progress(&format!(
                "  candidate {:<15} dBIC {:>10.1}  {} = {:.4e} [{:.3e}, {:.3e}]  reduced chi2 {:.3}  {}  ({:.1} s, {:.1} s of it covariance and held-out runs; {}){}",
                e.name,
                sc.delta_bic,
                e.switch().name,
                sc.switch.0,
                sc.switch.1 .0,
                sc.switch.1 .1,
                sc.reduced_chi2,
                if sc.passes { "passes" } else { "-" },
                f.seconds,
                f.seconds_final,
                f.work_words(),
                f.stopped.as_ref().map(|w| format!("; {w}")).unwrap_or_default()
            ));
            candidates.push((*e, f, sc));
        }
        let scores: Vec<Score> = candidates.iter().map(|c| c.2.clone()).collect();
        let verdict = decide(&scores, library, current.reduced_chi2(), Some(&ident));
        progress(&format!(
            "iteration {}: {}",
            iterations.len() + 1,
            verdict.words()
        ));
        let named = match &verdict {
            Verdict::Named { effect } => candidates.iter().find(|c| c.0.name == *effect).cloned(),
            _ => None,
        };
        iterations.push(Iteration {
            before: current.clone(),
            candidates,
            identifiability: Some(ident),
            verdict,
        });
        match named {
            Some((e, f, _)) => {
                specs.extend_from_slice(e.params);
                current = f;
                remaining.retain(|r| r.name != e.name);
                let named_count = iterations
                    .iter()
                    .filter(|i| matches!(i.verdict, Verdict::Named { .. }))
                    .count();
                if remaining.is_empty() || named_count >= max_effects {
                    break;
                }
            }
            None => break,
        }
    }
    Ok(Discovery {
        material,
        data,
        iterations,
        last: current,
        base,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// `larynx discover`.
pub fn run(a: &DiscoverArgs) -> CliResult<()> {
    let material = crate::cli::material_kind(a.base);
    if material == MaterialKind::Viscoelastic {
        return Err(Error::invalid(
            "--base",
            "visco",
            "an elastic base (linear, mooney-rivlin, st-venant-kirchhoff): relaxation is a \
             candidate effect",
        )
        .into());
    }
    let library: Vec<Effect> = if a.effects.is_empty() {
        LIBRARY.to_vec()
    } else {
        a.effects
            .iter()
            .map(|n| {
                effects::by_name(n).ok_or_else(|| {
                    Error::invalid(
                        "--effects",
                        n,
                        format!(
                            "names of the library: {}",
                            LIBRARY.map(|e| e.name).join(", ")
                        ),
                    )
                    .into()
                })
            })
            .collect::<CliResult<_>>()?
    };
    let ds = DataSet::read(&a.data)?;
    let data = prepare(ds, &a.patient, a.max_dt)?;
    eprintln!(
        "discover: {} trials ({} samples fitted), {} observations, base {}, {} candidates",
        data.trials.len(),
        data.fitted_count() - data.observations.len(),
        data.observations.len(),
        report::material_name(material),
        library.len()
    );
    let d = discover(
        data,
        material,
        a.refine,
        a.start_stiffness,
        &library,
        a.max_effects,
        &mut |line| eprintln!("{line}"),
    )?;
    report::write(&d, &a.out, !a.no_figures)?;
    let words = match d.final_verdict() {
        Some(Verdict::Named { .. }) | None => {
            let names: Vec<&str> = d.named().iter().map(|n| n.1.name).collect();
            format!("named: {}", names.join(", "))
        }
        Some(v) => {
            let names: Vec<&str> = d.named().iter().map(|n| n.1.name).collect();
            if names.is_empty() {
                v.words()
            } else {
                format!("named: {}; then {}", names.join(", "), v.words())
            }
        }
    };
    println!("verdict: {words}");
    Ok(())
}
