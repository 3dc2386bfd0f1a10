//! The LCM node path: LockstepSession and the `walking-controller` binary against the dynamics
//! node (run in a thread of this test) over udpm loopback. Ports 7700-7749 belong to this crate:
//! 7700 session, 7701 binary, 7702 binary timeout, 7703 session timeout (7704: tests/node_realtime.rs).
use std::process::Command;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use icub_dynamics::node::{Node, NodeConfig};
use lcm_transport::udpm_url;
use walking_controller::{
    ControllerConfig, LcmConfig, LockstepSession, NodeError, WalkingController,
};

fn start_sim(port: u16) -> JoinHandle<()> {
    let h = std::thread::spawn(move || {
        let cfg = NodeConfig {
            url: udpm_url(port),
            ..NodeConfig::default()
        };
        let mut node = Node::new(cfg).unwrap();
        node.run().unwrap();
    });
    std::thread::sleep(Duration::from_millis(300));
    h
}

#[test]
fn lockstep_session_stands_one_second() {
    let port = 7700;
    let sim = start_sim(port);
    let lcm = LcmConfig {
        url: udpm_url(port),
        prefix: String::new(),
        ..LcmConfig::default()
    };
    let mut ctrl = WalkingController::new(&ControllerConfig {
        lcm: lcm.clone(),
        ..ControllerConfig::default()
    })
    .unwrap();
    let mut session = LockstepSession::connect(&lcm).unwrap();
    session
        .reset_simulator(ctrl.initial_posture(), Duration::from_secs(5))
        .unwrap();
    let t0 = Instant::now();
    let mut last = -1;
    for k in 0..1000 {
        let r = session.step(&mut ctrl, Duration::from_secs(2)).unwrap();
        assert_eq!(r.tick, k, "lockstep ticks in order");
        assert!(r.accepted && r.answered, "{r:?}");
        assert!(!r.fallen);
        last = r.tick;
    }
    let wall = t0.elapsed().as_secs_f64();
    eprintln!("1000 lockstep ticks over udpm in {wall:.2} s");
    assert_eq!(last, 999);
    assert_eq!(ctrl.telemetry().tick, 999);
    let status = session.last_status().expect("SIM_STATUS received");
    assert!(!status.fallen);
    assert_eq!(status.rejected_commands, 0);
    assert_eq!(status.wrong_tick_commands, 0);
    let com = ctrl.com_measured();
    assert!(
        (com.z - ctrl.lip_height()).abs() < 0.01,
        "CoM height {}",
        com.z
    );
    session.shutdown_simulator().unwrap();
    sim.join().unwrap();
}

#[test]
fn binary_runs_against_the_simulator() {
    let port = 7701;
    let sim = start_sim(port);
    let out = Command::new(env!("CARGO_BIN_EXE_walking-controller"))
        .args([
            "--url",
            &udpm_url(port),
            "--duration",
            "0.5",
            "--shutdown-sim",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert!(out.status.success(), "{err}");
    assert!(err.contains("ticks"), "{err}");
    sim.join().unwrap();
}

#[test]
fn binary_reports_a_missing_simulator() {
    let url = udpm_url(7702);
    let out = Command::new(env!("CARGO_BIN_EXE_walking-controller"))
        .args(["--url", &url, "--timeout", "0.3", "--duration", "0.1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(&url) && err.contains("icub-dynamics"), "{err}");
}

#[test]
fn session_timeout_names_url_and_channel() {
    let lcm = LcmConfig {
        url: udpm_url(7703),
        prefix: "nobody/".into(),
        ..LcmConfig::default()
    };
    let mut ctrl = WalkingController::new(&ControllerConfig::default()).unwrap();
    let mut session = LockstepSession::connect(&lcm).unwrap();
    let t0 = Instant::now();
    let e = session
        .step(&mut ctrl, Duration::from_millis(200))
        .unwrap_err();
    assert!(t0.elapsed() < Duration::from_secs(2));
    assert!(matches!(e, NodeError::SimulatorTimeout { .. }));
    let m = e.to_string();
    assert!(
        m.contains("nobody/ROBOT_STATE") && m.contains(&lcm.url),
        "{m}"
    );
}
