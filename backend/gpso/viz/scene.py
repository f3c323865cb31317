"""The 3-D view: a viser server whose scene shows a scenario or a plan, embedded by the web client.

The viser server is internal: it listens on a random address of the loopback network
(127.0.0.0/8, see ``private_loopback``) and a free port, and browsers reach it only through the
API (``/api/viz/scene/``, ``gpso.api.viz_relay``), behind the same token, Host and Origin checks as
every other route. Viser has no authentication of its own; an address no other program is told
keeps web pages from finding it.

``Scene3D`` owns the server and every node name:

- ``/terrain`` — the DEM heights over the map window as a mesh (a plane for flat maps);
- ``/obstacles/{name}`` — transform controls (drag in the horizontal plane; the arrows show on
  the selected obstacle only: click it, or pick it in the GUI) holding
  ``/obstacles/{name}/cylinder`` (the threat) and ``/obstacles/{name}/safety`` (its radius plus
  d_s, translucent);
- ``/uav/{id}/start``, ``/uav/{id}/target`` — the end points;
- ``/uav/{id}/path``, ``/uav/{id}/waypoints`` — a plan's path and its waypoints;
- ``/uav/{id}/body`` — the UAV at the time the slider shows, labelled with its id
  (``/uav/{id}/body/label``); ``/formation/edges`` — the
  formation graph's edges between the bodies at that time;
- ``/safety/{constraint}`` — where each margin of the plan's safety certificate is smallest
  (red if it fails), with ``/safety/{constraint}/label`` its number in the margins' legend.

The GUI has a time slider, a play button and a playback speed (1×–100×, or auto: about 20 s for
any plan) that animate every UAV along its timed trajectory (Algorithm 4 speeds: all UAVs reach
waypoint k at the same time), with a readout of the flight time and the segment flown, and the
margins' legend (``margins_legend``): the margins are found where paths meet obstacles, the
ground and each other, so they crowd one small part of the scene; a sentence beside each would
be written over the next one at most camera positions, a number does not (numbered callouts and
a key, as a chart does).
Dragging an obstacle moves it in ``obstacles`` and bumps ``revision``; the editor polls
``GET /api/viz`` and takes the new position. Heights in the scene are true altitudes (ground +
AGL) minus the window's lowest ground, so that a DEM 300 m above the sea does not put the scene
far from the camera's origin.
"""

from __future__ import annotations

import math
import secrets
import socket
import threading
import time
from typing import Any

import numpy as np
import numpy.typing as npt
import viser
from pydantic import BaseModel, Field

from gpso.scenario import Check, Obstacle, Plan, Scenario, UavPlan
from gpso.terrain import DemFolders, HeightGrid
from gpso.terrain.relief import terrain_mesh, window_heights
from gpso.vehicle.flights import FlightLive

__all__ = [
    "Scene3D",
    "VizState",
    "clock_text",
    "margin_label",
    "positions_at",
    "private_loopback",
    "true_waypoints",
]

Array = npt.NDArray[np.float64]
#: One colour per UAV, the same order as the web client's palette (frontend/src/palette.js).
PALETTE = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
]
_FRAME_S = 1 / 30
#: Move arrows: horizontal on the selected obstacle, none on the others.
_MOVE_AXES, _HIDDEN_AXES = (True, True, False), (False, False, False)
#: The move-obstacle choice meaning "none".
NO_OBSTACLE = "(none)"
#: Playback speeds (flight seconds per real second); "auto" plays any plan in about 20 s.
SPEEDS = {
    "auto": 0.0,
    "1×": 1.0,
    "2×": 2.0,
    "5×": 5.0,
    "10×": 10.0,
    "20×": 20.0,
    "50×": 50.0,
    "100×": 100.0,
}


class VizState(BaseModel):
    """What the 3-D view shows, for the web client and the tests."""

    url: str = Field(description="The 3-D viewer's page, on this server (behind the token).")
    job_id: str | None
    scenario_name: str | None
    nodes: list[str] = Field(description="Scene node names (see gpso.viz.scene).")
    obstacles: list[Obstacle] = Field(description="Obstacles, as dragged in the 3-D view.")
    revision: int = Field(description="Bumped each time an obstacle is dragged in the 3-D view.")
    time_s: float
    duration_s: float
    clients: int = Field(description="Browsers connected to the scene.")
    selected: str | None = Field(
        None,
        description="The obstacle whose move gizmo is shown (click it, or pick it in the GUI).",
    )


def positions_at(plan: Plan, t: float) -> Array:
    """(x, y, true altitude AMSL) of every UAV at time ``t`` s after the start, moving straight
    between waypoints and reaching waypoint k at sum(T_0..T_k-1) (Algorithm 4)."""
    times = np.concatenate([[0.0], np.cumsum(plan.segment_times)])
    t = float(np.clip(t, 0.0, times[-1]))
    k = min(int(np.searchsorted(times, t, side="right")) - 1, len(plan.segment_times) - 1)
    span = times[k + 1] - times[k]
    f = (t - times[k]) / span if span > 0 else 1.0
    out = np.empty((len(plan.uavs), 3))
    for n, u in enumerate(plan.uavs):
        xyz = true_waypoints(u)
        out[n] = xyz[k] + f * (xyz[k + 1] - xyz[k])
    return out


#: The margins' short names in the 3-D view.
_SHORT = {
    "obstacle_clearance": "obstacle clearance",
    "separation": "separation",
    "terrain_clearance": "height above terrain",
    "altitude_band": "highest above terrain",
    "flown_separation": "separation as flown",
    "flown_obstacle_clearance": "obstacle clearance as flown",
    "flown_terrain_clearance": "height as flown",
}


def margins_legend(checks: list[Check]) -> str:
    """The margins' key in the viewer's panel (markdown): each numbered callout of the scene
    and what it says."""
    if not checks:
        return ""
    lines = [f"{n}. {margin_label(c)}" for n, c in enumerate(checks, 1)]
    return "**Margins** (where each is smallest)\n\n" + "\n".join(lines)


def margin_label(check: Check) -> str:
    """A margin in the legend: what, its value and margin, or that it fails."""
    what = _SHORT.get(check.constraint, check.constraint.replace("_", " "))
    value = "—" if check.value_m is None else f"{check.value_m:.2f} m"
    if not check.passed:
        return f"{what} {value}: FAILS"
    margin = "" if check.margin_m is None else f", margin {check.margin_m:.2f} m"
    return f"{what} {value}{margin}"


def clock_text(plan: Plan, t: float) -> str:
    """The time readout: flight time, the whole flight's, and the segment flown."""
    times = np.concatenate([[0.0], np.cumsum(plan.segment_times)])
    t = float(np.clip(t, 0.0, times[-1]))
    k = min(int(np.searchsorted(times, t, side="right")) - 1, len(plan.segment_times) - 1)
    return f"**t = {t:.1f} s** of {times[-1]:.1f} s · segment {k + 1} of {len(plan.segment_times)}"


def true_waypoints(uav: UavPlan) -> Array:
    """(K+2, 3) waypoints with z = ground + AGL (AMSL)."""
    xyz = np.array(uav.waypoints, dtype=np.float64)
    xyz[:, 2] += np.asarray(uav.ground)
    return xyz


def private_loopback() -> str:
    """A random address of the loopback network 127.0.0.0/8, or 127.0.0.1 where only that one
    can be bound (macOS configures no other): the internal viser server's address.

    Any web page can open a websocket to a loopback port; one it cannot name (2^24 addresses
    times the free ports) it cannot find."""
    address = "127." + ".".join(str(secrets.randbelow(254) + 1) for _ in range(3))
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((address, 0))
        except OSError:
            return "127.0.0.1"
    return address


class Scene3D:
    """The viser server and its scene (node names in the module docstring).

    ``host`` and ``port``: where the internal viser server listens (default: a private loopback
    address and any free port); ``page_url``: the viewer's page as the API serves it."""

    def __init__(
        self,
        host: str | None = None,
        port: int = 0,
        base_dir: DemFolders = None,
        page_url: str = "/api/viz/scene/",
    ) -> None:
        self.host = host or private_loopback()
        self.server = viser.ViserServer(
            host=self.host, port=port, label="gpso-gcs 3-D", verbose=False
        )
        self.page_url = page_url
        # The viewer's controls docked beside the scene (not floating over it): no label or
        # node of the scene runs under them, whatever the window's width.
        self.server.gui.main_panel.dock_right()
        self._base_dir = base_dir
        self._lock = threading.RLock()
        self._nodes: dict[str, Any] = {}
        self._scenario: Scenario | None = None
        self._plan: Plan | None = None
        self._job_id: str | None = None
        self._obstacles: list[Obstacle] = []
        self._revision = 0
        self._selected: str | None = None
        self._z0 = 0.0
        self._playing = threading.Event()
        self._stop = threading.Event()
        self._time = self.server.gui.add_slider("time (s)", 0.0, 1.0, 0.1, 0.0, disabled=True)
        self._play = self.server.gui.add_button("Play", disabled=True)
        self._speed = self.server.gui.add_dropdown(
            "playback",
            list(SPEEDS),
            initial_value="auto",
            disabled=True,
            hint="Flight time per real second; auto: the whole flight in about 20 s",
        )
        self._clock = self.server.gui.add_markdown("No plan on show.")
        self._legend = self.server.gui.add_markdown("")
        self._pick = self.server.gui.add_dropdown(
            "move obstacle",
            [NO_OBSTACLE],
            initial_value=NO_OBSTACLE,
            hint="Shows the move arrows on one obstacle (or click it in the scene)",
        )
        self._pick.on_update(
            lambda _: self.select(
                None if self._pick.value == NO_OBSTACLE else str(self._pick.value)
            )
        )
        self._time.on_update(lambda _: self._draw_time())
        self._play.on_click(lambda _: self._toggle_play())
        self._player = threading.Thread(target=self._run_player, name="viz-player", daemon=True)
        self._player.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def internal_url(self) -> str:
        """The viser server's websocket, for the API's relay only."""
        return f"ws://{self.host}:{self.port}"

    def close(self) -> None:
        self._stop.set()
        self._player.join(timeout=2)
        self.server.stop()

    # ----------------------------------------------------------------- what is shown
    def show(self, scenario: Scenario, plan: Plan | None = None, job_id: str | None = None) -> None:
        """Replace the scene by ``scenario`` (and ``plan``'s paths and animation, if given)."""
        heights = window_heights(scenario, self._base_dir, max_cells=160)
        with self._lock, self.server.atomic():
            self._playing.clear()
            for name, handle in self._nodes.items():
                if not any(name.startswith(f"{other}/") for other in self._nodes):
                    handle.remove()  # removing a node removes its children with it
            self._nodes.clear()
            self._scenario, self._plan, self._job_id = scenario, plan, job_id
            self._obstacles = list(scenario.obstacles)
            self._selected = None
            self._pick.options = [NO_OBSTACLE, *(o.name for o in scenario.obstacles)]
            self._pick.value = NO_OBSTACLE  # type: ignore[misc]  # settable, typed read-only
            self._z0 = float(np.min(heights.z))
            self._add_terrain(heights)
            self._add_obstacles(scenario, float(np.ptp(heights.z)))
            marker_m = max(scenario.window.x_max_m - scenario.window.x_min_m, 10.0) / 120
            self._add_endpoints(scenario, heights.grid, marker_m)
            self._legend.content = ""
            if plan is not None:
                self._add_paths(plan, marker_m)
                self._add_margins(plan, marker_m)
            duration = float(sum(plan.segment_times)) if plan is not None else 0.0
            self._time.max = max(math.ceil(duration * 10) / 10, 0.1)  # whole tenths of a second
            self._time.step = max(duration / 500, 0.01)
            self._slide(0.0)
            self._time.disabled = self._play.disabled = self._speed.disabled = plan is None
            self._play.label = "Play"
            self._frame_camera(scenario)
        self._draw_time()

    def state(self) -> VizState:
        with self._lock:
            plan = self._plan
            return VizState(
                url=self.page_url,
                job_id=self._job_id,
                scenario_name=self._scenario.name if self._scenario else None,
                nodes=sorted(self._nodes),
                obstacles=list(self._obstacles),
                revision=self._revision,
                time_s=float(self._time.value),
                duration_s=float(sum(plan.segment_times)) if plan else 0.0,
                clients=len(self.server.get_clients()),
                selected=self._selected,
            )

    def show_flight(self, live: FlightLive) -> None:
        """The formation flying now (``gpso.vehicle.flights``): each vehicle where it is
        (grey once lost) and its trail, over the scene on show (``/flight/<uav>/…``)."""
        plan = self._plan
        order = [u.id for u in plan.uavs] if plan is not None else []
        with self._lock, self.server.atomic():
            for u in live.uavs:
                if u.x_m is None or u.y_m is None or u.alt_amsl_m is None:
                    continue
                n = order.index(u.uav) if u.uav in order else 0
                color = (128, 128, 128) if u.lost else PALETTE[n % len(PALETTE)]
                here = (u.x_m, u.y_m, u.alt_amsl_m - self._z0)
                name = f"/flight/{u.uav}/vehicle"
                node = self._nodes.get(name)
                if node is None:
                    node = self._add(
                        name, self.server.scene.add_box(name, color=color, dimensions=(1, 1, 0.4))
                    )
                node.position, node.color = here, color
                if len(u.trail) > 1:
                    xyz = np.array(u.trail, dtype=np.float32)
                    xyz[:, 2] -= np.float32(self._z0)
                    trail = f"/flight/{u.uav}/trail"
                    if trail in self._nodes:
                        self._nodes.pop(trail).remove()
                    self._add(
                        trail,
                        self.server.scene.add_line_segments(
                            trail,
                            np.stack([xyz[:-1], xyz[1:]], axis=1),
                            colors=color,
                            thickness=2.0,
                            thickness_units="screen",
                        ),
                    )

    def set_time(self, t: float) -> None:
        self._slide(float(np.clip(t, 0.0, self._time.max)))
        self._draw_time()

    # ----------------------------------------------------------------- scene building
    def _add(self, name: str, handle: Any) -> Any:
        self._nodes[name] = handle
        return handle

    def _add_terrain(self, heights: Any) -> None:
        vertices, faces = terrain_mesh(heights)
        vertices[:, 2] -= self._z0
        self._add(
            "/terrain",
            self.server.scene.add_mesh_simple(
                "/terrain",
                vertices.astype(np.float32),
                faces,
                color=(150, 170, 130),
                flat_shading=False,
                side="double",
            ),
        )

    def _add_obstacles(self, scenario: Scenario, relief_m: float) -> None:
        """Cylinders tall enough to stand above the altitude band over the whole relief."""
        w = scenario.window
        top = scenario.altitude.h_max_m * 1.3 + relief_m
        span = max(w.x_max_m - w.x_min_m, w.y_max_m - w.y_min_m)
        for k, ob in enumerate(scenario.obstacles):
            name = f"/obstacles/{ob.name}"
            control = self._add(
                name,
                self.server.scene.add_transform_controls(
                    name,
                    scale=max(ob.radius_m * 2.5, span / 25),
                    active_axes=_HIDDEN_AXES,
                    disable_rotations=True,
                    depth_test=False,
                    position=(ob.x, ob.y, top),
                ),
            )
            cylinder = self._add(
                f"{name}/cylinder",
                self.server.scene.add_cylinder(
                    f"{name}/cylinder",
                    radius=ob.radius_m,
                    height=top,
                    color=(200, 60, 50),
                    position=(0.0, 0.0, -top / 2),
                ),
            )
            cylinder.on_click(lambda _event, which=ob.name: self.select(which))
            self._add(
                f"{name}/safety",
                self.server.scene.add_cylinder(
                    f"{name}/safety",
                    radius=ob.radius_m + scenario.safety_clearance_m,
                    height=top,
                    color=(230, 160, 60),
                    opacity=0.25,
                    position=(0.0, 0.0, -top / 2),
                ),
            )
            control.on_update(self._on_obstacle_drag(k, control))

    def _on_obstacle_drag(self, k: int, control: Any) -> Any:
        """Record the gizmo's position at every step of a drag (the editor polls the latest),
        clamped into the map window: a websocket message is input like any other."""

        def moved(_event: Any) -> None:
            x, y = (float(v) for v in control.position[:2])
            if not (math.isfinite(x) and math.isfinite(y)) or self._scenario is None:
                return
            if k >= len(self._obstacles) or self._obstacles[k].name != self._selected:
                return  # no arrows shown on it: not a move the operator made
            w = self._scenario.window
            x = round(min(max(x, w.x_min_m), w.x_max_m), 3)
            y = round(min(max(y, w.y_min_m), w.y_max_m), 3)
            with self._lock:
                if k < len(self._obstacles):
                    self._obstacles[k] = self._obstacles[k].model_copy(update={"x": x, "y": y})
                    self._revision += 1

        return moved

    def select(self, name: str | None) -> None:
        """Show the move arrows on obstacle ``name`` only (None: on none); a click on an
        obstacle or the GUI's choice calls it."""
        with self._lock:
            names = {o.name for o in self._obstacles}
            self._selected = name if name in names else None
            for o in self._obstacles:
                control = self._nodes.get(f"/obstacles/{o.name}")
                if control is not None:
                    control.active_axes = _MOVE_AXES if o.name == self._selected else _HIDDEN_AXES
            chosen = self._selected or NO_OBSTACLE
            if self._pick.value != chosen:
                self._pick.value = chosen  # type: ignore[misc]  # settable, typed read-only

    def _add_endpoints(self, scenario: Scenario, grid: HeightGrid, size: float) -> None:
        for n, u in enumerate(scenario.uavs):
            color = PALETTE[n % len(PALETTE)]
            for kind, (x, y, z) in (("start", u.start), ("target", u.target)):
                g = float(grid.sample([x], [y])[0]) - self._z0
                name = f"/uav/{u.id}/{kind}"
                self._add(
                    name,
                    self.server.scene.add_box(
                        name,
                        color=color,
                        dimensions=(size * 2, size * 2, size * 2),
                        position=(x, y, g + z),
                        opacity=0.6 if kind == "target" else 1.0,
                    ),
                )

    def _add_paths(self, plan: Plan, size: float) -> None:
        body = {u.id: u.body_radius_m for u in plan.scenario.uavs}  # to scale where visible
        for n, u in enumerate(plan.uavs):
            color = PALETTE[n % len(PALETTE)]
            xyz = true_waypoints(u) - (0.0, 0.0, self._z0)
            segments = np.stack([xyz[:-1], xyz[1:]], axis=1).astype(np.float32)
            self._add(
                f"/uav/{u.id}/path",
                self.server.scene.add_line_segments(
                    f"/uav/{u.id}/path",
                    segments,
                    colors=color,
                    thickness=3.0,
                    thickness_units="screen",
                ),
            )
            self._add(
                f"/uav/{u.id}/waypoints",
                self.server.scene.add_point_cloud(
                    f"/uav/{u.id}/waypoints",
                    xyz.astype(np.float32),
                    colors=color,
                    point_size=size * 1.2,
                ),
            )
            self._add(
                f"/uav/{u.id}/body",
                self.server.scene.add_icosphere(
                    f"/uav/{u.id}/body",
                    radius=max(body[u.id], size),
                    color=color,
                    position=tuple(xyz[0]),
                ),
            )
            self._add(
                f"/uav/{u.id}/body/label",
                self.server.scene.add_label(
                    f"/uav/{u.id}/body/label",
                    u.id,
                    position=(0.0, 0.0, size * 2.5),
                    anchor="bottom-center",
                ),
            )
        if plan.scenario.formation.edges:
            self._add(
                "/formation/edges",
                self.server.scene.add_line_segments(
                    "/formation/edges",
                    self._edge_segments(plan, 0.0),
                    colors=(20, 20, 20),
                    thickness=1.5,
                    thickness_units="screen",
                ),
            )

    def _add_margins(self, plan: Plan, size: float) -> None:
        """A sphere where each margin is smallest, with its number in the legend (the panel
        says "2. separation 2.31 m, margin 0.31 m"); numbers of margins found near one another
        are stacked one above the other, so that none is written over another."""
        placed: list[tuple[float, float]] = []
        shown = (
            [c for c in plan.certificate.checks if c.where is not None] if plan.certificate else []
        )
        self._legend.content = margins_legend(shown)
        for number, c in enumerate(shown, 1):
            assert c.where is not None
            at = (c.where.x_m, c.where.y_m, c.where.alt_amsl_m - self._z0)
            near = sum(math.dist(p, at[:2]) < 12.0 * size for p in placed)
            placed.append(at[:2])
            name = f"/safety/{c.constraint}"
            self._add(
                name,
                self.server.scene.add_icosphere(
                    name,
                    radius=size * 0.9,
                    color=(200, 30, 30) if not c.passed else (208, 128, 32),
                    opacity=0.8,
                    position=at,
                ),
            )
            self._add(
                f"{name}/label",
                self.server.scene.add_label(
                    f"{name}/label",
                    str(number) if c.passed else f"{number}: FAILS",
                    position=(0.0, 0.0, size * (2.0 + 3.0 * near)),
                    anchor="bottom-center",
                ),
            )

    def _edge_segments(self, plan: Plan, t: float) -> npt.NDArray[np.float32]:
        pos = positions_at(plan, t) - (0.0, 0.0, self._z0)
        index = plan.scenario.uav_index()
        pairs = [(pos[index[a]], pos[index[b]]) for a, b in plan.scenario.formation.edges]
        return np.array(pairs, dtype=np.float32)

    def _frame_camera(self, scenario: Scenario) -> None:
        w = scenario.window
        cx, cy = (w.x_min_m + w.x_max_m) / 2, (w.y_min_m + w.y_max_m) / 2
        span = max(w.x_max_m - w.x_min_m, w.y_max_m - w.y_min_m)
        # viser's default clipping planes (0.01 to 1000 scene units) would cut a kilometre-wide
        # window in half: scale them with the window, for new viewers and connected ones alike.
        cameras: list[Any] = [self.server.initial_camera]
        cameras += [c.camera for c in self.server.get_clients().values()]
        for cam in cameras:
            cam.near, cam.far = span * 1e-4, span * 10.0
            cam.position = (cx - 0.55 * span, cy - 0.9 * span, 0.7 * span)
            cam.look_at = (cx, cy, 0.0)

    # ----------------------------------------------------------------- animation
    def _slide(self, t: float) -> None:
        # viser's typed stubs declare GuiInputHandle.value read-only, but its setter is public API.
        self._time.value = t  # type: ignore[misc]

    def _draw_time(self) -> None:
        with self._lock:
            plan = self._plan
            if plan is None:
                return
            t = float(self._time.value)
            pos = positions_at(plan, t) - (0.0, 0.0, self._z0)
            self._clock.content = clock_text(plan, t)
            with self.server.atomic():
                for n, u in enumerate(plan.uavs):
                    self._nodes[f"/uav/{u.id}/body"].position = tuple(pos[n])
                if "/formation/edges" in self._nodes:
                    self._nodes["/formation/edges"].points = self._edge_segments(plan, t)

    def _toggle_play(self) -> None:
        if self._playing.is_set():
            self._playing.clear()
            self._play.label = "Play"
        else:
            if self._time.value >= self._time.max:
                self._slide(0.0)
            self._playing.set()
            self._play.label = "Pause"

    def _run_player(self) -> None:
        """Advance the slider in real time divided by a factor that makes any plan last ~20 s."""
        last = time.monotonic()
        while not self._stop.wait(_FRAME_S):
            now = time.monotonic()
            dt, last = now - last, now
            if not self._playing.is_set():
                continue
            speedup = SPEEDS.get(self._speed.value, 0.0) or max(self._time.max / 20.0, 1.0)
            value = min(self._time.value + dt * speedup, self._time.max)
            self._slide(value)
            self._draw_time()
            if value >= self._time.max:
                self._playing.clear()
                self._play.label = "Play"
