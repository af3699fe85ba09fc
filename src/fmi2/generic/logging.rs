//! Logging: the log categories every unit declares, and the importer's
//! logger callback with the categories enabled by `fmi2SetDebugLogging`.

use super::types::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Discard, fmi2Status};
use std::ffi::{CStr, CString};

/// A `<Category>` of `<LogCategories>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogCategory {
    /// Name, as passed to `fmi2SetDebugLogging` and to the logger callback.
    pub name: &'static str,
    /// What the category logs.
    pub description: &'static str,
}

/// Category of calls that return fmi2Error or fmi2Fatal.
pub const CAT_ERROR: &str = "logStatusError";
/// Category of calls that return fmi2Warning or fmi2Discard.
pub const CAT_WARNING: &str = "logStatusWarning";
/// Category of mode changes and FMU-state operations.
pub const CAT_EVENTS: &str = "logEvents";
/// Category of the solver's progress.
pub const CAT_SOLVER: &str = "logSolver";

/// The log categories every unit declares and honours (the generic layer
/// logs in these). `fmi2SetDebugLogging` with no categories enables or
/// disables all of them; errors (`logStatusError`) are logged whatever the
/// setting.
pub const LOG_CATEGORIES: &[LogCategory] = &[
    LogCategory {
        name: CAT_ERROR,
        description: "Calls that return fmi2Error or fmi2Fatal, with the reason (always logged)",
    },
    LogCategory {
        name: CAT_WARNING,
        description: "Calls that return fmi2Warning or fmi2Discard (fmi2Discard always logged), \
                      e.g. a step that did not converge and was rolled back to the last \
                      communication point",
    },
    LogCategory {
        name: CAT_EVENTS,
        description: "Instantiation, mode changes (initialization, step, reset, terminate) and \
                      FMU state get, set and serialisation",
    },
    LogCategory {
        name: CAT_SOLVER,
        description: "Load sub-steps, Newton iterations and residuals, contact status of each \
                      communication step",
    },
    LogCategory {
        name: "logAll",
        description: "All of the above",
    },
];

/// The importer's logger of one instance.
pub struct Logger {
    /// Instance name.
    pub name: CString,
    /// The callback (None: nothing is logged).
    pub logger: fmi2CallbackLogger,
    /// The environment passed back to the callback.
    pub environment: fmi2ComponentEnvironment,
    /// Enabled categories, in [`LOG_CATEGORIES`] order.
    pub enabled: Vec<bool>,
    /// Unit tests: every (status, message) handed to the logger.
    #[cfg(test)]
    pub logged: std::cell::RefCell<Vec<(fmi2Status, String)>>,
}

impl Logger {
    /// A logger with every category on or off.
    pub fn new(
        name: CString,
        logger: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        on: bool,
    ) -> Self {
        Self {
            name,
            logger,
            environment,
            enabled: vec![on; LOG_CATEGORIES.len()],
            #[cfg(test)]
            logged: Default::default(),
        }
    }

    /// Logs `message` in `category` if the category is enabled; errors and
    /// discards (a rolled-back step: the master needs the reason) are
    /// logged whatever the categories.
    pub fn log(&self, status: fmi2Status, category: &str, message: &str) {
        let always = status >= fmi2Discard;
        let on = LOG_CATEGORIES
            .iter()
            .position(|c| c.name == category)
            .is_some_and(|i| self.enabled[i]);
        if always || on {
            #[cfg(test)]
            self.logged.borrow_mut().push((status, message.to_string()));
            log_to(
                self.logger,
                self.environment,
                &self.name,
                status,
                category,
                message,
            );
        }
    }
}

/// Hands one message to a logger callback (NUL bytes become spaces).
// `env` is the importer's opaque pointer, handed back to its own callback
// (FMI 2.0's contract), never dereferenced here.
#[allow(clippy::not_unsafe_ptr_arg_deref)]
pub fn log_to(
    logger: fmi2CallbackLogger,
    env: fmi2ComponentEnvironment,
    name: &CStr,
    status: fmi2Status,
    category: &str,
    message: &str,
) {
    let Some(logger) = logger else { return };
    let clean = |s: &str| CString::new(s.replace('\0', " ")).expect("no NUL left");
    let category = clean(category);
    let message = clean(message);
    // SAFETY: `logger` is the importer's fmi2CallbackLogger; every string
    // argument is a valid NUL-terminated C string alive for the call, and the
    // format "%s" consumes exactly the one variadic `char*` argument passed.
    unsafe {
        logger(
            env,
            name.as_ptr(),
            status,
            category.as_ptr(),
            c"%s".as_ptr(),
            message.as_ptr(),
        );
    }
}
