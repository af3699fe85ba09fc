"""Linearised minimax at hyoid-refit from its Jacobian (hyoid-refit/calibration.md).

Diagnostic only: the model is not linear over these moves (see README.md).
Grid over the four active fields (box coordinates s, steps of 0.01 within +-0.1;
the ligament from its bound 0 up by 0.1 of its range, or down to -300 N/m,
which is outside the plausible bounds and not anatomy).
"""
import itertools

r0 = [-0.217, 0.223, -0.223]  # residuals at hyoid-refit, cm
# d residual / d s (cm per whole range): genioglossus, lateral_to_x, lateral_from_z, ligament
cols = [[3.881, 2.817, 5.407], [-1.427, -1.222, -2.121], [0.728, 0.510, 0.934], [-4.913, -2.508, -4.598]]
for lo, hi, label in [(0.0, 0.1, "ligament >= 0 (the bounds)"),
                      (-0.3, 0.1, "ligament down to -300 N/m (outside the bounds, unphysical)")]:
    best = (9.0, None, None)
    for a, b, c, d in itertools.product(range(21), repeat=4):
        dd = [-0.1 + 0.01 * a, -0.1 + 0.01 * b, -0.1 + 0.01 * c, lo + (hi - lo) * d / 20]
        r = [r0[i] + sum(cols[k][i] * dd[k] for k in range(4)) for i in range(3)]
        m = max(abs(x) for x in r)
        if m < best[0]:
            best = (m, dd, r)
    m, dd, r = best
    print(f"{label}: max {m:.3f} cm at ds = {[round(x, 3) for x in dd]}, residuals {[round(x, 3) for x in r]}")
