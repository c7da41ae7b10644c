"""Sampling designs and per-sample seeds.

Every sample ``i`` has a seed ``seed_i``, the first 64-bit word of the ``i``-th child of
``numpy.random.SeedSequence(root)`` (``SeedSequence(root).spawn(n)[i]``), stored in its row.
``SeedSequence(seed_i)`` spawns two streams: the first gives the sample's point of the
``random`` design, the second everything random inside the sample (the phases of
band-limited noise). A sample can therefore be rebuilt from its row alone.

A design is first a point ``u`` in the open unit cube ``(0, 1)^d`` (one axis per sampled
target, in spec order), then mapped through each distribution's inverse CDF:

* ``random`` — ``u_i`` from sample ``i``'s own stream (independent of the sample count);
* ``latin_hypercube`` / ``sobol`` — ``scipy.stats.qmc`` (scrambled, seeded from the root);
* ``saltelli`` — SALib's Saltelli-Sobol' sequence, ``N (d + 2)`` rows (``N (2 d + 2)`` with
  ``second_order``), for :func:`mobman.campaign.stats.sobol_indices`.

Values are then made relative where asked: ``factor`` multiplies, ``offset`` adds the
base (or nominal) value of the target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from scipy import stats

if TYPE_CHECKING:
    from mobman.campaign.spec import CampaignSpec

FloatArray = npt.NDArray[np.float64]

#: entropy tag that separates the joint design's stream from the samples' streams
_DESIGN_TAG = 0x6D6F626D616E  # "mobman"
#: the unit-cube points are kept this far from 0 and 1 (a normal's ppf is infinite there)
_EDGE = 1e-15


@dataclass(frozen=True)
class Design:
    """Every sample of a campaign.

    Parameters
    ----------
    sample : ndarray of int64, shape (n,)
        Sample ids ``0 .. n - 1``.
    seed : ndarray of uint64, shape (n,)
        Per-sample seeds (:func:`sample_seeds`).
    values : ndarray, shape (n, d)
        Sampled target values, in the targets' units.
    targets : tuple of str
        The columns of ``values``.
    """

    sample: npt.NDArray[np.int64]
    seed: npt.NDArray[np.uint64]
    values: FloatArray
    targets: tuple[str, ...]

    def __len__(self) -> int:
        """Return the number of samples."""
        return self.sample.size


def sample_seeds(root: int, n: int) -> npt.NDArray[np.uint64]:
    """Return the samples' seeds.

    Parameters
    ----------
    root : int
        The campaign's ``seed``.
    n : int
        Number of samples.

    Returns
    -------
    ndarray of uint64, shape (n,)
        ``seed_i = SeedSequence(root).spawn(n)[i].generate_state(1, uint64)[0]``: sample
        ``i``'s seed does not depend on ``n``.
    """
    children = np.random.SeedSequence(root).spawn(n)
    return np.array([c.generate_state(1, np.uint64)[0] for c in children], dtype=np.uint64)


def sample_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Return the two generators of one sample from its stored seed.

    Parameters
    ----------
    seed : int
        The sample's seed.

    Returns
    -------
    tuple of numpy.random.Generator
        ``(design, inner)``: the ``random`` design's point, and everything random
        inside the sample (noise phases).
    """
    a, b = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


def design_size(spec: CampaignSpec) -> int:
    """Return the design's rows per controller config.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.

    Returns
    -------
    int
        ``samples``; Saltelli: ``N (d + 2)`` (``N (2 d + 2)`` with second order).
    """
    n, d = spec.model.samples, len(spec.targets)
    if spec.model.design == "saltelli":
        return n * (2 * d + 2 if spec.model.second_order else d + 2)
    return n


def unit_design(spec: CampaignSpec, seeds: npt.NDArray[np.uint64]) -> FloatArray:
    """Return the design's points in the open unit cube.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign (its design and targets).
    seeds : ndarray of uint64, shape (nrows,)
        The samples' seeds (the ``random`` design draws from them).

    Returns
    -------
    ndarray, shape (nrows, d)
        Points in ``(0, 1)^d``, kept ``1e-15`` from the faces (a normal's inverse CDF
        is infinite there).
    """
    m = spec.model
    d = len(spec.targets)
    nrows = seeds.size
    if m.design == "random":
        u = np.empty((nrows, d))
        for i, s in enumerate(seeds):
            u[i] = sample_streams(s)[0].random(d)
    else:
        rng = np.random.default_rng(np.random.SeedSequence([m.seed, _DESIGN_TAG]))
        if m.design == "latin_hypercube":
            u = stats.qmc.LatinHypercube(d, rng=rng).random(nrows)
        elif m.design == "sobol":
            import warnings

            with warnings.catch_warnings():  # a sample count that is not a power of 2 is allowed
                warnings.simplefilter("ignore", UserWarning)
                u = stats.qmc.Sobol(d, scramble=True, rng=rng).random(nrows)
        else:
            u = saltelli_unit(d, m.samples, m.second_order, int(rng.integers(2**31)))
    return np.clip(u, _EDGE, 1.0 - _EDGE)


def saltelli_unit(d: int, n: int, second_order: bool, seed: int) -> FloatArray:
    """Return SALib's Saltelli design on the unit cube.

    Parameters
    ----------
    d : int
        Number of inputs.
    n : int
        Base sample count ``N``.
    second_order : bool
        Include the rows for second-order indices.
    seed : int
        SALib's scrambling seed.

    Returns
    -------
    ndarray, shape (n (d + 2), d) or (n (2 d + 2), d)
        The points.
    """
    import warnings

    from mobman.campaign.stats import _salib

    sobol_sample = _salib().sample.sobol.sample
    problem = {"num_vars": d, "names": [f"u{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SALib warns when n is not a power of 2
        return np.asarray(
            sobol_sample(problem, n, calc_second_order=second_order, seed=seed), dtype=float
        )


def ppf(dist, u: FloatArray) -> FloatArray:
    """Return the inverse CDF of a distribution table at unit points (before ``relative``).

    Parameters
    ----------
    dist : distribution table
        A ``[distributions."<target>"]`` table of the spec.
    u : ndarray, shape (n,)
        Points in ``(0, 1)``.

    Returns
    -------
    ndarray, shape (n,)
        Quantiles (:meth:`mobman.uncertainty.distributions.Distribution.ppf`).
    """
    return dist.distribution().ppf(u)


def transform(spec: CampaignSpec, u: FloatArray) -> FloatArray:
    """Return target values from unit points.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign (its distributions, in target order).
    u : ndarray, shape (nrows, d)
        Unit points.

    Returns
    -------
    ndarray, shape (nrows, d)
        The sampled values, ``factor``/``offset`` applied to the base (or nominal)
        value of each target.
    """
    out = np.empty_like(u)
    for j, name in enumerate(spec.targets):
        d = spec.model.distributions[name].distribution()
        v = d.ppf(u[:, j])
        if d.relative != "absolute":
            v = d.relate(v, spec.reference_value(name, d.about))
        out[:, j] = v
    return out


def make_design(spec: CampaignSpec) -> Design:
    """Return every sample of the campaign.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.

    Returns
    -------
    Design
        Ids, seeds and sampled values.
    """
    nrows = design_size(spec)
    seeds = sample_seeds(spec.model.seed, nrows)
    values = transform(spec, unit_design(spec, seeds))
    return Design(np.arange(nrows, dtype=np.int64), seeds, values, tuple(spec.targets))


def unit_design_for_analysis(spec: CampaignSpec) -> FloatArray:
    """Return the unit points again (the Saltelli analysis needs the design order only).

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.

    Returns
    -------
    ndarray, shape (nrows, d)
        :func:`unit_design` of the campaign's seeds.
    """
    return unit_design(spec, sample_seeds(spec.model.seed, design_size(spec)))
