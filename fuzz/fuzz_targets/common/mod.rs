//! What the FMI targets share: an importer's logger that records every
//! message per instance, the callbacks around it, a byte reader that decodes
//! the fuzzer's input into choices, and the invariant check of a call.
#![allow(dead_code)]

use laryngoscopy::fmi2::shell::*;
use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr};

/// The messages one instance handed to its logger.
#[derive(Default)]
pub struct Recorder {
    /// (status, category, message) of every call of the logger.
    pub messages: RefCell<Vec<(fmi2Status, String, String)>>,
}

impl Recorder {
    pub fn count(&self) -> usize {
        self.messages.borrow().len()
    }
}

/// The importer's logger: FMI 2.0's C-variadic `fmi2CallbackLogger`
/// (`#![feature(c_variadic)]`, with the RUSTC_BOOTSTRAP=1 that cargo fuzz
/// needs anyway). The FMU passes the format "%s" and the message as the one
/// variadic argument; both are read and recorded.
///
/// # Safety
/// `env` is a live `Recorder`; the strings are NUL-terminated (the FMU's
/// side of the contract).
pub unsafe extern "C" fn recording_logger(
    env: fmi2ComponentEnvironment,
    name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
    mut args: ...
) {
    assert!(!env.is_null(), "the logger got a NULL componentEnvironment");
    assert!(!name.is_null() && !category.is_null() && !message.is_null());
    let rec = unsafe { &*(env as *const Recorder) };
    let fmt = unsafe { CStr::from_ptr(message) };
    let text = if fmt == c"%s" {
        let p: *const c_char = unsafe { args.arg::<*const c_char>() };
        assert!(!p.is_null(), "NULL %s argument");
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    } else {
        assert!(
            !fmt.to_bytes().contains(&b'%'),
            "a format other than %s with a directive: {fmt:?}"
        );
        fmt.to_string_lossy().into_owned()
    };
    let cat = unsafe { CStr::from_ptr(category) }
        .to_string_lossy()
        .into_owned();
    rec.messages.borrow_mut().push((status, cat, text));
}

/// The callbacks of one instance, its environment the recorder.
pub fn callbacks(rec: &Recorder) -> Box<fmi2CallbackFunctions> {
    Box::new(fmi2CallbackFunctions {
        logger: Some(recording_logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: rec as *const Recorder as *mut c_void,
    })
}

/// The invariant of every call on a live instance: a known status, never
/// fmi2Fatal (an internal panic, which libFuzzer's panic hook turns into a
/// crash before that anyway), and an error or discard comes with at least
/// one logged message for that instance.
pub fn check(rec: &Recorder, before: usize, status: fmi2Status, what: &str) {
    assert!(
        (fmi2OK..=fmi2Error).contains(&status),
        "{what} returned status {status}; log: {:?}",
        rec.messages.borrow().get(before..)
    );
    if status >= fmi2Discard {
        assert!(
            rec.count() > before,
            "{what} returned {status} without logging a message"
        );
        let msgs = rec.messages.borrow();
        assert!(
            msgs[before..].iter().any(|(_, _, m)| !m.is_empty()),
            "{what}: only empty messages logged"
        );
    }
}

/// Decodes the fuzzer's bytes; past the end every read is 0, so any input
/// is a complete program.
pub struct Bytes<'a> {
    pub data: &'a [u8],
    pub pos: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }
    pub fn done(&self) -> bool {
        self.pos >= self.data.len()
    }
    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    pub fn u64(&mut self) -> u64 {
        (self.u32() as u64) | ((self.u32() as u64) << 32)
    }
    /// A number in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n <= 256 {
            self.u8() as usize % n
        } else {
            self.u32() as usize % n
        }
    }
    /// True with probability about k/256.
    pub fn chance(&mut self, k: u8) -> bool {
        self.u8() < k
    }
    /// Up to `max` bytes.
    pub fn bytes(&mut self, max: usize) -> &'a [u8] {
        let n = self.below(max + 1);
        let start = self.pos.min(self.data.len());
        let end = (start + n).min(self.data.len());
        self.pos += n;
        &self.data[start..end]
    }
}
