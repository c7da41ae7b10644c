"""Time series of chosen samples for the explorer page, re-simulated from their seeds.

A campaign stores one row of metrics per sample, not its time series. The page carries
the series of a few samples (the worst ones): they are rebuilt from the design's stored
values and seeds and simulated with ``record="full"`` on the backend the campaign's rows
record (the compiled loop when the campaign ran on it), the calls
:func:`mobman.campaign.replay.replay_sample` makes, but all chosen samples of a config in
one batch (a sample's numbers do not depend on the batch it runs in: the campaign's
chunks and replay's batch of one agree bit for bit). Each series is decimated to at most
``max_points`` instants so that the page stays small.

Series per sample and config (:data:`SERIES`): the distance of C to its reference (m),
the heading error ``e3`` (rad), the two link tracking errors (rad) and the four applied
torques (N m); NaN after a failure.
"""

from __future__ import annotations

import math

import numpy as np

from mobman.campaign.build import build_chunk
from mobman.campaign.tasks import simulate_chunk
from mobman.metrics import heading_error, link_error, xy_distance

SERIES = (
    ("xy", "distance of C to its reference", "m"),
    ("heading", "heading error e3", "rad"),
    ("link1", "link 1 error", "rad"),
    ("link2", "link 2 error", "rad"),
    ("tau_right", "right wheel torque", "N m"),
    ("tau_left", "left wheel torque", "N m"),
    ("tau_1", "joint 1 torque", "N m"),
    ("tau_2", "joint 2 torque", "N m"),
)
"""Key, description and unit of each stored series."""


def _stride(nt: int, max_points: int) -> int:
    """Every how many recorded instants one is kept (at most ``max_points`` kept)."""
    return max(1, math.ceil(nt / max(max_points, 1)))


def _series_of(res, b: int, keep: slice) -> dict[str, np.ndarray]:
    """The :data:`SERIES` of batch member ``b`` of ``res`` at the instants ``keep``."""
    xy = xy_distance(res)
    head = heading_error(res)
    out = {
        "xy": xy[b if xy.shape[0] > 1 else 0, keep],
        "heading": head[b if head.shape[0] > 1 else 0, keep],
    }
    for j in (0, 1):
        e = link_error(res, j)
        out[f"link{j + 1}"] = e[b if e.shape[0] > 1 else 0, keep]
    for k, (key, _, _) in enumerate(SERIES[4:]):
        out[key] = res.tau[b, keep, k]
    return out


def simulate_series(spec, meta: dict, seeds, values, samples: list[int], configs,
                    max_points: int = 400) -> dict:
    """Simulate ``samples`` under each config with full recording; decimated series.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    meta : dict
        Its ``campaign.json`` (the backend of every config).
    seeds : ndarray of uint64, shape (nsamples,)
        The design's seeds.
    values : ndarray, shape (nsamples, ntargets)
        The design's sampled values.
    samples : list of int
        Sample ids to simulate.
    configs : list of ControllerConfig
        The configs.
    max_points : int, optional
        Most instants kept per series (every ``ceil(nt / max_points)``-th).

    Returns
    -------
    dict
        ``{"t": (nkeep,) s, "stride": int, "backends": {config: backend},
        "samples": {sample: {config: {key: (nkeep,)}}}}``; empty ``samples`` when none.
    """
    out: dict = {"t": np.zeros(0), "stride": 1, "backends": {}, "samples": {}}
    if not samples:
        return out
    idx = np.asarray(sorted(set(samples)), dtype=np.int64)
    for cfg in configs:
        backend = meta["backends"][cfg.index]
        inputs = build_chunk(spec, values[idx], seeds[idx])
        res = simulate_chunk(spec, inputs, cfg, record="full", backend=backend)
        keep = slice(None, None, _stride(res.t.size, max_points))
        out["t"] = res.t[keep]
        out["stride"] = keep.step
        out["backends"][cfg.index] = res.backend
        for b, s in enumerate(idx):
            out["samples"].setdefault(int(s), {})[cfg.index] = _series_of(res, b, keep)
    return out


__all__ = ["SERIES", "simulate_series"]
