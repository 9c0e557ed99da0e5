"""Write ``default_baseline.npz``: results of the default (uncalibrated) model, for ``test_calibration.py``.

Run once at commit 7e0198e, before the calibration factors existed, with
``NUMBA_CACHE_DIR=... .venv/bin/python tests/data/make_default_baseline.py``; the test asserts that the
default model still gives these numbers after the factors were added (all 1.0 / off by default).

Contents: the direct force kernel (L, D, M_y, T, N_f, N_a) at 400 pseudo-random states of the envelope; the
design-model kernel at 50 of them; rigid and flexible trims at M 8 / 26 km and M 6.5 / 24 km; the A
matrices of the rigid, weak and strong models at M 8 / 26 km; 10 s of the fig3 scenario on the direct
forces (every channel).
"""

from pathlib import Path

import numpy as np

from ahv.analysis.linearize import linearize
from ahv.analysis.trim import trim
from ahv.atmosphere import us1976
from ahv.dynamics import DynamicModel
from ahv.forces.model import ForceModel, design_forces_kernel, forces_rates_kernel
from ahv.sim.scenario import load_scenario
from ahv.sim.simulate import simulate

OUT = Path(__file__).with_name("default_baseline.npz")


def states(n=400, seed=16):
    rng = np.random.default_rng(seed)
    h = rng.uniform(20e3, 35e3, n)
    mach = rng.uniform(6.0, 10.0, n)
    v = mach * np.array([us1976(x).speed_of_sound for x in h])
    alpha = np.radians(rng.uniform(-3.0, 8.0, n))
    eta_f = rng.uniform(-2.0, 8.0, n)
    eta_a = rng.uniform(-2.0, 6.0, n)
    de = np.radians(rng.uniform(-15.0, 20.0, n))
    phi = rng.uniform(0.05, 0.5, n)
    return np.column_stack([h, v, alpha, eta_f, eta_a, de, phi])


def main():
    fm = ForceModel()
    x = states()
    forces = np.full((len(x), 7), np.nan)
    diag = np.empty(0)
    for i, s in enumerate(x):
        forces[i] = forces_rates_kernel(*s, 0.0, 0.0, 0.0, fm.params, diag)
    design = np.full((50, 4, 4), np.nan)
    for i, s in enumerate(x[:50]):
        out = np.empty((4, 4))
        design_forces_kernel(s[0], s[1], s[2], s[5], s[6], 0.0, fm.params, out)
        design[i] = out
    trims = []
    for cond in ((8.0, 26e3), (6.5, 24e3)):
        for kind in ("rigid", "weak"):
            op = trim(DynamicModel(kind, fm), *cond)
            trims.append(np.r_[op.x, op.u])
    a = {}
    for kind in ("rigid", "weak", "strong"):
        dyn = DynamicModel(kind, fm)
        a[kind] = linearize(dyn, trim(dyn, 8.0, 26e3)).A
    s = load_scenario("fig3").model_copy(update={"duration_s": 10.0, "force_source": "direct"})
    r = simulate(s, force_model=fm)
    assert r.status == "ok", r.message
    fig3 = np.column_stack([r.t] + [r.channels[c] for c in r.channels])
    np.savez_compressed(
        OUT, states=x, forces=forces, design=design, trims=np.array(trims), a_rigid=a["rigid"],
        a_weak=a["weak"], a_strong=a["strong"], fig3=fig3, fig3_channels=np.array(list(r.channels)),
    )  # fmt: skip
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
