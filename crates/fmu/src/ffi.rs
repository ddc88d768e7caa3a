//! The C interface: every function of the FMI 2.0 co-simulation API (FMI 2.0.x standard,
//! `fmi2Functions.h`, `fmi2FunctionTypes.h`, `fmi2TypesPlatform.h`, "default" platform:
//! `fmi2Real` = double, `fmi2Integer` = `fmi2Boolean` = int, `fmi2ValueReference` =
//! unsigned int, `fmi2String` = const char*), exported under its unprefixed name.
//!
//! Every entry point checks its pointers, runs its body inside `catch_unwind` (no panic
//! crosses into the host; a caught panic poisons the instance, which then answers
//! `fmi2Error`), and reports every refusal through the importer's logger. The work is done
//! by the safe [`Instance`].

use crate::instance::{Instance, Refusal, Refused, Res, Snapshot};
use crate::model::{Ty, Value};
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type Fmi2Status = c_int;
const FMI2_OK: Fmi2Status = 0;
const FMI2_DISCARD: Fmi2Status = 2;
const FMI2_ERROR: Fmi2Status = 3;
const FMI2_FATAL: Fmi2Status = 4;

/// `fmi2CoSimulation` of `fmi2Type`.
const FMI2_COSIMULATION: c_int = 1;

/// `fmi2StatusKind`.
const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
const FMI2_TERMINATED: c_int = 3;

type Fmi2Component = *mut c_void;
type Fmi2FmuState = *mut c_void;
type Fmi2ValueReference = c_uint;
type Fmi2String = *const c_char;

/// `fmi2CallbackLogger` (C-variadic; called with a format that takes no argument).
type Logger =
    Option<unsafe extern "C" fn(*mut c_void, Fmi2String, Fmi2Status, Fmi2String, Fmi2String, ...)>;

/// `fmi2CallbackFunctions` (the memory and step-finished callbacks are not used:
/// `canNotUseMemoryManagementFunctions`, no asynchronous steps; they only fix the layout).
#[allow(dead_code)]
#[repr(C)]
pub struct CallbackFunctions {
    logger: Logger,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    component_environment: *mut c_void,
}

/// Tags the allocations this library hands out, to refuse a foreign pointer where one of
/// them is expected (best effort: it cannot make a dangling pointer safe).
const SLAVE_MAGIC: u64 = 0x504d_534d_2d46_4d55; // "PMSM-FMU"
const STATE_MAGIC: u64 = 0x504d_534d_2d53_5441; // "PMSM-STA"

/// What an `fmi2Component` points to.
struct Slave {
    magic: u64,
    instance: Instance,
    name: CString,
    logger: Logger,
    env: *mut c_void,
    /// A panic was caught inside a call: the instance may be inconsistent.
    poisoned: bool,
}

/// What an `fmi2FMUstate` points to.
struct StateBox {
    magic: u64,
    snapshot: Snapshot,
}

impl Slave {
    fn log(&self, status: Fmi2Status, message: &str) {
        let Some(logger) = self.logger else { return };
        let category: &CStr =
            if status == FMI2_DISCARD { c"logStatusDiscard" } else { c"logStatusError" };
        call_logger(logger, self.env, &self.name, status, category, message);
    }
}

/// Calls the importer's logger with `message` as the printf format, every `%` doubled and
/// no variadic argument (a logger that prints the format unformatted, like a plain Python
/// callback, still shows the text).
fn call_logger(
    logger: unsafe extern "C" fn(*mut c_void, Fmi2String, Fmi2Status, Fmi2String, Fmi2String, ...),
    env: *mut c_void,
    name: &CStr,
    status: Fmi2Status,
    category: &CStr,
    message: &str,
) {
    let text = CString::new(message.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
    // SAFETY: `logger` is the importer's fmi2CallbackLogger (FMI 2.0 §2.1.5), valid for the
    // life of the instance; every pointer passed is a live NUL-terminated string owned by
    // the caller, and the format has no conversion left (every `%` is doubled), so it reads
    // no variadic argument.
    unsafe { logger(env, name.as_ptr(), status, category.as_ptr(), text.as_ptr()) };
}

fn status_of(r: &Refused) -> Fmi2Status {
    match r.status {
        Refusal::Discard => FMI2_DISCARD,
        Refusal::Error => FMI2_ERROR,
    }
}

/// Runs `f` on the instance behind `c`: NULL or foreign pointers and poisoned instances give
/// `fmi2Error`, a refusal is logged and returned, a panic is caught, logged and poisons.
fn with(c: Fmi2Component, call: &str, f: impl FnOnce(&mut Slave) -> Res<()>) -> Fmi2Status {
    if c.is_null() {
        return FMI2_ERROR;
    }
    // SAFETY: FMI 2.0 §2.1.5: a non-NULL fmi2Component is the pointer fmi2Instantiate
    // returned (a leaked Box<Slave>), not yet freed, and the importer does not call into one
    // instance from two threads at once; so it is valid and uniquely borrowed for this call.
    let slave = unsafe { &mut *c.cast::<Slave>() };
    if slave.magic != SLAVE_MAGIC {
        return FMI2_ERROR;
    }
    if slave.poisoned {
        slave.log(FMI2_ERROR, &format!("{call}: the instance is unusable after an internal error"));
        return FMI2_ERROR;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *slave))) {
        Ok(Ok(())) => FMI2_OK,
        Ok(Err(r)) => {
            slave.log(status_of(&r), &r.message);
            status_of(&r)
        }
        Err(_) => {
            slave.poisoned = true;
            slave.log(
                FMI2_FATAL,
                &format!("{call}: internal error (panic caught); the instance is unusable"),
            );
            FMI2_ERROR
        }
    }
}

fn refuse<T>(message: impl Into<String>) -> Res<T> {
    Err(Refused { status: Refusal::Error, message: message.into() })
}

/// `(ptr, n)` as a slice; NULL with `n > 0` is refused.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` readable, initialised `T` that stay untouched for `'a`.
unsafe fn slice<'a, T>(ptr: *const T, n: usize, call: &str, what: &str) -> Res<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return refuse(format!("{call}: {what} is NULL with {n} elements"));
    }
    // SAFETY: non-NULL, and the caller guarantees n readable initialised elements.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// `(ptr, n)` as a mutable slice; NULL with `n > 0` is refused.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` writable `T` not aliased for `'a`.
unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, call: &str, what: &str) -> Res<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return refuse(format!("{call}: {what} is NULL with {n} elements"));
    }
    // SAFETY: non-NULL, and the caller guarantees n writable unaliased elements.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// A C string argument (NULL → `None`).
///
/// # Safety
/// A non-NULL `s` must be a NUL-terminated string valid for the call.
unsafe fn string<'a>(s: *const c_char) -> Option<&'a str> {
    if s.is_null() {
        return None;
    }
    // SAFETY: non-NULL and NUL-terminated per the caller.
    unsafe { CStr::from_ptr(s) }.to_str().ok()
}

// ---- Inquire version numbers and platform ----

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`: accepts the declared categories (refusals are always logged).
#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    _logging_on: c_int,
    n_categories: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    with(c, "fmi2SetDebugLogging", |_| {
        // SAFETY: FMI 2.0: `categories` holds `n_categories` strings.
        let cats = unsafe { slice(categories, n_categories, "fmi2SetDebugLogging", "categories") }?;
        for &cat in cats {
            // SAFETY: each category is a NUL-terminated string (FMI 2.0 §2.1.5).
            match unsafe { string(cat) } {
                Some("logStatusError" | "logStatusDiscard") => {}
                other => {
                    return refuse(format!("fmi2SetDebugLogging: unknown log category {other:?}"))
                }
            }
        }
        Ok(())
    })
}

// ---- Creation and destruction ----

/// The local path of an `fmuResourceLocation` URI (`file:///p`, `file://localhost/p`,
/// `file:/p`), percent-decoded; on Windows `file:///C:/p` is `C:/p` (RFC 8089 appendix E.2:
/// the drive letter follows the root slash).
fn resource_path(uri: &str) -> Option<std::path::PathBuf> {
    resource_path_on(uri, cfg!(windows)).map(std::path::PathBuf::from)
}

/// [`resource_path`] as a string, for Windows (`windows`) or not.
fn resource_path_on(uri: &str, windows: bool) -> Option<String> {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let path = String::from_utf8(out).ok()?;
    let b = path.as_bytes();
    if windows && b.len() >= 3 && b[0] == b'/' && b[1].is_ascii_alphabetic() && b[2] == b':' {
        return Some(path[1..].to_string());
    }
    Some(path)
}

/// `fmi2Instantiate`: reads `pmsm.toml` from the resource folder. NULL on failure (logged
/// when a logger was given).
#[no_mangle]
pub extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const CallbackFunctions,
    _visible: c_int,
    _logging_on: c_int,
) -> Fmi2Component {
    let made = catch_unwind(|| {
        if functions.is_null() {
            return None;
        }
        // SAFETY: non-NULL, and FMI 2.0 §2.1.5 makes it a valid fmi2CallbackFunctions for
        // this call; its fields are copied out.
        let (logger, env) = unsafe { ((*functions).logger, (*functions).component_environment) };
        // SAFETY: NUL-terminated strings or NULL (FMI 2.0 §2.1.5).
        let (name, guid, location) =
            unsafe { (string(instance_name), string(fmu_guid), string(fmu_resource_location)) };
        let name_c = CString::new(name.unwrap_or("")).unwrap_or_default();
        let fail = |msg: String| -> Option<Box<Slave>> {
            if let Some(l) = logger {
                call_logger(l, env, &name_c, FMI2_ERROR, c"logStatusError", &msg);
            }
            None
        };
        let Some(name) = name else { return fail("fmi2Instantiate: instanceName is NULL".into()) };
        if fmu_type != FMI2_COSIMULATION {
            return fail(format!(
                "fmi2Instantiate: fmuType = {fmu_type}: this FMU supports co-simulation (1) only"
            ));
        }
        let Some(guid) = guid else { return fail("fmi2Instantiate: fmuGUID is NULL".into()) };
        let Some(location) = location else {
            return fail("fmi2Instantiate: fmuResourceLocation is NULL".into());
        };
        let Some(dir) = resource_path(location) else {
            return fail(format!(
                "fmi2Instantiate: fmuResourceLocation {location:?} is not a file: URI"
            ));
        };
        let file = dir.join("pmsm.toml");
        let text = match std::fs::read_to_string(&file) {
            Ok(t) => t,
            Err(e) => return fail(format!("fmi2Instantiate: cannot read {}: {e}", file.display())),
        };
        match Instance::new(&text, guid) {
            Ok(instance) => Some(Box::new(Slave {
                magic: SLAVE_MAGIC,
                instance,
                name: CString::new(name).unwrap_or_default(),
                logger,
                env,
                poisoned: false,
            })),
            Err(e) => fail(format!("fmi2Instantiate: {e}")),
        }
    });
    match made {
        Ok(Some(b)) => Box::into_raw(b).cast(),
        _ => std::ptr::null_mut(),
    }
}

/// `fmi2FreeInstance`.
#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| {
        // SAFETY: as in `with`: a live pointer from fmi2Instantiate; checked by its tag.
        let tagged = unsafe { (*c.cast::<Slave>()).magic == SLAVE_MAGIC };
        if tagged {
            // SAFETY: the pointer came from Box::into_raw in fmi2Instantiate and FMI forbids
            // any use of it after fmi2FreeInstance, so ownership returns to the Box here. The
            // tag is cleared first so that a (forbidden) second free is refused while the
            // allocator has not reused the memory.
            unsafe {
                (*c.cast::<Slave>()).magic = 0;
                drop(Box::from_raw(c.cast::<Slave>()));
            }
        }
    });
}

// ---- Initialisation, termination, reset ----

/// `fmi2SetupExperiment` (the tolerance is not used: fixed-step model).
#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: c_int,
    stop_time: f64,
) -> Fmi2Status {
    with(c, "fmi2SetupExperiment", |s| {
        s.instance.setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))
    })
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2EnterInitializationMode", |s| s.instance.enter_initialization())
}

/// `fmi2ExitInitializationMode`.
#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2ExitInitializationMode", |s| s.instance.exit_initialization())
}

/// `fmi2Terminate`.
#[no_mangle]
pub extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2Terminate", |s| s.instance.terminate())
}

/// `fmi2Reset`.
#[no_mangle]
pub extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2Reset", |s| {
        s.instance.reset();
        Ok(())
    })
}

// ---- Getting and setting variable values ----

/// The shared body of `fmi2Get{Real,Integer,Boolean}`.
fn get<T>(
    c: Fmi2Component,
    call: &str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    ty: Ty,
    conv: fn(Value) -> T,
) -> Fmi2Status {
    with(c, call, |s| {
        // SAFETY: FMI 2.0 §2.1.7: `vr` holds `nvr` value references and `value` has room for
        // `nvr` values; the two arrays do not overlap.
        let (vrs, out) =
            unsafe { (slice(vr, nvr, call, "vr")?, slice_mut(value, nvr, call, "value")?) };
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            *o = conv(s.instance.get(r, ty, call)?);
        }
        Ok(())
    })
}

/// The shared body of `fmi2Set{Real,Integer,Boolean}`.
fn set<T: Copy>(
    c: Fmi2Component,
    call: &str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const T,
    conv: fn(T) -> Value,
) -> Fmi2Status {
    with(c, call, |s| {
        // SAFETY: FMI 2.0 §2.1.7: `vr` and `value` each hold `nvr` elements.
        let (vrs, vals) =
            unsafe { (slice(vr, nvr, call, "vr")?, slice(value, nvr, call, "value")?) };
        let values: Vec<Value> = vals.iter().map(|&v| conv(v)).collect();
        s.instance.set(vrs, &values, call)
    })
}

fn real(v: Value) -> f64 {
    match v {
        Value::Real(x) => x,
        _ => f64::NAN,
    }
}

fn integer(v: Value) -> c_int {
    match v {
        Value::Integer(i) => i,
        _ => 0,
    }
}

fn boolean(v: Value) -> c_int {
    match v {
        Value::Boolean(b) => c_int::from(b),
        _ => 0,
    }
}

/// `fmi2GetReal`.
#[no_mangle]
pub extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    get(c, "fmi2GetReal", vr, nvr, value, Ty::Real, real)
}

/// `fmi2GetInteger`.
#[no_mangle]
pub extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    get(c, "fmi2GetInteger", vr, nvr, value, Ty::Integer, integer)
}

/// `fmi2GetBoolean`.
#[no_mangle]
pub extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    get(c, "fmi2GetBoolean", vr, nvr, value, Ty::Boolean, boolean)
}

/// `fmi2GetString`: the model has no String variables.
#[no_mangle]
pub extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    _value: *mut Fmi2String,
) -> Fmi2Status {
    no_strings(c, "fmi2GetString", vr, nvr)
}

/// `fmi2SetReal`.
#[no_mangle]
pub extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    set(c, "fmi2SetReal", vr, nvr, value, Value::Real)
}

/// `fmi2SetInteger`.
#[no_mangle]
pub extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const c_int,
) -> Fmi2Status {
    set(c, "fmi2SetInteger", vr, nvr, value, Value::Integer)
}

/// `fmi2SetBoolean`.
#[no_mangle]
pub extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const c_int,
) -> Fmi2Status {
    set(c, "fmi2SetBoolean", vr, nvr, value, |b| Value::Boolean(b != 0))
}

/// `fmi2SetString`: the model has no String variables.
#[no_mangle]
pub extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    _value: *const Fmi2String,
) -> Fmi2Status {
    no_strings(c, "fmi2SetString", vr, nvr)
}

fn no_strings(
    c: Fmi2Component,
    call: &str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
) -> Fmi2Status {
    with(c, call, |_| {
        // SAFETY: FMI 2.0 §2.1.7: `vr` holds `nvr` value references.
        match unsafe { slice(vr, nvr, call, "vr") }?.first() {
            None => Ok(()),
            Some(r) => refuse(format!(
                "{call}: unknown value reference {r} (this FMU has no String variables)"
            )),
        }
    })
}

// ---- FMU state ----

/// `*state` as this library's state box, or a refusal.
///
/// # Safety
/// A non-NULL `state` must be a pointer fmi2GetFMUstate or fmi2DeSerializeFMUstate returned
/// and fmi2FreeFMUstate has not freed (FMI 2.0 §2.1.8).
unsafe fn state_box<'a>(state: Fmi2FmuState, call: &str) -> Res<&'a mut StateBox> {
    if state.is_null() {
        return refuse(format!("{call}: FMUstate is NULL"));
    }
    // SAFETY: per the caller, a live leaked Box<StateBox>, not used concurrently.
    let b = unsafe { &mut *state.cast::<StateBox>() };
    if b.magic != STATE_MAGIC {
        return refuse(format!("{call}: FMUstate was not made by this FMU"));
    }
    Ok(b)
}

/// `fmi2GetFMUstate`: a new state, or overwrites `*state` if it is one already.
#[no_mangle]
pub extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    with(c, "fmi2GetFMUstate", |s| {
        if state.is_null() {
            return refuse("fmi2GetFMUstate: FMUstate* is NULL");
        }
        let snapshot = s.instance.get_state()?;
        // SAFETY: `state` is a non-NULL fmi2FMUstate* owned by the caller (FMI 2.0 §2.1.8).
        let current = unsafe { *state };
        if current.is_null() {
            let b = Box::new(StateBox { magic: STATE_MAGIC, snapshot });
            // SAFETY: as above; the new state is handed to the caller.
            unsafe { *state = Box::into_raw(b).cast() };
        } else {
            // SAFETY: a non-NULL *state on entry is a previous state of this FMU (§2.1.8).
            unsafe { state_box(current, "fmi2GetFMUstate") }?.snapshot = snapshot;
        }
        Ok(())
    })
}

/// `fmi2SetFMUstate`.
#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    with(c, "fmi2SetFMUstate", |s| {
        // SAFETY: `state` comes from fmi2GetFMUstate/fmi2DeSerializeFMUstate (§2.1.8).
        let b = unsafe { state_box(state, "fmi2SetFMUstate") }?;
        s.instance.set_state(&b.snapshot)
    })
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL (NULL: nothing to do).
#[no_mangle]
pub extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    with(c, "fmi2FreeFMUstate", |_| {
        if state.is_null() {
            return refuse("fmi2FreeFMUstate: FMUstate* is NULL");
        }
        // SAFETY: a non-NULL fmi2FMUstate* owned by the caller (§2.1.8).
        let current = unsafe { *state };
        if current.is_null() {
            return Ok(());
        }
        // SAFETY: a state of this FMU per §2.1.8, checked by its tag.
        unsafe { state_box(current, "fmi2FreeFMUstate") }?.magic = 0;
        // SAFETY: made by Box::into_raw in this library and, per §2.1.8, not used after
        // fmi2FreeFMUstate; the caller's pointer is cleared.
        unsafe {
            drop(Box::from_raw(current.cast::<StateBox>()));
            *state = std::ptr::null_mut();
        }
        Ok(())
    })
}

/// `fmi2SerializedFMUstateSize`.
#[no_mangle]
pub extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    with(c, "fmi2SerializedFMUstateSize", |s| {
        // SAFETY: a state of this FMU (§2.1.8).
        let b = unsafe { state_box(state, "fmi2SerializedFMUstateSize") }?;
        if size.is_null() {
            return refuse("fmi2SerializedFMUstateSize: size is NULL");
        }
        let n = s.instance.serialize(&b.snapshot).len();
        // SAFETY: non-NULL size_t* of the caller.
        unsafe { *size = n };
        Ok(())
    })
}

/// `fmi2SerializeFMUstate`.
#[no_mangle]
pub extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut c_char,
    size: usize,
) -> Fmi2Status {
    with(c, "fmi2SerializeFMUstate", |s| {
        // SAFETY: a state of this FMU (§2.1.8).
        let b = unsafe { state_box(state, "fmi2SerializeFMUstate") }?;
        let data = s.instance.serialize(&b.snapshot);
        if size < data.len() {
            return refuse(format!(
                "fmi2SerializeFMUstate: size {size} < {} bytes needed",
                data.len()
            ));
        }
        // SAFETY: the caller provides `size` writable bytes (§2.1.8).
        let out = unsafe {
            slice_mut(bytes.cast::<u8>(), data.len(), "fmi2SerializeFMUstate", "serializedState")
        }?;
        out.copy_from_slice(&data);
        Ok(())
    })
}

/// `fmi2DeSerializeFMUstate`: a new state (replayed from the serialised log).
#[no_mangle]
pub extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    bytes: *const c_char,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    with(c, "fmi2DeSerializeFMUstate", |s| {
        if state.is_null() {
            return refuse("fmi2DeSerializeFMUstate: FMUstate* is NULL");
        }
        // SAFETY: the caller provides `size` readable bytes (§2.1.8).
        let data = unsafe {
            slice(bytes.cast::<u8>(), size, "fmi2DeSerializeFMUstate", "serializedState")
        }?;
        let snapshot = s.instance.deserialize(data)?;
        let b = Box::new(StateBox { magic: STATE_MAGIC, snapshot });
        // SAFETY: non-NULL fmi2FMUstate* of the caller; the new state is handed over.
        unsafe { *state = Box::into_raw(b).cast() };
        Ok(())
    })
}

/// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative="false"`).
#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _unknown: *const Fmi2ValueReference,
    _n_unknown: usize,
    _known: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Fmi2Status {
    with(c, "fmi2GetDirectionalDerivative", |_| {
        refuse("fmi2GetDirectionalDerivative: not provided by this FMU")
    })
}

// ---- Co-simulation ----

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    with(c, "fmi2SetRealInputDerivatives", |_| {
        refuse(
            "fmi2SetRealInputDerivatives: inputs are held over a step (canInterpolateInputs=false)",
        )
    })
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    with(c, "fmi2GetRealOutputDerivatives", |_| {
        refuse("fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)")
    })
}

/// `fmi2DoStep`: `communicationStepSize` must be a whole number of T_s.
#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: c_int,
) -> Fmi2Status {
    with(c, "fmi2DoStep", |s| {
        s.instance.do_step(current_communication_point, communication_step_size)
    })
}

/// `fmi2CancelStep`: steps are never asynchronous.
#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2CancelStep", |_| refuse("fmi2CancelStep: fmi2DoStep never returns fmi2Pending"))
}

/// `fmi2GetStatus`: no asynchronous step, so no status to ask for.
#[no_mangle]
pub extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2Status,
) -> Fmi2Status {
    status_query(c, "fmi2GetStatus")
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` is the instance's time.
#[no_mangle]
pub extern "C" fn fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut f64) -> Fmi2Status {
    let mut st = FMI2_OK;
    let r = with(c, "fmi2GetRealStatus", |s| {
        if kind != FMI2_LAST_SUCCESSFUL_TIME || value.is_null() {
            st = FMI2_DISCARD;
            return Err(Refused {
                status: Refusal::Discard,
                message: format!("fmi2GetRealStatus: status kind {kind} not provided"),
            });
        }
        // SAFETY: non-NULL fmi2Real* of the caller.
        unsafe { *value = s.instance.last_successful_time() };
        Ok(())
    });
    if r == FMI2_OK {
        st
    } else {
        r
    }
}

/// `fmi2GetIntegerStatus`: nothing to report.
#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    status_query(c, "fmi2GetIntegerStatus")
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` is always false (the slave never ends a run
/// on its own).
#[no_mangle]
pub extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut c_int,
) -> Fmi2Status {
    with(c, "fmi2GetBooleanStatus", |_| {
        if kind != FMI2_TERMINATED || value.is_null() {
            return Err(Refused {
                status: Refusal::Discard,
                message: format!("fmi2GetBooleanStatus: status kind {kind} not provided"),
            });
        }
        // SAFETY: non-NULL fmi2Boolean* of the caller.
        unsafe { *value = 0 };
        Ok(())
    })
}

/// `fmi2GetStringStatus`: nothing to report.
#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2String,
) -> Fmi2Status {
    status_query(c, "fmi2GetStringStatus")
}

fn status_query(c: Fmi2Component, call: &str) -> Fmi2Status {
    with(c, call, |_| {
        Err(Refused {
            status: Refusal::Discard,
            message: format!("{call}: no asynchronous step, nothing to report"),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::resource_path_on;

    #[test]
    fn resource_uris_become_local_paths_on_linux_and_windows() {
        let linux = |u| resource_path_on(u, false);
        let win = |u| resource_path_on(u, true);
        assert_eq!(linux("file:///tmp/x%20y/resources").as_deref(), Some("/tmp/x y/resources"));
        assert_eq!(linux("file://localhost/tmp/r").as_deref(), Some("/tmp/r"));
        assert_eq!(linux("file:/tmp/r").as_deref(), Some("/tmp/r"));
        assert_eq!(
            win("file:///C:/Users/a%20b/resources").as_deref(),
            Some("C:/Users/a b/resources")
        );
        assert_eq!(win("file:/D:/r").as_deref(), Some("D:/r"));
        assert_eq!(win("file:///tmp/r").as_deref(), Some("/tmp/r"));
        assert_eq!(linux("http://x/r"), None);
    }
}
