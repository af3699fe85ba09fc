//! The component behind `fmi2Component` and the generic machinery of every
//! exported function: the [`call`] wrapper (state mask, `catch_unwind`, the
//! one mapping of [`Error`] to fmi2Status, logging, state moves), slices
//! and strings from C pointers, and the resource URI.
#![allow(non_upper_case_globals)]

use super::logging::{Logger, CAT_ERROR, CAT_WARNING};
use super::mask::ANY_BUT_FATAL;
use super::types::*;
use super::unit::{Unit, UnitState};
use super::{Interface, State};
use crate::error::Error;
use std::ffi::{CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// What lives behind `fmi2Component`: the FMI state, the interface, the
/// logger and the unit's instance.
pub struct Component {
    /// FMI state.
    pub state: State,
    /// Co-Simulation or Model Exchange.
    pub interface: Interface,
    /// The importer's logger.
    pub log: Logger,
    /// The unit's instance.
    pub unit: Box<dyn Unit>,
    /// Strings returned by `fmi2GetString` (valid until the next call).
    pub strings: Vec<CString>,
    /// The FMU states made by `fmi2GetFMUstate` and
    /// `fmi2DeSerializeFMUstate` of this instance and not yet freed by
    /// `fmi2FreeFMUstate` (`Box::into_raw` of a `Box<UnitState>`): the
    /// ones the master leaves are freed with the instance, as FMI 2.0
    /// (2.1.6, fmi2FreeInstance) asks.
    pub fmu_states: Vec<*mut UnitState>,
}

impl Drop for Component {
    fn drop(&mut self) {
        for p in self.fmu_states.drain(..) {
            // SAFETY: each pointer is a live Box<UnitState> of this
            // instance, listed once and removed when freed.
            drop(unsafe { Box::from_raw(p) });
        }
    }
}

/// The fmi2Status of a library error in `function`: invalid values and
/// definitions → fmi2Error; a step that cannot converge in `fmi2DoStep` →
/// fmi2Discard (the state of the last communication point is kept), and
/// an equilibrium that cannot be solved in `fmi2GetDerivatives` (Model
/// Exchange) → fmi2Discard (the integrator may retry with a smaller step).
pub fn map_error(function: &str, e: &Error) -> fmi2Status {
    match e {
        Error::NoConvergence { .. } | Error::Collapse { .. } | Error::LinearSolver(_)
            if function == "fmi2DoStep" || function == "fmi2GetDerivatives" =>
        {
            fmi2Discard
        }
        _ => fmi2Error,
    }
}

/// The message of a caught panic.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Runs `body` on the instance behind `c` if it is in a state of `mask`;
/// maps errors and panics to a status, logs them, and moves the state
/// (fmi2Error → Error, fmi2Fatal → Fatal).
pub fn call(
    c: fmi2Component,
    function: &str,
    mask: u8,
    body: impl FnOnce(&mut Component) -> crate::Result<fmi2Status>,
) -> fmi2Status {
    if c.is_null() {
        return fmi2Error;
    }
    // SAFETY: a non-null fmi2Component is the pointer returned by
    // fmi2Instantiate (Box::into_raw of a Component) and not yet freed; the
    // importer does not call one instance from two threads at once (FMI 2.0).
    let comp = unsafe { &mut *(c as *mut Component) };
    if comp.state.bit() & mask == 0 {
        comp.log.log(
            fmi2Error,
            CAT_ERROR,
            &format!("{function}: illegal call sequence (state {:?})", comp.state),
        );
        if comp.state != State::Fatal {
            comp.state = State::Error;
        }
        return fmi2Error;
    }
    match catch_unwind(AssertUnwindSafe(|| body(comp))) {
        Ok(Ok(status)) => {
            let warnings = comp.unit.take_warnings();
            for w in &warnings {
                comp.log
                    .log(fmi2Warning, CAT_WARNING, &format!("{function}: {w}"));
            }
            if warnings.is_empty() || status != fmi2OK {
                status
            } else {
                fmi2Warning
            }
        }
        Ok(Err(e)) => {
            let status = map_error(function, &e);
            if status == fmi2Discard {
                comp.log.log(
                    status,
                    CAT_WARNING,
                    &format!("{function}: {e}; state of the last communication point kept"),
                );
            } else {
                comp.log.log(status, CAT_ERROR, &format!("{function}: {e}"));
                comp.state = State::Error;
            }
            status
        }
        Err(p) => {
            comp.state = State::Fatal;
            comp.log.log(
                fmi2Fatal,
                CAT_ERROR,
                &format!("{function}: internal error (panic): {}", panic_message(&*p)),
            );
            fmi2Fatal
        }
    }
}

/// A function the FMU does not support: logged, fmi2Error.
pub fn unsupported(c: fmi2Component, function: &str) -> fmi2Status {
    call(c, function, ANY_BUT_FATAL, |_| {
        Err(Error::Unsupported(format!(
            "{function} is not supported by this FMU"
        )))
    })
}

/// The error of a NULL pointer argument.
pub fn null(what: &str) -> Error {
    Error::invalid(what, "NULL", "a valid pointer")
}

/// A slice from a C array (empty for n = 0, whatever the pointer).
///
/// # Safety
/// For n > 0, `p` must point to n valid `T`s alive for `'a`.
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> crate::Result<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: guaranteed by the caller (non-null, n elements).
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A mutable slice from a C array.
///
/// # Safety
/// For n > 0, `p` must point to n writable `T`s alive for `'a`.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> crate::Result<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: guaranteed by the caller (non-null, n writable elements).
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A Rust string from a C string.
///
/// # Safety
/// `p` must be NULL or a NUL-terminated string.
pub unsafe fn string(p: fmi2String, what: &str) -> crate::Result<String> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-null and NUL-terminated by the caller's contract.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map(str::to_owned)
        .map_err(|_| Error::invalid(what, "invalid UTF-8", "a UTF-8 string"))
}

/// The folder of a `file:` resource URI (`file:///path`, `file:/path`,
/// `file://localhost/path`), percent-decoded.
pub fn resource_folder(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(r) = rest.strip_prefix("//") {
        // authority: empty or localhost
        let slash = r.find('/')?;
        let host = &r[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        &r[slash..]
    } else {
        rest
    };
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        if bytes[k] == b'%' && k + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[k + 1..k + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            k += 3;
        } else {
            out.push(bytes[k]);
            k += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}
