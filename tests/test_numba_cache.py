"""One numba cache per source tree (ahv._numba_cache): the ``ahv`` command, ``python -m ahv`` and the tests
share it, it is keyed so that edited sources are never served stale machine code, and ``NUMBA_CACHE_DIR``
still wins."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ahv import __version__, _numba_cache

ROOT = Path(__file__).resolve().parents[1]


def _env_without_numba_cache() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}


def test_the_cache_directory_is_keyed_by_version_sources_and_numba():
    from importlib.metadata import version

    path = _numba_cache.cache_dir()
    key = path.name
    assert path.parent.name == "numba"
    assert key == f"{__version__}-{_numba_cache.source_hash()}-numba{version('numba')}"
    assert len(_numba_cache.source_hash()) == 16


def test_the_source_hash_follows_the_sources(tmp_path, monkeypatch):
    """A copy of the package with one file edited hashes differently (the key of a new cache directory)."""
    import shutil

    package = Path(_numba_cache.__file__).resolve().parent
    copy = tmp_path / "ahv"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    monkeypatch.setattr(_numba_cache, "__file__", str(copy / "_numba_cache.py"))
    same = _numba_cache.source_hash()
    (copy / "units.py").write_text((copy / "units.py").read_text() + "\n# edited\n")
    assert _numba_cache.source_hash() != same
    monkeypatch.undo()
    assert same == _numba_cache.source_hash()


def test_numba_cache_dir_wins_and_is_inherited(tmp_path):
    env = _env_without_numba_cache() | {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    code = "import os, ahv; import numba.core.config as c; print(os.environ['NUMBA_CACHE_DIR'], c.CACHE_DIR)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(tmp_path / "mine")] * 2
    # unset: ahv's own directory, for numba (imported before or after ahv) and for the processes it starts
    code = "import numba.core.config as c, os, ahv; print(os.environ['NUMBA_CACHE_DIR'], c.CACHE_DIR)"
    out = subprocess.run([sys.executable, "-c", code], env=_env_without_numba_cache(), capture_output=True,
                         text=True, check=True)  # fmt: skip
    assert out.stdout.split() == [str(_numba_cache.cache_dir())] * 2


@pytest.mark.slow
def test_the_ahv_command_compiles_nothing_after_python_m_ahv(tmp_path):
    """What ``python dev.py run`` compiles (through the venv's Python), the ``ahv`` command finds: a second
    run through the console script adds no file to the cache directory."""
    script = Path(sys.executable).parent / ("ahv.exe" if os.name == "nt" else "ahv")
    if not script.exists():
        pytest.skip("the ahv console script is not installed beside this Python")
    scenario = tmp_path / "short.toml"
    from ahv.sim.scenario import load_scenario

    scenario.write_text(load_scenario("fig3").model_copy(update={"duration_s": 0.5}).to_toml())
    env = _env_without_numba_cache()
    args = ["simulate", str(scenario), "--no-plot", "--out"]
    first = subprocess.run([sys.executable, "-m", "ahv", *args, str(tmp_path / "a")], env=env, cwd=ROOT,
                           capture_output=True, text=True, timeout=900)  # fmt: skip
    assert first.returncode == 0, first.stderr
    cache = _numba_cache.cache_dir()
    before = sorted(p.relative_to(cache) for p in cache.rglob("*") if p.is_file())
    second = subprocess.run([str(script), *args, str(tmp_path / "b")], env=env, cwd=tmp_path,
                            capture_output=True, text=True, timeout=900)  # fmt: skip
    assert second.returncode == 0, second.stderr
    after = sorted(p.relative_to(cache) for p in cache.rglob("*") if p.is_file())
    assert before and after == before
    assert "compiling" not in second.stderr
