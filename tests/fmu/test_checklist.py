"""The lines of ../shared/reference/fmi2-checklist.md that no other test shows
(docs/fmi2-checklist.md maps every line to its test), checked on the packaged
fmu/Laryngoscopy.fmu with fmpy and ctypes. Model Exchange and fmi2Discard are
tested elsewhere (tests/fmu/test_model_exchange.py, tests/fmu/test_fmu.py).

Build the FMU first: `bash scripts/build-fmu` (scripts/test does).

With its start values the FMU runs the built-in 35 N load curve and ignores
the input blade_force; `Slave.init` sets use_builtin_load_curve = false
unless told otherwise, since these tests drive blade_force."""

import ctypes
import json
import math
import subprocess
import sys
import zipfile
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import (
    fmi2CallbackFunctions,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
)
from fmpy.logging import addLoggerProxy
from fmu_common import RecordingSlave

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
CHECKED_IN_XML = ROOT / "modelDescription" / "modelDescription.xml"
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
CO_SIMULATION = 1
USE_BUILTIN_LOAD_CURVE = 207  # value reference

# The 44 functions of the FMI 2.0 C API (fmi2Functions.h), written out here
# independently of src/fmi2/exports.rs.
FMI2_COMMON = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate
fmi2FreeInstance fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode
fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal
fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate
fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
fmi2GetDirectionalDerivative""".split()
FMI2_MODEL_EXCHANGE = """fmi2EnterEventMode fmi2NewDiscreteStates fmi2EnterContinuousTimeMode
fmi2CompletedIntegratorStep fmi2SetTime fmi2SetContinuousStates fmi2GetDerivatives
fmi2GetEventIndicators fmi2GetContinuousStates fmi2GetNominalsOfContinuousStates""".split()
FMI2_CO_SIMULATION = """fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives fmi2DoStep
fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus fmi2GetBooleanStatus
fmi2GetStringStatus""".split()

# fmi2StatusKind
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = 0, 1, 2, 3


@pytest.fixture(scope="module")
def unzipdir(tmp_path_factory):
    assert FMU.is_file(), f"{FMU} is missing: run `bash scripts/build-fmu` first"
    return extract(str(FMU), unzipdir=str(tmp_path_factory.mktemp("fmu")))


@pytest.fixture(scope="module")
def md(unzipdir):
    return read_model_description(unzipdir)


@pytest.fixture(scope="module")
def vr(md):
    return {v.name: v.valueReference for v in md.modelVariables}


def real_outputs(md):
    return [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


class Slave(RecordingSlave):
    """A Laryngoscopy instance whose logger records (status, category,
    message); raw ctypes calls return the status instead of raising."""

    def __init__(self, unzipdir, md, name="inst"):
        super().__init__(unzipdir, md.guid, md.coSimulation.modelIdentifier, name)
        self.md = md

    def init(self, reals=None, booleans=None, strings=None, stop_time=None, logging_on=False):
        """Instantiate and initialise, driven by the input blade_force
        (use_builtin_load_curve = false) unless `booleans` says otherwise."""
        self.instantiate(logging_on)
        self.initialise(reals, booleans, strings, stop_time)

    def initialise(self, reals=None, booleans=None, strings=None, stop_time=None):
        """setupExperiment and initialisation (after instantiate or reset)."""
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        for k, v in (reals or {}).items():
            self.fmu.setReal([k], [v])
        for k, v in {USE_BUILTIN_LOAD_CURVE: False, **(booleans or {})}.items():
            self.fmu.setBoolean([k], [v])
        for k, v in (strings or {}).items():
            self.fmu.setString([k], [v])
        self.fmu.exitInitializationMode()

    def errors(self):
        return [m for s, _, m in self.messages if s >= ERROR]

    def free(self):
        self.fmu.freeInstance()


def run(s, points, force=None, out=None):
    """Steps between consecutive `points`; blade_force = force(t) at each
    communication point t when given. Returns the real outputs after each
    step."""
    rows = []
    for t, t1 in zip(points[:-1], points[1:]):
        if force is not None:
            s.fmu.setReal([1], [force(t)])
        assert s.do_step(t, t1 - t) == OK, s.messages[-3:]
        rows.append(s.fmu.getReal(out))
    return rows


def paper_force(t, peak=35.0):
    """The 35 N paper curve (src/loading.rs::paper_shape)."""
    if not 0.0 < t < 17.0:
        return 0.0
    if t <= 11.0:
        return peak * math.cos(math.pi * (11.0 - t) / 22.0) ** 2
    return peak * math.cos(math.pi * (t - 11.0) / 12.0) ** 2


# ---------------------------------------------------------------------------
# Package


def test_archive_layout_and_packaged_model_description():
    with zipfile.ZipFile(FMU) as z:
        names = z.namelist()
        assert all("\\" not in n and not n.startswith("/") and ".." not in n.split("/") for n in names), names
        for required in [
            "modelDescription.xml",
            "binaries/linux64/Laryngoscopy.so",
            "documentation/index.html",
            "resources/patient.json",
        ]:
            assert required in names, (required, names)
        # the cdylib is renamed: no lib<name>.so, and no other platform folder
        assert not [n for n in names if n.startswith("binaries/") and n != "binaries/linux64/Laryngoscopy.so"], names
        assert z.read("binaries/linux64/Laryngoscopy.so")[:4] == b"\x7fELF"
        # the packaged XML is the checked-in one, byte for byte
        assert z.read("modelDescription.xml") == CHECKED_IN_XML.read_bytes()
        # the documentation names every input, output and parameter (not
        # each generated state of Model Exchange); the resource is a patient
        html = z.read("documentation/index.html").decode()
        md = read_model_description(str(FMU))
        for v in md.modelVariables:
            if v.causality in ("input", "output", "parameter"):
                assert v.name in html, v.name
        patient = json.loads(z.read("resources/patient.json"))
        assert isinstance(patient, dict) and patient


def test_exports_are_exactly_the_44_standard_fmi2_functions(unzipdir):
    so = Path(unzipdir) / "binaries" / "linux64" / "Laryngoscopy.so"
    r = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    symbols = {}
    for line in r.stdout.splitlines():
        parts = line.split()
        symbols[parts[-1]] = parts[-2]
    standard = set(FMI2_COMMON + FMI2_MODEL_EXCHANGE + FMI2_CO_SIMULATION)
    assert len(standard) == 44
    assert set(symbols) == standard, (sorted(set(symbols) - standard), sorted(standard - set(symbols)))
    assert all(kind == "T" for kind in symbols.values()), symbols  # functions in .text
    # every one resolves through the dynamic loader (as fmpy does at load time)
    lib = ctypes.CDLL(str(so))
    for name in standard:
        assert getattr(lib, name) is not None


def test_packaged_library_is_lean_but_keeps_its_symbols(unzipdir):
    """The release profile strips debug info (Cargo.toml: debug = false,
    strip = "debuginfo"; it was 28 MB with debug = 1); the symbol table stays
    for profiles of the benchmarks."""
    so = Path(unzipdir) / "binaries" / "linux64" / "Laryngoscopy.so"
    sections = subprocess.run(["readelf", "-S", "-W", str(so)], capture_output=True, text=True, check=True).stdout
    assert ".debug_" not in sections, "debug info in the packaged library"
    assert ".symtab" in sections
    assert so.stat().st_size < 12 * 2**20, so.stat().st_size


def test_unsupported_co_simulation_functions_log_and_return_error(unzipdir, md):
    cs = md.coSimulation
    calls = []
    if not cs.canInterpolateInputs:
        calls.append(
            (
                "fmi2SetRealInputDerivatives",
                [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int), POINTER(c_double)],
                lambda c: (c, (c_uint * 1)(1), 1, (c_int * 1)(1), (c_double * 1)(0.0)),
            )
        )
    if not cs.maxOutputDerivativeOrder:
        calls.append(
            (
                "fmi2GetRealOutputDerivatives",
                [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int), POINTER(c_double)],
                lambda c: (c, (c_uint * 1)(100), 1, (c_int * 1)(1), (c_double * 1)()),
            )
        )
    if not cs.canRunAsynchronuously:
        calls.append(("fmi2CancelStep", [c_void_p], lambda c: (c,)))
        calls.append(
            (
                "fmi2GetStringStatus",
                [c_void_p, c_int, POINTER(c_char_p)],
                lambda c: (c, PENDING_STATUS, byref(c_char_p())),
            )
        )
    calls.append(
        ("fmi2GetIntegerStatus", [c_void_p, c_int, POINTER(c_int)], lambda c: (c, DO_STEP_STATUS, byref(c_int())))
    )
    assert calls
    for name, argtypes, args in calls:
        s = Slave(unzipdir, md, name)
        s.init()
        assert s.raw(name, argtypes, *args(s.c)) == ERROR, name
        assert any(name in m for m in s.errors()), (name, s.messages)
        s.free()


def test_supported_status_functions(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init()
    assert s.do_step(0.0, 1.0) == OK
    assert s.do_step(1.0, 0.5) == OK
    t = c_double(-1.0)
    assert s.raw("fmi2GetRealStatus", [c_void_p, c_int, POINTER(c_double)], s.c, LAST_SUCCESSFUL_TIME, byref(t)) == OK
    assert t.value == 1.5
    b = c_int(-1)
    assert s.raw("fmi2GetBooleanStatus", [c_void_p, c_int, POINTER(c_int)], s.c, TERMINATED, byref(b)) == OK
    assert b.value == 0
    st = c_int(-1)
    assert s.raw("fmi2GetStatus", [c_void_p, c_int, POINTER(c_int)], s.c, DO_STEP_STATUS, byref(st)) == OK
    assert st.value == OK
    s.free()


# ---------------------------------------------------------------------------
# modelDescription.xml


def test_api_start_values_equal_the_xml_start_values_in_the_unit(unzipdir, md):
    """Values crossing the API are in the unit (e.g. stiffness in Pa, not in
    its display unit dyn/cm2 = 0.1 Pa)."""
    s = Slave(unzipdir, md)
    s.instantiate()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    checked = 0
    for v in md.modelVariables:
        if v.start is None:
            continue
        r = v.valueReference
        if v.type == "Real":
            assert s.fmu.getReal([r])[0] == float(v.start), v.name
        elif v.type in ("Integer", "Enumeration"):
            assert s.fmu.getInteger([r])[0] == int(v.start), v.name
        elif v.type == "Boolean":
            assert s.fmu.getBoolean([r])[0] == (v.start in ("true", "1", True)), v.name
        elif v.type == "String":
            assert s.fmu.getString([r])[0].decode() == v.start, v.name
        checked += 1
    assert checked >= 10
    stiffness = next(v for v in md.modelVariables if v.name == "stiffness")
    assert stiffness.unit == "Pa" and stiffness.displayUnit == "dyn/cm2"
    assert s.fmu.getReal([stiffness.valueReference])[0] == 3.0e5  # 3e6 dyn/cm2, the paper's Fig. 19
    s.free()


def test_honest_flag_variable_communication_step_size(unzipdir, md):
    """canHandleVariableCommunicationStepSize: steps of 0.25 to 3 s give the
    same outputs at the common communication points as 1-s steps (the
    elastic quasi-static equilibrium depends only on the load reached)."""
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    out = real_outputs(md)
    builtin = {207: True}
    a = Slave(unzipdir, md, "a")
    a.init(booleans=builtin)
    ones = dict(zip(range(1, 9), run(a, [float(k) for k in range(9)], out=out)))
    a.free()
    b = Slave(unzipdir, md, "b")
    b.init(booleans=builtin)
    points = [0.0, 0.5, 1.0, 2.0, 4.0, 4.25, 5.0, 8.0]
    varied = dict(zip(points[1:], run(b, points, out=out)))
    b.free()
    for t in (1.0, 2.0, 4.0, 5.0, 8.0):
        np.testing.assert_allclose(varied[t], ones[int(t)], rtol=1e-6, atol=1e-12, err_msg=f"t = {t}")
    assert ones[8][1] > 0  # loaded


def test_honest_flag_no_memory_management_functions(unzipdir, md):
    """canNotUseMemoryManagementFunctions: the FMU runs, saves and serialises
    its state with allocateMemory and freeMemory NULL."""
    assert md.coSimulation.canNotUseMemoryManagementFunctions
    s = Slave(unzipdir, md)
    cb = fmi2CallbackFunctions()
    cb.logger = s._log
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE()  # NULL
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE()  # NULL
    cb.componentEnvironment = s.cb.componentEnvironment  # record into s.messages
    addLoggerProxy(byref(cb))
    s.cb = cb
    s.init()
    run(s, [0.0, 1.0, 2.0], force=paper_force, out=real_outputs(md))
    st = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(st)
    s.fmu.freeFMUstate(st)
    assert len(blob) > 0 and not s.errors()
    s.free()


# ---------------------------------------------------------------------------
# Behaviour: fmi2Instantiate


def instantiate_raw(s, name=b"x", guid=None, uri=None, functions="default", fmu_type=CO_SIMULATION):
    f = s.dll.fmi2Instantiate
    f.argtypes = [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]
    f.restype = c_void_p
    if uri is None:
        uri = (Path(s.unzipdir) / "resources").as_uri().encode()
    fns = byref(s.cb) if functions == "default" else functions
    return f(name, fmu_type, guid or s.md.guid.encode(), uri, fns, 0, 0)


def free_raw(s, c):
    s.raw("fmi2FreeInstance", [c_void_p], c, restype=None)


def test_instantiate_checks_instance_name_and_callbacks(unzipdir, md):
    s = Slave(unzipdir, md)
    assert instantiate_raw(s, name=b"") is None
    assert instantiate_raw(s, name=None) is None
    assert any("instanceName" in m for m in s.errors()), s.messages
    # no callbacks, or no logger: NULL, no crash
    assert instantiate_raw(s, functions=None) is None
    no_logger = fmi2CallbackFunctions()
    no_logger.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, k: None)
    no_logger.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: None)
    assert instantiate_raw(s, functions=byref(no_logger)) is None
    # an unknown fmuType
    s.messages.clear()
    assert instantiate_raw(s, fmu_type=7) is None
    assert any("fmuType" in m for m in s.errors()), s.messages


@pytest.mark.parametrize("form", ["file:///", "file:/", "file://localhost/"])
def test_instantiate_accepts_file_uris_and_reads_resources(unzipdir, md, vr, form):
    """Both `file:///path` and `file:/path` (and file://localhost/path) name
    the resources folder: a relative patient_file is read from it."""
    s = Slave(unzipdir, md)
    folder = (Path(unzipdir) / "resources").resolve().as_posix()
    uri = (form + folder.lstrip("/")).encode()
    c = instantiate_raw(s, uri=uri)
    assert c is not None, s.messages
    s.c = c
    assert s.raw("fmi2SetupExperiment", [c_void_p, c_int, c_double, c_double, c_int, c_double], c, 0, 0.0, 0.0, 0, 0.0) == OK
    assert s.simple("fmi2EnterInitializationMode") == OK
    names = (c_uint * 1)(vr["patient_file"])
    values = (c_char_p * 1)(b"patient.json")
    assert s.raw("fmi2SetString", [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_char_p)], c, names, 1, values) == OK
    assert s.simple("fmi2ExitInitializationMode") == OK, s.messages
    assert s.do_step(0.0, 1.0) == OK
    free_raw(s, c)


def test_instantiate_refuses_a_non_file_uri_with_a_logged_reason(unzipdir, md):
    s = Slave(unzipdir, md)
    assert instantiate_raw(s, uri=b"http://example.invalid/resources") is None
    assert any("fmuResourceLocation" in m for m in s.errors()), s.messages


def test_missing_patient_file_in_resources_is_an_error_naming_it(unzipdir, md, vr):
    s = Slave(unzipdir, md)
    s.instantiate()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.setString([vr["patient_file"]], ["no_such_patient.json"])
    assert s.simple("fmi2ExitInitializationMode") == ERROR
    assert any("patient_file" in m for m in s.errors()), s.messages
    s.free()


# ---------------------------------------------------------------------------
# Behaviour: states, errors, null pointers


def _setup(s):
    return s.raw("fmi2SetupExperiment", [c_void_p, c_int, c_double, c_double, c_int, c_double], s.c, 0, 0.0, 0.0, 0, 0.0)


ILLEGAL = {
    # name: (how far to go first, the illegal call)
    "getReal before initialisation": ("instantiated", lambda s: s.get_real(100)[0]),
    "exitInitializationMode before enter": ("instantiated", lambda s: s.simple("fmi2ExitInitializationMode")),
    "terminate before initialisation": ("instantiated", lambda s: s.simple("fmi2Terminate")),
    "enterInitializationMode twice": ("initialization", lambda s: s.simple("fmi2EnterInitializationMode")),
    "doStep in initialisation mode": ("initialization", lambda s: s.do_step(0.0, 1.0)),
    "setupExperiment after initialisation": ("step", _setup),
    "enterInitializationMode after initialisation": ("step", lambda s: s.simple("fmi2EnterInitializationMode")),
    "doStep after terminate": ("terminated", lambda s: s.do_step(0.0, 1.0)),
    "setReal after terminate": ("terminated", lambda s: s.set_real(1, 1.0)),
}


@pytest.mark.parametrize("case", sorted(ILLEGAL))
def test_illegal_call_sequence_is_an_error_then_reset_recovers(unzipdir, md, case):
    stage, call = ILLEGAL[case]
    s = Slave(unzipdir, md, "illegal")
    s.instantiate()
    if stage != "instantiated":
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
    if stage in ("step", "terminated"):
        s.fmu.exitInitializationMode()
    if stage == "terminated":
        s.fmu.terminate()
    assert call(s) == ERROR, case
    assert any("illegal call sequence" in m for m in s.errors()), s.messages
    # the instance lives on: reset, then a normal run
    assert s.simple("fmi2Reset") == OK
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.do_step(0.0, 1.0) == OK
    s.free()


def test_after_an_error_getters_and_reset_remain(unzipdir, md, vr):
    s = Slave(unzipdir, md)
    s.init()
    assert s.do_step(0.0, 1.0) == OK
    assert s.set_real(vr["blade_force"], -1.0) == ERROR  # an error in step mode
    assert s.do_step(1.0, 1.0) == ERROR  # the instance is in the error state
    assert any("illegal call sequence" in m for m in s.errors())
    s.messages.clear()
    # FMI 2.0: after fmi2Error only the getters, fmi2Reset and fmi2FreeInstance
    assert s.simple("fmi2Terminate") == ERROR
    assert any("fmi2Terminate: illegal call sequence" in m for m in s.errors()), s.messages
    st, _ = s.get_real(vr["view"])
    assert st == OK  # outputs can still be inspected
    assert s.simple("fmi2Reset") == OK
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.do_step(0.0, 1.0) == OK
    s.free()


def test_null_pointers_are_errors_not_crashes(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init()
    vrs = (c_uint * 1)(100)
    vals = (c_double * 1)()
    getreal = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]
    assert s.raw("fmi2GetReal", getreal, None, vrs, 1, vals) == ERROR  # NULL component
    assert s.raw("fmi2DoStep", [c_void_p, c_double, c_double, c_int], None, 0.0, 1.0, 1) == ERROR
    assert s.raw("fmi2Reset", [c_void_p], None) == ERROR
    s.raw("fmi2FreeInstance", [c_void_p], None, restype=None)  # a no-op
    for bad in [(None, 1, vals), (vrs, 1, None)]:
        s.fmu.reset()
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        assert s.raw("fmi2GetReal", getreal, s.c, *bad) == ERROR
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.raw("fmi2GetReal", getreal, s.c, None, 0, None) == OK  # n = 0: nothing to read
    assert s.raw("fmi2GetFMUstate", [c_void_p, c_void_p], s.c, None) == ERROR
    s.fmu.reset()
    assert s.raw("fmi2SetDebugLogging", [c_void_p, c_int, c_size_t, c_void_p], s.c, 1, 2, None) == ERROR
    assert s.errors()
    s.free()


def test_instances_with_different_parameters_are_independent(unzipdir, md, vr):
    """No global mutable state: two instances stepped alternately in one
    thread, with different stiffness, each give what they give alone."""
    out = real_outputs(md)
    points = [float(k) for k in range(7)]

    def alone(stiffness):
        s = Slave(unzipdir, md, f"alone{stiffness}")
        s.init(reals={vr["stiffness"]: stiffness})
        rows = run(s, points, force=paper_force, out=out)
        s.free()
        return rows

    a = Slave(unzipdir, md, "a")
    b = Slave(unzipdir, md, "b")
    a.init(reals={vr["stiffness"]: 3.0e5})
    b.init(reals={vr["stiffness"]: 6.0e5})
    ra, rb = [], []
    for t0, t1 in zip(points[:-1], points[1:]):
        for s, rows in ((a, ra), (b, rb)):
            s.fmu.setReal([vr["blade_force"]], [paper_force(t0)])
            assert s.do_step(t0, t1 - t0) == OK
            rows.append(s.fmu.getReal(out))
    a.free()
    b.free()
    assert ra == alone(3.0e5)
    assert rb == alone(6.0e5)
    assert ra != rb


# ---------------------------------------------------------------------------
# Behaviour: reset, doStep


def test_reset_restores_time_state_and_start_values(unzipdir, md, vr):
    out = real_outputs(md)
    points = [float(k) for k in range(6)]
    fresh = Slave(unzipdir, md, "fresh")
    fresh.init()
    want = run(fresh, points, force=paper_force, out=out)
    fresh.free()

    s = Slave(unzipdir, md)
    s.init(
        reals={vr["stiffness"]: 6.0e5, vr["peak_force"]: 40.0, vr["blade_force"]: 5.0},
        booleans={vr["use_builtin_load_curve"]: False},  # start: true
        strings={vr["patient_file"]: "patient.json"},
    )
    run(s, [0.0, 1.0, 2.0, 3.0], out=out)
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    assert s.fmu.getReal([vr["stiffness"], vr["peak_force"], vr["blade_force"]]) == [3.0e5, 35.0, 0.0]
    assert s.fmu.getBoolean([vr["use_builtin_load_curve"]]) == [True]
    assert s.fmu.getString([vr["patient_file"]]) == [b""]
    s.fmu.setBoolean([vr["use_builtin_load_curve"]], [False])  # driven by the input, as `fresh`
    s.fmu.exitInitializationMode()
    t = c_double(-1.0)
    assert s.raw("fmi2GetRealStatus", [c_void_p, c_int, POINTER(c_double)], s.c, LAST_SUCCESSFUL_TIME, byref(t)) == OK
    assert t.value == 0.0
    assert run(s, points, force=paper_force, out=out) == want
    s.free()


def test_do_step_checks_communication_point_step_size_and_stop_time(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init(stop_time=3.0)
    assert s.do_step(0.5, 1.0) == ERROR  # not the current communication point
    assert any("currentCommunicationPoint" in m for m in s.errors()), s.messages
    for h in (0.0, -1.0, float("nan"), float("inf")):
        s.fmu.reset()
        s.fmu.setupExperiment(startTime=0.0, stopTime=3.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.messages.clear()
        assert s.do_step(0.0, h) == ERROR, h
        assert any("communicationStepSize" in m for m in s.errors()), (h, s.messages)
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0, stopTime=3.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.do_step(0.0, 1.0) == OK
    assert s.do_step(1.0 + 1e-12, 1.0) == OK  # within the time tolerance
    assert s.do_step(2.0, 1.0) == OK  # ends exactly at stopTime
    s.messages.clear()
    assert s.do_step(3.0, 1.0) == ERROR  # past stopTime
    assert any("stopTime" in m for m in s.errors()), s.messages
    s.free()


# ---------------------------------------------------------------------------
# Behaviour: FMU state, logging, directional derivatives


def test_serialization_round_trip_is_byte_exact(unzipdir, md):
    s = Slave(unzipdir, md)
    s.init()
    run(s, [0.0, 1.0, 2.0, 3.0], force=paper_force, out=real_outputs(md))
    st = s.fmu.getFMUstate()
    size = c_size_t()
    assert s.raw("fmi2SerializedFMUstateSize", [c_void_p, c_void_p, POINTER(c_size_t)], s.c, st, byref(size)) == OK
    blob = bytes(s.fmu.serializeFMUstate(st))
    assert len(blob) == size.value
    again = s.fmu.deSerializeFMUstate(blob)
    assert bytes(s.fmu.serializeFMUstate(again)) == blob
    s.fmu.freeFMUstate(st)
    s.fmu.freeFMUstate(again)
    s.free()


def categories_logged(s):
    return {cat for status, cat, _ in s.messages if status < ERROR}


def test_log_categories_are_declared_and_honoured(unzipdir, md):
    declared = [c.name for c in md.logCategories]
    assert declared == ["logStatusError", "logStatusWarning", "logEvents", "logSolver", "logAll"]

    # loggingOn = false: nothing but errors
    s = Slave(unzipdir, md, "quiet")
    s.init()
    assert s.do_step(0.0, 1.0) == OK
    assert s.messages == []
    # only the events category
    s.fmu.setDebugLogging(True, ["logEvents"])
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.do_step(0.0, 1.0) == OK
    assert categories_logged(s) == {"logEvents"}, s.messages
    # only the solver category
    s.messages.clear()
    s.fmu.setDebugLogging(False, ["logEvents"])
    s.fmu.setDebugLogging(True, ["logSolver"])
    assert s.do_step(1.0, 1.0) == OK
    assert categories_logged(s) == {"logSolver"}, s.messages
    # all off (no categories named = all of them)
    s.messages.clear()
    s.fmu.setDebugLogging(False, [])
    assert s.do_step(2.0, 1.0) == OK
    assert s.messages == []
    # logAll
    s.fmu.setDebugLogging(True, ["logAll"])
    assert s.do_step(3.0, 1.0) == OK
    assert "logSolver" in categories_logged(s)
    # an unknown category is an error, and errors are logged
    s.messages.clear()
    f = s.dll.fmi2SetDebugLogging
    f.argtypes = [c_void_p, c_int, c_size_t, POINTER(c_char_p)]
    f.restype = c_int
    assert f(s.c, 1, 1, (c_char_p * 1)(b"logNoSuchCategory")) == ERROR
    assert any("logNoSuchCategory" in m for m in s.errors()), s.messages
    # every category the FMU logs under is declared
    assert {cat for _, cat, _ in s.messages} <= set(declared)
    s.free()

    # errors are logged with logging off
    q = Slave(unzipdir, md, "errors")
    q.instantiate(logging_on=False)
    assert q.do_step(0.0, 1.0) == ERROR
    assert [cat for st, cat, _ in q.messages if st >= ERROR] == ["logStatusError"]
    q.free()


def test_directional_derivative_equals_central_difference_of_full_steps(unzipdir, md, vr):
    """d outputs / d blade_force from the FE tangent at the state at t = 5 s
    (whose load is the value set at t = 4 s) against central differences of
    two full steps 4 -> 5 s with the load +- 0.01 N (elastic material: the
    equilibrium depends only on the load reached)."""
    assert md.coSimulation.providesDirectionalDerivative
    out = real_outputs(md)
    s = Slave(unzipdir, md)
    s.init()
    run(s, [0.0, 1.0, 2.0, 3.0, 4.0], force=paper_force, out=out)
    st = s.fmu.getFMUstate()
    f = paper_force(4.0)
    s.fmu.setReal([vr["blade_force"]], [f])
    assert s.do_step(4.0, 1.0) == OK
    d = np.array(s.fmu.getDirectionalDerivative(out, [vr["blade_force"]], [1.0]))
    d2 = np.array(s.fmu.getDirectionalDerivative(out, [vr["blade_force"]], [2.0]))
    vals = []
    for df in (-0.01, 0.01):
        s.fmu.setFMUstate(st)
        s.fmu.setReal([vr["blade_force"]], [f + df])
        assert s.do_step(4.0, 1.0) == OK
        vals.append(np.array(s.fmu.getReal(out)))
    s.fmu.freeFMUstate(st)
    fd = (vals[1] - vals[0]) / 0.02
    assert np.count_nonzero(fd) >= 4
    np.testing.assert_allclose(d, fd, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(d2, 2.0 * d, rtol=1e-14)  # linear in the seed
    s.free()


# ---------------------------------------------------------------------------
# Masters


def test_fmpy_simulate_command_line_co_simulation(tmp_path, md):
    fmpy = Path(sys.executable).parent / "fmpy"
    csv = tmp_path / "out.csv"
    r = subprocess.run(
        [
            str(fmpy),
            "simulate",
            str(FMU),
            "--interface-type",
            "CoSimulation",
            "--output-file",
            str(csv),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    cli = np.genfromtxt(csv, delimiter=",", names=True)
    # the start values: the paper's easy case on the built-in 35 N curve
    api = simulate_fmu(str(FMU), fmi_type="CoSimulation", start_values={"use_builtin_load_curve": True, "peak_force": 35.0})
    assert len(cli) == len(api) == 18
    for name in ("time", "view", "blade_tip_displacement", "blade_angle", "contact_force"):
        np.testing.assert_allclose(cli[name], api[name], rtol=1e-12, err_msg=name)
    assert cli["blade_tip_displacement"].max() > 0
