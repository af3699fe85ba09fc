//! The difficult case's mechanics (issue 10): a prosthesis tip that reaches
//! into the unloaded blade is an obstacle for the blade's incisor surface;
//! the blade is inserted under it (pushed into the tongue before any load),
//! so the tongue starts pre-compressed and the blade's angle is held until
//! the load turns it further than the insertion did.
//!
//! The insertion tests run on the default before issue 10,
//! `plausible-v1-faded`, whose pivot stays about the hyoid point; the
//! calibrated default's pivot moves with the prosthesis
//! (`blade.pivot_toward_teeth`), tested at the end of this file.

use laryngoscopy::model::anatomy::{Patient, ToothPivot};
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs, Scalar};

/// A patient whose prosthesis points along the long axis of the upper
/// incisors (20° labially from the perpendicular to the incisor–larynx
/// line): its 1.5 cm tip reaches 4 mm into the unloaded blade.
fn tooth_axis_patient() -> Patient {
    Patient {
        prosthesis_direction_deg: 20.0,
        ..Patient::plausible_v1_faded()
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
    let p = Patient::plausible_v1_faded();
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
        ..Patient::plausible_v1_faded()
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

/// The prototype (docs/difficult-case.md): `patient` with the pivot on the
/// top, under the incisor point in use (instead of its fitted
/// `blade.pivot_toward_teeth`: the two are exclusive).
fn fulcrum(mut p: Patient) -> Patient {
    p.tooth_pivot = ToothPivot::Carried;
    p.blade.pivot_toward_teeth = 0.0;
    p
}

/// One run to the peak (11 s) of the paper's curve: the outputs and the
/// blade's reactions there.
fn peak(
    p: &Patient,
    m: ModelParameters,
    force: f64,
) -> (Outputs, laryngoscopy::model::BladeReactions) {
    let c = paper_curve(force, 20).unwrap();
    let mut model = Model::new(p.clone(), m).unwrap();
    for k in 1..=11 {
        let t = k as f64;
        model.step(t, c.eval(t)).unwrap();
    }
    (*model.outputs(), model.blade_reactions().unwrap())
}

/// The table of docs/difficult-case.md: `cargo test --release --test
/// difficult_case -- --ignored --nocapture fulcrum_table`.
#[test]
#[ignore = "measurement table for docs/difficult-case.md"]
fn fulcrum_table() {
    println!(
        "patient pivot material E_dyn F case | angle_deg view_cm tongue_N pivot_N pivot_pressing_N incisor_N load_moment_Nm moment_residual_Nm"
    );
    for (name, base) in [
        ("default", Patient::plausible_v1_faded()),
        ("calibrated", Patient::calibrated()),
    ] {
        for (pivot, dir) in [
            (ToothPivot::Off, 60.0),
            (ToothPivot::Carried, 60.0),
            (ToothPivot::Fixed, 60.0),
            (ToothPivot::Off, 20.0),
            (ToothPivot::Fixed, 20.0),
        ] {
            let mut p = Patient {
                tooth_pivot: pivot,
                prosthesis_direction_deg: dir,
                ..base.clone()
            };
            if pivot != ToothPivot::Off {
                p.blade.pivot_toward_teeth = 0.0;
            }
            for (mk, mname) in [
                (MaterialKind::MooneyRivlin, "MR"),
                (MaterialKind::Linear, "linear"),
            ] {
                for e in [3e5, 4e5] {
                    for f in [35.0, 52.0] {
                        for (th, case) in [(0.0, "easy"), (0.015, "difficult")] {
                            let (o, r) = peak(&p, params(mk, e, th), f);
                            let t = (r.tongue_n[0].powi(2) + r.tongue_n[1].powi(2)).sqrt();
                            let pv = (r.pivot_n[0].powi(2) + r.pivot_n[1].powi(2)).sqrt();
                            println!(
                                "{name} {pivot:?}/{dir} {mname} {:.0e} {f} {case} | {:.4} {:.3} {:.2} {:.2} {:.2} {:.3} {:.4} {:.1e}",
                                e * 10.0,
                                o.blade_angle_rad.to_degrees(),
                                o.view_m * 100.0,
                                t,
                                pv,
                                r.pivot_pressing_n,
                                r.incisor_contact_n,
                                r.load_moment_n_m,
                                r.moment_residual_n_m
                            );
                        }
                    }
                }
            }
        }
    }
}

/// Issue 10's criterion with the prototype on: with the pivot under the
/// teeth, the 1.5 cm prosthesis moves the fulcrum 1.4 cm along the blade,
/// and at the paper's 52 N point (Mooney-Rivlin, 4e6 dyn/cm², calibrated
/// patient of sessions 9 to 11, `calibrated-v2`) the difficult blade angle
/// differs from the easy one by more than 1 % (measured 2.9 %). (On today's
/// default the difficult run's first step fails with a singular tangent:
/// with the rounded penalty kink the points at zero gap that hold the
/// blade at t = 0 carry no stiffness; `engine::contact`, "The penalty's
/// kink".) The reactions balance: the moment of the
/// loads and contacts about the pivot is below 1 % of the loads' own.
#[test]
fn with_the_pivot_under_the_teeth_the_difficult_blade_angle_differs_at_52_n() {
    let p = fulcrum(Patient::calibrated_v2());
    let (easy, re) = peak(&p, params(MaterialKind::MooneyRivlin, 4e5, 0.0), 52.0);
    let (hard, rh) = peak(&p, params(MaterialKind::MooneyRivlin, 4e5, 0.015), 52.0);
    let rel = (hard.blade_angle_rad - easy.blade_angle_rad).abs() / easy.blade_angle_rad.abs();
    assert!(
        rel > 0.01,
        "easy {}°, difficult {}°",
        easy.blade_angle_rad.to_degrees(),
        hard.blade_angle_rad.to_degrees()
    );
    for r in [re, rh] {
        assert!(
            r.moment_residual_n_m.abs() < 0.01 * r.load_moment_n_m.abs(),
            "{r:?}"
        );
    }
    // the obstacle at the tip: the fulcrum is the pivot, the penalty contact stays open
    assert_eq!(rh.incisor_contact_n, 0.0);
}

/// Without the prototype's translation dofs the pivot cannot be under a
/// prosthesis tip that reaches into the blade: a clear error naming the
/// field.
#[test]
fn the_pivot_under_a_tip_inside_the_blade_is_an_error_naming_the_field() {
    let Err(e) = Model::new(
        fulcrum(tooth_axis_patient()),
        params(MaterialKind::MooneyRivlin, 3e5, 0.015),
    ) else {
        panic!("the 20° tip reaches 4 mm into the blade");
    };
    let s = e.to_string();
    assert!(s.contains("tooth_pivot") && s.contains("inside"), "{s}");
}

/// The other prototype reading, the fulcrum kept under the bare incisors
/// ([`ToothPivot::Fixed`]) with the tooth-axis prosthesis (20°, its tip 4 mm
/// into the blade): inserting the blade under the tip turns it about the
/// fulcrum the other way, lifting its distal part off the tongue, and under
/// load the prosthesis obstacle jams it: the tip's penalty contact carries
/// more than three times the load (the lever), the tongue about 1 N, and the
/// material no longer matters (docs/difficult-case.md).
#[test]
fn a_fixed_fulcrum_under_the_incisors_jams_the_blade_against_the_prosthesis() {
    let p = Patient {
        tooth_pivot: ToothPivot::Fixed,
        ..tooth_axis_patient()
    };
    let (easy, re) = peak(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.0), 35.0);
    let (hard, rh) = peak(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.015), 35.0);
    let (lin, _) = peak(&p, params(MaterialKind::Linear, 3e5, 0.015), 35.0);
    assert!(easy.blade_angle_rad < 0.0 && hard.blade_angle_rad > 0.0);
    assert_eq!(re.incisor_contact_n, 0.0);
    assert!(rh.incisor_contact_n > 3.0 * 35.0, "{rh:?}");
    assert!(
        hard.contact_force_n < 0.1 * 35.0,
        "{}",
        hard.contact_force_n
    );
    let d = (lin.blade_angle_rad - hard.blade_angle_rad).abs() / hard.blade_angle_rad;
    assert!(d < 1e-4, "linear vs Mooney-Rivlin {d}");
}

/// `blade.pivot_toward_teeth` = 1 is the carried tooth pivot: the same
/// model, run for run, in both cases.
#[test]
fn a_pivot_all_the_way_to_the_teeth_is_the_carried_tooth_pivot() {
    let mut toward = Patient::plausible_v1();
    toward.blade.pivot_toward_teeth = 1.0;
    let carried = fulcrum(Patient::plausible_v1());
    for th in [0.0, 0.015] {
        let a = run(
            &toward,
            params(MaterialKind::MooneyRivlin, 3e5, th),
            35.0,
            3,
        );
        let b = run(
            &carried,
            params(MaterialKind::MooneyRivlin, 3e5, th),
            35.0,
            3,
        );
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.blade_angle_rad, y.blade_angle_rad);
            assert_eq!(x.view_m, y.view_m);
        }
        assert!(a[3].blade_angle_rad != 0.0);
    }
}

/// Between the readings the prosthesis moves the pivot part of the way, so
/// the difficult blade angle differs from the easy one, and the more the
/// closer the pivot is to the teeth (0 at the hyoid reading, where the two
/// cases have the same mechanics).
#[test]
fn the_prosthesis_moves_a_pivot_between_the_readings() {
    let angle = |f: f64, th: f64| {
        let mut p = Patient::plausible_v1();
        p.blade.pivot_toward_teeth = f;
        run(&p, params(MaterialKind::MooneyRivlin, 3e5, th), 35.0, 4)[4].blade_angle_rad
    };
    let rel = |f: f64| {
        let (e, d) = (angle(f, 0.0), angle(f, 0.015));
        (d - e).abs() / e.abs()
    };
    let (r0, r_half) = (rel(0.0), rel(0.5));
    assert_eq!(r0, 0.0);
    assert!(r_half > 1e-3, "{r_half}");
}

/// The table of docs/calibration/pivot/README.md: the calibrated patient
/// (its fitted `blade.pivot_toward_teeth`), easy against difficult at the
/// peak (11 s) of the paper's curve: `cargo test --release --test
/// difficult_case -- --ignored --nocapture pivot_between_table`
/// (`PIVOT_TABLE_PATIENT=FILE` measures a patient file instead, e.g. a
/// candidate fit before it becomes `calibrated`).
#[test]
#[ignore = "measurement table for docs/calibration/pivot/README.md"]
fn pivot_between_table() {
    let p = match std::env::var("PIVOT_TABLE_PATIENT") {
        Ok(f) => Patient::from_file(std::path::Path::new(&f)).unwrap(),
        Err(_) => Patient::calibrated(),
    };
    println!(
        "pivot_toward_teeth {} | pivot easy {:?} difficult {:?} m",
        p.blade.pivot_toward_teeth,
        p.pivot_in_use(0.0).unwrap(),
        p.pivot_in_use(0.015).unwrap()
    );
    println!("material E_dyn F | angle_easy angle_difficult rel_% | view_easy view_difficult cm | tongue_e tongue_d N");
    for (mk, mname, e, f) in [
        (MaterialKind::MooneyRivlin, "MR", 3e5, 52.0),
        (MaterialKind::MooneyRivlin, "MR", 4e5, 52.0),
        (MaterialKind::MooneyRivlin, "MR", 4.5e5, 52.0),
        (MaterialKind::Linear, "linear", 4e5, 52.0),
        (MaterialKind::MooneyRivlin, "MR", 3e5, 35.0),
    ] {
        let try_peak = |th: f64| -> Result<Outputs, String> {
            let c = paper_curve(f, 20).unwrap();
            let mut model = Model::new(p.clone(), params(mk, e, th)).map_err(|e| e.to_string())?;
            for k in 1..=11 {
                let t = k as f64;
                model.step(t, c.eval(t)).map_err(|e| e.to_string())?;
            }
            Ok(*model.outputs())
        };
        let (oe, od) = match (try_peak(0.0), try_peak(0.015)) {
            (Ok(a), Ok(b)) => (a, b),
            (a, b) => {
                println!(
                    "{mname} {:.1e} {f} | easy {:?} | difficult {:?}",
                    e * 10.0,
                    a.map(|o| (o.blade_angle_rad.to_degrees(), o.view_m * 100.0)),
                    b.map(|o| (o.blade_angle_rad.to_degrees(), o.view_m * 100.0))
                );
                continue;
            }
        };
        let rel = (od.blade_angle_rad - oe.blade_angle_rad).abs() / oe.blade_angle_rad.abs();
        println!(
            "{mname} {:.1e} {f} | {:.4} {:.4} {:.2} | {:.3} {:.3} | {:.2} {:.2}",
            e * 10.0,
            oe.blade_angle_rad.to_degrees(),
            od.blade_angle_rad.to_degrees(),
            100.0 * rel,
            oe.view_m * 100.0,
            od.view_m * 100.0,
            oe.contact_force_n,
            od.contact_force_n
        );
    }
}

/// Session 9's calibrated patient (`calibrated-v2`, the default of sessions
/// 9 to 11): its pivot, fitted between the paper's two readings
/// (`blade.pivot_toward_teeth` = 0.113), moves with the 1.5 cm prosthesis,
/// so the difficult case's blade mechanics differ from the easy case's:
/// at 52 N (Mooney-Rivlin) the blade angles differ by 0.39 % at 3e6 dyn/cm²
/// (asserted > 0.1 %) and by 0.01 % at 4e6 (printed). Issue 10's criterion,
/// more than 1 % at the paper's 52 N point, is **not** met by this patient
/// (docs/calibration/pivot16/README.md); the 8 mm fits of
/// docs/calibration/pivot meet it (4.05 %) but are not mesh-converged.
/// Today's default (pivot 0.205) meets it: tests/calibrated_default.rs.
#[test]
fn calibrated_v2_difficult_blade_mechanics_differ_at_52_n() {
    let p = Patient::calibrated_v2();
    assert!(p.blade.pivot_toward_teeth > 0.0);
    assert_ne!(p.pivot_in_use(0.0).unwrap(), p.pivot_in_use(0.015).unwrap());
    for (e, bound) in [(3e5, Some(1e-3)), (4e5, None)] {
        let (easy, _) = peak(&p, params(MaterialKind::MooneyRivlin, e, 0.0), 52.0);
        let (hard, _) = peak(&p, params(MaterialKind::MooneyRivlin, e, 0.015), 52.0);
        let rel = (hard.blade_angle_rad - easy.blade_angle_rad).abs() / easy.blade_angle_rad.abs();
        eprintln!(
            "E = {e} Pa: easy {:.3}°, difficult {:.3}°, relative {:.2} %",
            easy.blade_angle_rad.to_degrees(),
            hard.blade_angle_rad.to_degrees(),
            100.0 * rel
        );
        if let Some(b) = bound {
            assert!(rel > b, "E = {e} Pa: relative difference {rel:e}");
        }
    }
}
