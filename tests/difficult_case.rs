//! The difficult case's mechanics (issue 10): a prosthesis tip that reaches
//! into the unloaded blade is an obstacle for the blade's incisor surface;
//! the blade is inserted under it (pushed into the tongue before any load),
//! so the tongue starts pre-compressed and the blade's angle is held until
//! the load turns it further than the insertion did.

use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs, Scalar};

/// A patient whose prosthesis points along the long axis of the upper
/// incisors (20° labially from the perpendicular to the incisor–larynx
/// line): its 1.5 cm tip reaches 4 mm into the unloaded blade.
fn tooth_axis_patient() -> Patient {
    Patient {
        prosthesis_direction_deg: 20.0,
        ..Patient::default()
    }
}

fn params(material: MaterialKind, e: f64, prosthesis: f64) -> ModelParameters {
    ModelParameters {
        material,
        stiffness_pa: e,
        prosthesis_thickness_m: prosthesis,
        ..ModelParameters::default()
    }
}

/// Outputs at t = 0 and at each second up to `t_end` of the paper's curve.
fn run(p: &Patient, m: ModelParameters, peak: f64, t_end: usize) -> Vec<Outputs> {
    let c = paper_curve(peak, 20).unwrap();
    let mut model = Model::new(p.clone(), m).unwrap();
    let mut out = vec![*model.outputs()];
    for k in 1..=t_end {
        let t = k as f64;
        out.push(*model.step(t, c.eval(t)).unwrap());
    }
    out
}

/// The prosthesis turns the unloaded blade into the tongue: at t = 0 the
/// difficult blade angle is a few degrees (the easy one is zero), the
/// tongue carries a contact force, and the tip ends on the blade's surface
/// (its penetration is the penalty's F/k, well below 0.1 mm).
#[test]
fn a_prosthesis_that_reaches_the_blade_inserts_it_into_the_tongue() {
    let p = tooth_axis_patient();
    let easy = Model::new(p.clone(), params(MaterialKind::MooneyRivlin, 3e5, 0.0)).unwrap();
    let hard = Model::new(p.clone(), params(MaterialKind::MooneyRivlin, 3e5, 0.015)).unwrap();
    let (e, h) = (easy.outputs(), hard.outputs());
    assert_eq!(e.blade_angle_rad, 0.0);
    let deg = h.blade_angle_rad.to_degrees();
    assert!((2.0..8.0).contains(&deg), "pre-rotation {deg}°");
    assert!(
        h.contact_force_n > 0.1,
        "tongue carries {} N",
        h.contact_force_n
    );
    assert!(h.max_penetration_m < 1e-4, "{}", h.max_penetration_m);
    for (name, v) in h.values() {
        if let Scalar::Real(x) = v {
            assert!(x.is_finite(), "{name} = {x}");
        }
    }
}

/// The insertion is a displacement of the blade fixed by the geometry, so
/// its angle hardly depends on the tongue, while the force it takes scales
/// with the stiffness: twice as stiff, between 1.6 and 2.4 times the
/// tongue's reaction (Mooney-Rivlin, 1.5e5 and 3e5 Pa); linear and
/// Mooney-Rivlin differ.
#[test]
fn the_insertion_force_depends_on_the_material() {
    let p = tooth_axis_patient();
    let out = |m, e| {
        *Model::new(p.clone(), params(m, e, 0.015))
            .unwrap()
            .outputs()
    };
    let soft = out(MaterialKind::MooneyRivlin, 1.5e5);
    let stiff = out(MaterialKind::MooneyRivlin, 3e5);
    let linear = out(MaterialKind::Linear, 3e5);
    let ratio = stiff.contact_force_n / soft.contact_force_n;
    assert!((1.6..2.4).contains(&ratio), "force ratio {ratio}");
    let da = (stiff.blade_angle_rad - soft.blade_angle_rad).abs() / stiff.blade_angle_rad;
    assert!(da < 0.05, "angle changes by {da}");
    assert!(
        (linear.contact_force_n - stiff.contact_force_n).abs() > 1e-3 * stiff.contact_force_n,
        "linear {} N, Mooney-Rivlin {} N",
        linear.contact_force_n,
        stiff.contact_force_n
    );
}

/// While the prosthesis holds the blade, the difficult case's blade angle
/// differs from the easy case's by more than 1 % (here at 3 s of the 35 N
/// curve, about 10 N); once the load has turned the blade past the
/// insertion, the blade leaves the prosthesis and, the tongue being
/// elastic, both cases have the same equilibrium (the rotation about the
/// hyoid pivot moves the blade's proximal end away from the teeth). The
/// second half is the model's limitation that issue 10 reports: at 52 N
/// the blade has left the prosthesis in every elastic run.
#[test]
fn the_prosthesis_holds_the_blade_until_the_load_turns_it_further() {
    let p = tooth_axis_patient();
    let easy = run(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.0), 35.0, 11);
    let hard = run(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.015), 35.0, 11);
    let rel = |k: usize| {
        (hard[k].blade_angle_rad - easy[k].blade_angle_rad).abs() / easy[k].blade_angle_rad
    };
    assert!(rel(3) > 0.01, "at 3 s: {}", rel(3));
    assert!(hard[3].blade_angle_rad > easy[3].blade_angle_rad);
    // the eye point (the prosthesis tip) sits on the blade: no view
    assert!(hard[3].view_m < 0.0);
    if easy[11].blade_angle_rad > hard[0].blade_angle_rad * 1.05 {
        assert!(rel(11) < 1e-6, "released at the peak: {}", rel(11));
    }
}

/// The default prosthesis direction (60°, the closest on this subject to
/// the paper's 13.6 cm from tip to larynx) keeps the tip clear of the blade:
/// its difficult case differs from the easy one only in the eye point.
#[test]
fn a_prosthesis_clear_of_the_blade_leaves_the_mechanics_unchanged() {
    let p = Patient::default();
    let easy = run(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.0), 35.0, 4);
    let hard = run(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.015), 35.0, 4);
    assert_eq!(hard[0].blade_angle_rad, 0.0);
    assert_eq!(hard[4].blade_angle_rad, easy[4].blade_angle_rad);
    assert!(hard[4].view_m < easy[4].view_m);
}

/// A prosthesis the tongue cannot make room for is a clear error that
/// names the parameter and says how deep the tip reaches.
#[test]
fn a_prosthesis_that_cannot_be_inserted_is_an_error_naming_it() {
    let p = Patient {
        prosthesis_direction_deg: 0.0,
        ..Patient::default()
    };
    let Err(e) = Model::new(p, params(MaterialKind::MooneyRivlin, 3e5, 0.05)) else {
        panic!("a 5 cm prosthesis into the tongue cannot be inserted");
    };
    let s = e.to_string();
    assert!(
        s.contains("prosthesis_thickness") && s.contains("mm into"),
        "{s}"
    );
}
