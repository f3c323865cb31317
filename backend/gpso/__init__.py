"""gpso-gcs: cooperative formation path planning for several UAVs (GPSO) and ground control.

The planner follows "Game Theory-based Optimal Cooperative Path Planning for Multiple UAVs":
formation path planning as a Stackelberg–Nash game solved by hierarchical spherical-vector PSO.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("gpso-gcs")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0"

__all__ = ["__version__"]
