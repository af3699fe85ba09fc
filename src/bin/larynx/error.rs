//! The binary's errors: the library's [`laryngoscopy::Error`] and what only
//! the tools can meet (an external program that fails, a file of the
//! repository that is not where the flags say, an FMI call of the bench that
//! returns an error status). Mapped once to exit codes ([`CliError::exit_code`]).

use laryngoscopy::Error;
use std::path::PathBuf;

/// Exit codes of the CLI (listed in `larynx --help` and the README).
pub mod exit {
    /// Success.
    pub const OK: i32 = 0;
    /// Bad command-line argument, parameter or patient file, or a file of
    /// the repository not found where a flag points (clap also uses 2).
    pub const USAGE: i32 = 2;
    /// The nonlinear or the linear solver failed.
    pub const NO_CONVERGENCE: i32 = 3;
    /// A file could not be read or written.
    pub const IO: i32 = 4;
    /// An external program (python3, pip, a Python reference script) could
    /// not be run or failed.
    pub const EXTERNAL_TOOL: i32 = 5;
    /// An FMI 2.0 function of the FMU returned an error status (the bench's
    /// in-process calls).
    pub const FMU_CALL: i32 = 6;
}

/// The exit codes as shown at the end of `larynx --help`.
pub const EXIT_CODES_HELP: &str =
    "Exit codes: 0 success; 2 bad argument, parameter or patient file, \
or a repository file not found (--repo); 3 the solver did not converge; 4 a file could not be \
read or written; 5 an external tool (python3, pip, a reference script) failed; 6 an FMI call \
of the FMU returned an error status.";

/// Everything that can go wrong in the `larynx` binary.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// An error of the library.
    #[error(transparent)]
    Library(#[from] Error),
    /// An external program could not be started or failed.
    #[error("{tool}: {detail}")]
    ExternalTool {
        /// The program (and what it was asked to do).
        tool: String,
        /// Why it failed (its standard error, or the reason it did not start).
        detail: String,
    },
    /// A file the tool needs (a script of the repository, the cdylib) is
    /// not where it was looked for.
    #[error("{what} not found at {path} ({hint})")]
    NotFound {
        /// What was looked for.
        what: String,
        /// Where.
        path: PathBuf,
        /// How to point the tool to it.
        hint: String,
    },
    /// A figure could not be drawn or written.
    #[error("figure: {0}")]
    Figure(#[from] crate::figures::FigureError),
    /// A measured-data file (a trial, its sidecar, the observations) that
    /// cannot be used: where (file, row, column) and why.
    #[error("{}: {}{reason}", file.display(), data_location(*row, column.as_deref()))]
    Data {
        /// The file.
        file: PathBuf,
        /// The 1-based row (the header is row 1; of a JSON file its line).
        row: Option<usize>,
        /// The column (or JSON field).
        column: Option<String>,
        /// What is wrong.
        reason: String,
    },
    /// An FMI 2.0 function returned a status other than fmi2OK.
    #[error("{call} returned status {status}")]
    FmuCall {
        /// The function.
        call: String,
        /// The fmi2Status it returned (or -1 for a NULL instance).
        status: i32,
    },
}

/// "row R, column `C`: " (the parts that are known).
fn data_location(row: Option<usize>, column: Option<&str>) -> String {
    match (row, column) {
        (Some(r), Some(c)) => format!("row {r}, column `{c}`: "),
        (Some(r), None) => format!("row {r}: "),
        (None, Some(c)) => format!("column `{c}`: "),
        (None, None) => String::new(),
    }
}

/// Result alias of the binary.
pub type CliResult<T> = std::result::Result<T, CliError>;

impl CliError {
    /// The exit code of this error (the one place where errors become codes).
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Library(e) => match e {
                Error::InvalidParameter { .. }
                | Error::Definition(_)
                | Error::Mesh(_)
                | Error::NotInitialised(_)
                | Error::Unsupported(_) => exit::USAGE,
                Error::NoConvergence { .. } | Error::Collapse { .. } | Error::LinearSolver(_) => {
                    exit::NO_CONVERGENCE
                }
                Error::Io { .. } => exit::IO,
            },
            CliError::NotFound { .. } | CliError::Data { .. } => exit::USAGE,
            CliError::Figure(_) => exit::IO,
            CliError::ExternalTool { .. } => exit::EXTERNAL_TOOL,
            CliError::FmuCall { .. } => exit::FMU_CALL,
        }
    }

    /// A failed external tool.
    pub fn tool(tool: impl Into<String>, detail: impl Into<String>) -> Self {
        CliError::ExternalTool {
            tool: tool.into(),
            detail: detail.into(),
        }
    }
}

/// An I/O error on `path` as the library's [`Error::Io`].
pub fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
    move |source| {
        CliError::Library(Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// A csv error while writing `path` as an I/O error.
pub fn csv_err(path: &std::path::Path) -> impl FnOnce(csv::Error) -> CliError + '_ {
    move |e| {
        let source = match e.into_kind() {
            csv::ErrorKind::Io(io) => io,
            other => std::io::Error::other(format!("{other:?}")),
        };
        CliError::Library(Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_error_has_its_code() {
        let lib = |e: Error| CliError::from(e).exit_code();
        assert_eq!(lib(Error::invalid("--dt", 0, "x")), exit::USAGE);
        assert_eq!(lib(Error::Definition("x".into())), exit::USAGE);
        assert_eq!(lib(Error::LinearSolver("x".into())), exit::NO_CONVERGENCE);
        assert_eq!(
            lib(Error::Io {
                path: "f".into(),
                source: std::io::Error::other("x")
            }),
            exit::IO
        );
        assert_eq!(
            CliError::tool("pip", "failed").exit_code(),
            exit::EXTERNAL_TOOL
        );
        assert_eq!(
            CliError::FmuCall {
                call: "fmi2DoStep".into(),
                status: 3
            }
            .exit_code(),
            exit::FMU_CALL
        );
        assert_eq!(
            CliError::NotFound {
                what: "x".into(),
                path: "y".into(),
                hint: "z".into()
            }
            .exit_code(),
            exit::USAGE
        );
    }
}
