//! The FMI 2.0 C ABI (fmi2Functions.h / fmi2FunctionTypes.h / fmi2TypesPlatform.h, FMI 2.0.x).
//!
//! Every entry point catches panics (none crosses the C boundary), checks its pointers, and
//! forwards to [`Instance`]. Functions of capabilities the FMU does not declare (FMU state,
//! directional derivatives, input/output derivatives, asynchronous steps) return fmi2Error with a
//! logged reason.
#![allow(
    non_camel_case_types,
    non_snake_case,
    non_upper_case_globals,
    clippy::missing_safety_doc
)]

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::backend::BackendFactory;
use crate::c_abi::{guarded, slice, slice_mut};
use crate::instance::{Instance, LogSink, Status, StatusKind};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = c_uint;
pub type fmi2Real = f64;
pub type fmi2Integer = c_int;
pub type fmi2Boolean = c_int;
pub type fmi2Char = c_char;
pub type fmi2String = *const fmi2Char;
pub type fmi2Byte = c_char;
/// `fmi2Status` (enum: OK 0, Warning 1, Discard 2, Error 3, Fatal 4, Pending 5).
pub type fmi2Status = c_int;
/// `fmi2Type` (enum: ModelExchange 0, CoSimulation 1).
pub type fmi2Type = c_int;
/// `fmi2StatusKind` (enum: DoStepStatus 0, PendingStatus 1, LastSuccessfulTime 2, Terminated 3).
pub type fmi2StatusKind = c_int;

pub const fmi2True: fmi2Boolean = 1;
pub const fmi2False: fmi2Boolean = 0;
pub const fmi2CoSimulation: fmi2Type = 1;

pub type fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    ),
>;
pub type fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
pub type fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
pub type fmi2StepFinished = Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct fmi2CallbackFunctions {
    pub logger: fmi2CallbackLogger,
    pub allocateMemory: fmi2CallbackAllocateMemory,
    pub freeMemory: fmi2CallbackFreeMemory,
    pub stepFinished: fmi2StepFinished,
    pub componentEnvironment: fmi2ComponentEnvironment,
}

const MAGIC: u64 = 0x5741_4c4b_464d_5532; // "WALKFMU2"

/// What an `fmi2Component` points to.
struct Component {
    magic: u64,
    instance: Instance,
}

#[cfg(test)]
const OK: fmi2Status = Status::Ok as fmi2Status;
const ERROR: fmi2Status = Status::Error as fmi2Status;

/// The importer's logger as a [`LogSink`]: calls `logger(env, instanceName, status, category, "%s", message)`.
struct CLogger {
    logger: unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        ...
    ),
    env: fmi2ComponentEnvironment,
    instance_name: CString,
}

// SAFETY: the environment pointer is only handed back to the importer's logger, from the thread
// the importer calls the FMU on (FMI: one instance is used by one thread at a time).
unsafe impl Send for CLogger {}

impl CLogger {
    fn call(&self, status: Status, category: &str, message: &str) {
        let category = to_cstring(category);
        let message = to_cstring(message);
        // SAFETY: the importer's logger, with NUL-terminated strings valid for the call.
        unsafe {
            (self.logger)(
                self.env,
                self.instance_name.as_ptr(),
                status as fmi2Status,
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            )
        }
    }
}

fn to_cstring(text: &str) -> CString {
    CString::new(text.replace('\0', "\u{FFFD}")).unwrap_or_default()
}

fn log_sink(functions: Option<&fmi2CallbackFunctions>, instance_name: &str) -> LogSink {
    match functions.and_then(|f| f.logger.map(|l| (l, f.componentEnvironment))) {
        Some((logger, env)) => {
            let sink = CLogger {
                logger,
                env,
                instance_name: to_cstring(instance_name),
            };
            Box::new(move |status: Status, category: &str, message: &str| {
                sink.call(status, category, message)
            })
        }
        None => Box::new(|_: Status, _: &str, _: &str| {}),
    }
}

unsafe fn str_arg<'a>(s: fmi2String) -> Option<&'a str> {
    if s.is_null() {
        None
    } else {
        CStr::from_ptr(s).to_str().ok()
    }
}

/// `fmi2Instantiate` with a given backend factory (the exported `fmi2Instantiate` uses the
/// walking-controller backend). Returns null on failure, after logging the reason.
///
/// # Safety
/// The pointers are those of `fmi2Instantiate`: NUL-terminated strings or null, and a valid
/// callbacks struct or null.
pub unsafe fn instantiate_with(
    factory: BackendFactory,
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        let functions = functions.as_ref().copied();
        let name = str_arg(instanceName).unwrap_or("");
        let mut log = log_sink(functions.as_ref(), name);
        let fail = |log: &mut LogSink, msg: &str| {
            log(Status::Error, "logStatusError", msg);
            std::ptr::null_mut()
        };
        if fmuType != fmi2CoSimulation {
            return fail(&mut log, &format!("fmi2Instantiate: fmuType {fmuType} requested; this FMU supports Co-Simulation (1) only"));
        }
        let Some(guid) = str_arg(fmuGUID) else {
            return fail(&mut log, "fmi2Instantiate: fmuGUID is null or not UTF-8");
        };
        let resources = if fmuResourceLocation.is_null() {
            None
        } else {
            match str_arg(fmuResourceLocation) {
                Some(r) => Some(r),
                None => {
                    return fail(
                        &mut log,
                        "fmi2Instantiate: fmuResourceLocation is not UTF-8",
                    )
                }
            }
        };
        match Instance::new(name, guid, resources, loggingOn != fmi2False, log, factory) {
            Ok(instance) => Box::into_raw(Box::new(Component {
                magic: MAGIC,
                instance,
            })) as fmi2Component,
            Err((mut log, msg)) => fail(&mut log, &msg),
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

unsafe fn component<'a>(c: fmi2Component) -> Option<&'a mut Component> {
    let comp = (c as *mut Component).as_mut()?;
    (comp.magic == MAGIC).then_some(comp)
}

/// Runs `body` on the instance behind `c`, catching panics.
unsafe fn with_instance(
    c: fmi2Component,
    function: &str,
    body: impl FnOnce(&mut Instance) -> Status,
) -> fmi2Status {
    match component(c) {
        Some(comp) => guarded(&mut comp.instance, function, body) as fmi2Status,
        None => ERROR,
    }
}

// ------------------------------------------------------------------ common functions

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetDebugLogging", |inst| {
        let Some(raw) = slice(categories, nCategories) else {
            return inst.bad_argument(
                "fmi2SetDebugLogging",
                "categories is null with nCategories > 0",
            );
        };
        let mut names = Vec::with_capacity(raw.len());
        for &p in raw {
            match str_arg(p) {
                Some(s) => names.push(s),
                None => {
                    return inst
                        .bad_argument("fmi2SetDebugLogging", "a category is null or not UTF-8")
                }
            }
        }
        inst.set_debug_logging(loggingOn != fmi2False, &names)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    instantiate_with(
        std::sync::Arc::new(crate::default_backend),
        instanceName,
        fmuType,
        fmuGUID,
        fmuResourceLocation,
        functions,
        loggingOn,
    )
}

/// Stops the backend (its LCM threads are joined) before returning.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    let Some(comp) = component(c) else {
        return;
    };
    let _ = catch_unwind(AssertUnwindSafe(|| comp.instance.free()));
    comp.magic = 0;
    let boxed = Box::from_raw(c as *mut Component);
    // Dropping runs Instance::drop (backend shutdown, idempotent); never unwind into C.
    let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetupExperiment", |inst| {
        inst.setup_experiment(
            startTime,
            (stopTimeDefined != fmi2False).then_some(stopTime),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2EnterInitializationMode", |inst| {
        inst.enter_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2ExitInitializationMode", |inst| {
        inst.exit_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Terminate", |inst| inst.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Reset", |inst| inst.reset())
}

macro_rules! getter {
    ($fn_name:ident, $c_ty:ty, $method:ident, $rust_ty:ty, $from:expr) => {
        #[no_mangle]
        pub unsafe extern "C" fn $fn_name(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *mut $c_ty,
        ) -> fmi2Status {
            with_instance(c, stringify!($fn_name), |inst| {
                let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                    return inst
                        .bad_argument(stringify!($fn_name), "vr or value is null with nvr > 0");
                };
                let mut tmp: Vec<$rust_ty> = vec![Default::default(); nvr];
                let status = inst.$method(vrs, &mut tmp);
                if status == Status::Ok {
                    for (o, t) in out.iter_mut().zip(tmp) {
                        *o = $from(t);
                    }
                }
                status
            })
        }
    };
}

getter!(fmi2GetReal, fmi2Real, get_real, f64, |x| x);
getter!(fmi2GetInteger, fmi2Integer, get_integer, i32, |x| x);
getter!(
    fmi2GetBoolean,
    fmi2Boolean,
    get_boolean,
    bool,
    |b: bool| if b { fmi2True } else { fmi2False }
);

/// The returned strings stay valid until the next fmi2GetString call on this instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2GetString", |inst| {
        let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
            return inst.bad_argument("fmi2GetString", "vr or value is null with nvr > 0");
        };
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
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetReal", |inst| {
        match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vrs), Some(values)) => inst.set_real(vrs, values),
            _ => inst.bad_argument("fmi2SetReal", "vr or value is null with nvr > 0"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2SetInteger", |inst| {
        match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vrs), Some(values)) => inst.set_integer(vrs, values),
            _ => inst.bad_argument("fmi2SetInteger", "vr or value is null with nvr > 0"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2SetBoolean", |inst| {
        match (slice(vr, nvr), slice(value, nvr)) {
            (Some(vrs), Some(values)) => {
                let values: Vec<bool> = values.iter().map(|&b| b != fmi2False).collect();
                inst.set_boolean(vrs, &values)
            }
            _ => inst.bad_argument("fmi2SetBoolean", "vr or value is null with nvr > 0"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetString", |inst| {
        let (Some(vrs), Some(raw)) = (slice(vr, nvr), slice(value, nvr)) else {
            return inst.bad_argument("fmi2SetString", "vr or value is null with nvr > 0");
        };
        let mut values = Vec::with_capacity(raw.len());
        for (i, &p) in raw.iter().enumerate() {
            if p.is_null() {
                return inst.bad_argument("fmi2SetString", &format!("value[{i}] is null"));
            }
            values.push(CStr::from_ptr(p));
        }
        inst.set_string(vrs, &values)
    })
}

// ------------------------------------------------------------------ unsupported capabilities

const NO_FMU_STATE: &str =
    "canGetAndSetFMUstate = false: the simulator node's state lives in another process";
const NO_SERIALIZE: &str = "canSerializeFMUstate = false";
const NO_DERIVATIVES: &str = "providesDirectionalDerivative = false";

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    _FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2GetFMUstate", |inst| {
        inst.unsupported("fmi2GetFMUstate", NO_FMU_STATE)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, _FMUstate: fmi2FMUstate) -> fmi2Status {
    with_instance(c, "fmi2SetFMUstate", |inst| {
        inst.unsupported("fmi2SetFMUstate", NO_FMU_STATE)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    _FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2FreeFMUstate", |inst| {
        inst.unsupported("fmi2FreeFMUstate", NO_FMU_STATE)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    _FMUstate: fmi2FMUstate,
    _size: *mut usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializedFMUstateSize", |inst| {
        inst.unsupported("fmi2SerializedFMUstateSize", NO_SERIALIZE)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    _FMUstate: fmi2FMUstate,
    _serializedState: *mut fmi2Byte,
    _size: usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializeFMUstate", |inst| {
        inst.unsupported("fmi2SerializeFMUstate", NO_SERIALIZE)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    _serializedState: *const fmi2Byte,
    _size: usize,
    _FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2DeSerializeFMUstate", |inst| {
        inst.unsupported("fmi2DeSerializeFMUstate", NO_SERIALIZE)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetDirectionalDerivative", |inst| {
        inst.unsupported("fmi2GetDirectionalDerivative", NO_DERIVATIVES)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetRealInputDerivatives", |inst| {
        inst.unsupported(
            "fmi2SetRealInputDerivatives",
            "canInterpolateInputs = false (and the FMU has no Real inputs)",
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetRealOutputDerivatives", |inst| {
        inst.unsupported(
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder = 0",
        )
    })
}

// ------------------------------------------------------------------ Co-Simulation

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2DoStep", |inst| {
        inst.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2CancelStep", |inst| {
        inst.unsupported(
            "fmi2CancelStep",
            "canRunAsynchronuously = false: fmi2DoStep never returns fmi2Pending",
        )
    })
}

fn status_kind(
    inst: &mut Instance,
    function: &str,
    s: fmi2StatusKind,
) -> Result<StatusKind, Status> {
    StatusKind::from_raw(s)
        .ok_or_else(|| inst.bad_argument(function, &format!("unknown fmi2StatusKind {s}")))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    with_instance(c, "fmi2GetStatus", |inst| {
        let kind = match status_kind(inst, "fmi2GetStatus", s) {
            Ok(k) => k,
            Err(st) => return st,
        };
        let Some(out) = value.as_mut() else {
            return inst.bad_argument("fmi2GetStatus", "value is null");
        };
        let (status, v) = inst.get_status(kind);
        if status == Status::Ok {
            *out = v as fmi2Status;
        }
        status
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetRealStatus", |inst| {
        let kind = match status_kind(inst, "fmi2GetRealStatus", s) {
            Ok(k) => k,
            Err(st) => return st,
        };
        let Some(out) = value.as_mut() else {
            return inst.bad_argument("fmi2GetRealStatus", "value is null");
        };
        let (status, v) = inst.get_real_status(kind);
        if status == Status::Ok {
            *out = v;
        }
        status
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2GetIntegerStatus", |inst| {
        let kind = match status_kind(inst, "fmi2GetIntegerStatus", s) {
            Ok(k) => k,
            Err(st) => return st,
        };
        let Some(out) = value.as_mut() else {
            return inst.bad_argument("fmi2GetIntegerStatus", "value is null");
        };
        let (status, v) = inst.get_integer_status(kind);
        if status == Status::Ok {
            *out = v;
        }
        status
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2GetBooleanStatus", |inst| {
        let kind = match status_kind(inst, "fmi2GetBooleanStatus", s) {
            Ok(k) => k,
            Err(st) => return st,
        };
        let Some(out) = value.as_mut() else {
            return inst.bad_argument("fmi2GetBooleanStatus", "value is null");
        };
        let (status, v) = inst.get_boolean_status(kind);
        if status == Status::Ok {
            *out = if v { fmi2True } else { fmi2False };
        }
        status
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2GetStringStatus", |inst| {
        let kind = match status_kind(inst, "fmi2GetStringStatus", s) {
            Ok(k) => k,
            Err(st) => return st,
        };
        if value.is_null() {
            return inst.bad_argument("fmi2GetStringStatus", "value is null");
        }
        inst.get_string_status(kind)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_component_is_an_error_not_a_crash() {
        unsafe {
            assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, fmi2True), ERROR);
            assert_eq!(fmi2Terminate(std::ptr::null_mut()), ERROR);
            fmi2FreeInstance(std::ptr::null_mut());
        }
        assert_eq!(OK, 0);
    }

    #[test]
    fn version_strings() {
        let v = unsafe { CStr::from_ptr(fmi2GetVersion()) };
        assert_eq!(v.to_str(), Ok("2.0"));
        let p = unsafe { CStr::from_ptr(fmi2GetTypesPlatform()) };
        assert_eq!(p.to_str(), Ok("default"));
    }
}
