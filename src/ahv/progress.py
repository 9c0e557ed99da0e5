"""One progress bar for loops of independent pieces of work (the force table's slabs, evaluation episodes).

A rich bar on stderr (stdout stays for results and ``--json``), or nothing; the work runs the same either way.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["run_each"]


def run_each(n: int, work: Callable[[int], object], label: str, unit: str = "", show: bool = True) -> None:
    """Call ``work(0)``, ..., ``work(n - 1)`` in order, with a progress bar on stderr when ``show``.

    Parameters
    ----------
    n : int
        Number of pieces.
    work : callable
        Does piece ``k``.
    label : str
        Text before the bar (e.g. ``"force table"``).
    unit : str
        Text after the count (e.g. ``"slabs"``).
    show : bool
        Draw the bar (rich; imported only then).
    """
    if not show:
        for k in range(n):
            work(k)
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    columns = [TextColumn(label), BarColumn(), MofNCompleteColumn()]
    columns += [TextColumn(unit)] if unit else []
    with Progress(*columns, TimeRemainingColumn(), console=Console(stderr=True), transient=False) as bar:
        task = bar.add_task(label, total=n)
        for k in range(n):
            work(k)
            bar.advance(task)
