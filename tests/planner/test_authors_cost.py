"""The ``authors`` cost model against the authors' own ``MyCost.m`` and search space
(``SphericalToCart.m``), run under GNU Octave.

The reference is their public SPSO code in ../shared/reference/spso-matlab/ (run, never copied):
for random paths on their problem (spso-christmas: the Christmas Island DEM in pixel units, six
threats), the project's cost must equal theirs to 1e-9 relative, ∞ where theirs is ∞. `.ci/run`
installs Octave (Debian `octave`); the test skips, saying why, only where Octave, the reference
code or the DEM is absent.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gpso.bench.octave import run_authors_spso
from gpso.core.settings import Folders
from gpso.planner import plan
from gpso.planner.kernels.costs import cost_terms, uav_cost
from gpso.planner.kernels.geometry import decode
from gpso.planner.problem import build_problem
from gpso.scenario import Scenario
from gpso.terrain import load_height_grid
from gpso.terrain.validation import load_scenario
from tests.support.scenarios import needs_dem, small_budget

REFERENCE = Folders().authors_spso_dir
PATHS = 120

pytestmark = [
    needs_dem,
    pytest.mark.skipif(shutil.which("octave") is None, reason="GNU Octave is not installed"),
    pytest.mark.skipif(
        not (REFERENCE / "MyCost.m").is_file(), reason=f"the authors' code is absent ({REFERENCE})"
    ),
]

# Our own driver: builds their model struct from our files and prints MyCost of each path.
DRIVER = """
addpath('{reference}');
f = fopen('{heights}', 'r'); H = fread(f, [{rows} {cols}], 'double'); fclose(f);
model.H = H; model.n = {n}; model.zmin = {zmin}; model.zmax = {zmax};
model.start = [{start}]'; model.end = [{target}]';
model.threats = [{threats}];
P = dlmread('{paths}');
for i = 1:size(P, 1)
  sol.x = P(i, 1:{n}); sol.y = P(i, {n}+1:2*{n}); sol.z = P(i, 2*{n}+1:3*{n});
  printf('%.17g\\n', MyCost(sol, model));
end
"""


def _octave(folder: Path, name: str, script: str) -> str:
    """What the Octave script ``script``, written to ``folder / name``, prints."""
    (folder / name).write_text(script)
    return subprocess.run(
        ["octave", "--no-gui", "--no-window-system", "--quiet", "--norc", name],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    ).stdout


def random_paths(rng: np.random.Generator, sc: Scenario, around: np.ndarray) -> np.ndarray:
    """(PATHS, 3K) rows x..., y..., z...: uniform ones (most cross a threat: ∞), and ones near
    a path the planner found (``around`` (K, 3), mostly finite), some with repeated points
    (zero-length projections) or a point below the ground (their J3's ∞)."""
    w, band = sc.window, sc.altitude
    n = around.shape[0]
    rows = []
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    for i in range(PATHS):
        if i % 5 == 0:
            x = rng.uniform(w.x_min_m, w.x_max_m, size=(n,))
            y = rng.uniform(w.y_min_m, w.y_max_m, size=(n,))
            z = rng.uniform(band.h_min_m, band.h_max_m, size=(n,))
        else:
            x = around[:, 0] + rng.normal(0, 4, n)
            y = around[:, 1] + rng.normal(0, 4, n)
            z = np.clip(around[:, 2] + rng.normal(0, 20, n), band.h_min_m, band.h_max_m)
            if i % 5 == 2:
                x[3:6], y[3:6] = x[3], y[3]  # a repeated point: zero-length projections
            if i % 5 == 3 and i % 10 == 8:
                z[rng.integers(n)] = -1.0
        x, y = np.clip(x, w.x_min_m, w.x_max_m), np.clip(y, w.y_min_m, w.y_max_m)
        rows.append(np.concatenate([x, y, z]))
    return np.array(rows)


def test_the_authors_cost_equals_mycost_under_octave(tmp_path: Path) -> None:
    sc, base = load_scenario("spso-christmas")
    grid = load_height_grid(sc, base)
    assert (grid.x0, grid.y0, grid.dx, grid.dy) == (1.0, 1.0, 1.0, 1.0)  # their whole map
    prob = build_problem(sc, grid)
    n = sc.waypoints
    found = plan(small_budget(sc, 100, 60), "spso", seed=1, base_dir=base)
    assert found.feasible  # a finite path of their cost to perturb
    paths = random_paths(np.random.default_rng(5), sc, np.array(found.uavs[0].waypoints[1:-1]))
    (tmp_path / "H.bin").write_bytes(np.asfortranarray(grid.heights).tobytes(order="F"))
    np.savetxt(tmp_path / "paths.csv", paths, delimiter=",", fmt="%.17g")

    def fmt(v: tuple[float, ...]) -> str:
        return " ".join(f"{c:.17g}" for c in v)

    script = DRIVER.format(
        reference=REFERENCE,
        heights=tmp_path / "H.bin",
        rows=grid.heights.shape[0],
        cols=grid.heights.shape[1],
        n=n,
        zmin=sc.altitude.h_min_m,
        zmax=sc.altitude.h_max_m,
        start=fmt(sc.uavs[0].start),
        target=fmt(sc.uavs[0].target),
        paths=tmp_path / "paths.csv",
        threats="; ".join(f"{o.x:.17g} {o.y:.17g} 150 {o.radius_m:.17g}" for o in sc.obstacles),
    )
    theirs = np.array([float(v) for v in _octave(tmp_path, "driver.m", script).split()])
    assert theirs.shape == (PATHS,)
    ours = np.empty(PATHS)
    pts = np.zeros((1, n + 2, 3))
    gnd = np.zeros((1, n + 2))
    pts[0, 0], pts[0, -1] = sc.uavs[0].start, sc.uavs[0].target
    terms = np.empty((PATHS, 5))
    for i, row in enumerate(paths):
        pts[0, 1:-1] = row.reshape(3, n).T
        ours[i] = uav_cost(prob.arrays, 0, pts, gnd)
        cost_terms(prob.arrays, 0, pts, gnd, terms[i])
    finite = np.isfinite(theirs)
    assert 30 <= finite.sum() < PATHS  # both kinds are exercised
    # ... and so are the danger band (J2 > 0) and the 45° thresholds (J4 > 0).
    assert (terms[finite, 2] > 0).sum() >= 5 and (terms[finite, 4] > 0).sum() >= 5
    np.testing.assert_array_equal(np.isfinite(ours), finite)
    np.testing.assert_allclose(ours[finite], theirs[finite], rtol=1e-9, atol=0)


# Our driver for their decoding: each row r..., psi..., phi... of their decision variables.
DECODE_DRIVER = """
addpath('{reference}');
model.n = {n}; model.start = [{start}]';
model.xmin = {xmin}; model.xmax = {xmax}; model.ymin = {ymin}; model.ymax = {ymax};
model.zmin = {zmin}; model.zmax = {zmax};
V = dlmread('{vectors}');
for i = 1:size(V, 1)
  sol.r = V(i, 1:{n}); sol.psi = V(i, {n}+1:2*{n}); sol.phi = V(i, 2*{n}+1:3*{n});
  p = SphericalToCart(sol, model);
  printf('%.17g ', [p.x p.y p.z]); printf('\\n');
end
"""


def test_their_search_space_is_ours_with_the_authors_cost(tmp_path: Path) -> None:
    """With ``cost_model: authors`` a UAV's decision space is their program's: their bounds of
    r, ψ and φ (SPSO_MAIN.m: φ within ±45° of atan2(Δy, Δx)), and a decision vector decodes to
    the waypoints their SphericalToCart.m gives the same variables, whose azimuth is read from
    north: ours is φ' = 90° − φ, read from east."""
    sc, base = load_scenario("spso-christmas")
    prob = build_problem(sc, load_height_grid(sc, base))
    n = sc.waypoints
    (sx, sy, sz), (tx, ty, _) = sc.uavs[0].start, sc.uavs[0].target
    phi0 = np.arctan2(ty - sy, tx - sx)
    lo, hi = prob.arrays.lo[0], prob.arrays.hi[0]
    np.testing.assert_allclose(lo[2::3], np.pi / 2 - (phi0 + np.pi / 4), rtol=1e-15)
    np.testing.assert_allclose(hi[2::3], np.pi / 2 - (phi0 - np.pi / 4), rtol=1e-15)
    rng = np.random.default_rng(3)
    theirs_vars = np.empty((40, 3 * n))  # r..., psi..., phi... within their bounds
    theirs_vars[:, :n] = rng.uniform(0, hi[0], (40, n))
    theirs_vars[:, n : 2 * n] = rng.uniform(-np.pi / 4, np.pi / 4, (40, n))
    theirs_vars[:, 2 * n :] = rng.uniform(phi0 - np.pi / 4, phi0 + np.pi / 4, (40, n))
    np.savetxt(tmp_path / "v.csv", theirs_vars, delimiter=",", fmt="%.17g")
    w, band = sc.window, sc.altitude
    script = DECODE_DRIVER.format(
        reference=REFERENCE,
        n=n,
        start=f"{sx:.17g} {sy:.17g} {sz:.17g}",
        xmin=w.x_min_m,
        xmax=w.x_max_m,
        ymin=w.y_min_m,
        ymax=w.y_max_m,
        zmin=band.h_min_m,
        zmax=band.h_max_m,
        vectors=tmp_path / "v.csv",
    )
    lines = _octave(tmp_path, "decode.m", script).splitlines()
    theirs = np.array([[float(v) for v in line.split()] for line in lines])
    assert theirs.shape == (40, 3 * n)
    pts = np.zeros((1, n + 2, 3))
    gnd = np.zeros((1, n + 2))
    clamped = 0
    for row, want in zip(theirs_vars, theirs, strict=True):
        x = np.empty(3 * n)
        x[0::3], x[1::3], x[2::3] = row[:n], row[n : 2 * n], np.pi / 2 - row[2 * n :]
        decode(prob.arrays, 0, x, pts, gnd)
        np.testing.assert_allclose(pts[0, 1:-1].T.ravel(), want, rtol=1e-12, atol=1e-9)
        clamped += int(
            np.any(want[2 * n :] == band.h_max_m) or np.any(want[2 * n :] == band.h_min_m)
        )
    assert clamped > 0  # their limits are exercised too


def test_their_spso_runs_seeded_at_a_budget_of_ours() -> None:
    """gpso.bench.octave: their SPSO_MAIN with Octave's generators seeded and only its budget
    rewritten repeats itself for one seed, differs for another, and evaluates nPop particles
    per iteration of the budget given (plus its initialisation)."""
    sc, base = load_scenario("spso-christmas")
    heights = load_height_grid(sc, base).heights
    one, again, other = (
        run_authors_spso(REFERENCE, heights, seed=seed, budget=(12, 3)) for seed in (1, 1, 2)
    )
    assert one.best_cost == again.best_cost and one.best_cost_per_iteration == (
        again.best_cost_per_iteration
    )
    assert other.best_cost_per_iteration != one.best_cost_per_iteration
    assert len(one.best_cost_per_iteration) == 3
    assert one.evaluations % 12 == 0 and one.evaluations >= 12 * 4
