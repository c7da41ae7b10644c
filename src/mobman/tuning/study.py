"""The Optuna study: its SQLite storage, the search loop and resuming."""

from __future__ import annotations

import json
import math
import time
import warnings
from pathlib import Path

from mobman.errors import MissingExtraError, MobmanInputError
from mobman.io import check_output_dir
from mobman.tuning.outputs import TuneResult, write_outputs
from mobman.tuning.progress import LineProgress
from mobman.tuning.scoring import Evaluator, Score, gain_value, paper_value
from mobman.tuning.spec import TuneSpec, load_tune, params_type

#: the study's two objectives (both minimised), named in the study (``set_metric_names``)
#: as in trials.csv: the CVaR of the error and the chattering
METRIC_NAMES = ("error_cvar", "chattering")


def _optuna():
    """The optuna module, or the install hint of the ``tune`` extra."""
    try:
        import optuna
    except ImportError:
        raise MissingExtraError("optuna", "tune", "mobman tune") from None
    return optuna


def _sampler(optuna, kind: str, seed: int):
    """The spec's sampler, seeded (TPE models the searched gains jointly)."""
    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    if kind == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


def sqlite_url(path: str | Path) -> str:
    """Return the SQLAlchemy address of a SQLite file, built from the path, not pasted into it.

    A folder named ``tu%41`` or ``a?b`` must stay that folder: pasting the path into
    ``sqlite:///...`` would let SQLAlchemy read ``%41`` as a quoted ``A`` and ``?`` as
    the start of a query string. :class:`sqlalchemy.engine.URL` quotes the database
    part (``%`` -> ``%25``, ``?`` -> ``%3F``, ``{`` -> ``%7B``: Optuna fills its URL
    template with ``str.format``, so a brace must not reach it either).

    Parameters
    ----------
    path : str or Path
        The database file (made absolute).

    Returns
    -------
    str
        ``sqlite:///<quoted absolute path>``.

    Raises
    ------
    MobmanInputError
        The address does not read back as the same path (an SQLAlchemy that cannot
        quote it).
    """
    from sqlalchemy.engine import URL, make_url

    db = str(Path(path).resolve())
    url = URL.create("sqlite", database=db).render_as_string(hide_password=False)
    if make_url(url).database != db:
        raise MobmanInputError(
            f"--out: SQLite cannot address {db!r} (SQLAlchemy reads it back as "
            f"{make_url(url).database!r}); choose another folder name"
        )
    return url


def study_storage(path: str | Path):
    """Return Optuna's storage in a SQLite file.

    Parameters
    ----------
    path : str or Path
        The database file (``<out>/study.db``).

    Returns
    -------
    optuna.storages.RDBStorage
        The storage; the file is created when missing.
    """
    return _optuna().storages.RDBStorage(sqlite_url(path))


def tune(
    spec: TuneSpec | str | Path,
    out: str | Path,
    *,
    trials: int | None = None,
    jobs: int = 1,
    progress: bool = False,
    allow_imports: bool = False,
) -> TuneResult:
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
        Write the trials done and the best objective so far to stderr (one updating line
        on a terminal, a plain line at about every tenth of the trials otherwise). Optuna
        logs warnings only, to stderr, either way: stdout gets nothing from the study.
    allow_imports : bool
        Let the campaign's base scenario import its plug-ins (a spec given as a file).

    Returns
    -------
    TuneResult
        Baseline, best, Pareto front.

    Raises
    ------
    MissingExtraError
        Optuna is not installed.
    MobmanInputError
        An invalid spec, an output folder that cannot be written, or a ``study.db``
        holding a study of another spec under the same name.
    """
    optuna = _optuna()
    if not isinstance(spec, TuneSpec):
        spec = load_tune(spec, allow_imports=allow_imports)
    out = check_output_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    m = spec.model
    target = int(trials or m.trials)
    t0 = time.perf_counter()
    evaluator = Evaluator(spec)
    # Optuna's INFO line per trial would bury the summary; its warnings go to stderr
    # (its default handler), and its progress bar is not used (tqdm's \r frames, and it
    # routes the log through tqdm.write, to stdout)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = study_storage(out / "study.db")
    fingerprint = json.dumps(
        {"spec": m.model_dump(exclude={"trials"}), "campaign": spec.campaign.spec_text},
        sort_keys=True,
        default=str,
    )
    study = optuna.create_study(
        study_name=m.name,
        storage=storage,
        directions=["minimize", "minimize"],
        sampler=_sampler(optuna, m.sampler, m.seed),
        load_if_exists=True,
    )
    with warnings.catch_warnings():  # "experimental" since Optuna 3.2, stable in use
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.set_metric_names(list(METRIC_NAMES))  # the trials.csv names, not values_0
    if study.user_attrs.get("fingerprint", fingerprint) != fingerprint:
        raise MobmanInputError(
            f"{out / 'study.db'} holds a study of another spec named {m.name!r}; "
            "use another --out or name"
        )
    if "baseline" not in study.user_attrs:
        _start(study, spec, evaluator, fingerprint)
    cls = params_type(m.controller)

    def objective(trial) -> tuple[float, float]:
        overrides = {
            g: gain_value(g, trial.suggest_float(g, r.low, r.high, log=r.log), cls)
            for g, r in m.search.items()
        }
        s = evaluator.score(overrides)
        trial.set_user_attr("objective", s.objective)
        trial.set_user_attr("failures", s.failures)
        return s.error, s.chattering

    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if target > len(done):
        callbacks = [_progress_callback(optuna, done, target)] if progress else []
        try:
            study.optimize(objective, n_trials=target - len(done), n_jobs=jobs, callbacks=callbacks)
        finally:
            for cb in callbacks:
                cb.line.close()
    return write_outputs(spec, study, out, wall_s=time.perf_counter() - t0)


def _progress_callback(optuna, done: list, target: int):
    """An Optuna callback that reports the complete trials and the best scalarised
    objective so far on stderr (:class:`mobman.tuning.progress.LineProgress`); the
    trials already complete (a resumed study) count."""
    line = LineProgress("tune", target)
    objectives = [t.user_attrs["objective"] for t in done if "objective" in t.user_attrs]
    state = {"done": len(done), "best": min(objectives, default=math.inf)}

    def callback(study, trial) -> None:
        if trial.state != optuna.trial.TrialState.COMPLETE:
            return
        state["done"] += 1
        state["best"] = min(state["best"], trial.user_attrs.get("objective", math.inf))
        line.update(state["done"], f"best objective {state['best']:.4g}")

    callback.line = line
    return callback


def _start(study, spec: TuneSpec, evaluator: Evaluator, fingerprint: str) -> None:
    """A new study: score the base scenario's gains (the baseline) and enqueue them as the
    first trial when they lie in the search box."""
    m = spec.model
    b: Score = evaluator.score({})
    study.set_user_attr("fingerprint", fingerprint)
    study.set_user_attr(
        "baseline",
        {
            "error": b.error,
            "chattering": b.chattering,
            "objective": b.objective,
            "failures": b.failures,
        },
    )
    base = spec.campaign.base_params(m.controller)
    paper = {g: paper_value(base, g) for g in m.search}
    if all(
        v is not None and r.low <= v <= r.high for v, r in zip(paper.values(), m.search.values())
    ):
        study.enqueue_trial(paper, user_attrs={"paper_gains": True})
