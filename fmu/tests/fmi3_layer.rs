//! FMI 3.0 C ABI over the shared state machine, with a TEST DOUBLE backend (ticks counted, a
//! scripted simulator timeout). The real backend runs in fmu/tests/test_fmu.py (fmpy, FMI 3).

use std::ffi::CString;
use std::ptr::{null, null_mut};
use std::sync::Arc;
use std::time::Duration;

use walking_controller_fmu::backend::{
    BackendError, BackendFactory, CoSimulation, Inputs, Outputs, Parameters,
};
use walking_controller_fmu::fmi3::*;
use walking_controller_fmu::model_description::{instantiation_token, FMI3_TIME_VR};
use walking_controller_fmu::variables::value_reference;

/// TEST DOUBLE: counts ticks; tick number `timeout_at` times out.
struct Counter {
    outputs: Outputs,
    timeout_at: Option<i64>,
}

impl CoSimulation for Counter {
    fn initialise(&mut self, _p: &Parameters) -> Result<(), BackendError> {
        Ok(())
    }
    fn set_inputs(&mut self, _i: &Inputs) -> Result<(), BackendError> {
        Ok(())
    }
    fn tick(&mut self) -> Result<(), BackendError> {
        if Some(self.outputs.tick) == self.timeout_at {
            return Err(BackendError::SimulatorTimeout {
                url: "udpm://239.255.76.67:7795?ttl=0".into(),
                channel: "ROBOT_STATE".into(),
                prefix: String::new(),
                waited: Duration::from_millis(1),
            });
        }
        self.outputs.tick += 1;
        Ok(())
    }
    fn outputs(&self) -> &Outputs {
        &self.outputs
    }
    fn shutdown(&mut self) {}
}

fn factory(timeout_at: Option<i64>) -> BackendFactory {
    Arc::new(move || {
        Box::new(Counter {
            outputs: Outputs::default(),
            timeout_at,
        }) as Box<dyn CoSimulation>
    })
}

fn instantiate(timeout_at: Option<i64>, token: &str) -> fmi3Instance {
    let name = CString::new("i3").unwrap();
    let token = CString::new(token).unwrap();
    unsafe {
        instantiate_co_simulation_with(
            factory(timeout_at),
            name.as_ptr(),
            token.as_ptr(),
            null(),
            0,
            0,
            null_mut(),
            None,
        )
    }
}

fn vr(name: &str) -> u32 {
    value_reference(name).unwrap()
}

fn init(c: fmi3Instance) {
    unsafe {
        let period = 0.01;
        assert_eq!(fmi3SetFloat64(c, &vr("control_period"), 1, &period, 1), 0);
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0), 0);
        assert_eq!(fmi3ExitInitializationMode(c), 0);
    }
}

fn step(c: fmi3Instance, t: f64, h: f64) -> (i32, bool, f64) {
    let (mut ev, mut term, mut early, mut last) = (9u8, 9u8, 9u8, -1.0);
    let s = unsafe { fmi3DoStep(c, t, h, 1, &mut ev, &mut term, &mut early, &mut last) };
    assert_eq!((ev, early), (0, 0));
    (s, term != 0, last)
}

#[test]
fn co_simulation_steps_and_typed_access() {
    assert!(instantiate(None, "{wrong}").is_null());
    let c = instantiate(None, instantiation_token());
    assert!(!c.is_null());
    unsafe {
        let mut x = 0.0;
        assert_eq!(
            fmi3GetFloat64(c, &FMI3_TIME_VR, 1, &mut x, 1),
            3,
            "time before initialisation"
        );
        init(c);
        assert_eq!(step(c, 0.0, 0.05), (0, false, 0.05));
        let mut tick = 0i32;
        assert_eq!(fmi3GetInt32(c, &vr("tick"), 1, &mut tick, 1), 0);
        assert_eq!(tick, 5);
        assert_eq!(fmi3GetFloat64(c, &FMI3_TIME_VR, 1, &mut x, 1), 0);
        assert_eq!(x, 0.05);
        let mut path = 0i64;
        assert_eq!(
            fmi3GetInt64(c, &vr("gait.path"), 1, &mut path, 1),
            0,
            "enumerations are Int64"
        );
        assert_eq!(path, 1);
        assert_eq!(
            fmi3GetInt32(c, &vr("gait.path"), 1, &mut tick, 1),
            3,
            "not Int32"
        );
        let mut b = 7u8;
        assert_eq!(fmi3GetBoolean(c, &vr("walk"), 1, &mut b, 1), 0);
        assert_eq!(b, 1);
        assert_eq!(fmi3SetInt32(c, &vr("num_joints"), 1, &3, 1), 3, "constant");
        assert_eq!(
            fmi3SetFloat64(c, &FMI3_TIME_VR, 1, &1.0, 1),
            3,
            "independent variable"
        );
        assert_eq!(
            fmi3GetFloat64(c, &vr("sim_time"), 1, &mut x, 2),
            3,
            "nValues mismatch"
        );
        assert_eq!(fmi3EnterEventMode(c), 3);
        assert_eq!(fmi3GetFMUState(c, null_mut()), 3);
        assert_eq!(fmi3Terminate(c), 0);
        fmi3FreeInstance(c);
    }
}

#[test]
fn simulator_timeout_requests_termination() {
    let c = instantiate(Some(3), instantiation_token());
    init(c);
    let (s, terminate, last) = step(c, 0.0, 0.1);
    assert_eq!(s, 0);
    assert!(terminate);
    assert!((last - 0.03).abs() < 1e-12, "{last}");
    unsafe {
        assert_eq!(fmi3Terminate(c), 0);
        fmi3FreeInstance(c);
    }
}
