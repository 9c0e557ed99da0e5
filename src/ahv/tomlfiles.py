"""Reading a named built-in or a user's TOML file (scenarios, campaigns), the strict pydantic base model of
their tables, and one-line validation errors."""

from __future__ import annotations

import os
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict

from ahv.errors import ConfigError


def parse_toml(text: str, kind: str, source: str) -> dict[str, Any]:
    """``tomllib.loads(text)``; a syntax error is one line: ``"<kind> <source>: invalid TOML: ..."``."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{kind} {source}: invalid TOML: {' '.join(str(exc).split())}") from None


def checked(document: Any, kind: str, source: str) -> Any:
    """``document.check()`` (the cross-field checks after validation), its error prefixed with the file."""
    try:
        document.check()
    except ConfigError as exc:
        raise ConfigError(f"{kind} {source}: {exc}") from None
    return document


class StrictModel(BaseModel):
    """Base of every validated TOML table: unknown keys rejected, immutable, no NaN or infinity."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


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


UNION_FIELDS = ("controller",)
"""Fields whose value is a tagged union (the tag follows them in an error location, as after a list index)."""


def _loc_text(loc: tuple, tags: tuple[str, ...]) -> str:
    """``field.path[i].name`` from a pydantic error location, without union-tag and union-member labels."""
    parts: list[str] = []
    tag_next = False  # a tagged union's tag may follow (after a list index or a union field)
    for item in loc:
        if isinstance(item, int):
            parts.append(f"[{item}]")
            tag_next = True
            continue
        if tag_next and item in tags:  # discriminated-union tag, not a field
            tag_next = False
            continue
        if item.startswith("function-") or item in ("float", "bool"):  # union member labels
            continue
        tag_next = item in UNION_FIELDS
        parts.append(f".{item}" if parts else str(item))
    return "".join(parts)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def format_validation_error(exc: Any, source: str = "", tags: tuple[str, ...] = ()) -> str:
    """One line per pydantic error, ``field.path: problem[, got value]``, joined by ``"; "`` (no repeats).

    Parameters
    ----------
    exc : pydantic.ValidationError
        The error.
    source : str
        Prefix, e.g. ``"scenario fig3.toml"``.
    tags : tuple of str
        Discriminator values of the file's tagged unions (not shown in the path).

    Returns
    -------
    str
        e.g. ``"scenario fig3.toml: duration_s: Input should be greater than 0"``.
    """
    items = []
    for err in exc.errors(include_url=False):
        path = _loc_text(tuple(err.get("loc", ())), tags)
        msg = str(err.get("msg", "")).removeprefix("Value error, ")
        if err.get("type") in ("ahv_gain_key", "ahv_gain_range"):  # the message starts with the gain name
            items.append(f"{path}.{msg}" if path else msg)
        elif not path:
            items.append(msg)
        elif err.get("type") == "missing" or isinstance(err.get("input", {}), (dict, list, tuple)):
            items.append(f"{path}: {msg}")
        else:
            items.append(f"{path}: {msg}, got {_short(err['input'])}")
    text = "; ".join(dict.fromkeys(items))
    return f"{source}: {text}" if source else text
