"""``gpso fly`` and ``gpso report`` as an operator runs them (subprocesses of the console
script) against scripted ArduCopters that fly in real time on UDP (the HOP plan: seconds)."""

from __future__ import annotations

import json
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gpso.scenario import Plan
from tests.support.plans import HOP, load_plan
from tests.support.server import GPSO
from tests.support.vehicles.udp_fleet import flying_formation
from tests.support.waiting import wait_until

pytestmark = pytest.mark.integration


def _vehicles(plan: Plan, ports: list[int]) -> list[str]:
    args = []
    for n, (u, port) in enumerate(zip(plan.uavs, ports, strict=True), 1):
        args += ["--vehicle", f"{u.id}=udpout:127.0.0.1:{port}@{n}"]
    return args


def test_fly_start_ctrl_c_holds_and_the_report_of_its_logs_is_the_same(tmp_path: Path) -> None:
    plan = load_plan(HOP)
    fleet = flying_formation(plan)
    ports = [v.sock.getsockname()[1] for v in fleet]
    logs = tmp_path / "flight"
    try:
        start = subprocess.Popen(
            [
                GPSO,
                "fly",
                "start",
                str(HOP),
                *_vehicles(plan, ports),
                "--lead",
                "3",
                "--log-dir",
                str(logs),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # flying: every vehicle past its start and on its way (faster than a walk)
        wait_until(
            lambda: (
                all(v.autopilot.departed for v in fleet)
                and all(float(np.linalg.norm(v.autopilot.body.vel[:2])) > 1.0 for v in fleet)
            ),
            60,
            "the formation leaving its starts",
            every=0.05,
        )
        start.send_signal(signal.SIGINT)  # the operator's Ctrl-C: hold everyone
        out, err = start.communicate(timeout=30)
        assert start.returncode == 0, err
        # each vehicle probed (its own link, before the flight's) for its mission's layout
        assert all(f"{u.id}: ardupilot" in err for u in plan.uavs), err
        assert "holding the formation" in err and err.count("hold ACCEPTED") == 3
        assert {v.autopilot.mode_label for v in fleet} == {"hold"}  # ArduCopter BRAKE
        assert f"{logs / 'report.png'}" in out and (logs / "report.png").is_file()
        # Land them from a second terminal.
        land = subprocess.run(
            [GPSO, "fly", "land", str(HOP), *_vehicles(plan, ports)],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert land.returncode == 0 and land.stdout.count("land ACCEPTED") == 3, land.stdout
    finally:
        for v in fleet:
            v.stop()
    assert sorted(p.name for p in logs.glob("*.tlog")) == ["f1.tlog", "f2.tlog", "leader.tlog"]
    live = json.loads((logs / "report.json").read_text())
    again = subprocess.run(
        [GPSO, "report", str(logs), "--plan", str(HOP), "--out", str(tmp_path / "again")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert again.returncode == 0, again.stderr
    assert json.loads((tmp_path / "again" / "report.json").read_text()) == live
    assert live["start_skew_s"] is not None and live["start_skew_s"] <= 0.2


def test_fly_preflight_names_what_is_not_ready(tmp_path: Path) -> None:
    plan = load_plan(HOP)
    fleet = flying_formation(plan)
    fleet[2].autopilot.state.satellites = 4
    try:
        r = subprocess.run(
            [
                GPSO,
                "fly",
                "preflight",
                str(HOP),
                *_vehicles(plan, [v.sock.getsockname()[1] for v in fleet]),
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        for v in fleet:
            v.stop()
    assert r.returncode == 1
    rows = [line for line in r.stdout.splitlines() if line.strip().startswith("│ f2")]
    assert any("gps" in line and "NO" in line for line in rows), r.stdout
    assert "tolerates a start skew" in r.stdout


def test_report_refuses_what_it_cannot_read(tmp_path: Path) -> None:
    stray = tmp_path / "notes.txt"
    stray.write_text("x")
    r = subprocess.run(
        [GPSO, "report", str(stray), "--plan", str(HOP)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "not a flight folder, a .tlog nor a .bin file" in r.stderr
    (tmp_path / "ghost.tlog").write_bytes(b"")
    r = subprocess.run(
        [GPSO, "report", str(tmp_path / "ghost.tlog"), "--plan", str(HOP)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "ghost: not UAVs of the plan" in r.stderr
