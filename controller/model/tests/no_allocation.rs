//! The control-loop functions allocate nothing after `Data::new` (counting global allocator;
//! this file is its own test binary with a single test, so no other thread allocates meanwhile).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use icub_model::state::{nu_from_lcm, q_from_lcm};
use icub_model::*;
use nalgebra::{DMatrix, DVector};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every method forwards its arguments unchanged to the system allocator, so the
// GlobalAlloc contract holds; the counting only touches atomics or thread-locals.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn one_controller_tick_does_not_allocate() {
    let model = Model::icub_walking(None).unwrap();
    let mut data = Data::new(&model);
    let mut rng = common::Rng::new(5);
    let q0 = common::random_q(&model, &mut rng);
    let v0 = common::random_v(&model, &mut rng);
    let mut q = DVector::zeros(model.nq());
    let mut v = DVector::zeros(model.nv());
    let mut jl = DMatrix::zeros(6, model.nv());
    let mut jr = DMatrix::zeros(6, model.nv());
    let l = model.frame_id("l_sole").unwrap();
    let r = model.frame_id("r_sole").unwrap();
    let lwa = ReferenceFrame::LocalWorldAligned;
    let wxyz = [q0[6], q0[3], q0[4], q0[5]];
    let (p_dot, omega) = state::base_world_velocity(&model, &q0, &v0).unwrap();
    let mut bad = q0.clone();
    bad[9] = f64::NAN;

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..10 {
        q_from_lcm(
            &model,
            &[q0[0], q0[1], q0[2]],
            &wxyz,
            &q0.as_slice()[7..],
            &mut q,
        )
        .unwrap();
        nu_from_lcm(
            &model,
            &wxyz,
            p_dot.as_slice(),
            omega.as_slice(),
            &v0.as_slice()[6..],
            &mut v,
        )
        .unwrap();
        compute_all_terms(&model, &mut data, &q, &v).unwrap();
        com(&model, &mut data).unwrap();
        com_velocity(&model, &mut data).unwrap();
        frame_jacobian(&model, &data, l, lwa, &mut jl).unwrap();
        frame_jacobian(&model, &data, r, lwa, &mut jr).unwrap();
        frame_jdot_v(&model, &data, l, lwa).unwrap();
        frame_jdot_v(&model, &data, r, lwa).unwrap();
        frame_velocity(&model, &data, l, lwa).unwrap();
        frame_pose(&model, &data, l).unwrap();
        update_frame_placements(&model, &mut data).unwrap();
        assert!(forward_kinematics(&model, &mut data, &bad, &v).is_err());
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "allocations during the control loop");
}
