//! The blade is rigid: the README's claim that a flanged Macintosh section
//! bends less than 0.1 mm under 52 N, against millimetres of tongue
//! displacement.
//!
//! The claim is an estimate, not a finite-element result: Euler-Bernoulli
//! bending of the blade straightened out to its arc length, clamped at the
//! handle (the proximal end), with the two face loads of the model (half the
//! total each, at the patient's load points, normal to the spatula) — the
//! way a hand holds it. Curvature and the taper of the flange towards the tip
//! are neglected; both change the deflection by tens of per cent, not by
//! the factor of more than 10 that separates it from the tongue's.
//!
//! The section is that of a Macintosh 3 blade: the spatula (the patient's
//! blade width and thickness, 20 × 2 mm) and a flange at right angles to it
//! along its left edge, 15 mm high and 2 mm thick (ISO 7376 blades; measured
//! Macintosh 3 flanges are 14 to 17 mm high). Stainless steel: E = 1.9e12
//! dyn/cm² = 1.9e11 Pa (the paper's value for its 35 blade shells).

use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{MaterialKind, Model, ModelParameters};

/// Young's modulus of the blade's stainless steel, Pa (the paper's 1.9e12 dyn/cm²).
const STEEL_E_PA: f64 = 1.9e11;
/// Height of the Macintosh 3 flange, m.
const FLANGE_HEIGHT_M: f64 = 0.015;
/// The top of the paper's load range, N.
const PEAK_FORCE_N: f64 = 52.0;

/// Second moment of area (m⁴) about the centroidal axis parallel to the
/// spatula of a T-like section: a plate `width × t` and a web `height × t`
/// standing on it.
fn second_moment(width: f64, t: f64, height: f64) -> f64 {
    let (a1, y1) = (width * t, 0.5 * t);
    let (a2, y2) = (height * t, t + 0.5 * height);
    let yc = (a1 * y1 + a2 * y2) / (a1 + a2);
    width * t.powi(3) / 12.0
        + a1 * (y1 - yc).powi(2)
        + t * height.powi(3) / 12.0
        + a2 * (y2 - yc).powi(2)
}

/// Tip deflection of a cantilever of length `l` under point loads (force,
/// distance from the clamp): Σ Fᵢ aᵢ² (3L − aᵢ) / (6 E I).
fn tip_deflection(l: f64, ei: f64, loads: &[(f64, f64)]) -> f64 {
    loads
        .iter()
        .map(|&(f, a)| f * a * a * (3.0 * l - a) / (6.0 * ei))
        .sum()
}

/// The blade's arc length and the distances of its load points from the
/// proximal end, m.
fn blade_geometry(p: &Patient) -> (f64, [f64; 2]) {
    let b = &p.blade;
    let arc = |deg: f64| (deg - b.start_deg).to_radians() * b.radius_m;
    (
        arc(b.end_deg),
        [arc(b.load_points_deg[0]), arc(b.load_points_deg[1])],
    )
}

#[test]
fn second_moment_of_a_plate_is_bh3_over_12() {
    // A web of zero height leaves the plate: b t³/12.
    let i = second_moment(0.02, 0.002, 0.0);
    assert!((i - 0.02 * 0.002f64.powi(3) / 12.0).abs() < 1e-24);
    // A square tube's web alone (zero-width plate): t h³/12 about its centre.
    let i = second_moment(0.0, 0.002, 0.015);
    assert!((i - 0.002 * 0.015f64.powi(3) / 12.0).abs() < 1e-20);
}

#[test]
fn flanged_blade_bends_less_than_a_tenth_of_a_millimetre_under_52_n() {
    let p = Patient::default();
    let (l, a) = blade_geometry(&p);
    let t = p.blade.thickness_m;
    let ei = STEEL_E_PA * second_moment(p.blade.width_m, t, FLANGE_HEIGHT_M);
    let loads = [(0.5 * PEAK_FORCE_N, a[0]), (0.5 * PEAK_FORCE_N, a[1])];
    let delta = tip_deflection(l, ei, &loads);
    eprintln!(
        "blade {:.1} cm, loads at {:.1} and {:.1} cm, EI = {:.1} N m², tip deflection {:.4} mm",
        l * 100.0,
        a[0] * 100.0,
        a[1] * 100.0,
        ei,
        delta * 1e3
    );
    assert!(delta < 1e-4, "tip deflection {delta:e} m");
    // The flange is what makes it rigid: the spatula alone would bend by
    // millimetres, as much as the tongue moves.
    let flat = tip_deflection(
        l,
        STEEL_E_PA * second_moment(p.blade.width_m, t, 0.0),
        &loads,
    );
    assert!(flat > 1e-3, "spatula alone: {flat:e} m");
}

#[test]
fn tongue_moves_more_than_twenty_times_the_blade_bends() {
    let p = Patient::default();
    let (l, a) = blade_geometry(&p);
    let ei = STEEL_E_PA * second_moment(p.blade.width_m, p.blade.thickness_m, FLANGE_HEIGHT_M);
    let delta = tip_deflection(
        l,
        ei,
        &[(0.5 * PEAK_FORCE_N, a[0]), (0.5 * PEAK_FORCE_N, a[1])],
    );
    let params = ModelParameters {
        material: MaterialKind::MooneyRivlin,
        ..ModelParameters::default()
    };
    let mut model = Model::new(p, params).unwrap();
    let curve = paper_curve(PEAK_FORCE_N, 20).unwrap();
    let mut largest: f64 = 0.0;
    for k in 1..=11 {
        let t = k as f64;
        let o = model.step(t, curve.eval(t)).unwrap();
        largest = largest.max(o.tongue_max_displacement_m);
    }
    eprintln!(
        "tongue {:.2} mm, blade {:.4} mm",
        largest * 1e3,
        delta * 1e3
    );
    assert!(
        largest > 20.0 * delta,
        "tongue {largest:e} m, blade {delta:e} m"
    );
}
