//! The discrepancy workflow end to end through the `larynx` binary: trials
//! made by `larynx synth` with a hidden effect (generated on refinement 2
//! with a finer time step, fitted on refinement 1: no inverse crime),
//! `larynx discover` on them, and its `summary.json`.
//!
//! The fast subset here runs in `scripts/test`: one hidden effect
//! (relaxation, with the held-out criterion), no hidden effect, an effect outside the library, and bad
//! input. The full proof (≥ 20 noise seeds per case, every candidate,
//! two hidden effects, detectability) is `tests/discover_study.rs`, run by
//! `cargo test --release --test discover_study -- --ignored --nocapture`.

use serde_json::Value;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

fn larynx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_larynx"))
}

fn run_ok(args: &[&str]) -> String {
    let out = larynx().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "larynx {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The patient the trials are made with and fitted on: the default before
/// issue 10, `plausible-v1-faded`. On the calibrated default the proof's
/// refinements differ by more than its noise: trials made at refinement 2
/// and fitted at 1 carry a discretisation difference (Fig. 19's view:
/// 1.316 against 1.384 cm) that the ligament candidate absorbs, so a hidden
/// relaxation was named as "relaxation, ligament" (session 9, reported in
/// issue 11's note).
const PATIENT: &str = "plausible-v1-faded";

/// Synthesises `data` with `sets`, then discovers into `out`; returns the
/// summary and the printed verdict.
fn synth_and_discover(root: &Path, sets: &[&str], extra: &[&str]) -> (Value, String) {
    let data = root.join("data");
    let out = root.join("out");
    let mut a = vec![
        "synth",
        "--patient",
        PATIENT,
        "--out",
        data.to_str().unwrap(),
        "--dt",
        "0.25",
        "--seed",
        "3",
    ];
    for s in sets {
        a.extend(["--set", s]);
    }
    a.extend(extra);
    run_ok(&a);
    let stdout = run_ok(&[
        "discover",
        "--patient",
        PATIENT,
        "--base",
        "linear",
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    (summary(&out), stdout)
}

fn named(s: &Value) -> Vec<String> {
    s["named_effects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap().to_string())
        .collect()
}

fn param(s: &Value, effect: usize, name: &str) -> f64 {
    s["named_effects"][effect]["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap()["value"]
        .as_f64()
        .unwrap()
}

/// The hidden-relaxation case, synthesised and discovered once for the
/// tests that read it (g₁ = 0.3, τ = 5 s, seed 3, `--dt 0.25`, protocol
/// `ramp-hold-wide-holdout`: the three fitted trials of `ramp-hold`, with
/// the same noise as under it for this seed, and four held-out trials,
/// 400 held-out residuals). Returns the summary, the printed verdict and
/// the output folder.
fn relaxation_case() -> &'static (Value, String, std::path::PathBuf) {
    static CASE: OnceLock<(Value, String, std::path::PathBuf)> = OnceLock::new();
    CASE.get_or_init(|| {
        let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("discover-hidden-relaxation");
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        let (s, stdout) = synth_and_discover(
            &root,
            &["relaxation_strength=0.3", "relaxation_time=5"],
            &["--protocol", "ramp-hold-wide-holdout"],
        );
        (s, stdout, root.join("out"))
    })
}

/// Hidden stress relaxation (g₁ = 0.3, τ = 5 s) is named, first and alone;
/// its strength is recovered within 10 % and its time within 20 %; after
/// it the reduced χ² of the fitted trials is ≤ 1.2 and the held-out trials'
/// χ² has fallen by more than half; the outputs the issue lists are all
/// there (report, start values the FMU accepts, a figure).
#[test]
fn hidden_relaxation_is_named_and_recovered() {
    let (s, stdout, out) = relaxation_case();
    assert_eq!(named(s), vec!["relaxation"], "{stdout}");
    let g1 = param(s, 0, "relaxation_strength");
    let tau = param(s, 0, "relaxation_time");
    assert!((g1 / 0.3 - 1.0).abs() < 0.10, "g1 = {g1}");
    assert!((tau / 5.0 - 1.0).abs() < 0.20, "tau = {tau}");
    let after = &s["named_effects"][0]["gap_after"];
    let before = &s["named_effects"][0]["gap_before"];
    assert!(after["reduced_chi2"].as_f64().unwrap() <= 1.2, "{after}");
    assert!(before["reduced_chi2"].as_f64().unwrap() > 2.0, "{before}");
    let (hb, ha) = (
        before["holdout_chi2"].as_f64().unwrap(),
        after["holdout_chi2"].as_f64().unwrap(),
    );
    assert!(ha < 0.5 * hb, "held out: {hb} -> {ha}");
    assert!(stdout
        .trim_end()
        .lines()
        .last()
        .unwrap()
        .starts_with("verdict: named: relaxation"));
    for f in ["report.md", "start_values.json", "iteration-1.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let sv: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("start_values.json")).unwrap())
            .unwrap();
    assert_eq!(sv["material"], 1);
    assert!((sv["relaxation_strength"].as_f64().unwrap() - g1).abs() < 1e-12);
}

/// The issue's held-out criterion: after relaxation is named, the held-out
/// trials have a reduced χ² ≤ 1.2.
///
/// The bound is a test of a perfect model against noise, so it needs
/// enough held-out samples to have a small false-alarm rate. With the one
/// held-out trial of `ramp-hold` (100 residuals) noise alone exceeds it
/// with probability P(χ²₁₀₀ > 120) = 8.4 % (seed 3 did: its noise alone
/// gives that trial 120.7, the fit 124). `ramp-hold-wide-holdout` holds out
/// four 25-s trials, 400 residuals: P(χ²₄₀₀ > 480) = 0.37 % (computed here
/// with statrs and required to be below 1 %), so a failure is a misfit,
/// not bad luck. The bound stays 1.2 and the seed stays 3.
#[test]
fn hidden_relaxation_held_out_within_the_noise() {
    let (s, stdout, _) = relaxation_case();
    assert_eq!(named(s), vec!["relaxation"], "{stdout}");
    let after = &s["named_effects"][0]["gap_after"];
    let n = after["holdout_n"].as_f64().unwrap();
    assert!(n >= 400.0, "held-out residuals {n}");
    let false_alarm = ChiSquared::new(n).unwrap().sf(1.2 * n);
    assert!(false_alarm < 0.01, "P(chi2_{n} > 1.2 n) = {false_alarm}");
    let h = after["holdout_chi2"].as_f64().unwrap() / n;
    eprintln!(
        "held-out reduced chi2 {h:.4} over {n} residuals (false-alarm rate {false_alarm:.4})"
    );
    assert!(h <= 1.2, "held-out reduced chi2 {h}");
}

/// Without a hidden effect nothing is named, and the verdict says so.
#[test]
fn nothing_is_named_without_a_hidden_effect() {
    let root = tempfile::tempdir().unwrap();
    let (s, stdout) = synth_and_discover(root.path(), &[], &[]);
    assert!(named(&s).is_empty(), "{stdout}");
    assert_eq!(s["verdict_kind"], "nothing_named", "{stdout}");
    assert!(stdout.contains("verdict: nothing named"), "{stdout}");
}

/// A periodic head motion (breathing, outside the library: 0.3° at 4 s)
/// is not given a confident wrong name: "unexplained residual remains".
#[test]
fn an_effect_outside_the_library_is_unexplained() {
    let root = tempfile::tempdir().unwrap();
    let (s, stdout) = synth_and_discover(root.path(), &[], &["--breathing", "5.2e-3,4"]);
    assert!(named(&s).is_empty(), "{stdout}");
    assert_eq!(s["verdict_kind"], "unexplained", "{stdout}");
}

/// Bad measured data: exit code 2, the message names the file, the row and
/// the column, and an existing --out is left as it was.
#[test]
fn bad_data_names_file_row_and_column_and_keeps_the_output() {
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("data");
    std::fs::create_dir(&data).unwrap();
    std::fs::write(
        data.join("t.csv"),
        "time,blade_force,blade_angle\n0,0,0\n1,2,0.01\n2,nan,0.02\n",
    )
    .unwrap();
    std::fs::write(data.join("t.json"), r#"{"prosthesis_thickness": 0}"#).unwrap();
    let out = root.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("summary.json"), "keep").unwrap();
    let o = larynx()
        .args([
            "discover",
            "--data",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("t.csv") && err.contains("row 4") && err.contains("blade_force"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        "keep"
    );
    // an unknown candidate is refused naming the flag and the library
    let o = larynx()
        .args([
            "discover",
            "--data",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--effects",
            "magic",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--effects") && err.contains("relaxation"),
        "{err}"
    );
}
