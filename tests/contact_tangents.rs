//! Finite-difference checks of the contacts.
//!
//! # Plane contact
//!
//! [`laryngoscopy::engine::contact::PlaneContact`]: penalty energy
//! ψ = ½ k ⟨−g⟩², g = (**x** − **p**) · **n**, force k g **n** and tangent
//! k **n** **n**ᵀ where g ≤ 0, nothing where g > 0.
//!
//! Central differences (the pattern of the `ArcContact` unit tests in
//! `src/engine/contact.rs`), with h = 1e-8 m, of the energy → force and of
//! the force → tangent, tolerance 1e-6 of the largest entry (ψ is quadratic
//! on each side of the kink, so the error is rounding only, about
//! ε ψ/h ≈ 1e-9):
//!
//! * active, 2 mm of penetration, an oblique normal;
//! * inactive, 2 mm clear: zero energy, force and tangent, and zero
//!   differences;
//! * near the kink, 1 µm (100 h) on either side, so that the differences do
//!   not straddle it: the same results as far from it;
//! * at the kink g = 0, which counts as active (zero force, full stiffness,
//!   so that a surface that starts touching resists from the first
//!   iteration): the tangent is the one-sided derivative of the force on the
//!   penetrating side.
//!
//! # Arc contact with faded edges
//!
//! [`laryngoscopy::engine::contact::ArcContact`] with an edge band b: ψ =
//! ½ k w ⟨−g⟩², w = S(t_y) S(t₀) S(t₁) the C² smoothstep of the position
//! in the band at the lateral edges (t_y = (h − |ξ_y|)/b) and at the angular
//! ends (t₀ = (φ − φ₀)R/b, t₁ = (φ₁ − φ)R/b). A node (3 dofs + the blade
//! angle) and a ground point (the angle only) 2 mm into the surface, with
//! the blade turned by 0.05 rad, at t = 0.2, 0.5 and 0.85 into the band at
//! each lateral edge (ξ_y > 0 and < 0), at each angular end, and in a
//! corner where a lateral and an angular band overlap. Central differences
//! with h = 1e-8 (m or rad) of the energy → force and force → tangent;
//! tolerance 1e-6 of the largest entry, checked separately for the node
//! block and for the angle's row. The truncation error is about
//! h² ψ‴/ψ′ ~ (h/b)² ≈ 2e-11 with b = 2.5 mm and the rounding ε ψ/h ≈ 1e-9
//! of the force; the edge terms ½ k g² ∇w are of the size of the normal
//! terms (g/b ≈ 1), so a wrong or missing derivative of w fails by orders
//! of magnitude. Also checked: w equals S(t) of the placement, the tangent
//! is symmetric, points clear of the band give exactly the hard-edged
//! contact, and beyond the edge nothing.

use laryngoscopy::engine::contact::{ArcContact, ContactPoint, PlaneContact, Side};
use laryngoscopy::engine::mesh::{Mesh, Point, StructuredBlock};
use laryngoscopy::engine::problem::{Configuration, Interaction, LocalContribution};
use laryngoscopy::engine::reference_cell::quad_shape;
use laryngoscopy::engine::rigid::RigidBody;
use nalgebra::Vector3;

const H: f64 = 1e-8;
const TOL: f64 = 1e-6;
const PENALTY: f64 = 2e5;
const NODE: usize = 6;

fn mesh() -> Mesh {
    StructuredBlock::boxed([0.02; 3], [1, 1, 1])
        .build()
        .unwrap()
}

fn normal() -> Vector3<f64> {
    Vector3::new(0.3, -0.2, 1.0).normalize()
}

/// A plane with the node at signed gap `gap` in the configuration `u0`.
fn contact_at_gap(mesh: &Mesh, u0: &[f64], gap: f64) -> PlaneContact {
    let x = mesh.nodes[NODE] + Vector3::new(u0[3 * NODE], u0[3 * NODE + 1], u0[3 * NODE + 2]);
    let n = normal();
    PlaneContact {
        node: NODE,
        point: x - n * gap,
        normal: n,
        penalty: PENALTY,
    }
}

/// (energy, force, tangent) over the contact's 3 dofs at `u`.
fn evaluate(mesh: &Mesh, c: &PlaneContact, u: &[f64]) -> (f64, [f64; 3], [f64; 9]) {
    let config = Configuration {
        time: 0.0,
        mesh,
        bodies: &[],
        u,
        body_offsets: &[],
        u_old: u,
        dt: 0.0,
    };
    let mut e = 0.0;
    let mut f = [0.0; 3];
    let mut k = [0.0; 9];
    c.evaluate(
        &config,
        LocalContribution {
            energy: &mut e,
            force: &mut f,
            tangent: Some(&mut k),
        },
    );
    (e, f, k)
}

fn state(mesh: &Mesh) -> Vec<f64> {
    let mut u = vec![0.0; 3 * mesh.n_nodes()];
    u[3 * NODE] = 0.001;
    u[3 * NODE + 1] = -0.0004;
    u[3 * NODE + 2] = -0.0005;
    u
}

/// Largest errors of the central differences: (energy → force, force →
/// tangent), and the largest force and tangent entries.
fn fd_errors(mesh: &Mesh, c: &PlaneContact, u: &[f64]) -> (f64, f64, f64, f64) {
    let dofs = c.dofs(&Configuration {
        time: 0.0,
        mesh,
        bodies: &[],
        u,
        body_offsets: &[],
        u_old: u,
        dt: 0.0,
    });
    assert_eq!(dofs, vec![3 * NODE, 3 * NODE + 1, 3 * NODE + 2]);
    let (_, f, k) = evaluate(mesh, c, u);
    let (mut ef, mut ek) = (0.0f64, 0.0f64);
    for (j, &dj) in dofs.iter().enumerate() {
        let mut up = u.to_vec();
        let mut um = u.to_vec();
        up[dj] += H;
        um[dj] -= H;
        let (ep, fp, _) = evaluate(mesh, c, &up);
        let (em, fm, _) = evaluate(mesh, c, &um);
        ef = ef.max(((ep - em) / (2.0 * H) - f[j]).abs());
        for i in 0..3 {
            ek = ek.max(((fp[i] - fm[i]) / (2.0 * H) - k[i * 3 + j]).abs());
        }
    }
    let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let kmax = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (ef, ek, fmax, kmax)
}

#[test]
fn active_plane_contact_force_and_tangent_match_finite_differences() {
    let mesh = mesh();
    let u = state(&mesh);
    for gap in [-2e-3, -1e-6] {
        let c = contact_at_gap(&mesh, &u, gap);
        let (ef, ek, fmax, kmax) = fd_errors(&mesh, &c, &u);
        eprintln!("gap {gap:e}: force error {ef:e} of {fmax:e}, tangent error {ek:e} of {kmax:e}");
        assert!(
            (fmax - PENALTY * gap.abs() * normal().amax()).abs() < 1e-9 * fmax,
            "force k|g| n: {fmax:e}"
        );
        assert!(
            (kmax - PENALTY * normal().amax().powi(2)).abs() < 1e-9 * kmax,
            "tangent k n nᵀ: {kmax:e}"
        );
        assert!(
            ef < TOL * fmax,
            "gap {gap:e}: force vs energy {ef:e} of {fmax:e}"
        );
        assert!(
            ek < TOL * kmax,
            "gap {gap:e}: tangent vs force {ek:e} of {kmax:e}"
        );
    }
}

#[test]
fn inactive_plane_contact_is_zero_with_zero_differences() {
    let mesh = mesh();
    let u = state(&mesh);
    for gap in [2e-3, 1e-6] {
        let c = contact_at_gap(&mesh, &u, gap);
        let (e, f, k) = evaluate(&mesh, &c, &u);
        assert_eq!((e, f, k), (0.0, [0.0; 3], [0.0; 9]), "gap {gap:e}");
        let (ef, ek, _, _) = fd_errors(&mesh, &c, &u);
        assert_eq!((ef, ek), (0.0, 0.0), "gap {gap:e}: differences");
    }
}

#[test]
fn plane_contact_at_the_kink_has_the_stiffness_of_the_penetrating_side() {
    let mesh = mesh();
    let u = state(&mesh);
    let c = contact_at_gap(&mesh, &u, 0.0);
    let (e, f, k) = evaluate(&mesh, &c, &u);
    // g = 0 up to the rounding of placing the plane
    assert!(
        e.abs() < 1e-20 && f.iter().all(|v| v.abs() < 1e-12),
        "{e:e} {f:?}"
    );
    let n = normal();
    let kmax = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(kmax > 0.0, "g = 0 counts as active");
    // one-sided differences into the plane: u − h n per dof direction j,
    // ∂f_i/∂u_j ≈ (f_i(u) − f_i(u − h e_j·sign)) / h taken along −n
    let mut um = u.clone();
    for i in 0..3 {
        um[3 * NODE + i] -= H * n[i];
    }
    let (_, fm, _) = evaluate(&mesh, &c, &um);
    for i in 0..3 {
        // K (−h n) ≈ f(u − h n) − f(u)
        let predicted: f64 = (0..3).map(|j| k[i * 3 + j] * (-H * n[j])).sum();
        let actual = fm[i] - f[i];
        assert!(
            (predicted - actual).abs() < TOL * PENALTY * H,
            "component {i}: {predicted:e} vs {actual:e}"
        );
    }
    // and on the admissible side the force vanishes
    let mut up = u.clone();
    for i in 0..3 {
        up[3 * NODE + i] += H * n[i];
    }
    let (ep, fp, kp) = evaluate(&mesh, &c, &up);
    assert_eq!((ep, fp, kp), (0.0, [0.0; 3], [0.0; 9]));
}

const BAND: f64 = 0.0025;

fn blade() -> Vec<RigidBody> {
    vec![RigidBody::new("blade", Point::new(0.08, 0.0, 0.03), vec![Vector3::y()]).unwrap()]
}

/// The blade's angle follows the 8 nodes' 24 displacements.
static BODY_OFFSETS: [usize; 1] = [24];

fn arc_config<'a>(mesh: &'a Mesh, bodies: &'a [RigidBody], u: &'a [f64]) -> Configuration<'a> {
    assert_eq!(3 * mesh.n_nodes(), BODY_OFFSETS[0]);
    Configuration {
        time: 0.0,
        mesh,
        bodies,
        u,
        body_offsets: &BODY_OFFSETS,
        u_old: u,
        dt: 0.0,
    }
}

/// (energy, force, tangent) of an arc contact at `u`.
fn arc_evaluate(
    mesh: &Mesh,
    bodies: &[RigidBody],
    c: &ArcContact,
    u: &[f64],
) -> (f64, Vec<f64>, Vec<f64>) {
    let config = arc_config(mesh, bodies, u);
    let m = c.dofs(&config).len();
    let mut e = 0.0;
    let mut f = vec![0.0; m];
    let mut k = vec![0.0; m * m];
    c.evaluate(
        &config,
        LocalContribution {
            energy: &mut e,
            force: &mut f,
            tangent: Some(&mut k),
        },
    );
    (e, f, k)
}

/// The node's state: displaced by (1, uy, −0.5) mm, the blade turned by 0.05 rad.
fn arc_state(mesh: &Mesh, uy: f64) -> Vec<f64> {
    let mut u = vec![0.0; 3 * mesh.n_nodes() + 1];
    u[3 * NODE] = 0.001;
    u[3 * NODE + 1] = uy;
    u[3 * NODE + 2] = -0.0005;
    u[3 * mesh.n_nodes()] = 0.05;
    u
}

/// Body-frame (|d_xz|, ξ_y, φ) of the contact point at `u`, relative to the centre.
fn body_frame_polar(
    mesh: &Mesh,
    bodies: &[RigidBody],
    c: &ArcContact,
    u: &[f64],
) -> (f64, f64, f64) {
    let config = arc_config(mesh, bodies, u);
    let x = c.point.position(config.mesh, u);
    let b = &bodies[0];
    let q = body_frame_rotation(b, config.body_angles(0));
    let d = b.pivot + q * (x - b.pivot) - c.centre;
    ((d.x * d.x + d.z * d.z).sqrt(), d.y, d.x.atan2(-d.z))
}

/// Where the point sits in the strip.
#[derive(Debug, Clone, Copy)]
enum Place {
    /// t into the band of the lateral edge on the point's side.
    Lateral(f64),
    /// t into the band of the start φ₀.
    Start(f64),
    /// t into the band of the end φ₁.
    End(f64),
    /// t into both the lateral band and the end band.
    Corner(f64),
    /// Clear of every band by a margin.
    Clear,
}

/// A contact with the point 2 mm into the surface, placed as `place` says.
fn placed(
    mesh: &Mesh,
    bodies: &[RigidBody],
    point: ContactPoint,
    side: Side,
    u: &[f64],
    place: Place,
    band: f64,
) -> ArcContact {
    let mut c = ArcContact {
        point,
        body: 0,
        centre: Point::new(0.0, 0.0, 0.05),
        radius: 0.05,
        range: (-1.5, 1.5),
        half_width: 0.05,
        side,
        penalty: 1e4,
        edge_band: band,
        smoothing: 0.0,
    };
    let (dist, y, phi) = body_frame_polar(mesh, bodies, &c, u);
    c.radius = match side {
        Side::Inside => dist - 0.002,
        Side::Outside => dist + 0.002,
    };
    let beta = BAND / c.radius;
    let lateral = |t: f64| y.abs() + t * BAND;
    match place {
        Place::Lateral(t) => c.half_width = lateral(t),
        Place::Start(t) => c.range = (phi - t * beta, phi + 1.0),
        Place::End(t) => c.range = (phi - 1.0, phi + t * beta),
        Place::Corner(t) => {
            c.half_width = lateral(t);
            c.range = (phi - 1.0, phi + (1.0 - t) * beta);
        }
        Place::Clear => {
            c.half_width = y.abs() + 2.0 * BAND;
            c.range = (phi - 2.0 * beta, phi + 2.0 * beta);
        }
    }
    c
}

fn smoothstep(t: f64) -> f64 {
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// Largest central-difference errors and entries, over the point's dofs
/// (`node`) and over the angle's row and column (`angle`): (error of the
/// force, error of the tangent, largest force, largest tangent entry).
#[derive(Debug, Default)]
struct Errors {
    node: [f64; 4],
    angle: [f64; 4],
}

fn arc_fd_errors(mesh: &Mesh, bodies: &[RigidBody], c: &ArcContact, u: &[f64]) -> Errors {
    let dofs = c.dofs(&arc_config(mesh, bodies, u));
    let m = dofs.len();
    let a = m - bodies[0].n_dofs(); // the angles are last
    let (_, f, k) = arc_evaluate(mesh, bodies, c, u);
    let mut e = Errors::default();
    for (j, &dj) in dofs.iter().enumerate() {
        let mut up = u.to_vec();
        let mut um = u.to_vec();
        up[dj] += H;
        um[dj] -= H;
        let (ep, fp, _) = arc_evaluate(mesh, bodies, c, &up);
        let (em, fm, _) = arc_evaluate(mesh, bodies, c, &um);
        let block = |i: usize| if i >= a || j >= a { 1 } else { 0 };
        let ef = ((ep - em) / (2.0 * H) - f[j]).abs();
        let slot = if j >= a { &mut e.angle } else { &mut e.node };
        slot[0] = slot[0].max(ef);
        slot[2] = slot[2].max(f[j].abs());
        for i in 0..m {
            let ek = ((fp[i] - fm[i]) / (2.0 * H) - k[i * m + j]).abs();
            let slot = if block(i) == 1 {
                &mut e.angle
            } else {
                &mut e.node
            };
            slot[1] = slot[1].max(ek);
            slot[3] = slot[3].max(k[i * m + j].abs());
        }
    }
    e
}

fn assert_arc_fd(mesh: &Mesh, bodies: &[RigidBody], c: &ArcContact, u: &[f64], what: &str) {
    let e = arc_fd_errors(mesh, bodies, c, u);
    eprintln!("{what}: {e:?}");
    for (name, s) in [("node", e.node), ("angle", e.angle)] {
        if s[2] == 0.0 && s[3] == 0.0 {
            continue; // a ground point has no node block
        }
        assert!(s[2] > 0.0 && s[3] > 0.0, "{what}: {name} block is empty");
        assert!(
            s[0] < TOL * s[2],
            "{what}: {name} force vs energy {:e} of {:e}",
            s[0],
            s[2]
        );
        assert!(
            s[1] < TOL * s[3],
            "{what}: {name} tangent vs force {:e} of {:e}",
            s[1],
            s[3]
        );
    }
    let (_, _, k) = arc_evaluate(mesh, bodies, c, u);
    let m = (k.len() as f64).sqrt() as usize;
    let kmax = k.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for i in 0..m {
        for j in 0..i {
            assert!(
                (k[i * m + j] - k[j * m + i]).abs() <= 1e-12 * kmax,
                "{what}: tangent not symmetric at ({i}, {j})"
            );
        }
    }
}

fn weight_of(mesh: &Mesh, bodies: &[RigidBody], c: &ArcContact, u: &[f64]) -> f64 {
    c.gap(&arc_config(mesh, bodies, u)).weight
}

#[test]
fn faded_arc_contact_of_a_node_matches_finite_differences_in_every_band() {
    let mesh = mesh();
    let bodies = blade();
    // ξ_y = 0.02 + 0.0004 > 0 and 0.02 − 0.0304 < 0
    for uy in [0.0004, -0.0304] {
        let u = arc_state(&mesh, uy);
        for t in [0.2, 0.5, 0.85] {
            for place in [
                Place::Lateral(t),
                Place::Start(t),
                Place::End(t),
                Place::Corner(t),
            ] {
                let c = placed(
                    &mesh,
                    &bodies,
                    ContactPoint::Node(NODE),
                    Side::Inside,
                    &u,
                    place,
                    BAND,
                );
                let info = c.gap(&arc_config(&mesh, &bodies, &u));
                assert!(
                    (info.gap + 0.002).abs() < 1e-12,
                    "{place:?}: gap {}",
                    info.gap
                );
                let expected = match place {
                    Place::Corner(t) => smoothstep(t) * smoothstep(1.0 - t),
                    _ => smoothstep(t),
                };
                assert!(
                    (info.weight - expected).abs() < 1e-9,
                    "{place:?}: weight {} != S(t) = {expected}",
                    info.weight
                );
                assert!(
                    (info.force - 1e4 * expected * 0.002).abs() < 1e-9,
                    "{place:?}: force {}",
                    info.force
                );
                assert_arc_fd(
                    &mesh,
                    &bodies,
                    &c,
                    &u,
                    &format!("node, y {uy:+}, {place:?}"),
                );
            }
        }
    }
}

/// Contact over faces: a point x = Σ N_a x_a of the face [4, 5, 6, 7]
/// (N_a its bilinear shape values at (ξ, η) = (0.3, −0.6)) with every face
/// node displaced: the force on node a is N_a times the force at x, and the
/// energy's derivatives over the 12 node dofs and the angle match central
/// differences, clear of the bands and in each band (faded), with a
/// symmetric tangent.
#[test]
fn face_point_arc_contact_matches_finite_differences_in_every_band() {
    let mesh = mesh();
    let bodies = blade();
    let nodes = [4, 5, 6, 7];
    let (xi, eta) = (0.3, -0.6);
    let shape = quad_shape(xi, eta);
    let point = ContactPoint::Face { nodes, shape };
    let mut u = arc_state(&mesh, 0.0004);
    for (k, &n) in nodes.iter().enumerate() {
        if n != NODE {
            u[3 * n] += 0.0003 * (k as f64 + 1.0);
            u[3 * n + 1] -= 0.0002 * k as f64;
            u[3 * n + 2] += 0.0004;
        }
    }
    let mut places = vec![Place::Clear];
    for t in [0.2, 0.5, 0.85] {
        places.extend([
            Place::Lateral(t),
            Place::Start(t),
            Place::End(t),
            Place::Corner(t),
        ]);
    }
    for place in places {
        let c = placed(&mesh, &bodies, point, Side::Inside, &u, place, BAND);
        let cfg = arc_config(&mesh, &bodies, &u);
        let info = c.gap(&cfg);
        assert!(
            (info.gap + 0.002).abs() < 1e-12,
            "{place:?}: gap {}",
            info.gap
        );
        let (_, f, _) = arc_evaluate(&mesh, &bodies, &c, &u);
        assert_eq!(f.len(), 12 + 1);
        // f_a = N_a f_x: the node forces are proportional to the shape values
        let fx: Vec<f64> = (0..3).map(|i| (0..4).map(|a| f[3 * a + i]).sum()).collect();
        for a in 0..4 {
            for i in 0..3 {
                assert!(
                    (f[3 * a + i] - shape[a] * fx[i]).abs() < 1e-12 * fx[i].abs().max(1e-300),
                    "{place:?}: node {a} force {} vs N_a f_x {}",
                    f[3 * a + i],
                    shape[a] * fx[i]
                );
            }
        }
        assert_arc_fd(&mesh, &bodies, &c, &u, &format!("face point, {place:?}"));
    }
}

/// The rounded kink ([`ArcContact::smoothing`] δ₀): for a node 2 mm into
/// the surface, δ₀ = 1 mm (the quadratic part beyond δ₀) and 5 mm (the
/// cubic part), clear of the bands and in each band, the force is
/// w P′(2 mm) (k w (p − δ₀/2), or k w p²/(2δ₀)) and the energy's
/// derivatives match central differences with a symmetric tangent; at the
/// kink itself (a point exactly at zero gap) force and stiffness vanish.
#[test]
fn smoothed_arc_contact_matches_finite_differences_on_both_sides_of_the_rounding() {
    let mesh = mesh();
    let bodies = blade();
    let u = arc_state(&mesh, 0.0004);
    for d0 in [0.001, 0.005] {
        let p: f64 = 0.002;
        let dp = if p >= d0 {
            1e4 * (p - 0.5 * d0)
        } else {
            1e4 * p * p / (2.0 * d0)
        };
        let mut places = vec![Place::Clear];
        for t in [0.2, 0.5, 0.85] {
            places.extend([Place::Lateral(t), Place::End(t)]);
        }
        for place in places {
            let c = ArcContact {
                smoothing: d0,
                ..placed(
                    &mesh,
                    &bodies,
                    ContactPoint::Node(NODE),
                    Side::Inside,
                    &u,
                    place,
                    BAND,
                )
            };
            let info = c.gap(&arc_config(&mesh, &bodies, &u));
            assert!(
                (info.force - info.weight * dp).abs() < 1e-9,
                "δ₀ {d0}, {place:?}: force {} != w P′ = {}",
                info.force,
                info.weight * dp
            );
            assert_arc_fd(
                &mesh,
                &bodies,
                &c,
                &u,
                &format!("smoothed δ₀ {d0}, {place:?}"),
            );
        }
    }
    // at zero gap: no force, no stiffness (the plain law has stiffness k there)
    let mut c = placed(
        &mesh,
        &bodies,
        ContactPoint::Node(NODE),
        Side::Inside,
        &u,
        Place::Clear,
        BAND,
    );
    c.radius += 0.002;
    c.smoothing = 0.001;
    let (e, f, k) = arc_evaluate(&mesh, &bodies, &c, &u);
    assert!(
        e.abs() < 1e-18 && f.iter().chain(&k).all(|v| v.abs() < 1e-9),
        "{e} {f:?} {k:?}"
    );
}

#[test]
fn faded_arc_contact_of_a_ground_point_matches_finite_differences_at_the_ends() {
    // the incisor's case: a fixed point outside the convex side, the angle its only dof
    let mesh = mesh();
    let bodies = blade();
    let u = arc_state(&mesh, 0.0);
    let point = ContactPoint::Ground(Point::new(-0.01, 0.0, -0.001));
    for t in [0.2, 0.5, 0.85] {
        for place in [Place::Start(t), Place::End(t)] {
            let c = placed(&mesh, &bodies, point, Side::Outside, &u, place, BAND);
            let w = weight_of(&mesh, &bodies, &c, &u);
            assert!((w - smoothstep(t)).abs() < 1e-9, "{place:?}: weight {w}");
            assert_arc_fd(&mesh, &bodies, &c, &u, &format!("ground, {place:?}"));
        }
    }
}

#[test]
fn arc_contact_clear_of_the_band_is_the_hard_edged_contact_and_nothing_beyond_the_edge() {
    let mesh = mesh();
    let bodies = blade();
    for uy in [0.0004, -0.0304] {
        let u = arc_state(&mesh, uy);
        let faded = placed(
            &mesh,
            &bodies,
            ContactPoint::Node(NODE),
            Side::Inside,
            &u,
            Place::Clear,
            BAND,
        );
        let hard = ArcContact {
            edge_band: 0.0,
            ..faded.clone()
        };
        assert_eq!(weight_of(&mesh, &bodies, &faded, &u), 1.0);
        assert_eq!(
            arc_evaluate(&mesh, &bodies, &faded, &u),
            arc_evaluate(&mesh, &bodies, &hard, &u),
            "y {uy:+}: full strength away from the edges"
        );
        assert_arc_fd(&mesh, &bodies, &faded, &u, &format!("clear, y {uy:+}"));
        // just beyond each edge: nothing, where the hard-edged contact also gives nothing
        for place in [
            Place::Lateral(-0.01),
            Place::Start(-0.01),
            Place::End(-0.01),
        ] {
            let c = placed(
                &mesh,
                &bodies,
                ContactPoint::Node(NODE),
                Side::Inside,
                &u,
                place,
                BAND,
            );
            let (e, f, k) = arc_evaluate(&mesh, &bodies, &c, &u);
            assert!(
                e == 0.0 && f.iter().chain(&k).all(|v| *v == 0.0),
                "y {uy:+}, {place:?}: beyond the edge"
            );
            assert_eq!(c.gap(&arc_config(&mesh, &bodies, &u)).gap, f64::INFINITY);
        }
    }
}

#[test]
fn faded_arc_contact_energy_and_force_are_continuous_at_the_band_boundaries() {
    // across t = 0 (the edge) and t = 1 (full strength) the energy, force and
    // tangent change by O(δ³), O(δ²)·(1/b) and O(δ)·(1/b²) for a step δ in t
    let mesh = mesh();
    let bodies = blade();
    let u = arc_state(&mesh, 0.0004);
    let d = 1e-4;
    for t in [0.0, 1.0] {
        for place in [Place::Lateral as fn(f64) -> Place, Place::Start, Place::End] {
            let below = placed(
                &mesh,
                &bodies,
                ContactPoint::Node(NODE),
                Side::Inside,
                &u,
                place(t - d),
                BAND,
            );
            let above = placed(
                &mesh,
                &bodies,
                ContactPoint::Node(NODE),
                Side::Inside,
                &u,
                place(t + d),
                BAND,
            );
            let (e0, f0, k0) = arc_evaluate(&mesh, &bodies, &below, &u);
            let (e1, f1, k1) = arc_evaluate(&mesh, &bodies, &above, &u);
            let full = arc_evaluate(
                &mesh,
                &bodies,
                &placed(
                    &mesh,
                    &bodies,
                    ContactPoint::Node(NODE),
                    Side::Inside,
                    &u,
                    Place::Clear,
                    BAND,
                ),
                &u,
            );
            let fmax = full.1.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let kmax = full.2.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let df = f0
                .iter()
                .zip(&f1)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            let dk = k0
                .iter()
                .zip(&k1)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            let what = format!("{:?}", place(t));
            assert!(
                (e0 - e1).abs() < 1e-9 * full.0,
                "{what}: energy jumps {e0:e} → {e1:e}"
            );
            assert!(
                df < 1e-5 * fmax,
                "{what}: force jumps by {df:e} of {fmax:e}"
            );
            assert!(
                dk < 1e-2 * kmax,
                "{what}: tangent jumps by {dk:e} of {kmax:e}"
            );
        }
    }
}

/// The body-frame rotation Q = Rᵀ: R(−θ) on a hinge, as the contact does.
fn body_frame_rotation(b: &RigidBody, q: &[f64]) -> nalgebra::Matrix3<f64> {
    if q.len() == 1 {
        b.rotation(&[-q[0]])
    } else {
        b.rotation(q).transpose()
    }
}

/// The blade with the sagittal hinge y, then the yaw z (the model's lateral
/// freedom) and, for three angles, a roll about x.
fn multi_axis_blade(n: usize) -> Vec<RigidBody> {
    let axes = [Vector3::y(), Vector3::z(), Vector3::x()];
    vec![RigidBody::new("blade", Point::new(0.08, 0.0, 0.03), axes[..n].to_vec()).unwrap()]
}

/// `arc_state` with `angles` for the blade's angles.
fn multi_axis_state(mesh: &Mesh, uy: f64, angles: &[f64]) -> Vec<f64> {
    let mut u = arc_state(mesh, uy);
    u.pop();
    u.extend_from_slice(angles);
    u
}

/// The multi-axis contact (a blade with 2 and 3 rotation angles, turned by
/// (0.05, −0.04, 0.03) rad): the gap's, the edge weight's and the energy's
/// derivatives with respect to the node and every angle against central
/// differences (step 1e-8), to 1e-6 of the largest entry of each block, in
/// every band and clear of them, for a node (inside) and a ground point
/// (outside); the tangent symmetric to 1e-12.
#[test]
fn faded_arc_contact_on_a_blade_with_two_and_three_axes_matches_finite_differences() {
    let mesh = mesh();
    for n in [2, 3] {
        let bodies = multi_axis_blade(n);
        let angles = &[0.05, -0.04, 0.03][..n];
        for uy in [0.0004, -0.0304] {
            let u = multi_axis_state(&mesh, uy, angles);
            for t in [0.2, 0.5, 0.85] {
                for place in [
                    Place::Lateral(t),
                    Place::Start(t),
                    Place::End(t),
                    Place::Corner(t),
                    Place::Clear,
                ] {
                    let c = placed(
                        &mesh,
                        &bodies,
                        ContactPoint::Node(NODE),
                        Side::Inside,
                        &u,
                        place,
                        BAND,
                    );
                    let cf = arc_config(&mesh, &bodies, &u);
                    assert_eq!(c.dofs(&cf).len(), 3 + n);
                    let info = c.gap(&cf);
                    assert!(
                        (info.gap + 0.002).abs() < 1e-12,
                        "{place:?}: gap {}",
                        info.gap
                    );
                    let expected = match place {
                        Place::Corner(t) => smoothstep(t) * smoothstep(1.0 - t),
                        Place::Clear => 1.0,
                        _ => smoothstep(t),
                    };
                    assert!((info.weight - expected).abs() < 1e-9, "{place:?}: weight");
                    assert_arc_fd(
                        &mesh,
                        &bodies,
                        &c,
                        &u,
                        &format!("{n} axes, node, y {uy:+}, {place:?}"),
                    );
                }
            }
        }
        let u = multi_axis_state(&mesh, 0.0, angles);
        for place in [Place::End(0.4), Place::Start(0.7), Place::Clear] {
            let c = placed(
                &mesh,
                &bodies,
                ContactPoint::Ground(Point::new(-0.01, 0.0, -0.001)),
                Side::Outside,
                &u,
                place,
                BAND,
            );
            assert!(c.gap(&arc_config(&mesh, &bodies, &u)).gap < 0.0);
            assert_arc_fd(
                &mesh,
                &bodies,
                &c,
                &u,
                &format!("{n} axes, ground, {place:?}"),
            );
        }
    }
}

/// A blade with the lateral axes at zero lateral angles is the hinge: the
/// same gap, weight and force, and on the hinge's dofs the same force and
/// tangent, to 1e-12 relative.
#[test]
fn multi_axis_contact_at_zero_lateral_angles_is_the_hinge() {
    let mesh = mesh();
    let hinge = blade();
    let u1 = arc_state(&mesh, 0.0004);
    let c = placed(
        &mesh,
        &hinge,
        ContactPoint::Node(NODE),
        Side::Inside,
        &u1,
        Place::Lateral(0.5),
        BAND,
    );
    let (e1, f1, k1) = arc_evaluate(&mesh, &hinge, &c, &u1);
    for n in [2, 3] {
        let bodies = multi_axis_blade(n);
        let u = multi_axis_state(&mesh, 0.0004, &[0.05, 0.0, 0.0][..n]);
        let (e, f, k) = arc_evaluate(&mesh, &bodies, &c, &u);
        let g1 = c.gap(&arc_config(&mesh, &hinge, &u1));
        let g = c.gap(&arc_config(&mesh, &bodies, &u));
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300);
        assert!(close(g.gap, g1.gap) && close(g.weight, g1.weight) && close(g.force, g1.force));
        assert!(close(e, e1));
        let m = 3 + n;
        let kmax = k1.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in 0..4 {
            assert!(close(f[i], f1[i]), "force {i}: {} {}", f[i], f1[i]);
            for j in 0..4 {
                assert!(
                    (k[i * m + j] - k1[i * 4 + j]).abs() <= 1e-12 * kmax,
                    "tangent {i}{j}"
                );
            }
        }
    }
}
