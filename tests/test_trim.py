"""Level-flight trim: equilibrium checked independently, both force sources, named failures."""

import json
import math
import subprocess
import sys

import pytest

from ahv.analysis.trim import trim
from ahv.dynamics import DynamicModel
from ahv.errors import TrimError
from ahv.forces.structure import beam_modes
from ahv.table import GRIDS, build_table

M, G, RE = 14364.0, 9.80665, 6_356_766.0  # paper appendix mass; g and R_e as in DynamicsOptions


@pytest.fixture(scope="module")
def rigid_op():
    return trim(DynamicModel("rigid"), 8.0, 26_000.0)


@pytest.fixture(scope="module")
def flex_op():
    return trim(DynamicModel("weak"), 8.0, 26_000.0)


def test_rigid_trim_is_an_equilibrium_of_the_forces(rigid_op):
    op, dyn = rigid_op, DynamicModel("rigid")
    assert op.converged and op.residual <= 1e-8
    v, a = op.x[0], op.x[1]
    f = dyn.force_model.evaluate(26_000.0, v, a, 0, 0, *op.u)
    weight_less_relief = M * G - M * v**2 / (RE + 26_000.0)
    assert f.lift + f.thrust * math.sin(a) == pytest.approx(weight_less_relief, rel=1e-8)
    assert f.thrust * math.cos(a) == pytest.approx(f.drag, rel=1e-8)
    assert abs(f.moment) <= 1e-8 * 2.2241e6
    assert op.theta_deg == op.alpha_deg  # level flight, gamma = 0


def test_flexible_trim_balances_the_beams_and_is_shared_by_weak_and_strong(flex_op):
    op = flex_op
    assert op.converged and op.residual <= 1e-8
    fore, aft = beam_modes(DynamicModel("weak").force_model.vehicle)
    f = DynamicModel("weak").force_model.evaluate(26_000.0, op.x[0], op.x[1], op.eta_f, op.eta_a, *op.u)
    assert f.N_f == pytest.approx(fore.omega**2 * op.eta_f, rel=1e-8)
    assert f.N_a == pytest.approx(aft.omega**2 * op.eta_a, rel=1e-8)
    strong = trim(DynamicModel("strong"), 8.0, 26_000.0)
    for attr in ("alpha_deg", "delta_e_deg", "phi", "eta_f", "eta_a"):
        assert getattr(strong, attr) == pytest.approx(getattr(op, attr), rel=1e-7, abs=1e-9)


def test_flexible_trim_trends_match_paper_table_1(rigid_op, flex_op):
    # Paper Table 1: the flexible model trims at smaller alpha, larger delta_e, larger Phi, eta_f, eta_a > 0.
    assert flex_op.alpha_deg < rigid_op.alpha_deg
    assert flex_op.delta_e_deg > rigid_op.delta_e_deg
    assert flex_op.phi > rigid_op.phi
    assert flex_op.eta_f > 0 and flex_op.eta_a > 0


def test_trim_through_the_force_table_reproduces_the_direct_trim(rigid_op, flex_op):
    # A sub-table of the default grid around trim: same nodes, so the same interpolation as the full table.
    grid = GRIDS["default"].subgrid(
        altitude_m=(25_000, 27_000), mach=(7.5, 8.5), alpha_deg=(0, 4), eta_f=(0, 8), eta_a=(0, 6),
        delta_e_deg=(8, 16), phi=(0.1, 0.3),
    )  # fmt: skip
    dyn = DynamicModel("rigid")
    table = build_table(dyn.force_model, grid, progress=False)
    for kind, direct in (("rigid", rigid_op), ("weak", flex_op)):
        via_table = trim(DynamicModel(kind, dyn.force_model, table=table), 8.0, 26_000.0)
        assert via_table.residual <= 1e-8
        # tolerances from the table's ~0.2-0.7 % interpolation error near trim (tests/test_table.py)
        assert via_table.alpha_deg == pytest.approx(direct.alpha_deg, abs=0.05)
        assert via_table.delta_e_deg == pytest.approx(direct.delta_e_deg, abs=0.15)
        assert via_table.phi == pytest.approx(direct.phi, abs=0.005)


def test_mach_6p5_condition_trims():
    # paper Table 1 lists Ma 6.5 / 24 km (twice, with different values; model notes §13.11)
    r = trim(DynamicModel("rigid"), 6.5, 24_000.0)
    f = trim(DynamicModel("weak"), 6.5, 24_000.0)
    assert r.converged and f.converged
    assert f.alpha_deg < r.alpha_deg


def test_phi_bound_that_cannot_hold_level_flight_raises():
    with pytest.raises(TrimError, match=r"best scaled residual .* pressed against phi <= 0\.1 "):
        trim(DynamicModel("rigid"), 8.0, 26_000.0, phi_max=0.1)


def test_thermal_choking_bounds_the_trim_at_mach_5_and_35_km():
    with pytest.raises(TrimError, match=r"pressed against phi <= 0\.3"):
        trim(DynamicModel("rigid"), 5.0, 35_000.0)


def test_cli_trim_json_and_failure():
    run = [sys.executable, "-m", "ahv", "trim", "--mach", "8", "--altitude-m", "26000"]
    r = subprocess.run([*run, "--model", "flexible", "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    for key in ("alpha_deg", "delta_e_deg", "phi", "eta_f", "eta_a", "theta_deg", "residual", "converged"):
        assert key in data
    assert data["converged"] is True and data["residual"] <= 1e-8
    bad = subprocess.run(
        [sys.executable, "-m", "ahv", "trim", "--mach", "5", "--altitude-m", "35000", "--model", "rigid"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert bad.returncode != 0
    assert bad.stderr.count("\n") == 1 and "phi <=" in bad.stderr and "Traceback" not in bad.stderr
