"""The local frame (x east, y north, metres) to WGS84 latitude/longitude, and altitude frames.

All geodesy is pyproj's:
- with a DEM whose CRS measures metres on the ground over the window (``placement``): local
  (x, y) = the DEM CRS's (E, N) minus the scenario's origin in that CRS, then the DEM's CRS →
  EPSG:4326 (Christmas Island: EPSG:28348);
- with any other DEM (degrees, Web Mercator, ...): the tangent plane at the origin, into which
  the planner's height grid is warped (``grid``), → EPSG:4326;
- without a DEM: a local tangent plane (east-north-up) at the scenario's geographic origin, as a
  PROJ pipeline (inverse topocentric → inverse geocentric → degrees).
``LocalFrame.crs`` names the same plane as a CRS for GDAL's warper (basemaps): the DEM's CRS, or
the ellipsoidal orthographic projection at the origin (``placement.tangent_crs``).
Altitudes: AMSL = ground + AGL; relative to home = AMSL − the ground under the UAV's start (its
launch point), which on flat ground is the AGL height itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
import rasterio
from pyproj import CRS, Transformer

from gpso.core.types import AltitudeFrame
from gpso.scenario import FlatTerrain, GeoOrigin, GeoTiffTerrain, MapWindow, Plan
from gpso.terrain import DemFolders, resolve_dem
from gpso.terrain.placement import place_dem, tangent_crs

__all__ = ["LocalFrame", "altitudes", "local_frame", "plan_to_geo"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LocalFrame:
    """Conversions between the scenario's local frame and WGS84 (degrees)."""

    to_geo: Transformer  # local (x, y) → (lon, lat)
    to_local: Transformer  # (lon, lat) → local (x, y)
    offset: tuple[float, float]  # added to local (x, y) before ``to_geo`` (the DEM origin)
    crs: CRS  # the plane of local (x, y) + offset, for GDAL (see the module's docstring)

    def geodetic(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[Array, Array]:
        """(lat_deg, lon_deg) of local points."""
        xs = np.asarray(x, dtype=np.float64) + self.offset[0]
        ys = np.asarray(y, dtype=np.float64) + self.offset[1]
        lon, lat = self.to_geo.transform(xs, ys)
        return np.asarray(lat), np.asarray(lon)

    def local(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[Array, Array]:
        """Local (x, y) of geodetic points."""
        e, n = self.to_local.transform(np.asarray(lon_deg), np.asarray(lat_deg))
        return np.asarray(e) - self.offset[0], np.asarray(n) - self.offset[1]


def _enu_pipeline(lat0: float, lon0: float, h0: float, inverse: bool) -> Transformer:
    steps = (
        f"+step +inv +proj=topocentric +ellps=WGS84 +lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r} "
        "+step +inv +proj=cart +ellps=WGS84 +step +proj=unitconvert +xy_in=rad +xy_out=deg"
    )
    if inverse:  # the same steps backwards
        steps = (
            "+step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r}"
        )
    return Transformer.from_pipeline(f"+proj=pipeline {steps}")


class Placed(Protocol):
    """What places a local frame on Earth: a Scenario, or the editor's cursor request."""

    @property
    def terrain(self) -> FlatTerrain | GeoTiffTerrain: ...
    @property
    def geo_origin(self) -> GeoOrigin: ...
    @property
    def window(self) -> MapWindow: ...


def local_frame(scenario: Placed, base_dir: DemFolders = None) -> LocalFrame:
    """The scenario's local frame: for a DEM in CRS units, its CRS or the tangent plane at its
    origin (``placement.place_dem``); else a local tangent plane at ``scenario.geo_origin``."""
    terrain = scenario.terrain
    if isinstance(terrain, GeoTiffTerrain) and terrain.units == "crs":
        with rasterio.open(resolve_dem(terrain.path, base_dir)) as ds:
            crs = CRS.from_user_input(ds.crs)
        placed = place_dem(crs, terrain.origin, scenario.window)
        return LocalFrame(
            Transformer.from_crs(placed.plane, "EPSG:4326", always_xy=True),
            Transformer.from_crs("EPSG:4326", placed.plane, always_xy=True),
            placed.offset,
            placed.plane,
        )
    if isinstance(terrain, GeoTiffTerrain):
        raise ValueError("a map in DEM pixel units has no geographic frame")
    o = scenario.geo_origin
    return LocalFrame(
        _enu_pipeline(o.lat_deg, o.lon_deg, o.alt_m, inverse=False),
        _enu_pipeline(o.lat_deg, o.lon_deg, o.alt_m, inverse=True),
        (0.0, 0.0),
        tangent_crs(o),
    )


def altitudes(z_agl: Array, ground: Array, home_ground: float, frame: AltitudeFrame) -> Array:
    """Altitudes of one UAV's waypoints in ``frame``: above the launch point's ground
    (``relative``), above the terrain under each point (``terrain``), or above sea level."""
    amsl = np.asarray(ground) + np.asarray(z_agl)
    if frame == "amsl":
        return amsl
    if frame == "terrain":
        return np.asarray(z_agl, dtype=np.float64)
    return amsl - home_ground


def plan_to_geo(plan: Plan, base_dir: DemFolders = None) -> Plan:
    """The plan with every UAV's ``geo`` filled: [lat_deg, lon_deg, alt_amsl_m] per waypoint."""
    frame = local_frame(plan.scenario, base_dir)
    uavs = []
    for u in plan.uavs:
        pts = np.asarray(u.waypoints, dtype=np.float64)
        lat, lon = frame.geodetic(pts[:, 0], pts[:, 1])
        alt = np.asarray(u.ground) + pts[:, 2]
        geo = [(float(a), float(b), float(c)) for a, b, c in zip(lat, lon, alt, strict=True)]
        uavs.append(u.model_copy(update={"geo": geo}))
    return plan.model_copy(update={"uavs": uavs})
