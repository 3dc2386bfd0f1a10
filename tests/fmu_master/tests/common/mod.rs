//! Shared helpers of the master's integration tests: the FMU, the simulator node, fmpy runs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use fmu_master::{Table, Value};

pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `$WALKING_FMU` or target/fmu/WalkingController.fmu (built by `make fmu`).
pub fn fmu_path() -> PathBuf {
    let p = std::env::var_os("WALKING_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target/fmu/WalkingController.fmu"));
    assert!(
        p.is_file(),
        "{} is missing: build it with `make fmu`",
        p.display()
    );
    p
}

/// Opens [`fmu_path`].
pub fn open_fmu() -> fmu_master::Fmu {
    // SAFETY: this workspace's own FMU (built by `make fmu`), a conforming FMI 2.0 FMU.
    unsafe { fmu_master::Fmu::open(&fmu_path()) }.expect("the FMU opens")
}

pub fn url(port: u16) -> String {
    format!("udpm://239.255.76.67:{port}?ttl=0")
}

/// A simulator node (`icub-dynamics`, lockstep) started by the test; killed on drop.
pub struct Simulator {
    child: Child,
}

impl Simulator {
    pub fn start(port: u16, prefix: &str, extra: &[&str]) -> Self {
        let bin = workspace().join("target/release/icub-dynamics");
        assert!(
            bin.is_file(),
            "{} is missing: cargo build --release -p icub_dynamics",
            bin.display()
        );
        let mut child = Command::new(bin)
            .args(["--url", &url(port), "--prefix", prefix])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn icub-dynamics");
        // Ready once it prints its banner ("icub-dynamics: 23 joints, ..."); then drain stderr.
        let stderr = child.stderr.take().expect("stderr");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            use std::io::BufRead;
            let mut tx = Some(tx);
            for line in std::io::BufReader::new(stderr)
                .lines()
                .map_while(Result::ok)
            {
                if line.contains("joints") {
                    if let Some(tx) = tx.take() {
                        let _ = tx.send(());
                    }
                }
            }
        });
        assert!(
            rx.recv_timeout(Duration::from_secs(60)).is_ok(),
            "icub-dynamics on port {port} did not start"
        );
        Simulator { child }
    }
}

impl Drop for Simulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The paper's push: 50 N lateral (+y) on the pelvis for 0.1 s from `start` [s].
pub fn push(start: f64) -> String {
    format!("root_link:0,50,0:0,0,0:{start}:0.1")
}

pub fn start_values(port: u16, prefix: &str) -> Vec<(String, Value)> {
    vec![
        ("lcm.url".into(), Value::String(url(port))),
        ("lcm.prefix".into(), Value::String(prefix.into())),
        ("simulator_timeout".into(), Value::Real(5.0)),
        // external: these tests start their own node (the bundled one: fmu/tests/test_bundled.py)
        ("simulator.launch".into(), Value::Integer(1)),
    ]
}

/// Outputs compared between the masters (qp_solve_time is wall-clock and differs run to run).
pub const OUTPUTS: [&str; 24] = [
    "sim_time",
    "tick",
    "dcm.measured.x",
    "dcm.measured.y",
    "dcm.desired.x",
    "dcm.desired.y",
    "zmp.desired.x",
    "zmp.desired.y",
    "zmp.measured.y",
    "com.measured.x",
    "com.measured.y",
    "com.measured.z",
    "footstep.current.foot",
    "footstep.current.x",
    "footstep.current.y",
    "footstep.next_nominal.x",
    "footstep.next_nominal.y",
    "footstep.next_adapted.x",
    "footstep.next_adapted.y",
    "footstep.next_adapted.impact_time",
    "step_duration.adapted",
    "adaptation_active",
    "walking",
    "fallen",
];

/// Runs the FMU with fmpy (the project's venv) and reads its CSV.
pub fn fmpy_simulate(port: u16, prefix: &str, stop: f64, step: f64, outputs: &[&str]) -> Table {
    let csv = std::env::temp_dir().join(format!("fmpy_{}_{port}.csv", std::process::id()));
    let py = workspace().join(".venv/bin/python");
    let out = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/fmpy_run.py"))
        .arg(fmu_path())
        .args([
            "--stop",
            &stop.to_string(),
            "--step",
            &step.to_string(),
            "--outputs",
            &outputs.join(","),
        ])
        .arg("--csv")
        .arg(&csv)
        .args([
            "--set",
            &format!("lcm.url={}", url(port)),
            "--set",
            &format!("lcm.prefix={prefix}"),
        ])
        .args(["--set", "simulator_timeout=5"])
        .output()
        .expect("run fmpy");
    assert!(
        out.status.success(),
        "fmpy failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("fmpy csv");
    let _ = std::fs::remove_file(&csv);
    let mut lines = text.lines();
    let columns: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    Table {
        columns,
        rows,
        terminated_at: None,
        log: Vec::new(),
    }
}

/// Asserts two recorded tables agree (same columns and times; values within `tol`).
pub fn assert_same(a: &Table, b: &Table, tol: f64) {
    assert_eq!(a.columns, b.columns);
    assert_eq!(a.rows.len(), b.rows.len(), "row counts differ");
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        for ((c, x), y) in a.columns.iter().zip(ra).zip(rb) {
            assert!((x - y).abs() <= tol, "t = {}: {c}: {x} vs {y}", ra[0]);
        }
    }
}

pub fn wait_a_little() {
    std::thread::sleep(Duration::from_millis(50));
}
