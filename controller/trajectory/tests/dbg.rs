use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
struct Counting;
static COUNT: AtomicUsize = AtomicUsize::new(0);
static ON: AtomicBool = AtomicBool::new(false);
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.load(Ordering::Relaxed) { COUNT.fetch_add(1, Ordering::Relaxed);
            if COUNT.load(Ordering::Relaxed) < 6 { ON.store(false, Ordering::Relaxed); eprintln!("{}", std::backtrace::Backtrace::force_capture()); ON.store(true, Ordering::Relaxed);} }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) { System.dealloc(p, l) }
}
#[global_allocator]
static A: Counting = Counting;
use nalgebra::Vector2;
use walking_trajectory::*;
mod common;
#[test]
fn dbg() {
    let mut p = WalkingPlanner::initialise(WalkingPlannerParameters::default()).unwrap();
    p.start_walking(0.0, &common::initial_state(), &PathShape::Straight).unwrap();
    let mut t = 0.0;
    while t < 1.0005 {
        let xi = p.dcm_plan().evaluate(t).p_dcm;
        p.set_input(t, xi);
        if t > 0.9995 { ON.store(true, Ordering::SeqCst); }
        p.advance().unwrap();
        t += 1e-3;
    }
    ON.store(false, Ordering::SeqCst);
    println!("allocs {}", COUNT.load(Ordering::SeqCst));
}
