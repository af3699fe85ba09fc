//! The view of the vocal cords (`laryngoscopy::model::view`) on geometry computed by
//! hand.
//!
//! Unless stated otherwise: incisor point I = (0, 0), posterior commissure
//! P = (0.118, 0) (the paper's easy-case probe depth, 11.8 cm), cords
//! direction d_c = (0, 1), so the first sight line I → P is the x axis, the
//! anterior side is z > 0 and the cords line is x = 0.118. A sight line
//! through an obstacle point (x, z) then meets the cords at
//! v = 0.118 z / x = D tan θ.

use laryngoscopy::error::Error;
use laryngoscopy::model::view::{
    line_of_sight, paper_view_from_angle, Cords, Obstacle, ObstacleKind, View, DEFAULT_CORD_LENGTH,
};
use nalgebra::{Rotation2, Vector2};

const D: f64 = 0.118;

fn v2(x: f64, z: f64) -> Vector2<f64> {
    Vector2::new(x, z)
}

fn origin() -> Vector2<f64> {
    v2(0.0, 0.0)
}

fn cords() -> Cords {
    Cords::new(v2(D, 0.0), v2(0.0, 1.0))
}

fn view_of(obstacles: &[Obstacle]) -> View {
    line_of_sight(origin(), &cords(), obstacles).unwrap()
}

fn field_of(r: laryngoscopy::Result<View>) -> String {
    match r {
        Err(Error::InvalidParameter { field, .. }) => field,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

fn close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol, "{a} vs {b} (tolerance {tol})");
}

#[test]
fn default_cord_length_is_the_papers_1_80_cm() {
    assert_eq!(DEFAULT_CORD_LENGTH, 0.018);
    assert_eq!(cords().length, 0.018);
    assert_eq!(cords().anterior(), v2(D, 0.018));
}

#[test]
fn single_vertex_gives_atan_one_tenth_and_view_of_1_18_cm() {
    let blade = [v2(0.05, 0.005)];
    let v = view_of(&[Obstacle::blade(&blade)]);
    close(v.angle, 0.1f64.atan(), 1e-15);
    close(v.view, 0.0118, 1e-12);
    assert_eq!(v.tangent_point, Some(v2(0.05, 0.005)));
    assert_eq!(v.limited_by, Some(ObstacleKind::Blade));
    assert!(!v.beyond_cords && !v.unobstructed);
    let end = v.sight_end.unwrap();
    close(end.x, D, 1e-15);
    close(end.y, 0.0118, 1e-12);
    close(v.visible_length(&cords()), 0.0118, 1e-12);
}

#[test]
fn obstacle_below_the_first_sight_line_gives_a_negative_view() {
    // θ = atan(−0.02): v = 0.118 × (−0.02) = −0.00236 m, the sight line passes
    // posterior to the posterior commissure.
    let blade = [v2(0.05, -0.001)];
    let v = view_of(&[Obstacle::blade(&blade)]);
    close(v.angle, (-0.02f64).atan(), 1e-15);
    close(v.view, -0.00236, 1e-12);
    assert!(!v.beyond_cords && !v.unobstructed);
    assert_eq!(v.visible_length(&cords()), 0.0);
}

#[test]
fn the_papers_difficult_case_minus_3_mm_at_13_6_cm() {
    // P at 13.6 cm; an obstacle at elevation atan(−0.3 / 13.6) gives −0.3 cm.
    let c = Cords::new(v2(0.136, 0.0), v2(0.0, 1.0));
    let blade = [v2(0.06, -0.06 * 0.003 / 0.136)];
    let v = line_of_sight(origin(), &c, &[Obstacle::blade(&blade)]).unwrap();
    close(v.view, -0.003, 1e-12);
}

#[test]
fn the_binding_vertex_of_a_polyline_can_be_the_second() {
    // z/x = 0.2, 0.0667, 0.1: the second vertex binds, v = 0.118 × 0.004/0.06.
    let blade = [v2(0.03, 0.006), v2(0.06, 0.004), v2(0.09, 0.009)];
    let v = view_of(&[Obstacle::blade(&blade)]);
    assert_eq!(v.tangent_point, Some(blade[1]));
    close(v.view, D * 0.004 / 0.06, 1e-12);
    close(v.angle, (0.004f64 / 0.06).atan(), 1e-15);
}

#[test]
fn vertices_behind_the_incisor_or_beyond_the_cords_are_ignored() {
    let behind = [v2(-0.01, -0.001), v2(-0.002, -0.003)];
    let beyond = [v2(0.13, 0.0005), v2(0.2, -0.01)];
    // A blade that starts at the incisor point itself (a = 0): only its second
    // vertex obstructs.
    let blade = [v2(0.0, 0.0), v2(0.05, 0.005)];
    let v = view_of(&[
        Obstacle::tongue(&behind),
        Obstacle::tongue(&beyond),
        Obstacle::blade(&blade),
    ]);
    close(v.view, 0.0118, 1e-12);
    assert_eq!(v.tangent_point, Some(v2(0.05, 0.005)));
    assert_eq!(v.limited_by, Some(ObstacleKind::Blade));
}

#[test]
fn a_segment_crossing_the_cords_line_obstructs_up_to_the_crossing() {
    // (0.09, 0.004) → (0.13, 0.002) crosses x = 0.118 at z = 0.004 − 0.002 ×
    // 0.028/0.04 = 0.0026. Every sight line to a cord point above 0.0026
    // crosses this segment before the cords, so v = 0.0026 (the vertex alone
    // would give 0.118 × 0.004/0.09 = 0.00524).
    let tongue = [v2(0.09, 0.004), v2(0.13, 0.002)];
    let v = view_of(&[Obstacle::tongue(&tongue)]);
    close(v.view, 0.0026, 1e-12);
    let q = v.tangent_point.unwrap();
    close(q.x, D, 1e-15);
    close(q.y, 0.0026, 1e-12);
    assert_eq!(v.limited_by, Some(ObstacleKind::Tongue));
    // The same segment reversed.
    let reversed = [tongue[1], tongue[0]];
    close(view_of(&[Obstacle::tongue(&reversed)]).view, 0.0026, 1e-12);
}

#[test]
fn cords_tilted_towards_the_incisor() {
    // d_c = (−sin 20°, cos 20°): the cords line is x = 0.118 − s sin 20°,
    // z = s cos 20°. The sight line z = 0.1 x through (0.05, 0.005) meets it
    // where s cos 20° = 0.1 (0.118 − s sin 20°): s = 0.0118/(cos 20° + 0.1 sin 20°).
    let (s20, c20) = 20f64.to_radians().sin_cos();
    let c = Cords::new(v2(D, 0.0), v2(-s20, c20));
    let blade = [v2(0.05, 0.005)];
    // (0.117, 0.008) projects on I → P before P (0.117 < 0.118) but lies
    // beyond the tilted cords line (x_line(z = 0.008) = 0.118 − 0.008 tan 20° =
    // 0.11509): it does not obstruct, although its elevation is lower.
    let beyond = [v2(0.117, 0.008)];
    let v = line_of_sight(
        origin(),
        &c,
        &[Obstacle::blade(&blade), Obstacle::tongue(&beyond)],
    )
    .unwrap();
    let s = 0.0118 / (c20 + 0.1 * s20);
    close(v.view, s, 1e-12);
    assert_eq!(v.limited_by, Some(ObstacleKind::Blade));
    let end = v.sight_end.unwrap();
    close(end.x, D - s * s20, 1e-12);
    close(end.y, s * c20, 1e-12);
    close(end.y, 0.1 * end.x, 1e-12);
}

#[test]
fn cords_tilted_away_from_the_incisor() {
    // d_c = (sin 20°, cos 20°): x = 0.118 + s sin 20°, z = s cos 20°.
    // (0.119, 0.01) projects beyond P (0.119 > 0.118) but lies before the
    // tilted cords line (x_line(0.01) = 0.12164), and its slope k = 0.01/0.119
    // is below 0.1, so it binds: s cos 20° = k (0.118 + s sin 20°), i.e.
    // s = 0.118 k/(cos 20° − k sin 20°).
    let (s20, c20) = 20f64.to_radians().sin_cos();
    let c = Cords::new(v2(D, 0.0), v2(s20, c20));
    let tongue = [v2(0.05, 0.005), v2(0.119, 0.01)];
    let v = line_of_sight(origin(), &c, &[Obstacle::tongue(&tongue)]).unwrap();
    let k = 0.01 / 0.119;
    close(v.view, D * k / (c20 - k * s20), 1e-12);
    assert_eq!(v.tangent_point, Some(v2(0.119, 0.01)));
    close(v.angle, k.atan(), 1e-15);
}

#[test]
fn the_tongue_binds_instead_of_the_blade() {
    // Blade slopes 0.2 and 0.16, tongue 0.0571 and 0.08: the tongue's first
    // vertex binds, v = 0.118 × 0.004/0.07.
    let blade = [v2(0.03, 0.006), v2(0.05, 0.008)];
    let tongue = [v2(0.07, 0.004), v2(0.1, 0.008)];
    let v = view_of(&[Obstacle::blade(&blade), Obstacle::tongue(&tongue)]);
    assert_eq!(v.limited_by, Some(ObstacleKind::Tongue));
    assert_eq!(v.tangent_point, Some(tongue[0]));
    close(v.view, D * 0.004 / 0.07, 1e-12);
    // Lower the blade below the tongue: now the blade binds.
    let low_blade = [v2(0.03, 0.001)];
    let v = view_of(&[Obstacle::blade(&low_blade), Obstacle::tongue(&tongue)]);
    assert_eq!(v.limited_by, Some(ObstacleKind::Blade));
    close(v.view, D * 0.001 / 0.03, 1e-12);
}

#[test]
fn a_view_longer_than_the_cords_is_flagged_beyond_cords() {
    // 0.118 × 0.2 = 0.0236 > 0.018: the paper's collapsed tongue.
    let far = [v2(0.05, 0.01)];
    let v = view_of(&[Obstacle::tongue(&far)]);
    close(v.view, 0.0236, 1e-12);
    assert!(v.beyond_cords && !v.unobstructed);
    close(v.visible_length(&cords()), 0.018, 0.0);
    // 0.118 × 0.152 = 0.017936 < 0.018: not flagged.
    let near = [v2(0.05, 0.0076)];
    assert!(!view_of(&[Obstacle::tongue(&near)]).beyond_cords);
    // With longer cords the same sight line is not beyond them.
    let long = Cords {
        length: 0.025,
        ..cords()
    };
    assert!(
        !line_of_sight(origin(), &long, &[Obstacle::tongue(&far)])
            .unwrap()
            .beyond_cords
    );
}

#[test]
fn no_obstructing_point_gives_an_unobstructed_view() {
    for obstacles in [
        vec![],
        vec![Obstacle::blade(&[])],
        vec![
            Obstacle::blade(&[v2(-0.01, 0.0)]),
            Obstacle::tongue(&[v2(0.2, 0.05)]),
        ],
    ] {
        let v = view_of(&obstacles);
        assert!(v.unobstructed && v.beyond_cords);
        assert_eq!(v.view, f64::INFINITY);
        assert_eq!(v.tangent_point, None);
        assert_eq!(v.limited_by, None);
        assert_eq!(v.sight_end, None);
        // The supremum: the sight line parallel to the cords.
        close(v.angle, std::f64::consts::FRAC_PI_2, 1e-15);
        assert_eq!(v.visible_length(&cords()), 0.018);
    }
}

#[test]
fn the_anterior_side_is_the_side_the_cords_point_to() {
    // Cords pointing to −z: the anterior side is z < 0.
    let c = Cords::new(v2(D, 0.0), v2(0.0, -1.0));
    let below = [v2(0.05, -0.005)];
    let above = [v2(0.05, 0.005)];
    let v = line_of_sight(origin(), &c, &[Obstacle::blade(&below)]).unwrap();
    close(v.view, 0.0118, 1e-12);
    close(v.angle, 0.1f64.atan(), 1e-15);
    let v = line_of_sight(origin(), &c, &[Obstacle::blade(&above)]).unwrap();
    close(v.view, -0.0118, 1e-12);
}

#[test]
fn the_view_is_invariant_under_rigid_motions_and_reflection() {
    let blade = [v2(0.03, 0.006), v2(0.06, 0.004), v2(0.09, 0.009)];
    let tongue = [v2(0.07, 0.005), v2(0.1, 0.004), v2(0.125, 0.001)];
    let c = Cords::new(v2(D, 0.0), v2(-(0.3f64.sin()), 0.3f64.cos()));
    let reference = line_of_sight(
        origin(),
        &c,
        &[Obstacle::blade(&blade), Obstacle::tongue(&tongue)],
    )
    .unwrap();
    for (angle, mirror) in [(0.0, true), (0.65, false), (-2.0, false), (2.5, true)] {
        let rot = Rotation2::new(angle);
        let shift = v2(0.31, -0.17);
        let map = |p: Vector2<f64>| {
            let p = if mirror { v2(p.x, -p.y) } else { p };
            rot * p + shift
        };
        let dir = |d: Vector2<f64>| rot * if mirror { v2(d.x, -d.y) } else { d };
        let mc = Cords::new(map(c.posterior), dir(c.direction));
        let mb: Vec<_> = blade.iter().map(|&p| map(p)).collect();
        let mt: Vec<_> = tongue.iter().map(|&p| map(p)).collect();
        let v = line_of_sight(
            map(origin()),
            &mc,
            &[Obstacle::blade(&mb), Obstacle::tongue(&mt)],
        )
        .unwrap();
        close(v.view, reference.view, 1e-14);
        close(v.angle, reference.angle, 1e-13);
        assert_eq!(v.limited_by, reference.limited_by);
    }
}

#[test]
fn invalid_inputs_are_errors_naming_the_field() {
    let c = cords();
    let ok = [v2(0.05, 0.005)];
    let obs = [Obstacle::blade(&ok)];
    let nan = f64::NAN;
    assert_eq!(field_of(line_of_sight(v2(nan, 0.0), &c, &obs)), "incisor");
    let bad = Cords {
        posterior: v2(D, f64::INFINITY),
        ..c
    };
    assert_eq!(
        field_of(line_of_sight(origin(), &bad, &obs)),
        "cords.posterior"
    );
    for d in [
        v2(0.0, 2.0),
        v2(0.0, 0.0),
        v2(nan, 1.0),
        v2(0.6, 0.8 + 1e-6),
    ] {
        let bad = Cords { direction: d, ..c };
        assert_eq!(
            field_of(line_of_sight(origin(), &bad, &obs)),
            "cords.direction"
        );
    }
    for l in [0.0, -0.01, nan, f64::INFINITY] {
        let bad = Cords { length: l, ..c };
        assert_eq!(
            field_of(line_of_sight(origin(), &bad, &obs)),
            "cords.length"
        );
    }
    // The incisor point on the cords line x = 0.118, or at P itself.
    assert_eq!(field_of(line_of_sight(v2(D, -0.05), &c, &obs)), "incisor");
    assert_eq!(field_of(line_of_sight(v2(D, 0.0), &c, &obs)), "incisor");
    let with_nan = [v2(0.01, 0.0), v2(0.02, 0.0), v2(0.03, nan)];
    assert_eq!(
        field_of(line_of_sight(
            origin(),
            &c,
            &[Obstacle::blade(&ok), Obstacle::tongue(&with_nan)]
        )),
        "obstacles[1].points[2]"
    );
    let msg = line_of_sight(origin(), &Cords { length: 0.0, ..c }, &obs)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("cords.length"), "{msg}");
}

#[test]
fn the_papers_easy_case_11_8_cm_and_7_degrees_give_1_4_cm() {
    let theta = 7f64.to_radians();
    let arc = paper_view_from_angle(0.118, theta);
    close(arc, 0.014, 0.0005);
    close(arc, 0.118 * theta, 1e-15);
    // The tangent construction with cords perpendicular to I → P gives
    // D tan θ, within 0.6 % of the paper's arc.
    let blade = [v2(0.05, 0.05 * theta.tan())];
    let v = view_of(&[Obstacle::blade(&blade)]);
    close(v.angle, theta, 1e-15);
    close(v.view, 0.118 * theta.tan(), 1e-12);
    assert!((v.view - arc).abs() / arc < 0.006);
    // The paper's difficult case: −0.3 cm at 13.6 cm is −1.26°.
    close(paper_view_from_angle(0.136, -0.003 / 0.136), -0.003, 1e-15);
}

/// The geometry of `scripts/plot_view_construction.py` (docs/view.md's
/// figure), rebuilt here: the script's numbers must be the library's.
fn figure_view(blade_centre_b: f64) -> View {
    let cm = 0.01;
    let alpha = (-35f64).to_radians();
    let tilt = 20f64.to_radians();
    let u = v2(alpha.cos(), alpha.sin());
    let n = v2(-u.y, u.x);
    let frame = |a: f64, b: f64| (u * a + n * b) * cm;
    let linspace = |a0: f64, a1: f64, k: usize| -> Vec<f64> {
        (0..k)
            .map(|i| a0 + i as f64 * (a1 - a0) / (k - 1) as f64)
            .collect()
    };
    let blade: Vec<_> = linspace(0.6, 10.2, 25)
        .into_iter()
        .map(|a| {
            frame(
                a,
                blade_centre_b - (9.3f64.powi(2) - (a - 5.5).powi(2)).sqrt(),
            )
        })
        .collect();
    let dorsum: Vec<_> = linspace(1.5, 9.8, 18)
        .into_iter()
        .map(|a| {
            frame(
                a,
                blade_centre_b - (8.9f64.powi(2) - (a - 5.5).powi(2)).sqrt(),
            )
        })
        .collect();
    let c = Cords::new(u * (11.8 * cm), n * tilt.cos() - u * tilt.sin());
    line_of_sight(
        origin(),
        &c,
        &[Obstacle::blade(&blade), Obstacle::tongue(&dorsum)],
    )
    .unwrap()
}

#[test]
fn the_figure_of_the_docs_matches_the_library() {
    let easy = figure_view(10.0);
    close(easy.view, 0.01397082067, 1e-11);
    close(easy.angle.to_degrees(), 6.614021593, 1e-9);
    assert_eq!(easy.limited_by, Some(ObstacleKind::Blade));
    let difficult = figure_view(9.17);
    close(difficult.view, -0.00303705184, 1e-11);
    close(difficult.angle.to_degrees(), -1.373375109, 1e-9);
    assert_eq!(difficult.limited_by, Some(ObstacleKind::Blade));
}
