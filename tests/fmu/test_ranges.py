"""Honest ranges (issue 13): for EVERY parameter of both units, read from
the archives' modelDescription.xml (not a hand list, so a new parameter is
covered automatically), the declared min, max and start are accepted:
fmi2OK from the set call and from fmi2ExitInitializationMode, and a first
fmi2DoStep of 0.1 s returns fmi2OK, or fmi2Discard with a logged reason for
the extreme physical values of `MAY_DISCARD` (never fmi2Error or a crash).
The nearest doubles just outside each Real bound (nextafter), and min - 1 /
max + 1 of an Integer, are refused with fmi2Error naming the variable.
Booleans and Strings have no range. Build the FMUs first:
`bash scripts/build-fmu`."""

import math
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from fmu_common import RecordingSlave

ROOT = Path(__file__).resolve().parents[2]
FMUS = {
    "Laryngoscopy": ROOT / "fmu" / "Laryngoscopy.fmu",
    "HandForceController": ROOT / "fmu" / "HandForceController.fmu",
}
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4

# (unit, parameter, "min" | "max") whose first 0.1-s step may legitimately
# fail to converge (fmi2Discard, the reason logged): a budget of one Newton
# iteration cannot solve a loaded step.
MAY_DISCARD = {
    ("Laryngoscopy", "max_step_iterations", "min"),
    # 100 Pa, ten times softer than the softest tongue tissue: the
    # calibrated default's tongue gives way under the first 0.1 s of load
    ("Laryngoscopy", "stiffness", "min"),
}

# Documented cross-parameter constraints (FMI cannot declare them): the
# other parameters a value needs, set first. initial_force must be
# <= force_limit (checked at fmi2ExitInitializationMode).
NEEDS = {
    ("HandForceController", "initial_force"): {"force_limit": "max"},
}

# Parameters whose extreme values make the first step too slow for a unit
# test run: only the set and fmi2ExitInitializationMode are checked for them
# (the model is built, so every value is accepted), not the doStep.
# mesh_refinement = 6 is 60,480 bricks.
BUILD_ONLY = {
    ("Laryngoscopy", "mesh_refinement", "max"),
}


def _md(unit):
    path = FMUS[unit]
    assert path.is_file(), "run `bash scripts/build-fmu` first"
    d = extract(str(path))
    return d, read_model_description(d)


_CACHE = {}


def unit_md(unit):
    if unit not in _CACHE:
        _CACHE[unit] = _md(unit)
    return _CACHE[unit]


def ranged_parameters():
    """(unit, variable) for every Real or Integer parameter of both units."""
    out = []
    for unit in FMUS:
        _, md = unit_md(unit)
        for v in md.modelVariables:
            if v.causality == "parameter" and v.type in ("Real", "Integer"):
                out.append((unit, v))
    return out


PARAMS = ranged_parameters()


def cast(v, x):
    return float(x) if v.type == "Real" else int(x)


class Instance(RecordingSlave):
    """An instance of `unit` in initialisation mode."""

    def __init__(self, unit):
        self.unit = unit
        d, md = unit_md(unit)
        self.md = md
        super().__init__(d, md.guid, md.coSimulation.modelIdentifier, f"ranges-{unit}")
        self.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()

    def var(self, name):
        return next(v for v in self.md.modelVariables if v.name == name)

    def set(self, v, x):
        if v.type == "Real":
            return self.set_real(v.valueReference, x)
        return self.set_integer(v.valueReference, x)

    def exit_init(self):
        return self.exit_init_status()


def bound(v, which):
    x = {"min": v.min, "max": v.max, "start": v.start}[which]
    return None if x is None else cast(v, x)


ACCEPT = [(u, v, w) for u, v in PARAMS for w in ("min", "max", "start") if bound(v, w) is not None]


@pytest.mark.parametrize(
    "unit,v,which", ACCEPT, ids=[f"{u}.{v.name}={w}" for u, v, w in ACCEPT]
)
def test_declared_values_are_accepted(unit, v, which):
    x = bound(v, which)
    s = Instance(unit)
    try:
        for other, end in NEEDS.get((unit, v.name), {}).items():
            ov = s.var(other)
            assert s.set(ov, bound(ov, end)) == OK, s.messages
        assert s.set(v, x) == OK, (x, s.messages)
        assert s.exit_init() == OK, (x, s.messages)
        if (unit, v.name, which) in BUILD_ONLY:
            return
        status = s.do_step(0.0, 0.1)
        if (unit, v.name, which) in MAY_DISCARD:
            assert status in (OK, DISCARD), (status, s.messages[-3:])
            if status == DISCARD:
                assert s.at_status(DISCARD), "a Discard gives its reason"
        else:
            assert status == OK, (x, status, s.messages[-3:])
    finally:
        s.free()


def outside(v, which):
    x = bound(v, which)
    if v.type == "Integer":
        return x - 1 if which == "min" else x + 1
    return math.nextafter(x, -math.inf if which == "min" else math.inf)


REFUSE = [(u, v, w) for u, v in PARAMS for w in ("min", "max") if bound(v, w) is not None]


@pytest.mark.parametrize(
    "unit,v,which", REFUSE, ids=[f"{u}.{v.name}<{w}" if w == "min" else f"{u}.{v.name}>{w}" for u, v, w in REFUSE]
)
def test_just_outside_is_an_error_naming_the_variable(unit, v, which):
    s = Instance(unit)
    try:
        x = outside(v, which)
        assert s.set(v, x) == ERROR, (x, s.messages)
        errors = s.at_status(ERROR)
        assert errors and v.name in errors[-1], (x, s.messages)
    finally:
        s.free()


def test_every_ranged_parameter_is_covered():
    """Every Real and Integer parameter of both units is probed, and each
    declares both bounds (an undeclared bound is a range the XML hides)."""
    names = {(u, v.name) for u, v in PARAMS}
    assert ("Laryngoscopy", "max_step_iterations") in names
    assert ("HandForceController", "force_limit") in names
    assert len([1 for u, _ in names if u == "Laryngoscopy"]) == 20
    for u, v in PARAMS:
        assert v.min is not None and v.max is not None, f"{u}.{v.name}"
