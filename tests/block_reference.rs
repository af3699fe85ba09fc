//! The tongue block against FElupe, an independent finite-element code,
//! without Python at test time: FElupe's values were computed once and
//! stored, with the versions and the command that gave them, in
//! `tests/data/felupe_block.csv`. This test solves the same three cases
//! (`larynx bench`, table 5) with the engine, with both its full Newton
//! (`larynx block`) and its quasi-Newton solver (the bench's), and compares
//! u_z at the centre of the top face.
//!
//! Tolerance: [`REL_TOL`] = 1e-9 relative. The two codes solve the same
//! discrete equations (Q1/P0, the same mesh, material and load steps), so
//! they agree to the Newton stopping tolerances, not to a discretisation
//! error: the stored values differ from full Newton by about 1e-15 and from
//! quasi-Newton by about 5e-11 (the bench's table 5). 1e-9 leaves an order of
//! magnitude above the latter for the stopping tests and the rounding of
//! other machines' sparse factorisations, while a change of the
//! discretisation, the material or the load fails by orders of magnitude
//! (ν = 0.49 → 0.4901 alone moves u_z by 5e-5 relative).

use laryngoscopy::engine::block::{solve_elastic, BlockSpec};
use laryngoscopy::engine::solver::SolverSettings;

/// Relative tolerance of the comparison (module documentation).
const REL_TOL: f64 = 1e-9;

#[derive(Debug, serde::Deserialize)]
struct FelupeRow {
    c01_ratio: f64,
    load: String,
    steps: usize,
    uz_top_centre_m: f64,
    felupe_iterations: usize,
}

fn felupe_rows() -> Vec<FelupeRow> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/felupe_block.csv");
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    r.deserialize()
        .collect::<Result<Vec<FelupeRow>, _>>()
        .expect("the stored FElupe values parse")
}

#[test]
fn the_stored_file_holds_the_three_cases_of_the_bench() {
    let rows = felupe_rows();
    assert_eq!(rows.len(), 3);
    assert!(rows
        .iter()
        .all(|r| r.steps == 10 && r.felupe_iterations > 0));
    assert!(rows
        .iter()
        .any(|r| r.c01_ratio == 0.5 && r.load == "follower"));
    assert!(rows
        .iter()
        .any(|r| r.c01_ratio == 0.0 && r.load == "follower"));
    assert!(rows.iter().any(|r| r.c01_ratio == 0.0 && r.load == "dead"));
}

#[test]
fn the_block_agrees_with_felupe_to_1e_9_relative() {
    for row in felupe_rows() {
        let follower = match row.load.as_str() {
            "follower" => true,
            "dead" => false,
            other => panic!("unknown load {other}"),
        };
        for (solver_name, solver) in [
            ("full Newton", SolverSettings::default()),
            ("quasi-Newton", SolverSettings::quasi_newton()),
        ] {
            let spec = BlockSpec {
                c01_ratio: row.c01_ratio,
                follower,
                solver,
                ..BlockSpec::default()
            };
            let rows = solve_elastic(spec, row.steps).expect("the block converges");
            let uz = rows.last().expect("steps").uz_top_centre;
            let rel = (uz - row.uz_top_centre_m).abs() / row.uz_top_centre_m.abs();
            eprintln!(
                "C01/C10 = {}, {} pressure, {solver_name}: engine {uz:e} m, FElupe {:e} m, relative {rel:.1e}",
                row.c01_ratio, row.load, row.uz_top_centre_m
            );
            assert!(
                rel <= REL_TOL,
                "C01/C10 = {}, {} pressure, {solver_name}: engine {uz:e} m vs FElupe {:e} m (relative {rel:.2e} > {REL_TOL:e})",
                row.c01_ratio,
                row.load,
                row.uz_top_centre_m
            );
        }
    }
}
