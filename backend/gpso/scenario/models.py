"""The Scenario model: everything the planner needs, with the paper's values as defaults.

Frames: local x east, y north in metres (or DEM pixels, see ``GeoTiffTerrain.units``), z is the
height above ground (AGL). Every limit is explicit (``LIMITS``) so that a request for an absurd
budget is refused with the field's name instead of running for a week.

Semantic rules that pydantic's field types cannot express (unknown leader, cycles, disconnected
formation graph, a start inside an obstacle, ...) are checked in ``Scenario._check_semantics`` and
raised as one ``ValidationError`` whose entries carry the offending field's path, e.g.
``uavs.2.start``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Annotated, ClassVar, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

__all__ = [
    "LIMITS",
    "AltitudeBand",
    "CostWeights",
    "FlatTerrain",
    "FlightModel",
    "Formation",
    "GeoOrigin",
    "GeoTiffTerrain",
    "MapWindow",
    "Obstacle",
    "PsoSettings",
    "RoleWeights",
    "Safety",
    "SafetyMode",
    "Scenario",
    "Smoothness",
    "SwarmSettings",
    "Terrain",
    "Uav",
]

#: Explicit upper limits; anything above is refused at validation time.
LIMITS: dict[str, int] = {
    "uavs": 64,
    "obstacles": 256,
    "waypoints": 50,
    "particles": 2000,
    "iterations": 5000,
    "trials": 1000,
    "window_m": 100_000,
    # Every other number has a bound too, generous for any real use:
    "coordinate_m": 10_000_000,  # |local x, y| (the window, obstacles): 10,000 km
    "crs_coordinate_m": 100_000_000,  # |DEM origin| in its CRS
    "dem_tiles": 16,  # DEM files of one surface besides terrain.path
    "elevation_m": 10_000,  # |ground or origin elevation| above mean sea level
    "agl_m": 10_000,  # the altitude band's top
    "weight": 1_000_000,  # ω, μ and β
}

#: A local coordinate (metres), a cost weight: bounded as ``LIMITS`` says.
Coordinate = Annotated[float, Field(ge=-LIMITS["coordinate_m"], le=LIMITS["coordinate_m"])]
Elevation = Annotated[float, Field(ge=-LIMITS["elevation_m"], le=LIMITS["elevation_m"])]
Weight = Annotated[float, Field(ge=0.0, le=LIMITS["weight"])]
CrsCoordinate = Annotated[
    float, Field(ge=-LIMITS["crs_coordinate_m"], le=LIMITS["crs_coordinate_m"])
]
Point3 = tuple[Coordinate, Coordinate, Coordinate]
UavId = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]{1,32}$", examples=["leader"])]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class MapWindow(_Model):
    """The planning window in the local frame; waypoints are clamped into it."""

    x_min_m: Coordinate = 0.0
    x_max_m: Coordinate = Field(100.0, description="East extent of the window.")
    y_min_m: Coordinate = 0.0
    y_max_m: Coordinate = Field(100.0, description="North extent of the window.")

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        for axis in ("x", "y"):
            lo, hi = getattr(self, f"{axis}_min_m"), getattr(self, f"{axis}_max_m")
            if not hi > lo:
                raise ValueError(f"{axis} max ({hi:g} m) must be more than {axis} min ({lo:g} m)")
            if hi - lo > LIMITS["window_m"]:
                across = "east–west" if axis == "x" else "north–south"
                raise ValueError(
                    f"it is {hi - lo:g} m {across}, more than the {LIMITS['window_m']:g} m a "
                    "window may be"
                )
        return self

    def contains(self, x: float, y: float) -> bool:
        return self.x_min_m <= x <= self.x_max_m and self.y_min_m <= y <= self.y_max_m


class AltitudeBand(_Model):
    """The AGL band [h_min, h_max]; the desired height is its middle (eq. 10)."""

    h_min_m: float = Field(5.0, ge=0.0, le=LIMITS["agl_m"])
    h_max_m: float = Field(35.0, gt=0.0, le=LIMITS["agl_m"])

    @model_validator(mode="after")
    def _not_empty(self) -> Self:
        if not self.h_max_m > self.h_min_m:
            raise ValueError(
                f"the floor ({self.h_min_m:g} m) must be below the ceiling ({self.h_max_m:g} m)"
            )
        return self


class FlatTerrain(_Model):
    """Flat ground at one elevation above mean sea level."""

    kind: Literal["flat"] = "flat"
    elevation_m: Elevation = 0.0


class GeoTiffTerrain(_Model):
    """A single-band GeoTIFF DEM.

    ``units="crs"``: local (x, y) = DEM CRS coordinates minus ``origin`` (metres).
    ``units="pixels"``: local (x, y) = 1-based (column, row) of the raster, as the authors' SPSO
    code indexes its Christmas Island map; ``origin`` is unused.
    """

    kind: Literal["geotiff"] = "geotiff"
    path: str = Field(
        description="File name or path; a relative one is looked up in $GPSO_DEM_DIR "
        "(default ../shared/dem beside the checkout), the uploaded DEMs and the scenario "
        "file's folder, in that order. Through the API: a file name only.",
        examples=["ChrismasTerrain.tif"],
    )
    origin: tuple[CrsCoordinate, CrsCoordinate] = Field(
        (0.0, 0.0),
        description="The local frame's origin (x=0, y=0) in the DEM's CRS (easting, northing; "
        "longitude, latitude for a DEM in degrees).",
    )
    units: Literal["crs", "pixels"] = "crs"
    tiles: list[str] = Field(
        default_factory=list,
        max_length=LIMITS["dem_tiles"],
        description="More DEM files (same CRS) used with ``path`` as one surface, e.g. the "
        "neighbouring 1° tiles of SRTM; looked up as ``path`` is.",
    )

    @property
    def files(self) -> list[str]:
        """Every DEM file of the surface: ``path``, then ``tiles``."""
        return [self.path, *self.tiles]

    @model_validator(mode="after")
    def _tiles_in_crs_units(self) -> GeoTiffTerrain:
        if self.tiles and self.units == "pixels":
            raise ValueError("tiles are placed by their CRS: a map in DEM pixels has one file")
        return self


Terrain = Annotated[FlatTerrain | GeoTiffTerrain, Field(discriminator="kind")]


class GeoOrigin(_Model):
    """Where the local origin is on Earth, for flat maps (the paper's P0 by default)."""

    lat_deg: float = Field(-33.87645951, ge=-90.0, le=90.0)
    lon_deg: float = Field(151.1918842, ge=-180.0, le=180.0)
    alt_m: Elevation = 0.0


class Obstacle(_Model):
    """A threat: a vertical cylinder of unlimited height (eq. 8-9)."""

    name: str = Field(min_length=1, max_length=64)
    x: Coordinate
    y: Coordinate
    radius_m: float = Field(gt=0.0, le=LIMITS["window_m"])


class CostWeights(_Model):
    """ω of eq. 1, in the order J1 (formation) .. J5 (smoothness). A zero weight drops its term."""

    formation: Weight
    length: Weight
    threat: Weight
    altitude: Weight
    smoothness: Weight

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        return (self.formation, self.length, self.threat, self.altitude, self.smoothness)


class RoleWeights(_Model):
    """Section IV's weights per role; a UAV's own ``weights`` override them."""

    leader: CostWeights = CostWeights(
        formation=0.01, length=10.0, threat=100.0, altitude=1.0, smoothness=1.0
    )
    follower: CostWeights = CostWeights(
        formation=10.0, length=0.01, threat=100.0, altitude=1.0, smoothness=1.0
    )


class Smoothness(_Model):
    """β1 (turning) and β2 (climbing) of eq. 13."""

    beta1: Weight = 1.0
    beta2: Weight = 1.0


class Uav(_Model):
    """One vehicle: its place in the hierarchy, its end points and its edge weights μ^(n)."""

    id: UavId
    role: Literal["leader", "follower"]
    leader: UavId | None = Field(
        None, description="The UAV this one follows; None for the top leader."
    )
    start: Point3 = Field(description="(x, y, z_agl) in metres.")
    target: Point3 = Field(description="(x, y, z_agl) in metres.")
    body_radius_m: float = Field(0.5, gt=0.0, le=50.0)
    weights: CostWeights | None = Field(None, description="Overrides the role's weights.")
    edge_weights: list[Weight] = Field(
        default_factory=list,
        description="μ^(n): one non-negative weight per formation edge, in edge order.",
    )


class Formation(_Model):
    """The formation graph: edges (head, tail) by UAV id, and the reference shape P_r."""

    edges: list[tuple[UavId, UavId]] = Field(default_factory=list)
    reference: dict[UavId, Point3] | None = Field(
        None, description="Reference positions P_r; default: the targets."
    )


class SwarmSettings(_Model):
    """One PSO loop (eq. 20-21): swarm size, iterations, coefficients and stopping rule."""

    particles: int = Field(150, ge=2, le=LIMITS["particles"])
    iterations: int = Field(100, ge=1, le=LIMITS["iterations"])
    c1: float = Field(1.5, ge=0.0, le=4.0)
    c2: float = Field(1.5, ge=0.0, le=4.0)
    inertia_start: float = Field(1.0, ge=0.0, le=2.0)
    inertia_damping: float = Field(
        0.98, gt=0.0, le=1.0, description="w is multiplied by this each iteration; 1 = constant."
    )
    velocity_limit: float = Field(
        0.5, gt=0.0, le=1.0, description="|V| ≤ this × the variable's range."
    )
    patience: int = Field(
        0,
        ge=0,
        le=LIMITS["iterations"],
        description="Stop after this many iterations without improvement; 0 = run all iterations.",
    )
    tolerance: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="For ``patience``: an iteration counts as an improvement only if the best "
        "cost fell by more than this fraction of it, so that a swarm shaving off ever smaller "
        "amounts stops; 0 = any decrease counts.",
    )
    shared_work: int | None = Field(
        None,
        ge=1,
        le=LIMITS["iterations"] * LIMITS["uavs"] ** 2,
        description="If set, a game of F players runs at most ⌈this / F²⌉ iterations (at least "
        "4, at most ``iterations``): each of its F players' evaluations checks the separation "
        "from every other UAV, so a game's work per leader candidate grows as F² × iterations, "
        "and this keeps it from growing with the formation. None: ``iterations`` whatever the "
        "game's size (the paper's Algorithm 1).",
    )

    #: The fewest iterations a shared budget gives a game.
    MIN_SHARED_ITERATIONS: ClassVar[int] = 4

    def for_players(self, players: int) -> SwarmSettings:
        """These settings for a game of ``players`` players (``shared_work``)."""
        if self.shared_work is None:
            return self
        share = -(-self.shared_work // max(players, 1) ** 2)
        cap = min(self.iterations, max(self.MIN_SHARED_ITERATIONS, share))
        return self.model_copy(update={"iterations": cap})


SafetyMode = Literal["field", "paper"]
CostModel = Literal["gpso", "authors"]


class FlightModel(_Model):
    """How a multicopter flies a waypoint mission, for the flown check of the safety certificate.

    The defaults are ArduCopter's (AC_WPNav): WPNAV_ACCEL 2.5 m/s², WPNAV_RADIUS 2 m,
    WPNAV_SPEED_UP 2.5 m/s, WPNAV_SPEED_DN 1.5 m/s. DO_CHANGE_SPEED sets the horizontal speed.
    """

    acceleration_mps2: float = Field(2.5, gt=0.0, le=50.0, description="WPNAV_ACCEL.")
    waypoint_radius_m: float = Field(
        2.0, gt=0.0, le=100.0, description="WPNAV_RADIUS: a waypoint counts as reached inside it."
    )
    climb_mps: float = Field(2.5, gt=0.0, le=50.0, description="WPNAV_SPEED_UP.")
    descent_mps: float = Field(1.5, gt=0.0, le=50.0, description="WPNAV_SPEED_DN.")


class Safety(_Model):
    """Which safety model the planner optimises and certifies (docs/interpretation.md).

    ``field`` (the default, the only one that flies without an override): along the whole timed
    trajectories every UAV keeps d_s from every cylinder's surface (hard), every pair of UAVs
    keeps r_i + r_j + d_s between their centres, and every point keeps h_min above the terrain.
    ``paper``: the paper exactly: collisions checked at waypoints only, d_s a penalty zone.
    """

    mode: SafetyMode = "field"
    flight: FlightModel = FlightModel()
    separation_buffer_m: float = Field(
        1.0,
        ge=0.0,
        le=50.0,
        description="Field mode: the planner keeps this much more than r_i + r_j + d_s between "
        "UAVs, so that the formation as flown (corner cutting inside the waypoint radius, speed "
        "changes) still keeps r_i + r_j + d_s, which the certificate checks. Less for a pair "
        "whose starts or targets are closer than that.",
    )


class PsoSettings(_Model):
    """The outer (leader, Stackelberg) and inner (followers, Nash) loops."""

    outer: SwarmSettings = SwarmSettings()
    inner: SwarmSettings = SwarmSettings()
    warm_start: bool = Field(
        False,
        description="Start each leader particle's inner game from its previous equilibrium.",
    )
    warm_spread: float | None = Field(
        None,
        gt=0.0,
        le=1.0,
        description="With ``warm_start``: the rest of each warm-started inner swarm starts "
        "uniformly within ± this fraction of each variable's range around the warm strategy "
        "(inside the bounds) instead of over the whole bounds; None = the whole bounds.",
    )
    equilibrium_rounds: int = Field(
        10,
        ge=0,
        le=200,
        description="After the outer loop, rounds of strong best responses of the followers to "
        "each other at the leader's path, until none improves: at most this many after the last "
        "round in which a follower switched route (gained ≥ 1 %), twice this many in all "
        "(gpso.planner.equilibrium); 0 = the paper's Algorithm 1 output as is.",
    )


class Scenario(_Model):
    """A formation flight to plan. Validation names the field and the reason for any problem."""

    name: str = Field("scenario", min_length=1, max_length=64)
    description: str = ""
    window: MapWindow = MapWindow()
    altitude: AltitudeBand = AltitudeBand()
    terrain: Terrain = FlatTerrain()
    geo_origin: GeoOrigin = GeoOrigin()
    obstacles: list[Obstacle] = Field(default_factory=list, max_length=LIMITS["obstacles"])
    uavs: list[Uav] = Field(min_length=1, max_length=LIMITS["uavs"])
    formation: Formation = Formation()
    safety_clearance_m: float = Field(1.0, ge=0.0, le=1000.0, description="d_s.")
    safety: Safety = Safety()
    cost_model: CostModel = Field(
        "gpso",
        description="'gpso': the paper's J1..J5 (docs/interpretation.md); 'authors': the cost of "
        "the authors' public single-UAV SPSO code (MyCost.m: plain length, rounded DEM cells, "
        "45°-thresholded degrees) over their search space (SphericalToCart.m's fan of "
        "headings), for the 'spso' baseline on their problem.",
    )
    role_weights: RoleWeights = RoleWeights()
    smoothness: Smoothness = Smoothness()
    waypoints: int = Field(10, ge=1, le=LIMITS["waypoints"], description="K, free waypoints.")
    pso: PsoSettings = PsoSettings()
    initial_paths: dict[UavId, list[Point3]] | None = Field(
        None,
        max_length=LIMITS["uavs"],
        description="Replanning (GPSO): each listed UAV's waypoints of an earlier plan (start, "
        "K waypoints, target, as plan.json's uavs[].waypoints). They seed one particle of that "
        "UAV's swarms (the leader's, and its followers' games); every other particle is drawn as "
        "usual, so a small edit converges in a fraction of the work. Never flown as such.",
    )
    nu_ref_mps: float = Field(1.0, gt=0.0, le=100.0, description="ν_ref of Algorithm 4.")
    seed: int = Field(0, ge=0, lt=2**63)
    trials: int = Field(1, ge=1, le=LIMITS["trials"])

    # ----------------------------------------------------------------- derived views
    def uav_index(self) -> dict[str, int]:
        return {u.id: i for i, u in enumerate(self.uavs)}

    def root(self) -> Uav:
        return next(u for u in self.uavs if u.leader is None)

    def children(self, uav_id: str) -> list[str]:
        return [u.id for u in self.uavs if u.leader == uav_id]

    def below(self, uav_id: str) -> list[str]:
        """Every UAV under ``uav_id`` (its followers, theirs, ...), layer by layer."""
        out, layer = [], self.children(uav_id)
        while layer:
            out += layer
            layer = [c for m in layer for c in self.children(m)]
        return out

    def layer(self, uav_id: str) -> int:
        """The UAV's layer: 0 for the top leader, 1 for its followers, ..."""
        by_id = {u.id: u for u in self.uavs}
        lead, depth = by_id[uav_id].leader, 0
        while lead is not None:
            depth, lead = depth + 1, by_id[lead].leader
        return depth

    def weights_of(self, uav: Uav) -> CostWeights:
        if uav.weights is not None:
            return uav.weights
        return self.role_weights.leader if uav.role == "leader" else self.role_weights.follower

    def seeded_with(self, waypoints: Mapping[str, Sequence[Sequence[float]]]) -> Self | None:
        """This scenario with ``initial_paths`` from an earlier plan's waypoints (UAV id → its
        start, waypoints and target): those of the UAVs the two share, at this scenario's K;
        None when no UAV qualifies."""
        count = self.waypoints + 2
        paths = {
            u.id: [tuple(w) for w in waypoints[u.id]]
            for u in self.uavs
            if len(waypoints.get(u.id, ())) == count
        }
        return self.model_copy(update={"initial_paths": paths}) if paths else None

    def in_safety_mode(self, mode: SafetyMode) -> Self:
        """This scenario planned in the safety model ``mode`` (``safety.mode``)."""
        return self.model_copy(update={"safety": self.safety.model_copy(update={"mode": mode})})

    def reference_of(self, uav: Uav) -> Point3:
        ref = self.formation.reference
        return ref[uav.id] if ref is not None else uav.target

    # ----------------------------------------------------------------- semantic checks
    @model_validator(mode="after")
    def _check_semantics(self) -> Self:
        errors = [
            InitErrorDetails(
                type=PydanticCustomError("scenario", "{reason}", {"reason": reason}),
                loc=loc,
                input=None,
            )
            for loc, reason in self._problems()
        ]
        if errors:
            raise ValidationError.from_exception_data(type(self).__name__, errors)
        return self

    def _problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        yield from self._hierarchy_problems()
        yield from self._formation_problems()
        yield from self._endpoint_problems()
        yield from self._obstacle_name_problems()
        yield from self._cost_model_problems()
        yield from self._initial_path_problems()

    def _initial_path_problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        ids = {u.id for u in self.uavs}
        for uid, path in (self.initial_paths or {}).items():
            if uid not in ids:
                yield ("initial_paths", uid), f"no UAV {uid!r} in this scenario"
            elif len(path) != self.waypoints + 2:
                yield (
                    ("initial_paths", uid),
                    f"{len(path)} points; K + 2 = {self.waypoints + 2} expected (start, the K "
                    "waypoints, target)",
                )

    def _cost_model_problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        if self.cost_model != "authors":
            return
        if len(self.uavs) != 1:
            yield ("cost_model",), "the authors' cost plans one UAV (algorithm 'spso')"
        if self.safety.mode != "paper":
            yield (
                ("cost_model",),
                "the authors' cost has its own threat and terrain model: set the safety model "
                "to 'paper' (its plans are never field-safe by construction)",
            )

    def _hierarchy_problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        seen: dict[str, int] = {}
        for i, u in enumerate(self.uavs):
            if u.id in seen:
                yield ("uavs", i, "id"), f"UAV {seen[u.id] + 1} has the same id"
            seen.setdefault(u.id, i)
        ids = set(seen)
        for i, u in enumerate(self.uavs):
            if u.leader is not None and u.leader not in ids:
                yield ("uavs", i, "leader"), f"there is no UAV {u.leader!r} to follow"
            elif u.leader == u.id:
                yield ("uavs", i, "leader"), "a UAV cannot follow itself"
            if u.leader is None and u.role != "leader":
                yield (
                    ("uavs", i, "role"),
                    "must be 'leader' (a UAV without a leader is the top leader)",
                )
            if u.leader is not None and u.role != "follower":
                yield ("uavs", i, "role"), f"must be 'follower' (it follows {u.leader})"
        roots = [u.id for u in self.uavs if u.leader is None]
        if len(roots) != 1:
            yield (
                ("uavs",),
                f"exactly one UAV must have no leader; {len(roots)} have none: {', '.join(roots)}",
            )
        leader_of = {u.id: u.leader for u in self.uavs}
        for i, u in enumerate(self.uavs):
            chain, node = [u.id], u.leader
            while node is not None and node in leader_of and node not in chain:
                chain.append(node)
                node = leader_of[node]
            if node is not None and node == u.id:
                yield (
                    ("uavs", i, "leader"),
                    "a cycle in the hierarchy: " + " → ".join([*chain, node]),
                )

    def _formation_problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        ids = {u.id for u in self.uavs}
        edges = self.formation.edges
        seen: set[frozenset[str]] = set()
        for j, (a, b) in enumerate(edges):
            for end in (a, b):
                if end not in ids:
                    yield ("formation", "edges", j), f"there is no UAV {end!r}"
            if a == b:
                yield ("formation", "edges", j), "it joins a UAV to itself"
            if frozenset((a, b)) in seen:
                yield ("formation", "edges", j), "the same edge is listed twice"
            seen.add(frozenset((a, b)))
        for i, u in enumerate(self.uavs):
            if len(u.edge_weights) != len(edges):
                yield (
                    ("uavs", i, "edge_weights"),
                    f"{len(u.edge_weights)} weights for {len(edges)} formation edges",
                )
        ref = self.formation.reference
        if ref is not None and set(ref) != ids:
            missing, extra = sorted(ids - set(ref)), sorted(set(ref) - ids)
            yield (
                ("formation", "reference"),
                f"must name every UAV once: missing {missing}, unknown {extra}",
            )
        if len(self.uavs) > 1:
            groups = _components(ids, [(a, b) for a, b in edges if a in ids and b in ids])
            if len(groups) > 1:
                yield (
                    ("formation", "edges"),
                    "the formation graph is disconnected: "
                    + " | ".join(", ".join(sorted(g)) for g in groups),
                )

    def _endpoint_problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        band = self.altitude
        field_mode = self.safety.mode == "field"
        d_s = self.safety_clearance_m
        for i, u in enumerate(self.uavs):
            for field in ("start", "target"):
                x, y, z = getattr(u, field)
                loc = ("uavs", i, field)
                if not self.window.contains(x, y):
                    yield loc, f"({x}, {y}) is outside the map window"
                if not band.h_min_m <= z <= band.h_max_m:
                    yield (
                        loc,
                        f"height {z} m AGL is outside the altitude band "
                        f"[{band.h_min_m}, {band.h_max_m}]",
                    )
                for ob in self.obstacles:
                    d = math.hypot(x - ob.x, y - ob.y)
                    if d <= ob.radius_m + u.body_radius_m:
                        yield (
                            loc,
                            f"inside obstacle {ob.name!r} ({d:.2f} m from its centre, "
                            f"radius {ob.radius_m} m + body {u.body_radius_m} m)",
                        )
                    elif field_mode and d < ob.radius_m + u.body_radius_m + d_s:
                        yield (
                            loc,
                            f"within the safety clearance of obstacle {ob.name!r}: "
                            f"{d - ob.radius_m - u.body_radius_m:.2f} m from its surface, "
                            f"d_s is {d_s} m",
                        )
        if field_mode:
            yield from self._endpoint_separation_problems()

    def _endpoint_separation_problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        """Field mode: two UAVs whose starts (or targets) are closer than r_i + r_j + d_s break
        the separation on every path. Measured with heights above ground: exact on flat terrain;
        over a DEM the certificate measures true altitudes."""
        for field in ("start", "target"):
            for i, a in enumerate(self.uavs):
                for b in self.uavs[:i]:
                    d = math.dist(getattr(a, field), getattr(b, field))
                    need = a.body_radius_m + b.body_radius_m + self.safety_clearance_m
                    if d < need:
                        yield (
                            ("uavs", i, field),
                            f"{d:.2f} m from {b.id}'s {field}; the bodies and dₛ need {need:.2f} m",
                        )

    def _obstacle_name_problems(self) -> Iterator[tuple[tuple[str | int, ...], str]]:
        names: dict[str, int] = {}
        for k, ob in enumerate(self.obstacles):
            if ob.name in names:
                yield ("obstacles", k, "name"), "another obstacle has the same name"
            names.setdefault(ob.name, k)


def _components(nodes: set[str], edges: list[tuple[str, str]]) -> list[set[str]]:
    """Connected components of an undirected graph (small: at most LIMITS['uavs'] nodes)."""
    parent = {n: n for n in nodes}

    def find(n: str) -> str:
        while parent[n] != n:
            n = parent[n]
        return n

    for a, b in edges:
        parent[find(a)] = find(b)
    groups: dict[str, set[str]] = {}
    for n in nodes:
        groups.setdefault(find(n), set()).add(n)
    return sorted(groups.values(), key=lambda g: sorted(g))
