//! The full proof of the discrepancy workflow on hidden effects (issue 11),
//! by hand: every case with N noise seeds (LARYNX_SEEDS, default 20) of
//! one simulation each, `larynx discover` on every seed, and the rates the
//! issue asks for. Long (about a minute per seed and case on 2 cores):
//!
//! ```sh
//! cargo test --release --test discover_study -- --ignored --nocapture --test-threads 1
//! LARYNX_SEEDS=5 cargo test --release --test discover_study -- --ignored --nocapture relaxation
//! ```
//!
//! Each case prints a markdown row (named rate, parameter recovery,
//! reduced χ² after, on held-out trials) and asserts the issue's rates.
//! Trials are generated on refinement 2 with 0.1-s steps and fitted on
//! refinement 1 with 0.5-s steps.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn larynx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_larynx"))
}

fn run_ok(args: &[String]) -> String {
    let out = larynx().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "larynx {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn seeds() -> usize {
    std::env::var("LARYNX_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20)
}

/// One discover result per seed.
struct Outcome {
    named: Vec<String>,
    kind: String,
    params: Vec<(String, String, f64)>,
    reduced_after: f64,
    holdout_after: f64,
    thresholds: Vec<(String, f64)>,
}

fn outcomes(root: &Path, sets: &[&str], extra: &[&str]) -> Vec<Outcome> {
    let n = seeds();
    let data = root.join("data");
    // the default before issue 10 (see tests/discover.rs, `PATIENT`)
    let mut a: Vec<String> = [
        "synth",
        "--patient",
        "plausible-v1-faded",
        "--out",
        data.to_str().unwrap(),
        "--seeds",
        &n.to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for s in sets {
        a.extend(["--set".to_string(), s.to_string()]);
    }
    a.extend(extra.iter().map(|s| s.to_string()));
    run_ok(&a);
    (0..n)
        .map(|k| {
            let dir = if n == 1 {
                data.clone()
            } else {
                data.join(format!("seed-{}", 1 + k))
            };
            let out = root.join(format!("out-{k}"));
            run_ok(&[
                "discover".into(),
                "--patient".into(),
                "plausible-v1-faded".into(),
                "--data".into(),
                dir.to_str().unwrap().into(),
                "--out".into(),
                out.to_str().unwrap().into(),
                "--no-figures".into(),
            ]);
            let s: Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            let named_effects = s["named_effects"].as_array().unwrap();
            let params = named_effects
                .iter()
                .flat_map(|e| {
                    e["parameters"].as_array().unwrap().iter().map(move |p| {
                        (
                            e["name"].as_str().unwrap().to_string(),
                            p["name"].as_str().unwrap().to_string(),
                            p["value"].as_f64().unwrap(),
                        )
                    })
                })
                .collect();
            let fin = &s["final"]["gap"];
            let thresholds = s["iterations"][0]["detection_thresholds"]
                .as_array()
                .map(|v| {
                    v.iter()
                        .map(|t| {
                            (
                                t["effect"].as_str().unwrap().to_string(),
                                t["threshold"].as_f64().unwrap_or(f64::INFINITY),
                            )
                        })
                        .collect()
                })
                .unwrap_or_default();
            Outcome {
                named: named_effects
                    .iter()
                    .map(|e| e["name"].as_str().unwrap().to_string())
                    .collect(),
                kind: s["verdict_kind"].as_str().unwrap_or("").to_string(),
                params,
                reduced_after: fin["reduced_chi2"].as_f64().unwrap(),
                holdout_after: fin["holdout_chi2"].as_f64().unwrap()
                    / fin["holdout_n"].as_f64().unwrap().max(1.0),
                thresholds,
            }
        })
        .collect()
}

fn rate(o: &[Outcome], f: impl Fn(&Outcome) -> bool) -> f64 {
    o.iter().filter(|x| f(x)).count() as f64 / o.len() as f64
}

fn value(o: &Outcome, name: &str) -> Option<f64> {
    o.params.iter().find(|p| p.1 == name).map(|p| p.2)
}

/// One hidden effect: named (alone) in ≥ 95 % of seeds, its parameter
/// within 10 %, reduced χ² ≤ 1.2 after, on the held-out trials too. The
/// protocol is `ramp-hold-wide-holdout` (400 held-out residuals): with the
/// 100 of `ramp-hold` a perfect model fails the held-out bound by noise
/// alone in P(χ²₁₀₀ > 120) = 8.4 % of seeds, which a 95 % rate over 20
/// seeds cannot absorb; with 400, P(χ²₄₀₀ > 480) = 0.37 %.
fn single(name: &str, sets: &[&str], param: &str, truth: f64) {
    let root = tempfile::tempdir().unwrap();
    let o = outcomes(root.path(), sets, &["--protocol", "ramp-hold-wide-holdout"]);
    let named = rate(&o, |x| x.named == [name.to_string()]);
    let recovered = rate(&o, |x| {
        value(x, param).is_some_and(|v| (v / truth - 1.0).abs() <= 0.10)
    });
    let chi = rate(&o, |x| x.reduced_after <= 1.2 && x.holdout_after <= 1.2);
    println!(
        "| {name} ({}) | {} | named {:.0} % | {param} within 10 %: {:.0} % | reduced chi2 <= 1.2 (fit and held out): {:.0} % | verdicts: {:?} |",
        sets.join(", "),
        o.len(),
        100.0 * named,
        100.0 * recovered,
        100.0 * chi,
        o.iter().map(|x| x.kind.as_str()).collect::<Vec<_>>()
    );
    assert!(named >= 0.95 && recovered >= 0.95 && chi >= 0.95);
}

#[test]
#[ignore = "long: the full study of issue 11"]
fn relaxation() {
    single(
        "relaxation",
        &["relaxation_strength=0.3", "relaxation_time=5"],
        "relaxation_strength",
        0.3,
    );
}

/// C20 = 1.6e5 Pa: twice the detection threshold on the shipped example
/// (8.0e4 Pa for the ramp-hold protocol to 30 N and its noise).
#[test]
#[ignore = "long: the full study of issue 11"]
fn stiffening() {
    single("stiffening", &["yeoh_c20=1.6e5"], "yeoh_c20", 1.6e5);
}

#[test]
#[ignore = "long: the full study of issue 11"]
fn incisor_offset() {
    single(
        "incisor_offset",
        &["incisor_offset=0.003"],
        "incisor_offset",
        0.003,
    );
}

#[test]
#[ignore = "long: the full study of issue 11"]
fn friction() {
    single(
        "friction",
        &["blade_friction_coefficient=0.3"],
        "blade_friction_coefficient",
        0.3,
    );
}

/// The ligament is parallel stiffness (the score test's correlation with
/// the stiffness is −0.998 on the shipped example): never named.
#[test]
#[ignore = "long: the full study of issue 11"]
fn ligament_is_confounded_with_the_stiffness() {
    let root = tempfile::tempdir().unwrap();
    let o = outcomes(root.path(), &["added_ligament_stiffness=5000"], &[]);
    let named = rate(&o, |x| x.named.iter().any(|n| n == "ligament"));
    println!(
        "| ligament (5000 N/m) | {} | named {:.0} % | verdicts {:?} |",
        o.len(),
        100.0 * named,
        o.iter().map(|x| x.kind.as_str()).collect::<Vec<_>>()
    );
    assert!(named <= 0.05);
}

#[test]
#[ignore = "long: the full study of issue 11"]
fn no_hidden_effect() {
    let root = tempfile::tempdir().unwrap();
    let o = outcomes(root.path(), &[], &[]);
    let none = rate(&o, |x| x.named.is_empty());
    println!(
        "| none | {} | nothing named {:.0} % |",
        o.len(),
        100.0 * none
    );
    assert!(none >= 0.95);
}

fn double(sets: &[&str], a: &str, b: &str) {
    let root = tempfile::tempdir().unwrap();
    let o = outcomes(root.path(), sets, &[]);
    let both = rate(&o, |x| {
        x.named.len() == 2 && x.named.contains(&a.to_string()) && x.named.contains(&b.to_string())
    });
    println!(
        "| {a} + {b} | {} | both named {:.0} % | {:?} |",
        o.len(),
        100.0 * both,
        o.iter().map(|x| x.named.join("+")).collect::<Vec<_>>()
    );
    assert!(both >= 0.95);
}

#[test]
#[ignore = "long: the full study of issue 11"]
fn relaxation_and_incisor_offset() {
    double(
        &[
            "relaxation_strength=0.3",
            "relaxation_time=5",
            "incisor_offset=0.003",
        ],
        "relaxation",
        "incisor_offset",
    );
}

#[test]
#[ignore = "long: the full study of issue 11"]
fn relaxation_and_stiffening() {
    double(
        &[
            "relaxation_strength=0.3",
            "relaxation_time=5",
            "yeoh_c20=1.6e5",
        ],
        "relaxation",
        "stiffening",
    );
}

/// The detection threshold of relaxation for this protocol and noise
/// (from the no-effect fit): at twice it relaxation is named, at half it
/// is not.
#[test]
#[ignore = "long: the full study of issue 11"]
fn relaxation_detectability() {
    let root = tempfile::tempdir().unwrap();
    let o = outcomes(&root.path().join("null"), &["relaxation_time=8"], &[]);
    let th = o[0]
        .thresholds
        .iter()
        .find(|t| t.0 == "relaxation")
        .unwrap()
        .1;
    let at = |f: f64, dir: &str| {
        let g = format!("relaxation_strength={}", f * th);
        outcomes(&root.path().join(dir), &[&g, "relaxation_time=8"], &[])
    };
    let twice = at(2.0, "twice");
    let half = at(0.5, "half");
    let r2 = rate(&twice, |x| x.named.contains(&"relaxation".to_string()));
    let r05 = rate(&half, |x| x.named.contains(&"relaxation".to_string()));
    println!("| relaxation detectability (threshold g1 = {th:.4}) | {} | named at 2x: {:.0} % | at 0.5x: {:.0} % |", twice.len(), 100.0 * r2, 100.0 * r05);
    assert!(r2 >= 0.95 && r05 <= 0.05);
}

#[test]
#[ignore = "long: the full study of issue 11"]
fn breathing_is_unexplained() {
    let root = tempfile::tempdir().unwrap();
    let o = outcomes(root.path(), &[], &["--breathing", "5.2e-3,4"]);
    let unexplained = rate(&o, |x| x.named.is_empty() && x.kind == "unexplained");
    println!(
        "| breathing (0.3 deg, 4 s; outside the library) | {} | unexplained {:.0} % | {:?} |",
        o.len(),
        100.0 * unexplained,
        o.iter().map(|x| x.kind.as_str()).collect::<Vec<_>>()
    );
    assert!(unexplained >= 0.95);
}
