"""Derived geometry (ahv.forces.geometry) against model notes §1.1-§1.2, §2.3-§2.4 and §12."""

import dataclasses
import math

import numba
import numpy as np
import pytest

from ahv.forces.geometry import G, beam_segments, closure_check, geometry_array, vehicle_geometry
from ahv.units import FT
from ahv.vehicle import Geometry, Vehicle

V = Vehicle()
VG = vehicle_geometry(V)


@pytest.mark.parametrize(
    ("name", "x", "z"),
    [
        # model notes §1.2 key-point table (SI, nose origin, x aft, z up)
        ("nose", 0.0, 0.0),
        ("trailing_edge", 30.48, 1.5974),
        ("ramp_end", 14.32, -1.5556),
        ("cowl_lip", 14.32, -2.6226),
        ("aftbody_start", 20.416, -1.5556),
        ("cowl_trailing_edge", 20.416, -2.6226),
        ("cg", 16.76, 0.0),
        ("elevator", 25.904, -1.0668),
    ],
)
def test_key_points_model_notes_1_2(name, x, z):
    px, pz = getattr(VG, name)
    assert px == pytest.approx(x, abs=1e-4)
    assert pz == pytest.approx(z, abs=1e-4)  # table printed to 4 decimals


def test_engine_centreline_model_notes_1_2():
    # model notes §1.2: engine centreline 2.089 m below the CG
    assert VG.cg[1] - VG.z_engine_centreline == pytest.approx(2.089, abs=5e-4)


def test_tau2_closure_model_notes_1_1():
    # model notes §1.1 / §12: tau2 = 14.402 deg (SI inputs); paper appendix 14.41 deg
    chk = closure_check(V)
    assert math.degrees(chk.tau2_derived) == pytest.approx(14.402, abs=1e-3)
    assert abs(math.degrees(chk.tau2_derived) - 14.41) < 0.01
    assert chk.difference == pytest.approx(chk.tau2_derived - V.geometry.tau2, abs=1e-16)
    assert math.degrees(chk.tau2_stated) == pytest.approx(14.41, abs=1e-12)
    assert VG.tau2_closure == chk.tau2_derived
    # the closed contour (aftbody from the engine-exit top, extent L - L_f - L_n = 10.064 m) gives 14.3957
    assert math.degrees(chk.tau2_contour) == pytest.approx(14.3957, abs=1e-4)
    assert VG.tau_aft == pytest.approx(VG.tau1u + chk.tau2_contour, abs=1e-15)


def test_tau2_closure_with_foot_inputs():
    # model notes §1.1: 14.408 deg with the original imperial lengths (100, 47, 33, 20 ft)
    g = Geometry(L=100 * FT, L_f=47 * FT, L_a=33 * FT, L_n=20 * FT, h_i=3.5 * FT, x_cg=55 * FT, x_cs=30 * FT)
    v = dataclasses.replace(V, geometry=g)
    chk = closure_check(v)
    assert math.degrees(chk.tau2_derived) == pytest.approx(14.408, abs=1e-3)
    # with consistent lengths the contour and the closure agree exactly
    assert chk.tau2_contour == pytest.approx(chk.tau2_derived, abs=1e-14)


def test_lip_angle_model_notes_2_3():
    # model notes §2.3 / §12: atan((L_f tan tau1l + h_i)/L_f) = 10.378 deg
    assert math.degrees(VG.lip_angle) == pytest.approx(10.378, abs=5e-4)
    assert VG.r_lip == pytest.approx(math.hypot(14.32, 2.6226), abs=1e-3)


def test_panel_lengths_model_notes_1_2():
    # model notes §1.2: upper 30.522, lower forebody 14.404, nacelle bottom 6.096, aftbody 10.545 m
    assert VG.upper_length == pytest.approx(30.522, abs=5e-4)
    assert VG.lower_forebody_length == pytest.approx(14.404, abs=5e-4)
    assert VG.nacelle_length == pytest.approx(6.096, abs=5e-4)
    # aftbody from the closed contour: hypot(10.064, 3.1530) = 10.5464 (computed); the model notes print
    # 10.545, between this and the L_a-based 10.06 / cos(17.402 deg) = 10.5425
    assert VG.aftbody_length == pytest.approx(math.hypot(30.48 - 20.416, 1.597389 + 1.555650), abs=1e-5)
    assert VG.aftbody_length == pytest.approx(10.545, abs=2e-3)


def test_normals_model_notes_2_4():
    # model notes §2.4 outward-normal table
    t1u, t1l, ta = VG.tau1u, VG.tau1l, VG.tau_aft
    assert VG.n_upper == pytest.approx((-math.sin(t1u), math.cos(t1u)))
    assert VG.n_lower_forebody == pytest.approx((-math.sin(t1l), -math.cos(t1l)))
    assert VG.n_nacelle == (0.0, -1.0)
    assert VG.n_aftbody == pytest.approx((math.sin(ta), -math.cos(ta)))


def _panels():
    """External panels: (start, end, outward normal, length, a point inside the body or engine)."""
    return [
        (VG.nose, VG.trailing_edge, VG.n_upper, VG.upper_length, VG.cg),
        (VG.aftbody_start, VG.trailing_edge, VG.n_aftbody, VG.aftbody_length, VG.cg),
        (VG.cowl_lip, VG.cowl_trailing_edge, VG.n_nacelle, VG.nacelle_length, (17.0, -2.0)),
        (VG.nose, VG.ramp_end, VG.n_lower_forebody, VG.lower_forebody_length, VG.cg),
    ]


def test_panels_normals_are_unit_perpendicular_and_outward():
    for a, b, n, length, inside in _panels():
        d = np.subtract(b, a)
        assert np.linalg.norm(d) == pytest.approx(length, rel=1e-14)
        assert np.hypot(*n) == pytest.approx(1.0, rel=1e-15)
        assert np.dot(d, n) == pytest.approx(0.0, abs=1e-12)
        mid = (np.add(a, b)) / 2
        assert np.dot(mid - np.asarray(inside), n) > 0.0  # points away from the body / engine interior


def test_contour_is_closed():
    # Divergence theorem: sum of length * outward normal over a closed contour is zero. Contour: upper,
    # aftbody, engine exit face (normal +x), nacelle bottom, inlet face (normal -x), lower forebody.
    total = sum(length * np.asarray(n) for _, _, n, length, _ in _panels())
    h_exit = VG.aftbody_start[1] - VG.cowl_trailing_edge[1]
    h_inlet = VG.ramp_end[1] - VG.cowl_lip[1]
    total = total + h_exit * np.array([1.0, 0.0]) + h_inlet * np.array([-1.0, 0.0])
    np.testing.assert_allclose(total, 0.0, atol=1e-12)


def test_beam_segments():
    x_cg, length = V.geometry.x_cg, V.geometry.L
    # nacelle 14.32..20.416 straddles the CG at 16.76
    np.testing.assert_allclose(
        beam_segments(14.32, 20.416, x_cg, length), (0.0, 2.44, 0.0, 3.656), atol=1e-12
    )
    np.testing.assert_allclose(beam_segments(0.0, 30.48, x_cg, length), (0.0, 16.76, 0.0, 13.72), atol=1e-12)
    np.testing.assert_allclose(beam_segments(0.0, 14.32, x_cg, length), (2.44, 16.76, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(
        beam_segments(20.416, 30.48, x_cg, length), (0.0, 0.0, 3.656, 13.72), atol=1e-12
    )


def test_geometry_array_layout():
    arr = geometry_array(V)
    assert arr.shape == (len(G),) and arr.dtype == np.float64
    assert np.all(np.isfinite(arr))
    assert list(G) == list(range(len(G)))  # contiguous indices
    assert arr[G.X_CG] == VG.cg[0] and arr[G.Z_LIP] == VG.cowl_lip[1]
    assert arr[G.X_EL] == VG.elevator[0] and arr[G.Z_EL] == VG.elevator[1]
    assert arr[G.TAU_AFT] == VG.tau_aft and arr[G.LIP_ANGLE] == VG.lip_angle
    assert (arr[G.NX_AFTBODY], arr[G.NZ_AFTBODY]) == VG.n_aftbody
    assert arr[G.LEN_AFTBODY] == VG.aftbody_length and arr[G.BEAM_AFT] == V.beam_length_aft
    assert arr[G.L_N] == pytest.approx(V.geometry.L_n, rel=1e-15)
    assert arr[G.A_N] == 6.35 and arr[G.S_CS] == 5.1816

    @numba.njit
    def elevator_arm(g):  # IntEnum indices inside njit
        return g[G.X_EL] - g[G.X_CG]

    assert elevator_arm(arr) == pytest.approx(9.144, abs=1e-12)


def test_geometry_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        VG.tau1u = 0.0  # type: ignore[misc]
