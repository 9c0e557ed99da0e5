"""The reference policies of ``ahv/FlexibleAHV-v0`` over 100 seeded episodes: docs/gym.md's table.

    python examples/gym_reference_policies.py [--episodes 100] [--policy ars-out/policy.npz] [--csv out.csv]

Each policy of :mod:`ahv.gym.policies` (the paper's controller ``ptsmc``, ``ptsmc_plus``, the ``lqr``
baseline, ``zero``, ``random``; with ``--policy`` also a saved :class:`~ahv.gym.policies.LinearPolicy`)
flies episodes ``reset(seed=0 .. 99)`` of the default task -- 60 s at M 8 / 26 km, a velocity step drawn
in [-100, 100] m/s and an altitude step in [-500, 500] m, 10-ms agent steps -- through
:func:`ahv.gym.evaluate.evaluate`. Prints the markdown table (mean return +- standard deviation, the
fraction of episodes flown to the end, the median RMS tracking errors over the last 10 s of those, and what
ended the others). ``--dispersions`` draws Eq. (59)'s perturbations too. About 5 minutes on one core.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from ahv.gym.evaluate import evaluate
from ahv.gym.policies import POLICIES, LinearPolicy, make_policy


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--policy", type=Path, action="append", default=[], help="a LinearPolicy .npz, repeatable")
    p.add_argument("--task", choices=("velocity_altitude", "velocity_alpha"), default="velocity_altitude")
    p.add_argument("--dispersions", action="store_true")
    p.add_argument("--csv", type=Path, help="also write the table as CSV")
    a = p.parse_args(argv)
    policies = [make_policy(name) for name in POLICIES]
    for path in a.policy:
        lin = LinearPolicy.load(path)
        lin.name = f"linear ({path})"
        policies.append(lin)
    rows = []
    for policy in policies:
        options = {"task": a.task, "dispersions": a.dispersions}
        rows.append(evaluate(policy, n_episodes=a.episodes, seed=0, progress=True, **options).summary())
    second = "e_h RMS [m]" if a.task == "velocity_altitude" else "e_alpha RMS [deg]"
    print(f"\n{a.task}, {a.episodes} episodes (seeds 0-{a.episodes - 1}){', dispersions' * a.dispersions}\n")
    header = ("policy", "return (mean +- std)", "flown to the end", "e_V RMS, last 10 s [m/s]", second, "end")
    print("| " + " | ".join(header) + " |\n" + "|---" * len(header) + "|")
    for r in rows:
        ended = ", ".join(f"{k} {v}" for k, v in sorted(r["terminations"].items())) or "-"
        e_v, e_2 = (r[k] for k in r if k.startswith(("e_V_rms", "e_2_rms")))
        cells = (r["policy"], f"{r['return_mean']:.0f} +- {r['return_std']:.0f}", f"{r['flown_to_end']:.0%}",
                 f"{e_v:.3g}", f"{e_2:.3g}", ended)  # fmt: skip
        print("| " + " | ".join(cells) + " |")
    if a.csv:
        with a.csv.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=[k for k in rows[0] if k != "terminations"] + ["terminations"])
            w.writeheader()
            for r in rows:
                w.writerow(r | {"terminations": ";".join(f"{k}={v}" for k, v in r["terminations"].items())})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
