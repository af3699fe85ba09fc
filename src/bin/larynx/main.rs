//! The `larynx` command-line tool: the tools around the library — the
//! command line ([`cli`]), the benchmarks ([`bench`]), the study runner
//! ([`study`]), the FMU packager ([`package`]) and the PNG figures
//! ([`figures`]: plotters with an embedded font). None of this code is in
//! the library that ships inside the FMU.

// Index loops mirror the index notation of the equations.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod bench;
mod cli;
#[allow(dead_code, unused_imports)]
mod figures;
mod package;
mod study;

fn main() {
    std::process::exit(cli::main_with_args(std::env::args_os()));
}
