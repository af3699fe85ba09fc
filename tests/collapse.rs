//! A collapse is named whatever the eye point (issue 10, robustness): the
//! tongue gives way under the blade when the sight line from the bare upper
//! incisors runs past the cords, and a step from such an equilibrium that
//! finds none is `Error::Collapse` after a few cuts. In the difficult case
//! the eye is the prosthesis tip, whose view can stay below the cords while
//! the tongue already gives way; before this test the collapse rule read
//! that view, and the study's softest difficult runs ended after 22–24
//! increment cuts as failures (docs/reproduction/calibrated-v2-full: 2 runs;
//! calibrated-v3-full: 17).

use laryngoscopy::error::Error;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters};

/// The paper's coarse increments up to the peak (2.75, 5.5, 8.25, 11 s).
const INCREMENTS: [f64; 4] = [2.75, 5.5, 8.25, 11.0];

/// Viscoelastic τ = 1 s, g∞ = 0.7, at 1e6 dyn/cm² (1e5 Pa) with the paper's
/// coarse increments and a 44 N curve: one of the two failed study runs of
/// `calibrated-v2`, the default of sessions 9 to 11 (`visco-1-increments`,
/// difficult, 1e6, 44 N). With today's default the prosthesis tip's view
/// runs past the cords too in this run, so the case that the bare
/// incisors' sight line alone tells is `calibrated-v2`'s.
fn soft(prosthesis_thickness_m: f64) -> (Model, Vec<(f64, f64)>) {
    let params = ModelParameters {
        material: MaterialKind::Viscoelastic,
        relaxation_time_s: 1.0,
        long_term_ratio: 0.7,
        stiffness_pa: 1e5,
        prosthesis_thickness_m,
        ..ModelParameters::default()
    };
    let curve = paper_curve(44.0, 20).unwrap();
    let steps = INCREMENTS.iter().map(|&t| (t, curve.eval(t))).collect();
    let patient = Patient::builtin("calibrated-v2").unwrap();
    (Model::new(patient, params).unwrap(), steps)
}

/// Runs the steps until the first error; the last outputs and the error.
fn until_failure(m: &mut Model, steps: &[(f64, f64)]) -> Option<Error> {
    for &(t, f) in steps {
        if let Err(e) = m.step(t, f) {
            return Some(e);
        }
    }
    None
}

#[test]
fn a_difficult_case_collapse_is_named_from_the_bare_incisors_view() {
    let (mut m, steps) = soft(0.015);
    let e = until_failure(&mut m, &steps).expect("the soft tongue gives way before 44 N");
    let last = *m.outputs();
    let bare = m
        .bare_incisor_view()
        .unwrap()
        .expect("a prosthesis moves the eye");
    let cords = m.cords();
    eprintln!(
        "{e}\nprosthesis-tip view {:.3} cm, bare-incisor view {:.3} cm",
        last.view_m * 100.0,
        bare.reported(&cords) * 100.0
    );
    assert!(
        !last.view_beyond_cords,
        "the prosthesis tip's view stays below the cords: {last:?}"
    );
    assert!(
        bare.beyond_cords,
        "the bare incisors' view is past the cords"
    );
    match e {
        Error::Collapse {
            from_bare_incisors,
            view_cm,
            last_time,
            ..
        } => {
            assert!(from_bare_incisors);
            assert_eq!(last_time, last.time_s);
            assert!((view_cm - bare.reported(&cords) * 100.0).abs() < 1e-12);
        }
        other => panic!("expected a named collapse, got {other}"),
    }
}

#[test]
fn an_easy_case_collapse_is_named_from_its_own_view() {
    let (mut m, steps) = soft(0.0);
    assert!(
        m.bare_incisor_view().unwrap().is_none(),
        "no prosthesis: one eye"
    );
    let e = until_failure(&mut m, &steps).expect("the soft tongue gives way before 44 N");
    let last = *m.outputs();
    assert!(last.view_beyond_cords, "{last:?}");
    match e {
        Error::Collapse {
            from_bare_incisors,
            view_cm,
            ..
        } => {
            assert!(!from_bare_incisors);
            assert_eq!(view_cm, last.view_m * 100.0);
        }
        other => panic!("expected a named collapse, got {other}"),
    }
}

/// Viscoelastic τ = 1 s, g∞ = 0.3, 2.25e6 dyn/cm² (2.25e5 Pa), the 52 N
/// curve in 1-s steps, easy case: one of `calibrated-v3`'s two failed
/// study runs, and the same run of today's default. The view runs past the
/// cords from 5 s; the step to 10 s still converges, with the blade turned
/// beyond 100° and the sight line over the folded tongue back below the
/// cords; the step after it finds no equilibrium. Before the collapse was
/// remembered, that step took the full budget of cuts (19, a minute) and
/// ended as a numerical failure.
fn folding() -> (Model, Vec<(f64, f64)>) {
    let params = ModelParameters {
        material: MaterialKind::Viscoelastic,
        relaxation_time_s: 1.0,
        long_term_ratio: 0.3,
        stiffness_pa: 2.25e5,
        ..ModelParameters::default()
    };
    let curve = paper_curve(52.0, 20).unwrap();
    let steps = (1..=11).map(|k| (k as f64, curve.eval(k as f64))).collect();
    (Model::new(Patient::default(), params).unwrap(), steps)
}

#[test]
fn a_collapse_stays_named_when_the_view_over_the_folded_tongue_comes_back_below_the_cords() {
    let (mut m, steps) = folding();
    let mut first_past = None;
    let mut before_last = None;
    let mut failure = None;
    for &(t, f) in &steps {
        let snap = m.snapshot_bytes();
        match m.step(t, f) {
            Ok(o) => {
                if o.view_beyond_cords && first_past.is_none() {
                    first_past = Some(o.time_s);
                }
                before_last = Some(snap);
            }
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    let e = failure.expect("the tongue gives way before the peak");
    let last = *m.outputs();
    eprintln!(
        "{e}\nlast equilibrium: t = {} s, view {:.3} cm, blade {:.1}°",
        last.time_s,
        last.view_m * 100.0,
        last.blade_angle_rad.to_degrees()
    );
    let first_past = first_past.expect("the view runs past the cords");
    assert!(
        !last.view_beyond_cords && m.bare_incisor_view().unwrap().is_none(),
        "the last equilibrium's view is back below the cords: {last:?}"
    );
    assert!(
        last.blade_angle_rad.to_degrees() > 90.0,
        "over a folded tongue: {last:?}"
    );
    let Error::Collapse {
        past_cords_since,
        last_time,
        view_cm,
        from_bare_incisors,
        ..
    } = e
    else {
        panic!("expected a named collapse, got {e}");
    };
    assert_eq!(
        past_cords_since, first_past,
        "the first equilibrium past them"
    );
    assert_eq!(last_time, last.time_s);
    assert_eq!(view_cm, last.view_m * 100.0);
    assert!(!from_bare_incisors);

    // the memory is part of the state: a model restored to the equilibrium
    // before the last one takes the same two steps to the same collapse
    let (mut r, _) = folding();
    r.restore_bytes(&before_last.expect("two equilibria"))
        .unwrap();
    let resumed: Vec<_> = steps
        .iter()
        .filter(|(t, _)| *t > r.outputs().time_s)
        .copied()
        .collect();
    match until_failure(&mut r, &resumed) {
        Some(Error::Collapse {
            past_cords_since: again,
            ..
        }) => assert_eq!(again, past_cords_since),
        other => panic!("expected the same collapse, got {other:?}"),
    }
}

/// After a success the increment doubles and is clipped at the step's end,
/// so halving it after a failure can give the very increment that has just
/// failed; solved again from the same state it fails the same way. Such a
/// repeat is counted as a cut and not solved (`SolverStats::
/// repeats_skipped`, issue 14). The collapse is the one the solver found
/// when it solved the repeats: linear, 1e5 Pa, 44 N, the easy case on the
/// default patient gives way at 8.875 s under 40.0 N, past the cords since
/// 6 s (measured before the change, session 13; the study's run #100).
#[test]
fn an_increment_equal_to_the_one_that_just_failed_is_not_solved_again() {
    let params = ModelParameters {
        material: MaterialKind::Linear,
        stiffness_pa: 1e5,
        ..ModelParameters::default()
    };
    let mut m = Model::new(Patient::default(), params).unwrap();
    let curve = paper_curve(44.0, 20).unwrap();
    let mut failure = None;
    for k in 1..=17 {
        let t = k as f64;
        if let Err(e) = m.step(t, curve.eval(t)) {
            failure = Some(e);
            break;
        }
    }
    let e = failure.expect("the soft tongue gives way under 44 N");
    let Error::Collapse {
        past_cords_since,
        time,
        force_n,
        last_time,
        ..
    } = e
    else {
        panic!("expected a named collapse, got {e}");
    };
    assert_eq!((past_cords_since, last_time), (6.0, 8.0), "{e}");
    assert_eq!(time, 8.875, "{e}");
    assert!((force_n - 40.0).abs() < 0.05, "{e}");
    let skipped = m.solver_stats().repeats_skipped;
    eprintln!("{e}; repeats skipped: {skipped}");
    assert!(skipped >= 1, "the collapse's cutting met a repeat");
}
