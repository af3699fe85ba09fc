//! Typed errors of the library. The FMI layer maps them once to
//! `fmi2Status` ([`crate::fmi2`]); the `larynx` binary maps them once to exit
//! codes.

use crate::engine::element::KernelError;
use std::path::PathBuf;

/// Everything that can go wrong inside the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter outside its allowed range; names the field and the range.
    #[error("invalid value for `{field}`: {value} (allowed: {allowed})")]
    InvalidParameter {
        /// Name of the offending field, as the user spells it.
        field: String,
        /// The value that was given.
        value: String,
        /// The allowed range or set, in words.
        allowed: String,
    },
    /// An inconsistent mesh or mesh definition.
    #[error("mesh: {0}")]
    Mesh(String),
    /// A problem definition that references something that does not exist
    /// or contradicts itself (a node set, a material index, a state of the
    /// wrong size).
    #[error("model definition: {0}")]
    Definition(String),
    /// A call that needs something not yet built (the FMU's model before
    /// the end of initialisation).
    #[error("not initialised: {0}")]
    NotInitialised(String),
    /// A function or feature this library does not provide (an FMI 2.0
    /// function of a capability the FMU does not declare).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// Newton's method failed even after cutting the increment.
    #[error("no convergence at t = {time} s after {cuts} increment cuts: {reason}")]
    NoConvergence {
        /// Time of the increment that failed.
        time: f64,
        /// How many times the increment was cut.
        cuts: usize,
        /// Why the last attempt failed.
        reason: Divergence,
    },
    /// The tongue gave way: a step from an equilibrium whose view already ran
    /// past the cords, or had done so earlier in the run, found no
    /// equilibrium (the paper's "collapsed" tongue, no longer carrying the
    /// load).
    #[error(
        "the tongue gives way at t = {time:.3} s ({force_n:.1} N): the view ran past the cords \
         at {past_cords_since:.3} s and no equilibrium carries more load (the last equilibrium, \
         at {last_time:.3} s: view {view_cm:.2} cm{eye}; a collapse, not a numerical failure)",
        eye = if *.from_bare_incisors { " from the bare incisors" } else { "" }
    )]
    Collapse {
        /// Time of the first equilibrium whose view (the eye point's or the
        /// bare incisors') ran past the cords.
        past_cords_since: f64,
        /// Time of the step that found no equilibrium.
        time: f64,
        /// Blade force it asked for, N.
        force_n: f64,
        /// Time of the last equilibrium.
        last_time: f64,
        /// View of the last equilibrium, cm: the eye point's, or, where only
        /// that one is past the cords, the bare incisors'. Over a folded
        /// tongue (the view past the cords earlier in the run) it may be
        /// below the cords.
        view_cm: f64,
        /// The view past the cords is the one from the bare incisors (the
        /// eye point in use, a prosthesis tip, still sees less).
        from_bare_incisors: bool,
    },
    /// The sparse factorisation failed.
    #[error("linear solver: {0}")]
    LinearSolver(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// Why a Newton increment diverged (the reason of [`Error::NoConvergence`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Divergence {
    /// An element evaluation failed (an inverted element, a non-finite
    /// stress or residual) outside the line search.
    #[error("{0}")]
    Kernel(#[from] KernelError),
    /// The iteration limit was reached.
    #[error("{iterations} iterations, residual {residual:.3e} (reference {reference:.3e})")]
    IterationLimit {
        /// The iteration limit (`SolverSettings::max_iterations`).
        iterations: usize,
        /// Free-residual norm at the last iterate.
        residual: f64,
        /// Reference force at the last iterate.
        reference: f64,
    },
    /// Every step length of the line search inverted an element.
    #[error("inverted element that line search could not avoid")]
    InvertedInLineSearch,
    /// The residual grew beyond 1e8 times its first value.
    #[error("residual diverged")]
    ResidualDiverged,
    /// The Newton-iteration budget of the step
    /// (`SolverSettings::max_step_iterations`) was spent.
    #[error("iteration budget of {budget} Newton iterations exhausted (max_step_iterations)")]
    IterationBudget {
        /// The budget.
        budget: usize,
    },
}

/// Result alias of the library.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that `value` is finite and inside `[lo, hi]` (use ±∞ for open ends),
/// strict at the ends marked in `strict`.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, strict: (bool, bool)) -> Result<f64> {
    let lo_ok = if strict.0 { value > lo } else { value >= lo };
    let hi_ok = if strict.1 { value < hi } else { value <= hi };
    if value.is_finite() && lo_ok && hi_ok {
        Ok(value)
    } else {
        let l = if strict.0 { "(" } else { "[" };
        let r = if strict.1 { ")" } else { "]" };
        Err(Error::invalid(
            field,
            value,
            format!("a finite number in {l}{lo}, {hi}{r}"),
        ))
    }
}
