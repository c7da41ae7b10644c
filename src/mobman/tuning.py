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

    [search.kappa1]                  # a ControllerGains field; a matrix gain is value * I
    low = 10.0
    high = 300.0
    log = true

Output folder: ``study.db`` (Optuna's SQLite storage: run the command again to resume
up to ``trials`` complete trials), ``trials.csv``, ``pareto.csv``, ``pareto.png``,
``best_scenario.toml`` (the base scenario with the best gains, which ``mobman run``
accepts) and ``report.md`` last.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from mobman.errors import MissingExtraError, MobmanInputError

FloatArray = npt.NDArray[np.float64]

#: ControllerGains fields a search may name and their shapes (a scalar search value v
#: becomes v, [v] * n for a vector, or v * I for a matrix)
GAIN_SHAPES = {"k1": (), "k2": (), "k3": (), "boundary_layer": (), "k": (2, 2), "kappa1": (2, 2),
               "kappa2": (2, 2), "Gamma1": (4, 4), "Gamma2": (4, 4), "mu1": (4, 4), "mu2": (4, 4),
               "Theta1_0": (4,), "Theta2_0": (4,), "Theta1_const": (4,), "Theta2_const": (4,)}
BIG = 1e12  # the score of a trial whose every sample failed


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]


class SearchRange(_Strict):
    """The search range of one gain (a scalar: matrix gains are ``value * I``).

    Parameters
    ----------
    low, high : float
        Bounds, in the gain's units.
    log : bool
        Search on a log scale (needs ``low > 0``).
    """
    low: Finite
    high: Finite
    log: bool = False

    @model_validator(mode="after")
    def _check(self):
        if not self.high > self.low:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")
        if self.log and not self.low > 0:
            raise ValueError(f"log = true needs low > 0, got {self.low}")
        return self


class ObjectiveModel(_Strict):
    """The campaign objective (see the module docstring).

    Parameters
    ----------
    error : list of str
        Per-sample metrics summed into the error (:data:`mobman.metrics.METRIC_UNITS` names).
    cvar_alpha : float
        CVaR level in ``[0, 1)``: the mean of the worst ``1 - alpha`` fraction.
    chattering : list of str
        Metrics summed into the chattering (total variations of the torques, N m).
    chattering_weight : float
        Weight of the chattering in the scalarised objective.
    failure_error : float
        Error of a failed sample.
    """
    error: list[str] = Field(default_factory=lambda: ["ss_xy_rms_m"], min_length=1)
    cvar_alpha: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.8
    chattering: list[str] = Field(default_factory=lambda: ["tv_torque_wheels", "tv_torque_arm"], min_length=1)
    chattering_weight: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 1e-6
    failure_error: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 10.0


class TuneModel(_Strict):
    """A tuning spec as data (the TOML file; unknown keys are errors).

    Parameters
    ----------
    name : str
        Study name (also its name in ``study.db``).
    campaign : str
        A packaged example campaign name or a campaign TOML file (relative to the spec).
    controller : str
        Controller whose gains are searched.
    samples : int, optional
        Campaign samples per trial (default: the campaign's).
    horizon_s : float, optional
        Simulated time, s (default: the campaign's).
    trials : int
        Complete trials to reach.
    holdout_samples : int
        Fresh samples (campaign seed + 1) on which the best gains are checked (0: none).
    seed : int
        Seed of the sampler.
    sampler : str
        ``tpe``, ``nsga2`` or ``random``.
    objective : ObjectiveModel
        The objective.
    search : dict of str to SearchRange
        Gain name to its range.
    """
    name: str = "tuning"
    campaign: str = "paper_uncertainty"
    controller: str = "robust_adaptive"
    samples: Annotated[int, Field(ge=1, le=100_000)] | None = None
    horizon_s: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    trials: Annotated[int, Field(ge=1, le=100_000)] = 40
    holdout_samples: Annotated[int, Field(ge=0, le=100_000)] = 0
    seed: Annotated[int, Field(ge=0)] = 0
    sampler: Literal["tpe", "nsga2", "random"] = "tpe"
    objective: ObjectiveModel = Field(default_factory=ObjectiveModel)
    search: dict[str, SearchRange] = Field(min_length=1)


@dataclass
class TuneSpec:
    """A validated tuning spec with its campaign.

    Parameters
    ----------
    model : TuneModel
        The spec.
    campaign : CampaignSpec
        The campaign whose samples every trial runs.
    source : str
        Where the spec came from (for messages).
    campaign_data : dict, optional
        The campaign's data as used (for the hold-out campaign).
    campaign_path : Path, optional
        The campaign file.
    """

    model: TuneModel
    campaign: Any
    source: str
    campaign_data: dict | None = None
    campaign_path: Path | None = None

    def holdout(self):
        """Return the hold-out campaign: ``holdout_samples`` fresh samples (campaign seed + 1).

        Returns
        -------
        CampaignSpec or None
            ``None`` when the spec asks for no hold-out check.
        """
        from mobman import campaign as mc

        n = self.model.holdout_samples
        if not n or self.campaign_data is None:
            return None
        data = {**self.campaign_data, "samples": n, "seed": int(self.campaign_data.get("seed", 0)) + 1}
        return mc.parse_campaign(data, f"{self.campaign_path} (hold-out)", base_dir=self.campaign_path.parent)

    @property
    def name(self) -> str:
        """str: The study's name."""
        return self.model.name


def _format_error(source: str, exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    if err["type"] == "extra_forbidden":
        return f"{source}: unknown key '{loc}'"
    msg = err["msg"].removeprefix("Value error, ")
    got = err.get("input")
    return f"{source}: {loc}: {msg}" + ("" if err["type"] == "value_error" else f", got {got!r}")


def parse_tune(data: dict, source: str = "<tune>", *, base_dir: Path | None = None) -> TuneSpec:
    """Validate a tuning spec given as a dict (parsed TOML).

    Parameters
    ----------
    data : dict
        The spec.
    source : str
        Where it came from (for messages).
    base_dir : Path, optional
        Folder a relative campaign file is looked up in (default: the working directory).

    Returns
    -------
    TuneSpec
        The validated spec; errors are one line naming the field.
    """
    from mobman import campaign as mc
    from mobman.metrics import METRIC_UNITS

    try:
        model = TuneModel.model_validate(data)
    except ValidationError as exc:
        raise MobmanInputError(_format_error(source, exc)) from None
    for name in model.search:
        if name not in GAIN_SHAPES:
            raise MobmanInputError(f"{source}: search.{name}: unknown gain; expected one of {list(GAIN_SHAPES)}")
    for group in ("error", "chattering"):
        for metric in getattr(model.objective, group):
            if metric not in METRIC_UNITS:
                raise MobmanInputError(f"{source}: objective.{group}: unknown metric {metric!r}; "
                                       f"expected one of {sorted(METRIC_UNITS)}")
    path = Path(model.campaign)
    if path.suffix != ".toml":
        path = mc.example_spec(model.campaign)
        if not path.exists():
            raise MobmanInputError(f"{source}: campaign: no packaged example {model.campaign!r} and not a .toml file")
    elif not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    try:
        cdata = tomllib.loads(path.read_text())
    except OSError as exc:
        raise MobmanInputError(f"{source}: campaign: {str(path)!r} cannot be read: {exc.strerror}") from None
    cdata["controllers"] = [model.controller]
    cdata.pop("grid", None)
    if model.samples is not None:
        cdata["samples"] = model.samples
    if model.horizon_s is not None:
        cdata["horizon_s"] = model.horizon_s
    if cdata.get("design", "random") == "saltelli":
        cdata["design"] = "random"  # a Saltelli design serves sensitivity analysis, not tuning
    spec = mc.parse_campaign(cdata, str(path), base_dir=path.parent)
    return TuneSpec(model, spec, source, cdata, path)


def load_tune(path: str | Path) -> TuneSpec:
    """Read and validate a tuning spec TOML file.

    Parameters
    ----------
    path : str or Path
        The spec file.

    Returns
    -------
    TuneSpec
        The validated spec.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise MobmanInputError(f"tuning spec {str(path)!r} cannot be read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise MobmanInputError(f"{path}: not valid TOML: {exc}") from None
    return parse_tune(data, str(path), base_dir=path.parent)


# --------------------------------------------------------------------------- scoring


def gain_value(name: str, v: float):
    """Return the ControllerGains value of a scalar search value.

    Parameters
    ----------
    name : str
        Gain name (:data:`GAIN_SHAPES`).
    v : float
        The searched value.

    Returns
    -------
    float or list of float
        ``v`` for a scalar gain, ``[v] * n`` for a vector, or the diagonal ``[v] * n`` of
        ``v * I`` for a matrix.
    """
    shape = GAIN_SHAPES[name]
    if shape == ():
        return float(v)
    return [float(v)] * shape[0]  # a vector, or a matrix given by its (equal) diagonal entries


def paper_value(gains, name: str) -> float | None:
    """Return the scalar a set of gains has for a gain, when it is of the searched form.

    Parameters
    ----------
    gains : ControllerGains
        The gains (e.g. the paper's).
    name : str
        Gain name.

    Returns
    -------
    float or None
        The value (``v`` of ``v * I``), ``None`` when not scalar, equal-entried or diagonal.
    """
    a = np.asarray(getattr(gains, name), dtype=float)
    if a.ndim == 0:
        return float(a)
    if a.ndim == 2:
        if not np.allclose(a, np.diag(np.diag(a)), rtol=0, atol=0):
            return None
        a = np.diag(a)
    return float(a[0]) if np.all(a == a[0]) else None


def cvar(values: FloatArray, alpha: float) -> float:
    """Return the conditional value at risk: the mean of the worst ``ceil((1 - alpha) n)`` values.

    Parameters
    ----------
    values : array_like, shape (n,)
        Per-sample errors (larger is worse).
    alpha : float
        Level in ``[0, 1)``.

    Returns
    -------
    float
        The mean of the worst values (at least one).
    """
    v = np.sort(np.asarray(values, dtype=float))[::-1]
    k = max(1, int(math.ceil((1.0 - alpha) * v.size - 1e-12)))
    return float(np.mean(v[:k]))


@dataclass(frozen=True)
class Score:
    """One evaluation of a set of gains on the campaign's samples.

    Parameters
    ----------
    error : float
        CVaR of the per-sample error.
    chattering : float
        Mean chattering over the samples that did not fail, N m.
    objective : float
        ``error + chattering_weight * chattering``.
    failures : int
        Samples that failed.
    per_sample_error : ndarray, shape (n,)
        The per-sample error (failed samples at ``failure_error``).
    """

    error: float
    chattering: float
    objective: float
    failures: int
    per_sample_error: FloatArray


class Evaluator:
    """Simulates a campaign's samples (built once) with given gains and scores them.

    Parameters
    ----------
    spec : TuneSpec
        The tuning spec.
    campaign : CampaignSpec, optional
        The campaign to evaluate on (default: the spec's; the hold-out check passes another).
    """

    def __init__(self, spec: TuneSpec, campaign=None) -> None:
        from mobman.campaign.build import build_chunk
        from mobman.campaign.design import make_design

        self.spec = spec
        self.campaign = c = campaign if campaign is not None else spec.campaign
        design = make_design(c)
        self.inputs = build_chunk(c, design.values, design.seed)
        self.nsamples = int(design.values.shape[0])

    def controller(self, overrides: dict[str, Any]):
        """Return the tuned controller with gain overrides.

        Parameters
        ----------
        overrides : dict
            ControllerGains fields to replace in the campaign's base gains.

        Returns
        -------
        Controller
            The controller.
        """
        from mobman.campaign.build import build_controller
        from mobman.campaign.spec import ControllerConfig

        return build_controller(self.campaign, ControllerConfig(0, self.spec.model.controller, overrides))

    def score(self, overrides: dict[str, Any]) -> Score:
        """Simulate every sample with gain overrides and score the result.

        Parameters
        ----------
        overrides : dict
            ControllerGains fields to replace (``{}``: the base scenario's, the paper's, gains).

        Returns
        -------
        Score
            The evaluation.
        """
        from mobman.simulation import simulate

        c = self.campaign
        obj = self.spec.model.objective
        res = simulate(self.inputs.plant, self.controller(overrides), self.inputs.reference, self.inputs.x0,
                       horizon=c.horizon, control_period=c.control_period, mode=c.scenario.mode(c.variant),
                       record="metrics")
        ok = np.asarray(res.success, dtype=bool)
        err = np.sum([np.asarray(res.metrics[m], dtype=float) for m in obj.error], axis=0)
        err = np.where(ok & np.isfinite(err), err, obj.failure_error)
        chat = np.sum([np.asarray(res.metrics[m], dtype=float) for m in obj.chattering], axis=0)
        chat = chat[ok & np.isfinite(chat)]
        e = cvar(err, obj.cvar_alpha)
        ch = float(np.mean(chat)) if chat.size else BIG
        return Score(e, ch, e + obj.chattering_weight * ch, int(np.sum(~ok)), err)


# --------------------------------------------------------------------------- study


def _optuna():
    try:
        import optuna
    except ImportError:
        raise MissingExtraError("optuna", "tune", "mobman tune") from None
    return optuna


def _sampler(optuna, kind: str, seed: int):
    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    if kind == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


@dataclass(frozen=True)
class TuneResult:
    """What a tuning run found.

    Parameters
    ----------
    out : Path
        The output folder.
    baseline : Score
        The paper's (the base scenario's) gains.
    best : Score
        The best complete trial on the scalarised objective.
    best_params : dict of str to float
        Its searched values.
    pareto : list of int
        Trial numbers on the Pareto front.
    trials : int
        Complete trials.
    wall_s : float
        Wall time of this session, s.
    holdout : tuple of (Score, Score), optional
        ``(paper's gains, best)`` on the hold-out samples.
    """

    out: Path
    baseline: Score
    best: Score
    best_params: dict[str, float]
    pareto: list[int]
    trials: int
    wall_s: float
    holdout: tuple[Score, Score] | None = None  # (paper's gains, best) on fresh samples


def tune(spec: TuneSpec | str | Path, out: str | Path, *, trials: int | None = None, jobs: int = 1,
         progress: bool = False) -> TuneResult:
    """Run (or resume) a tuning study and write its outputs.

    Parameters
    ----------
    spec : TuneSpec, str or Path
        The spec, or its TOML file.
    out : str or Path
        Output folder (``study.db`` there is resumed).
    trials : int, optional
        Complete trials to reach (default: the spec's).
    jobs : int
        Trials run in parallel threads.
    progress : bool
        Show Optuna's progress bar and log.

    Returns
    -------
    TuneResult
        Baseline, best, Pareto front.
    """
    optuna = _optuna()
    if not isinstance(spec, TuneSpec):
        spec = load_tune(spec)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    m = spec.model
    target = int(trials or m.trials)
    t0 = time.perf_counter()
    evaluator = Evaluator(spec)
    if not progress:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{(out / 'study.db').resolve()}")
    fingerprint = json.dumps({"spec": m.model_dump(exclude={"trials"}), "campaign": spec.campaign.spec_text},
                             sort_keys=True, default=str)
    study = optuna.create_study(study_name=m.name, storage=storage, directions=["minimize", "minimize"],
                                sampler=_sampler(optuna, m.sampler, m.seed), load_if_exists=True)
    if study.user_attrs.get("fingerprint", fingerprint) != fingerprint:
        raise MobmanInputError(f"{out / 'study.db'} holds a study of another spec named {m.name!r}; "
                               "use another --out or name")
    paper = {g: paper_value(spec.campaign.base_gains, g) for g in m.search}
    if "baseline" not in study.user_attrs:
        b = evaluator.score({})
        study.set_user_attr("fingerprint", fingerprint)
        study.set_user_attr("baseline", {"error": b.error, "chattering": b.chattering, "objective": b.objective,
                                         "failures": b.failures})
        if all(v is not None and r.low <= v <= r.high for v, r in zip(paper.values(), m.search.values())):
            study.enqueue_trial({g: paper[g] for g in m.search}, user_attrs={"paper_gains": True})

    def objective(trial) -> tuple[float, float]:
        overrides = {}
        for g, r in m.search.items():
            overrides[g] = gain_value(g, trial.suggest_float(g, r.low, r.high, log=r.log))
        s = evaluator.score(overrides)
        trial.set_user_attr("objective", s.objective)
        trial.set_user_attr("failures", s.failures)
        return s.error, s.chattering

    complete = lambda: sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)  # noqa: E731
    remaining = target - complete()
    if remaining > 0:
        study.optimize(objective, n_trials=remaining, n_jobs=jobs, show_progress_bar=progress)
    return write_outputs(spec, study, out, wall_s=time.perf_counter() - t0)


def write_outputs(spec: TuneSpec, study, out: Path, *, wall_s: float = float("nan")) -> TuneResult:
    """Write ``trials.csv``, ``pareto.csv``, ``pareto.png``, ``best_scenario.toml`` and ``report.md`` (last).

    Parameters
    ----------
    spec : TuneSpec
        The spec.
    study : optuna.Study
        The study.
    out : Path
        Output folder.
    wall_s : float
        Wall time to report, s.

    Returns
    -------
    TuneResult
        Baseline, best, Pareto front, hold-out check.
    """
    import optuna
    import pandas as pd

    from mobman.export import atomic_path

    m = spec.model
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not done:
        raise MobmanInputError("the study has no complete trial yet")
    pareto = sorted(t.number for t in study.best_trials)
    rows = [{"trial": t.number, **t.params, "error_cvar": t.values[0], "chattering": t.values[1],
             "objective": t.user_attrs.get("objective", t.values[0] + m.objective.chattering_weight * t.values[1]),
             "failures": t.user_attrs.get("failures"), "pareto": t.number in pareto,
             "paper_gains": bool(t.user_attrs.get("paper_gains", False))} for t in done]
    df = pd.DataFrame(rows)
    best_row = df.loc[df["objective"].idxmin()]
    best_params = {g: float(best_row[g]) for g in m.search}
    b = study.user_attrs["baseline"]
    baseline = Score(b["error"], b["chattering"], b["objective"], b["failures"], np.zeros(0))
    best = Score(float(best_row["error_cvar"]), float(best_row["chattering"]), float(best_row["objective"]),
                 int(best_row["failures"]), np.zeros(0))
    with atomic_path(out / "trials.csv") as tmp:
        df.to_csv(tmp, index=False)
    with atomic_path(out / "pareto.csv") as tmp:
        df[df["pareto"]].sort_values("error_cvar").to_csv(tmp, index=False)
    holdout = None
    held = spec.holdout()
    if held is not None:
        ev = Evaluator(spec, held)
        holdout = (ev.score({}), ev.score({g: gain_value(g, v) for g, v in best_params.items()}))
    _pareto_figure(df, baseline, best_row, spec, out / "pareto.png")
    text = best_scenario_toml(spec, best_params)
    with atomic_path(out / "best_scenario.toml") as tmp:
        tmp.write_text(text)
    _report(spec, df, baseline, best, best_params, out, wall_s, holdout)
    return TuneResult(out, baseline, best, best_params, pareto, len(done), wall_s, holdout)


def _pareto_figure(df, baseline: Score, best_row, spec: TuneSpec, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mobman.export import atomic_path

    obj = spec.model.objective
    fig = Figure(figsize=(7, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    lost = df["chattering"] >= BIG  # every sample failed: no chattering to plot
    ax.scatter(df.loc[~lost, "chattering"], df.loc[~lost, "error_cvar"], s=14, color="0.6", label="trials")
    if lost.any():
        ax.text(0.99, 0.99, f"{int(lost.sum())} trial(s) with every sample failed not shown", transform=ax.transAxes,
                ha="right", va="top", fontsize=8, color="0.35")
    front = df[df["pareto"] & ~lost].sort_values("chattering")
    ax.plot(front["chattering"], front["error_cvar"], "o-", color="tab:green", ms=5, label="Pareto front")
    ax.plot([baseline.chattering], [baseline.error], "*", color="tab:red", ms=14, label="paper's gains")
    ax.plot([best_row["chattering"]], [best_row["error_cvar"]], "D", color="tab:blue", ms=8,
            label=f"best: error + {obj.chattering_weight:g} x chattering")
    ax.set(xlabel="chattering: mean of " + " + ".join(obj.chattering) + " (N m)",
           ylabel=f"CVaR$_{{{obj.cvar_alpha:g}}}$ of " + " + ".join(obj.error),
           xscale="log", yscale="log", title=f"{spec.name}: {spec.model.controller}, "
                                               f"{spec.campaign.model.samples} samples per trial")
    from matplotlib.ticker import NullFormatter

    ax.xaxis.set_minor_formatter(NullFormatter())  # log minor labels collide
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            raise MobmanInputError(f"cannot write {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise MobmanInputError(f"cannot write {type(v).__name__} to TOML")


def toml_dumps(data: dict, _prefix: str = "") -> str:
    """Return a TOML document from nested dicts of numbers, strings, booleans and lists.

    Parameters
    ----------
    data : dict
        The document; nested dicts become tables.
    _prefix : str
        Dotted name of the enclosing table (internal).

    Returns
    -------
    str
        TOML text that ``tomllib.loads`` reads back to ``data``.
    """
    lines, tables = [], []
    for k, v in data.items():
        key = k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)
        if isinstance(v, dict):
            tables.append((f"{_prefix}{key}", v))
        else:
            lines.append(f"{key} = {_toml_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for name, table in tables:
        out += f"\n[{name}]\n" + toml_dumps(table, f"{name}.")
    return out


def best_scenario_toml(spec: TuneSpec, params: dict[str, float]) -> str:
    """Return the base scenario with gains as the tuned controller's, validated.

    Parameters
    ----------
    spec : TuneSpec
        The spec (its campaign's base scenario).
    params : dict of str to float
        Searched values.

    Returns
    -------
    str
        Scenario TOML that ``mobman run`` accepts.
    """
    from mobman.scenario import parse_scenario

    data = tomllib.loads(spec.campaign.base_text)
    ctrl = data.setdefault("controller", {})
    gains = ctrl.setdefault("gains", {})
    for g, v in params.items():
        gains[g] = gain_value(g, v)
    ctrl["names"] = [spec.model.controller]
    data["name"] = f"{data.get('name', 'scenario')}_{spec.name}"
    data["description"] = (f"{data.get('description', '')} -- gains of {spec.model.controller} tuned by "
                           f"mobman tune ({spec.name})").strip(" -")
    text = ("# Written by mobman tune: the campaign's base scenario with the best gains found\n"
            + toml_dumps(data))
    parse_scenario(tomllib.loads(text), "best_scenario.toml")  # what mobman run will accept
    return text


def _report(spec, df, baseline: Score, best: Score, best_params, out: Path, wall_s: float, holdout=None) -> None:
    from mobman.export import atomic_path

    m = spec.model
    obj = m.objective
    c = spec.campaign
    gain = (baseline.objective - best.objective) / baseline.objective if baseline.objective else float("nan")
    lines = [
        f"# Gain tuning: {spec.name}",
        "",
        f"Controller `{m.controller}` on campaign `{c.model.name}` ({c.model.samples} samples, the same in every "
        f"trial, {c.horizon:g} s, variant `{c.variant}`); {len(df)} complete trials ({m.sampler}, seed {m.seed}).",
        f"Objective: CVaR_{obj.cvar_alpha:g} of {' + '.join(obj.error)} (failed sample = {obj.failure_error:g}) "
        f"+ {obj.chattering_weight:g} x mean({' + '.join(obj.chattering)}).",
        "",
        "| gains | CVaR error | chattering (N m) | objective | failed samples |",
        "|---|---|---|---|---|",
        f"| paper (base scenario) | {baseline.error:.4g} | {baseline.chattering:.4g} | {baseline.objective:.4g} | "
        f"{baseline.failures} |",
        f"| best ({', '.join(f'{k} = {v:.4g}' for k, v in best_params.items())}) | {best.error:.4g} | "
        f"{best.chattering:.4g} | {best.objective:.4g} | {best.failures} |",
        "",
        f"The best gains {'lower' if gain > 0 else 'do not lower'} the campaign objective by "
        f"{abs(gain) * 100:.1f} % against the paper's"
        + (f" (a tuning run in {wall_s:.0f} s)." if math.isfinite(wall_s) else "."),
        "",
    ]
    if holdout is not None:
        hp, hb = holdout
        lines += [
            f"Hold-out check on {spec.model.holdout_samples} fresh samples of the same campaign (seed + 1), "
            "not seen by the search:",
            "",
            "| gains | CVaR error | chattering (N m) | objective | failed samples |",
            "|---|---|---|---|---|",
            f"| paper | {hp.error:.4g} | {hp.chattering:.4g} | {hp.objective:.4g} | {hp.failures} |",
            f"| best | {hb.error:.4g} | {hb.chattering:.4g} | {hb.objective:.4g} | {hb.failures} |",
            "",
        ]
    lines += [
        "Pareto front (error against chattering, `pareto.csv`, `pareto.png`):",
        "",
        "| trial | " + " | ".join(m.search) + " | CVaR error | chattering |",
        "|---|" + "---|" * len(m.search) + "---|---|",
    ]
    for _, r in df[df["pareto"]].sort_values("error_cvar").iterrows():
        lines.append(f"| {int(r['trial'])} | " + " | ".join(f"{r[g]:.4g}" for g in m.search)
                     + f" | {r['error_cvar']:.4g} | {r['chattering']:.4g} |")
    lines += ["", "`best_scenario.toml` holds the best gains: `mobman run best_scenario.toml --out run`.", ""]
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text("\n".join(lines))


__all__ = [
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
    "toml_dumps",
    "tune",
    "write_outputs",
]
