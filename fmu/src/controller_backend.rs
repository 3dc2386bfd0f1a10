//! The real co-simulation backend: [`WalkingController`] in lockstep with the `icub-dynamics`
//! simulator node through [`LockstepSession`] (LCM).
//!
//! `initialise`: the FMU parameters become a `ControllerConfig` TOML document (every parameter
//! with a config key, `gait.path` composed from `gait.path`/`gait.circle_radius`/`gait.turn_left`,
//! `urdf` = the FMU's `resources/model.urdf`), parsed and validated by
//! `ControllerConfig::from_toml_str` (its errors name the parameter); then LCM connects and the
//! simulator is reset to the controller's initial posture (≤ `simulator_timeout`). The outputs
//! at the start time are the controller's answer to that first state (computed on the
//! controller that the first `step` resets anyway, so the closed loop is unchanged).
//! `tick`: one `LockstepSession::step` (≤ `simulator_timeout`); a state whose tick goes back
//! means the simulator node reset itself ([`BackendError::SimulatorReset`]).
//!
//! The URDF is always the FMU's `resources/model.urdf`: without a resource location
//! initialisation fails (no fallback to a path of the build machine).

use std::time::Duration;

use walking_controller::{
    ConfigError, ControllerConfig, LockstepSession, NodeError, WalkingController,
};

use crate::backend::{
    BackendError, CoSimulation, ConfigValue, Footstep, Inputs, Outputs, Parameters, PathParameter,
};

/// See the module documentation.
#[derive(Default)]
pub struct ControllerBackend {
    running: Option<Running>,
    outputs: Outputs,
}

struct Running {
    controller: WalkingController,
    session: LockstepSession,
    url: String,
    prefix: String,
    timeout: Duration,
    control_period: f64,
    /// Simulation time of the first state handled [s] (timestep consistency check).
    first_sim_time: Option<f64>,
    /// Tick and simulation time [s] of the last state handled (reset detection).
    last_state: Option<(i64, f64)>,
    ticks: u64,
}

/// Inserts `value` at the dotted `key` of `table`, creating sub-tables.
fn insert(table: &mut toml::Table, key: &str, value: toml::Value) {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().unwrap_or(key);
    let mut t = table;
    for p in parts {
        let entry = t
            .entry(p.to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !entry.is_table() {
            *entry = toml::Value::Table(toml::Table::new());
        }
        match entry {
            toml::Value::Table(sub) => t = sub,
            _ => return,
        }
    }
    t.insert(last.to_owned(), value);
}

/// The controller configuration TOML of `parameters`.
pub fn config_toml(parameters: &Parameters) -> String {
    let mut table = toml::Table::new();
    for (key, value) in &parameters.config {
        let v = match value {
            ConfigValue::Real(x) => toml::Value::Float(*x),
            ConfigValue::Integer(i) => toml::Value::Integer(i64::from(*i)),
            ConfigValue::Boolean(b) => toml::Value::Boolean(*b),
            ConfigValue::String(s) => toml::Value::String(s.clone()),
        };
        insert(&mut table, key, v);
    }
    let mut path = toml::Table::new();
    match parameters.path {
        PathParameter::Straight => {
            path.insert("type".into(), toml::Value::String("straight".into()));
        }
        PathParameter::Circle { radius, turn_left } => {
            path.insert("type".into(), toml::Value::String("circle".into()));
            path.insert("radius".into(), toml::Value::Float(radius));
            path.insert("turn_left".into(), toml::Value::Boolean(turn_left));
        }
    }
    insert(&mut table, "gait.path", toml::Value::Table(path));
    if let Some(urdf) = &parameters.urdf {
        insert(
            &mut table,
            "urdf",
            toml::Value::String(urdf.display().to_string()),
        );
    }
    table.to_string()
}

/// The controller configuration of `parameters` (validated).
pub fn controller_config(parameters: &Parameters) -> Result<ControllerConfig, BackendError> {
    ControllerConfig::from_toml_str(&config_toml(parameters)).map_err(|e| match e {
        // "invalid controller config: gait.step_duration must be > 0 (got -1)": the message names it.
        ConfigError::Invalid(reason) => BackendError::InvalidParameter {
            name: reason.split_whitespace().next().unwrap_or("?").to_owned(),
            reason,
        },
        other => BackendError::Failed(format!("controller configuration: {other}")),
    })
}

/// The value of `key` (dotted path) in `ControllerConfig::default()`'s TOML.
pub fn default_value(key: &str) -> Option<ConfigValue> {
    static DEFAULTS: std::sync::OnceLock<Option<toml::Table>> = std::sync::OnceLock::new();
    let table = DEFAULTS
        .get_or_init(|| {
            ControllerConfig::default()
                .to_toml_string()
                .ok()?
                .parse()
                .ok()
        })
        .as_ref()?;
    let mut parts = key.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    match v {
        toml::Value::Float(x) => Some(ConfigValue::Real(*x)),
        toml::Value::Integer(i) => i32::try_from(*i).ok().map(ConfigValue::Integer),
        toml::Value::Boolean(b) => Some(ConfigValue::Boolean(*b)),
        toml::Value::String(s) => Some(ConfigValue::String(s.clone())),
        _ => None,
    }
}

fn node_error(e: NodeError, prefix: &str) -> BackendError {
    match e {
        NodeError::SimulatorTimeout {
            url,
            channel,
            waited,
        } => BackendError::SimulatorTimeout {
            url,
            channel,
            prefix: prefix.to_owned(),
            waited,
        },
        // The simulator was there and went silent: the same outcome (Discard) as a timeout.
        NodeError::SimulatorStopped { url, waited, .. } => BackendError::SimulatorTimeout {
            url,
            channel: format!("{prefix}ROBOT_STATE"),
            prefix: prefix.to_owned(),
            waited,
        },
        other => BackendError::Failed(other.to_string()),
    }
}

fn footstep(f: &lcm_types::walking::Footstep) -> Footstep {
    Footstep {
        foot: i32::from(f.foot),
        p_W_sole: f.position,
        yaw: f.yaw,
        impact_time: f.impact_time,
    }
}

impl ControllerBackend {
    fn update_outputs(&mut self, sim_time: f64, tick: i64, fallen: bool) {
        let Some(r) = &self.running else { return };
        let t = r.controller.telemetry();
        let o = &mut self.outputs;
        o.time = sim_time;
        o.tick = tick;
        o.xi_W_measured = t.dcm_measured;
        o.xi_W_desired = t.dcm_desired;
        o.p_W_zmp_desired = t.zmp_desired;
        o.p_W_zmp_measured = t.zmp_measured;
        o.p_W_com_measured = t.com_measured;
        o.p_W_com_desired = t.com_desired;
        o.current_footstep = footstep(&t.current_footstep);
        o.next_footstep_nominal = footstep(&t.next_footstep_nominal);
        o.next_footstep_adapted = footstep(&t.next_footstep_adapted);
        o.step_duration_nominal = t.step_duration_nominal;
        o.step_duration_adapted = t.step_duration_adapted;
        o.dcm_offset_adapted = t.dcm_offset_adapted;
        o.adaptation_active = t.adaptation_active;
        o.walking = t.walking;
        o.fallen = fallen;
        o.qp_solve_time = t.qp_solve_time;
        o.fault_count = t.fault_count;
    }
}

impl CoSimulation for ControllerBackend {
    fn initialise(&mut self, parameters: &Parameters) -> Result<(), BackendError> {
        self.shutdown();
        if parameters.urdf.is_none() {
            return Err(BackendError::Failed(
                "no FMU resource location was given at instantiation (fmuResourceLocation / \
                 resourcePath is NULL or empty): the controller needs the FMU's resources/model.urdf"
                    .to_owned(),
            ));
        }
        let config = controller_config(parameters)?;
        let controller = WalkingController::new(&config)
            .map_err(|e| BackendError::Failed(format!("walking controller: {e}")))?;
        if controller.torques().len() != crate::variables::NUM_JOINTS as usize {
            return Err(BackendError::Failed(format!(
                "the controller drives {} joints, the FMU declares num_joints = {}",
                controller.torques().len(),
                crate::variables::NUM_JOINTS
            )));
        }
        let prefix = parameters.lcm_prefix.clone();
        let mut session =
            LockstepSession::connect(&config.lcm).map_err(|e| node_error(e, &prefix))?;
        session
            .reset_simulator(controller.initial_posture(), parameters.simulator_timeout)
            .map_err(|e| node_error(e, &prefix))?;
        let mut controller = controller;
        // Outputs of the first state: the next `step` answers this state again after
        // resetting the controller (LockstepSession resets it after a simulator reset).
        let first = session.pending_state().map(|state| {
            // A rejected state still fills the telemetry (with its fault).
            let _ = controller.tick(state);
            (state.sim_time, state.tick)
        });
        let fallen = session.last_status().is_some_and(|s| s.fallen);
        self.running = Some(Running {
            controller,
            session,
            url: parameters.lcm_url.clone(),
            prefix,
            timeout: parameters.simulator_timeout,
            control_period: parameters.control_period,
            first_sim_time: None,
            last_state: None,
            ticks: 0,
        });
        self.outputs = Outputs {
            time: parameters.start_time,
            ..Outputs::default()
        };
        if let Some((time, tick)) = first {
            self.update_outputs(time, tick, fallen);
        }
        Ok(())
    }

    fn set_inputs(&mut self, inputs: &Inputs) -> Result<(), BackendError> {
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| BackendError::Failed("backend not initialised".to_owned()))?;
        r.controller.set_walk(inputs.walk);
        r.controller.set_adaptation_enabled(
            inputs.adaptation_enable && r.controller.config().adaptation.enabled,
        );
        Ok(())
    }

    fn tick(&mut self) -> Result<(), BackendError> {
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| BackendError::Failed("backend not initialised".to_owned()))?;
        let report = match r.session.step(&mut r.controller, r.timeout) {
            Ok(report) => report,
            // The simulator left the session (it reset itself, or another client sent RESET).
            Err(NodeError::SessionLost { owner, fault, .. }) => {
                let (last_tick, last_time) = r.last_state.unwrap_or((-1, 0.0));
                return Err(BackendError::SimulatorReset {
                    url: r.url.clone(),
                    last_tick,
                    last_time,
                    tick: 0,
                    time: 0.0,
                    reason: format!(
                        ": new session started by '{owner}', its last fault: \"{fault}\""
                    ),
                });
            }
            Err(e) => return Err(node_error(e, &r.prefix)),
        };
        if let Some((last_tick, last_time)) = r.last_state {
            if report.tick < last_tick || report.sim_time < last_time {
                let reason = r
                    .session
                    .last_status()
                    .map(|s| s.fault.trim())
                    .filter(|f| !f.is_empty())
                    .map(|f| format!(": its last fault: \"{f}\""))
                    .unwrap_or_default();
                return Err(BackendError::SimulatorReset {
                    url: r.url.clone(),
                    last_tick,
                    last_time,
                    tick: report.tick,
                    time: report.sim_time,
                    reason,
                });
            }
        }
        r.last_state = Some((report.tick, report.sim_time));
        let first = *r.first_sim_time.get_or_insert(report.sim_time);
        // Lockstep: state k+1 is one simulator timestep after state k; the FMU counts time in
        // control periods, so both must agree.
        let expected = r.ticks as f64 * r.control_period;
        if (report.sim_time - first - expected).abs() > 0.5 * r.control_period {
            return Err(BackendError::Failed(format!(
                "simulation time {} s after {} ticks of control_period {} s: the simulator node on {} steps by \
                 another timestep; set control_period to the simulator's timestep",
                report.sim_time - first,
                r.ticks,
                r.control_period,
                r.url
            )));
        }
        r.ticks += 1;
        let (time, tick, fallen) = (report.sim_time, report.tick, report.fallen);
        self.update_outputs(time, tick, fallen);
        Ok(())
    }

    fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    fn shutdown(&mut self) {
        // Dropping the session destroys its liblcm instance (lcm_destroy joins liblcm's threads).
        self.running = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instance::Instance;
    use crate::model_description::guid;
    use crate::variables::Kind;
    use std::sync::Arc;

    fn default_parameters() -> Parameters {
        let inst = Instance::new(
            &crate::fmi2::FMI2,
            "t",
            guid(),
            guid(),
            None,
            false,
            Box::new(|_, _, _| {}),
            Arc::new(crate::default_backend),
        )
        .map_err(|(_, e)| e)
        .unwrap();
        inst.parameters().unwrap()
    }

    fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
        let mut parts = key.split('.');
        let mut v = table.get(parts.next()?)?;
        for p in parts {
            v = v.as_table()?.get(p)?;
        }
        Some(v)
    }

    /// Every config key of the table exists in the controller's configuration, with the
    /// parameter's type, and the FMU's start value is the controller's default.
    #[test]
    fn config_keys_exist_and_starts_are_the_controller_defaults() {
        let defaults: toml::Table = ControllerConfig::default()
            .to_toml_string()
            .unwrap()
            .parse()
            .unwrap();
        for v in crate::variables::variables() {
            let (key, start) = match v.kind {
                Kind::RealParameter {
                    start,
                    config_key: Some(k),
                    ..
                } => (k, toml::Value::Float(start)),
                Kind::IntegerParameter {
                    start,
                    config_key: Some(k),
                    ..
                } => (k, toml::Value::Integer(start.into())),
                Kind::BooleanParameter {
                    start,
                    config_key: Some(k),
                } => (k, toml::Value::Boolean(start)),
                Kind::StringParameter {
                    start,
                    config_key: Some(k),
                    ..
                } => (k, toml::Value::String(start.into())),
                _ => continue,
            };
            let d = lookup(&defaults, key)
                .unwrap_or_else(|| panic!("`{key}` is not a ControllerConfig key"));
            let same = match (d, &start) {
                (toml::Value::Float(a), toml::Value::Float(b)) => a == b,
                (toml::Value::Integer(a), toml::Value::Float(b)) => *a as f64 == *b,
                (a, b) => a == b,
            };
            assert!(
                same,
                "{}: FMU start {start} != controller default {d}",
                v.name
            );
        }
        let path = lookup(&defaults, "gait.path")
            .and_then(|p| p.get("type"))
            .and_then(|t| t.as_str());
        assert_eq!(path, Some("straight"));
    }

    #[test]
    fn parameters_make_a_valid_controller_config() {
        let mut p = default_parameters();
        p.path = PathParameter::Circle {
            radius: 1.25,
            turn_left: false,
        };
        p.urdf = Some("/tmp/x/model.urdf".into());
        let c = ControllerConfig::from_toml_str(&config_toml(&p)).unwrap();
        assert_eq!(
            c.gait.path,
            walking_controller::PathConfig::Circle {
                radius: 1.25,
                turn_left: false
            }
        );
        assert_eq!(c.urdf, Some("/tmp/x/model.urdf".into()));
        assert_eq!(c.lcm.url, p.lcm_url);
        assert_eq!(
            c,
            ControllerConfig {
                gait: c.gait.clone(),
                urdf: c.urdf.clone(),
                ..ControllerConfig::default()
            }
        );
    }

    #[test]
    fn no_resource_location_is_a_clear_error() {
        let mut backend = ControllerBackend::default();
        let err = backend.initialise(&default_parameters()).unwrap_err();
        assert!(
            err.to_string().contains("no FMU resource location")
                && err.to_string().contains("model.urdf"),
            "{err}"
        );
    }

    #[test]
    fn the_controllers_own_validation_names_the_parameter() {
        let mut p = default_parameters();
        for (k, v) in p.config.iter_mut() {
            if *k == "gait.step_length" {
                *v = ConfigValue::Real(0.5); // > 0.16 m: rejected by ControllerConfig::validate
            }
        }
        match controller_config(&p) {
            Err(BackendError::InvalidParameter { name, reason }) => {
                assert!(reason.contains("gait.step_length"), "{name}: {reason}");
            }
            other => panic!("{other:?}"),
        }
    }
}
