//! Scenarios 2 and 3: straight and circular walks, in-process lockstep with MuJoCo.
mod common;

use common::{ClosedLoop, SlipMeter, Stats};
use walking_controller::{ControllerConfig, PathType};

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
    cfg.gait.path = PathType::Circle;
    cfg.gait.circle_radius = 1.0;
    cfg.gait.turn_left = true;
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

/// At the longest step (0.16 m, 0.2 m/s) the path ends and, `walk` still true, the
/// walk starts again from the measured feet. Before the reachability tolerance the planner
/// refused that path on every tick ("forward step length = 0.1601 violates limit 0.1600") and
/// the CoM sagged; now every tick succeeds, nothing faults and the robot walks on upright.
#[test]
fn longest_steps_to_the_end_of_the_path_and_on() {
    let mut cfg = ControllerConfig::default();
    cfg.gait.step_length = walking_parameters::gait::STEP_LENGTH
        .range
        .declared_max()
        .unwrap();
    cfg.gait.num_steps = 4;
    let speed = cfg.gait.step_length / cfg.gait.step_duration;
    assert!((speed - 0.2).abs() < 1e-12, "{speed}");
    let path_end = cfg.gait.initial_transfer_duration
        + (cfg.gait.num_steps + 1) as f64 * cfg.gait.step_duration
        + cfg.gait.final_transfer_duration;
    let mut cl = ClosedLoop::new(&cfg);
    cl.ctrl.set_walk(true);
    let mut stats = Stats::default();
    let mut walks = 0;
    let mut was_walking = false;
    let mut faults = Vec::new();
    let mut min_com_z = f64::INFINITY;
    cl.run(
        path_end + 2.0,
        |c, sim, st| {
            if c.is_walking() && !was_walking {
                walks += 1;
            }
            was_walking = c.is_walking();
            let tm = c.telemetry();
            if !tm.fault.is_empty() && faults.len() < 5 {
                faults.push(format!("t {:.3}: {}", sim.state().time, tm.fault));
            }
            if st.ticks > 500 {
                min_com_z = min_com_z.min(sim.com()[2]);
            }
        },
        &mut stats,
    );
    assert!(
        !stats.fallen,
        "fell at {} s: {}",
        stats.fall_time, stats.fall_reason
    );
    assert!(faults.is_empty(), "{faults:?}");
    assert_eq!(
        walks, 2,
        "the walk did not start again at the end of the path"
    );
    assert_eq!(cl.ctrl.telemetry().fault_count, 0);
    let z0 = cfg.posture.com_height;
    assert!(
        min_com_z > z0 - 0.03,
        "CoM sagged to {min_com_z} m (nominal {z0} m)"
    );
}
