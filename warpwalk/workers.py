"""Evaluation backends for sweeps (SPEC section 7): in-process, local worker processes, Dask.

An objective is named by a dotted string ``"module:function"`` and resolved
with importlib inside whichever process evaluates it. Its signature is
``evaluate(problem: dict, cells: list[dict], X: ndarray (B, P)) -> list[dict]``
(one dict per row, with a float ``"fitness"`` and optional float metrics), and
a row's result must not depend on the other rows of its batch. A batch is cut
into contiguous row slices, one task per slice, and the results are
reassembled in row order, so every backend returns the same values.

Worker processes (pool or Dask) set ``WARPWALK_THREADS=1`` for themselves
before each task (warpwalk reads it when it launches kernels): each uses one
core. In-process evaluation
leaves the environment alone. Nothing here imports Warp.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import multiprocessing
import os
import threading
import time
from abc import ABC, abstractmethod
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .errors import InputError, UserError

DASK_MISSING = "{scheduler} needs the 'dask' extra: pip install warpwalk[dask]"
DASK_RETRIES = 2  # times a slice is resubmitted when its Dask worker is lost
DASK_CONNECT_TIMEOUT_S = 30.0  # to reach the scheduler
DASK_WORKER_TIMEOUT_S = 60.0  # default wait for a first worker (at the start, and whenever none is left)
PARENT_POLL_S = 0.5  # how often a pool worker checks that the sweep process is still there


@functools.lru_cache(maxsize=None)
def resolve_function(dotted: str):
    """The callable named ``"module:function"`` (cached per process); UserError if it cannot be found."""
    module_name, sep, attr = dotted.partition(":")
    if not sep or not module_name or not attr:
        raise UserError(f"{dotted!r}: expected 'module:function'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise UserError(f"{dotted!r}: cannot import {module_name}: {e}") from None
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise UserError(f"{dotted!r}: {module_name} has no function {attr}")
    return fn


def _normalize(result, dotted: str) -> dict:
    """One row's result as ``{"fitness": float, metric: float, ...}``."""
    if not isinstance(result, dict) or "fitness" not in result:
        raise TypeError(f"{dotted} must return one dict with a 'fitness' key per row, got {result!r}")
    return {str(k): float(v) for k, v in result.items()}


def evaluate_slice(dotted: str, problem: dict, cells: list[dict], X: np.ndarray) -> list[dict]:
    """Evaluate rows ``X`` (B, P) with the objective ``dotted``; results checked and converted to floats."""
    results = resolve_function(dotted)(problem, cells, X)
    if len(results) != len(X):
        raise ValueError(f"{dotted} returned {len(results)} results for {len(X)} rows")
    return [_normalize(r, dotted) for r in results]


def _worker_evaluate(dotted: str, problem: dict, cells: list[dict], X: np.ndarray) -> list[dict]:
    """evaluate_slice in a worker process, which uses one core (WARPWALK_THREADS=1)."""
    os.environ["WARPWALK_THREADS"] = "1"
    return evaluate_slice(dotted, problem, cells, X)


def _exit_with_parent(parent: int) -> None:
    """Pool worker initializer: end this worker once the process that started it is gone. A sweep
    killed with -9 (or by the OOM killer) runs no clean-up, and its idle workers would live on."""

    def watch():
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="warpwalk-parent-watch").start()


def row_slices(n_rows: int, n_parts: int) -> list[slice]:
    """At most ``n_parts`` contiguous, non-empty slices covering ``range(n_rows)``, sizes differing by <= 1."""
    bounds = np.linspace(0, n_rows, min(n_parts, n_rows) + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


class InProcessBackend:
    """Evaluate the whole batch in this process (``workers=1``)."""

    def evaluate(self, dotted: str, problem: dict, cells: list[dict], X: np.ndarray) -> list[dict]:
        return evaluate_slice(dotted, problem, cells, X)

    def close(self) -> None:
        pass


class _SlicedBackend(ABC):
    """Cut the batch into ``self.parts`` slices, submit each with ``self._submit``, collect in row order."""

    parts: int

    @abstractmethod
    def _submit(self, *args):
        """Start ``fn(*rest)`` for ``args = (fn, *rest)`` on a worker; returns a future."""

    def evaluate(self, dotted: str, problem: dict, cells: list[dict], X: np.ndarray) -> list[dict]:
        slices = row_slices(len(X), self.parts)
        futures = [self._submit(_worker_evaluate, dotted, problem, cells[s], X[s]) for s in slices]
        return [r for f in futures for r in f.result()]


class ProcessPoolBackend(_SlicedBackend):
    """``n`` persistent local worker processes, started with "spawn" (never fork: the parent holds Warp and threads)."""

    def __init__(self, n: int):
        self.parts = n
        self._pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_exit_with_parent, initargs=(os.getpid(),))  # fmt: skip

    def _submit(self, *args):
        return self._pool.submit(*args)

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)


@dataclasses.dataclass(frozen=True)
class DaskOptions:
    """How warpwalk reaches a Dask scheduler: the TLS files of ``--scheduler tls://...`` (PEM: the
    certificate authority, this client's certificate and its private key; all three or none) and
    how long to wait for a worker [s]."""

    tls_ca: str | None = None
    tls_cert: str | None = None
    tls_key: str | None = None
    worker_timeout: float = DASK_WORKER_TIMEOUT_S

    def security(self, address: str):
        """The ``distributed.security.Security`` for ``address`` (None for plain tcp://); UserError if
        the TLS files and the address's protocol disagree or a file cannot be read."""
        files = {"tls_ca": self.tls_ca, "tls_cert": self.tls_cert, "tls_key": self.tls_key}
        given = [k for k, v in files.items() if v]
        tls = address.startswith("tls://")
        if not given and not tls:
            return None
        if tls and len(given) < 3:
            raise InputError("{scheduler} {address}: tls:// needs {tls_ca}, {tls_cert} and {tls_key}", address=address)
        if not tls:
            raise InputError("{%s}: TLS files need a tls:// {scheduler} address, got {address}" % given[0], address=address)
        for name, path in files.items():
            if not Path(path).is_file() or not os.access(path, os.R_OK):
                raise InputError("{%s}: {path}: no such readable file" % name, path=path)
        from distributed.security import Security

        return Security(tls_ca_file=self.tls_ca, tls_client_cert=self.tls_cert, tls_client_key=self.tls_key,
                        require_encryption=True)  # fmt: skip


class DaskBackend(_SlicedBackend):
    """Slices sent to a Dask distributed cluster (one per worker thread); a lost worker's slice is retried.
    Waits ``options.worker_timeout`` for a worker when the cluster has none, then gives up (UserError)."""

    def __init__(self, scheduler, options: DaskOptions | None = None):
        try:
            from distributed import Client
        except ImportError:
            raise InputError(DASK_MISSING) from None
        self._options = options or DaskOptions()
        self._own = not isinstance(scheduler, Client)
        self._address = scheduler if self._own else scheduler.scheduler.address
        if self._own and "://" in str(scheduler) and not str(scheduler).startswith(("tcp://", "tls://")):
            raise InputError("{scheduler}: expected an address tcp://host:port or tls://host:port (host:port alone "
                             "is tcp), got {given}", given=repr(scheduler))  # fmt: skip
        security = self._options.security(scheduler) if self._own else None
        try:
            self._client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S, security=security) if self._own \
                else scheduler  # fmt: skip
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError("{scheduler} {address}: cannot connect: {why}", address=scheduler,
                             why=str(e).splitlines()[0] if str(e) else e) from None
        try:
            self._wait_for_workers()
        except BaseException:
            self.close()
            raise

    def _wait_for_workers(self) -> None:
        timeout = self._options.worker_timeout
        try:
            self._client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:  # distributed's WorkerStartTimeoutError
            raise InputError("{scheduler} {address}: no Dask worker joined within {timeout} s; start workers "
                             "(dask worker ADDRESS --nthreads 1) or raise {worker_timeout}", address=self._address,
                             timeout=f"{timeout:g}") from None  # fmt: skip

    @property
    def parts(self) -> int:
        """Worker threads in the cluster now (it may grow or shrink between generations; when none is
        left, waits for one as at the start)."""
        threads = sum(self._client.nthreads().values())
        if threads == 0:
            self._wait_for_workers()
            threads = sum(self._client.nthreads().values())
        return max(1, threads)

    def _submit(self, *args):
        return self._client.submit(*args, pure=False, retries=DASK_RETRIES)

    def close(self) -> None:
        if self._own:
            self._client.close()


def open_backend(workers: int | None = None, scheduler=None, scheduler_options: DaskOptions | None = None):
    """The backend for ``workers`` local processes (default os.cpu_count(); 1 = in-process) or a Dask
    ``scheduler`` (address "tcp://host:port", "tls://host:port" with ``scheduler_options``' TLS files,
    or a ``distributed.Client``). Call ``close()`` when done."""
    if scheduler is not None:
        if workers is not None:
            raise InputError("{workers} and {scheduler} are exclusive (Dask sizes the work by its workers)")
        return DaskBackend(scheduler, scheduler_options)
    n = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError("{workers} must be an integer >= 1, got {given}", given=repr(workers))
    return InProcessBackend() if n == 1 else ProcessPoolBackend(n)

