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
* The forkserver that forks the workers imports its preload modules (seconds) before it
  starts ignoring SIGINT itself; a Ctrl-C to the process group in that window printed a
  traceback from it. It is therefore started with SIGINT *blocked*
  (:func:`_start_forkserver`); the pending signal is discarded when the server sets
  SIGINT to ignored, and the parent receives its own copy as soon as it unblocks.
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


def _on_signal(signum: int, frame) -> None:  # noqa: ARG001
    """Record the signal; raise for the first one only.

    A second Ctrl-C while the first one's clean-up runs (stopping the workers, removing
    temporaries) is recorded but does not raise: an exception in the middle of the
    clean-up would be what leaves a worker or a temporary file behind.
    """
    first = not _RECEIVED
    _RECEIVED.append(signum)
    if not first:
        return
    if signum == signal.SIGTERM:
        raise Terminated()
    raise KeyboardInterrupt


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

    SIGINT is also unblocked: the forkserver was started with it blocked and the mask is
    inherited by every process it forks.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if initializer is not None:
        initializer(*initargs)


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and terminate the running workers.

    Each worker is sent SIGTERM, waited for up to 5 s, then killed.

    Parameters
    ----------
    pool : concurrent.futures.ProcessPoolExecutor
        The pool to stop.
    """
    pool.shutdown(wait=False, cancel_futures=True)
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(timeout=5)
            if p.is_alive():
                p.kill()


def _start_forkserver(preload: Iterable[str]):
    """Start the ``forkserver`` (if it is not running) with SIGINT blocked; return its context.

    A worker is forked from a clean server process, never from a parent that may already
    run threads (numba's parallel kernels, BLAS): forking such a process can leave a lock
    held for ever in the child (seen: workers stuck in a futex after the parent had run a
    compiled batch). The server imports ``preload`` once, so each worker starts with them.

    Parameters
    ----------
    preload : iterable of str
        Modules the server imports before it forks workers (only effective when this
        call starts the server).

    Returns
    -------
    multiprocessing.context.BaseContext
        The forkserver context.
    """
    import multiprocessing as mp
    from multiprocessing import forkserver

    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    # The mask is inherited through fork and exec: the server imports its preload with
    # SIGINT pending rather than raised, then ignores it. SIGTERM stays deliverable (the
    # workers, forked from the server, must die on stop_workers' SIGTERM).
    main = threading.current_thread() is threading.main_thread()
    if main:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        forkserver.ensure_running()
    finally:
        if main:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a pending Ctrl-C is raised here
    return ctx


@contextlib.contextmanager
def worker_pool(jobs: int, *, initializer: Callable | None = None, initargs: tuple = (),
                preload: Iterable[str] = ()) -> Iterator[ProcessPoolExecutor]:
    """Give a process pool whose workers ignore Ctrl-C and stop with the block.

    Left normally, the pool is shut down waiting for its work; left by any exception
    (``KeyboardInterrupt``, :class:`Terminated`, an error) the pending work is cancelled
    and the workers terminated (:func:`stop_workers`) before the exception propagates.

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

    ctx = _start_forkserver(preload)
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_interrupts,
                               initargs=(initializer, tuple(initargs)), mp_context=ctx)
    try:
        yield pool
    except BaseException:
        stop_workers(pool)
        raise
    else:
        pool.shutdown(wait=True)
