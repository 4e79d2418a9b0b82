"""Fan-out of cases over workers: joblib (loky processes) or an existing Dask cluster.

One case per task; results come back unordered (``return_as="generator_unordered"``) to the
single writer in the calling process. Tasks are taken lazily from the iterator given, at most
about one per worker ahead (``pre_dispatch="n_jobs"``, ``batch_size=1``), so an iterator that
stops yielding (a ``--max-time`` deadline) lets the in-flight cases finish and nothing else start.

No pool is created at import time; the worker count and backend are passed in explicitly.

Signals and processes (docs/cron.md, docs/reliability.md "Round two: signals and processes"):
local worker processes ignore SIGTERM and SIGINT, so a signal sent to the whole process group
(``timeout``, Slurm, a scheduler) reaches only the parent's decision to stop starting cases,
never a running case; and they die with their parent (``PR_SET_PDEATHSIG`` on Linux, a watch
of the parent's pid elsewhere), so a ``kill -9`` of ``rq run`` leaves no worker behind. The Dask
scheduler check has a hard time limit and ends at once when the run is asked to stop.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from railquake_cli.errors import InputError, RunFailure

T = TypeVar("T")
R = TypeVar("R")

BACKENDS = ("loky", "dask")

# how often a worker without PR_SET_PDEATHSIG looks whether its parent is still there [s]
PARENT_POLL_S = 1.0


class StoppedBeforeStart(Exception):
    """The run was asked to stop (SIGTERM) while its backend was being opened: nothing has
    been started or written."""


def _version_tuple(text: str) -> tuple[int, ...]:
    parts = []
    for piece in text.split(".")[:2]:
        digits = "".join(ch for ch in piece if ch.isdigit())
        parts.append(int(digits) if digits else 0)
    return tuple(parts)


def available_cpus() -> int:
    """CPUs this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class Backend:
    """An open execution backend (see :func:`open_backend`)."""

    def __init__(self, name: str, workers: int, n_dask_workers: int = 0) -> None:
        self.name = name
        self.workers = workers
        self.n_dask_workers = n_dask_workers

    def map_unordered(self, func: Callable[[T], R], tasks: Iterable[T]) -> Iterator[R]:
        """Yield ``func(task)`` for every task, in completion order (tasks taken lazily).

        Raises
        ------
        RunFailure
            A worker process died (the cases finished before stay written).
        """
        from joblib import Parallel, delayed

        if self.name == "loky" and self.workers == 1:
            for task in tasks:
                yield func(task)
            return
        parallel = Parallel(
            n_jobs=self.workers if self.name == "loky" else -1,
            return_as="generator_unordered",
            pre_dispatch="n_jobs",
            batch_size=1,
        )
        try:
            yield from parallel(delayed(func)(task) for task in tasks)
        except (KeyboardInterrupt, GeneratorExit):
            raise
        except Exception as exc:  # a worker died (TerminatedWorkerError, lost dask worker)
            name = type(exc).__name__
            raise RunFailure(
                f"a worker failed ({name}: {str(exc).splitlines()[0] if str(exc) else ''})"
            ) from exc


def _worker_start(parent_pid: int) -> None:
    """The initializer of every local worker process.

    Only the parent decides when a run stops: SIGTERM and SIGINT are ignored here, so a signal
    to the whole process group lets the running cases finish (the parent stops starting new
    ones and writes them). And a worker never outlives the parent: the kernel kills it when the
    parent dies (Linux), or a thread of its own ends it within :data:`PARENT_POLL_S`.
    """
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if not _kill_me_with_parent():
        threading.Thread(
            target=_watch_parent, args=(parent_pid,), name="rq-parent-watch", daemon=True
        ).start()
    if os.getppid() != parent_pid:  # the parent died before the above took effect
        os._exit(1)


def _kill_me_with_parent() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies (prctl PR_SET_PDEATHSIG); False
    where that is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        return int(libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent_pid:
            os._exit(1)


@contextlib.contextmanager
def open_backend(
    backend: str = "loky",
    workers: int = 1,
    scheduler: str | None = None,
    connect_timeout_s: float = 30.0,
    should_stop: Callable[[], bool] | None = None,
) -> Iterator[Backend]:
    """Open the backend that runs the cases (a context manager yielding a :class:`Backend`).

    Parameters
    ----------
    backend
        ``"loky"`` (local processes through joblib) or ``"dask"`` (an existing Dask cluster
        through joblib's dask backend).
    workers
        Processes for ``loky`` (1: in this process, no pool); for ``dask`` the cluster's
        workers decide.
    scheduler
        Dask scheduler address (``tcp://host:8786``); required for ``dask``.
    connect_timeout_s
        How long the scheduler may take to answer [s]: a hard limit, also for a port that
        accepts connections and never answers.
    should_stop
        Polled while waiting for the scheduler; True ends the wait at once
        (:class:`StoppedBeforeStart`).

    Raises
    ------
    InputError
        Unknown backend, bad worker count, dask without a scheduler, or a scheduler that
        cannot be reached or does not answer in time (checked here, before anything is
        written).
    StoppedBeforeStart
        ``should_stop`` became true during the scheduler check.
    """
    import joblib
    from joblib import parallel_config

    if _version_tuple(joblib.__version__) < (1, 4):
        raise RunFailure(
            f"joblib {joblib.__version__} is too old: rq needs joblib >= 1.4 "
            '(Parallel(return_as="generator_unordered"))'
        )
    if backend not in BACKENDS:
        raise InputError(f"--backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    with contextlib.ExitStack() as stack:
        if backend == "loky":
            if workers < 1:
                raise InputError(f"-j {workers}: expected a number of workers >= 1")
            if workers > 1:
                stack.enter_context(
                    parallel_config(
                        backend="loky",
                        n_jobs=workers,
                        initializer=_worker_start,
                        initargs=(os.getpid(),),
                    )
                )
            yield Backend("loky", workers)
            return
        if not scheduler:
            raise InputError(
                "--backend dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786) "
                "or execution.scheduler in the study"
            )
        client = stack.enter_context(_dask_client(scheduler, connect_timeout_s, should_stop))
        stack.enter_context(parallel_config(backend="dask"))
        n = len(client.scheduler_info().get("workers", {}))
        yield Backend("dask", workers, n)


@contextlib.contextmanager
def _dask_client(
    address: str, timeout_s: float, should_stop: Callable[[], bool] | None
) -> Iterator[Any]:
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask[distributed] is a dependency
        raise InputError("--backend dask needs the 'distributed' package") from None
    # distributed's own timeout does not bound a peer that accepts and never answers: the
    # connection is made in a thread of its own and waited for here, against a hard deadline
    box: dict[str, Any] = {}
    lock = threading.Lock()
    done = threading.Event()

    def connect() -> None:
        try:
            client = Client(address, timeout=timeout_s, set_as_default=True)
        except BaseException as exc:  # handed to the waiting thread
            with lock:
                box["error"] = exc
        else:
            with lock:
                if box.get("abandoned"):
                    client.close()
                else:
                    box["client"] = client
        finally:
            done.set()

    threading.Thread(target=connect, name="rq-dask-connect", daemon=True).start()
    deadline = time.monotonic() + timeout_s
    while not done.wait(0.05):
        stopped = should_stop is not None and should_stop()
        if stopped or time.monotonic() >= deadline:
            with lock:
                box["abandoned"] = True
            if stopped:
                raise StoppedBeforeStart(f"stopped while waiting for the Dask scheduler {address}")
            raise InputError(
                f"--scheduler {address}: the Dask scheduler did not answer within {timeout_s:g} s "
                "(execution.scheduler_timeout_s); expected the address printed by `dask "
                "scheduler` (tcp://HOST:8786)"
            )
    error = box.get("error")
    if isinstance(error, (OSError, TimeoutError, ValueError)):
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputError(
            f"--scheduler {address}: cannot reach the Dask scheduler ({first}); expected the "
            "address printed by `dask scheduler` (tcp://HOST:8786)"
        ) from None
    if error is not None:
        raise error
    client = box["client"]
    try:
        yield client
    finally:
        client.close()
