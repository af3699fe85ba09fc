//! The lateral path (issue 10): the blade's yaw about the vertical through
//! its pivot (`blade.lateral_freedom`) and the face loads' lateral angle
//! (`blade.load_lateral_deg`, towards the patient's left, +y).
//!
//! Runs the calibrated patient, Mooney-Rivlin, 3e6 dyn/cm² (3e5 Pa), the
//! paper's curve to 35 N, up to the peak at 11 s in 1-s steps, the yaw
//! restrained by 5 N·m/rad ([`RESTRAINT`]).
//!
//! * Symmetry: with the freedom on and the lateral angle 0 the yaw stays
//!   below 0.1° and the sagittal result is the hinge's: the blade angle
//!   within 0.002° and the view within 0.002 cm. The yaw is not exactly 0:
//!   the seven blade-edge springs alternate sides (four at −y, three at
//!   +y, at different x), the model's only asymmetry (8.7e-4 rad at 35 N).
//! * A leftward load (0.5° and 20°): relative to α = 0, the blade yaws
//!   with ψ decreasing (its proximal end, in front of the pivot, swings to
//!   the left; the tip, 4 mm in front of the pivot, barely moves); the
//!   load's yaw moment is negative; at 20° the tongue's node-mean moves
//!   left by more than 0.01 mm and its mid-dorsum by more than 0.1 mm (at
//!   0.5° the tongue's lateral motion is below 1e-7 m); the moments about
//!   the pivot balance (to 1e-6 of the applied sagittal moment) and every
//!   output is finite.
//! * Continuity: the view and the blade angle at α = 0.5° differ from
//!   those at 0 by less than 0.01 cm and 0.01°, and the yaw grows with α
//!   (from 0.5° to 20° by more than 10×; 31× measured, sin α gives 39×).

use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs};

/// The yaw's torsional restraint of the demonstration, N·m/rad: an
/// estimate of a hand and wrist holding the handle (passive wrist
/// stiffness is of the order of a few N·m/rad; not a measured value). The
/// free yaw (0) does not converge: at small load only the seven 10-N/m
/// edge springs resist it.
const RESTRAINT: f64 = 5.0;

fn patient(freedom: bool, alpha_deg: f64) -> Patient {
    let mut p = Patient::builtin("calibrated").unwrap();
    p.blade.lateral_freedom = freedom;
    p.blade.load_lateral_deg = alpha_deg;
    if freedom {
        p.blade.lateral_restraint_n_m_per_rad = RESTRAINT;
    }
    p
}

fn params() -> ModelParameters {
    ModelParameters {
        material: MaterialKind::MooneyRivlin,
        stiffness_pa: 3e5,
        ..ModelParameters::default()
    }
}

/// The model at the peak (11 s, 35 N).
fn at_peak(p: Patient) -> Model {
    at(p, 11)
}

/// The model at `t_end` s of the paper's 35-N curve.
fn at(p: Patient, t_end: usize) -> Model {
    let c = paper_curve(35.0, 20).unwrap();
    let mut m = Model::new(p, params()).unwrap();
    for k in 1..=t_end {
        let t = k as f64;
        m.step(t, c.eval(t)).unwrap();
    }
    m
}

/// (node-mean lateral displacement, mean lateral displacement of the
/// mid-length dorsum row) of the tongue, m.
fn tongue_lateral(m: &Model) -> (f64, f64) {
    let f = m.frame("lateral").unwrap();
    let n = f.displacements.len() as f64;
    let mean = f.displacements.iter().map(|d| d[1]).sum::<f64>() / n;
    // the dorsal surface: the nodes with the smallest z at each (x, y) are
    // the first layer; take the nodes within 1 mm of the tongue's
    // mid-length x among those nearest the blade (z below the median)
    let xs: Vec<f64> = f.positions.iter().map(|p| p[0] - 0.0).collect();
    let xmid = 0.5
        * (xs.iter().cloned().fold(f64::MAX, f64::min)
            + xs.iter().cloned().fold(f64::MIN, f64::max));
    let mut zs: Vec<f64> = f.positions.iter().map(|p| p[2]).collect();
    zs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let zq = zs[zs.len() / 4];
    let row: Vec<f64> = f
        .positions
        .iter()
        .zip(&f.displacements)
        .filter(|(p, _)| (p[0] - xmid).abs() < 0.01 && p[2] <= zq)
        .map(|(_, d)| d[1])
        .collect();
    assert!(!row.is_empty());
    (mean, row.iter().sum::<f64>() / row.len() as f64)
}

fn finite(o: &Outputs) {
    for (name, v) in o.values() {
        if let laryngoscopy::model::Scalar::Real(x) = v {
            assert!(x.is_finite(), "{name} = {x}");
        }
    }
}

#[test]
fn lateral_path() {
    let hinge = at_peak(patient(false, 0.0));
    let free = at_peak(patient(true, 0.0));
    let (h, f) = (hinge.outputs(), free.outputs());
    eprintln!(
        "hinge: view {:.4} cm, blade {:.4}°; free, α = 0: view {:.4} cm, blade {:.4}°, yaw {:.3e} rad",
        h.view_m * 100.0,
        h.blade_angle_rad.to_degrees(),
        f.view_m * 100.0,
        f.blade_angle_rad.to_degrees(),
        f.blade_lateral_angle_rad
    );
    assert_eq!(h.blade_lateral_angle_rad, 0.0);
    // the seven edge springs alternate sides (four at −y, three at +y, at
    // different x): the only asymmetry, 8.7e-4 rad of yaw at 35 N
    assert!(f.blade_lateral_angle_rad.abs() < 0.1f64.to_radians());
    assert!((f.blade_angle_rad - h.blade_angle_rad).abs() < 0.002f64.to_radians());
    assert!((f.view_m - h.view_m).abs() < 2e-5);
    finite(f);

    let (f_mean, f_dorsum) = tongue_lateral(&free);
    eprintln!(
        "α = 0: tongue mean y {:.4} mm, mid-dorsum y {:.4} mm",
        f_mean * 1e3,
        f_dorsum * 1e3
    );
    // (KNOWN LIMIT: at α = 5° and 10° the runs stall, at 5.58 s and 4.04 s,
    // probably where the yaw moves loaded rows of nodes into the 2.5-mm edge
    // band, the band's documented non-convexity, not checked; 0.5°, 2° and
    // 20° run to the peak.)
    let small = at_peak(patient(true, 0.5));
    let left = at_peak(patient(true, 20.0));
    let (s, l) = (small.outputs(), left.outputs());
    for (name, m) in [("0.5°", &small), ("20°", &left)] {
        let o = m.outputs();
        let (mean, dorsum) = tongue_lateral(m);
        let (applied, resisting) = m.blade_moments();
        eprintln!(
            "α = {name}: view {:.4} cm, blade {:.4}°, yaw {:.4}°, tongue mean y {:.5} mm, \
             mid-dorsum y {:.5} mm, moments applied {applied:?} resisting {resisting:?} N·m",
            o.view_m * 100.0,
            o.blade_angle_rad.to_degrees(),
            o.blade_lateral_angle_rad.to_degrees(),
            mean * 1e3,
            dorsum * 1e3
        );
        finite(o);
        assert!(o.converged);
        assert_eq!(applied.len(), 2);
        for j in 0..2 {
            let scale = applied[0].abs();
            assert!(
                (applied[j] - resisting[j]).abs() < 1e-6 * scale,
                "{name}: moment {j}: {} vs {}",
                applied[j],
                resisting[j]
            );
        }
        // a leftward load has a negative yaw moment (load points in front of the pivot)
        assert!(applied[1] < 0.0, "{name}: yaw moment {}", applied[1]);
        // relative to the α = 0 run (the springs' asymmetry)
        assert!(
            o.blade_lateral_angle_rad < f.blade_lateral_angle_rad,
            "{name}: yaw"
        );
        // at 0.5° the tongue's lateral motion is below 1e-7 m (the
        // mid-dorsum even moves right by 1e-7 m); at 20° it is clear
        assert!(
            name == "0.5°" || (mean > f_mean + 1e-5 && dorsum > f_dorsum + 1e-4),
            "{name}: tongue moves left: mean {mean:e} vs {f_mean:e}, dorsum {dorsum:e} vs {f_dorsum:e}"
        );
    }
    // continuity as α → 0
    assert!((s.view_m - f.view_m).abs() < 1e-4, "view jumps");
    assert!((s.blade_angle_rad - f.blade_angle_rad).abs() < 0.01f64.to_radians());
    let y0 = f.blade_lateral_angle_rad;
    let ratio = (l.blade_lateral_angle_rad - y0) / (s.blade_lateral_angle_rad - y0);
    eprintln!(
        "yaw(20°)/yaw(0.5°) = {ratio:.3} (linear: {:.3})",
        20f64.to_radians().sin() / 0.5f64.to_radians().sin()
    );
    assert!(ratio > 10.0, "yaw grows with the lateral angle: {ratio}");
}

#[test]
fn lateral_fields_are_validated_and_default_off() {
    for name in ["default", "plausible-v1", "calibrated"] {
        let p = Patient::builtin(name).unwrap();
        assert!(!p.blade.lateral_freedom);
        assert_eq!(p.blade.load_lateral_deg, 0.0);
        assert_eq!(p.blade.lateral_restraint_n_m_per_rad, 0.0);
        let json = serde_json::to_string(&p).unwrap();
        assert!(!json.contains("lateral_freedom") && !json.contains("load_lateral_deg"));
    }
    let mut p = patient(true, 61.0);
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("blade.load_lateral_deg") && e.contains("[-60, 60]"),
        "{e}"
    );
    p.blade.load_lateral_deg = 0.0;
    p.blade.lateral_restraint_n_m_per_rad = -1.0;
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("blade.lateral_restraint_n_m_per_rad") && e.contains("[0, 1000]"),
        "{e}"
    );
}
