//! The `larynx` command-line tool: the tools around the library — the
//! command line ([`cli`]), the benchmarks ([`bench`]), the study runner
//! ([`study`]), the FMU packager ([`package`]) and the PNG figures
//! ([`figures`]: plotters with an embedded font), with the binary's errors
//! and exit codes ([`error`]) and the range checks of its flags
//! ([`ranges`]). None of this code is in the library that ships inside the
//! FMU, and none of it depends on where it was built: the files it needs
//! from the repository (the bench's Python reference) are found from
//! `--repo`, the cdylib `larynx package` packs from `--library` or next to
//! the executable.

// Index loops mirror the index notation of the equations.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod bench;
mod calibrate;
mod cli;
mod discover;
mod error;
mod figures;
mod package;
mod ranges;
mod reproduce;
mod study;

fn main() {
    std::process::exit(cli::main_with_args(std::env::args_os()));
}
