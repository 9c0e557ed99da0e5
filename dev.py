#!/usr/bin/env python3
"""One-command front door for ahv (stdlib only, so it runs on a fresh machine with Python >= 3.11).

    python dev.py run    # create .venv, install ahv, run the main job
    python dev.py test   # create .venv, install ahv[test], run ruff (lint + format) and all the tests

Both are idempotent: the virtual environment in ``.venv`` is created once and reused; the installer skips
what is already installed. The installer is uv (installed into ``.venv`` from the package index first: on
the 2-core reference machine it installs ahv's dependencies in ~3 s against ~46 s for pip, most of a new
user's wait), and pip if uv cannot be installed or fails; ``AHV_INSTALLER=pip`` chooses pip (uv reads
``UV_*`` settings, not pip's configuration: use pip where a private index is set in pip.conf). Extra
arguments after ``run`` go to the ``ahv`` command; after ``test``, to pytest. The compiled kernels go to
ahv's own numba cache (``ahv._numba_cache``: keyed by ahv's version, its source hash and numba's version),
which the ``ahv`` command in ``.venv`` shares.
"""

from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")

# The main job: regenerate the paper's tables and figures into ./reproduction (report.html, ...).
MAIN_JOB = ["reproduce"]


def sh(*cmd: str | Path) -> None:
    print("+", " ".join(str(c) for c in cmd), flush=True)
    rc = subprocess.call([str(c) for c in cmd], cwd=ROOT)
    if rc != 0:
        sys.exit(rc)


def ensure_env(extra: str) -> None:
    if sys.version_info < (3, 11):  # noqa: UP036 - this script must run on old Pythons to say so
        sys.exit(f"ahv needs Python >= 3.11, this is {sys.version.split()[0]}")
    if not PY.exists():
        print(f"creating virtual environment in {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    spec = f".[{extra}]" if extra else "."
    if os.environ.get("AHV_INSTALLER", "uv") != "pip" and _uv_install(spec):
        return
    sh(PY, "-m", "pip", "install", "--disable-pip-version-check", "-q", "-e", spec)


def _uv_install(spec: str) -> bool:
    """Install ``spec`` (editable) with uv in ``.venv``; False if uv is not installable or fails (module
    docstring: pip then does the job)."""
    uv = BIN / ("uv.exe" if os.name == "nt" else "uv")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    if not uv.exists():
        cmd = [str(PY), "-m", "pip", "install", "--disable-pip-version-check", "-q", "uv"]
        if subprocess.call(cmd, cwd=ROOT, **quiet) != 0 or not uv.exists():
            print("uv is not installable here: installing with pip", flush=True)
            return False
    cmd = [str(uv), "pip", "install", "-q", "--python", str(PY), "-e", spec]
    print("+", " ".join(cmd), flush=True)
    if subprocess.call(cmd, cwd=ROOT) != 0:
        print("uv failed: installing with pip", flush=True)
        return False
    return True


def main(argv: list[str]) -> None:
    if not argv or argv[0] not in {"run", "test"}:
        sys.exit(__doc__)
    task, rest = argv[0], argv[1:]
    if task == "run":
        ensure_env("")
        sh(BIN / "ahv", *(rest or MAIN_JOB))
    else:
        ensure_env("test")
        sh(PY, "-m", "ruff", "check", "src", "tests", "benchmarks", "dev.py")
        sh(PY, "-m", "ruff", "format", "--check", "src", "tests", "benchmarks", "dev.py")
        sh(PY, "-m", "pytest", *rest)


if __name__ == "__main__":
    main(sys.argv[1:])
