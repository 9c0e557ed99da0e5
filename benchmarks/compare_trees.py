"""Speed of this tree against another revision, measured alternately in the same session.

Machines here are shared and their speed drifts by 2x between days, so a speed claim is a ratio measured in
one run: this script checks the other revision out into a temporary git worktree, then runs a benchmark
script (one that prints one JSON line) in both trees in turn, ``--rounds`` times, alternating which goes
first, each in a fresh process with its own numba cache directory (warmed by one unmeasured run per tree).
It prints one JSON line: for every numeric key both trees print, the values of each round, their medians
and ``ratio`` = median(this tree) / median(baseline).

    .venv/bin/python benchmarks/compare_trees.py HEAD~3 benchmarks/bench_sim.py
    .venv/bin/python benchmarks/compare_trees.py 84402b2 benchmarks/bench_forces.py --lookup --rounds 5
    .venv/bin/python benchmarks/compare_trees.py v0.1.0 benchmarks/bench_sim.py --script-from current

``--script-from each`` (default) runs each tree's own copy of the script (its keys must match);
``current`` runs this tree's script against both trees' sources (the script may use only what both
have). Arguments after the script go to it. The trees' sources are put first on ``PYTHONPATH``, so the
benchmark imports that tree's ``ahv`` from the same virtual environment.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(tree: Path, script: Path, args: list[str], cache: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run(
        [sys.executable, str(script), *args], cwd=tree, env=env, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        sys.exit(f"{script} in {tree} failed (exit {out.returncode}):\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _numeric(report: dict, prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a (nested) JSON report, keyed by dotted path."""
    flat: dict[str, float] = {}
    for key, value in report.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat |= _numeric(value, f"{name}.")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            flat[name] = float(value)
    return flat


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", help="git revision to compare against")
    parser.add_argument("script", help="benchmark script (path relative to the repository)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--script-from", choices=("each", "current"), default="each")
    args, rest = parser.parse_known_args(argv)
    if args.rounds < 1:
        sys.exit(f"--rounds={args.rounds} must be >= 1")
    with tempfile.TemporaryDirectory(prefix="ahv-compare-") as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "worktree", "add", "--detach", "-q", str(base), args.baseline], cwd=ROOT, check=True
        )
        try:
            trees = {"baseline": base, "current": ROOT}
            caches = {name: Path(tmp) / f"numba-{name}" for name in trees}
            scripts = {
                name: (ROOT if args.script_from == "current" else tree) / args.script
                for name, tree in trees.items()
            }
            for name in trees:  # warm: compile into each tree's cache, not measured
                _run(trees[name], scripts[name], rest, caches[name])
            values: dict[str, dict[str, list[float]]] = {"baseline": {}, "current": {}}
            for k in range(args.rounds):
                order = ("baseline", "current") if k % 2 == 0 else ("current", "baseline")
                for name in order:
                    for key, v in _numeric(_run(trees[name], scripts[name], rest, caches[name])).items():
                        values[name].setdefault(key, []).append(v)
                    print(f"round {k + 1}/{args.rounds}: {name} done", file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, check=False)
    report: dict = {"baseline": args.baseline, "script": args.script, "rounds": args.rounds, "keys": {}}
    for key in sorted(set(values["baseline"]) & set(values["current"])):
        b, c = values["baseline"][key], values["current"][key]
        mb, mc = statistics.median(b), statistics.median(c)
        report["keys"][key] = {
            "baseline": b,
            "current": c,
            "median_baseline": mb,
            "median_current": mc,
            "ratio": mc / mb if mb else None,
        }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
