"""theta(F) and G(theta) from `larynx simulate` timeseries.csv (loading branch, t <= 11 s).

usage: python3 decompose.py RUN_DIR [RUN_DIR ...]
Prints, every 4 N, the blade angle theta (deg), the view v (cm), dtheta/dF
(deg/N) and dv/dtheta (cm/deg) by central differences over +-2 N.
"""
import csv
import math
import sys


def load(run):
    rows = list(csv.DictReader(open(f"{run}/timeseries.csv")))
    f, th, v = [], [], []
    for r in rows:
        if float(r["time_s"]) > 11.0 + 1e-9:
            break
        f.append(float(r["blade_force_n"]))
        th.append(math.degrees(float(r["blade_angle_rad"])))
        v.append(100.0 * float(r["view_m"]))
    return f, th, v


def interp(x, xs, ys):
    for i in range(1, len(xs)):
        if xs[i] >= x:
            w = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + w * (ys[i] - ys[i - 1])
    return ys[-1]


for run in sys.argv[1:]:
    f, th, v = load(run)
    print(f"## {run}\n\n| F (N) | theta (deg) | view (cm) | dtheta/dF (deg/N) | dv/dtheta (cm/deg) |\n|---|---|---|---|---|")
    fmax = f[-1]
    F = 4.0
    while F <= fmax + 1e-9:
        lo, hi = max(F - 2.0, 0.0), min(F + 2.0, fmax)
        t0, t1 = interp(lo, f, th), interp(hi, f, th)
        v0, v1 = interp(lo, f, v), interp(hi, f, v)
        dtdf = (t1 - t0) / (hi - lo)
        dvdt = (v1 - v0) / (t1 - t0) if abs(t1 - t0) > 1e-12 else float("nan")
        print(f"| {F:.0f} | {interp(F, f, th):.3f} | {interp(F, f, v):.3f} | {dtdf:.3f} | {dvdt:.3f} |")
        F += 4.0
    print()
