"""Provenance facts recorded in every output file: the package version and the git revision."""

from __future__ import annotations

import subprocess
from functools import lru_cache
from pathlib import Path


def _git(*args: str) -> str | None:
    """stdout of ``git ARGS`` in the source tree ``ahv`` runs from; None when git fails (not a checkout)."""
    try:
        out = subprocess.run(
            ["git", *args], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


@lru_cache(maxsize=1)
def git_revision() -> str:
    """``git rev-parse HEAD`` of the source tree ``ahv`` runs from, or ``"unknown"`` (not a checkout)."""
    out = (_git("rev-parse", "HEAD") or "").strip()
    return out or "unknown"


def git_dirty() -> bool | None:
    """Whether the source tree has uncommitted changes to tracked files; None when not a checkout."""
    out = _git("status", "--porcelain", "--untracked-files=no")
    return None if out is None else bool(out.strip())
