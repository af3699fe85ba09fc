//! Measured trials of `larynx discover` (`<stem>.csv` and its sidecar
//! `<stem>.json`): any bytes give a trial or a clear error naming the file,
//! never a panic.
//!
//! The reader lives in the binary (src/bin/larynx/discover/trial.rs), which
//! a fuzz crate cannot depend on; the file and the binary's error type
//! (src/bin/larynx/error.rs) are compiled in here as they are with `#[path]`,
//! with a stand-in for the one type of the figures module that the error
//! type names. The input is split at its first NUL byte: the sidecar JSON
//! before it, the CSV after it; without a NUL the whole input is the CSV,
//! with the easy case's sidecar `{"prosthesis_thickness": 0}`. Both are
//! written to a temporary folder and read with `Trial::read`.
#![no_main]

#[allow(dead_code, unused_imports)]
#[path = "../../src/bin/larynx/error.rs"]
mod error;

#[allow(dead_code, unused_imports)]
#[path = "../../src/bin/larynx/discover/trial.rs"]
mod trial;

/// Stand-in for the binary's figures module (only its error type is named
/// by src/bin/larynx/error.rs).
mod figures {
    #[derive(Debug, thiserror::Error)]
    #[error("figure")]
    pub struct FigureError;
}

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::LazyLock;

static DIR: LazyLock<PathBuf> = LazyLock::new(|| {
    // In memory where there is a tmpfs (two small files written per input).
    let base = std::path::Path::new("/dev/shm");
    let base = if base.is_dir() {
        base.to_path_buf()
    } else {
        std::env::temp_dir()
    };
    let d = base.join(format!("laryngoscopy-fuzz-trial-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("a temporary folder");
    d
});

fuzz_target!(|data: &[u8]| {
    let (json, csv): (&[u8], &[u8]) = match data.iter().position(|&b| b == 0) {
        Some(k) => (&data[..k], &data[k + 1..]),
        None => (br#"{"prosthesis_thickness": 0}"#, data),
    };
    let csv_path = DIR.join("trial.csv");
    std::fs::write(&csv_path, csv).expect("write the CSV");
    std::fs::write(DIR.join("trial.json"), json).expect("write the sidecar");
    match trial::Trial::read(&csv_path) {
        Ok(t) => {
            assert!(t.time.len() >= 2);
            assert!(t.time.windows(2).all(|w| w[1] > w[0]), "time increases");
            assert!(t.force.iter().all(|f| f.is_finite()));
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.is_empty(), "an empty error message");
        }
    }
});
