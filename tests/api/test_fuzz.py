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
            # 15 cases per operation (about 40 s on 2 cores): every route is fuzzed in the
            # suite's budget; test_hardening.py walks every numeric field's edges by name.
            @settings(
                max_examples=15,
                deadline=None,
                suppress_health_check=list(HealthCheck),
                database=None,
            )
            def check(case: schemathesis.Case[Any]) -> None:
                # Semantic rules (a start inside an obstacle, a disconnected formation graph...)
                # are beyond JSON Schema: a schema-valid scenario may rightly get a 422.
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
