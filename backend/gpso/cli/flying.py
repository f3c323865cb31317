"""``gpso fly`` (preflight, start, hold, rtl, land) and ``gpso report``: a formation flown from
the command line through gpso.vehicle.flying, and the flight report of a flight's logs.

``gpso fly start`` runs the flight in the foreground: the synchronized start, a live table of
every UAV against the timed plan, Ctrl-C holds the whole formation (ArduCopter BRAKE); the
telemetry logs, the flight's record, ``report.json`` and ``report.png`` are written to
``--log-dir``. ``hold``, ``rtl`` and ``land`` go straight to the vehicles named (all, or
``--uav``), each answer printed: they work from a second terminal while ``start`` runs.
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer
from rich.table import Table

from gpso.cli.app import app, console, fmt, out
from gpso.scenario import Plan

if TYPE_CHECKING:
    from gpso.safety.flight_report import FlightReport
    from gpso.vehicle.flying import FormationFlight
    from gpso.vehicle.link import Vehicle
    from gpso.vehicle.release import Fleet

Action = Literal["preflight", "start", "hold", "rtl", "land"]


def _read_plan(path: Path) -> Plan:
    try:
        return Plan.model_validate_json(path.read_text())
    except (OSError, ValueError) as e:
        console.print(f"[red]error[/red] {path.name}: {str(e).splitlines()[0]}", soft_wrap=True)
        raise typer.Exit(2) from None


def _parse(vehicle: list[str]) -> list[Vehicle]:
    from gpso.vehicle.link import Vehicle

    try:
        return [Vehicle.parse(v) for v in vehicle]
    except ValueError as e:
        console.print(f"[red]error[/red] {e}", soft_wrap=True)
        raise typer.Exit(2) from None


@app.command()
def fly(
    action: Annotated[Action, typer.Argument(help="preflight, start, hold, rtl or land.")],
    plan_file: Annotated[Path, typer.Argument(help="The plan.json the formation flies.")],
    vehicle: Annotated[
        list[str], typer.Option(help="UAV=CONNECTION@SYSID, e.g. leader=udpout:127.0.0.1:14551@1")
    ],
    uav: Annotated[
        list[str] | None, typer.Option(help="hold/rtl/land: only these UAVs (default all).")
    ] = None,
    lead: Annotated[
        float, typer.Option(help="start: seconds for the take-offs before the start.")
    ] = 20.0,
    log_dir: Annotated[
        Path | None,
        typer.Option(help="start: where the tlogs and the report go (default flights/<UTC>)."),
    ] = None,
    lost_policy: Annotated[
        Literal["hold", "continue"],
        typer.Option(help="start: when a vehicle is lost, the others hold or go on."),
    ] = "hold",
    heartbeat_timeout: Annotated[float, typer.Option(help="Seconds to wait for a vehicle.")] = 5.0,
) -> None:
    """Fly the plan's formation: preflight, a synchronized start, Hold / RTL / Land."""
    from gpso.core.settings import Folders
    from gpso.vehicle.flying import FlightSettings, FormationFlight, SystemClock
    from gpso.vehicle.link import MavlinkLink

    plan = _read_plan(plan_file)
    vehicles = _parse(vehicle)
    known = {u.id for u in plan.uavs}
    if stray := [v.uav_id for v in vehicles if v.uav_id not in known]:
        console.print(
            f"[red]error[/red] --vehicle: {', '.join(stray)} not in the plan", soft_wrap=True
        )
        raise typer.Exit(2)
    try:
        settings = FlightSettings(lead_s=lead, lost_policy=lost_policy)
    except ValueError as e:
        console.print(f"[red]error[/red] {str(e).splitlines()[-1].strip()}", soft_wrap=True)
        raise typer.Exit(2) from None
    folder = None
    fleet = None
    if action == "start":
        folder = log_dir or Path("flights") / datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        # the probe first, on links of its own that it closes (each vehicle has one user at a
        # time: gpso.vehicle.link.LEASES), then the flight's links, as Flights.start does
        fleet = _probe(vehicles)
    links = {v.uav_id: MavlinkLink(v) for v in vehicles}
    flight = FormationFlight(
        plan,
        links,
        SystemClock(),
        folder=folder,
        settings=settings,
        base_dir=Folders().dem_folders,
    )
    try:
        if action == "preflight":
            _preflight(flight)
        elif action == "start":
            assert folder is not None and fleet is not None
            _start(flight, fleet, heartbeat_timeout, folder)
        else:
            _command(flight, action, uav)
    finally:
        flight.close()
        for link in links.values():
            link.close()


def _preflight(flight: FormationFlight) -> None:
    flight.request_rates()
    checks = flight.preflight()
    t = Table(title="Preflight")
    for col in ("UAV", "item", "", "detail"):
        t.add_column(col)
    for c in checks:
        t.add_row(c.uav, c.item, "[green]ok[/green]" if c.ok else "[red]NO[/red]", c.detail)
    out.print(t)
    r = flight.plan.certificate.robustness if flight.plan.certificate else None
    if r is not None:
        out.print(f"the plan {r.in_words()}")
    if not all(c.ok for c in checks):
        raise typer.Exit(1)


def _probe(vehicles: list[Vehicle]) -> Fleet:
    """What each vehicle is (autopilot, parameters: its mission's layout), said per vehicle."""
    from gpso.vehicle.probe import probe_all
    from gpso.vehicle.release import Fleet

    states = probe_all(vehicles, listen_s=3.0)
    for s in states:
        kind = " ".join(k for k in (s.autopilot, s.vehicle_type) if k)
        found = f"{kind}, system {s.system_id}" if s.heartbeat else "; ".join(s.problems)
        console.print(f"{s.uav_id}: {found}", soft_wrap=True)
    return Fleet(vehicles, states)


def _start(flight: FormationFlight, fleet: Fleet, heartbeat_timeout: float, folder: Path) -> None:
    from rich.live import Live

    from gpso.core.settings import Folders
    from gpso.vehicle.flying import StartRefused
    from gpso.vehicle.layout import Mission, MissionSettings
    from gpso.vehicle.mission_protocol import Timeouts
    from gpso.vehicle.release import release

    def prepare(at: datetime) -> list[Mission]:
        ms = MissionSettings(start_at=at, end="land")
        return release(flight.plan, ms, fleet=fleet, base_dir=Folders().dem_folders).missions

    try:
        at = flight.start(prepare, Timeouts(heartbeat_s=heartbeat_timeout))
    except StartRefused as e:
        for p in e.problems:
            console.print(f"[red]refused[/red] {p}")
        console.print("nothing flies: every armed vehicle was disarmed")
        raise typer.Exit(1) from None
    console.print(
        f"the formation leaves its starts at {datetime.fromtimestamp(at, UTC):%H:%M:%S} UTC"
    )
    flew: set[str] = set()
    try:
        with Live(_live_table(flight), console=out, refresh_per_second=4) as live:
            while True:
                flight.run_for(0.25)
                live.update(_live_table(flight))
                flew |= {u for u, v in flight.vehicles.items() if v.track.armed}
                if (
                    flight.clock.now() > at
                    and flew
                    and not any(flight.vehicles[u].track.armed for u in flew)
                ):
                    break
    except KeyboardInterrupt:
        console.print("[yellow]Ctrl-C: holding the formation[/yellow]")
        for u, r in flight.hold().items():
            console.print(f"{u}: hold {_answer(r)}")
        time.sleep(0.5)
    report = flight.report()
    _write_report(flight.plan, report, folder)


def _live_table(flight: FormationFlight) -> Table:
    from gpso.vehicle.flying import mode_name

    live = flight.live()
    t = Table(title=f"mission time {fmt(live.time_s, ' s', 1)}")
    for col in ("UAV", "mode", "armed", "sats", "battery", "off track", "ahead", "alarm"):
        t.add_column(col)
    alarms = {e.uav: e.text for e in flight.raised}
    for u, v in flight.vehicles.items():
        d = live.deviations.get(u)
        tr = v.track
        t.add_row(
            u,
            mode_name(tr.custom_mode, tr.autopilot) or "—",
            "yes" if tr.armed else "no",
            str(tr.satellites),
            "—" if tr.battery_pct is None else f"{tr.battery_pct} %",
            "—" if d is None else f"{d.cross_m:.2f} m",
            "—" if d is None else f"{d.ahead_s:+.2f} s",
            f"[red]{alarms[u]}[/red]" if u in alarms else "",
        )
    return t


def _command(flight: FormationFlight, action: str, uavs: list[str] | None) -> None:
    flight.run_for(1.2)  # hear each vehicle once
    results = {"hold": flight.hold, "rtl": flight.rtl, "land": flight.land}[action](uavs)
    for u, r in results.items():
        out.print(f"{u}: {action} {_answer(r)}")
    if any(r != 0 for r in results.values()):
        raise typer.Exit(1)


def _answer(result: int | None) -> str:
    from gpso.vehicle.flying import result_name

    name = result_name(result)
    return f"[green]{name}[/green]" if result == 0 else f"[red]{name}[/red]"


@app.command()
def report(
    source: Annotated[
        list[Path],
        typer.Argument(
            help="A flight's folder (gpso fly start --log-dir: its tlogs and flight.json), or "
            "logs named UAV.tlog (telemetry) or UAV.bin (ArduPilot DataFlash)."
        ),
    ],
    plan_file: Annotated[Path, typer.Option("--plan", help="The plan.json that was flown.")],
    start_at: Annotated[
        str | None,
        typer.Option(help="The start instant (ISO UTC) for logs without a flight.json."),
    ] = None,
    out_dir: Annotated[
        Path | None, typer.Option("--out", help="Where report.json and report.png go.")
    ] = None,
    simulated: Annotated[
        bool, typer.Option(help="Label the picture as a simulated flight.")
    ] = False,
) -> None:
    """The flight report of a flight's logs (.tlog, or ArduPilot's DataFlash .bin): tracking
    error, arrivals, start skew, the smallest flown separation and clearances; a table,
    report.json and report.png."""
    from gpso.core.settings import Folders
    from gpso.vehicle.flight_log import read_log, report_of

    plan = _read_plan(plan_file)
    logs: dict[str, Path] = {}
    record: dict[str, object] = {}
    for s in source:
        if s.is_dir():
            if (s / "flight.json").is_file():
                record = json.loads((s / "flight.json").read_text())
            logs |= {p.stem: p for p in sorted(s.glob("*.tlog"))}
        elif s.suffix.lower() in (".tlog", ".bin") and s.is_file():
            logs[s.stem] = s
        else:
            console.print(
                f"[red]error[/red] {s}: not a flight folder, a .tlog nor a .bin file",
                soft_wrap=True,
            )
            raise typer.Exit(2)
    if unknown := sorted(set(logs) - {u.id for u in plan.uavs}):
        console.print(
            f"[red]error[/red] logs of {', '.join(unknown)}: not UAVs of the plan", soft_wrap=True
        )
        raise typer.Exit(2)
    if start_at is not None:
        try:
            at = datetime.fromisoformat(start_at).astimezone(UTC).timestamp()
        except ValueError:
            console.print(
                f"[red]error[/red] --start-at {start_at!r}: not an ISO time", soft_wrap=True
            )
            raise typer.Exit(2) from None
    elif isinstance(record.get("start_at"), int | float):
        at = float(record["start_at"])  # type: ignore[arg-type]
    else:
        console.print("[red]error[/red] no start instant: give --start-at (no flight.json)")
        raise typer.Exit(2)
    tracks = {u: read_log(p, u) for u, p in logs.items()}
    data = report_of(plan, tracks, at, Folders().dem_folders)
    folder = out_dir or (source[0] if source[0].is_dir() else source[0].parent)
    _write_report(plan, data, folder, simulated)


def _write_report(plan: Plan, data: FlightReport, folder: Path, simulated: bool = False) -> None:
    from gpso.viz.flight_plots import plot_flight

    t = Table(title=f"Flight report: {data.scenario}")
    for col in ("UAV", "samples", "RMS error", "max error", "off track", "left", "clearance"):
        t.add_column(col, justify="right")
    for r in data.uavs:
        t.add_row(
            r.uav,
            str(r.samples),
            fmt(r.rms_error_m, " m"),
            fmt(r.max_error_m, " m"),
            fmt(r.max_cross_m, " m"),
            fmt(r.departure_s, " s"),
            fmt(r.min_obstacle_clearance_m, " m"),
        )
    spread = max((s for s in data.arrival_spread_s if s is not None), default=None)
    t.caption = (
        f"start skew {fmt(data.start_skew_s, ' s', 3)} · smallest separation "
        f"{fmt(data.min_separation_m, ' m')} (margin {fmt(data.min_separation_margin_m, ' m')}) · "
        f"largest arrival spread {fmt(spread, ' s')}"
    )
    out.print(t)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "report.json").write_text(data.model_dump_json(indent=1))
    plot_flight(plan, data, folder / "report.png", simulated=simulated)
    out.print(f"wrote {folder / 'report.json'} and {folder / 'report.png'}", soft_wrap=True)
