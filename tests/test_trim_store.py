"""The on-disk memo of nominal trims (ahv.analysis.trim_store): a later process reads back, bit for bit,
the trim an earlier one solved, without importing scipy.optimize; a bad file or another key is solved
again; AHV_TRIM_CACHE=0 turns it off."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import ahv.sim.engine as engine
from ahv.analysis import trim_store
from ahv.forces.model import ForceModel

# A fresh process: the direct force model (no table to build in the temporary cache), fig3's condition.
CHILD = """
import sys, json
from ahv.forces.model import ForceModel
from ahv.sim.engine import _plant_trim
op = _plant_trim("strong", ForceModel(), None, 8.0, 26000.0)
print(json.dumps({"x": [float.hex(v) for v in op.x], "u": [float.hex(v) for v in op.u],
                  "scipy_optimize": "scipy.optimize" in sys.modules}))
"""


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("AHV_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("AHV_TRIM_CACHE", raising=False)
    monkeypatch.setattr(engine, "_TRIMS", {})
    return tmp_path


def _child(env_extra=None) -> dict:
    env = dict(os.environ) | (env_extra or {})
    r = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_a_later_process_reads_the_trim_back_bit_for_bit(cache):
    first = _child()
    assert first["scipy_optimize"]  # solved here (least_squares)
    files = list((cache / "trims").rglob("*.json"))
    assert len(files) == 1 and files[0].parent.name == trim_store.code_key()
    second = _child()
    assert not second["scipy_optimize"]  # read back: the solver is not even imported
    assert second["x"] == first["x"] and second["u"] == first["u"]
    off = _child({"AHV_TRIM_CACHE": "0"})
    assert off["scipy_optimize"] and off["x"] == first["x"]


def test_solved_again_when_the_file_is_bad_or_the_key_differs(cache, monkeypatch):
    solved = []
    real = engine.trim
    monkeypatch.setattr(engine, "trim", lambda *a, **k: solved.append(a[1:3]) or real(*a, **k))
    fm = ForceModel()
    op = engine._plant_trim("rigid", fm, None, 8.0, 26000.0)
    (path,) = (cache / "trims").rglob("*.json")
    engine._TRIMS.clear()
    again = engine._plant_trim("rigid", fm, None, 8.0, 26000.0)
    assert len(solved) == 1  # from the file
    np.testing.assert_array_equal(again.x, op.x)
    np.testing.assert_array_equal(again.u, op.u)
    assert again.residual == op.residual and again.info["nfev"] == op.info["nfev"]

    path.write_text("{ not json")  # a torn or foreign file: ignored, solved, rewritten
    engine._TRIMS.clear()
    np.testing.assert_array_equal(engine._plant_trim("rigid", fm, None, 8.0, 26000.0).x, op.x)
    assert len(solved) == 2 and json.loads(path.read_text())["op"]["x"] == op.x.tolist()

    payload = json.loads(path.read_text())
    payload["key"]["key"]["mach"] = 8.5  # a file whose content names another key: not used
    path.write_text(json.dumps(payload))
    engine._TRIMS.clear()
    engine._plant_trim("rigid", fm, None, 8.0, 26000.0)
    assert len(solved) == 3

    engine._plant_trim("rigid", fm, None, 8.2, 26000.0)  # another condition: another file
    assert len(solved) == 4 and len(list((cache / "trims").rglob("*.json"))) == 2


def test_off_writes_nothing(cache, monkeypatch):
    monkeypatch.setenv("AHV_TRIM_CACHE", "off")
    engine._plant_trim("rigid", ForceModel(), None, 8.0, 26000.0)
    assert not (cache / "trims").exists()
