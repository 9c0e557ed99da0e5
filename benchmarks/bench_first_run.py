"""A new user's first run and every later one: ``ahv simulate fig3 --no-plot`` as a whole process.

Measured in one run, each in a fresh process (the default force table already cached; it is built once per
machine, ``ahv table build``):

* ``cold_s``: with an empty numba cache (a temporary ``NUMBA_CACHE_DIR``): everything the run needs is
  compiled (the issue's target: <= 30 s on 2 cores);
* ``warm_s``: with ahv's own cache warm (best of 3), against ``import_numba_numpy_s``, ``python -c "import
  numba, numpy"`` (best of 3) -- ``warm_over_import`` is their ratio (target <= 2);
* ``sweep``: ten ``simulate(load_scenario("fig3"))`` calls in one process without passing a table
  (the table opened once, ``ahv.table.cached_table``) against the same with the table passed in, the two
  alternately (ABBA: the machine's speed drifts over seconds): ``worst_over_kernel``, the largest ratio of
  a call without the table to its neighbour with it (target: within 10 %), and their median.

* with ``--from-nothing`` instead, ``from_nothing_s``: the README's main job as a new user meets it, ``python3
  dev.py run`` in a fresh clone of this repository's HEAD (no ``.venv``; ``AHV_CACHE_DIR`` an empty
  directory: no numba cache, no force tables), with ``install_s`` (until the first task starts) and
  ``reproduce_s`` (the report's own ``seconds``) -- the issue's target: <= 120 s on 2 cores.

Prints one JSON line.

    .venv/bin/python benchmarks/bench_first_run.py                 # ~1 min
    .venv/bin/python benchmarks/bench_first_run.py --no-cold       # the warm numbers only
    .venv/bin/python benchmarks/bench_first_run.py --from-nothing  # ~2 min, needs git and the network
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

CLI = [sys.executable, "-m", "ahv", "simulate", "fig3", "--no-plot"]
SWEEP = """
import json, time
from ahv.sim.scenario import load_scenario
from ahv.sim.simulate import simulate
from ahv.table import cached_table
from ahv.forces.model import ForceModel
s = load_scenario("fig3")
simulate(s)  # warm: kernels loaded, table opened, trim memoised
table = cached_table(ForceModel(), progress=False)
passed, alone = [], []
for i in range(10):  # alternately, ABBA: the machine's drift over seconds lands on both sides
    for with_table in ((True, False) if i % 2 == 0 else (False, True)):
        (passed if with_table else alone).append(
            simulate(s, table=table).info["wall_time_s"] if with_table else simulate(s).info["wall_time_s"])
print(json.dumps({"with_table_s": passed, "without_table_s": alone}))
"""


def _time(cmd: list[str], env: dict[str, str], cwd: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - t0


def main(cold: bool = True) -> dict:
    env = dict(os.environ)
    with tempfile.TemporaryDirectory(prefix="ahv-first-run-") as tmp:
        out: dict = {}
        warm_cmd = [*CLI, "--out", os.path.join(tmp, "warm")]
        _time(warm_cmd, env, tmp)  # warm ahv's own cache (compiles only if it is cold)
        if cold:
            cold_env = env | {"NUMBA_CACHE_DIR": os.path.join(tmp, "numba")}
            out["cold_s"] = round(_time([*CLI, "--out", os.path.join(tmp, "cold")], cold_env, tmp), 2)
        out["warm_s"] = round(min(_time(warm_cmd, env, tmp) for _ in range(3)), 3)
        imports = [sys.executable, "-c", "import numba, numpy"]
        out["import_numba_numpy_s"] = round(min(_time(imports, env, tmp) for _ in range(3)), 3)
        out["warm_over_import"] = round(out["warm_s"] / out["import_numba_numpy_s"], 2)
        sweep = subprocess.run([sys.executable, "-c", SWEEP], env=env, cwd=tmp, check=True,
                               capture_output=True, text=True)  # fmt: skip
        calls = json.loads(sweep.stdout.strip().splitlines()[-1])
        pairs = [b / a for a, b in zip(calls["with_table_s"], calls["without_table_s"], strict=True)]
        out["sweep"] = {
            "with_table_best_s": round(min(calls["with_table_s"]), 4),
            "without_table_worst_s": round(max(calls["without_table_s"]), 4),
            "worst_over_kernel": round(max(pairs), 3),
            "median_over_kernel": round(sorted(pairs)[len(pairs) // 2], 3),
        }
        out["targets"] = {"cold_s": 30.0, "warm_over_import": 2.0, "worst_over_kernel": 1.1}
        out["load_average"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out))
    return out


def from_nothing() -> dict:
    """``python3 dev.py run`` in a fresh clone with empty caches (module docstring)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory(prefix="ahv-from-nothing-") as tmp:
        clone, cache = os.path.join(tmp, "ahv"), os.path.join(tmp, "cache")
        subprocess.run(["git", "clone", "-q", root, clone], check=True)
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "VIRTUAL_ENV")}
        env["AHV_CACHE_DIR"] = cache
        t0 = time.perf_counter()
        proc = subprocess.Popen(["python3", "dev.py", "run"], cwd=clone, env=env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)  # fmt: skip
        install_s = None
        for line in proc.stdout:
            if install_s is None and "ahv reproduce:" in line:
                install_s = time.perf_counter() - t0
        if proc.wait() != 0:
            raise SystemExit(f"dev.py run failed with exit code {proc.returncode}")
        total = time.perf_counter() - t0
        with open(os.path.join(clone, "reproduction", "summary.json"), encoding="utf-8") as fh:
            summary = json.load(fh)
    tasks = {t["name"]: round(t["seconds"], 1) for t in summary["tasks"]}
    return {"from_nothing_s": round(total, 1), "install_s": round(install_s or 0.0, 1),
            "reproduce_s": round(sum(tasks.values()), 1), "tasks_s": tasks, "target_s": 120.0,
            "load_average": round(os.getloadavg()[0], 2)}  # fmt: skip


if __name__ == "__main__":
    if "--from-nothing" in sys.argv[1:]:
        print(json.dumps(from_nothing()))
    else:
        main(cold="--no-cold" not in sys.argv[1:])
