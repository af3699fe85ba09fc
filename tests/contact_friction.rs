//! Blade-tongue friction: the regularised Coulomb law of
//! [`laryngoscopy::engine::contact::FrictionalArcContact`] (Oden and Martins
//! 1985), T = μ f_n v_t/√(|v_t|² + ε_v²) resisting the slip velocity
//! v_t = P_t (ξ − ξ_old)/Δt of the point on the blade surface (body frame),
//! f_n = k w ⟨−g⟩ the normal penalty force with the edge weight.
//!
//! 1. Finite differences of the full, non-symmetric local tangent (node
//!    dofs + blade angle, and a ground point: the angle only) with u_old ≠ u,
//!    Δt = 0.5 s: inside the strip and inside the lateral and angular edge
//!    bands, sliding (|v_t| ≈ 20 ε_v) and near stick (|v_t| ≈ 0.5 ε_v).
//!    Central differences of the force, h = 1e-8 (m or rad); tolerance 1e-6
//!    of the largest entry, separately for the node block and for the
//!    angle's row and column (as in `tests/contact_tangents.rs`). The
//!    truncation error is about (h/ℓ)², ℓ = min(ε_v Δt, b) ≥ 5e-5 m, so
//!    ≤ 4e-8; the rounding ε f/h ≈ 1e-7 of the force over entries of order
//!    μ f_n/(ε_v Δt).
//! 2. μ = 0 (and Δt = 0 with μ > 0) gives exactly, bit for bit, the
//!    frictionless ArcContact's energy, force and tangent.
//! 3. The Coulomb limit: |f_t| ≤ μ f_n at every slip rate from 1e-3 ε_v to
//!    1e4 ε_v, and |f_t|/(μ f_n) > 1 − 1e-6 at |v_t| ≥ 1e3 ε_v; the
//!    generalised force on the node dofs is the global friction force.
//! 4. The whole model: a load-unload cycle (0 → 30 N in 10 s, back in 10 s,
//!    1-s steps) shows hysteresis with μ = 0.3, the loop area grows with μ,
//!    μ = 0 has no loop.
//! 5. Near rate independence: the loops of 10-s and 20-s ramps agree.
//! 6. Newton converges with friction (iterations per step printed).
//! 7. Snapshots: get/set state (in memory and serialised) and re-step give
//!    bit-identical outputs with friction on; Model Exchange refuses μ > 0.

use laryngoscopy::engine::assembly::Assembler;
use laryngoscopy::engine::contact::{ArcContact, ContactPoint, FrictionalArcContact, Side};
use laryngoscopy::engine::linsolve::Symmetry;
use laryngoscopy::engine::material::LinearElastic;
use laryngoscopy::engine::mesh::{Mesh, Point, StructuredBlock};
use laryngoscopy::engine::problem::{Configuration, Interaction, LocalContribution, Problem};
use laryngoscopy::engine::rigid::RigidBody;
use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::{Model, ModelParameters};
use nalgebra::Vector3;

const H: f64 = 1e-8;
const TOL: f64 = 1e-6;
const NODE: usize = 6;
const BAND: f64 = 0.0025;
const MU: f64 = 0.3;
const EPS_V: f64 = 1e-4;
const DT: f64 = 0.5;
static BODY_OFFSETS: [usize; 1] = [24];

fn mesh() -> Mesh {
    StructuredBlock::boxed([0.02; 3], [1, 1, 1])
        .build()
        .unwrap()
}

fn blade() -> Vec<RigidBody> {
    vec![RigidBody::new("blade", Point::new(0.08, 0.0, 0.03), vec![Vector3::y()]).unwrap()]
}

fn config<'a>(
    mesh: &'a Mesh,
    bodies: &'a [RigidBody],
    u: &'a [f64],
    u_old: &'a [f64],
    dt: f64,
) -> Configuration<'a> {
    Configuration {
        time: 1.0,
        mesh,
        bodies,
        u,
        body_offsets: &BODY_OFFSETS,
        u_old,
        dt,
    }
}

/// (energy, force, tangent) of an interaction.
fn evaluate(i: &dyn Interaction, c: &Configuration) -> (f64, Vec<f64>, Vec<f64>) {
    let m = i.dofs(c).len();
    let mut e = 0.0;
    let mut f = vec![0.0; m];
    let mut k = vec![0.0; m * m];
    i.evaluate(
        c,
        LocalContribution {
            energy: &mut e,
            force: &mut f,
            tangent: Some(&mut k),
        },
    );
    (e, f, k)
}

/// The node displaced by (1, 0.3, −0.5) mm, the blade turned by 0.05 rad.
fn state(mesh: &Mesh) -> Vec<f64> {
    let mut u = vec![0.0; 3 * mesh.n_nodes() + 1];
    u[3 * NODE] = 0.001;
    u[3 * NODE + 1] = 0.0003;
    u[3 * NODE + 2] = -0.0005;
    u[3 * mesh.n_nodes()] = 0.05;
    u
}

/// The old state: the node moved back by `s` times a mostly tangential
/// direction and the blade by `s` × 1 rad/m, so |v_t| ∝ s/Δt.
fn old_state(mesh: &Mesh, u: &[f64], s: f64) -> Vec<f64> {
    let mut o = u.to_vec();
    let d = Vector3::new(0.6, 0.5, -0.3).normalize();
    for i in 0..3 {
        o[3 * NODE + i] -= s * d[i];
    }
    o[3 * mesh.n_nodes()] -= s;
    o
}

fn body_frame_polar(
    mesh: &Mesh,
    bodies: &[RigidBody],
    c: &ArcContact,
    u: &[f64],
) -> (f64, f64, f64) {
    let cf = config(mesh, bodies, u, u, 0.0);
    let x = match c.point {
        ContactPoint::Node(n) => cf.node_position(n),
        ContactPoint::Ground(p) => p,
        ContactPoint::Face { .. } => unreachable!(),
    };
    let b = &bodies[0];
    let angles = cf.body_angles(0);
    let q = if angles.len() == 1 {
        b.rotation(&[-angles[0]])
    } else {
        b.rotation(angles).transpose()
    };
    let d = b.pivot + q * (x - b.pivot) - c.centre;
    ((d.x * d.x + d.z * d.z).sqrt(), d.y, d.x.atan2(-d.z))
}

#[derive(Debug, Clone, Copy)]
enum Place {
    Clear,
    Lateral(f64),
    End(f64),
}

/// An arc contact with the point 2 mm into the surface, placed in the strip.
fn placed(
    mesh: &Mesh,
    bodies: &[RigidBody],
    point: ContactPoint,
    side: Side,
    u: &[f64],
    place: Place,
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
        edge_band: BAND,
        smoothing: 0.0,
    };
    let (dist, y, phi) = body_frame_polar(mesh, bodies, &c, u);
    c.radius = match side {
        Side::Inside => dist - 0.002,
        Side::Outside => dist + 0.002,
    };
    let beta = BAND / c.radius;
    match place {
        Place::Clear => {
            c.half_width = y.abs() + 2.0 * BAND;
            c.range = (phi - 2.0 * beta, phi + 2.0 * beta);
        }
        Place::Lateral(t) => c.half_width = y.abs() + t * BAND,
        Place::End(t) => c.range = (phi - 1.0, phi + t * beta),
    }
    c
}

fn frictional(c: ArcContact, mu: f64) -> FrictionalArcContact {
    FrictionalArcContact {
        contact: c,
        coefficient: mu,
        regularisation_velocity: EPS_V,
    }
}

/// (largest tangent error, largest entry) of the node block and of the
/// angle's row and column.
fn tangent_errors(
    mesh: &Mesh,
    bodies: &[RigidBody],
    c: &FrictionalArcContact,
    u: &[f64],
    u_old: &[f64],
) -> ([f64; 2], [f64; 2]) {
    let cf = config(mesh, bodies, u, u_old, DT);
    let dofs = c.dofs(&cf);
    let m = dofs.len();
    let a = m - bodies[0].n_dofs(); // the angles are last
    let (_, _, k) = evaluate(c, &cf);
    let (mut node, mut angle) = ([0.0f64; 2], [0.0f64; 2]);
    for (j, &dj) in dofs.iter().enumerate() {
        let mut up = u.to_vec();
        let mut um = u.to_vec();
        up[dj] += H;
        um[dj] -= H;
        let (_, fp, _) = evaluate(c, &config(mesh, bodies, &up, u_old, DT));
        let (_, fm, _) = evaluate(c, &config(mesh, bodies, &um, u_old, DT));
        for i in 0..m {
            let err = ((fp[i] - fm[i]) / (2.0 * H) - k[i * m + j]).abs();
            let slot = if i >= a || j >= a {
                &mut angle
            } else {
                &mut node
            };
            slot[0] = slot[0].max(err);
            slot[1] = slot[1].max(k[i * m + j].abs());
        }
    }
    (node, angle)
}

/// The slip speed |v_t| of a case (m/s).
fn slip_speed(
    mesh: &Mesh,
    bodies: &[RigidBody],
    c: &FrictionalArcContact,
    u: &[f64],
    u_old: &[f64],
) -> f64 {
    c.friction(&config(mesh, bodies, u, u_old, DT))
        .slip_velocity
        .norm()
}

/// Check 1: The exact non-symmetric tangent against central differences.
#[test]
fn friction_tangent_matches_finite_differences() {
    let mesh = mesh();
    let bodies = blade();
    let u = state(&mesh);
    let mut worst: f64 = 0.0;
    // slips: sliding (1e-3 m over Δt = 0.5 s) and near stick (2.5e-5 m)
    for (label, s) in [("sliding", 1e-3), ("near stick", 2.5e-5)] {
        let u_old = old_state(&mesh, &u, s);
        let cases = [
            (ContactPoint::Node(NODE), Side::Inside, Place::Clear),
            (ContactPoint::Node(NODE), Side::Inside, Place::Lateral(0.5)),
            (ContactPoint::Node(NODE), Side::Inside, Place::Lateral(0.2)),
            (ContactPoint::Node(NODE), Side::Inside, Place::End(0.6)),
            (
                ContactPoint::Ground(Point::new(-0.01, 0.0, -0.001)),
                Side::Outside,
                Place::Clear,
            ),
            (
                ContactPoint::Ground(Point::new(-0.01, 0.0, -0.001)),
                Side::Outside,
                Place::End(0.4),
            ),
        ];
        // each case with the plain penalty and with its kink rounded over
        // 5 mm (the point 2 mm in: the cubic part, f_n = w k p²/(2δ₀))
        for ((point, side, place), d0) in cases.iter().flat_map(|&c| [(c, 0.0), (c, 0.005)]) {
            let mut c = frictional(placed(&mesh, &bodies, point, side, &u, place), MU);
            c.contact.smoothing = d0;
            let label = format!("{label}, smoothing {d0}");
            let label = label.as_str();
            let cf = config(&mesh, &bodies, &u, &u_old, DT);
            assert!(c.contact.gap(&cf).gap < 0.0);
            assert!(!c.symmetric());
            let v = slip_speed(&mesh, &bodies, &c, &u, &u_old);
            assert!(v > 0.0);
            let (node, angle) = tangent_errors(&mesh, &bodies, &c, &u, &u_old);
            // the tangent really is non-symmetric
            let (_, _, k) = evaluate(&c, &cf);
            let m = c.dofs(&cf).len();
            let asym = (0..m)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .map(|(i, j)| (k[i * m + j] - k[j * m + i]).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "{label} {point:?} {place:?}: |v_t|/eps_v = {:.3}, node {:.2e} of {:.2e}, \
                 angle {:.2e} of {:.2e}, asymmetry {asym:.2e}",
                v / EPS_V,
                node[0],
                node[1],
                angle[0],
                angle[1]
            );
            if matches!(point, ContactPoint::Node(_)) {
                assert!(node[1] > 0.0);
                assert!(node[0] <= TOL * node[1], "{label} {place:?}: node block");
                worst = worst.max(node[0] / node[1]);
                assert!(asym > 1e-3 * node[1], "{label} {place:?}: symmetric?");
            }
            assert!(angle[1] > 0.0);
            assert!(
                angle[0] <= TOL * angle[1],
                "{label} {point:?} {place:?}: angle"
            );
            worst = worst.max(angle[0] / angle[1]);
        }
        // the cases cover the regimes they are named for
        let c = frictional(
            placed(
                &mesh,
                &bodies,
                ContactPoint::Node(NODE),
                Side::Inside,
                &u,
                Place::Clear,
            ),
            MU,
        );
        let v = slip_speed(&mesh, &bodies, &c, &u, &u_old) / EPS_V;
        if label == "sliding" {
            assert!(v > 10.0, "{v}");
        } else {
            assert!(v < 1.0 && v > 0.1, "{v}");
        }
    }
    eprintln!("worst relative tangent error {worst:.2e}");
}

/// Check 2: μ = 0, or Δt = 0, is exactly the frictionless contact.
#[test]
fn no_friction_is_exactly_the_frictionless_contact() {
    let mesh = mesh();
    let bodies = blade();
    let u = state(&mesh);
    let u_old = old_state(&mesh, &u, 1e-3);
    for place in [Place::Clear, Place::Lateral(0.5), Place::End(0.6)] {
        let plain = placed(
            &mesh,
            &bodies,
            ContactPoint::Node(NODE),
            Side::Inside,
            &u,
            place,
        );
        let zero = frictional(plain.clone(), 0.0);
        assert!(zero.symmetric());
        let cf = config(&mesh, &bodies, &u, &u_old, DT);
        let bits = |r: (f64, Vec<f64>, Vec<f64>)| -> Vec<u64> {
            std::iter::once(r.0)
                .chain(r.1)
                .chain(r.2)
                .map(f64::to_bits)
                .collect()
        };
        let reference = bits(evaluate(&plain, &cf));
        assert_eq!(bits(evaluate(&zero, &cf)), reference, "{place:?}: mu = 0");
        let with_mu = frictional(plain.clone(), MU);
        let cf0 = config(&mesh, &bodies, &u, &u_old, 0.0);
        assert_eq!(
            bits(evaluate(&with_mu, &cf0)),
            reference,
            "{place:?}: dt = 0"
        );
        // and with friction on, the energy is the frictionless one (none added)
        assert_eq!(
            evaluate(&with_mu, &cf).0.to_bits(),
            evaluate(&plain, &cf).0.to_bits()
        );
    }
}

/// Check 2 (continued): a problem with a μ = 0 friction contact is
/// assembled as symmetric (Cholesky), with μ > 0 as unsymmetric (LU).
#[test]
fn friction_selects_the_lu_factorisation_only_when_on() {
    let mesh = mesh();
    let u = state(&mesh);
    for (mu, expected) in [(0.0, Symmetry::Symmetric), (MU, Symmetry::Unsymmetric)] {
        let mut p = Problem::new(
            mesh.clone(),
            std::sync::Arc::new(LinearElastic::new(1e5, 0.3).unwrap()),
        );
        p.bodies = blade();
        let c = placed(
            &mesh,
            &p.bodies,
            ContactPoint::Node(NODE),
            Side::Inside,
            &u,
            Place::Clear,
        );
        p.add(frictional(c, mu));
        let a = Assembler::new(&p).unwrap();
        assert_eq!(a.symmetry(), expected, "mu = {mu}");
    }
}

/// Check 3: |f_t| ≤ μ f_n, → μ f_n for |v_t| ≫ ε_v; the node's generalised
/// friction force is the global friction force.
#[test]
fn friction_force_obeys_the_coulomb_limit() {
    let mesh = mesh();
    let bodies = blade();
    let u = state(&mesh);
    let plain = placed(
        &mesh,
        &bodies,
        ContactPoint::Node(NODE),
        Side::Inside,
        &u,
        Place::Lateral(0.6),
    );
    let c = frictional(plain.clone(), MU);
    let mut ratios = vec![];
    for e in -10..=20 {
        // slips from about 1e-3 to 1e4 ε_v Δt
        let s = EPS_V * DT * 10f64.powf(e as f64 / 4.0 - 1.0);
        let u_old = old_state(&mesh, &u, s);
        let cf = config(&mesh, &bodies, &u, &u_old, DT);
        let fr = c.friction(&cf);
        let ratio = fr.force.norm() / (MU * fr.normal_force);
        let v = fr.slip_velocity.norm() / EPS_V;
        assert!(fr.normal_force > 0.0);
        assert!(ratio <= 1.0 + 1e-12, "v/eps = {v}: ratio {ratio}");
        // theory: |v|/√(|v|² + ε²)
        let expected = v / (v * v + 1.0).sqrt();
        assert!((ratio - expected).abs() < 1e-12, "{ratio} vs {expected}");
        if v >= 1e3 {
            assert!(ratio > 1.0 - 1e-6, "v/eps = {v}: ratio {ratio}");
        }
        // the force's node dofs minus the frictionless ones: −(friction force)
        let (_, ff, _) = evaluate(&c, &cf);
        let (_, fp, _) = evaluate(&plain, &cf);
        for i in 0..3 {
            let d = ff[i] - fp[i] + fr.force[i];
            assert!(d.abs() < 1e-12 * fr.normal_force, "component {i}: {d:e}");
        }
        // the friction force lies in the tangent plane: no work on the gap
        ratios.push((v, ratio));
    }
    eprintln!("(|v_t|/eps_v, |f_t|/(mu f_n)): {ratios:.3?}");
    assert!(ratios.first().unwrap().0 < 1e-2 && ratios.last().unwrap().0 > 1e3);
}

// ---------------------------------------------------------------------------
// The whole model

/// One load-unload cycle: 0 → 30 N over `ramp` s and back over `ramp` s in
/// 1-s steps. Returns (force, blade angle) at each step end and the Newton
/// iterations per step.
fn cycle(mu: f64, ramp: usize) -> (Vec<(f64, f64)>, Vec<usize>) {
    cycle_with(mu, EPS_V, ramp, false)
}

/// [`cycle`] with a regularisation velocity, optionally with full Newton.
///
/// On `calibrated-v3`, the default's fitted fields with the plain penalty
/// law: with the default's kink rounded over 1 µm, the contact has almost
/// no stiffness within the first 1 µm of penetration, so the unloaded
/// blade's rest angle is fixed only to about 1 µm over its 6-cm lever (the
/// μ = 0 cycle ends 1.0e-5 rad from where it started, against 1e-13 with the
/// plain law), which would hide the closure of the μ = 0 loop that this test
/// asserts.
fn cycle_with(mu: f64, eps_v: f64, ramp: usize, newton: bool) -> (Vec<(f64, f64)>, Vec<usize>) {
    let params = ModelParameters {
        blade_friction_coefficient: mu,
        friction_regularisation_velocity: eps_v,
        ..ModelParameters::default()
    };
    let mut m = Model::new(Patient::calibrated_v3(), params).unwrap();
    if newton {
        m.set_solver_settings(laryngoscopy::engine::solver::SolverSettings {
            residual_tolerance: 1e-8,
            ..Default::default()
        });
    }
    let mut path = vec![(0.0, m.outputs().blade_angle_rad)];
    let mut iters = vec![];
    for k in 1..=2 * ramp {
        let f = 30.0 * if k <= ramp { k } else { 2 * ramp - k } as f64 / ramp as f64;
        let o = m
            .step(k as f64, f)
            .unwrap_or_else(|e| panic!("mu = {mu}, step {k}: {e}"));
        path.push((f, o.blade_angle_rad));
        iters.push(o.newton_iterations);
    }
    (path, iters)
}

/// ∮ θ dF over the closed path (N·rad; positive when unloading lies above).
fn loop_area(path: &[(f64, f64)]) -> f64 {
    -path
        .windows(2)
        .map(|w| (w[1].0 - w[0].0) * 0.5 * (w[0].1 + w[1].1))
        .sum::<f64>()
}

/// Largest |θ_unload(F) − θ_load(F)| at the same forces (rad).
fn gap_at_same_force(path: &[(f64, f64)], ramp: usize) -> f64 {
    (0..=ramp)
        .map(|k| (path[2 * ramp - k].1 - path[k].1).abs())
        .fold(0.0, f64::max)
}

fn mean(v: &[usize]) -> f64 {
    v.iter().sum::<usize>() as f64 / v.len() as f64
}

/// Check 4 and 6: Hysteresis with friction, none without, the loop area against
/// μ, and Newton's iterations (quasi-Newton, the model's default, and full
/// Newton).
#[test]
fn friction_gives_a_hysteresis_loop_growing_with_small_mu() {
    let (p0, i0) = cycle(0.0, 10);
    let (p05, _) = cycle(0.05, 10);
    let (p15, i15) = cycle(0.15, 10);
    let (p3, i3) = cycle(0.3, 10);
    let (_, n3) = cycle_with(0.3, EPS_V, 10, true);
    for (name, p) in [("mu 0", &p0), ("mu 0.15", &p15), ("mu 0.3", &p3)] {
        eprintln!("{name}: (F, theta) {p:.5?}");
    }
    let areas = [&p0, &p05, &p15, &p3].map(|p| loop_area(p));
    let gaps = [&p0, &p05, &p15, &p3].map(|p| gap_at_same_force(p, 10));
    let theta_span = p3[10].1 - p3[0].1;
    eprintln!(
        "mu 0, 0.05, 0.15, 0.3: loop areas (N rad) {areas:?}; largest angle gap at the \
         same force (rad) {gaps:?}; peak angles {:.5?}",
        [&p0, &p05, &p15, &p3].map(|p| p[10].1)
    );
    eprintln!(
        "Newton iterations per step (quasi-Newton): mu 0 {i0:?} (mean {:.2}), mu 0.15 {i15:?} \
         ({:.2}), mu 0.3 {i3:?} ({:.2}); full Newton, mu 0.3: {n3:?} ({:.2})",
        mean(&i0),
        mean(&i15),
        mean(&i3),
        mean(&n3)
    );
    // μ = 0: no loop (loading = unloading to solver tolerance)
    assert!(gaps[0] < 1e-6 * theta_span, "mu = 0 gap {:e}", gaps[0]);
    assert!(
        areas[0].abs() < 1e-6 * 30.0 * theta_span,
        "mu = 0 area {:e}",
        areas[0]
    );
    // μ = 0.3: a clear loop, unloading above loading (friction holds the
    // blade down as the load falls)
    assert!(
        gaps[3] > 0.1 * theta_span,
        "mu = 0.3 gap {:e} of {theta_span:e}",
        gaps[3]
    );
    assert!(areas.iter().skip(1).all(|&a| a > 1e6 * areas[0].abs()));
    // the area grows with μ while the contact slides (0.05 → 0.15); towards
    // stick it falls again (dissipation μ f_n × slip, and the slip shrinks)
    assert!(areas[2] > 1.5 * areas[1], "{areas:?}");
    assert!(areas[3] > 0.5 * areas[2], "{areas:?}");
    // Newton converges; with friction it takes a few more iterations
    assert!(mean(&i3) <= 3.0 * mean(&i0) + 4.0);
    assert!(mean(&n3) <= 2.0 * mean(&i0) + 2.0);
}

/// Check 5: Near rate independence when |v_t| ≫ ε_v: the loops of 10-s and 20-s
/// ramps (1-s steps, so the slip rates halve) with ε_v = 1e-6 m/s agree to
/// 5 %; with the default ε_v = 1e-4 m/s, not small against the slip rates
/// of this manoeuvre (≈ 1e-4 m/s), the regularisation shows as a rate
/// dependence several times larger.
#[test]
fn friction_loop_is_nearly_rate_independent_when_slip_is_fast() {
    let (fast, _) = cycle_with(0.3, 1e-6, 10, false);
    let (slow, _) = cycle_with(0.3, 1e-6, 20, false);
    let (fast4, _) = cycle_with(0.3, 1e-4, 10, false);
    let (slow4, _) = cycle_with(0.3, 1e-4, 20, false);
    let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs());
    let (af, as_) = (loop_area(&fast), loop_area(&slow));
    let (af4, as4) = (loop_area(&fast4), loop_area(&slow4));
    // the angles at the same forces, loading and unloading
    let angle_diff = (0..=20)
        .map(|k| (fast[k].1 - slow[2 * k].1).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "mu 0.3, eps_v 1e-6: loop areas 10-s {af:.4e}, 20-s {as_:.4e} N rad (relative \
         difference {:.2e}), largest angle difference at the same force {angle_diff:.2e} rad \
         of a peak {:.4}; eps_v 1e-4: {af4:.4e}, {as4:.4e} ({:.2e})",
        rel(af, as_),
        fast[10].1,
        rel(af4, as4)
    );
    assert!(rel(af, as_) < 0.05);
    assert!(angle_diff < 0.02 * fast[10].1);
    assert!(rel(af4, as4) > 2.0 * rel(af, as_));
}

/// Check 7: A snapshot (in memory and serialised) restored and re-stepped gives
/// bit-identical outputs with friction on; Model Exchange refuses μ > 0.
#[test]
fn snapshots_restore_exactly_with_friction_and_model_exchange_refuses_it() {
    let params = ModelParameters {
        blade_friction_coefficient: MU,
        ..ModelParameters::default()
    };
    let mut m = Model::new(Patient::default(), params.clone()).unwrap();
    for k in 1..=4 {
        m.step(k as f64, 5.0 * k as f64).unwrap();
    }
    let snap = m.snapshot();
    let bytes = m.snapshot_bytes();
    // outputs bit for bit, Newton iterations and factorisations per step
    let go_on = |m: &mut Model| -> Vec<u64> {
        let mut v = vec![];
        for (t, f) in [(5.0, 25.0), (6.0, 20.0), (7.0, 10.0)] {
            let before = m.factorizations();
            let o = m.step(t, f).unwrap();
            v.extend([o.blade_angle_rad, o.view_m, o.contact_force_n].map(f64::to_bits));
            v.push(o.newton_iterations as u64);
            v.push((m.factorizations() - before) as u64);
        }
        v
    };
    let reference = go_on(&mut m);
    // The kept (LU) factorisation is reused across increments with friction:
    // fewer factorisations than Newton iterations, so the snapshot's factor
    // is the one the continuation starts from.
    let (iterations, factorizations) = reference
        .chunks(5)
        .fold((0, 0), |(i, f), c| (i + c[3], f + c[4]));
    assert!(
        factorizations < iterations,
        "{factorizations} factorisations for {iterations} iterations"
    );
    m.restore(&snap).unwrap();
    assert_eq!(go_on(&mut m), reference, "in-memory snapshot");
    m.restore_bytes(&bytes).unwrap();
    assert_eq!(go_on(&mut m), reference, "serialised snapshot");
    let mut fresh = Model::new(Patient::default(), params).unwrap();
    fresh.restore_bytes(&bytes).unwrap();
    assert_eq!(
        go_on(&mut fresh),
        reference,
        "serialised snapshot, new model"
    );

    let x = m.me_states();
    let e = m.me_equilibrium(8.0, &x, 5.0).unwrap_err().to_string();
    assert!(e.contains("blade_friction_coefficient"), "{e}");
}

/// Check 1 on a blade with two and three rotation angles (y, then the yaw
/// z, then a roll x; turned by (0.05, −0.04, 0.03) rad, each angle moved
/// back by s, −0.7 s, 0.4 s over the increment): the friction's exact
/// non-symmetric tangent with respect to the node and every angle against
/// central differences of the force (step 1e-8), to 1e-6 of the largest
/// entry of each block, sliding and near stick.
#[test]
fn friction_tangent_on_a_blade_with_two_and_three_axes_matches_finite_differences() {
    let mesh = mesh();
    let axes = [Vector3::y(), Vector3::z(), Vector3::x()];
    for n in [2, 3] {
        let bodies =
            vec![RigidBody::new("blade", Point::new(0.08, 0.0, 0.03), axes[..n].to_vec()).unwrap()];
        let mut u = state(&mesh);
        u.pop();
        u.extend_from_slice(&[0.05, -0.04, 0.03][..n]);
        for (label, s) in [("sliding", 1e-3), ("near stick", 2.5e-5)] {
            let mut u_old = u.clone();
            let d = Vector3::new(0.6, 0.5, -0.3).normalize();
            for i in 0..3 {
                u_old[3 * NODE + i] -= s * d[i];
            }
            for (j, r) in [1.0, -0.7, 0.4][..n].iter().enumerate() {
                u_old[3 * mesh.n_nodes() + j] -= s * r;
            }
            let cases = [
                (ContactPoint::Node(NODE), Side::Inside, Place::Clear),
                (ContactPoint::Node(NODE), Side::Inside, Place::Lateral(0.5)),
                (ContactPoint::Node(NODE), Side::Inside, Place::End(0.6)),
                (
                    ContactPoint::Ground(Point::new(-0.01, 0.0, -0.001)),
                    Side::Outside,
                    Place::End(0.4),
                ),
            ];
            for (point, side, place) in cases {
                let c = frictional(placed(&mesh, &bodies, point, side, &u, place), MU);
                let cf = config(&mesh, &bodies, &u, &u_old, DT);
                assert!(c.contact.gap(&cf).gap < 0.0);
                assert_eq!(
                    c.dofs(&cf).len(),
                    n + if matches!(point, ContactPoint::Node(_)) {
                        3
                    } else {
                        0
                    }
                );
                assert!(slip_speed(&mesh, &bodies, &c, &u, &u_old) > 0.0);
                let (node, angle) = tangent_errors(&mesh, &bodies, &c, &u, &u_old);
                eprintln!(
                    "{n} axes, {label} {point:?} {place:?}: node {:.2e} of {:.2e}, angle {:.2e} of {:.2e}",
                    node[0], node[1], angle[0], angle[1]
                );
                if matches!(point, ContactPoint::Node(_)) {
                    assert!(node[1] > 0.0);
                    assert!(
                        node[0] <= TOL * node[1],
                        "{n} axes {label} {place:?}: node block"
                    );
                }
                assert!(angle[1] > 0.0);
                assert!(
                    angle[0] <= TOL * angle[1],
                    "{n} axes {label} {point:?} {place:?}: angle"
                );
            }
        }
    }
}

/// The force samples (time, blade_force) of a shipped `larynx discover`
/// example trial.
fn example_trial(stem: &str) -> Vec<(f64, f64)> {
    let path = format!(
        "{}/docs/discover/example-data/{stem}.csv",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines()
        .skip(1)
        .map(|l| {
            let mut c = l.split(',').map(|v| v.parse::<f64>().unwrap());
            (c.next().unwrap(), c.next().unwrap())
        })
        .collect()
}

/// One run of a `larynx discover` trial (its force samples, 0.5-s steps, as
/// `discover::simulate`): the outputs (blade angle, view) at the samples,
/// the solver's counters and the wall time.
fn run_example_trial(
    params: &ModelParameters,
    samples: &[(f64, f64)],
    settings: impl Fn(&mut laryngoscopy::engine::solver::SolverSettings),
) -> (
    Vec<(f64, f64)>,
    laryngoscopy::engine::solver::SolverStats,
    f64,
) {
    let t0 = std::time::Instant::now();
    // the example's patient (its sidecars name it)
    let mut m = Model::new(Patient::plausible_v1_faded(), params.clone()).unwrap();
    let mut s = m.solver_settings();
    settings(&mut s);
    m.set_solver_settings(s);
    let mut out = vec![];
    for &(t, f) in samples {
        let o = m
            .step(t, f)
            .unwrap_or_else(|e| panic!("t = {t}, F = {f}: {e}"));
        out.push((o.blade_angle_rad, o.view_m));
    }
    (out, m.solver_stats(), t0.elapsed().as_secs_f64())
}

/// The cost of friction runs of the shipped discover example (its four
/// trials, linear material at the base fit's stiffness, μ as in the
/// friction refit), per solver variant, alternated, medians of the wall
/// times; the outputs' largest difference from the first variant. A
/// measurement, not a check (BENCHMARKS.md, the discover section):
/// `cargo test --release --test contact_friction -- --ignored --nocapture friction_cost`
#[test]
#[ignore]
fn friction_cost_of_the_discover_example() {
    type Settings = laryngoscopy::engine::solver::SolverSettings;
    type Variant = (&'static str, Box<dyn Fn(&mut Settings)>);
    let all: Vec<Variant> = vec![
        ("model default", Box::new(|_| {})),
        (
            "quasi-Newton stall test (window 4)",
            Box::new(|s| s.stall_window = 4),
        ),
        (
            "quasi-Newton stall test (window 3)",
            Box::new(|s| s.stall_window = 3),
        ),
        ("secant predictor", Box::new(|s| s.secant_predictor = true)),
    ];
    // FRICTION_COST_VARIANTS=0,4 picks variants by index (default: all)
    let pick: Vec<usize> = std::env::var("FRICTION_COST_VARIANTS")
        .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|_| (0..all.len()).collect());
    let variants: Vec<_> = all
        .into_iter()
        .enumerate()
        .filter(|(i, _)| pick.contains(i))
        .map(|(_, v)| v)
        .collect();
    let reps: usize = std::env::var("FRICTION_COST_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let stems = ["fast-half", "fast", "slow", "paper"];
    let trials: Vec<_> = stems.iter().map(|s| example_trial(s)).collect();
    let mus: Vec<f64> = std::env::var("FRICTION_COST_MU")
        .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![0.0, 0.05, 0.2304, 0.4]);
    for mu in mus {
        let mut params = ModelParameters {
            blade_friction_coefficient: mu,
            ..ModelParameters::default()
        };
        // the base fit (linear) or, with FRICTION_COST_BASE=relaxation, the
        // example's relaxation fit (iteration 2's score test)
        let relaxation = std::env::var("FRICTION_COST_BASE").is_ok_and(|b| b == "relaxation");
        let base: &[(&str, f64)] = if relaxation {
            &[
                ("stiffness", 3.008e5),
                ("relaxation_strength", 0.3078),
                ("relaxation_time", 5.7594),
            ]
        } else {
            &[("stiffness", 2.419e5)]
        };
        for &(name, v) in base {
            params
                .set(name, &laryngoscopy::model::Scalar::Real(v))
                .unwrap();
        }
        let mut walls = vec![vec![]; variants.len()];
        let mut stats = vec![];
        let mut outs = vec![];
        for rep in 0..reps {
            for (v, (_, set)) in variants.iter().enumerate() {
                let mut wall = 0.0;
                let mut st = laryngoscopy::engine::solver::SolverStats::default();
                let mut o = vec![];
                for tr in &trials {
                    let (out, s, w) = run_example_trial(&params, tr, set);
                    wall += w;
                    st.iterations += s.iterations;
                    st.assemblies += s.assemblies;
                    st.residual_assemblies += s.residual_assemblies;
                    st.cuts += s.cuts;
                    st.fallbacks += s.fallbacks;
                    o.extend(out);
                }
                walls[v].push(wall);
                if rep == 0 {
                    stats.push(st);
                    outs.push(o);
                }
            }
        }
        for (v, (name, _)) in variants.iter().enumerate() {
            let mut w = walls[v].clone();
            w.sort_by(f64::total_cmp);
            let st = stats[v];
            let (da, dv) = outs[v]
                .iter()
                .zip(&outs[0])
                .fold((0.0f64, 0.0f64), |acc, (a, b)| {
                    (acc.0.max((a.0 - b.0).abs()), acc.1.max((a.1 - b.1).abs()))
                });
            eprintln!(
                "mu {mu}: {name}: wall (4 trials, median of {reps}) {:.3} s ({:.2}x); per run: \
                 {:.1} iterations, {:.1} tangents, {:.1} residual assemblies, {:.2} cuts, {:.2} \
                 fallbacks; largest difference from the first variant: angle {da:.2e} rad, view {dv:.2e} m",
                w[w.len() / 2],
                w[w.len() / 2] / {
                    let mut w0 = walls[0].clone();
                    w0.sort_by(f64::total_cmp);
                    w0[w0.len() / 2]
                },
                st.iterations as f64 / 4.0,
                st.assemblies as f64 / 4.0,
                st.residual_assemblies as f64 / 4.0,
                st.cuts as f64 / 4.0,
                st.fallbacks as f64 / 4.0,
            );
        }
    }
}
