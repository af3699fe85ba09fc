"""Tests of scripts/sweep.py, the Dask parameter sweep of the FMU.

The sweep of the points that `larynx study --runs 8` reports (the paper's
grid) must reproduce the in-process runner row by row: both run the same
model on the same load (the FMU's built-in curve is peak_force *
paper_shape(t) at each communication point, the study's table of
paper_shape sampled 20 times a second read at its samples, the integer
seconds) with the same 1-s steps, so the views agree to rounding;
measured: bit for bit. The tolerance, 1e-12 m, leaves only last-bit
differences (the views are ~1e-2 m, an ulp ~3e-18 m).

Skipped only if the FMU or the CLI binary is missing (scripts/test builds
both before pytest)."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
LARYNX = ROOT / "target" / "release" / "larynx"
SWEEP = ROOT / "scripts" / "sweep.py"

# study material name -> (FMU `material` enumeration value, relaxation_time)
STUDY_MATERIALS = {
    "linear": (1, 11.0),
    "mooney-rivlin": (2, 11.0),
    "visco-1": (3, 1.0),
    "visco-11": (3, 11.0),
    "visco-111": (3, 111.0),
}
PROSTHESIS = {"easy": 0.0, "difficult": 0.015}
VIEW_TOL_M = 1e-12


@pytest.fixture(scope="module", autouse=True)
def built():
    if not FMU.is_file():
        pytest.skip(f"{FMU} missing: build it with scripts/build-fmu")
    if not LARYNX.is_file():
        pytest.skip(f"{LARYNX} missing: cargo build --release")


def sweep(*args, env=None, timeout=180):
    return subprocess.run(
        [sys.executable, str(SWEEP), "--no-progress", *map(str, args)],
        capture_output=True, text=True, timeout=timeout, env=env,
    )


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_matches_the_in_process_study_row_by_row(tmp_path):
    study_csv = tmp_path / "study.csv"
    r = subprocess.run(
        [str(LARYNX), "study", "--runs", "8", "--threads", "2", "--out", str(study_csv)],
        capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, r.stderr
    study = read_csv(study_csv)
    assert len(study) == 8 and all(s["error"] == "" for s in study)
    # the spread subset covers several materials and both cases
    assert len({s["material"] for s in study}) >= 3
    assert {s["case"] for s in study} == {"easy", "difficult"}

    points = tmp_path / "points.csv"
    with open(points, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["material", "relaxation_time", "prosthesis_thickness", "stiffness", "peak_force"])
        for s in study:
            m, tau = STUDY_MATERIALS[s["material"]]
            w.writerow([m, tau, PROSTHESIS[s["case"]], s["stiffness_pa"], s["peak_force_n"]])

    # each worker's temp dir is this test's, to count the FMU extractions
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env = dict(os.environ, TMPDIR=str(tmpdir))
    out = tmp_path / "sweep.csv"
    r = sweep("--points", points, "--workers", 2, "--out", out, env=env)
    assert r.returncode == 0, r.stderr
    rows = read_csv(out)
    assert len(rows) == 8
    assert len({x["run_key"] for x in rows}) == 8

    def key(material, tau, thickness, stiffness, force):
        return (int(material), float(tau), float(thickness), float(stiffness), float(force))

    by_point = {
        key(x["material"], x["relaxation_time"], x["prosthesis_thickness"], x["stiffness"], x["peak_force"]): x
        for x in rows
    }
    worst = 0.0
    for s in study:
        m, tau = STUDY_MATERIALS[s["material"]]
        x = by_point[key(m, tau, PROSTHESIS[s["case"]], s["stiffness_pa"], s["peak_force_n"])]
        assert x["error"] == "", x["error"]
        d = abs(float(x["view"]) - float(s["view_m"]))
        worst = max(worst, d)
        assert d <= VIEW_TOL_M, (s, x)
        assert x["view_beyond_cords"] == s["view_beyond_cords"]
        # the load at 11 s is the peak of the built-in curve
        assert float(x["blade_force"]) == pytest.approx(float(s["peak_force_n"]), rel=1e-15)
        assert float(x["wall_s"]) > 0 and x["worker"] != ""
    print(f"largest |view(sweep) - view(study)| = {worst:.3g} m")

    # the FMU was extracted once (one cache directory for both workers)
    caches = sorted(p.name for p in tmpdir.glob("larynx-sweep-fmu-*"))
    assert len(caches) == 1, caches


def test_resume_runs_only_the_missing_rows(tmp_path):
    out = tmp_path / "grid.csv"
    spec = ["--grid", "material=1,2", "--grid", "peak_force=20,35",
            "--grid", "stiffness=3e5", "--workers", 2, "--out", out]
    r = sweep(*spec, "--limit", 2)
    assert r.returncode == 0, r.stderr
    first = out.read_bytes()
    rows = read_csv(out)
    assert len(rows) == 2
    # an interruption in the middle of a write: a truncated last line
    with open(out, "ab") as f:
        f.write(b"deadbeef,1,20.0,3")

    r = sweep(*spec)
    assert r.returncode == 0, r.stderr
    assert "4 points, 2 already in" in r.stderr and "2 to run" in r.stderr
    assert "truncated" in r.stderr
    data = out.read_bytes()
    assert data.startswith(first), "the finished rows were rewritten"
    rows = read_csv(out)
    assert len(rows) == 4
    assert len({x["run_key"] for x in rows}) == 4
    assert {(x["material"], x["peak_force"]) for x in rows} == {
        ("1", "20.0"), ("1", "35.0"), ("2", "20.0"), ("2", "35.0")}
    assert all(x["error"] == "" and x["view"] != "" for x in rows)
    # the Mooney-Rivlin easy case at 35 N, stiffness 3e5 Pa: the README's 1.393 cm
    mr35 = next(x for x in rows if x["material"] == "2" and x["peak_force"] == "35.0")
    assert float(mr35["view"]) == pytest.approx(0.013932, abs=5e-6)

    # complete: a third run computes nothing and leaves the file as it is
    r = sweep(*spec)
    assert r.returncode == 0 and "0 to run" in r.stderr, r.stderr
    assert out.read_bytes() == data

    # another spec (more columns) on this file: refused, file untouched
    r = sweep(*spec, "--outputs", "contact_force")
    assert r.returncode == 2
    assert "columns differ" in r.stderr and "contact_force" in r.stderr
    assert out.read_bytes() == data


def test_a_failing_run_is_a_row_with_its_error(tmp_path):
    out = tmp_path / "fail.csv"
    r = sweep("--grid", "patient_file=/no/such/patient.json", "--grid", "peak_force=20",
              "--workers", 1, "--out", out)
    assert r.returncode == 0, r.stderr
    rows = read_csv(out)
    assert len(rows) == 1
    assert "patient_file" in rows[0]["error"] and "No such file" in rows[0]["error"]
    assert rows[0]["view"] == ""


@pytest.mark.parametrize(
    "args, words",
    [
        (["--grid", "stifness=1e5,2e5"], ["stifness", "unknown parameter"]),
        (["--grid", "stiffness=1e5,2e9"], ["stiffness", "2000000000.0", "[100, 1000000000]"]),
        (["--sample", "poisson_ratio=0.3:0.7", "--samples", "3"], ["poisson_ratio", "[0, 0.4999]"]),
        (["--grid", "material=1,5"], ["material", "5", "[1, 4]"]),
        (["--grid", "material=mooney_rivlin"], ["material", "mooney_rivlin", "not an integer"]),
        (["--grid", "mesh_refinement=0,1"], ["mesh_refinement", "[1, 6]"]),
        (["--grid", "view=1"], ["view", "not a parameter"]),
        (["--grid", "peak_force=20", "--at", "11.5"], ["--at", "communication point"]),
    ],
)
def test_bad_input_exits_2_naming_the_field(tmp_path, args, words):
    out = tmp_path / "keep.csv"
    out.write_text("precious,rows\n1,2\n")
    r = sweep(*args, "--out", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    for w in words:
        assert w in r.stderr, (w, r.stderr)
    assert out.read_text() == "precious,rows\n1,2\n"


def test_input_csv_drives_the_load(tmp_path):
    """fmu/Laryngoscopy_in.csv holds 35 N x f(t + 1 s): fed to blade_force
    with use_builtin_load_curve = false it reproduces the built-in curve's run,
    fmu/Laryngoscopy_ref.csv (the library's easy case at 35 N)."""
    inp = ROOT / "fmu" / "Laryngoscopy_in.csv"
    ref = ROOT / "fmu" / "Laryngoscopy_ref.csv"
    if not (inp.is_file() and ref.is_file()):
        pytest.skip("fmu/Laryngoscopy_in.csv or _ref.csv missing: scripts/build-fmu writes them")
    out = tmp_path / "input.csv"
    r = sweep("--input-csv", inp, "--grid", "material=2", "--outputs", "contact_force",
              "--workers", 1, "--out", out)
    assert r.returncode == 0, r.stderr
    (row,) = read_csv(out)
    assert row["error"] == "" and row["use_builtin_load_curve"] == "false"
    at11 = next(x for x in read_csv(ref) if float(x["time"]) == 11.0)
    assert abs(float(row["view"]) - float(at11["view"])) <= VIEW_TOL_M
    assert float(row["contact_force"]) == pytest.approx(float(at11["contact_force"]), rel=1e-12)
    assert float(row["blade_force"]) == pytest.approx(35.0, rel=1e-12)
    # peak_force scales the built-in curve only: refused with an input file
    r = sweep("--input-csv", inp, "--grid", "peak_force=20,35", "--out", tmp_path / "no.csv")
    assert r.returncode == 2 and "peak_force" in r.stderr


def load_sweep_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("sweep_under_test", SWEEP)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_random_sample_is_seeded_in_range_and_crossed_with_the_grid():
    from fmpy import read_model_description

    mod = load_sweep_module()
    md = read_model_description(str(FMU), validate=False)

    def points(*argv):
        keyed, header, _ = mod.build_spec(mod.parse_args(list(argv)), md)
        return keyed, header

    base = ["--sample", "stiffness=1e5:1e6:log", "--sample", "poisson_ratio=0.45:0.499", "--samples", "200"]
    a, header = points(*base, "--seed", "1")
    b, _ = points(*base, "--seed", "1")
    c, _ = points(*base, "--seed", "2")
    assert a == b and a != c
    assert header[:3] == ["run_key", "stiffness", "poisson_ratio"]
    s = [p["stiffness"] for _, p in a]
    nu = [p["poisson_ratio"] for _, p in a]
    assert all(1e5 <= x <= 1e6 for x in s) and all(0.45 <= x <= 0.499 for x in nu)
    # log-uniform: about half of the points below the geometric mean 3.16e5 Pa
    below = sum(x < 10 ** 5.5 for x in s)
    assert 70 <= below <= 130, below
    # crossed with a grid: 2 x 200 distinct points
    g, header = points("--grid", "material=1,2", *base, "--seed", "1")
    assert len(g) == 400 and len({k for k, _ in g}) == 400
    assert header[:4] == ["run_key", "material", "stiffness", "poisson_ratio"]


def test_killed_sweep_keeps_its_rows_and_resumes(tmp_path):
    """SIGTERM after some rows: exit 130, the rows written stay; the rerun
    computes only the others."""
    import signal
    import time

    out = tmp_path / "killed.csv"
    spec = ["--grid", "stiffness=2e5,5e5,8e5", "--grid", "peak_force=25,45", "--workers", 2, "--out", out]
    p = subprocess.Popen([sys.executable, str(SWEEP), "--no-progress", *map(str, spec)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if out.exists() and len(out.read_text().splitlines()) >= 3:  # header + 2 rows
            break
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    kept = read_csv(out)
    if p.returncode == 0:
        pytest.fail(f"the sweep finished before the kill ({len(kept)} rows); {err}")
    assert p.returncode == 130, err
    assert 2 <= len(kept) < 6
    r = sweep(*spec)
    assert r.returncode == 0, r.stderr
    assert f"6 points, {len(kept)} already in" in r.stderr
    rows = read_csv(out)
    assert len(rows) == 6 and len({x["run_key"] for x in rows}) == 6
    assert rows[: len(kept)] == kept
    assert all(x["error"] == "" for x in rows)
