//! The C shell: the 44 `fmi2*` functions of FMI 2.0 Co-Simulation and
//! Model Exchange with the signatures of `fmi2FunctionTypes.h`.
//!
//! Generic, thin and mechanical, written once for every unit: null checks,
//! slices from pointers, the allowed-state mask of each function, every
//! body under [`std::panic::catch_unwind`] (a panic becomes fmi2Fatal with
//! a logged message), and one mapping of [`crate::Error`] to fmi2Status
//! ([`map_error`]) — all in [`crate::fmi2::generic`]. `fmi2Instantiate`
//! picks the unit by the GUID ([`crate::fmi2::units`]); every other
//! function calls the unit's [`Unit`](crate::fmi2::generic::Unit) methods.
//! There is no global mutable state: the instance is a `Box<Component>`
//! behind `fmi2Component`.
//!
//! Both interfaces are implemented: `fmi2Instantiate` with
//! `fmi2ModelExchange` creates a Model Exchange instance (continuous
//! states: [`crate::model::exchange`]); a function of the other interface
//! is an illegal call in its state machine (fmi2Error, logged). Model
//! Exchange has no event indicators and never asks for an event.
//!
//! After a step that returns fmi2Discard the instance stays in the
//! step-complete state with the state of the last communication point, so a
//! master can retry with a smaller step.
#![allow(non_snake_case, non_camel_case_types, non_upper_case_globals)]
// The exported functions are safe `extern "C" fn`s by the FMI 2.0 ABI; the
// pointers they receive are valid by the importer's side of the FMI contract
// (each dereference is in an `unsafe` block with its SAFETY comment).
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use crate::error::Error;
pub use crate::fmi2::generic::component::{
    call, map_error, null, panic_message, resource_folder, slice, slice_mut, string, unsupported,
    Component,
};
use crate::fmi2::generic::logging::{
    log_to, Logger, CAT_ERROR, CAT_EVENTS, CAT_SOLVER, LOG_CATEGORIES,
};
use crate::fmi2::generic::mask::*;
pub use crate::fmi2::generic::types::*;
use crate::fmi2::generic::unit::{BaseType, UnitState};
use crate::fmi2::generic::{Interface, State};
use crate::fmi2::units;
use crate::model::Scalar;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

// ---------------------------------------------------------------------------
// Inquire platform and version, logging.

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

/// `fmi2SetDebugLogging`: `nCategories` = 0 switches all categories;
/// otherwise each named one (`logAll`: all).
#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    call(c, "fmi2SetDebugLogging", ANY_BUT_FATAL, |comp| {
        let on = loggingOn != fmi2False;
        // SAFETY: the importer passes nCategories strings.
        let cats = unsafe { slice(categories, nCategories, "categories")? };
        let mut enabled = comp.log.enabled.clone();
        if cats.is_empty() {
            enabled.iter_mut().for_each(|e| *e = on);
        }
        for &p in cats {
            // SAFETY: each category is a NUL-terminated string.
            let name = unsafe { string(p, "category")? };
            if name == "logAll" {
                enabled.iter_mut().for_each(|e| *e = on);
                continue;
            }
            let k = LOG_CATEGORIES
                .iter()
                .position(|c| c.name == name)
                .ok_or_else(|| {
                    Error::invalid("category", &name, "a log category of modelDescription.xml")
                })?;
            enabled[k] = on;
        }
        comp.log.enabled = enabled;
        Ok(fmi2OK)
    })
}

// ---------------------------------------------------------------------------
// Creation and destruction.

/// `fmi2Instantiate`: Co-Simulation or Model Exchange; checks the GUID, the
/// instance name and the callbacks; NULL with a logged reason on a mismatch.
#[no_mangle]
pub extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let _ = visible;
    let result = catch_unwind(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-null; the importer passes a valid fmi2CallbackFunctions
        // that outlives the instance (FMI 2.0, 2.1.5).
        let f = unsafe { &*functions };
        let (logger, env) = (f.logger, f.componentEnvironment);
        let fallback = c"?".to_owned();
        // SAFETY: instanceName is NULL or a NUL-terminated string.
        let name = match unsafe { string(instanceName, "instanceName") } {
            Ok(n) if !n.is_empty() => n,
            _ => {
                log_to(
                    logger,
                    env,
                    &fallback,
                    fmi2Error,
                    CAT_ERROR,
                    "fmi2Instantiate: missing or empty instanceName",
                );
                return std::ptr::null_mut();
            }
        };
        let cname = CString::new(name).expect("from a C string");
        let fail = |msg: String| {
            log_to(
                logger,
                env,
                &cname,
                fmi2Error,
                CAT_ERROR,
                &format!("fmi2Instantiate: {msg}"),
            );
            std::ptr::null_mut()
        };
        if logger.is_none() {
            return std::ptr::null_mut();
        }
        // SAFETY: fmuGUID is NULL or a NUL-terminated string.
        let guid = match unsafe { string(fmuGUID, "fmuGUID") } {
            Ok(g) => g,
            Err(e) => return fail(e.to_string()),
        };
        let Some(unit) = units::by_guid(&guid) else {
            let known: Vec<&str> = units::UNITS.iter().map(|u| u.guid).collect();
            return fail(format!(
                "GUID mismatch: the importer passed {guid}, this FMU is {}",
                known.join(" or ")
            ));
        };
        let interface = match fmuType {
            fmi2CoSimulation if unit.co_simulation => Interface::CoSimulation,
            fmi2ModelExchange if unit.model_exchange => Interface::ModelExchange,
            other => {
                return fail(format!(
                    "fmuType {other} is not an interface of {}",
                    unit.name
                ))
            }
        };
        let resources = if fmuResourceLocation.is_null() {
            None
        } else {
            // SAFETY: non-null and NUL-terminated.
            match unsafe { string(fmuResourceLocation, "fmuResourceLocation") } {
                Ok(uri) if uri.is_empty() => None,
                Ok(uri) => match resource_folder(&uri) {
                    Some(p) => Some(p),
                    None => return fail(format!("fmuResourceLocation {uri:?} is not a file: URI")),
                },
                Err(e) => return fail(e.to_string()),
            }
        };
        let on = loggingOn != fmi2False;
        let comp = Box::new(Component {
            state: State::Instantiated,
            interface,
            log: Logger::new(cname.clone(), logger, env, on),
            unit: (unit.instantiate)(interface, resources),
            strings: Vec::new(),
            fmu_states: Vec::new(),
        });
        comp.log.log(
            fmi2OK,
            CAT_EVENTS,
            match interface {
                Interface::CoSimulation => "fmi2Instantiate: Co-Simulation instance created",
                Interface::ModelExchange => "fmi2Instantiate: Model Exchange instance created",
            },
        );
        Box::into_raw(comp) as fmi2Component
    });
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` is the Box::into_raw of fmi2Instantiate, freed only here.
    let comp = unsafe { Box::from_raw(c as *mut Component) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(comp)));
}

// ---------------------------------------------------------------------------
// Initialisation, termination, reset.

/// `fmi2SetupExperiment`.
#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    let _ = (toleranceDefined, tolerance);
    call(c, "fmi2SetupExperiment", I, |comp| {
        let stop = (stopTimeDefined != fmi2False).then_some(stopTime);
        comp.unit.setup_experiment(startTime, stop)?;
        Ok(fmi2OK)
    })
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2EnterInitializationMode", I, |comp| {
        comp.state = State::InitializationMode;
        comp.log.log(fmi2OK, CAT_EVENTS, "initialization mode");
        Ok(fmi2OK)
    })
}

/// `fmi2ExitInitializationMode`: builds the model from the parameters.
#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2ExitInitializationMode", N, |comp| {
        comp.unit.exit_initialization()?;
        comp.state = State::stepping(comp.interface);
        comp.log.log(
            fmi2OK,
            CAT_EVENTS,
            "model built; step mode (CS) or event mode (ME)",
        );
        Ok(fmi2OK)
    })
}

/// `fmi2Terminate`: from step mode (Co-Simulation) or event and
/// continuous-time mode (Model Exchange); not after a call returned
/// fmi2Error (FMI 2.0's state machine allows only the getters, `fmi2Reset`
/// and `fmi2FreeInstance` then).
#[no_mangle]
pub extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2Terminate", S | EV | CT, |comp| {
        comp.state = State::Terminated;
        comp.log.log(fmi2OK, CAT_EVENTS, "terminated");
        Ok(fmi2OK)
    })
}

/// `fmi2Reset`: start values, time 0, state Instantiated.
#[no_mangle]
pub extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2Reset", ANY_BUT_FATAL, |comp| {
        comp.unit.reset();
        comp.state = State::Instantiated;
        comp.log.log(fmi2OK, CAT_EVENTS, "reset");
        Ok(fmi2OK)
    })
}

// ---------------------------------------------------------------------------
// Getting and setting variable values.

fn get_values<T: Copy>(
    c: fmi2Component,
    function: &str,
    base: BaseType,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    convert: impl Fn(Scalar) -> T,
) -> fmi2Status {
    call(c, function, GETTERS, |comp| {
        // SAFETY: the importer passes nvr value references and nvr values.
        let vrs = unsafe { slice(vr, nvr, "vr")? };
        // SAFETY: as above.
        let out = unsafe { slice_mut(value, nvr, "value")? };
        for (v, o) in vrs.iter().zip(out.iter_mut()) {
            *o = convert(comp.unit.get(base, *v)?);
        }
        Ok(fmi2OK)
    })
}

fn set_values<T: Copy>(
    c: fmi2Component,
    function: &str,
    base: BaseType,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    convert: impl Fn(T) -> crate::Result<Scalar>,
) -> fmi2Status {
    call(c, function, SETTERS, |comp| {
        // SAFETY: the importer passes nvr value references and nvr values.
        let vrs = unsafe { slice(vr, nvr, "vr")? };
        // SAFETY: as above.
        let vals = unsafe { slice(value, nvr, "value")? };
        for (v, x) in vrs.iter().zip(vals) {
            let state = comp.state;
            comp.unit.set(base, *v, convert(*x)?, state)?;
        }
        Ok(fmi2OK)
    })
}

/// `fmi2GetReal`.
#[no_mangle]
pub extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    get_values(
        c,
        "fmi2GetReal",
        BaseType::Real,
        vr,
        nvr,
        value,
        |s| match s {
            Scalar::Real(x) => x,
            _ => f64::NAN,
        },
    )
}

/// `fmi2GetInteger`.
#[no_mangle]
pub extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    get_values(
        c,
        "fmi2GetInteger",
        BaseType::Integer,
        vr,
        nvr,
        value,
        |s| match s {
            Scalar::Integer(x) => x,
            _ => 0,
        },
    )
}

/// `fmi2GetBoolean`.
#[no_mangle]
pub extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    get_values(
        c,
        "fmi2GetBoolean",
        BaseType::Boolean,
        vr,
        nvr,
        value,
        |s| match s {
            Scalar::Boolean(true) => fmi2True,
            _ => fmi2False,
        },
    )
}

/// `fmi2GetString`: the strings stay valid until the next call on the
/// instance.
#[no_mangle]
pub extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    call(c, "fmi2GetString", GETTERS, |comp| {
        // SAFETY: the importer passes nvr value references and nvr values.
        let vrs = unsafe { slice(vr, nvr, "vr")? };
        // SAFETY: as above.
        let out = unsafe { slice_mut(value, nvr, "value")? };
        let mut strings = Vec::with_capacity(nvr);
        for v in vrs {
            let s = match comp.unit.get(BaseType::String, *v)? {
                Scalar::String(s) => s,
                _ => String::new(),
            };
            strings.push(CString::new(s.replace('\0', " ")).expect("no NUL"));
        }
        for (o, s) in out.iter_mut().zip(&strings) {
            *o = s.as_ptr();
        }
        comp.strings = strings;
        Ok(fmi2OK)
    })
}

/// `fmi2SetReal`.
#[no_mangle]
pub extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    set_values(c, "fmi2SetReal", BaseType::Real, vr, nvr, value, |x| {
        Ok(Scalar::Real(x))
    })
}

/// `fmi2SetInteger`.
#[no_mangle]
pub extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    set_values(
        c,
        "fmi2SetInteger",
        BaseType::Integer,
        vr,
        nvr,
        value,
        |x| Ok(Scalar::Integer(x)),
    )
}

/// `fmi2SetBoolean`.
#[no_mangle]
pub extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    set_values(
        c,
        "fmi2SetBoolean",
        BaseType::Boolean,
        vr,
        nvr,
        value,
        |x| Ok(Scalar::Boolean(x != fmi2False)),
    )
}

/// `fmi2SetString`.
#[no_mangle]
pub extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    set_values(c, "fmi2SetString", BaseType::String, vr, nvr, value, |p| {
        // SAFETY: each value is a NUL-terminated string.
        Ok(Scalar::String(unsafe { string(p, "value")? }))
    })
}

// ---------------------------------------------------------------------------
// FMU state.

/// `fmi2GetFMUstate`: a new state, or overwrites `*FMUstate` if not NULL.
#[no_mangle]
pub extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    call(c, "fmi2GetFMUstate", ANY_BUT_FATAL, |comp| {
        if FMUstate.is_null() {
            return Err(null("FMUstate"));
        }
        let s = comp.unit.get_state()?;
        // SAFETY: FMUstate is a valid pointer to an fmi2FMUstate, which is
        // NULL or a state made by this library (Box<UnitState>).
        unsafe { store_state(comp, FMUstate, s)? };
        comp.log.log(fmi2OK, CAT_EVENTS, "FMU state saved");
        Ok(fmi2OK)
    })
}

/// `fmi2SetFMUstate`.
#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    call(c, "fmi2SetFMUstate", ANY_BUT_FATAL, |comp| {
        if FMUstate.is_null() {
            return Err(null("FMUstate"));
        }
        // SAFETY: a non-null fmi2FMUstate is a live Box<UnitState> of this library.
        let s = unsafe { &**(FMUstate as *const UnitState) };
        let initialised = comp.unit.set_state(s)?;
        if initialised || matches!(comp.state, State::Error | State::Terminated) {
            comp.state = State::stepping(comp.interface);
        }
        comp.log.log(fmi2OK, CAT_EVENTS, "FMU state restored");
        Ok(fmi2OK)
    })
}

/// `fmi2FreeFMUstate`: frees a state of this instance and sets
/// `*FMUstate` to NULL; a state that is not one of this instance's (of
/// another instance, or already freed) is refused with fmi2Error rather
/// than freed twice.
#[no_mangle]
pub extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    call(c, "fmi2FreeFMUstate", ANY_BUT_FATAL, |comp| {
        if FMUstate.is_null() {
            return Ok(fmi2OK);
        }
        // SAFETY: FMUstate is a valid pointer to an fmi2FMUstate.
        let p = unsafe { *FMUstate } as *mut UnitState;
        if p.is_null() {
            return Ok(fmi2OK);
        }
        let Some(k) = comp.fmu_states.iter().position(|&q| q == p) else {
            return Err(Error::invalid(
                "FMUstate",
                format!("{p:p}"),
                "a state made by fmi2GetFMUstate or fmi2DeSerializeFMUstate of this instance and not yet freed",
            ));
        };
        comp.fmu_states.swap_remove(k);
        // SAFETY: a live Box<UnitState> of this instance (listed in
        // fmu_states, now removed), freed once; then *FMUstate is NULL.
        unsafe {
            drop(Box::from_raw(p));
            *FMUstate = std::ptr::null_mut();
        }
        Ok(fmi2OK)
    })
}

/// `fmi2SerializedFMUstateSize`.
#[no_mangle]
pub extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    call(c, "fmi2SerializedFMUstateSize", ANY_BUT_FATAL, |comp| {
        if FMUstate.is_null() || size.is_null() {
            return Err(null("FMUstate or size"));
        }
        // SAFETY: a live Box<UnitState> of this library; `size` is writable.
        unsafe {
            let s = &**(FMUstate as *const UnitState);
            *size = comp.unit.serialize_state(s)?.len();
        }
        Ok(fmi2OK)
    })
}

/// `fmi2SerializeFMUstate`.
#[no_mangle]
pub extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    call(c, "fmi2SerializeFMUstate", ANY_BUT_FATAL, |comp| {
        if FMUstate.is_null() {
            return Err(null("FMUstate"));
        }
        // SAFETY: a live Box<UnitState> of this library.
        let s = unsafe { &**(FMUstate as *const UnitState) };
        let bytes = comp.unit.serialize_state(s)?;
        if size < bytes.len() {
            return Err(Error::invalid(
                "size",
                size,
                format!("at least fmi2SerializedFMUstateSize = {}", bytes.len()),
            ));
        }
        // SAFETY: the importer passes `size` writable bytes.
        let out = unsafe { slice_mut(serializedState as *mut u8, bytes.len(), "serializedState")? };
        out.copy_from_slice(&bytes);
        Ok(fmi2OK)
    })
}

/// `fmi2DeSerializeFMUstate`: a blob of another model, version or a
/// corrupted one gives fmi2Error.
#[no_mangle]
pub extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    call(c, "fmi2DeSerializeFMUstate", ANY_BUT_FATAL, |comp| {
        if FMUstate.is_null() {
            return Err(null("FMUstate"));
        }
        // SAFETY: the importer passes `size` readable bytes.
        let bytes = unsafe { slice(serializedState as *const u8, size, "serializedState")? };
        let s = comp.unit.deserialize_state(bytes)?;
        // SAFETY: FMUstate is a valid pointer to NULL or to a Box<UnitState>.
        unsafe { store_state(comp, FMUstate, s)? };
        Ok(fmi2OK)
    })
}

/// `fmi2GetDirectionalDerivative`: unknowns are Real outputs, knowns the
/// input `blade_force`; from the finite-element tangent.
#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    call(c, "fmi2GetDirectionalDerivative", S | T | EV | CT, |comp| {
        // SAFETY: the importer passes arrays of the given lengths.
        let (unknown, known, seed, out) = unsafe {
            (
                slice(vUnknown_ref, nUnknown, "vUnknown_ref")?,
                slice(vKnown_ref, nKnown, "vKnown_ref")?,
                slice(dvKnown, nKnown, "dvKnown")?,
                slice_mut(dvUnknown, nUnknown, "dvUnknown")?,
            )
        };
        let d = comp.unit.directional_derivative(unknown, known, seed)?;
        out.copy_from_slice(&d);
        Ok(fmi2OK)
    })
}

// ---------------------------------------------------------------------------
// Co-Simulation.

/// `fmi2SetRealInputDerivatives`: not supported (canInterpolateInputs is
/// false).
#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let _ = (vr, nvr, order, value);
    unsupported(c, "fmi2SetRealInputDerivatives")
}

/// `fmi2GetRealOutputDerivatives`: not supported (maxOutputDerivativeOrder
/// is 0).
#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    let _ = (vr, nvr, order, value);
    unsupported(c, "fmi2GetRealOutputDerivatives")
}

/// `fmi2DoStep`: fmi2Discard with the last communication point's state kept
/// when the step does not converge.
#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let _ = noSetFMUStatePriorToCurrentPoint;
    call(c, "fmi2DoStep", S, |comp| {
        comp.unit
            .do_step(currentCommunicationPoint, communicationStepSize)?;
        comp.log.log(
            fmi2OK,
            CAT_SOLVER,
            &format!("step to t = {} s done", comp.unit.time()),
        );
        Ok(fmi2OK)
    })
}

/// `fmi2CancelStep`: doStep never returns fmi2Pending, so there is nothing
/// to cancel.
#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsupported(c, "fmi2CancelStep")
}

/// `fmi2GetStatus`: fmi2DoStepStatus is always fmi2OK (no asynchronous
/// steps).
#[no_mangle]
pub extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    call(c, "fmi2GetStatus", GETTERS, |_| {
        if value.is_null() {
            return Err(null("value"));
        }
        if s != fmi2DoStepStatus {
            return Err(Error::invalid("fmi2StatusKind", s, "fmi2DoStepStatus"));
        }
        // SAFETY: non-null and writable.
        unsafe { *value = fmi2OK };
        Ok(fmi2OK)
    })
}

/// `fmi2GetRealStatus`: fmi2LastSuccessfulTime.
#[no_mangle]
pub extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    call(c, "fmi2GetRealStatus", GETTERS, |comp| {
        if value.is_null() {
            return Err(null("value"));
        }
        if s != fmi2LastSuccessfulTime {
            return Err(Error::invalid(
                "fmi2StatusKind",
                s,
                "fmi2LastSuccessfulTime",
            ));
        }
        // SAFETY: non-null and writable.
        unsafe { *value = comp.unit.time() };
        Ok(fmi2OK)
    })
}

/// `fmi2GetIntegerStatus`: no integer status kinds.
#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    let _ = (s, value);
    unsupported(c, "fmi2GetIntegerStatus")
}

/// `fmi2GetBooleanStatus`: fmi2Terminated is always false (the slave never
/// asks to end the simulation).
#[no_mangle]
pub extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    call(c, "fmi2GetBooleanStatus", GETTERS, |_| {
        if value.is_null() {
            return Err(null("value"));
        }
        if s != fmi2Terminated {
            return Err(Error::invalid("fmi2StatusKind", s, "fmi2Terminated"));
        }
        // SAFETY: non-null and writable.
        unsafe { *value = fmi2False };
        Ok(fmi2OK)
    })
}

/// `fmi2GetStringStatus`: not supported (no fmi2PendingStatus).
#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    let _ = (s, value);
    unsupported(c, "fmi2GetStringStatus")
}

// ---------------------------------------------------------------------------
// Model Exchange.

/// `fmi2EnterEventMode` (Model Exchange): from continuous-time or event
/// mode.
#[no_mangle]
pub extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2EnterEventMode", EV | CT, |comp| {
        comp.state = State::EventMode;
        comp.log.log(fmi2OK, CAT_EVENTS, "event mode");
        Ok(fmi2OK)
    })
}

/// `fmi2NewDiscreteStates` (Model Exchange): the model has no discrete
/// states and no time or state events; nothing changes and no further
/// iteration is needed.
#[no_mangle]
pub extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    fmi2eventInfo: *mut fmi2EventInfo,
) -> fmi2Status {
    call(c, "fmi2NewDiscreteStates", EV, |_| {
        if fmi2eventInfo.is_null() {
            return Err(null("fmi2eventInfo"));
        }
        // SAFETY: non-null and writable by the importer's contract.
        unsafe {
            *fmi2eventInfo = fmi2EventInfo {
                newDiscreteStatesNeeded: fmi2False,
                terminateSimulation: fmi2False,
                nominalsOfContinuousStatesChanged: fmi2False,
                valuesOfContinuousStatesChanged: fmi2False,
                nextEventTimeDefined: fmi2False,
                nextEventTime: 0.0,
            };
        }
        Ok(fmi2OK)
    })
}

/// `fmi2EnterContinuousTimeMode` (Model Exchange).
#[no_mangle]
pub extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    call(c, "fmi2EnterContinuousTimeMode", EV, |comp| {
        comp.state = State::ContinuousTimeMode;
        comp.log.log(fmi2OK, CAT_EVENTS, "continuous-time mode");
        Ok(fmi2OK)
    })
}

/// `fmi2CompletedIntegratorStep` (Model Exchange): never asks for an event
/// or for termination.
#[no_mangle]
pub extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    let _ = noSetFMUStatePriorToCurrentPoint;
    call(c, "fmi2CompletedIntegratorStep", CT, |comp| {
        if enterEventMode.is_null() || terminateSimulation.is_null() {
            return Err(null("enterEventMode or terminateSimulation"));
        }
        // SAFETY: both non-null and writable.
        unsafe {
            *enterEventMode = fmi2False;
            *terminateSimulation = fmi2False;
        }
        comp.log.log(
            fmi2OK,
            CAT_SOLVER,
            &format!("integrator step completed at t = {} s", comp.unit.time()),
        );
        Ok(fmi2OK)
    })
}

/// `fmi2SetTime` (Model Exchange).
#[no_mangle]
pub extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    call(c, "fmi2SetTime", EV | CT, |comp| {
        comp.unit.set_time(time)?;
        Ok(fmi2OK)
    })
}

/// `fmi2SetContinuousStates` (Model Exchange): `nx` must be the number of
/// states of modelDescription.xml.
#[no_mangle]
pub extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(c, "fmi2SetContinuousStates", EV | CT, |comp| {
        // SAFETY: the importer passes nx values.
        let x = unsafe { slice(x, nx, "x")? };
        comp.unit.set_continuous_states(x)?;
        Ok(fmi2OK)
    })
}

/// `fmi2GetDerivatives` (Model Exchange): from the equilibrium at the
/// current time, states and load; fmi2Discard if it cannot be solved.
#[no_mangle]
pub extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(c, "fmi2GetDerivatives", EV | CT | T | E, |comp| {
        let n = comp.unit.state_count();
        if nx != n {
            return Err(Error::invalid("nx", nx, format!("{n} states")));
        }
        // SAFETY: the importer passes nx writable values.
        let out = unsafe { slice_mut(derivatives, nx, "derivatives")? };
        let d = comp.unit.derivatives()?;
        out.copy_from_slice(&d);
        Ok(fmi2OK)
    })
}

/// `fmi2GetEventIndicators` (Model Exchange): there are none (`ni` = 0).
#[no_mangle]
pub extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    let _ = eventIndicators;
    call(c, "fmi2GetEventIndicators", EV | CT | T | E, |_| {
        if ni != 0 {
            return Err(Error::invalid("ni", ni, "0 (numberOfEventIndicators is 0)"));
        }
        Ok(fmi2OK)
    })
}

/// `fmi2GetContinuousStates` (Model Exchange).
#[no_mangle]
pub extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(c, "fmi2GetContinuousStates", ANY_BUT_FATAL, |comp| {
        let n = comp.unit.state_count();
        if nx != n {
            return Err(Error::invalid("nx", nx, format!("{n} states")));
        }
        // SAFETY: the importer passes nx writable values.
        let out = unsafe { slice_mut(x, nx, "x")? };
        out.copy_from_slice(&comp.unit.continuous_states()?);
        Ok(fmi2OK)
    })
}

/// `fmi2GetNominalsOfContinuousStates` (Model Exchange): a stress scale,
/// [`crate::model::exchange::STATE_NOMINAL`] Pa, for every state.
#[no_mangle]
pub extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    call(
        c,
        "fmi2GetNominalsOfContinuousStates",
        ANY_BUT_FATAL,
        |comp| {
            let n = comp.unit.state_count();
            if nx != n {
                return Err(Error::invalid("nx", nx, format!("{n} states")));
            }
            // SAFETY: the importer passes nx writable values.
            let out = unsafe { slice_mut(x_nominal, nx, "x_nominal")? };
            out.copy_from_slice(&comp.unit.nominals()?);
            Ok(fmi2OK)
        },
    )
}

pub use super::exports::EXPORTED;

/// Stores a unit's state at `*p`: a new box (listed in the instance's
/// `fmu_states`) if `*p` is NULL, else in place if `*p` is a live state of
/// this instance (fmi2Error otherwise).
///
/// # Safety
/// `p` is a valid pointer to NULL or to a live `Box<UnitState>` of this
/// library.
unsafe fn store_state(
    comp: &mut Component,
    p: *mut fmi2FMUstate,
    s: UnitState,
) -> crate::Result<()> {
    // SAFETY: by the caller's contract.
    unsafe {
        if (*p).is_null() {
            let q = Box::into_raw(Box::new(s));
            comp.fmu_states.push(q);
            *p = q as fmi2FMUstate;
        } else {
            let q = *p as *mut UnitState;
            if !comp.fmu_states.contains(&q) {
                return Err(Error::invalid(
                    "FMUstate",
                    format!("{q:p}"),
                    "NULL or a state of this instance not yet freed",
                ));
            }
            *q = s;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::variables::VariableId;

    /// A Co-Simulation component as `fmi2Instantiate` makes it, without a
    /// logger (a C-variadic logger cannot be written in stable Rust).
    fn component() -> fmi2Component {
        Box::into_raw(Box::new(Component {
            state: State::Instantiated,
            interface: Interface::CoSimulation,
            log: Logger::new(c"unit".to_owned(), None, std::ptr::null_mut(), false),
            unit: (crate::fmi2::laryngoscopy::UNIT.instantiate)(Interface::CoSimulation, None),
            strings: Vec::new(),
            fmu_states: Vec::new(),
        })) as fmi2Component
    }

    fn state(c: fmi2Component) -> State {
        // SAFETY: a live component of `component()`.
        unsafe { (*(c as *const Component)).state }
    }

    /// The messages handed to the logger so far (and forgets them).
    fn logged(c: fmi2Component) -> Vec<(fmi2Status, String)> {
        // SAFETY: a live component of `component()`.
        unsafe { (*(c as *const Component)).log.logged.take() }
    }

    /// Panic -> fmi2Fatal, and Fatal is final: a panic inside a body is
    /// caught (it does not cross the C boundary), the call returns
    /// fmi2Fatal, and every later call but fmi2FreeInstance is an illegal
    /// call sequence (fmi2Error) that leaves the state Fatal; even
    /// fmi2Reset does not recover.
    #[test]
    fn panic_is_fatal_and_fatal_is_final() {
        let c = component();
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 17.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        assert_eq!(state(c), State::StepComplete);
        assert_eq!(call(c, "f", ANY_BUT_FATAL, |_| panic!("boom")), fmi2Fatal);
        assert_eq!(state(c), State::Fatal);
        assert_eq!(
            logged(c),
            [(fmi2Fatal, "f: internal error (panic): boom".to_string())],
            "the panic is logged as fmi2Fatal"
        );
        assert_eq!(fmi2Reset(c), fmi2Error);
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, fmi2True), fmi2Error);
        assert_eq!(fmi2Terminate(c), fmi2Error);
        let vr = [VariableId::View.value_reference()];
        let mut view = [f64::NAN];
        assert_eq!(fmi2GetReal(c, vr.as_ptr(), 1, view.as_mut_ptr()), fmi2Error);
        assert_eq!(
            call(c, "g", ANY_BUT_FATAL, |_| Ok(fmi2OK)),
            fmi2Error,
            "no function runs in the Fatal state"
        );
        assert_eq!(state(c), State::Fatal, "Fatal is final");
        let messages = logged(c);
        assert_eq!(messages.len(), 5);
        assert!(
            messages.iter().all(
                |(st, m)| *st == fmi2Error && m.contains("illegal call sequence (state Fatal)")
            ),
            "{messages:?}"
        );
        fmi2FreeInstance(c);
    }

    /// Regression (issue 13, valgrind on tests/c_master): fmi2FreeInstance
    /// leaked the FMU states that the master had not freed with
    /// fmi2FreeFMUstate (1.4 MB definitely lost per state of the default
    /// mesh); FMI 2.0 (2.1.6) has fmi2FreeInstance free all that the
    /// instance allocated. The states are listed in the component and freed
    /// with it; fmi2FreeFMUstate of a state that is not the instance's (of
    /// another instance, or freed) is refused, not freed twice.
    #[test]
    fn fmu_states_left_by_the_master_are_freed_with_the_instance() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        use std::sync::Arc;
        struct Counted(Arc<AtomicUsize>);
        impl Drop for Counted {
            fn drop(&mut self) {
                self.0.fetch_add(1, Ordering::SeqCst);
            }
        }
        let dropped = Arc::new(AtomicUsize::new(0));
        let (c, other) = (component(), component());
        // SAFETY: live components of `component()`.
        let comp = unsafe { &mut *(c as *mut Component) };
        let mut states = [std::ptr::null_mut(); 3];
        for s in &mut states {
            let st: UnitState = Box::new(Counted(dropped.clone()));
            // SAFETY: `s` points to NULL.
            unsafe { store_state(comp, s, st) }.unwrap();
        }
        assert_eq!(comp.fmu_states.len(), 3);
        // a state of `c` is not freed by another instance
        let mut foreign = states[0];
        assert_eq!(fmi2FreeFMUstate(other, &mut foreign), fmi2Error);
        assert_eq!(dropped.load(Ordering::SeqCst), 0);
        assert!(!foreign.is_null());
        // freed once by its instance, then NULL (freeing NULL is a no-op)
        assert_eq!(fmi2FreeFMUstate(c, &mut states[1]), fmi2OK);
        assert!(states[1].is_null());
        assert_eq!(fmi2FreeFMUstate(c, &mut states[1]), fmi2OK);
        assert_eq!(dropped.load(Ordering::SeqCst), 1);
        // the two left are freed with the instance
        fmi2FreeInstance(c);
        assert_eq!(dropped.load(Ordering::SeqCst), 3);
        fmi2FreeInstance(other);
    }

    /// After fmi2Error only the getters, fmi2Reset and fmi2FreeInstance are
    /// allowed (FMI 2.0): fmi2Terminate is an illegal call sequence there.
    #[test]
    fn terminate_is_refused_in_the_error_state() {
        let c = component();
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 17.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        let vr = [VariableId::BladeForce.value_reference()];
        assert_eq!(fmi2SetReal(c, vr.as_ptr(), 1, [-1.0].as_ptr()), fmi2Error);
        assert_eq!(state(c), State::Error);
        logged(c);
        assert_eq!(fmi2Terminate(c), fmi2Error);
        assert_eq!(state(c), State::Error);
        assert_eq!(
            logged(c),
            [(
                fmi2Error,
                "fmi2Terminate: illegal call sequence (state Error)".to_string()
            )]
        );
        let mut force = [f64::NAN];
        assert_eq!(fmi2GetReal(c, vr.as_ptr(), 1, force.as_mut_ptr()), fmi2OK);
        assert_eq!(fmi2Reset(c), fmi2OK);
        assert_eq!(state(c), State::Instantiated);
        fmi2FreeInstance(c);
    }

    #[test]
    fn resource_uris() {
        assert_eq!(
            resource_folder("file:///tmp/a%20b/resources"),
            Some("/tmp/a b/resources".into())
        );
        assert_eq!(resource_folder("file:/tmp/r"), Some("/tmp/r".into()));
        assert_eq!(
            resource_folder("file://localhost/tmp/r"),
            Some("/tmp/r".into())
        );
        assert_eq!(resource_folder("http://x/y"), None);
        assert_eq!(resource_folder("file://host/x"), None);
    }
}
