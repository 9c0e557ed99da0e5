"""Work of ``ahv reproduce`` that runs in a child process while the report goes on.

Why: most of the report's parts are one-core work (compiling kernels, single simulations, plots), so on a
multi-core machine a core sits idle for most of the main job. Two pieces of work need nothing from those
parts and fill it: the one-off builds of the force tables (from an empty cache; ``ahv.table.cached_table``
writes the file atomically, so a table is complete once its file exists) and the tuned comparison's
campaigns (:class:`ahv.report.tuned.Background`). A child process, not a thread: each has its own numba
threads and HDF5 library, a failure stays contained (the report then does the work itself or reports it),
and Ctrl-C or a failing report stops it (:meth:`Child.close`). Its output goes to a log file.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["Child", "TableBuilds"]


class Child:
    """``python -c code args...`` in a child process, stdout and stderr to ``log_path``."""

    def __init__(self, code: str, args: Sequence[str], log_path: Path) -> None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        self.log_path = log_path
        with open(log_path, "w") as log:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", code, *args],
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
            )

    @property
    def running(self) -> bool:
        return self._proc.poll() is None

    def wait(
        self, checkpoint: Callable[[], None] = lambda: None, until: Callable[[], bool] | None = None
    ) -> int | None:
        """Wait for the child to end, or for ``until()`` to become true (``checkpoint`` every 0.2 s: Ctrl-C
        stops the report there); the exit code, or None if it still runs."""
        while self.running and not (until is not None and until()):
            checkpoint()
            time.sleep(0.2)
        return self._proc.poll()

    def last_line(self) -> str:
        """The last non-empty line of the log (a failure's message), or the exit code."""
        lines = [ln for ln in self.log_path.read_text(errors="replace").splitlines() if ln.strip()]
        return lines[-1] if lines else f"exit code {self._proc.poll()}"

    def close(self) -> None:
        """Stop the child if it still runs."""
        if self.running:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()


_BUILD = (
    "import sys; from ahv.forces.model import ForceModel; from ahv.table import cached_table\n"
    "from ahv.calibration import load_calibration\n"
    "for name in sys.argv[1:]:\n"
    "    fm = ForceModel() if name == '-' else ForceModel().with_calibration(load_calibration(name))\n"
    "    cached_table(fm, progress=False)\n"
    "    print('built', name, flush=True)\n"
)


class TableBuilds:
    """The force tables of the report's plants that are not cached yet, built one after the other in a
    child process (module docstring).

    Parameters
    ----------
    plants : dict
        Task name -> (the plant's :class:`~ahv.forces.model.ForceModel`, its calibration's name or file, or
        ``"-"`` for the first-principles plant), in build order.
    log_path : Path
        The child's log.
    """

    def __init__(self, plants: dict[str, tuple[object, str]], log_path: Path) -> None:
        from ahv.table import table_cache_path

        self.paths = {task: table_cache_path(fm) for task, (fm, _) in plants.items()}
        missing = [name for task, (_, name) in plants.items() if not self.paths[task].exists()]
        self.child = Child(_BUILD, missing, log_path) if missing else None

    def wait(self, task: str, checkpoint: Callable[[], None] = lambda: None) -> None:
        """Wait until ``task``'s table is in the cache or the child has ended (then
        ``ahv.table.cached_table`` opens the file, or builds the table itself if the child failed)."""
        if self.child is not None and task in self.paths:
            self.child.wait(checkpoint, until=self.paths[task].exists)

    def close(self) -> None:
        if self.child is not None:
            self.child.close()
