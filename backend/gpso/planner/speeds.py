"""Speed profiles (Algorithm 4): every UAV flies segment k in the same time T_k."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["segment_lengths", "speed_profiles"]


def segment_lengths(pts: npt.NDArray[np.float64], gnd: npt.NDArray[np.float64]) -> np.ndarray:
    """True 3-D segment lengths l_n(k), (S, K+1), with altitude = ground + z_agl."""
    xyz = pts.copy()
    xyz[..., 2] += gnd
    lengths: npt.NDArray[np.float64] = np.linalg.norm(np.diff(xyz, axis=1), axis=2)
    return lengths


def speed_profiles(
    lengths: npt.NDArray[np.float64], nu_ref_mps: float
) -> tuple[np.ndarray, np.ndarray]:
    """(T_k (K+1,), ν_n(k) (S, K+1)): T_k = max_n l_n(k) / ν_ref, ν_n(k) = l_n(k) / T_k.

    A segment that no UAV moves along takes no time and every speed on it is 0.
    """
    times = lengths.max(axis=0) / nu_ref_mps
    speeds = np.divide(lengths, times, out=np.zeros_like(lengths), where=times > 0)
    return times, speeds
