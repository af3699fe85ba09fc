"""The tongue coupled to the hand-force controller in Ecos (SSP) and
libcosim (OSP), against the plain-fmpy reference masters of
scripts/cosim_engines.py.

The controller is fmu/HandForceController.fmu (the Rust FMU; the CI builds
it before pytest); while it does not exist, the PythonFMU twin
(scripts/pythonfmu_controller) is built into a temporary directory by a
fixture. Both engines step Jacobi, so they are compared with the Jacobi
reference (to rounding) and shown to differ from the Gauss-Seidel one by an
amount that shrinks with h.
"""

import importlib.util
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import build_ssp  # noqa: E402
import cosim_engines as ce  # noqa: E402

TONGUE = ROOT / "fmu" / "Laryngoscopy.fmu"
RUST_CONTROLLER = ROOT / "fmu" / "HandForceController.fmu"

# A short run that includes the rate-limited ramp (0 to 3 s) and the PI part.
H = 0.1
T_END = 5.0
# Agreement with the reference master of the same scheme: the engines run
# the same FMU calls in the same order, up to libcosim's integer-nanosecond
# clock (step sizes differ in the last bits): measured 0 (Ecos) and
# 2.5e-13 N, 1.2e-16 m (libcosim).
TOL_VIEW = 1e-9  # m
TOL_FORCE = 1e-6  # N

CONTROLLER_INTERFACE = {
    # name: (causality, type, unit, start)
    "view": ("input", "Real", "m", None),
    "blade_force": ("output", "Real", "N", None),
    "force_demand": ("output", "Real", "N", None),
    "view_error": ("output", "Real", "m", None),
    "at_force_limit": ("output", "Boolean", None, None),
    "target_view": ("parameter", "Real", "m", 0.016),
    "proportional_gain": ("parameter", "Real", "N/m", 800.0),
    "integral_gain": ("parameter", "Real", "N/(m.s)", 1200.0),
    "force_limit": ("parameter", "Real", "N", 52.0),
    "force_rate_limit": ("parameter", "Real", "N/s", 10.0),
    "neuromuscular_time_constant": ("parameter", "Real", "s", 0.1),
    "initial_force": ("parameter", "Real", "N", 0.0),
}


@pytest.fixture(scope="module")
def tongue():
    if not TONGUE.exists():
        pytest.skip(f"{TONGUE} missing (build it: scripts/build-fmu)")
    return TONGUE


def _build_pythonfmu_twin(tmp_path_factory):
    if importlib.util.find_spec("pythonfmu") is None:
        pytest.skip("pythonfmu is not installed: cannot build the PythonFMU controller")
    return build_ssp.build_pythonfmu_controller(tmp_path_factory.mktemp("pythonfmu"))


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    """The Rust controller FMU if built, else the PythonFMU one built here."""
    if RUST_CONTROLLER.exists():
        return RUST_CONTROLLER
    return _build_pythonfmu_twin(tmp_path_factory)


@pytest.fixture(scope="module")
def pythonfmu_twin(tmp_path_factory):
    return _build_pythonfmu_twin(tmp_path_factory)


@pytest.fixture(scope="module")
def ssp(tongue, controller, tmp_path_factory):
    return build_ssp.build_ssp(
        tmp_path_factory.mktemp("ssp") / "LaryngoscopyWithHand.ssp", controller, tongue
    )


def _md(fmu_path):
    from fmpy import read_model_description

    return {v.name: v for v in read_model_description(str(fmu_path)).modelVariables}


@pytest.fixture(scope="module")
def tongue_vars(tongue):
    return _md(tongue)


@pytest.fixture(scope="module")
def controller_vars(controller):
    return _md(controller)


def test_pythonfmu_twin_interface(pythonfmu_twin):
    """The PythonFMU twin has the same interface (it is only the default
    controller while the Rust FMU is not built)."""
    test_controller_interface(_md(pythonfmu_twin), pythonfmu_twin)


def _start(v):
    if v.start is None:
        return None
    return float(v.start)


def test_controller_interface(controller_vars, controller):
    """The controller FMU (Rust or PythonFMU) has the fixed interface: names,
    causalities, types, units and start values."""
    for name, (causality, typ, unit, start) in CONTROLLER_INTERFACE.items():
        assert name in controller_vars, f"{controller.name}: no variable {name}"
        v = controller_vars[name]
        assert v.causality == causality, name
        assert v.type == typ, name
        assert v.unit == unit, name
        if start is not None:
            assert _start(v) == pytest.approx(start), name


def test_pythonfmu_twin_matches_the_rust_controller(pythonfmu_twin):
    """The PythonFMU controller (a second toolchain) and the Rust FMU give the
    same force and demand, open loop through every branch of the law
    (rate limit, saturation at force_limit and at 0 with the integrator
    frozen, the lag): the same substeps and formulas (measured: identical
    to the last bit; an explicit-Euler twin differed by 1.8e-3 N)."""
    if not RUST_CONTROLLER.exists():
        pytest.skip(f"{RUST_CONTROLLER} not built")
    for h in (0.01, 0.1):
        dF, du = ce.compare_controllers(RUST_CONTROLLER, pythonfmu_twin, h=h)
        assert dF <= 1e-9 and du <= 1e-9, (h, dF, du)


def test_pythonfmu_twin_couples_like_the_rust_controller(tongue, pythonfmu_twin):
    """In the closed loop with the tongue (fmpy Jacobi master, easy case) the
    PythonFMU controller gives the same run as the Rust one."""
    if not RUST_CONTROLLER.exists():
        pytest.skip(f"{RUST_CONTROLLER} not built")
    a = ce.run_reference("easy", H, 3.0, "jacobi", RUST_CONTROLLER)
    b = ce.run_reference("easy", H, 3.0, "jacobi", pythonfmu_twin)
    dv, dF = ce.compare(a, b)
    assert dv <= TOL_VIEW and dF <= TOL_FORCE, (dv, dF)


# ---------------------------------------------------------------------------
# The SSP archive and the OSP system structures


SSD_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
KIND_CAUSALITY = {"input": "input", "output": "output", "parameter": "parameter"}


def test_ssp_archive_is_valid(ssp, tmp_path):
    """SystemStructure.ssd parses, its components are in the archive, every
    connector and connection names a variable of the right causality and
    type of that FMU's modelDescription, and the easy and difficult SSV sets
    bind existing tongue parameters with the cases' values."""
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        assert root.tag == f"{{{SSD_NS['ssd']}}}SystemStructureDescription"
        assert root.get("version") == "1.0"
        comps = {}
        for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", SSD_NS):
            src = c.get("source")
            assert src in names, f"{src} not in the archive"
            fmu = tmp_path / Path(src).name
            fmu.write_bytes(z.read(src))
            variables = _md(fmu)
            connectors = {}
            for k in c.iterfind("ssd:Connectors/ssd:Connector", SSD_NS):
                v = variables.get(k.get("name"))
                assert v is not None, f"{c.get('name')}: no variable {k.get('name')}"
                assert v.causality == KIND_CAUSALITY[k.get("kind")], k.get("name")
                (typ,) = [re.sub(r"^\{.*\}", "", e.tag) for e in k]
                assert v.type == typ, k.get("name")
                connectors[k.get("name")] = k.get("kind")
            sets = {}
            for b in c.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", SSD_NS):
                assert b.get("source") in names
                ps = ET.fromstring(z.read(b.get("source")))
                assert ps.tag == f"{{{SSD_NS['ssv']}}}ParameterSet"
                values = {}
                for p in ps.iterfind("ssv:Parameters/ssv:Parameter", SSD_NS):
                    v = variables[p.get("name")]
                    assert v.causality == "parameter"
                    (val,) = list(p)
                    assert re.sub(r"^\{.*\}", "", val.tag) == v.type
                    values[p.get("name")] = val.get("value")
                sets[ps.get("name")] = values
            comps[c.get("name")] = (variables, connectors, sets)

    assert set(comps) == {"tongue", "hand"}
    conns = {
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", SSD_NS)
    }
    assert conns == {("tongue", "view", "hand", "view"), ("hand", "blade_force", "tongue", "blade_force")}
    for a, b, c, d in conns:
        assert comps[a][1][b] == "output" and comps[a][0][b].causality == "output"
        assert comps[c][1][d] == "input" and comps[c][0][d].causality == "input"
        assert comps[a][0][b].type == comps[c][0][d].type == "Real"
    sets = comps["tongue"][2]
    assert set(sets) == {"easy", "difficult"}
    for case, thickness in (("easy", 0.0), ("difficult", 0.015)):
        assert sets[case]["use_builtin_load_curve"] == "false"
        assert float(sets[case]["prosthesis_thickness"]) == thickness


@pytest.mark.parametrize("case", list(build_ssp.CASES))
def test_committed_osp_structures_are_valid(case, tongue_vars, controller_vars):
    """scripts/osp/<case>/OspSystemStructure.xml: its sources are
    fmu/Laryngoscopy.fmu and fmu/HandForceController.fmu, its initial values
    and connections name existing variables (the controller's checked
    against the controller under test: same interface), the case's values."""
    path = ROOT / "scripts" / "osp" / case / "OspSystemStructure.xml"
    root = ET.parse(path).getroot()
    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    sims = {s.get("name"): s for s in root.iterfind("o:Simulators/o:Simulator", ns)}
    assert (path.parent / sims["tongue"].get("source")).resolve() == TONGUE.resolve()
    assert (path.parent / sims["hand"].get("source")).resolve() == RUST_CONTROLLER.resolve()
    variables = {"tongue": tongue_vars, "hand": controller_vars}
    iv = {}
    for i in sims["tongue"].iterfind("o:InitialValues/o:InitialValue", ns):
        v = tongue_vars[i.get("variable")]
        (val,) = list(i)
        assert re.sub(r"^\{.*\}", "", val.tag) == v.type
        iv[i.get("variable")] = val.get("value")
    assert iv["use_builtin_load_curve"] == "false"
    assert float(iv["prosthesis_thickness"]) == dict(easy=0.0, difficult=0.015)[case]
    pairs = []
    for c in root.iterfind("o:Connections/o:VariableConnection", ns):
        (a, b) = [(v.get("simulator"), v.get("name")) for v in c.iterfind("o:Variable", ns)]
        assert variables[a[0]][a[1]].causality == "output"
        assert variables[b[0]][b[1]].causality == "input"
        pairs.append((a, b))
    assert set(pairs) == {(("tongue", "view"), ("hand", "view")), (("hand", "blade_force"), ("tongue", "blade_force"))}


# ---------------------------------------------------------------------------
# The engines against the reference masters


@pytest.fixture(scope="module")
def references(tongue, controller):
    return {
        s: ce.run_reference("easy", H, T_END, s, controller) for s in ("jacobi", "gauss-seidel")
    }


def _check_jacobi(result, references):
    n = ce.n_steps(H, T_END)
    assert len(result["time"]) == n
    assert result["time"][-1] == pytest.approx(T_END)
    # The hand pushes: the force rises (at most 10 N/s, the rate limit), the
    # view improves (the operating point of scripts/couple.py: 29 N and
    # -1.77 -> +0.6 cm at 5 s).
    assert result["blade_force"][-1] > 20.0
    assert result["view"][-1] > result["view"][0] + 0.01
    dv, dF = ce.compare(result, references["jacobi"])
    assert dv <= TOL_VIEW and dF <= TOL_FORCE, (dv, dF)
    # ... and it is not Gauss-Seidel: the difference to the Gauss-Seidel
    # master is far beyond the tolerance (measured 1.2e-4 m, 0.36 N at h = 0.1).
    dv_gs, dF_gs = ce.compare(result, references["gauss-seidel"])
    assert dv_gs > 1000 * TOL_VIEW and dF_gs > 1000 * TOL_FORCE, (dv_gs, dF_gs)


def test_ecos_runs_the_easy_case_jacobi(ssp, references):
    _check_jacobi(ce.run_ecos("easy", H, T_END, ssp=ssp), references)


def test_libcosim_runs_the_easy_case_jacobi(controller, references):
    _check_jacobi(ce.run_libcosim("easy", H, T_END, controller=controller), references)


def test_ecos_difficult_case_uses_its_parameter_set(ssp, controller, references):
    """The `difficult` set reaches the tongue: the view is the difficult
    case's (shorter than the easy one by > 1 cm at every point) and matches
    the Jacobi reference of the difficult case."""
    t_end = 2.0
    r = ce.run_ecos("difficult", H, t_end, ssp=ssp)
    ref = ce.run_reference("difficult", H, t_end, "jacobi", controller)
    dv, dF = ce.compare(r, ref)
    assert dv <= TOL_VIEW and dF <= TOL_FORCE, (dv, dF)
    easy = references["jacobi"]["view"][: len(r["view"])]
    assert np.all(easy - r["view"] > 0.01)


def test_jacobi_minus_gauss_seidel_is_first_order_in_h(tongue, controller, references):
    """What the engines (Jacobi) differ from the lead's Gauss-Seidel master by
    shrinks like h: halving h roughly halves max |Δview| and max |ΔF|.

    Measured from h = H/2: at the operating point of scripts/couple.py the
    largest difference sits near 5 s, where the force leaves its rate limit
    at a time that depends on the scheme, and at h = H = 0.1 s that switch is
    not yet resolved (max |Δview| 3.1e-5, 9.1e-5, 3.4e-5, 1.5e-5 m at
    h = 0.1, 0.05, 0.025, 0.0125 s; max |ΔF| 0.377, 0.148, 0.056, 0.024 N)."""
    diffs = []
    for h in (H / 2, H / 4, H / 8):
        j = ce.run_reference("easy", h, T_END, "jacobi", controller)
        g = ce.run_reference("easy", h, T_END, "gauss-seidel", controller)
        diffs.append(ce.compare(j, g))
    # it shrinks at every halving, and the finest halving is first order
    # (ratios 2.65 then 2.29 here: approaching 2 from above)
    for (v0, f0), (v1, f1) in zip(diffs, diffs[1:]):
        assert v1 < v0 and f1 < f0, diffs
    (v0, f0), (v1, f1) = diffs[-2:]
    assert 1.6 < v0 / v1 < 2.5, diffs
    assert 1.6 < f0 / f1 < 2.5, diffs


# ---------------------------------------------------------------------------
# `material` in libcosim


def _with_integer_material(src: Path, dst: Path) -> Path:
    """A copy of the tongue FMU whose modelDescription declares `material` an
    Integer (1..4) instead of the Enumeration `Material`; nothing else
    changes (an FMI 2.0 Enumeration is set through fmi2SetInteger anyway)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "modelDescription.xml":
                text = data.decode()
                text, n = re.subn(
                    r'(<ScalarVariable name="material"[^>]*>\s*)<Enumeration declaredType="Material" start="(\d)"/>',
                    r'\1<Integer min="1" max="4" start="\2"/>',
                    text,
                )
                assert n == 1
                data = text.encode()
            zout.writestr(info, data)
    return dst


def _libcosim_material_run(tongue_fmu, controller, tmp_path, material):
    osp = ce.write_osp(
        tmp_path / f"m{material}", "easy", H, tongue_fmu, controller, {"material": int(material)}
    )
    return ce.run_libcosim("easy", H, 2.0, osp=osp)


def test_libcosim_sets_material(tongue, tongue_vars, controller, tmp_path):
    """libcosim sets Integer parameters only ("Enumeration variable type not
    supported"). If the FMU declares `material` an Integer, libcosim runs
    material 4 (St Venant-Kirchhoff) and matches the fmpy reference with the
    same material, which differs from the default Mooney-Rivlin. While it is
    still an Enumeration, libcosim refuses exactly that variable, and the same
    FMU with only the declaration changed to Integer runs and matches: the
    refusal is the only problem."""
    declared = tongue_vars["material"].type
    assert declared in ("Integer", "Enumeration")
    if declared == "Enumeration":
        with pytest.raises(RuntimeError, match=r"No such variable: tongue:material"):
            _libcosim_material_run(tongue, controller, tmp_path, 4)
        fmu = _with_integer_material(tongue, tmp_path / "Laryngoscopy.fmu")
    else:
        fmu = tongue
    r4 = _libcosim_material_run(fmu, controller, tmp_path, 4)
    r2 = _libcosim_material_run(fmu, controller, tmp_path, 2)
    ref4 = ce.run_reference("easy", H, 2.0, "jacobi", controller, {"material": 4})
    dv, dF = ce.compare(r4, ref4)
    assert dv <= TOL_VIEW and dF <= TOL_FORCE, (dv, dF)
    # material 4 is another tongue: the views differ (measured 1.2e-4 m by
    # 2 s, against 1e-12 for a run repeated).
    assert np.max(np.abs(r4["view"] - r2["view"])) > 1e-5


def test_committed_osp_structure_runs(tongue):
    """scripts/osp/easy/OspSystemStructure.xml as committed (the Rust
    controller, its BaseStepSize) runs in libcosim and matches the Jacobi
    reference."""
    if not RUST_CONTROLLER.exists():
        pytest.skip(f"{RUST_CONTROLLER} not built (the committed OSP files name it)")
    osp = ROOT / "scripts" / "osp" / "easy" / "OspSystemStructure.xml"
    h = float(ET.parse(osp).getroot().find("{*}BaseStepSize").text)
    r = ce.run_libcosim("easy", h, 1.0, osp=osp)
    ref = ce.run_reference("easy", h, 1.0, "jacobi", RUST_CONTROLLER)
    dv, dF = ce.compare(r, ref)
    assert dv <= TOL_VIEW and dF <= TOL_FORCE, (dv, dF)
