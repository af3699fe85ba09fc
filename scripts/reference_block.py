#!/usr/bin/env python3
"""The "tongue block" solved by an independent solver, FElupe (PyPI).

The same problem as `larynx block` (src/block.rs), term for term:

* block 6.5 x 6.0 x 6.0 cm (x, y, z) of 7 x 8 x 5 trilinear hexahedra
  (times --refine), 2 x 2 x 2 Gauss points;
* Q1/P0 mean dilatation: FElupe's three-field Hu-Washizu form
  (``NearlyIncompressible`` on ``FieldsMixed(n=3)``: displacement Q1,
  pressure p and volume ratio J-bar constant per cell), whose stationarity
  gives J-bar = mean of J over the cell and p = U'(J-bar), i.e. the engine's
  element energy  int psi_iso dV + V U(theta);
* uncoupled Mooney-Rivlin psi_iso = C10 (I1bar - 3) + C01 (I2bar - 3),
  C10 + C01 = mu/2, mu = E / (2 (1 + nu)), C01 = R C10,
  U(J) = kappa/2 (J - 1)^2, kappa = E / (3 (1 - 2 nu));
* bottom face z = 0 fixed in x, y, z;
* uniform pressure on the top face z = 6 cm ramped linearly to 10 kPa in 10
  equal steps, follower (FElupe's SolidBodyPressure, per deformed area) or
  dead (a fixed nodal load from the reference area, --load dead);
* output: u_z at the centre of the top face, interpolated bilinearly on the
  top face (the engine's `uz_top_centre`).

Prints one JSON object: {"uz_top_centre_m", "solve_s" (Newton loop only,
imports and mesh set-up excluded), "setup_s", "import_s", "iterations", ...}.
"""

import argparse
import json
import sys
import time

T_IMPORT = time.perf_counter()
import numpy as np  # noqa: E402
import felupe as fem  # noqa: E402

T_IMPORT = time.perf_counter() - T_IMPORT


def parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--c01-ratio", type=float, default=0.0, help="C01/C10 (0 = neo-Hookean)")
    p.add_argument("--load", choices=["follower", "dead"], default="follower")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--refine", type=int, default=1)
    p.add_argument("--youngs-modulus", type=float, default=4.5e5)
    p.add_argument("--poisson-ratio", type=float, default=0.49)
    p.add_argument("--pressure", type=float, default=1e4)
    p.add_argument("--repeats", type=int, default=1, help="solves timed (median reported)")
    p.add_argument("--tol", type=float, default=1e-10, help="FElupe Newton tolerance")
    return p.parse_args()


def material(a):
    mu = a.youngs_modulus / (2.0 * (1.0 + a.poisson_ratio))
    kappa = a.youngs_modulus / (3.0 * (1.0 - 2.0 * a.poisson_ratio))
    c10 = 0.5 * mu / (1.0 + a.c01_ratio)
    c01 = a.c01_ratio * c10
    if c01 == 0.0:
        iso = fem.NeoHooke(mu=2.0 * c10)  # bulk=None: isochoric part only
    else:
        iso = fem.Hyperelastic(fem.mooney_rivlin, C10=c10, C01=c01)
    return fem.NearlyIncompressible(iso, bulk=kappa), c10, c01, kappa


def solve(a):
    """Builds and solves once; returns (uz, timings, iterations)."""
    t0 = time.perf_counter()
    L = (0.065, 0.060, 0.060)
    n = tuple(c * a.refine + 1 for c in (7, 8, 5))
    mesh = fem.Cube(a=(0.0, 0.0, 0.0), b=L, n=n)
    region = fem.RegionHexahedron(mesh)
    field = fem.FieldsMixed(region, n=3)
    umat, c10, c01, kappa = material(a)
    solid = fem.SolidBody(umat, field)
    z = mesh.points[:, 2]
    top = np.isclose(z, L[2])
    boundaries = {"bottom": fem.Boundary(field[0], fz=0.0)}
    items = [solid]
    if a.load == "follower":
        region_top = fem.RegionHexahedronBoundary(mesh, only_surface=True, mask=top)
        field_top = fem.FieldContainer([fem.Field(region_top, dim=3)])
        load = fem.SolidBodyPressure(field_top)
        items.append(load)
        ramp_item = load
        scale = a.pressure
    else:
        # Dead pressure: the consistent nodal forces of -p N dA on the
        # reference top face. The face is a uniform grid of hx x hy
        # rectangles, so each face gives p hx hy / 4 to each of its corners.
        hx, hy = L[0] / (n[0] - 1), L[1] / (n[1] - 1)
        x, y = mesh.points[:, 0], mesh.points[:, 1]
        ends_x = np.isclose(x, 0.0) | np.isclose(x, L[0])
        ends_y = np.isclose(y, 0.0) | np.isclose(y, L[1])
        share = np.where(ends_x, 0.5, 1.0) * np.where(ends_y, 0.5, 1.0)
        f_unit = np.zeros((mesh.npoints, 3))
        f_unit[top, 2] = -hx * hy * share[top]
        load = fem.PointLoad(field, points=np.arange(mesh.npoints), values=f_unit)
        items.append(load)
        ramp_item = load
        scale = f_unit * a.pressure
    table = [k / a.steps * scale for k in range(1, a.steps + 1)]
    t1 = time.perf_counter()
    iterations = []
    step = fem.Step(items=items, ramp={ramp_item: table}, boundaries=boundaries)
    job = fem.Job(
        steps=[step],
        plugins=[lambda context, state: iterations.append(context.substep.iterations)],
    )
    job.evaluate(tol=a.tol, verbose=0)
    t2 = time.perf_counter()
    # u_z at the top-face centre: bilinear interpolation on the top face.
    u = field[0].values
    xc, yc = 0.5 * L[0], 0.5 * L[1]
    nx, ny = n[0] - 1, n[1] - 1
    hx, hy = L[0] / nx, L[1] / ny
    ix = min(int(np.floor(xc / hx)), nx - 1)
    iy = min(int(np.floor(yc / hy)), ny - 1)
    s = xc / hx - ix
    r = yc / hy - iy

    def node(i, j):
        p = np.array([i * hx, j * hy, L[2]])
        k = np.argmin(np.linalg.norm(mesh.points - p, axis=1))
        assert np.linalg.norm(mesh.points[k] - p) < 1e-9
        return k

    uz = (
        (1 - s) * (1 - r) * u[node(ix, iy), 2]
        + s * (1 - r) * u[node(ix + 1, iy), 2]
        + (1 - s) * r * u[node(ix, iy + 1), 2]
        + s * r * u[node(ix + 1, iy + 1), 2]
    )
    info = {
        "c10_pa": c10,
        "c01_pa": c01,
        "bulk_modulus_pa": kappa,
        "elements": int(mesh.ncells),
        "unknowns_u": int(3 * mesh.npoints),
    }
    return uz, (t1 - t0, t2 - t1), iterations, info


def main():
    a = parse()
    if a.refine < 1 or a.steps < 1 or a.repeats < 1:
        print("reference_block.py: --refine, --steps and --repeats must be >= 1", file=sys.stderr)
        return 2
    runs = [solve(a) for _ in range(a.repeats)]
    uz, _, iterations, info = runs[-1]
    setup = float(np.median([r[1][0] for r in runs]))
    solve_s = float(np.median([r[1][1] for r in runs]))
    out = {
        "solver": f"FElupe {fem.__version__}",
        "uz_top_centre_m": float(uz),
        "solve_s": solve_s,
        "setup_s": setup,
        "import_s": T_IMPORT,
        "iterations": int(sum(iterations)),
        "repeats": a.repeats,
        "load": a.load,
        "c01_ratio": a.c01_ratio,
        **info,
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
