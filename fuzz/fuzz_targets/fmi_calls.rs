//! Random sequences of FMI 2.0 calls on the exported C functions of the
//! library (the same `extern "C"` functions the shared object exports),
//! with a recording logger per instance.
//!
//! The input is decoded by hand ([`common::Bytes`]): a unit (the tongue
//! `Laryngoscopy`, the `HandForceController`, or a wrong or NULL GUID), an
//! interface, logging on or off, whether the usual set-up (setupExperiment,
//! enter and exit initialisation) runs first, then up to 40 operations from
//! a menu. Value references are mostly valid ones of the unit's variable
//! table, values mostly inside the declared range (sometimes at or just
//! beyond a bound, NaN, ±Inf, huge, raw bits); step sizes mostly sane.
//! The tongue's `mesh_refinement` is kept at its coarsest legal value 1
//! (values outside the range are still tried), and at most 3 doSteps run
//! per input, so an execution stays cheap.
//!
//! Invariants: no crash, no hang, no panic (libFuzzer's panic hook aborts
//! on any panic, even one the shell's catch_unwind would have caught), every
//! status a known one and never fmi2Fatal, and every fmi2Error or
//! fmi2Discard of a call on an instance (and every failed fmi2Instantiate
//! with a logger) comes with at least one logged message.
#![no_main]
#![feature(c_variadic)]

mod common;

use common::{callbacks, check, Bytes, Recorder};
use laryngoscopy::fmi2::generic::description::{Variable, VariableType};
use laryngoscopy::fmi2::hand_force_controller::model_description as ctrl;
use laryngoscopy::fmi2::model_description as tongue;
use laryngoscopy::fmi2::shell::*;
use laryngoscopy::model::Value;
use libfuzzer_sys::fuzz_target;
use std::ffi::{c_char, CString};
use std::sync::LazyLock;

struct UnitInfo {
    guid: &'static str,
    variables: Vec<Variable>,
    step: f64,
    stop: f64,
}

static UNITS: LazyLock<[UnitInfo; 2]> = LazyLock::new(|| {
    let t = tongue::unit_description(tongue::GUID);
    let c = ctrl::unit_description(ctrl::GUID);
    let info = |guid, d: laryngoscopy::fmi2::generic::description::UnitDescription| {
        let e = d.default_experiment.expect("a default experiment");
        UnitInfo {
            guid,
            variables: d.variables,
            step: e.step_size,
            stop: e.stop_time,
        }
    };
    [info(tongue::GUID, t), info(ctrl::GUID, c)]
});

const MAX_STEPS: usize = 3;

/// With FUZZ_STATS set, how many inputs reached what (printed after each
/// input; replay a corpus with `-runs=0` to measure its shares).
mod stats {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    pub static INPUTS: AtomicUsize = AtomicUsize::new(0);
    pub static STEP_OK: AtomicUsize = AtomicUsize::new(0);
    pub static GET_STATE_OK: AtomicUsize = AtomicUsize::new(0);
    pub static SET_STATE_OK: AtomicUsize = AtomicUsize::new(0);
    pub static SERIALIZE_OK: AtomicUsize = AtomicUsize::new(0);
    pub static DESERIALIZE_OK: AtomicUsize = AtomicUsize::new(0);
    pub static ERROR_LOGGED: AtomicUsize = AtomicUsize::new(0);
    thread_local!(pub static SEEN: std::cell::Cell<u8> = const { std::cell::Cell::new(0) });
    pub fn mark(bit: u8) {
        SEEN.with(|s| s.set(s.get() | bit));
    }
    pub fn end() {
        let seen = SEEN.with(|s| s.replace(0));
        if std::env::var_os("FUZZ_STATS").is_none() {
            return;
        }
        let all = [
            &STEP_OK,
            &GET_STATE_OK,
            &SET_STATE_OK,
            &SERIALIZE_OK,
            &DESERIALIZE_OK,
            &ERROR_LOGGED,
        ];
        for (k, c) in all.iter().enumerate() {
            if seen & (1 << k) != 0 {
                c.fetch_add(1, Relaxed);
            }
        }
        let n = INPUTS.fetch_add(1, Relaxed) + 1;
        eprintln!(
            "fmi_calls stats: inputs {n}, doStep OK {}, getFMUstate OK {}, setFMUstate OK {}, serialize OK {}, deserialize OK {}, an error or discard (logged) {}",
            STEP_OK.load(Relaxed), GET_STATE_OK.load(Relaxed), SET_STATE_OK.load(Relaxed),
            SERIALIZE_OK.load(Relaxed), DESERIALIZE_OK.load(Relaxed), ERROR_LOGGED.load(Relaxed)
        );
    }
}

/// A Real for variable `v`: mostly in its declared range.
fn real(b: &mut Bytes, v: Option<&Variable>) -> f64 {
    let (min, max, start) = match v {
        Some(v) => (
            v.min.and_then(as_f64),
            v.max.and_then(as_f64),
            v.start.and_then(as_f64),
        ),
        None => (None, None, None),
    };
    let start = start.unwrap_or(0.0);
    let f = b.u16() as f64 / 65535.0;
    match b.u8() {
        0..=139 => match (min, max) {
            (Some(lo), Some(hi)) => lo + f * (hi - lo),
            (Some(lo), None) => lo + f * 2.0 * (start - lo).abs().max(1.0),
            (None, Some(hi)) => hi - f * 2.0 * (hi - start).abs().max(1.0),
            (None, None) => start + (f - 0.5) * 2.0 * start.abs().max(1.0),
        },
        140..=179 => start,
        180..=194 => min.or(max).unwrap_or(start),
        195..=209 => max.or(min).unwrap_or(start),
        210..=217 => min.map_or(-1.0, |m| m - m.abs().max(1.0) * 1e-9),
        218..=225 => max.map_or(1e9, |m| m + m.abs().max(1.0) * 1e-9),
        226..=231 => f64::NAN,
        232..=235 => f64::INFINITY,
        236..=239 => f64::NEG_INFINITY,
        240..=243 => [
            1e300,
            -1e300,
            1e-300,
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            1e4,
            1e6,
        ][b.below(8)],
        _ => f64::from_bits(b.u64()),
    }
}

fn as_f64(v: Value) -> Option<f64> {
    match v {
        Value::Real(x) => Some(x),
        Value::Integer(i) => Some(i as f64),
        _ => None,
    }
}

fn as_i32(v: Value) -> Option<i32> {
    match v {
        Value::Integer(i) => Some(i),
        _ => None,
    }
}

/// An Integer for `v`: mostly in range; `mesh_refinement` stays 1 inside
/// its range (a refined mesh makes an execution hundreds of times slower).
fn integer(b: &mut Bytes, v: Option<&Variable>) -> i32 {
    let (min, max) = v.map_or((None, None), |v| {
        (v.min.and_then(as_i32), v.max.and_then(as_i32))
    });
    let coarse = v.is_some_and(|v| v.name == "mesh_refinement");
    match b.u8() {
        0..=179 => {
            if coarse {
                1
            } else {
                let (lo, hi) = (min.unwrap_or(-3), max.unwrap_or(100));
                lo + (b.u32() % ((hi as i64 - lo as i64 + 1).max(1) as u32)) as i32
            }
        }
        180..=199 => min.unwrap_or(0).saturating_sub(1),
        200..=219 => max.unwrap_or(0).saturating_add(1),
        220..=229 => [0, -1, i32::MIN, i32::MAX][b.below(4)],
        _ => b.u32() as i32,
    }
}

fn boolean(b: &mut Bytes) -> i32 {
    match b.u8() {
        0..=119 => fmi2False,
        120..=239 => fmi2True,
        _ => b.u32() as i32,
    }
}

fn string_value(b: &mut Bytes) -> CString {
    let raw = b.bytes(24);
    let s: Vec<u8> = raw.iter().map(|&c| if c == 0 { b'?' } else { c }).collect();
    CString::new(s).expect("no NUL")
}

/// A value reference: mostly one of the unit's variables, of the wanted
/// type where there is one; sometimes any variable, sometimes unknown.
fn pick_vr<'u>(
    b: &mut Bytes,
    unit: &'u UnitInfo,
    want: Option<BaseKind>,
) -> (u32, Option<&'u Variable>) {
    let vars = &unit.variables;
    match b.u8() {
        0..=199 => {
            let typed: Vec<&Variable> = vars
                .iter()
                .filter(|v| want.is_none_or(|w| w.matches(&v.kind)))
                .collect();
            let pool: Vec<&Variable> = if typed.is_empty() {
                vars.iter().collect()
            } else {
                typed
            };
            let v = pool[b.below(pool.len())];
            (v.value_reference, Some(v))
        }
        200..=229 => {
            let v = &vars[b.below(vars.len())];
            (v.value_reference, Some(v))
        }
        _ => (b.u32(), None),
    }
}

#[derive(Clone, Copy)]
enum BaseKind {
    Real,
    Integer,
    Boolean,
    String,
}

impl BaseKind {
    fn matches(self, k: &VariableType) -> bool {
        matches!(
            (self, k),
            (BaseKind::Real, VariableType::Real)
                | (BaseKind::Integer, VariableType::Integer)
                | (BaseKind::Integer, VariableType::Enumeration { .. })
                | (BaseKind::Boolean, VariableType::Boolean)
                | (BaseKind::String, VariableType::String)
        )
    }
}

/// One live instance and what belongs to it.
struct Instance {
    c: fmi2Component,
    rec: Box<Recorder>,
    _cb: Box<fmi2CallbackFunctions>,
    unit: Option<&'static UnitInfo>,
    states: [fmi2FMUstate; 2],
    blobs: Vec<Vec<u8>>,
    time: f64,
}

impl Instance {
    /// Runs `f` on the instance and checks the invariant.
    fn run(&self, what: &str, f: impl FnOnce(fmi2Component) -> fmi2Status) -> fmi2Status {
        let before = self.rec.count();
        let s = f(self.c);
        check(&self.rec, before, s, what);
        let ok = s == fmi2OK || s == fmi2Warning;
        let bit = match what {
            "fmi2DoStep" if ok => 1,
            "fmi2GetFMUstate" if ok => 2,
            "fmi2SetFMUstate" if ok => 4,
            "fmi2SerializeFMUstate" if ok => 8,
            "fmi2DeSerializeFMUstate" if ok => 16,
            _ if s >= fmi2Discard => 32,
            _ => 0,
        };
        stats::mark(bit);
        s
    }

    fn free(mut self) {
        for k in 0..2 {
            let mut s = self.states[k];
            let st = self.run("fmi2FreeFMUstate", |c| fmi2FreeFMUstate(c, &mut s));
            // Freeing is allowed in every state but Fatal (never reached).
            assert_eq!(st, fmi2OK, "fmi2FreeFMUstate");
            self.states[k] = std::ptr::null_mut();
        }
        fmi2FreeInstance(self.c);
    }
}

/// fmi2Instantiate with choices from `b`; None when it (rightly) failed.
fn instantiate(b: &mut Bytes) -> Option<Instance> {
    let units = &*UNITS;
    let (guid, unit): (Option<CString>, Option<&'static UnitInfo>) = match b.u8() % 16 {
        0..=8 => (Some(CString::new(units[0].guid).unwrap()), Some(&units[0])),
        9..=13 => (Some(CString::new(units[1].guid).unwrap()), Some(&units[1])),
        14 => (
            Some(CString::new("{00000000-0000-0000-0000-000000000000}").unwrap()),
            None,
        ),
        _ => (None, None),
    };
    let kind = match b.u8() {
        0..=229 => fmi2CoSimulation,
        230..=249 => fmi2ModelExchange,
        _ => b.u32() as i32,
    };
    let name_choice = b.u8();
    let name: Option<CString> = match name_choice {
        0..=249 => Some(c"fuzzed".to_owned()),
        250..=252 => Some(c"".to_owned()),
        _ => None,
    };
    let resource: Option<CString> = match b.u8() {
        0..=239 => None,
        240..=247 => Some(c"file:///nonexistent/resources".to_owned()),
        _ => Some(c"http://example.invalid/x".to_owned()),
    };
    let logging = if b.chance(64) { fmi2True } else { fmi2False };
    let rec = Box::<Recorder>::default();
    let cb = callbacks(&rec);
    let ptr = |s: &Option<CString>| s.as_ref().map_or(std::ptr::null(), |s| s.as_ptr());
    let before = rec.count();
    let c = fmi2Instantiate(
        ptr(&name),
        kind,
        ptr(&guid),
        ptr(&resource),
        &*cb,
        fmi2False,
        logging,
    );
    if c.is_null() {
        assert!(
            rec.count() > before,
            "fmi2Instantiate returned NULL without logging a message"
        );
        return None;
    }
    let unit = unit.expect("an instance only for a known GUID");
    Some(Instance {
        c,
        rec,
        _cb: cb,
        unit: Some(unit),
        states: [std::ptr::null_mut(); 2],
        blobs: Vec::new(),
        time: 0.0,
    })
}

fn setup(inst: &mut Instance, b: &mut Bytes) {
    let unit = inst.unit.expect("unit");
    let (tol_def, tol) = (b.chance(32) as i32, real(b, None));
    let start = match b.u8() {
        0..=219 => 0.0,
        220..=239 => b.u8() as f64 * 0.5,
        _ => real(b, None),
    };
    let (stop_def, stop) = match b.u8() {
        0..=199 => (fmi2True, unit.stop),
        200..=229 => (fmi2False, 0.0),
        _ => (fmi2True, real(b, None)),
    };
    let s = inst.run("fmi2SetupExperiment", |c| {
        fmi2SetupExperiment(c, tol_def, tol, start, stop_def, stop)
    });
    if s == fmi2OK {
        inst.time = start;
    }
}

fn step_size(b: &mut Bytes, unit: &UnitInfo) -> f64 {
    match b.u8() {
        0..=149 => unit.step,
        150..=219 => unit.step * [0.5, 0.25, 0.1, 0.01, 2.0, 1e-6][b.below(6)],
        220..=229 => 0.0,
        230..=237 => -unit.step,
        238..=241 => f64::NAN,
        242..=245 => f64::INFINITY,
        246..=249 => 1e300,
        _ => f64::from_bits(b.u64()),
    }
}

fn crc_fix(blob: &mut [u8]) {
    if blob.len() >= 4 {
        let n = blob.len() - 4;
        let crc = crc32(&blob[..n]);
        blob[n..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// IEEE CRC-32 (the envelope's trailer), bitwise: blobs are small.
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

fn op(inst: &mut Instance, b: &mut Bytes, steps: &mut usize) {
    let unit = inst.unit.expect("unit");
    match b.u8() % 24 {
        0 => setup(inst, b),
        1 => {
            inst.run("fmi2EnterInitializationMode", |c| {
                fmi2EnterInitializationMode(c)
            });
        }
        2 => {
            inst.run("fmi2ExitInitializationMode", |c| {
                fmi2ExitInitializationMode(c)
            });
        }
        3 | 4 => {
            let n = [1, 1, 1, 2, 3, 0][b.below(6)];
            let mut vrs = Vec::new();
            let mut vals = Vec::new();
            for _ in 0..n {
                let (vr, v) = pick_vr(b, unit, Some(BaseKind::Real));
                vrs.push(vr);
                vals.push(real(b, v));
            }
            inst.run("fmi2SetReal", |c| {
                fmi2SetReal(c, vrs.as_ptr(), n, vals.as_ptr())
            });
        }
        5 => {
            let n = [1, 1, 2, 0][b.below(4)];
            let mut vrs = Vec::new();
            let mut vals = Vec::new();
            for _ in 0..n {
                let (vr, v) = pick_vr(b, unit, Some(BaseKind::Integer));
                vrs.push(vr);
                vals.push(integer(b, v));
            }
            inst.run("fmi2SetInteger", |c| {
                fmi2SetInteger(c, vrs.as_ptr(), n, vals.as_ptr())
            });
        }
        6 => {
            let n = [1, 1, 2, 0][b.below(4)];
            let mut vrs = Vec::new();
            let mut vals = Vec::new();
            for _ in 0..n {
                vrs.push(pick_vr(b, unit, Some(BaseKind::Boolean)).0);
                vals.push(boolean(b));
            }
            inst.run("fmi2SetBoolean", |c| {
                fmi2SetBoolean(c, vrs.as_ptr(), n, vals.as_ptr())
            });
        }
        7 => {
            let (vr, _) = pick_vr(b, unit, Some(BaseKind::String));
            let s = string_value(b);
            let null = b.chance(16);
            let p: fmi2String = if null { std::ptr::null() } else { s.as_ptr() };
            inst.run("fmi2SetString", |c| fmi2SetString(c, &vr, 1, &p));
        }
        8 => {
            // Getters of every type on a few value references.
            let n = b.below(4);
            let vrs: Vec<u32> = (0..n).map(|_| pick_vr(b, unit, None).0).collect();
            match b.u8() % 4 {
                0 => {
                    let mut out = vec![0.0; n];
                    inst.run("fmi2GetReal", |c| {
                        fmi2GetReal(c, vrs.as_ptr(), n, out.as_mut_ptr())
                    });
                }
                1 => {
                    let mut out = vec![0; n];
                    inst.run("fmi2GetInteger", |c| {
                        fmi2GetInteger(c, vrs.as_ptr(), n, out.as_mut_ptr())
                    });
                }
                2 => {
                    let mut out = vec![0; n];
                    inst.run("fmi2GetBoolean", |c| {
                        fmi2GetBoolean(c, vrs.as_ptr(), n, out.as_mut_ptr())
                    });
                }
                _ => {
                    let mut out: Vec<*const c_char> = vec![std::ptr::null(); n];
                    inst.run("fmi2GetString", |c| {
                        fmi2GetString(c, vrs.as_ptr(), n, out.as_mut_ptr())
                    });
                }
            }
        }
        9 | 10 | 11 => {
            if *steps >= MAX_STEPS {
                return;
            }
            *steps += 1;
            let h = step_size(b, unit);
            let t = if b.chance(230) {
                inst.time
            } else {
                real(b, None)
            };
            let s = inst.run("fmi2DoStep", |c| fmi2DoStep(c, t, h, fmi2True));
            if s == fmi2OK || s == fmi2Warning {
                inst.time = t + h;
            }
        }
        12 | 13 => {
            let k = b.below(2);
            let mut st = inst.states[k];
            inst.run("fmi2GetFMUstate", |c| fmi2GetFMUstate(c, &mut st));
            inst.states[k] = st;
        }
        14 => {
            let k = b.below(2);
            let st = inst.states[k];
            inst.run("fmi2SetFMUstate", |c| fmi2SetFMUstate(c, st));
        }
        15 => {
            let k = b.below(2);
            let mut st = inst.states[k];
            inst.run("fmi2FreeFMUstate", |c| fmi2FreeFMUstate(c, &mut st));
            inst.states[k] = st;
        }
        16 => {
            let st = inst.states[b.below(2)];
            let mut size = 0usize;
            let s = inst.run("fmi2SerializedFMUstateSize", |c| {
                fmi2SerializedFMUstateSize(c, st, &mut size)
            });
            if s == fmi2OK {
                let short = b.chance(16);
                let n = if short {
                    size.saturating_sub(1 + b.below(8))
                } else {
                    size
                };
                let mut blob = vec![0u8; n];
                let s = inst.run("fmi2SerializeFMUstate", |c| {
                    fmi2SerializeFMUstate(c, st, blob.as_mut_ptr() as *mut fmi2Byte, n)
                });
                assert!(!short || s == fmi2Error, "a too small buffer was accepted");
                if s == fmi2OK && inst.blobs.len() < 3 {
                    inst.blobs.push(blob);
                }
            }
        }
        17 => {
            // Deserialise an intact, a mutated, or an arbitrary blob.
            let mut blob = match (inst.blobs.len(), b.u8() % 4) {
                (0, _) | (_, 3) => b.bytes(64).to_vec(),
                (n, _) => inst.blobs[b.below(n)].clone(),
            };
            let intact = !blob.is_empty() && b.chance(128);
            if !intact && !blob.is_empty() {
                match b.u8() % 4 {
                    0 => {
                        let i = b.below(blob.len());
                        blob[i] ^= 1 << (b.u8() % 8);
                    }
                    1 => blob.truncate(b.below(blob.len())),
                    2 => {
                        let i = b.below(blob.len());
                        blob[i] = b.u8();
                        crc_fix(&mut blob);
                    }
                    _ => blob.extend_from_slice(b.bytes(8)),
                }
            }
            let k = b.below(2);
            let mut st = inst.states[k];
            let s = inst.run("fmi2DeSerializeFMUstate", |c| {
                fmi2DeSerializeFMUstate(c, blob.as_ptr() as *const fmi2Byte, blob.len(), &mut st)
            });
            inst.states[k] = st;
            if intact && inst.blobs.iter().any(|x| *x == blob) {
                assert_eq!(s, fmi2OK, "an intact blob of this instance was refused");
            }
        }
        18 => {
            let s = inst.run("fmi2Reset", |c| fmi2Reset(c));
            if s == fmi2OK {
                inst.time = 0.0;
            }
        }
        19 => {
            inst.run("fmi2Terminate", |c| fmi2Terminate(c));
        }
        20 => {
            let on = boolean(b);
            let names = [
                c"logAll".as_ptr(),
                c"logStatusError".as_ptr(),
                c"logEvents".as_ptr(),
                c"noSuchCategory".as_ptr(),
            ];
            let n = b.below(3);
            let cats: Vec<fmi2String> = (0..n).map(|_| names[b.below(4)]).collect();
            inst.run("fmi2SetDebugLogging", |c| {
                fmi2SetDebugLogging(c, on, n, cats.as_ptr())
            });
        }
        21 => {
            // NULL pointers where the API lets the FMU check them.
            match b.u8() % 8 {
                0 => inst.run("fmi2GetReal(NULL)", |c| {
                    fmi2GetReal(c, std::ptr::null(), 1, std::ptr::null_mut())
                }),
                1 => inst.run("fmi2SetReal(NULL)", |c| {
                    fmi2SetReal(c, std::ptr::null(), 2, std::ptr::null())
                }),
                2 => inst.run("fmi2SetReal(n=0)", |c| {
                    fmi2SetReal(c, std::ptr::null(), 0, std::ptr::null())
                }),
                3 => inst.run("fmi2GetFMUstate(NULL)", |c| {
                    fmi2GetFMUstate(c, std::ptr::null_mut())
                }),
                4 => inst.run("fmi2SetFMUstate(NULL)", |c| {
                    fmi2SetFMUstate(c, std::ptr::null_mut())
                }),
                5 => inst.run("fmi2SerializedFMUstateSize(NULL)", |c| {
                    fmi2SerializedFMUstateSize(c, std::ptr::null_mut(), std::ptr::null_mut())
                }),
                6 => inst.run("fmi2DeSerializeFMUstate(NULL)", |c| {
                    fmi2DeSerializeFMUstate(c, std::ptr::null(), 4, std::ptr::null_mut())
                }),
                _ => inst.run("fmi2GetString(NULL)", |c| {
                    fmi2GetString(c, std::ptr::null(), 3, std::ptr::null_mut())
                }),
            };
        }
        22 => {
            // Status inquiries and the unsupported Co-Simulation calls.
            let kind = [
                fmi2DoStepStatus,
                1,
                fmi2LastSuccessfulTime,
                fmi2Terminated,
                b.u8() as i32,
            ][b.below(5)];
            match b.u8() % 6 {
                0 => {
                    let mut v = 0;
                    inst.run("fmi2GetStatus", |c| fmi2GetStatus(c, kind, &mut v))
                }
                1 => {
                    let mut v = 0.0;
                    inst.run("fmi2GetRealStatus", |c| fmi2GetRealStatus(c, kind, &mut v))
                }
                2 => {
                    let mut v = 0;
                    inst.run("fmi2GetIntegerStatus", |c| {
                        fmi2GetIntegerStatus(c, kind, &mut v)
                    })
                }
                3 => {
                    let mut v = 0;
                    inst.run("fmi2GetBooleanStatus", |c| {
                        fmi2GetBooleanStatus(c, kind, &mut v)
                    })
                }
                4 => inst.run("fmi2CancelStep", |c| fmi2CancelStep(c)),
                _ => {
                    let mut v: fmi2String = std::ptr::null();
                    inst.run("fmi2GetStringStatus", |c| {
                        fmi2GetStringStatus(c, kind, &mut v)
                    })
                }
            };
        }
        _ => {
            // Model Exchange calls and directional derivatives (an error on
            // a Co-Simulation instance, logged; the ME instance's real path).
            let n = b.below(4);
            let mut x = vec![0.0; n];
            match b.u8() % 6 {
                0 => inst.run("fmi2SetTime", |c| fmi2SetTime(c, real(b, None))),
                1 => inst.run("fmi2GetContinuousStates", |c| {
                    fmi2GetContinuousStates(c, x.as_mut_ptr(), n)
                }),
                2 => inst.run("fmi2GetDerivatives", |c| {
                    fmi2GetDerivatives(c, x.as_mut_ptr(), n)
                }),
                3 => inst.run("fmi2EnterEventMode", |c| fmi2EnterEventMode(c)),
                4 => inst.run("fmi2EnterContinuousTimeMode", |c| {
                    fmi2EnterContinuousTimeMode(c)
                }),
                _ => {
                    let (u, _) = pick_vr(b, unit, Some(BaseKind::Real));
                    let (k, _) = pick_vr(b, unit, Some(BaseKind::Real));
                    let seed = [1.0];
                    let mut out = [0.0];
                    inst.run("fmi2GetDirectionalDerivative", |c| {
                        fmi2GetDirectionalDerivative(
                            c,
                            &u,
                            1,
                            &k,
                            1,
                            seed.as_ptr(),
                            out.as_mut_ptr(),
                        )
                    })
                }
            };
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    // Calls on a NULL instance: fmi2Error, nothing to log to.
    if b.chance(4) {
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 1.0, 1), fmi2Error);
        fmi2FreeInstance(std::ptr::null_mut());
    }
    let mut steps = 0;
    let mut instances = 0;
    while !b.done() && instances < 2 {
        instances += 1;
        let Some(mut inst) = instantiate(&mut b) else {
            continue;
        };
        // The usual start, so most inputs get to step mode.
        if b.chance(200) {
            setup(&mut inst, &mut b);
            inst.run("fmi2EnterInitializationMode", |c| {
                fmi2EnterInitializationMode(c)
            });
            if b.chance(64) {
                // A parameter or two set in initialisation mode.
                for _ in 0..b.below(3) {
                    op(&mut inst, &mut b, &mut steps);
                }
            }
            inst.run("fmi2ExitInitializationMode", |c| {
                fmi2ExitInitializationMode(c)
            });
        }
        for _ in 0..40 {
            if b.done() {
                break;
            }
            if b.chance(3) {
                break; // free this instance, maybe make another
            }
            op(&mut inst, &mut b, &mut steps);
        }
        inst.free();
    }
    stats::end();
});
