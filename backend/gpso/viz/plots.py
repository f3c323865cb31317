"""A picture of a plan: paths over the terrain, convergence (Fig. 6), FFI (eq. 25), speeds,
and for multi-trial runs the histograms of final costs (Fig. 7).

Headless (Agg); one PNG, so a plan can be judged at a glance.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LightSource
from matplotlib.patches import Circle

from gpso.scenario import Plan
from gpso.terrain import HeightGrid

__all__ = ["plot_gap_histograms", "plot_plan"]


def _finite(values: list[float]) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)


def plot_plan(plan: Plan, grid: HeightGrid, path: Path) -> Path:
    """Write the plan's picture to ``path`` (PNG)."""
    sc = plan.scenario
    trials = plan.trials or []
    cols = 3 if trials else 2
    fig, axes = plt.subplots(2, cols, figsize=(6.5 * cols, 11), layout="constrained")
    ax_map, ax_conv = axes[0, 0], axes[0, 1]
    ax_ffi, ax_speed = axes[1, 0], axes[1, 1]
    colors = [plt.get_cmap("tab10")(i) for i in range(10)]

    w = sc.window
    if grid.heights.shape[0] > 2:
        ls = LightSource(azdeg=315, altdeg=45)
        shade = ls.hillshade(grid.heights, vert_exag=2.0, dx=grid.dx, dy=grid.dy)
        extent = (
            grid.x0 - grid.dx / 2,
            grid.x0 + (grid.heights.shape[1] - 0.5) * grid.dx,
            grid.y0 - grid.dy / 2,
            grid.y0 + (grid.heights.shape[0] - 0.5) * grid.dy,
        )
        ax_map.imshow(shade, cmap="gray", origin="lower", extent=extent, alpha=0.6)
        cs = ax_map.contour(
            grid.x0 + np.arange(grid.heights.shape[1]) * grid.dx,
            grid.y0 + np.arange(grid.heights.shape[0]) * grid.dy,
            grid.heights,
            levels=10,
            colors="sienna",
            linewidths=0.5,
            alpha=0.7,
        )
        ax_map.clabel(cs, fontsize=6, fmt="%.0f m")
    else:
        ax_map.grid(True, alpha=0.3)
    ring = sc.safety_clearance_m + max(u.body_radius_m for u in sc.uavs)
    for ob in sc.obstacles:
        ax_map.add_patch(Circle((ob.x, ob.y), ob.radius_m, color="firebrick", alpha=0.6))
        ax_map.add_patch(
            Circle((ob.x, ob.y), ob.radius_m + ring, fill=False, ls="--", color="firebrick")
        )
    pts = np.array([u.waypoints for u in plan.uavs])
    for n, u in enumerate(plan.uavs):
        c = colors[n % len(colors)]
        ax_map.plot(pts[n, :, 0], pts[n, :, 1], "-o", color=c, ms=3, lw=1.5, label=u.id)
        ax_map.plot(*pts[n, 0, :2], "s", color=c, ms=7)
        ax_map.plot(*pts[n, -1, :2], "*", color=c, ms=11)
        for k in range(1, pts.shape[1] - 1):
            ax_map.annotate(
                str(k),
                pts[n, k, :2],
                fontsize=6,
                color=c,
                xytext=(2, 2),
                textcoords="offset points",
            )
    ids = [u.id for u in plan.uavs]
    for a, b in sc.formation.edges:
        ia, ib = ids.index(a), ids.index(b)
        for k in range(0, pts.shape[1], max(1, pts.shape[1] // 4)):
            ax_map.plot(pts[[ia, ib], k, 0], pts[[ia, ib], k, 1], color="gray", lw=0.6, alpha=0.6)
    ax_map.set(
        xlim=(w.x_min_m, w.x_max_m),
        ylim=(w.y_min_m, w.y_max_m),
        aspect="equal",
        xlabel="x east (m)",
        ylabel="y north (m)",
    )
    status = "feasible" if plan.feasible else "INFEASIBLE"
    ax_map.set_title(
        f"{sc.name} — {plan.algorithm}, seed {plan.seed}: {status}, "
        f"total {plan.metrics.total_length_m:.1f} m"
    )
    ax_map.legend(loc="upper left", fontsize=8)

    h = plan.history
    if plan.algorithm == "gpso":
        ax_conv.semilogy(_finite(h.leader), color=colors[0], lw=2, label="leader (outer)")
        for n, (fid, values) in enumerate(h.followers.items(), start=1):
            ax_conv.semilogy(
                _finite(values), color=colors[n % 10], label=f"{fid} (at leader's best)"
            )
        for n, (fid, values) in enumerate(h.inner.items(), start=1):
            ax_conv.semilogy(_finite(values), ls=":", color=colors[n % 10], label=f"{fid} (inner)")
    else:  # a baseline: each run's own best cost (one per UAV, or the one virtual UAV)
        only = "centroid" if plan.algorithm == "rigid" else plan.uavs[0].id
        for n, (uid, values) in enumerate((h.followers or {only: h.leader}).items()):
            ax_conv.semilogy(_finite(values), color=colors[n % 10], label=uid)
    ax_conv.set(xlabel="iteration", ylabel="best cost", title="Convergence of cost values")
    ax_conv.grid(True, which="both", alpha=0.3)
    ax_conv.legend(fontsize=8)

    for n, u in enumerate(plan.uavs):
        ax_ffi.plot(u.ffi, "-o", ms=3, color=colors[n % 10], label=u.id)
    ax_ffi.set(
        xlabel="waypoint k",
        ylabel="FFI ξ_n(k)",
        title=f"Formation flexibility index (max {plan.metrics.max_ffi:.3f})",
    )
    ax_ffi.grid(True, alpha=0.3)
    ax_ffi.legend(fontsize=8)

    edges = np.concatenate([[0.0], np.cumsum(plan.segment_times)])
    for n, u in enumerate(plan.uavs):
        ax_speed.stairs(u.segment_speeds, edges, color=colors[n % 10], lw=1.5, label=u.id)
    ax_speed.set(
        xlabel="time (s)",
        ylabel="speed (m/s)",
        title=f"Speed profiles (Algorithm 4, ν_ref = {sc.nu_ref_mps} m/s)",
    )
    top = max((max(u.segment_speeds) for u in plan.uavs if u.segment_speeds), default=1.0)
    ax_speed.set_ylim(0, max(top, sc.nu_ref_mps) * 1.1 if math.isfinite(top) else None)
    ax_speed.grid(True, alpha=0.3)
    ax_speed.legend(fontsize=8)

    if trials:
        _trial_histograms(plan, axes[0, 2], axes[1, 2], colors)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _trial_histograms(plan: Plan, ax_leader: Axes, ax_followers: Axes, colors: list[Any]) -> None:
    """Fig. 7: the final costs of every trial, the leader's and the followers'."""
    trials = plan.trials or []
    feasible = [t for t in trials if t.feasible]
    leader = plan.root.id
    ax_leader.hist([t.costs[leader] for t in feasible], bins=15, color=colors[0])
    ax_leader.set(
        xlabel="final cost",
        ylabel="trials",
        title=f"{leader}: final cost over {len(trials)} trials ({len(feasible)} feasible)",
    )
    followers = [u for u in plan.uavs if u.id != leader]
    # One set of bins for every follower: with bins of its own, a follower whose costs barely
    # vary gets bars too narrow to see beside another's wide range.
    costs = {u.id: [t.costs[u.id] for t in feasible] for u in followers}
    edges = np.histogram_bin_edges([c for cs in costs.values() for c in cs] or [0.0], 30).tolist()
    for n, u in enumerate(followers, start=1):
        ax_followers.hist(costs[u.id], bins=edges, alpha=0.6, color=colors[n % 10], label=u.id)
    ax_followers.set(xlabel="final cost", ylabel="trials", title="Followers' final costs")
    if len(plan.uavs) > 1:
        ax_followers.legend(fontsize=8)


def plot_gap_histograms(gaps: dict[str, dict[str, list[float]]], target: float, path: Path) -> Path:
    """One panel per scenario: each follower's ε-Nash gap over the seeds, as a share of its cost
    (``gaps[scenario][follower]`` fractions), with the target as a line."""
    fig, axes = plt.subplots(1, len(gaps), figsize=(4.2 * len(gaps), 3.2), squeeze=False)
    for ax, (name, per) in zip(axes[0], gaps.items(), strict=True):
        for n, (fid, values) in enumerate(per.items(), start=1):
            ax.hist(
                np.array(values) * 100,
                bins=12,
                alpha=0.6,
                color=plt.get_cmap("tab10")(n % 10),
                label=fid,
            )
        ax.axvline(target * 100, color="black", linestyle="--", linewidth=1, label="target")
        seeds = max((len(v) for v in per.values()), default=0)
        ax.set(
            xlabel="gap (% of the follower's cost)", ylabel="seeds", title=f"{name} ({seeds} seeds)"
        )
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
