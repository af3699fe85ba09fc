//! Quadratic convergence of pure Newton iterations: the observable
//! signature of a consistent tangent in the assembled, non-linear problem.
//!
//! # One large increment
//! The tongue block of [`laryngoscopy::engine::block`] (7 × 8 × 5 Q1/P0 bricks,
//! bottom clamped, pressure on the top face) is loaded in a single large
//! increment with the line search disabled, so every iterate is a full
//! Newton step u_{k+1} = u_k − K(u_k)⁻¹ R(u_k). Near the solution a correct
//! tangent gives r_{k+1} ≈ C r_k² (r_k = ‖R_free‖ at iterate k); any error
//! δK in the tangent adds a linear term ‖K⁻¹ δK‖ r_k that dominates once
//! r_k is small. In the asymptotic range (the iterations with
//! r_k/r₀ ≤ 1e-2 and r_{k+1}/r₀ > 1e-12, ten times the observed round-off
//! stall of ≈ 1e-13) three measures are printed and checked:
//!
//! * the constant C_k = (r_{k+1}/r₀)/(r_k/r₀)² stays bounded (≤ 1e2; for a
//!   linearly convergent iteration it grows like r₀/r_k);
//! * the last classical order estimate before round-off,
//!   q_k = ln(r_{k+1}/r_k)/ln(r_k/r_{k−1}), is ≥ 1.8;
//! * the normalised ratio ln(r_{k+1}/r₀)/ln(r_k/r₀) of the last pair is
//!   ≥ 1.8 (it tends to 1 for linear convergence).
//!
//! Only two or three iterates fall in that range, so these estimates are
//! coarse (q_k of the first asymptotic iterate is often ≈ 1 while C_k
//! settles). The decisive test is the next one.
//!
//! # The increment sweep
//! From a converged, deformed state, an increment δ of the load gives an
//! initial residual r₀ = O(δ) and, after one Newton step, r₁ = O(δ²) if and
//! only if the tangent is the derivative of the residual (otherwise
//! r₁ = O(‖δK‖ δ)). Over δ = 0.1 … 0.001 the slope of ln r₁ against ln δ
//! must be ≥ 1.8 and r₁/r₀² constant (within a factor 2).
//!
//! Cases: Mooney-Rivlin (C01/C10 = 0.5) under a follower pressure (an
//! unsymmetric load stiffness: the LU path) and under a dead pressure (the
//! symmetric Cholesky path); the viscoelastic material in a time step with
//! non-zero history; and a cube pressed by a rigid body on a ball joint
//! through springs, with a follower force on the body (interaction
//! assembly and body dofs). Finally, a regression test: increments that
//! start at (or within round-off of) equilibrium must converge. Run with
//! `--nocapture` to see the residual histories.

use laryngoscopy::engine::block::{Block, BlockSpec};
use laryngoscopy::engine::linsolve::Factorization;
use laryngoscopy::engine::material::{MooneyRivlin, VolumetricKind};
use laryngoscopy::engine::mesh::{Point, StructuredBlock};
use laryngoscopy::engine::problem::{
    Anchor, BodyForce, Curve, Dirichlet, Problem, Spring, SpringKind, SurfaceLoad, SurfaceLoadKind,
};
use laryngoscopy::engine::rigid::RigidBody;
use laryngoscopy::engine::solver::{IncrementReport, Solver, SolverSettings};
use nalgebra::Vector3;
use std::sync::Arc;

/// Residuals below this fraction of the first are treated as round-off.
const ROUND_OFF: f64 = 1e-12;
/// Iterations with r_k/r₀ at most this are in the asymptotic range.
const ASYMPTOTIC: f64 = 1e-2;
/// Minimum accepted convergence order.
const MIN_ORDER: f64 = 1.8;
/// Bound on the normalised quadratic constant C_k.
const MAX_CONSTANT: f64 = 1e2;

/// Top pressure of the large single increment (Pa): 7 times the benchmark's
/// final load, 16 % of E = 450 kPa, a 12 % compression of the block. (From
/// rest, pure Newton's first iterate inverts an element at ≥ 80 kPa, dead
/// or follower alike: the linear predictor overshoots at the loaded edges.)
const LARGE_PRESSURE: f64 = 7e4;
/// Final pressure of the viscoelastic ramp (Pa).
const VISCO_PRESSURE: f64 = 6e4;

/// Pure Newton: no line search, tolerances at the round-off level so that
/// the iteration runs into the asymptotic range.
fn pure_newton() -> SolverSettings {
    SolverSettings {
        line_search: false,
        residual_tolerance: 1e-12,
        energy_tolerance: 1e-24,
        max_iterations: 30,
        ..SolverSettings::default()
    }
}

fn block(spec: BlockSpec) -> Block {
    let mut b = Block::new(spec).expect("valid block");
    b.solver.settings = pure_newton();
    b
}

/// Convergence measures of one increment.
struct Orders {
    /// (k, q_k) for every k with a complete triple in the asymptotic range.
    classical: Vec<(usize, f64)>,
    /// (k, C_k, ln ρ_{k+1} / ln ρ_k) in the asymptotic range.
    quadratic: Vec<(usize, f64, f64)>,
}

fn orders(residuals: &[f64]) -> Orders {
    let r0 = residuals[0];
    let rho: Vec<f64> = residuals.iter().map(|r| r / r0).collect();
    let range: Vec<usize> = (1..rho.len().saturating_sub(1))
        .filter(|&k| rho[k] <= ASYMPTOTIC && rho[k + 1] > ROUND_OFF)
        .collect();
    Orders {
        classical: range
            .iter()
            .map(|&k| (k, (rho[k + 1] / rho[k]).ln() / (rho[k] / rho[k - 1]).ln()))
            .collect(),
        quadratic: range
            .iter()
            .map(|&k| {
                (
                    k,
                    rho[k + 1] / (rho[k] * rho[k]),
                    rho[k + 1].ln() / rho[k].ln(),
                )
            })
            .collect(),
    }
}

fn print_history(label: &str, rep: &IncrementReport) {
    let r0 = rep.residuals[0];
    eprintln!(
        "{label}: {} iterations, {:?}",
        rep.iterations, rep.factorization
    );
    for (k, r) in rep.residuals.iter().enumerate() {
        eprintln!("  k = {k:2}  |R| = {r:.3e} N  |R|/|R0| = {:.3e}", r / r0);
    }
}

/// Prints the measures and asserts quadratic convergence.
fn assert_quadratic(label: &str, rep: &IncrementReport) {
    print_history(label, rep);
    let o = orders(&rep.residuals);
    for (&(k, q), &(_, c, p)) in o.classical.iter().zip(&o.quadratic) {
        eprintln!("  k = {k:2}: q_k = {q:.3}  C_k = {c:.3e}  ln ρ_(k+1)/ln ρ_k = {p:.3}");
    }
    assert!(
        !o.quadratic.is_empty(),
        "{label}: no iteration in the asymptotic range {ROUND_OFF:e} < r/r0 ≤ {ASYMPTOTIC:e}: {:?}",
        rep.residuals
    );
    for &(k, c, _) in &o.quadratic {
        assert!(
            c <= MAX_CONSTANT,
            "{label}: r_(k+1)/r_k² is not bounded: C_{k} = {c:e} > {MAX_CONSTANT:e} (residuals {:?})",
            rep.residuals
        );
    }
    let &(kq, q) = o.classical.last().unwrap();
    assert!(
        q >= MIN_ORDER,
        "{label}: the last order estimate before round-off is q_{kq} = {q:.3} < {MIN_ORDER} (residuals {:?})",
        rep.residuals
    );
    let &(k, _, last) = o.quadratic.last().unwrap();
    assert!(
        last >= MIN_ORDER,
        "{label}: ln ρ_(k+1)/ln ρ_k = {last:.3} < {MIN_ORDER} at k = {k} (residuals {:?})",
        rep.residuals
    );
}

fn mooney_rivlin_spec(follower: bool) -> BlockSpec {
    BlockSpec {
        c01_ratio: 0.5,
        pressure: LARGE_PRESSURE,
        follower,
        ..BlockSpec::default()
    }
}

#[test]
fn newton_converges_quadratically_under_follower_pressure() {
    let mut b = block(mooney_rivlin_spec(true));
    let rep = b
        .solver
        .increment(1.0)
        .expect("pure Newton converges in one increment");
    assert_eq!(
        rep.factorization,
        Some(Factorization::Lu),
        "a follower pressure makes the tangent unsymmetric: LU expected"
    );
    eprintln!("top-centre displacement {:.6e} m", b.uz_top_centre());
    assert_quadratic(
        "Mooney-Rivlin, follower pressure 70 kPa in one increment",
        &rep,
    );
}

#[test]
fn newton_converges_quadratically_under_dead_pressure() {
    let mut b = block(mooney_rivlin_spec(false));
    let rep = b
        .solver
        .increment(1.0)
        .expect("pure Newton converges in one increment");
    assert_eq!(
        rep.factorization,
        Some(Factorization::Cholesky),
        "a dead pressure keeps the tangent symmetric positive definite: Cholesky expected"
    );
    eprintln!("top-centre displacement {:.6e} m", b.uz_top_centre());
    assert_quadratic("Mooney-Rivlin, dead pressure 70 kPa in one increment", &rep);
}

#[test]
fn newton_converges_quadratically_in_a_viscoelastic_time_step() {
    // g∞ = 0.3 with τ = 0.2, 2, 20 s; the pressure ramps to 60 kPa over
    // 1 s in two steps of Δt = 0.5 s. The second step starts from a
    // non-zero history, so its tangent is the algorithmic one with frozen
    // Hᵢⁿ and S₀ⁿ.
    let spec = BlockSpec {
        visco: Some((0.3, vec![0.2, 2.0, 20.0])),
        pressure: VISCO_PRESSURE,
        ramp_time: 1.0,
        ..mooney_rivlin_spec(true)
    };
    let mut b = block(spec);
    let first = b.solver.increment(0.5).expect("first step converges");
    assert_quadratic("viscoelastic, step 1 (t = 0 → 0.5 s)", &first);
    assert!(
        b.solver.history().iter().any(|h| h.abs() > 1.0),
        "the first step must leave a non-zero history"
    );
    let second = b.solver.increment(1.0).expect("second step converges");
    assert_quadratic("viscoelastic, step 2 (t = 0.5 → 1 s)", &second);
}

/// First Newton residuals r₀(δ), r₁(δ) of increments t₁ → t₁ + δ from the
/// converged state at t₁ (restored before each δ).
fn first_residuals(solver: &mut Solver, deltas: &[f64]) -> Vec<(f64, f64, f64)> {
    let t1 = solver.time;
    let (u, history) = (solver.u.clone(), solver.history().to_vec());
    deltas
        .iter()
        .map(|&d| {
            solver.set_state(t1, &u, &history).unwrap();
            let rep = solver
                .increment(t1 + d)
                .unwrap_or_else(|e| panic!("increment of {d} from t = {t1} failed: {e}"));
            (d, rep.residuals[0], rep.residuals[1])
        })
        .collect()
}

/// From a converged state, an increment δ of the load gives r₀ = O(δ) and,
/// after one Newton step with the exact tangent, r₁ = ‖R(u + Δu)‖ = O(δ²);
/// a tangent error δK leaves O(‖δK‖ δ). Asserts the slope
/// ln(r₁(δᵢ)/r₁(δᵢ₊₁)) / ln(δᵢ/δᵢ₊₁) ≥ 1.8 for successive δ, and that
/// r₁/r₀² varies by less than a factor 2 over two decades of δ.
fn assert_second_order_in_the_increment(label: &str, solver: &mut Solver) {
    let deltas = [0.1, 0.03, 0.01, 0.003, 0.001];
    eprintln!(
        "{label}: first Newton residual of an increment δ from t = {}",
        solver.time
    );
    let rows = first_residuals(solver, &deltas);
    for &(d, r0, r1) in &rows {
        eprintln!(
            "  δ = {d:.0e}  r0 = {r0:.3e} N  r1 = {r1:.3e} N  r1/r0² = {:.4e} 1/N",
            r1 / (r0 * r0)
        );
    }
    for w in rows.windows(2) {
        let slope = (w[0].2 / w[1].2).ln() / (w[0].0 / w[1].0).ln();
        eprintln!(
            "  slope of ln r1 vs ln δ between δ = {:.0e} and {:.0e}: {slope:.3}",
            w[0].0, w[1].0
        );
        assert!(
            slope >= MIN_ORDER,
            "{label}: r1 ∝ δ^{slope:.3} between δ = {} and {}: the tangent is inconsistent with the residual",
            w[0].0,
            w[1].0
        );
    }
    let c: Vec<f64> = rows.iter().map(|&(_, r0, r1)| r1 / (r0 * r0)).collect();
    let (lo, hi) = c.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    assert!(
        hi < 2.0 * lo,
        "{label}: r1/r0² should be constant as δ → 0, varies in [{lo:e}, {hi:e}]"
    );
}

#[test]
fn first_newton_residual_is_quadratic_in_the_load_increment() {
    // At a converged, strongly deformed state (half of the 70 kPa ramp),
    // for follower (LU) and dead (Cholesky) pressure, and for the
    // viscoelastic material after one 0.5 s step (history non-zero; the
    // increment δ is also the time step).
    for follower in [true, false] {
        let mut b = block(mooney_rivlin_spec(follower));
        b.solver.settings = SolverSettings {
            line_search: false,
            ..SolverSettings::default()
        };
        b.solver.advance(0.5).expect("ramp to t = 0.5");
        let label = format!(
            "Mooney-Rivlin, {} pressure",
            if follower { "follower" } else { "dead" }
        );
        assert_second_order_in_the_increment(&label, &mut b.solver);
    }
    let spec = BlockSpec {
        visco: Some((0.3, vec![0.2, 2.0, 20.0])),
        pressure: VISCO_PRESSURE,
        ..mooney_rivlin_spec(true)
    };
    let mut b = block(spec);
    b.solver.settings = SolverSettings {
        line_search: false,
        ..SolverSettings::default()
    };
    b.solver.increment(0.5).expect("first viscoelastic step");
    assert_second_order_in_the_increment("viscoelastic, follower pressure", &mut b.solver);
}

/// A 2 × 2 × 2 cube of edge 2 cm (bottom clamped, neo-Hookean, E = 6 kPa)
/// pressed by a rigid "blade" on a three-axis ball joint above it: axial
/// springs (k = 20 N/m, rest length = initial distance) tie the nine top
/// nodes to blade points 5 mm above them, a follower force of 0.3 N on the
/// blade tip turns it about its pivot, and a linear spring ties the tip to
/// the ground. All of it, plus a follower pressure of 200 Pa on one side,
/// enters the global tangent through the interaction slot maps.
fn blade_problem() -> Problem {
    let l = 0.02;
    let mesh = StructuredBlock::boxed([l; 3], [2, 2, 2]).build().unwrap();
    let material = MooneyRivlin::from_young(6e3, 0.45, 0.0, VolumetricKind::Quadratic).unwrap();
    let mut problem = Problem::new(mesh, Arc::new(material));
    let bottom = problem.mesh.node_set("zmin").unwrap().to_vec();
    problem
        .dirichlet
        .push(Dirichlet::fixed(&bottom, &[0, 1, 2]));
    problem.bodies.push(
        RigidBody::new(
            "blade",
            Point::new(-0.5 * l, 0.5 * l, 1.6 * l),
            vec![Vector3::y(), Vector3::x(), Vector3::z()],
        )
        .unwrap(),
    );
    let top = problem.mesh.node_set("zmax").unwrap().to_vec();
    for &n in &top {
        let point = problem.mesh.nodes[n] + Vector3::new(0.0, 0.0, 0.25 * l);
        problem.add(Spring {
            a: Anchor::Node(n),
            b: Anchor::Body { body: 0, point },
            stiffness: 20.0,
            kind: SpringKind::Axial { rest_length: None },
        });
    }
    let tip = Point::new(1.5 * l, 0.6 * l, 1.3 * l);
    problem.add(BodyForce {
        body: 0,
        point: tip,
        force: Vector3::new(0.05, 0.02, -0.3),
        follower: true,
        curve: Curve::ramp(1.0),
    });
    problem.add(Spring {
        a: Anchor::Body {
            body: 0,
            point: tip,
        },
        b: Anchor::Ground(tip),
        stiffness: 5.0,
        kind: SpringKind::Linear,
    });
    problem.surface_loads.push(SurfaceLoad {
        faces: problem.mesh.face_set("xmax").unwrap().to_vec(),
        kind: SurfaceLoadKind::Pressure {
            magnitude: 200.0,
            follower: true,
        },
        curve: Curve::ramp(1.0),
    });
    problem
}

#[test]
fn newton_is_quadratic_with_springs_and_a_rigid_body() {
    let settings = SolverSettings {
        line_search: false,
        ..SolverSettings::default()
    };
    let mut solver = Solver::new(blade_problem(), settings).expect("valid problem");
    let rep = solver.advance(0.5).expect("ramp to t = 0.5");
    let angles = &solver.u[solver.body_offsets()[0]..];
    eprintln!(
        "blade angles at t = 0.5: {angles:?} rad, {} increments",
        rep.increments.len()
    );
    assert!(
        angles.iter().all(|a| a.abs() > 1e-3),
        "the blade should turn about all three axes"
    );
    assert_eq!(
        rep.increments.last().unwrap().factorization,
        Some(Factorization::Lu),
        "follower force and pressure: LU expected"
    );
    assert_second_order_in_the_increment("cube + blade on a ball joint", &mut solver);
}

#[test]
fn increments_that_start_at_equilibrium_converge() {
    // Regression (defect found by this suite): with the energy test relative
    // to |Δu₀ · R₀| of the same increment, an increment that starts at or
    // near equilibrium compared round-off with round-off and never
    // converged. After the ramp the load is constant, so the converged state
    // already solves the next increment and must be accepted in at most
    // one iteration; a tiny load increment (r₀ ≈ 1e-7 of the reference)
    // must converge in a few.
    let mut b = Block::new(BlockSpec::default()).expect("valid block");
    b.solver.advance(1.0).expect("ramp to the full load");
    let rep = b.solver.advance(1.5).expect("holding the load converges");
    eprintln!(
        "hold: {} cuts, {:?}",
        rep.cuts,
        rep.increments
            .iter()
            .map(|i| &i.residuals)
            .collect::<Vec<_>>()
    );
    assert_eq!(
        rep.cuts, 0,
        "holding a converged load must not cut the increment"
    );
    assert!(
        rep.iterations() <= 1,
        "a converged state needs at most one iteration"
    );

    let mut b = Block::new(BlockSpec::default()).expect("valid block");
    b.solver.advance(0.5).expect("ramp to half the load");
    for delta in [1e-7, 1e-8] {
        let rep = b
            .solver
            .increment(b.solver.time + delta)
            .unwrap_or_else(|e| panic!("a load increment of {delta} must converge: {e}"));
        eprintln!("increment {delta:e}: {:?}", rep.residuals);
        assert!(
            rep.iterations <= 3,
            "a tiny increment should converge in ≤ 3 iterations"
        );
    }
}
