"""Validation problems in the operator's words: one table of field labels, one phrase per kind
of error.

pydantic says "Input should be greater than 0" at ``obstacles.1.radius_m``; the operator reads
"Obstacle c2: radius must be more than 0 m (it is −5 m)". Every problem the service reports
about a scenario — the editor's live validation, a job's 422, ``gpso plan`` — goes through
``in_words``: the place from ``label`` (the scenario's own names: obstacle and UAV names, edge
ends), the phrase from the error's kind with its bound, unit and the value given. The field
path stays in ``loc`` for REST clients and for the editor to outline the field.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

from pydantic_core import ErrorDetails

__all__ = ["in_words", "label"]

#: Top-level parts, as the editor's sections and fields call them.
_PARTS = {
    "name": "Name",
    "description": "Description",
    "window": "Map window",
    "altitude": "Altitude band",
    "terrain": "Terrain",
    "geo_origin": "Geographic origin",
    "obstacles": "Obstacles",
    "uavs": "UAVs",
    "formation": "Formation",
    "safety_clearance_m": "Safety clearance dₛ",
    "safety": "Safety model",
    "cost_model": "Cost model",
    "role_weights": "Role weights",
    "smoothness": "Smoothness",
    "waypoints": "Waypoints K",
    "pso": "Budget",
    "initial_paths": "Initial paths",
    "nu_ref_mps": "Reference speed ν_ref",
    "seed": "Seed",
    "trials": "Trials",
}
#: Fields inside a part, by (part, field); ``None`` as the part: any part.
_FIELDS = {
    ("window", "x_min_m"): "x min",
    ("window", "x_max_m"): "x max",
    ("window", "y_min_m"): "y min",
    ("window", "y_max_m"): "y max",
    ("altitude", "h_min_m"): "the floor h min",
    ("altitude", "h_max_m"): "the ceiling h max",
    ("terrain", "elevation_m"): "ground elevation",
    ("terrain", "path"): "DEM file",
    ("terrain", "tiles"): "DEM tiles",
    ("terrain", "origin"): "DEM origin",
    ("terrain", "units"): "units",
    ("terrain", "kind"): "kind",
    ("geo_origin", "lat"): "latitude",
    ("geo_origin", "lon"): "longitude",
    ("geo_origin", "alt_m"): "altitude",
    ("safety", "mode"): "mode",
    ("safety", "separation_buffer_m"): "separation buffer",
    ("safety", "flight"): "flight model",
    ("formation", "edges"): "edges",
    ("formation", "reference"): "reference shape",
    ("pso", "outer"): "leader (outer loop)",
    ("pso", "inner"): "followers (inner loop)",
    (None, "radius_m"): "radius",
    (None, "body_radius_m"): "body radius",
    (None, "edge_weights"): "edge weights μ",
    (None, "weights"): "weights ω",
    (None, "leader"): "leader",
    (None, "role"): "role",
    (None, "id"): "id",
    (None, "x"): "x",
    (None, "y"): "y",
    (None, "name"): "name",
    (None, "start"): "start",
    (None, "target"): "target",
    (None, "acceleration_mps2"): "acceleration",
    (None, "waypoint_radius_m"): "waypoint radius",
    (None, "particles"): "particles",
    (None, "iterations"): "iterations",
    (None, "patience"): "patience",
    (None, "tolerance"): "tolerance",
    (None, "inertia_start"): "inertia",
    (None, "inertia_damping"): "inertia damping",
    (None, "velocity_limit"): "velocity limit",
}
#: A point's coordinates (Point3: x, y, height above the ground).
_AXES = ("x", "y", "height")


def _field_name(part: str | None, key: str) -> str:
    if (part, key) in _FIELDS:
        return _FIELDS[(part, key)]
    if (None, key) in _FIELDS:
        return _FIELDS[(None, key)]
    # Not in the table: its words, without the unit suffix (never a raw field name).
    return re.sub(r"_(m|mps|mps2|s|deg)$", "", key).replace("_", " ")


def label(loc: Sequence[str | int], data: Any = None) -> str:
    """Where a problem is, as the operator names it: "Obstacle c2: radius", "f1's start: height",
    "Altitude band: the floor h min", "Formation: edge leader–f1" ('' for the whole scenario).
    ``data`` (the scenario as given) supplies the names of obstacles, UAVs and edges."""
    loc = list(loc)
    if loc and loc[0] == "scenario":  # inside a job request
        loc = loc[1:]
    if not loc:
        return ""
    head, rest = str(loc[0]), loc[1:]
    data = data.get("scenario", data) if isinstance(data, Mapping) else None
    if head == "obstacles" and rest and isinstance(rest[0], int):
        name = _name_of(data, "obstacles", rest[0], "name") or f"{rest[0] + 1}"
        where = f"Obstacle {name}"
        return f"{where}: {_field_name('obstacles', str(rest[1]))}" if len(rest) > 1 else where
    if head == "uavs" and rest and isinstance(rest[0], int):
        who = _name_of(data, "uavs", rest[0], "id") or f"UAV {rest[0] + 1}"
        if len(rest) == 1:
            return f"UAV {who}"
        what = _field_name("uavs", str(rest[1]))
        if rest[1] in ("start", "target"):
            axis = f": {_AXES[rest[2]]}" if len(rest) > 2 and isinstance(rest[2], int) else ""
            return f"{who}'s {what}{axis}"
        if rest[1] == "edge_weights" and len(rest) > 2 and isinstance(rest[2], int):
            return f"{who}: weight μ of {_edge(data, rest[2])}"
        return f"{who}: {what}"
    if head == "formation" and rest[:1] == ["edges"] and len(rest) > 1 and isinstance(rest[1], int):
        return f"Formation: {_edge(data, rest[1])}"
    part = _PARTS.get(head, head.replace("_", " ").capitalize())
    words = [part]
    parent: str | None = head
    for key in rest:
        if isinstance(key, int):
            words.append(("E", "N")[key] if parent == "origin" and key < 2 else f"#{key + 1}")
            continue
        words.append(_field_name(parent, key))
        parent = key
    return words[0] + (": " + " ".join(words[1:]) if len(words) > 1 else "")


def _name_of(data: Any, part: str, index: int, key: str) -> str | None:
    try:
        value = data[part][index][key]
    except (KeyError, IndexError, TypeError):
        return None
    return value if isinstance(value, str) and value else None


def _edge(data: Any, index: int) -> str:
    try:
        a, b = data["formation"]["edges"][index]
    except (KeyError, IndexError, TypeError, ValueError):
        return f"edge {index + 1}"
    return f"edge {a}–{b}"


def _unit(loc: Sequence[str | int]) -> str:
    """The unit of the field at ``loc``, with its leading space ('' for none)."""
    keys = [k for k in loc if isinstance(k, str)]
    key = keys[-1] if keys else ""
    if key in ("start", "target") or (keys[-2:-1] == ["formation"] and key == "reference"):
        return " m"
    if key.endswith("_mps2"):
        return " m/s²"
    if key.endswith("_mps"):
        return " m/s"
    if key.endswith("_m") or key in ("x", "y") or key == "origin":
        return " m"
    if key in ("lat", "lon"):
        return "°"
    if key.endswith("_s"):
        return " s"
    return ""


def _num(v: Any) -> str:
    """A number as the operator reads it (−5, 0.25, 1e+06); anything else quoted."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        text = repr(v) if isinstance(v, str) else str(v)
        return text if len(text) <= 40 else text[:37] + "…"
    text = f"{v:g}"
    return text.replace("-", "−") if v < 0 else text


def _phrase(err: ErrorDetails) -> str:
    """What is wrong, from the kind of error (its bound, the unit, the value given)."""
    kind, ctx, given = err["type"], err.get("ctx") or {}, err.get("input")
    unit = _unit(err["loc"])
    is_number = isinstance(given, int | float) and not isinstance(given, bool)
    it_is = f" (it is {_num(given)}{unit})" if is_number else ""
    bounds = {
        "greater_than": ("must be more than", "gt"),
        "greater_than_equal": ("must be at least", "ge"),
        "less_than": ("must be less than", "lt"),
        "less_than_equal": ("must be at most", "le"),
    }
    if kind in bounds:
        words, key = bounds[kind]
        return f"{words} {_num(ctx.get(key))}{unit}{it_is}"
    if kind == "finite_number":
        return "must be a finite number"
    if kind in ("float_parsing", "float_type", "int_parsing", "int_type", "decimal_parsing"):
        return f"must be a number (it is {_num(given)})"
    if kind == "int_from_float":
        return f"must be a whole number (it is {_num(given)})"
    if kind in ("bool_type", "bool_parsing"):
        return "must be true or false"
    if kind == "missing":
        return "is missing"
    if kind == "extra_forbidden":
        return "is not part of a scenario (remove it)"
    if kind == "string_type":
        return "must be text"
    if kind == "string_too_short":
        n = ctx.get("min_length", 1)
        return "must not be empty" if n == 1 else f"must have at least {n} characters"
    if kind == "string_too_long":
        return f"must have at most {ctx.get('max_length')} characters"
    if kind == "string_pattern_mismatch":
        return "has characters that are not allowed (letters, digits, '-' and '_')"
    if kind == "too_short":
        return f"must have at least {ctx.get('min_length')} (it has {ctx.get('actual_length')})"
    if kind == "too_long":
        return f"must have at most {ctx.get('max_length')} (it has {ctx.get('actual_length')})"
    if kind in ("literal_error", "enum"):
        return f"must be {ctx.get('expected')} (it is {_num(given)})"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        return f"must be of kind {ctx.get('expected_tags', ctx.get('discriminator'))}"
    if kind in ("list_type", "tuple_type", "set_type"):
        return "must be a list"
    if kind in ("dict_type", "model_type", "model_attributes_type", "dataclass_type"):
        return "must be a group of fields ({…})"
    if kind == "value_error":  # our own validators' reasons, already in words
        return str(ctx.get("error", err["msg"].removeprefix("Value error, ")))
    if kind == "scenario":  # the scenario's semantic checks, in words
        return err["msg"]
    return re.sub(r"^Input should", "must", err["msg"].removeprefix("Value error, "))


#: How a phrase of ``_phrase`` that says what the field must be begins: it follows the place
#: as the rest of one sentence ("radius must be …"); any other reason follows a colon.
_PREDICATE = re.compile(r"^(must|is|has) ")


def in_words(err: ErrorDetails, data: Any = None) -> str:
    """The problem ``err`` (at its ``loc``) as one sentence: "Obstacle c2: radius must be more
    than 0 m (it is −5 m)"; ``data`` the input it was found in (for the names)."""
    where = label(err["loc"], data)
    phrase = _phrase(err)
    if not where:
        return phrase[:1].upper() + phrase[1:]
    return f"{where} {phrase}" if _PREDICATE.match(phrase) else f"{where}: {phrase}"
