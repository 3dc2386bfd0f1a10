//! The LCM session against the dynamics node in REAL-TIME mode (port 7704), alone in its test
//! binary so that the other node tests do not starve it.
use std::time::{Duration, Instant};

use icub_dynamics::node::{Node, NodeConfig};
use lcm_transport::udpm_url;
use walking_controller::{ControllerConfig, LcmConfig, LockstepSession, WalkingController};

#[test]
fn session_follows_a_realtime_simulator() {
    let port = 7704;
    let h = std::thread::spawn(move || {
        let cfg = NodeConfig {
            url: udpm_url(port),
            mode: icub_dynamics::node::Mode::Realtime,
            ..NodeConfig::default()
        };
        let mut node = Node::new(cfg).unwrap();
        node.run().unwrap();
    });
    std::thread::sleep(Duration::from_millis(300));
    let lcm = LcmConfig {
        url: udpm_url(port),
        prefix: String::new(),
        ..LcmConfig::default()
    };
    let mut ctrl = WalkingController::new(&ControllerConfig::default()).unwrap();
    let mut session = LockstepSession::connect(&lcm).unwrap();
    session
        .reset_simulator(ctrl.initial_posture(), Duration::from_secs(5))
        .unwrap();
    let mut answered = 0;
    let mut last = -1;
    let mut fallen = false;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(700) {
        let r = session.step(&mut ctrl, Duration::from_secs(1)).unwrap();
        assert!(r.tick > last, "newest states only: {} after {last}", r.tick);
        last = r.tick;
        answered += r.answered as usize;
        fallen |= r.fallen;
    }
    // Balance is not asserted here: in real time a starved controller (2 loaded cores) answers
    // late and the simulator holds old torques; the closed-loop behaviour is tested in lockstep.
    eprintln!("real time: answered {answered} states, last tick {last}, fallen {fallen}");
    assert!(
        answered > 100 && last > 300,
        "answered {answered}, last tick {last}"
    );
    session.shutdown_simulator().unwrap();
    h.join().unwrap();
}
