#!/usr/bin/env bash
# Throughput of the Dask sweep against the in-process study runner, side by
# side (docs/sweep.md, "Throughput"): REPS alternating repetitions of
#   larynx study --runs RUNS --threads 2
#   scripts/sweep.py --points <the same RUNS points> --workers 2
# printing runs/s of each and the medians. Checks that the views agree.
#
# usage: scripts/bench_sweep.sh [REPS=3] [RUNS=40]
#   PYTHON (default .venv/bin/python), LARYNX (default target/release/larynx)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
REPS="${1:-3}"
RUNS="${2:-40}"
PYTHON="${PYTHON:-$ROOT/.venv/bin/python}"
LARYNX="${LARYNX:-$ROOT/target/release/larynx}"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

"$LARYNX" study --runs "$RUNS" --threads 2 --out "$WORK/points_study.csv" >/dev/null
"$PYTHON" - "$WORK/points_study.csv" "$WORK/points.csv" <<'EOF'
import csv, sys
M = {"linear": (1, 11.0), "mooney-rivlin": (2, 11.0), "visco-1": (3, 1.0),
     "visco-11": (3, 11.0), "visco-111": (3, 111.0)}
with open(sys.argv[2], "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["material", "relaxation_time", "prosthesis_thickness", "stiffness", "peak_force"])
    for r in csv.DictReader(open(sys.argv[1])):
        m, tau = M[r["material"]]
        w.writerow([m, tau, 0.0 if r["case"] == "easy" else 0.015, r["stiffness_pa"], r["peak_force_n"]])
EOF

for i in $(seq 1 "$REPS"); do
  echo "== repetition $i, load $(cut -d' ' -f1 /proc/loadavg)"
  "$LARYNX" study --runs "$RUNS" --threads 2 --out "$WORK/st_$i.csv" 2>&1 | grep "runs, "
  "$PYTHON" "$ROOT/scripts/sweep.py" --points "$WORK/points.csv" --workers 2 \
      --out "$WORK/sw_$i.csv" --no-progress 2>&1 | grep "runs in"
done | tee "$WORK/log"

"$PYTHON" - "$WORK" "$REPS" "$RUNS" <<'EOF'
import csv, re, statistics, sys
work, reps, runs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
log = open(f"{work}/log").read()
study = [runs / float(x) for x in re.findall(r"wall time ([\d.]+) s on", log)]
sweep = [float(x) for x in re.findall(r"runs in [\d.]+ s \(([\d.]+) runs/s", log)]
startup = [runs / float(x) for x in re.findall(r"; ([\d.]+) s with the cluster", log)]
M = {"linear": (1, 11.0), "mooney-rivlin": (2, 11.0), "visco-1": (3, 1.0),
     "visco-11": (3, 11.0), "visco-111": (3, 111.0)}
worst = 0.0
for i in range(1, reps + 1):
    sw = {(int(r["material"]), float(r["relaxation_time"]), float(r["prosthesis_thickness"]),
           float(r["stiffness"]), float(r["peak_force"])): r for r in csv.DictReader(open(f"{work}/sw_{i}.csv"))}
    for s in csv.DictReader(open(f"{work}/st_{i}.csv")):
        m, tau = M[s["material"]]
        x = sw[(m, tau, 0.0 if s["case"] == "easy" else 0.015, float(s["stiffness_pa"]), float(s["peak_force_n"]))]
        worst = max(worst, abs(float(x["view"]) - float(s["view_m"])))
med = statistics.median
print(f"medians over {reps}: larynx study {med(study):.2f} runs/s; sweep {med(sweep):.2f} runs/s "
      f"(runs), {med(startup):.2f} runs/s (with the cluster's start-up); "
      f"paired ratio {med([b / a for a, b in zip(study, sweep)]):.2f}; largest view difference {worst:.3g} m")
EOF
