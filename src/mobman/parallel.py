"""The one worker pool of mobman, and the signal handling of the command line.

``with worker_pool(jobs) as pool: ...`` gives a :class:`~concurrent.futures.ProcessPoolExecutor`
whose workers ignore Ctrl-C (the parent decides) and are terminated when the block is left
by an exception: Ctrl-C (``KeyboardInterrupt``), SIGTERM (:class:`Terminated`, raised by the
handler :func:`install_signal_handlers` installs) or an error. No worker is left running.

The pool is generic: it maps any picklable function and knows nothing of simulations
(callers pass their own ``initializer`` and the modules worth preloading). Everything
heavy is imported inside the functions, so the command line can import this module
first thing, before anything else, and install its handlers.

Why the signal handling is explicit (issue 13, item 6):

* A process started in the background by a non-interactive shell
  (``bash -c "mobman ... & wait"``) inherits SIGINT as *ignored*, and Python then installs
  no handler of its own: Ctrl-C would do nothing. :func:`install_signal_handlers` sets a
  handler whatever it inherited.
* The handler records the signal before it raises (:func:`received`), so even a
  third-party ``except Exception`` or ``except BaseException`` that swallows the
  exception cannot make the command finish as if nothing had happened: the CLI checks
  the record at the end.
* Starting workers must not be cut in half. The forkserver that forks them imports its
  preload modules (seconds) before it starts ignoring SIGINT itself (a Ctrl-C to the
  process group in that window printed a traceback from it), and a parent interrupted
  while it waits for a worker's pid leaves that worker, forked later, waiting for work
  for ever. So :func:`worker_pool` starts the server and every worker with SIGINT and
  SIGTERM *deferred* (:func:`signals_deferred`): blocked in the kernel (the block is
  inherited by the server, which discards the pending SIGINT when it starts ignoring
  it; each worker unblocks both first thing) and, for a copy delivered to another
  thread, held back by the handler; the signal takes effect the moment the last worker
  has started, and the pool then stops them all.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor


class Terminated(BaseException):
    """SIGTERM arrived (raised by the handler of :func:`install_signal_handlers`).

    A ``BaseException``, like ``KeyboardInterrupt``, so ``except Exception`` blocks do
    not swallow it; the CLI turns it into exit status 143.
    """


_RECEIVED: list[int] = []
"""Signals the handlers received since :func:`install_signal_handlers`, in order."""

_DEFER = {"depth": 0, "pending": None}
"""How many :func:`signals_deferred` blocks are open, and the signal held back meanwhile."""

_DEFERRED_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})


def _exception_for(signum: int) -> BaseException:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _on_signal(signum: int, frame) -> None:
    """Record the signal; raise for the first one only.

    A second Ctrl-C while the first one's clean-up runs (stopping the workers, removing
    temporaries) is recorded but does not raise: an exception in the middle of the
    clean-up would be what leaves a worker or a temporary file behind.
    """
    first = not _RECEIVED
    _RECEIVED.append(signum)
    if not first:
        return
    if _DEFER["depth"]:
        _DEFER["pending"] = signum  # raised when the deferring block ends
        return
    raise _exception_for(signum)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the block; what arrived takes effect at its end.

    Both are blocked in the kernel for this thread (the block is inherited by processes
    started inside, through fork and exec) and, for a signal delivered to another thread,
    held back by the handler of :func:`install_signal_handlers`. At the end of the block
    the held-back signal raises ``KeyboardInterrupt`` or :class:`Terminated`.

    Yields
    ------
    None

    Raises
    ------
    KeyboardInterrupt, Terminated
        At the end of the block, for a signal that arrived during it.
    """
    main = threading.current_thread() is threading.main_thread()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _DEFERRED_SIGNALS) if main else None
    _DEFER["depth"] += 1
    try:
        yield
    finally:
        _DEFER["depth"] -= 1
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a blocked signal is handled here
        pending = _DEFER["pending"]
        if pending is not None and not _DEFER["depth"]:
            _DEFER["pending"] = None
            raise _exception_for(pending)


def install_signal_handlers() -> dict[int, object]:
    """Turn SIGINT into ``KeyboardInterrupt`` and SIGTERM into :class:`Terminated`.

    Installed whatever the process inherited, including an ignored SIGINT (a background
    job of a non-interactive shell). Clears the record of :func:`received`. Does nothing
    outside the main thread (a :mod:`signal` rule).

    Returns
    -------
    dict of int to object
        The previous handlers (``signal.signal``'s values), for :func:`restore_signal_handlers`;
        empty when nothing was installed.
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    _RECEIVED.clear()
    return {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}


def restore_signal_handlers(previous: dict[int, object]) -> None:
    """Put back the handlers :func:`install_signal_handlers` replaced.

    Parameters
    ----------
    previous : dict of int to object
        What :func:`install_signal_handlers` returned.
    """
    for sig, handler in previous.items():
        signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


def install_sigterm_handler() -> None:
    """Turn SIGTERM into :class:`Terminated` in this (main) process (kept for callers of 0.1).

    Must be called from the main thread (a :mod:`signal` rule).
    """
    signal.signal(signal.SIGTERM, _on_signal)


def received() -> tuple[int, ...]:
    """The signals received since :func:`install_signal_handlers` (first one first).

    Returns
    -------
    tuple of int
        Signal numbers; empty when none arrived.
    """
    return tuple(_RECEIVED)


def _ignore_interrupts(initializer: Callable | None, initargs: tuple) -> None:
    """A worker's start: ignore Ctrl-C (the parent handles it and stops us), die on SIGTERM.

    Both are then unblocked: the forkserver was started with them blocked and the mask
    is inherited by every process it forks (a SIGTERM of :func:`stop_workers` that came
    meanwhile is delivered now).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _DEFERRED_SIGNALS)
    if initializer is not None:
        initializer(*initargs)


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and kill the workers.

    The workers are listed *before* the pool is shut down (``shutdown`` forgets them) and
    killed with SIGKILL: a worker's SIGTERM disposition is the default (death without
    clean-up) anyway, and a worker still starting has SIGTERM blocked, so SIGTERM could
    reach it only once it had started on a task of a parent that is gone. A temporary
    file a killed worker leaves is removed by :func:`mobman.io.sweep_temporaries`.

    Parameters
    ----------
    pool : concurrent.futures.ProcessPoolExecutor
        The pool to stop.
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        with contextlib.suppress(Exception):
            p.kill()
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(timeout=5)
    # Wait for the pool's manager thread too: with its workers dead it notices the broken
    # pool and closes its wake-up pipe. If the interpreter exited meanwhile, CPython 3.11's
    # atexit hook (concurrent.futures.process._python_exit) could test "not closed" just
    # before that close and then write to the closed pipe: "Exception ignored ... OSError:
    # [Errno 9] Bad file descriptor" on stderr after mobman's one-line error (seen in CI).
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        with contextlib.suppress(Exception):
            manager.join(timeout=5)


def _forkserver_context(preload: Iterable[str]):
    """The ``forkserver`` start method, with ``preload`` imported once by the server.

    A worker is forked from a clean server process, never from a parent that may already
    run threads (numba's parallel kernels, BLAS): forking such a process can leave a lock
    held for ever in the child (seen: workers stuck in a futex after the parent had run a
    compiled batch).

    Parameters
    ----------
    preload : iterable of str
        Modules the server imports before it forks workers (only effective when the
        server is not running yet).

    Returns
    -------
    multiprocessing.context.BaseContext
        The forkserver context.
    """
    import multiprocessing as mp

    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    return ctx


def _start_workers(pool: ProcessPoolExecutor, jobs: int) -> None:
    """Start the server (if needed) and all ``jobs`` workers now, not on first submit.

    Called inside :func:`signals_deferred`, so a signal can only land once every worker
    is known to the pool (and so is stopped by :func:`stop_workers`). A Python whose
    executor lacks the (private) spawning method starts its workers on demand instead.
    """
    from multiprocessing import forkserver, resource_tracker

    resource_tracker.ensure_running()
    if threading.current_thread() is threading.main_thread():
        # the tracker's start ends with an unconditional SIG_UNBLOCK of SIGINT and SIGTERM
        # (CPython's resource_tracker): block them again, so the server inherits the block
        signal.pthread_sigmask(signal.SIG_BLOCK, _DEFERRED_SIGNALS)
    forkserver.ensure_running()
    spawn = getattr(pool, "_spawn_process", None)
    procs = getattr(pool, "_processes", None)
    if spawn is None or procs is None:
        return
    while len(procs) < jobs:
        spawn()


@contextlib.contextmanager
def worker_pool(jobs: int, *, initializer: Callable | None = None, initargs: tuple = (),
                preload: Iterable[str] = ()) -> Iterator[ProcessPoolExecutor]:
    """Give a process pool whose workers ignore Ctrl-C and stop with the block.

    Every worker is started before the block runs, with signals deferred (see the module
    docstring). Left normally, the pool is shut down waiting for its work; left by any
    exception (``KeyboardInterrupt``, :class:`Terminated`, an error), including one
    raised while it waits, the pending work is cancelled and the workers terminated
    (:func:`stop_workers`) before the exception propagates.

    Parameters
    ----------
    jobs : int
        Number of worker processes, >= 1.
    initializer : callable, optional
        Called in each worker after its signal dispositions are set (picklable by
        reference: a module-level function).
    initargs : tuple, optional
        Arguments of ``initializer``.
    preload : iterable of str, optional
        Modules the forkserver imports once for every worker (e.g. the module of the
        mapped function).

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor
        The pool.
    """
    from concurrent.futures import ProcessPoolExecutor

    pool = None
    try:
        with signals_deferred():
            pool = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_interrupts,
                                       initargs=(initializer, tuple(initargs)),
                                       mp_context=_forkserver_context(preload))
            _start_workers(pool, jobs)
        yield pool
        pool.shutdown(wait=True)
    except BaseException:
        if pool is not None:
            stop_workers(pool)
        raise
