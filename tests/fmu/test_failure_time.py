"""Bounded failure time (issue 13), through the packaged FMU: a
fault-injected step (an absurd load jump, a tiny stiffness) returns
fmi2Discard within the work budget `max_step_iterations` (its start
value), the last communication point's state kept and the reason logged
("iteration budget of N Newton iterations exhausted"); a master that
rolls back and halves the step recovers. The wall time of the refused step
is printed (`pytest -s`), not asserted: docs/failure_time.md records it.
Build the FMUs first: `bash scripts/build-fmu`."""

import time

import pytest

from test_ranges import DISCARD, OK, Instance

VR = {
    "blade_force": 1,
    "view": 100,
    "blade_angle": 103,
    "newton_iterations": 107,
    "stiffness": 201,
    "use_builtin_load_curve": 207,
    "max_step_iterations": 214,
}
OUTPUTS = [100, 101, 102, 103, 104, 105, 106]


def start(**reals):
    s = Instance("Laryngoscopy")
    s.fmu.setBoolean([VR["use_builtin_load_curve"]], [False])
    for k, v in reals.items():
        s.fmu.setReal([VR[k]], [v])
    assert s.exit_init() == OK, s.messages
    return s


def outputs(s):
    return s.fmu.getReal(OUTPUTS) + s.fmu.getInteger([VR["newton_iterations"]])


@pytest.mark.parametrize(
    "case,reals,f_loaded,f_absurd",
    [
        # from 75 N: the calibrated default gives way near 84 N
        # (tests/failure_time.rs starts from 75 N too)
        ("75 N -> 10 kN", {}, 75.0, 1.0e4),
        ("stiffness 1 kPa, 0 -> 35 N", {"stiffness": 1.0e3}, 0.0, 35.0),
    ],
)
def test_fault_injected_step_is_discarded_within_the_budget(case, reals, f_loaded, f_absurd):
    s = start(**reals)
    budget = s.fmu.getInteger([VR["max_step_iterations"]])[0]
    try:
        for k in range(40):  # to equilibrium under f_loaded at 10 s, gently
            s.fmu.setReal([VR["blade_force"]], [f_loaded * (k + 1) / 40])
            assert s.do_step(0.25 * k, 0.25) == OK, s.messages[-3:]
        before = outputs(s)
        saved = s.fmu.getFMUstate()
        s.fmu.setReal([VR["blade_force"]], [f_absurd])
        t0 = time.perf_counter()
        status = s.do_step(10.0, 1.0)
        wall = time.perf_counter() - t0
        print(f"\n{case}: fmi2DoStep returned {status} after {wall:.3f} s (budget {budget})")
        assert status == DISCARD, s.messages[-3:]
        assert outputs(s) == before, "the last communication point's state is kept"
        reasons = s.at_status(DISCARD)
        assert reasons and f"iteration budget of {budget} Newton iterations exhausted" in reasons[-1], reasons
        # the master's retry: roll back, halve the step along the same ramp
        ramp = lambda t: f_loaded + (f_absurd - f_loaded) * (t - 10.0)
        h = 0.5
        while True:
            s.fmu.setFMUstate(saved)
            s.fmu.setReal([VR["blade_force"]], [ramp(10.0 + h)])
            status = s.do_step(10.0, h)
            if status == OK:
                break
            assert status == DISCARD, s.messages[-3:]
            assert outputs(s) == before
            h /= 2
            assert h >= 2.0**-14, "no step accepted"
        print(f"{case}: the retry with h = {h} s is accepted")
        # the state moves on (the blade angle: the view may sit on its
        # anterior-wall bound, 2.8 cm, at 100 N)
        assert s.fmu.getReal([VR["blade_angle"]])[0] != before[3]
        s.fmu.freeFMUstate(saved)
    finally:
        s.free()
