"""The repository stands on its own: no file of it refers to a path outside it (a user has only the clone)."""

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Spelled in pieces so that this file does not match itself.
FORBIDDEN = ("MODEL" + "_NOTES", "shared" + "/")


def _files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / line for line in out.splitlines() if line]


def test_no_file_points_outside_the_repository():
    offenders = []
    for path in _files():
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError):
            continue  # binary (or deleted in the work tree)
        for needle in FORBIDDEN:
            if needle in text:
                line = next(i for i, row in enumerate(text.splitlines(), 1) if needle in row)
                offenders.append(f"{path.relative_to(ROOT)}:{line}: {needle}")
    assert not offenders, "\n".join(offenders)


def test_model_notes_have_every_cited_section():
    """Every "model notes §x.y" cited in code, tests and docs exists in docs/model-notes.md."""
    import re

    notes = (ROOT / "docs" / "model-notes.md").read_text(encoding="utf-8")
    headings = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)[. ]", notes, flags=re.M))
    questions = set(re.findall(r"^- \*\*(13\.\d+)[ .]", notes, flags=re.M))
    cited = set()
    for path in _files():
        if path.suffix not in (".py", ".md", ".toml"):
            continue
        text = path.read_text(encoding="utf-8")
        cited |= set(re.findall(r"model[ -]notes(?:\.md)?\]?(?:\([^)]*\))? §(\d+(?:\.\d+)?)", text))
    missing = sorted(c for c in cited if c not in headings | questions)
    assert cited, "no citation found: the pattern is wrong"
    assert not missing, f"cited but not in docs/model-notes.md: {missing}"
