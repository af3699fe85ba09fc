#!/usr/bin/env python3
"""Distributed parameter sweeps of the Laryngoscopy FMU on Dask.

Each point of a study is one Co-Simulation run of fmu/Laryngoscopy.fmu
(FMI 2.0, fmpy's FMU2Slave) with the point's start values; the outputs at one
time (``--at``, default 11 s, the peak of the paper's load curve) go to one
CSV file, one row per run, written as the runs complete.

The study
---------
* ``--grid NAME=V1,V2,...`` (repeatable): full factorial over the listed
  values of any FMU parameter. Enumerations take the item name or its value;
  Integers their value (the tongue's ``material`` is an Integer:
  ``material=1,2`` for linear and Mooney-Rivlin, its description lists all four), Booleans
  ``true``/``false``/``1``/``0``.
* ``--sample NAME=LO:HI`` or ``NAME=LO:HI:log`` (repeatable) with
  ``--samples N --seed S``: N points drawn uniformly (log-uniformly with
  ``:log``, for stiffness-like parameters; LO > 0) in the box; Real
  parameters only. Combined with ``--grid``, every grid point is crossed with
  every sample.
* ``--points FILE.csv``: explicit points, one per row, the header naming FMU
  parameters (crossed with ``--grid``/``--sample`` if those are given too).
* ``--set NAME=VALUE`` (repeatable): a value for every run.
* The load: the built-in curve (``use_builtin_load_curve`` true, the start
  value; the paper's 17-s manoeuvre, peak ``peak_force`` at 11 s) whose
  ``peak_force`` is swept like any parameter, or ``--input-csv FILE`` with
  columns ``time,blade_force`` (a header line, then numbers): every run then
  has ``use_builtin_load_curve = false`` and the FMU's input ``blade_force``
  is set at each communication point t to the file's value at t, linearly
  interpolated (fmpy's convention; the FMU applies the value set at t at the
  end of the step from t).

Every name and value is checked against the FMU's model description before
any work: an unknown name, a variable that is not a parameter, a value that
does not parse or lies outside the declared [min, max] is an error naming the
field and the range, exit code 2 (and an existing output file is untouched).

Runs
----
``distributed.LocalCluster`` with ``--workers N`` processes (default 2), one
thread each, or ``--scheduler tcp://host:8786`` for a running cluster
(``dask scheduler`` on one machine, ``dask worker tcp://host:8786`` on the
others, each with this venv's fmpy and numpy). The FMU archive is shipped to
the workers once, by a ``distributed.WorkerPlugin`` (``FmuPlugin``) registered
with ``client.register_plugin``: at worker start-up it extracts the archive
into ``$TMPDIR/larynx-sweep-fmu-<sha256[:16]>`` (an atomic rename, so the
workers of one host share one extraction, and a later sweep with the same
FMU reuses it) and reads the model description, once per worker; a task only
instantiates FMU2Slave from there. No shared filesystem is needed.

Each task: instantiate, setupExperiment(0), enter initialisation, set the
start values, exit initialisation, doStep in ``--step-size`` steps (default
the model's default experiment, 1 s) to ``--stop-time`` (default 17 s),
reading the outputs at ``--at`` (which must be a communication point). A
failing FMU call (fmi2Error, fmi2Discard, a crash that kills the worker) is a
row with the text in ``error`` (the FMU's logged reason included), not a
crashed sweep.

The CSV
-------
Columns: ``run_key``, the swept/set parameters (in FMU units; enumerations as
their integer value, Booleans ``true``/``false``), the outputs at ``--at``
(``view``, ``view_beyond_cords``, ``blade_angle``, ``blade_force``, then the
``--outputs`` given), ``wall_s`` (the task's wall time, instantiation
included), ``worker`` and ``error``. ``blade_force`` is the load applied on
the blade at ``--at``: peak_force * f(at) for the built-in curve, the input
value set at the communication point before ``--at`` with ``--input-csv``
(the FMU's own ``blade_force`` variable is the input, 0 while it is ignored).

Rows are appended and flushed one by one as runs complete, so an interrupted
sweep loses no finished row. Rerun with the same spec and the file
*resumes*: the rows already there (matched by ``run_key``, a hash of the
run's start values, the times, ``--at`` and the input file's content) are
kept and only the other points run; a truncated last line (a kill during a
write) is dropped. Rows of the file that are no points of the current spec
are kept (and counted). A file with other columns is an error (exit 2)
unless ``--overwrite``; ``--retry-failed`` reruns the points whose row has an
error. The run key does not cover the FMU binary: after rebuilding the FMU,
use ``--overwrite`` or a new file.

Examples
--------
    python scripts/sweep.py --grid material=1,2 \\
        --grid stiffness=1e5,5e5,1e6 --grid peak_force=20,35,52 --out grid.csv
    python scripts/sweep.py --sample stiffness=1e5:1e6:log \\
        --sample poisson_ratio=0.45:0.499 --samples 200 --seed 1 --out mc.csv
    python scripts/sweep.py --scheduler tcp://head:8786 --grid ... --out big.csv

Exit codes: 0 the sweep ran (runs that failed are rows with an error; see
the summary), 2 invalid arguments or spec, 130 interrupted (Ctrl-C or
SIGTERM; the finished rows are in the file, rerun to resume), 1 other errors
(e.g. no scheduler at --scheduler).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import itertools
import json
import math
import os
import shutil
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
DEFAULT_OUTPUTS = ["view", "view_beyond_cords", "blade_angle", "blade_force"]
# The paper's load curve (src/model/loading.rs, paper_shape): peak at 11 s,
# zero at 0 and from 17 s.
PEAK_TIME = 11.0
DURATION = 17.0
TIME_TOL = 1e-9
# The worker process's one FMU logger and the messages of each running task
# (see simulate()).
_PROCESS_LOGGER = None
_LOG_SINKS = {}
_LOG_KEYS = itertools.count(1)


class SpecError(Exception):
    """An invalid sweep specification (exit code 2)."""


def paper_shape(t):
    """f(t) of the built-in curve, as src/model/loading.rs::paper_shape."""
    if not (0.0 < t < DURATION):
        return 0.0
    if t <= PEAK_TIME:
        return math.cos(math.pi * (PEAK_TIME - t) / (2.0 * PEAK_TIME)) ** 2
    return math.cos(math.pi * (t - PEAK_TIME) / (2.0 * (DURATION - PEAK_TIME))) ** 2


# ---------------------------------------------------------------- the FMU


def sha256_file(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def extract_cached(fmu_bytes, sha, parent=None):
    """The FMU extracted into <parent>/larynx-sweep-fmu-<sha[:16]> (parent:
    the temp dir), once: extraction into a fresh directory then an atomic
    rename, so concurrent workers of one host end up with one copy."""
    parent = Path(parent or tempfile.gettempdir())
    final = parent / f"larynx-sweep-fmu-{sha[:16]}"
    if (final / "modelDescription.xml").is_file():
        return final
    tmp = Path(tempfile.mkdtemp(prefix=final.name + ".tmp-", dir=parent))
    try:
        with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as z:
            z.extractall(tmp)
        try:
            os.rename(tmp, final)
        except OSError:
            if not (final / "modelDescription.xml").is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # the CLI reports the missing package when it needs it
    WorkerPlugin = object


class FmuPlugin(WorkerPlugin):
    """Ships the FMU archive to every worker; at worker set-up extracts it
    (a cache keyed by its sha256) and reads its model description, once per
    worker. Tasks find it as get_worker().plugins[name]."""

    def __init__(self, fmu_bytes, sha):
        self.fmu_bytes = fmu_bytes
        self.sha = sha
        self.unzipdir = None
        self.md = None

    @property
    def plugin_name(self):
        return f"larynx-fmu-{self.sha[:16]}"

    def setup(self, worker=None):
        from fmpy import read_model_description

        self.unzipdir = str(extract_cached(self.fmu_bytes, self.sha))
        self.md = read_model_description(self.unzipdir, validate=False)
        self.fmu_bytes = None  # extracted: free the archive's memory


def run_point(plugin_name, key, start_values, settings):
    """One run (a Dask task): returns the CSV row as a dict. Never raises for
    an FMU failure: the error text goes to row['error']."""
    from distributed import get_worker

    t0 = time.perf_counter()
    worker = get_worker()
    plugin = worker.plugins[plugin_name]
    row = {"run_key": key, "worker": str(worker.name), "error": ""}
    try:
        row.update(simulate(plugin.unzipdir, plugin.md, start_values, settings))
    except Exception as e:  # noqa: BLE001 - recorded in the row
        row["error"] = " ".join(f"{type(e).__name__}: {e}".split())
    row["wall_s"] = time.perf_counter() - t0
    return row


def simulate(unzipdir, md, start_values, settings):
    """Co-Simulation run with FMU2Slave; the outputs at settings['at']."""
    from ctypes import byref

    import numpy as np
    from fmpy.fmi2 import (
        FMU2Slave,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    variables = {v.name: v for v in md.modelVariables}
    messages = []
    # fmpy's native log proxy keeps one process-wide pointer to the last
    # Python logger registered (and fmpy's default callbacks use it too), so
    # a per-task logger that is collected would leave a dangling pointer: one
    # logger per process, never freed, dispatching by componentEnvironment.
    global _PROCESS_LOGGER
    if _PROCESS_LOGGER is None:

        def log(env, instance, status, category, message):
            sink = _LOG_SINKS.get(env)
            if sink is not None and status >= 1:  # warning, discard, error, fatal: kept for the row
                sink.append(message.decode(errors="replace"))

        _PROCESS_LOGGER = fmi2CallbackLoggerTYPE(log)
    key = next(_LOG_KEYS)
    _LOG_SINKS[key] = messages
    cb = fmi2CallbackFunctions()
    cb.logger = _PROCESS_LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: None)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: None)
    cb.componentEnvironment = key
    addLoggerProxy(byref(cb))

    stop, h, at = settings["stop_time"], settings["step_size"], settings["at"]
    inp = settings.get("input")
    if inp is not None:
        inp_t = np.asarray(inp[0], dtype=float)
        inp_f = np.asarray(inp[1], dtype=float)
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="sweep",
    )
    out = {}
    t = 0.0
    instantiated = False
    try:
        fmu.instantiate(callbacks=cb, loggingOn=False)
        instantiated = True
        fmu.setupExperiment(startTime=0.0, stopTime=stop)
        fmu.enterInitializationMode()
        for name, value in start_values.items():
            set_value(fmu, variables[name], value)
        fmu.exitInitializationMode()
        n = int(round(stop / h))
        k_at = int(round(at / h))
        bf = variables["blade_force"].valueReference
        for k in range(n + 1):
            t = k * h
            if k == k_at:
                out = read_outputs(fmu, variables, settings["outputs"])
                out["blade_force"] = applied_force(start_values, settings, t)
            if k == n:
                break
            if inp is not None:
                fmu.setReal([bf], [float(np.interp(t, inp_t, inp_f))])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        fmu.terminate()
    except Exception as e:
        why = "; ".join(dict.fromkeys(messages))  # unique, in order
        raise RuntimeError(f"t = {t:g} s: {e}" + (f" ({why})" if why else "")) from None
    finally:
        if instantiated:
            fmu.freeInstance()
        fmu.freeLibrary()
        _LOG_SINKS.pop(key, None)
    return out


def set_value(fmu, v, value):
    vr = [v.valueReference]
    if v.type == "Real":
        fmu.setReal(vr, [float(value)])
    elif v.type in ("Integer", "Enumeration"):
        fmu.setInteger(vr, [int(value)])
    elif v.type == "Boolean":
        fmu.setBoolean(vr, [bool(value)])
    elif v.type == "String":
        fmu.setString(vr, [str(value)])
    else:
        raise ValueError(f"{v.name}: type {v.type} cannot be set")


def read_outputs(fmu, variables, names):
    out = {}
    for name in names:
        if name == "blade_force":
            continue
        v = variables[name]
        vr = [v.valueReference]
        if v.type == "Real":
            out[name] = fmu.getReal(vr)[0]
        elif v.type in ("Integer", "Enumeration"):
            out[name] = fmu.getInteger(vr)[0]
        elif v.type == "Boolean":
            out[name] = bool(fmu.getBoolean(vr)[0])
        else:
            out[name] = fmu.getString(vr)[0].decode()
    return out


def applied_force(start_values, settings, t):
    """The load on the blade at communication point t (see the docstring)."""
    if settings.get("input") is None:
        return float(settings["peak_force_default"] if "peak_force" not in start_values
                     else start_values["peak_force"]) * paper_shape(t)
    import numpy as np

    tt = max(t - settings["step_size"], 0.0)
    return float(np.interp(tt, settings["input"][0], settings["input"][1]))


# ------------------------------------------------------------- the spec


def parameters(md):
    return {v.name: v for v in md.modelVariables if v.causality == "parameter"}


def range_text(v):
    lo = v.min if v.min is not None else "-inf"
    hi = v.max if v.max is not None else "inf"
    return f"[{lo}, {hi}]"


def parse_value(v, text):
    """The value of parameter v given as text, checked against its type and
    declared range; a SpecError names the field and the range."""
    s = str(text).strip()
    if v.type == "Real":
        try:
            x = float(s)
        except ValueError:
            raise SpecError(f"{v.name}: {s!r} is not a number") from None
        if not math.isfinite(x):
            raise SpecError(f"{v.name}: {s!r} is not finite")
        check_range(v, x)
        return x
    if v.type == "Integer":
        try:
            x = int(s)
        except ValueError:
            raise SpecError(f"{v.name}: {s!r} is not an integer") from None
        check_range(v, x)
        return x
    if v.type == "Enumeration":
        items = {i.name: int(i.value) for i in v.declaredType.items}
        if s in items:
            return items[s]
        try:
            x = int(s)
        except ValueError:
            x = None
        if x not in items.values():
            choices = ", ".join(f"{k} ({n})" for k, n in items.items())
            raise SpecError(f"{v.name}: {s!r} is not one of the enumeration {v.declaredType.name}: {choices}")
        return x
    if v.type == "Boolean":
        low = s.lower()
        if low in ("true", "1"):
            return True
        if low in ("false", "0"):
            return False
        raise SpecError(f"{v.name}: {s!r} is not a Boolean (true/false/1/0)")
    return s  # String


def check_range(v, x):
    lo = None if v.min is None else float(v.min)
    hi = None if v.max is None else float(v.max)
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise SpecError(f"{v.name}: {x!r} is outside the declared range {range_text(v)}")


def lookup(params, md, name):
    if name in params:
        return params[name]
    other = {v.name: v for v in md.modelVariables}
    if name in other:
        raise SpecError(
            f"{name}: is an {other[name].causality} of the FMU, not a parameter"
            + (" (drive it with --input-csv)" if name == "blade_force" else "")
        )
    raise SpecError(f"{name}: unknown parameter; the FMU's parameters: {', '.join(params)}")


def split_assignment(text, what):
    if "=" not in text:
        raise SpecError(f"{what} {text!r}: expected NAME=...")
    name, _, rhs = text.partition("=")
    return name.strip(), rhs.strip()


def canonical(v):
    """JSON-stable form of a parameter value (floats by repr)."""
    if isinstance(v, float):
        return repr(v)
    return v


def run_key(point, settings_key):
    blob = json.dumps(
        {"p": {k: canonical(point[k]) for k in sorted(point)}, "s": settings_key},
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def csv_value(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return repr(x)
    return "" if x is None else str(x)


def build_spec(args, md):
    """The points (list of dicts of start values), the parameter columns, the
    settings of every run and the settings part of the run key."""
    params = parameters(md)
    axes = []  # list of (names, list of value tuples)
    seen = {}

    def claim(name, where):
        if name in seen:
            raise SpecError(f"{name}: given twice ({seen[name]} and {where})")
        seen[name] = where

    for g in args.grid:
        name, rhs = split_assignment(g, "--grid")
        v = lookup(params, md, name)
        claim(name, "--grid")
        values = [parse_value(v, s) for s in rhs.split(",") if s.strip() != ""]
        if not values:
            raise SpecError(f"{name}: --grid needs at least one value")
        if len(set(map(canonical, values))) != len(values):
            raise SpecError(f"{name}: --grid repeats a value")
        axes.append(([name], [(x,) for x in values]))

    if args.sample:
        import numpy as np

        if not args.samples or args.samples < 1:
            raise SpecError("--sample needs --samples N (N >= 1)")
        rng = np.random.default_rng(args.seed)
        names, cols = [], []
        for s in args.sample:
            name, rhs = split_assignment(s, "--sample")
            v = lookup(params, md, name)
            claim(name, "--sample")
            if v.type != "Real":
                raise SpecError(f"{name}: --sample needs a Real parameter ({name} is {v.type}); use --grid")
            parts = rhs.split(":")
            if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] not in ("log", "lin")):
                raise SpecError(f"{name}: --sample expects LO:HI or LO:HI:log, got {rhs!r}")
            lo, hi = parse_value(v, parts[0]), parse_value(v, parts[1])
            if not lo < hi:
                raise SpecError(f"{name}: --sample needs LO < HI, got {lo!r}:{hi!r}")
            if len(parts) == 3 and parts[2] == "log":
                if lo <= 0:
                    raise SpecError(f"{name}: a log-uniform --sample needs LO > 0, got {lo!r}")
                x = np.exp(rng.uniform(math.log(lo), math.log(hi), args.samples))
                x = np.clip(x, lo, hi)
            else:
                x = rng.uniform(lo, hi, args.samples)
            names.append(name)
            cols.append([float(e) for e in x])
        axes.append((names, list(zip(*cols))))
    elif args.samples:
        raise SpecError("--samples needs at least one --sample NAME=LO:HI")

    if args.points:
        path = Path(args.points)
        if not path.is_file():
            raise SpecError(f"--points: no file {path}")
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        if not rows or not rows[0]:
            raise SpecError(f"--points {path}: empty (expected a header of parameter names)")
        names = [n.strip() for n in rows[0]]
        vs = []
        for n in names:
            vs.append(lookup(params, md, n))
            claim(n, "--points")
        pts = []
        for i, r in enumerate(rows[1:], start=2):
            if not any(c.strip() for c in r):
                continue
            if len(r) != len(names):
                raise SpecError(f"--points {path} line {i}: {len(r)} fields, the header has {len(names)}")
            pts.append(tuple(parse_value(v, c) for v, c in zip(vs, r)))
        if not pts:
            raise SpecError(f"--points {path}: no points")
        axes.append((names, pts))

    fixed = {}
    for s in args.set:
        name, rhs = split_assignment(s, "--set")
        v = lookup(params, md, name)
        claim(name, "--set")
        fixed[name] = parse_value(v, rhs)

    settings = {}
    inp = None
    input_sha = None
    if args.input_csv:
        if "use_builtin_load_curve" in seen and fixed.get("use_builtin_load_curve", None) is not False:
            raise SpecError("use_builtin_load_curve: --input-csv needs it false (the default with --input-csv)")
        if "peak_force" in seen:
            raise SpecError("peak_force: scales the built-in curve only; it has no effect with --input-csv")
        inp, input_sha = read_input_csv(args.input_csv, md)
        fixed["use_builtin_load_curve"] = False
    elif fixed.get("use_builtin_load_curve") is False or "use_builtin_load_curve" in [
        n for names, _ in axes for n in names
    ]:
        raise SpecError("use_builtin_load_curve: false needs a load: give --input-csv FILE (time,blade_force)")

    if not axes and not fixed:
        raise SpecError("nothing to sweep: give --grid, --sample/--samples, --points or --set")

    names = [n for ns, _ in axes for n in ns]
    points = []
    for combo in itertools.product(*[vals for _, vals in axes]) if axes else [()]:
        p = {}
        for (ns, _), vals in zip(axes, combo):
            p.update(zip(ns, vals))
        p.update(fixed)
        points.append(p)
    columns = names + [n for n in fixed if n not in names]

    # times
    de = md.defaultExperiment
    stop = args.stop_time if args.stop_time is not None else float(de.stopTime if de and de.stopTime else DURATION)
    h = args.step_size if args.step_size is not None else float(de.stepSize if de and de.stepSize else 1.0)
    if not (h > 0 and math.isfinite(h)):
        raise SpecError(f"--step-size: {h!r} must be > 0")
    if not (stop > 0 and math.isfinite(stop)):
        raise SpecError(f"--stop-time: {stop!r} must be > 0")
    n = stop / h
    if abs(n - round(n)) > TIME_TOL * max(1.0, n):
        raise SpecError(f"--stop-time {stop!r} is not a whole number of --step-size {h!r}")
    at = args.at
    k = at / h
    if not (0 <= at <= stop + TIME_TOL) or abs(k - round(k)) > TIME_TOL * max(1.0, k):
        raise SpecError(f"--at: {at!r} is not a communication point (0, {h!r}, ... {stop!r})")

    variables = {v.name: v for v in md.modelVariables}
    outputs = list(DEFAULT_OUTPUTS)
    for o in (args.outputs or "").split(","):
        o = o.strip()
        if not o or o in outputs:
            continue
        if o not in variables:
            raise SpecError(f"--outputs {o}: unknown variable of the FMU")
        if o in columns:
            raise SpecError(f"--outputs {o}: is a swept parameter (already a column)")
        outputs.append(o)

    settings = {
        "stop_time": stop,
        "step_size": h,
        "at": at,
        "outputs": outputs,
        "input": inp,
        "peak_force_default": float(variables["peak_force"].start),
    }
    settings_key = {"stop": repr(stop), "h": repr(h), "at": repr(float(at)), "input": input_sha}
    keyed = []
    seen_keys = {}
    for p in points:
        key = run_key(p, settings_key)
        if key in seen_keys:
            raise SpecError(f"the spec repeats a point: {p}")
        seen_keys[key] = True
        keyed.append((key, p))
    header = ["run_key"] + columns + outputs + ["wall_s", "worker", "error"]
    return keyed, header, settings


def read_input_csv(path, md):
    import numpy as np

    path = Path(path)
    if not path.is_file():
        raise SpecError(f"--input-csv: no file {path}")
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    if not rows or [c.strip() for c in rows[0]] != ["time", "blade_force"]:
        raise SpecError(f"--input-csv {path}: the header must be 'time,blade_force'")
    try:
        data = np.array([[float(c) for c in r] for r in rows[1:]], dtype=float)
    except ValueError as e:
        raise SpecError(f"--input-csv {path}: {e}") from None
    if data.ndim != 2 or data.shape[0] < 1 or data.shape[1] != 2 or not np.all(np.isfinite(data)):
        raise SpecError(f"--input-csv {path}: expected rows of two finite numbers")
    if np.any(np.diff(data[:, 0]) <= 0):
        raise SpecError(f"--input-csv {path}: time must increase strictly")
    bf = next(v for v in md.modelVariables if v.name == "blade_force")
    for x in data[:, 1]:
        check_range(bf, float(x))
    sha = hashlib.sha256(data.tobytes()).hexdigest()
    return (data[:, 0].tolist(), data[:, 1].tolist()), sha


# ---------------------------------------------------------- the results


def read_existing(path, header, overwrite):
    """Rows of an existing results file: {run_key: row}. Drops a truncated
    last line (rewriting the file). SpecError if its columns differ."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0 or overwrite:
        return None
    raw = path.read_bytes()
    if not raw.endswith(b"\n"):
        cut = raw.rfind(b"\n") + 1
        print(f"sweep: {path}: dropping a truncated last line", file=sys.stderr)
        raw = raw[:cut]
        atomic_write(path, raw)
    text = raw.decode()
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return None
    if rows[0] != header:
        missing = [c for c in header if c not in rows[0]]
        extra = [c for c in rows[0] if c not in header]
        raise SpecError(
            f"{path}: its columns differ from this spec's (missing {missing}, extra {extra}"
            + ("" if missing or extra else ", another order")
            + "); use --overwrite or another --out"
        )
    return {r[0]: dict(zip(header, r)) for r in rows[1:] if r}


def atomic_write(path, data):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", dir=path.parent or ".")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def rows_bytes(header, rows):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([r.get(c, "") for c in header])
    return buf.getvalue().encode()


# ------------------------------------------------------------------- CLI


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="sweep.py",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="the FMU (default: %(default)s)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="full-factorial axis over FMU parameter NAME (repeatable)")
    p.add_argument("--sample", action="append", default=[], metavar="NAME=LO:HI[:log]",
                   help="random axis, uniform (or log-uniform) in [LO, HI] (repeatable; Real parameters)")
    p.add_argument("--samples", type=int, default=0, metavar="N", help="number of random points")
    p.add_argument("--seed", type=int, default=0, help="random seed (default %(default)s)")
    p.add_argument("--points", metavar="FILE.csv", help="explicit points: a CSV whose header names FMU parameters")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter value for every run (repeatable)")
    p.add_argument("--input-csv", metavar="FILE", help="load curve time,blade_force (sets use_builtin_load_curve=false)")
    p.add_argument("--stop-time", type=float, help="default: the FMU's default experiment (17 s)")
    p.add_argument("--step-size", type=float, help="communication step, default: the default experiment's (1 s)")
    p.add_argument("--at", type=float, default=PEAK_TIME, help="time of the outputs, s (default %(default)s)")
    p.add_argument("--outputs", default="", metavar="A,B,...",
                   help=f"further variables to record at --at (always: {', '.join(DEFAULT_OUTPUTS)})")
    p.add_argument("--out", default="results.csv", help="results CSV (default %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="start the file afresh instead of resuming")
    p.add_argument("--retry-failed", action="store_true", help="rerun the points whose row has an error")
    p.add_argument("--limit", type=int, metavar="K", help="run at most K of the pending points, then stop")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default %(default)s)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use this Dask scheduler instead of a LocalCluster")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    try:
        return sweep(args)
    except SpecError as e:
        print(f"sweep: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sweep: interrupted; the finished rows are in {args.out}: rerun the same "
              "command to resume", file=sys.stderr)
        return 130


def _terminate(signum, frame):
    raise KeyboardInterrupt


def install_signal_handlers():
    """SIGTERM (kill, a batch system's time limit) stops the sweep like
    Ctrl-C: the rows written so far stay, the cluster is closed."""
    import signal

    signal.signal(signal.SIGTERM, _terminate)


def sweep(args):
    fmu_path = Path(args.fmu)
    if not fmu_path.is_file():
        raise SpecError(f"--fmu: no file {fmu_path}")
    if args.workers < 1:
        raise SpecError(f"--workers: {args.workers} must be >= 1")
    if args.limit is not None and args.limit < 0:
        raise SpecError(f"--limit: {args.limit} must be >= 0")
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path), validate=False)
    if md.coSimulation is None:
        raise SpecError(f"{fmu_path}: no Co-Simulation interface")
    points, header, settings = build_spec(args, md)

    out = Path(args.out)
    if not out.parent.is_dir():
        raise SpecError(f"--out {out}: no directory {out.parent}")
    if out.is_dir():
        raise SpecError(f"--out {out}: is a directory")
    existing = read_existing(out, header, args.overwrite)
    keys = {k for k, _ in points}
    done = {}
    if existing is not None:
        done = existing
        if args.retry_failed:
            failed = [k for k, r in done.items() if r.get("error") and k in keys]
            if failed:
                done = {k: r for k, r in done.items() if k not in set(failed)}
                atomic_write(out, rows_bytes(header, done.values()))
                print(f"sweep: {len(failed)} failed rows removed, to be rerun", file=sys.stderr)
    else:
        atomic_write(out, rows_bytes(header, []))
    foreign = sum(1 for k in done if k not in keys)
    pending = [(k, p) for k, p in points if k not in done]
    if args.limit is not None:
        pending = pending[: args.limit]
    print(
        f"sweep: {len(points)} points, {len(points) - sum(1 for k, _ in points if k not in done)} already in {out}"
        + (f" ({foreign} rows of other points kept)" if foreign else "")
        + f", {len(pending)} to run",
        file=sys.stderr,
    )
    if not pending:
        return 0

    import cloudpickle
    from distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    if __name__ != "__main__":  # imported as a module: ship its code by value
        cloudpickle.register_pickle_by_value(sys.modules[__name__])

    install_signal_handlers()
    t_start = time.perf_counter()
    cluster = None
    if args.scheduler:
        client = Client(args.scheduler, timeout="30s")
    else:
        cluster = LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True,
            dashboard_address=None, silence_logs=40,
        )
        client = Client(cluster)
    n_failed = 0
    try:
        sha = sha256_file(fmu_path)
        plugin = FmuPlugin(fmu_path.read_bytes(), sha)
        client.register_plugin(plugin, name=plugin.plugin_name)
        t_run = time.perf_counter()
        futures = {
            client.submit(run_point, plugin.plugin_name, k, p, settings, pure=False, key=f"larynx-run-{k}"): (k, p)
            for k, p in pending
        }
        with open(out, "a", newline="") as f, tqdm(
            total=len(pending), unit="run", disable=args.no_progress, file=sys.stderr
        ) as bar:
            w = csv.writer(f, lineterminator="\n")
            for fut in as_completed(futures):
                k, p = futures[fut]
                try:
                    r = fut.result()
                except Exception as e:  # e.g. KilledWorker: the FMU crashed the process
                    r = {"run_key": k, "worker": "", "wall_s": "",
                         "error": " ".join(f"{type(e).__name__}: {e}".split())}
                row = dict(r)
                row.update({c: v for c, v in p.items()})
                if row.get("error"):
                    n_failed += 1
                w.writerow([csv_value(row.get(c)) for c in header])
                f.flush()
                os.fsync(f.fileno())
                bar.update(1)
        t_end = time.perf_counter()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    n = len(pending)
    print(
        f"sweep: {n} runs in {t_end - t_run:.2f} s ({n / (t_end - t_run):.2f} runs/s; "
        f"{t_end - t_start:.2f} s with the cluster's start-up), {n_failed} failed; wrote {out}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
