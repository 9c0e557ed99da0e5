"""Vehicle definition (ahv.vehicle): paper appendix defaults, validation, TOML round trip and hash."""

import dataclasses
import hashlib
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ahv.errors import ConfigError
from ahv.units import DEG, FT, LBF, SLUG
from ahv.vehicle import (
    DEFAULT_VEHICLE,
    Engine,
    Geometry,
    MassProperties,
    Structure,
    Vehicle,
    paper_vehicle_path,
    toml_keys,
)

V = Vehicle()


def test_defaults_are_paper_appendix():
    # paper Appendix (Chen et al. 2020)
    g, m, s = V.geometry, V.mass, V.structure
    assert (g.L, g.L_f, g.L_a, g.L_n, g.h_i) == (30.48, 14.32, 10.06, 6.096, 1.067)
    assert g.tau1u == pytest.approx(3 * DEG, abs=1e-17)
    assert g.tau1l == pytest.approx(6.2 * DEG, abs=1e-17)
    assert g.tau2 == pytest.approx(14.41 * DEG, abs=1e-17)
    assert (g.x_cg, g.z_cg, g.x_cs, g.z_cs, g.S_cs, g.A_e, g.A_n, g.A_d) == (
        16.76, 0.0, 9.144, 1.0668, 5.1816, 1.524, 6.35, 1.0
    )  # fmt: skip
    assert (m.m, m.Iy, m.mhat_f, m.mhat_a) == (14364.0, 2.2241e6, 385.57, 575.99)
    assert (s.EI, s.zeta) == (6.323e8, 0.02)
    # model notes §3.2 choices
    # eta_c is not in the appendix: 0.82 is the documented calibration choice (vehicle.Engine.eta_c)
    assert (V.engine.f_st, V.engine.H_f, V.engine.eta_c) == (0.0292, 1.2e8, 0.82)
    assert V.engine.cp == pytest.approx(1004.7, abs=0.05)  # model notes §0: gamma R/(gamma-1) = 1004.7


def test_appendix_si_values_match_imperial_originals():
    # model notes §0 lists the BD/Parker imperial per-foot values; the appendix SI values are their
    # roundings (e.g. L_f = 47 ft = 14.3256 m printed 14.32), so agreement to 5e-4 relative.
    g, m = V.geometry, V.mass
    pairs = [
        (g.L, 100 * FT), (g.L_f, 47 * FT), (g.L_a, 33 * FT), (g.L_n, 20 * FT), (g.h_i, 3.5 * FT),
        (g.x_cg, 55 * FT), (g.x_cs, 30 * FT), (g.z_cs, 3.5 * FT), (g.S_cs, 17 * FT), (g.A_e, 5 * FT),
        (m.m, 300 * SLUG / FT), (m.Iy, 5e5 * SLUG * FT), (m.mhat_f, 2.4545 * SLUG / FT**2),
        (m.mhat_a, 3.6667 * SLUG / FT**2), (V.structure.EI, 4.664e8 * LBF * FT),
    ]  # fmt: skip
    for si, imperial in pairs:
        assert si == pytest.approx(imperial, rel=5e-4)


def test_paper_constructors_agree():
    assert Vehicle.paper() == V == DEFAULT_VEHICLE
    assert Vehicle.paper().hash() == DEFAULT_VEHICLE.hash()


def test_beam_lengths():
    # model notes §4.1: fore = x_cg = 16.76, aft = L - x_cg = 13.72
    assert V.beam_length_fore == 16.76
    assert V.beam_length_aft == pytest.approx(13.72, abs=1e-12)


def test_shipped_toml_equals_default():
    shipped = Vehicle.from_toml(paper_vehicle_path())
    assert shipped == Vehicle()
    assert shipped.hash() == Vehicle().hash()


def test_toml_round_trip(tmp_path):
    path = tmp_path / "v.toml"
    V.to_toml(path)
    back = Vehicle.from_toml(path)
    assert back == V
    assert back.hash() == V.hash()
    assert back.to_dict() == V.to_dict()
    assert "tau1u_deg = 3.0" in path.read_text()


def test_round_trip_of_a_modified_vehicle(tmp_path):
    v = dataclasses.replace(
        V,
        geometry=dataclasses.replace(V.geometry, tau1l=0.1234567891234, x_cg=17.123456789),
        structure=Structure(EI=7.1e8, zeta=0.035),
        engine=Engine(eta_c=0.8),
    )
    v.to_toml(tmp_path / "m.toml")
    back = Vehicle.from_toml(tmp_path / "m.toml")
    assert back == v and back.hash() == v.hash() and back.hash() != V.hash()


@settings(max_examples=200, deadline=None)
@given(
    tau1u=st.floats(0.001, 44.999),
    tau1l=st.floats(0.001, 44.999),
    tau2=st.floats(0.001, 44.999),
)
def test_angles_round_trip_exactly(tau1u, tau1l, tau2):
    # any radian input survives Vehicle -> dict (degrees) -> Vehicle bit for bit
    L = 30.48
    g = Geometry(tau1u=tau1u * DEG, tau1l=tau1l * DEG, tau2=tau2 * DEG, z_cg=0.0)
    v = Vehicle(geometry=g)
    back = Vehicle.from_dict(v.to_dict())
    assert back == v
    assert back.geometry.tau1u == pytest.approx(tau1u * DEG, rel=1e-15)  # canonicalised by <= 1 ulp
    assert L == back.geometry.L


def test_hash_is_sha256_of_canonical_toml():
    h = V.hash()
    assert len(h) == 64 and int(h, 16) >= 0
    assert h == hashlib.sha256(V.to_toml_string().encode()).hexdigest()
    assert Vehicle().hash() == h  # deterministic


def test_hash_changes_when_any_field_changes():
    seen = {V.hash()}
    for part_name in ("geometry", "mass", "structure", "engine"):
        part = getattr(V, part_name)
        for f in dataclasses.fields(part):
            value = getattr(part, f.name)
            new = value * (1 - 1e-9) if value else 1e-3  # small, valid perturbation
            v = dataclasses.replace(V, **{part_name: dataclasses.replace(part, **{f.name: new})})
            h = v.hash()
            assert h not in seen, f"{part_name}.{f.name}"
            seen.add(h)
    assert len(seen) == 1 + sum(len(dataclasses.fields(getattr(V, p))) for p in toml_keys())


def test_to_dict_uses_unit_suffixed_keys():
    d = V.to_dict()
    assert list(d) == ["geometry", "mass", "structure", "engine"]
    assert d["geometry"]["tau1u_deg"] == 3.0 and d["geometry"]["L_m"] == 30.48
    assert d["mass"]["m_kg_per_m"] == 14364.0 and d["mass"]["Iy_kg_m2_per_m"] == 2.2241e6
    assert d["structure"]["EI_N_m2_per_m"] == 6.323e8 and d["engine"]["eta_c_ratio"] == 0.82
    assert {k: list(v) for k, v in d.items()} == {k: list(v) for k, v in toml_keys().items()}


def test_missing_keys_take_paper_values_and_ints_are_accepted():
    assert Vehicle.from_dict({}) == V
    v = Vehicle.from_dict({"geometry": {"z_cg_m": 0, "L_m": 30.48}, "mass": {"m_kg_per_m": 14364}})
    assert v == V and isinstance(v.geometry.z_cg, float)


def test_unknown_key_rejected():
    with pytest.raises(ConfigError, match=r"unknown key geometry\.'span_m'"):
        Vehicle.from_dict({"geometry": {"span_m": 1.0}})
    with pytest.raises(ConfigError, match=r"unknown table 'aero'"):
        Vehicle.from_dict({"aero": {}})
    # the Python name without its unit suffix is not a key either
    with pytest.raises(ConfigError, match=r"'L'"):
        Vehicle.from_dict({"geometry": {"L": 30.48}})


def test_unknown_key_in_file_names_file_and_key(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[mass]\nm_kg = 14364.0\n")
    with pytest.raises(ConfigError, match=r"bad\.toml.*unknown key mass\.'m_kg'"):
        Vehicle.from_toml(p)
    p.write_text("[mass\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        Vehicle.from_toml(p)


def test_negative_length_names_field_value_and_range():
    with pytest.raises(ConfigError) as exc:
        Geometry(L=-1.0)
    msg = str(exc.value)
    assert "geometry.L " in msg and "'L_m'" in msg and "-1 m" in msg and "(0, inf) m" in msg
    with pytest.raises(ConfigError, match=r"geometry\.h_i .*-0\.5 m.*\(0, inf\) m"):
        Vehicle.from_dict({"geometry": {"h_i_m": -0.5}})
    assert issubclass(ConfigError, ValueError)


@pytest.mark.parametrize(
    ("cls", "kwargs", "pattern"),
    [
        (Geometry, {"tau1u": 50 * DEG}, r"tau1u .*= 50 deg.*\(0, 45\) deg"),
        (Geometry, {"tau1l": 0.0}, r"tau1l .*= 0 deg.*\(0, 45\) deg"),
        (Geometry, {"tau2": -1 * DEG}, r"tau2 .*\(0, 45\) deg"),
        (Geometry, {"x_cg": 31.0}, r"x_cg .*= 31 m.*\(0, L\) = \(0, 30\.48\) m"),
        (Geometry, {"L_f": 25.0}, r"L_f .*= 25 m.*L_f \+ L_n < L"),
        (Geometry, {"L_a": 12.0}, r"L_a .*= 12 m.*\|L_f \+ L_n \+ L_a - L\| <= 0\.01 L"),
        (Geometry, {"z_cg": 2.0}, r"z_cg .*= 2 m.*inside the body"),
        (Geometry, {"x_cs": 14.0}, r"x_cs .*= 14 m.*\(0, L - x_cg\] = \(0, 13\.72\] m"),
        (Geometry, {"A_n": 0.5}, r"A_n .*= 0\.5 .*\[1, inf\)"),
        (Geometry, {"A_d": 1.5}, r"A_d .*\(0, 1\]"),
        (Geometry, {"L": math.nan}, r"geometry\.L .*nan"),
        (Geometry, {"L": math.inf}, r"geometry\.L .*inf m is invalid"),
        (Geometry, {"L": True}, r"geometry\.L .*must be a real number, got True"),
        (Geometry, {"L": "30"}, r"geometry\.L .*must be a real number, got '30' \(str\)"),
        (MassProperties, {"m": 0.0}, r"mass\.m .*= 0 kg/m.*\(0, inf\) kg/m"),
        (MassProperties, {"mhat_a": -5.0}, r"mass\.mhat_a .*\(0, inf\) kg/m\^2"),
        (Structure, {"zeta": 1.0}, r"structure\.zeta .*= 1 .*\[0, 1\)"),
        (Structure, {"zeta": -0.01}, r"structure\.zeta .*\[0, 1\)"),
        (Structure, {"EI": 0.0}, r"structure\.EI .*\(0, inf\) N m\^2/m"),
        (Engine, {"eta_c": 0.0}, r"engine\.eta_c .*= 0 .*\(0, 1\]"),
        (Engine, {"eta_c": 1.2}, r"engine\.eta_c .*= 1\.2 .*\(0, 1\]"),
        (Engine, {"f_st": 1.0}, r"engine\.f_st .*\(0, 1\)"),
    ],
)
def test_validation_messages(cls, kwargs, pattern):
    with pytest.raises(ConfigError, match=pattern):
        cls(**kwargs)


def test_non_numeric_toml_value_rejected():
    with pytest.raises(ConfigError, match=r"structure\.zeta_ratio must be a real number, got 'low'"):
        Vehicle.from_dict({"structure": {"zeta_ratio": "low"}})
    with pytest.raises(ConfigError, match=r"\[mass\] must be a table"):
        Vehicle.from_dict({"mass": 3.0})


def test_vehicle_parts_type_checked_and_frozen():
    with pytest.raises(ConfigError, match=r"Vehicle\.mass must be a MassProperties"):
        Vehicle(mass=Structure())  # type: ignore[arg-type]
    with pytest.raises(dataclasses.FrozenInstanceError):
        V.geometry.L = 1.0  # type: ignore[misc]
    assert hash(V) == hash(Vehicle())  # usable as a dict key
