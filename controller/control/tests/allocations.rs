//! Counts heap allocations made by one `WholeBodyQp::advance` (after the first tick).

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::Ordering;

use walking_control::{Advanceable, WbcSolver, WbcStatus, WholeBodyQp};

struct Counting;
static ARMED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

thread_local! {
    /// Allocations made by this thread: the test harness's own threads (output capture,
    /// timers) never count.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCS.with(Cell::get)
}

fn count_one() {
    // `try_with`: no count during thread teardown.
    let _ = ALLOCS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: every method forwards its arguments unchanged to the system allocator, so the
// GlobalAlloc contract holds; the counting only touches atomics or thread-locals.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count_one();
        if ARMED.swap(false, Ordering::Relaxed) {
            eprintln!(
                "ALLOC {} bytes at\n{}",
                l.size(),
                std::backtrace::Backtrace::force_capture()
            );
        }
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, s: usize) -> *mut u8 {
        count_one();
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.realloc(p, l, s) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn advance_allocation_count() {
    let pb = support::problem(1, 23, [true, true]);
    let mut params = pb.params.clone();
    params.solver = WbcSolver::Clarabel;
    let mut qp = WholeBodyQp::initialise(params).unwrap();
    qp.input_mut().clone_from(&pb.inputs);
    qp.advance().unwrap();
    let before = allocations();
    if std::env::var_os("TRACE_ALLOC").is_some() {
        ARMED.store(true, Ordering::Relaxed);
    }
    for _ in 0..10 {
        qp.advance().unwrap();
    }
    let n = allocations() - before;
    assert_eq!(qp.output().status, WbcStatus::Solved);
    println!("allocations per advance: {}", n as f64 / 10.0);
    // clarabel 0.11 re-creates its timer map in every solve (one allocation); nothing else allocates.
    assert!(n <= 10, "{n} allocations in 10 ticks");
    // The active-set solver (default) allocates nothing.
    let mut qp = WholeBodyQp::initialise(pb.params).unwrap();
    qp.input_mut().clone_from(&pb.inputs);
    qp.advance().unwrap();
    let before = allocations();
    for _ in 0..10 {
        qp.advance().unwrap();
    }
    assert_eq!(qp.output().status, WbcStatus::Solved);
    let n = allocations() - before;
    assert_eq!(n, 0, "{n} allocations in 10 active-set ticks");
}
