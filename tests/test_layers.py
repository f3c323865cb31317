"""The import contract of docs/architecture.md (pyproject ``[tool.importlinter]``): the package as
it is keeps it, and an upward import or a cycle breaks it, naming the importing line."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from tests.support.scenarios import REPO

LINT = Path(sys.executable).with_name("lint-imports")


def _lint(backend: Path) -> subprocess.CompletedProcess[str]:
    """``lint-imports`` with the project's contracts over the package under ``backend``."""
    return subprocess.run(
        [str(LINT), "--config", str(REPO / "pyproject.toml"), "--no-cache"],
        cwd=backend,
        env={"PYTHONPATH": str(backend), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )


def _copy(tmp_path: Path) -> Path:
    backend = tmp_path / "backend"
    shutil.copytree(
        REPO / "backend" / "gpso",
        backend / "gpso",
        ignore=shutil.ignore_patterns("__pycache__", "*.tif", "*.json"),
    )
    return backend


def test_the_package_keeps_its_layers_and_has_no_cycles() -> None:
    result = _lint(REPO / "backend")
    assert result.returncode == 0, result.stdout
    assert "2 kept, 0 broken" in result.stdout


def test_an_upward_import_breaks_the_layers_and_names_the_line(tmp_path: Path) -> None:
    backend = _copy(tmp_path)
    types = backend / "gpso" / "core" / "types.py"
    lines = types.read_text().splitlines()
    types.write_text("\n".join([*lines, "from gpso.vehicle.link import Vehicle"]) + "\n")
    result = _lint(backend)
    assert result.returncode != 0
    assert "gpso.core is not allowed to import gpso.vehicle" in result.stdout
    assert f"gpso.core.types -> gpso.vehicle.link (l.{len(lines) + 1})" in result.stdout


def test_siblings_that_import_each_other_break_the_layers(tmp_path: Path) -> None:
    """The planner and the vehicle layer are independent: neither may import the other."""
    backend = _copy(tmp_path)
    layout = backend / "gpso" / "vehicle" / "layout.py"
    layout.write_text(layout.read_text() + "from gpso.planner.presets import PRESETS\n")
    result = _lint(backend)
    assert result.returncode != 0
    assert "gpso.vehicle is not allowed to import gpso.planner" in result.stdout


def test_a_cycle_inside_a_package_breaks_the_acyclic_contract(tmp_path: Path) -> None:
    """terrain.dem is below terrain.grid; an import back up makes a cycle between siblings."""
    backend = _copy(tmp_path)
    dem = backend / "gpso" / "terrain" / "dem.py"
    dem.write_text(dem.read_text() + "from gpso.terrain.grid import HeightGrid\n")
    result = _lint(backend)
    assert result.returncode != 0
    assert "No cycles between the modules of any package BROKEN" in result.stdout
