#!/usr/bin/env python3
"""Wall time of the viscoelastic Model Exchange run of fmu/Laryngoscopy.fmu
under fmpy's CVode (issue 13), against the Co-Simulation run of the same
input, and the accuracy of ME against CS.

The protocol: material 3 (viscoelastic, relaxation_time 11 s), the built-in
load curve off, `blade_force` a ramp-hold-release input (0 N at 0 s, ramp to
35 N at 5 s, hold to 12 s, release to 0 N at 14 s, hold to 17 s), output
interval 0.25 s, 0 to 17 s. The ME run is fmpy's
`simulate_fmu(fmi_type='ModelExchange', solver='CVode')` (relative
tolerance 1e-5, fmpy's default); the Co-Simulation reference gets the
input one output interval ahead (see `ramp_hold_release`). Accuracy: max |view_ME - view_CS| against
max |view_CS| (the norm of tests/fmu/test_model_exchange.py, 1 %).

    .venv/bin/python scripts/me_speed.py [--runs 3] [--timeout SECONDS] [--fmu FILE]
    .venv/bin/python scripts/me_speed.py --protocol builtin   # the 35-N curve, 1-s outputs

Prints each run's wall time, the median, the number of right-hand sides
(fmi2GetDerivatives calls) of the last ME run, and the deviation.
"""

import argparse
import shutil
import statistics
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model

ROOT = Path(__file__).resolve().parents[1]
FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
START = {"material": 3, "relaxation_time": 11.0, "use_builtin_load_curve": False}
# the run of tests/fmu/test_model_exchange.py: the built-in 35-N curve, 1-s outputs
BUILTIN = {"use_builtin_load_curve": True, "peak_force": 35.0, "material": 3, "relaxation_time": 11.0}
OUTPUT_INTERVAL = 0.25
STOP = 17.0


RAMP = ([0.0, 5.0, 12.0, 14.0, 17.0], [0.0, 35.0, 35.0, 0.0, 0.0])


def ramp_hold_release(lead=0.0):
    """The input table; with `lead` the force of `lead` seconds later
    (F(t + lead)), for the Co-Simulation reference: fmpy's Co-Simulation
    loop sets the input at the start t of a step and the FMU applies it at
    its end t + h, while its Model Exchange loop sets it at every output
    point, so the outputs at t of both carry F(t) only when the
    Co-Simulation input leads by one output interval."""
    t, f = RAMP
    times = sorted({0.0, STOP} | {max(0.0, x - lead) for x in t})
    force = np.interp(np.array(times) + lead, t, f)
    return np.array(list(zip(times, force)), dtype=[("time", np.float64), ("blade_force", np.float64)])


def run(fmu, fmi_type, timeout=None, protocol="ramp", patient=None):
    """One fmpy run (`patient`: the `patient_file` start value, a built-in
    name or a file; None: the embedded default); for Model Exchange also the number of right-hand
    sides (fmi2GetDerivatives calls, counted by wrapping the instance's
    method, which costs nothing measurable; fmpy's fmi_call_logger would
    format every 3360-state array)."""
    unzipdir = extract(str(fmu))
    md = read_model_description(unzipdir)
    kw, counter = {}, [0]
    if fmi_type == "ModelExchange":
        inst = FMU2Model(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName="me_speed",
        )
        inner = inst.getDerivatives

        def counted(*args):
            counter[0] += 1
            return inner(*args)

        inst.getDerivatives = counted
        inst.instantiate()
        kw = {"solver": "CVode", "fmu_instance": inst}
    extra = {} if patient is None else {"patient_file": patient}
    if protocol == "builtin":
        kw.update(start_values={**BUILTIN, **extra}, output_interval=1.0)
    else:
        lead = OUTPUT_INTERVAL if fmi_type == "CoSimulation" else 0.0
        kw.update(start_values={**START, **extra}, input=ramp_hold_release(lead), output_interval=OUTPUT_INTERVAL)
    t0 = time.perf_counter()
    r = simulate_fmu(
        unzipdir,
        model_description=md,
        fmi_type=fmi_type,
        stop_time=STOP,
        timeout=timeout,
        **kw,
    )
    wall = time.perf_counter() - t0
    if fmi_type == "ModelExchange":
        inst.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    return r, wall, counter[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--fmu", default=str(FMU), help="the FMU (default fmu/Laryngoscopy.fmu)")
    ap.add_argument(
        "--protocol",
        choices=["ramp", "builtin"],
        default="ramp",
        help="ramp: the ramp-hold-release input, 0.25-s outputs (default); builtin: the built-in curve, 1-s outputs",
    )
    ap.add_argument("--patient", default=None, help="patient_file start value (built-in name or file; default: the embedded default)")
    ap.add_argument("--timeout", type=float, default=None, help="fmpy's timeout per ME run (s)")
    a = ap.parse_args()
    cs, t_cs, _ = run(a.fmu, "CoSimulation", protocol=a.protocol, patient=a.patient)
    print(f"Co-Simulation: {t_cs:.2f} s, {len(cs)} output points")
    times = []
    me = None
    for k in range(a.runs):
        me, t, rhs = run(a.fmu, "ModelExchange", timeout=a.timeout, protocol=a.protocol, patient=a.patient)
        times.append(t)
        print(
            f"Model Exchange run {k + 1}: {t:.2f} s, {len(me)} output points "
            f"(last t = {me['time'][-1]:.2f} s), {rhs} right-hand sides"
        )
    print(f"Model Exchange median of {a.runs}: {statistics.median(times):.2f} s")
    n = min(len(me), len(cs))
    dev = np.abs(me["view"][:n] - cs["view"][:n])
    scale = np.abs(cs["view"]).max()
    print(
        f"max |view_ME - view_CS| = {dev.max():.3e} m = {100 * dev.max() / scale:.3f} % of "
        f"max|view_CS| = {scale:.4e} m (over {n} points)"
    )


if __name__ == "__main__":
    main()
