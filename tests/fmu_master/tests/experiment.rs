//! The straight-walk push experiment through the real FMU binary (walking controller + simulator
//! node over LCM): the Rust master and fmpy get the same outputs. Ports 7760-7769.

mod common;

use common::*;
use fmu_master::{simulate, Experiment, Value};

fn experiment(port: u16, prefix: &str, stop: f64, outputs: &[&str]) -> Experiment {
    Experiment {
        stop_time: stop,
        step_size: 0.01,
        start_values: start_values(port, prefix),
        outputs: outputs.iter().map(|s| s.to_string()).collect(),
    }
}

/// Short version (2 s: standing, first step, a push in the first step) run by `make test`.
#[test]
fn push_experiment_rust_master_matches_fmpy() {
    let fmu = open_fmu();
    let (rust, py) = {
        let _sim = Simulator::start(7760, "rm/", &["--push", &push(1.3)]);
        let rust = simulate(&fmu, &experiment(7760, "rm/", 2.0, &OUTPUTS)).unwrap();
        let _sim = Simulator::start(7761, "py/", &["--push", &push(1.3)]);
        (rust, fmpy_simulate(7761, "py/", 2.0, 0.01, &OUTPUTS))
    };
    assert_eq!(rust.terminated_at, None);
    assert_eq!(rust.rows.len(), 201);
    assert_same(&rust, &py, 1e-12);
    // The run did walk and the push moved the DCM: the measured DCM y leaves the plan by more
    // than 1 mm after the push (t = 1.3 .. 1.4 s).
    let walking = rust.column("walking").unwrap();
    assert_eq!(walking.last(), Some(&1.0));
    let (ym, yd) = (
        rust.column("dcm.measured.y").unwrap(),
        rust.column("dcm.desired.y").unwrap(),
    );
    let max_err = ym
        .iter()
        .zip(&yd)
        .skip(140)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(max_err > 1e-3, "push not visible in the DCM: {max_err}");
    assert_eq!(rust.column("fallen").unwrap().last(), Some(&0.0));
}

/// The whole straight walk (12 steps, push at 3 s) to the end, both masters. About 2 x 50 s:
/// `cargo test --release -p fmu_master --test experiment -- --ignored`.
#[test]
#[ignore = "long (about 100 s): the full walk with fmpy and with the Rust master"]
fn full_straight_walk_push_experiment_runs_to_the_end() {
    let fmu = open_fmu();
    let stop = 13.0;
    let _a = Simulator::start(7762, "fa/", &["--push", &push(3.0)]);
    let rust = simulate(&fmu, &experiment(7762, "fa/", stop, &OUTPUTS)).unwrap();
    let _b = Simulator::start(7763, "fb/", &["--push", &push(3.0)]);
    let py = fmpy_simulate(7763, "fb/", stop, 0.01, &OUTPUTS);
    assert_eq!(rust.terminated_at, None, "ran to the stop time");
    assert_eq!(rust.rows.len(), 1301);
    assert_same(&rust, &py, 1e-12);
    let fallen = rust.column("fallen").unwrap();
    eprintln!(
        "fallen at the end: {:?}; adaptation active in {} samples",
        fallen.last(),
        rust.column("adaptation_active")
            .unwrap()
            .iter()
            .filter(|&&a| a > 0.5)
            .count()
    );
}

/// Two instances in one process, on different LCM ports, stepped alternately: each gets what it
/// gets alone; different parameters give different outputs.
#[test]
fn two_instances_in_one_process_run_independently() {
    let fmu = open_fmu();
    let outputs = [
        "tick",
        "dcm.measured.y",
        "com.measured.y",
        "footstep.next_nominal.y",
    ];
    let stop = 1.2;
    let n = (stop / 0.01_f64).round() as usize;
    let _sa = Simulator::start(7764, "ia/", &[]);
    let _sb = Simulator::start(7765, "ib/", &[]);
    let mut a = fmu.instantiate("a").unwrap();
    let mut b = fmu.instantiate("b").unwrap();
    for (inst, port, prefix, width) in [(&mut a, 7764, "ia/", 0.15), (&mut b, 7765, "ib/", 0.13)] {
        inst.setup_experiment(0.0, Some(stop)).unwrap();
        inst.enter_initialization_mode().unwrap();
        for (k, v) in start_values(port, prefix) {
            inst.set(&k, &v).unwrap();
        }
        inst.set("gait.step_width", &Value::Real(width)).unwrap();
        inst.exit_initialization_mode().unwrap();
    }
    let mut rows_a = Vec::new();
    let mut rows_b = Vec::new();
    for k in 0..n {
        let t = k as f64 * 0.01;
        for (inst, rows) in [(&mut a, &mut rows_a), (&mut b, &mut rows_b)] {
            assert_eq!(
                inst.do_step_status(t, (k + 1) as f64 * 0.01 - t),
                fmu_master::OK,
                "{}",
                inst.last_log()
            );
            let row: Vec<f64> = outputs.iter().map(|o| inst.get_f64(o).unwrap()).collect();
            rows.push(row);
        }
    }
    a.terminate().unwrap();
    b.terminate().unwrap();
    drop((a, b));
    // Alone, on the same port as `a`.
    let alone = simulate(
        &fmu,
        &Experiment {
            stop_time: stop,
            step_size: 0.01,
            start_values: start_values(7764, "ia/"),
            outputs: outputs.iter().map(|s| s.to_string()).collect(),
        },
    )
    .unwrap();
    let alone_rows: Vec<Vec<f64>> = alone.rows[1..].iter().map(|r| r[1..].to_vec()).collect();
    assert_eq!(rows_a, alone_rows, "instance a disturbed by instance b");
    let differs = rows_a
        .iter()
        .zip(&rows_b)
        .any(|(x, y)| (x[3] - y[3]).abs() > 0.005);
    assert!(
        differs,
        "b's step width (0.13 m vs 0.15 m) shows in its next footstep"
    );
}
