#!/usr/bin/env python3
"""The paper's easy and difficult laryngoscopy through the FMU (fmpy, Co-Simulation).

Runs fmu/Laryngoscopy.fmu with its built-in 17-s load curve (Fig. 19
configuration: Mooney-Rivlin, 3e6 dyn/cm^2 = 3e5 Pa; easy case at 35 N, the
1.5 cm prosthesis at 35 and 52 N), prints the view of the cords at the 11-s
peak and writes out/fmu_views.png and out/fmu_<case>.csv.

Usage: scripts/run_fmu.py FMU OUTDIR
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from fmpy import simulate_fmu  # noqa: E402

CASES = [
    ("easy_35N", "easy, 35 N", 0.0, 35.0),
    ("difficult_35N", "difficult (1.5 cm prosthesis), 35 N", 0.015, 35.0),
    ("difficult_52N", "difficult (1.5 cm prosthesis), 52 N", 0.015, 52.0),
]


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    fmu, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4))
    print(f"{'case':<40} {'view at 11 s (cm)':>18} {'contact force (N)':>16}")
    for name, label, prosthesis, peak in CASES:
        r = simulate_fmu(
            fmu,
            fmi_type="CoSimulation",
            start_time=0.0,
            stop_time=17.0,
            output_interval=0.5,
            start_values={
                "use_builtin_load_curve": True,
                "peak_force": peak,
                "material": 2,
                "stiffness": 3.0e5,
                "prosthesis_thickness": prosthesis,
            },
            output=["view", "contact_force", "blade_angle", "converged"],
        )
        if not all(r["converged"]):
            print(f"{label}: a step did not converge", file=sys.stderr)
            return 1
        at11 = [row for row in r if abs(row["time"] - 11.0) < 1e-9][0]
        print(f"{label:<40} {at11['view'] * 100:>18.3f} {at11['contact_force']:>16.1f}")
        with open(os.path.join(out, f"fmu_{name}.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time_s", "contact_force_n", "view_cm", "blade_angle_deg"])
            for row in r:
                w.writerow([row["time"], row["contact_force"], row["view"] * 100, row["blade_angle"] * 57.29577951308232])
        ax.plot(r["time"], r["view"] * 100, label=label)
    ax.axhline(0.0, color="grey", lw=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("view of the cords (cm)")
    ax.set_title("Laryngoscopy FMU (fmpy, Co-Simulation): Mooney-Rivlin, 3e6 dyn/cm²")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fmu_views.png"), dpi=120)
    print(f"wrote {os.path.join(out, 'fmu_views.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
