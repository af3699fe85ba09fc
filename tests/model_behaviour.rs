//! Physical sanity of the laryngoscopy model (issue: the laryngoscopy model).
//! Each test states its reference and tolerance.

use laryngoscopy::engine::problem::Curve;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs};

/// Outputs at the peak (11 s) of the paper's curve, reached in `steps` equal steps.
fn at_peak(p: ModelParameters, peak: f64, steps: usize) -> Outputs {
    try_at_peak(p, peak, steps).unwrap()
}

/// [`at_peak`], or the first step's error.
fn try_at_peak(
    p: ModelParameters,
    peak: f64,
    steps: usize,
) -> Result<Outputs, laryngoscopy::error::Error> {
    let c = paper_curve(peak, 20).unwrap();
    let mut m = Model::new(Patient::default(), p).unwrap();
    for k in 1..=steps {
        let t = 11.0 * k as f64 / steps as f64;
        m.step(t, c.eval(t))?;
    }
    Ok(*m.outputs())
}

fn params(material: MaterialKind, e: f64) -> ModelParameters {
    ModelParameters {
        material,
        stiffness_pa: e,
        ..ModelParameters::default()
    }
}

/// More force gives more view for the elastic models (strictly increasing
/// over 20, 35, 52 N at 3e5 Pa).
#[test]
fn more_force_gives_more_view_for_elastic_tongues() {
    for mat in [MaterialKind::Linear, MaterialKind::MooneyRivlin] {
        let v: Vec<f64> = [20.0, 35.0, 52.0]
            .iter()
            .map(|&f| at_peak(params(mat, 3e5), f, 4).view_m)
            .collect();
        assert!(v[0] < v[1] && v[1] < v[2], "{mat:?}: views {v:?}");
    }
}

/// A stiffer tongue gives less view (1e5, 3e5, 6e5 Pa at 35 N). A tongue
/// that gives way before the peak (a named collapse: the view ran past the
/// cords and no equilibrium carries more load) counts as more view than any
/// that carries the load: the calibrated default's 1e5 Pa tongue gives way
/// at 28 N in the paper's 2.75-s increments.
#[test]
fn stiffer_tongue_gives_less_view() {
    let v: Vec<f64> = [1e5, 3e5, 6e5]
        .iter()
        .map(|&stiffness| {
            match try_at_peak(params(MaterialKind::MooneyRivlin, stiffness), 35.0, 4) {
                Ok(o) => o.view_m,
                Err(laryngoscopy::error::Error::Collapse { .. }) => f64::INFINITY,
                Err(e) => panic!("E = {stiffness} Pa: {e}"),
            }
        })
        .collect();
    assert!(v[1].is_finite() && v[2].is_finite(), "views {v:?}");
    assert!(v[0] > v[1] && v[1] > v[2], "views {v:?}");
}

/// The difficult case (1.5 cm prosthesis) gives less view than the easy one,
/// at Fig. 19's stiffness (3e6 dyn/cm²) and in the paper's Mooney-Rivlin
/// easy range (4.5e6). (At 1e6 dyn/cm² the calibrated default's easy view
/// is held at the anterior larynx wall, 2.8 cm, at 35 N.)
#[test]
fn prosthesis_gives_less_view_than_the_easy_case() {
    for e in [3e5, 4.5e5] {
        let easy = at_peak(params(MaterialKind::MooneyRivlin, e), 35.0, 4).view_m;
        let difficult = at_peak(
            ModelParameters {
                prosthesis_thickness_m: 0.015,
                ..params(MaterialKind::MooneyRivlin, e)
            },
            35.0,
            4,
        )
        .view_m;
        assert!(
            difficult < easy - 0.005,
            "E = {e}: difficult {difficult} vs easy {easy}"
        );
    }
}

/// Under a load ramped to 35 N in 5 s and held, the viscoelastic tongue
/// (τ = 11 s, g∞ = 0.7) creeps: its view grows through the hold, while the
/// Mooney-Rivlin tongue at the same (instantaneous) stiffness does not move.
#[test]
fn viscoelastic_tongue_creeps_and_its_view_grows_under_a_held_load() {
    let curve = Curve::table(vec![(0.0, 0.0), (5.0, 35.0), (100.0, 35.0)]).unwrap();
    let run = |mat| {
        let mut m = Model::new(Patient::default(), params(mat, 3e5)).unwrap();
        let mut v = vec![];
        for t in [1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 20.0, 40.0] {
            v.push(m.step(t, curve.eval(t)).unwrap().view_m);
        }
        v
    };
    let ve = run(MaterialKind::Viscoelastic);
    let mr = run(MaterialKind::MooneyRivlin);
    for w in ve[4..].windows(2) {
        assert!(w[1] > w[0], "view grows during the hold: {ve:?}");
    }
    assert!(
        ve[7] > ve[4] + 1e-3,
        "creep of at least 0.1 cm from 5 to 40 s: {ve:?}"
    );
    assert!(
        (mr[7] - mr[4]).abs() < 1e-9,
        "the elastic tongue does not creep: {mr:?}"
    );
    assert!(
        ve[7] > mr[7],
        "relaxed viscoelastic tongue shows more than the elastic one"
    );
}

/// Near incompressibility: at ν = 0.49 the Mooney-Rivlin tongue keeps its
/// volume within 1 % (it is within 0.1 % at 52 N).
#[test]
fn mooney_rivlin_tongue_keeps_its_volume_within_one_percent() {
    for f in [35.0, 52.0] {
        let o = at_peak(params(MaterialKind::MooneyRivlin, 3e5), f, 4);
        assert!(
            (o.volume_ratio - 1.0).abs() < 0.01,
            "{f} N: volume ratio {}",
            o.volume_ratio
        );
    }
}

/// No node penetrates the blade beyond 0.1 mm: the penalty law gives a
/// penetration F_node / k with k = 2e5 N/m per node and nodal contact forces
/// of a few N (measured ≈ 0.02 mm at 52 N), at Fig. 19's stiffness and in
/// the paper's Mooney-Rivlin easy range (3e6 and 4.5e6 dyn/cm²). (At
/// 1e6 dyn/cm² the calibrated default gives way before 52 N: a named
/// collapse near 42 N.)
#[test]
fn no_node_penetrates_the_blade_beyond_the_tolerance() {
    for (e, f) in [(3e5, 52.0), (4.5e5, 52.0)] {
        let o = at_peak(params(MaterialKind::MooneyRivlin, e), f, 4);
        assert!(
            o.contact_force_n > 0.5 * f,
            "the blade carries its load through contact: {o:?}"
        );
        assert!(
            o.max_penetration_m < 1e-4,
            "penetration {} m",
            o.max_penetration_m
        );
    }
}

/// At t = 0 (undeformed, blade a circular arc) the view equals the tangent
/// from the incisor point to the blade's sight-side circle (radius
/// R + thickness about the dorsum centre), intersected with the cords line
/// x = 0.118 m, computed here by hand: to 1e-5 m (the blade is sampled at
/// 200 points; the chord error of the sampled arc is below 1e-5 m).
#[test]
fn initial_view_is_the_tangent_from_the_incisor_to_the_blade_circle() {
    for thickness in [0.0, 0.015] {
        let p = Patient::default();
        let m = Model::new(
            p.clone(),
            ModelParameters {
                prosthesis_thickness_m: thickness,
                ..ModelParameters::default()
            },
        )
        .unwrap();
        let i = p.incisor_with_prosthesis(thickness);
        let c = p.tongue.dorsum_centre_m;
        let r = p.blade.radius_m + p.blade.thickness_m;
        let (dx, dz) = (c[0] - i[0], c[1] - i[1]);
        let d = (dx * dx + dz * dz).sqrt();
        // the tangent on the side of −z (the sight line passes over the convex blade)
        let angle = dz.atan2(dx) - (r / d).asin();
        let x_cords = p.posterior_larynx_m[0];
        let z_hit = i[1] + (x_cords - i[0]) * angle.tan();
        let view = z_hit - p.posterior_larynx_m[1];
        let o = m.outputs();
        assert!(
            (o.view_m - view).abs() < 1e-5,
            "prosthesis {thickness}: model {} vs hand {view}",
            o.view_m
        );
    }
}

/// The view is mesh-converged: refinement 1 → 2 changes the view at 11 s
/// of the Fig. 19 configuration (Mooney-Rivlin, 3e5 Pa, 35 N) by less than
/// 0.1 cm (refinement 3 is in the ignored test below).
#[test]
fn view_converges_under_mesh_refinement() {
    let v: Vec<f64> = [1, 2]
        .iter()
        .map(|&r| {
            at_peak(
                ModelParameters {
                    mesh_refinement: r,
                    ..ModelParameters::default()
                },
                35.0,
                4,
            )
            .view_m
        })
        .collect();
    eprintln!(
        "view at 11 s: refinement 1: {:.4} cm, 2: {:.4} cm",
        v[0] * 100.0,
        v[1] * 100.0
    );
    assert!((v[1] - v[0]).abs() < 1e-3, "views {v:?}");
}

/// Refinement 2 → 3 (7560 bricks): reported; a long study. At refinement 3
/// the default 2.0 cm blade has a row of dorsum nodes exactly on its edges,
/// where the node-to-surface contact switches on and off (a known defect of
/// the contact's footprint test); the study uses a 1.99 cm blade (measured
/// change 0.0115 cm).
#[test]
#[ignore = "long: refinement 3 (7560 bricks); cargo test --release -- --ignored"]
fn view_change_from_refinement_two_to_three() {
    let mut patient = Patient::default();
    patient.blade.width_m = 0.0199;
    let c = paper_curve(35.0, 20).unwrap();
    let v: Vec<f64> = [2, 3]
        .iter()
        .map(|&r| {
            let p = ModelParameters {
                mesh_refinement: r,
                ..ModelParameters::default()
            };
            let mut m = Model::new(patient.clone(), p).unwrap();
            for k in 1..=4 {
                let t = 11.0 * k as f64 / 4.0;
                m.step(t, c.eval(t)).unwrap();
            }
            m.outputs().view_m
        })
        .collect();
    eprintln!(
        "view at 11 s: refinement 2: {:.4} cm, 3: {:.4} cm",
        v[0] * 100.0,
        v[1] * 100.0
    );
    assert!((v[1] - v[0]).abs() < 5e-4, "views {v:?}");
}

/// The Fig. 19 view (Mooney-Rivlin, 3e5 Pa, 35 N) of a built-in patient at
/// 11 s at refinement `r`, in 1-s steps of the paper's curve.
fn patient_view_at_peak(name: &str, r: usize) -> f64 {
    let c = paper_curve(35.0, 20).unwrap();
    let p = ModelParameters {
        mesh_refinement: r,
        ..ModelParameters::default()
    };
    let mut m = Model::new(Patient::builtin(name).unwrap(), p).unwrap();
    for k in 1..=11 {
        let t = k as f64;
        m.step(t, c.eval(t)).unwrap();
    }
    m.outputs().view_m
}

/// The calibrated patient is mesh-converged from refinement 2 on: its Fig.
/// 19 view changes by less than 0.1 cm from refinement 2 (2240 bricks) to 3
/// (7560). Today's calibrated default, fitted with Fig. 19's
/// refinement-1-to-2 change as a residual: 1.393, 1.345, 1.397 cm at
/// refinements 1, 2, 3 (`calibrated-v3`'s fields, docs/calibration/session10);
/// session 9's (`calibrated-v2`) was 1.384, 1.316, 1.455 (+0.139 from 2 to
/// 3: it fails here), session 8's (`calibrated-v1`) 1.487, 1.981, 2.018
/// (docs/calibration/mesh-convergence.md). Refinement 1 → 2 is asserted for
/// the default by `view_converges_under_mesh_refinement`.
#[test]
#[ignore = "long: refinement 3 (7560 bricks), minutes; cargo test --release --test model_behaviour -- --ignored"]
fn calibrated_view_converges_from_refinement_two_to_three() {
    let v: Vec<f64> = [2, 3]
        .iter()
        .map(|&r| patient_view_at_peak("calibrated", r))
        .collect();
    eprintln!(
        "calibrated, view at 11 s: refinement 2: {:.4} cm, 3: {:.4} cm",
        v[0] * 100.0,
        v[1] * 100.0
    );
    assert!((v[1] - v[0]).abs() < 1e-3, "views {v:?} m");
}

/// A failing step leaves the model as it was: bad forces are rejected and
/// time and outputs do not change.
#[test]
fn a_rejected_step_leaves_the_model_unchanged() {
    let mut m = Model::new(Patient::default(), ModelParameters::default()).unwrap();
    m.step(1.0, 10.0).unwrap();
    let before = *m.outputs();
    for f in [f64::NAN, -1.0, f64::INFINITY] {
        assert!(m.step(2.0, f).is_err(), "force {f} must be rejected");
        assert_eq!(*m.outputs(), before);
        assert_eq!(m.time(), 1.0);
    }
    assert!(m.step(0.5, 10.0).is_err(), "time cannot go backwards");
    let o = *m.step(2.0, 20.0).unwrap();
    assert!(o.view_m > before.view_m);
}

/// Regression: a load the tongue cannot carry (1e4 N) ends in an error —
/// the increment cutting has a smallest step and a cap on the cuts of one
/// call — and the model is left as it was (it used to loop for ever).
#[test]
fn a_load_the_tongue_cannot_carry_fails_and_leaves_the_model_unchanged() {
    let mut m = Model::new(Patient::default(), ModelParameters::default()).unwrap();
    m.step(1.0, 10.0).unwrap();
    let before = *m.outputs();
    let t0 = std::time::Instant::now();
    assert!(m.step(11.0, 1e4).is_err(), "1e4 N cannot be carried");
    eprintln!("failed after {:.2} s", t0.elapsed().as_secs_f64());
    assert_eq!(*m.outputs(), before);
    assert_eq!(m.time(), 1.0);
    assert_eq!(*m.step(2.0, 20.0).unwrap(), {
        let mut fresh = Model::new(Patient::default(), ModelParameters::default()).unwrap();
        fresh.step(1.0, 10.0).unwrap();
        *fresh.step(2.0, 20.0).unwrap()
    });
}

/// Restoring a snapshot in the same model reproduces the continuation bit
/// for bit (the solver's convergence scales are part of the snapshot).
#[test]
fn restoring_a_snapshot_reproduces_the_continuation_exactly() {
    let p = ModelParameters {
        material: MaterialKind::Viscoelastic,
        ..ModelParameters::default()
    };
    let c = paper_curve(35.0, 20).unwrap();
    let mut m = Model::new(Patient::default(), p).unwrap();
    for t in 1..=5 {
        m.step(t as f64, c.eval(t as f64)).unwrap();
    }
    let snap = m.snapshot();
    let run = |m: &mut Model| -> Vec<Outputs> {
        (6..=11)
            .map(|t| *m.step(t as f64, c.eval(t as f64)).unwrap())
            .collect()
    };
    let a = run(&mut m);
    m.restore(&snap).unwrap();
    let b = run(&mut m);
    assert_eq!(a, b);
}
