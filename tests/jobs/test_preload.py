"""The local runner's fork server loads every kernel before it forks a job, on a threading
layer that survives the fork: the job plans at once, and plans what an in-process plan does."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

from gpso.planner import plan
from gpso.scenario import Scenario
from tests.support.scenarios import small_triangle

_CHILD = textwrap.dedent(
    """
    import json, multiprocessing, sys, time

    def job(queue):
        import numba
        from gpso.planner import plan
        from gpso.planner.kernels.nash import nash_batch
        from gpso.scenario import Scenario
        loaded = len(nash_batch.signatures)  # before this job ran anything
        sc = Scenario.model_validate_json(sys.argv[1])
        t = time.perf_counter()
        p = plan(sc, "gpso", 0)
        queue.put([loaded, numba.threading_layer(), time.perf_counter() - t, p.root.cost])

    if __name__ == "__main__":
        multiprocessing.set_forkserver_preload(["gpso.jobs.preload"])
        ctx = multiprocessing.get_context("forkserver")
        queue = ctx.Queue()
        child = ctx.Process(target=job, args=(queue,))
        child.start()
        out = queue.get(timeout=120)
        child.join()
        print(json.dumps([child.exitcode, *out]))
    """
)


def test_a_job_forked_by_the_fork_server_finds_its_kernels_loaded(tmp_path: Path) -> None:
    tiny = small_triangle(particles=6, iterations=3)
    tiny["pso"]["equilibrium_rounds"] = 0
    sc = Scenario.model_validate(tiny)
    here = plan(sc, "gpso", 0)  # compiles, or loads, the kernels: their cache is written
    script = tmp_path / "fork_a_job.py"
    script.write_text(_CHILD)
    done = subprocess.run(
        [sys.executable, str(script), sc.model_dump_json()],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    exitcode, loaded, layer, _wall, cost = json.loads(done.stdout.splitlines()[-1])
    assert exitcode == 0 and loaded >= 1  # loaded in the fork server, not by the job
    assert layer in ("workqueue", "tbb")  # fork-safe: GNU OpenMP would end the job
    assert cost == here.root.cost  # the same plan, bit for bit
