"""Where a sweep's tasks run: in this process, in a process pool, or on Ray.

Every executor offers the same two calls, so that a study does not know where it runs:

- :meth:`Executor.map`: ``[func(t) for t in tasks]`` in task order (the reproduction's
  sweeps: their outputs are byte-identical whatever the executor);
- :meth:`Executor.imap_unordered`: ``(index, func(tasks[index]))`` pairs as they finish,
  with at most :attr:`Executor.window` tasks in flight (``spurgear sweep``: each result
  is written as it arrives, and the driver never holds more than the window).

Executors, by name (:func:`make_executor`):

``local``
    In this process, one task after another.
``processes``
    A pool of ``jobs`` fresh interpreters (``spawn``) on this machine; its workers die
    with the parent (SIGKILL included).
``ray``
    Ray tasks (the ``[distributed]`` extra). With no address, a Ray instance is started
    in this process with ``jobs`` CPUs (no server to set up); with ``address`` (or the
    ``RAY_ADDRESS`` environment variable, Ray's own convention) the tasks go to that
    cluster. A task whose worker dies is retried by Ray (:data:`RAY_MAX_RETRIES`).

A task is a pure function of its arguments, so a retried or reordered task gives the
same result. BLAS is limited to one thread in every worker (12 x 12 matrices: threads
only add overhead, and beside one worker per core they oversubscribe).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any, TypeVar

from gear_env.support.blas import single_thread
from gear_env.support.validation import InputError

__all__ = [
    "EXECUTORS",
    "RAY_MAX_RETRIES",
    "Executor",
    "LocalExecutor",
    "ProcessExecutor",
    "RayExecutor",
    "make_executor",
    "progress_bar",
    "ray_available",
]

#: Names of :func:`make_executor`.
EXECUTORS = ("local", "processes", "ray")
#: Times Ray resubmits a task whose worker died before it gives up.
RAY_MAX_RETRIES = 3
#: Seconds between a pool worker's checks that its parent is alive.
ORPHAN_POLL_S = 0.2
#: How to get Ray, for the message when it is missing.
RAY_INSTALL = "pip install 'gear_env[distributed]'"

T = TypeVar("T")
R = TypeVar("R")


class Executor:
    """Base class: runs pure functions over tasks; see the module docstring."""

    #: Registry name.
    name = "executor"

    def __init__(self, workers: int):
        self.workers = int(workers)

    @property
    def window(self) -> int:
        """Tasks in flight at once in :meth:`imap_unordered`: two per worker."""
        return 2 * self.workers

    def imap_unordered(
        self, func: Callable[[T], R], tasks: Sequence[T]
    ) -> Iterator[tuple[int, R]]:  # pragma: no cover - abstract
        """``(i, func(tasks[i]))`` pairs in the order the tasks finish."""
        raise NotImplementedError

    def map(
        self,
        func: Callable[[T], R],
        tasks: Sequence[T],
        progress: Callable[[int], object] | None = None,
    ) -> list[R]:
        """``[func(t) for t in tasks]`` in task order; ``progress(1)`` after each task."""
        out: list[Any] = [None] * len(tasks)
        for i, result in self.imap_unordered(func, tasks):
            out[i] = result
            if progress is not None:
                progress(1)
        return out

    def close(self) -> None:
        """Release the workers (a no-op where there are none)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> str:
        """One line for logs: the executor and its workers."""
        return f"{self.name} ({self.workers} worker{'s' if self.workers != 1 else ''})"


class LocalExecutor(Executor):
    """In this process, in task order, BLAS on one thread."""

    name = "local"

    def __init__(self) -> None:
        super().__init__(1)

    def imap_unordered(
        self, func: Callable[[T], R], tasks: Sequence[T]
    ) -> Iterator[tuple[int, R]]:
        for i, task in enumerate(tasks):
            with single_thread():
                result = func(task)
            yield i, result


class ProcessExecutor(Executor):
    """A pool of ``jobs`` spawned interpreters on this machine (one BLAS thread each).

    The pool is started on first use and kept until :meth:`close`. Ctrl-C and SIGTERM are
    held while the workers start (a worker half started would print a traceback), and the
    workers ignore Ctrl-C and exit when their parent dies.
    """

    name = "processes"

    def __init__(self, jobs: int):
        if int(jobs) < 1:
            raise InputError(f"jobs must be at least 1, got {jobs!r}")
        warn_oversubscribed(int(jobs))
        super().__init__(int(jobs))
        self._pool: ProcessPoolExecutor | None = None

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            # 'spawn': a fresh interpreter per worker; forking a process that holds BLAS
            # and other threads can deadlock.
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(os.getpid(),),
            )
        return self._pool

    def map(
        self,
        func: Callable[[T], R],
        tasks: Sequence[T],
        progress: Callable[[int], object] | None = None,
    ) -> list[R]:
        if self.workers <= 1 or len(tasks) < 2:
            return LocalExecutor().map(func, tasks, progress)
        chunk = max(1, len(tasks) // (self.workers * 16))
        out = []
        with single_thread():
            pool = self._get_pool()
            try:
                with _signals_deferred():
                    results = pool.map(func, tasks, chunksize=chunk)
                for r in results:
                    out.append(r)
                    if progress is not None:
                        progress(1)
            except BaseException:
                self._abort()
                raise
        return out

    def imap_unordered(
        self, func: Callable[[T], R], tasks: Sequence[T]
    ) -> Iterator[tuple[int, R]]:
        with single_thread():
            pool = self._get_pool()
            try:

                def first_done(pending: Sequence[Future[R]]) -> tuple[Future[R], R]:
                    future = next(iter(wait(pending, return_when=FIRST_COMPLETED)[0]))
                    return future, future.result()

                def submit(i: int) -> Future[R]:
                    # A submit may spawn a worker: hold Ctrl-C and SIGTERM meanwhile.
                    with _signals_deferred():
                        return pool.submit(func, tasks[i])

                yield from _windowed(len(tasks), self.window, submit, first_done)
            except BaseException:
                self._abort()
                raise

    def _abort(self) -> None:
        # Interrupted or failed: drop the queued tasks, let the running ones end, and take
        # the workers down with us.
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


def _windowed(
    n: int,
    window: int,
    submit: Callable[[int], Any],
    first_done: Callable[[Sequence[Any]], tuple[Any, Any]],
    cancel: Callable[[Any], object] | None = None,
) -> Iterator[tuple[int, Any]]:
    """Tasks 0..n-1 with at most ``window`` in flight: ``(i, result)`` as they finish.

    ``submit(i)`` starts task i and returns its handle; ``first_done(handles)`` waits for
    one and returns it with its result. Handles still pending when the caller stops (an
    error, Ctrl-C, a closed generator) are passed to ``cancel``.
    """
    pending: dict[Any, int] = {}
    todo = iter(range(n))
    try:
        for i in todo:
            pending[submit(i)] = i
            if len(pending) >= window:
                break
        while pending:
            handle, result = first_done(list(pending))
            i = pending.pop(handle)
            yield i, result
            nxt = next(todo, None)
            if nxt is not None:
                pending[submit(nxt)] = nxt
    finally:
        if cancel is not None:
            for handle in pending:
                cancel(handle)


def ray_available() -> bool:
    """True if Ray can be imported (the ``[distributed]`` extra)."""
    import importlib.util

    return importlib.util.find_spec("ray") is not None


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise InputError(f"the ray executor needs Ray: {RAY_INSTALL}") from None
    return ray


@contextmanager
def _sigterm_kept() -> Iterator[None]:
    """Keep this process's SIGTERM handler across ``ray.init``, which replaces it with
    ``sys.exit(15)`` (an exit status 15 and a crash dump instead of the command's own
    cleanup, status 143 and one line)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def _marked_children(mark: bool) -> Iterator[None]:
    """While Ray starts its processes here, mark them as this driver's (their environment
    inherits :data:`~gear_env.study.ray_watchdog.DRIVER_VARIABLE`), for the watchdog."""
    from gear_env.study.ray_watchdog import DRIVER_VARIABLE

    if not mark:
        yield
        return
    previous = os.environ.get(DRIVER_VARIABLE)
    os.environ[DRIVER_VARIABLE] = str(os.getpid())
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop(DRIVER_VARIABLE, None)
        else:
            os.environ[DRIVER_VARIABLE] = previous


def _start_watchdog(ray: Any) -> Any:
    """Start :mod:`gear_env.study.ray_watchdog` for the instance just started here (None
    where it cannot run: not Linux, or Ray does not say its session directory)."""
    import subprocess

    try:
        session = ray._private.worker.global_worker.node.get_session_dir_path()
    except AttributeError:  # pragma: no cover - another Ray's internals
        return None
    if not hasattr(os, "pidfd_open") or not session:
        return None  # pragma: no cover - not Linux
    return subprocess.Popen(
        [sys.executable, "-m", "gear_env.study.ray_watchdog", str(os.getpid()), session],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


class OversubscribedWarning(UserWarning):
    """More workers were asked for than the machine has cores."""


def warn_oversubscribed(jobs: int) -> None:
    """Warn when ``jobs`` workers on this machine exceed its cores (they share them)."""
    cores = os.cpu_count() or 1
    if jobs > cores:
        warnings.warn(
            f"--jobs {jobs} is more than the {cores} cores of this machine: the workers "
            "share them, each slower, with more memory in use",
            OversubscribedWarning,
            stacklevel=3,
        )


#: Seconds a Ray address has to accept a TCP connection before it is called dead.
RAY_CONNECT_TIMEOUT_S = 10.0


def check_ray_address(address: str, timeout: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Refuse, within ``timeout`` s, a cluster address where nothing accepts a connection.

    ``ray.init`` waits without end on a ``host:port`` with nothing behind it (and a
    ``ray://`` address fails after half a minute with a traceback); a TCP connection is
    tried first. ``auto`` and ``local`` are left to Ray, which answers them at once.
    """
    import socket

    if address in ("auto", "local"):
        return
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise InputError(f"a Ray address is HOST:PORT or ray://HOST:PORT, got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise InputError(
            f"no Ray cluster at {address} ({why} within {timeout:g} s): start one "
            "(ray start --head), or leave out --address for an in-process Ray"
        ) from None


def _ray_call(func: Callable[[T], R], task: T) -> R:
    """Body of every Ray task: ``func(task)`` with BLAS on one thread."""
    with single_thread():
        return func(task)


class RayExecutor(Executor):
    """Ray tasks, one CPU each, retried when their worker dies.

    Parameters
    ----------
    jobs : int, optional
        CPUs of the Ray instance started here when there is none (default: all cores).
        Ignored when connecting to a cluster.
    address : str, optional
        A cluster's address (``ray://host:10001`` or ``host:6379``); default the
        ``RAY_ADDRESS`` environment variable, else a new in-process instance.

    Notes
    -----
    If Ray is already initialised in this process (a test's session instance, a user's
    notebook), that instance is used and left running; an instance started here is shut
    down by :meth:`close`.
    """

    name = "ray"

    def __init__(self, jobs: int | None = None, address: str | None = None):
        ray = _import_ray()
        self._ray = ray
        self._owned = False
        self._watchdog: Any = None
        if address:  # asked for by name: refused if dead, even beside a running instance
            check_ray_address(address)
        if not ray.is_initialized():
            named = bool(address)
            address = address or os.environ.get("RAY_ADDRESS") or None
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "logging_level": "warning",
                "log_to_driver": False,
                # Workers on this machine import the package from the driver's path.
                "runtime_env": {"env_vars": {"OMP_NUM_THREADS": "1"}},
            }
            if address is None:
                kwargs["num_cpus"] = int(jobs) if jobs else (os.cpu_count() or 1)
                warn_oversubscribed(kwargs["num_cpus"])
            elif not named:  # RAY_ADDRESS (a named address was probed above)
                check_ray_address(address)
            with _sigterm_kept(), _marked_children(address is None):
                ray.init(address=address, **kwargs)
            self._owned = True
            if address is None:
                self._watchdog = _start_watchdog(ray)
        super().__init__(max(1, int(ray.cluster_resources().get("CPU", 1))))
        self._remote = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES)(_ray_call)

    def imap_unordered(
        self, func: Callable[[T], R], tasks: Sequence[T]
    ) -> Iterator[tuple[int, R]]:
        ray = self._ray
        func_ref = ray.put(func)

        def first_done(pending: Sequence[Any]) -> tuple[Any, Any]:
            ref = ray.wait(list(pending), num_returns=1)[0][0]
            return ref, ray.get(ref)

        yield from _windowed(
            len(tasks),
            self.window,
            lambda i: self._remote.remote(func_ref, tasks[i]),
            first_done,
            cancel=lambda ref: ray.cancel(ref, force=True),
        )

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()
        self._owned = False
        if self._watchdog is not None:
            self._watchdog.terminate()
            self._watchdog.wait()
            self._watchdog = None

    def describe(self) -> str:
        where = "this machine" if self._owned and not os.environ.get("RAY_ADDRESS") else "cluster"
        return f"ray ({self.workers} CPUs, {where})"


def make_executor(name: str, jobs: int | None = None, address: str | None = None) -> Executor:
    """The executor called ``name`` (:data:`EXECUTORS`).

    Parameters
    ----------
    name : {"local", "processes", "ray"}
    jobs : int, optional
        Worker processes (``processes``) or CPUs of an in-process Ray instance (``ray``);
        default all cores. Ignored by ``local``.
    address : str, optional
        Ray cluster address (``ray`` only; default ``RAY_ADDRESS``).
    """
    if name not in EXECUTORS:
        raise InputError(f"executor must be one of {', '.join(EXECUTORS)}, got {name!r}")
    if jobs is not None and int(jobs) < 1:
        raise InputError(f"jobs must be at least 1, got {jobs!r}")
    if address is not None and name != "ray":
        raise InputError(f"an address is for the ray executor, not {name!r}")
    if name == "local":
        return LocalExecutor()
    if name == "processes":
        return ProcessExecutor(jobs or os.cpu_count() or 1)
    return RayExecutor(jobs, address)


def progress_bar(total: int, desc: str, unit: str, quiet: bool) -> Any:
    """A tqdm bar on stderr, shown only on a terminal and when not quiet."""
    from tqdm import tqdm

    show = not quiet and sys.stderr.isatty()
    return tqdm(total=total, desc=desc, disable=not show, unit=unit, leave=False)


@contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold Ctrl-C and SIGTERM for the block, then deliver them (main thread only).

    Both are blocked in this thread and one that arrives meanwhile is recorded; after the
    block the recorded signals are raised again, to the handlers they had before. (The
    spawned workers do not inherit the mask: a spawned interpreter starts with none
    blocked, measured here. They ignore Ctrl-C from their initialiser on; the pool is
    built before the block, which the reliability tests need: built inside it, a Ctrl-C
    to the process group while the second worker started killed that worker about one
    time in three and hung the pool's shutdown on Python 3.11.)
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = (signal.SIGINT, signal.SIGTERM)
    caught: list[int] = []
    handlers = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in held}
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, set(held))
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for s, handler in handlers.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)


def _init_worker(parent: int) -> None:
    """Pool worker initialiser: one BLAS thread, Ctrl-C left to the parent, die with it.

    A worker whose parent is killed (SIGKILL included) exits as soon as the kernel
    reports the parent's end: a thread blocks on a pidfd of the parent (Linux 5.3+),
    which becomes readable when it exits. Where pidfds are missing, the thread polls
    every :data:`ORPHAN_POLL_S` for the re-parenting instead.
    """
    import signal
    import threading

    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        handle = os.pidfd_open(parent)
    except (AttributeError, OSError):
        handle = None
    if os.getppid() != parent:  # the parent died before the pidfd was opened
        os._exit(1)

    def watch() -> None:
        if handle is not None:
            import select

            select.select([handle], [], [])
        else:  # pragma: no cover - kernels before 5.3, other systems
            while os.getppid() == parent:
                time.sleep(ORPHAN_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="orphan-watch", daemon=True).start()
