"""US Standard Atmosphere 1976 against the published tables and against ambiance (independent code)."""

from decimal import Decimal

import ambiance
import numpy as np
import pytest

from ahv.atmosphere import Z_MAX_M, Z_MIN_M, speed_of_sound_kernel, us1976, us1976_kernel
from ahv.errors import EnvelopeError, NonFiniteInputError
from compare import assert_ulp

# U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), Table I, geometric altitude: T [K], p [Pa], rho [kg/m^3],
# as printed (5 significant figures). 0.5/1/10/77/86 km as also quoted from the report by poliastro's
# COESA76 tests; 26 km from model notes §12 (6 figures).
PUBLISHED = {
    0.0: ("288.15", "1.01325E5", "1.2250"),
    500.0: ("284.90", "9.5461E4", "1.1673"),
    1000.0: ("281.651", "8.9876E4", "1.1117"),
    # poliastro quotes 2.6499E4 Pa here, a truncation: the exact hydrostatic value 26499.9 prints as 2.6500E4.
    10_000.0: ("223.252", "2.6500E4", "4.1351E-1"),
    20_000.0: ("216.65", "5.5293E3", "8.8910E-2"),
    26_000.0: ("222.544", "2188.37", "0.034257"),
    77_000.0: ("204.493", "1.7286", "2.9448E-5"),
    86_000.0: ("186.87", "3.7338E-1", "6.958E-6"),
}


def _printed_rtol(text: str) -> float:
    """Relative resolution of a printed value: half a unit in its last digit, but never looser than 1e-5."""
    d = Decimal(text)
    half_ulp = Decimal(5) * Decimal(10) ** (d.as_tuple().exponent - 1)
    return max(1e-5, float(half_ulp / abs(d)))


@pytest.mark.parametrize("z", sorted(PUBLISHED))
def test_against_published_table(z):
    state = us1976(z)
    for got, text in zip((state.temperature, state.pressure, state.density), PUBLISHED[z], strict=True):
        assert got == pytest.approx(float(text), rel=_printed_rtol(text)), (z, text, got)


def test_against_ambiance_dense_grid():
    # ambiance implements ICAO 1993 (= US-1976 to 80 km) with M0 = 28.96442 and R = 287.05287; US-1976
    # defines M0 = 28.9644, R* = 8314.32. The 0.7 ppm constant difference bounds the p, rho deviation.
    z = np.linspace(-5000.0, 80_000.0, 341)
    ours, ref = us1976(z), ambiance.Atmosphere(z)
    np.testing.assert_allclose(ours.temperature, ref.temperature, rtol=1e-12)
    np.testing.assert_allclose(ours.pressure, ref.pressure, rtol=1e-5)
    np.testing.assert_allclose(ours.density, ref.density, rtol=1e-5)
    np.testing.assert_allclose(ours.speed_of_sound, ref.speed_of_sound, rtol=1e-6)
    np.testing.assert_allclose(ours.geopotential_altitude, ref.H, rtol=1e-12, atol=1e-9)


def test_layer_boundaries_are_continuous():
    # Pressure is continuous across the US-1976 layer bases (geopotential 11, 20, 32, 47, 51, 71 km).
    r0 = 6_356_766.0
    for h in (11e3, 20e3, 32e3, 47e3, 51e3, 71e3):
        z = r0 * h / (r0 - h)  # geometric altitude of that geopotential base
        below, above = us1976(z * (1 - 1e-12)), us1976(z * (1 + 1e-12))
        assert above.pressure == pytest.approx(below.pressure, rel=1e-9)
        assert above.temperature == pytest.approx(below.temperature, rel=1e-9)


def test_ideal_gas_and_sound_speed_consistency():
    z = np.linspace(0.0, 86_000.0, 50)
    s = us1976(z)
    r = 8314.32 / 28.9644
    # Below 80 km, T = T_M and p = rho R T; a = sqrt(1.4 R T_M) everywhere (US-1976 eqs. 42, 50).
    low = z <= 80_000.0
    np.testing.assert_allclose(s.pressure[low], s.density[low] * r * s.temperature[low], rtol=1e-13)
    np.testing.assert_allclose(s.speed_of_sound**2, 1.4 * s.pressure / s.density, rtol=1e-13)


def test_array_shape_and_kernel_path_agree():
    z = np.array([[0.0, 12_345.6], [26_000.0, 85_999.0]])
    s = us1976(z)
    assert s.pressure.shape == (2, 2)
    for idx in np.ndindex(z.shape):
        k = us1976_kernel(z[idx])
        assert k[-1] == 0
        # the array loop inlines the kernel: a separate compilation, so within ulps (tests/compare.py)
        assert_ulp((s.temperature[idx], s.pressure[idx], s.density[idx], s.speed_of_sound[idx]), k[:4])
    assert isinstance(us1976(1000.0).pressure, float)


@pytest.mark.parametrize(
    ("z", "match"),
    [
        (Z_MAX_M + 1.0, r"altitude_m=86001 is above the US-1976 model range \[-5000, 86000\] m"),
        (Z_MIN_M - 1.0, r"altitude_m=-5001 is below the US-1976 model range \[-5000, 86000\] m"),
    ],
)
def test_out_of_range_raises(z, match):
    with pytest.raises(EnvelopeError, match=match):
        us1976(z)
    with pytest.raises(ValueError):  # the named error is also a built-in ValueError
        us1976(z)


def test_non_finite_raises_naming_the_element():
    with pytest.raises(NonFiniteInputError, match=r"altitude_m=nan must be finite.*element 1 of 3"):
        us1976(np.array([0.0, np.nan, 1000.0]))
    with pytest.raises(NonFiniteInputError, match="altitude_m=inf"):
        us1976(float("inf"))


def test_speed_of_sound_kernel_is_the_us1976_value():
    """The table's Mach conversion (speed of sound only) must equal the full kernel's (the same operations;
    within ulps, as separately compiled kernels), and the speed of sound in the ambiance package (an
    independent US-1976 implementation)."""
    z = np.linspace(Z_MIN_M, Z_MAX_M, 1733)
    a = np.array([speed_of_sound_kernel(float(x)) for x in z])
    assert_ulp(a, np.array([us1976_kernel(float(x))[3] for x in z]))
    low = z <= 81_000.0  # ambiance's range ends at 81 km
    np.testing.assert_allclose(a[low], ambiance.Atmosphere(z[low]).speed_of_sound, rtol=1e-6)
    for bad in (Z_MIN_M - 1.0, Z_MAX_M + 1.0, float("nan"), float("inf")):
        assert np.isnan(speed_of_sound_kernel(bad))
