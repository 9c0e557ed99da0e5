"""Bad input at the command line: one line on stderr naming what was wrong, exit code 2, no traceback.

Each case was a traceback or a misleading message before (a binary vehicle file raised UnicodeDecodeError; an
unwritable --out gave scipy's "Reader needs file name or open file-like object" or a raw "[Errno 2]").
"""

import subprocess
import sys

import pytest

# /proc accepts no new entries, even for root; a path under a regular file cannot be a directory either.
UNWRITABLE_DIR = "/proc/ahv-no-such-dir"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=300)


def assert_one_line_error(r: subprocess.CompletedProcess, *needles: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("ahv: error: ")
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_binary_vehicle_file(tmp_path):
    binary = tmp_path / "vehicle.toml"
    binary.write_bytes(bytes(range(256)))
    r = run(
        "forces", "--mach", "8", "--altitude-m", "26000", "--alpha-deg", "3", "--delta-e-deg", "10",
        "--phi", "0.3", "--vehicle", str(binary),
    )  # fmt: skip
    assert_one_line_error(r, str(binary), "not a TOML text file", "not UTF-8")


def test_linearize_out_in_a_directory_that_cannot_exist(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    out = blocker / "sub" / "weak.mat"
    r = run("linearize", "--mach", "8", "--altitude-m", "26000", "--out", str(out))
    assert_one_line_error(r, f"cannot use {blocker / 'sub'}", "weak.mat", "writable directory")
    assert "Reader needs" not in r.stderr


def test_linearize_creates_a_missing_directory(tmp_path):
    out = tmp_path / "new" / "dir" / "rigid.npz"
    r = run("linearize", "--mach", "8", "--altitude-m", "26000", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.is_file()


@pytest.mark.parametrize(
    "args",
    [
        ("simulate", "fig3", "--out", UNWRITABLE_DIR),
        ("campaign", "fig4-corners", "--serial", "--out", UNWRITABLE_DIR),
        ("table", "build", "--grid", "coarse", "--out", f"{UNWRITABLE_DIR}/t.nc"),
    ],
)
def test_unwritable_output_directory_fails_before_the_work(args):
    r = run(*args)
    assert_one_line_error(r, f"cannot use {UNWRITABLE_DIR}", "writable directory")
    assert "Errno" not in r.stderr
