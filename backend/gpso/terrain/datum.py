"""The DEM's vertical datum: heights above mean sea level, as the missions' AMSL frame and the
autopilots use them.

- A 3-D geographic CRS (EPSG:4979 and the like: heights on the ellipsoid, as LiDAR and
  GNSS-derived DEMs come) is converted to heights above the EGM96 geoid through PROJ
  (EPSG:4979 → EPSG:4326+5773, the geoid grid us_nga_egm96_15.tif or its older name
  egm96_15.gtx). The grid comes with Debian's ``proj-data`` (/usr/share/proj, added to
  pyproj's search path here) or is put in pyproj's data directory; without it the DEM is
  refused, naming the grid. The geoid differs from the ellipsoid by −107 to +85 m on Earth.
- A compound CRS with a vertical part (EGM96, EGM2008, AHD, NAVD88 heights, …) is above a
  geoid already: taken as it is.
- No vertical CRS declared: taken as AMSL, and the DEM's summary says so.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt
import pyproj
from pyproj import CRS, Transformer

__all__ = ["GEOID_GRID", "Vertical", "describe", "ellipsoidal_to_amsl", "vertical_datum"]

Array = npt.NDArray[np.float64]

#: What PROJ needs to turn ellipsoidal heights into AMSL ones.
GEOID_GRID = "us_nga_egm96_15.tif (or egm96_15.gtx)"
#: Where Debian's proj-data puts PROJ's grids.
_DEBIAN_GRIDS = Path("/usr/share/proj")

Vertical = Literal["ellipsoidal", "geoid", "undeclared"]


def vertical_datum(crs: CRS) -> Vertical:
    """What the DEM's heights are measured from, as its CRS declares it."""
    if crs.is_compound:
        return "geoid"
    if crs.is_geographic and len(crs.axis_info) == 3:
        return "ellipsoidal"
    return "undeclared"


def describe(crs: CRS) -> str:
    """One sentence for the DEM's summary."""
    return {
        "ellipsoidal": "heights on the WGS84 ellipsoid, converted to AMSL with the EGM96 geoid",
        "geoid": f"heights above the geoid ({crs.sub_crs_list[-1].name})"
        if crs.is_compound
        else "heights above the geoid",
        "undeclared": "no vertical datum declared: heights taken as AMSL",
    }[vertical_datum(crs)]


@cache
def _to_geoid() -> Transformer:
    if _DEBIAN_GRIDS.is_dir() and str(_DEBIAN_GRIDS) not in pyproj.datadir.get_data_dir():
        pyproj.datadir.append_data_dir(str(_DEBIAN_GRIDS))
    return Transformer.from_crs("EPSG:4979", "EPSG:4326+5773", always_xy=True)


def ellipsoidal_to_amsl(lon: Array, lat: Array, h: Array) -> Array:
    """Ellipsoidal heights (m) at lon/lat (degrees) as heights above the EGM96 geoid;
    ValueError naming the grid if PROJ has not got it."""
    _, _, amsl = _to_geoid().transform(lon, lat, h)
    out = np.asarray(amsl, dtype=np.float64)
    if not np.all(np.isfinite(out)) or np.array_equal(out, np.asarray(h, dtype=np.float64)):
        raise ValueError(
            "the DEM's heights are on the ellipsoid (its CRS is 3-D geographic); turning them "
            f"into AMSL needs PROJ's EGM96 geoid grid {GEOID_GRID}, which is not installed: "
            "apt install proj-data, or copy it into pyproj's data directory "
            f"({pyproj.datadir.get_data_dir()})"
        )
    return out
