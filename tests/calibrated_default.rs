//! The calibrated default (`Patient::default()`, `calibrated`: session 10's
//! fitted fields, `calibrated-v3`, with the penalty kink rounded over 1 µm;
//! docs/calibration/session10): the claims its documentation makes, checked
//! against the paper's numbers with the tolerances (issue 10):
//!
//! * the three Mooney-Rivlin easy-case points (Fig. 19: 1.59 cm at 35 N /
//!   3e6 dyn/cm²; Fig. 16: 0.10 cm at 28 N / 4e6; §5: 2.0 cm at 52 N / 4e6)
//!   within 0.2 cm at refinement 1;
//! * the difficult case's blade angle at the peak of the 52 N curve differs
//!   from the easy one's by more than 1 % (Mooney-Rivlin 3e6 and 4e6).
//!
//! Its mesh convergence (Fig. 19 at refinements 1 / 2 / 3: 1.393 / 1.345 /
//! 1.397 cm) is measured in the README, not here (refinement 3 takes minutes).

use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs};

/// Mooney-Rivlin outputs at the peak (11 s) of the paper's curve, 1-s steps.
fn at_peak(stiffness_dyn_cm2: f64, peak_n: f64, prosthesis_m: f64) -> Outputs {
    let params = ModelParameters {
        material: MaterialKind::MooneyRivlin,
        stiffness_pa: 0.1 * stiffness_dyn_cm2,
        prosthesis_thickness_m: prosthesis_m,
        ..ModelParameters::default()
    };
    let c = paper_curve(peak_n, 20).unwrap();
    let mut m = Model::new(Patient::default(), params).unwrap();
    for k in 1..=11 {
        let t = k as f64;
        m.step(t, c.eval(t)).unwrap();
    }
    *m.outputs()
}

#[test]
fn the_calibrated_default_meets_the_three_mooney_rivlin_points_within_0_2_cm() {
    for (e, f, paper_cm) in [(3e6, 35.0, 1.59), (4e6, 28.0, 0.10), (4e6, 52.0, 2.0)] {
        let v = at_peak(e, f, 0.0).view_m * 100.0;
        eprintln!("{f} N, {e:e} dyn/cm²: view {v:.3} cm, paper {paper_cm} cm");
        assert!((v - paper_cm).abs() <= 0.2, "{f} N / {e:e}: {v} cm");
    }
}

#[test]
fn the_calibrated_default_difficult_blade_angle_differs_by_more_than_1_percent_at_52_n() {
    for e in [3e6, 4e6] {
        let easy = at_peak(e, 52.0, 0.0).blade_angle_rad;
        let hard = at_peak(e, 52.0, 0.015).blade_angle_rad;
        let rel = (hard - easy).abs() / easy.abs();
        eprintln!(
            "{e:e} dyn/cm²: blade {:.3}° easy, {:.3}° difficult, {:.2} %",
            easy.to_degrees(),
            hard.to_degrees(),
            100.0 * rel
        );
        assert!(rel > 0.01, "{e:e}: {rel}");
    }
}
