"""Reading a named built-in or a user's TOML file (scenarios, campaigns) with one-line errors."""

from __future__ import annotations

import os
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

from ahv.errors import ConfigError


def read_builtin_or_file(
    kind: str, name_or_path: str | os.PathLike[str], builtins: Mapping[str, Path]
) -> tuple[str, str, Path | None]:
    """Text of a built-in (by name) or of a TOML file (by path).

    Parameters
    ----------
    kind : str
        What is read, for messages (``"scenario"``, ``"campaign"``).
    name_or_path : str or path-like
        A built-in name, or a path; a string that names no built-in is read as a path.
    builtins : mapping of name to path
        The packaged files.

    Returns
    -------
    text, source, path
        The file's text, a label for messages (``"fig3 (built-in)"`` or the file name) and the user file's
        path (``None`` for a built-in).

    Raises
    ------
    ConfigError
        Neither a built-in nor a file, or an unreadable file (one line, naming it).
    """
    key = os.fspath(name_or_path)
    if not isinstance(name_or_path, os.PathLike) and key in builtins:
        return builtins[key].read_text(encoding="utf-8"), f"{key} (built-in)", None
    path = Path(key)
    if not path.is_file():
        if path.suffix != ".toml" and os.sep not in key and "/" not in key:
            names = ", ".join(sorted(builtins)) or "none"
            raise ConfigError(f"{kind} {key!r} is neither a built-in ({names}) nor a file")
        raise ConfigError(f"{kind} {key}: no such file")
    try:
        return path.read_text(encoding="utf-8"), path.name, path
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{kind} {path}: cannot read: {exc}") from None


def builtin_files(*parts: str) -> dict[str, Path]:
    """The packaged ``*.toml`` files under ``ahv/<parts...>``, by name without the suffix (empty if none)."""
    root = resources.files("ahv").joinpath(*parts)
    try:
        entries = list(root.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return {}
    return {p.name[: -len(".toml")]: p for p in entries if p.name.endswith(".toml")}
