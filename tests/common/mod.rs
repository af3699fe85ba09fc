//! Helpers shared by the integration tests that drive the FMU's `extern "C"`
//! fmi2 functions in process (`mod common;` in each test file).
#![allow(non_snake_case)]

use laryngoscopy::fmi2::shell::*;
use std::ffi::c_void;

unsafe extern "C" fn quiet_logger(
    _env: fmi2ComponentEnvironment,
    _name: fmi2String,
    _status: fmi2Status,
    _category: fmi2String,
    _message: fmi2String,
) {
}

type Fixed =
    unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String);
type Variadic = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);

/// Callbacks with a logger that prints nothing and no memory functions.
pub fn quiet_callbacks() -> fmi2CallbackFunctions {
    // SAFETY: on the System V x86-64 and AAPCS64 ABIs the fixed arguments of
    // a variadic call are passed as for a non-variadic one, and the callee
    // never reads the variadic ones.
    let logger = unsafe { std::mem::transmute::<Fixed, Variadic>(quiet_logger as Fixed) };
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut::<c_void>(),
    }
}
