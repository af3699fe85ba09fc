//! A restrained translating blade (issue 10, docs/difficult-case.md):
//! [`laryngoscopy::model::anatomy::BladeTranslation`].
//!
//! * Finite-difference tangents of everything attached to a translating
//!   rigid body (dofs [θ₁…θ_n, t_x, t_z], **x** = **p** + **t** +
//!   **R**(θ)(**X** − **p**)): the arc contact (a tongue node inside, the
//!   incisor point outside; clear of the edge bands, in them and in a
//!   corner), the frictional arc contact, the hand's spring at a handle
//!   point off the pivot and a follower face load. Central differences,
//!   h = 1e-8, energy → force and force → tangent, tolerance 1e-6 of each
//!   block's largest entry (blocks: point dofs, angles, translations), as
//!   in tests/contact_tangents.rs.
//! * The model with the translation: the blade's balance of forces and
//!   moments, the teeth's reaction (one-sided, pushing), the limit of a
//!   stiff hand (the fixed pivot), the switch's serialisation and bounds.
//! * `translation_table` (ignored): the table of docs/difficult-case.md.

use laryngoscopy::engine::contact::{ArcContact, ContactPoint, FrictionalArcContact, Side};
use laryngoscopy::engine::mesh::{Mesh, Point, StructuredBlock};
use laryngoscopy::engine::problem::{
    Anchor, BodyForce, Configuration, Curve, Interaction, LocalContribution, Spring, SpringKind,
};
use laryngoscopy::engine::rigid::RigidBody;
use laryngoscopy::model::anatomy::{BladeTranslation, Patient};
use laryngoscopy::model::loading::paper_curve;
use laryngoscopy::model::{BladeReactions, MaterialKind, Model, ModelParameters, Outputs};
use nalgebra::Vector3;

const H: f64 = 1e-8;
const TOL: f64 = 1e-6;
const BAND: f64 = 0.0025;
const NODE: usize = 6;

fn mesh() -> Mesh {
    StructuredBlock::boxed([0.02; 3], [1, 1, 1])
        .build()
        .unwrap()
}

/// A translating blade: a hinge about y, or the axes y then z, with the
/// translations along x and z.
fn body(axes: usize) -> RigidBody {
    let a = if axes == 1 {
        vec![Vector3::y()]
    } else {
        vec![Vector3::y(), Vector3::z()]
    };
    RigidBody::new("blade", Point::new(0.08, 0.0, 0.03), a)
        .unwrap()
        .with_translations(vec![Vector3::x(), Vector3::z()])
        .unwrap()
}

/// The node displaced by (1, 0.3, −0.5) mm, the blade turned by 0.05 rad
/// (and yawed by −0.03 rad) and translated by (1.5, −2) mm.
fn state(mesh: &Mesh, b: &RigidBody) -> Vec<f64> {
    let o = 3 * mesh.n_nodes();
    let mut u = vec![0.0; o + b.n_dofs()];
    u[3 * NODE] = 0.001;
    u[3 * NODE + 1] = 0.0003;
    u[3 * NODE + 2] = -0.0005;
    u[o] = 0.05;
    if b.n_angles() == 2 {
        u[o + 1] = -0.03;
    }
    let na = b.n_angles();
    u[o + na] = 0.0015;
    u[o + na + 1] = -0.002;
    u
}

fn config<'a>(
    mesh: &'a Mesh,
    bodies: &'a [RigidBody],
    offsets: &'a [usize],
    u: &'a [f64],
    u_old: &'a [f64],
    dt: f64,
) -> Configuration<'a> {
    Configuration {
        time: 0.0,
        mesh,
        bodies,
        u,
        body_offsets: offsets,
        u_old,
        dt,
    }
}

/// (energy, force, tangent) of an interaction at `u`.
fn evaluate(
    i: &dyn Interaction,
    mesh: &Mesh,
    bodies: &[RigidBody],
    u: &[f64],
    u_old: &[f64],
    dt: f64,
) -> (f64, Vec<f64>, Vec<f64>) {
    let offsets = [3 * mesh.n_nodes()];
    let c = config(mesh, bodies, &offsets, u, u_old, dt);
    let m = i.dofs(&c).len();
    let (mut e, mut f, mut k) = (0.0, vec![0.0; m], vec![0.0; m * m]);
    i.evaluate(
        &c,
        LocalContribution {
            energy: &mut e,
            force: &mut f,
            tangent: Some(&mut k),
        },
    );
    (e, f, k)
}

/// Central differences of energy → force (`energy`: the interaction has a
/// potential) and force → tangent, checked block by block as in
/// tests/contact_tangents.rs: the point's dofs (node block), every entry in
/// an angle's row or column (angle block), every entry in a translation's
/// row or column (translation block); each block's largest error must be
/// below 1e-6 of its largest entry. The forces likewise per group.
#[allow(clippy::too_many_arguments)]
fn assert_fd(
    i: &dyn Interaction,
    mesh: &Mesh,
    bodies: &[RigidBody],
    u: &[f64],
    u_old: &[f64],
    dt: f64,
    energy: bool,
    what: &str,
) {
    let o = 3 * mesh.n_nodes();
    let na = bodies[0].n_angles();
    let offsets = [o];
    let dofs = i.dofs(&config(mesh, bodies, &offsets, u, u_old, dt));
    let m = dofs.len();
    // 0 point dof, 1 angle, 2 translation
    let group = |d: usize| {
        if d < o {
            0
        } else if d < o + na {
            1
        } else {
            2
        }
    };
    let (_, f, k) = evaluate(i, mesh, bodies, u, u_old, dt);
    // [group]: (error, largest entry)
    let mut fe = [[0.0f64; 2]; 3];
    let mut ke = [[0.0f64; 2]; 3];
    for (j, &dj) in dofs.iter().enumerate() {
        let (mut up, mut um) = (u.to_vec(), u.to_vec());
        up[dj] += H;
        um[dj] -= H;
        let (ep, fp, _) = evaluate(i, mesh, bodies, &up, u_old, dt);
        let (em, fm, _) = evaluate(i, mesh, bodies, &um, u_old, dt);
        let gj = group(dj);
        if energy {
            fe[gj][0] = fe[gj][0].max(((ep - em) / (2.0 * H) - f[j]).abs());
        }
        fe[gj][1] = fe[gj][1].max(f[j].abs());
        for (r, &dr) in dofs.iter().enumerate() {
            let err = ((fp[r] - fm[r]) / (2.0 * H) - k[r * m + j]).abs();
            let val = k[r * m + j].abs();
            let gr = group(dr);
            let blocks: &[usize] = match (gr, gj) {
                (0, 0) => &[0],
                (a, b) if a == 2 || b == 2 => {
                    if a == 1 || b == 1 {
                        &[1, 2]
                    } else {
                        &[2]
                    }
                }
                _ => &[1],
            };
            for &b in blocks {
                ke[b][0] = ke[b][0].max(err);
                ke[b][1] = ke[b][1].max(val);
            }
        }
    }
    eprintln!("{what}: force {fe:?}, tangent {ke:?}");
    // the translations carry the interaction
    assert!(
        fe[2][1] > 0.0 && ke[2][1] > 0.0,
        "{what}: the translation is not loaded: {fe:?} {ke:?}"
    );
    for (g, name) in [(0, "point"), (1, "angle"), (2, "translation")] {
        if g == 0 && dofs.iter().all(|&d| d >= o) {
            continue; // no point dofs (a ground point, a body load)
        }
        let (b, c) = (fe[g], ke[g]);
        assert!(b[1] > 0.0 && c[1] > 0.0, "{what}: {name} block is empty");
        assert!(b[0] < TOL * b[1], "{what}: {name} force: {b:?}");
        assert!(c[0] < TOL * c[1], "{what}: {name} tangent: {c:?}");
    }
}

/// Body-frame (|d_xz|, ξ_y, φ) of a point of a translating body relative
/// to the arc centre: ξ = p + Rᵀ(x − p − t).
fn polar(b: &RigidBody, q: &[f64], x: &Point, centre: &Point) -> (f64, f64, f64) {
    let xi = b.pivot + b.rotation(q).tr_mul(&(x - b.pivot - b.translation(q)));
    let d = xi - centre;
    ((d.x * d.x + d.z * d.z).sqrt(), d.y, d.x.atan2(-d.z))
}

#[derive(Debug, Clone, Copy)]
enum Place {
    Clear,
    Start(f64),
    Lateral(f64),
    Corner(f64),
}

/// An arc contact with the point 2 mm into the surface, placed in the strip.
fn placed(
    mesh: &Mesh,
    b: &RigidBody,
    u: &[f64],
    point: ContactPoint,
    side: Side,
    at: Place,
) -> ArcContact {
    let o = 3 * mesh.n_nodes();
    let q = &u[o..o + b.n_dofs()];
    let x = match point {
        ContactPoint::Node(n) => mesh.nodes[n] + Vector3::new(u[3 * n], u[3 * n + 1], u[3 * n + 2]),
        ContactPoint::Ground(p) => p,
        ContactPoint::Face { .. } => unreachable!(),
    };
    let centre = Point::new(0.0, 0.0, 0.05);
    let (dist, y, phi) = polar(b, q, &x, &centre);
    let radius = match side {
        Side::Inside => dist - 0.002,
        Side::Outside => dist + 0.002,
    };
    let beta = BAND / radius;
    let lateral = |t: f64| y.abs() + t * BAND;
    let (half_width, range) = match at {
        Place::Clear => (y.abs() + 2.0 * BAND, (phi - 2.0 * beta, phi + 2.0 * beta)),
        Place::Start(t) => (y.abs() + 2.0 * BAND, (phi - t * beta, phi + 1.0)),
        Place::Lateral(t) => (lateral(t), (phi - 1.0, phi + 1.0)),
        Place::Corner(t) => (lateral(t), (phi - 1.0, phi + (1.0 - t) * beta)),
    };
    ArcContact {
        point,
        body: 0,
        centre,
        radius,
        range,
        half_width,
        side,
        penalty: 1e4,
        edge_band: BAND,
        smoothing: 0.0,
    }
}

/// The arc contact on a translating blade: a tongue node inside the
/// concave surface and the incisor point (a ground point, which only the
/// blade's dofs move) outside the sight-side surface, with one and two
/// rotation axes, clear of the bands, in the band of the angular start
/// (where the incisor point sits when the blade slides out), in a lateral
/// band and in a corner.
#[test]
fn arc_contact_on_a_translating_blade_matches_finite_differences() {
    let mesh = mesh();
    for axes in [1, 2] {
        let bodies = vec![body(axes)];
        let u = state(&mesh, &bodies[0]);
        for (point, side) in [
            (ContactPoint::Node(NODE), Side::Inside),
            (
                ContactPoint::Ground(Point::new(-0.01, 0.0, -0.001)),
                Side::Outside,
            ),
        ] {
            for at in [
                Place::Clear,
                Place::Start(0.2),
                Place::Start(0.6),
                Place::Lateral(0.5),
                Place::Corner(0.3),
            ] {
                if matches!(point, ContactPoint::Ground(_))
                    && matches!(at, Place::Lateral(_) | Place::Corner(_))
                {
                    continue; // the incisor contact has no lateral edge
                }
                let c = placed(&mesh, &bodies[0], &u, point, side, at);
                let offsets = [3 * mesh.n_nodes()];
                let g = c.gap(&config(&mesh, &bodies, &offsets, &u, &u, 0.0));
                assert!((g.gap + 0.002).abs() < 1e-12, "placed 2 mm in: {g:?}");
                let what = format!("{axes} axes, {side:?}, {at:?}");
                assert_fd(&c, &mesh, &bodies, &u, &u, 0.0, true, &what);
            }
        }
    }
}

/// The frictional arc contact on a translating blade, sliding over an
/// increment (Δt = 0.5 s, the node and the blade moved since the last
/// converged state): its unsymmetric tangent against the differences of
/// its force.
#[test]
fn frictional_contact_on_a_translating_blade_matches_finite_differences() {
    let mesh = mesh();
    for axes in [1, 2] {
        let bodies = vec![body(axes)];
        let u = state(&mesh, &bodies[0]);
        let o = 3 * mesh.n_nodes();
        let mut u_old = u.clone();
        u_old[3 * NODE] -= 2e-4;
        u_old[3 * NODE + 1] += 1e-4;
        u_old[o] -= 0.004;
        u_old[o + axes] += 3e-4;
        u_old[o + axes + 1] -= 1e-4;
        for at in [Place::Clear, Place::Lateral(0.5)] {
            let c = FrictionalArcContact {
                contact: placed(
                    &mesh,
                    &bodies[0],
                    &u,
                    ContactPoint::Node(NODE),
                    Side::Inside,
                    at,
                ),
                coefficient: 0.3,
                regularisation_velocity: 1e-4,
            };
            assert!(!c.symmetric());
            let what = format!("friction, {axes} axes, {at:?}");
            assert_fd(&c, &mesh, &bodies, &u, &u_old, 0.5, false, &what);
        }
    }
}

/// The hand's spring at a handle point off the pivot (the body point H
/// tied to the ground point H, ψ = ½ k |x_H(q) − H|²) and a follower face
/// load on a translating blade.
#[test]
fn hand_spring_and_follower_load_on_a_translating_blade_match_finite_differences() {
    let mesh = mesh();
    for axes in [1, 2] {
        let bodies = vec![body(axes)];
        let u = state(&mesh, &bodies[0]);
        let h = Point::new(-0.01, 0.004, -0.002);
        let spring = Spring {
            a: Anchor::Ground(h),
            b: Anchor::Body { body: 0, point: h },
            stiffness: 1000.0,
            kind: SpringKind::Linear,
        };
        assert_fd(
            &spring,
            &mesh,
            &bodies,
            &u,
            &u,
            0.0,
            true,
            &format!("hand, {axes} axes"),
        );
        let load = BodyForce {
            body: 0,
            point: Point::new(0.03, 0.0, 0.01),
            force: Vector3::new(0.4, 0.1, 0.8),
            follower: true,
            curve: Curve::constant(),
        };
        assert_fd(
            &load,
            &mesh,
            &bodies,
            &u,
            &u,
            0.0,
            false,
            &format!("load, {axes} axes"),
        );
    }
}

/// The body's kinematics: **x** = **p** + **t** + **R**(**X** − **p**), the
/// translation columns of ∂**x**/∂q are the directions, and a direction
/// does not move with **t**.
#[test]
fn a_translating_body_point_moves_with_the_translation() {
    let b = body(2);
    let q = [0.2, -0.1, 0.003, -0.004];
    let x0 = Point::new(0.01, 0.02, -0.03);
    let k = b.point(&q, &x0);
    let expected = b.pivot + Vector3::new(0.003, 0.0, -0.004) + b.rotation(&q) * (x0 - b.pivot);
    assert!((k.x - expected).norm() < 1e-15);
    assert_eq!(k.n, 4);
    assert_eq!((k.jac[2], k.jac[3]), (Vector3::x(), Vector3::z()));
    let d = b.direction(&q, &Vector3::x());
    assert_eq!((d.jac[2], d.jac[3]), (Vector3::zeros(), Vector3::zeros()));
    assert!(RigidBody::new("b", Point::zeros(), vec![Vector3::y()])
        .unwrap()
        .with_translations(vec![Vector3::zeros()])
        .is_err());
}

fn params(material: MaterialKind, e: f64, prosthesis: f64) -> ModelParameters {
    ModelParameters {
        material,
        stiffness_pa: e,
        prosthesis_thickness_m: prosthesis,
        ..ModelParameters::default()
    }
}

/// `p` with the translating blade, the hand's stiffness `k` (N/m) at
/// `handle` (`None`: the pivot).
fn translating(mut p: Patient, k: f64, handle: Option<[f64; 2]>) -> Patient {
    p.blade.translation = Some(BladeTranslation {
        hand_stiffness_n_per_m: k,
        handle_point_m: handle,
    });
    p
}

/// The tooth-axis prosthesis (20°): its 1.5 cm tip reaches 4 mm into the
/// unloaded blade, so the blade is inserted under it.
fn tooth_axis(p: Patient) -> Patient {
    Patient {
        prosthesis_direction_deg: 20.0,
        ..p
    }
}

/// A run to the peak (11 s) of the paper's curve: the outputs, the
/// blade's reactions and translation there, and the model.
fn peak(
    p: &Patient,
    m: ModelParameters,
    force: f64,
) -> laryngoscopy::Result<(Outputs, BladeReactions, [f64; 2], Model)> {
    let c = paper_curve(force, 20)?;
    let mut model = Model::new(p.clone(), m)?;
    for k in 1..=11 {
        let t = k as f64;
        model.step(t, c.eval(t))?;
    }
    Ok((
        *model.outputs(),
        model.blade_reactions()?,
        model.blade_translation(),
        model,
    ))
}

/// The loaded tooth (the old default patient `plausible-v1-faded`, where the
/// tooth is loaded: on the calibrated default it stays 7 mm clear of the
/// blade in this run; tooth-axis prosthesis, Mooney-Rivlin
/// 3e5 Pa, 52 N, hand 1000 N/m at the pivot): the blade is in balance,
/// every row of its residual (θ, t_x, t_z) below 1e-6 of the loads' part;
/// the force that loads, tongue and tooth leave unbalanced is the hand's
/// within the seven 10 N/m springs (< 0.2 N), and the moment about the
/// moving pivot closes to 1 % of the loads' moment. The tooth's penalty
/// contact pushes the blade (towards the dorsum centre, never pulling),
/// carries load only where it penetrates, and the easy case's blade angle
/// differs from it by more than 1 %.
#[test]
fn the_translating_blade_is_in_balance_and_the_teeth_push_it() {
    let p = translating(tooth_axis(Patient::plausible_v1_faded()), 1000.0, None);
    let (o, r, t, model) = peak(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.015), 52.0).unwrap();
    let (applied, resisting) = model.blade_moments();
    assert_eq!(applied.len(), 3);
    for (a, b) in applied.iter().zip(&resisting) {
        assert!(
            (a - b).abs() < 1e-6 * a.abs().max(1.0),
            "{applied:?} vs {resisting:?}"
        );
    }
    let d = ((r.pivot_n[0] - r.hand_n[0]).powi(2) + (r.pivot_n[1] - r.hand_n[1]).powi(2)).sqrt();
    assert!(d < 0.2, "{r:?}");
    assert!(
        r.moment_residual_n_m.abs() < 0.01 * r.load_moment_n_m.abs(),
        "{r:?}"
    );
    // the hand holds the translation: k t = −hand force
    assert!(
        (1000.0 * t[0] + r.hand_n[0]).abs() < 1e-9 && (1000.0 * t[1] + r.hand_n[1]).abs() < 1e-9
    );
    // the teeth push
    assert!(r.incisor_contact_n > 1.0, "{r:?}");
    assert!(r.incisor_gap_m < 0.0, "{r:?}");
    let c = p.tongue.dorsum_centre_m;
    let inc = p.incisor_with_prosthesis(0.015);
    let inward = [c[0] - inc[0], c[1] - inc[1]];
    let push = r.incisor_n[0] * inward[0] + r.incisor_n[1] * inward[1];
    assert!(push > 0.0, "the tooth pulls: {r:?}");
    let (easy, re, _, _) = peak(&p, params(MaterialKind::MooneyRivlin, 3e5, 0.0), 52.0).unwrap();
    assert_eq!(re.incisor_contact_n, 0.0);
    assert!(re.incisor_gap_m > 0.0);
    let rel = (o.blade_angle_rad - easy.blade_angle_rad).abs() / easy.blade_angle_rad.abs();
    assert!(
        rel > 0.01,
        "{} vs {}",
        o.blade_angle_rad,
        easy.blade_angle_rad
    );
}

/// At every second of the 35 N run the tooth's force is never negative
/// and is carried only with penetration (a one-sided contact).
#[test]
fn the_tooth_contact_is_one_sided_along_the_run() {
    let p = translating(tooth_axis(Patient::default()), 1000.0, None);
    let c = paper_curve(35.0, 20).unwrap();
    let mut model = Model::new(p, params(MaterialKind::MooneyRivlin, 3e5, 0.015)).unwrap();
    let mut loaded = 0;
    for k in 0..=11 {
        if k > 0 {
            model.step(k as f64, c.eval(k as f64)).unwrap();
        }
        let r = model.blade_reactions().unwrap();
        assert!(r.incisor_contact_n >= 0.0);
        if r.incisor_contact_n > 0.0 {
            assert!(r.incisor_gap_m <= 0.0, "{k} s: {r:?}");
            loaded += 1;
        } else {
            assert!(r.incisor_gap_m >= 0.0, "{k} s: {r:?}");
        }
    }
    assert!(loaded > 0, "the inserted blade bears on the tip");
}

/// A stiff hand at the pivot (1e7 N/m) is the fixed pivot: the blade angle
/// at 35 N within 1e-3 of the fixed-pivot model's, the translation below
/// 0.01 mm.
#[test]
fn a_stiff_hand_at_the_pivot_is_the_fixed_pivot() {
    let m = || params(MaterialKind::MooneyRivlin, 3e5, 0.0);
    let (fixed, _, _, _) = peak(&Patient::default(), m(), 35.0).unwrap();
    let (held, _, t, _) = peak(&translating(Patient::default(), 1e7, None), m(), 35.0).unwrap();
    let rel = (held.blade_angle_rad - fixed.blade_angle_rad).abs() / fixed.blade_angle_rad.abs();
    assert!(
        rel < 1e-3,
        "{} vs {}",
        held.blade_angle_rad,
        fixed.blade_angle_rad
    );
    assert!(t[0].hypot(t[1]) < 1e-5, "{t:?}");
    assert!(rel > 0.0, "the translation dofs are there");
}

/// The switch is off by default and then not serialised (every patient
/// file stays as it was); on, it round-trips; a stiffness out of its range
/// is an error naming the field.
#[test]
fn the_translation_switch_is_off_by_default_and_checked() {
    let p = Patient::default();
    assert!(p.blade.translation.is_none());
    let json = serde_json::to_string(&p).unwrap();
    assert!(!json.contains("translation"), "{json}");
    let q = translating(p.clone(), 500.0, Some([0.01, 0.02]));
    let back: Patient = serde_json::from_str(&serde_json::to_string(&q).unwrap()).unwrap();
    assert_eq!(back, q);
    let mut bad = translating(p, 0.5, None);
    let e = bad.validate().unwrap_err().to_string();
    assert!(
        e.contains("blade.translation.hand_stiffness_n_per_m"),
        "{e}"
    );
    bad.blade.translation = Some(BladeTranslation::default());
    bad.validate().unwrap();
    assert_eq!(
        BladeTranslation::default().hand_stiffness_n_per_m,
        BladeTranslation::DEFAULT_HAND_STIFFNESS_N_PER_M
    );
}

/// The table of docs/difficult-case.md: `cargo test --release --test
/// blade_translation -- --ignored --nocapture translation_table`.
#[test]
#[ignore = "measurement table for docs/difficult-case.md"]
fn translation_table() {
    println!(
        "patient dir handle material E_dyn F case | angle_deg t_x_mm t_z_mm tooth_N tooth_push_N tongue_N view_cm incisor_arc_deg incisor_gap_mm"
    );
    for (name, base) in [
        ("calibrated", Patient::calibrated()),
        ("default", Patient::default()),
    ] {
        for dir in [60.0, 20.0] {
            for handle in ["pivot", "start"] {
                let bl = base.blade.clone();
                let h = (handle == "start")
                    .then(|| base.arc_point(bl.start_deg, bl.radius_m + bl.thickness_m));
                let p = translating(
                    Patient {
                        prosthesis_direction_deg: dir,
                        ..base.clone()
                    },
                    BladeTranslation::DEFAULT_HAND_STIFFNESS_N_PER_M,
                    h,
                );
                let c = p.tongue.dorsum_centre_m;
                for (mk, mname, forces) in [
                    (MaterialKind::MooneyRivlin, "MR", &[35.0, 52.0][..]),
                    (MaterialKind::Linear, "linear", &[52.0][..]),
                ] {
                    for e in [3e5, 4e5] {
                        for &f in forces {
                            for (th, case) in [(0.0, "easy"), (0.015, "difficult")] {
                                let head = format!(
                                    "{name} {dir} {handle} {mname} {:.0e} {f} {case}",
                                    e * 10.0
                                );
                                match peak(&p, params(mk, e, th), f) {
                                    Ok((o, r, t, _)) => {
                                        let inc = p.incisor_with_prosthesis(th);
                                        let (ix, iz) = (c[0] - inc[0], c[1] - inc[1]);
                                        let push = (r.incisor_n[0] * ix + r.incisor_n[1] * iz)
                                            / ix.hypot(iz);
                                        println!(
                                            "{head} | {:.4} {:.2} {:.2} {:.2} {:.2} {:.2} {:.3} {:.2} {:.2}",
                                            o.blade_angle_rad.to_degrees(),
                                            t[0] * 1e3,
                                            t[1] * 1e3,
                                            r.incisor_contact_n,
                                            push,
                                            o.contact_force_n,
                                            o.view_m * 100.0,
                                            r.incisor_arc_deg,
                                            r.incisor_gap_m * 1e3
                                        );
                                    }
                                    Err(err) => println!("{head} | error: {err}"),
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}
