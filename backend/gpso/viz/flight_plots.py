"""The flight report as a picture (the paper's Figs. 11–13 for a flown formation): the flown
tracks over the planned paths, each UAV's tracking error against the timed plan over time, the
flown horizontal speed against the planned profile, and the arrival spread per waypoint.

Headless (Agg), one PNG, from ``FlightReport.series`` alone.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from gpso.safety.flight_report import FlightReport
from gpso.scenario import Plan

__all__ = ["plot_flight"]


def plot_flight(plan: Plan, report: FlightReport, path: Path, simulated: bool = False) -> Path:
    """Write the report's picture to ``path`` (PNG); ``simulated`` says so in the title."""
    fig, axes = plt.subplots(2, 2, figsize=(13, 10.5), layout="constrained")
    ax_map, ax_err, ax_speed, ax_sync = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    colors = [plt.get_cmap("tab10")(i) for i in range(10)]
    sc = plan.scenario
    for ob in sc.obstacles:
        ax_map.add_patch(Circle((ob.x, ob.y), ob.radius_m, color="firebrick", alpha=0.5))
    for n, u in enumerate(plan.uavs):
        c = colors[n % 10]
        pts = np.asarray(u.waypoints)
        ax_map.plot(pts[:, 0], pts[:, 1], "--o", color=c, ms=3, lw=1, alpha=0.7)
        s = report.series.get(u.id)
        if s:
            ax_map.plot(s["x"], s["y"], "-", color=c, lw=1.6, label=f"{u.id} flown")
            ax_err.plot(s["t"], s["error"], color=c, lw=1.2, label=u.id)
            ax_speed.plot(s["flown_t"], s["speed"], color=c, lw=1.2, label=f"{u.id} flown")
            ax_speed.plot(s["flown_t"], s["planned_speed"], color=c, lw=1, ls="--", alpha=0.8)
    w = sc.window
    kind = "simulated flight" if simulated else "flight"
    ax_map.set(
        xlim=(w.x_min_m, w.x_max_m),
        ylim=(w.y_min_m, w.y_max_m),
        aspect="equal",
        xlabel="x east (m)",
        ylabel="y north (m)",
        title=f"{sc.name}: flown tracks (solid) over the plan (dashed) — {kind}",
    )
    ax_map.legend(fontsize=8, loc="upper left")
    rms = ", ".join(
        f"{r.uav} {r.rms_error_m:.2f} m" for r in report.uavs if r.rms_error_m is not None
    )
    ax_err.set(
        xlabel="mission time (s)",
        ylabel="distance to the timed place (m)",
        title=f"Tracking error, timed plan (RMS {rms})",
    )
    ax_err.grid(True, alpha=0.3)
    ax_err.legend(fontsize=8)
    ax_speed.set(
        xlabel="mission time (s)",
        ylabel="horizontal speed (m/s)",
        title="Flown speed (solid) against the planned profile (dashed)",
    )
    ax_speed.grid(True, alpha=0.3)
    ax_speed.legend(fontsize=8)
    spread = [np.nan if s is None else s for s in report.arrival_spread_s]
    ax_sync.bar(np.arange(1, len(spread) + 1), spread, color="steelblue")
    skew = "—" if report.start_skew_s is None else f"{report.start_skew_s:.3f} s"
    ax_sync.set(
        xlabel="waypoint k",
        ylabel="latest − earliest arrival (s)",
        title=f"Arrival spread per waypoint (start skew {skew})",
    )
    ax_sync.grid(True, axis="y", alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
