"""What a plan was planned for, and how the working scenario differs from it.

A plan is only as good as the scenario and the terrain it was planned and certified for: an
obstacle dragged onto its paths, a raised altitude floor or a DEM file replaced under the same
name makes it a plan for another world. Each plan carries a ``Fingerprint`` — a sha256 of the
scenario's flight-relevant fields and one of the terrain's heights as the planner read them (the
grid after any warp, datum change or mosaic, so it is the surface the certificate checked). The
web client compares the plan's with the working scenario's on every edit (the validation route
returns it); the release path compares the plan's terrain with what its DEM gives now, and the
API the scenario an upload was asked for with the plan's, naming each difference.

Flight-relevant: the window, altitude band, terrain, geographic origin, obstacles, the UAVs
(roles, leaders, starts, targets, bodies), the formation, d_s, the safety settings and ν_ref.
Not: the name and description, nor the optimiser's settings (budget, seed, trials, weights,
waypoint count, cost model, warm start) — a plan made with another budget flies the same world
just as safely.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from gpso.scenario import FlatTerrain, GeoTiffTerrain, MapWindow, Plan, Scenario
from gpso.scenario.plan import Fingerprint
from gpso.terrain.dem import DemFolders, Sited, TerrainError, resolve_dem
from gpso.terrain.grid import HeightGrid, load_height_grid

__all__ = [
    "current_fingerprint",
    "fingerprint",
    "plan_differences",
    "scenario_differences",
    "scenario_digest",
]

#: The Scenario fields a plan depends on for its safety and its mission (module docstring).
FLIGHT_FIELDS = (
    "window",
    "altitude",
    "terrain",
    "geo_origin",
    "obstacles",
    "uavs",
    "formation",
    "safety_clearance_m",
    "safety",
    "nu_ref_mps",
)
#: A UAV's fields that only steer the optimiser.
_UAV_TUNING = ("weights", "edge_weights")
#: At most this many differences are named (the first ones, in field order).
MAX_NAMED = 6


def _flight_fields(scenario: Scenario) -> dict[str, Any]:
    data = scenario.model_dump(mode="json", include=set(FLIGHT_FIELDS))
    data["uavs"] = [{k: v for k, v in u.items() if k not in _UAV_TUNING} for u in data["uavs"]]
    return data


def scenario_digest(scenario: Scenario) -> str:
    """sha256 of the scenario's flight-relevant fields, in canonical JSON (sorted keys)."""
    text = json.dumps(_flight_fields(scenario), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def terrain_digest(grid: HeightGrid) -> str:
    """sha256 of a height grid: its placement (x0, y0, dx, dy) and heights (float64, C order)."""
    h = hashlib.sha256(np.array([grid.x0, grid.y0, grid.dx, grid.dy], dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(grid.heights, dtype="<f8").tobytes())
    h.update(repr(grid.heights.shape).encode())
    return h.hexdigest()


def fingerprint(scenario: Scenario, grid: HeightGrid) -> Fingerprint:
    """The fingerprint of a plan of ``scenario`` over ``grid``."""
    return Fingerprint(scenario=scenario_digest(scenario), terrain=terrain_digest(grid))


def current_fingerprint(scenario: Scenario, base_dir: DemFolders = None) -> Fingerprint:
    """The fingerprint a plan of ``scenario`` made now would carry (reads its terrain;
    TerrainError if it cannot be read)."""
    return Fingerprint(
        scenario=scenario_digest(scenario), terrain=current_terrain_digest(scenario, base_dir)
    )


def current_terrain_digest(scenario: Sited, base_dir: DemFolders = None) -> str:
    """``terrain_digest`` of the scenario's terrain as it reads now. The web client asks for it
    on every edit: a DEM's digest is kept while its files' size and modification time stay
    (a replaced file reads afresh)."""
    files: tuple[tuple[str, int, int], ...] = ()
    if isinstance(scenario.terrain, GeoTiffTerrain):
        paths = [resolve_dem(name, base_dir) for name in scenario.terrain.files]
        files = tuple((str(p), p.stat().st_mtime_ns, p.stat().st_size) for p in paths)
    folders = (
        None
        if base_dir is None
        else (str(base_dir),)
        if isinstance(base_dir, Path)
        else tuple(map(str, base_dir))
    )
    key = (type(scenario.terrain), scenario.terrain.model_dump_json(), scenario.window)
    return _terrain_digest_of(*key, files, folders)


@dataclass(frozen=True)
class _Site:
    """A terrain placed under a window: what ``load_height_grid`` reads."""

    terrain: FlatTerrain | GeoTiffTerrain
    window: MapWindow


@lru_cache(maxsize=64)
def _terrain_digest_of(
    kind: type[FlatTerrain | GeoTiffTerrain],
    terrain: str,
    window: MapWindow,
    files: tuple[tuple[str, int, int], ...],
    folders: tuple[str, ...] | None,
) -> str:
    """The digest behind ``current_terrain_digest``, cached by the terrain, the window, the
    DEM files' identity (``files``: part of the key only) and the folders searched."""
    site = _Site(kind.model_validate_json(terrain), window)
    return terrain_digest(
        load_height_grid(site, None if folders is None else list(map(Path, folders)))
    )


def plan_differences(
    plan: Plan, now: Scenario | None = None, base_dir: DemFolders = None
) -> list[str]:
    """How ``plan`` is no longer a plan for the world, in the operator's words (empty: it still
    is): the differences of ``now`` (the scenario an upload was asked for) from the plan's own,
    and whether the plan's terrain still reads as it did when it was planned."""
    out = scenario_differences(plan.scenario, now) if now is not None else []
    if plan.fingerprint is None:
        out.append(
            "the plan was made before plans recorded the terrain they were planned on, so its "
            "terrain cannot be checked: replan it"
        )
        return out
    try:
        terrain = current_terrain_digest(plan.scenario, base_dir)
    except TerrainError as e:
        out.append(f"the terrain it was planned on cannot be read now: {e.message}")
        return out
    if terrain != plan.fingerprint.terrain:
        out.append(
            "the terrain's heights are not those it was planned on (the DEM file was replaced)"
        )
    return out


def scenario_differences(planned: Scenario, now: Scenario) -> list[str]:
    """The flight-relevant differences of ``now`` from ``planned``, named as the editor names
    the parts (at most ``MAX_NAMED``, then how many more)."""
    a, b = _flight_fields(planned), _flight_fields(now)
    out: list[str] = []
    for key in FLIGHT_FIELDS:
        if a[key] == b[key]:
            continue
        if key == "obstacles":
            out += _named_changes("obstacle", a[key], b[key], "name")
        elif key == "uavs":
            out += _named_changes("UAV", a[key], b[key], "id")
        else:
            out.append(_part_change(key, a[key], b[key]))
    if len(out) > MAX_NAMED:
        out = [*out[:MAX_NAMED], f"and {len(out) - MAX_NAMED} more"]
    return out


_PARTS = {
    "window": "the map window",
    "altitude": "the altitude band",
    "terrain": "the terrain",
    "geo_origin": "the geographic origin",
    "formation": "the formation",
    "safety_clearance_m": "the safety clearance dₛ",
    "safety": "the safety settings",
    "nu_ref_mps": "the reference speed ν_ref",
}
_UNITS = {"h_min_m": "the floor", "h_max_m": "the ceiling"}


def _part_change(key: str, was: Any, now: Any) -> str:
    """ "the altitude band changed (the floor 5 → 10 m)" — the changed numbers, where there are."""
    if isinstance(was, int | float) and isinstance(now, int | float):
        return f"{_PARTS[key]} changed ({_num(was)} → {_num(now)})"
    details = []
    if isinstance(was, dict) and isinstance(now, dict):
        for k in was.keys() | now.keys():
            x, y = was.get(k), now.get(k)
            if x != y and isinstance(x, int | float) and isinstance(y, int | float):
                details.append(f"{_UNITS.get(k, k.removesuffix('_m'))} {_num(x)} → {_num(y)}")
    return f"{_PARTS[key]} changed" + (f" ({', '.join(sorted(details))})" if details else "")


def _named_changes(
    kind: str, was: list[dict[str, Any]], now: list[dict[str, Any]], key: str
) -> list[str]:
    """Items matched by name: added, removed, moved (how far), or otherwise changed."""
    before = {item[key]: item for item in was}
    after = {item[key]: item for item in now}
    out = [f"{kind} {name} added" for name in after if name not in before]
    out += [f"{kind} {name} removed" for name in before if name not in after]
    for name, old in before.items():
        new = after.get(name)
        if new is None or new == old:
            continue
        changed = []
        if kind == "obstacle":
            moved = math.hypot(new["x"] - old["x"], new["y"] - old["y"])
            if moved > 0:
                changed.append(f"moved {moved:.1f} m")
            if new["radius_m"] != old["radius_m"]:
                changed.append(f"radius {_num(old['radius_m'])} → {_num(new['radius_m'])} m")
        else:
            for end in ("start", "target"):
                if new[end] != old[end]:
                    changed.append(f"{end} moved {math.dist(new[end], old[end]):.1f} m")
            rest = [k for k in new if k not in ("start", "target") and new[k] != old.get(k)]
            changed += [f"{k.replace('_', ' ')} changed" for k in rest]
        out.append(f"{kind} {name}: {', '.join(changed) or 'changed'}")
    return out


def _num(v: float) -> str:
    return f"{v:g}"
