"""The authors' SPSO (their ``SPSO_MAIN.m``, unmodified) run under GNU Octave, so that
``gpso bench --only d`` measures both programs on one problem, one machine, one run.

Their code lives outside the project (``../shared/reference/spso-matlab/``, its own licence) and
is run, never copied. Their script reads the DEM with ``imread`` and draws figures; here it runs
headless in a scratch folder where small functions of ours stand in for that I/O:

- ``imread``: returns the heights the project reads (rasterio, nodata and negative cells 0, as
  their ``H(H < 0) = 0``), so both programs plan on the same map;
- ``PlotModel`` (their ``CreateModel`` calls it once the model is built, just before the swarm
  is initialised): starts the clock;
- ``PlotSolution`` (called once the main loop ends): stops it and prints ``MyCost`` of their
  best path.

Their closing convergence figure needs a display, so errors after ``PlotSolution`` are ignored.
``unifrnd`` comes from Octave's statistics package (Debian ``octave-statistics``).

Seeds and budgets, so that both sides can be run over seeds at a budget small enough to repeat:
the driver seeds Octave's generators (``rand("state", seed)``, which their ``unifrnd`` and
``rand`` draw from; their ``clear`` clears variables, not the generators' state), and a budget
other than theirs (500 × 200) is run from a scratch copy of SPSO_MAIN.m in which only the two
assignments ``MaxIt=…;`` and ``nPop=…;`` are rewritten (refused if either is not there exactly
once); their other files are used from their folder as they are.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

__all__ = ["AuthorsRun", "octave_available", "run_authors_spso"]

_SHIMS = {
    "imread.m": """function H = imread(name)
  % The project's heights of the DEM, column-major doubles (gpso.bench.octave).
  f = fopen('heights.bin', 'r'); H = fread(f, [{rows} {cols}], 'double'); fclose(f);
end
""",
    "PlotModel.m": """function PlotModel(model)
  global gpso_clock; gpso_clock = tic;
end
""",
    "PlotSolution.m": """function PlotSolution(position, model, smooth)
  global gpso_clock;
  printf('GPSO-RESULT %.17g %.17g\\n', toc(gpso_clock), MyCost(position, model));
end
""",
    "driver.m": """pkg load statistics
addpath('{reference}');
rand('state', {seed}); randn('state', {seed});
try
  SPSO_MAIN
catch err
  % Only their final figure (no display here) is expected to fail.
end
""",
}


@dataclass(frozen=True)
class AuthorsRun:
    """One run of their SPSO_MAIN: time from the swarm's start to the end of its loop."""

    wall_s: float
    best_cost: float
    evaluations: int
    best_cost_per_iteration: list[float]


def octave_available() -> bool:
    return shutil.which("octave") is not None


def _with_budget(script: str, particles: int, iterations: int) -> str:
    """Their SPSO_MAIN.m with only ``MaxIt`` and ``nPop`` set to this budget."""
    for name, value in (("MaxIt", iterations), ("nPop", particles)):
        pattern = re.compile(rf"^{name}\s*=\s*\d+\s*;", re.MULTILINE)
        script, count = pattern.subn(f"{name}={value};", script)
        if count != 1:
            raise RuntimeError(f"SPSO_MAIN.m sets {name} {count} times: not the script expected")
    return script


def run_authors_spso(
    reference: Path,
    heights: npt.NDArray[np.float64],
    timeout_s: float = 7200,
    seed: int = 0,
    budget: tuple[int, int] | None = None,
) -> AuthorsRun:
    """Run ``reference``/SPSO_MAIN.m on ``heights`` (their map: rows = y, columns = x), with
    Octave's generators seeded by ``seed``, at ``budget`` (particles, iterations) or at their
    own."""
    if not (reference / "SPSO_MAIN.m").is_file():
        raise FileNotFoundError(f"the authors' SPSO_MAIN.m is not in {reference}")
    main = (reference / "SPSO_MAIN.m").read_text()
    with tempfile.TemporaryDirectory(prefix="gpso-authors-") as tmp:
        work = Path(tmp)
        (work / "heights.bin").write_bytes(np.asfortranarray(heights).tobytes(order="F"))
        for name, text in _SHIMS.items():
            (work / name).write_text(
                text.format(
                    rows=heights.shape[0], cols=heights.shape[1], reference=reference, seed=seed
                )
            )
        if budget is not None:  # found before their folder: Octave looks in the cwd first
            main = _with_budget(main, *budget)
            (work / "SPSO_MAIN.m").write_text(main)
        out = subprocess.run(
            ["octave", "--no-gui", "--no-window-system", "--quiet", "--norc", "driver.m"],
            cwd=work,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    found = re.search(r"GPSO-RESULT (\S+) (\S+)", out.stdout)
    if found is None:
        raise RuntimeError(f"SPSO_MAIN did not finish under Octave: {out.stderr[-2000:]}")
    history = [float(v) for v in re.findall(r"Iteration \d+: Best Cost = (\S+)", out.stdout)]
    # Their initialisation scores the whole swarm until one particle is finite, then the main
    # loop scores it once per iteration.
    n_pop = re.search(r"nPop\s*=\s*(\d+)", main)
    if n_pop is None:
        raise RuntimeError("SPSO_MAIN.m sets no nPop: not the authors' script as expected")
    population = int(n_pop[1])
    rounds = out.stdout.count("Initialising...")
    return AuthorsRun(
        wall_s=float(found.group(1)),
        best_cost=float(found.group(2)),
        evaluations=population * (rounds + len(history)),
        best_cost_per_iteration=history,
    )
