//! Pinned outputs: the numbers of the main runs, committed in
//! `tests/data/reference/` before the code was restructured (issue 9), and
//! compared here to 1e-12 relative, so that a change that moves code cannot
//! change a number unnoticed.
//!
//! * `larynx simulate` (the CLI, as `scripts/run` calls it): the easy and the
//!   difficult case for Mooney-Rivlin at 35 and 52 N, the viscoelastic easy
//!   case and the linear difficult case; every column of `timeseries.csv`;
//!   each for the old default patient (`--patient plausible-v1`, the files
//!   pinned in issue 9, unchanged) and for today's default, the calibrated
//!   patient (`simulate_calibrated_*.csv`, pinned in issue 10).
//! * `larynx block`: the neo-Hookean block under follower and dead
//!   pressure, the Mooney-Rivlin block, and the viscoelastic creep run of
//!   `scripts/run`.
//! * The FMU's default experiment (the paper's easy case, 0 to 17 s in
//!   1-s communication steps) through the exported `fmi2*` functions:
//!   every output at every communication point, for the default patient
//!   (the calibrated one, since issue 10) and, by name, for the default
//!   before it (`patient_file = "plausible-v1-faded"`: the file pinned as
//!   the default experiment in issue 9, renamed, its numbers unchanged),
//!   and for the earlier calibrated fits (`"calibrated-v2"`, the default of
//!   sessions 9 to 11, its file renamed from `fmu_default_experiment.csv`;
//!   `"calibrated-v3"`).
//!
//! The references are regenerated only on purpose, with
//! `LARYNX_BLESS=1 cargo test --release --test reference_outputs`, in a
//! commit that says why each file changed.

use std::path::{Path, PathBuf};
use std::process::Command;
mod common;

/// Relative tolerance of every comparison (integers and Booleans: exact).
const REL_TOL: f64 = 1e-12;

fn reference_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference")
}

fn bless() -> bool {
    std::env::var_os("LARYNX_BLESS").is_some()
}

/// Compares two CSV texts field by field: the same header, the same number
/// of rows, numbers within [`REL_TOL`] (relative to the larger magnitude),
/// everything else equal. Returns a description of the first difference.
fn csv_difference(actual: &str, expected: &str) -> Option<String> {
    let a: Vec<&str> = actual.lines().collect();
    let e: Vec<&str> = expected.lines().collect();
    if a.first() != e.first() {
        return Some(format!("header {:?} != {:?}", a.first(), e.first()));
    }
    if a.len() != e.len() {
        return Some(format!("{} rows != {} rows", a.len(), e.len()));
    }
    let header: Vec<&str> = e[0].split(',').collect();
    let mut worst = 0.0f64;
    for (row, (la, le)) in a.iter().zip(&e).enumerate().skip(1) {
        let fa: Vec<&str> = la.split(',').collect();
        let fe: Vec<&str> = le.split(',').collect();
        if fa.len() != fe.len() {
            return Some(format!("row {row}: {} fields != {}", fa.len(), fe.len()));
        }
        for (col, (x, y)) in fa.iter().zip(&fe).enumerate() {
            let name = header.get(col).copied().unwrap_or("?");
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(u), Ok(v)) => {
                    let scale = u.abs().max(v.abs());
                    let ok = u == v || (u - v).abs() <= REL_TOL * scale;
                    if !ok {
                        return Some(format!(
                            "row {row}, column `{name}`: {u:e} != {v:e} (relative {:.3e})",
                            (u - v).abs() / scale
                        ));
                    }
                    if scale > 0.0 {
                        worst = worst.max((u - v).abs() / scale);
                    }
                }
                _ if x == y => {}
                _ => return Some(format!("row {row}, column `{name}`: {x} != {y}")),
            }
        }
    }
    eprintln!("largest relative difference {worst:.3e}");
    None
}

/// Checks `actual` against the reference file `name` (or writes it when
/// blessing).
fn check(name: &str, actual: &str) {
    let path = reference_dir().join(name);
    if bless() {
        std::fs::create_dir_all(reference_dir()).unwrap();
        std::fs::write(&path, actual).unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (LARYNX_BLESS=1 writes it)", path.display()));
    if let Some(d) = csv_difference(actual, &expected) {
        panic!("{name}: {d}");
    }
}

fn larynx(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_larynx"))
        .args(args)
        .output()
        .expect("larynx runs");
    assert!(
        out.status.success(),
        "larynx {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A pinned `larynx simulate` run of the old default patient (now the
/// built-in `plausible-v1`; its file names are those of issue 9) and the
/// same run of today's default, the calibrated patient (`calibrated_*`).
fn simulate(name: &str, args: &[&str]) {
    simulate_patient(name, "plausible-v1", args);
    simulate_patient(&format!("calibrated_{name}"), "calibrated", args);
}

fn simulate_patient(name: &str, patient: &str, args: &[&str]) {
    let dir = std::env::temp_dir().join(format!("larynx-reference-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut all = vec!["simulate", "--patient", patient];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--no-figures", "--out", dir.to_str().unwrap()]);
    larynx(&all);
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    check(&format!("simulate_{name}.csv"), &csv);
}

#[test]
fn simulate_easy_mooney_rivlin_35n_is_unchanged() {
    simulate(
        "easy_mr_35N_3e6",
        &[
            "--case",
            "easy",
            "--material",
            "mooney-rivlin",
            "--stiffness",
            "3e6",
            "--peak-force",
            "35",
        ],
    );
}

#[test]
fn simulate_difficult_mooney_rivlin_35n_is_unchanged() {
    simulate(
        "difficult_mr_35N_3e6",
        &[
            "--case",
            "difficult",
            "--material",
            "mooney-rivlin",
            "--stiffness",
            "3e6",
            "--peak-force",
            "35",
        ],
    );
}

#[test]
fn simulate_difficult_mooney_rivlin_52n_is_unchanged() {
    simulate(
        "difficult_mr_52N_3e6",
        &[
            "--case",
            "difficult",
            "--material",
            "mooney-rivlin",
            "--stiffness",
            "3e6",
            "--peak-force",
            "52",
        ],
    );
}

#[test]
fn simulate_easy_viscoelastic_11s_is_unchanged() {
    simulate(
        "easy_ve11_35N_7e6",
        &[
            "--case",
            "easy",
            "--material",
            "visco",
            "--relaxation-time",
            "11",
            "--stiffness",
            "7e6",
            "--peak-force",
            "35",
        ],
    );
}

#[test]
fn simulate_difficult_linear_is_unchanged() {
    simulate(
        "difficult_linear_52N_6.5e6",
        &[
            "--case",
            "difficult",
            "--material",
            "linear",
            "--stiffness",
            "6.5e6",
            "--peak-force",
            "52",
        ],
    );
}

/// A pinned `larynx block` run, with full Newton (`--solver newton`): the
/// files were pinned when full Newton was the command's default, and issue
/// 14 made the quasi-Newton solver the default (`tests/cli.rs`,
/// `block_default_quasi_newton_agrees_with_full_newton`).
fn block(name: &str, args: &[&str]) {
    let mut all = vec!["block", "--solver", "newton"];
    all.extend_from_slice(args);
    let out = larynx(&all);
    check(
        &format!("block_{name}.csv"),
        &String::from_utf8(out.stdout).unwrap(),
    );
}

#[test]
fn block_neo_hookean_follower_is_unchanged() {
    block(
        "neo_hookean_follower",
        &["--c01-ratio", "0", "--load", "follower"],
    );
}

#[test]
fn block_neo_hookean_dead_is_unchanged() {
    block("neo_hookean_dead", &["--c01-ratio", "0", "--load", "dead"]);
}

#[test]
fn block_mooney_rivlin_follower_is_unchanged() {
    block(
        "mooney_rivlin_follower",
        &["--c01-ratio", "0.5", "--load", "follower"],
    );
}

#[test]
fn block_viscoelastic_creep_is_unchanged() {
    block(
        "viscoelastic",
        &[
            "--visco",
            "--long-term-ratio",
            "0.3",
            "--relaxation-times",
            "1,11,111",
            "--pressure",
            "1e4",
            "--ramp-time",
            "11",
            "--end-time",
            "17",
            "--dt",
            "0.25",
        ],
    );
}

/// The FMU's default experiment through the exported C functions, in
/// process: instantiate (Co-Simulation, the model's GUID), set up 0 to 17 s,
/// initialise with every start value (or with `patient_file` set to a
/// built-in patient's name), 17 steps of 1 s; every output at every
/// communication point.
mod fmu {
    #![allow(non_snake_case)]
    use laryngoscopy::fmi2::model_description::{DEFAULT_EXPERIMENT, GUID};
    use laryngoscopy::fmi2::shell::*;
    use laryngoscopy::fmi2::variables::{BaseType, Causality, VARIABLES};
    use std::ffi::CString;

    use super::common::quiet_callbacks as callbacks;

    pub fn default_experiment_csv(patient: Option<&str>) -> String {
        let cb = callbacks();
        let guid = CString::new(GUID).unwrap();
        let c = fmi2Instantiate(
            c"reference".as_ptr(),
            1,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(!c.is_null());
        let e = DEFAULT_EXPERIMENT;
        assert_eq!(
            fmi2SetupExperiment(c, 0, 0.0, e.start_time, 1, e.stop_time),
            fmi2OK
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        if let Some(name) = patient {
            let vr = laryngoscopy::fmi2::variables::by_name("patient_file")
                .unwrap()
                .value_reference();
            let value = CString::new(name).unwrap();
            let values = [value.as_ptr()];
            assert_eq!(fmi2SetString(c, &vr, 1, values.as_ptr()), fmi2OK);
        }
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        let outputs: Vec<_> = VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .collect();
        let mut csv = String::from("time");
        for v in &outputs {
            csv.push(',');
            csv.push_str(v.name);
        }
        csv.push('\n');
        let n = ((e.stop_time - e.start_time) / e.step_size).round() as usize;
        for k in 0..=n {
            let t = e.start_time + k as f64 * e.step_size;
            if k > 0 {
                let t0 = e.start_time + (k - 1) as f64 * e.step_size;
                assert_eq!(fmi2DoStep(c, t0, e.step_size, 1), fmi2OK, "step to {t}");
            }
            csv.push_str(&format!("{t:e}"));
            for v in &outputs {
                let vr = v.value_reference();
                let cell = match v.base_type() {
                    BaseType::Real => {
                        let mut x = 0.0;
                        assert_eq!(fmi2GetReal(c, &vr, 1, &mut x), fmi2OK);
                        format!("{x:e}")
                    }
                    BaseType::Integer => {
                        let mut x = 0;
                        assert_eq!(fmi2GetInteger(c, &vr, 1, &mut x), fmi2OK);
                        format!("{x}")
                    }
                    BaseType::Boolean => {
                        let mut x = 0;
                        assert_eq!(fmi2GetBoolean(c, &vr, 1, &mut x), fmi2OK);
                        format!("{}", x != 0)
                    }
                    BaseType::String => unreachable!("no String outputs"),
                };
                csv.push(',');
                csv.push_str(&cell);
            }
            csv.push('\n');
        }
        assert_eq!(fmi2Terminate(c), fmi2OK);
        fmi2FreeInstance(c);
        csv
    }
}

/// The default experiment of the default patient (the calibrated one).
#[test]
fn fmu_default_experiment_is_unchanged() {
    check(
        "fmu_default_experiment.csv",
        &fmu::default_experiment_csv(None),
    );
}

/// The same experiment of the default before issue 10, by its name: its
/// numbers stay those pinned as the default experiment in issue 9.
#[test]
fn fmu_experiment_of_the_old_default_is_unchanged() {
    check(
        "fmu_experiment_plausible_v1_faded.csv",
        &fmu::default_experiment_csv(Some("plausible-v1-faded")),
    );
}

/// The default experiment of session 10's fit with the plain penalty kink
/// (`patient_file = "calibrated-v3"`), pinned so that its figures
/// (docs/calibration/session10) stay reproducible.
#[test]
fn fmu_experiment_of_the_session_10_fit_is_unchanged() {
    check(
        "fmu_experiment_calibrated_v3.csv",
        &fmu::default_experiment_csv(Some("calibrated-v3")),
    );
}

/// The default experiment of the calibrated patient of session 9
/// (`patient_file = "calibrated-v2"`, the default of sessions 9 to 11; the
/// file pinned as `fmu_default_experiment.csv` then, its numbers unchanged).
#[test]
fn fmu_experiment_of_the_session_9_calibrated_patient_is_unchanged() {
    check(
        "fmu_experiment_calibrated_v2.csv",
        &fmu::default_experiment_csv(Some("calibrated-v2")),
    );
}

#[test]
fn the_comparison_detects_a_change_in_the_13th_digit() {
    let a = "x,y\n1.0000000000001,true\n";
    let b = "x,y\n1.0000000000000,true\n";
    assert!(csv_difference(a, a).is_none());
    assert!(csv_difference(a, b).is_none(), "1e-13 is within 1e-12");
    assert!(csv_difference("x,y\n1.00000000001,true\n", b).is_some());
    assert!(csv_difference("x,y\n1,false\n", "x,y\n1,true\n").is_some());
    assert!(csv_difference("x,z\n1,true\n", "x,y\n1,true\n").is_some());
}
