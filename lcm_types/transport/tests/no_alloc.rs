//! Steady state of a lockstep loop allocates nothing on the Rust side: `publish` (reused
//! encode and channel buffers), dispatch, and `Latest::take_into` (decode in place).
//! Counts every allocation of this test binary (it holds this one test only).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use lcm_transport::Lcm;
use lcm_types::walking::RobotState;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every method forwards its arguments unchanged to the system allocator, so the
// GlobalAlloc contract holds; the counting only touches atomics or thread-locals.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn publish_dispatch_and_take_into_do_not_allocate() {
    let lcm = Lcm::new("memq://").unwrap();
    let latest = lcm.subscribe_latest::<RobotState>("STATE").unwrap();
    let mut msg = common::samples::robot_state();
    let mut received = RobotState::default();
    let tick = |msg: &mut RobotState, received: &mut RobotState| {
        msg.tick += 1;
        lcm.publish("STATE", msg).unwrap();
        assert!(lcm.handle_timeout(Duration::from_millis(100)).unwrap());
        assert_eq!(latest.take_into(received), Some(Ok(())));
        assert_eq!(received.tick, msg.tick);
    };
    for _ in 0..3 {
        tick(&mut msg, &mut received); // warm-up: buffers reach their steady size
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..100 {
        tick(&mut msg, &mut received);
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(
        allocations, 0,
        "{allocations} allocations in 100 steady-state ticks"
    );
    assert_eq!(
        received,
        RobotState {
            tick: msg.tick,
            ..common::samples::robot_state()
        }
    );
}
