//! The shared object that ships inside the FMU (`liblaryngoscopy.so`, the
//! cdylib of this build) holds the library's layers only: no command line
//! (clap), no benchmark harness, no figures (plotters), no packaging (zip,
//! csv), no Python environments; and it stays no larger than it was before
//! the tools moved out of the library (4,672,992 bytes, issue 9) plus the
//! budget of the second unit, the hand-force controller (48 KiB).
//!
//! Read with `nm --demangle` (binutils, which the Rust toolchain's linker
//! needs anyway). The release profile keeps the symbol table (`strip =
//! "debuginfo"`), so every function that was linked in is named there.

use std::path::PathBuf;
use std::process::Command;

/// Size of the cdylib before the restructuring, bytes.
const SIZE_BEFORE_RESTRUCTURING: u64 = 4_672_992;

/// What the second unit, `HandForceController` (`src/controller`,
/// `src/fmi2/hand_force_controller`), may add, bytes: it added 41,648
/// (4,660,624 → 4,702,272 bytes; its code, its serde and postcard
/// instances, its variable table and their symbols), budgeted at 48 KiB.
const HAND_FORCE_CONTROLLER_BUDGET: u64 = 48 * 1024;

/// What library code added after the second unit may add, bytes. Since
/// the second unit's measurement (4,702,272 bytes) the library grew to
/// 4,739,944 (+37,672): session 6's hardening (honest ranges, the failure
/// budget, the state clean-up) within the old limit, then the features of
/// session 7 (issues 10, 11, 13), each in the library because the FMU runs
/// it: contact on a blade with 1–3 rotation axes and the yaw
/// (`engine::contact`, `engine::rigid`), the per-area attachment and floor
/// laws (`model::build`), a kept LU factor in the solver snapshot
/// (`engine::linsolve`), the Model Exchange equilibrium reuse
/// (`model::exchange`) and the element stresses of the snapshots
/// (`model::frame`). Budgeted at 48 KiB. The symbol test above is what
/// keeps tool code out; this one catches an unexplained jump in size (a
/// dependency linked in by accident), so a feature that needs more gets
/// its own measured line here.
const PHYSICS_GROWTH_BUDGET: u64 = 48 * 1024;
/// What session 8's blade mechanics may add, bytes: from 4,739,944 the
/// library grew to 4,771,904 (+31,960), all of it physics the FMU runs
/// behind default-off patient switches: the blade's diagnostics, symmetric
/// edge springs and yaw damper (`model::build`, `engine::rigid`), the pivot
/// under the teeth and the blade's reactions (`model::anatomy`,
/// `model::build`), the translating blade with the hand's spring
/// (`engine::rigid`, `engine::contact`), and the controller's cap on
/// substeps (`controller`). Budgeted at 40 KiB.
const BLADE_MECHANICS_BUDGET: u64 = 40 * 1024;

fn shared_object() -> PathBuf {
    let lib = PathBuf::from(env!("CARGO_BIN_EXE_larynx")).with_file_name("liblaryngoscopy.so");
    assert!(
        lib.is_file(),
        "{} is missing: the cdylib is built with the library",
        lib.display()
    );
    lib
}

fn symbols() -> String {
    let out = Command::new("nm")
        .arg("--demangle")
        .arg(shared_object())
        .output()
        .expect("nm (binutils) runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_fmu_library_holds_no_tool_code() {
    let symbols = symbols();
    // the library's own layers are there
    for layer in [
        "laryngoscopy::engine::",
        "laryngoscopy::model::",
        "laryngoscopy::fmi2::",
    ] {
        assert!(symbols.contains(layer), "no symbol of {layer}");
    }
    // the tools' crates and modules are not
    for tool in [
        "clap::",
        "clap_builder::",
        "plotters::",
        "csv::",
        "zip::",
        "quick_xml::",
        "larynx::",
    ] {
        let hits: Vec<&str> = symbols
            .lines()
            .filter(|l| l.contains(tool))
            .take(3)
            .collect();
        assert!(hits.is_empty(), "{tool} in the FMU's library: {hits:?}");
    }
    let bytes = std::fs::read(shared_object()).unwrap();
    for text in [
        "pip install",
        "virtualenv",
        "requirements-bench",
        "matplotlib",
    ] {
        assert!(
            !bytes.windows(text.len()).any(|w| w == text.as_bytes()),
            "`{text}` in the FMU's library"
        );
    }
}

#[test]
fn the_fmu_library_is_no_larger_than_before_the_tools_moved_out() {
    let size = std::fs::metadata(shared_object()).unwrap().len();
    eprintln!("liblaryngoscopy.so: {size} bytes");
    let limit = SIZE_BEFORE_RESTRUCTURING
        + HAND_FORCE_CONTROLLER_BUDGET
        + PHYSICS_GROWTH_BUDGET
        + BLADE_MECHANICS_BUDGET;
    assert!(
        size <= limit,
        "{size} bytes > {limit} (the size before the restructuring plus the second unit's and \
         the later physics' budgets)"
    );
}
