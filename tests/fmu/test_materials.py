"""fmpy tests of the St Venant-Kirchhoff material (material = 4, an Integer), the
modulus_basis parameter (Integer: 1 instantaneous, 2 long-term) and the
bounded view (view finite, view_limited_by_wall). Build the FMU first:
`bash scripts/build-fmu`."""

import ctypes
import subprocess
from ctypes import c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmu_common import recording_callbacks

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
LARYNX = ROOT / "target" / "release" / "larynx"


def cli(tmp_path, *args):
    out = tmp_path / "cli"
    subprocess.run(
        [str(LARYNX), "simulate", "--case", "easy", "--no-figures", "--out", str(out), *args],
        check=True,
        capture_output=True,
    )
    return np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)


def test_material_and_modulus_basis_are_integers():
    """Both are Integers with their range declared, so that an importer that
    sets no Enumeration (libcosim) can set them; no enumeration type is left."""
    md = read_model_description(str(FMU))
    v = {x.name: x for x in md.modelVariables}
    basis = v["modulus_basis"]
    assert basis.type == "Integer" and basis.causality == "parameter"
    assert (basis.start, basis.min, basis.max) == ("1", "1", "2")
    material = v["material"]
    assert material.type == "Integer" and material.causality == "parameter"
    assert (material.start, material.min, material.max) == ("2", "1", "4")
    assert "4 St Venant-Kirchhoff" in material.description
    assert not md.typeDefinitions
    wall = v["view_limited_by_wall"]
    assert wall.type == "Boolean" and wall.causality == "output"


def test_st_venant_kirchhoff_runs_and_equals_the_cli(tmp_path):
    """material = 4 through the FMU is `larynx simulate --material svk`
    (10 significant digits in the CSV: rtol 1e-8), every step converged,
    and it differs from the small-strain linear material 1."""
    r = simulate_fmu(str(FMU), start_values={"material": 4})
    assert np.all(r["converged"]) and np.all(np.isfinite(r["view"]))
    lib = cli(tmp_path, "--material", "svk")
    np.testing.assert_allclose(r["view"], lib["view_m"][: len(r)], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(r["blade_angle"], lib["blade_angle_rad"][: len(r)], rtol=1e-8, atol=1e-12)
    lin = simulate_fmu(str(FMU), start_values={"material": 1})
    assert abs(r["view"][11] - lin["view"][11]) > 1e-5


def test_long_term_basis_is_stiffer_at_first():
    """Viscoelastic, 3 s of the built-in curve: with modulus_basis = 2 the
    instantaneous moduli are stiffness / g_inf, so the blade turns less than
    with the default basis 1."""
    common = {"material": 3}
    a = simulate_fmu(str(FMU), stop_time=3.0, start_values=common)
    b = simulate_fmu(str(FMU), stop_time=3.0, start_values={**common, "modulus_basis": 2})
    assert np.all(a["converged"]) and np.all(b["converged"])
    assert b["blade_angle"][-1] < 0.95 * a["blade_angle"][-1]


def test_a_bad_modulus_basis_is_an_error_naming_it(tmp_path):
    """fmi2SetInteger(modulus_basis, 3) returns fmi2Error and logs a message
    naming modulus_basis and its range (2 is accepted: the test above)."""
    unzipdir = extract(str(FMU), unzipdir=str(tmp_path / "fmu"))
    md = read_model_description(unzipdir)
    vr = next(v.valueReference for v in md.modelVariables if v.name == "modulus_basis")
    messages = []
    cb, log = recording_callbacks(messages)
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="basis",
    )
    fmu.instantiate(callbacks=cb, loggingOn=False)
    f = fmu.dll.fmi2SetInteger
    f.argtypes = [c_void_p, ctypes.POINTER(c_uint), c_size_t, ctypes.POINTER(c_int)]

    def set_basis(value):
        return f(fmu.component, (c_uint * 1)(vr), 1, (c_int * 1)(value))

    assert set_basis(3) == 3  # fmi2Error
    errors = [m for s, _, m in messages if s >= 3]
    assert any("modulus_basis" in m and "[1, 2]" in m for m in errors), messages
    fmu.freeInstance()
    del log


def test_view_is_finite_and_the_wall_flag_is_an_output():
    """The default experiment: every output finite, the view below the wall
    bound (1.8 cm cords + 1 cm), view_limited_by_wall false (obstructed)."""
    r = simulate_fmu(str(FMU))
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name].astype(float))), name
    assert np.all(r["view"] < 0.028)
    assert not np.any(r["view_limited_by_wall"])
