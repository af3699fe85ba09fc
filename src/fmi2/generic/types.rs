//! The C types and constants of `fmi2TypesPlatform.h` and
//! `fmi2FunctionTypes.h`.
#![allow(non_snake_case, non_camel_case_types, non_upper_case_globals)]

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`.
pub type fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`.
pub type fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`.
pub type fmi2FMUstate = *mut c_void;
/// `fmi2ValueReference`.
pub type fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type fmi2Real = f64;
/// `fmi2Integer`.
pub type fmi2Integer = c_int;
/// `fmi2Boolean`.
pub type fmi2Boolean = c_int;
/// `fmi2Char`.
pub type fmi2Char = c_char;
/// `fmi2String`.
pub type fmi2String = *const fmi2Char;
/// `fmi2Byte`.
pub type fmi2Byte = c_char;
/// `fmi2Status` (a C enum).
pub type fmi2Status = c_int;
/// `fmi2Type` (a C enum).
pub type fmi2Type = c_int;
/// `fmi2StatusKind` (a C enum).
pub type fmi2StatusKind = c_int;

/// fmi2OK.
pub const fmi2OK: fmi2Status = 0;
/// fmi2Warning.
pub const fmi2Warning: fmi2Status = 1;
/// fmi2Discard.
pub const fmi2Discard: fmi2Status = 2;
/// fmi2Error.
pub const fmi2Error: fmi2Status = 3;
/// fmi2Fatal.
pub const fmi2Fatal: fmi2Status = 4;
/// fmi2Pending.
pub const fmi2Pending: fmi2Status = 5;
/// `fmi2True`.
pub const fmi2True: fmi2Boolean = 1;
/// `fmi2False`.
pub const fmi2False: fmi2Boolean = 0;
/// `fmi2ModelExchange`.
pub const fmi2ModelExchange: fmi2Type = 0;
/// `fmi2CoSimulation`.
pub const fmi2CoSimulation: fmi2Type = 1;
/// `fmi2DoStepStatus`.
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
/// `fmi2LastSuccessfulTime`.
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
/// `fmi2Terminated`.
pub const fmi2Terminated: fmi2StatusKind = 3;

/// `fmi2CallbackLogger` (C-variadic).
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

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct fmi2CallbackFunctions {
    /// The logger.
    pub logger: fmi2CallbackLogger,
    /// `allocateMemory` (unused: canNotUseMemoryManagementFunctions).
    pub allocateMemory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (unused).
    pub freeMemory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (unused: no asynchronous doStep).
    pub stepFinished: Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>,
    /// The environment passed back to the logger.
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// `fmi2EventInfo`.
#[repr(C)]
pub struct fmi2EventInfo {
    /// newDiscreteStatesNeeded.
    pub newDiscreteStatesNeeded: fmi2Boolean,
    /// terminateSimulation.
    pub terminateSimulation: fmi2Boolean,
    /// nominalsOfContinuousStatesChanged.
    pub nominalsOfContinuousStatesChanged: fmi2Boolean,
    /// valuesOfContinuousStatesChanged.
    pub valuesOfContinuousStatesChanged: fmi2Boolean,
    /// nextEventTimeDefined.
    pub nextEventTimeDefined: fmi2Boolean,
    /// nextEventTime.
    pub nextEventTime: fmi2Real,
}
