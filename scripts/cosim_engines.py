"""The tongue (fmu/Laryngoscopy.fmu) and the hand-force controller coupled in
two co-simulation engines, Ecos (SSP) and libcosim (OSP), and in a tiny
plain-fmpy reference master, for the easy and the difficult case.

Both engines step their slaves Jacobi: every slave steps from t to t + h with
the inputs of t (the other slaves' outputs at t), then all connections are
transferred (Ecos: src/ecos/simulation.cpp + algorithm/fixed_step_algorithm.cpp;
libcosim: src/cosim/algorithm/fixed_step_algorithm.cpp, do_step then
calculate_and_transfer). Neither has a Gauss-Seidel option. So:

* `run_reference(case, h, scheme="jacobi")` is the same scheme in plain fmpy
  (FMU2Slave): the engines must agree with it to rounding
  (`compare`, `engines_vs_reference`);
* `run_reference(case, h, scheme="gauss-seidel")` is the lead's master
  (scripts/couple.py: tongue first, then the controller with the tongue's
  new view, fixed step). Jacobi and Gauss-Seidel differ only in the view the
  hand holds over a step (view(t) against view(t + h)), an O(h) difference
  that `convergence_table` shows shrinking with h, h/2, h/4.

Results are dicts of numpy arrays {"time", "blade_force", "view"} at the
communication points t = h, 2h, ..., t_end (libcosim initialises inside its
first step, so t = 0 is not observable there; every runner starts at h so
that the rows match). blade_force is the hand's output F(t), view the
tongue's output at t.

Comparing the lead's master: any callable or result in this format goes
through `compare(result, run_reference(case, h, scheme="gauss-seidel", ...))`
(or `compare_with_gauss_seidel(result, case, h, t_end)`); both return
(max |Δview| in m, max |Δforce| in N).

    /work/main/.venv/bin/python scripts/cosim_engines.py --h 0.01 --t-end 10
    /work/main/.venv/bin/python scripts/cosim_engines.py --convergence --h 0.1
    /work/main/.venv/bin/python scripts/cosim_engines.py --write-osp   # scripts/osp/*/

writes out/cosim_engines/<engine>_<case>_h<h>.csv (time, blade_force, view)
and prints the timings and the comparison tables.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from build_ssp import CASES, DEFAULT_SSP, TONGUE_FMU, build_ssp, default_controller  # noqa: E402

OUT_DIR = ROOT / "out" / "cosim_engines"
OSP_DIR = ROOT / "scripts" / "osp"
DEFAULT_H = 0.01
DEFAULT_T_END = 10.0
ENGINES = ("ecos", "libcosim")
SCHEMES = ("jacobi", "gauss-seidel")


def n_steps(h: float, t_end: float) -> int:
    n = int(round(t_end / h))
    if abs(n * h - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end {t_end} is not a multiple of h {h}")
    return n


def _result(times, forces, views) -> dict:
    return {
        "time": np.asarray(times, float),
        "blade_force": np.asarray(forces, float),
        "view": np.asarray(views, float),
    }


def case_parameters(case: str) -> dict:
    """The tongue's start values of a case: name -> python value."""
    return {name: value for name, (_, value) in CASES[case].items()}


# --------------------------------------------------------------------------
# Ecos (SSP)


def run_ecos(
    case: str = "easy",
    h: float = DEFAULT_H,
    t_end: float = DEFAULT_T_END,
    ssp: Path | None = None,
    controller: Path | None = None,
) -> dict:
    """Runs the SSP archive (built from `controller` if `ssp` is None) in Ecos
    with a fixed step h and the parameter set `case`."""
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    if ssp is None:
        ssp = build_ssp(DEFAULT_SSP, controller)
    n = n_steps(h, t_end)
    sim = EcosSimulation(ssp_path=str(ssp), step_size=h)
    try:
        if not sim.init(parameter_set=case):
            raise RuntimeError(f"Ecos init failed: {EcosLib.get_last_error()}")
        ts, fs, vs = [], [], []
        for _ in range(n):
            sim.step()
            ts.append(sim.get_time())
            fs.append(sim.get_real("hand::blade_force"))
            vs.append(sim.get_real("tongue::view"))
        sim.terminate()
    finally:
        sim.free()
    return _result(ts, fs, vs)


# --------------------------------------------------------------------------
# libcosim (OSP)


def _osp_value(value) -> str:
    if isinstance(value, bool):
        return f'<Boolean value="{"true" if value else "false"}"/>'
    if isinstance(value, int):
        return f'<Integer value="{value}"/>'
    if isinstance(value, float):
        return f'<Real value="{value!r}"/>'
    return f'<String value="{value}"/>'


def osp_system_structure(
    case: str,
    h: float,
    tongue: Path,
    controller: Path,
    base: Path,
    extra_tongue_values: dict | None = None,
) -> str:
    """The OspSystemStructure.xml text; FMU sources relative to `base` (the
    directory of the file: libcosim resolves them from there)."""
    values = case_parameters(case)
    values.update(extra_tongue_values or {})
    iv = "".join(
        f'        <InitialValue variable="{k}">{_osp_value(v)}</InitialValue>\n'
        for k, v in values.items()
    )
    rel = lambda p: os.path.relpath(Path(p).resolve(), Path(base).resolve())  # noqa: E731
    return f"""<?xml version="1.0" encoding="utf-8"?>
<!-- The tongue pressed by the anaesthetist's hand, the {case} case
     (scripts/cosim_engines.py, write_osp). libcosim steps it Jacobi. -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <BaseStepSize>{h!r}</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="tongue" source="{rel(tongue)}">
      <InitialValues>
{iv}      </InitialValues>
    </Simulator>
    <Simulator name="hand" source="{rel(controller)}"/>
  </Simulators>
  <Connections>
    <VariableConnection>
      <Variable simulator="tongue" name="view"/>
      <Variable simulator="hand" name="view"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="hand" name="blade_force"/>
      <Variable simulator="tongue" name="blade_force"/>
    </VariableConnection>
  </Connections>
</OspSystemStructure>
"""


def write_osp(
    directory: Path,
    case: str = "easy",
    h: float = DEFAULT_H,
    tongue: Path = TONGUE_FMU,
    controller: Path | None = None,
    extra_tongue_values: dict | None = None,
) -> Path:
    """Writes <directory>/OspSystemStructure.xml and returns its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    controller = Path(controller) if controller else default_controller()
    path = directory / "OspSystemStructure.xml"
    path.write_text(
        osp_system_structure(case, h, tongue, controller, directory, extra_tongue_values)
    )
    return path


def libcosim_execution(osp: Path):
    """CosimExecution from an OspSystemStructure.xml; raises RuntimeError with
    libcosim's last error message if it refuses the file."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy._internal import get_last_error_message

    log_output_level(CosimLogLevel.ERROR)
    try:
        return CosimExecution.from_osp_config_file(str(osp))
    except AssertionError as e:  # libcosimpy asserts on a NULL execution
        raise RuntimeError(f"libcosim refused {osp}: {get_last_error_message()}") from e


def run_libcosim(
    case: str = "easy",
    h: float = DEFAULT_H,
    t_end: float = DEFAULT_T_END,
    controller: Path | None = None,
    extra_tongue_values: dict | None = None,
    osp: Path | None = None,
) -> dict:
    """Runs the OSP system structure (written to a temporary directory unless
    `osp` is given: then its BaseStepSize must be h and `case` is the file's)
    in libcosim, fixed step h."""
    import xml.etree.ElementTree as ET

    from libcosimpy.CosimObserver import CosimObserver

    n = n_steps(h, t_end)
    tmp = None
    if osp is not None:
        root = ET.parse(osp).getroot()
        base = float(root.find("{*}BaseStepSize").text)
        if abs(base - h) > 1e-12:
            raise ValueError(f"{osp}: BaseStepSize {base} is not h = {h}")
    else:
        tmp = tempfile.mkdtemp(prefix="osp_")
        osp = write_osp(tmp, case, h, TONGUE_FMU, controller, extra_tongue_values)
    try:
        ex = libcosim_execution(osp)
        tongue = ex.slave_index_from_instance_name("tongue")
        hand = ex.slave_index_from_instance_name("hand")
        tvr = {v.name.decode(): v.reference for v in ex.slave_variables(tongue)}
        hvr = {v.name.decode(): v.reference for v in ex.slave_variables(hand)}
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        ts, fs, vs = [], [], []
        for _ in range(n):
            if not ex.step(1):
                raise RuntimeError("libcosim step failed")
            ts.append(ex.status().current_time * 1e-9)
            fs.append(obs.last_real_values(hand, [hvr["blade_force"]])[0])
            vs.append(obs.last_real_values(tongue, [tvr["view"]])[0])
        del ex
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    return _result(ts, fs, vs)


# --------------------------------------------------------------------------
# Plain-fmpy reference master (Jacobi or Gauss-Seidel)


class _Slave:
    """An FMU2Slave with name -> value-reference lookup."""

    def __init__(self, fmu: Path, name: str, start_values: dict | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(fmu))
        self.dir = extract(str(fmu))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.s = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        for k, v in (start_values or {}).items():
            self.set(k, v)
        self.s.exitInitializationMode()

    def vr(self, name):
        return [self.vars[name].valueReference]

    def set(self, name, value):
        t = self.vars[name].type
        if t == "Boolean":
            self.s.setBoolean(self.vr(name), [bool(value)])
        elif t in ("Integer", "Enumeration"):
            self.s.setInteger(self.vr(name), [int(value)])
        elif t == "String":
            self.s.setString(self.vr(name), [str(value)])
        else:
            self.s.setReal(self.vr(name), [float(value)])

    def real(self, name):
        return self.s.getReal(self.vr(name))[0]

    def close(self):
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run_reference(
    case: str = "easy",
    h: float = DEFAULT_H,
    t_end: float = DEFAULT_T_END,
    scheme: str = "jacobi",
    controller: Path | None = None,
    tongue_values: dict | None = None,
) -> dict:
    """The coupled system in a plain fmpy master with a fixed step h.

    Initialisation as in both engines: after fmi2ExitInitializationMode the
    outputs are exchanged once (hand.view = tongue.view(0),
    tongue.blade_force = hand.blade_force(0) = initial_force).

    jacobi: both slaves step t -> t + h with the outputs of t, then the
    outputs are exchanged (Ecos, libcosim).
    gauss-seidel: the tongue steps with hand.blade_force(t), its new view
    goes to the hand, then the hand steps (scripts/couple.py).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}")
    controller = Path(controller) if controller else default_controller()
    values = case_parameters(case)
    values.update(tongue_values or {})
    tongue = _Slave(TONGUE_FMU, "tongue", values)
    hand = _Slave(controller, "hand")
    try:
        n = n_steps(h, t_end)
        hand.set("view", tongue.real("view"))
        tongue.set("blade_force", hand.real("blade_force"))
        ts, fs, vs = [], [], []
        t = 0.0
        for k in range(n):
            if scheme == "jacobi":
                tongue.s.doStep(t, h)
                hand.s.doStep(t, h)
                hand.set("view", tongue.real("view"))
                tongue.set("blade_force", hand.real("blade_force"))
            else:
                tongue.s.doStep(t, h)
                hand.set("view", tongue.real("view"))
                hand.s.doStep(t, h)
                tongue.set("blade_force", hand.real("blade_force"))
            t = (k + 1) * h
            ts.append(t)
            fs.append(hand.real("blade_force"))
            vs.append(tongue.real("view"))
    finally:
        tongue.close()
        hand.close()
    return _result(ts, fs, vs)


# --------------------------------------------------------------------------
# Comparison


def compare(a: dict, b: dict) -> tuple[float, float]:
    """(max |Δview| in m, max |Δforce| in N) of two results on the same time
    points (checked)."""
    if len(a["time"]) != len(b["time"]) or not np.allclose(a["time"], b["time"], atol=1e-9):
        raise ValueError("the results are not on the same communication points")
    return (
        float(np.max(np.abs(a["view"] - b["view"]))),
        float(np.max(np.abs(a["blade_force"] - b["blade_force"]))),
    )


def at_communication_points(result: dict, h: float, t_end: float) -> dict:
    """The rows of `result` at t = h, 2h, ..., t_end (drops e.g. a t = 0
    row; every such t must be present)."""
    n = n_steps(h, t_end)
    want = h * np.arange(1, n + 1)
    t = np.asarray(result["time"], float)
    idx = np.minimum(np.searchsorted(t, want - 1e-9 * max(1.0, t_end)), len(t) - 1)
    if not np.allclose(t[idx], want, atol=1e-9):
        raise ValueError(f"the result has not every communication point of h = {h} up to {t_end}")
    return {k: np.asarray(v)[idx] for k, v in result.items()}


def compare_with_gauss_seidel(
    result: dict, case: str, h: float, t_end: float, controller: Path | None = None
) -> tuple[float, float]:
    """Compares a result (e.g. of scripts/couple.py: a dict of arrays
    "time", "blade_force" (the hand's output), "view" (the tongue's), with
    or without a t = 0 row) with this module's fmpy Gauss-Seidel reference
    master of the same case, h and t_end: (max |Δview|, max |Δforce|)."""
    return compare(
        at_communication_points(result, h, t_end),
        run_reference(case, h, t_end, "gauss-seidel", controller),
    )


def run_engine(engine: str, case: str, h: float, t_end: float, controller=None) -> dict:
    if engine == "ecos":
        return run_ecos(case, h, t_end, controller=controller)
    if engine == "libcosim":
        return run_libcosim(case, h, t_end, controller=controller)
    if engine in SCHEMES:
        return run_reference(case, h, t_end, engine, controller)
    raise ValueError(f"unknown engine {engine}")


def write_csv(result: dict, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "blade_force", "view"])
        for t, F, v in zip(result["time"], result["blade_force"], result["view"]):
            w.writerow([repr(float(t)), repr(float(F)), repr(float(v))])
    return path


def read_csv(path: Path) -> dict:
    data = np.genfromtxt(path, delimiter=",", names=True)
    return _result(data["time"], data["blade_force"], data["view"])


def plot(results: dict, path: Path, title: str = "") -> Path:
    """view (cm) and blade_force (N) against time of {label: result}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
    styles = ["-", "--", ":", "-."]
    for i, (label, r) in enumerate(results.items()):
        ax1.plot(r["time"], r["blade_force"], styles[i % 4], label=label)
        ax2.plot(r["time"], 100 * r["view"], styles[i % 4], label=label)
    ax1.set_ylabel("blade_force (N)")
    ax2.set_ylabel("view (cm)")
    ax2.set_xlabel("time (s)")
    ax1.legend(fontsize=8)
    ax1.set_title(title)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def engines_vs_reference(cases, h, t_end, controller=None, out_dir=OUT_DIR, plot_dir=None):
    """Runs both engines and the Jacobi and Gauss-Seidel references, writes
    the CSVs (and with plot_dir a figure per case), prints timings and
    differences. Returns the rows."""
    rows = []
    for case in cases:
        res = {}
        for engine in ENGINES + SCHEMES:
            t0 = time.perf_counter()
            res[engine] = run_engine(engine, case, h, t_end, controller)
            dt = time.perf_counter() - t0
            path = write_csv(res[engine], Path(out_dir) / f"{engine}_{case}_h{h:g}.csv")
            print(f"{engine:>12} {case:>9}: {dt:6.2f} s  -> {path}")
        if plot_dir is not None:
            p = plot(res, Path(plot_dir) / f"cosim_engines_{case}_h{h:g}.png",
                     f"{case} case, h = {h:g} s (controller {Path(controller or default_controller()).stem})")
            print(f"{'':>12} figure -> {p}")
        for engine in ENGINES:
            for ref in SCHEMES:
                dv, dF = compare(res[engine], res[ref])
                rows.append((case, engine, ref, dv, dF))
    print(f"\nh = {h:g} s, t_end = {t_end:g} s: engine vs plain-fmpy reference master")
    print(f"{'case':>9} {'engine':>9} {'reference':>13} {'max|dview| m':>14} {'max|dF| N':>11}")
    for case, engine, ref, dv, dF in rows:
        print(f"{case:>9} {engine:>9} {ref:>13} {dv:14.3e} {dF:11.3e}")
    return rows


def convergence_table(cases, h, t_end, controller=None, levels=3, engine="ecos"):
    """Max |Δview| and |ΔF| between the Jacobi engine and the Gauss-Seidel
    reference for h, h/2, h/4, ... and the ratios of successive rows."""
    rows = []
    for case in cases:
        prev = None
        for i in range(levels):
            hi = h / 2**i
            jac = run_engine(engine, case, hi, t_end, controller)
            gs = run_reference(case, hi, t_end, "gauss-seidel", controller)
            dv, dF = compare(jac, gs)
            ratio = (prev[0] / dv if dv else float("inf"), prev[1] / dF if dF else float("inf")) if prev else None
            rows.append((case, hi, dv, dF, ratio))
            prev = (dv, dF)
    print(f"\n{engine} (Jacobi) vs fmpy Gauss-Seidel (tongue first), t_end = {t_end:g} s")
    print(f"{'case':>9} {'h s':>9} {'max|dview| m':>14} {'max|dF| N':>11} {'ratio view':>11} {'ratio F':>8}")
    for case, hi, dv, dF, r in rows:
        rs = f"{r[0]:11.2f} {r[1]:8.2f}" if r else f"{'':>11} {'':>8}"
        print(f"{case:>9} {hi:9.5f} {dv:14.3e} {dF:11.3e} {rs}")
    return rows


def controller_open_loop(controller: Path, h: float = 0.01, t_end: float = 12.0) -> dict:
    """The controller alone (fmpy), driven by a piecewise-constant view that
    exercises every branch of the law with the default parameters: -4 cm
    (0-4 s: rate-limited rise, demand saturated at force_limit, integrator
    frozen), +6 cm (4-8 s: demand saturated at 0, integrator frozen, force
    falling at the rate limit), -3 cm (8-12 s: PI without saturation, then
    the lag). Returns {"time", "blade_force", "force_demand", "view"}."""
    hand = _Slave(Path(controller), "hand")

    def view(t):
        return -0.04 if t < 4.0 - 1e-9 else (0.06 if t < 8.0 - 1e-9 else -0.03)

    try:
        ts, fs, us, vs = [], [], [], []
        t = 0.0
        for k in range(n_steps(h, t_end)):
            v = view(t)
            hand.set("view", v)
            hand.s.doStep(t, h)
            t = (k + 1) * h
            ts.append(t)
            fs.append(hand.real("blade_force"))
            us.append(hand.real("force_demand"))
            vs.append(v)
    finally:
        hand.close()
    return {"time": np.array(ts), "blade_force": np.array(fs),
            "force_demand": np.array(us), "view": np.array(vs)}


def compare_controllers(a: Path, b: Path, h: float = 0.01, t_end: float = 12.0):
    """max |ΔF| and max |Δu| (N) of two controller FMUs in the open-loop
    test of controller_open_loop (e.g. the Rust FMU and its PythonFMU twin)."""
    ra, rb = controller_open_loop(a, h, t_end), controller_open_loop(b, h, t_end)
    return (float(np.max(np.abs(ra["blade_force"] - rb["blade_force"]))),
            float(np.max(np.abs(ra["force_demand"] - rb["force_demand"]))))


def write_committed_osp(h: float = DEFAULT_H) -> list[Path]:
    """scripts/osp/<case>/OspSystemStructure.xml for both cases, with the
    Rust controller fmu/HandForceController.fmu (a build product: the files
    are valid once it is built) and the base step h."""
    from build_ssp import RUST_CONTROLLER

    return [
        write_osp(OSP_DIR / case, case, h, TONGUE_FMU, RUST_CONTROLLER) for case in CASES
    ]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--h", type=float, default=DEFAULT_H, help="communication step, s")
    ap.add_argument("--t-end", type=float, default=DEFAULT_T_END)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--controller", type=Path, default=None,
                    help="controller FMU (default: fmu/HandForceController.fmu, else the PythonFMU one)")
    ap.add_argument("--convergence", action="store_true",
                    help="also the Jacobi-vs-Gauss-Seidel table for h, h/2, h/4")
    ap.add_argument("--levels", type=int, default=3)
    ap.add_argument("--out", type=Path, default=OUT_DIR)
    ap.add_argument("--plot", type=Path, default=None, metavar="DIR",
                    help="also a figure per case (view and blade_force against time) in DIR")
    ap.add_argument("--compare-controllers", nargs=2, type=Path, metavar=("A", "B"),
                    help="only compare two controller FMUs open loop (max |dF|, |du|) for --h and stop")
    ap.add_argument("--compare-csv", type=Path, default=None, metavar="CSV",
                    help="only compare a CSV (columns time, blade_force, view; e.g. from scripts/couple.py) "
                         "of the first --cases case with the fmpy Gauss-Seidel and Jacobi masters at --h, --t-end")
    ap.add_argument("--write-osp", action="store_true",
                    help="(re)write scripts/osp/<case>/OspSystemStructure.xml (Rust controller, step --h) and stop")
    a = ap.parse_args(argv)
    if a.compare_csv:
        r = at_communication_points(read_csv(a.compare_csv), a.h, a.t_end)
        for scheme in SCHEMES:
            dv, dF = compare(r, run_reference(a.cases[0], a.h, a.t_end, scheme, a.controller))
            print(f"{a.compare_csv} vs fmpy {scheme} ({a.cases[0]}, h = {a.h:g}): "
                  f"max |dview| = {dv:.3e} m, max |dF| = {dF:.3e} N")
        return
    if a.compare_controllers:
        for hh in (a.h, a.h / 10):
            dF, du = compare_controllers(*a.compare_controllers, h=hh)
            print(f"h = {hh:g} s: max |dF| = {dF:.3e} N, max |du| = {du:.3e} N")
        return
    if a.write_osp:
        for p in write_committed_osp(a.h):
            print(p.relative_to(ROOT))
        return
    controller = a.controller or default_controller()
    print(f"tongue {TONGUE_FMU.relative_to(ROOT)}, controller {controller}")
    build_ssp(DEFAULT_SSP, controller)
    engines_vs_reference(a.cases, a.h, a.t_end, controller, a.out, a.plot)
    if a.convergence:
        convergence_table(a.cases, a.h, a.t_end, controller, a.levels)


if __name__ == "__main__":
    main()
