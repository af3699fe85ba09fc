//! Issue 14's guard for the speed work: every view of a 40-run subset of
//! the 800-run study (`larynx study --runs 40`, spread over every material,
//! force, case and stiffness) equals the one pinned before the performance
//! changes to 1e-6 m, on today's default patient and on the default before
//! issue 10 (`plausible-v1-faded`, the patient of issue 14's baseline). A
//! run's status (converged, failed, past the cords) must not change either.
//!
//! The pinned files, `tests/data/reference/study_subset40_<patient>.csv`,
//! hold the index, the view at 11 s and the error column of each run; they
//! were written by this test with `LARYNX_BLESS=1` before any solver or
//! assembly change of issue 14. 1e-6 m is the tolerance: a solver
//! change within the Newton stopping tolerances moves a view by about
//! 1e-9 m, while a change of the discrete equations (material, mesh,
//! contact) moves it by 1e-5 m or more.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Largest allowed change of a view, m (module documentation).
const VIEW_TOL_M: f64 = 1e-6;

fn reference(patient: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/reference")
        .join(format!("study_subset40_{patient}.csv"))
}

/// index → (view in m or None, whether the run failed, view past the cords).
type Views = BTreeMap<usize, (Option<f64>, bool, String)>;

fn read(path: &Path) -> Views {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let h = r.headers().unwrap().clone();
    let col = |name: &str| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("column {name}"))
    };
    let (i, v, b, e) = (
        col("index"),
        col("view_m"),
        col("view_beyond_cords"),
        col("error"),
    );
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            (
                rec[i].parse().unwrap(),
                (rec[v].parse().ok(), !rec[e].is_empty(), rec[b].to_string()),
            )
        })
        .collect()
}

fn check(patient: &str) {
    let dir = std::env::temp_dir().join(format!("larynx-study40-{patient}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("study.csv");
    let status = Command::new(env!("CARGO_BIN_EXE_larynx"))
        .args(["study", "--runs", "40", "--patient", patient, "--out"])
        .arg(&out)
        .output()
        .expect("larynx runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let path = reference(patient);
    if std::env::var_os("LARYNX_BLESS").is_some() {
        let full = std::fs::read_to_string(&out).unwrap();
        let mut w = String::from("index,view_m,view_beyond_cords,error\n");
        let mut r = csv::Reader::from_reader(full.as_bytes());
        let h = r.headers().unwrap().clone();
        let col = |name: &str| h.iter().position(|c| c == name).unwrap();
        for rec in r.records() {
            let rec = rec.unwrap();
            let err = rec[col("error")].replace('"', "'");
            w.push_str(&format!(
                "{},{},{},\"{}\"\n",
                &rec[col("index")],
                &rec[col("view_m")],
                &rec[col("view_beyond_cords")],
                err
            ));
        }
        std::fs::write(&path, w).unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let now = read(&out);
    let pinned = read(&path);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(now.len(), 40);
    assert_eq!(
        now.keys().collect::<Vec<_>>(),
        pinned.keys().collect::<Vec<_>>(),
        "the same 40 runs"
    );
    let mut worst = 0.0f64;
    for (k, (v, failed, beyond)) in &now {
        let (pv, pfailed, pbeyond) = &pinned[k];
        assert_eq!(
            failed, pfailed,
            "run {k}: failed {failed}, pinned {pfailed}"
        );
        assert_eq!(beyond, pbeyond, "run {k}: view past the cords");
        match (v, pv) {
            (Some(a), Some(b)) => {
                let d = (a - b).abs();
                worst = worst.max(d);
                assert!(
                    d <= VIEW_TOL_M,
                    "run {k}: view {a} m, pinned {b} m ({d:e} m)"
                );
            }
            (None, None) => {}
            _ => panic!("run {k}: view {v:?}, pinned {pv:?}"),
        }
    }
    eprintln!("{patient}: 40 runs, largest view change {worst:e} m");
}

#[test]
fn study_subset_views_on_the_default_are_unchanged_to_a_micrometre() {
    check("calibrated");
}

#[test]
fn study_subset_views_on_the_old_default_are_unchanged_to_a_micrometre() {
    check("plausible-v1-faded");
}
