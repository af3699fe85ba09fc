//! Random sequences of FMI 2.0 calls on the exported C functions of the
//! library (the same `extern "C"` functions the shared object exports),
//! with a recording logger per instance.
//!
//! The input is decoded by hand ([`common::Bytes`]), up to two instances
//! per input. Three of four are the process's initialised tongue (the
//! [`Snapshot`]), restored by fmi2SetFMUstate or fmi2DeSerializeFMUstate to
//! t = 0 or to after its first step; the others come from fmi2Instantiate:
//! a unit (the tongue `Laryngoscopy`, the `HandForceController`, or a wrong
//! or NULL GUID), an interface, logging on or off, the resource URI of
//! fuzz/resources, a patient (`patient_file`: mostly the 8-brick
//! fuzz/resources/tiny.json, sometimes the 24-brick small.json, unreadable
//! files, about 1 in 4,096 the 280-brick default subject), whether the usual
//! set-up (setupExperiment, enter and exit initialisation) runs first. Then
//! up to 40 operations from a menu. Value references are mostly valid ones
//! of the unit's variable table, values mostly inside the declared range
//! (sometimes at or just beyond a bound, NaN, ±Inf, huge, raw bits); step
//! sizes mostly sane. The tongue's `mesh_refinement` inside its range is 1,
//! or 2 on the tiny mesh (values outside the range are still tried), and at
//! most 3 doSteps run per input, so an execution stays cheap: the FMI layer
//! does not depend on the mesh size, which only sets vector lengths in the
//! engine (docs/fuzzing.md compares the coverage with the 280-brick runs).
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

/// Of 256, the instances that are the snapshot's (the rest go through
/// fmi2Instantiate and, mostly, the usual start).
const SNAPSHOT_SHARE: u8 = 192;

/// The fuzzer's `resources/` folder (fuzz/resources): patient files that a
/// tongue instance reads through its `patient_file` parameter, a relative
/// path resolved against the resource URI of fmi2Instantiate, as an
/// importer's FMU would read a patient shipped in its resources.
const RESOURCES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/resources");

/// The tongue mesh a tongue instance will build at the end of
/// initialisation, as far as the fuzzer knows it (it bounds the
/// `mesh_refinement` values tried inside the range).
#[derive(Clone, Copy, PartialEq, Debug)]
enum Mesh {
    /// fuzz/resources/tiny.json: the default subject on 2 × 2 × 2 bricks.
    Tiny,
    /// fuzz/resources/small.json: 3 × 4 × 2 bricks.
    Small,
    /// The embedded default subject or a built-in patient: 7 × 8 × 5 = 280
    /// bricks, hundreds of times slower per input under ASan.
    Default,
    /// A patient file that cannot be read: exitInitialization fails.
    Unreadable,
}

/// A `patient_file` value, as a user sets it (the fuzzer's own patients,
/// mostly the tiny one, so an input solves real steps in milliseconds),
/// and the mesh it gives. The 280-brick default (the empty string, or a
/// built-in name) only in about 1 of 4,096 choices: its initialisation
/// alone costs seconds under ASan (docs/fuzzing.md).
fn patient_choice(b: &mut Bytes) -> (CString, Mesh) {
    let tiny = || (c"tiny.json".to_owned(), Mesh::Tiny);
    match b.u8() {
        0..=199 => tiny(),
        200..=219 => (c"small.json".to_owned(), Mesh::Small),
        220..=229 => (
            CString::new(format!("{RESOURCES}/tiny.json")).unwrap(),
            Mesh::Tiny,
        ),
        230..=235 => (c"invalid.json".to_owned(), Mesh::Unreadable),
        236..=240 => (c"truncated.json".to_owned(), Mesh::Unreadable),
        241..=245 => (c"no-such-patient.json".to_owned(), Mesh::Unreadable),
        246..=250 => (c"../resources/tiny.json/".to_owned(), Mesh::Unreadable),
        _ => {
            if b.chance(16) {
                let name = ["", "default", "calibrated", "plausible-v1"][b.below(4)];
                (CString::new(name).unwrap(), Mesh::Default)
            } else {
                tiny()
            }
        }
    }
}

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

/// An Integer for `v`: mostly in range; `mesh_refinement` inside its range
/// is 1, or 2 on the tiny mesh (8 → 64 bricks; a refined 280-brick mesh
/// makes an execution hundreds of times slower).
fn integer(b: &mut Bytes, v: Option<&Variable>, mesh: Mesh) -> i32 {
    let (min, max) = v.map_or((None, None), |v| {
        (v.min.and_then(as_i32), v.max.and_then(as_i32))
    });
    let coarse = v.is_some_and(|v| v.name == "mesh_refinement");
    match b.u8() {
        0..=179 => {
            if coarse {
                if mesh == Mesh::Tiny && b.chance(32) {
                    2
                } else {
                    1
                }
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
    /// The mesh of the parameters in each state slot.
    state_mesh: [Mesh; 2],
    /// Serialised states and the mesh of their parameters.
    blobs: Vec<(Vec<u8>, Mesh)>,
    time: f64,
    /// The tongue's mesh at the next initialisation (Tiny for the
    /// controller, which has none).
    mesh: Mesh,
    /// The process's initialised tongue ([`Snapshot`]), lent to this input.
    persistent: bool,
    /// A call succeeded that changed what fmi2SetFMUstate does not restore
    /// (experiment, mode, logging, parameters, the input's `set` flag): a
    /// persistent instance is then freed, not kept for the next input.
    dirty: bool,
}

/// Calls after which a persistent instance is no longer the one the
/// snapshot restores (when they succeed).
const DIRTYING: [&str; 12] = [
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Reset",
    "fmi2SetDebugLogging",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2SetTime",
    "fmi2EnterEventMode",
    "fmi2GetDirectionalDerivative",
];

/// One initialised tongue instance per process (the tiny patient, the
/// usual start), and two of its states, in memory and serialised: at t = 0
/// and after one 1-s step. An input in snapshot mode borrows the instance
/// and first restores one of the states, by fmi2SetFMUstate or by
/// fmi2DeSerializeFMUstate and fmi2SetFMUstate, instead of instantiating
/// and initialising (a model build costs ≈ 30 ms under ASan even on 8
/// bricks). After an input that made it [`Instance::dirty`] it is freed and
/// built again on the next use, so that every input starts from the same
/// instance (libFuzzer needs a reproducible execution).
struct Snapshot {
    inst: Instance,
    states: [fmi2FMUstate; 2],
    blobs: [Vec<u8>; 2],
    times: [f64; 2],
}

thread_local! {
    static SNAPSHOT: std::cell::RefCell<Option<Snapshot>> = const { std::cell::RefCell::new(None) };
}

impl Snapshot {
    fn build() -> Snapshot {
        let unit = &UNITS[0];
        let rec = Box::<Recorder>::default();
        let cb = callbacks(&rec);
        let guid = CString::new(unit.guid).unwrap();
        let uri = CString::new(format!("file://{RESOURCES}")).unwrap();
        let c = fmi2Instantiate(
            c"snapshot".as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            uri.as_ptr(),
            &*cb,
            fmi2False,
            fmi2False,
        );
        assert!(!c.is_null(), "the snapshot instance");
        let inst = Instance {
            c,
            rec,
            _cb: cb,
            unit: Some(unit),
            states: [std::ptr::null_mut(); 2],
            state_mesh: [Mesh::Tiny; 2],
            blobs: Vec::new(),
            time: 0.0,
            mesh: Mesh::Tiny,
            persistent: true,
            dirty: false,
        };
        let vr = patient_vr(unit);
        let name = c"tiny.json";
        let p: fmi2String = name.as_ptr();
        let ok = |s: fmi2Status, what: &str| assert_eq!(s, fmi2OK, "snapshot: {what}");
        ok(fmi2SetString(c, &vr, 1, &p), "patient_file");
        ok(
            fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, unit.stop),
            "setup",
        );
        ok(fmi2EnterInitializationMode(c), "enter initialisation");
        ok(fmi2ExitInitializationMode(c), "exit initialisation");
        let mut states = [std::ptr::null_mut(); 2];
        let mut blobs = [Vec::new(), Vec::new()];
        for k in 0..2 {
            if k == 1 {
                ok(fmi2DoStep(c, 0.0, unit.step, fmi2True), "doStep");
            }
            ok(fmi2GetFMUstate(c, &mut states[k]), "getFMUstate");
            let mut n = 0;
            ok(fmi2SerializedFMUstateSize(c, states[k], &mut n), "size");
            let mut blob = vec![0u8; n];
            ok(
                fmi2SerializeFMUstate(c, states[k], blob.as_mut_ptr() as *mut fmi2Byte, n),
                "serialize",
            );
            blobs[k] = blob;
        }
        inst.rec.messages.borrow_mut().clear();
        Snapshot {
            inst,
            states,
            blobs,
            times: [0.0, unit.step],
        }
    }
}

/// The persistent tongue instance, restored to one of the snapshot's
/// states (chosen by `b`); an intact restore must succeed.
fn borrow_snapshot(b: &mut Bytes) -> Instance {
    let snap = SNAPSHOT
        .with(|s| s.borrow_mut().take())
        .unwrap_or_else(Snapshot::build);
    let k = b.below(2);
    let c = snap.inst.c;
    if b.chance(192) {
        assert_eq!(
            fmi2SetFMUstate(c, snap.states[k]),
            fmi2OK,
            "snapshot restore"
        );
    } else {
        let blob = &snap.blobs[k];
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        let s = fmi2DeSerializeFMUstate(c, blob.as_ptr() as *const fmi2Byte, blob.len(), &mut st);
        assert_eq!(s, fmi2OK, "snapshot deserialise");
        assert_eq!(
            fmi2SetFMUstate(c, st),
            fmi2OK,
            "snapshot restore (deserialised)"
        );
        assert_eq!(fmi2FreeFMUstate(c, &mut st), fmi2OK);
    }
    let Snapshot {
        mut inst,
        states,
        blobs,
        times,
    } = snap;
    inst.rec.messages.borrow_mut().clear();
    inst.time = times[k];
    inst.mesh = Mesh::Tiny;
    inst.dirty = false;
    // The instance goes back into SNAPSHOT in Instance::free.
    SPARE.with(|s| *s.borrow_mut() = Some((states, blobs, times)));
    inst
}

type Spare = ([fmi2FMUstate; 2], [Vec<u8>; 2], [f64; 2]);

thread_local! {
    /// The snapshot's states while its instance is lent to an input.
    static SPARE: std::cell::RefCell<Option<Spare>> = const { std::cell::RefCell::new(None) };
}

fn patient_vr(unit: &UnitInfo) -> u32 {
    unit.variables
        .iter()
        .find(|v| v.name == "patient_file")
        .expect("the tongue's patient_file")
        .value_reference
}

impl Instance {
    /// Runs `f` on the instance and checks the invariant.
    fn run(&mut self, what: &str, f: impl FnOnce(fmi2Component) -> fmi2Status) -> fmi2Status {
        let before = self.rec.count();
        let s = f(self.c);
        check(&self.rec, before, s, what);
        let ok = s == fmi2OK || s == fmi2Warning;
        if ok && DIRTYING.contains(&what) {
            self.dirty = true;
        }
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
        if self.persistent {
            let (states, blobs, times) = SPARE
                .with(|s| s.borrow_mut().take())
                .expect("the snapshot's states");
            if !self.dirty {
                self.blobs.clear();
                SNAPSHOT.with(|s| {
                    *s.borrow_mut() = Some(Snapshot {
                        inst: self,
                        states,
                        blobs,
                        times,
                    })
                });
                return;
            }
            // Its states are freed with it; a new one is built when needed.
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
        0..=223 => Some(CString::new(format!("file://{RESOURCES}")).unwrap()),
        224..=239 => None,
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
        state_mesh: [Mesh::Tiny; 2],
        blobs: Vec::new(),
        time: 0.0,
        mesh: Mesh::Tiny,
        persistent: false,
        dirty: false,
    })
}

/// A tongue instance's patient (`patient_file`, from [`patient_choice`]),
/// set right after fmi2Instantiate and fmi2Reset; the empty name leaves
/// the start value (the embedded default subject).
fn set_patient(inst: &mut Instance, b: &mut Bytes) {
    let unit = inst.unit.expect("unit");
    if unit.guid != tongue::GUID {
        return;
    }
    let (name, mesh) = patient_choice(b);
    inst.mesh = mesh;
    if name.is_empty() {
        return;
    }
    let vr = patient_vr(unit);
    let p: fmi2String = name.as_ptr();
    let s = inst.run("fmi2SetString(patient_file)", |c| {
        fmi2SetString(c, &vr, 1, &p)
    });
    assert_eq!(
        s, fmi2OK,
        "patient_file {name:?} refused before initialisation"
    );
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
                vals.push(integer(b, v, inst.mesh));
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
            let (vr, v) = pick_vr(b, unit, Some(BaseKind::String));
            let patient = v.is_some_and(|v| v.name == "patient_file");
            let (s, mesh) = if patient && b.chance(224) {
                patient_choice(b)
            } else {
                // Never empty: "" names the 280-brick default subject.
                let mut s = string_value(b);
                if s.is_empty() {
                    s = c"?".to_owned();
                }
                (s, Mesh::Unreadable)
            };
            let null = b.chance(16);
            let p: fmi2String = if null { std::ptr::null() } else { s.as_ptr() };
            let st = inst.run("fmi2SetString", |c| fmi2SetString(c, &vr, 1, &p));
            if st == fmi2OK && patient {
                inst.mesh = mesh;
            }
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
        9..=11 => {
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
            let s = inst.run("fmi2GetFMUstate", |c| fmi2GetFMUstate(c, &mut st));
            inst.states[k] = st;
            if s == fmi2OK {
                inst.state_mesh[k] = inst.mesh;
            }
        }
        14 => {
            let k = b.below(2);
            let st = inst.states[k];
            if inst.run("fmi2SetFMUstate", |c| fmi2SetFMUstate(c, st)) == fmi2OK {
                inst.mesh = inst.state_mesh[k];
            }
        }
        15 => {
            let k = b.below(2);
            let mut st = inst.states[k];
            inst.run("fmi2FreeFMUstate", |c| fmi2FreeFMUstate(c, &mut st));
            inst.states[k] = st;
        }
        16 => {
            let k = b.below(2);
            let st = inst.states[k];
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
                    inst.blobs.push((blob, inst.state_mesh[k]));
                }
            }
        }
        17 => {
            // Deserialise an intact, a mutated, or an arbitrary blob.
            let (mut blob, mut mesh) = match (inst.blobs.len(), b.u8() % 4) {
                (0, _) | (_, 3) => (b.bytes(64).to_vec(), Mesh::Default),
                (n, _) => inst.blobs[b.below(n)].clone(),
            };
            let intact = !blob.is_empty() && b.chance(128);
            if !intact && !blob.is_empty() {
                // An edit that is accepted may have changed a parameter:
                // refinement 1 from then on.
                mesh = Mesh::Default;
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
            if s == fmi2OK {
                inst.state_mesh[k] = mesh;
            }
            if intact && inst.blobs.iter().any(|(x, _)| *x == blob) {
                assert_eq!(s, fmi2OK, "an intact blob of this instance was refused");
            }
        }
        18 => {
            let s = inst.run("fmi2Reset", |c| fmi2Reset(c));
            if s == fmi2OK {
                // The start values again: the importer sets its patient again.
                inst.time = 0.0;
                set_patient(inst, b);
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
        // Mostly the process's initialised tongue, restored from a snapshot;
        // otherwise a new instance of any unit from fmi2Instantiate on.
        let snapshot = b.chance(SNAPSHOT_SHARE);
        let mut inst = if snapshot {
            borrow_snapshot(&mut b)
        } else {
            let Some(mut inst) = instantiate(&mut b) else {
                continue;
            };
            set_patient(&mut inst, &mut b);
            inst
        };
        // The usual start, so most inputs get to step mode.
        if !snapshot && b.chance(200) {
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
