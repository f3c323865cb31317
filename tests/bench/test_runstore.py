"""gpso.bench.runstore: a long benchmark's per-seed results survive a stop and never outlive the
planner that produced them."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from pydantic import create_model

from gpso.bench.runstore import RunStore, plan_fingerprint
from gpso.planner import equilibrium
from gpso.planner.presets import apply_preset
from gpso.scenario import Scenario
from gpso.terrain.validation import load_scenario


def test_a_stored_seed_is_read_back_by_the_next_run(tmp_path: Path) -> None:
    path = tmp_path / "data" / "gaps.json"
    first = RunStore(path, {"triangle": "a"})
    assert first.get("triangle", 0) is None
    first.put("triangle", 0, {"f1": 0.002, "f2": 0.01})
    again = RunStore(path, {"triangle": "a"})
    assert again.get("triangle", 0) == {"f1": 0.002, "f2": 0.01}
    assert again.get("triangle", 1) is None and again.get("diamond-s1", 0) is None
    assert not path.with_suffix(".tmp").exists()  # written whole, then moved into place


def test_results_of_another_planner_or_a_damaged_file_are_dropped(tmp_path: Path) -> None:
    path = tmp_path / "gaps.json"
    store = RunStore(path, {"triangle": "a", "diamond-s1": "b"})
    store.put("triangle", 0, {"f1": 0.0})
    store.put("diamond-s1", 0, {"f1": 0.1})
    # The diamond's planner changed, the triangle's did not: only the diamond starts over.
    later = RunStore(path, {"triangle": "a", "diamond-s1": "c"})
    assert later.get("triangle", 0) == {"f1": 0.0} and later.get("diamond-s1", 0) is None
    later.put("diamond-s1", 1, {"f1": 0.2})
    stored = json.loads(path.read_text())["scenarios"]
    assert stored["diamond-s1"] == {"fingerprint": "c", "seeds": {"1": {"f1": 0.2}}}
    path.write_text("{not json")
    assert RunStore(path, {"triangle": "a"}).runs == {}
    path.write_text(json.dumps({"fingerprint": "the old format", "runs": {"triangle": {}}}))
    assert RunStore(path, {"triangle": "a"}).runs == {}


def test_the_fingerprint_follows_what_the_planner_does(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same scenario and planner give the same fingerprint; another setting, or a planner
    that plans differently, another one."""
    sc, base = load_scenario("triangle")
    sc = apply_preset(sc, "quick")
    before = plan_fingerprint(sc, base)
    assert plan_fingerprint(sc, base) == before and len(before) == 16
    wider = sc.model_copy(update={"safety_clearance_m": sc.safety_clearance_m + 1})
    assert plan_fingerprint(wider, base) != before
    # A new setting whose default plans as before keeps the results planned before it existed.
    newer = create_model("Scenario", __base__=Scenario, new_setting=(int, 0))
    assert plan_fingerprint(newer.model_validate(sc.model_dump()), base) == before
    monkeypatch.setattr(equilibrium, "REFINE_TOLERANCE", 0.5)  # refines less: another plan
    assert plan_fingerprint(sc, base) != before


def test_the_gap_distribution_resumes_and_says_when_it_is_partial(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """gpso bench's equilibrium section: seeds already stored are not planned again, no seed
    starts after the time limit, and a distribution short of seeds is "so far", never "met"."""
    import gpso.bench.equilibrium as bench

    planned: list[tuple[str, int]] = []

    def fake_plan(sc: Any, algorithm: str, seed: int, base_dir: Any) -> Any:
        planned.append((sc.name, seed))
        gaps = {"f1": 0.001 * (seed + 1), "f2": 0.002}
        return SimpleNamespace(equilibrium=SimpleNamespace(relative_gaps=gaps))

    monkeypatch.setattr(bench, "plan", fake_plan)
    # Scenarios by name only: the diamonds' DEM need not be on this machine.
    monkeypatch.setattr(bench, "load_scenario", lambda name: (SimpleNamespace(name=name), None))
    monkeypatch.setattr(bench, "apply_preset", lambda sc, preset: sc)
    monkeypatch.setattr(bench, "plan_fingerprint", lambda sc, base: f"of {sc.name}")
    path = tmp_path / "eq.json"
    RunStore(path, {"triangle": "of triangle"}).put("triangle", 0, {"f1": 0.004, "f2": 0.003})
    section = bench.bench_equilibrium("paper", 3, 1, tmp_path / "gaps.png", path, None)
    assert planned == [("triangle", 1), ("triangle", 2), ("diamond-s1", 0), ("diamond-s2", 0)]
    rows = {(r[0], r[1]): r for r in section.rows}
    assert rows[("triangle", "f1")][2] == "3/3" and rows[("triangle", "f1")][6] == "0.40 %"
    assert rows[("triangle", "f1")][-1] == "yes"
    planned.clear()
    later = bench.bench_equilibrium("paper", 5, 1, tmp_path / "gaps.png", path, 0.0)
    assert planned == []  # past the limit: only what is stored
    rows = {(r[0], r[1]): r for r in later.rows}
    assert rows[("triangle", "f2")][2] == "3/5" and rows[("triangle", "f2")][-1] == "so far"
    assert "2 seeds are still to run" in later.notes[0]
