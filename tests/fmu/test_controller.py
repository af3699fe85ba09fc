"""Tests of fmu/HandForceController.fmu (FMI 2.0 Co-Simulation), the
anaesthetist's hand, with fmpy. Build it first: `bash scripts/build-fmu`.

The law (src/controller/mod.rs): e = target_view - view,
u = clamp(Kp e + I, 0, force_limit), dI/dt = Ki e (conditional
integration), tau dF/dt = u - F with |dF/dt| <= force_rate_limit."""

import ctypes
import math
from ctypes import byref, c_size_t, c_void_p
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from fmu_common import RecordingSlave

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "fmu" / "HandForceController.fmu"
TONGUE = ROOT / "fmu" / "Laryngoscopy.fmu"
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4

VR = {
    "view": 1,
    "blade_force": 100,
    "force_demand": 101,
    "view_error": 102,
    "at_force_limit": 103,
    "target_view": 200,
    "proportional_gain": 201,
    "integral_gain": 202,
    "force_limit": 203,
    "force_rate_limit": 204,
    "neuromuscular_time_constant": 205,
    "initial_force": 206,
}
REALS = [100, 101, 102]
# The start values of the gains (fmu/README.md gives their design rule).
KP, KI = 800.0, 1200.0


@pytest.fixture(scope="session")
def unzipdir(tmp_path_factory):
    assert FMU.is_file(), "run `bash scripts/build-fmu` first"
    return extract(str(FMU), unzipdir=str(tmp_path_factory.mktemp("hfc")))


@pytest.fixture(scope="session")
def md(unzipdir):
    return read_model_description(unzipdir)


class Slave(RecordingSlave):
    """A controller instance whose logger records."""

    def __init__(self, unzipdir, guid, name="hand"):
        super().__init__(unzipdir, guid, "HandForceController", name)

    def init(self, **reals):
        self.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for k, v in reals.items():
            self.fmu.setReal([VR[k]], [v])
        self.fmu.exitInitializationMode()

    def outputs(self):
        return self.fmu.getReal(REALS) + [self.fmu.getBoolean([VR["at_force_limit"]])[0]]


def run(s, t0, n, h, view):
    out = []
    for k in range(n):
        s.fmu.setReal([VR["view"]], [view(t0 + k * h)])
        assert s.do_step(t0 + k * h, h) == OK, s.messages[-3:]
        out.append(s.outputs())
    return out


def test_fmpy_validate():
    assert validate_fmu(str(FMU)) == []


def test_archive_is_the_same_shared_object(unzipdir):
    """Both archives of one `scripts/build-fmu` ship the same cdylib."""
    import zipfile

    so = Path(unzipdir) / "binaries" / "linux64" / "HandForceController.so"
    with zipfile.ZipFile(TONGUE) as z:
        assert so.read_bytes() == z.read("binaries/linux64/Laryngoscopy.so")
    assert (Path(unzipdir) / "documentation" / "index.html").is_file()
    html = (Path(unzipdir) / "documentation" / "index.html").read_text()
    for name in VR:
        assert f"<td>{name}</td>" in html, name


def test_simulate_alone_pure_proportional():
    """Ki = 0, tau = 0, a rate limit that is never reached: F = clamp(Kp e)."""
    r = simulate_fmu(
        str(FMU),
        start_values={"view": -0.01, "integral_gain": 0.0, "neuromuscular_time_constant": 0.0,
                      "force_rate_limit": 1e4},
    )
    e = 0.016 + 0.01
    assert np.allclose(r["view_error"], e, rtol=0, atol=1e-15)
    assert np.allclose(r["force_demand"], KP * e, rtol=0, atol=1e-12)
    assert np.allclose(r["blade_force"][1:], KP * e, rtol=0, atol=1e-12)
    assert r["time"][-1] == pytest.approx(20.0)


def test_simulate_alone_lag_and_rate_limit():
    """Ki = 0: the lag step response u (1 - exp(-t/tau)) with no rate limit
    reached, and a ramp at exactly force_rate_limit with tau = 0."""
    r = simulate_fmu(str(FMU), start_values={"view": 0.0, "integral_gain": 0.0, "force_rate_limit": 1e4})
    u = KP * 0.016
    assert np.allclose(r["blade_force"], u * (1 - np.exp(-r["time"] / 0.1)), rtol=0, atol=1e-9)
    r = simulate_fmu(str(FMU), start_values={"view": -0.05, "integral_gain": 0.0,
                                             "neuromuscular_time_constant": 0.0})
    u = min(KP * 0.066, 52.0)
    assert np.allclose(r["blade_force"], np.minimum(10.0 * r["time"], u), rtol=0, atol=1e-9)


def test_simulate_alone_integral_saturates_and_flags_the_limit():
    """With the defaults and the view 2.6 cm short the demand reaches 52 N
    (Kp e = 20.8 N + Ki e = 31.2 N/s) and at_force_limit turns true; the
    force follows at the rate limit."""
    r = simulate_fmu(str(FMU), start_values={"view": -0.01})
    demand = np.minimum(KP * 0.026 + KI * 0.026 * r["time"], 52.0)
    # the integrator lags the analytic ramp by at most one 1-ms substep
    assert np.allclose(r["force_demand"], demand, rtol=0, atol=KI * 0.026 * 1e-3 + 1e-9)
    assert r["blade_force"].max() <= 52.0
    assert r["blade_force"][-1] == pytest.approx(52.0, abs=1e-9)
    assert not r["at_force_limit"][0] and r["at_force_limit"][-1]
    assert np.all(np.diff(r["blade_force"]) <= 10.0 * 0.1 + 1e-9)


@pytest.mark.parametrize(
    "name,value,when",
    [
        ("target_view", 0.06, "init"),
        ("target_view", float("nan"), "step"),
        ("proportional_gain", -1.0, "init"),
        ("integral_gain", 2e6, "step"),
        ("force_limit", -1e-300, "init"),
        ("force_rate_limit", -1e-300, "init"),
        ("neuromuscular_time_constant", 10.5, "init"),
        ("initial_force", 1001.0, "init"),
        ("view", float("nan"), "step"),
        ("view", float("inf"), "init"),
        ("force_limit", 40.0, "step"),  # fixed after initialisation
    ],
)
def test_bad_values_are_errors_naming_the_variable(unzipdir, md, name, value, when):
    s = Slave(unzipdir, md.guid)
    if when == "step":
        s.init()
    else:
        s.instantiate()
    assert s.set_real(VR[name], value) == ERROR
    assert any(name in m for m in s.errors()), s.messages
    s.free()


def test_initial_force_above_the_limit_fails_initialisation(unzipdir, md):
    s = Slave(unzipdir, md.guid)
    s.instantiate()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.setReal([VR["initial_force"]], [60.0])
    assert s.exit_init_status() == ERROR
    assert any("initial_force" in m and "force_limit" in m for m in s.errors()), s.messages
    s.free()


def test_values_inside_the_declared_ranges_are_accepted(unzipdir, md):
    for v in md.modelVariables:
        if v.causality != "parameter":
            continue
        s = Slave(unzipdir, md.guid)
        s.instantiate()
        for x in [float(v.min), float(v.max)]:
            if v.name in ("force_limit", "force_rate_limit") and x == 0.0:
                continue  # open lower end (> 0), said in the description
            assert s.set_real(v.valueReference, x) == OK, (v.name, x, s.messages)
        s.free()


def test_zero_steps_and_tunable_parameters(unzipdir, md):
    s = Slave(unzipdir, md.guid)
    s.init()
    run(s, 0.0, 10, 0.1, lambda t: -0.01)
    before = s.outputs()
    assert s.do_step(1.0, 0.0) == OK
    assert s.outputs() == before
    assert s.set_real(VR["target_view"], 0.02) == OK
    assert s.fmu.getReal([VR["view_error"]])[0] == pytest.approx(0.03, abs=1e-15)
    assert s.do_step(1.0, 0.1) == OK
    s.free()


def test_get_set_and_serialized_state_continue_identically(unzipdir, md):
    view = lambda t: -0.01 + 0.002 * t
    s = Slave(unzipdir, md.guid, "one")
    s.init()
    run(s, 0.0, 50, 0.1, view)
    st = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(st)
    a = run(s, 5.0, 100, 0.1, view)
    s.fmu.setFMUstate(st)
    s.fmu.freeFMUstate(st)
    b = run(s, 5.0, 100, 0.1, view)
    assert a == b
    s.free()

    t = Slave(unzipdir, md.guid, "two")
    t.init()
    st = t.fmu.deSerializeFMUstate(blob)
    t.fmu.setFMUstate(st)
    t.fmu.freeFMUstate(st)
    assert run(t, 5.0, 100, 0.1, view) == a
    # a blob of the other unit's GUID or a flipped bit: fmi2Error
    f = t.dll.fmi2DeSerializeFMUstate
    f.argtypes = [c_void_p, ctypes.c_char_p, c_size_t, ctypes.POINTER(c_void_p)]
    raw = bytes(blob)
    for bad in [raw[:-1] + bytes([raw[-1] ^ 1]), raw[:30]]:
        out = c_void_p()
        assert f(t.c, bad, len(bad), byref(out)) == ERROR
    t.free()


def test_wrong_guid_fails(unzipdir):
    s = Slave(unzipdir, "{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception):
        s.instantiate()
    assert any("GUID" in m for m in s.errors()), s.messages


def test_the_laryngoscopy_guid_works_from_the_controller_binary(unzipdir):
    """The same .so serves both units: the tongue instantiated through the
    controller archive's HandForceController.so."""
    tongue = read_model_description(str(TONGUE))
    s = Slave(unzipdir, tongue.guid, "tongue")
    s.instantiate()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.do_step(0.0, 1.0) == OK, s.messages[-3:]
    view = [v for v in tongue.modelVariables if v.name == "view"][0]
    assert math.isfinite(s.fmu.getReal([view.valueReference])[0])
    s.free()


def test_closed_loop_with_the_tongue(unzipdir, md, tmp_path):
    """Tongue view -> controller view, controller blade_force -> tongue
    blade_force (use_builtin_load_curve = false), 1-s steps: the hand pushes
    while the view is short, and the view grows with the force."""
    tongue_md = read_model_description(str(TONGUE))
    tvr = {v.name: v.valueReference for v in tongue_md.modelVariables}
    tdir = extract(str(TONGUE), unzipdir=str(tmp_path / "tongue"))
    tongue = FMU2Slave(guid=tongue_md.guid, unzipDirectory=tdir,
                       modelIdentifier="Laryngoscopy", instanceName="tongue")
    tongue.instantiate()
    tongue.setupExperiment(startTime=0.0)
    tongue.enterInitializationMode()
    tongue.setBoolean([tvr["use_builtin_load_curve"]], [False])
    tongue.exitInitializationMode()
    hand = Slave(unzipdir, md.guid)
    hand.init()
    views, forces = [], []
    for k in range(6):
        t = float(k)
        view = tongue.getReal([tvr["view"]])[0]
        hand.fmu.setReal([VR["view"]], [view])
        force = hand.fmu.getReal([VR["blade_force"]])[0]
        tongue.setReal([tvr["blade_force"]], [force])
        assert hand.do_step(t, 1.0) == OK
        tongue.doStep(t, 1.0)
        views.append(view)
        forces.append(force)
    assert forces[0] == 0.0 and all(b > a for a, b in zip(forces[1:], forces[2:])), forces
    assert views[-1] > views[1], views
    tongue.terminate()
    tongue.freeInstance()
    hand.free()
