//! The per-tick `advance` (QP solve and re-plan included) allocates nothing of its own.
//! clarabel 0.11 itself allocates one small block per `solve()` (its internal timers recreate a
//! nested HashMap; there is no feature to turn them off), so single-support ticks are allowed
//! at most that one allocation and every other tick none.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use common::*;
use nalgebra::Vector2;
use walking_trajectory::{PathShape, TurnDirection, WalkingPlanner, WalkingPlannerParameters};

struct Counting;
static COUNT: AtomicUsize = AtomicUsize::new(0);
static ON: AtomicBool = AtomicBool::new(false);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn advance_does_not_allocate_even_while_adapting() {
    let params = WalkingPlannerParameters::default();
    let mut p = WalkingPlanner::initialise(params).unwrap();
    p.start_walking(0.0, &initial_state(), &PathShape::Circular { radius: 1.0, direction: TurnDirection::Left }).unwrap();
    let b = params.b();
    let mut sim = Lipm { xi: p.output().p_W_dcm, b, k: 1.1 };
    let t_push = params.initial_transfer_duration + 2.0 * params.step_duration + 0.2;
    let t_end = p.dcm_plan().segments.last().unwrap().t0 + 1.0;
    let dt = 1e-3;
    let mut t = 0.0;
    let mut active_ticks = 0;
    let mut ss_ticks = 0;
    ON.store(true, Ordering::SeqCst);
    while t < t_end {
        let before = COUNT.load(Ordering::SeqCst);
        p.set_input(t, sim.xi);
        p.advance().unwrap();
        let out = *p.output();
        let n = COUNT.load(Ordering::SeqCst) - before;
        if matches!(out.phase, walking_trajectory::GaitPhase::SingleSupport { .. }) {
            ss_ticks += 1;
            assert!(n <= 1, "t = {t}: {n} allocations in a single-support tick");
        } else {
            assert_eq!(n, 0, "t = {t}: allocation outside single support ({:?})", out.phase);
        }
        active_ticks += out.adaptation_active as usize;
        sim.step(&out, dt);
        if (t - t_push).abs() < 0.5 * dt {
            sim.xi += Vector2::new(0.0, -0.04);
        }
        t += dt;
    }
    ON.store(false, Ordering::SeqCst);
    assert!(active_ticks > 50, "the adaptation ran: {active_ticks}");
    let total = COUNT.load(Ordering::SeqCst);
    assert!(total <= ss_ticks, "{total} allocations for {ss_ticks} QP ticks");
}
