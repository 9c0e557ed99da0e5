"""The one formatting rule shared by ``report.html`` and its tests: how a value of ``summary.json`` is shown.

Every value the report displays is a leaf of the summary dict; the HTML writer renders leaf ``key`` of
container ``parent`` as :func:`cell_text(parent, key) <cell_text>` and tags the cell with
``data-path="<path>"`` (:func:`path_text`). A test can therefore walk ``summary.json``, recompute
:func:`cell_text` for every number and compare it with the cell text in ``report.html``.

Rules (first match wins):

1. ``None`` -> ``"n/a"`` (JSON has no NaN: undefined metrics are stored as ``null``); a bool ->
   ``yes``/``no``; a string -> itself.
2. The container is a *row* with a ``formats`` mapping holding ``key`` -> that template, applied with
   :meth:`str.format` (e.g. ``"{:.3f}"``, ``"{:+.1f} %"``, ``"±{:g}"``).
3. An int -> ``str(value)``.
4. A float under a key ending in ``seconds`` or ``_s`` -> ``"{:.2f}"``.
5. Any other float -> ``"{:.10g}"`` (configuration values shown in full).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

__all__ = ["MARK_CLASSES", "cell_text", "format_value", "iter_leaves", "path_text"]

MARK_CLASSES = {"pass": "pass", "miss": "miss", "info": "info", "not run": "notrun"}
"""Mark -> CSS class; any other mark (e.g. ``"not judged: duplicated row"``) is shown as ``notjudged``."""


def format_value(value: Any, template: str | None = None) -> str:
    """Text of one value.

    Parameters
    ----------
    value : Any
        ``None``, bool, int, float or str.
    template : str, optional
        A :meth:`str.format` template with one field, e.g. ``"{:.3f}"``; default by type (module docstring).

    Returns
    -------
    str

    Examples
    --------
    >>> format_value(2.13424, "{:.3f}"), format_value(-1.5612, "{:+.3f}"), format_value(None)
    ('2.134', '-1.561', 'n/a')
    >>> format_value(10, "±{:g} %"), format_value(0.000576), format_value(3)
    ('±10 %', '0.000576', '3')
    """
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    if isinstance(value, float) and not math.isfinite(value):
        return "n/a"
    if template is not None:
        return template.format(value)
    if isinstance(value, int):
        return str(value)
    return f"{value:.10g}"


def cell_text(parent: Mapping[str, Any] | Sequence[Any], key: str | int) -> str:
    """Text of ``parent[key]`` as the report shows it (the rules of the module docstring).

    Parameters
    ----------
    parent : dict or list
        The container holding the value (a row dict may carry a ``formats`` mapping).
    key : str or int
        The key (or index) of the value in ``parent``.

    Returns
    -------
    str

    Examples
    --------
    >>> row = {"ours": 2.13424, "formats": {"ours": "{:.3f}"}}
    >>> cell_text(row, "ours"), cell_text({"seconds": 1.234}, "seconds")
    ('2.134', '1.23')
    """
    value = parent[key]  # type: ignore[index]
    template = None
    if isinstance(parent, Mapping):
        formats = parent.get("formats")
        if isinstance(formats, Mapping) and key in formats:
            template = formats[key]
        elif isinstance(value, float) and isinstance(key, str) and (key.endswith(("seconds", "_s"))):
            template = "{:.2f}"
    return format_value(value, template)


def path_text(path: Sequence[str | int]) -> str:
    """The ``data-path`` attribute of a summary leaf: its keys joined by ``/``.

    Examples
    --------
    >>> path_text(("table1", "rows", 0, "ours"))
    'table1/rows/0/ours'
    """
    return "/".join(str(p) for p in path)


def iter_leaves(node: Any, path: tuple = ()) -> Iterator[tuple[tuple, Any, str | int]]:
    """Every leaf of a JSON-like tree as ``(path, parent, key)``, skipping ``formats`` mappings.

    Parameters
    ----------
    node : dict, list or leaf
        The tree (e.g. the loaded ``summary.json``).
    path : tuple
        Path of ``node`` (for recursion).

    Yields
    ------
    tuple
        ``(path, parent, key)`` with ``parent[key]`` the leaf value.
    """
    items: Iterator[tuple[Any, Any]]
    if isinstance(node, Mapping):
        items = ((k, v) for k, v in node.items() if k != "formats")
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return
    for key, value in items:
        if isinstance(value, (Mapping, list)):
            yield from iter_leaves(value, (*path, key))
        else:
            yield (*path, key), node, key
