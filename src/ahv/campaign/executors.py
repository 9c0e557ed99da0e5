"""Executors: where the runs of a campaign execute, behind one interface.

* :class:`SerialExecutor` -- in the driver process, one run after the other (debugging, tiny campaigns).
* :class:`ProcessPoolExecutor` -- the default: a local :class:`concurrent.futures.ProcessPoolExecutor` with
  one worker per available core, started with the ``"spawn"`` method (``"forkserver"`` optional; never
  ``"fork"``, which can deadlock once numba's threading layer has started in the parent).
* :class:`DaskExecutor` -- :mod:`dask.distributed`: an existing cluster (``address="tcp://HOST:PORT"``, or
  ``"tls://HOST:PORT"`` with the client's certificates, :func:`tls_security`) or a
  :class:`distributed.LocalCluster` of ``n_local`` single-threaded worker processes on 127.0.0.1.

Every executor yields :class:`~ahv.campaign.worker.RunOutcome` objects as runs complete (in any order) and
keeps only a bounded number of runs in flight, so the driver's memory does not grow with the number of
runs. Results do not depend on the executor: a run is fully determined by its task (docs/architecture.md,
"Determinism").

Fault tolerance (a worker process that dies mid-run):

* process pool: the pool breaks (:class:`~concurrent.futures.process.BrokenProcessPool`) and every run in
  flight fails with it. The pool is rebuilt and those runs are re-run *one at a time* ("isolation"); a run
  is charged a death only when it was running alone, so innocent neighbours are never blamed. A run charged
  more than ``max_retries`` deaths is recorded with status ``error``.
* Dask: the scheduler reschedules the tasks of a lost worker on the others; after
  ``distributed.scheduler.allowed-failures`` deaths (set to ``max_retries`` for a ``LocalCluster``; the
  cluster's own setting for ``address=``) the run's future raises ``KilledWorker`` and the run is recorded
  with status ``error``. Tasks are also submitted with ``retries=max_retries``.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
import time
import uuid
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, wait
from concurrent.futures import ProcessPoolExecutor as _StdPool
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from ahv.campaign.worker import RunOutcome, RunTask, run_task, warm_up
from ahv.errors import AhvError, ConfigError

__all__ = [
    "CampaignError",
    "DaskExecutor",
    "Executor",
    "ProcessPoolExecutor",
    "SerialExecutor",
    "available_cores",
    "make_executor",
    "tls_security",
]


class CampaignError(AhvError, RuntimeError):
    """A campaign could not continue (lost cluster, workers that cannot import ``ahv`` ...).

    The runs finished so far are kept; ``--resume`` continues the campaign.
    """


def available_cores() -> int:
    """Cores this process may run on (``os.sched_getaffinity`` where available, else ``os.cpu_count``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _failed(task: RunTask, message: str, attempts: int) -> RunOutcome:
    from ahv.sim.metrics import METRIC_UNITS

    metrics = {k: float("nan") for k in METRIC_UNITS if k != "status"}
    out = RunOutcome(task.index, "error", message, metrics=metrics, attempts=attempts)
    out.data = out.data.reshape(0, len(task.channels))
    return out


class Executor:
    """Interface of the campaign executors (use as a context manager, or call :meth:`start` / :meth:`close`).

    Subclasses implement :meth:`map_unordered`; :meth:`start` acquires resources (processes, a cluster
    connection) and :meth:`close` releases them.
    """

    kind = "base"

    def __init__(self) -> None:
        self.max_retries = 2

    def start(self, max_retries: int = 2) -> Executor:
        """Acquire resources; ``max_retries`` bounds the re-runs of a run whose worker died."""
        self.max_retries = int(max_retries)
        return self

    def close(self) -> None:
        """Release resources (idempotent)."""

    def prepare(self, force_source: str, calibration: str | None = None) -> None:
        """Make sure workers can start runs of ``force_source`` (e.g. the force table of the scenario's
        ``calibration`` exists)."""

    def describe(self) -> str:
        """Short description for logs and provenance, e.g. ``"process pool (2 workers, spawn)"``."""
        return self.kind

    def map_unordered(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Run ``tasks``; yield each outcome as it completes (any order). Never drops a run."""
        raise NotImplementedError

    def __enter__(self) -> Executor:
        return self.start(self.max_retries)

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialExecutor(Executor):
    """Runs every task in the driver process, in order (no fault tolerance: a crash ends the driver)."""

    kind = "serial"

    def prepare(self, force_source: str, calibration: str | None = None) -> None:
        warm_up(force_source, calibration)

    def describe(self) -> str:
        return "serial (in the driver process)"

    def map_unordered(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        for task in tasks:
            yield run_task(task)


def _watch_parent() -> None:
    """Pool-worker initializer: exit when the parent (the driver, or the forkserver that dies with it) is
    gone, instead of lingering as an orphan after the driver was killed."""
    parent = os.getppid()

    def loop() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(0)
            time.sleep(0.5)

    threading.Thread(target=loop, name="ahv-watch-parent", daemon=True).start()


class ProcessPoolExecutor(Executor):
    """A local process pool (the default executor).

    Parameters
    ----------
    workers : int, optional
        Worker processes (default: one per available core, :func:`available_cores`).
    start_method : {"spawn", "forkserver"}
        Multiprocessing start method. ``"fork"`` is refused: forking a process in which numba's threading
        layer (or any thread) runs can deadlock the child.
    """

    kind = "process"

    def __init__(self, workers: int | None = None, start_method: str = "spawn") -> None:
        super().__init__()
        if workers is not None and workers < 1:
            raise ConfigError(f"workers={workers} must be >= 1")
        if start_method not in ("spawn", "forkserver"):
            raise ConfigError(f"start_method={start_method!r} must be 'spawn' or 'forkserver' (not fork)")
        self.workers = int(workers) if workers is not None else available_cores()
        self.start_method = start_method
        self._pool: _StdPool | None = None
        self.restarts = 0

    def describe(self) -> str:
        return f"process pool ({self.workers} workers, {self.start_method})"

    def _new_pool(self) -> _StdPool:
        ctx = multiprocessing.get_context(self.start_method)
        self._pool = _StdPool(max_workers=self.workers, mp_context=ctx, initializer=_watch_parent)
        return self._pool

    def start(self, max_retries: int = 2) -> ProcessPoolExecutor:
        super().start(max_retries)
        if self._pool is None:
            self._new_pool()
        return self

    def prepare(self, force_source: str, calibration: str | None = None) -> None:
        # one worker loads (or builds) the table cache first; the others then map it read-only
        pool = self._pool or self._new_pool()
        try:
            pool.submit(warm_up, force_source, calibration).result()
        except BrokenProcessPool:  # a worker died while loading: the runs load on their own (and retry)
            self._terminate()
            self.restarts += 1

    def _terminate(self) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        for proc in list(getattr(pool, "_processes", {}).values()):  # stdlib has no public terminate
            if proc.is_alive():
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    def map_unordered(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        source = iter(tasks)
        retry: deque[RunTask] = deque()  # suspects of a broken pool, re-run one at a time
        deaths: dict[int, int] = {}
        attempts: dict[int, int] = {}
        pending: dict[Future, RunTask] = {}
        exhausted = False
        finished = False
        try:
            while True:
                isolated = bool(retry)
                if isolated:
                    if not pending:
                        self._submit(retry.popleft(), pending, attempts)
                else:
                    while not exhausted and len(pending) < self.workers:
                        task = next(source, None)
                        if task is None:
                            exhausted = True
                            break
                        self._submit(task, pending, attempts)
                if not pending:
                    break
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                broken: list[RunTask] = []
                for fut in done:
                    task = pending.pop(fut)
                    outcome = self._collect(fut, task, attempts, broken)
                    if outcome is not None:
                        yield outcome
                if not broken:
                    continue
                # the pool is broken: every other run in flight fails with it
                for fut in list(pending):
                    task = pending.pop(fut)
                    outcome = self._collect(fut, task, attempts, broken)
                    if outcome is not None:
                        yield outcome
                self._terminate()
                self.restarts += 1
                for task in broken:
                    if isolated:  # it ran alone: it killed its worker
                        deaths[task.index] = deaths.get(task.index, 0) + 1
                        if deaths[task.index] > self.max_retries:
                            yield _failed(
                                task,
                                f"worker process died {deaths[task.index]} times while running this run "
                                f"alone (max_retries = {self.max_retries})",
                                attempts[task.index],
                            )
                            continue
                    retry.append(task)
            finished = True
        finally:
            if not finished:  # interrupted (Ctrl-C, generator closed): stop the runs in flight now
                self._terminate()

    def _submit(self, task: RunTask, pending: dict[Future, RunTask], attempts: dict[int, int]) -> None:
        attempts[task.index] = attempts.get(task.index, 0) + 1
        for _ in range(2):
            pool = self._pool or self._new_pool()
            try:
                pending[pool.submit(run_task, task)] = task
                return
            except BrokenProcessPool:  # a worker died while the pool was idle
                self._terminate()
                self.restarts += 1
        raise CampaignError("the process pool breaks as soon as it starts")  # pragma: no cover

    @staticmethod
    def _collect(
        fut: Future, task: RunTask, attempts: dict[int, int], broken: list[RunTask]
    ) -> RunOutcome | None:
        try:
            outcome = fut.result()
        except BrokenProcessPool:
            broken.append(task)
            return None
        except Exception as exc:  # e.g. a result that cannot be unpickled: record it
            return _failed(task, f"executor: {type(exc).__name__}: {exc}", attempts.get(task.index, 1))
        outcome.attempts = attempts.get(task.index, 1)
        return outcome


class DaskExecutor(Executor):
    """Runs on a Dask cluster: an existing scheduler, or a LocalCluster started (and stopped) here.

    Parameters
    ----------
    address : str, optional
        Scheduler address, ``"tcp://HOST:PORT"`` (unencrypted: any client that reaches the port can run code
        on the workers) or ``"tls://HOST:PORT"`` (mutual TLS: only holders of a certificate of the cluster's
        CA connect); the workers must be able to import ``ahv``.
    n_local : int, optional
        Start a :class:`distributed.LocalCluster` of ``n_local`` single-threaded worker processes on
        127.0.0.1 (exactly one of ``address`` / ``n_local``).
    connect_timeout_s : float
        Time to wait for the scheduler and for at least one worker [s].
    security : distributed.security.Security, optional
        The client's TLS settings for a ``tls://`` scheduler (:func:`tls_security` builds them from
        files). Default: Dask's configuration (``distributed.comm.tls.*``), as ``distributed.Client`` reads
        it; a ``tls://`` address without a client certificate there is refused before connecting.
    """

    kind = "dask"

    def __init__(
        self,
        address: str | None = None,
        n_local: int | None = None,
        connect_timeout_s: float = 60.0,
        security: Any = None,
    ):
        super().__init__()
        if (address is None) == (n_local is None):
            raise ConfigError("DaskExecutor needs exactly one of address= or n_local=")
        if n_local is not None and n_local < 1:
            raise ConfigError(f"dask_local={n_local} must be >= 1")
        if address is not None and "://" not in address and ":" not in address:
            raise ConfigError(f"scheduler={address!r} must look like tcp://HOST:PORT or tls://HOST:PORT")
        if security is not None and not str(address).startswith("tls://"):
            raise ConfigError(f"TLS certificates need a tls://HOST:PORT scheduler, got scheduler={address!r}")
        self.address = address
        self.n_local = n_local
        self.connect_timeout_s = connect_timeout_s
        self.security = security
        self._client = None
        self._cluster = None
        self._token = uuid.uuid4().hex[:8]

    @property
    def client(self):
        """The :class:`distributed.Client` (after :meth:`start`)."""
        return self._client

    def describe(self) -> str:
        if self.address is not None:
            return f"dask scheduler {self.address}"
        return f"dask LocalCluster ({self.n_local} workers on 127.0.0.1)"

    def start(self, max_retries: int = 2) -> DaskExecutor:
        super().start(max_retries)
        if self._client is not None:
            return self
        # a fresh key suffix per start: a restarted executor (ahv tune's study, then its hold-out campaigns)
        # hands out run indices again, and a remote scheduler may not yet have forgotten the old keys
        self._token = uuid.uuid4().hex[:8]
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - the [dask] extra is missing
            raise ConfigError(
                f"the Dask executor needs dask[distributed] (pip install 'ahv[dask]'): {exc}"
            ) from None
        try:
            if self.address is not None:
                security = self._client_security()
                self._client = Client(self.address, timeout=f"{self.connect_timeout_s}s", security=security)
            else:
                with dask.config.set({"distributed.scheduler.allowed-failures": self.max_retries}):
                    self._cluster = LocalCluster(
                        n_workers=self.n_local, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address=None, silence_logs=logging.ERROR,
                    )  # fmt: skip
                self._client = Client(self._cluster)
            self._client.wait_for_workers(1, timeout=self.connect_timeout_s)
        except CampaignError:
            self.close()
            raise
        except Exception as exc:  # connection refused, timeout, bad address, TLS refused ...: one clear error
            self.close()
            message = " ".join(f"{type(exc).__name__}: {exc}".split())  # one line
            raise CampaignError(f"cannot use {self.describe()}: {message}") from None
        return self

    def _client_security(self):
        """The client's :class:`~distributed.security.Security` (None: a tcp:// scheduler, Dask's defaults).

        A ``tls://`` scheduler without a client certificate and CA would fail in the TLS handshake with a
        message about ``ssl_context``; say what is missing instead.
        """
        if not self.address.startswith("tls://"):
            return self.security
        from distributed.security import Security

        security = self.security if self.security is not None else Security()  # Dask's configuration
        if not (security.tls_ca_file and security.tls_client_cert):
            raise CampaignError(
                f"scheduler {self.address} needs the client's TLS certificates: give --tls-ca-file, "
                "--tls-cert and --tls-key, or set distributed.comm.tls.ca-file and "
                "distributed.comm.tls.client.cert/.key in Dask's configuration"
            )
        return security

    def close(self) -> None:
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        if client is not None:
            try:
                client.close()
            except Exception:  # pragma: no cover - best effort on a lost scheduler
                pass
        if cluster is not None:
            cluster.close()

    def _window(self) -> int:
        try:
            threads = sum(self._client.nthreads().values())
        except Exception:  # pragma: no cover
            threads = 1
        return max(2, 2 * threads)

    def map_unordered(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        if self._client is None:
            self.start(self.max_retries)
        client = self._client
        source = iter(tasks)
        futures: dict = {}
        ac = as_completed()

        def submit() -> bool:
            task = next(source, None)
            if task is None:
                return False
            fut = client.submit(
                run_task,
                task,
                key=f"ahv-run-{task.index}-{self._token}",
                pure=False,
                retries=self.max_retries,
            )
            futures[fut.key] = (fut, task)
            ac.add(fut)
            return True

        for _ in range(self._window()):
            if not submit():
                break
        try:
            for fut in ac:
                _, task = futures.pop(fut.key)
                try:
                    outcome = fut.result()
                except KilledWorker as exc:
                    outcome = _failed(
                        task,
                        f"dask worker died while running this run, too many times (KilledWorker: {exc}); "
                        "distributed.scheduler.allowed-failures bounds the re-runs",
                        self.max_retries + 1,
                    )
                except Exception as exc:
                    raise CampaignError(
                        f"{self.describe()}: run {task.index} failed outside the simulation "
                        f"({type(exc).__name__}: {exc}); can the workers import ahv?"
                    ) from None
                fut.release()
                yield outcome
                while len(futures) < self._window() and submit():
                    pass
        finally:
            for fut, _ in futures.values():
                fut.cancel()


def tls_security(ca_file: str | Path, cert: str | Path, key: str | Path | None = None):
    """A Dask client's :class:`~distributed.security.Security` for mutual TLS, from PEM files.

    Parameters
    ----------
    ca_file : path
        The cluster's CA certificate (``--tls-ca-file``): the scheduler's certificate must be signed by it.
    cert, key : path
        The client's certificate and private key (``--tls-cert``, ``--tls-key``; no key: ``cert`` holds
        both), signed by the same CA: the scheduler admits only such clients.

    Raises
    ------
    ConfigError
        A file that does not exist, named with its option.
    """
    for option, path in (("--tls-ca-file", ca_file), ("--tls-cert", cert), ("--tls-key", key)):
        if path is not None and not Path(path).is_file():
            raise ConfigError(f"{option}={str(path)!r}: no such file")
    try:
        from distributed.security import Security
    except ImportError as exc:  # pragma: no cover - the [dask] extra is missing
        raise ConfigError(f"TLS needs dask[distributed] (pip install 'ahv[dask]'): {exc}") from None
    return Security(
        require_encryption=True,
        tls_ca_file=str(ca_file),
        tls_client_cert=str(cert),
        tls_client_key=None if key is None else str(key),
    )


def make_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    serial: bool = False,
    start_method: str = "spawn",
    tls_ca_file: str | Path | None = None,
    tls_cert: str | Path | None = None,
    tls_key: str | Path | None = None,
) -> Executor:
    """The executor the CLI options select (at most one of them; default: a process pool per core).

    ``tls_ca_file``, ``tls_cert`` and ``tls_key`` (the ``--tls-*`` options) secure a ``tls://`` scheduler
    (:func:`tls_security`); without them a ``tls://`` scheduler uses Dask's TLS configuration.

    Raises
    ------
    ConfigError
        More than one option, or an invalid value.
    """
    options = (("--workers", workers), ("--scheduler", scheduler), ("--dask-local", dask_local))
    given = [name for name, v in options if v is not None] + (["--serial"] if serial else [])
    if len(given) > 1:
        raise ConfigError(f"choose one executor option, got {' and '.join(given)}")
    tls = {"--tls-ca-file": tls_ca_file, "--tls-cert": tls_cert, "--tls-key": tls_key}
    named = [name for name, v in tls.items() if v is not None]
    if named and (scheduler is None or not scheduler.startswith("tls://")):
        raise ConfigError(f"{named[0]} needs --scheduler tls://HOST:PORT, got --scheduler {scheduler}")
    if named and (tls_ca_file is None or tls_cert is None):
        missing = "--tls-ca-file" if tls_ca_file is None else "--tls-cert"
        raise ConfigError(
            f"{' and '.join(named)} without {missing}: mutual TLS needs the CA and a certificate"
        )
    if serial:
        return SerialExecutor()
    if scheduler is not None:
        security = tls_security(tls_ca_file, tls_cert, tls_key) if named else None
        return DaskExecutor(address=scheduler, security=security)
    if dask_local is not None:
        return DaskExecutor(n_local=dask_local)
    return ProcessPoolExecutor(workers, start_method)
