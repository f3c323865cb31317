"""Per-seed results of a long benchmark, kept in a JSON file so that a run of hours (the
ε-Nash gap distribution at the paper's budget: 35 triangle seeds and 10 per diamond, about
5 h on 2 cores) can be spread over several sittings: each finished seed is written at once,
and the same command continues with the seeds not yet stored.

A stored result is only as good as the planner that produced it, so each scenario's results
carry a fingerprint of what the planner *does* with that scenario (``plan_fingerprint``): the
scenario itself and a small probe plan of it, bit for bit. Results under another fingerprint
are dropped, never mixed in. Plans are deterministic by seed on one machine, so a seed stored
under the current fingerprint is what running it again would give.

Why behaviour rather than source: a change that only makes the kernels faster (the field-mode
checks are exact, so a faster check gives the same plans) or only rewords the code keeps hours
of results, while anything that moves a plan by one bit — a code change, a numba or numpy
upgrade, another machine — is caught, which a hash of the sources would miss. The probe runs
every stage of a real plan (the leader's swarm, the followers' games, the refinement rounds,
the gap search at its fixed strong budget) with the scenario's own settings and only the
swarms' sizes cut, so it reaches the code paths the full budget does.
"""

from __future__ import annotations

import hashlib
import json
from contextlib import suppress
from pathlib import Path

from gpso.planner import plan
from gpso.scenario import Scenario
from gpso.terrain import DemFolders

__all__ = ["PROBE", "RunStore", "plan_fingerprint"]

#: The probe plan's swarms (outer and inner): every other setting is the scenario's.
PROBE = {"particles": 8, "iterations": 4}


def plan_fingerprint(scenario: Scenario, base_dir: DemFolders = None) -> str:
    """A short hash of ``scenario`` and of the plan (seed 0) of its copy with ``PROBE``-sized
    swarms, every number of it bit for bit (its wall time aside; fields at their defaults
    left out). A few seconds."""
    pso = scenario.pso
    small = pso.model_copy(
        update={
            "outer": pso.outer.model_copy(update=PROBE),
            "inner": pso.inner.model_copy(update=PROBE),
        }
    )
    probe = plan(scenario.model_copy(update={"pso": small}), "gpso", 0, base_dir=base_dir)
    digest = hashlib.sha256()
    # Fields at their defaults are left out, so that a new setting whose default keeps today's
    # behaviour does not drop results the planner would still give.
    digest.update(scenario.model_dump_json(exclude_defaults=True).encode())
    digest.update(
        probe.model_dump_json(exclude_defaults=True, exclude={"metrics": {"wall_s"}}).encode()
    )
    return digest.hexdigest()[:16]


class RunStore:
    """``{scenario: {seed: result}}`` in ``path``; each scenario's results are kept only under
    its current fingerprint (``fingerprints``, from ``plan_fingerprint``)."""

    def __init__(self, path: Path, fingerprints: dict[str, str]) -> None:
        self.path = path
        self.fingerprints = fingerprints
        self.runs: dict[str, dict[str, dict[str, float]]] = {}
        with suppress(OSError, ValueError, KeyError, TypeError, AttributeError):
            stored = json.loads(path.read_text())["scenarios"]
            self.runs = {
                name: dict(entry["seeds"])
                for name, entry in stored.items()
                if fingerprints.get(name) == entry["fingerprint"]
            }

    def get(self, scenario: str, seed: int) -> dict[str, float] | None:
        return self.runs.get(scenario, {}).get(str(seed))

    def put(self, scenario: str, seed: int, result: dict[str, float]) -> None:
        """Keep one seed's result and write the file at once (an interrupted run loses at most
        the seed it was running)."""
        self.runs.setdefault(scenario, {})[str(seed)] = result
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        data = {
            name: {"fingerprint": self.fingerprints[name], "seeds": seeds}
            for name, seeds in self.runs.items()
        }
        tmp.write_text(json.dumps({"scenarios": data}, indent=1))
        tmp.replace(self.path)
