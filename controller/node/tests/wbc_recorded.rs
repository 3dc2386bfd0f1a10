//! Whole-body QPs recorded in closed-loop walks with pushes (straight and circle, with and without
//! adaptation, 50 and 90 N), replayed against the current code.
//! `WBC_RECORD=PATH cargo test --release -p walking_controller --test wbc_recorded record -- --ignored`
//! writes the inputs and torques of every 5th tick; `WBC_RECORD=PATH … replay -- --ignored` solves
//! them again and reports the largest torque difference.
mod common;

use common::wbc_record::{push_record, read_f64, write_f64, Reader};
use common::{state_msg, ClosedLoop};
use walking_control::{WbcInputs, WbcStatus, WholeBodyQp};
use walking_controller::{ControllerConfig, PathConfig};

fn record_path() -> std::path::PathBuf {
    std::env::var_os("WBC_RECORD")
        .map(Into::into)
        .unwrap_or_else(|| "../../target/wbc-recorded/reference.bin".into())
}

/// Runs one pushed walk, calling `each` after every controller tick.
pub fn pushed_walk(
    circle: bool,
    adaptation: bool,
    force: f64,
    mut each: impl FnMut(&ClosedLoop, usize),
) {
    let mut cfg = ControllerConfig::default();
    cfg.gait.num_steps = 8;
    if circle {
        cfg.gait.path = PathConfig::Circle {
            radius: 1.0,
            turn_left: true,
        };
    }
    let mut cl = ClosedLoop::new(&cfg);
    cl.ctrl.set_adaptation_enabled(adaptation);
    cl.ctrl.set_walk(true);
    let g = &cfg.gait;
    let t_push = g.initial_transfer_duration + 3.0 * g.step_duration + 0.05;
    let t_end = g.initial_transfer_duration
        + (g.num_steps as f64 + 1.0) * g.step_duration
        + g.final_transfer_duration
        + 1.0;
    let dt = cl.sim.timestep();
    let mut pushed = false;
    for k in 0..(t_end / dt).round() as usize {
        state_msg(cl.sim.state(), &mut cl.msg);
        cl.ctrl.tick(&cl.msg).unwrap();
        if cl.ctrl.is_walking() {
            cl.ctrl.set_walk(false);
        }
        each(&cl, k);
        let time = cl.sim.state().time;
        if !pushed && time >= t_push {
            pushed = true;
            let yaw = cl.ctrl.telemetry().current_footstep.yaw;
            cl.push([-force * yaw.sin(), force * yaw.cos(), 0.0], time, 0.1);
        }
        cl.sim.step(cl.ctrl.torques()).unwrap();
        if cl.sim.fall_status().fallen {
            return;
        }
    }
}

const SCENARIOS: [(bool, bool, f64); 5] = [
    (false, true, 50.0),
    (false, false, 50.0),
    (true, true, 50.0),
    (false, true, 90.0),
    (true, false, 70.0),
];

#[test]
#[ignore]
fn record() {
    let mut data = Vec::new();
    let mut count = 0;
    for (circle, adaptation, force) in SCENARIOS {
        pushed_walk(circle, adaptation, force, |cl, k| {
            if k % 5 == 0 {
                let w = cl.ctrl.wbc();
                push_record(&mut data, w.inputs(), w.outputs());
                count += 1;
            }
        });
    }
    write_f64(&record_path(), &data);
    eprintln!("recorded {count} QPs into {}", record_path().display());
}

#[test]
#[ignore]
fn replay() {
    let data = read_f64(&record_path());
    let params = ClosedLoop::new(&ControllerConfig::default())
        .ctrl
        .wbc()
        .parameters()
        .clone();
    let n = params.num_joints();
    let mut reader = Reader::new(&data);
    let mut inputs = WbcInputs::zeros(n);
    let (mut count, mut worst, mut fallbacks) = (0, 0.0_f64, 0);
    while let Some((status, tau)) = reader.next_into(&mut inputs) {
        // a fresh QP per record: no fallback history (the QP itself keeps no state between ticks)
        let mut qp = WholeBodyQp::initialise(params.clone()).unwrap();
        qp.inputs_mut().clone_from(&inputs);
        qp.advance().unwrap();
        let solved = qp.outputs().status == WbcStatus::Solved;
        assert_eq!(solved, status == 1.0, "record {count}: status differs");
        if solved {
            worst = worst.max((&qp.outputs().joint_torques - &tau).amax());
        } else {
            fallbacks += 1;
        }
        count += 1;
    }
    eprintln!(
        "replayed {count} QPs ({fallbacks} fallbacks): largest torque difference {worst:.3e} N·m"
    );
    assert!(worst < 1e-9, "largest torque difference {worst:e} N·m");
}
