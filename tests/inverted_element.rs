//! Finite outputs (issue 13): an element driven to det **F** ≤ 0 is
//! detected and the step refused, never returned as a result.
//!
//! Fault injection: the default tongue under 20 N, then a jump to 10 kN
//! (the largest accepted load) in one step with the solver's safeguards
//! against inversion switched off (no line search, no
//! increment cutting, no trust region on the rigid-body angles), so the
//! first Newton update pushes elements through themselves. The element
//! kernel's det **F** check (`KernelError::Inverted`, J ≤ 0 at a Gauss
//! point) refuses the iterate; the step fails with a typed
//! [`Error::NoConvergence`] whose reason names the inverted element, which
//! the FMU maps to fmi2Discard in `fmi2DoStep` (and logs its message), and
//! the model keeps its last good state: the same outputs, all finite.

use laryngoscopy::error::{Divergence, Error};
use laryngoscopy::fmi2::generic::component::map_error;
use laryngoscopy::fmi2::generic::types::{fmi2Discard, fmi2Error};
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::{Model, ModelParameters};

fn loaded() -> Model {
    let mut m = Model::new(Patient::default(), ModelParameters::default()).unwrap();
    for k in 1..=4 {
        m.step(k as f64, 5.0 * k as f64).unwrap();
    }
    m
}

#[test]
fn an_inverted_element_is_refused_and_the_last_good_state_kept() {
    let mut m = loaded();
    let before = *m.outputs();
    assert!(before.converged);
    let guarded = m.solver_settings();
    let mut s = guarded;
    s.line_search_max = 0;
    s.max_cuts = 0;
    s.max_rotation_increment = f64::INFINITY;
    m.set_solver_settings(s);
    let r = m.step(5.0, 1.0e4).copied();
    let e = match r {
        Err(e) => e,
        Ok(o) => panic!("an absurd unguarded step was accepted: {o:?}"),
    };
    let msg = e.to_string();
    println!("refused: {msg}");
    match &e {
        Error::NoConvergence { reason, .. } => assert!(
            matches!(
                reason,
                Divergence::InvertedInLineSearch | Divergence::Kernel(_)
            ),
            "the reason is the inverted element: {reason:?}"
        ),
        other => panic!("expected NoConvergence for an inverted element, got {other:?}"),
    }
    assert!(
        msg.contains("inverted"),
        "the logged reason names it: {msg}"
    );
    assert_eq!(map_error("fmi2DoStep", &e), fmi2Discard);
    assert_eq!(map_error("fmi2GetDerivatives", &e), fmi2Discard);
    assert_eq!(map_error("fmi2SetReal", &e), fmi2Error);
    // the last good state is kept, and every output is finite
    assert_eq!(*m.outputs(), before);
    assert_eq!(m.time(), 4.0);
    let o = m.outputs();
    for (name, v) in [
        ("view", o.view_m),
        ("blade_angle", o.blade_angle_rad),
        ("blade_force", o.blade_force_n),
    ] {
        assert!(v.is_finite(), "{name} = {v}");
    }
    // with the safeguards back, a small step from the kept state converges
    m.set_solver_settings(guarded);
    let o = *m.step(5.0, 21.0).unwrap();
    assert!(o.converged && o.view_m.is_finite());
}
