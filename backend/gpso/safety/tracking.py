"""Where the timed plan says each UAV is now, and how far a flown position is from it.

The plan's timed motion (Algorithm 4: every UAV flies leg k in the shared T_k) is piecewise
linear in time: before it leaves (t < 0) a UAV waits on its start, after the last leg on its
target. A flown position is compared with it along the UAV's own path:

- **cross-track**: the distance from the position to the UAV's planned path (its nearest
  point, looked for on the legs around the one the timetable is on, so that a path that
  crosses itself is not read as a jump);
- **along-track**: how far that nearest point is ahead of (+) or behind (−) the timed place,
  measured along the path;
- **ahead**: the same in time, seconds ahead of (+) or behind (−) the timetable.

Pure NumPy on plain arrays: the live view, the flight report and the tests use the same
functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["Deviation", "TimedMotion"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Deviation:
    """One UAV's flown position against the timed plan."""

    cross_m: float
    along_m: float
    ahead_s: float
    planned: Array  # (3,) where the timetable says it is


class TimedMotion:
    """The timed plan of every UAV: ``xyz`` (S, K+2, 3) true-altitude waypoints in the local
    frame, ``times`` (K+1,) the shared leg times."""

    def __init__(self, xyz: Array, times: Array) -> None:
        self.xyz = np.asarray(xyz, dtype=np.float64)
        self.clock = np.concatenate([[0.0], np.cumsum(np.asarray(times, dtype=np.float64))])
        legs = np.linalg.norm(np.diff(self.xyz, axis=1), axis=2)  # (S, K+1)
        self.arc = np.concatenate([np.zeros((self.xyz.shape[0], 1)), np.cumsum(legs, 1)], 1)

    @property
    def duration_s(self) -> float:
        return float(self.clock[-1])

    def at(self, t: float) -> Array:
        """Every UAV's timed position at mission time ``t`` (S, 3)."""
        return np.stack(
            [
                [np.interp(t, self.clock, self.xyz[n, :, c]) for c in range(3)]
                for n in range(len(self.xyz))
            ]
        )

    def leg_at(self, t: float) -> int:
        """The leg the timetable is on at ``t`` (0 before the start, the last after the end)."""
        k = int(np.searchsorted(self.clock, t, side="right")) - 1
        return min(max(k, 0), self.clock.size - 2)

    def deviation(self, n: int, t: float, pos: Array) -> Deviation:
        """UAV ``n`` at ``pos`` (3,) at mission time ``t`` against its timed place."""
        pts = self.xyz[n]
        k = self.leg_at(t)
        lo, hi = max(k - 1, 0), min(k + 2, pts.shape[0] - 1)
        a, d = pts[lo:hi], pts[lo + 1 : hi + 1] - pts[lo:hi]
        dd = np.einsum("ij,ij->i", d, d)
        s = np.clip(
            np.divide(np.einsum("ij,ij->i", pos - a, d), dd, out=np.zeros_like(dd), where=dd > 0),
            0.0,
            1.0,
        )
        feet = a + s[:, None] * d
        dist = np.linalg.norm(feet - pos, axis=1)
        j = int(np.argmin(dist))
        flown_arc = float(self.arc[n, lo + j] + s[j] * np.sqrt(dd[j]))
        planned_arc = float(np.interp(t, self.clock, self.arc[n]))
        # the time the timetable is at the flown arc length (a path's arc grows with time)
        flown_t = float(np.interp(flown_arc, self.arc[n], self.clock))
        planned_t = min(max(t, 0.0), self.duration_s)
        return Deviation(
            cross_m=float(dist[j]),
            along_m=flown_arc - planned_arc,
            ahead_s=flown_t - planned_t,
            planned=np.array([np.interp(t, self.clock, pts[:, c]) for c in range(3)]),
        )
