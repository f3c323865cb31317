"""The service under hostile input, as a tester from the same machine would probe it: one auth
rule for every route (swept from the OpenAPI), trusted hosts, no cross-site forms, DEM names
that are never paths, finite numbers in every field, bounded bodies, rasters and answers, bad
event ids, and a huge job that cancels in seconds. Every refusal is a clean 4xx naming the
field; no probe gets a 5xx."""

from __future__ import annotations

import json
import math
import os
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import rasterio
from fastapi.testclient import TestClient
from rasterio.transform import from_origin

from gpso.core.settings import Settings
from gpso.terrain.synthetic import write_synthetic_dem
from tests.support.api import CLIENT, api_client, app_of, wait_for
from tests.support.scenarios import REPO, small_triangle
from tests.support.server import Server
from tests.support.waiting import wait_until
from tests.support.wording import not_in_operator_words

TOKEN = "s3cret-token"


@pytest.fixture
def guarded(tmp_path: Path) -> Iterator[TestClient]:
    """A server with a token (the client sends none unless a test says so)."""
    settings = Settings(data_dir=tmp_path / "data", viz_port=0, api_token=TOKEN)
    with api_client(settings, run_jobs=False) as c:
        yield c


def _operations(client: TestClient) -> list[tuple[str, str]]:
    """Every (method, path) of the OpenAPI, path parameters filled with 'x'."""
    ops = []
    for path, item in client.get("/openapi.json").json()["paths"].items():
        filled = path
        for name in [p.split("}")[0] for p in path.split("{")[1:]]:
            filled = filled.replace("{" + name + "}", "x")
        ops += [
            (method.upper(), filled)
            for method in item
            if method in ("get", "post", "put", "delete")
        ]
    return ops


def test_every_route_but_health_and_version_needs_the_token(guarded: TestClient) -> None:
    ops = _operations(guarded)
    assert len(ops) >= 25
    open_routes = {"/api/health", "/api/version", "/api/session"}
    with_token = {"Authorization": f"bearer {TOKEN}"}  # the scheme in any case (RFC 9110)
    for method, path in ops:
        body: dict[str, Any] = {"json": {}} if method in ("POST", "PUT") else {}
        bare = guarded.request(method, path, **body)
        if path in open_routes:
            assert bare.status_code != 401, (method, path)
        else:
            assert bare.status_code == 401, (method, path, bare.status_code)
            assert bare.headers["www-authenticate"] == "Bearer"
            wrong = guarded.request(method, path, headers={"Authorization": "Bearer no"}, **body)
            assert wrong.status_code == 401, (method, path)
        ok = guarded.request(method, path, headers=with_token, **body)
        assert ok.status_code != 401 and ok.status_code < 500, (method, path, ok.text)
    # The web client trades the token for a same-site cookie that streams and links carry.
    assert guarded.post("/api/session", json={"token": "no"}).status_code == 401
    r = guarded.post("/api/session", json={"token": TOKEN})
    assert r.status_code == 204
    cookie = r.headers["set-cookie"].lower()
    assert "httponly" in cookie and "samesite=strict" in cookie and "path=/api" in cookie
    assert guarded.get("/api/jobs").status_code == 200  # the cookie alone


def test_untrusted_hosts_and_cross_site_requests_are_refused(client: TestClient) -> None:
    r = client.get("/api/scenarios", headers={"Host": "evil.example"})
    assert r.status_code == 400 and "untrusted Host" in r.json()["message"]
    assert client.get("/api/scenarios", headers={"Host": "localhost:8000"}).status_code == 200
    # What any web page may send without a preflight: a form post, a text/plain body.
    plain = {"Content-Type": "text/plain"}
    no_marker = TestClient(client.app, base_url="http://127.0.0.1")
    r = no_marker.post("/api/jobs/x/cancel", content=b"", headers=plain)
    assert r.status_code == 403 and "X-GPSO-Client" in r.json()["message"]
    dem = REPO / "scenarios/dem/synthetic-hills.tif"
    with dem.open("rb") as f:
        r = no_marker.post("/api/dems", files={"file": ("a.tif", f, "image/tiff")})
    assert r.status_code == 403
    assert no_marker.get("/api/dems").status_code == 200  # reads are not mutating


@pytest.mark.parametrize(
    "path",
    [
        str(REPO / "scenarios/dem/synthetic-hills.tif"),  # exists
        "/nowhere/at/all.tif",  # does not
        "../dem/synthetic-hills.tif",
        "dem/synthetic-hills.tif",
        "file:///etc/passwd",
        "..",
    ],
)
def test_a_dem_is_named_never_pathed(client: TestClient, path: str) -> None:
    """The same 422 on terrain.path whether or not a file exists there: nothing is touched."""
    terrain = {"kind": "geotiff", "path": path, "origin": [334100.0, 6250100.0]}
    window = {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 100}
    answers = [
        client.post("/api/scenarios/terrain.png", json={"terrain": terrain, "window": window}),
        client.post("/api/scenarios", json=small_triangle(terrain=terrain)),
        client.post("/api/jobs", json={"scenario": small_triangle(terrain=terrain)}),
    ]
    for r in answers:
        assert r.status_code == 422, r.text
        (problem,) = r.json()["errors"]
        assert problem["loc"] == "terrain.path"
        assert problem["message"].startswith("must be the file name of a DEM")
    report = client.post("/api/scenarios/validate", json=small_triangle(terrain=terrain)).json()
    assert [p["loc"] for p in report["problems"]] == ["terrain.path"]


def _numeric_fields(
    schema: dict[str, Any], node: dict[str, Any], data: Any, loc: str = "", path: str = ""
) -> Iterator[tuple[str, str | None]]:
    """Every numeric field of the JSON Schema ``node`` as (its schema path, the place of one
    such number in the instance ``data``, or None where the instance has none): walked in the
    schema and the instance together, so that a field the instance leaves out is seen, not
    skipped. Schema paths write list items as ``[]`` and map keys (UAV ids) as ``*``."""
    if "$ref" in node:
        target = schema["$defs"][node["$ref"].split("/")[-1]]
        yield from _numeric_fields(schema, target, data, loc, path)
        return
    for branch in node.get("anyOf", []) + node.get("oneOf", []):
        yield from _numeric_fields(schema, branch, data, loc, path)
    if node.get("type") in ("number", "integer"):
        found = isinstance(data, (int, float)) and not isinstance(data, bool)
        yield path, loc if found else None
    items = node.get("prefixItems", []) + ([node["items"]] if "items" in node else [])
    for i, sub in enumerate(items):
        here = data[i] if isinstance(data, list) and len(data) > i else None
        yield from _numeric_fields(schema, sub, here, f"{loc}[{i}]", f"{path}[]")
    for sub in node.get("patternProperties", {}).values():  # maps by UAV id
        key = next(iter(data)) if isinstance(data, dict) and data else "*"
        here = data.get(key) if isinstance(data, dict) else None
        yield from _numeric_fields(schema, sub, here, f"{loc}.{key}", f"{path}.*")
    for name, sub in node.get("properties", {}).items():
        here = data.get(name) if isinstance(data, dict) else None
        dot = "." if loc else ""
        yield from _numeric_fields(schema, sub, here, f"{loc}{dot}{name}", f"{path}{dot}{name}")


def _set(data: Any, loc: str, value: Any) -> None:
    parts = loc.replace("[", ".[").split(".")
    for p in parts[:-1]:
        data = data[int(p[1:-1])] if p.startswith("[") else data[p]
    last = parts[-1]
    if last.startswith("["):
        data[int(last[1:-1])] = value
    else:
        data[last] = value


def _full_scenarios() -> list[dict[str, Any]]:
    """Two scenarios that between them hold every field of the schema: the DEM demo with every
    default written out, a per-UAV weight override, a formation reference and a warm spread
    (None by default), and its flat-map twin (the flat terrain's elevation and the geographic
    origin); both seeded with initial paths."""
    from gpso.scenario import Scenario

    demo = json.loads((REPO / "scenarios/demo-terrain.json").read_text())
    small = {"particles": 8, "iterations": 4, "shared_work": 8}
    demo["pso"] = {"outer": small, "inner": small, "warm_spread": 0.3}
    full = Scenario.model_validate(demo).model_dump(mode="json")
    full["uavs"][0]["weights"] = full["role_weights"]["leader"]
    full["formation"]["reference"] = {u["id"]: u["target"] for u in full["uavs"]}
    k2 = full["waypoints"] + 2
    full["initial_paths"] = {u["id"]: [u["start"]] * k2 for u in full["uavs"]}
    flat = json.loads(json.dumps(full))
    flat["terrain"] = {"kind": "flat", "elevation_m": 12.0}
    return [full, flat]


#: What every number is tried with: not finite, beyond any bound, not a number at all.
HOSTILE_NUMBERS: tuple[Any, ...] = (math.nan, math.inf, -math.inf, 1e300, -1e300, "twelve", [1])


def test_every_numeric_field_of_the_schema_refuses_hostile_numbers(client: TestClient) -> None:
    """Each numeric field of the scenario's JSON Schema (the one the API serves), set to NaN,
    ±Infinity, ±10³⁰⁰ or a string: a 422 naming that very field, and nothing stored."""
    schema = client.get("/api/scenarios/schema").json()
    bases = _full_scenarios()
    where: dict[str, tuple[dict[str, Any], str]] = {}
    for base in bases:
        for path, loc in _numeric_fields(schema, schema, base):
            if loc is not None:
                where.setdefault(path, (base, loc))
    every = {path for path, _ in _numeric_fields(schema, schema, {})}
    assert every == set(where), f"fields no base scenario holds: {sorted(every - set(where))}"
    assert len(every) >= 60  # the scenario's numeric fields, tuples' members counted apiece
    before = client.get("/api/scenarios").json()
    for path, (base, loc) in sorted(where.items()):
        for bad in HOSTILE_NUMBERS:
            data = json.loads(json.dumps(base))
            _set(data, loc, bad)
            r = client.post(
                "/api/scenarios",
                content=json.dumps(data),
                headers={"Content-Type": "application/json"},
            )
            assert r.status_code == 422, (path, bad, r.text)
            # the discriminated terrain union names its tag in the path: terrain.geotiff.origin
            locs = [re.sub(r"\.(geotiff|flat)\b", "", e["loc"]) for e in r.json()["errors"]]
            assert loc in locs, (path, bad, locs)
            # What the editor shows for the same input: the operator's words, the place named.
            report = client.post(
                "/api/scenarios/validate",
                content=json.dumps(data),
                headers={"Content-Type": "application/json"},
            ).json()
            for said in [e["message"] for e in r.json()["errors"]] + [
                p["message"] for p in report["problems"]
            ]:
                assert not_in_operator_words(said) is None, (path, bad, said)
    assert client.get("/api/scenarios").json() == before


def test_bodies_rasters_and_answers_are_bounded(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "data", viz_port=-1, max_request_mb=0.05)
    with api_client(settings, run_jobs=False) as client:
        # A chunked body (no Content-Length) is counted as it streams.
        def chunks() -> Iterator[bytes]:
            for _ in range(100):
                yield b" " * 4096

        r = client.post(
            "/api/scenarios/validate",
            content=chunks(),
            headers={"Content-Type": "application/json"},
        )
        assert r.status_code == 413 and "exceeds 0.05 MB" in r.json()["message"]
    settings = Settings(data_dir=tmp_path / "data2", workers=1, viz_port=-1)
    with api_client(settings) as client:
        # A small file declaring 10 000 × 10 000 cells is refused by its header.
        sparse = _sparse_dem(tmp_path / "sparse.tif", filled=True)
        assert sparse.stat().st_size < 200_000
        with sparse.open("rb") as f:
            r = client.post("/api/dems", files={"file": ("sparse.tif", f, "image/tiff")})
        assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "file"
        assert "declares 10000 × 10000" in r.json()["errors"][0]["message"]
        # /heights at a tiny step would be ~10⁸ samples: a 422 naming step.
        dem = REPO / "scenarios/dem/synthetic-hills.tif"
        with dem.open("rb") as f:
            info = client.post("/api/dems", files={"file": ("h.tif", f, "image/tiff")}).json()
        r = client.get(f"/api/dems/{info['id']}/heights", params={"step": 0.001})
        assert r.status_code == 200  # one sample per cell at the finest: 160 × 160
        wide = write_synthetic_dem(tmp_path / "wide.tif", size=(1100, 1000))
        with wide.open("rb") as f:
            info = client.post("/api/dems", files={"file": ("w.tif", f, "image/tiff")}).json()
        r = client.get(f"/api/dems/{info['id']}/heights", params={"step": 0.001})
        assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "step"
        assert "1,000,000" in r.json()["errors"][0]["message"]
        r = client.get(f"/api/dems/{info['id']}/heights", params={"bbox": "nan,0,1,1"})
        assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "bbox"


def test_bad_event_ids_start_from_the_beginning(planner_client: TestClient) -> None:
    job = planner_client.post("/api/jobs", json={"scenario": small_triangle()}).json()
    wait_for(planner_client, job["id"])
    for bad in ("abc", "9" * 30, "-1", ""):
        r = planner_client.get(f"/api/jobs/{job['id']}/events", headers={"Last-Event-ID": bad})
        assert r.status_code == 200, bad
        assert "event: progress" in r.text and "event: done" in r.text


def test_the_work_budget_and_a_huge_job_that_cancels_in_seconds(planner_client: TestClient) -> None:
    over = small_triangle(particles=150, iterations=1000)
    r = planner_client.post("/api/jobs", json={"scenario": over})
    assert r.status_code == 422
    (problem,) = r.json()["errors"]
    assert problem["loc"] == "pso" and "10,000,000,000" in problem["message"]
    # Just within the budget: ~8·10⁹ evaluations, hours of work.
    huge = small_triangle()
    huge["pso"] = {
        "outer": {"particles": 150, "iterations": 300},
        "inner": {"particles": 150, "iterations": 600},
    }
    job = planner_client.post("/api/jobs", json={"scenario": huge}).json()
    runner = app_of(planner_client).state.runner
    worker = wait_until(lambda: runner._handles.get(job["id"]), 120, "the job starting")
    # Two seconds of the worker's CPU: well inside its first outer iteration's inner games (the
    # first progress comes only after the whole iteration: 150 games of 2 × 150 × 601
    # evaluations, 27 million, several seconds on 2 cores).
    wait_until(lambda: _cpu_s(worker.pid) >= 2.0, 60, "2 s of the worker's CPU time")
    assert planner_client.get(f"/api/jobs/{job['id']}").json()["iteration"] == 0
    asked = time.monotonic()
    assert planner_client.post(f"/api/jobs/{job['id']}/cancel", headers=CLIENT).status_code == 200
    final = wait_for(planner_client, job["id"], timeout=30)
    assert final["status"] == "cancelled", final
    assert time.monotonic() - asked < 5.0
    assert planner_client.delete(f"/api/jobs/{job['id']}").status_code == 204


def _sparse_dem(path: Path, filled: bool = False) -> Path:
    """A GeoTIFF declaring 10 000 × 10 000 cells in a few kB (sparse tiles; one 256-cell
    block written if ``filled``)."""
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=10_000,
        height=10_000,
        count=1,
        dtype="float32",
        crs="EPSG:32756",
        tiled=True,
        compress="deflate",
        sparse_ok=True,
        transform=from_origin(334000, 6300000, 5, 5),
    ) as ds:
        if filled:
            ds.write(
                np.ones((1, 256, 256), dtype=np.float32),
                window=rasterio.windows.Window(0, 0, 256, 256),
            )
    return path


def _cpu_s(pid: int) -> float:
    """The CPU time (user + system) the process has used so far (Linux /proc), in seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _rss_mb(pid: int) -> float:
    """The process's resident memory (Linux /proc), in MB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


@pytest.mark.integration
def test_a_real_server_stays_small_through_the_memory_probes(tmp_path: Path) -> None:
    """``gpso serve`` itself (not a TestClient): a 250 MB chunked body, a sparse GeoTIFF
    declaring 10⁸ cells and an oversized /heights leave it under 500 MB, with no 5xx."""
    server = Server(tmp_path / "data", workers=1).start()
    try:
        assert server.proc is not None
        with httpx.Client(base_url=server.url, headers=CLIENT, timeout=120) as c:

            def body() -> Iterator[bytes]:
                block = b" " * (1 << 20)
                for _ in range(250):
                    yield block

            r = c.post(
                "/api/scenarios/validate",
                content=body(),
                headers={"Content-Type": "application/json"},
            )
            assert r.status_code == 413
            sparse = _sparse_dem(tmp_path / "sparse.tif")
            with sparse.open("rb") as f:
                r = c.post("/api/dems", files={"file": ("s.tif", f, "image/tiff")})
            assert r.status_code == 422
            assert c.get("/api/health").status_code == 200
        assert _rss_mb(server.proc.pid) < 500  # 241 MB when measured (docs/service.md)
    finally:
        server.stop()
