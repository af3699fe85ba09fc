//! The Newton loop allocates nothing: assembly into the fixed pattern, the
//! numeric factorisation into preallocated storage and the solve all reuse
//! buffers made when the solver was built (counted with a global allocator).

use laryngoscopy::engine::block::{Block, BlockSpec};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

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

fn allocations_of_iterations(follower: bool, n: usize) -> Vec<usize> {
    let spec = BlockSpec {
        follower,
        ..BlockSpec::default()
    };
    let mut block = Block::new(spec).unwrap();
    block.solver.advance(0.3).unwrap();
    block.solver.time_iteration().unwrap(); // first use may size workspaces
    (0..n)
        .map(|_| {
            let before = allocations();
            block.solver.time_iteration().unwrap();
            allocations() - before
        })
        .collect()
}

#[test]
fn a_newton_iteration_allocates_nothing_on_the_cholesky_path() {
    assert_eq!(allocations_of_iterations(false, 3), vec![0, 0, 0]);
}

/// faer's supernodal numeric LU makes a few small allocations of its own per
/// factorisation (52 for this 1080-equation system when written); our
/// assembly and solve make none. Pin that the count is small and constant,
/// so nothing of ours accumulates per iteration.
#[test]
fn a_newton_iteration_on_the_lu_path_allocates_only_a_constant_few_inside_faer() {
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
