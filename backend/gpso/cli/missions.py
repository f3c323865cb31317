"""``gpso export``, ``gpso vehicles`` and ``gpso upload``: a plan's missions as files or to the
fleet, through the one release path (gpso.vehicle.release), and the vehicles' readiness."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer
from rich.table import Table

from gpso.cli.app import app, console, out
from gpso.core.types import AltitudeFrame, Autopilot
from gpso.scenario import Plan

if TYPE_CHECKING:
    from gpso.vehicle.layout import MissionSettings
    from gpso.vehicle.probe import VehicleState
    from gpso.vehicle.release import Fleet, Release


def _released(
    plan: Plan,
    settings: MissionSettings,
    accept_risk: bool,
    accept_outdated: bool,
    fleet: Fleet | None = None,
) -> Release:
    """The one release path (gpso.vehicle.release): refused with exit 2 naming every reason, or
    with ``--accept-risk`` / ``--accept-outdated`` on, saying what was accepted."""
    from gpso.core.settings import Folders
    from gpso.vehicle.release import (
        ArmedVehicles,
        FleetMismatch,
        NotCertified,
        OutOfDate,
        release,
    )

    try:
        out = release(
            plan,
            settings,
            accept_risk=accept_risk,
            fleet=fleet,
            base_dir=Folders().dem_folders,
            accept_outdated=accept_outdated,
        )
    except OutOfDate as e:
        for d in e.differences:
            console.print(f"[red]refused[/red] out of date: {d}")
        console.print("nothing was written or sent; replan, or --accept-outdated overrides")
        raise typer.Exit(2) from None
    except FleetMismatch as e:
        for p in e.problems:
            console.print(f"[red]refused[/red] {p}")
        raise typer.Exit(2) from None
    except ArmedVehicles as e:
        console.print(f"[red]refused[/red] {e}")
        console.print("give --allow-armed twice to upload to an armed vehicle")
        raise typer.Exit(2) from None
    except NotCertified as e:
        for r in e.refusals:
            console.print(f"[red]refused[/red] {r.what}: {r.message}")
        console.print("nothing was written or sent; --accept-risk overrides (at your risk)")
        raise typer.Exit(2) from None
    for d in out.outdated:
        console.print(f"[yellow]out of date, sent anyway[/yellow] {d}")
    for r in out.accepted:
        console.print(f"[yellow]risk accepted[/yellow] {r.what}: {r.message}")
    return out


End = Annotated[
    Literal["hold", "land", "rtl"],
    typer.Option(
        help="How each mission ends: hold over the target, land there, or return to launch "
        "(which the safety certificate does not cover: it says so)."
    ),
]
AcceptOutdated = Annotated[
    bool,
    typer.Option(
        "--accept-outdated",
        help="Go on although the plan's terrain no longer reads as when it was planned (a DEM "
        "file replaced), or the plan is older than plans' fingerprints: the reasons are "
        "printed as warnings.",
    ),
]
AcceptRisk = Annotated[
    bool,
    typer.Option(
        "--accept-risk",
        help="Go on although the plan is not certified field-safe (paper mode, or a failing "
        "margin): the reasons are printed as warnings.",
    ),
]


@app.command()
def export(
    plan_file: Annotated[Path, typer.Argument(help="A plan.json (gpso plan --out).")],
    fmt: Annotated[
        Literal["plan", "wpl", "zip"], typer.Option("--format", help="File format.")
    ] = "plan",
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the files.")] = Path("."),
    autopilot: Annotated[Autopilot, typer.Option()] = "ardupilot",
    altitude_frame: Annotated[AltitudeFrame, typer.Option()] = ("relative"),
    end: End = "land",
    accept_risk: AcceptRisk = False,
    accept_outdated: AcceptOutdated = False,
) -> None:
    """Write each UAV's mission: QGroundControl .plan, QGC WPL 110 text, or a zip of both.

    Only for a plan certified field-safe, unless --accept-risk."""
    from gpso.vehicle.files import to_qgc_plan, to_wpl, zip_missions
    from gpso.vehicle.layout import MissionSettings

    try:
        plan = Plan.model_validate_json(plan_file.read_text())
    except (OSError, ValueError) as e:
        console.print(f"[red]error[/red] {plan_file}: {e}")
        raise typer.Exit(2) from None
    try:
        settings = MissionSettings(autopilot=autopilot, altitude_frame=altitude_frame, end=end)
    except ValueError as e:
        console.print(f"[red]error[/red] {_first_error(e)}")
        raise typer.Exit(2) from None
    missions = _released(plan, settings, accept_risk, accept_outdated).missions
    out_dir.mkdir(parents=True, exist_ok=True)
    for m in missions:
        for w in m.warnings:
            console.print(f"[yellow]warning[/yellow] {w}")
    if fmt == "zip":
        path = out_dir / f"{plan.scenario.name}-missions.zip"
        path.write_bytes(zip_missions(missions, settings))
        out.print(f"wrote {path}")
        return
    for m in missions:
        if fmt == "plan":
            path = out_dir / f"{m.uav_id}.plan"
            path.write_text(json.dumps(to_qgc_plan(m, settings), indent=2))
        else:
            path = out_dir / f"{m.uav_id}.waypoints"
            path.write_text(to_wpl(m))
        out.print(f"wrote {path} ({len(m.items)} items)")


@app.command()
def vehicles(
    vehicle: Annotated[
        list[str], typer.Option(help="UAV=CONNECTION@SYSID, e.g. leader=udpout:127.0.0.1:14551@1")
    ],
    listen: Annotated[float, typer.Option(help="Seconds to listen to each link.")] = 3.0,
    terrain_for: Annotated[
        Path | None,
        typer.Option(
            "--terrain-for",
            help="A plan.json: serve each ArduPilot vehicle that plan's terrain while listening "
            "and say how much of its terrain-frame mission's terrain it has.",
        ),
    ] = None,
) -> None:
    """Which vehicles answer, and whether each is ready for an upload (exit 1 if one is not)."""
    from gpso.vehicle.link import Vehicle
    from gpso.vehicle.probe import probe_all
    from gpso.vehicle.release import terrain_asks

    try:
        fleet = [Vehicle.parse(v) for v in vehicle]
        asks = None
        if terrain_for is not None:
            try:
                text = terrain_for.read_text()
            except OSError as e:
                raise ValueError(f"--terrain-for {terrain_for.name}: {e.strerror}") from None
            asks = terrain_asks(Plan.model_validate_json(text), terrain_for.parent)
    except ValueError as e:
        console.print(f"[red]error[/red] {e}", soft_wrap=True)
        raise typer.Exit(2) from None
    t = Table(title="Vehicles")
    cols = ("UAV", "system", "autopilot", "type", "armed", "GPS", "home", "battery", "mission")
    for col in (*cols, "ready"):
        t.add_column(col)
    states = probe_all(fleet, listen, terrain=asks)
    for s in states:
        gps = "—" if s.gps_fix is None else f"fix {s.gps_fix}, {s.satellites} sats"
        battery = "—" if s.battery_percent is None else f"{s.battery_percent} %"
        mission = _mission_held(s)
        ready = "[green]ready[/green]" if s.ready else "[red]not ready[/red]"
        t.add_row(
            s.uav_id,
            str(s.system_id),
            s.autopilot or "—",
            s.vehicle_type or "—",
            _yes(s.armed),
            gps,
            _yes(s.home_set),
            battery,
            mission,
            ready,
        )
    out.print(t)
    out.print(_limits_table(states))
    for s in states:
        if s.terrain:
            out.print(f"{s.uav_id}: {s.terrain}")
        for p in s.problems:
            console.print(f"[red]{s.uav_id}[/red] {p}", soft_wrap=True)
    if not all(s.ready for s in states):
        raise typer.Exit(1)


def _mission_held(s: VehicleState) -> str:
    """What MISSION_CURRENT says the vehicle holds: "—" if it did not say."""
    if s.mission_items is None:
        return "—"
    if s.mission_items == 0:
        return "none"
    return f"{s.mission_items} items, at {s.mission_item}"


def _limits_table(states: list[VehicleState]) -> Table:
    """How each vehicle will fly, from its parameters: what the certificate's flown check uses."""
    t = Table(title="Flight parameters (what the flown check uses)")
    cols = ("UAV", "speed m/s", "max m/s", "accel m/s²", "radius m", "up/down m/s", "RTL alt m")
    for col in (*cols, "terrain"):
        t.add_column(col, justify="right")
    for s in states:
        lim = s.limits
        if lim is None:
            t.add_row(s.uav_id, *["—"] * (len(cols) - 1), "—")
            continue

        def num(v: float | None) -> str:
            return "—" if v is None else f"{v:.1f}"

        t.add_row(
            s.uav_id,
            num(lim.cruise_mps),
            num(lim.max_speed_mps),
            num(lim.acceleration_mps2),
            num(lim.waypoint_radius_m),
            f"{num(lim.climb_mps)}/{num(lim.descent_mps)}",
            num(lim.rtl_altitude_m),
            _yes(lim.terrain_following),
        )
    return t


def _first_error(e: ValueError) -> str:
    """A settings error in the operator's words (gpso.scenario.wording)."""
    from gpso.scenario.wording import in_words

    errors = getattr(e, "errors", None)
    return in_words(errors()[0]) if errors else str(e)


def _yes(v: bool | None) -> str:
    return "—" if v is None else ("yes" if v else "no")


@app.command()
def upload(
    plan_file: Annotated[Path, typer.Argument(help="A plan.json (gpso plan --out).")],
    vehicle: Annotated[
        list[str], typer.Option(help="UAV=CONNECTION@SYSID, e.g. leader=udpout:127.0.0.1:14551@1")
    ],
    dry_run: Annotated[
        bool, typer.Option(help="Look at the vehicles and print the items; send no mission.")
    ] = False,
    autopilot: Annotated[
        Autopilot | None,
        typer.Option(
            help="The mission layout. Default: each vehicle's heartbeat decides; given, it must "
            "agree with the heartbeat (or name the layout of a vehicle that is neither)."
        ),
    ] = None,
    altitude_frame: Annotated[
        AltitudeFrame,
        typer.Option(
            help="relative: above each UAV's start; terrain: above the ground (the "
            "autopilot's own terrain data between waypoints); amsl. As gpso export."
        ),
    ] = "relative",
    end: End = "land",
    heartbeat_timeout: Annotated[float, typer.Option(help="Seconds to wait for a vehicle.")] = 5.0,
    allow_armed: Annotated[
        int,
        typer.Option(
            "--allow-armed",
            count=True,
            help="Upload to an armed (possibly flying) vehicle: give it twice to mean it.",
        ),
    ] = 0,
    accept_risk: AcceptRisk = False,
    accept_outdated: AcceptOutdated = False,
) -> None:
    """Upload every UAV's mission to its vehicle at once, and verify it by reading it back.

    Each vehicle is looked at first (its autopilot, armed state and flight parameters); the
    missions are laid out and checked for those vehicles. Only for a plan certified
    field-safe, unless --accept-risk."""
    from rich.live import Live

    from gpso.vehicle.fleet import FleetUpload, UploadState
    from gpso.vehicle.layout import MissionSettings
    from gpso.vehicle.link import Vehicle
    from gpso.vehicle.mission_protocol import Timeouts
    from gpso.vehicle.probe import probe_all
    from gpso.vehicle.release import Fleet

    try:
        plan = Plan.model_validate_json(plan_file.read_text())
        vehicles = [Vehicle.parse(v) for v in vehicle]
    except (OSError, ValueError) as e:
        console.print(f"[red]error[/red] {e}")
        raise typer.Exit(2) from None
    states = probe_all(vehicles, listen_s=max(3.0, heartbeat_timeout))
    fleet = Fleet(vehicles, states, autopilot, allow_armed)
    ms = MissionSettings(altitude_frame=altitude_frame, end=end)
    released = _released(plan, ms, accept_risk, accept_outdated, fleet)
    missions = released.missions
    if dry_run:
        for m in missions:
            t = Table(title=f"{m.uav_id}: {len(m.items)} items ({m.autopilot})")
            for col in ("seq", "frame", "command", "p1", "p2", "lat", "lon", "alt"):
                t.add_column(col, justify="right")
            for it in m.items:
                t.add_row(
                    str(it.seq),
                    str(it.frame),
                    str(it.command),
                    f"{it.param1:g}",
                    f"{it.param2:.3f}",
                    f"{it.lat_deg:.7f}",
                    f"{it.lon_deg:.7f}",
                    f"{it.alt_m:.2f}",
                )
            out.print(t)
        return
    labels = {
        "verified": "[green]verified[/green]",
        "failed": "[red]failed[/red]",
        "unknown": "[yellow]unknown[/yellow]",
    }

    def table(state: UploadState) -> Table:
        t = Table(title="Upload to the fleet")
        for col in ("UAV", "items", "status"):
            t.add_column(col)
        for d in state.drones:
            t.add_row(
                d.uav_id,
                f"{d.sent}/{d.total}",
                f"{labels.get(d.status, d.status)} {d.message}".strip(),
            )
        return t

    upload = FleetUpload(
        plan_file.name,
        vehicles,
        missions,
        released.warnings,
        allow_armed=allow_armed >= 2,
        terrain=released.terrain,
    )
    with Live(table(upload.state), console=out, refresh_per_second=8) as live:
        upload.on_change = lambda state: live.update(table(state))
        final = upload.run(Timeouts(heartbeat_s=heartbeat_timeout))
    for d in final.drones:
        for w in d.warnings:
            console.print(f"[yellow]warning[/yellow] {w}")
    if any(d.status != "verified" for d in final.drones):
        raise typer.Exit(1)
