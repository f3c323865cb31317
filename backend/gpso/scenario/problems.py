"""What is wrong with a scenario, as (field path, reason) pairs that every caller shows the same
way: the CLI prints them, the API answers a 422 naming each field, the editor outlines it."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from gpso.scenario.models import FlatTerrain, GeoTiffTerrain

__all__ = ["Problem", "ScenarioError", "client_dem_problem", "format_loc"]


@dataclass(frozen=True)
class Problem:
    """One validation problem: the field's path (``uavs[2].start``) and the reason."""

    loc: str
    message: str

    def __str__(self) -> str:
        return f"{self.loc or '(scenario)'}: {self.message}"


class ScenarioError(ValueError):
    """A scenario that cannot be planned; ``problems`` lists every reason."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__("; ".join(str(p) for p in problems))
        self.problems = problems


def format_loc(loc: tuple[Any, ...]) -> str:
    """("uavs", 2, "start") -> "uavs[2].start"."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


#: A DEM as a network client may name it: a plain file name (no folder, no "..", not absolute).
_DEM_NAME = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9_.-]{0,127}$")


def client_dem_problem(terrain: FlatTerrain | GeoTiffTerrain) -> Problem | None:
    """Why a network client's terrain may not be used, before any file is touched (None: it may).
    The answer is the same whether or not a file of that name exists anywhere: a client can
    learn nothing about the server's files from it."""
    if not isinstance(terrain, GeoTiffTerrain):
        return None
    named = [("terrain.path", terrain.path)] + [
        (f"terrain.tiles.{n}", tile) for n, tile in enumerate(terrain.tiles)
    ]
    for loc, name in named:
        if not (_DEM_NAME.match(name) and ".." not in name):
            return Problem(
                loc,
                "must be the file name of a DEM in the DEM store or the "
                "bundled DEMs (letters, digits, '._-'; no folder)",
            )
    return None
