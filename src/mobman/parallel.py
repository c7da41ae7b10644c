"""Worker processes that stop with the command (style pattern 15).

``with worker_pool(jobs) as pool: ...`` gives a :class:`~concurrent.futures.ProcessPoolExecutor`
whose workers ignore Ctrl-C (the parent decides) and are terminated when the block is left
by an exception: Ctrl-C (``KeyboardInterrupt``), SIGTERM (:class:`Terminated`, raised by the
handler :func:`install_sigterm_handler` installs) or an error. No worker is left running.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor


class Terminated(BaseException):
    """SIGTERM arrived (raised by the handler of :func:`install_sigterm_handler`).

    A ``BaseException``, like ``KeyboardInterrupt``, so ``except Exception`` blocks do
    not swallow it; the CLI turns it into exit status 143.
    """


def _raise_terminated(signum, frame):  # noqa: ARG001
    raise Terminated()


def install_sigterm_handler() -> None:
    """Turn SIGTERM into :class:`Terminated` in this (main) process.

    Must be called from the main thread (a :mod:`signal` rule).
    """
    signal.signal(signal.SIGTERM, _raise_terminated)


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    import mobman.simulation

    mobman.simulation.QUIET_NOTES = True  # the parent prints the results' notes once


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


def _context():
    """The ``forkserver`` start method: a worker is forked from a clean server process,
    never from a parent that may already run threads (numba's parallel kernels, BLAS);
    forking such a process can leave a lock held for ever in the child (seen: workers
    stuck in a futex after the parent had run a compiled batch).

    Returns
    -------
    multiprocessing.context.BaseContext
        The context, with mobman's modules preloaded in the server.
    """
    import multiprocessing as mp

    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["mobman.simulation", "mobman.scenario", "mobman.runner"])
    return ctx


@contextlib.contextmanager
def worker_pool(jobs: int) -> Iterator[ProcessPoolExecutor]:
    """Give a process pool whose workers ignore Ctrl-C and stop with the block.

    Left normally, the pool is shut down waiting for its work; left by any exception
    (``KeyboardInterrupt``, :class:`Terminated`, an error) the pending work is cancelled
    and the workers terminated (:func:`stop_workers`) before the exception propagates.

    Parameters
    ----------
    jobs : int
        Number of worker processes.

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor
        The pool.
    """
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init, mp_context=_context())
    try:
        yield pool
    except BaseException:
        stop_workers(pool)
        raise
    else:
        pool.shutdown(wait=True)
