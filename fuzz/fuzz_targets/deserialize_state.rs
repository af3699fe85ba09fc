//! `fmi2DeSerializeFMUstate` on arbitrary bytes and on mutations of real
//! serialised states, for both units.
//!
//! The first byte picks the mode (the rest is the data):
//! * 0 / 1: the bytes as they are, to a tongue / controller instance (the
//!   seed corpus holds real blobs in this form: fuzz/corpus/deserialize_state,
//!   written by the target itself with `FUZZ_WRITE_SEEDS=DIR`, e.g.
//!   `FUZZ_WRITE_SEEDS=fuzz/corpus/deserialize_state scripts/fuzz run
//!   deserialize_state -runs=1`);
//! * 2 / 3: a real blob of the tongue / controller (made at start-up) with
//!   the data as (offset u16, xor byte) edits, or as a new tail from an offset;
//! * 4 / 5: the bytes with a correct CRC-32 trailer written over their last
//!   four bytes (so the envelope's fields and the postcard payload decoder
//!   are reached past the checksum), then, if accepted, fmi2SetFMUstate and
//!   (controller only) a doStep.
//!
//! Invariants: no crash, no panic; a refused blob gives fmi2Error with a
//! logged message; a blob that differs from the intact one by at most 3
//! flipped bits is refused (CRC-32); the intact blob still opens (the
//! controller's after every input, the tongue's 1.4 MB one after every
//! 64th).
#![no_main]
#![feature(c_variadic)]

mod common;

use common::{callbacks, check, Recorder};
use laryngoscopy::fmi2::hand_force_controller::model_description as ctrl;
use laryngoscopy::fmi2::model_description as tongue;
use laryngoscopy::fmi2::shell::*;
use libfuzzer_sys::fuzz_target;
use std::ffi::CString;

struct Live {
    c: fmi2Component,
    rec: Box<Recorder>,
    _cb: Box<fmi2CallbackFunctions>,
    blob: Vec<u8>,
    /// A copy of `blob` that the edit mode changes in place and restores.
    scratch: std::cell::RefCell<Vec<u8>>,
}

impl Live {
    fn new(guid: &str) -> Live {
        let rec = Box::<Recorder>::default();
        let cb = callbacks(&rec);
        let g = CString::new(guid).unwrap();
        let c = fmi2Instantiate(
            c"deser".as_ptr(),
            fmi2CoSimulation,
            g.as_ptr(),
            std::ptr::null(),
            &*cb,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), fmi2OK);
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut st), fmi2OK);
        let mut n = 0;
        assert_eq!(fmi2SerializedFMUstateSize(c, st, &mut n), fmi2OK);
        let mut blob = vec![0u8; n];
        assert_eq!(
            fmi2SerializeFMUstate(c, st, blob.as_mut_ptr() as *mut fmi2Byte, n),
            fmi2OK
        );
        assert_eq!(fmi2FreeFMUstate(c, &mut st), fmi2OK);
        Live {
            c,
            rec,
            _cb: cb,
            scratch: std::cell::RefCell::new(blob.clone()),
            blob,
        }
    }

    /// Deserialises `bytes`; the state (if any) is handed to `then`, then freed.
    fn deserialize(&self, bytes: &[u8], then: impl FnOnce(&Live, fmi2FMUstate)) -> fmi2Status {
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        let before = self.rec.count();
        let s = fmi2DeSerializeFMUstate(
            self.c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut st,
        );
        check(&self.rec, before, s, "fmi2DeSerializeFMUstate");
        assert!(s == fmi2OK || s == fmi2Error, "status {s}");
        if s == fmi2OK {
            assert!(!st.is_null());
            then(self, st);
            let before = self.rec.count();
            let f = fmi2FreeFMUstate(self.c, &mut st);
            check(&self.rec, before, f, "fmi2FreeFMUstate");
        } else {
            assert!(st.is_null(), "a refused blob left a state");
        }
        s
    }
}

thread_local! {
    static LIVE: [Live; 2] = [Live::new(tongue::GUID), Live::new(ctrl::GUID)];
}

/// IEEE CRC-32, bitwise.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &x in bytes {
        c ^= x as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    LIVE.with(|live| {
        if let Some(dir) = std::env::var_os("FUZZ_WRITE_SEEDS") {
            static ONCE: std::sync::Once = std::sync::Once::new();
            ONCE.call_once(|| {
                let dir = std::path::PathBuf::from(dir);
                std::fs::create_dir_all(&dir).expect("the seed folder");
                for (k, file) in [
                    (0u8, "tongue_after_one_step"),
                    (1, "controller_after_one_step"),
                ] {
                    let mut seed = vec![k];
                    seed.extend_from_slice(&live[k as usize].blob);
                    std::fs::write(dir.join(file), seed).expect("a seed file");
                }
            });
        }
        let mode = mode % 6;
        let l = &live[(mode % 2) as usize];
        match mode {
            0 | 1 => {
                l.deserialize(rest, |_, _| {});
            }
            2 | 3 => {
                if rest.first().is_some_and(|&b| b & 1 == 1) && rest.len() >= 3 {
                    // A new tail from an offset: a prefix of the real blob
                    // (no copy of the 1.4 MB blob beyond the offset).
                    let at = u16::from_le_bytes([rest[1], rest[2]]) as usize % (l.blob.len() + 1);
                    let mut blob = Vec::with_capacity(at + rest.len() - 3);
                    blob.extend_from_slice(&l.blob[..at]);
                    blob.extend_from_slice(&rest[3..]);
                    l.deserialize(&blob, |_, _| {});
                } else {
                    // (offset, xor) edits applied in place to the instance's
                    // scratch copy of the real blob and undone afterwards
                    // (no 1.4 MB clone, compare or bit count per input).
                    let edits: Vec<(usize, u8)> = rest
                        .get(1..)
                        .unwrap_or(&[])
                        .chunks_exact(3)
                        .map(|e| {
                            (
                                u16::from_le_bytes([e[0], e[1]]) as usize % l.blob.len(),
                                e[2],
                            )
                        })
                        .collect();
                    let mut scratch = l.scratch.borrow_mut();
                    for &(at, x) in &edits {
                        scratch[at] ^= x;
                    }
                    let mut touched: Vec<usize> = edits.iter().map(|e| e.0).collect();
                    touched.sort_unstable();
                    touched.dedup();
                    let bits: u32 = touched
                        .iter()
                        .map(|&at| (scratch[at] ^ l.blob[at]).count_ones())
                        .sum();
                    let s = l.deserialize(&scratch, |_, _| {});
                    for &(at, x) in edits.iter().rev() {
                        scratch[at] ^= x;
                    }
                    debug_assert!(touched.iter().all(|&at| scratch[at] == l.blob[at]));
                    // CRC-32 detects every error of up to 3 flipped bits.
                    if bits > 0 && bits <= 3 {
                        assert_eq!(s, fmi2Error, "{bits} flipped bits accepted");
                    }
                }
            }
            _ => {
                let mut blob = rest.to_vec();
                if blob.len() >= 4 {
                    let n = blob.len() - 4;
                    let crc = crc32(&blob[..n]);
                    blob[n..].copy_from_slice(&crc.to_le_bytes());
                }
                l.deserialize(&blob, |l, st| {
                    let before = l.rec.count();
                    let s = fmi2SetFMUstate(l.c, st);
                    check(&l.rec, before, s, "fmi2SetFMUstate");
                    if s == fmi2OK && mode == 5 {
                        let before = l.rec.count();
                        let s = fmi2DoStep(l.c, 1.0, 1.0, 1);
                        check(&l.rec, before, s, "fmi2DoStep");
                    }
                });
            }
        }
        // The intact blob still opens: the controller's after every input,
        // the tongue's (1.4 MB, ~10 ms to check) after every 64th.
        thread_local!(static RUNS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) });
        let n = RUNS.with(|r| {
            r.set(r.get() + 1);
            r.get()
        });
        if mode % 2 == 1 || n % 64 == 1 {
            assert_eq!(
                l.deserialize(&l.blob, |_, _| {}),
                fmi2OK,
                "the intact blob was refused"
            );
        }
    });
});
