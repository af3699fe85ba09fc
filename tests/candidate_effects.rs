//! The candidate effects of issue 11 (the discrepancy workflow) in the whole
//! model: `yeoh_c20`, `relaxation_strength`, `incisor_offset` and
//! `added_ligament_stiffness`. At their start values (0) the model is the
//! one of the pinned outputs (tests/reference_outputs.rs, unchanged); here
//! each effect is switched on and its direction checked. Each test states
//! its tolerance.

use laryngoscopy::error::Error;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters, Outputs, Scalar};

/// Outputs after loading to `force` N in one 1-s step from the unloaded
/// state.
fn at(params: ModelParameters, force: f64) -> Outputs {
    let mut m = Model::new(Patient::default(), params).unwrap();
    *m.step(1.0, force).unwrap()
}

/// relaxation_strength = 0.3, τ = 5 s on the elastic materials 1
/// (small-strain linear) and 2 (Mooney-Rivlin): during a hold at a constant
/// 20 N the blade angle creeps (strictly increasing at 2, 5, 15, 60, 200 s)
/// and ends more than 1 % above the value right after loading; the elastic
/// tongue (relaxation_strength = 0) does not move during the same hold (to
/// 1e-12 rad, the solver's rounding). At 200 s the tongue has relaxed: a
/// further step to 1000 s moves the angle by less than 1e-3 of it (a step
/// of Δt leaves γ = τ/Δt (1 − e^{−Δt/τ}) of its stress change unrelaxed,
/// ≈ 0.1 for the 45-s step to 60 s: at 60 s the angle is still 1.8e-3
/// short). The Model Exchange states of the relaxing tongue are active:
/// non-zero derivatives right after loading, below 1e-3 of them at 1000 s.
#[test]
fn relaxation_strength_makes_the_blade_creep_at_constant_force() {
    for material in [MaterialKind::Linear, MaterialKind::MooneyRivlin] {
        let params = |g: f64| ModelParameters {
            material,
            relaxation_strength: g,
            relaxation_time_s: 5.0,
            ..ModelParameters::default()
        };
        let mut elastic = Model::new(Patient::default(), params(0.0)).unwrap();
        let mut relaxing = Model::new(Patient::default(), params(0.3)).unwrap();
        assert!(!elastic.has_active_states() && relaxing.has_active_states());
        let e0 = elastic.step(1.0, 20.0).unwrap().blade_angle_rad;
        let r0 = relaxing.step(1.0, 20.0).unwrap().blade_angle_rad;
        let d0 = relaxing.me_derivatives();
        let d0_max = d0.iter().fold(0.0_f64, |a, d| a.max(d.abs()));
        assert!(d0_max > 0.0, "{material:?}: inert states");
        let mut last = r0;
        for t in [2.0, 5.0, 15.0, 60.0, 200.0] {
            let r = relaxing.step(t, 20.0).unwrap().blade_angle_rad;
            let e = elastic.step(t, 20.0).unwrap().blade_angle_rad;
            assert!(r > last, "{material:?}, t = {t}: {r} after {last}");
            assert!(
                (e - e0).abs() < 1e-12,
                "{material:?}: elastic moved {}",
                e - e0
            );
            last = r;
        }
        println!(
            "{material:?}: blade angle {:.4} deg after loading, {:.4} deg at 200 s \
             (elastic {:.4} deg)",
            r0.to_degrees(),
            last.to_degrees(),
            e0.to_degrees()
        );
        assert!(last > 1.01 * r0, "{material:?}: creep {r0} -> {last}");
        // relaxed: one more step to 1000 s changes the angle by < 1e-3 of it
        let r = relaxing.step(1000.0, 20.0).unwrap().blade_angle_rad;
        assert!(
            (r - last).abs() < 1e-3 * last,
            "{material:?}: {last} -> {r}"
        );
        let d1_max = relaxing
            .me_derivatives()
            .iter()
            .fold(0.0_f64, |a, d| a.max(d.abs()));
        assert!(
            d1_max < 1e-3 * d0_max,
            "{material:?}: {d1_max:e} vs {d0_max:e}"
        );
    }
}

/// Material 3 has its own relaxation: relaxation_strength > 0 is refused,
/// naming the field and relaxation_long_term_ratio; out of [0, 1) it is
/// refused naming the range.
#[test]
fn relaxation_strength_is_refused_with_material_3_and_out_of_range() {
    let p = ModelParameters {
        material: MaterialKind::Viscoelastic,
        relaxation_strength: 0.3,
        ..ModelParameters::default()
    };
    match Model::new(Patient::default(), p) {
        Err(e @ Error::InvalidParameter { .. }) => {
            let s = e.to_string();
            assert!(
                s.contains("relaxation_strength") && s.contains("relaxation_long_term_ratio"),
                "{s}"
            );
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("material 3 accepted relaxation_strength = 0.3"),
    }
    // g1 = 1 (the isochoric stress relaxes fully, as material 3 with
    // g_inf = 0) is accepted; just above it is refused
    let mut full = ModelParameters::default();
    assert!(full.set("relaxation_strength", &Scalar::Real(1.0)).unwrap());
    full.validate().unwrap();
    let mut p = ModelParameters::default();
    let e = p
        .set(
            "relaxation_strength",
            &Scalar::Real(f64::from_bits(1.0f64.to_bits() + 1)),
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("relaxation_strength") && e.contains("[0, 1]"),
        "{e}"
    );
    for (name, bad, range) in [
        ("yeoh_c20", -1.0, "[0, 10000000]"),
        ("incisor_offset", 0.03, "[-0.01, 0.02]"),
        ("added_ligament_stiffness", 2e5, "[0, 100000]"),
    ] {
        let e = p.set(name, &Scalar::Real(bad)).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(range), "{e}");
    }
    assert_eq!(p, ModelParameters::default());
}

/// Easy case, incisor_offset = 2 mm: the eye point moves (2 mm along the
/// prosthesis direction), so the view changes (by more than 0.1 mm); with
/// the default 60° direction the incisor stays clear of the blade, so with
/// a pivot about the hyoid point (the old default, `plausible-v1-faded`)
/// the blade angle at 20 N is the same (to 1e-12 relative; the incisor
/// contact carries no force either way). (The calibrated default's pivot
/// moves with the incisor point, `blade.pivot_toward_teeth`.)
#[test]
fn incisor_offset_changes_the_view_not_the_blade() {
    let at = |params: ModelParameters, force: f64| {
        let mut m = Model::new(Patient::plausible_v1_faded(), params).unwrap();
        *m.step(1.0, force).unwrap()
    };
    let base = at(ModelParameters::default(), 20.0);
    let offset = at(
        ModelParameters {
            incisor_offset_m: 0.002,
            ..ModelParameters::default()
        },
        20.0,
    );
    println!(
        "view {:.4} -> {:.4} cm, blade angle {:.6} -> {:.6} deg",
        base.view_m * 100.0,
        offset.view_m * 100.0,
        base.blade_angle_rad.to_degrees(),
        offset.blade_angle_rad.to_degrees()
    );
    assert!(
        (offset.view_m - base.view_m).abs() > 1e-4,
        "view {} vs {}",
        offset.view_m,
        base.view_m
    );
    assert!(
        (offset.blade_angle_rad - base.blade_angle_rad).abs() <= 1e-12 * base.blade_angle_rad,
        "blade angle {} vs {}",
        offset.blade_angle_rad,
        base.blade_angle_rad
    );
    let m = Model::new(
        Patient::default(),
        ModelParameters {
            incisor_offset_m: 0.002,
            ..ModelParameters::default()
        },
    )
    .unwrap();
    let p = Patient::default();
    assert_eq!(m.incisor(), p.incisor_with_prosthesis(0.002));
}

/// added_ligament_stiffness 0, 1e3, 1e4, 1e5 N/m: the blade angle at 20 N
/// decreases strictly (a stiffer ligament holds the dorsum back).
#[test]
fn added_ligament_stiffness_lowers_the_blade_angle() {
    let angles: Vec<f64> = [0.0, 1e3, 1e4, 1e5]
        .iter()
        .map(|&k| {
            at(
                ModelParameters {
                    added_ligament_stiffness_n_per_m: k,
                    ..ModelParameters::default()
                },
                20.0,
            )
            .blade_angle_rad
        })
        .collect();
    println!(
        "blade angles (deg): {:?}",
        angles.iter().map(|a| a.to_degrees()).collect::<Vec<_>>()
    );
    assert!(angles.windows(2).all(|w| w[1] < w[0]), "{angles:?}");
}

/// A patient without a ligament gets the springs from the added stiffness:
/// patient 0 + added 200 N/m is the patient with 200 N/m + 0 (the old
/// default, `plausible-v1-faded`; the calibrated default's fitted ligament
/// is 0), to 1e-12 relative in the blade angle at 20 N.
#[test]
fn added_ligament_stiffness_creates_the_springs() {
    let mut bare = Patient::plausible_v1_faded();
    let k = bare.ligament.stiffness_n_per_m;
    assert!(k > 0.0);
    bare.ligament.stiffness_n_per_m = 0.0;
    let mut m = Model::new(
        bare,
        ModelParameters {
            added_ligament_stiffness_n_per_m: k,
            ..ModelParameters::default()
        },
    )
    .unwrap();
    let a = m.step(1.0, 20.0).unwrap().blade_angle_rad;
    let mut with = Model::new(Patient::plausible_v1_faded(), ModelParameters::default()).unwrap();
    let b = with.step(1.0, 20.0).unwrap().blade_angle_rad;
    assert!((a - b).abs() <= 1e-12 * b, "{a} vs {b}");
}

/// yeoh_c20 = 486 Pa (Gérard et al. 2005) on the default Mooney-Rivlin
/// tongue, and on the linear one: the stiffened tongue turns the blade less
/// at 35 N (the term has no small-strain stiffness, so the effect is the
/// stiffening at the tongue's finite strains).
#[test]
fn yeoh_c20_stiffens_the_tongue() {
    for material in [MaterialKind::MooneyRivlin, MaterialKind::Linear] {
        let p = |c20: f64| ModelParameters {
            material,
            yeoh_c20_pa: c20,
            ..ModelParameters::default()
        };
        let a0 = at(p(0.0), 35.0).blade_angle_rad;
        let a1 = at(p(486.0), 35.0).blade_angle_rad;
        let a2 = at(p(5e4), 35.0).blade_angle_rad;
        println!(
            "{material:?}: blade angle at 35 N {:.5} / {:.5} / {:.5} deg (C20 = 0, 486, 5e4 Pa)",
            a0.to_degrees(),
            a1.to_degrees(),
            a2.to_degrees()
        );
        assert!(a1 < a0 && a2 < a1, "{material:?}: {a0} {a1} {a2}");
    }
}

/// The ends of the incisor_offset range in both cases (easy, 1.5 cm
/// prosthesis) build and load to 20 N, or are refused with an error naming
/// prosthesis_thickness + incisor_offset (a tip the blade cannot be
/// inserted under).
#[test]
fn incisor_offset_range_ends() {
    for prosthesis in [0.0, 0.015] {
        for offset in [-0.01, 0.02] {
            let p = ModelParameters {
                prosthesis_thickness_m: prosthesis,
                incisor_offset_m: offset,
                ..ModelParameters::default()
            };
            match Model::new(Patient::default(), p) {
                Ok(mut m) => {
                    let o = *m.step(1.0, 20.0).unwrap();
                    println!(
                        "prosthesis {prosthesis}, offset {offset}: view {:.3} cm, blade angle \
                         {:.4} deg",
                        o.view_m * 100.0,
                        o.blade_angle_rad.to_degrees()
                    );
                }
                Err(e) => {
                    println!("prosthesis {prosthesis}, offset {offset}: {e}");
                    assert!(
                        e.to_string()
                            .contains("prosthesis_thickness + incisor_offset"),
                        "{e}"
                    );
                }
            }
        }
    }
}

/// The difficult case's insertion uses the incisor point with the offset: on
/// a patient whose 1.5 cm prosthesis reaches into the unloaded blade (the
/// tooth-axis direction of tests/difficult_case.rs, 20°), a 1.3 cm
/// prosthesis with incisor_offset = 2 mm inserts the blade as the 1.5 cm one
/// does: the same unloaded blade angle (> 1°) and incisor point, to 1e-9
/// relative (1.3 cm + 2 mm is 1.5 cm to rounding); without the offset
/// the 1.3 cm prosthesis inserts it less far.
#[test]
fn incisor_offset_enters_the_insertion_of_the_difficult_case() {
    let patient = Patient {
        prosthesis_direction_deg: 20.0,
        ..Patient::plausible_v1_faded()
    };
    let build = |prosthesis: f64, offset: f64| {
        Model::new(
            patient.clone(),
            ModelParameters {
                prosthesis_thickness_m: prosthesis,
                incisor_offset_m: offset,
                ..ModelParameters::default()
            },
        )
        .unwrap()
    };
    let full = build(0.015, 0.0);
    let sum = build(0.013, 0.002);
    let short = build(0.013, 0.0);
    let (a_full, a_sum, a_short) = (
        full.outputs().blade_angle_rad,
        sum.outputs().blade_angle_rad,
        short.outputs().blade_angle_rad,
    );
    println!(
        "unloaded blade angle: 1.5 cm {:.4} deg, 1.3 cm + 2 mm {:.4} deg, 1.3 cm {:.4} deg",
        a_full.to_degrees(),
        a_sum.to_degrees(),
        a_short.to_degrees()
    );
    assert!(a_full.to_degrees() > 1.0);
    assert!((a_sum - a_full).abs() <= 1e-9 * a_full, "{a_sum} {a_full}");
    for k in 0..2 {
        assert!((sum.incisor()[k] - full.incisor()[k]).abs() < 1e-15);
    }
    assert!(a_short < a_full - 1e-3, "{a_short} {a_full}");
}
