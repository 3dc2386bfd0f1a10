//! The FMI 3.0 C ABI (fmi3FunctionTypes.h / fmi3PlatformTypes.h), Co-Simulation without event
//! mode, over the same [`Instance`] state machine and variable table as FMI 2.0
//! (`modelDescription.xml` from [`crate::model_description::model_description_xml_fmi3`]).
//!
//! Mapping: Float64 = the Real variables, Int32 = Integer, Int64 = Enumeration, Boolean, String;
//! value reference [`FMI3_TIME_VR`] is the independent variable `time`. A simulator timeout ends
//! `fmi3DoStep` with `terminateSimulation = true` and `lastSuccessfulTime` (status fmi3OK, the
//! reason logged at Discard level), so importers stop cleanly. Every other function of the
//! standard is exported; those of undeclared capabilities return fmi3Error with a logged reason.
#![allow(
    non_camel_case_types,
    non_snake_case,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::c_abi::{guarded, slice, slice_mut};
use crate::instance::{Instance, LogSink, State, Status};
use crate::model_description::{instantiation_token, FMI3_TIME_VR};
use crate::variables::{self, Kind};

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3Float32 = f32;
pub type fmi3Float64 = f64;
pub type fmi3Int8 = i8;
pub type fmi3UInt8 = u8;
pub type fmi3Int16 = i16;
pub type fmi3UInt16 = u16;
pub type fmi3Int32 = i32;
pub type fmi3UInt32 = u32;
pub type fmi3Int64 = i64;
pub type fmi3UInt64 = u64;
/// C `bool`; read through u8 so a non-0/1 byte from C is no undefined behaviour.
pub type fmi3Boolean = u8;
pub type fmi3Char = c_char;
pub type fmi3String = *const fmi3Char;
pub type fmi3Byte = u8;
pub type fmi3Binary = *const fmi3Byte;
pub type fmi3Clock = u8;
/// `fmi3Status` (OK 0, Warning 1, Discard 2, Error 3, Fatal 4).
pub type fmi3Status = c_int;
pub type fmi3DependencyKind = c_int;
pub type fmi3IntervalQualifier = c_int;

pub type fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String)>;
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        f64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut f64,
    ),
>;
pub type fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(fmi3InstanceEnvironment)>;
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;

#[cfg(test)]
const OK: fmi3Status = 0;
const ERROR: fmi3Status = 3;
const MAGIC: u64 = 0x5741_4c4b_464d_5533; // "WALKFMU3"

struct Component {
    magic: u64,
    instance: Instance,
}

/// FMI 2 names in the shared state machine's messages, as FMI 3 calls them.
fn fmi3_names(message: &str) -> String {
    message
        .replace("fmi2GetReal", "fmi3GetFloat64")
        .replace("fmi2SetReal", "fmi3SetFloat64")
        .replace("fmi2GetInteger", "fmi3GetInt32/Int64")
        .replace("fmi2SetInteger", "fmi3SetInt32/Int64")
        .replace("fmi2SetupExperiment", "fmi3EnterInitializationMode")
        .replace("fmi2", "fmi3")
}

struct CLogger {
    log: unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String),
    env: fmi3InstanceEnvironment,
}

// SAFETY: the environment pointer only goes back to the importer's callback, on the thread the
// importer calls the instance from.
unsafe impl Send for CLogger {}

impl CLogger {
    fn call(&self, status: Status, category: &str, message: &str) {
        let c = CString::new(category.replace('\0', "?")).unwrap_or_default();
        let m = CString::new(fmi3_names(message).replace('\0', "?")).unwrap_or_default();
        // SAFETY: importer callback with NUL-terminated strings valid for the call.
        unsafe { (self.log)(self.env, status as fmi3Status, c.as_ptr(), m.as_ptr()) }
    }
}

unsafe fn str_arg<'a>(s: fmi3String) -> Option<&'a str> {
    if s.is_null() {
        None
    } else {
        CStr::from_ptr(s).to_str().ok()
    }
}

unsafe fn component<'a>(c: fmi3Instance) -> Option<&'a mut Component> {
    let comp = (c as *mut Component).as_mut()?;
    (comp.magic == MAGIC).then_some(comp)
}

unsafe fn with_instance(
    c: fmi3Instance,
    function: &str,
    body: impl FnOnce(&mut Instance) -> Status,
) -> fmi3Status {
    match component(c) {
        Some(comp) => guarded(&mut comp.instance, function, body) as fmi3Status,
        None => ERROR,
    }
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    with_instance(instance, "fmi3SetDebugLogging", |inst| {
        let Some(raw) = slice(categories, nCategories) else {
            return inst.bad_argument(
                "fmi3SetDebugLogging",
                "categories is null with nCategories > 0",
            );
        };
        let mut names = Vec::with_capacity(raw.len());
        for &p in raw {
            match str_arg(p) {
                Some(s) => names.push(s),
                None => {
                    return inst
                        .bad_argument("fmi3SetDebugLogging", "a category is null or not UTF-8")
                }
            }
        }
        inst.set_debug_logging(loggingOn != 0, &names)
    })
}

/// Creates an FMI 3 Co-Simulation instance with a given backend factory (the exported
/// `fmi3InstantiateCoSimulation` uses the walking-controller backend).
pub unsafe fn instantiate_co_simulation_with(
    factory: crate::backend::BackendFactory,
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    catch_unwind(AssertUnwindSafe(|| {
        let mut log: LogSink = match logMessage {
            Some(l) => {
                let sink = CLogger { log: l, env: instanceEnvironment };
                Box::new(move |s: Status, c: &str, m: &str| sink.call(s, c, m))
            }
            None => Box::new(|_: Status, _: &str, _: &str| {}),
        };
        let name = str_arg(instanceName).unwrap_or("");
        if eventModeUsed != 0 {
            log(Status::Error, "logStatusError", "fmi3InstantiateCoSimulation: eventModeUsed requested; this FMU has hasEventMode = false");
            return std::ptr::null_mut();
        }
        let Some(token) = str_arg(instantiationToken) else {
            log(Status::Error, "logStatusError", "fmi3InstantiateCoSimulation: instantiationToken is null or not UTF-8");
            return std::ptr::null_mut();
        };
        let resources = str_arg(resourcePath).filter(|p| !p.is_empty()).map(PathBuf::from);
        match Instance::create(name, token, instantiation_token(), resources, loggingOn != 0, log, factory) {
            Ok(instance) => Box::into_raw(Box::new(Component { magic: MAGIC, instance })) as fmi3Instance,
            Err((mut log, msg)) => {
                log(Status::Error, "logStatusError", &msg);
                std::ptr::null_mut()
            }
        }
    }))
    .unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    _earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    _nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    instantiate_co_simulation_with(
        std::sync::Arc::new(crate::default_backend),
        instanceName,
        instantiationToken,
        resourcePath,
        loggingOn,
        eventModeUsed,
        instanceEnvironment,
        logMessage,
    )
}

fn refuse_instantiation(
    env: fmi3InstanceEnvironment,
    log: fmi3LogMessageCallback,
    what: &str,
) -> fmi3Instance {
    if let Some(l) = log {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            CLogger { log: l, env }.call(
                Status::Error,
                "logStatusError",
                &format!("{what}: this FMU supports Co-Simulation only"),
            )
        }));
    }
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    refuse_instantiation(
        instanceEnvironment,
        logMessage,
        "fmi3InstantiateModelExchange",
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    refuse_instantiation(
        instanceEnvironment,
        logMessage,
        "fmi3InstantiateScheduledExecution",
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    let Some(comp) = component(instance) else {
        return;
    };
    let _ = catch_unwind(AssertUnwindSafe(|| comp.instance.free()));
    comp.magic = 0;
    let boxed = Box::from_raw(instance as *mut Component);
    let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _toleranceDefined: fmi3Boolean,
    _tolerance: f64,
    startTime: f64,
    stopTimeDefined: fmi3Boolean,
    stopTime: f64,
) -> fmi3Status {
    with_instance(instance, "fmi3EnterInitializationMode", |inst| {
        let s = inst.setup_experiment(startTime, (stopTimeDefined != 0).then_some(stopTime));
        if s != Status::Ok {
            return s;
        }
        inst.enter_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    with_instance(instance, "fmi3ExitInitializationMode", |inst| {
        inst.exit_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    with_instance(instance, "fmi3Terminate", |inst| inst.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    with_instance(instance, "fmi3Reset", |inst| inst.reset())
}

/// Checks that every value reference is a variable of the FMI 3 type `want`.
fn check_fmi3_type(
    inst: &mut Instance,
    function: &str,
    vrs: &[u32],
    want: &str,
) -> Result<(), Status> {
    for &vr in vrs {
        let ty = match variables::variable(vr).map(|v| v.kind) {
            Some(Kind::RealParameter { .. } | Kind::RealOutput(_)) => "Float64",
            Some(
                Kind::IntegerParameter { .. } | Kind::IntegerOutput(_) | Kind::IntegerConstant(_),
            ) => "Int32",
            Some(Kind::EnumParameter { .. } | Kind::EnumOutput { .. }) => "Int64",
            Some(
                Kind::BooleanParameter { .. } | Kind::BooleanInput { .. } | Kind::BooleanOutput(_),
            ) => "Boolean",
            Some(Kind::StringParameter { .. }) => "String",
            None if vr == FMI3_TIME_VR => "Float64",
            None => {
                return Err(inst.bad_argument(function, &format!("unknown value reference {vr}")))
            }
        };
        if ty != want {
            return Err(inst.bad_argument(
                function,
                &format!("value reference {vr} is a {ty} variable, not {want}"),
            ));
        }
    }
    Ok(())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut f64,
    nValues: usize,
) -> fmi3Status {
    with_instance(instance, "fmi3GetFloat64", |inst| {
        let (Some(vrs), Some(out)) = (
            slice(valueReferences, nValueReferences),
            slice_mut(values, nValues),
        ) else {
            return inst.bad_argument("fmi3GetFloat64", "null array with a non-zero length");
        };
        if nValues != nValueReferences {
            return inst.bad_argument(
                "fmi3GetFloat64",
                "nValues != nValueReferences (all variables are scalars)",
            );
        }
        if let Err(s) = check_fmi3_type(inst, "fmi3GetFloat64", vrs, "Float64") {
            return s;
        }
        for (vr, o) in vrs.iter().zip(out.iter_mut()) {
            if *vr == FMI3_TIME_VR {
                if matches!(inst.state(), State::Instantiated) {
                    return inst.bad_argument(
                        "fmi3GetFloat64",
                        "`time` is not available before initialisation",
                    );
                }
                *o = inst.time();
            } else {
                let mut x = [0.0];
                let s = inst.get_real(&[*vr], &mut x);
                if s != Status::Ok {
                    return s;
                }
                *o = x[0];
            }
        }
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const f64,
    nValues: usize,
) -> fmi3Status {
    with_instance(instance, "fmi3SetFloat64", |inst| {
        let (Some(vrs), Some(vals)) = (
            slice(valueReferences, nValueReferences),
            slice(values, nValues),
        ) else {
            return inst.bad_argument("fmi3SetFloat64", "null array with a non-zero length");
        };
        if nValues != nValueReferences {
            return inst.bad_argument(
                "fmi3SetFloat64",
                "nValues != nValueReferences (all variables are scalars)",
            );
        }
        if vrs.contains(&FMI3_TIME_VR) {
            return inst.bad_argument(
                "fmi3SetFloat64",
                "`time` is the independent variable: it cannot be set",
            );
        }
        if let Err(s) = check_fmi3_type(inst, "fmi3SetFloat64", vrs, "Float64") {
            return s;
        }
        inst.set_real(vrs, vals)
    })
}

macro_rules! int_access {
    ($get:ident, $set:ident, $ty:ty, $name:literal) => {
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *mut $ty,
            nValues: usize,
        ) -> fmi3Status {
            with_instance(instance, stringify!($get), |inst| {
                let (Some(vrs), Some(out)) = (
                    slice(valueReferences, nValueReferences),
                    slice_mut(values, nValues),
                ) else {
                    return inst
                        .bad_argument(stringify!($get), "null array with a non-zero length");
                };
                if nValues != nValueReferences {
                    return inst.bad_argument(
                        stringify!($get),
                        "nValues != nValueReferences (all variables are scalars)",
                    );
                }
                if let Err(s) = check_fmi3_type(inst, stringify!($get), vrs, $name) {
                    return s;
                }
                let mut tmp = vec![0i32; vrs.len()];
                let s = inst.get_integer(vrs, &mut tmp);
                if s == Status::Ok {
                    for (o, t) in out.iter_mut().zip(tmp) {
                        *o = <$ty>::from(t);
                    }
                }
                s
            })
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: *const $ty,
            nValues: usize,
        ) -> fmi3Status {
            with_instance(instance, stringify!($set), |inst| {
                let (Some(vrs), Some(vals)) = (
                    slice(valueReferences, nValueReferences),
                    slice(values, nValues),
                ) else {
                    return inst
                        .bad_argument(stringify!($set), "null array with a non-zero length");
                };
                if nValues != nValueReferences {
                    return inst.bad_argument(
                        stringify!($set),
                        "nValues != nValueReferences (all variables are scalars)",
                    );
                }
                if let Err(s) = check_fmi3_type(inst, stringify!($set), vrs, $name) {
                    return s;
                }
                let mut narrowed = Vec::with_capacity(vals.len());
                for &v in vals {
                    match i32::try_from(v) {
                        Ok(x) => narrowed.push(x),
                        Err(_) => {
                            return inst
                                .bad_argument(stringify!($set), &format!("value {v} out of range"))
                        }
                    }
                }
                inst.set_integer(vrs, &narrowed)
            })
        }
    };
}

int_access!(fmi3GetInt32, fmi3SetInt32, i32, "Int32");
int_access!(fmi3GetInt64, fmi3SetInt64, i64, "Int64");

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    with_instance(instance, "fmi3GetBoolean", |inst| {
        let (Some(vrs), Some(out)) = (
            slice(valueReferences, nValueReferences),
            slice_mut(values, nValues),
        ) else {
            return inst.bad_argument("fmi3GetBoolean", "null array with a non-zero length");
        };
        if nValues != nValueReferences {
            return inst.bad_argument("fmi3GetBoolean", "nValues != nValueReferences");
        }
        if let Err(s) = check_fmi3_type(inst, "fmi3GetBoolean", vrs, "Boolean") {
            return s;
        }
        let mut tmp = vec![false; vrs.len()];
        let s = inst.get_boolean(vrs, &mut tmp);
        if s == Status::Ok {
            for (o, t) in out.iter_mut().zip(tmp) {
                *o = u8::from(t);
            }
        }
        s
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    with_instance(instance, "fmi3SetBoolean", |inst| {
        let (Some(vrs), Some(vals)) = (
            slice(valueReferences, nValueReferences),
            slice(values, nValues),
        ) else {
            return inst.bad_argument("fmi3SetBoolean", "null array with a non-zero length");
        };
        if nValues != nValueReferences {
            return inst.bad_argument("fmi3SetBoolean", "nValues != nValueReferences");
        }
        if let Err(s) = check_fmi3_type(inst, "fmi3SetBoolean", vrs, "Boolean") {
            return s;
        }
        let b: Vec<bool> = vals.iter().map(|&v| v != 0).collect();
        inst.set_boolean(vrs, &b)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3String,
    nValues: usize,
) -> fmi3Status {
    with_instance(instance, "fmi3GetString", |inst| {
        let (Some(vrs), Some(out)) = (
            slice(valueReferences, nValueReferences),
            slice_mut(values, nValues),
        ) else {
            return inst.bad_argument("fmi3GetString", "null array with a non-zero length");
        };
        if nValues != nValueReferences {
            return inst.bad_argument("fmi3GetString", "nValues != nValueReferences");
        }
        if let Err(s) = check_fmi3_type(inst, "fmi3GetString", vrs, "String") {
            return s;
        }
        match inst.get_string(vrs) {
            Ok(strings) => {
                for (o, s) in out.iter_mut().zip(strings) {
                    *o = s.as_ptr();
                }
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3String,
    nValues: usize,
) -> fmi3Status {
    with_instance(instance, "fmi3SetString", |inst| {
        let (Some(vrs), Some(raw)) = (
            slice(valueReferences, nValueReferences),
            slice(values, nValues),
        ) else {
            return inst.bad_argument("fmi3SetString", "null array with a non-zero length");
        };
        if nValues != nValueReferences {
            return inst.bad_argument("fmi3SetString", "nValues != nValueReferences");
        }
        if let Err(s) = check_fmi3_type(inst, "fmi3SetString", vrs, "String") {
            return s;
        }
        let mut strings = Vec::with_capacity(raw.len());
        for (i, &p) in raw.iter().enumerate() {
            if p.is_null() {
                return inst.bad_argument("fmi3SetString", &format!("values[{i}] is null"));
            }
            strings.push(CStr::from_ptr(p));
        }
        inst.set_string(vrs, &strings)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: f64,
    communicationStepSize: f64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut f64,
) -> fmi3Status {
    with_instance(instance, "fmi3DoStep", |inst| {
        if eventHandlingNeeded.is_null()
            || terminateSimulation.is_null()
            || earlyReturn.is_null()
            || lastSuccessfulTime.is_null()
        {
            return inst.bad_argument("fmi3DoStep", "an output argument is null");
        }
        let status = inst.do_step(currentCommunicationPoint, communicationStepSize);
        *eventHandlingNeeded = 0;
        *earlyReturn = 0;
        match status {
            // Simulator timeout: the step could not be completed; ask the importer to stop.
            Status::Discard => {
                let (_, t) = inst.get_real_status(crate::instance::StatusKind::LastSuccessfulTime);
                *terminateSimulation = 1;
                *lastSuccessfulTime = t;
                Status::Ok
            }
            s => {
                *terminateSimulation = 0;
                *lastSuccessfulTime = inst.time();
                s
            }
        }
    })
}

// ------------------------------------------------------------------ undeclared capabilities

macro_rules! unsupported {
    ($($name:ident ( $($arg:ident : $ty:ty),* ) => $reason:literal;)*) => {
        $(
            #[no_mangle]
            pub unsafe extern "C" fn $name(instance: fmi3Instance $(, $arg: $ty)*) -> fmi3Status {
                $(let _ = $arg;)*
                with_instance(instance, stringify!($name), |inst| inst.unsupported(stringify!($name), $reason))
            }
        )*
    };
}

type Vrs = *const fmi3ValueReference;

unsupported! {
    fmi3EnterEventMode() => "hasEventMode = false";
    fmi3EnterStepMode() => "hasEventMode = false: the instance is in step mode after initialisation";
    fmi3EnterConfigurationMode() => "the FMU has no structural parameters";
    fmi3ExitConfigurationMode() => "the FMU has no structural parameters";
    fmi3EvaluateDiscreteStates() => "hasEventMode = false";
    fmi3UpdateDiscreteStates(a: *mut fmi3Boolean, b: *mut fmi3Boolean, c: *mut fmi3Boolean, d: *mut fmi3Boolean, e: *mut fmi3Boolean, f: *mut f64) => "hasEventMode = false";
    fmi3GetFloat32(v: Vrs, n: usize, x: *mut f32, m: usize) => "the FMU has no Float32 variables";
    fmi3SetFloat32(v: Vrs, n: usize, x: *const f32, m: usize) => "the FMU has no Float32 variables";
    fmi3GetInt8(v: Vrs, n: usize, x: *mut i8, m: usize) => "the FMU has no Int8 variables";
    fmi3SetInt8(v: Vrs, n: usize, x: *const i8, m: usize) => "the FMU has no Int8 variables";
    fmi3GetUInt8(v: Vrs, n: usize, x: *mut u8, m: usize) => "the FMU has no UInt8 variables";
    fmi3SetUInt8(v: Vrs, n: usize, x: *const u8, m: usize) => "the FMU has no UInt8 variables";
    fmi3GetInt16(v: Vrs, n: usize, x: *mut i16, m: usize) => "the FMU has no Int16 variables";
    fmi3SetInt16(v: Vrs, n: usize, x: *const i16, m: usize) => "the FMU has no Int16 variables";
    fmi3GetUInt16(v: Vrs, n: usize, x: *mut u16, m: usize) => "the FMU has no UInt16 variables";
    fmi3SetUInt16(v: Vrs, n: usize, x: *const u16, m: usize) => "the FMU has no UInt16 variables";
    fmi3GetUInt32(v: Vrs, n: usize, x: *mut u32, m: usize) => "the FMU has no UInt32 variables";
    fmi3SetUInt32(v: Vrs, n: usize, x: *const u32, m: usize) => "the FMU has no UInt32 variables";
    fmi3GetUInt64(v: Vrs, n: usize, x: *mut u64, m: usize) => "the FMU has no UInt64 variables";
    fmi3SetUInt64(v: Vrs, n: usize, x: *const u64, m: usize) => "the FMU has no UInt64 variables";
    fmi3GetBinary(v: Vrs, n: usize, s: *mut usize, x: *mut fmi3Binary, m: usize) => "the FMU has no Binary variables";
    fmi3SetBinary(v: Vrs, n: usize, s: *const usize, x: *const fmi3Binary, m: usize) => "the FMU has no Binary variables";
    fmi3GetClock(v: Vrs, n: usize, x: *mut fmi3Clock) => "the FMU has no clocks";
    fmi3SetClock(v: Vrs, n: usize, x: *const fmi3Clock) => "the FMU has no clocks";
    fmi3GetNumberOfVariableDependencies(v: fmi3ValueReference, n: *mut usize) => "providesPerElementDependencies = false";
    fmi3GetVariableDependencies(d: fmi3ValueReference, a: *mut usize, b: *mut fmi3ValueReference, c: *mut usize, k: *mut fmi3DependencyKind, n: usize) => "providesPerElementDependencies = false";
    fmi3GetFMUState(s: *mut fmi3FMUState) => "canGetAndSetFMUState = false: the simulator node's state lives in another process";
    fmi3SetFMUState(s: fmi3FMUState) => "canGetAndSetFMUState = false";
    fmi3FreeFMUState(s: *mut fmi3FMUState) => "canGetAndSetFMUState = false";
    fmi3SerializedFMUStateSize(s: fmi3FMUState, n: *mut usize) => "canSerializeFMUState = false";
    fmi3SerializeFMUState(s: fmi3FMUState, b: *mut fmi3Byte, n: usize) => "canSerializeFMUState = false";
    fmi3DeserializeFMUState(b: *const fmi3Byte, n: usize, s: *mut fmi3FMUState) => "canSerializeFMUState = false";
    fmi3GetDirectionalDerivative(u: Vrs, nu: usize, k: Vrs, nk: usize, seed: *const f64, ns: usize, sens: *mut f64, nsens: usize) => "providesDirectionalDerivatives = false";
    fmi3GetAdjointDerivative(u: Vrs, nu: usize, k: Vrs, nk: usize, seed: *const f64, ns: usize, sens: *mut f64, nsens: usize) => "providesAdjointDerivatives = false";
    fmi3GetIntervalDecimal(v: Vrs, n: usize, i: *mut f64, q: *mut fmi3IntervalQualifier) => "the FMU has no clocks";
    fmi3GetIntervalFraction(v: Vrs, n: usize, c: *mut u64, r: *mut u64, q: *mut fmi3IntervalQualifier) => "the FMU has no clocks";
    fmi3GetShiftDecimal(v: Vrs, n: usize, s: *mut f64) => "the FMU has no clocks";
    fmi3GetShiftFraction(v: Vrs, n: usize, c: *mut u64, r: *mut u64) => "the FMU has no clocks";
    fmi3SetIntervalDecimal(v: Vrs, n: usize, i: *const f64) => "the FMU has no clocks";
    fmi3SetIntervalFraction(v: Vrs, n: usize, c: *const u64, r: *const u64) => "the FMU has no clocks";
    fmi3SetShiftDecimal(v: Vrs, n: usize, s: *const f64) => "the FMU has no clocks";
    fmi3SetShiftFraction(v: Vrs, n: usize, c: *const u64, r: *const u64) => "the FMU has no clocks";
    fmi3EnterContinuousTimeMode() => "Model Exchange is not supported";
    fmi3CompletedIntegratorStep(p: fmi3Boolean, e: *mut fmi3Boolean, t: *mut fmi3Boolean) => "Model Exchange is not supported";
    fmi3SetTime(t: f64) => "Model Exchange is not supported";
    fmi3SetContinuousStates(x: *const f64, n: usize) => "Model Exchange is not supported";
    fmi3GetContinuousStateDerivatives(x: *mut f64, n: usize) => "Model Exchange is not supported";
    fmi3GetEventIndicators(x: *mut f64, n: usize) => "Model Exchange is not supported";
    fmi3GetContinuousStates(x: *mut f64, n: usize) => "Model Exchange is not supported";
    fmi3GetNominalsOfContinuousStates(x: *mut f64, n: usize) => "Model Exchange is not supported";
    fmi3GetNumberOfEventIndicators(n: *mut usize) => "Model Exchange is not supported";
    fmi3GetNumberOfContinuousStates(n: *mut usize) => "Model Exchange is not supported";
    fmi3GetOutputDerivatives(v: Vrs, n: usize, o: *const i32, x: *mut f64, m: usize) => "maxOutputDerivativeOrder = 0";
    fmi3ActivateModelPartition(c: fmi3ValueReference, t: f64) => "Scheduled Execution is not supported";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_and_null_instance() {
        assert_eq!(
            unsafe { CStr::from_ptr(fmi3GetVersion()) }.to_str(),
            Ok("3.0")
        );
        assert_eq!(unsafe { fmi3Terminate(std::ptr::null_mut()) }, ERROR);
        assert_eq!(OK, 0);
    }

    #[test]
    fn messages_use_fmi3_names() {
        assert_eq!(
            fmi3_names("fmi2GetReal: x; fmi2DoStep is not allowed"),
            "fmi3GetFloat64: x; fmi3DoStep is not allowed"
        );
    }
}
