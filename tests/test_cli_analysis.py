"""`ahv modes` and `ahv linearize` as subprocesses."""

import json
import subprocess
import sys

import numpy as np
import scipy.io


def run(*args):
    return subprocess.run([sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=300)


def test_modes_json_lists_labelled_modes():
    r = run("modes", "--mach", "8", "--altitude-m", "26000", "--model", "weak", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    labels = [m["label"] for m in data["modes"]]
    assert labels.count("short period") == 2 and labels.count("flex") == 2
    for m in data["modes"]:
        assert set(m) >= {"real", "imag", "label", "wn_rad_s", "zeta"}
    flex = sorted(m["wn_rad_s"] for m in data["modes"] if m["label"] == "flex")
    # in-vacuo cantilever frequencies 16.03 and 19.57 rad/s (model notes §4.2), moved < 10 % by the air
    assert abs(flex[0] / 16.03 - 1) < 0.1 and abs(flex[1] / 19.57 - 1) < 0.1


def test_linearize_writes_a_mat_file_with_names(tmp_path):
    out = tmp_path / "rigid.mat"
    r = run("linearize", "--mach", "8", "--altitude-m", "26000", "--model", "rigid", "--out", str(out))
    assert r.returncode == 0, r.stderr
    mat = scipy.io.loadmat(out)
    assert mat["A"].shape == (5, 5) and mat["B"].shape == (5, 2)
    names = [str(n[0]) if hasattr(n, "__len__") else str(n) for n in mat["state_names"].ravel()]
    assert names == ["V", "alpha", "q", "h", "theta"]


def test_linearize_records_the_calibration_in_mat_and_npz(tmp_path):
    from ahv.analysis.linearize import LinearModel
    from ahv.calibration import load_calibration

    factors = load_calibration("chen2020-matched").changed()
    for extra, name, want in ((("--calibration", "chen2020-matched"), "chen2020-matched", factors),
                              ((), "none", {})):  # fmt: skip
        mat, npz = tmp_path / f"{name}.mat", tmp_path / f"{name}.npz"
        for out in (mat, npz):
            r = run("linearize", "--mach", "8", "--altitude-m", "26000", "--out", str(out), *extra)
            assert r.returncode == 0, r.stderr
            assert (f"calibration {name}" in r.stdout) == (name != "none")
            back = LinearModel.load(out)
            assert (back.calibration, back.calibration_factors) == (name, want)
        raw = scipy.io.loadmat(mat)
        assert str(raw["calibration"][0]) == name
        assert json.loads(str(raw["calibration_factors_json"][0])) == want
        with np.load(npz, allow_pickle=False) as f:
            assert str(f["calibration"]) == name
            assert json.loads(str(f["calibration_factors_json"])) == want


def test_bad_model_exits_non_zero_with_one_line():
    r = run("modes", "--mach", "8", "--altitude-m", "26000", "--model", "elastic")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "'rigid', 'weak' or 'strong'" in r.stderr
