"""Campaign tasks on a Dask cluster (``mobman campaign run --scheduler ADDRESS``).

The driver submits every missing task to the scheduler and stores each result as it
arrives, exactly as the local pool does (:func:`mobman.campaign.engine.execute`); a
worker lost too often leaves its tasks' parts missing, and ``resume`` runs them.
"""

from __future__ import annotations

from collections.abc import Callable

from mobman.campaign.errors import CampaignTaskError
from mobman.campaign.tasks import SpecPayload, Task, run_task
from mobman.errors import MissingExtraError, MobmanInputError


def check_scheduler(address: str) -> None:
    """Fail fast when ``distributed`` is missing or nothing listens at ``address``.

    Called before any folder is created, so a typo in the address costs nothing.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (or ``host:port``).

    Raises
    ------
    MissingExtraError
        ``distributed`` is not installed (the ``dask`` extra).
    MobmanInputError
        Nothing answers at a ``tcp://`` or ``tls://`` address (one line naming
        ``--scheduler``).
    """
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise MissingExtraError("distributed", "dask",
                                "--scheduler (running on a Dask cluster)") from None
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme in ("tcp", "tls") and parts.hostname and parts.port:
        try:
            socket.create_connection((parts.hostname, parts.port), timeout=5).close()
        except OSError as exc:
            raise MobmanInputError(f"--scheduler: nothing answers at {address!r} "
                                   f"({exc.strerror or exc})") from None


def dask_task(payload: SpecPayload, task: Task, seeds, values, traces, backend):
    """Entry point of a Dask worker: :func:`~mobman.campaign.tasks.run_task`, one thread."""
    return run_task(payload.build(), task, seeds, values, threads=1, traces=traces, backend=backend)


def run_on_cluster(address: str, payload: SpecPayload, todo: list[Task], seeds, values,
                   traces: int | None, backends: list[str],
                   collect: Callable[[Task, object], None]) -> None:
    """Run ``todo`` on the Dask scheduler at ``address``, storing each result as it arrives.

    Parameters
    ----------
    address : str
        The scheduler.
    payload : SpecPayload
        The spec, as workers rebuild it.
    todo : list of Task
        The missing tasks.
    seeds : numpy.ndarray, shape (nrows,)
        Every sample's seed.
    values : numpy.ndarray, shape (nrows, ntargets)
        Every sample's values.
    traces : int or None
        Decimation of the stored time series.
    backends : list of str
        The backend of each config.
    collect : callable
        ``collect(task, (rows, traces))`` stores a result (in the driver).

    Raises
    ------
    MobmanInputError
        The scheduler cannot be reached.
    CampaignTaskError
        A task failed on the cluster (e.g. its worker was lost more than twice); the
        parts stored so far are kept.
    """
    check_scheduler(address)
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout=30)
    except OSError as exc:
        raise MobmanInputError(f"--scheduler: cannot reach the Dask scheduler at {address!r}: "
                               f"{exc}") from None
    futures = {}
    try:
        for t in todo:
            s, v = seeds[t.start:t.stop], values[t.start:t.stop]
            fut = client.submit(dask_task, payload, t, s, v, traces, backends[t.config], pure=False,
                                retries=2, key=f"mobman-campaign-{payload.fingerprint}-{t.part}")
            futures[fut] = t
        for fut in as_completed(list(futures)):
            t = futures.pop(fut)
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker & co: the part stays out
                why = f"{type(exc).__name__}: {exc}"
                raise CampaignTaskError(f"task {t.part} failed on the cluster ({why}); completed "
                                        "parts are kept, continue with  mobman campaign "
                                        "resume") from None
            collect(t, result)
            fut.release()
    finally:
        if futures:
            client.cancel(list(futures), force=True)
        client.close()
