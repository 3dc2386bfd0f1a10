//! fmi2FreeInstance stops the FMU's LCM threads before it returns (fmpy unloads the library right
//! after). Alone in its test binary so no other test's threads are counted. Port 7772.

mod common;

use common::*;
use fmu_master::Value;

fn threads() -> usize {
    std::fs::read_dir("/proc/self/task")
        .map(|d| d.count())
        .unwrap_or(0)
}

#[test]
fn free_instance_joins_the_lcm_threads() {
    let fmu = open_fmu();
    let _sim = Simulator::start(7772, "th/", &[]);
    let before = threads();
    for round in 0..2 {
        let mut inst = fmu.instantiate("threads").unwrap();
        inst.setup_experiment(0.0, None).unwrap();
        inst.enter_initialization_mode().unwrap();
        for (k, v) in start_values(7772, "th/") {
            inst.set(&k, &v).unwrap();
        }
        inst.set("walk", &Value::Boolean(false)).unwrap();
        inst.exit_initialization_mode().unwrap();
        for k in 0..10 {
            assert_eq!(inst.do_step_status(k as f64 * 0.01, 0.01), fmu_master::OK);
        }
        let during = threads();
        eprintln!("threads: {before} before, {during} while running");
        assert!(
            during > before,
            "expected the LCM receive thread while running"
        );
        drop(inst); // fmi2FreeInstance
        assert_eq!(
            threads(),
            before,
            "round {round}: {during} threads while running"
        );
    }
}
