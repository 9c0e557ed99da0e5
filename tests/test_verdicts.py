"""The verdicts of the built-in campaigns, as the docs quote them (docs/campaigns.md, docs/controller.md).

Each campaign runs in full (SCFDM at 1 kHz, the serial executor, no plots) and its pass count is asserted;
the per-run statuses and failed criteria are asserted where the docs name them. ``envelope-sweep`` and
``envelope-sweep-plus`` also run on the direct first-principles forces, the table's independent oracle: a
condition that completes on the direct forces must complete on the table too (issue 21: a run that diverges
on the direct forces may stop on the table's axes first), and the two sources must give the same verdicts.

The counts are this model's results, measured by these tests (they are what docs/campaigns.md reports);
a change of the model, the table or a controller that changes a verdict fails here and must be reported.
"""

from __future__ import annotations

import numpy as np
import pytest

from ahv.campaign import load_campaign, open_results, run_campaign
from ahv.campaign.executors import SerialExecutor

pytestmark = pytest.mark.slow


def _run(name: str, tmp_path_factory, source: str = "table"):
    """(CampaignResult, per-run records) of the built-in campaign ``name`` on ``source``."""
    spec = load_campaign(name)
    if source != "table":
        spec = spec.replace(overrides=dict(spec.overrides) | {"force_source": source})
    out = tmp_path_factory.mktemp(f"{name}-{source}")
    result = run_campaign(spec, out, executor=SerialExecutor(), plots=False)
    with open_results(out) as ds:
        runs = {
            "status": [str(s) for s in ds["status"].values],
            "passed": [bool(p) for p in ds["passed"].values],
            "failed": [str(f) for f in ds["failed_criteria"].values],
            "message": [str(m) for m in ds["message"].values],
            "metrics": {m: ds.metrics.sel(metric=m).values.copy() for m in ds.metric.values},
            "params": {k: ds[k].values.copy() for k in ds.coords if "." in k},
        }
    return result, runs


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    cache = {}

    def get(name: str, source: str = "table"):
        if (name, source) not in cache:
            cache[name, source] = _run(name, tmp_path_factory, source)
        return cache[name, source]

    return get


def _conditions(runs) -> list[tuple[float, float]]:
    p = runs["params"]
    return [(float(m), float(h)) for m, h in zip(p["flight.mach"], p["flight.altitude_m"], strict=True)]


def _passing(runs) -> list[int]:
    return [i for i, p in enumerate(runs["passed"]) if p]


def test_fig4_corners_paper_controller_passes_3_of_8(campaigns):
    """The paper's controller on the Eq. (59) corners of Fig. 4 (docs/campaigns.md, "fig4-corners")."""
    result, runs = campaigns("fig4-corners")
    assert result.n_passed == 3 and not result.passed and result.status_counts == {"ok": 8}
    p = runs["params"]
    corners = [
        (float(t), float(d), float(m))
        for t, d, m in zip(
            p["perturbation.thrust"], p["perturbation.drag"], p["perturbation.moment"], strict=True
        )
    ]
    assert [corners[i] for i in _passing(runs)] == [(0.8, 0.8, 1.2), (1.2, 1.2, 0.8), (1.2, 1.2, 1.2)]
    final = runs["metrics"]["final_V_error_m_s"]
    for i, (t, d, _) in enumerate(corners):
        if (t, d) == (0.8, 1.2):  # too little thrust margin: V ends ~90 m/s short
            assert -93.0 < final[i] < -88.0
        if (t, d) == (1.2, 0.8):  # overshoots and is still ~3.6 m/s off at 100 s
            assert 3.0 < final[i] < 4.5
    assert np.all(runs["metrics"]["alpha_settling_time_s"] <= 2.6)  # the alpha loop passes at every corner
    assert np.all(runs["metrics"]["alpha_overshoot_deg"] <= 0.2)


def test_fig4_corners_plus_passes_8_of_8(campaigns):
    """``ptsmc_plus`` on the same corners (fig4-plus, 150 s; docs/controller.md, "Beyond the paper")."""
    result, runs = campaigns("fig4-corners-plus")
    assert result.n_passed == 8 and result.passed and result.status_counts == {"ok": 8}
    m = runs["metrics"]
    assert np.max(m["V_settling_time_1ms_s"]) < 110.0  # the worst corner, T x 0.8, D x 1.2: 104.8-107.0 s
    assert np.max(m["phi_cmd_excess_max"]) < 0.015
    assert np.max(m["h_error_max_from_30s_m"]) < 12.0


ENVELOPE_PASSING = {
    (6.0, 22_000.0), (6.0, 24_000.0), (6.5, 22_000.0), (6.5, 24_000.0), (6.5, 26_000.0), (7.0, 22_000.0),
    (7.0, 24_000.0), (7.0, 26_000.0), (8.0, 24_000.0), (8.0, 26_000.0), (9.0, 26_000.0),
}  # fmt: skip
"""The 11 conditions where the paper's controller passes fig4-corners' criteria on fig3's commands."""


@pytest.mark.parametrize("source", ["table", "direct"])
def test_envelope_sweep_passes_the_same_11_of_20_on_both_sources(campaigns, source):
    result, runs = campaigns("envelope-sweep", source)
    conditions = _conditions(runs)
    assert result.n_passed == 11 and not result.passed
    assert {conditions[i] for i in _passing(runs)} == ENVELOPE_PASSING
    # the one run that does not complete: M 9 / 22 km (the beam modes grow, docs/campaigns.md)
    stopped = {conditions[i]: s for i, s in enumerate(runs["status"]) if s != "ok"}
    assert stopped == {(9.0, 22_000.0): "envelope" if source == "table" else "diverged"}
    failed = {conditions[i]: f for i, f in enumerate(runs["failed"]) if not runs["passed"][i]}
    for c in ((8.0, 22_000.0), (9.0, 24_000.0)):  # low and fast: alpha overshoot
        assert failed[c].startswith("alpha_overshoot_deg")
    for c in ((6.0, 26_000.0), (6.0, 28_000.0), (6.5, 28_000.0), (7.0, 28_000.0), (8.0, 28_000.0),
              (9.0, 28_000.0)):  # fmt: skip
        assert failed[c] == "V_settling_time_1ms_s is NaN"  # thrust-limited: V short of its command at 100 s


def test_envelope_sweep_plus_passes_19_of_20_on_both_sources(campaigns):
    for source in ("table", "direct"):
        result, runs = campaigns("envelope-sweep-plus", source)
        conditions = _conditions(runs)
        assert result.n_passed == 19 and result.status_counts == {"ok": 20}, source
        failing = [conditions[i] for i, p in enumerate(runs["passed"]) if not p]
        assert failing == [(6.0, 28_000.0)], source  # V settles after 98.8 s (table) or not (V 1.0 m/s short)


@pytest.mark.parametrize("name", ["envelope-sweep", "envelope-sweep-plus"])
def test_no_condition_stops_on_the_table_that_completes_on_the_direct_forces(campaigns, name):
    """The table covers what the direct model flies: eta_f down to -6.5 and eta_a to -8.1 in
    envelope-sweep-plus at M 9 / 22 km (the eta axes' half-step extrapolation, docs/force-table.md)."""
    _, table = campaigns(name, "table")
    _, direct = campaigns(name, "direct")
    assert _conditions(table) == _conditions(direct)
    for i, condition in enumerate(_conditions(table)):
        if direct["status"][i] == "ok":
            assert table["status"][i] == "ok", (condition, table["message"][i])
    # and both sources give the same verdict at every condition
    same = [a == b for a, b in zip(table["passed"], direct["passed"], strict=True)]
    assert all(same)
