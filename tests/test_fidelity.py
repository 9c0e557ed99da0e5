"""Paper Tables 1 and 2: the achieved values pinned as regressions, and the structural facts asserted.

The fidelity targets of the trim issue are not all met (docs/dynamics.md has the comparison and the
investigation of the open choices). These tests pin what the model achieves with its default options, so a
change to the physics shows up here, and assert what must hold whatever the calibration: an unstable real
short-period pair, lightly damped flexible pairs, the ordering of frequencies across the three models.
The pinned values were produced by this code (M 8 / 26 km, default options) and are regressions, not oracles;
the paper's values are in the comments.
"""

import pytest

from ahv.analysis.linearize import linearize
from ahv.analysis.modes import modes
from ahv.analysis.trim import trim
from ahv.dynamics import DynamicModel

# paper Table 1: rigid 3.695 / 10.087 / 0.264; flexible 2.967 / 10.946 / 0.2935 / 6.3035 / 2.290
PINNED_TRIM = {
    "rigid": {"alpha_deg": 2.1166, "delta_e_deg": 11.7247, "phi": 0.2663},
    "weak": {"alpha_deg": 1.7925, "delta_e_deg": 13.0828, "phi": 0.2882, "eta_f": 4.0260, "eta_a": 2.9251},
}
PINNED_MODES = {  # paper Table 2 in the comments
    "rigid": {  # -1.25, 1.20; -1.15e-5 +- 3.69e-2i; -5.97e-4
        "short period": [-1.56628, 1.49288],
        "phugoid": [3.404e-5 + 0.037863j],
        "altitude": [-8.5072e-4],
    },
    "weak": {  # flex -0.39 +- 19.96i, -0.32 +- 14.93i
        "short period": [-1.82542, 1.74620],
        "flex": [-0.392245 + 20.18047j, -0.317654 + 14.99718j],
    },
    "strong": {  # aeroelastic -2.344 +- 44.9i, -1.112 +- 26.045i; short period -1.732, 1.670
        "short period": [-2.11653, 2.02783],
        "aeroelastic": [-1.018718 + 31.71549j, -0.711852 + 20.57495j],
    },
}


@pytest.fixture(scope="module")
def analysed():
    out = {}
    for kind in ("rigid", "weak", "strong"):
        dyn = DynamicModel(kind)
        op = trim(dyn, 8.0, 26_000.0)
        out[kind] = (op, modes(linearize(dyn, op)))
    return out


def _values(ms, label):
    return sorted((m.eigenvalue for m in ms if m.label == label), key=lambda z: (z.imag, z.real))


@pytest.mark.parametrize("kind", ["rigid", "weak"])
def test_trim_regression(analysed, kind):
    op = analysed[kind][0]
    for key, value in PINNED_TRIM[kind].items():
        assert getattr(op, key) == pytest.approx(value, rel=2e-4), key


@pytest.mark.parametrize("kind", ["rigid", "weak", "strong"])
def test_mode_regression(analysed, kind):
    ms = analysed[kind][1]
    for label, pinned in PINNED_MODES[kind].items():
        ours = _values(ms, label)
        assert len(ours) == len(pinned), label
        for a, b in zip(ours, sorted(pinned, key=lambda z: (complex(z).imag, complex(z).real)), strict=True):
            assert abs(a - b) <= 1e-3 * abs(b), (label, a, b)


def test_structural_facts_of_table_2(analysed):
    freq = {}
    for kind, (_, ms) in analysed.items():
        sp = [m.eigenvalue for m in ms if m.label == "short period"]
        # an unstable real short-period pair, one root each side, of similar magnitude (paper Table 2)
        assert len(sp) == 2 and all(z.imag == 0 for z in sp)
        lo, hi = sorted(z.real for z in sp)
        assert lo < 0 < hi and 0.8 < hi / -lo < 1.0
        flex = [m for m in ms if m.label in ("flex", "aeroelastic")]
        if kind != "rigid":
            assert len(flex) == 2 and all(m.pair and 0 < m.zeta < 0.1 for m in flex)  # lightly damped pairs
            freq[kind] = sorted(m.wn_rad_s for m in flex)
        freq[kind + "_sp"] = hi
    # the strong coupling raises the flexible frequencies and the short-period instability (paper: ~40 %)
    assert freq["strong"][0] > freq["weak"][0] and freq["strong"][1] > freq["weak"][1]
    assert freq["strong_sp"] > freq["weak_sp"] > freq["rigid_sp"]
