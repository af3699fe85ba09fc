"""fmpy tests of the St Venant-Kirchhoff material (material = 4), the
modulus_basis parameter (Integer: 1 instantaneous, 2 long-term) and the
bounded view (view finite, view_limited_by_wall). Build the FMU first:
`bash scripts/build-fmu`."""

import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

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


def test_declared_as_an_integer_and_an_enumeration_item():
    md = read_model_description(str(FMU))
    v = {x.name: x for x in md.modelVariables}
    basis = v["modulus_basis"]
    assert basis.type == "Integer" and basis.causality == "parameter"
    assert (basis.start, basis.min, basis.max) == ("1", "1", "2")
    items = {i.name: int(i.value) for t in md.typeDefinitions for i in t.items}
    assert items["st_venant_kirchhoff"] == 4 and items["linear"] == 1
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


def test_long_term_basis_is_stiffer_at_first_and_a_bad_basis_is_refused():
    """Viscoelastic, 3 s of the built-in curve: with modulus_basis = 2 the
    instantaneous moduli are stiffness / g_inf, so the blade turns less than
    with the default basis 1; modulus_basis = 3 is refused (fmi2Error)."""
    common = {"material": 3}
    a = simulate_fmu(str(FMU), stop_time=3.0, start_values=common)
    b = simulate_fmu(str(FMU), stop_time=3.0, start_values={**common, "modulus_basis": 2})
    assert np.all(a["converged"]) and np.all(b["converged"])
    assert b["blade_angle"][-1] < 0.95 * a["blade_angle"][-1]
    with pytest.raises(Exception):
        simulate_fmu(str(FMU), stop_time=1.0, start_values={"modulus_basis": 3})


def test_view_is_finite_and_the_wall_flag_is_an_output():
    """The default experiment: every output finite, the view below the wall
    bound (1.8 cm cords + 1 cm), view_limited_by_wall false (obstructed)."""
    r = simulate_fmu(str(FMU))
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name].astype(float))), name
    assert np.all(r["view"] < 0.028)
    assert not np.any(r["view_limited_by_wall"])
