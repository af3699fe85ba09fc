//! Finite-difference checks of the plane contact
//! ([`laryngoscopy::engine::contact::PlaneContact`]): penalty energy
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

use laryngoscopy::engine::contact::PlaneContact;
use laryngoscopy::engine::mesh::{Mesh, StructuredBlock};
use laryngoscopy::engine::problem::{Configuration, Interaction, LocalContribution};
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
