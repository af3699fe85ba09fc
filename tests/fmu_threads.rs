//! Concurrency (issue 13): 16 instance pairs on 16 threads give results
//! bit-identical to the same runs done serially; instances never share
//! mutable state.
//!
//! Each thread couples a `Laryngoscopy` instance (its own material, 1 to 4,
//! and stiffness) with a `HandForceController` instance (its own gains and
//! target) through the exported `extern "C"` fmi2 functions of the library
//! (the functions of the cdylib, called in process), for a few 1-s steps
//! on the default (coarsest) mesh, with fmi2GetFMUstate / fmi2SetFMUstate
//! and a serialise / deserialise round trip of both units inside the
//! thread. Every output of every step is compared bit for bit with the
//! serial run of the same parameter set.
#![allow(non_snake_case)]

use laryngoscopy::fmi2::hand_force_controller::model_description::GUID as CONTROLLER_GUID;
use laryngoscopy::fmi2::model_description::GUID as LARYNGOSCOPY_GUID;
use laryngoscopy::fmi2::shell::*;
use std::ffi::CString;
use std::time::Instant;

mod common;
use common::quiet_callbacks as callbacks;

const THREADS: usize = 16;
/// 1-s communication steps before the state is taken, and after it.
const STEPS: usize = 2;

// Laryngoscopy: blade_force 1 (input); view .. volume_ratio 100..106,
// newton_iterations 107; material 200, stiffness 201,
// use_builtin_load_curve 207.
const LAR_REAL_OUT: [fmi2ValueReference; 7] = [100, 101, 102, 103, 104, 105, 106];
// HandForceController: view 1 (input); blade_force, force_demand,
// view_error 100..102; target_view 200, proportional_gain 201,
// integral_gain 202.
const HFC_REAL_OUT: [fmi2ValueReference; 3] = [100, 101, 102];

/// The parameter set of job `k`.
#[derive(Clone, Copy, Debug)]
struct Job {
    material: fmi2Integer,
    stiffness: f64,
    target_view: f64,
    proportional_gain: f64,
    /// Added to the controller's force at the tongue's input, N.
    preload: f64,
}

fn job(k: usize) -> Job {
    Job {
        material: 1 + (k % 4) as fmi2Integer,
        stiffness: 2.0e5 + 2.5e4 * (k / 4) as f64,
        target_view: 0.012 + 0.001 * (k % 3) as f64,
        proportional_gain: 600.0 + 50.0 * (k % 5) as f64,
        preload: 5.0 + (k % 7) as f64,
    }
}

/// Every output of every communication point, as bits.
type Trace = Vec<u64>;

struct Pair {
    lar: fmi2Component,
    hfc: fmi2Component,
    // the callbacks outlive the instances
    _cb: Box<fmi2CallbackFunctions>,
}

fn ok(status: fmi2Status, what: &str) {
    assert_eq!(status, fmi2OK, "{what}");
}

impl Pair {
    fn new(k: usize, j: Job) -> Pair {
        let cb = Box::new(callbacks());
        let make = |unit: &str, guid: &str| {
            let name = CString::new(format!("{unit}{k}")).unwrap();
            let guid = CString::new(guid).unwrap();
            let c = fmi2Instantiate(
                name.as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                std::ptr::null(),
                &*cb,
                0,
                0,
            );
            assert!(!c.is_null(), "{unit}{k}");
            ok(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), "setup");
            ok(fmi2EnterInitializationMode(c), "enter initialisation");
            c
        };
        let lar = make("laryngoscopy", LARYNGOSCOPY_GUID);
        ok(fmi2SetInteger(lar, &200, 1, &j.material), "material");
        ok(fmi2SetReal(lar, &201, 1, &j.stiffness), "stiffness");
        ok(fmi2SetBoolean(lar, &207, 1, &fmi2False), "input driven");
        ok(fmi2ExitInitializationMode(lar), "exit initialisation");
        let hfc = make("controller", CONTROLLER_GUID);
        ok(fmi2SetReal(hfc, &200, 1, &j.target_view), "target_view");
        ok(
            fmi2SetReal(hfc, &201, 1, &j.proportional_gain),
            "proportional_gain",
        );
        ok(fmi2ExitInitializationMode(hfc), "exit initialisation");
        Pair { lar, hfc, _cb: cb }
    }

    /// `n` coupled 1-s steps from `t`: the controller's force (plus the
    /// job's preload) drives the tongue, the tongue's view the controller.
    fn run(&self, j: Job, t: &mut f64, n: usize, trace: &mut Trace) {
        for _ in 0..n {
            let mut force = 0.0;
            ok(fmi2GetReal(self.hfc, &100, 1, &mut force), "force");
            let load = force + j.preload;
            ok(fmi2SetReal(self.lar, &1, 1, &load), "blade_force");
            ok(fmi2DoStep(self.lar, *t, 1.0, 1), "tongue step");
            let mut view = 0.0;
            ok(fmi2GetReal(self.lar, &100, 1, &mut view), "view");
            ok(fmi2SetReal(self.hfc, &1, 1, &view), "view in");
            ok(fmi2DoStep(self.hfc, *t, 1.0, 1), "controller step");
            *t += 1.0;
            let mut lo = [0.0; 7];
            ok(
                fmi2GetReal(self.lar, LAR_REAL_OUT.as_ptr(), 7, lo.as_mut_ptr()),
                "outputs",
            );
            let mut iterations = 0;
            ok(
                fmi2GetInteger(self.lar, &107, 1, &mut iterations),
                "iterations",
            );
            let mut ho = [0.0; 3];
            ok(
                fmi2GetReal(self.hfc, HFC_REAL_OUT.as_ptr(), 3, ho.as_mut_ptr()),
                "outputs",
            );
            trace.extend(lo.iter().chain(&ho).map(|x| x.to_bits()));
            trace.push(iterations as u64);
        }
    }
}

/// A state of one instance and a copy of it through serialise and
/// deserialise.
fn state_and_copy(c: fmi2Component) -> (fmi2FMUstate, fmi2FMUstate) {
    let mut s: fmi2FMUstate = std::ptr::null_mut();
    ok(fmi2GetFMUstate(c, &mut s), "get state");
    let mut size = 0;
    ok(fmi2SerializedFMUstateSize(c, s, &mut size), "size");
    let mut bytes = vec![0 as fmi2Byte; size];
    ok(
        fmi2SerializeFMUstate(c, s, bytes.as_mut_ptr(), size),
        "serialise",
    );
    let mut d: fmi2FMUstate = std::ptr::null_mut();
    ok(
        fmi2DeSerializeFMUstate(c, bytes.as_ptr(), size, &mut d),
        "deserialise",
    );
    (s, d)
}

/// Job `k`: STEPS coupled steps; both states taken (and copied by
/// serialisation); STEPS more; back to the states, STEPS again; to the
/// deserialised copies, STEPS again; terminate and free. The trace is
/// everything the three continuations and the first run output.
fn run_job(k: usize) -> Trace {
    let j = job(k);
    let p = Pair::new(k, j);
    let mut trace = Trace::new();
    let mut t = 0.0;
    p.run(j, &mut t, STEPS, &mut trace);
    let (ls, ld) = state_and_copy(p.lar);
    let (hs, hd) = state_and_copy(p.hfc);
    let t_state = t;
    p.run(j, &mut t, STEPS, &mut trace);
    let first = trace.len();
    for (l, h) in [(ls, hs), (ld, hd)] {
        ok(fmi2SetFMUstate(p.lar, l), "set state");
        ok(fmi2SetFMUstate(p.hfc, h), "set state");
        let mut again = Trace::new();
        let mut t = t_state;
        p.run(j, &mut t, STEPS, &mut again);
        assert_eq!(
            again[..],
            trace[first - again.len()..first],
            "job {k}: the continuation from the restored state differs"
        );
        trace.extend(again);
    }
    for (c, mut s) in [(p.lar, ls), (p.lar, ld), (p.hfc, hs), (p.hfc, hd)] {
        ok(fmi2FreeFMUstate(c, &mut s), "free state");
    }
    ok(fmi2Terminate(p.lar), "terminate");
    ok(fmi2Terminate(p.hfc), "terminate");
    fmi2FreeInstance(p.lar);
    fmi2FreeInstance(p.hfc);
    trace
}

#[test]
fn sixteen_threads_give_the_serial_results_bit_for_bit() {
    let t0 = Instant::now();
    let serial: Vec<Trace> = (0..THREADS).map(run_job).collect();
    let t_serial = t0.elapsed();
    let t0 = Instant::now();
    let threads: Vec<_> = (0..THREADS)
        .map(|k| std::thread::spawn(move || run_job(k)))
        .collect();
    let parallel: Vec<Trace> = threads.into_iter().map(|h| h.join().unwrap()).collect();
    let t_parallel = t0.elapsed();
    eprintln!(
        "{THREADS} pairs (Laryngoscopy + HandForceController): serial {:.2} s, \
         {THREADS} threads {:.2} s",
        t_serial.as_secs_f64(),
        t_parallel.as_secs_f64()
    );
    for k in 0..THREADS {
        assert_eq!(parallel[k].len(), 4 * STEPS * 11);
        assert!(
            parallel[k] == serial[k],
            "job {k} ({:?}): the threaded run differs from the serial one",
            job(k)
        );
    }
    // the parameter sets differ, so do their results (no instance sees
    // another's parameters)
    for a in 0..THREADS {
        for b in a + 1..THREADS {
            assert_ne!(serial[a], serial[b], "jobs {a} and {b}");
        }
    }
}
