//! Scenarios 2 and 3: straight and circular walks, in-process lockstep with MuJoCo.
mod common;

use common::{ClosedLoop, SlipMeter, Stats};
use walking_controller::{ControllerConfig, PathConfig};

fn walk(cfg: &ControllerConfig, seconds: f64) -> (Stats, SlipMeter, ClosedLoop) {
    let mut cl = ClosedLoop::new(cfg);
    let mut stats = Stats::default();
    let mut slip = SlipMeter::default();
    cl.ctrl.set_walk(true);
    let mut was_walking = false;
    cl.run(
        seconds,
        |c, sim, st| {
            slip.update(sim);
            if c.is_walking() {
                was_walking = true;
                c.set_walk(false); // one walk, then stand
            } else if was_walking {
                st.walk_finished = true;
            }
            let tm = c.telemetry();
            if st.ticks % 250 == 0 {
                let m = sim.com();
                eprintln!(
                    "t {:.2} {:?} com [{:.3} {:.3} {:.3}] ref [{:.3} {:.3}] dcm [{:.3} {:.3}] dcm_d [{:.3} {:.3}] zmp_d [{:.3} {:.3}] zmp [{:.3} {:.3}] F [{:.0} {:.0}] {:?}",
                    sim.state().time, c.info().phase, m[0], m[1], m[2], tm.com_desired[0], tm.com_desired[1], tm.dcm_measured[0], tm.dcm_measured[1],
                    tm.dcm_desired[0], tm.dcm_desired[1], tm.zmp_desired[0], tm.zmp_desired[1], tm.zmp_measured[0], tm.zmp_measured[1],
                    sim.state().left_sole.force[2], sim.state().right_sole.force[2], c.wbc().outputs().status
                );
            }
        },
        &mut stats,
    );
    (stats, slip, cl)
}

#[test]
fn scenario2_straight_walk() {
    let mut cfg = ControllerConfig::default();
    cfg.gait.num_steps = 10;
    let speed = cfg.gait.step_length / cfg.gait.step_duration;
    assert!(speed >= 0.15 - 1e-12);
    let dur = cfg.gait.initial_transfer_duration
        + (cfg.gait.num_steps + 1) as f64 * cfg.gait.step_duration
        + cfg.gait.final_transfer_duration
        + 1.0;
    let (stats, slip, cl) = walk(&cfg, dur);
    eprintln!("straight: {stats:?} {slip:?}");
    assert!(
        !stats.fallen,
        "fell at {} s: {}",
        stats.fall_time, stats.fall_reason
    );
    assert!(stats.walk_finished, "walk did not finish");
    assert!(slip.contact_phases.iter().sum::<usize>() >= 10);
    assert!(slip.max_slip < 0.01, "slip {} m", slip.max_slip);
    let x = cl.sim.com()[0];
    assert!(
        x > 0.9 * cfg.gait.step_length * cfg.gait.num_steps as f64,
        "CoM only at x = {x}"
    );
}

#[test]
fn scenario3_circle_walk() {
    let mut cfg = ControllerConfig::default();
    cfg.gait.num_steps = 12;
    cfg.gait.path = PathConfig::Circle {
        radius: 1.0,
        turn_left: true,
    };
    let dur = cfg.gait.initial_transfer_duration
        + (cfg.gait.num_steps + 1) as f64 * cfg.gait.step_duration
        + cfg.gait.final_transfer_duration
        + 1.0;
    let (stats, slip, _cl) = walk(&cfg, dur);
    eprintln!("circle: {stats:?} {slip:?}");
    assert!(
        !stats.fallen,
        "fell at {} s: {}",
        stats.fall_time, stats.fall_reason
    );
    assert!(stats.walk_finished, "walk did not finish");
}
