"""The C master of the memory check (tests/c_master/c_master.c, issue 13)
without valgrind: built with gcc against the FMI 2.0 headers that fmpy
ships, run on the extracted shared objects of fmu/Laryngoscopy.fmu and
fmu/HandForceController.fmu. Every call returns what it should, restored
and deserialised states and a reset repeat the outputs bit for bit, and a
corrupted blob is refused. Under valgrind: `bash scripts/valgrind`."""

import os
import shutil
import subprocess
from pathlib import Path

import fmpy
import pytest
from fmpy import extract, read_model_description

ROOT = Path(__file__).resolve().parents[2]
HEADERS = Path(os.path.dirname(fmpy.__file__)) / "c-code"


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_the_c_master_runs_both_units_without_failures(tmp_path):
    assert (HEADERS / "fmi2Functions.h").is_file(), HEADERS
    exe = tmp_path / "c_master"
    guids = [
        f'-D{macro}="{read_model_description(str(ROOT / "fmu" / fmu)).guid}"'
        for macro, fmu in (("LARYNGOSCOPY_GUID", "Laryngoscopy.fmu"),
                           ("CONTROLLER_GUID", "HandForceController.fmu"))
    ]
    subprocess.run(
        ["gcc", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-std=c99", "-D_GNU_SOURCE", *guids,
         f"-I{HEADERS}", "-o", str(exe), str(ROOT / "tests" / "c_master" / "c_master.c"), "-ldl"],
        check=True,
    )
    lar = extract(str(ROOT / "fmu" / "Laryngoscopy.fmu"), unzipdir=str(tmp_path / "lar"))
    hfc = extract(str(ROOT / "fmu" / "HandForceController.fmu"), unzipdir=str(tmp_path / "hfc"))
    cycles, steps = 4, 2
    r = subprocess.run(
        [str(exe), f"{lar}/binaries/linux64/Laryngoscopy.so", Path(lar, "resources").as_uri(),
         f"{hfc}/binaries/linux64/HandForceController.so", str(cycles), str(steps)],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{cycles} cycles x 2 units, {steps} steps each, 0 failures, {2 * cycles} errors logged" in r.stdout
    # the errors logged are the refused corrupted blobs, one per cycle and unit
    refused = [l for l in r.stderr.splitlines() if "fmi2DeSerializeFMUstate" in l and "CRC-32" in l]
    assert len(refused) == 2 * cycles, r.stderr
