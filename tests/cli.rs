//! The `larynx` command line: output format, units, error handling and exit
//! codes, and that the built binary runs from any directory.

use std::path::Path;
use std::process::Command;

fn larynx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_larynx"))
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// The rows of a CSV with a header, by column name.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.deserialize().map(|row| row.unwrap()).collect()
}

#[test]
fn block_prints_the_documented_csv_header_and_one_row_per_step() {
    let out = larynx().args(["block", "--steps", "4"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "step,time_s,pressure_pa,uz_top_centre_m");
    assert_eq!(lines.len(), 1 + 5, "header, the unloaded state and 4 steps");
    let last: Vec<f64> = lines[5].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(last[0], 4.0);
    assert_eq!(last[2], 1e4, "final pressure is 10 kPa (Pa)");
    // SI metres: a compressed 6 cm block moves about a millimetre, downwards
    assert!(last[3] < -5e-4 && last[3] > -5e-3, "uz = {} m", last[3]);
}

/// `larynx block` runs the quasi-Newton solver by default (issue 14: the
/// command a user runs takes the engine's fast path) and reaches full
/// Newton's equilibria (`--solver newton`) to the stopping tolerances:
/// 1e-9 relative on u_z, as `tests/block_reference.rs` holds both solvers
/// against FElupe (measured: about 5e-11). Elastic and viscoelastic.
#[test]
fn block_default_quasi_newton_agrees_with_full_newton() {
    let uz = |extra: &[&str]| -> Vec<f64> {
        let out = larynx().arg("block").args(extra).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
            .collect()
    };
    let visco = [
        "--visco",
        "--pressure",
        "5000",
        "--end-time",
        "13",
        "--dt",
        "1",
    ];
    for case in [&[][..], &visco[..]] {
        let qn = uz(case);
        let explicit = uz(&[case, &["--solver", "quasi-newton"][..]].concat());
        let newton = uz(&[case, &["--solver", "newton"][..]].concat());
        assert_eq!(qn, explicit, "the default is --solver quasi-newton");
        assert_eq!(qn.len(), newton.len());
        let scale = newton.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 1e-4, "the block moves: {scale} m");
        for (k, (a, b)) in qn.iter().zip(&newton).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * scale,
                "{case:?} row {k}: quasi-Newton {a:e} m, full Newton {b:e} m"
            );
        }
    }
}

#[test]
fn block_visco_follows_the_ramp_and_creeps_under_the_held_pressure() {
    let out = larynx()
        .args([
            "block",
            "--visco",
            "--long-term-ratio",
            "0.3",
            "--relaxation-times",
            "1,11,111",
            "--pressure",
            "5000",
            "--ramp-time",
            "11",
            "--end-time",
            "17",
            "--dt",
            "1",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<Vec<f64>> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 18, "t = 0, 1, ..., 17 s");
    let at = |t: f64| rows.iter().find(|r| (r[1] - t).abs() < 1e-9).unwrap();
    assert_eq!(at(11.0)[2], 5000.0);
    assert_eq!(at(17.0)[2], 5000.0);
    assert!(
        at(17.0)[3] < at(11.0)[3],
        "creep: the top keeps moving down under the held load"
    );
}

#[test]
fn bad_arguments_exit_non_zero_naming_the_flag_and_keep_existing_output() {
    let tmp = tempdir();
    let dir = tmp.path();
    let file = dir.join("result.csv");
    std::fs::write(&file, "previous results\n").unwrap();
    for (args, flag) in [
        (vec!["--poisson-ratio", "0.5"], "--poisson-ratio"),
        (vec!["--steps", "0"], "--steps"),
        (vec!["--youngs-modulus", "-3"], "--youngs-modulus"),
        (vec!["--visco", "--dt", "0"], "--dt"),
        (
            vec!["--visco", "--long-term-ratio", "1.5"],
            "--long-term-ratio",
        ),
        (vec!["--refine", "0"], "--refine"),
    ] {
        let out = larynx()
            .arg("block")
            .args(&args)
            .arg("--out")
            .arg(&file)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?} must be a usage error");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(flag),
            "{args:?}: message must name {flag}: {err}"
        );
        assert!(
            err.contains("allowed") || err.contains("is not in"),
            "{args:?}: message must state the allowed range: {err}"
        );
        assert_eq!(
            std::fs::read_to_string(&file).unwrap(),
            "previous results\n"
        );
    }
    let out = larynx()
        .args(["block", "--load", "sideways"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "unknown enum value is a usage error"
    );
}

#[test]
fn block_out_writes_the_file_only_on_success() {
    let tmp = tempdir();
    let dir = tmp.path();
    let file = dir.join("block.csv");
    let out = larynx()
        .args(["block", "--steps", "2", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(out.stdout.is_empty(), "with --out nothing goes to stdout");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.starts_with("step,time_s,pressure_pa,uz_top_centre_m\n"));
    assert_eq!(text.lines().count(), 4);
}

#[test]
fn simulate_writes_the_frames_csv_vtu_and_reports_the_view() {
    let tmp = tempdir();
    let dir = tmp.path();
    let out = larynx()
        .args([
            "simulate",
            "--case",
            "easy",
            "--material",
            "mooney-rivlin",
            "--stiffness",
            "3e6",
        ])
        .args(["--peak-force", "35", "--no-figures", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("best view"), "{text}");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("time_s,blade_force_n,view_m,"));
    assert_eq!(lines.count(), 18, "t = 0, 1, ..., 17 s");
    for k in [0, 11, 17] {
        assert!(dir.join(format!("vtu/tongue_{k:04}.vtu")).exists());
        assert!(dir.join(format!("vtu/blade_{k:04}.vtu")).exists());
        assert!(dir.join(format!("frames/frame_{k:04}.json")).exists());
    }
    assert!(dir.join("vtu/tongue.pvd").exists() && dir.join("vtu/larynx.vtu").exists());
    // the tongue VTU carries the frame's outputs as field data
    let vtu = std::fs::read_to_string(dir.join("vtu/tongue_0011.vtu")).unwrap();
    let header = csv.lines().next().unwrap();
    for name in header.split(',') {
        assert!(
            vtu.contains(&format!("Name=\"{name}\" NumberOfTuples=\"1\"")),
            "field data {name}"
        );
    }
}

/// One `larynx simulate` run: its timeseries.csv.
fn simulate_csv(args: &[&str]) -> String {
    let tmp = tempdir();
    let out = larynx()
        .arg("simulate")
        .args(args)
        .args(["--no-figures", "--out"])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(tmp.path().join("timeseries.csv")).unwrap()
}

#[test]
fn stiffness_changes_the_run_and_its_unit_is_dyn_per_cm2_or_pa() {
    let soft = simulate_csv(&["--stiffness", "3e6"]);
    let stiff = simulate_csv(&["--stiffness", "6e6"]);
    let stiff_pa = simulate_csv(&["--stiffness", "6e5", "--stiffness-unit", "pa"]);
    let soft_pa = simulate_csv(&["--stiffness", "3e5", "--stiffness-unit", "pa"]);
    assert_ne!(soft, stiff, "--stiffness is not ignored");
    assert_eq!(stiff, stiff_pa, "6e6 dyn/cm² = 6e5 Pa");
    assert_eq!(soft, soft_pa, "3e6 dyn/cm² = 3e5 Pa");
    // and the stiffer tongue moves less at the peak (11 s)
    let at_peak = |text: &str| -> f64 {
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let h = r.headers().unwrap().clone();
        let t = h.iter().position(|c| c == "time_s").unwrap();
        let u = h
            .iter()
            .position(|c| c == "tongue_max_displacement_m")
            .unwrap();
        r.records()
            .map(|x| x.unwrap())
            .find(|x| x[t].parse::<f64>().unwrap() == 11.0)
            .map(|x| x[u].parse().unwrap())
            .unwrap()
    };
    assert!(
        at_peak(&stiff) < at_peak(&soft),
        "{} m vs {} m",
        at_peak(&stiff),
        at_peak(&soft)
    );
}

/// The flags of the candidate effects (issue 11) reach the model: each
/// changes the run; at 0 (their defaults) the run is the default one.
#[test]
fn candidate_effect_flags_change_the_run() {
    let default = simulate_csv(&[]);
    assert_eq!(
        default,
        simulate_csv(&[
            "--yeoh-c20",
            "0",
            "--relaxation-strength",
            "0",
            "--incisor-offset",
            "0",
            "--added-ligament-stiffness",
            "0"
        ])
    );
    for args in [
        ["--yeoh-c20", "5e4"],
        ["--relaxation-strength", "0.3"],
        ["--incisor-offset", "0.002"],
        ["--added-ligament-stiffness", "1000"],
    ] {
        assert_ne!(simulate_csv(&args), default, "{args:?} is ignored");
    }
}

/// `--friction` reaches the model: 0 is the default run exactly, 0.3 holds
/// the blade back (a smaller blade angle at the peak, 11 s).
#[test]
fn friction_flag_changes_the_run_and_zero_is_the_default() {
    let default = simulate_csv(&[]);
    let zero = simulate_csv(&["--friction", "0"]);
    let rough = simulate_csv(&["--friction", "0.3", "--friction-velocity", "1e-4"]);
    assert_eq!(default, zero, "--friction 0 is the frictionless run");
    assert_ne!(default, rough, "--friction is not ignored");
    let angle_at_peak = |text: &str| -> f64 {
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let h = r.headers().unwrap().clone();
        let t = h.iter().position(|c| c == "time_s").unwrap();
        let a = h.iter().position(|c| c == "blade_angle_rad").unwrap();
        r.records()
            .map(|x| x.unwrap())
            .find(|x| x[t].parse::<f64>().unwrap() == 11.0)
            .map(|x| x[a].parse().unwrap())
            .unwrap()
    };
    assert!(angle_at_peak(&rough) < angle_at_peak(&default));
}

#[test]
fn simulate_rejects_bad_patient_files_and_arguments_naming_the_field_and_keeps_output() {
    let tmp = tempdir();
    let dir = tmp.path();
    std::fs::write(dir.join("timeseries.csv"), "previous\n").unwrap();
    let default = String::from_utf8(larynx().arg("patient").output().unwrap().stdout).unwrap();
    let bad_range = dir.join("bad_range.json");
    std::fs::write(
        &bad_range,
        default.replace("\"cords_length_m\": 0.018", "\"cords_length_m\": -1.0"),
    )
    .unwrap();
    let unknown = dir.join("unknown.json");
    std::fs::write(
        &unknown,
        default.replace("\"mouth_opening_m\"", "\"mouth_openin_m\""),
    )
    .unwrap();
    let cases: Vec<(Vec<std::ffi::OsString>, &str)> = vec![
        (
            vec!["--patient".into(), bad_range.clone().into()],
            "cords_length_m",
        ),
        (
            vec!["--patient".into(), unknown.clone().into()],
            "mouth_openin_m",
        ),
        (vec!["--stiffness".into(), "-3e6".into()], "--stiffness"),
        (vec!["--peak-force".into(), "0".into()], "--peak-force"),
        (
            vec!["--poisson-ratio".into(), "0.5".into()],
            "--poisson-ratio",
        ),
        (vec!["--dt".into(), "0".into()], "--dt"),
        (vec!["--yeoh-c20".into(), "-1".into()], "--yeoh-c20"),
        (
            vec!["--relaxation-strength".into(), "1".into()],
            "--relaxation-strength",
        ),
        (
            vec!["--incisor-offset".into(), "0.03".into()],
            "--incisor-offset",
        ),
        (
            vec!["--added-ligament-stiffness".into(), "-1".into()],
            "--added-ligament-stiffness",
        ),
        (
            vec![
                "--material".into(),
                "visco".into(),
                "--relaxation-strength".into(),
                "0.3".into(),
            ],
            "relaxation_strength",
        ),
        (vec!["--friction".into(), "3".into()], "--friction"),
        (
            vec!["--friction-velocity".into(), "0".into()],
            "--friction-velocity",
        ),
    ];
    for (args, field) in cases {
        let out = larynx()
            .arg("simulate")
            .args(&args)
            .arg("--out")
            .arg(dir)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(field), "{args:?}: must name {field}: {err}");
        assert_eq!(
            std::fs::read_to_string(dir.join("timeseries.csv")).unwrap(),
            "previous\n"
        );
    }
    let out = larynx()
        .args(["simulate", "--case", "medium", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_printed_default_patient_is_accepted_and_reproduces_the_default_run() {
    let tmp = tempdir();
    let dir = tmp.path();
    let json = larynx().arg("patient").output().unwrap().stdout;
    std::fs::write(dir.join("p.json"), &json).unwrap();
    let run = |extra: &[&std::ffi::OsStr], out: &std::path::Path| {
        let o = larynx()
            .args(["simulate", "--no-figures", "--out"])
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(out.join("timeseries.csv")).unwrap()
    };
    let a = run(&[], &dir.join("a"));
    let p = dir.join("p.json");
    let b = run(&["--patient".as_ref(), p.as_os_str()], &dir.join("b"));
    assert_eq!(a, b);
}

/// The built binary depends on no build-tree path: from a current directory
/// outside the repository it prints the patient, runs the block and a
/// simulation into relative paths; and the bench's Python reference, which
/// needs the repository's scripts, is refused with exit code 2 naming the
/// missing file and --repo, without creating anything.
#[test]
fn the_binary_runs_from_a_directory_outside_the_repository() {
    let tmp = tempdir();
    let cwd = tmp.path();
    let run = |args: &[&str]| {
        let out = larynx().current_dir(cwd).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    let patient = run(&["patient"]);
    assert!(String::from_utf8_lossy(&patient.stdout).contains("cords_length_m"));
    run(&["block", "--steps", "2", "--out", "block.csv"]);
    let rows = csv_rows(&cwd.join("block.csv"));
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[2]["step"], "2");
    run(&["simulate", "--case", "easy", "--out", "sim", "--no-figures"]);
    let rows = csv_rows(&cwd.join("sim/timeseries.csv"));
    assert_eq!(rows.len(), 18);
    assert_eq!(rows[17]["converged"], "true");
    assert!(cwd.join("sim/vtu/tongue.pvd").exists());

    let out = larynx()
        .current_dir(cwd)
        .args(["bench", "--only", "reference", "--out", "bench.md"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("scripts/requirements-bench.txt") && err.contains("--repo"),
        "{err}"
    );
    assert!(!cwd.join(".venv").exists() && !cwd.join("bench.md").exists());
}

/// `larynx bench --patients` takes built-in names or patient files; an
/// unknown one is refused before anything is measured, naming the field
/// and the built-in patients, and the output file is not written.
#[test]
fn bench_refuses_an_unknown_patient_before_measuring() {
    let dir = tempdir();
    let out = larynx()
        .current_dir(dir.path())
        .args([
            "bench",
            "--only",
            "runs",
            "--patients",
            "calibrated,nobody",
            "--out",
            "bench.md",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("patient") && err.contains("nobody") && err.contains("plausible-v1-faded"),
        "{err}"
    );
    assert!(!dir.path().join("bench.md").exists());
}

#[test]
fn help_lists_the_exit_codes() {
    let out = larynx().arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Exit codes:") && text.contains("5 an external tool"),
        "{text}"
    );
}

/// A failing external tool is exit code 5, not a usage error: a checkout
/// (`--repo`) whose venv's Python imports FElupe but whose reference script
/// fails, and one whose pip install fails (a stand-in `python` script; no
/// Python is run).
#[cfg(unix)]
#[test]
fn a_failing_python_reference_is_an_external_tool_error() {
    use std::os::unix::fs::PermissionsExt;
    for (name, python) in [
        (
            "reference script fails",
            "#!/bin/sh\ncase \"$1\" in -c) exit 0;; *) echo 'felupe exploded' >&2; exit 1;; esac\n",
        ),
        (
            "pip install fails",
            "#!/bin/sh\ncase \"$1\" in -c) exit 1;; -m) echo 'no network' >&2; exit 1;; *) exit 0;; esac\n",
        ),
    ] {
        let tmp = tempdir();
        let repo = tmp.path();
        std::fs::create_dir_all(repo.join("scripts")).unwrap();
        std::fs::create_dir_all(repo.join(".venv/bin")).unwrap();
        std::fs::write(repo.join("scripts/reference_block.py"), "").unwrap();
        std::fs::write(repo.join("scripts/requirements-bench.txt"), "").unwrap();
        let py = repo.join(".venv/bin/python");
        std::fs::write(&py, python).unwrap();
        std::fs::set_permissions(&py, std::fs::Permissions::from_mode(0o755)).unwrap();
        let out = larynx()
            .current_dir(repo)
            .args(["bench", "--only", "reference", "--repeats", "1", "--repo"])
            .arg(repo)
            .args(["--out", "bench.md"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(5), "{name}: {err}");
        assert!(
            err.contains("reference_block.py") || err.contains("pip install"),
            "{name}: {err}"
        );
    }
}
