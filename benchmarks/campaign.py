"""Campaign throughput benchmark: prints a table (no test asserts a time).

    python benchmarks/campaign.py [--samples 1000 10000] [--modes local1 local2 cluster2]

Each row is the packaged ``paper_uncertainty`` spec (three controllers, 20 s, 0.01 s
control: 2,000 scenario-steps per run) with ``--samples`` samples, run in a fresh
process: ``local1`` in that process (no pool; the compiled kernel's threads on every
core: the default of ``mobman campaign run``), ``local2`` two worker processes (one
thread each, ``--jobs 2``), ``cluster2`` a two-worker ``dask.distributed.LocalCluster``
(one thread each; its start-up counts). Columns: wall time of the run (creating the folder,
design and every chunk through the manifest; the compiled kernel loaded from its cache),
samples/s, scenario-steps/s (runs x 2,000, the nominal count) and the steps actually
simulated per second (a failed sample stops at its failure time), the peak RSS of the driving
process (``resource.getrusage``) and the peak of the summed RSS of it and every process
it started (workers, fork server, Dask scheduler and nannies; psutil, sampled at 5 Hz).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


class _TreeRSS:
    """Peak of the summed RSS of this process and all its descendants (workers, the fork
    server's children, Dask nannies), sampled every 0.2 s (psutil; 0 without it)."""

    def __init__(self) -> None:
        import threading

        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        try:
            import psutil
        except ImportError:
            return
        me = psutil.Process()
        while not self._stop.wait(0.2):
            total = 0
            for p in [me, *me.children(recursive=True)]:
                try:
                    total += p.memory_info().rss
                except psutil.Error:
                    pass
            self.peak = max(self.peak, total)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def _one(mode: str, samples: int, out: Path) -> dict:
    import mobman.campaign as mc
    from mobman.campaign.storage import read_rows

    text = mc.example_spec().read_text().replace("samples = 10000", f"samples = {samples}")
    spec_path = out.parent / "spec.toml"
    spec_path.write_text(text)
    spec = mc.load_campaign(spec_path)
    cluster = None
    scheduler = None
    t_cluster = time.perf_counter()
    if mode == "cluster2":
        from distributed import LocalCluster

        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        scheduler = cluster.scheduler_address
    jobs = {"local1": 1, "local2": 2, "cluster2": None}[mode]
    with _TreeRSS() as tree:
        t0 = t_cluster  # the cluster's start-up counts
        mc.create_campaign(spec, spec.data, out, jobs=jobs or 2)
        summary = mc.execute(out, jobs=jobs, scheduler=scheduler, progress=False)
        wall = time.perf_counter() - t0
    if cluster is not None:
        cluster.close()
    runs = summary.rows
    steps = round(spec.horizon / spec.control_period)
    done = read_rows(out, columns=["success", "failed_at_s"])
    t_end = done["failed_at_s"].where(~done["success"], spec.horizon).to_numpy(float)
    simulated = float((t_end / spec.control_period).sum())
    return {
        "mode": mode, "samples": samples, "configs": len(spec.configs), "runs": runs,
        "failures": summary.failures,
        "wall_s": wall, "samples_per_s": samples / wall, "steps_per_s": runs * steps / wall,
        "simulated_steps_per_s": simulated / wall,
        "rss_parent_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rss_tree_mib": tree.peak / 2**20,
        "backend": ",".join(sorted(set(read_rows(out, columns=["backend"])["backend"]))),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/campaign.py",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--modes", nargs="+", default=["local1", "local2", "cluster2"],
                    choices=["local1", "local2", "cluster2"])
    ap.add_argument("--one", nargs=3, metavar=("MODE", "SAMPLES", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        mode, n, out = args.one
        print(json.dumps(_one(mode, int(n), Path(out))))
        return 0
    cpu = platform.processor()
    if Path("/proc/cpuinfo").exists():
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        names = [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    print(f"# campaign benchmark: {cpu}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    print("| samples | mode | runs | failed | wall (s) | samples/s "
          "| scenario-steps/s nominal / simulated "
          "| peak RSS driver / all processes (MiB) | backend |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in args.samples:
        for mode in args.modes:
            with tempfile.TemporaryDirectory() as tmp:
                r = subprocess.run([sys.executable, __file__, "--one", mode, str(n),
                                    str(Path(tmp) / "run")],
                                   capture_output=True, text=True, check=False)
                if r.returncode != 0:
                    why = r.stderr.strip().splitlines()[-1] if r.stderr else r.returncode
                    print(f"| {n} | {mode} | failed: {why} |")
                    continue
                d = json.loads(r.stdout.strip().splitlines()[-1])
                print(f"| {n} | {mode} | {d['runs']} | {d['failures']} | {d['wall_s']:.1f} "
                      f"| {d['samples_per_s']:,.0f} "
                      f"| {d['steps_per_s']:.2e} / {d['simulated_steps_per_s']:.2e} "
                      f"| {d['rss_parent_mib']:.0f} / {d['rss_tree_mib']:.0f} | {d['backend']} |",
                      flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
