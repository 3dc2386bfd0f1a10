//! The per-tick `advance` allocates nothing of its own (footstep/DCM/CoM/swing re-plan included).
//! clarabel 0.11 itself allocates a few small blocks inside every `solve()` (its internal timers
//! drop and recreate nested HashMaps; no feature turns them off): single-support ticks, where the
//! QP is solved, are allowed that (at most `CLARABEL_SOLVE_ALLOCS`), every other tick none.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;
use nalgebra::Vector2;
use walking_trajectory::dcm::{DcmPlan, Schedule};
use walking_trajectory::{
    plan_footsteps, Foot, Footstep, GaitPhase, PathShape, SwingTrajectory, TurnDirection,
    WalkingPlanner, WalkingPlannerParameters,
};
use walking_trajectory::{Advanceable, PlannerInput};

const CLARABEL_SOLVE_ALLOCS: usize = 8;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

struct Counting;
fn count() {
    // try_with: thread-locals may be gone during thread teardown
    let _ = ON.try_with(|on| {
        if on.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}
// SAFETY: every method forwards its arguments unchanged to the system allocator, so the
// GlobalAlloc contract holds; the counting only touches atomics or thread-locals.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    ON.with(|o| o.set(true));
    f();
    ON.with(|o| o.set(false));
    COUNT.with(|c| c.get())
}

/// Walks with a lateral push; returns (ticks with adaptation active, max allocations in a
/// single-support tick). Panics on any allocation outside single support.
fn walk(enabled: bool) -> (usize, usize) {
    let params = WalkingPlannerParameters::default();
    let mut p = WalkingPlanner::initialise(params).unwrap();
    p.set_adaptation_enabled(enabled);
    p.start_walking(
        0.0,
        &initial_state(),
        &PathShape::Circular {
            radius: 1.0,
            direction: TurnDirection::Left,
        },
    )
    .unwrap();
    let mut sim = lipm_for(&p);
    let t_push = params.initial_transfer_duration + 2.0 * params.step_duration + 0.2;
    let t_end = p.dcm_plan().segments.last().unwrap().t0 + 1.0;
    let dt = 1e-3;
    let mut t = 0.0;
    let (mut active, mut worst) = (0, 0);
    while t < t_end {
        let n = allocations(|| {
            p.set_input(PlannerInput {
                time: t,
                p_W_dcm: sim.xi,
            });
            p.advance().unwrap();
        });
        let out = *p.output();
        active += out.adaptation_active as usize;
        if matches!(out.phase, GaitPhase::SingleSupport { .. }) {
            worst = worst.max(n);
        } else {
            assert_eq!(
                n, 0,
                "t = {t}: allocation outside single support ({:?})",
                out.phase
            );
        }
        sim.step(&out, dt);
        if (t - t_push).abs() < 0.5 * dt {
            sim.xi += Vector2::new(0.0, -0.04);
        }
        t += dt;
    }
    (active, worst)
}

#[test]
fn advance_without_qp_does_not_allocate() {
    let (active, worst) = walk(false);
    assert_eq!(active, 0);
    assert_eq!(
        worst, 0,
        "allocations in a single-support tick without the QP"
    );
}

#[test]
fn advance_while_adapting_allocates_only_inside_clarabel() {
    let (active, worst) = walk(true);
    assert!(active > 50, "the adaptation ran: {active}");
    assert!(
        worst <= CLARABEL_SOLVE_ALLOCS,
        "{worst} allocations in a single-support tick"
    );
}

#[test]
fn replanning_does_not_allocate() {
    let params = WalkingPlannerParameters::default();
    let fp = params.footsteps;
    let l = Footstep {
        foot: Foot::Left,
        p_W: Vector2::new(0.0, 0.075),
        yaw: 0.0,
    };
    let r = Footstep {
        foot: Foot::Right,
        p_W: Vector2::new(0.0, -0.075),
        yaw: 0.0,
    };
    let contacts = plan_footsteps(&fp, &PathShape::Straight, &l, &r).unwrap();
    let mut sched = Schedule::nominal(contacts, &params.zmp, 0.0, 1.0, 0.72, 0.58, 1.0);
    let mut plan = DcmPlan::new(params.b(), params.zmp, &sched, Vector2::zeros()).unwrap();
    let mut swing = SwingTrajectory::new(
        params.swing,
        &sched.contacts[1],
        &sched.contacts[3],
        2.3,
        3.0,
        0.0,
    );
    let copy = sched.clone();
    let n = allocations(|| {
        sched.ss_duration[2] = 0.6;
        sched.ss_t0[2] = 2.4;
        plan.rebuild_from(&sched, 2).unwrap();
        plan.propagate_com(DcmPlan::ss_index(2), Vector2::new(0.1, 0.0));
        let mut moved = sched.contacts[3];
        moved.p_W.y -= 0.03;
        swing.replan(2.5, &moved, 2.95);
        sched.copy_from(&copy);
        std::hint::black_box(plan.evaluate(2.6));
    });
    assert_eq!(n, 0);
}
