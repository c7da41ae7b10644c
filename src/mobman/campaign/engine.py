"""Running a campaign: chunks of samples through the batch simulator, on local processes
or a Dask cluster, every chunk's rows written atomically as soon as it is done.

One *task* is one chunk of samples (``chunk_size`` consecutive sample ids) for one
controller config. Its rows depend only on the samples' stored values and seeds, never on
the chunk it is in, the worker that ran it or the order of completion, so a campaign
gives the same rows with any chunk size, worker count or scheduler, and ``resume`` only
runs the tasks whose part file is missing.
"""

from __future__ import annotations

import functools
import inspect
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import numpy.typing as npt

from mobman.campaign import storage
from mobman.campaign.build import build_chunk, build_controller
from mobman.campaign.spec import CampaignSpec, parse_campaign
from mobman.errors import MissingExtraError, MobmanInputError

FloatArray = npt.NDArray[np.float64]

DEFAULT_MAX_CHUNK = 1024


class CampaignInterrupted(Exception):
    """Ctrl-C (``signum`` SIGINT, exit 130) or SIGTERM (exit 143) stopped the run; the
    completed parts are on disk and ``resume`` continues."""

    def __init__(self, signum: int, done: int, total: int) -> None:
        self.signum = signum
        self.exit_code = 128 + signum
        name = "interrupted" if signum == signal.SIGINT else "terminated"
        super().__init__(f"{name}: {done} of {total} tasks complete")


class CampaignTaskError(RuntimeError):
    """A task could not be computed (e.g. a Dask worker was lost too often)."""


@dataclass(frozen=True)
class Task:
    """Samples ``[start, stop)`` for controller config ``config`` (chunk ``chunk``)."""

    chunk: int
    config: int
    start: int
    stop: int

    @property
    def part(self) -> str:
        return storage.part_name(self.chunk, self.config)

    @property
    def size(self) -> int:
        return self.stop - self.start


@dataclass
class RunSummary:
    root: Path
    tasks_run: int
    tasks_total: int
    rows: int
    failures: int
    wall_s: float
    runs_per_s: float
    complete: bool
    extra: dict = field(default_factory=dict)


# --- the work of one task (runs in a worker) ------------------------------------------

def _metrics_of(res) -> dict[str, FloatArray]:
    metrics = getattr(res, "metrics", None)
    if metrics is not None:
        return {k: np.asarray(v, dtype=float) for k, v in metrics.items()}
    from mobman.metrics import summary_metrics  # simulators without record="metrics"

    rows = summary_metrics(res)
    skip = {"controller", "plant", "label", "success", "failed_at_s", "failure"}
    return {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0] if k not in skip}


def simulate_chunk(spec: CampaignSpec, inputs, config, *, record="metrics", threads: int | None = None,
                   backend: str = "auto"):
    """``mobman.simulate`` on one chunk for one controller config."""
    from mobman.simulation import simulate

    params = inspect.signature(simulate).parameters
    kw: dict = {"horizon": spec.horizon, "control_period": spec.control_period,
                "mode": spec.scenario.mode(spec.variant)}
    if "record" in params:
        kw["record"] = record
        if "backend" in params:
            kw["backend"] = backend
        if "threads" in params and threads is not None:
            kw["threads"] = threads
    return simulate(inputs.plant, build_controller(spec, config), inputs.reference, inputs.x0, **kw)


def _failure_names(codes: npt.NDArray) -> list[str]:
    from mobman.plants.base import Failure

    out = []
    for c in codes:
        c = int(c)
        try:
            out.append("" if c == 0 else Failure(c).name.lower())
        except ValueError:
            out.append(f"code {c}")
    return out


def rows_table(spec: CampaignSpec, config, samples, seeds, values, res, wall_s: float):
    """The Parquet rows of one task (one per sample)."""
    pa = storage.pyarrow()
    n = samples.size
    cols: dict[str, object] = {
        "sample": pa.array(samples, pa.int64()),
        "seed": pa.array(seeds, pa.uint64()),
        "config": pa.array(np.full(n, config.index), pa.int16()),
        "controller": pa.array([config.controller] * n, pa.string()),
        "config_label": pa.array([config.label] * n, pa.string()),
    }
    for j, name in enumerate(spec.targets):
        cols[name] = pa.array(values[:, j], pa.float64())
    code = np.asarray(res.failure).astype(np.int8)
    cols["success"] = pa.array(np.asarray(res.success, dtype=bool), pa.bool_())
    cols["failed_at_s"] = pa.array(np.asarray(res.failed_at_s, dtype=float), pa.float64())
    cols["failure"] = pa.array(_failure_names(code), pa.string())
    cols["failure_code"] = pa.array(code, pa.int8())
    cols["message"] = pa.array([str(m) for m in res.message], pa.string())
    for k, v in _metrics_of(res).items():
        cols[k] = pa.array(v, pa.float64())
    cols["backend"] = pa.array([str(getattr(res, "backend", "numpy"))] * n, pa.string())
    cols["wall_s"] = pa.array(np.full(n, wall_s / max(n, 1)), pa.float64())
    return pa.table(cols)


def traces_table(config, samples, res):
    """Long table of a decimated recording: one row per (sample, recorded time)."""
    pa = storage.pyarrow()
    from mobman.simulation import STATE_LABELS

    nb, nt = res.x.shape[0], res.t.size
    cols = {"sample": pa.array(np.repeat(samples, nt), pa.int64()),
            "config": pa.array(np.full(nb * nt, config.index), pa.int16()),
            "t": pa.array(np.tile(res.t, nb), pa.float64())}
    for i, name in enumerate(STATE_LABELS):
        cols[name] = pa.array(res.x[..., i].ravel(), pa.float64())
    for i, name in enumerate(("tau_right", "tau_left", "tau_1", "tau_2")):
        cols[name] = pa.array(res.tau[..., i].ravel(), pa.float64())
    return pa.table(cols)


def run_task(spec: CampaignSpec, task: Task, seeds, values, *, threads: int | None = None,
             traces: int | None = None, backend: str = "auto"):
    """Rows (and traces when asked) of one task: ``(rows, traces_or_None)`` Arrow tables."""
    config = spec.configs[task.config]
    samples = np.arange(task.start, task.stop, dtype=np.int64)
    t0 = time.perf_counter()
    inputs = build_chunk(spec, values, seeds)
    res = simulate_chunk(spec, inputs, config, record=traces if traces else "metrics", threads=threads,
                         backend=backend)
    wall = time.perf_counter() - t0
    rows = rows_table(spec, config, samples, seeds, values, res, wall)
    return rows, (traces_table(config, samples, res) if traces else None)


# --- rebuilding the spec inside a worker -----------------------------------------------

@dataclass(frozen=True)
class SpecPayload:
    """What a worker needs to rebuild the spec (small, picklable)."""

    data: dict
    base_text: str
    source: str
    spec_text: str
    fingerprint: str

    @classmethod
    def of(cls, spec: CampaignSpec, data: dict) -> SpecPayload:
        return cls(data, spec.base_text, spec.source, spec.spec_text, spec.fingerprint())

    def build(self) -> CampaignSpec:
        return _cached_spec(self)


@functools.lru_cache(maxsize=4)
def _spec_cache(fingerprint: str, blob: str, base_text: str, source: str, spec_text: str) -> CampaignSpec:
    return parse_campaign(json.loads(blob), source, base_text=base_text, spec_text=spec_text, check=False)


def _cached_spec(p: SpecPayload) -> CampaignSpec:
    # key order matters (it is the order of the design columns): never sort it
    return _spec_cache(p.fingerprint, json.dumps(p.data), p.base_text, p.source, p.spec_text)


def _worker_init() -> None:
    """Local pool workers: Ctrl-C is the parent's business; die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:  # pragma: no cover
            pass


def _pool_task(payload: SpecPayload, task: Task, seeds, values, threads, traces, backend):
    return run_task(payload.build(), task, seeds, values, threads=threads, traces=traces, backend=backend)


# --- the driver --------------------------------------------------------------------------

def plan_tasks(nrows: int, nconfigs: int, chunk_size: int) -> list[Task]:
    tasks = []
    for c, start in enumerate(range(0, nrows, chunk_size)):
        stop = min(start + chunk_size, nrows)
        for k in range(nconfigs):
            tasks.append(Task(c, k, start, stop))
    return tasks


def default_chunk_size(nrows: int, workers: int) -> int:
    """About four tasks per worker and config, at most :data:`DEFAULT_MAX_CHUNK` samples."""
    return max(1, min(DEFAULT_MAX_CHUNK, math.ceil(nrows / (4 * max(1, workers)))))


def create_campaign(spec: CampaignSpec, data: dict, root: Path, *, chunk_size: int | None = None,
                    jobs: int | None = None, traces: int | None = None, backend: str = "auto") -> dict:
    """Write ``campaign.json`` and ``design.parquet`` into a new folder ``root``."""
    root = Path(root)
    if (root / storage.CAMPAIGN_FILE).exists():
        raise MobmanInputError(f"{root} already holds a campaign; continue it with  mobman campaign resume {root}")
    pa = storage.pyarrow()
    design = getattr(spec, "_design", None)
    if design is None:
        from mobman.campaign.design import make_design

        design = make_design(spec)
    nrows = len(design)
    if chunk_size is not None and chunk_size < 1:
        raise MobmanInputError(f"chunk size must be >= 1, got {chunk_size}")
    if traces is not None and traces < 1:
        raise MobmanInputError(f"traces must be >= 1 control steps, got {traces}")
    chunk = chunk_size or default_chunk_size(nrows, jobs or os.cpu_count() or 1)
    cols = {"sample": pa.array(design.sample, pa.int64()), "seed": pa.array(design.seed, pa.uint64())}
    for j, name in enumerate(design.targets):
        cols[name] = pa.array(design.values[:, j], pa.float64())
    root.mkdir(parents=True, exist_ok=True)
    storage.write_table(root / storage.DESIGN_FILE, pa.table(cols))
    meta = {
        "format": storage.FORMAT_VERSION,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "fingerprint": spec.fingerprint(),
        "source": spec.source,
        "spec_text": spec.spec_text,
        "spec_data": data,
        "base_text": spec.base_text,
        "rows_per_config": nrows,
        "chunk_size": chunk,
        "traces": traces,
        "backend": backend,
        "mobman_version": _version(),
        **{k: v for k, v in spec.describe().items() if k not in ("rows_per_config",)},
    }
    storage.write_json(root / storage.CAMPAIGN_FILE, meta)
    return meta


def _version() -> str:
    from mobman import __version__

    return __version__


def open_campaign(root: Path) -> tuple[CampaignSpec, dict]:
    """The spec of an existing campaign folder (from its own copies of spec and base)."""
    meta = storage.check_campaign_dir(root)
    spec = parse_campaign(meta["spec_data"], meta["source"], base_text=meta["base_text"],
                          spec_text=meta["spec_text"], check=False)
    if spec.fingerprint() != meta["fingerprint"]:
        raise MobmanInputError(f"{root}/{storage.CAMPAIGN_FILE}: fingerprint does not match its spec")
    return spec, meta


def _design_arrays(root: Path, spec: CampaignSpec):
    df = storage.read_design(root)
    seeds = df["seed"].to_numpy(dtype=np.uint64)
    values = df[list(spec.targets)].to_numpy(dtype=float) if spec.targets else np.empty((len(df), 0))
    return seeds, np.ascontiguousarray(values)


def execute(root: Path, *, jobs: int | None = None, scheduler: str | None = None, progress: bool = True,
            on_task_done: Callable[[Task], None] | None = None) -> RunSummary:
    """Run every task of the campaign in ``root`` whose part file is missing, then write
    the manifest. Ctrl-C / SIGTERM raise :class:`CampaignInterrupted` after stopping the
    workers; what was complete stays on disk."""
    root = Path(root)
    spec, meta = open_campaign(root)
    storage.clean_temporaries(root)
    nrows = meta["rows_per_config"]
    all_tasks = plan_tasks(nrows, len(spec.configs), meta["chunk_size"])
    done = storage.completed_parts(root)
    todo = [t for t in all_tasks if t.part not in done]
    seeds, values = _design_arrays(root, spec)
    traces = meta.get("traces")
    backend = meta.get("backend", "auto")
    payload = SpecPayload.of(spec, meta["spec_data"])
    t0 = time.perf_counter()
    failures_before = _count_failures(root) if done else 0
    reporter = _Progress(len(all_tasks) - len(todo), len(all_tasks), sum(t.size for t in all_tasks if t.part in done),
                         nrows, len(spec.configs), failures_before, show=progress)
    written = 0

    def collect(task: Task, result) -> None:
        nonlocal written
        rows, tr = result
        if tr is not None:
            storage.write_table(root / storage.TRACES_DIR / task.part, tr)
        storage.write_table(root / storage.ROWS_DIR / task.part, rows)
        written += 1
        reporter.advance(task.size, int(rows.num_rows - sum(rows.column("success").to_pylist())))
        if on_task_done is not None:
            on_task_done(task)

    old_term = signal.getsignal(signal.SIGTERM)

    def on_term(signum, frame):
        raise _Signal(signal.SIGTERM)

    signal.signal(signal.SIGTERM, on_term)
    try:
        with reporter:
            try:
                if scheduler is not None:
                    _run_dask(scheduler, payload, todo, seeds, values, traces, backend, collect)
                else:
                    _run_local(jobs, payload, spec, todo, seeds, values, traces, backend, collect)
            except KeyboardInterrupt:
                raise _Signal(signal.SIGINT) from None
    except _Signal as sig:
        raise CampaignInterrupted(sig.signum, len(all_tasks) - len(todo) + written, len(all_tasks)) from None
    finally:
        signal.signal(signal.SIGTERM, old_term)
    wall = time.perf_counter() - t0
    manifest = finalize(root, spec, meta, all_tasks, wall)
    return RunSummary(root, len(todo), len(all_tasks), manifest["rows"], manifest["failures"], wall,
                      (sum(t.size for t in todo) / wall) if wall > 0 else float("nan"), True,
                      {"manifest": manifest})


class _Signal(BaseException):
    def __init__(self, signum: int) -> None:
        self.signum = signum


def _count_failures(root: Path) -> int:
    try:
        df = storage.read_rows(root, columns=["success"])
    except MobmanInputError:
        return 0
    return int((~df["success"]).sum())


def finalize(root: Path, spec: CampaignSpec, meta: dict, all_tasks: list[Task], wall: float) -> dict:
    """Check every part is there with the right rows and write ``manifest.json`` last."""
    pa = storage.pyarrow()
    parts, rows, failures, compute = [], 0, 0, 0.0
    for t in all_tasks:
        path = root / storage.ROWS_DIR / t.part
        tab = pa.parquet.read_table(path, columns=["sample", "success", "wall_s"])
        if tab.num_rows != t.size or tab.column("sample").to_pylist() != list(range(t.start, t.stop)):
            raise CampaignTaskError(f"{path}: expected samples {t.start}..{t.stop - 1}, found {tab.num_rows} rows")
        ok = tab.column("success").to_pylist()
        failures += len(ok) - sum(ok)
        compute += float(np.sum(tab.column("wall_s").to_numpy()))
        rows += tab.num_rows
        parts.append({"file": f"{storage.ROWS_DIR}/{t.part}", "rows": tab.num_rows})
    manifest = {
        "format": storage.FORMAT_VERSION,
        "complete": True,
        "fingerprint": meta["fingerprint"],
        "finished": datetime.now(UTC).isoformat(timespec="seconds"),
        "rows": rows,
        "configs": len(spec.configs),
        "rows_per_config": meta["rows_per_config"],
        "failures": failures,
        "compute_s": compute,
        "last_session_wall_s": wall,
        "parts": parts,
    }
    storage.write_json(root / storage.MANIFEST_FILE, manifest)
    return manifest


def compiled_in_process(spec: CampaignSpec, backend: str, seeds, values) -> bool:
    """Whether every config of the campaign runs on the compiled backend: then the
    default is one process whose kernel threads use every core (no worker start-up, one
    copy of the simulator in memory), else a pool of one process per core."""
    if backend == "numpy" or not len(seeds):
        return False
    try:
        from mobman import kernel

        if not kernel.available():
            return False
        inputs = build_chunk(spec, values[:1], seeds[:1])
        return all(kernel.unsupported_reason(inputs.plant, build_controller(spec, c), inputs.reference,
                                             spec.scenario.mode(spec.variant)) is None for c in spec.configs)
    except Exception:  # noqa: BLE001 - any doubt: the process pool, which always works
        return False


def _run_local(jobs, payload, spec, todo, seeds, values, traces, backend, collect) -> None:
    if jobs is None and compiled_in_process(spec, backend, seeds, values):
        jobs = 1  # the compiled kernel's threads take every core
    jobs = jobs or os.cpu_count() or 1
    if jobs <= 1 or len(todo) <= 1:
        for t in todo:
            collect(t, run_task(spec, t, seeds[t.start:t.stop], values[t.start:t.stop], traces=traces,
                                backend=backend))
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    threads = max(1, (os.cpu_count() or 1) // jobs)
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=_mp_context(), initializer=_worker_init)
    pending = {}
    try:
        queue = list(todo)
        limit = 2 * jobs  # bounded in flight: memory is bounded by the chunks being run

        def submit() -> None:
            while queue and len(pending) < limit:
                t = queue.pop(0)
                pending[pool.submit(_pool_task, payload, t, seeds[t.start:t.stop], values[t.start:t.stop],
                                    threads, traces, backend)] = t

        submit()
        while pending:
            finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in finished:
                t = pending.pop(fut)
                collect(t, fut.result())
            submit()
    except BaseException:
        _kill_pool(pool)
        raise
    else:
        pool.shutdown(wait=True)


def _mp_context():
    """Workers are forked from a fork server that has imported the simulator once (no
    simulation ever ran in it, so no compiled-code thread pool is forked); ``spawn``
    where there is no fork server."""
    import multiprocessing as mp

    try:
        ctx = mp.get_context("forkserver")
    except ValueError:  # pragma: no cover - platforms without fork
        return mp.get_context("spawn")
    ctx.set_forkserver_preload(["mobman.campaign.engine", "mobman.simulation", "mobman.plants.paper",
                                "pyarrow", "pyarrow.parquet"])
    return ctx


def _kill_pool(pool) -> None:
    """Stop a process pool now: cancel what is queued, terminate what runs."""
    procs = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


def _dask_task(payload: SpecPayload, task: Task, seeds, values, traces, backend):
    return run_task(payload.build(), task, seeds, values, threads=1, traces=traces, backend=backend)


def check_scheduler(address: str) -> None:
    """Fail fast, with one line, when ``distributed`` is missing or nothing listens at a
    ``tcp://host:port`` scheduler address (before any folder is created)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise MissingExtraError("distributed", "dask", "--scheduler (running on a Dask cluster)") from None
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme in ("tcp", "tls") and parts.hostname and parts.port:
        try:
            socket.create_connection((parts.hostname, parts.port), timeout=5).close()
        except OSError as exc:
            raise MobmanInputError(f"--scheduler: nothing answers at {address!r} ({exc.strerror or exc})") from None


def _run_dask(address: str, payload, todo, seeds, values, traces, backend, collect) -> None:
    check_scheduler(address)
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout=30)
    except OSError as exc:
        raise MobmanInputError(f"--scheduler: cannot reach the Dask scheduler at {address!r}: {exc}") from None
    futures = {}
    try:
        for t in todo:
            fut = client.submit(_dask_task, payload, t, seeds[t.start:t.stop], values[t.start:t.stop], traces, backend,
                                key=f"mobman-campaign-{payload.fingerprint}-{t.part}", pure=False, retries=2)
            futures[fut] = t
        for fut in as_completed(list(futures)):
            t = futures.pop(fut)
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker and friends: the part stays missing
                raise CampaignTaskError(f"task {t.part} failed on the cluster ({type(exc).__name__}: {exc}); "
                                        "completed parts are kept, continue with  mobman campaign resume") from None
            collect(t, result)
            fut.release()
    finally:
        if futures:
            client.cancel(list(futures), force=True)
        client.close()


# --- progress ----------------------------------------------------------------------------

class _Progress:
    """samples done, samples/s, failures so far and ETA (rich, on stderr)."""

    def __init__(self, tasks_done: int, tasks_total: int, runs_done: int, nrows: int, nconfigs: int,
                 failures: int, *, show: bool) -> None:
        self.total_runs = nrows * nconfigs
        self.done_runs = 0
        self.base_runs = runs_done
        self.failures = failures
        self.show = show
        self.nconfigs = nconfigs
        self._bar = None
        self._t0 = time.perf_counter()
        self._tasks_done = tasks_done
        self._tasks_total = tasks_total

    def __enter__(self):
        if self.show:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self._bar = Progress(
                TextColumn("campaign"), BarColumn(),
                TextColumn("{task.fields[runs]}"), TextColumn("{task.fields[rate]}"),
                TextColumn("{task.fields[fail]}"), TextColumn("ETA"), TimeRemainingColumn(),
                console=Console(stderr=True), transient=False,
            )
            self._bar.__enter__()
            self._id = self._bar.add_task("runs", total=self._tasks_total, completed=self._tasks_done,
                                          runs="", rate="", fail="")
            self._refresh()
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)

    def advance(self, samples: int, failures: int) -> None:
        self.done_runs += samples
        self.failures += failures
        self._tasks_done += 1
        if self._bar is not None:
            self._refresh()

    def _refresh(self) -> None:
        el = time.perf_counter() - self._t0
        rate = self.done_runs / el if el > 0 and self.done_runs else 0.0
        self._bar.update(
            self._id, completed=self._tasks_done,
            runs=f"{(self.base_runs + self.done_runs) / self.nconfigs:,.0f}/{self.total_runs / self.nconfigs:,.0f} samples",
            rate=f"{rate / self.nconfigs:,.0f} samples/s ({rate:,.0f} runs/s)",
            fail=f"{self.failures} failed",
        )
