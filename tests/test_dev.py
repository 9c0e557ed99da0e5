"""dev.py, the README's front door: the installer it picks (uv, with pip as the fallback)."""

from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def dev(monkeypatch, tmp_path):
    """dev.py as a module, its virtual environment moved to an empty directory (nothing is installed: the
    commands it would run are recorded by ``calls``)."""
    spec = importlib.util.spec_from_file_location("dev", ROOT / "dev.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python").touch()
    monkeypatch.setattr(module, "BIN", bin_dir)
    monkeypatch.setattr(module, "PY", bin_dir / "python")
    module.calls = []
    return module


def _record(dev, monkeypatch, results):
    """``subprocess.call`` records each command; ``results(cmd)`` gives its exit code (and may create uv)."""

    def call(cmd, **kwargs):
        cmd = [str(c) for c in cmd]
        dev.calls.append(cmd)
        return results(cmd)

    monkeypatch.setattr(subprocess, "call", call)


def test_uv_installs_when_it_can(dev, monkeypatch):
    def results(cmd):
        if cmd[-1] == "uv":  # pip install uv: put the executable where pip would
            (dev.BIN / "uv").touch()
        return 0

    _record(dev, monkeypatch, results)
    dev.ensure_env("test")
    assert [c[1:3] for c in dev.calls] == [["-m", "pip"], ["pip", "install"]]
    assert dev.calls[-1][0].endswith("/uv") and dev.calls[-1][-2:] == ["-e", ".[test]"]


@pytest.mark.parametrize("failing", ["uv not installable", "uv fails"])
def test_pip_installs_when_uv_cannot(dev, monkeypatch, failing):
    def results(cmd):
        if cmd[-1] == "uv":
            if failing == "uv fails":
                (dev.BIN / "uv").touch()
                return 0
            return 1
        return 1 if cmd[0].endswith("/uv") else 0

    _record(dev, monkeypatch, results)
    dev.ensure_env("")
    assert dev.calls[-1][1:4] == ["-m", "pip", "install"] and dev.calls[-1][-2:] == ["-e", "."]


def test_ahv_installer_pip_skips_uv(dev, monkeypatch):
    monkeypatch.setenv("AHV_INSTALLER", "pip")
    _record(dev, monkeypatch, lambda cmd: 0)
    dev.ensure_env("")
    assert len(dev.calls) == 1 and dev.calls[0][1:4] == ["-m", "pip", "install"]
