//! Bounded failure time (issue 13): a step the solver cannot carry fails
//! within the Newton-iteration budget of the step
//! (`SolverSettings::max_step_iterations`, the FMU's `max_step_iterations`
//! with its start value), the model left exactly as it was, and a smaller
//! step then succeeds. The wall times are printed (`--nocapture`), not
//! asserted; docs/failure_time.md records them.

use laryngoscopy::error::{Divergence, Error};
use laryngoscopy::fmi2::settings::STEP_ITERATION_BUDGET;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::{Model, ModelParameters};
use std::time::Instant;

/// The model at equilibrium under `force` N at t = 10 s, reached in ten
/// 1-s steps without a budget, then given the FMU's budget. (The
/// calibrated default gives way near 84 N in 10-N steps, a named collapse;
/// `calibrated-v2`, the default of sessions 9 to 11, near 122 N; the old
/// default, `plausible-v1-faded`, near 163 N.)
fn loaded(params: ModelParameters, force: f64) -> Model {
    let mut m = Model::new(Patient::default(), params).unwrap();
    for k in 1..=10 {
        m.step(k as f64, force * k as f64 / 10.0).unwrap();
    }
    let mut s = m.solver_settings();
    s.max_step_iterations = STEP_ITERATION_BUDGET;
    m.set_solver_settings(s);
    m
}

/// One fault-injected 1-s step from t = 10 s to `force_end`: it fails
/// within the budget (the budget is the reason), the state is kept, and a
/// step of 1/64 s along the same ramp then converges.
fn fails_within_the_budget(mut m: Model, force_end: f64, what: &str) {
    let before = *m.outputs();
    let f0 = before.blade_force_n;
    let iters0 = m.solver_stats().iterations;
    let t = Instant::now();
    let r = m.step(11.0, force_end).copied();
    let wall = t.elapsed().as_secs_f64();
    let spent = m.solver_stats().iterations - iters0;
    println!("{what}: {wall:.3} s wall, {spent} Newton iterations, {r:?}");
    match r {
        Err(Error::NoConvergence {
            reason: Divergence::IterationBudget { budget },
            ..
        }) => assert_eq!(budget, STEP_ITERATION_BUDGET),
        other => panic!("{what}: expected the budget to stop the step, got {other:?}"),
    }
    assert!(spent <= STEP_ITERATION_BUDGET, "{what}: {spent} iterations");
    assert_eq!(*m.outputs(), before, "{what}: the last good state is kept");
    // the master's retry: halve the step along the same ramp until it is
    // accepted (each refused attempt within the budget, the state kept)
    let mut h = 0.5;
    let o = loop {
        let t = Instant::now();
        match m.step(10.0 + h, f0 + (force_end - f0) * h).copied() {
            Ok(o) => break o,
            Err(e) => {
                println!("{what}: h = {h}: {:.3} s, {e}", t.elapsed().as_secs_f64());
                assert_eq!(*m.outputs(), before, "{what}: the state is kept");
                h *= 0.5;
                assert!(h >= 0.5f64.powi(14), "{what}: no step accepted");
            }
        }
    };
    println!("{what}: accepted h = {h}");
    // the blade moved (the view may sit at its anterior-wall bound, 2.8 cm,
    // before and after: past the cords at 200 N)
    assert!(
        o.converged && o.blade_angle_rad != before.blade_angle_rad,
        "{what}: {o:?}"
    );
}

/// 75 N (1.44 times the paper's largest peak; the view held at the
/// anterior larynx wall) -> 10 kN in one step.
#[test]
fn absurd_load_fails_within_the_budget() {
    fails_within_the_budget(
        loaded(ModelParameters::default(), 75.0),
        1.0e4,
        "75 N -> 10 kN",
    );
}

/// A tiny stiffness (1 kPa, 300 times softer than the start value),
/// unloaded: 0 -> 35 N (the paper's peak) in one step.
#[test]
fn tiny_stiffness_fails_within_the_budget() {
    let p = ModelParameters {
        stiffness_pa: 1.0e3,
        ..ModelParameters::default()
    };
    fails_within_the_budget(loaded(p, 0.0), 35.0, "stiffness 1 kPa, 0 -> 35 N");
}
