"""Results of this tree against another revision's: the same scenarios run in both, every channel compared.

A refactor of the closed loop must not change a run. This script checks the other revision out into a
temporary git worktree, runs each scenario there and here (fresh processes, one numba cache per tree), and
prints one JSON line: per run, whether every channel is identical bit for bit, else the largest difference
in units in the last place (ulps), each differing channel's largest difference relative to its range
(``diff_over_range``, the worst first), and the channels that differ.

    .venv/bin/python benchmarks/compare_results.py HEAD~5
    .venv/bin/python benchmarks/compare_results.py 6a53ea2 --scenarios fig3 fig4 --sources table

Identical bits are expected where the same kernels compile the same way; a kernel compiled inside another
caller may differ in its last bits (``ahv._jit``), which the sliding-mode loops amplify
(tests/test_fingerprints.py states the tolerance).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUN = """
import sys
import numpy as np
from ahv.sim.scenario import load_scenario
from ahv.sim.simulate import simulate
out = {}
for spec in sys.argv[2:]:
    name, source = spec.split("/")
    r = simulate(load_scenario(name).model_copy(update={"force_source": source}))
    for c in r.names:
        out[f"{spec}|{c}"] = r[c]
    out[f"{spec}|__status__"] = np.array([r.status == "ok"], dtype=float)
np.savez(sys.argv[1], **out)
"""


def _run(tree: Path, specs: list[str], cache: Path, target: Path) -> dict[str, np.ndarray]:
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "NUMBA_CACHE_DIR": str(cache)}
    subprocess.run([sys.executable, "-c", RUN, str(target), *specs], cwd=tree, env=env, check=True)
    with np.load(target) as data:
        return {k: data[k] for k in data.files}


def _ulps(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance in ulps between finite equal-shaped arrays (NaN positions must match)."""
    finite = np.isfinite(a) & np.isfinite(b)
    if not finite.any():
        return 0.0
    ia = a[finite].view(np.int64)
    ib = b[finite].view(np.int64)
    ia = np.where(ia < 0, np.iinfo(np.int64).min - ia, ia)  # order-preserving map of the float bits
    ib = np.where(ib < 0, np.iinfo(np.int64).min - ib, ib)
    return float(np.max(np.abs(ia.astype(np.float64) - ib.astype(np.float64))))


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline")
    parser.add_argument("--scenarios", nargs="+", default=["fig2a", "fig2b", "fig2c", "fig3", "fig4"])
    parser.add_argument("--sources", nargs="+", default=["table", "direct"])
    args = parser.parse_args(argv)
    specs = [f"{s}/{src}" for s in args.scenarios for src in args.sources]
    with tempfile.TemporaryDirectory(prefix="ahv-results-") as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "worktree", "add", "--detach", "-q", str(base), args.baseline], cwd=ROOT, check=True
        )
        try:
            old = _run(base, specs, Path(tmp) / "numba-old", Path(tmp) / "old.npz")
            new = _run(ROOT, specs, Path(tmp) / "numba-new", Path(tmp) / "new.npz")
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, check=False)
    report: dict = {"baseline": args.baseline, "runs": {}}
    for spec in specs:
        keys = sorted(k for k in old if k.startswith(f"{spec}|") and k in new)
        differ, worst_ulps, worst_rel, per_channel = [], 0.0, 0.0, {}
        for k in keys:
            a, b = old[k], new[k]
            if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                differ.append(k.split("|", 1)[1])
                if a.shape == b.shape:
                    worst_ulps = max(worst_ulps, _ulps(a, b))
                    span = float(np.nanmax(a) - np.nanmin(a)) or 1.0
                    rel = float(np.nanmax(np.abs(a - b))) / span
                    per_channel[k.split("|", 1)[1]] = rel
                    worst_rel = max(worst_rel, rel)
        only = sorted(
            {k.split("|", 1)[1] for k in new if k.startswith(f"{spec}|")} - {k.split("|", 1)[1] for k in old}
        )
        report["runs"][spec] = {
            "identical": not differ,
            "channels_compared": len(keys),
            "channels_differing": differ,
            "max_ulps": worst_ulps,
            "max_diff_over_range": worst_rel,
            "diff_over_range": {
                c: per_channel[c] for c in sorted(per_channel, key=per_channel.get, reverse=True)
            },
            "new_channels": only,
        }
    print(json.dumps(report))
    return report


if __name__ == "__main__":
    main()
