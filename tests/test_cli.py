"""The ``ahv`` command line, run as a real subprocess (exit codes, stdout/stderr separation)."""

import json
import os
import subprocess
import sys

import pytest

import ahv
from ahv.atmosphere import us1976


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=120)


def test_version():
    r = run("--version")
    assert r.returncode == 0
    assert r.stdout.strip() == f"ahv {ahv.__version__}"


def test_atmosphere_json_has_unit_named_keys_and_values():
    r = run("atmosphere", "--altitude-m", "26000", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)  # stdout is exactly one JSON object
    s = us1976(26000.0)
    assert data["temperature_K"] == s.temperature
    assert data["pressure_Pa"] == s.pressure
    assert data["density_kg_m3"] == s.density
    assert data["speed_of_sound_m_s"] == s.speed_of_sound
    assert data["geopotential_altitude_m"] == s.geopotential_altitude
    # model notes §12 free stream at 26 km geometric: T = 222.544 K, p = 2188.37 Pa.
    assert data["temperature_K"] == pytest.approx(222.544, abs=5e-4)
    assert data["pressure_Pa"] == pytest.approx(2188.37, abs=1e-2)


def test_atmosphere_free_stream_at_mach_8():
    r = run("atmosphere", "--altitude-m", "26000", "--mach", "8", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    # model notes §12: V(M8) = 2392.45 m/s, q = 98 039 Pa, T_t = 3071.1 K (perfect gas, gamma = 1.4).
    assert data["velocity_m_s"] == pytest.approx(2392.45, rel=1e-5)
    assert data["dynamic_pressure_Pa"] == pytest.approx(98_039, rel=1e-4)
    assert data["total_temperature_K"] == pytest.approx(3071.1, rel=1e-4)


def test_atmosphere_human_output():
    r = run("atmosphere", "--altitude-m", "26000")
    assert r.returncode == 0
    assert "temperature_K" in r.stdout and "222.544" in r.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--altitude-m", "90000"), "altitude_m=90000 is above the US-1976 model range [-5000, 86000] m"),
        (("--altitude-m", "nan", "--json"), "altitude_m=nan must be finite"),
        (("--altitude-m", "26000", "--mach", "-1"), "mach=-1"),
    ],
)
def test_atmosphere_errors_are_one_line_without_traceback(args, needle):
    r = run("atmosphere", *args)
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("ahv: error: ")
    assert needle in lines[0]
    assert "Traceback" not in r.stderr


def test_help_shows_units_in_brackets():
    # rich markup would read "[m]" as a style tag and drop it ("Geometric altitude .")
    r = run("trim", "--help")
    assert r.returncode == 0
    assert "Geometric altitude [m]." in r.stdout


def test_the_builtin_lists_name_every_builtin_and_a_closed_pipe_is_quiet():
    """`ahv scenarios`, `ahv campaign --list`, `ahv tune --list`: a heading, then one aligned line per
    built-in (the names of list_scenarios / list_campaigns / list_specs); a reader that leaves early
    (`| head -1`) gets no error message, and the exit code is Python's for a broken pipe (1)."""
    from ahv.campaign.config import list_campaigns
    from ahv.sim.scenario import list_scenarios
    from ahv.tune.spec import list_specs

    for args, found in ((("scenarios",), list_scenarios()), (("campaign", "--list"), list_campaigns()),
                        (("tune", "--list"), list_specs())):  # fmt: skip
        r = run(*args)
        assert r.returncode == 0, r.stderr
        heading, *lines = r.stdout.splitlines()
        assert heading.startswith("Built-in ")
        assert [line.split()[0] for line in lines] == list(found)
        assert len({line.index(found[name][:20]) for line, name in zip(lines, found, strict=True)}) == 1
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader has left before the first line: every write meets a closed pipe
    try:
        r = subprocess.run([sys.executable, "-m", "ahv", "scenarios"], stdout=write_end,
                           stderr=subprocess.PIPE, text=True, timeout=120)  # fmt: skip
    finally:
        os.close(write_end)
    assert r.returncode == 1 and r.stderr == "", r.stderr
