"""Where a DEM's local frame is, and whether its CRS measures metres on the ground there.

The planner's x, y are metres on the ground whatever the DEM's CRS. A projected CRS in metres is
kept as it is (local x, y = its easting, northing minus the scenario's origin) only where its
scale factors over the map window, meridional and parallel (pyproj ``get_factors``), are within
``SCALE_TOLERANCE`` of 1: a UTM or MGA zone near its central meridian is (0.9996). Its grid
north differs from true north by the meridian convergence, which is reported (lengths and
clearances do not depend on it; exports go through the CRS itself). Any other CRS, geographic
degrees (SRTM, Copernicus GLO-30), Web Mercator (scale 1/cos φ: 2 at 60° N), a national grid far
from its origin, is warped by GDAL (bilinear) into the tangent plane at the scenario's origin,
the frame flat maps use: its scale is 1 within 1e-6 over 10 km.

``origin`` is always in the DEM's own CRS (easting, northing; longitude, latitude for degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pyproj import CRS, Geod, Proj, Transformer

from gpso.scenario import GeoOrigin, MapWindow

__all__ = [
    "SCALE_TOLERANCE",
    "Placement",
    "cell_sides_m",
    "cell_size_m",
    "place_dem",
    "tangent_crs",
]

#: How far from 1 a projected CRS's scale may be over the window for it to be planned in as is.
SCALE_TOLERANCE = 1e-3

_GEOD = Geod(ellps="WGS84")


@dataclass(frozen=True)
class Placement:
    """A DEM's local frame: the plane local (x, y) + ``offset`` are coordinates of (``plane``),
    whether that is the DEM's own CRS (``native``), and what was measured to decide."""

    dem_crs: CRS
    plane: CRS
    offset: tuple[float, float]
    native: bool
    origin_lat_lon: tuple[float, float]
    #: The scale factors farthest from 1 over the window (meridional, parallel); None for a CRS
    #: that is not projected.
    scale: tuple[float, float] | None
    #: Grid north minus true north at the origin (degrees); 0 for the tangent plane.
    convergence_deg: float

    def describe(self) -> str:
        """One sentence for the DEM's summary."""
        name = self.dem_crs.name
        if self.native:
            m, p = self.scale or (1.0, 1.0)
            return (
                f"planned in {name} itself: its scale over the window is {m:.5f} (meridional) "
                f"and {p:.5f} (parallel), within {SCALE_TOLERANCE:g} of 1; grid north is "
                f"{self.convergence_deg:+.3f}° from true north"
            )
        why = (
            "its coordinates are degrees"
            if not self.dem_crs.is_projected
            else f"its scale over the window reaches {_worst(self.scale):.4f}"
            if self.scale
            else "its units are not metres"
        )
        lat, lon = self.origin_lat_lon
        return (
            f"warped from {name} ({why}) into the tangent plane at {lat:.6f}°, {lon:.6f}°: "
            "x, y are metres on the ground"
        )


def _worst(scale: tuple[float, float] | None) -> float:
    if scale is None:
        return math.nan
    return max(scale, key=lambda k: abs(k - 1.0))


def tangent_crs(o: GeoOrigin) -> CRS:
    """The tangent plane at ``o`` as a CRS: the orthographic projection of the WGS84 ellipsoid
    grown by the origin's height, whose east/north are the topocentric ones of points at that
    height (within 1 cm over 10 km; tests/terrain/test_frame.py)."""
    a, b = 6378137.0 + o.alt_m, 6356752.314245179 + o.alt_m
    return CRS.from_proj4(
        f"+proj=ortho +lat_0={o.lat_deg!r} +lon_0={o.lon_deg!r} +a={a!r} +b={b!r} +units=m"
    )


def place_dem(crs: CRS, origin: tuple[float, float], window: MapWindow) -> Placement:
    """The local frame of a DEM in ``crs`` whose local origin is ``origin`` (DEM CRS), for
    ``window``: the DEM's CRS where it measures metres there, else the tangent plane at the
    origin (see the module's docstring)."""
    to_geo = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    lon0, lat0 = to_geo.transform(*origin)
    if not (math.isfinite(lon0) and math.isfinite(lat0) and abs(lat0) <= 90 and abs(lon0) <= 180):
        x, y = origin
        raise ValueError(
            f"the origin ({x:g}, {y:g}) is outside what {crs.name} can place on Earth: it is "
            f"in the DEM's CRS ({'degrees' if crs.is_geographic else 'its easting, northing'})"
        )
    metres = crs.is_projected and (crs.axis_info[0].unit_name or "").lower() in (
        "metre",
        "meter",
    )
    scale: tuple[float, float] | None = None
    convergence = 0.0
    if crs.is_projected:
        proj = Proj(crs)
        ox, oy = origin
        xs = [ox + x for x in (window.x_min_m, window.x_max_m)]
        ys = [oy + y for y in (window.y_min_m, window.y_max_m)]
        corners = [(x, y) for x in xs for y in ys] + [(sum(xs) / 2, sum(ys) / 2)]
        lons, lats = to_geo.transform([c[0] for c in corners], [c[1] for c in corners])
        f = proj.get_factors(lons, lats)
        scale = (
            _worst(tuple(f.meridional_scale)),  # type: ignore[arg-type]
            _worst(tuple(f.parallel_scale)),  # type: ignore[arg-type]
        )
        convergence = float(proj.get_factors(lon0, lat0).meridian_convergence)
    native = metres and scale is not None and max(abs(k - 1.0) for k in scale) <= SCALE_TOLERANCE
    if native:
        return Placement(crs, crs, origin, True, (lat0, lon0), scale, convergence)
    plane = tangent_crs(GeoOrigin(lat_deg=lat0, lon_deg=lon0, alt_m=0.0))
    return Placement(crs, plane, (0.0, 0.0), False, (lat0, lon0), scale, 0.0)


def cell_sides_m(
    crs: CRS, transform_a: float, transform_e: float, at: tuple[float, float]
) -> tuple[float, float]:
    """A DEM cell's east and north sides at ``at`` (DEM CRS) in metres on the ground, measured
    geodesically."""
    to_geo = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    x, y = at
    lon, lat = to_geo.transform([x, x + transform_a, x], [y, y, y + transform_e])
    _, _, east = _GEOD.inv(lon[0], lat[0], lon[1], lat[1])
    _, _, north = _GEOD.inv(lon[0], lat[0], lon[2], lat[2])
    return float(east), float(north)


def cell_size_m(crs: CRS, transform_a: float, transform_e: float, at: tuple[float, float]) -> float:
    """The shorter side of a DEM cell at ``at`` in metres on the ground: the warped grid's."""
    return min(cell_sides_m(crs, transform_a, transform_e, at))
