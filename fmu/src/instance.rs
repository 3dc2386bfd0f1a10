//! One FMU instance: the FMI 2.0 Co-Simulation state machine, the variable values, time
//! bookkeeping and logging, over a [`CoSimulation`] backend. Safe Rust; the C ABI is in
//! [`crate::fmi2`].
//!
//! States (FMI 2.0 section 4.2.4): Instantiated → (SetupExperiment) → InitializationMode →
//! StepComplete ⇄ DoStep; DoStep failing on a simulator timeout → StepFailed (fmi2Discard,
//! terminated); Terminate → Terminated; any fmi2Error → Error; Reset → Instantiated.

use std::ffi::{CStr, CString};
use std::path::PathBuf;
use std::time::Duration;

use crate::backend::{
    BackendError, BackendFactory, CoSimulation, ConfigValue, Inputs, Parameters, PathParameter,
};
use crate::model_description::{base_type_name, guid, LOG_CATEGORIES};
use crate::variables::{
    self, names, BaseType, Causality, Check, Kind, ValueReference, Variability, Variable,
    PATH_CIRCLE, VARIABLES,
};

/// `fmi2Status`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

/// `fmi2StatusKind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatusKind {
    DoStepStatus,
    PendingStatus,
    LastSuccessfulTime,
    Terminated,
}

impl StatusKind {
    pub fn from_raw(raw: i32) -> Option<Self> {
        match raw {
            0 => Some(Self::DoStepStatus),
            1 => Some(Self::PendingStatus),
            2 => Some(Self::LastSuccessfulTime),
            3 => Some(Self::Terminated),
            _ => None,
        }
    }
}

/// FMI 2.0 Co-Simulation states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

/// Receives the instance's log messages: (status, category, message).
pub type LogSink = Box<dyn FnMut(Status, &str, &str) + Send>;

/// A stored variable value (parameters and inputs).
#[derive(Clone, Debug)]
enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(CString),
    /// Outputs and constants: read from the backend's outputs or the table.
    None,
}

fn start_value(v: &Variable) -> Value {
    match v.kind {
        Kind::RealParameter { start, .. } => Value::Real(start),
        Kind::IntegerParameter { start, .. } | Kind::EnumParameter { start, .. } => {
            Value::Integer(start)
        }
        Kind::BooleanParameter { start, .. } | Kind::BooleanInput { start } => {
            Value::Boolean(start)
        }
        // Start strings are literals without NUL.
        Kind::StringParameter { start, .. } => {
            Value::String(CString::new(start).unwrap_or_default())
        }
        _ => Value::None,
    }
}

/// Applies a real parameter's rule ([`Check::check_real`]); Err is the reason.
pub fn check_real(value: f64, check: Check) -> Result<(), String> {
    check.check_real(value)
}

/// Applies an integer parameter's rule ([`Check::check_integer`]); Err is the reason.
pub fn check_integer(value: i32, check: Check) -> Result<(), String> {
    check.check_integer(value)
}

/// Converts an FMU resource location (`file:///abs/path` or `file:/abs/path`, percent-encoded)
/// to a local path.
pub fn resource_path(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file://")
        .map(|r| r.strip_prefix("localhost").unwrap_or(r))
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("resource location `{uri}` is not a file: URI"))?;
    if !rest.starts_with('/') {
        return Err(format!("resource location `{uri}` has no absolute path"));
    }
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok());
            let byte = hex.and_then(|h| u8::from_str_radix(h, 16).ok());
            let byte = byte.ok_or_else(|| {
                format!("resource location `{uri}`: bad percent escape at byte {i}")
            })?;
            out.push(byte);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let s = String::from_utf8(out)
        .map_err(|_| format!("resource location `{uri}` is not UTF-8 once decoded"))?;
    Ok(PathBuf::from(s))
}

/// One FMU instance.
pub struct Instance {
    name: String,
    state: State,
    values: Vec<Value>,
    backend: Box<dyn CoSimulation>,
    factory: BackendFactory,
    resources: Option<PathBuf>,
    log: LogSink,
    /// Debug logging on, and which declared categories (same order as LOG_CATEGORIES).
    logging_on: bool,
    categories: [bool; LOG_CATEGORIES.len()],
    start_time: f64,
    stop_time: Option<f64>,
    /// Communication time reached by the last successful DoStep [s].
    time: f64,
    /// Control period [s] fixed at initialisation.
    control_period: f64,
    /// Ticks done since initialisation.
    ticks: u64,
    last_do_step: Status,
    terminated: bool,
    /// Backing store of the strings returned by GetString (valid until the next call).
    returned_strings: Vec<CString>,
}

impl Instance {
    /// `fmi2Instantiate` for Co-Simulation. `resource_location` is the importer's
    /// `fmuResourceLocation` (may be absent: the backend then locates the URDF itself).
    pub fn new(
        name: &str,
        fmu_guid: &str,
        resource_location: Option<&str>,
        logging_on: bool,
        log: LogSink,
        factory: BackendFactory,
    ) -> Result<Self, (LogSink, String)> {
        let resources = match resource_location {
            None | Some("") => None,
            Some(uri) => match resource_path(uri) {
                Ok(p) => Some(p),
                Err(e) => return Err((log, format!("fmi2Instantiate: {e}"))),
            },
        };
        Self::create(name, fmu_guid, guid(), resources, logging_on, log, factory)
    }

    /// Instantiation common to FMI 2 and 3: checks the importer's `token` against `expected`
    /// (GUID / instantiationToken of the matching model description).
    pub fn create(
        name: &str,
        token: &str,
        expected: &str,
        resources: Option<PathBuf>,
        logging_on: bool,
        log: LogSink,
        factory: BackendFactory,
    ) -> Result<Self, (LogSink, String)> {
        if name.is_empty() {
            return Err((log, "fmi2Instantiate: instanceName is empty".to_owned()));
        }
        if token != expected {
            return Err((
                log,
                format!("fmi2Instantiate: GUID `{token}` does not match this binary's modelDescription GUID `{expected}`"),
            ));
        }
        let warning = resources
            .is_none()
            .then(|| "no resource location given: the controller locates the URDF itself ($ICUB_URDF or the venv)".to_owned());
        let mut inst = Self {
            name: name.to_owned(),
            state: State::Instantiated,
            values: variables::variables().iter().map(start_value).collect(),
            backend: factory(),
            factory,
            resources,
            log,
            logging_on,
            categories: [true; LOG_CATEGORIES.len()],
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            control_period: 0.0,
            ticks: 0,
            last_do_step: Status::Ok,
            terminated: false,
            returned_strings: Vec::new(),
        };
        if let Some(w) = warning {
            inst.log_message(Status::Warning, "logStatusWarning", &w);
        }
        inst.log_event(&format!(
            "instantiated `{name}`, resources {:?}",
            inst.resources
        ));
        Ok(inst)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn state(&self) -> State {
        self.state
    }

    /// Current communication time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    fn log_message(&mut self, status: Status, category: &str, message: &str) {
        let always = matches!(status, Status::Error | Status::Fatal | Status::Discard);
        let enabled = LOG_CATEGORIES
            .iter()
            .position(|(c, _)| *c == category)
            .map(|i| self.categories[i])
            .unwrap_or(true);
        if always || (self.logging_on && enabled) {
            (self.log)(status, category, message);
        }
    }

    fn log_event(&mut self, message: &str) {
        self.log_message(Status::Ok, "logEvents", message);
    }

    /// Logs `message` and returns fmi2Error; the instance enters the Error state when `fatal_to_instance`.
    fn error(&mut self, message: String, fatal_to_instance: bool) -> Status {
        if fatal_to_instance {
            self.state = State::Error;
        }
        self.log_message(Status::Error, "logStatusError", &message);
        Status::Error
    }

    /// Rejects a call out of order (the state is kept: the call had no effect).
    fn require(&mut self, function: &str, allowed: &[State]) -> Result<(), Status> {
        if allowed.contains(&self.state) {
            Ok(())
        } else {
            Err(self.error(
                format!(
                    "{function} is not allowed in state {:?} (allowed: {allowed:?})",
                    self.state
                ),
                false,
            ))
        }
    }

    /// Marks the instance as broken after a panic caught at the C boundary.
    pub fn on_panic(&mut self, function: &str, what: &str) -> Status {
        self.error(
            format!("{function}: internal error (panic caught): {what}"),
            true,
        )
    }

    /// Logs an unsupported call's reason; returns fmi2Error.
    pub fn unsupported(&mut self, function: &str, reason: &str) -> Status {
        self.error(format!("{function} is not supported: {reason}"), false)
    }

    /// Reports a call made with a bad argument (no effect).
    pub fn bad_argument(&mut self, function: &str, reason: &str) -> Status {
        self.error(format!("{function}: {reason}"), false)
    }

    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Status {
        if let Err(s) = self.require(
            "fmi2SetDebugLogging",
            &[
                State::Instantiated,
                State::InitializationMode,
                State::StepComplete,
                State::StepFailed,
                State::Terminated,
                State::Error,
            ],
        ) {
            return s;
        }
        let mut indices = Vec::with_capacity(categories.len());
        for c in categories {
            match LOG_CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => indices.push(i),
                None => {
                    let known: Vec<&str> = LOG_CATEGORIES.iter().map(|c| c.0).collect();
                    return self.error(
                        format!(
                            "fmi2SetDebugLogging: unknown log category `{c}` (known: {known:?})"
                        ),
                        false,
                    );
                }
            }
        }
        if categories.is_empty() {
            self.categories = [logging_on; LOG_CATEGORIES.len()];
        } else {
            for i in indices {
                self.categories[i] = logging_on;
            }
        }
        self.logging_on = self.categories.iter().any(|&c| c);
        Status::Ok
    }

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Status {
        if let Err(s) = self.require("fmi2SetupExperiment", &[State::Instantiated]) {
            return s;
        }
        if !start_time.is_finite() {
            return self.bad_argument(
                "fmi2SetupExperiment",
                &format!("startTime {start_time} is not finite"),
            );
        }
        if let Some(t) = stop_time {
            if !(t.is_finite() && t >= start_time) {
                return self.bad_argument(
                    "fmi2SetupExperiment",
                    &format!("stopTime {t} is not a finite time >= startTime {start_time}"),
                );
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.require("fmi2EnterInitializationMode", &[State::Instantiated]) {
            return s;
        }
        self.state = State::InitializationMode;
        Status::Ok
    }

    fn value_by_name(&self, name: &str) -> Option<&Value> {
        variables::value_reference(name).and_then(|vr| self.values.get(vr as usize))
    }

    fn real_named(&self, name: &str) -> f64 {
        match self.value_by_name(name) {
            Some(Value::Real(x)) => *x,
            _ => f64::NAN,
        }
    }

    fn integer_named(&self, name: &str) -> i32 {
        match self.value_by_name(name) {
            Some(Value::Integer(x)) => *x,
            _ => 0,
        }
    }

    fn boolean_named(&self, name: &str) -> bool {
        matches!(self.value_by_name(name), Some(Value::Boolean(true)))
    }

    fn string_named(&self, name: &str) -> String {
        match self.value_by_name(name) {
            Some(Value::String(s)) => s.to_string_lossy().into_owned(),
            _ => String::new(),
        }
    }

    /// Checks every parameter against its rule and builds the backend's parameters.
    /// Err names every bad parameter.
    pub fn parameters(&self) -> Result<Parameters, String> {
        let mut config = Vec::new();
        let mut errors = Vec::new();
        for (v, value) in variables::variables().iter().zip(&self.values) {
            let mut bad =
                |reason: String| errors.push(format!("invalid parameter `{}`: {reason}", v.name));
            match (v.kind, value) {
                (
                    Kind::RealParameter {
                        check, config_key, ..
                    },
                    Value::Real(x),
                ) => match check_real(*x, check) {
                    Err(e) => bad(e),
                    Ok(()) => {
                        if let Some(key) = config_key {
                            config.push((key, ConfigValue::Real(*x)));
                        }
                    }
                },
                (
                    Kind::IntegerParameter {
                        check, config_key, ..
                    },
                    Value::Integer(x),
                ) => match check_integer(*x, check) {
                    Err(e) => bad(e),
                    Ok(()) => {
                        if let Some(key) = config_key {
                            config.push((key, ConfigValue::Integer(*x)));
                        }
                    }
                },
                (
                    Kind::BooleanParameter {
                        config_key: Some(key),
                        ..
                    },
                    Value::Boolean(b),
                ) => {
                    config.push((key, ConfigValue::Boolean(*b)));
                }
                (
                    Kind::StringParameter {
                        check, config_key, ..
                    },
                    Value::String(s),
                ) => match s.to_str() {
                    Err(_) => bad("is not UTF-8".to_owned()),
                    Ok(s) if check == Check::NonEmpty && s.trim().is_empty() => {
                        bad("is empty".to_owned())
                    }
                    Ok(s) => {
                        if let Some(key) = config_key {
                            config.push((key, ConfigValue::String(s.to_owned())));
                        }
                    }
                },
                (Kind::EnumParameter { ty, .. }, Value::Integer(x)) if !ty.contains(*x) => {
                    let items: Vec<String> = ty
                        .items
                        .iter()
                        .map(|(n, v, _)| format!("{v} = {n}"))
                        .collect();
                    bad(format!(
                        "{x} is not an item of {} ({})",
                        ty.name,
                        items.join(", ")
                    ));
                }
                _ => {}
            }
        }
        if !errors.is_empty() {
            return Err(errors.join("; "));
        }
        let path = if self.integer_named(names::PATH) == PATH_CIRCLE {
            PathParameter::Circle {
                radius: self.real_named(names::CIRCLE_RADIUS),
                turn_left: self.boolean_named(names::TURN_LEFT),
            }
        } else {
            PathParameter::Straight
        };
        Ok(Parameters {
            instance_name: self.name.clone(),
            lcm_url: self.string_named(names::LCM_URL),
            lcm_prefix: self.string_named(names::LCM_PREFIX),
            control_period: self.real_named(names::CONTROL_PERIOD),
            simulator_timeout: Duration::from_secs_f64(self.real_named(names::SIMULATOR_TIMEOUT)),
            start_time: self.start_time,
            urdf: self
                .resources
                .as_ref()
                .map(|r| r.join(crate::URDF_RESOURCE)),
            path,
            config,
        })
    }

    fn inputs(&self) -> Inputs {
        Inputs {
            walk: self.boolean_named(names::WALK),
            adaptation_enable: self.boolean_named(names::ADAPTATION_ENABLE),
        }
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.require("fmi2ExitInitializationMode", &[State::InitializationMode]) {
            return s;
        }
        let parameters = match self.parameters() {
            Ok(p) => p,
            Err(e) => return self.error(format!("fmi2ExitInitializationMode: {e}"), true),
        };
        if let Some(urdf) = &parameters.urdf {
            if !urdf.is_file() {
                let msg = format!(
                    "fmi2ExitInitializationMode: the FMU resource {} is missing",
                    urdf.display()
                );
                return self.error(msg, true);
            }
        }
        self.log_event(&format!(
            "initialising: LCM {} prefix `{}`, control period {} s, simulator timeout {:?}",
            parameters.lcm_url,
            parameters.lcm_prefix,
            parameters.control_period,
            parameters.simulator_timeout
        ));
        let inputs = self.inputs();
        let result = self
            .backend
            .initialise(&parameters)
            .and_then(|()| self.backend.set_inputs(&inputs));
        if let Err(e) = result {
            self.backend.shutdown();
            return self.error(format!("fmi2ExitInitializationMode: {e}"), true);
        }
        self.control_period = parameters.control_period;
        self.time = self.start_time;
        self.ticks = 0;
        self.terminated = false;
        self.state = State::StepComplete;
        self.log_event("initialised; in lockstep with the simulator node");
        Status::Ok
    }

    /// `fmi2DoStep`: runs every control tick whose end lies in (t, t + h] (ticks at
    /// start_time + k · control_period); the FMU time becomes t + h.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.require("fmi2DoStep", &[State::StepComplete]) {
            return s;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.bad_argument(
                "fmi2DoStep",
                &format!("communicationStepSize {h} is not a finite value > 0"),
            );
        }
        let tolerance = 1e-9 * (1.0 + t.abs()) + 1e-6 * self.control_period;
        if !t.is_finite() || (t - self.time).abs() > tolerance {
            return self.bad_argument(
                "fmi2DoStep",
                &format!("currentCommunicationPoint {t} differs from the FMU time {} (steps must be contiguous)", self.time),
            );
        }
        let inputs = self.inputs();
        if let Err(e) = self.backend.set_inputs(&inputs) {
            self.last_do_step = Status::Error;
            return self.error(format!("fmi2DoStep at t = {t}: {e}"), true);
        }
        let target = t + h;
        while self.start_time + (self.ticks + 1) as f64 * self.control_period <= target + tolerance
        {
            match self.backend.tick() {
                Ok(()) => self.ticks += 1,
                Err(e @ BackendError::SimulatorTimeout { .. }) => {
                    self.state = State::StepFailed;
                    self.terminated = true;
                    self.last_do_step = Status::Discard;
                    let msg = format!(
                        "fmi2DoStep at t = {t}: {e}; simulation terminated at t = {} (fmi2Terminated = true)",
                        self.last_successful_time()
                    );
                    self.log_message(Status::Discard, "logStatusDiscard", &msg);
                    return Status::Discard;
                }
                Err(e) => {
                    self.last_do_step = Status::Error;
                    let tick_time = self.start_time + (self.ticks + 1) as f64 * self.control_period;
                    return self.error(
                        format!("fmi2DoStep: tick ending at t = {tick_time}: {e}"),
                        true,
                    );
                }
            }
        }
        self.time = target;
        self.last_do_step = Status::Ok;
        Status::Ok
    }

    fn last_successful_time(&self) -> f64 {
        if self.state == State::StepFailed {
            self.start_time + self.ticks as f64 * self.control_period
        } else {
            self.time
        }
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.require("fmi2Terminate", &[State::StepComplete, State::StepFailed]) {
            return s;
        }
        self.backend.shutdown();
        self.state = State::Terminated;
        self.log_event("terminated; LCM released");
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        self.backend.shutdown();
        self.backend = (self.factory)();
        self.values = variables::variables().iter().map(start_value).collect();
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
        self.ticks = 0;
        self.terminated = false;
        self.last_do_step = Status::Ok;
        self.state = State::Instantiated;
        self.log_event("reset to the instantiated state, start values restored");
        Status::Ok
    }

    /// Called by fmi2FreeInstance before the instance is dropped: stops the backend's threads.
    pub fn free(&mut self) {
        self.backend.shutdown();
        self.log_event("freed");
    }

    fn variable_for(
        &mut self,
        function: &str,
        vr: ValueReference,
        ty: BaseType,
    ) -> Result<&'static Variable, Status> {
        match variables::variable(vr) {
            None => Err(self.bad_argument(
                function,
                &format!(
                    "unknown value reference {vr} (valid: 0..{})",
                    VARIABLES.len()
                ),
            )),
            Some(v) if v.base_type() != ty => Err(self.bad_argument(
                function,
                &format!(
                    "value reference {vr} (`{}`) is a {}, not a {}",
                    v.name,
                    base_type_name(v.base_type()),
                    base_type_name(ty)
                ),
            )),
            Some(v) => Ok(v),
        }
    }

    fn require_get(&mut self, function: &str) -> Result<(), Status> {
        self.require(
            function,
            &[
                State::InitializationMode,
                State::StepComplete,
                State::StepFailed,
                State::Terminated,
                State::Error,
            ],
        )
    }

    /// Checks that `v` may be set now.
    fn settable(&mut self, function: &str, vr: ValueReference, v: &Variable) -> Result<(), Status> {
        let reason = match (v.variability(), v.causality(), self.state) {
            (Variability::Constant, _, _) => Some(format!("`{}` (value reference {vr}) is a constant", v.name)),
            (_, Causality::Output, _) => Some(format!("`{}` (value reference {vr}) is an output", v.name)),
            (_, _, State::Instantiated | State::InitializationMode) => None,
            (_, Causality::Input, State::StepComplete) => None,
            (Variability::Fixed, Causality::Parameter, State::StepComplete) => Some(format!(
                "`{}` (value reference {vr}) is a fixed parameter: set it before fmi2ExitInitializationMode",
                v.name
            )),
            (_, _, s) => Some(format!("variables cannot be set in state {s:?}")),
        };
        match reason {
            None => Ok(()),
            Some(r) => Err(self.error(format!("{function}: {r}"), false)),
        }
    }

    pub fn get_real(&mut self, vrs: &[ValueReference], out: &mut [f64]) -> Status {
        const F: &str = "fmi2GetReal";
        if let Err(s) = self.require_get(F) {
            return s;
        }
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let v = match self.variable_for(F, *vr, BaseType::Real) {
                Ok(v) => v,
                Err(s) => return s,
            };
            *slot = match (&v.kind, &self.values[*vr as usize]) {
                (Kind::RealOutput(get), _) => get(self.backend.outputs()),
                (_, Value::Real(x)) => *x,
                _ => f64::NAN,
            };
        }
        Status::Ok
    }

    pub fn get_integer(&mut self, vrs: &[ValueReference], out: &mut [i32]) -> Status {
        const F: &str = "fmi2GetInteger";
        if let Err(s) = self.require_get(F) {
            return s;
        }
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let v = match self.variable_for(F, *vr, BaseType::Integer) {
                Ok(v) => v,
                Err(s) => return s,
            };
            *slot = match (&v.kind, &self.values[*vr as usize]) {
                (Kind::IntegerOutput(get), _) | (Kind::EnumOutput { get, .. }, _) => {
                    get(self.backend.outputs())
                }
                (Kind::IntegerConstant(c), _) => *c,
                (_, Value::Integer(x)) => *x,
                _ => 0,
            };
        }
        Status::Ok
    }

    pub fn get_boolean(&mut self, vrs: &[ValueReference], out: &mut [bool]) -> Status {
        const F: &str = "fmi2GetBoolean";
        if let Err(s) = self.require_get(F) {
            return s;
        }
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let v = match self.variable_for(F, *vr, BaseType::Boolean) {
                Ok(v) => v,
                Err(s) => return s,
            };
            *slot = match (&v.kind, &self.values[*vr as usize]) {
                (Kind::BooleanOutput(get), _) => get(self.backend.outputs()),
                (_, Value::Boolean(b)) => *b,
                _ => false,
            };
        }
        Status::Ok
    }

    /// The returned strings stay valid until the next call on this instance that returns strings
    /// (or Reset/FreeInstance).
    pub fn get_string(&mut self, vrs: &[ValueReference]) -> Result<&[CString], Status> {
        const F: &str = "fmi2GetString";
        self.require_get(F)?;
        let mut strings = Vec::with_capacity(vrs.len());
        for vr in vrs {
            self.variable_for(F, *vr, BaseType::String)?;
            strings.push(match &self.values[*vr as usize] {
                Value::String(s) => s.clone(),
                _ => CString::default(),
            });
        }
        self.returned_strings = strings;
        Ok(&self.returned_strings)
    }

    pub fn set_real(&mut self, vrs: &[ValueReference], values: &[f64]) -> Status {
        const F: &str = "fmi2SetReal";
        for (vr, x) in vrs.iter().zip(values) {
            let v = match self.variable_for(F, *vr, BaseType::Real) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.settable(F, *vr, v) {
                return s;
            }
            self.values[*vr as usize] = Value::Real(*x);
        }
        Status::Ok
    }

    pub fn set_integer(&mut self, vrs: &[ValueReference], values: &[i32]) -> Status {
        const F: &str = "fmi2SetInteger";
        for (vr, x) in vrs.iter().zip(values) {
            let v = match self.variable_for(F, *vr, BaseType::Integer) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.settable(F, *vr, v) {
                return s;
            }
            self.values[*vr as usize] = Value::Integer(*x);
        }
        Status::Ok
    }

    pub fn set_boolean(&mut self, vrs: &[ValueReference], values: &[bool]) -> Status {
        const F: &str = "fmi2SetBoolean";
        for (vr, b) in vrs.iter().zip(values) {
            let v = match self.variable_for(F, *vr, BaseType::Boolean) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.settable(F, *vr, v) {
                return s;
            }
            self.values[*vr as usize] = Value::Boolean(*b);
        }
        Status::Ok
    }

    pub fn set_string(&mut self, vrs: &[ValueReference], values: &[&CStr]) -> Status {
        const F: &str = "fmi2SetString";
        for (vr, s) in vrs.iter().zip(values) {
            let v = match self.variable_for(F, *vr, BaseType::String) {
                Ok(v) => v,
                Err(st) => return st,
            };
            if let Err(st) = self.settable(F, *vr, v) {
                return st;
            }
            self.values[*vr as usize] = Value::String((*s).to_owned());
        }
        Status::Ok
    }

    fn require_status(&mut self, function: &str) -> Result<(), Status> {
        self.require(
            function,
            &[
                State::StepComplete,
                State::StepFailed,
                State::Terminated,
                State::Error,
            ],
        )
    }

    fn status_unavailable(&mut self, function: &str, kind: StatusKind) -> Status {
        let msg =
            format!("{function}: status kind {kind:?} is not available (no asynchronous DoStep)");
        self.log_message(Status::Discard, "logStatusDiscard", &msg);
        Status::Discard
    }

    pub fn get_status(&mut self, kind: StatusKind) -> (Status, Status) {
        const F: &str = "fmi2GetStatus";
        if let Err(s) = self.require_status(F) {
            return (s, Status::Ok);
        }
        match kind {
            StatusKind::DoStepStatus => (Status::Ok, self.last_do_step),
            _ => (self.status_unavailable(F, kind), Status::Ok),
        }
    }

    pub fn get_real_status(&mut self, kind: StatusKind) -> (Status, f64) {
        const F: &str = "fmi2GetRealStatus";
        if let Err(s) = self.require_status(F) {
            return (s, 0.0);
        }
        match kind {
            StatusKind::LastSuccessfulTime => (Status::Ok, self.last_successful_time()),
            _ => (self.status_unavailable(F, kind), 0.0),
        }
    }

    pub fn get_integer_status(&mut self, kind: StatusKind) -> (Status, i32) {
        const F: &str = "fmi2GetIntegerStatus";
        if let Err(s) = self.require_status(F) {
            return (s, 0);
        }
        (self.status_unavailable(F, kind), 0)
    }

    pub fn get_boolean_status(&mut self, kind: StatusKind) -> (Status, bool) {
        const F: &str = "fmi2GetBooleanStatus";
        if let Err(s) = self.require_status(F) {
            return (s, false);
        }
        match kind {
            StatusKind::Terminated => (Status::Ok, self.terminated),
            _ => (self.status_unavailable(F, kind), false),
        }
    }

    pub fn get_string_status(&mut self, kind: StatusKind) -> Status {
        const F: &str = "fmi2GetStringStatus";
        if let Err(s) = self.require_status(F) {
            return s;
        }
        self.status_unavailable(F, kind)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        self.backend.shutdown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uris() {
        assert_eq!(
            resource_path("file:///tmp/a%20b/resources"),
            Ok(PathBuf::from("/tmp/a b/resources"))
        );
        assert_eq!(resource_path("file:/tmp/x"), Ok(PathBuf::from("/tmp/x")));
        assert_eq!(
            resource_path("file://localhost/tmp/x"),
            Ok(PathBuf::from("/tmp/x"))
        );
        assert!(resource_path("http://x/y").is_err());
        assert!(resource_path("file:///tmp/%zz").is_err());
        assert!(resource_path("file://relative").is_err());
    }

    #[test]
    fn checks() {
        let unit = Check::Real(walking_parameters::closed(0.0, 1.0));
        assert!(check_real(f64::NAN, unit).is_err());
        assert!(check_real(-1e-9, unit).is_err());
        assert!(check_real(0.0, unit).is_ok());
        assert!(check_real(1.0, unit).is_ok());
        assert!(check_real(f64::INFINITY, unit).is_err());
        assert!(check_integer(0, Check::Integer { min: 1, max: 3 }).is_err());
        assert!(check_integer(1, Check::Integer { min: 1, max: 3 }).is_ok());
    }
}
