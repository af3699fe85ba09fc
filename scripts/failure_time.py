"""Time to fmi2Discard of a step the solver cannot carry (issue 13), through
a packaged FMU with fmpy: the tongue at equilibrium under 100 N (input
driven, ten 1-s steps of 10 N; below the incisor contact near 150 N, where
a step takes more than the default budget and smaller steps find the
tongue giving way near 163 N), then one 1-s step to 10 kN. Prints the wall
time and the process CPU time of that fmi2DoStep (the CPU time does not
depend on the machine's load), its status and the logged reason, per run and the
median.

    /work/main/.venv/bin/python scripts/failure_time.py [--fmu fmu/Laryngoscopy.fmu]
        [--runs 5] [--budget N]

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


def one_run(d, md, budget, f_loaded=100.0, f_absurd=1.0e4):
    vr = {v.name: v.valueReference for v in md.modelVariables}
    messages = []
    cb, _log = recording_callbacks(messages)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="failure-time")
    s.instantiate(callbacks=cb, loggingOn=False)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setBoolean([vr["use_builtin_load_curve"]], [False])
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
    a = ap.parse_args()
    d = extract(a.fmu)
    md = read_model_description(d)
    walls, cpus = [], []
    for i in range(a.runs):
        wall, cpu, status, reason = one_run(d, md, a.budget)
        walls.append(wall)
        cpus.append(cpu)
        print(f"run {i + 1}: {wall:.3f} s wall, {cpu:.3f} s CPU, status {status}: {reason}", flush=True)
    for what, x in (("wall", walls), ("CPU", cpus)):
        print(f"{what}: median {statistics.median(x):.3f} s over {a.runs} runs (min {min(x):.3f}, max {max(x):.3f})")


if __name__ == "__main__":
    main()
