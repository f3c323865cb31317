"""The gpso command, run as a user runs it (a subprocess of the installed console script)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest

from tests.support.scenarios import REPO
from tests.support.server import GPSO


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([GPSO, *args], capture_output=True, text=True, timeout=600)


@pytest.fixture
def small_triangle(tmp_path: Path) -> Path:
    data = json.loads((REPO / "scenarios/triangle.json").read_text())
    data["pso"] = {
        "outer": {"particles": 20, "iterations": 20},
        "inner": {"particles": 20, "iterations": 20},
    }
    path = tmp_path / "triangle-small.json"
    path.write_text(json.dumps(data))
    return path


def _without_wall_time(path: Path) -> dict[str, Any]:
    plan: dict[str, Any] = json.loads(path.read_text())
    plan["metrics"].pop("wall_s")
    return plan


def test_plan_writes_a_feasible_plan_and_its_picture(small_triangle: Path, tmp_path: Path) -> None:
    out, png = tmp_path / "p.json", tmp_path / "p.png"
    r = run("plan", str(small_triangle), "--seed", "3", "--out", str(out), "--plot", str(png))
    assert r.returncode == 0, r.stderr
    plan = json.loads(out.read_text())
    assert plan["feasible"] is True
    assert plan["seed"] == 3
    assert {u["id"] for u in plan["uavs"]} == {"leader", "f1", "f2"}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 50_000
    assert "total" in r.stdout and "ε-Nash gap" in r.stdout
    assert "outer iterations" in r.stderr  # the progress bar


def test_same_seed_same_plan_json(small_triangle: Path, tmp_path: Path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for path in (a, b):
        assert run("plan", str(small_triangle), "--out", str(path)).returncode == 0
    assert _without_wall_time(a) == _without_wall_time(b)


def test_baseline_from_the_same_cli(small_triangle: Path, tmp_path: Path) -> None:
    out = tmp_path / "rigid.json"
    r = run("plan", str(small_triangle), "--algorithm", "rigid", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["algorithm"] == "rigid"


def test_the_papers_safety_model_is_one_option_away(small_triangle: Path, tmp_path: Path) -> None:
    out = tmp_path / "paper.json"
    r = run("plan", str(small_triangle), "--safety-mode", "paper", "--out", str(out))
    assert r.returncode == 0, r.stderr
    p = json.loads(out.read_text())
    assert p["scenario"]["safety"]["mode"] == "paper" and p["certificate"]["mode"] == "paper"


def test_invalid_scenario_names_the_field(tmp_path: Path) -> None:
    data = json.loads((REPO / "scenarios/triangle.json").read_text())
    data["uavs"][1]["leader"] = "ghost"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    r = run("plan", str(path))
    assert r.returncode == 2
    assert "uavs[1].leader: f1: leader: there is no UAV 'ghost' to follow" in r.stderr
    assert "Traceback" not in r.stderr


def test_unknown_scenario_lists_the_bundled_ones() -> None:
    r = run("plan", "nope")
    assert r.returncode == 2
    assert "unknown scenario 'nope'" in r.stderr and "triangle" in r.stderr


def test_schema_prints_the_scenario_json_schema() -> None:
    r = run("schema")
    assert r.returncode == 0
    schema = json.loads(r.stdout)
    assert schema["title"] == "Scenario"
    assert "uavs" in schema["properties"]


def test_trials_run_in_parallel_and_the_picture_has_their_histograms(
    small_triangle: Path, tmp_path: Path
) -> None:
    out, png = tmp_path / "t.json", tmp_path / "t.png"
    r = run("plan", str(small_triangle), "--trials", "3", "--out", str(out), "--plot", str(png))
    assert r.returncode == 0, r.stderr
    plan = json.loads(out.read_text())
    assert [t["seed"] for t in plan["trials"]] == [0, 1, 2]
    assert "trials: " in r.stdout and "feasible" in r.stdout
    assert png.stat().st_size > 50_000
