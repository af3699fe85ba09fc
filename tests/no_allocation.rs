//! What the nonlinear solver allocates, counted with a global allocator
//! (per thread, so that tests running in parallel do not count each other).
//!
//! Proven here, on one assembly thread (`SolverSettings::threads = 1`; the
//! threaded element loop spawns scoped threads, which allocate), for the
//! tongue block under a dead pressure with penalty contact of its top nodes
//! against a plane, solved with the quasi-Newton preset (BFGS updates, line
//! search), after a warm-up increment:
//!
//! * **A Newton iteration allocates nothing** on the Cholesky path: assembly
//!   into the fixed pattern, contact, numeric factorisation, BFGS direction,
//!   line search and solve reuse buffers made when the solver was built.
//!   Shown by counting the allocations of whole increments
//!   ([`Solver::increment`]) that take different numbers of iterations: each
//!   makes exactly one allocation, whatever its iteration count.
//! * **An increment allocates exactly one block**: its
//!   `IncrementReport::residuals` vector (capacity `max_iterations + 1`).
//! * [`Solver::advance`] allocates that one block per increment, plus the
//!   growth of its `StepReport::increments` vector (amortised doubling).
//! * On the LU path (a follower pressure: an unsymmetric tangent), faer's
//!   supernodal numeric LU makes a few small allocations of its own per
//!   factorisation (52 for this 1080-equation system when written); the
//!   assembly and the solve make none. Pinned: the count of the work of one
//!   iteration is small and the same every time.

use laryngoscopy::engine::block::{Block, BlockSpec};
use laryngoscopy::engine::contact::PlaneContact;
use laryngoscopy::engine::material::{MooneyRivlin, VolumetricKind};
use laryngoscopy::engine::mesh::{Point, StructuredBlock};
use laryngoscopy::engine::problem::{Curve, Dirichlet, Problem, SurfaceLoad, SurfaceLoadKind};
use laryngoscopy::engine::solver::{Solver, SolverSettings};
use nalgebra::Vector3;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

struct Counting;

thread_local! {
    // Per thread, so that tests running in parallel do not count each other.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the thread-local may be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Height of the block and the gap between its top and the plane.
const HEIGHT: f64 = 0.06;
const GAP: f64 = 2e-4;

/// The tongue block (7 × 8 × 5 hex8, Mooney-Rivlin, bottom fixed, 10 kPa dead
/// pressure on top ramped over 1 s) with every top node in penalty contact
/// with a plane 0.2 mm below the top face, solved by the quasi-Newton preset.
fn block_with_contact() -> Solver {
    let mesh = StructuredBlock::boxed([0.065, 0.060, HEIGHT], [7, 8, 5])
        .build()
        .unwrap();
    let material = MooneyRivlin::from_young(4.5e5, 0.49, 0.0, VolumetricKind::Quadratic).unwrap();
    let mut problem = Problem::new(mesh, Arc::new(material));
    let bottom = problem.mesh.node_set("zmin").unwrap().to_vec();
    let top = problem.mesh.node_set("zmax").unwrap().to_vec();
    problem
        .dirichlet
        .push(Dirichlet::fixed(&bottom, &[0, 1, 2]));
    problem.surface_loads.push(SurfaceLoad {
        faces: problem.mesh.face_set("zmax").unwrap().to_vec(),
        kind: SurfaceLoadKind::Pressure {
            magnitude: 1e4,
            follower: false,
        },
        curve: Curve::ramp(1.0),
    });
    for n in top {
        problem.add(PlaneContact {
            node: n,
            point: Point::new(0.0, 0.0, HEIGHT - GAP),
            normal: Vector3::z(),
            penalty: 2e5,
        });
    }
    let settings = SolverSettings {
        threads: 1,
        ..SolverSettings::quasi_newton()
    };
    Solver::new(problem, settings).unwrap()
}

/// Lowest top-node z displacement.
fn lowest_top(solver: &Solver) -> f64 {
    let top = solver.problem.mesh.node_set("zmax").unwrap();
    top.iter()
        .map(|&n| solver.displacement(n).z)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_newton_iteration_with_contact_and_bfgs_allocates_nothing() {
    let mut solver = block_with_contact();
    solver.increment(0.05).unwrap(); // warm-up
                                     // (iterations, allocations) of each increment
    let mut seen = Vec::with_capacity(64);
    let mut in_contact = 0;
    let times: Vec<f64> = (2..=20).map(|k| 0.05 * k as f64).collect();
    for &t in &times {
        let before = allocations();
        let rep = solver.increment(t).unwrap();
        let n = allocations() - before;
        seen.push((rep.iterations, n));
        in_contact += usize::from(-lowest_top(&solver) > GAP);
    }
    eprintln!("(iterations, allocations) per increment: {seen:?}, {in_contact} in contact");
    assert!(
        in_contact >= 5,
        "increments that end with the contact active are compared: {in_contact}"
    );
    let mut iterations: Vec<usize> = seen.iter().map(|s| s.0).collect();
    iterations.sort_unstable();
    iterations.dedup();
    assert!(
        iterations.len() >= 2 && iterations.iter().any(|&k| k >= 2),
        "increments of different iteration counts are compared: {seen:?}"
    );
    assert!(
        seen.iter().all(|&(_, n)| n == 1),
        "exactly one allocation (the residual history) per increment, whatever its \
         iteration count: {seen:?}"
    );
}

#[test]
fn advance_allocates_one_block_per_increment_and_its_report() {
    let mut solver = block_with_contact();
    solver.advance(0.1).unwrap(); // warm-up
    let before = allocations();
    let rep = solver.advance(0.2).unwrap();
    let n = allocations() - before;
    assert_eq!(rep.increments.len(), 1, "{rep:?}");
    assert!(rep.iterations() >= 2, "{rep:?}");
    // one residual history, one `increments` vector
    assert_eq!(n, 2, "allocations of a one-increment advance");
}

fn allocations_of_iterations(follower: bool, n: usize) -> Vec<usize> {
    let spec = BlockSpec {
        follower,
        ..BlockSpec::default()
    };
    let mut block = Block::new(spec).unwrap();
    block.solver.advance(0.3).unwrap();
    let mut x = vec![0.0; block.solver.n_equations()];
    let mut iteration = |solver: &mut Solver| {
        solver.assemble_tangent().unwrap();
        solver.factorize_tangent().unwrap();
        x.copy_from_slice(solver.assembler().residual());
        solver.solve_tangent(&mut x).unwrap();
    };
    iteration(&mut block.solver); // first use may size workspaces
    (0..n)
        .map(|_| {
            let before = allocations();
            iteration(&mut block.solver);
            allocations() - before
        })
        .collect()
}

#[test]
fn the_work_of_an_iteration_allocates_nothing_on_the_cholesky_path() {
    assert_eq!(allocations_of_iterations(false, 3), vec![0, 0, 0]);
}

/// faer's supernodal numeric LU makes a few small allocations of its own per
/// factorisation; our assembly and solve make none. Pin that the count is
/// small and constant, so nothing of ours accumulates per iteration.
#[test]
fn the_work_of_an_iteration_on_the_lu_path_allocates_only_a_constant_few_inside_faer() {
    let counts = allocations_of_iterations(true, 3);
    assert!(
        counts.iter().all(|&c| c == counts[0]),
        "constant per iteration: {counts:?}"
    );
    assert!(
        counts[0] <= 100,
        "only faer's own few allocations: {counts:?}"
    );
}
