"""Concurrency (issue 13, HARDENING.md): 16 fmpy FMU2Slave pairs, each a
Laryngoscopy instance (fmu/Laryngoscopy.fmu) coupled with a
HandForceController instance (fmu/HandForceController.fmu), in 16 Python
threads, give results bit-identical to the same runs done serially
(ctypes releases the GIL during the FMU's calls, so the steps run
concurrently). Each pair has its own parameter set (material 1 to 4,
stiffness, the controller's target and gain); inside the thread it takes
both FMU states, serialises and deserialises them, runs on, and repeats
the continuation from the restored and the deserialised states.

The callbacks are fmu_common.recording_callbacks: fmpy's native log proxy
keeps one process-wide pointer to the last Python logger registered, so
there is one process logger (see fmu_common), never a per-instance one.

This replaces test_fmu.py's eight-thread test (8 threads of the 35-N
curve from 0 to 17 s against one serial run): job 0 is that run (start
values, the 35-N input curve), here for STEPS + 3 STEPS steps."""

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmu_common import recording_callbacks

ROOT = Path(__file__).resolve().parents[2]
TONGUE = ROOT / "fmu" / "Laryngoscopy.fmu"
HAND = ROOT / "fmu" / "HandForceController.fmu"
THREADS = 16
STEPS = 2  # 1-s steps before the states are taken, and in each continuation

# Laryngoscopy
BLADE_FORCE, VIEW, MATERIAL, STIFFNESS, BUILTIN = 1, 100, 200, 201, 207
TONGUE_REALS = [100, 101, 102, 103, 104, 105, 106]
NEWTON_ITERATIONS = 107
# HandForceController
HAND_VIEW, HAND_FORCE, TARGET_VIEW, KP = 1, 100, 200, 201
HAND_REALS = [100, 101, 102]


@pytest.fixture(scope="module")
def units(tmp_path_factory):
    assert TONGUE.is_file() and HAND.is_file(), "run `bash scripts/build-fmu` first"
    out = {}
    for key, fmu in (("tongue", TONGUE), ("hand", HAND)):
        d = extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp(key)))
        out[key] = (d, read_model_description(d))
    return out


def curve_35(t):
    inp = np.genfromtxt(ROOT / "fmu" / "Laryngoscopy_in.csv", delimiter=",", names=True)
    return float(np.interp(t, inp["time"], inp["blade_force"]))


def job(k):
    """Parameter set of job k; job 0: the start values on the 35-N curve."""
    if k == 0:
        return dict(material=None, stiffness=None, target=None, kp=None, preload=curve_35)
    return dict(
        material=1 + k % 4,
        stiffness=2.0e5 + 2.5e4 * (k // 4),
        target=0.012 + 0.001 * (k % 3),
        kp=600.0 + 50.0 * (k % 5),
        preload=lambda t, k=k: 5.0 + k % 7,
    )


def slave(unit, name):
    d, md = unit
    messages = []
    cb, _ = recording_callbacks(messages)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(callbacks=cb, loggingOn=False)
    s._keep = (cb, messages)  # the callbacks live as long as the instance
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    return s


def run(tongue, hand, j, t, n, trace):
    """n coupled 1-s steps from t: the hand's force plus the job's preload
    (job 0: the 35-N curve alone) drives the tongue, whose view drives the
    hand. Appends every output of every step to trace; returns t."""
    for _ in range(n):
        force = j["preload"](t) + (0.0 if j["material"] is None else hand.getReal([HAND_FORCE])[0])
        tongue.setReal([BLADE_FORCE], [force])
        tongue.doStep(t, 1.0)
        hand.setReal([HAND_VIEW], tongue.getReal([VIEW]))
        hand.doStep(t, 1.0)
        t += 1.0
        trace.append(tuple(tongue.getReal(TONGUE_REALS) + tongue.getInteger([NEWTON_ITERATIONS])
                           + hand.getReal(HAND_REALS)))
    return t


def run_job(units, k):
    j = job(k)
    tongue, hand = slave(units["tongue"], f"tongue{k}"), slave(units["hand"], f"hand{k}")
    tongue.setBoolean([BUILTIN], [False])
    if j["material"] is not None:
        tongue.setInteger([MATERIAL], [j["material"]])
        tongue.setReal([STIFFNESS], [j["stiffness"]])
        hand.setReal([TARGET_VIEW, KP], [j["target"], j["kp"]])
    tongue.exitInitializationMode()
    hand.exitInitializationMode()
    trace = []
    t = run(tongue, hand, j, 0.0, STEPS, trace)
    states = [(s, s.getFMUstate()) for s in (tongue, hand)]
    copies = [(s, s.deSerializeFMUstate(bytes(s.serializeFMUstate(st)))) for s, st in states]
    run(tongue, hand, j, t, STEPS, trace)
    first = list(trace)
    for restored in (states, copies):
        for s, st in restored:
            s.setFMUstate(st)
        again = []
        run(tongue, hand, j, t, STEPS, again)
        assert again == first[-STEPS:], f"job {k}: the continuation from a restored state differs"
        trace += again
    for s, st in states + copies:
        s.freeFMUstate(st)
    for s in (tongue, hand):
        s.terminate()
        s.freeInstance()
    return trace


def test_sixteen_threads_of_both_units_give_the_serial_results_bit_for_bit(units):
    t0 = time.perf_counter()
    serial = [run_job(units, k) for k in range(THREADS)]
    t_serial = time.perf_counter() - t0
    results, failures = {}, []

    def one(k):
        try:
            results[k] = run_job(units, k)
        except Exception as e:  # noqa: BLE001 (reported below)
            failures.append((k, repr(e)))

    t0 = time.perf_counter()
    threads = [threading.Thread(target=one, args=(k,)) for k in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    t_threads = time.perf_counter() - t0
    print(f"{THREADS} pairs: serial {t_serial:.2f} s, {THREADS} threads {t_threads:.2f} s")
    assert not failures, failures
    assert sorted(results) == list(range(THREADS))
    for k in range(THREADS):
        assert len(results[k]) == 4 * STEPS
        assert results[k] == serial[k], f"job {k}: the threaded run differs from the serial one"
    assert len({tuple(r) for r in serial}) == THREADS, "each parameter set has its own results"
