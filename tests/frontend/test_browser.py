"""The operator's web client in a real browser: Debian's Chromium (headless, driven by Playwright)
against a real ``gpso serve`` on loopback with the 3-D view on, and real MAVSDK vehicles.

Screenshots of the editor, the results, the 3-D view and the fleet panel are written to
test-output/ui/.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import rasterio
from PIL import Image
from playwright.sync_api import Browser, Dialog, Frame, Page, expect, sync_playwright
from rasterio.transform import from_origin

from gpso.scenario import Plan
from gpso.terrain.frame import local_frame
from gpso.terrain.validation import load_scenario
from gpso.vehicle.layout import MissionSettings, build_missions
from gpso.vehicle.link import Vehicle
from tests.support.api import wait_for
from tests.support.dems import split_dem
from tests.support.scenarios import REPO, short_hop, six_uavs, small_triangle
from tests.support.server import Server
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.autopilot import Param, State
from tests.support.vehicles.copter_flight import FlyingArduCopter
from tests.support.vehicles.holding import holds
from tests.support.vehicles.links import LossyProxy, UdpVehicle
from tests.support.vehicles.mavsdk_peer import free_udp_port
from tests.support.vehicles.px4 import Px4
from tests.support.vehicles.px4_flight import FlyingPx4
from tests.support.vehicles.udp_fleet import flying_formation
from tests.support.viser_client import click_node, drag_gizmo
from tests.support.waiting import wait_until
from tests.support.wording import not_in_operator_words

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]
SHOTS = REPO / "test-output" / "ui"
LONG = 240_000  # ms: a comparison on the quick preset, on a loaded 2-core machine


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    assert (REPO / "frontend/dist/index.html").is_file(), "build the web client: make frontend"
    s = Server(tmp_path_factory.mktemp("ui") / "data", workers=2, viz=True).start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    assert Path(CHROMIUM).is_file(), f"{CHROMIUM} is missing: apt-get install chromium"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture
def page(browser: Browser, server: Server) -> Iterator[Page]:
    context = browser.new_context(viewport={"width": 1366, "height": 768})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server.url)
    _ready(pg)
    yield pg
    context.close()
    assert errors == [], f"uncaught errors in the page: {errors}"


def _reload(page: Page) -> Dialog | None:
    """Reload, accepting the "leave with unsaved changes?" question the client then asks (it
    keeps the work in the browser; these reloads are on purpose); returns that question."""
    asked: list[Dialog] = []

    def leave(d: Dialog) -> None:
        asked.append(d)
        d.accept()

    page.on("dialog", leave)
    try:
        page.reload()
    finally:
        page.remove_listener("dialog", leave)
    return asked[0] if asked else None


def _frames(frame: Frame, n: int) -> None:
    """Wait for ``n`` animation frames of ``frame`` (drawn, for a screenshot that shows it)."""
    frame.evaluate(
        """(n) => new Promise((done) => {
            let seen = 0;
            const step = () => (++seen >= n ? done() : requestAnimationFrame(step));
            requestAnimationFrame(step);
        })""",
        n,
    )


def _ready(page: Page) -> None:
    """The client has loaded the first scenario and the job list, and validated it."""
    expect(page.locator("body")).to_have_attribute("data-ready", "true")
    expect(page.locator("#validity")).to_have_text("valid")


def _shot(page: Page, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=SHOTS / f"{name}.png")


def _load(page: Page, scenario_id: str) -> None:
    page.select_option("#scenario-select", scenario_id)
    page.click("#load-scenario")
    expect(page.locator("#status")).to_have_text(f"loaded {scenario_id}")


def _marker(page: Page, title: str) -> tuple[float, float]:
    """The screen position of a map marker (Leaflet puts the icon's anchor at its box)."""
    box = page.locator(f'.leaflet-marker-icon[title="{title}"]').bounding_box()
    assert box is not None, f"no marker {title!r} on the map"
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def _drag(page: Page, start: tuple[float, float], end: tuple[float, float]) -> None:
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(*end, steps=12)
    page.mouse.up()


def _done_job(server: Server, **extra: Any) -> str:
    with httpx.Client(base_url=server.url, timeout=30) as c:
        job = c.post("/api/jobs", json={"scenario": small_triangle(**extra)}).json()
        assert wait_for(c, job["id"])["status"] == "done"
    return str(job["id"])


def _show(page: Page, job_id: str) -> None:
    _reload(page)
    _ready(page)
    page.click("#tab-runs")
    page.locator(f'#job-table tr[data-job="{job_id}"] button', has_text="Show").click()
    expect(page.locator("path.plan-path")).to_have_count(3)


def _orthophoto(path: Path, red_at: tuple[float, float]) -> Path:
    """An RGB orthophoto of 1 m pixels over the synthetic DEM (UTM 56S, E 334000-334800,
    N 6250000-6250800): green, with a 40 m red square centred at ``red_at`` (E, N)."""
    data = np.zeros((3, 800, 800), dtype=np.uint8)
    data[1] = 170
    col, row = round(red_at[0] - 334000.0), round(6250800.0 - red_at[1])
    data[:, row - 20 : row + 20, col - 20 : col + 20] = np.array([240, 10, 10])[:, None, None]
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=800,
        height=800,
        count=3,
        dtype="uint8",
        crs="EPSG:32756",
        transform=from_origin(334000.0, 6250800.0, 1.0, 1.0),
    ) as dst:
        dst.write(data)
    return path


def _expect_colour_at(page: Page, tmp_path: Path, local: tuple[float, float], red: bool) -> None:
    """The screen colour at local (x, y) of the map window (the basemap image spans it exactly)
    is red-dominated or green-dominated (the hillshade only shades it)."""
    box = page.locator("img.basemap").bounding_box()
    assert box is not None
    w = json.loads(page.evaluate("localStorage.getItem('gpso-working-scenario')"))["scenario"][
        "window"
    ]
    fx = (local[0] - w["x_min_m"]) / (w["x_max_m"] - w["x_min_m"])
    fy = (w["y_max_m"] - local[1]) / (w["y_max_m"] - w["y_min_m"])
    x, y = box["x"] + fx * box["width"], box["y"] + fy * box["height"]
    shot = tmp_path / "pixel.png"
    page.screenshot(path=shot, clip={"x": x - 2, "y": y - 2, "width": 4, "height": 4})
    r, g, b = (int(v) for v in np.asarray(Image.open(shot).convert("RGB"))[2, 2])
    assert (r > g + 60 and r > b + 60) if red else (g > r + 60), (local, (r, g, b))


def test_edit_validate_run_and_compare(page: Page) -> None:
    _load(page, "triangle")
    home = _marker(page, "obstacle c1")
    _drag(page, home, _marker(page, "f2 start"))
    # The inline error at the UAV's row, on the marker, and in the header's count.
    # Named as the operator names it (the field path stays in the title, for REST clients).
    inline = page.locator('#editor .err[data-for="uavs[2]"]')
    expect(inline).to_contain_text("f2's start: inside obstacle 'c1'")
    expect(inline).to_have_attribute("title", "uavs[2].start")
    expect(page.locator(".problem-tip")).to_contain_text("f2's start: inside obstacle 'c1'")
    expect(page.locator("#validity")).to_have_text("1 problem")
    start_x = page.locator('[data-loc="uavs[2].start"]').first
    expect(start_x).to_have_attribute("aria-invalid", "true")
    # Run stays in view at 1366×768 (the sidebar's foot) and is off, saying why.
    expect(page.locator("#run-gpso")).to_be_disabled()
    expect(page.locator("#run-why")).to_contain_text(
        "Fix the problem first: f2's start: inside obstacle 'c1'"
    )
    bar = page.locator("#run-bar").bounding_box()
    assert bar is not None and bar["y"] + bar["height"] <= 768
    _shot(page, "editor-invalid")

    _drag(page, _marker(page, "obstacle c1"), home)
    expect(page.locator("#validity")).to_have_text("valid")
    expect(page.locator("#run-gpso")).to_be_enabled()
    expect(page.locator("#run-why")).to_have_text("")
    x_text = page.get_by_label("c1 x (m)").input_value()
    y_text = page.get_by_label("c1 y (m)").input_value()
    x, y = float(x_text), float(y_text)
    assert abs(x - 60) < 0.5 and abs(y - 20) < 0.5  # back where it was, to a pixel
    # The keyboard does what the drag does: focus the marker, arrows move it 1 % of the window.
    page.locator('.leaflet-marker-icon[title="obstacle c1"]').focus()
    page.keyboard.press("ArrowRight")
    expect(page.get_by_label("c1 x (m)")).not_to_have_value(x_text)
    page.keyboard.press("Shift+ArrowUp")  # the marker keeps the focus across the redraw
    expect(page.get_by_label("c1 y (m)")).not_to_have_value(y_text)
    assert float(page.get_by_label("c1 x (m)").input_value()) == pytest.approx(x + 1)
    assert float(page.get_by_label("c1 y (m)").input_value()) == pytest.approx(y + 10)

    expect(page.locator("#budget-preset")).to_have_value("quick")
    page.click("#run-compare")
    # Run keeps the view on show: the map, with the runs' progress on it.
    expect(page.locator("#tab-map")).to_have_attribute("aria-selected", "true")
    expect(page.locator("#map-progress")).to_contain_text("gpso")
    page.click("#tab-runs")
    done = page.locator('#job-table tr[data-status="done"]')
    expect(done).to_have_count(3, timeout=LONG)
    for row in done.all():
        expect(row.get_by_role("progressbar")).to_have_attribute("aria-valuenow", "100")
    expect(page.locator("#convergence-plot canvas")).to_have_count(1)

    page.click("#tab-map")
    expect(page.locator("path.plan-path")).to_have_count(3)
    expect(page.locator(".wp")).to_have_count(3 * 10)  # K = 10 numbered waypoints per UAV
    # The compared plans on the same map, dashed, with a legend that toggles each.
    legend = page.get_by_role("group", name="Plans on the map")
    for algorithm in ("gpso", "rigid", "independent"):
        expect(legend).to_contain_text(algorithm)
    expect(page.locator("path.overlay-path")).to_have_count(2 * 3)
    page.get_by_label("show the rigid plan").uncheck()
    expect(page.locator("path.overlay-rigid")).to_have_count(0)
    expect(page.locator("path.overlay-path")).to_have_count(3)
    page.get_by_label("show the rigid plan").check()
    _shot(page, "editor-with-plan")

    page.click("#tab-results")
    table = page.locator("#comparison-table")
    for algorithm in ("gpso", "rigid", "independent"):
        expect(table.locator("thead")).to_contain_text(algorithm)
    expect(table.locator('td[data-alg="gpso"]').first).to_have_text("field-safe")
    expect(page.locator("#results-verdict")).to_contain_text("Field-safe")
    expect(page.locator("#safety-checks tbody tr")).to_have_count(7)
    # The tolerances of the timed plan, beside its checks: the start skew names its pair.
    expect(page.locator("#tolerances")).to_contain_text(
        re.compile(
            r"a start skew of (at least )?\d+\.\d\d s.*along the track.*before touching", re.S
        )
    )
    total = table.locator("tr", has_text="Total length").locator("td")
    expect(total).to_have_count(3)
    for cell in total.all():
        assert cell.inner_text().endswith(" m") and float(cell.inner_text()[:-2]) > 200
    # Each cost carries its five terms and weights on hover (eq. 1); each picture says whose.
    cost = table.locator("tr", has_text="Cost leader").locator('td[data-alg="gpso"] span')
    expect(cost).to_have_attribute(
        "title", re.compile(r"J1 formation .* × ω 0\.01 = .*J5 smoothness", re.S)
    )
    expect(table.locator("thead")).to_contain_text("job ")
    expect(page.locator("figure", has=page.locator("#ffi-plot"))).to_contain_text(
        re.compile(r"FFI per waypoint \(eq\. 25\) — \w+, job [0-9a-f]{8}")
    )
    expect(page.locator("#ffi-plot canvas")).to_have_count(1)
    expect(page.locator("#speed-plot canvas")).to_have_count(1)
    _shot(page, "results")
    # A reload brings back the tab, the plan on show (over the operator's own scenario, not a
    # read-only copy of it) and the whole comparison.
    _reload(page)
    _ready(page)
    expect(page.locator("#tab-results")).to_have_attribute("aria-selected", "true")
    for algorithm in ("gpso", "rigid", "independent"):
        expect(table.locator("thead")).to_contain_text(algorithm)
    expect(table.locator('td[data-alg="rigid"]').first).not_to_be_empty()
    expect(page.locator("#results-verdict")).to_contain_text("Field-safe")
    expect(page.locator("#viewing")).to_be_hidden()
    page.click("#tab-map")
    expect(page.locator("path.plan-path")).to_have_count(3)
    _shot(page, "results-after-reload")


def test_bad_input_is_said_in_the_operators_words(page: Page) -> None:
    """A negative radius and an empty altitude band at once: each said as the operator names
    the place, with what it must be and what it is; both ends of the band outlined; the
    invalid obstacle stays on the map, outlined, beside the other problem; the run bar lists
    both. No text anywhere in the client is the validator's own or a field's internal name."""
    _load(page, "triangle")
    page.get_by_label("c2 radius (m)").fill("-5")
    page.get_by_label("h max", exact=True).fill("50")
    page.get_by_label("h min", exact=True).fill("60")
    expect(page.locator("#validity")).to_have_text("2 problems")
    radius = "Obstacle c2: radius must be more than 0 m (it is −5 m)"
    band = "Altitude band: the floor (60 m) must be below the ceiling (50 m)"
    expect(page.locator("#editor")).to_contain_text(radius)
    expect(page.locator("#editor")).to_contain_text(band)
    for name in ("h min", "h max"):
        expect(page.get_by_label(name, exact=True)).to_have_attribute("aria-invalid", "true")
    expect(page.get_by_label("c2 radius (m)")).to_have_attribute("aria-invalid", "true")
    c2 = page.locator('.leaflet-marker-icon[title="obstacle c2"]')
    expect(c2.locator(".marker")).to_be_visible()
    expect(c2.locator(".marker")).to_have_class(re.compile(r"\binvalid\b"))
    expect(page.locator(".problem-tip")).to_contain_text(radius)
    why = page.locator("#run-why")
    expect(why).to_contain_text("Fix the 2 problems first: ")
    expect(why).to_contain_text(radius)
    expect(why).to_contain_text(band)
    _shot(page, "editor-bad-input")
    shown = page.locator("body").inner_text()
    assert not_in_operator_words(shown) is None, not_in_operator_words(shown)


def test_trials_histogram_and_the_3d_view_with_obstacle_drags(page: Page, server: Server) -> None:
    job_id = _done_job(server, trials=4)
    _show(page, job_id)
    page.click("#tab-results")
    expect(page.locator("#histogram-figure")).to_be_visible()
    expect(page.locator("#histogram-figure")).to_contain_text("4 trials")
    expect(page.locator("#histogram-plot canvas")).to_have_count(3)  # one per UAV

    page.click("#tab-3d")
    frame = page.frame_locator("#viz-frame")
    expect(frame.locator("canvas").first).to_be_visible(timeout=30_000)

    def scene() -> dict[str, Any]:
        state: dict[str, Any] = httpx.get(f"{server.url}/api/viz").json()
        return state

    def connected() -> dict[str, Any] | None:  # the viewer's websocket, showing this job
        state = scene()
        return state if state["clients"] >= 1 and state["job_id"] == job_id else None

    viz = wait_until(connected, 20, "the 3-D viewer connecting", every=0.2)
    for node in (
        "/terrain",
        "/obstacles/c2",
        "/uav/leader/path",
        "/uav/f1/body",
        "/formation/edges",
    ):
        assert node in viz["nodes"]
    frame.get_by_role("button", name="Play").click()  # the formation flies its timed paths
    wait_until(lambda: scene()["time_s"] > 0, 5, "playback")
    _frames(next(f for f in page.frames if "/api/viz/scene" in f.url), 10)  # drawn a few times
    _shot(page, "3d-view")

    # The operator drags obstacle c2's gizmo in the viewer. The job's scenario is on show
    # read-only, so the move is refused and said; on an editable copy the editor takes it.
    relay = server.url.replace("http://", "ws://") + "/api/viz/scene"
    origin = {"Origin": server.url}
    # its arrows show
    click_node(relay, "/obstacles/c2/cylinder", lambda: scene()["selected"] == "c2", origin)
    before = scene()["revision"]
    drag_gizmo(
        relay, "/obstacles/c2", (30.0, 45.0, 40.0), lambda: scene()["revision"] != before, origin
    )
    expect(page.locator("#viz-status")).to_contain_text("not taken while a job’s scenario")
    expect(page.get_by_label("c2 x (m)")).to_have_value("40")
    page.click("#edit-copy")
    # the scene was reset
    click_node(relay, "/obstacles/c2/cylinder", lambda: scene()["selected"] == "c2", origin)
    before = scene()["revision"]
    drag_gizmo(
        relay, "/obstacles/c2", (33.5, 47.25, 40.0), lambda: scene()["revision"] != before, origin
    )
    expect(page.get_by_label("c2 x (m)")).to_have_value("33.5", timeout=10_000)
    expect(page.get_by_label("c2 y (m)")).to_have_value("47.25")
    expect(page.locator("#viz-status")).to_contain_text("Moved in the 3-D view: c2")


def test_upload_to_a_fleet_of_three_then_with_one_drone_down(
    page: Page, server: Server, tmp_path: Path
) -> None:
    """The fleet panel against a mixed fleet on real UDP ports, two vehicles that behave as
    ArduCopter does and one as PX4 does (tests/support/vehicles), each behind a relay that
    drops, duplicates and reorders 10 % of the datagrams both ways: each shows ready live, with
    its flight parameters, before the upload is enabled; one click verifies all three, each
    mission laid out for its vehicle's autopilot; with one gone, it says so and the upload
    needs the operator's second override."""
    job_id = _done_job(server, seed=5)
    ports = [free_udp_port() for _ in range(3)]
    kinds: list[type[ArduCopter | Px4]] = [ArduCopter, Px4, ArduCopter]
    copters = [
        UdpVehicle(kind(Vehicle(f"v{n}", "udp", n)), port)
        for n, kind, port in zip((1, 2, 3), kinds, ports, strict=True)
    ]
    relays = [
        LossyProxy(port, n, drop=0.10, duplicate=0.10, reorder=0.10) for n, port in enumerate(ports)
    ]
    ports = [r.port for r in relays]
    try:
        _show(page, job_id)
        page.click("#tab-fleet")
        # Each connection is checked as it is typed, by the server's own rule.
        page.get_by_label("leader connection").fill("udpout:127.0.0.1:70000")
        expect(page.locator("#conn-err-leader")).to_have_text("port 70000 is outside 1..65535")
        page.get_by_label("leader connection").fill("udpout:127.0.0.1:14550@1")
        expect(page.locator("#conn-err-leader")).to_contain_text("expected udpin:/udpout:/tcp")
        page.get_by_label("leader connection").press("Tab")
        expect(page.locator("#upload-fleet")).to_be_disabled()
        for uav, n, port in zip(("leader", "f1", "f2"), (1, 2, 3), ports, strict=True):
            page.get_by_label(f"{uav} connection").fill(f"udpout:127.0.0.1:{port}")
            page.get_by_label(f"{uav} system id").fill(str(n))
        ready = page.locator('td.ready[data-ready="yes"]')
        expect(ready).to_have_count(3, timeout=30_000)  # probed live: heartbeat, GPS, home
        expect(page.locator('td.ready[data-uav="leader"]')).to_contain_text("ardupilot")
        f1 = page.locator('td.ready[data-uav="f1"]')
        expect(f1).to_contain_text("px4")
        expect(f1).to_contain_text("flies 5 m/s, 3 m/s², radius 10 m, RTL 60 m")
        expect(page.locator("#upload-fleet")).to_be_enabled()
        page.click("#upload-fleet")
        expect(page.locator("#upload-dialog")).to_be_visible()
        expect(page.locator("#upload-summary li")).to_have_count(3)
        expect(page.locator("#upload-summary")).to_contain_text("(system 2, px4 mission): ready")
        page.click("#upload-confirm")
        expect(page.locator('td.drone[data-status="verified"]')).to_have_count(3, timeout=60_000)
        expect(page.locator("#upload-result")).to_have_text("All 3 drones verified.")
        plan = Plan.model_validate(httpx.get(f"{server.url}/api/jobs/{job_id}/plan").json())
        for c, autopilot, m in zip(
            copters, ("ardupilot", "px4", "ardupilot"), plan.uavs, strict=True
        ):
            missions = build_missions(plan, MissionSettings(autopilot=autopilot))
            assert holds(c.autopilot, next(x for x in missions if x.uav_id == m.id))
        _shot(page, "fleet-verified")

        copters[1].stop()  # f1's vehicle is gone
        _reload(page)  # the assignments are remembered for this scenario
        _show(page, job_id)
        page.click("#tab-fleet")
        expect(page.get_by_label("f1 connection")).to_have_value(f"udpout:127.0.0.1:{ports[1]}")
        gone = page.locator('td.ready[data-uav="f1"]')
        expect(gone).to_have_attribute("data-ready", "no", timeout=30_000)
        expect(gone).to_contain_text("no heartbeat from system 2")
        expect(page.locator("#fleet-not-ready")).to_contain_text("f1: no heartbeat")
        expect(page.locator("#upload-fleet")).to_be_disabled()
        page.check("#accept-not-ready")
        page.click("#upload-fleet")
        expect(page.locator("#upload-summary")).to_contain_text("f1 → ")
        expect(page.locator("#upload-summary")).to_contain_text("NOT READY")
        page.click("#upload-confirm")
        result = page.locator("#upload-result")
        expect(result).to_contain_text("2 of 3 drones verified — f1 not", timeout=60_000)
        failed = page.locator('td.drone[data-uav="f1"]')
        expect(failed).to_have_attribute("data-status", "failed")
        expect(failed).to_contain_text("no heartbeat")
        expect(failed.get_by_role("alert")).to_contain_text("No heartbeat")
        expect(page.locator('td.drone[data-status="verified"]')).to_have_count(2)
        _shot(page, "fleet-one-down")
    finally:
        for r in relays:
            r.stop()
        for c in copters:
            c.stop()


def test_undo_redo_reload_and_the_unsaved_changes_prompt(page: Page) -> None:
    """Nothing is lost: every edit can be undone and redone (buttons and keys), a reload brings
    back the working scenario with its unsaved changes, and loading another one over unsaved
    changes asks first."""
    _load(page, "triangle")
    expect(page.locator("#undo")).to_be_disabled()
    expect(page.locator("#unsaved")).to_be_hidden()
    x = page.get_by_label("c1 x (m)")
    x.fill("61.5")  # one field typed: one step
    page.get_by_label("h max", exact=True).fill("30")
    expect(page.locator("#unsaved")).to_be_visible()
    page.click("#undo")
    expect(page.get_by_label("h max", exact=True)).to_have_value("35")
    expect(x).to_have_value("61.5")
    page.click("#undo")
    expect(page.get_by_label("c1 x (m)")).to_have_value("60")
    expect(page.locator("#unsaved")).to_be_hidden()  # back to what is stored
    page.click("#redo")
    expect(page.get_by_label("c1 x (m)")).to_have_value("61.5")
    page.locator("body").press("Control+Shift+Z")
    expect(page.get_by_label("h max", exact=True)).to_have_value("30")
    page.locator("body").press("Control+z")
    expect(page.get_by_label("h max", exact=True)).to_have_value("35")
    page.locator("body").press("Control+Shift+Z")
    # The sidebar widened by its corner keeps its width, like the work.
    page.evaluate("document.getElementById('editor').style.width = '600px'")
    page.wait_for_function("Number(localStorage.getItem('gpso-sidebar-width')) >= 590")
    # A reload keeps the work, unsaved changes included (and, with unsaved changes, asks).
    leaving = _reload(page)
    assert leaving is not None and leaving.type == "beforeunload"
    expect(page.locator("body")).to_have_attribute("data-ready", "true")
    expect(page.locator("#status")).to_contain_text("restored your working scenario")
    expect(page.get_by_label("c1 x (m)")).to_have_value("61.5")
    expect(page.get_by_label("h max", exact=True)).to_have_value("30")
    expect(page.locator("#unsaved")).to_be_visible()
    width = page.locator("#editor").bounding_box()
    assert width is not None and abs(width["width"] - 600) < 2
    # Loading another scenario over unsaved changes asks; declined, nothing changes.
    asked: list[str] = []

    def decline(d: Any) -> None:
        asked.append(d.message)
        d.dismiss()

    page.once("dialog", decline)
    page.select_option("#scenario-select", "demo-terrain")
    page.click("#load-scenario")
    expect(page.get_by_label("h max", exact=True)).to_have_value("30")
    assert asked and "unsaved changes" in asked[0]
    page.once("dialog", lambda d: d.accept())
    page.click("#load-scenario")
    expect(page.locator("#status")).to_have_text("loaded demo-terrain")
    expect(page.locator("#undo")).to_be_disabled()


def test_show_opens_a_job_read_only_and_the_own_scenario_comes_back(
    page: Page, server: Server
) -> None:
    """*Show* of a job planned with another scenario (the small-budget triangle) never replaces
    the operator's work: the job's scenario is on show read-only, named (a reload brings that
    back), and "back to my scenario" brings the own one back with its unsaved edits and undo
    history; "edit a copy" makes the job's scenario a new, unsaved one."""
    job_id = _done_job(server)
    _load(page, "triangle")
    page.get_by_label("c1 x (m)").fill("61.5")
    expect(page.locator("#unsaved")).to_be_visible()
    _show(page, job_id)
    banner = page.locator("#viewing")
    expect(banner).to_contain_text(f"Viewing job {job_id[:8]}")
    expect(banner).to_contain_text("read-only. Your scenario “triangle” is kept.")
    expect(page.get_by_label("c1 x (m)")).to_have_value("60")  # the job's scenario
    expect(page.get_by_label("c1 x (m)")).to_be_disabled()
    expect(page.locator("#read-only-note")).to_be_visible()
    expect(page.locator("#run-gpso")).to_be_disabled()
    expect(page.locator("#run-why")).to_contain_text("Edit a copy")
    expect(page.locator("#save-scenario")).to_be_disabled()
    expect(page.locator("#undo")).to_be_disabled()
    before = _marker(page, "obstacle c4")
    box = page.locator("#map").bounding_box()
    assert box is not None and box["y"] < before[1] < box["y"] + box["height"]  # on the map
    other = _marker(page, "obstacle c3")
    _drag(page, before, (before[0] - 40, before[1] + 20))  # it pans the map, moves no marker
    after, other_after = _marker(page, "obstacle c4"), _marker(page, "obstacle c3")
    # (a pan may land on a fraction of a pixel: the markers' offset stays within one)
    assert abs((after[0] - other_after[0]) - (before[0] - other[0])) <= 1.0
    assert abs((after[1] - other_after[1]) - (before[1] - other[1])) <= 1.0
    expect(page.get_by_label("c4 x (m)")).to_have_value("80")
    _shot(page, "viewing-job")
    # A reload brings back what was on show (the job's scenario, read-only, and its plan), and
    # the operator's own work is still kept aside (what this browser keeps).
    _reload(page)
    _ready(page)
    expect(banner).to_contain_text(f"Viewing job {job_id[:8]}")
    expect(page.locator("path.plan-path")).to_have_count(3)
    page.click("#back-to-mine")
    expect(banner).to_be_hidden()
    expect(page.get_by_label("c1 x (m)")).to_have_value("61.5")
    expect(page.locator("#unsaved")).to_be_visible()
    # Back to my scenario: as it was, undo history included, no plan of another on show.
    page.get_by_label("c1 x (m)").fill("62")
    page.click("#tab-runs")
    page.locator(f'#job-table tr[data-job="{job_id}"] button', has_text="Show").click()
    expect(banner).to_be_visible()
    page.click("#back-to-mine")
    expect(banner).to_be_hidden()
    expect(page.get_by_label("c1 x (m)")).to_be_enabled()
    expect(page.locator("#unsaved")).to_be_visible()
    expect(page.get_by_label("c1 x (m)")).to_have_value("62")
    expect(page.locator("path.plan-path")).to_have_count(0)
    page.click("#undo")
    expect(page.get_by_label("c1 x (m)")).to_have_value("61.5")
    # Edit a copy: asks first (the own scenario has unsaved changes), then the job's scenario is
    # the working one, unsaved and editable, with its plan still on show.
    page.click("#tab-runs")
    page.locator(f'#job-table tr[data-job="{job_id}"] button', has_text="Show").click()
    expect(banner).to_be_visible()
    asked: list[str] = []

    def accept(d: Any) -> None:
        asked.append(d.message)
        d.accept()

    page.once("dialog", accept)
    page.click("#edit-copy")
    expect(banner).to_be_hidden()
    assert asked and "unsaved changes" in asked[0]
    expect(page.get_by_label("c1 x (m)")).to_be_enabled()
    expect(page.get_by_label("c1 x (m)")).to_have_value("60")
    expect(page.locator("#unsaved")).to_be_visible()
    expect(page.locator("#status")).to_contain_text("editing a copy")
    expect(page.locator("path.plan-path")).to_have_count(3)
    expect(page.locator("#run-gpso")).to_be_enabled()


def test_the_keyboard_reaches_the_views_and_run_first(page: Page) -> None:
    """Skip links are the first Tab stops; the views come before the sidebar in the focus
    order (the sidebar stays on the left); the map's axis labels are not Tab stops."""
    page.keyboard.press("Tab")
    expect(page.get_by_role("link", name="Skip to the map and views")).to_be_focused()
    page.keyboard.press("Tab")
    skip_run = page.get_by_role("link", name="Skip to Run")
    expect(skip_run).to_be_focused()
    skip_run.press("Enter")
    expect(page.locator("#run-gpso")).to_be_focused()
    views_first = page.evaluate("""() => Boolean(document.querySelector('main')
        .compareDocumentPosition(document.getElementById('editor'))
        & Node.DOCUMENT_POSITION_FOLLOWING)""")
    assert views_first
    main_box = page.locator("main").bounding_box()
    editor_box = page.locator("#editor").bounding_box()
    assert main_box is not None and editor_box is not None and editor_box["x"] < main_box["x"]
    _load(page, "triangle")  # a flat map: the metre grid and its axis labels
    expect(page.locator(".grid-label").first).to_be_attached()
    assert page.locator(".grid-label[tabindex]").count() == 0
    # Where on Earth: a metric scale bar at every zoom, and a north arrow.
    scale = page.locator(".leaflet-control-scale-line")
    expect(scale).to_have_text(re.compile(r"^\d+ (m|km)$"))
    page.locator(".leaflet-control-zoom-in").click()
    expect(scale).to_have_text(re.compile(r"^\d+ (m|km)$"))
    expect(page.get_by_role("img", name="north arrow")).to_be_visible()
    # The cursor's latitude and longitude, as pyproj computes them for the scenario's frame.
    box = page.locator("#map").bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5)
    readout = page.locator("#cursor-readout")
    expect(readout).to_have_attribute("data-lat", re.compile(r"^-?\d"))
    expect(readout).to_contain_text("ground 0.0 m AMSL")
    # The last answer in (one request at a time, the latest next): the reading stops changing.
    read = "(el) => [el.dataset.x, el.dataset.y, el.dataset.lat, el.dataset.lon]"
    seen: list[list[str]] = []

    def settled() -> list[str] | None:
        seen.append(readout.evaluate(read))
        return seen[-1] if len(seen) > 1 and seen[-1] == seen[-2] else None

    got = wait_until(settled, 10, "the cursor's reading settling", every=0.2)
    x, y, lat_read, lon_read = (float(v) for v in got)  # one reading: the four agree
    lat, lon = local_frame(load_scenario("triangle")[0]).geodetic([x], [y])
    assert lat_read == pytest.approx(lat[0], abs=1e-9)
    assert lon_read == pytest.approx(lon[0], abs=1e-9)


AXE = REPO / "frontend/node_modules/axe-core/axe.min.js"


#: The fields on screen whose value is wider than the room its field gives it (selects by the
#: chosen option's text, number fields less their spin buttons), measured in the field's font.
TRUNCATED = """() => {
  const ctx = document.createElement('canvas').getContext('2d');
  const out = [];
  const fields = 'input:not([type=file]):not([type=checkbox]):not([type=range]), select';
  for (const el of document.querySelectorAll(fields)) {
    if (el.offsetParent === null) continue;
    const cs = getComputedStyle(el);
    ctx.font = `${cs.fontWeight} ${cs.fontSize} ${cs.fontFamily}`;
    const text = el.tagName === 'SELECT' ? (el.selectedOptions[0]?.textContent ?? '') : el.value;
    const chrome = el.tagName === 'SELECT' ? 20 : el.type === 'number' ? 16 : 0;
    const room = el.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight) - chrome;
    const name = el.getAttribute('aria-label') || el.id;
    if (ctx.measureText(text).width > room + 0.5) out.push(`${name}: ${text}`);
  }
  return out;
}"""


@pytest.mark.parametrize("size", [(1366, 768), (1920, 1080)])
def test_no_serious_accessibility_violations_with_a_plan_on_show(
    browser: Browser, server: Server, size: tuple[int, int]
) -> None:
    """axe-core (from npm, injected from node_modules: no network) over every tab of the client
    with a plan on show, at both screen sizes: no serious or critical violation; and no field
    too narrow for its value."""
    job_id = _done_job(server)
    context = browser.new_context(viewport={"width": size[0], "height": size[1]})
    page = context.new_page()
    page.goto(server.url)
    _ready(page)
    # No value is cut off in its field (the custom budget shows every field there is).
    for scenario in ("triangle", "demo-terrain"):
        _load(page, scenario)
        page.select_option("#budget-preset", "custom")
        for tab in ("map", "fleet"):
            page.click(f"#tab-{tab}")
            assert page.evaluate(TRUNCATED) == [], (scenario, tab)
    _show(page, job_id)
    found: dict[str, list[str]] = {}
    for tab in ("map", "runs", "results", "fleet"):
        page.click(f"#tab-{tab}")
        expect(page.locator(f"#panel-{tab}")).to_be_visible()
        page.add_script_tag(path=str(AXE))
        violations = page.evaluate("""async () => (await axe.run(document, {
            runOnly: ['wcag2a', 'wcag2aa', 'best-practice'], exclude: [['#viz-frame']]}))
            .violations.filter((v) => ['serious', 'critical'].includes(v.impact))
            .map((v) => `${v.id}: ${v.nodes.map((n) => n.target.join(' ')).join(', ')}`)""")
        if violations:
            found[tab] = violations
        _shot(page, f"tab-{tab}-{size[0]}x{size[1]}")
    context.close()
    assert found == {}


def test_the_best_plan_so_far_is_drawn_live_and_finish_now_keeps_it(page: Page) -> None:
    """Anytime plans: a long GPSO run draws its best plan so far on the map as it improves;
    *Finish now* ends it within seconds with that plan on show, certified, saying so."""
    _load(page, "triangle")
    page.select_option("#budget-preset", "custom")
    for name, value in [
        ("Leader (outer loop) particles", "30"),
        ("Leader (outer loop) iterations", "400"),
        ("Leader (outer loop) patience", "0"),
        ("Followers (inner loop) particles", "20"),
        ("Followers (inner loop) iterations", "20"),
    ]:
        page.get_by_label(name, exact=True).fill(value)
    expect(page.locator("#validity")).to_have_text("valid")
    page.click("#run-gpso")
    expect(page.locator("#tab-map")).to_have_attribute("aria-selected", "true")
    strip = page.locator("#map-progress")
    expect(strip.get_by_role("progressbar")).to_contain_text("iterations", timeout=60_000)
    expect(strip.get_by_role("button", name="Finish now")).to_be_visible()
    expect(page.locator("path.live-path")).to_have_count(3, timeout=60_000)
    expect(page.locator("#live-note")).to_contain_text(
        re.compile(r"best so far — gpso \w{8}, iteration \d+ of 400")
    )
    expect(page.locator("#run-finish")).to_be_visible()
    expect(page.locator("#live-note")).to_contain_text(re.compile(r"iteration ([3-9]|\d\d+) of"))
    _shot(page, "map-live-plan")
    page.click("#run-finish")
    expect(page.locator("path.plan-path")).to_have_count(3, timeout=30_000)
    expect(page.locator("path.live-path")).to_have_count(0)
    expect(page.locator("#map-verdict")).to_contain_text("Field-safe")
    expect(page.locator("#map-verdict")).to_contain_text(
        re.compile(r"finished early after \d+ of 400 outer iterations")
    )
    expect(page.locator("#run-finish")).to_be_hidden()
    expect(strip).to_be_hidden()


def test_auto_replan_on_a_dropped_drag_seeds_with_the_plan_on_show(
    page: Page, server: Server
) -> None:
    """Replanning: with "auto" on, dropping a dragged obstacle replans at once, seeded with the
    plan on show (the job says so), and the new plan replaces it on the map."""
    _load(page, "triangle")
    expect(page.locator("#run-replan")).to_be_disabled()  # no plan on show yet
    page.click("#run-gpso")
    expect(page.locator("path.plan-path")).to_have_count(3, timeout=LONG)
    page.click("#tab-map")
    expect(page.locator("#run-replan")).to_be_enabled()
    jobs_before = httpx.get(f"{server.url}/api/jobs?limit=100").json()["items"]
    page.check("#auto-replan")
    c4 = _marker(page, "obstacle c4")
    _drag(page, c4, (c4[0] - 25, c4[1]))
    expect(page.locator("#status")).to_contain_text(re.compile(r"seeded with plan \w{8}"))
    jobs = httpx.get(f"{server.url}/api/jobs?limit=100").json()["items"]
    (replan,) = [j for j in jobs if j["id"] not in {b["id"] for b in jobs_before}]
    done = wait_for(httpx.Client(base_url=server.url, timeout=30), replan["id"])
    assert done["status"] == "done"
    plan = httpx.get(f"{server.url}/api/jobs/{replan['id']}/plan").json()
    assert sorted(plan["scenario"]["initial_paths"]) == ["f1", "f2", "leader"]
    moved = next(o for o in plan["scenario"]["obstacles"] if o["name"] == "c4")
    assert moved["x"] < 80  # planned around the dropped obstacle
    expect(page.locator("#status")).to_contain_text("gpso done", timeout=30_000)
    expect(page.locator("path.plan-path")).to_have_count(3)
    page.uncheck("#auto-replan")


def test_cancel_a_paper_scale_run(page: Page) -> None:
    _load(page, "triangle")
    page.select_option("#budget-preset", "paper")
    expect(page.get_by_label("Leader (outer loop) particles")).to_have_value("150")
    expect(page.get_by_label("Followers (inner loop) iterations")).to_have_value("100")
    page.click("#run-gpso")
    page.click("#tab-runs")
    row = page.locator("#job-table tbody tr").first
    expect(row).to_have_attribute("data-status", "running", timeout=60_000)
    expect(row.get_by_role("progressbar")).to_contain_text("iterations")
    row.get_by_role("button", name="Cancel").click()
    expect(row).to_have_attribute("data-status", "cancelled", timeout=60_000)
    expect(row).to_contain_text(re.compile(r"cancelled after \d+ outer iterations"))


@pytest.fixture(scope="module")
def token_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(
        tmp_path_factory.mktemp("ui-token") / "data",
        workers=1,
        viz=True,
        env={"GPSO_API_TOKEN": "field-secret"},
    ).start()
    yield s
    s.stop()


def test_store_export_import_and_dem_upload_with_the_token(
    browser: Browser, token_server: Server, tmp_path: Path
) -> None:
    context = browser.new_context(viewport={"width": 1366, "height": 768}, accept_downloads=True)
    page = context.new_page()
    page.goto(token_server.url)
    # Every request needs the token, reads included: the client asks for it once at load (the
    # requests that failed together share the prompt), opens a session, and retries them.
    expect(page.locator("#token-dialog")).to_be_visible()
    page.fill("#token-input", "field-secret")
    page.locator("#token-dialog button[value=ok]").click()
    _ready(page)
    _load(page, "triangle")
    # Save as new asks for the name (offering the scenario's), and refuses one already taken.
    page.once("dialog", lambda d: d.accept("triangle"))
    page.click("#save-as-scenario")
    expect(page.locator("#status")).to_contain_text("a scenario named “triangle” exists")
    page.once("dialog", lambda d: d.accept("my flight"))
    page.click("#save-as-scenario")
    expect(page.locator("#status")).to_have_text("stored as my-flight")
    expect(page.get_by_label("Name", exact=True)).to_have_value("my flight")
    expect(page.locator("#scenario-select")).to_have_value("my-flight")
    expect(page.locator("#token-dialog")).not_to_be_visible()
    auth = {"Authorization": "Bearer field-secret"}
    stored = httpx.get(f"{token_server.url}/api/scenarios/my-flight", headers=auth).json()
    assert stored["scenario"]["name"] == "my flight"

    with page.expect_download() as info:
        page.click("#export-scenario")
    exported = json.loads(Path(info.value.path()).read_text())
    assert exported["name"] == "my flight" and len(exported["uavs"]) == 3

    exported["name"] = "imported"
    exported["obstacles"] = exported["obstacles"][:2]
    (tmp_path / "in.json").write_text(json.dumps(exported))
    page.set_input_files("#import-file", str(tmp_path / "in.json"))
    expect(page.get_by_label("Name", exact=True)).to_have_value("imported")
    expect(page.locator(".leaflet-marker-icon[title^='obstacle']")).to_have_count(2)
    # A preset rebuilds the formation: four UAVs in a diamond, its six edges, the paper's weights.
    page.select_option("#formation-preset", "diamond")
    expect(page.locator("#formation-count")).to_have_value("4")
    expect(page.locator("#formation-count")).to_be_disabled()
    page.fill("#formation-spacing", "10")
    asked: list[str] = []

    def accept(d: Any) -> None:
        asked.append(d.message)
        d.accept()

    page.once("dialog", accept)  # the preset adds a UAV: it asks first
    page.click("#apply-formation")
    expect(page.locator("#editor tr[data-loc^='uavs[']")).to_have_count(4)
    assert asked and "add 1 UAV (f3)" in asked[0]
    expect(page.locator("#editor tr[data-loc^='uavs[']")).to_have_count(4)
    expect(page.locator("#editor tr[data-loc^='formation.edges[']")).to_have_count(6)
    expect(page.get_by_label("μ of f3 on edge leader–f3")).to_have_value("1")
    expect(page.locator("#validity")).to_have_text("valid")
    # A field's own problem shows at the field, as it is typed.
    page.get_by_label("h max", exact=True).fill("4")
    expect(page.locator('#editor .err[data-for="altitude"]')).to_contain_text(
        "Altitude band: the floor (5 m) must be below the ceiling (4 m)"
    )
    page.get_by_label("h max", exact=True).fill("35")
    expect(page.locator("#validity")).to_have_text("valid")

    (tmp_path / "bad.json").write_text('{"name": "x"}')
    page.set_input_files("#import-file", str(tmp_path / "bad.json"))
    expect(page.locator("#status")).to_contain_text('not a scenario: it has no "uavs" list')

    # A DEM upload with its progress; the scenario then uses it and the map shows its hillshade.
    page.set_input_files("#dem-file", str(REPO / "scenarios/dem/synthetic-hills.tif"))
    expect(page.get_by_role("progressbar", name="DEM upload")).to_contain_text("stored")
    expect(page.get_by_label("Terrain kind")).to_have_value("geotiff")
    expect(page.locator("img.leaflet-image-layer")).to_have_count(1)
    expect(page.get_by_label("DEM file")).to_have_value(re.compile(r"^[0-9a-f]{64}\.tif$"))
    # The window stays as the operator made it (centred on the DEM), until asked to fit it.
    expect(page.get_by_label("x max", exact=True)).to_have_value("100")
    expect(page.locator("#dem-upload-detail")).to_contain_text("The map window stays as it was")
    expect(page.locator("#validity")).to_have_text("valid")
    page.click("#fit-window")
    expect(page.get_by_label("x max", exact=True)).to_have_value("800")  # the DEM's 800 m extent
    # With a DEM the geographic origin follows from its projection: shown, not editable.
    expect(page.locator("#derived-origin")).to_contain_text(
        re.compile(r"Origin \(0, 0\): -?\d+\.\d{6}°, -?\d+\.\d{6}°, from the DEM’s projection")
    )
    expect(page.get_by_label("Origin lat")).to_have_count(0)
    _shot(page, "editor-dem-uploaded")
    # An orthophoto the operator brings: uploaded with its progress, drawn under the hillshade
    # where the DEM's frame puts it (a red square at E 334300, N 6250500), its opacity adjustable,
    # and still chosen after a reload.
    photo = _orthophoto(tmp_path / "ortho.tif", red_at=(334300.0, 6250500.0))
    page.set_input_files("#basemap-file", str(photo))
    expect(page.locator("#basemap-status")).to_contain_text("stored, shown under the map")
    expect(page.locator("img.basemap")).to_have_count(1)
    expect(page.locator("#map")).to_have_class(re.compile("with-basemap"))
    page.fill("#basemap-opacity", "1")
    expect(page.locator("img.basemap")).to_have_css("opacity", "1")
    _expect_colour_at(page, tmp_path, (300.0, 500.0), red=True)
    _expect_colour_at(page, tmp_path, (600.0, 200.0), red=False)
    page.fill("#basemap-opacity", "0.4")
    expect(page.locator("img.basemap")).to_have_css("opacity", "0.4")
    _shot(page, "editor-basemap")
    _reload(page)
    _ready(page)
    expect(page.locator("img.basemap")).to_have_count(1)
    expect(page.locator("#basemap-opacity")).to_have_value("0.4")
    page.select_option("#basemap-select", "")
    expect(page.locator("img.basemap")).to_have_count(0)
    # The same DEM as two tiles: the second uploaded is the DEM file, the first ticked as a
    # tile with it (the list offers the stored DEMs in its CRS); the window fits both.
    split_dem(
        REPO / "scenarios/dem/synthetic-hills.tif", tmp_path / "west.tif", tmp_path / "east.tif"
    )
    for tile in ("west", "east"):
        page.set_input_files("#dem-file", str(tmp_path / f"{tile}.tif"))
        expect(page.get_by_role("progressbar", name="DEM upload")).to_contain_text(
            f"{tile}.tif: stored"
        )
    page.get_by_label(re.compile(r"west\.tif \(")).check()
    page.click("#fit-window")
    expect(page.get_by_label("x max", exact=True)).to_have_value("800")  # both halves
    expect(page.locator("#validity")).to_have_text("valid")
    expect(page.locator("img.leaflet-image-layer")).to_have_count(1)
    # The terrain tinted by height, with its legend; contour lines at a chosen interval.
    legend = page.locator("#relief-legend")
    expect(legend).to_contain_text("ground, AMSL")
    before = page.locator("img.leaflet-image-layer").get_attribute("src")
    page.select_option("#contour-interval", "10")
    expect(page.locator("img.leaflet-image-layer")).not_to_have_attribute("src", before or "")
    expect(page.locator("#contour-interval")).to_have_value("10")
    _shot(page, "editor-dem-tiles")
    # The 3-D view comes through the API's relay on the same session: page and websocket.
    page.click("#tab-3d")
    expect(page.frame_locator("#viz-frame").locator("canvas").first).to_be_visible(timeout=30_000)
    wait_until(
        lambda: httpx.get(f"{token_server.url}/api/viz", headers=auth).json()["clients"] >= 1,
        20,
        "the 3-D viewer connecting through the relay",
        every=0.2,
    )
    context.close()


def test_a_paper_mode_plan_shows_what_fails_and_needs_the_override_to_fly(
    page: Page, server: Server, tmp_path: Path
) -> None:
    job_id = _done_job(server, seed=5, safety={"mode": "paper"})
    copters = [
        UdpVehicle(
            ArduCopter(Vehicle(f"v{n}", "udp", n), State(satellites=3 if n == 2 else 12)),
            free_udp_port(),
        )
        for n in (1, 2, 3)
    ]
    try:
        # The job list says it before the plan is fetched ("done" is not "safe": the server's
        # verdict of every done job).
        page.click("#tab-runs")
        row = page.locator(f'#job-table tr[data-job="{job_id}"] td.state')
        expect(row).to_have_text("done — NOT field-safe", timeout=15_000)
        _show(page, job_id)
        # Under the map: the verdict names the failing constraint, the altitude profile is drawn,
        # and the map marks where each margin is smallest.
        verdict = page.locator("#map-verdict")
        expect(verdict).to_contain_text("NOT field-safe")
        expect(verdict).to_contain_text("paper mode")
        # At 1366×768 the verdict is one line (its headline; the reasons a click away), and
        # stays as the operator left it.
        fold = page.locator("#verdict-fold")
        expect(fold).to_have_class(re.compile(r"\bfolded\b"))
        page.click("#verdict-toggle")
        expect(fold).to_have_class(re.compile(r"\bopen\b"))
        page.click("#verdict-toggle")
        expect(fold).to_have_class(re.compile(r"\bfolded\b"))
        # The profile is folded at 1366×768 (the map keeps the height), opened on demand, and
        # stays as the operator left it.
        profile = page.locator("#profile-details")
        expect(profile).not_to_have_attribute("open", "")
        page.click("#profile-details > summary")
        expect(page.locator("#profile-plot canvas")).to_have_count(1)
        _reload(page)
        _ready(page)
        expect(page.locator("#profile-plot canvas")).to_have_count(1)
        expect(page.locator(".margin").first).to_be_attached()
        _shot(page, "map-unsafe-plan")
        page.click("#tab-fleet")
        expect(page.locator("#fleet-verdict")).to_contain_text("NOT field-safe")
        expect(page.locator("#fleet-blocked")).to_contain_text("Blocked")
        expect(page.locator("#upload-fleet")).to_be_disabled()
        expect(page.locator("#fleet-table")).not_to_contain_text(".plan")  # no export either
        for n, (uav, c) in enumerate(zip(("leader", "f1", "f2"), copters, strict=True), 1):
            page.get_by_label(f"{uav} connection").fill(
                f"udpout:127.0.0.1:{c.sock.getsockname()[1]}"
            )
            page.get_by_label(f"{uav} system id").fill(str(n))
        # The override names what is accepted; the confirmation says it again.
        override = page.locator("label", has=page.locator("#accept-risk"))
        expect(override).to_contain_text("planned in paper mode")
        page.check("#accept-risk")
        expect(page.locator("#fleet-table a", has_text=".plan")).to_have_count(3)
        # The second vehicle has three satellites: no 3-D fix, not ready, named.
        expect(page.locator("#fleet-not-ready")).to_contain_text("no 3-D GPS fix", timeout=30_000)
        expect(page.locator("#upload-fleet")).to_be_disabled()
        page.check("#accept-not-ready")
        expect(page.locator("#upload-fleet")).to_be_enabled()
        page.click("#upload-fleet")
        expect(page.locator("#upload-risk")).to_contain_text("You accept the risk")
        expect(page.locator("#upload-plan")).to_contain_text("gpso on triangle")
        _shot(page, "fleet-override")
        page.click("#upload-confirm")
        expect(page.locator("#upload-result")).to_have_text(
            "All 3 drones verified.", timeout=60_000
        )
        expect(page.locator("#upload-warnings")).to_contain_text("risk accepted")
    finally:
        for c in copters:
            c.stop()


def test_the_plan_on_show_is_tied_to_its_scenario_and_an_incomplete_fleet_is_named(
    page: Page, server: Server, tmp_path: Path
) -> None:
    """At 1366×768, four UAVs and three vehicles. The Fleet tab opened before any plan still
    probes once one is on show (Run, and Show after a reload). Three vehicles for four UAVs:
    the missing one is named in red, the upload goes to the assigned vehicles only after a
    confirmation naming it, a drone that failed is retried alone, one mission is cleared, and
    the outcome over the plan stays red. Then an obstacle dragged onto the paths: the map,
    Results and Fleet say OUT OF DATE (never green), the upload is blocked in the client and
    by the API (409 naming the obstacle); auto replan brings a new certified plan."""
    (tmp_path / "four.json").write_text(json.dumps(six_uavs(count=4)))
    page.set_input_files("#import-file", str(tmp_path / "four.json"))
    expect(page.locator("#validity")).to_have_text("valid")
    page.uncheck("#auto-replan")  # on by default; this test replans when it says so
    page.click("#tab-fleet")  # before any plan is on show
    expect(page.locator("#fleet")).to_contain_text("Show a finished plan first")
    page.click("#run-gpso")
    expect(page.locator("path.plan-path")).to_have_count(4, timeout=LONG)
    expect(page.locator("#map-verdict")).to_have_class(re.compile(r"\bsafe\b"))
    page.click("#tab-fleet")
    expect(page.locator("#fleet-verdict")).to_contain_text("Field-safe")

    ports = [free_udp_port() for _ in range(3)]
    copters = [
        UdpVehicle(ArduCopter(Vehicle(f"v{n}", "udp", n)), port)
        for n, port in zip((1, 2), ports[:2], strict=True)
    ]
    try:
        for uav, n, port in zip(("leader", "f1", "f2"), (1, 2, 3), ports, strict=True):
            page.get_by_label(f"{uav} connection").fill(f"udpout:127.0.0.1:{port}")
            page.get_by_label(f"{uav} system id").fill(str(n))
        page.get_by_label("f2 system id").press("Tab")
        ready = page.locator('td.ready[data-ready="yes"]')
        expect(ready).to_have_count(2, timeout=30_000)  # probed: the loop did not hang
        expect(page.locator('td.ready[data-uav="leader"] .heard')).to_contain_text("heard")
        expect(page.locator('td.ready[data-uav="f3"]')).to_have_text("no vehicle")
        expect(page.locator("#fleet-incomplete")).to_have_text(
            "f3 has no vehicle: the formation is incomplete — do not launch"
        )
        upload = page.locator("#upload-fleet")
        expect(upload).to_have_text("Upload to the assigned vehicles only…")
        expect(upload).to_be_disabled()  # f2's vehicle is silent
        expect(page.locator("#upload-why")).to_contain_text("not every vehicle is ready")
        page.check("#accept-not-ready")
        expect(upload).to_be_enabled()
        expect(page.locator("#upload-why")).to_have_text("")
        upload.click()
        expect(page.locator("#upload-incomplete")).to_contain_text(
            "f3 gets none — the formation is incomplete"
        )
        _shot(page, "fleet-incomplete-confirm")
        page.click("#upload-confirm")
        result = page.locator("#upload-result")
        expect(result).to_contain_text("2 of 4 drones verified — f2, f3 not", timeout=60_000)
        expect(result).to_have_class(re.compile(r"\berr\b"))
        expect(page.locator("#upload-warnings")).to_contain_text("f3 has no vehicle")
        # f2's vehicle comes up: retried alone, the others keep their outcome.
        copters.append(UdpVehicle(ArduCopter(Vehicle("v3", "udp", 3)), ports[2]))
        page.locator('button[data-retry="f2"]').click()
        expect(result).to_contain_text("3 of 4 drones verified — f3 not", timeout=60_000)
        expect(page.locator('td.drone[data-status="verified"]')).to_have_count(3)
        _shot(page, "fleet-retried")
        page.once("dialog", lambda d: d.accept())
        page.locator('button[data-clear="leader"]').click()
        cleared = page.locator('td.drone[data-uav="leader"]')
        expect(cleared).to_have_attribute("data-status", "cleared", timeout=30_000)
        expect(cleared).to_contain_text("mission cleared")
        expect(result).to_contain_text("2 of 4 drones verified — leader, f3 not")
        assert copters[0].autopilot.total == 0  # MIS_TOTAL: AP_Mission::clear

        # An obstacle dragged onto the paths: the plan on show is out of date everywhere.
        page.click("#tab-map")
        on_path = _midpoint(_marker(page, "leader start"), _marker(page, "leader target"))
        _drag(page, _marker(page, "obstacle c1"), on_path)
        banner = page.locator("#map-verdict")
        expect(banner).to_contain_text("OUT OF DATE — replan")
        expect(banner).to_contain_text("obstacle c1: moved")
        expect(banner).not_to_have_class(re.compile(r"\bsafe\b"))
        expect(page.locator("path.plan-path.outdated")).to_have_count(4)  # kept, dashed
        _shot(page, "map-out-of-date")
        page.click("#tab-results")
        expect(page.locator("#results-verdict")).to_contain_text("OUT OF DATE")
        page.click("#tab-fleet")
        expect(page.locator("#fleet-verdict")).to_contain_text("OUT OF DATE")
        expect(page.locator("#fleet-outdated")).to_contain_text("Blocked")
        expect(upload).to_be_disabled()
        expect(page.locator("#upload-why")).to_contain_text("the plan is out of date")
        expect(page.locator("#fleet-table")).not_to_contain_text(".plan")  # no export either
        _shot(page, "fleet-out-of-date")
        working = json.loads(
            page.evaluate("() => window.localStorage.getItem('gpso-working-scenario')")
        )["scenario"]
        shown = page.evaluate("() => document.querySelector('#fleet h2').textContent")
        job_id = next(
            j["id"]
            for j in httpx.get(f"{server.url}/api/jobs?limit=50").json()["items"]
            if j["id"].startswith(shown.split()[3])
        )
        vehicles = [
            {"uav_id": u, "connection": f"udpout:127.0.0.1:{p}", "system_id": n}
            for u, n, p in zip(("leader", "f1", "f2"), (1, 2, 3), ports, strict=True)
        ]
        r = httpx.post(
            f"{server.url}/api/jobs/{job_id}/fleet-upload",
            json={"vehicles": vehicles, "incomplete_ok": True, "scenario": working},
        )
        assert r.status_code == 409, r.text
        assert "obstacle c1: moved" in r.json()["errors"][0]["message"]

        # Auto replan: the next dropped drag brings a new plan, certified for what is shown.
        page.click("#tab-map")
        page.check("#auto-replan")
        c1 = _marker(page, "obstacle c1")
        _drag(page, c1, (c1[0] + 4, c1[1]))
        expect(banner).to_have_class(re.compile(r"\bsafe\b"), timeout=LONG)
        expect(banner).to_contain_text("Field-safe")
        expect(page.locator("path.plan-path.outdated")).to_have_count(0)
        _shot(page, "map-replanned")
        page.uncheck("#auto-replan")

        # After a reload, Show: the Fleet tab probes again.
        _reload(page)
        _ready(page)
        page.click("#tab-fleet")
        page.click("#tab-runs")
        page.locator('#job-table tr[data-status="done"] button', has_text="Show").first.click()
        page.click("#tab-fleet")
        expect(page.locator('td.ready[data-ready="yes"]')).to_have_count(3, timeout=30_000)
    finally:
        for c in copters:
            c.stop()


def _midpoint(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    return (a[0] + b[0]) / 2, (a[1] + b[1]) / 2


def test_fly_the_formation_preflight_start_live_hold_rtl_and_report(
    page: Page, server: Server
) -> None:
    """Two ArduCopters and a PX4 that fly in real time on UDP (tests/support/vehicles:
    copter_flight.py, px4_flight.py),
    a plan of seconds (three UAVs hopping 24 m north): preflight in the Fly tab with the plan's
    tolerances, the synchronized start after a confirmation, the live view (modes, off-track,
    ahead/behind, the picture), Hold all and RTL all with every vehicle's answer, and the report
    once they have landed, at 1366×768."""
    with httpx.Client(base_url=server.url, timeout=30) as c:
        job = c.post("/api/jobs", json={"scenario": short_hop()}).json()
        assert wait_for(c, job["id"])["status"] == "done"
        plan = Plan.model_validate(c.get(f"/api/jobs/{job['id']}/plan").json())
    # ArduCopter's and PX4's quicker return and landing (their own parameters: RTL_ALT cm,
    # LAND_SPEED cm/s; RTL_RETURN_ALT m, MPC_LAND_SPEED m/s); f1 is a PX4
    quick = {
        "RTL_ALT": Param(600.0, 6),
        "LAND_SPEED": Param(150.0, 4),
        "RTL_RETURN_ALT": Param(6.0),
        "MPC_LAND_SPEED": Param(1.5),
    }
    kinds = [FlyingArduCopter, FlyingPx4, FlyingArduCopter]
    fleet = flying_formation(plan, params=quick, kinds=kinds)
    confirmed: list[str] = []

    def confirm(d: Dialog) -> None:
        confirmed.append(d.message)
        d.accept()

    page.on("dialog", confirm)
    try:
        _show(page, job["id"])
        page.click("#tab-fleet")
        for n, (u, v) in enumerate(zip(plan.uavs, fleet, strict=True), 1):
            page.get_by_label(f"{u.id} connection").fill(
                f"udpout:127.0.0.1:{v.sock.getsockname()[1]}"
            )
            page.get_by_label(f"{u.id} system id").fill(str(n))
        expect(page.locator('td.ready[data-ready="yes"]')).to_have_count(3, timeout=30_000)
        page.click("#tab-fly")
        expect(page.locator("#fly-tolerances")).to_contain_text("tolerates a start skew of")
        expect(page.locator("#start-formation")).to_be_disabled()
        expect(page.locator("#start-why")).to_contain_text("run the preflight")
        page.click("#run-preflight")
        expect(page.locator("#preflight-verdict")).not_to_have_text("", timeout=30_000)
        assert page.locator("#preflight-verdict").inner_text() == "Every vehicle is ready.", (
            page.locator("#preflight-table").inner_text()
        )
        expect(page.locator("#preflight-table tbody tr")).to_have_count(3)
        expect(page.locator("#preflight-table td.bad")).to_have_count(0)
        page.get_by_label("take-off lead (s)").fill("3")
        page.get_by_label("take-off lead (s)").press("Tab")
        _shot(page, "fly-preflight")
        page.click("#start-formation")
        status = page.locator("#flight-status")
        expect(status).to_have_text("flying", timeout=60_000)
        expect(page.locator("#live-table tbody tr")).to_have_count(3)
        wait_until(
            lambda: all(v.autopilot.departed for v in fleet),
            30,
            "the formation leaving its starts",
            every=0.1,
        )
        expect(page.locator("#live-table")).to_contain_text("auto")
        expect(page.locator("#fly-picture circle.vehicle")).to_have_count(3)
        _shot(page, "fly-live")
        # ... and on the Map tab, with their trails
        page.click("#tab-map")
        expect(page.locator("path.flight-vehicle")).to_have_count(3)
        expect(page.locator("path.flight-trail")).to_have_count(3)
        _shot(page, "map-flight")
        page.click("#tab-fly")
        page.click("#hold-all")
        expect(page.locator("#command-answers")).to_contain_text("hold:")
        expect(page.locator("#command-answers .good")).to_have_count(3)
        # ArduCopter BRAKE, PX4 HOLD (AUTO_LOITER), each within its answer
        assert [v.autopilot.mode_label for v in fleet] == ["hold"] * 3
        expect(page.locator("#live-table")).to_contain_text("hold")
        page.click("#rtl-all")
        expect(page.locator("#command-answers")).to_contain_text("rtl:")
        expect(page.locator("#command-answers .good")).to_have_count(3)
        assert [v.autopilot.mode_label for v in fleet] == ["rtl"] * 3
        expect(status).to_have_text("ended", timeout=60_000)  # landed at home, disarmed
        expect(page.locator("#report-summary")).to_contain_text("Start skew")
        expect(page.locator("#report-table tbody tr")).to_have_count(3)
        picture = page.locator("#report-picture")
        expect(picture).to_be_visible()
        wait_until(
            lambda: picture.evaluate("img => img.complete && img.naturalWidth > 0"),
            30,
            "the report's picture loading",
        )
        page.locator("#report-picture").scroll_into_view_if_needed()
        _shot(page, "fly-report")
        assert any("start the formation" in m for m in confirmed)
        assert any(m.startswith("Hold") for m in confirmed) and any(
            m.startswith("Return to launch") for m in confirmed
        )
    finally:
        page.remove_listener("dialog", confirm)
        for v in fleet:
            v.stop()
