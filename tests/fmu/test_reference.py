"""The packaged FMU's default experiment, as a user runs it with fmpy
(`simulate_fmu(fmu)` with nothing set: the paper's easy case, 0 to 17 s in
1-s steps), against the pinned reference `tests/data/reference/
fmu_default_experiment.csv` (committed before the restructuring of issue 9;
`tests/reference_outputs.rs` pins the same numbers through the exported C
functions in process). Every output at every communication point, to
1e-12 relative."""

import csv
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "fmu" / "Laryngoscopy.fmu"
REFERENCE = ROOT / "tests" / "data" / "reference" / "fmu_default_experiment.csv"
REL_TOL = 1e-12


def reference():
    with open(REFERENCE, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows[0].keys(), rows


def test_default_experiment_equals_the_pinned_reference():
    assert FMU.is_file(), "run `bash scripts/build-fmu` first"
    names, rows = reference()
    outputs = [n for n in names if n != "time"]
    result = simulate_fmu(str(FMU), output=outputs)
    assert len(result) == len(rows), (len(result), len(rows))
    for k, row in enumerate(rows):
        assert float(result["time"][k]) == float(row["time"])
        for name in outputs:
            got = result[name][k]
            want = row[name]
            if want in ("true", "false"):
                assert bool(got) == (want == "true"), (k, name, got, want)
            else:
                want = float(want)
                scale = max(abs(float(got)), abs(want))
                assert got == want or abs(got - want) <= REL_TOL * scale, (
                    k,
                    name,
                    float(got),
                    want,
                )
    # the paper's easy case at the peak: the view README and scripts/run quote
    peak = list(result["time"]).index(11.0)
    assert np.isclose(result["view"][peak], 0.0139317, atol=5e-8)
