"""Time to fmi2Discard of a step the solver cannot carry (issue 13), through
a packaged FMU with fmpy: the tongue at equilibrium under --loaded N
(75 N; input driven, ten 1-s steps; the calibrated default gives way near
84 N, a named collapse; the figures of docs/failure_time.md were measured
at 100 N on the default of sessions 9 to 11, `calibrated-v2`, which gives
way near 122 N), then one 1-s step to 10 kN. Prints the wall
time and the process CPU time of that fmi2DoStep (the CPU time does not
depend on the machine's load), its status and the logged reason, per run and the
median.

    /work/main/.venv/bin/python scripts/failure_time.py [--fmu fmu/Laryngoscopy.fmu]
        [--runs 5] [--budget N] [--loaded 75] [--patient NAME]

--budget sets max_step_iterations (omit: its start value; 1000000: no
practical budget, the behaviour before it existed). An FMU without the
parameter (an older build) is run with its own settings."""

import argparse
import statistics
import sys
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "fmu"))
from fmu_common import recording_callbacks  # noqa: E402


def one_run(d, md, budget, f_loaded=75.0, f_absurd=1.0e4, patient=None):
    vr = {v.name: v.valueReference for v in md.modelVariables}
    messages = []
    cb, _log = recording_callbacks(messages)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="failure-time")
    s.instantiate(callbacks=cb, loggingOn=False)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setBoolean([vr["use_builtin_load_curve"]], [False])
    if patient:
        s.setString([vr["patient_file"]], [patient])
    if budget is not None and "max_step_iterations" in vr:
        s.setInteger([vr["max_step_iterations"]], [budget])
    s.exitInitializationMode()
    do_step = s.dll.fmi2DoStep
    for k in range(10):  # to equilibrium under f_loaded at t = 10 s
        s.setReal([vr["blade_force"]], [f_loaded * (k + 1) / 10])
        status = do_step(s.component, float(k), 1.0, 1)
        if status != 0:
            raise SystemExit(f"loading failed at t = {k}: status {status}")
    s.setReal([vr["blade_force"]], [f_absurd])
    t0, c0 = time.perf_counter(), time.process_time()
    status = do_step(s.component, 10.0, 1.0, 1)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    reason = [m for st, _, m in messages if st == 2]
    s.terminate()
    s.freeInstance()
    return wall, cpu, status, reason[-1] if reason else ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmu", default=str(Path(__file__).resolve().parents[1] / "fmu" / "Laryngoscopy.fmu"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--budget", type=int, default=None)
    ap.add_argument("--loaded", type=float, default=75.0, help="force before the jump, N")
    ap.add_argument("--patient", default=None, help="patient_file (a built-in name or a file)")
    a = ap.parse_args()
    d = extract(a.fmu)
    md = read_model_description(d)
    walls, cpus = [], []
    for i in range(a.runs):
        wall, cpu, status, reason = one_run(d, md, a.budget, f_loaded=a.loaded, patient=a.patient)
        walls.append(wall)
        cpus.append(cpu)
        print(f"run {i + 1}: {wall:.3f} s wall, {cpu:.3f} s CPU, status {status}: {reason}", flush=True)
    for what, x in (("wall", walls), ("CPU", cpus)):
        print(f"{what}: median {statistics.median(x):.3f} s over {a.runs} runs (min {min(x):.3f}, max {max(x):.3f})")


if __name__ == "__main__":
    main()
