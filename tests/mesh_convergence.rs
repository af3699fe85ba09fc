//! Mesh convergence of the tongue block (`laryngoscopy::engine::block`): a 6.5 × 6 ×
//! 6 cm Mooney-Rivlin block (E = 4.5e5 Pa, ν = 0.49, neo-Hookean, U(J) =
//! κ/2 (J − 1)², mean-dilatation Q1/P0), bottom clamped, 10 kPa follower
//! pressure on the top; quantity of interest: the vertical displacement
//! u_z of the top-face centre. Refinement r multiplies the 7 × 8 × 5 base
//! mesh (280 elements) by r in every direction; h = 1/r is the relative
//! element size.
//!
//! # Expected order
//! The solution is singular along the four bottom edges, where the clamped
//! face meets a free face at a right angle: u ~ r^λ with Williams' (1952)
//! exponent, the root of (3 − 4ν) sin²(λπ/2) = 4(1 − ν)² − λ² (clamped–free
//! right-angle wedge, plane strain), λ ≈ 0.600 at ν = 0.49. On uniform meshes
//! the energy-norm error is O(h^λ); the compliance, and by the usual duality
//! argument a displacement far from the edges, converge at p ≈ 2λ ≈ 1.2,
//! below the O(h²) of Q1 for smooth solutions. The accepted range is
//! 1 ≤ p ≤ 2.5: down to 1 for residual pre-asymptotic effects and the
//! weaker 3-D vertex terms, up to 2.5 to allow for the smooth Q1 rate 2 plus
//! noise in a three-point estimate.
//!
//! # Which meshes
//! The base mesh is not in the asymptotic range: from refinements (1, 2, 3)
//! or (1, 2, 4) the ratio of successive differences is below the p → 0
//! limit ln(h₁/h₂)/ln(h₂/h₃) of the generalised Richardson relation, so no
//! order exists, although the sequence is monotone. The order is therefore
//! taken from refinements (2, 3, 4). Refinement 4 (17920 elements) takes
//! about 65 s in release, so the default test solves it as the
//! quarter-symmetric model (symmetry planes x = Lx/2, y = Ly/2; 4480
//! elements, a few seconds). For even r that is the same discrete problem,
//! which `quarter_model_reproduces_the_full_block` checks to 1e-7 relative;
//! the ignored test `full_refinement_four_agrees_with_quarter_model` runs
//! the full 17920-element block for comparison.
//!
//! The generalised Richardson relation for three meshes h₁ > h₂ > h₃,
//! u_i = u* + C h_iᵖ, gives p from (u₂ − u₁)/(u₃ − u₂) = (h₁ᵖ − h₂ᵖ)/(h₂ᵖ − h₃ᵖ)
//! (solved by bisection) and the extrapolated u* = u₃ + (u₃ − u₂)/((h₂/h₃)ᵖ −
//! 1); the grid-convergence index of Roache (1994), GCI = 1.25 |u₃ − u₂| /
//! ((h₂/h₃)ᵖ − 1), is printed as the error band of the finest mesh. Run
//! with `--nocapture` to see the numbers.

use laryngoscopy::engine::block::{solve_elastic, Block, BlockSpec};
use laryngoscopy::engine::material::{MooneyRivlin, VolumetricKind};
use laryngoscopy::engine::mesh::StructuredBlock;
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem, SurfaceLoad, SurfaceLoadKind};
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use std::sync::Arc;

/// Load steps to the final pressure. The block is elastic, so the final
/// state does not depend on the path; one increment converges in 4 Newton
/// iterations at every refinement.
const STEPS: usize = 1;

/// Accepted range of the observed order (see the module documentation).
const P_RANGE: (f64, f64) = (1.0, 2.5);

/// Top-centre u_z of the full block at refinement `r`, through the
/// benchmark's own entry point.
fn full_top_centre(r: usize) -> f64 {
    let spec = BlockSpec {
        refinement: r,
        ..BlockSpec::default()
    };
    let rows = solve_elastic(spec, STEPS).expect("tongue block must converge");
    rows.last().unwrap().uz_top_centre
}

/// The quarter [0, Lx/2] × [0, Ly/2] × [0, Lz] of the block at an even
/// refinement `r`, with u_x = 0 on x = Lx/2 and u_y = 0 on y = Ly/2 and
/// otherwise the problem of `Block::new`. Returns the solved solver and the
/// index of the top-centre node (Lx/2, Ly/2, Lz).
fn quarter_block(r: usize) -> (Solver, usize) {
    assert!(r % 2 == 0, "the quarter model needs an even refinement");
    let spec = BlockSpec::default();
    let counts = [
        spec.counts[0] * r / 2,
        spec.counts[1] * r / 2,
        spec.counts[2] * r,
    ];
    let lengths = [
        spec.lengths[0] / 2.0,
        spec.lengths[1] / 2.0,
        spec.lengths[2],
    ];
    let generator = StructuredBlock::boxed(lengths, counts);
    let mesh = generator.build().unwrap();
    let top_centre = generator.node_index(counts[0], counts[1], counts[2]);
    let material = MooneyRivlin::from_young(
        spec.youngs_modulus,
        spec.poisson_ratio,
        spec.c01_ratio,
        VolumetricKind::Quadratic,
    )
    .unwrap();
    let set = |name: &str| mesh.node_set(name).unwrap().to_vec();
    let dirichlet = vec![
        Dirichlet::fixed(&set("zmin"), &[0, 1, 2]),
        Dirichlet::fixed(&set("xmax"), &[0]),
        Dirichlet::fixed(&set("ymax"), &[1]),
    ];
    let top = mesh.face_set("zmax").unwrap().to_vec();
    let mut problem = Problem::new(mesh, Arc::new(material));
    problem.formulation = spec.formulation;
    problem.dirichlet = dirichlet;
    problem.surface_loads.push(SurfaceLoad {
        faces: top,
        kind: SurfaceLoadKind::Pressure {
            magnitude: spec.pressure,
            follower: spec.follower,
        },
        curve: Curve::ramp(1.0),
    });
    let mut solver = Solver::new(problem, SolverSettings::default()).unwrap();
    for k in 1..=STEPS {
        solver
            .advance(k as f64 / STEPS as f64)
            .expect("quarter block must converge");
    }
    (solver, top_centre)
}

/// Observed order p from three meshes h₁ > h₂ > h₃ by the generalised
/// Richardson relation; `None` if the differences change sign or shrink
/// more slowly than any positive power of h (pre-asymptotic data).
fn observed_order(h: [f64; 3], u: [f64; 3]) -> Option<f64> {
    let ratio = (u[1] - u[0]) / (u[2] - u[1]);
    let phi = |p: f64| (h[0].powf(p) - h[1].powf(p)) / (h[1].powf(p) - h[2].powf(p)) - ratio;
    let (mut lo, mut hi) = (1e-6, 20.0);
    if !(phi(lo) < 0.0 && phi(hi) > 0.0) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if phi(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// An observed order for printing.
fn describe(p: Option<f64>) -> String {
    match p {
        Some(p) => format!("{p:.3}"),
        None => "undefined (pre-asymptotic)".to_string(),
    }
}

/// Williams' exponent of the clamped–free right-angle wedge (plane strain):
/// the root in (0, 1) of (3 − 4ν) sin²(λπ/2) + λ² − 4(1 − ν)² = 0.
fn williams_clamped_free_exponent(nu: f64) -> f64 {
    let g = |l: f64| {
        (3.0 - 4.0 * nu) * (0.5 * l * std::f64::consts::PI).sin().powi(2) + l * l
            - 4.0 * (1.0 - nu).powi(2)
    };
    let (mut lo, mut hi) = (0.3, 1.0);
    assert!(g(lo) < 0.0 && g(hi) > 0.0, "root must be bracketed");
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Reference: the full block at refinement 2 (its top centre is a node).
/// By mirror symmetry of the structured mesh and the loads, the quarter
/// model is the same discrete problem; tolerance 1e-7 relative to max |u|
/// (both solves stop at the 1e-9 relative Newton residual).
#[test]
fn quarter_model_reproduces_the_full_block() {
    let r = 2;
    let mut full = Block::new(BlockSpec {
        refinement: r,
        ..BlockSpec::default()
    })
    .unwrap();
    full.run(&[1.0]).unwrap();
    let (quarter, top_centre) = quarter_block(r);
    let (qm, fm) = (&quarter.problem.mesh, &full.solver.problem.mesh);
    let scale = (0..fm.n_nodes())
        .map(|n| full.solver.displacement(n).norm())
        .fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    for q in 0..qm.n_nodes() {
        let x = qm.nodes[q];
        let f = fm
            .nodes_where(|p| (p - x).norm() < 1e-9 * scale.max(1e-12))
            .first()
            .copied()
            .unwrap_or_else(|| panic!("quarter node {q} at {x} has no twin in the full mesh"));
        let d = (quarter.displacement(q) - full.solver.displacement(f)).norm() / scale;
        worst = worst.max(d);
    }
    let (uq, uf) = (quarter.displacement(top_centre).z, full.uz_top_centre());
    eprintln!(
        "refinement {r}: top centre full {uf:.12e} m, quarter {uq:.12e} m; worst nodal \
         difference {worst:.1e} of max |u|"
    );
    assert!(
        worst < 1e-7,
        "quarter-symmetric model differs from the full block by {worst:e} of max |u|"
    );
    assert!(
        (uq - uf).abs() < 1e-7 * uf.abs(),
        "top-centre u_z: quarter {uq} m vs full {uf} m"
    );
}

/// Reference: the asymptotic rate 2λ ≈ 1.2 of a clamped–free edge
/// singularity; accepted 1 ≤ p ≤ 2.5 from refinements (2, 3, 4), with the
/// sequence 1, 2, 3, 4 monotone and its increments shrinking (see the
/// module documentation for why refinement 1 does not enter p).
#[test]
fn top_centre_displacement_converges_at_the_edge_singularity_rate() {
    let mut u: Vec<f64> = (1..=3).map(full_top_centre).collect();
    let (quarter, top_centre) = quarter_block(4);
    u.push(quarter.displacement(top_centre).z);
    let h = [1.0, 0.5, 1.0 / 3.0, 0.25];
    for (r, v) in u.iter().enumerate() {
        eprintln!(
            "refinement {}: {:>6} elements, u_z(top centre) = {v:.9e} m",
            r + 1,
            280 * (r + 1).pow(3)
        );
    }

    // Monotone convergence: compression (u_z < 0) growing in magnitude, as
    // for a too-stiff coarse discretisation, with shrinking increments.
    assert!(u.iter().all(|&v| v < 0.0), "the top must move down: {u:?}");
    for k in 1..u.len() {
        assert!(
            u[k] < u[k - 1],
            "top-centre u_z must grow in magnitude with refinement: {u:?}"
        );
    }
    for k in 2..u.len() {
        assert!(
            (u[k] - u[k - 1]).abs() < (u[k - 1] - u[k - 2]).abs(),
            "increments must shrink with refinement: {u:?}"
        );
    }

    // Pre-asymptotic triples (reported only).
    for idx in [[0, 1, 2], [0, 1, 3]] {
        let p = observed_order(idx.map(|i| h[i]), idx.map(|i| u[i]));
        eprintln!(
            "refinements {:?}: observed order {}",
            idx.map(|i| i + 1),
            describe(p)
        );
    }

    let lambda = williams_clamped_free_exponent(BlockSpec::default().poisson_ratio);
    let (h3, u3) = ([h[1], h[2], h[3]], [u[1], u[2], u[3]]);
    let p = observed_order(h3, u3)
        .unwrap_or_else(|| panic!("refinements 2, 3, 4 must give an observed order, u = {u3:?}"));
    let r = h3[1] / h3[2];
    let extrapolated = u3[2] + (u3[2] - u3[1]) / (r.powf(p) - 1.0);
    let gci = 1.25 * (u3[2] - u3[1]).abs() / (r.powf(p) - 1.0);
    eprintln!(
        "refinements [2, 3, 4]: observed order p = {p:.3} (2λ = {:.3}, Williams λ = {lambda:.4}); \
         Richardson u_z = {extrapolated:.9e} m; GCI of refinement 4 = {gci:.2e} m ({:.2} %)",
        2.0 * lambda,
        100.0 * gci / extrapolated.abs()
    );
    assert!(
        (P_RANGE.0..=P_RANGE.1).contains(&p),
        "observed order p = {p} outside [{}, {}] expected for Q1 with edge singularities \
         (2λ = {})",
        P_RANGE.0,
        P_RANGE.1,
        2.0 * lambda
    );
    assert!(
        extrapolated < u3[2] && (extrapolated - u3[2]).abs() < (u3[2] - u3[1]).abs() * 10.0,
        "the extrapolated value {extrapolated} must continue the monotone sequence {u3:?}"
    );
}

/// The full 17920-element block at refinement 4 (≈ 65 s in release) against
/// the quarter model of the default test, tolerance 1e-7 relative; also
/// reports the order from refinements (1, 2, 4) of the full block, as
/// originally planned.
#[test]
#[ignore = "about 65 s in release: the full 17920-element block"]
fn full_refinement_four_agrees_with_quarter_model() {
    let u4 = full_top_centre(4);
    let (quarter, top_centre) = quarter_block(4);
    let uq = quarter.displacement(top_centre).z;
    eprintln!("refinement 4: full {u4:.12e} m, quarter {uq:.12e} m");
    assert!(
        (u4 - uq).abs() < 1e-7 * u4.abs(),
        "refinement 4: full block {u4} m vs quarter model {uq} m"
    );
    let (u1, u2) = (full_top_centre(1), full_top_centre(2));
    let p = observed_order([1.0, 0.5, 0.25], [u1, u2, u4]);
    eprintln!(
        "refinements [1, 2, 4] (full block): u = [{u1:.9e}, {u2:.9e}, {u4:.9e}] m, observed \
         order {}",
        describe(p)
    );
    assert!(
        u4 < u2 && u2 < u1,
        "monotone convergence expected: {u1}, {u2}, {u4}"
    );
}
