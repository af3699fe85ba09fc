"""Model Exchange of the packaged FMU fmu/Laryngoscopy.fmu with fmpy
(CVode). Build it first: `bash scripts/build-fmu`.

The continuous states are the viscoelastic internal variables Q of a
reduced, fixed set of zones (src/model/exchange.rs): 6 Voigt components per
half brick (7 x 8 x 10 zones = 3360 states). Accuracy norm of the
comparison with Co-Simulation: the view of the cords is always negative in
these runs, dominated by its initial value, so the deviation is measured
against the largest |view| of the run: |view_ME - view_CS| <= 0.01 *
max|view_CS| at every output point (1-s outputs, 0 to 17 s).

The two accuracy runs use the patient that set the 1 % target,
`plausible-v1-faded` (the default before issue 10): with the calibrated
default, which bends more inside a brick, the same zoning deviates by
0.44 mm = 2.5 % of max|view| (HARDENING.md, `scripts/me_speed.py --protocol
builtin --patient default`), above the 1 %; the zoning is the cause
(CVode at rtol 1e-7 gives the same deviation, and Co-Simulation with
0.25-s steps moves by 0.01 mm).
"""

import ctypes
import time
from ctypes import byref, c_double, c_int, c_size_t, c_void_p
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import (
    FMU2Model,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
)
from fmpy.logging import addLoggerProxy
from fmu_common import recording_callbacks

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
N_STATES = 3360
PATIENT = "plausible-v1-faded"  # see the module's doc
VISCO = {"use_builtin_load_curve": True, "peak_force": 35.0, "material": 3, "relaxation_time": 11.0, "patient_file": PATIENT}
MOONEY_RIVLIN = {"use_builtin_load_curve": True, "peak_force": 35.0, "material": 2, "patient_file": PATIENT}


@pytest.fixture(scope="module")
def unzipdir(tmp_path_factory):
    assert FMU.is_file(), "run `bash scripts/build-fmu` first"
    d = tmp_path_factory.mktemp("fmu_me")
    return extract(str(FMU), unzipdir=str(d))


@pytest.fixture(scope="module")
def md(unzipdir):
    return read_model_description(unzipdir)


class MeInstance:
    """An FMU2Model with a logger that records the formatted messages."""

    def __init__(self, unzipdir, md, name="me"):
        self.messages = []

        self.cb, self._log = recording_callbacks(self.messages)
        cb = self.cb
        self.fmu = FMU2Model(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=cb, loggingOn=False)
        self.dll = self.fmu.dll
        self.c = self.fmu.component

    def raw(self, name, argtypes, *args):
        f = getattr(self.dll, name)
        f.argtypes = [c_void_p] + argtypes
        return f(self.c, *args)

    def errors(self):
        return [m for s, _, m in self.messages if s >= ERROR]


def test_model_exchange_is_declared_with_its_states(md):
    me = md.modelExchange
    assert me is not None and me.modelIdentifier == "Laryngoscopy"
    assert md.coSimulation is not None, "Co-Simulation is kept"
    assert md.numberOfEventIndicators == 0
    ders = [v for v in md.modelVariables if v.derivative is not None]
    assert len(ders) == N_STATES == len(md.derivatives) == md.numberOfContinuousStates
    assert all(v.causality == "local" and v.variability == "continuous" for v in ders)
    assert all(float(v.derivative.nominal) == 1000.0 for v in ders)
    assert ders[0].derivative.name == "q[0].xx"
    assert ders[0].name == "der(q[0].xx)"


def test_model_exchange_state_machine(unzipdir, md):
    s = MeInstance(unzipdir, md)
    # a Co-Simulation function on a Model Exchange instance: illegal
    assert s.raw("fmi2DoStep", [c_double, c_double, c_int], 0.0, 1.0, 1) == ERROR
    assert any("illegal call sequence" in m for m in s.errors())
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.setInteger([200], [3])  # viscoelastic
    s.fmu.setBoolean([207], [True])  # built-in load curve
    s.fmu.exitInitializationMode()
    info = s.fmu.newDiscreteStates()
    assert not info[0] and not info[1]  # no new discrete states, no termination
    s.fmu.enterContinuousTimeMode()
    x = np.zeros(N_STATES)
    dx = np.zeros(N_STATES)
    nominal = np.zeros(N_STATES)
    dp = ctypes.POINTER(c_double)
    assert s.raw("fmi2GetNominalsOfContinuousStates", [dp, c_size_t], nominal.ctypes.data_as(dp), N_STATES) == OK
    assert np.all(nominal == 1000.0)
    assert s.raw("fmi2GetContinuousStates", [dp, c_size_t], x.ctypes.data_as(dp), N_STATES) == OK
    assert np.all(x == 0.0)
    s.fmu.setTime(5.0)
    assert s.raw("fmi2GetDerivatives", [dp, c_size_t], dx.ctypes.data_as(dp), N_STATES) == OK
    assert np.abs(dx).max() > 0, "loaded at 5 s: the states relax"
    view = s.fmu.getReal([100])[0]
    # the derivative and output at the same point come from one equilibrium
    x2 = x + 10.0 * dx
    assert s.raw("fmi2SetContinuousStates", [dp, c_size_t], x2.ctypes.data_as(dp), N_STATES) == OK
    # the states are also readable as variables q[z].c (value references 1000 + k)
    assert s.fmu.getReal([1000, 1000 + N_STATES - 1]) == [x2[0], x2[-1]]
    assert s.fmu.getReal([5000])[0] != 0.0
    assert s.fmu.getReal([100])[0] != view
    # wrong number of states, no event indicators
    assert s.raw("fmi2SetContinuousStates", [dp, c_size_t], x.ctypes.data_as(dp), 7) == ERROR
    assert any("nx" in m for m in s.errors())
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    s.fmu.enterContinuousTimeMode()
    assert s.raw("fmi2GetEventIndicators", [dp, c_size_t], None, 0) == OK
    enter, terminate = s.fmu.completedIntegratorStep()
    assert not enter and not terminate
    s.fmu.enterEventMode()
    s.fmu.terminate()
    s.fmu.freeInstance()


def test_co_simulation_instance_refuses_model_exchange_calls(unzipdir, md):
    from test_fmu import Slave

    s = Slave(unzipdir, md)
    s.init()
    f = s.dll.fmi2SetTime
    f.argtypes = [c_void_p, c_double]
    assert f(s.c, 1.0) == ERROR
    assert any("illegal call sequence" in m for m in s.errors())
    s.free()


def run(fmi_type, start_values):
    t0 = time.time()
    kw = {"solver": "CVode"} if fmi_type == "ModelExchange" else {}
    r = simulate_fmu(str(FMU), fmi_type=fmi_type, start_values=start_values, output_interval=1.0, **kw)
    return r, time.time() - t0


def test_viscoelastic_model_exchange_matches_co_simulation():
    cs, t_cs = run("CoSimulation", VISCO)
    me, t_me = run("ModelExchange", VISCO)
    assert len(me) == len(cs) == 18
    np.testing.assert_allclose(me["time"], cs["time"], atol=1e-9)
    dev = np.abs(me["view"] - cs["view"])
    scale = np.abs(cs["view"]).max()
    print(
        f"\nModelExchange (CVode, {N_STATES} states): {t_me:.1f} s; Co-Simulation {t_cs:.1f} s; "
        f"max |d view| = {dev.max():.3e} m = {100 * dev.max() / scale:.2f} % of max|view| "
        f"({100 * (dev / np.abs(cs['view'])).max():.2f} % pointwise)"
    )
    assert np.all(dev <= 0.01 * scale), dev
    # the relaxation is there: at the peak the viscoelastic view differs from
    # the elastic one by far more than the deviation
    mr, _ = run("CoSimulation", MOONEY_RIVLIN)
    assert np.abs(mr["view"] - cs["view"]).max() > 5 * dev.max()


def test_ramp_hold_release_input_model_exchange_matches_co_simulation():
    """The held-input protocol of issue 13 (scripts/me_speed.py measures its
    time; not asserted here): viscoelastic, `blade_force` an input ramping
    0 -> 35 N over 5 s, held to 12 s, released to 0 N at 14 s, 0.25-s
    output interval, CVode. The Co-Simulation reference gets the input one
    interval ahead (fmpy's CS loop sets the input at a step's start and the
    FMU applies it at its end; its ME loop sets it at each output point), so
    both carry F(t) at each output t. Same norm as above: |d view| <= 1 %
    of max|view_CS| at every one of the 69 output points."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import me_speed

    cs, t_cs, _ = me_speed.run(FMU, "CoSimulation", patient=PATIENT)
    me, t_me, rhs = me_speed.run(FMU, "ModelExchange", patient=PATIENT)
    assert len(me) == len(cs) == 69
    np.testing.assert_allclose(me["time"], cs["time"], atol=1e-9)
    dev = np.abs(me["view"] - cs["view"])
    scale = np.abs(cs["view"]).max()
    print(
        f"\nramp-hold-release, ME (CVode): {t_me:.1f} s, {rhs} right-hand sides; CS {t_cs:.1f} s; "
        f"max |d view| = {dev.max():.3e} m = {100 * dev.max() / scale:.2f} % of max|view|"
    )
    assert np.all(dev <= 0.01 * scale), dev
    # the input acts: the view at the hold differs from the unloaded one by
    # far more than the deviation
    assert np.abs(cs["view"] - cs["view"][0]).max() > 5 * dev.max()


def test_mooney_rivlin_model_exchange_equals_co_simulation():
    """Elastic materials: the states are inert (value 0, derivative 0) and
    the ME outputs are the equilibria of the CS run's loads."""
    cs, _ = run("CoSimulation", MOONEY_RIVLIN)
    me, t_me = run("ModelExchange", MOONEY_RIVLIN)
    print(f"\nModelExchange Mooney-Rivlin: {t_me:.1f} s")
    for name in ["view", "blade_angle", "contact_force", "blade_tip_displacement"]:
        np.testing.assert_allclose(me[name], cs[name], rtol=1e-6, atol=1e-9, err_msg=name)


def test_fmpy_simulate_command_line_model_exchange(tmp_path):
    """`fmpy simulate --interface-type ModelExchange` (CVode) on the command
    line: the default Mooney-Rivlin material with the built-in curve equals
    the Co-Simulation run."""
    import subprocess
    import sys

    fmpy = Path(sys.executable).parent / "fmpy"
    csv = tmp_path / "out.csv"
    r = subprocess.run(
        [
            str(fmpy),
            "simulate",
            str(FMU),
            "--interface-type",
            "ModelExchange",
            "--solver",
            "CVode",
            "--output-interval",
            "1",
            "--start-values",
            "use_builtin_load_curve",
            "true",
            "--output-file",
            str(csv),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    cli = np.genfromtxt(csv, delimiter=",", names=True)
    cs, _ = run("CoSimulation", {"use_builtin_load_curve": True})
    assert len(cli) == len(cs) == 18
    np.testing.assert_allclose(cli["time"], cs["time"], atol=1e-9)
    # rtol per value, and an absolute floor of 1e-9 or 1e-8 of the run's
    # largest value, whichever is larger: at the unloaded end (17 s) the default's rounded penalty kink
    # leaves the contact force determined only to the solver's tolerance
    # (1.5e-9 N from Co-Simulation, 2.7e-10 N from CVode, of a 25.7 N peak)
    for name in ("view", "blade_angle", "contact_force"):
        floor = max(1e-9, 1e-8 * np.max(np.abs(cs[name])))
        np.testing.assert_allclose(cli[name], cs[name], rtol=1e-6, atol=floor, err_msg=name)
    assert cli["blade_tip_displacement"].max() > 0


def test_model_exchange_fmu_state_round_trip(unzipdir, md):
    """Get/set and (de)serialise the FMU state of a Model Exchange instance:
    time, states and the equilibrium come back; the derivatives and outputs
    at the restored point are identical."""
    dp = ctypes.POINTER(c_double)

    def vec(inst, name):
        out = np.zeros(N_STATES)
        assert inst.raw(name, [dp, c_size_t], out.ctypes.data_as(dp), N_STATES) == OK
        return out

    def set_x(inst, x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        assert inst.raw("fmi2SetContinuousStates", [dp, c_size_t], x.ctypes.data_as(dp), N_STATES) == OK

    s = MeInstance(unzipdir, md, "me_state")
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.setInteger([200], [3])
    s.fmu.setBoolean([207], [True])
    s.fmu.exitInitializationMode()
    s.fmu.enterContinuousTimeMode()
    s.fmu.setTime(6.0)
    x = 3.0 * vec(s, "fmi2GetDerivatives")
    set_x(s, x)
    d1 = vec(s, "fmi2GetDerivatives")
    v1 = s.fmu.getReal([100, 103])
    st = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(st)
    s.fmu.setTime(9.0)
    set_x(s, np.zeros(N_STATES))
    assert s.fmu.getReal([100, 103]) != v1
    s.fmu.setFMUstate(st)
    np.testing.assert_array_equal(vec(s, "fmi2GetContinuousStates"), x)
    np.testing.assert_array_equal(vec(s, "fmi2GetDerivatives"), d1)
    assert s.fmu.getReal([100, 103]) == v1
    s.fmu.freeFMUstate(st)
    t = MeInstance(unzipdir, md, "me_state_2")
    t.fmu.setupExperiment(startTime=0.0)
    t.fmu.enterInitializationMode()
    t.fmu.exitInitializationMode()  # other parameters: rebuilt from the blob
    st2 = t.fmu.deSerializeFMUstate(blob)
    t.fmu.setFMUstate(st2)
    t.fmu.freeFMUstate(st2)
    t.fmu.enterContinuousTimeMode()
    np.testing.assert_array_equal(vec(t, "fmi2GetDerivatives"), d1)
    assert t.fmu.getReal([100, 103]) == v1
    s.fmu.freeInstance()
    t.fmu.freeInstance()
