"""The repository stands on its own: no file of it refers to a path outside it (a user has only the clone)."""

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Spelled in pieces so that this file does not match itself.
FORBIDDEN = ("MODEL" + "_NOTES", "shared" + "/")
# Absolute paths of a developer's machine: home directories (Linux, macOS, Windows), root's home, temporary
# directories, this workplace's checkout root and drive letters. A path in a tracked file points at a machine
# a user does not have. Each pattern must be preceded by a non-path character (so "src/tmp/x" passes).
ABSOLUTE_PATHS = re.compile(
    r"(?<![\w./-])(?:/home/[\w.-]+|/Users/[\w.-]+|/root/|/tmp/|/var/tmp/|/private/var/|/var/folders/"
    r"|/work/[\w.-]+/|[A-Za-z]:[\\/](?:Users|Documents and Settings|Windows|Temp|tmp)\b"
    r"|[A-Za-z]:\\[\w.-]+\\)"
)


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


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, FileNotFoundError):
        return None  # binary (or deleted in the work tree)


def test_no_file_holds_an_absolute_path_of_a_machine():
    offenders = []
    for path in _files():
        text = _text(path)
        if text is None or path == Path(__file__).resolve():  # this file holds the examples below
            continue
        for i, row in enumerate(text.splitlines(), 1):
            m = ABSOLUTE_PATHS.search(row)
            if m:
                offenders.append(f"{path.relative_to(ROOT)}:{i}: {m.group(0)}")
    assert not offenders, "\n".join(offenders)


@pytest.mark.parametrize(
    ("text", "found"),
    [
        ("cache in /home/alice/.cache", True),
        ("see /Users/bob/ahv", True),
        ("/root/.cache/ahv", True),
        ("written to /tmp/ahv-out", True),
        ("C:\\Users\\carol\\ahv", True),
        ("D:\\projects\\ahv", True),
        ("/var/folders/xy/T/", True),
        ("/work/main/src", True),
        ("src/ahv/tmp/x and ./tmp/out", False),
        ("docs/controller.md and tests/test_x.py", False),
        ("1/s, m/s^2, rad/s", False),
        ("https://example.org/home/page", False),
    ],
)
def test_the_absolute_path_pattern(text, found):
    """The pattern itself: it must catch each kind of machine path and leave repository paths alone."""
    assert bool(ABSOLUTE_PATHS.search(text)) is found


def test_model_notes_have_every_cited_section():
    """Every "model notes §x.y" cited in code, tests and docs exists in docs/model-notes.md."""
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


def test_every_document_a_source_file_cites_exists():
    """A docstring or comment that sends the reader to ``docs/x.md`` (or ``x.md``) names a file of the
    repository (issue 22: five modules cited an "ARCHITECTURE.md" the repository did not have)."""
    cited: dict[str, str] = {}
    for path in _files():
        if path.suffix != ".py" or ROOT / "src" not in path.parents:
            continue
        for name in re.findall(r"[A-Za-z_./-]*[A-Za-z_-]+\.md\b", _text(path) or ""):
            cited.setdefault(name, str(path.relative_to(ROOT)))
    assert cited, "no citation found: the pattern is wrong"
    missing = [
        f"{where}: {name}"
        for name, where in sorted(cited.items())
        if not any((ROOT / p).exists() for p in (name, Path(name).name, Path("docs") / Path(name).name))
    ]
    assert not missing, "\n".join(missing)
