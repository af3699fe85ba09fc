//! Mesh independence of the tongue's elastic supports (issue 10): the
//! per-area attachment law `tongue.attachment_traction_n_per_m3` (K_i =
//! k_a ∫_Γ N_i w dA) and the per-area mandible floor
//! `mandible.penalty_n_per_m3` (K_i = k_a ∫_base N_i dA) give the same total
//! stiffness at every mesh refinement; the per-node laws, kept for the
//! pinned patients, do not.

use laryngoscopy::model::anatomy::Patient;

fn total(springs: &[(usize, f64)]) -> f64 {
    springs.iter().map(|&(_, k)| k).sum()
}

/// The calibrated patient with the per-area laws: k_a = 1e9 N/m³ for the
/// attachment, 2e9 N/m³ for the floor.
fn per_area() -> Patient {
    let mut p = Patient::calibrated();
    p.tongue.attachment_traction_n_per_m3 = Some(1e9);
    p.mandible.penalty_n_per_m3 = Some(2e9);
    p
}

/// A uniformly attached front face (w = 1 on all of it, no lateral
/// attachment): the total stiffness is k_a × the face's area, the planar
/// rectangle width × |dorsum front point − anterior base point|, at
/// refinements 1, 2, 3, to 1e-10 relative (the midpoint rule is exact for a
/// rectangle's constant Jacobian, and Σ_i N_i = 1).
#[test]
fn a_uniformly_attached_face_has_the_same_total_stiffness_at_every_refinement() {
    let mut p = per_area();
    p.tongue.genioglossus_from_z_m = -1.0;
    p.tongue.lateral_attachment_to_x_m = -1.0;
    let t = &p.tongue;
    let d = p.arc_point(t.dorsum_start_deg, t.dorsum_radius_m);
    let b = t.base_anterior_m;
    let area = t.width_m * (d[0] - b[0]).hypot(d[1] - b[1]);
    let expected = 1e9 * area;
    for r in 1..=3 {
        let springs = p.attachment_springs(r).unwrap();
        let k = total(&springs);
        eprintln!(
            "refinement {r}: {} springs, total {k:.6e} N/m (k_a A = {expected:.6e})",
            springs.len()
        );
        assert!(
            ((k - expected) / expected).abs() < 1e-10,
            "refinement {r}: total {k} N/m, expected {expected} N/m"
        );
        // every node of the face, corners a quarter, edges half of an
        // interior node's share
        let n = t.elements.map(|c| c * r);
        assert_eq!(springs.len(), (n[1] + 1) * (n[2] + 1));
    }
}

/// The calibrated patient's own regions (8-mm smoothstep edges, the front
/// face's lower part and the lateral faces' lower anterior corners): the
/// total attached stiffness k_a ∫_Γ w dA agrees between refinements 1, 2
/// and 3 within 0.5 % (the quadrature of the smoothstep, and the bilinear
/// faces' approximation of the block's map, converge with r). The per-node
/// law (k/r² at every node of weight w > 0) on the same regions changes by
/// more than 10 % from refinement 1 to 2: the defect this law removes.
#[test]
fn the_calibrated_regions_have_a_refinement_independent_total_stiffness() {
    let p = per_area();
    let k: Vec<f64> = (1..=3)
        .map(|r| total(&p.attachment_springs(r).unwrap()))
        .collect();
    eprintln!("per area: total {k:?} N/m at refinements 1, 2, 3");
    for r in 1..3 {
        assert!(
            ((k[r] - k[0]) / k[0]).abs() < 5e-3,
            "per-area totals {k:?} N/m"
        );
    }
    let old = Patient::calibrated();
    let k_old: Vec<f64> = (1..=2)
        .map(|r| total(&old.attachment_springs(r).unwrap()))
        .collect();
    eprintln!("per node: total {k_old:?} N/m at refinements 1, 2");
    assert!(
        ((k_old[1] - k_old[0]) / k_old[0]).abs() > 0.1,
        "per-node totals {k_old:?} N/m"
    );
}

/// The mandible floor per area: the total penalty of the base nodes is
/// k_a × the base's area (a planar rectangle: the straight base × the
/// width) at refinements 1, 2, 3; per node it is (n_x + 1)(n_y + 1) × k,
/// growing as r².
#[test]
fn the_floor_penalty_per_area_is_independent_of_refinement() {
    let p = per_area();
    let t = &p.tongue;
    let (a, b) = (t.base_anterior_m, t.base_posterior_m);
    let expected = 2e9 * t.width_m * (b[0] - a[0]).hypot(b[1] - a[1]);
    for r in 1..=3 {
        let k = total(&p.floor_penalties(r).unwrap());
        assert!(
            ((k - expected) / expected).abs() < 1e-10,
            "refinement {r}: total {k} N/m, expected {expected} N/m"
        );
        let old = Patient::calibrated().floor_penalties(r).unwrap();
        let n = t.elements.map(|c| c * r);
        assert_eq!(old.len(), (n[0] + 1) * (n[1] + 1));
        assert_eq!(total(&old), old.len() as f64 * 2e5);
    }
}

/// The per-area fields are validated: a non-positive traction is an error
/// that names the field.
#[test]
fn a_non_positive_traction_is_an_error_naming_the_field() {
    let mut p = per_area();
    p.tongue.attachment_traction_n_per_m3 = Some(0.0);
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("tongue.attachment_traction_n_per_m3"), "{e}");
    let mut p = per_area();
    p.mandible.penalty_n_per_m3 = Some(-1.0);
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("mandible.penalty_n_per_m3"), "{e}");
}
