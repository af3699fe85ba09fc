//! The report of `larynx discover`: `report.md` (per iteration the gap
//! before and after, the candidates' scores, the named effect with its
//! parameters and intervals, the identifiability of the candidate pairs and
//! the detection thresholds), `summary.json` (for scripts),
//! `start_values.json` (the final model as FMU start values, for
//! `fmpy.simulate_fmu(..., start_values=...)`), and PNG overlays and
//! residuals (`iteration-K.png`). Everything is computed before anything is
//! written, and written into a temporary folder that replaces `--out`'s
//! files only at the end.

use super::decide::Verdict;
use super::diagnostics::{self, phases, PHASES};
use super::fit::{Data, FitResult};
use super::trial::Role;
use super::Discovery;
use crate::error::{io_err, CliResult};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The material's name (as `--base` spells it).
pub fn material_name(m: laryngoscopy::model::MaterialKind) -> String {
    serde_json::to_value(m)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// RMS of the (normalised) residuals per trial and observed column, in the
/// column's display unit (not normalised): `{trial: {column: rms}}`.
pub fn gap(data: &Data, f: &FitResult) -> BTreeMap<String, BTreeMap<String, f64>> {
    let mut m = BTreeMap::new();
    for (t, res) in data.trials.iter().zip(&f.evaluation.trial_residuals) {
        let mut cols = BTreeMap::new();
        for (&(o, s, _), r) in t.sigma.iter().zip(res) {
            let (k, _) = o.display();
            let v: Vec<f64> = r.iter().flatten().map(|x| x * s * k).collect();
            cols.insert(o.name().to_string(), diagnostics::summarize(&v).rms);
        }
        m.insert(t.trial.name.clone(), cols);
    }
    for (o, (r, _)) in data
        .observations
        .iter()
        .zip(&f.evaluation.observation_residuals)
    {
        let mut cols = BTreeMap::new();
        cols.insert("view".to_string(), (r * o.obs.sigma * 100.0).abs());
        m.insert(format!("observation {}", o.obs.name), cols);
    }
    m
}

fn gap_json(data: &Data, f: &FitResult) -> Value {
    json!({
        "reduced_chi2": f.reduced_chi2(),
        "chi2": f.chi2,
        "n": f.n,
        "bic": f.bic(),
        "holdout_chi2": f.holdout.0,
        "holdout_n": f.holdout.1,
        "rms_display_units": gap(data, f),
    })
}

fn params_json(f: &FitResult, names: &[&str]) -> Value {
    Value::Array(
        f.specs
            .iter()
            .enumerate()
            .filter(|(_, s)| names.contains(&s.name))
            .map(|(i, s)| {
                let (lo, hi) = f.interval(i);
                json!({"name": s.name, "unit": s.unit, "value": f.values[i],
                       "std_error": f.std_errors[i], "interval_95": [lo, hi]})
            })
            .collect(),
    )
}

/// The FMU start values of a fit: material, every fitted parameter.
pub fn start_values(f: &FitResult) -> Value {
    let mut m = serde_json::Map::new();
    m.insert("material".into(), json!(f.params.material.code()));
    m.insert("mesh_refinement".into(), json!(f.params.mesh_refinement));
    for (s, v) in f.specs.iter().zip(&f.values) {
        m.insert(s.name.into(), json!(v));
    }
    Value::Object(m)
}

/// `summary.json`.
pub fn summary(d: &Discovery) -> Value {
    let named: Vec<Value> = d
        .named()
        .iter()
        .map(|(it, e, f)| {
            let sc = it
                .candidates
                .iter()
                .find(|c| c.0.name == e.name)
                .map(|c| &c.2);
            json!({
                "name": e.name,
                "parameters": params_json(f, &e.params.iter().map(|p| p.name).collect::<Vec<_>>()),
                "gap_before": gap_json(&d.data, &it.before),
                "gap_after": gap_json(&d.data, f),
                "delta_chi2": sc.map(|s| s.delta_chi2),
                "delta_bic": sc.map(|s| s.delta_bic),
            })
        })
        .collect();
    let verdict = d.final_verdict();
    let (kind, words) = match verdict {
        Some(v) => (
            serde_json::to_value(v)
                .ok()
                .and_then(|v| v["kind"].as_str().map(str::to_string)),
            v.words(),
        ),
        None => (None, String::new()),
    };
    let iterations: Vec<Value> = d
        .iterations
        .iter()
        .map(|it| {
            json!({
                "before": gap_json(&d.data, &it.before),
                "candidates": it.candidates.iter().map(|c| serde_json::to_value(&c.2).unwrap_or(Value::Null)).collect::<Vec<_>>(),
                "verdict": serde_json::to_value(&it.verdict).unwrap_or(Value::Null),
                "verdict_words": it.verdict.words(),
                "screening": it.identifiability.as_ref().map(|i| serde_json::to_value(&i.screening).unwrap_or(Value::Null)),
                "detection_thresholds": it.identifiability.as_ref().map(|i| i.thresholds.iter().map(|(n, v, u)| json!({"effect": n, "threshold": v, "unit": u})).collect::<Vec<_>>()),
                "confounded_pairs": it.identifiability.as_ref().map(confounded_pairs),
            })
        })
        .collect();
    json!({
        "base": {"material": material_name(d.material), "fit": params_json(&d.base, &["stiffness"]), "gap": gap_json(&d.data, &d.base)},
        "named_effects": named,
        "verdict": words,
        "verdict_kind": kind,
        "final_verdict": verdict.map(|v| serde_json::to_value(v).unwrap_or(Value::Null)),
        "iterations": iterations,
        "final": {"gap": gap_json(&d.data, &d.last), "start_values": start_values(&d.last)},
        "seconds": d.seconds,
        "model_evaluations": d.iterations.iter().map(|it| it.candidates.iter().map(|c| c.2.evaluations).sum::<usize>()).sum::<usize>() + d.base.evaluations,
    })
}

/// Candidate pairs with |ρ| > the confounding limit.
fn confounded_pairs(i: &super::decide::Identifiability) -> Vec<Value> {
    let mut v = vec![];
    for a in 0..i.names.len() {
        for b in a + 1..i.names.len() {
            let r = i.correlation[(a, b)];
            if !(r.abs() <= super::decide::MAX_CORRELATION) {
                v.push(json!({"a": i.names[a], "b": i.names[b], "correlation": if r.is_nan() { Value::Null } else { json!(r) }}));
            }
        }
    }
    v
}

fn g(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-2 {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// `report.md`.
pub fn markdown(d: &Discovery) -> String {
    let mut s = String::new();
    let data = &d.data;
    let _ = writeln!(s, "# Discrepancy workflow report\n");
    let _ = writeln!(
        s,
        "Base model: **{}**, stiffness fitted. Data: {} trials ({} held out), {} clinical observations, {} fitted residuals. Wall time {:.1} s.\n",
        material_name(d.material),
        data.trials.len(),
        data.trials.iter().filter(|t| t.trial.sidecar.role == Role::Holdout).count(),
        data.observations.len(),
        data.fitted_count(),
        d.seconds
    );
    let names: Vec<&str> = d.named().iter().map(|n| n.1.name).collect();
    let _ = writeln!(
        s,
        "**Verdict:** {}{}\n",
        if names.is_empty() {
            String::new()
        } else {
            format!("named {}; ", names.join(", then "))
        },
        d.final_verdict().map(|v| v.words()).unwrap_or_default()
    );
    let _ = writeln!(s, "## Data and noise\n\n| trial | role | samples | column | sigma | given |\n|---|---|---|---|---|---|");
    for t in &data.trials {
        for &(o, sig, given) in &t.sigma {
            let (k, u) = o.display();
            let _ = writeln!(
                s,
                "| {} | {:?} | {} | {} [{}] | {} {u} | {} |",
                t.trial.name,
                t.trial.sidecar.role,
                t.trial.time.len(),
                o.name(),
                o.unit(),
                g(sig * k),
                if given { "yes" } else { "estimated" }
            );
        }
    }
    for (k, it) in d.iterations.iter().enumerate() {
        let _ = writeln!(s, "\n## Iteration {}\n", k + 1);
        let f = &it.before;
        let _ = writeln!(s, "Current model: {} ; reduced chi2 {:.3} (n = {}), BIC {:.1}, held-out chi2 {} (n = {}).\n",
            f.specs.iter().zip(&f.values).map(|(p, v)| format!("{} = {} {}", p.name, g(*v), p.unit)).collect::<Vec<_>>().join(", "),
            f.reduced_chi2(), f.n, f.bic(), g(f.holdout.0), f.holdout.1);
        let _ = writeln!(s, "### Where the model and the data disagree\n");
        let _ = writeln!(
            s,
            "| trial | column | RMS | mean | Ljung-Box p (10 lags) | {} |\n|---|---|---|---|---|{}",
            PHASES.map(|p| format!("RMS {}", p.name())).join(" | "),
            "---|".repeat(PHASES.len())
        );
        for (t, res) in data.trials.iter().zip(&f.evaluation.trial_residuals) {
            let ph = phases(&t.trial.time, &t.trial.force);
            for (&(o, sig, _), r) in t.sigma.iter().zip(res) {
                let (kd, u) = o.display();
                let vals: Vec<f64> = r.iter().flatten().map(|x| x * sig * kd).collect();
                let sm = diagnostics::summarize(&vals);
                let norm: Vec<f64> = r.iter().flatten().copied().collect();
                let lb = diagnostics::ljung_box(&norm, 10)
                    .map(|l| format!("{:.2e}", l.p_value))
                    .unwrap_or("-".into());
                let by_phase: Vec<String> = PHASES
                    .iter()
                    .map(|p| {
                        let v: Vec<f64> = r
                            .iter()
                            .zip(&ph)
                            .filter(|(x, q)| x.is_some() && *q == p)
                            .map(|(x, _)| x.unwrap() * sig * kd)
                            .collect();
                        if v.is_empty() {
                            "-".into()
                        } else {
                            g(diagnostics::summarize(&v).rms)
                        }
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    "| {} | {} ({u}) | {} | {} | {} | {} |",
                    t.trial.name,
                    o.name(),
                    g(sm.rms),
                    g(sm.mean),
                    lb,
                    by_phase.join(" | ")
                );
            }
        }
        for (o, (r, v)) in data
            .observations
            .iter()
            .zip(&f.evaluation.observation_residuals)
        {
            let _ = writeln!(
                s,
                "| observation {} | view (cm) | {} | model {} cm, observed {} cm | - |{}",
                o.obs.name,
                g((r * o.obs.sigma * 100.0).abs()),
                g(v * 100.0),
                g(o.obs.view * 100.0),
                " - |".repeat(PHASES.len())
            );
        }
        let _ = writeln!(s, "\nMean residual (in sigma) against force and against time, five equal bins each (a trend is a missing effect, noise averages out):\n\n| trial | column | against force: bin centre (N) = mean | against time: bin centre (s) = mean |\n|---|---|---|---|");
        for (t, res) in data.trials.iter().zip(&f.evaluation.trial_residuals) {
            for (&(o, _, _), r) in t.sigma.iter().zip(res) {
                let (x_f, x_t, rr): (Vec<f64>, Vec<f64>, Vec<f64>) = r
                    .iter()
                    .enumerate()
                    .filter_map(|(i, x)| x.map(|x| (t.trial.force[i], t.trial.time[i], x)))
                    .fold((vec![], vec![], vec![]), |mut a, (f_, t_, x)| {
                        a.0.push(f_);
                        a.1.push(t_);
                        a.2.push(x);
                        a
                    });
                let fmt = |b: Vec<(f64, diagnostics::Summary)>| {
                    b.iter()
                        .map(|(c, sm)| format!("{c:.1} = {:+.2}", sm.mean))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} |",
                    t.trial.name,
                    o.name(),
                    fmt(diagnostics::binned(&x_f, &rr, 5)),
                    fmt(diagnostics::binned(&x_t, &rr, 5))
                );
            }
        }
        let _ = writeln!(
            s,
            "\nOptimiser: {}; {:.1} s, {}.",
            f.termination,
            f.seconds,
            f.work_words()
        );
        if let Some(id) = &it.identifiability {
            let _ = writeln!(s, "\n### Score test (linearised refit of every candidate at the current fit)\n\n| effect | linearised step of its parameter | linearised dchi2 | linearised dBIC | refitted in full |\n|---|---|---|---|---|");
            for sc in &id.screening {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.1} | {:.1} | {} |",
                    sc.effect,
                    g(sc.step),
                    sc.delta_chi2,
                    sc.delta_bic,
                    if sc.refit { "yes" } else { "no (screened out)" }
                );
            }
        }
        let _ = writeln!(s, "\n### Candidates (full refits, in the score test's order)\n\n| effect | dchi2 | dBIC | share of the excess chi2 | switch value | 95 % interval | excludes null | held-out chi2 before -> after | max abs corr. with base | reduced chi2 after | passes | evaluations | s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (e, _, sc) in &it.candidates {
            let _ = writeln!(s, "| {} | {:.1} | {:.1} | {:.2} | {} {} | [{}, {}] | {} | {} | {:.3} ({}) | {:.3} | {} | {} | {:.1} |",
                e.name, sc.delta_chi2, sc.delta_bic, sc.explained_share, g(sc.switch.0), e.switch().unit, g(sc.switch.1 .0), g(sc.switch.1 .1),
                sc.excludes_null, sc.holdout.map(|(b, a)| format!("{} -> {}", g(b), g(a))).unwrap_or("-".into()),
                sc.base_correlation.0, sc.base_correlation.1, sc.reduced_chi2, if sc.passes { "yes" } else { "no" }, sc.evaluations, sc.seconds);
        }
        let _ = writeln!(s, "\nCost of each fit: Levenberg-Marquardt iterations (Jacobians), evaluations (each runs every fitted trial once; the held-out trials run once, at the end), model runs, and the solver's work summed over the runs (Newton iterations, tangent assemblies, each with a factorisation, residual-only assemblies, increment cuts). A refit is stopped once it cannot change the verdict (module `discover::fit`).\n\n| fit | s | LM iterations | evaluations | runs (failed) | Newton iterations | tangents | residual assemblies | cuts | stopped |\n|---|---|---|---|---|---|---|---|---|---|");
        let row =
            |name: &str, secs: f64, lm: usize, w: &super::fit::WorkCount, stopped: Option<&str>| {
                format!(
                    "| {name} | {secs:.1} | {lm} | {} | {} ({}) | {} | {} | {} | {} | {} |",
                    w.evaluations,
                    w.runs,
                    w.failed_runs,
                    w.newton_iterations,
                    w.tangent_assemblies,
                    w.residual_assemblies,
                    w.cuts,
                    stopped.unwrap_or("no")
                )
            };
        if let Some(id) = &it.identifiability {
            let _ = writeln!(
                s,
                "{}",
                row("score test", f64::NAN, 0, &id.work, None).replace("| NaN |", "| - |")
            );
        }
        for (e, f, _) in &it.candidates {
            let _ = writeln!(
                s,
                "{}",
                row(
                    e.name,
                    f.seconds,
                    f.lm_iterations,
                    &f.work,
                    f.stopped.as_deref()
                )
            );
        }
        if let Some(id) = &it.identifiability {
            let _ = writeln!(s, "\n### Identifiability under this protocol\n\nCorrelations of the parameters' estimates from the Fisher information of secant sensitivities (each effect switched on at its typical size at the current fit); |rho| > {} is confounded.\n", super::decide::MAX_CORRELATION);
            let _ = writeln!(
                s,
                "| | {} |\n|---|{}",
                id.names.join(" | "),
                "---|".repeat(id.names.len())
            );
            for (a, na) in id.names.iter().enumerate() {
                let row: Vec<String> = (0..id.names.len())
                    .map(|b| {
                        let r = id.correlation[(a, b)];
                        if r.is_nan() {
                            "n/a".into()
                        } else {
                            format!("{r:.2}")
                        }
                    })
                    .collect();
                let _ = writeln!(s, "| {na} | {} |", row.join(" | "));
            }
            let _ = writeln!(s, "\nDetection thresholds (the effect size at which the expected, linearised, dBIC reaches {}):\n", super::decide::MIN_DELTA_BIC);
            for (n, v, u) in &id.thresholds {
                let _ = writeln!(
                    s,
                    "- {n}: {} {u}",
                    if v.is_finite() {
                        g(*v)
                    } else {
                        "not seen by these data".into()
                    }
                );
            }
        }
        let _ = writeln!(
            s,
            "\n**Verdict of iteration {}:** {}",
            k + 1,
            it.verdict.words()
        );
        if let Verdict::Named { effect } = it.verdict {
            if let Some((_, fa, _)) = it.candidates.iter().find(|c| c.0.name == effect) {
                let _ = writeln!(s, "\nGap before -> after (RMS in cm / deg):\n");
                let (b, a) = (gap(data, &it.before), gap(data, fa));
                for (t, cols) in &b {
                    for (c, v) in cols {
                        let _ = writeln!(s, "- {t}, {c}: {} -> {}", g(*v), g(a[t][c]));
                    }
                }
                let _ = writeln!(
                    s,
                    "- reduced chi2: {:.3} -> {:.3}\n",
                    it.before.reduced_chi2(),
                    fa.reduced_chi2()
                );
                let _ = writeln!(s, "![iteration {}](iteration-{}.png)", k + 1, k + 1);
            }
        }
    }
    let _ = writeln!(
        s,
        "\n## Final model (FMU start values, `start_values.json`)\n\n```json\n{}\n```",
        serde_json::to_string_pretty(&start_values(&d.last)).unwrap_or_default()
    );
    s
}

/// Writes everything into `out` (a temporary folder first, so that a
/// failure leaves `out` as it was).
pub fn write(d: &Discovery, out: &Path, figures: bool) -> CliResult<()> {
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(io_err(parent))?;
    let tmp = tempfile::Builder::new()
        .prefix(".discover-")
        .tempdir_in(parent)
        .map_err(io_err(parent))?;
    let w = |name: &str, text: String| -> CliResult<()> {
        let p = tmp.path().join(name);
        std::fs::write(&p, text).map_err(io_err(&p))
    };
    w("report.md", markdown(d))?;
    w(
        "summary.json",
        serde_json::to_string_pretty(&summary(d)).unwrap_or_default() + "\n",
    )?;
    w(
        "start_values.json",
        serde_json::to_string_pretty(&start_values(&d.last)).unwrap_or_default() + "\n",
    )?;
    if figures {
        for (k, it) in d.iterations.iter().enumerate() {
            if let Verdict::Named { effect } = it.verdict {
                if let Some((_, fa, _)) = it.candidates.iter().find(|c| c.0.name == effect) {
                    crate::figures::discover::overlay_png(
                        &d.data,
                        &d.base,
                        &it.before,
                        fa,
                        effect,
                        &tmp.path().join(format!("iteration-{}.png", k + 1)),
                    )?;
                }
            }
        }
        if d.named().is_empty() {
            crate::figures::discover::overlay_png(
                &d.data,
                &d.base,
                &d.base,
                &d.last,
                "none",
                &tmp.path().join("fit.png"),
            )?;
        }
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    for e in std::fs::read_dir(tmp.path()).map_err(io_err(tmp.path()))? {
        let e = e.map_err(io_err(tmp.path()))?;
        let dest = out.join(e.file_name());
        std::fs::rename(e.path(), &dest).map_err(io_err(&dest))?;
    }
    Ok(())
}
