//! The `larynx` command-line tool; all logic lives in `laryngoscopy::cli`.

// The PNG figures (plotters, embedded font); wired into the CLI separately.
#[allow(dead_code, unused_imports)]
mod figures;

fn main() {
    std::process::exit(laryngoscopy::cli::main_with_args(std::env::args_os()));
}
