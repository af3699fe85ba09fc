#!/usr/bin/env python3
"""The tongue FMU coupled with a model of the anaesthetist's hand, in fmpy.

A fixed-step Gauss-Seidel co-simulation master on fmpy's ``FMU2Slave``:
at each communication point t_k

1. the tongue (``fmu/Laryngoscopy.fmu``) gets the hand's force F_k as its
   input ``blade_force`` (the load it reaches at the end of the step) and
   steps to t_k + h; its output ``view`` is the view of the cords at t_k + h;
2. the controller (``fmu/HandForceController.fmu``, or any FMU with an input
   ``view`` and an output ``blade_force``, e.g. the PythonFMU one) gets that
   view and steps to t_k + h; its ``blade_force`` is F_{k+1}.

A tongue step that does not converge returns fmi2Discard: the master
restores the tongue's state at t_k (fmi2SetFMUstate), halves the step, and
goes on with the input interpolated to the shorter step (the same load rate),
doubling the step again after four accepted steps, up to the nominal step.
With ``rollback=True`` every step is also taken twice, the second time after
restoring both units to t_k with fmi2GetFMUstate/fmi2SetFMUstate; the two
must agree bit for bit (the master raises otherwise).

The operating point is fixed here, with its sources, before any coupled run
(issue 12; it was not tuned to make the tests pass):

* patient ``calibrated-v1``: the reproduction issue's calibrated patient of
  sessions 7 and 8, on which this operating point was set
  (``docs/calibration/calibration.md``; ``larynx patient --name calibrated-v1``;
  ``calibrated`` is now the session-9 refit);
* material 2 (Mooney-Rivlin), stiffness 4e6 dyn/cm^2 = 4e5 Pa: the paper's
  stiffness of its Fig. 16 and 52 N Mooney-Rivlin points, inside the
  calibrated patient's Mooney-Rivlin range where the easy view reaches
  1.6 cm below 52 N (3.96-4.14e6 dyn/cm^2 at 47.6 N, 4.38-4.55e6 at 52 N:
  ``docs/reproduction/calibrated-v1-full/REPRODUCTION.md``);
* target view 1.6 cm (the paper's easy view) and force limit 52 N (the top
  of the paper's 20-52 N range): the controller FMU's start values;
* the easy case: no prosthesis; the difficult case: a 1.5 cm prosthesis on
  the upper incisors (``prosthesis_thickness`` = 0.015 m).

Usage::

    python scripts/couple.py --out docs/coupling          # both cases, h = 0.1 s
    python scripts/couple.py --case easy --step 0.05 --stop 20 --out out/
    python scripts/couple.py --controller fmu/PyHandForceController.fmu --out out/

writes ``coupled_<case>.csv`` (time, blade_force, view, force_demand,
at_force_limit, blade_angle, step) per case and ``coupled.png`` (force and
view against time).
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parents[1]
TONGUE_FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
CONTROLLER_FMU = ROOT / "fmu" / "HandForceController.fmu"

#: The operating point (module docstring gives the sources).
TONGUE_START = {
    "use_builtin_load_curve": False,  # the master drives blade_force
    "patient_file": "calibrated-v1",
    "material": 2,
    "stiffness": 4.0e5,  # Pa = 4e6 dyn/cm^2
}
#: The controller's target and limit (its FMU's start values, checked at run time).
TARGET_VIEW_M = 0.016
FORCE_LIMIT_N = 52.0
#: prosthesis_thickness of each case, m.
CASES = {"easy": 0.0, "difficult": 0.015}

DISCARD = 2
#: Accepted steps after a halving before the step is doubled again.
REGROW_AFTER = 4


class CouplingError(RuntimeError):
    """The coupled run cannot go on (a step below the smallest allowed, an
    FMU error, or a rollback that did not reproduce the step)."""


class Unit:
    """One FMU as a Co-Simulation slave, set and read by variable name."""

    def __init__(self, fmu: Path, name: str, unzipdir: Path):
        self.md = read_model_description(str(fmu))
        if self.md.coSimulation is None:
            raise CouplingError(f"{fmu}: not a Co-Simulation FMU")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=extract(str(fmu), unzipdir=str(unzipdir)),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.instantiate(loggingOn=False)
        self.initialised = False

    def var(self, name):
        try:
            return self.vars[name]
        except KeyError:
            raise CouplingError(f"{self.md.modelName} has no variable {name!r}") from None

    def set(self, name, value):
        v = self.var(name)
        vr = [v.valueReference]
        if v.type == "Real":
            self.slave.setReal(vr, [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            self.slave.setInteger(vr, [int(value)])
        elif v.type == "Boolean":
            self.slave.setBoolean(vr, [bool(value)])
        else:
            self.slave.setString(vr, [str(value)])

    def get(self, name):
        v = self.var(name)
        vr = [v.valueReference]
        if v.type == "Real":
            return self.slave.getReal(vr)[0]
        if v.type in ("Integer", "Enumeration"):
            return self.slave.getInteger(vr)[0]
        if v.type == "Boolean":
            return bool(self.slave.getBoolean(vr)[0])
        return self.slave.getString(vr)[0]

    def start(self, name):
        """The declared start value (as a float for numbers)."""
        s = self.var(name).start
        return float(s) if s is not None and self.var(name).type == "Real" else s

    def initialise(self, start_values: dict, stop: float):
        self.slave.setupExperiment(startTime=0.0, stopTime=stop)
        self.slave.enterInitializationMode()
        for k, v in start_values.items():
            self.set(k, v)
        self.slave.exitInitializationMode()
        self.initialised = True

    def free(self):
        if self.initialised:
            self.slave.terminate()
        self.slave.freeInstance()


@dataclass
class Trajectory:
    """The communication points of one coupled run."""

    case: str
    time: list = field(default_factory=list)
    blade_force: list = field(default_factory=list)  # N, the controller's output
    tongue_load: list = field(default_factory=list)  # N, the tongue's load at time
    view: list = field(default_factory=list)  # m
    force_demand: list = field(default_factory=list)  # N
    at_force_limit: list = field(default_factory=list)
    blade_angle: list = field(default_factory=list)  # rad
    step: list = field(default_factory=list)  # s, the step that ended here
    discards: int = 0
    rollbacks: int = 0

    COLUMNS = (
        "time",
        "blade_force",
        "tongue_load",
        "view",
        "force_demand",
        "at_force_limit",
        "blade_angle",
        "step",
    )

    def record(self, t, tongue, controller, load, h):
        self.time.append(t)
        self.blade_force.append(controller.get("blade_force"))
        self.tongue_load.append(load)
        self.view.append(tongue.get("view"))
        self.force_demand.append(controller.get("force_demand") if "force_demand" in controller.vars else math.nan)
        self.at_force_limit.append(
            controller.get("at_force_limit") if "at_force_limit" in controller.vars else False
        )
        self.blade_angle.append(tongue.get("blade_angle"))
        self.step.append(h)

    def rows(self):
        return zip(*(getattr(self, c) for c in self.COLUMNS))

    def write_csv(self, path: Path):
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.COLUMNS)
            for r in self.rows():
                w.writerow([repr(x) if isinstance(x, float) else int(x) if isinstance(x, bool) else x for x in r])


def _outputs(tongue, controller):
    return (
        tongue.get("view"),
        tongue.get("blade_angle"),
        controller.get("blade_force"),
    )


def couple(
    case: str = "easy",
    step: float = 0.1,
    stop: float = 20.0,
    tongue_fmu: Path = TONGUE_FMU,
    controller_fmu: Path = CONTROLLER_FMU,
    tongue_start: dict | None = None,
    controller_start: dict | None = None,
    rollback: bool = False,
    min_step: float | None = None,
) -> Trajectory:
    """One coupled run of `case` ('easy' or 'difficult') from 0 to `stop`
    with the nominal communication step `step` (Gauss-Seidel: tongue, then
    controller). `tongue_start` and `controller_start` add to or override
    the operating point. A discarded tongue step halves the step, down to
    `min_step` (default step / 2**10); below it the run fails with
    CouplingError."""
    if case not in CASES:
        raise CouplingError(f"case: {case!r}, allowed: {', '.join(CASES)}")
    if not (step > 0 and stop > 0 and math.isfinite(step) and math.isfinite(stop)):
        raise CouplingError(f"step and stop must be finite and > 0 (got {step}, {stop})")
    min_step = step / 2**10 if min_step is None else min_step
    for f in (tongue_fmu, controller_fmu):
        if not Path(f).is_file():
            raise CouplingError(f"{f}: no such FMU (build it with `bash scripts/build-fmu`)")
    work = Path(tempfile.mkdtemp(prefix="couple-"))
    tongue = controller = None
    try:
        tongue = Unit(Path(tongue_fmu), "tongue", work / "tongue")
        controller = Unit(Path(controller_fmu), "hand", work / "hand")
        ts = dict(TONGUE_START, prosthesis_thickness=CASES[case])
        ts.update(tongue_start or {})
        tongue.initialise(ts, stop)
        controller.initialise(dict(controller_start or {}), stop)
        traj = Trajectory(case)
        t, h, load, accepted_since_halving = 0.0, step, 0.0, 0
        traj.record(t, tongue, controller, load, 0.0)
        while t < stop - 1e-9 * step:
            h_k = min(h, stop - t)
            force = controller.get("blade_force")
            # The tongue's load is the controller's force at the end of a
            # nominal step; on a shorter step, the same load rate.
            load_k = load + (force - load) * min(1.0, h_k / step)
            saved = (tongue.slave.getFMUstate(), controller.slave.getFMUstate())
            try:
                tongue.set("blade_force", load_k)
                tongue.slave.doStep(t, h_k, noSetFMUStatePriorToCurrentPoint=False)
            except FMICallException as e:
                if e.status != DISCARD:
                    raise CouplingError(f"t = {t} s: the tongue's fmi2DoStep failed: {e}") from e
                tongue.slave.setFMUstate(saved[0])
                for s, u in zip(saved, (tongue, controller)):
                    u.slave.freeFMUstate(s)
                traj.discards += 1
                h = h_k / 2
                accepted_since_halving = 0
                if h < min_step:
                    raise CouplingError(
                        f"t = {t} s: the tongue discarded a step of {h_k:g} s, the smallest "
                        f"allowed is {min_step:g} s"
                    ) from e
                continue
            controller.set("view", tongue.get("view"))
            controller.slave.doStep(t, h_k, noSetFMUStatePriorToCurrentPoint=False)
            if rollback:
                first = _outputs(tongue, controller)
                tongue.slave.setFMUstate(saved[0])
                controller.slave.setFMUstate(saved[1])
                tongue.set("blade_force", load_k)
                tongue.slave.doStep(t, h_k, noSetFMUStatePriorToCurrentPoint=False)
                controller.set("view", tongue.get("view"))
                controller.slave.doStep(t, h_k, noSetFMUStatePriorToCurrentPoint=False)
                again = _outputs(tongue, controller)
                if again != first:
                    raise CouplingError(f"t = {t} s: the rolled-back step differs: {first} != {again}")
                traj.rollbacks += 1
            for s, u in zip(saved, (tongue, controller)):
                u.slave.freeFMUstate(s)
            t += h_k
            load = load_k
            traj.record(t, tongue, controller, load, h_k)
            accepted_since_halving += 1
            if h < step and accepted_since_halving >= REGROW_AFTER:
                h, accepted_since_halving = min(step, 2 * h), 0
        return traj
    finally:
        for u in (tongue, controller):
            if u is not None:
                u.free()
        shutil.rmtree(work, ignore_errors=True)


def settle_time(traj: Trajectory, band: float = 0.001) -> float | None:
    """The first time after which the view stays within `band` of the target."""
    inside = [abs(v - TARGET_VIEW_M) <= band for v in traj.view]
    for k in range(len(inside)):
        if all(inside[k:]):
            return traj.time[k]
    return None


def summary(traj: Trajectory) -> dict:
    """What a user asks of a run: the force used, the view reached, and
    whether the hand saturated."""
    return {
        "case": traj.case,
        "final_view_cm": traj.view[-1] * 100,
        "max_view_cm": max(traj.view) * 100,
        "max_force_n": max(traj.blade_force),
        "final_force_n": traj.blade_force[-1],
        "saturated": bool(traj.at_force_limit[-1]),
        "settle_time_s": settle_time(traj),
        "discards": traj.discards,
        "predicted": (
            "difficult laryngoscopy predicted"
            if traj.at_force_limit[-1] and traj.view[-1] <= 0
            else "target view reached"
            if settle_time(traj) is not None and not traj.at_force_limit[-1]
            else "target view not reached"
        ),
    }


def plot(trajs, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for tr, c in zip(trajs, ("tab:blue", "tab:red")):
        a.plot(tr.time, tr.blade_force, color=c, label=f"{tr.case}")
        b.plot(tr.time, [v * 100 for v in tr.view], color=c, label=f"{tr.case}")
    a.axhline(FORCE_LIMIT_N, color="k", ls=":", lw=1, label=f"force limit {FORCE_LIMIT_N:g} N")
    b.axhline(TARGET_VIEW_M * 100, color="k", ls="--", lw=1, label=f"target {TARGET_VIEW_M * 100:g} cm")
    b.axhline(0, color="grey", ls=":", lw=1)
    a.set_ylabel("blade force (N)")
    b.set_ylabel("view of the cords (cm)")
    b.set_xlabel("time (s)")
    a.legend(loc="lower right", fontsize=8)
    b.legend(loc="lower right", fontsize=8)
    a.set_title(
        "Tongue FMU + hand-force controller FMU (fmpy, Gauss-Seidel)\n"
        "calibrated patient, Mooney-Rivlin, 4e6 dyn/cm$^2$",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--case", choices=[*CASES, "both"], default="both")
    p.add_argument("--step", type=float, default=0.1, help="communication step, s (default 0.1)")
    p.add_argument("--stop", type=float, default=20.0, help="stop time, s (default 20)")
    p.add_argument("--tongue", type=Path, default=TONGUE_FMU)
    p.add_argument("--controller", type=Path, default=CONTROLLER_FMU)
    p.add_argument("--out", type=Path, required=True, help="output folder (CSV per case, coupled.png)")
    a = p.parse_args(argv)
    cases = list(CASES) if a.case == "both" else [a.case]
    try:
        trajs = [couple(c, a.step, a.stop, a.tongue, a.controller) for c in cases]
    except CouplingError as e:
        print(f"couple.py: {e}", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    for tr in trajs:
        tr.write_csv(a.out / f"coupled_{tr.case}.csv")
        s = summary(tr)
        print(
            f"{s['case']:9s}: view {s['final_view_cm']:+.3f} cm at {s['final_force_n']:.2f} N "
            f"(max {s['max_force_n']:.2f} N), saturated {s['saturated']}, "
            f"settled {s['settle_time_s']} s, discards {s['discards']}: {s['predicted']}"
        )
    plot(trajs, a.out / "coupled.png")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
