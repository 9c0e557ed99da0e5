#!/usr/bin/env python3
"""One-command front door for ahv (stdlib only, so it runs on a fresh machine with Python >= 3.11).

    python dev.py run    # create .venv, install ahv, run the main job
    python dev.py test   # create .venv, install ahv[test], run ruff (lint + format) and all the tests

Both are idempotent: the virtual environment in ``.venv`` is created once and reused; pip skips what is
already installed. Extra arguments after ``run`` go to the ``ahv`` command; after ``test``, to pytest.
"""

from __future__ import annotations

import hashlib
import os
import shutil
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


def numba_cache_env() -> dict[str, str]:
    """Environment with a numba cache keyed by the source tree's content.

    numba's ``cache=True`` notices edits to the file that defines a function, not to the kernels it calls
    from other modules; a cache per source hash can never serve stale machine code.
    """
    digest = hashlib.sha256()
    for path in sorted((ROOT / "src").rglob("*.py")):
        digest.update(path.read_bytes())
    base = ROOT / ".numba_cache"
    current = base / digest.hexdigest()[:16]
    if base.exists():
        for old in base.iterdir():
            if old != current:
                shutil.rmtree(old, ignore_errors=True)
    return {**os.environ, "NUMBA_CACHE_DIR": str(current)}


def sh(*cmd: str | Path) -> None:
    print("+", " ".join(str(c) for c in cmd), flush=True)
    rc = subprocess.call([str(c) for c in cmd], cwd=ROOT, env=numba_cache_env())
    if rc != 0:
        sys.exit(rc)


def ensure_env(extra: str) -> None:
    if sys.version_info < (3, 11):  # noqa: UP036 - this script must run on old Pythons to say so
        sys.exit(f"ahv needs Python >= 3.11, this is {sys.version.split()[0]}")
    if not PY.exists():
        print(f"creating virtual environment in {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    spec = f".[{extra}]" if extra else "."
    sh(PY, "-m", "pip", "install", "--disable-pip-version-check", "-q", "-e", spec)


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
