//! Scenario 1: stand 10 s, in-process lockstep with the MuJoCo simulator.
mod common;

use common::{ClosedLoop, Stats};
use walking_controller::ControllerConfig;

#[test]
fn scenario1_stand_10s() {
    let cfg = ControllerConfig::default();
    let mut cl = ClosedLoop::new(&cfg);
    let mut stats = Stats::default();
    let t0 = std::time::Instant::now();
    let mut com_ref = None;
    cl.run(
        10.0,
        |c, sim, st| {
            let tm = c.telemetry();
            let r = nalgebra::Vector3::from(tm.com_desired);
            let m = nalgebra::Vector3::from(sim.com());
            let e = (m - r).norm();
            if st.ticks % 1000 == 0 {
                eprintln!(
                    "t {:.2} com {:?} ref {:?} err {:.4} zmp {:?} dcm {:?} tau_max {:.1}",
                    sim.state().time,
                    m,
                    r,
                    e,
                    tm.zmp_measured,
                    tm.dcm_measured,
                    c.torques().iter().fold(0.0f64, |a, b| a.max(b.abs()))
                );
            }
            com_ref.get_or_insert(r);
            st.max_com_err = st.max_com_err.max(e);
        },
        &mut stats,
    );
    let wall = t0.elapsed().as_secs_f64();
    eprintln!(
        "stand: {stats:?}, wall {wall:.2} s, real-time factor {:.2}",
        10.0 / wall
    );
    assert!(!stats.fallen, "fell: {}", stats.fall_reason);
    assert_eq!(stats.fallbacks, 0);
    assert!(
        stats.max_com_err < 0.01,
        "CoM error {} m",
        stats.max_com_err
    );
}
