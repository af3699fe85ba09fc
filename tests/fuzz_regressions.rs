//! Regression tests of the inputs the fuzzers found (docs/fuzzing.md,
//! "Findings"), each named after its libFuzzer artifact.
#![allow(non_snake_case)]

use laryngoscopy::controller::{HandForceController, Parameters, MAX_SUBSTEP, MAX_SUBSTEPS};
use laryngoscopy::fmi2::hand_force_controller::model_description::GUID as CONTROLLER_GUID;
use laryngoscopy::fmi2::shell::*;
use std::ffi::CString;
use std::time::{Duration, Instant};

mod common;
use common::quiet_callbacks as callbacks;

/// fuzz/artifacts/fmi_calls/timeout-cd621260c32cb4acabb969b1a9984c07c10cc44a
/// (kept as the seed fuzz/corpus/fmi_calls/timeout_controller_huge_step): a
/// HandForceController without a stop time (stopTimeDefined = false) and
/// fmi2DoStep with h = 1e300 looped over ⌈h / 1 ms⌉ substeps (saturated to
/// 2⁶⁴) and never returned. Now any step longer than MAX_SUBSTEPS substeps
/// (1,000 s) is refused at once with fmi2Error, and the longest accepted
/// one returns in well under a second.
#[test]
fn fmi_calls_timeout_controller_huge_step() {
    let longest = MAX_SUBSTEPS * MAX_SUBSTEP;
    assert_eq!(longest, 1000.0);
    for (h, ok) in [
        (1e300, false),
        (1e6, false),
        (longest * (1.0 + 1e-9), false),
        (longest, true),
    ] {
        let cb = callbacks();
        let guid = CString::new(CONTROLLER_GUID).unwrap();
        let c = fmi2Instantiate(
            c"huge_step".as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            fmi2False,
            fmi2False,
        );
        assert!(!c.is_null());
        assert_eq!(
            fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0),
            fmi2OK
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        let t0 = Instant::now();
        let s = fmi2DoStep(c, 0.0, h, fmi2True);
        let took = t0.elapsed();
        assert_eq!(s, if ok { fmi2OK } else { fmi2Error }, "h = {h:e}");
        assert!(took < Duration::from_secs(2), "h = {h:e} took {took:?}");
        fmi2FreeInstance(c);
    }
    // The error names the argument and the allowed range.
    let mut ctrl = HandForceController::new(Parameters {
        target_view: 0.016,
        proportional_gain: 500.0,
        integral_gain: 250.0,
        force_limit: 52.0,
        force_rate_limit: 10.0,
        neuromuscular_time_constant: 0.1,
        initial_force: 0.0,
    })
    .unwrap();
    let e = ctrl.step(0.0, 1e300).unwrap_err().to_string();
    assert!(
        e.contains("communicationStepSize") && e.contains("≤ 1000 s"),
        "{e}"
    );
}
