"""Gain tuning over a campaign objective with Optuna (extra ``mobman[tune]``).

``mobman tune SPEC.toml --out DIR`` searches gains of one controller on the samples of a
campaign (:mod:`mobman.campaign`): every trial simulates the *same* samples (common random
numbers, so trials differ by their gains only) as one batch, and scores

* **error**: ``CVaR_alpha`` over the samples of the per-sample error (the sum of the
  ``error`` metrics; a failed sample counts as ``failure_error``) — the mean of the worst
  ``1 - alpha`` fraction;
* **chattering**: the mean over the samples that did not fail of the sum of the
  ``chattering`` metrics (total variation of the torques, N m);

a two-objective study (both minimised) whose Pareto front is reported, and the
scalarised campaign objective ``error + chattering_weight * chattering`` that picks the
gains written out. The paper's gains (the base scenario's) are scored on the same samples
as the baseline and enqueued as the first trial when they lie in the search box.

Spec (TOML; units SI; unknown keys are errors)::

    name = "robust_adaptive_gains"
    campaign = "paper_uncertainty"   # a packaged example campaign, or a campaign TOML file
    controller = "robust_adaptive"
    samples = 16                     # campaign samples per trial (default: the campaign's)
    horizon_s = 10.0                 # default: the campaign's
    trials = 40
    seed = 0
    sampler = "tpe"                  # tpe | nsga2 | random

    [objective]
    error = ["ss_xy_rms_m"]          # per-sample metrics summed (mobman.metrics names)
    cvar_alpha = 0.8
    chattering = ["tv_torque_wheels", "tv_torque_arm"]
    chattering_weight = 1e-6
    failure_error = 10.0

    [search.kappa1]                  # a gain; a vector is [value] * n, a matrix value * I
    low = 10.0
    high = 300.0
    log = true

A search names numeric fields of the tuned controller's parameter dataclass (the one gain
vocabulary, :func:`mobman.uncertainty.targets.gain_fields`): the
:class:`~mobman.controllers.gains.ControllerGains` fields for the paper's controllers,
the law's own fields for another (``smooth_adaptive``: ``kappa2``, ``rho1``, ...).

Output folder: ``study.db`` (Optuna's SQLite storage, addressed from the folder's path:
any folder name, ``%`` and ``?`` included; run the command again to resume up to
``trials`` complete trials), ``trials.csv``, ``pareto.csv``, ``pareto.png``,
``best_scenario.toml`` (the base scenario with the best gains, which ``mobman run``
accepts) and ``report.md`` last (:mod:`mobman.tuning.outputs`).

Modules: :mod:`~mobman.tuning.spec` (the TOML file), :mod:`~mobman.tuning.scoring`
(CVaR and chattering on the campaign's samples), :mod:`~mobman.tuning.study` (the Optuna
study and its storage), :mod:`~mobman.tuning.outputs` (the files),
:mod:`~mobman.tuning.progress` (the progress line on stderr). The study names its two
objectives (``error_cvar``, ``chattering``: ``study.metric_names``, as in trials.csv and
optuna-dashboard).
"""

from __future__ import annotations

from mobman.tuning.outputs import best_scenario_toml, toml_dumps, write_outputs
from mobman.tuning.scoring import BIG, Evaluator, Score, cvar, gain_value, paper_value
from mobman.tuning.spec import GAIN_SHAPES, TuneSpec, load_tune, parse_tune
from mobman.tuning.study import TuneResult, study_storage, tune

__all__ = [
    "BIG",
    "GAIN_SHAPES",
    "Evaluator",
    "Score",
    "TuneResult",
    "TuneSpec",
    "best_scenario_toml",
    "cvar",
    "gain_value",
    "load_tune",
    "paper_value",
    "parse_tune",
    "study_storage",
    "toml_dumps",
    "tune",
    "write_outputs",
]
