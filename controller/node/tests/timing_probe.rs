mod common;
use common::{ClosedLoop, Stats};
#[test]
#[ignore]
fn timing_probe() {
    let cfg = walking_controller::ControllerConfig::default();
    let mut cl = ClosedLoop::new(&cfg);
    let mut stats = Stats::default();
    let mut tick = vec![]; let mut qp = vec![]; let mut sv = vec![];
    let t0 = std::time::Instant::now();
    cl.run(2.0, |c, _s, _st| { tick.push(c.info().tick_time); qp.push(c.telemetry().qp_solve_time); sv.push(c.wbc().outputs().solver_time); }, &mut stats);
    let wall = t0.elapsed().as_secs_f64();
    for v in [&mut tick, &mut qp, &mut sv] { v.sort_by(|a,b| a.partial_cmp(b).unwrap()); }
    eprintln!("tick median {:.3} ms, qp {:.3} ms, clarabel {:.3} ms, iters {}, wall per tick {:.3} ms", tick[tick.len()/2]*1e3, qp[qp.len()/2]*1e3, sv[sv.len()/2]*1e3, cl.ctrl.wbc().outputs().solver_iterations, wall/2.0);
}
