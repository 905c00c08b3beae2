"""Where the chunks of a sweep run: in this process (the default), or on a Dask cluster.

A backend maps a function over chunks and yields ``(chunk key, result)`` as each finishes, in
any order. Only the function's result travels back (the metrics rows of a chunk), never time
series. The driver (:func:`hydroservo.experiments.sweep.run.run_sweep`) stores each result as it arrives.

* :class:`InProcess` — :func:`hydroservo.simulate_batch` on all cores of this machine.
* :class:`DaskBackend` — ``"local:N"`` starts a ``dask.distributed.LocalCluster`` of N
  single-threaded worker processes; ``"tcp://HOST:PORT"`` connects to an existing scheduler
  (``dask scheduler`` + ``dask worker``). At most ``max_in_flight`` chunks are submitted at
  once (back-pressure: the driver's memory and the scheduler's task graph stay bounded).
  If a worker dies, the scheduler reruns its chunks elsewhere; each chunk's result comes back
  once.

Ctrl-C: the worker processes of a ``local:N`` cluster ignore a terminal's SIGINT (they are
started ignoring it, and :func:`dask_setup`, their preload, keeps it so in a restarted worker);
only the driver is interrupted, and :meth:`DaskBackend.close` stops the cluster quietly, a
second Ctrl-C meanwhile deferred until it is done. (Only in the instant in which a ``local:N``
cluster spawns its worker processes is a Ctrl-C ignored.)

Dask is optional (``pip install "hydroservo[dask]"``): this module imports it only inside
:class:`DaskBackend`.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import uuid
from typing import Callable, Iterable, Iterator

from ..errors import ParameterError

__all__ = ["InProcess", "DaskBackend", "make_backend"]


class InProcess:
    """Run chunks one after the other in this process, each on all cores (numba threads)."""

    name = "in-process"
    threads: int | None = None  # numba threads per chunk: all
    default_chunk = 256

    def map(self, fn: Callable, chunks: Iterable[tuple]) -> Iterator[tuple]:
        """Yield ``(key, fn(*args, threads=...))`` for each ``(key, args)``."""
        for key, args in chunks:
            yield key, fn(*args, threads=self.threads)

    def close(self) -> None:
        pass

    def describe(self) -> str:
        return f"in-process ({os.cpu_count()} cores)"


@contextlib.contextmanager
def _sigint(action: str):
    """SIGINT (Ctrl-C) in the block: ``"ignore"`` drops it: the processes started meanwhile
    inherit that (a ``local:N`` cluster's workers); ``"defer"`` holds it until the block
    ends, then raises it (a teardown is not cut short). Only in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pressed = []
    old = signal.signal(signal.SIGINT, signal.SIG_IGN if action == "ignore" else (lambda *_: pressed.append(1)))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if old is None else old)
    if pressed and callable(old):
        old(signal.SIGINT, None)  # default_int_handler: the KeyboardInterrupt, now


def dask_setup(worker) -> None:  # noqa: ARG001 - dask's preload hook, run in each worker process
    """Preload of the workers of a ``local:N`` cluster: ignore SIGINT (the driver stops them),
    also in a worker that the nanny restarts."""
    with contextlib.suppress(ValueError, OSError):  # not the main thread: nothing to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _close_quietly(*closers) -> None:
    """Call each ``close`` with Ctrl-C deferred; an error while tearing down is not reported
    (it would hide the exception or interrupt that ended the work)."""
    with _sigint("defer"):
        for close in closers:
            with contextlib.suppress(Exception):
                close()


class DaskBackend:
    """Run chunks on a Dask cluster.

    Parameters
    ----------
    address : str or distributed.Client
        ``"local:N"`` (start a LocalCluster of N worker processes, one thread each),
        ``"tcp://HOST:PORT"`` (an existing scheduler), or a connected Client.
    max_in_flight : int, optional
        Chunks submitted at once (default: 4 per worker thread, at least 8).
    threads : int, optional
        numba threads each chunk may use on its worker (default: for ``local:N``, the cores
        shared out among the N workers; for an existing cluster, 1 per dask thread).
    """

    name = "dask"
    default_chunk = 64

    def __init__(self, address, *, max_in_flight: int | None = None, threads: int | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ImportError('--dask needs dask.distributed: pip install "hydroservo[dask]"') from None
        self._own_cluster = None
        self._own_client = False
        self.client = None
        try:
            self._connect(address, Client, LocalCluster, threads)
            self._check_workers()
        except BaseException:  # KeyboardInterrupt too: leave no cluster behind
            self.close()
            raise
        workers = self.client.scheduler_info().get("workers", {})
        slots = sum(w.get("nthreads", 1) for w in workers.values()) or 1
        self.max_in_flight = max_in_flight or max(8, 4 * slots)

    def _connect(self, address, Client, LocalCluster, threads) -> None:
        if isinstance(address, str) and address.startswith("local:"):
            n = _worker_count(address)
            self._own_cluster = LocalCluster(n_workers=0, threads_per_worker=1, processes=True,
                                             dashboard_address=None, silence_logs=50, preload=[__name__])
            # silence_logs=50 (CRITICAL): a worker that loses its scheduler while a Ctrl-C tears the cluster
            # down logs a heartbeat traceback at ERROR; the errors of the work itself reach us through the futures
            self.client = Client(self._own_cluster)
            self._own_client = True
            with _sigint("ignore"):  # only while the worker processes are spawned: they inherit it
                _spawn_workers(self._own_cluster, n)
            self.client.wait_for_workers(n)  # while they start, a Ctrl-C interrupts as always
            self.threads = threads or max(1, (os.cpu_count() or 1) // n)
        elif isinstance(address, str):
            if not address.startswith(("tcp://", "tls://", "ucx://", "inproc://")):
                raise ParameterError("--dask", address, "'local:N' or a scheduler address such as tcp://HOST:8786")
            try:
                self.client = Client(address, timeout="10s")
            except (OSError, TimeoutError) as err:
                raise ParameterError("--dask", address, f"a reachable Dask scheduler ({err})") from None
            self._own_client = True
            self.threads = threads or 1
        else:
            self.client = address
            self.threads = threads or 1
        self.address = address if isinstance(address, str) else getattr(self.client.scheduler, "address", "client")

    def _check_workers(self) -> None:
        """Every worker must import the same hydroservo as this process (the same run code)."""
        from .._version import __version__

        def _version():  # on the worker: imports the package (its parents first) and reads its version
            from hydroservo._version import __version__ as version

            return version

        try:
            versions = self.client.run(_version)
        except Exception as err:  # a worker that cannot import hydroservo at all
            raise ParameterError("--dask", self.address, f"workers that can import hydroservo ({err})") from None
        bad = {w: ver for w, ver in versions.items() if ver != __version__}
        if bad:
            w, ver = next(iter(bad.items()))
            raise ParameterError("--dask", self.address,
                                 f"workers with hydroservo {__version__} like this process (worker {w} has {ver})")

    def map(self, fn: Callable, chunks: Iterable[tuple]) -> Iterator[tuple]:
        """Submit chunks with at most ``max_in_flight`` pending; yield results as they finish."""
        from distributed import as_completed

        token = uuid.uuid4().hex[:8]
        it = iter(chunks)
        keys = {}

        def submit(ac):
            try:
                key, args = next(it)
            except StopIteration:
                return False
            fut = self.client.submit(fn, *args, threads=self.threads, key=f"hydroservo-chunk-{token}-{key}",
                                     pure=False, retries=2)
            keys[fut.key] = key
            if ac is None:
                return fut
            ac.add(fut)
            return True

        first = [f for f in (submit(None) for _ in range(self.max_in_flight)) if f is not False]
        if not first:
            return
        ac = as_completed(first)
        for fut in ac:
            result = fut.result()  # re-raises a chunk's own error (runs' errors are rows, not raised)
            key = keys.pop(fut.key)
            fut.release()
            submit(ac)
            yield key, result

    def close(self) -> None:
        """Close the client and the cluster this backend started (quietly: after a Ctrl-C too)."""
        closers = []
        if self._own_client and self.client is not None:
            closers.append(self.client.close)
        if self._own_cluster is not None:
            closers.append(self._own_cluster.close)
        _close_quietly(*closers)
        self._own_client, self._own_cluster = False, None

    def describe(self) -> str:
        workers = self.client.scheduler_info().get("workers", {})
        return f"dask {self.address} ({len(workers)} workers)"


def _spawn_workers(cluster, n: int, timeout: float = 60.0) -> None:
    """Scale ``cluster`` to ``n`` workers and return once their processes exist (are exec'd,
    so that the SIGINT disposition they inherit is fixed), not once they have started."""
    import multiprocessing
    import time

    before = {p.pid for p in multiprocessing.active_children()}
    cluster.scale(n)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len({p.pid for p in multiprocessing.active_children()} - before) >= n:
            return
        time.sleep(0.01)


def _worker_count(spec: str) -> int:
    text = spec.split(":", 1)[1]
    if not text.isdigit() or int(text) < 1:
        raise ParameterError("--dask", spec, "local:N with N >= 1 workers, or tcp://HOST:PORT")
    return int(text)


def make_backend(spec=None, **kwargs):
    """The backend for ``--dask SPEC``: None → :class:`InProcess`; otherwise :class:`DaskBackend`."""
    if spec is None:
        return InProcess()
    if isinstance(spec, str) and spec.startswith("local:"):
        _worker_count(spec)
    return DaskBackend(spec, **kwargs)
