//! Finite-difference checks of the surface-load kernels
//! ([`laryngoscopy::engine::surface`]) on one quad face, and of their
//! assembly into the global tangent.
//!
//! * The follower pressure's load stiffness ∂**f**/∂**x** against central
//!   differences of its forces,
//!
//!   ```text
//!   K_ij ≈ (f_i(x + h eⱼ) − f_i(x − h eⱼ)) / 2h,
//!   ```
//!
//!   on a warped (non-planar), distorted face. The forces are quadratic in
//!   **x** (**g**₁ × **g**₂ is bilinear), so central differences have no
//!   truncation error; with h = 1e-6 · (face size) the rounding error is
//!   about ε‖f‖/h ≈ 1e-10 relative. Tolerance: ‖FD − K‖/‖K‖ < 1e-8.
//! * The dead pressure and the dead traction act on the reference face: their
//!   forces do not change with the displacement, so their load stiffness is
//!   zero. Checked through the [`Assembler`]: the central differences of the
//!   assembled external forces with respect to every free dof are exactly
//!   zero, and the assembled tangent is bit for bit the tangent without the
//!   load. The follower pressure's assembled load stiffness (the tangent
//!   with the load minus the tangent without it) equals the central
//!   differences of −**f**_ext to 1e-8 relative (sign and slot maps).
//! * Consistency: a dead pressure is the follower pressure on the reference
//!   face (bit for bit); the total force of a pressure on a planar face is
//!   −p · (area vector), of a traction **t** · area (the 2×2 rule is exact on
//!   a planar bilinear face), both to 1e-13 relative; both are linear in the
//!   load value.

use laryngoscopy::engine::assembly::{Assembler, Evaluation};
use laryngoscopy::engine::element::Want;
use laryngoscopy::engine::material::LinearElastic;
use laryngoscopy::engine::mesh::{Point, StructuredBlock};
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem, SurfaceLoad, SurfaceLoadKind};
use laryngoscopy::engine::surface::{pressure_face, traction_face, FACE_DOFS, FACE_TANGENT_LEN};
use nalgebra::Vector3;
use std::sync::Arc;

/// Size of the face (m).
const SIZE: f64 = 0.02;
/// Finite-difference step relative to the face size.
const H_REL: f64 = 1e-6;
/// Relative tolerance of the finite-difference checks.
const FD_TOL: f64 = 1e-8;
/// Pressure (Pa).
const P: f64 = 3.0e3;

/// Deterministic pseudo-random numbers in [−1, 1) (SplitMix64).
fn unit_random(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// ‖a − b‖ / ‖b‖.
fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm(&d) / norm(b)
}

/// A warped face: the unit square scaled to `SIZE`, corners moved by up to
/// 20 % of it in every direction (so not planar).
fn warped_face() -> [Point; 4] {
    let mut seed = 5;
    let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    corners.map(|[a, b]| {
        Point::new(a * SIZE, b * SIZE, 0.0)
            + Vector3::new(
                unit_random(&mut seed),
                unit_random(&mut seed),
                unit_random(&mut seed),
            ) * (0.2 * SIZE)
    })
}

fn perturbed(x: &[Point; 4], j: usize, h: f64) -> [Point; 4] {
    let mut y = *x;
    y[j / 3][j % 3] += h;
    y
}

#[test]
fn follower_pressure_tangent_is_the_jacobian_of_its_forces() {
    let x = warped_face();
    let mut k = [0.0; FACE_TANGENT_LEN];
    let f = pressure_face(&x, P, Some(&mut k));
    // the same forces with and without the tangent
    assert_eq!(f, pressure_face(&x, P, None));
    let h = H_REL * SIZE;
    let mut fd = [0.0; FACE_TANGENT_LEN];
    for j in 0..FACE_DOFS {
        let fp = pressure_face(&perturbed(&x, j, h), P, None);
        let fm = pressure_face(&perturbed(&x, j, -h), P, None);
        for i in 0..FACE_DOFS {
            fd[i * FACE_DOFS + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let err = relative_error(&fd, &k);
    eprintln!("follower pressure: ‖FD − K‖/‖K‖ = {err:e}");
    assert!(err < FD_TOL, "follower pressure tangent: {err:e}");
    // a follower load on an open face is not conservative: K ≠ Kᵀ
    let kt: Vec<f64> = (0..FACE_TANGENT_LEN)
        .map(|ij| k[(ij % FACE_DOFS) * FACE_DOFS + ij / FACE_DOFS])
        .collect();
    assert!(relative_error(&kt, &k) > 1e-3, "unsymmetric tangent");
}

#[test]
fn pressure_and_traction_on_a_planar_face_integrate_exactly() {
    // a planar, non-rectangular quad in the plane z = 0.01 (normal +z)
    let x = [
        Point::new(0.0, 0.0, 0.01),
        Point::new(0.03, 0.002, 0.01),
        Point::new(0.025, 0.02, 0.01),
        Point::new(-0.004, 0.017, 0.01),
    ];
    // shoelace area
    let area = 0.5
        * (0..4)
            .map(|a| {
                let b = (a + 1) % 4;
                x[a].x * x[b].y - x[b].x * x[a].y
            })
            .sum::<f64>();
    let total = |f: &[f64; FACE_DOFS]| -> Vector3<f64> {
        (0..4)
            .map(|a| Vector3::new(f[3 * a], f[3 * a + 1], f[3 * a + 2]))
            .sum()
    };
    let fp = total(&pressure_face(&x, P, None));
    let expected = Vector3::new(0.0, 0.0, -P * area);
    assert!(
        (fp - expected).norm() <= 1e-13 * expected.norm(),
        "pressure: {fp:?} vs {expected:?}"
    );
    let t = Vector3::new(120.0, -40.0, 300.0);
    let ft = total(&traction_face(&x, &t));
    assert!(
        (ft - t * area).norm() <= 1e-13 * (t * area).norm(),
        "traction: {ft:?} vs {:?}",
        t * area
    );
    // linear in the load value
    let f1 = pressure_face(&x, P, None);
    let f2 = pressure_face(&x, 2.0 * P, None);
    assert!(relative_error(&f2, &f1.map(|v| 2.0 * v)) < 1e-15);
    let t1 = traction_face(&x, &t);
    let t2 = traction_face(&x, &(t * 2.0));
    assert!(relative_error(&t2, &t1.map(|v| 2.0 * v)) < 1e-15);
}

/// One-element block under one surface load on its top face (bottom
/// fixed), a deformed state, and the assembler.
struct Scene {
    problem: Problem,
    assembler: Assembler,
    history: Vec<f64>,
}

impl Scene {
    fn new(kind: Option<SurfaceLoadKind>) -> Self {
        let mesh = StructuredBlock::boxed([SIZE, 0.8 * SIZE, 1.1 * SIZE], [1, 1, 1])
            .build()
            .unwrap();
        let mut problem = Problem::new(mesh, Arc::new(LinearElastic::new(6e3, 0.3).unwrap()));
        let bottom = problem.mesh.node_set("zmin").unwrap().to_vec();
        problem
            .dirichlet
            .push(Dirichlet::fixed(&bottom, &[0, 1, 2]));
        if let Some(kind) = kind {
            problem.surface_loads.push(SurfaceLoad {
                faces: problem.mesh.face_set("zmax").unwrap().to_vec(),
                kind,
                curve: Curve::ramp(1.0),
            });
        }
        let assembler = Assembler::new(&problem).unwrap();
        let n_hist = *assembler.history_offsets().last().unwrap();
        Self {
            problem,
            assembler,
            history: vec![0.0; n_hist],
        }
    }

    /// Assembles at `u` (time 0.7 of the ramp): (f_ext on the free dofs,
    /// dense tangent over the free dofs, row-major).
    fn assemble(&mut self, u: &[f64], want: Want) -> (Vec<f64>, Vec<f64>) {
        let mut history_new = self.history.clone();
        self.assembler
            .assemble(
                Evaluation {
                    problem: &self.problem,
                    u,
                    u_old: u,
                    history_old: &self.history,
                    history_new: &mut history_new,
                    time: 0.7,
                    dt: 0.0,
                    threads: 1,
                },
                want,
            )
            .unwrap();
        let a = &self.assembler;
        let free = a.free();
        let n = free.len();
        let fext = free.iter().map(|&g| a.external_forces()[g]).collect();
        let mut k = vec![0.0; n * n];
        let pattern = a.pattern();
        for col in 0..n {
            for s in pattern.col_ptr[col]..pattern.col_ptr[col + 1] {
                k[pattern.row_idx[s] * n + col] = a.values()[s];
            }
        }
        (fext, k)
    }
}

fn deformed_state(n_dofs: usize, fixed: &[usize]) -> Vec<f64> {
    let mut seed = 11;
    let mut u: Vec<f64> = (0..n_dofs)
        .map(|_| 0.1 * SIZE * unit_random(&mut seed))
        .collect();
    for &n in fixed {
        for i in 0..3 {
            u[3 * n + i] = 0.0;
        }
    }
    u
}

/// (assembled load stiffness K_load = K_with − K_without, central
/// differences of −f_ext over the free dofs).
fn assembled_load_stiffness(kind: SurfaceLoadKind) -> (Vec<f64>, Vec<f64>) {
    let mut with = Scene::new(Some(kind));
    let mut without = Scene::new(None);
    let bottom = with.problem.mesh.node_set("zmin").unwrap().to_vec();
    let u = deformed_state(with.problem.n_dofs(), &bottom);
    let (_, k_with) = with.assemble(&u, Want::Tangent);
    let (_, k_without) = without.assemble(&u, Want::Tangent);
    let k_load: Vec<f64> = k_with.iter().zip(&k_without).map(|(a, b)| a - b).collect();
    let free = with.assembler.free().to_vec();
    let n = free.len();
    let h = H_REL * SIZE;
    let mut fd = vec![0.0; n * n];
    for (j, &g) in free.iter().enumerate() {
        let mut up = u.clone();
        up[g] += h;
        let (fp, _) = with.assemble(&up, Want::Residual);
        up[g] = u[g] - h;
        let (fm, _) = with.assemble(&up, Want::Residual);
        for i in 0..n {
            // K = ∂f_int/∂u − ∂f_ext/∂u
            fd[i * n + j] = -(fp[i] - fm[i]) / (2.0 * h);
        }
    }
    (k_load, fd)
}

#[test]
fn assembled_follower_pressure_stiffness_matches_finite_differences() {
    let (k, fd) = assembled_load_stiffness(SurfaceLoadKind::Pressure {
        magnitude: P,
        follower: true,
    });
    let err = relative_error(&fd, &k);
    eprintln!("assembled follower pressure: ‖FD − K_load‖/‖K_load‖ = {err:e}");
    assert!(norm(&k) > 0.0);
    assert!(
        err < FD_TOL,
        "assembled follower pressure stiffness: {err:e}"
    );
}

#[test]
fn dead_pressure_and_traction_have_no_load_stiffness() {
    for kind in [
        SurfaceLoadKind::Pressure {
            magnitude: P,
            follower: false,
        },
        SurfaceLoadKind::Traction(Vector3::new(120.0, -40.0, 300.0)),
    ] {
        let (k, fd) = assembled_load_stiffness(kind.clone());
        assert!(
            fd.iter().all(|&v| v == 0.0),
            "{kind:?}: the forces change with u"
        );
        assert!(
            k.iter().all(|&v| v == 0.0),
            "{kind:?}: the load adds to the tangent"
        );
    }
}

#[test]
fn a_dead_pressure_is_the_follower_pressure_on_the_reference_face() {
    let x = warped_face();
    let mut with = Scene::new(Some(SurfaceLoadKind::Pressure {
        magnitude: P,
        follower: false,
    }));
    let mut follower = Scene::new(Some(SurfaceLoadKind::Pressure {
        magnitude: P,
        follower: true,
    }));
    let u = vec![0.0; with.problem.n_dofs()];
    let (dead, _) = with.assemble(&u, Want::Residual);
    let (foll, _) = follower.assemble(&u, Want::Residual);
    assert_eq!(dead, foll);
    assert!(norm(&dead) > 0.0);
    // kernel level: the same function of the nodes
    assert_eq!(pressure_face(&x, P, None), {
        let mut k = [0.0; FACE_TANGENT_LEN];
        pressure_face(&x, P, Some(&mut k))
    });
}
