"""Tests of the packaged FMU fmu/Laryngoscopy.fmu with fmpy (FMI 2.0
Co-Simulation; Model Exchange: test_model_exchange.py). Build it first:
`bash scripts/build-fmu`.

With its start values the FMU runs the paper's easy case on the built-in
35 N load curve (use_builtin_load_curve = true) and ignores the input
blade_force: every test that drives blade_force sets
use_builtin_load_curve = false (`INPUT_DRIVEN`, `Slave.init`)."""

import ctypes
import shutil
import subprocess
import sys
from ctypes import byref, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmu_common import RecordingSlave

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
SO = ROOT / "target" / "release" / "liblaryngoscopy.so"
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4

VR = {
    "blade_force": 1,
    "view": 100,
    "blade_tip_displacement": 101,
    "blade_angle": 103,
    "contact_force": 104,
    "volume_ratio": 106,
    "newton_iterations": 107,
    "converged": 108,
    "material": 200,
    "stiffness": 201,
    "poisson_ratio": 202,
    "use_builtin_load_curve": 207,
    "peak_force": 208,
    "max_increment_halvings": 211,
    "linearised_steps": 212,
    "linearised_force_window": 213,
}
REAL_OUTPUTS = [100, 101, 102, 103, 104, 105, 106]
# start values of a run driven by the input blade_force
INPUT_DRIVEN = {"use_builtin_load_curve": False}


@pytest.fixture(scope="session")
def unzipdir(tmp_path_factory):
    assert FMU.is_file(), "run `bash scripts/build-fmu` first"
    d = tmp_path_factory.mktemp("fmu")
    return extract(str(FMU), unzipdir=str(d))


@pytest.fixture(scope="session")
def md(unzipdir):
    return read_model_description(unzipdir)


def reference():
    return np.genfromtxt(ROOT / "fmu" / "Laryngoscopy_ref.csv", delimiter=",", names=True)


def input_signal():
    return np.genfromtxt(ROOT / "fmu" / "Laryngoscopy_in.csv", delimiter=",", names=True)


class Slave(RecordingSlave):
    """A Laryngoscopy instance whose logger records the formatted messages."""

    def __init__(self, unzipdir, md, name="inst", guid=None):
        super().__init__(unzipdir, guid or md.guid, md.coSimulation.modelIdentifier, name)

    def init(self, builtin=False, **reals):
        """Instantiate and initialise; driven by the input blade_force
        (use_builtin_load_curve = false) unless `builtin`."""
        self.instantiate()
        self.initialise(builtin, **reals)

    def initialise(self, builtin=False, **reals):
        """setupExperiment, initialisation (after instantiate or reset)."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setBoolean([VR["use_builtin_load_curve"]], [builtin])
        for k, v in reals.items():
            self.fmu.setReal([VR[k]], [v])
        self.fmu.exitInitializationMode()

    def outputs(self):
        return self.fmu.getReal(REAL_OUTPUTS) + self.fmu.getInteger([107])


def run_curve(s, t0, t1, curve):
    """Steps from t0 to t1 (1 s steps), blade_force = curve(t) at each point."""
    out = []
    for k in range(int(round(t0)), int(round(t1))):
        s.fmu.setReal([VR["blade_force"]], [curve(k)])
        assert s.do_step(float(k), 1.0) == OK, s.messages[-3:]
        out.append(s.outputs())
    return out


def curve_35(t):
    inp = input_signal()
    return float(np.interp(t, inp["time"], inp["blade_force"]))


def test_fmpy_validate():
    fmpy = shutil.which("fmpy") or str(Path(sys.executable).parent / "fmpy")
    r = subprocess.run([fmpy, "validate", str(FMU)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_exports_exactly_the_44_fmi2_functions(unzipdir):
    so = Path(unzipdir) / "binaries" / "linux64" / "Laryngoscopy.so"
    r = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    names = [line.split()[-1] for line in r.stdout.splitlines() if line.strip()]
    assert len(names) == 44, names
    assert all(n.startswith("fmi2") for n in names), names
    assert len(set(names)) == 44


def cli_easy_case(tmp_path, peak=35.0):
    """An in-process run of the library: `larynx simulate --case easy` (the
    paper's curve at `peak`, frames at 0, 1, ..., 17 s)."""
    out = tmp_path / "cli"
    larynx = ROOT / "target" / "release" / "larynx"
    subprocess.run(
        [str(larynx), "simulate", "--case", "easy", "--peak-force", str(peak), "--no-figures", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    return np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)


def test_default_experiment_runs(md, tmp_path):
    """`fmpy simulate` with nothing set (no input, start values, the default
    experiment 0..17 s) is the paper's easy case: the built-in curve at
    35 N, peak at 11 s; the view at 11 s equals an in-process run of the
    library (`larynx simulate --case easy --peak-force 35`)."""
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 17.0, 1.0)
    starts = {v.name: v.start for v in md.modelVariables}
    assert starts["use_builtin_load_curve"] == "true" and float(starts["peak_force"]) == 35.0
    r = simulate_fmu(str(FMU))
    assert len(r) == 18 and r["time"][-1] == pytest.approx(float(de.stopTime))
    assert np.all(r["converged"])
    k11 = int(np.flatnonzero(r["time"] == 11.0)[0])
    # loaded: the blade pushes (non-zero force on the tongue), most at the peak
    assert r["contact_force"][k11] > 0 and r["blade_tip_displacement"][k11] > 0
    assert np.argmax(r["blade_tip_displacement"]) == k11
    assert r["blade_tip_displacement"][0] == 0.0 and r["blade_tip_displacement"][-1] < 1e-3 * r["blade_tip_displacement"][k11]
    lib = cli_easy_case(tmp_path)
    j11 = int(np.flatnonzero(np.isclose(lib["time_s"], 11.0))[0])
    assert lib["blade_force_n"][j11] == pytest.approx(35.0, rel=1e-12), "the CLI's peak"
    # (the CLI writes 10 significant digits)
    np.testing.assert_allclose(r["view"][k11], lib["view_m"][j11], rtol=1e-8, atol=1e-12)
    for name, col in [("blade_angle", "blade_angle_rad"), ("blade_tip_displacement", "blade_tip_displacement_m")]:
        np.testing.assert_allclose(r[name][k11], lib[col][j11], rtol=1e-8, err_msg=name)
    # the whole run equals the cross-check reference (an in-process run too)
    ref = reference()
    for name in ref.dtype.names:
        np.testing.assert_allclose(r[name], ref[name], rtol=1e-9, atol=1e-300, err_msg=name)


def test_simulate_with_input_matches_reference():
    """The FMI cross-check files: with the start values (the built-in curve;
    the input file is connected but ignored) and with the input used
    (use_builtin_load_curve = false), simulate_fmu reproduces
    Laryngoscopy_ref.csv, an in-process library run (src/package.rs)."""
    ref = reference()
    opt = dict(line.split(",", 1) for line in (ROOT / "fmu" / "Laryngoscopy_ref.opt").read_text().splitlines())
    assert (float(opt["StartTime"]), float(opt["StopTime"]), float(opt["StepSize"])) == (0.0, 17.0, 1.0)
    inp = input_signal()
    assert inp["blade_force"].max() == pytest.approx(35.0, rel=1e-12), "the 35 N curve"
    for start_values in ({}, INPUT_DRIVEN):
        r = simulate_fmu(str(FMU), input=inp, start_values=start_values)
        assert len(r) == len(ref)
        for name in ref.dtype.names:
            np.testing.assert_allclose(r[name], ref[name], rtol=1e-9, atol=1e-300, err_msg=f"{start_values} {name}")
    assert ref["blade_tip_displacement"].max() > 0


def test_builtin_load_curve_runs(tmp_path):
    """Another peak force on the built-in curve: the easy case at 52 N."""
    r = simulate_fmu(str(FMU), start_values={"peak_force": 52.0})
    assert r["blade_tip_displacement"].max() > 0
    assert np.all(r["converged"])
    lib = cli_easy_case(tmp_path, 52.0)
    k = [i for i, t in enumerate(lib["time_s"]) if t <= 17.0 + 1e-9]
    np.testing.assert_allclose(r["view"], lib["view_m"][k], rtol=1e-8, atol=1e-12)


def test_get_set_fmu_state_roundtrip(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init()
    run_curve(s, 0, 8, curve_35)
    st = s.fmu.getFMUstate()
    a = run_curve(s, 8, 17, curve_35)
    s.fmu.setFMUstate(st)
    b = run_curve(s, 8, 17, curve_35)
    s.fmu.freeFMUstate(st)
    assert a == b
    s.free()


def test_serialized_state_continues_in_fresh_instance(unzipdir, md):
    s = Slave(unzipdir, md, "one")
    s.init()
    run_curve(s, 0, 8, curve_35)
    st = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(st)
    s.fmu.freeFMUstate(st)
    a = run_curve(s, 8, 17, curve_35)
    s.free()
    assert bytes(blob[:8]) == b"FMI2STAT"

    t = Slave(unzipdir, md, "two")
    t.init()
    st = t.fmu.deSerializeFMUstate(blob)
    t.fmu.setFMUstate(st)
    t.fmu.freeFMUstate(st)
    b = run_curve(t, 8, 17, curve_35)
    assert a == b

    # a corrupted blob, or one of another GUID or version: fmi2Error, no crash
    f = t.dll.fmi2DeSerializeFMUstate
    f.argtypes = [c_void_p, ctypes.c_char_p, c_size_t, ctypes.POINTER(c_void_p)]
    raw = bytes(blob)
    guid = md.guid.encode()
    for bad in [raw[:40], raw.replace(guid, guid[:-2] + b"0}"), raw[:8] + b"\x09" + raw[9:], b"junk" * 10, raw + b"x"]:
        u = Slave(unzipdir, md, "three")
        u.init()
        out = c_void_p()
        assert f(u.c, bad, len(bad), byref(out)) == ERROR
        assert u.errors(), "the reason is logged"
        u.free()
    t.free()


def test_serialized_state_with_friction_continues_bit_for_bit(unzipdir, md):
    """Blade friction (mu = 0.2: an unsymmetric tangent, factorised by LU and
    kept across steps): stepping 0 -> 17 s straight through, and stepping to
    8 s, serialising the state, and continuing in a fresh instance from the
    deserialised state (its kept LU re-formed from the serialised matrix),
    give the same outputs bit for bit, in place (get/set) too. On the
    patient `plausible-v1-faded`: on the calibrated default the 1-s step
    at 15 s (unloading, the contacts turning from stick to slip) exceeds the
    default budget of 60 Newton iterations and is discarded (a master
    halves it), which is not what this test is about."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    patient = "plausible-v1-faded"
    mu = {"blade_friction_coefficient": 0.2}
    s = Slave(unzipdir, md, "straight")
    s.instantiate()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.setBoolean([VR["use_builtin_load_curve"]], [False])
    s.fmu.setReal([vr["blade_friction_coefficient"]], [mu["blade_friction_coefficient"]])
    s.fmu.setString([vr["patient_file"]], [patient])
    s.fmu.exitInitializationMode()
    run_curve(s, 0, 8, curve_35)
    st = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(st)
    a = run_curve(s, 8, 17, curve_35)
    s.fmu.setFMUstate(st)
    s.fmu.freeFMUstate(st)
    assert run_curve(s, 8, 17, curve_35) == a, "get/set in place"
    s.free()

    t = Slave(unzipdir, md, "restored")
    t.instantiate()
    t.fmu.setupExperiment(startTime=0.0)
    t.fmu.enterInitializationMode()
    t.fmu.setBoolean([VR["use_builtin_load_curve"]], [False])
    t.fmu.setReal([vr["blade_friction_coefficient"]], [mu["blade_friction_coefficient"]])
    t.fmu.setString([vr["patient_file"]], [patient])
    t.fmu.exitInitializationMode()
    st = t.fmu.deSerializeFMUstate(blob)
    t.fmu.setFMUstate(st)
    t.fmu.freeFMUstate(st)
    assert run_curve(t, 8, 17, curve_35) == a, "serialised, fresh instance"
    t.free()


def test_bit_flipped_serialized_states_are_refused(unzipdir, md):
    """State integrity: 400 single-bit flips at random positions of a real
    serialised state (seeded), each refused by fmi2DeSerializeFMUstate with
    fmi2Error and a logged reason naming the checksum; the intact blob
    still opens. (CRC-32 trailer of the envelope; the envelope's own test
    flips every bit of a small blob.)"""
    s = Slave(unzipdir, md, "source")
    s.init()
    run_curve(s, 0, 5, curve_35)
    st = s.fmu.getFMUstate()
    raw = bytes(s.fmu.serializeFMUstate(st))
    s.fmu.freeFMUstate(st)
    s.free()
    u = Slave(unzipdir, md, "target")
    u.init()
    f_de = u.dll.fmi2DeSerializeFMUstate
    f_de.argtypes = [c_void_p, ctypes.c_char_p, c_size_t, ctypes.POINTER(c_void_p)]
    rng = np.random.default_rng(20261218)
    positions = rng.choice(8 * len(raw), size=400, replace=False)
    for p in positions:
        bad = bytearray(raw)
        bad[p // 8] ^= 1 << (p % 8)
        out = c_void_p()
        u.messages.clear()
        status = f_de(u.c, bytes(bad), len(bad), byref(out))
        assert status == ERROR, f"bit {p} flipped: status {status}"
        text = " ".join(m for _, _, m in u.messages)
        assert "CRC-32" in text or "FMI2STAT" in text, text
        u.fmu.reset()
        u.initialise()
    out = c_void_p()
    assert f_de(u.c, raw, len(raw), byref(out)) == OK
    u.fmu.freeFMUstate(out)
    u.free()


def test_a_set_input_that_is_ignored_is_said_once(unzipdir, md):
    """With the built-in load curve on (the start value), a blade_force the
    master sets is ignored: the first step that ignores it returns
    fmi2Warning and logs a warning naming use_builtin_load_curve, once per
    instance; with the curve off, the same calls are silent and fmi2OK."""
    s = Slave(unzipdir, md, "builtin")
    s.init(builtin=True)
    s.fmu.setDebugLogging(True, ["logStatusWarning"])
    assert s.set_real(VR["blade_force"], 10.0) == OK
    assert s.do_step(0.0, 1.0) == WARNING
    warnings = [m for st, _, m in s.messages if st == WARNING]
    assert len(warnings) == 1 and "use_builtin_load_curve" in warnings[0], s.messages
    assert s.set_real(VR["blade_force"], 20.0) == OK
    assert s.do_step(1.0, 1.0) == OK, "once per instance"
    assert len([m for st, _, m in s.messages if st == WARNING]) == 1
    s.free()

    t = Slave(unzipdir, md, "driven")
    t.init(builtin=False)
    t.fmu.setDebugLogging(True, ["logStatusWarning"])
    assert t.set_real(VR["blade_force"], 10.0) == OK
    assert t.do_step(0.0, 1.0) == OK
    assert not [m for st, _, m in t.messages if st >= WARNING], t.messages
    t.free()


def test_reset_then_rerun_is_identical(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init()
    a = run_curve(s, 0, 17, curve_35)
    s.fmu.reset()
    s.initialise()  # use_builtin_load_curve = false again (reset restored its start)
    b = run_curve(s, 0, 17, curve_35)
    assert a == b
    s.free()


def test_wrong_guid_fails_with_logged_reason(unzipdir, md):
    s = Slave(unzipdir, md, guid="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception):
        s.instantiate()
    assert any("GUID" in m for m in s.errors()), s.messages


def test_model_exchange_instantiates(unzipdir, md):
    assert md.modelExchange is not None
    s = Slave(unzipdir, md)
    f = s.dll.fmi2Instantiate
    f.restype = c_void_p
    uri = (Path(unzipdir) / "resources").as_uri().encode()
    c = f(b"me", 0, md.guid.encode(), uri, byref(s.cb), 0, 1)
    assert c is not None
    assert any("Model Exchange instance created" in m for _, _, m in s.messages)
    free = s.dll.fmi2FreeInstance
    free.argtypes = [c_void_p]
    free(c)


def test_do_step_before_initialisation_is_an_error(unzipdir, md):
    s = Slave(unzipdir, md)
    s.instantiate()
    assert s.do_step(0.0, 1.0) == ERROR
    assert any("illegal call sequence" in m for m in s.errors())
    s.fmu.reset()  # the process and the instance live on
    s.free()


@pytest.mark.parametrize(
    "name,value,when",
    [
        ("blade_force", float("nan"), "step"),
        ("blade_force", float("inf"), "step"),
        ("blade_force", -1.0, "step"),
        ("stiffness", 0.0, "init"),
        ("stiffness", -5.0, "init"),
        ("poisson_ratio", 0.5, "init"),
    ],
)
def test_bad_values_are_errors_naming_the_variable(unzipdir, md, name, value, when):
    s = Slave(unzipdir, md)
    s.instantiate()
    if when == "step":
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
    assert s.set_real(VR[name], value) == ERROR
    assert any(name in m for m in s.errors()), s.messages
    s.free()


def test_unknown_value_reference_is_an_error(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init()
    assert s.get_real(9999)[0] == ERROR
    assert any("9999" in m for m in s.errors()), s.messages
    s.free()


def test_parameter_is_fixed_after_initialisation(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init()
    assert s.set_real(VR["stiffness"], 1e5) == ERROR
    assert any("stiffness" in m for m in s.errors())
    s.free()


def test_directional_derivative_matches_finite_difference(unzipdir, md):
    """fmi2GetDirectionalDerivative of the outputs with respect to the input
    blade_force at the current state equals the central difference of full
    solves at +-0.05 N about the current load, to 1e-3 relative (as the
    library's output_derivatives_match_finite_differences_of_full_solves;
    the default material is elastic, so the equilibrium at a load does not
    depend on the path to it)."""
    s = Slave(unzipdir, md)
    s.init()
    run_curve(s, 0, 5, curve_35)
    f = curve_35(4)  # the load of the current state: set before the step 4 -> 5
    names = ["view", "blade_tip_displacement", "blade_angle", "contact_force"]
    vrs = [VR[n] for n in names]
    d = s.fmu.getDirectionalDerivative(vrs, [VR["blade_force"]], [1.0])
    st = s.fmu.getFMUstate()
    h = 0.05
    vals = []
    for df in (-h, h):
        s.fmu.setFMUstate(st)
        s.fmu.setReal([VR["blade_force"]], [f + df])
        assert s.do_step(5.0, 1.0) == OK
        vals.append(s.fmu.getReal(vrs))
    s.fmu.freeFMUstate(st)
    for name, di, lo, hi in zip(names, d, vals[0], vals[1]):
        fd = (hi - lo) / (2 * h)
        assert np.isfinite(di) and fd != 0, name
        assert abs(di - fd) <= 1e-3 * abs(fd), f"{name}: tangent {di:e}, finite difference {fd:e}"
    assert d[1] > 0, "the blade tip moves with the load"
    s.free()


def test_discard_then_smaller_step_succeeds(unzipdir, md):
    """A load jump that the solver cannot take in one increment: with
    max_increment_halvings = 0 (no cutting inside doStep) a 0 -> 100 N step
    (twice the paper's largest peak) returns fmi2Discard with the last
    communication point kept and the reason logged; a master that rolls
    back (fmi2SetFMUstate) and retries with a halved step along the same
    input ramp succeeds, and goes on (halving on each discard) to above
    75 N. (The calibrated default's tongue gives way near 84 N, a named
    collapse; the master is not required to reach 100 N.)"""
    s = Slave(unzipdir, md)
    s.instantiate()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.setBoolean([VR["use_builtin_load_curve"]], [False])  # driven by the input
    s.fmu.setInteger([VR["max_increment_halvings"]], [0])
    s.fmu.exitInitializationMode()
    ramp = lambda t: 100.0 * min(t, 1.0)  # the input signal, N
    before = s.outputs()
    saved = s.fmu.getFMUstate()
    s.fmu.setReal([VR["blade_force"]], [ramp(1.0)])
    assert s.do_step(0.0, 1.0) == DISCARD, s.messages[-3:]
    assert s.outputs() == before, "the state of the last communication point is kept"
    warnings = [m for st, _, m in s.messages if st == DISCARD]
    assert warnings and "fmi2DoStep" in warnings[-1] and "kept" in warnings[-1], s.messages[-3:]
    # the master's retry: roll back, halve the step until it is accepted
    t, h, accepted = 0.0, 0.5, []
    while t < 1.0 - 1e-12 and h >= 1.0 / 64:
        s.fmu.setFMUstate(saved)
        s.fmu.setReal([VR["blade_force"]], [ramp(t + h)])
        status = s.do_step(t, h)
        if status == DISCARD:
            assert s.fmu.getReal([VR["view"]])[0] == (accepted[-1] if accepted else before[0])
            h /= 2
            continue
        assert status == OK, s.messages[-3:]
        t += h
        accepted.append(s.fmu.getReal([VR["view"]])[0])
        assert s.fmu.getBoolean([VR["converged"]])[0]
        s.fmu.freeFMUstate(saved)
        saved = s.fmu.getFMUstate()  # the new communication point
    assert len(accepted) >= 2 and ramp(t) > 75.0, (t, accepted)
    assert accepted[0] != before[0], "the smaller step moved the blade"
    s.fmu.freeFMUstate(saved)
    s.free()


def test_zero_load_first_seconds_equals_the_library(tmp_path):
    """No load for the first 4 s (every step at zero load is solved: the
    solver's absolute residual floor converges the unloaded state), then a
    ramp: the FMU equals an in-process run of the library through
    `larynx simulate --load-curve` (its force at t is the FMU's input at the
    previous communication point)."""
    signal = [(0.0, 0.0), (4.0, 0.0), (10.0, 30.0), (16.0, 10.0), (17.0, 10.0)]
    t_in = np.array([p[0] for p in signal])
    f_in = np.array([p[1] for p in signal])
    inp = np.array(list(zip(t_in, f_in)), dtype=[("time", np.float64), ("blade_force", np.float64)])
    r = simulate_fmu(str(FMU), input=inp, output_interval=1.0, start_values=INPUT_DRIVEN)
    assert np.all(r["converged"])
    assert np.all(r["blade_tip_displacement"][:5] == 0.0), "unloaded until 4 s (reached at 5 s)"
    # the CLI applies curve(t) at t: the FMU's input one step earlier
    csv = tmp_path / "curve.csv"
    csv.write_text("time_s,force_n\n" + "".join(f"{t + 1.0},{f}\n" for t, f in [(-1.0, 0.0)] + signal))
    out = tmp_path / "cli"
    larynx = ROOT / "target" / "release" / "larynx"
    subprocess.run(
        [str(larynx), "simulate", "--load-curve", str(csv), "--no-rescale", "--dt", "1", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    lib = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    k = [i for i, t in enumerate(lib["time_s"]) if t <= 17.0 + 1e-9]
    np.testing.assert_allclose(lib["time_s"][k], r["time"], atol=1e-12)
    np.testing.assert_allclose(r["view"], lib["view_m"][k], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(r["blade_angle"], lib["blade_angle_rad"][k], rtol=1e-8, atol=1e-12)


# Threads: tests/fmu/test_threads.py (16 threads, both units; it replaces the
# eight-thread test that was here, whose run is its job 0).


def test_linearised_haptic_steps_stay_close_to_full_solves(unzipdir, md):
    """Haptic-rate stepping through the FMU: 1-ms steps with a slowly rising
    blade force; with linearised_steps = 20 most steps are linearisations
    (newton_iterations = 0) and the view stays within 1e-6 m (1e-4 cm; the
    first-order error over a 20-step window, measured 1.2e-7 m) of an
    instance that solves every step; a bad value of the parameter is an
    error naming it."""
    full, lin = Slave(unzipdir, md, "full"), Slave(unzipdir, md, "lin")
    full.init()
    lin.instantiate()
    lin.fmu.setupExperiment(startTime=0.0)
    lin.fmu.enterInitializationMode()
    lin.fmu.setBoolean([VR["use_builtin_load_curve"]], [False])
    lin.fmu.setInteger([VR["linearised_steps"]], [20])
    lin.fmu.setReal([VR["linearised_force_window"]], [0.5])
    lin.fmu.exitInitializationMode()
    t, h = 0.0, 0.25
    for s in (full, lin):  # preload to 20 N in 4 steps
        tt = 0.0
        for k in range(1, 5):
            s.fmu.setReal([VR["blade_force"]], [5.0 * k])
            assert s.do_step(tt, h) == OK
            tt += h
    t = 1.0
    linearised, worst = 0, 0.0
    force = 20.0
    for i in range(200):
        force += 2e-3
        for s in (full, lin):
            s.fmu.setReal([VR["blade_force"]], [force])
            assert s.do_step(t, 1e-3) == OK
        t += 1e-3
        a, b = lin.fmu.getReal([VR["view"]])[0], full.fmu.getReal([VR["view"]])[0]
        worst = max(worst, abs(a - b))
        if lin.fmu.getInteger([VR["newton_iterations"]])[0] == 0:
            linearised += 1
    assert linearised >= 150, linearised
    print(f"{linearised} of 200 steps linearised; max |view difference| {worst:.2e} m")
    assert worst < 1e-6, worst
    full.free()
    lin.free()

    bad = Slave(unzipdir, md, "bad")
    bad.instantiate()
    bad.fmu.setupExperiment(startTime=0.0)
    bad.fmu.enterInitializationMode()
    f = bad.dll.fmi2SetInteger
    f.argtypes = [c_void_p, ctypes.POINTER(c_uint), c_size_t, ctypes.POINTER(ctypes.c_int)]
    assert f(bad.c, (c_uint * 1)(VR["linearised_steps"]), 1, (ctypes.c_int * 1)(-1)) == ERROR
    assert any("linearised_steps" in m for m in bad.errors()), bad.errors()
    bad.free()
