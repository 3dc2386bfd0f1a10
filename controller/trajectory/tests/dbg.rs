use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
struct Counting;
static COUNT: AtomicUsize = AtomicUsize::new(0);
static ON: AtomicBool = AtomicBool::new(false);
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.load(Ordering::Relaxed) { COUNT.fetch_add(1, Ordering::Relaxed);
            if COUNT.load(Ordering::Relaxed) < 4 { ON.store(false, Ordering::Relaxed); eprintln!("{}", std::backtrace::Backtrace::force_capture()); ON.store(true, Ordering::Relaxed);} }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) { System.dealloc(p, l) }
}
#[global_allocator]
static A: Counting = Counting;
use nalgebra::Vector2;
use walking_trajectory::*;
#[test]
fn dbg() {
    let mut qp = StepAdaptation::new(StepAdaptationParameters::default(), 0.2324).unwrap();
    let st = Footstep { foot: Foot::Left, p_W: Vector2::new(0.0, 0.075), yaw: 0.0 };
    let nx = Footstep { foot: Foot::Right, p_W: Vector2::new(0.1, -0.075), yaw: 0.0 };
    let pb = AdaptationProblem { xi0_W: Vector2::new(0.04, 0.05), r_zmp_now_W: Vector2::new(0.03, 0.075), r_toe_W: Vector2::new(0.05, 0.075), stance: st, next_nominal: nx, r_next_nominal_W: Vector2::new(0.08, -0.075), gamma_nominal_W: Vector2::new(0.0, 0.1), t_remaining_nominal: 0.4, heel_offset_next_W: Vector2::new(-0.02, 0.0) };
    qp.solve(&pb);
    ON.store(true, Ordering::SeqCst);
    let r = qp.solve(&pb);
    ON.store(false, Ordering::SeqCst);
    println!("{r:?} allocs {}", COUNT.load(Ordering::SeqCst));
}
