"""The tongue FMU coupled with the hand-force controller FMU by the fmpy
Gauss-Seidel master scripts/couple.py (issue 12). Build both FMUs first:
`bash scripts/build-fmu`.

The operating point is fixed in scripts/couple.py with its sources (the
calibrated patient, Mooney-Rivlin at 4e6 dyn/cm^2; target 1.6 cm, limit
52 N). The result users want:

* easy case: the controller reaches the target view below the force limit;
* difficult case: it saturates at the limit. Whether the view then stays at
  or below zero ("difficult laryngoscopy predicted") is what the model of
  the day cannot give (a strict xfail below says why); the relative outcome
  is asserted instead: the difficult case needs more force and saturates
  where the easy case does not.
"""

import csv
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import couple  # noqa: E402

pytestmark = pytest.mark.skipif(
    not (couple.TONGUE_FMU.is_file() and couple.CONTROLLER_FMU.is_file()),
    reason="build both FMUs first: bash scripts/build-fmu",
)

STEP = 0.1  # s, the master's communication step
STOP = 20.0  # s


@pytest.fixture(scope="module")
def runs():
    return {case: couple.couple(case, STEP, STOP) for case in couple.CASES}


def test_the_operating_point_is_the_declared_one():
    """The controller FMU's start values are the target and limit that
    couple.py documents (nothing is overridden in the coupled runs)."""
    u = couple.Unit(couple.CONTROLLER_FMU, "probe", Path(couple.tempfile.mkdtemp()))
    try:
        assert u.start("target_view") == couple.TARGET_VIEW_M
        assert u.start("force_limit") == couple.FORCE_LIMIT_N
    finally:
        u.free()
    assert couple.TONGUE_START["stiffness"] == 4.0e5
    assert couple.TONGUE_START["patient_file"] == "calibrated-v1"


def test_easy_case_reaches_the_target_view_below_the_force_limit(runs):
    easy = runs["easy"]
    s = couple.summary(easy)
    assert s["settle_time_s"] is not None and s["settle_time_s"] < 15.0, s
    assert abs(easy.view[-1] - couple.TARGET_VIEW_M) < 1e-4, s
    assert max(easy.blade_force) < couple.FORCE_LIMIT_N - 1.0, s
    # (the demand may touch the limit while the force is still rising at
    # its rate limit; the force never does, and the demand leaves it)
    assert not easy.at_force_limit[-1], s
    assert s["predicted"] == "target view reached"


def test_difficult_case_saturates_at_the_limit_and_needs_more_force(runs):
    easy, difficult = runs["easy"], runs["difficult"]
    assert difficult.at_force_limit[-1]
    assert difficult.blade_force[-1] == pytest.approx(couple.FORCE_LIMIT_N, abs=1e-9)
    assert difficult.view[-1] < couple.TARGET_VIEW_M - 0.005, "the target is out of reach"
    assert difficult.blade_force[-1] > easy.blade_force[-1] + 2.0
    assert max(difficult.view) < max(easy.view)


@pytest.mark.xfail(
    strict=True,
    reason="the model of the day: at 52 N the calibrated patient's difficult view is "
    "+0.66 cm (the paper: at or below 0). With the default prosthesis direction the "
    "prosthesis never touches the blade at 52 N, so the two cases differ only in the eye "
    "point (issue 10); no stiffness gives both outcomes (the calibrated Mooney-Rivlin "
    "easy 1.6 cm below 52 N needs <= 4.55e6 dyn/cm^2, the difficult view <= 0 at 52 N "
    ">= 4.99e6)",
)
def test_difficult_case_predicts_difficult_laryngoscopy(runs):
    difficult = runs["difficult"]
    assert difficult.at_force_limit[-1] and difficult.view[-1] <= 0.0


def test_a_rollback_inside_the_loop_gives_the_same_trajectory():
    """Every step taken twice, the second after fmi2SetFMUstate of both
    units to the step's start (couple.py raises if a re-taken step differs):
    the trajectory is the one without rollbacks, bit for bit."""
    plain = couple.couple("easy", 0.2, 6.0)
    rolled = couple.couple("easy", 0.2, 6.0, rollback=True)
    assert rolled.rollbacks == len(plain.time) - 1
    for c in couple.Trajectory.COLUMNS:
        assert getattr(rolled, c) == getattr(plain, c), c


def test_a_discarded_tongue_step_halves_the_step_and_goes_on():
    """A hand that pushes 180 N at once, past the calibrated tongue's
    collapse near 161 N, with no increment cutting inside the tongue
    (max_increment_halvings = 0): the first 1-s step has no equilibrium and
    is discarded; the master restores the tongue, halves the step (90 N in
    0.5 s, then 135 N at the same load rate) and reaches the stop time."""
    tr = couple.couple(
        "easy",
        1.0,
        1.0,
        tongue_start={"max_increment_halvings": 0},
        controller_start={"force_limit": 180.0, "initial_force": 180.0, "target_view": 0.05},
    )
    assert tr.discards >= 1
    assert tr.time[-1] == pytest.approx(1.0)
    assert tr.step[1:] == [0.5, 0.5]
    assert tr.tongue_load == pytest.approx([0.0, 90.0, 135.0])


def test_a_step_below_the_smallest_allowed_is_a_clear_error():
    with pytest.raises(couple.CouplingError, match="smallest allowed"):
        couple.couple(
            "easy",
            1.0,
            1.0,
            tongue_start={"max_increment_halvings": 0},
            controller_start={"force_limit": 180.0, "initial_force": 180.0, "target_view": 0.05},
            min_step=0.75,
        )
    with pytest.raises(couple.CouplingError, match="case"):
        couple.couple("no-such-case")


def test_the_command_writes_a_csv_per_case_and_the_figure(tmp_path):
    assert couple.main(["--stop", "2", "--step", "0.5", "--out", str(tmp_path)]) == 0
    for case in couple.CASES:
        rows = list(csv.DictReader(open(tmp_path / f"coupled_{case}.csv")))
        assert [float(r["time"]) for r in rows] == [0.0, 0.5, 1.0, 1.5, 2.0]
        assert set(couple.Trajectory.COLUMNS) <= set(rows[0])
    png = (tmp_path / "coupled.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_a_pythonfmu_controller_couples_the_same_way(tmp_path, runs):
    """The tongue is not tied to our own controller: the same law built by
    another toolchain (PythonFMU, scripts/pythonfmu_controller) in the same
    Gauss-Seidel loop gives the Rust controller's trajectory (the twin
    copies the Rust discretisation: 1-ms substeps, exact lag, rate limit)."""
    import importlib.util

    if importlib.util.find_spec("pythonfmu") is None:
        pytest.skip("pythonfmu is not installed (scripts/requirements.txt)")
    import build_ssp

    twin = build_ssp.build_pythonfmu_controller(tmp_path)
    py = couple.couple("easy", STEP, STOP, controller_fmu=twin)
    rust = runs["easy"]
    assert py.time == rust.time
    dv = max(abs(a - b) for a, b in zip(py.view, rust.view))
    df = max(abs(a - b) for a, b in zip(py.blade_force, rust.blade_force))
    assert dv <= 1e-12 and df <= 1e-9, (dv, df)
    assert couple.summary(py)["predicted"] == "target view reached"
