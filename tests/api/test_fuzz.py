"""Fuzzing the real server with schemathesis, from the app's own OpenAPI schema: no 5xx, and
every response matches its documented schema."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from tests.support.api import CLIENT
from tests.support.server import Server

#: Where a fuzzed vehicle route may reach: a loopback port nothing listens on (all network
#: traffic in tests stays on 127.0.0.1; a generated host name would be looked up, a generated
#: address reached).
NOWHERE = "udpout:127.0.0.1:9"
#: The longest a fuzzed vehicle route may wait on its links (the bounds themselves are checked
#: by test_hardening.py and the schema).
WAIT_S = 1.0


#: The wait each vehicle route has (its default when the generated body leaves it out).
WAITS = {
    "/api/vehicles/probe": "listen_s",
    "/api/vehicles/clear-mission": "heartbeat_timeout_s",
    "/api/jobs/{job_id}/fleet-upload": "heartbeat_timeout_s",
    "/api/flights": "heartbeat_timeout_s",
}


def _keep_local(body: Any, path: str = "") -> None:
    """Point every vehicle connection of a generated request body at ``NOWHERE`` and cut its
    waits to ``WAIT_S``, wherever they are in it (the fleet upload, the probe, clear-mission),
    the route's own wait too where the body leaves it to its default."""
    if isinstance(body, dict) and path in WAITS:
        body.setdefault(WAITS[path], WAIT_S)
    if isinstance(body, dict):
        for key, value in body.items():
            if key == "connection" and isinstance(value, str):
                body[key] = NOWHERE
            elif key in ("heartbeat_timeout_s", "listen_s") and isinstance(value, int | float):
                body[key] = min(value, WAIT_S) if value > 0 else value
            else:
                _keep_local(value)
    elif isinstance(body, list):
        for item in body:
            _keep_local(item)


def test_api_conforms_to_its_schema(tmp_path: Path) -> None:
    # The fuzzed jobs plan on one core: the schema is under test, not the planner, and the
    # suite's other process keeps the second core.
    server = Server(tmp_path / "data", workers=1, viz=True, env={"NUMBA_NUM_THREADS": "1"}).start()
    try:
        schema = schemathesis.openapi.from_url(f"{server.url}/openapi.json")
        failures: list[str] = []
        operations = [cast(Any, r).ok() for r in schema.get_all_operations()]
        assert len(operations) >= 15
        for op in operations:

            @given(case=op.as_strategy())
            # 10 cases per operation (about 30 s on 2 cores): every route is fuzzed in the
            # suite's budget; test_hardening.py walks every numeric field's edges by name.
            @settings(
                max_examples=10,
                deadline=None,
                suppress_health_check=list(HealthCheck),
                database=None,
            )
            def check(case: schemathesis.Case[Any]) -> None:
                # Semantic rules (a start inside an obstacle, a disconnected formation graph...)
                # are beyond JSON Schema: a schema-valid scenario may rightly get a 422.
                _keep_local(case.body, case.operation.path)
                case.call_and_validate(
                    timeout=30, excluded_checks=[positive_data_acceptance], headers=CLIENT
                )

            try:
                check()
            except Exception as e:  # collect every operation's failure, then report them all
                failures.append(f"{op.label}: {str(e)[:600]}")
        assert not failures, "\n\n".join(failures)
    finally:
        server.stop()
