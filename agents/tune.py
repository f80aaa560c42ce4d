"""Many training runs as Ray Tune trials: the seeds of a benchmark, a hyperparameter search.

One trial is one :func:`agents.train.train` run with its own directory
``OUT/runs/NAME`` (the same layout as ``spurgear train``: checkpoints, evaluations,
``config.yml``, the final model), so a trial's result is read, evaluated and resumed
like any other run. Two kinds (``spurgear tune seeds|search``):

``seeds``
    The shipped (or given) settings, one trial per seed (``seed_000``, ...): Tune's grid.
``search``
    ``trials`` trials whose settings Optuna proposes (Tune's :class:`OptunaSearch`, TPE)
    over :data:`SEARCH_SPACES`, stopped early by the asynchronous successive-halving
    scheduler (:class:`ASHAScheduler`) on the protocol's metric at each evaluation.
    The search runs on the task's training environment and is judged on the task's
    version-2 ``validation`` set where it has one, else on version 1's ``train``: on
    ``selected_validation_score``, the validation score of the checkpoint the run's
    train set selects so far (its best train score; the benchmark's own rule), so that a
    setting whose score falls back after its best is judged by the checkpoint it keeps.

Each trial reports the protocol's metrics after every evaluation (in torque mode the
normalised ``score`` on the ``train`` set, higher is better, beside its ``reduction_db``;
``mean_regret`` for the contact-ratio mode, lower is better), through :func:`train`'s
``on_evaluation`` hook. A trial takes one CPU (torch on one thread); Tune runs as many
at once as the Ray instance has CPUs.

Where it runs: a Ray instance started in this process (all cores, or ``jobs``), or the
cluster of ``address`` / ``RAY_ADDRESS`` (then ``OUT`` must be on storage every node
sees; see docs/scale-out.md). Resume: the same command on the same ``OUT`` restores the
experiment (``Tuner.restore``): finished trials are kept, unfinished and errored ones
rerun, and a rerun trial continues its own run directory from its last checkpoint. A seed
grid's state is its run directories: a later call with other seeds (and the same other
settings) adds them to the same ``OUT``, and a folder of ``spurgear train`` runs only
(``OUT/runs/seed_NNN``, serial sittings of ``spurgear benchmark``) is adopted as one.
``OUT/trials.json`` and ``OUT/summary.md`` list the call's trials' settings and last
metrics; ``OUT/experiment.json`` the experiment's settings (a grid: every seed it holds).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from agents.protocol_log import protocol_rows, selected_row
from agents.run_files import read_run_config
from agents.train import (
    finished_run,
    has_checkpoint,
    is_train_run,
    load_hyperparams,
    load_raw_hyperparams,
    resolve_task,
    run_task,
    train,
)
from gear_env.envs.evaluation_sets import task_set
from gear_env.study.executors import RayExecutor, check_ray_address
from gear_env.support.validation import InputError, integer

__all__ = [
    "CONFIRM_SEEDS",
    "KINDS",
    "METRIC",
    "SEARCH_SPACES",
    "VALIDATION_METRIC",
    "confirm_search",
    "run_trials",
]

KINDS = ("seeds", "search")
#: Seeds ``confirm`` trains a search's best trials on by default: none of a benchmark's
#: (0, 1, ...) nor the search's own (0), so that the decision and the report never
#: share a training run.
CONFIRM_SEEDS = (100, 101, 102)
#: The reported metric each mode is judged on, and its direction.
METRIC = {"torque": ("score", "max"), "contact_ratio": ("mean_regret", "min")}
#: What a search on a task with version-2 sets is judged on instead: the validation score
#: of the checkpoint the run's train set selects so far (agents.protocol_log.selected_row:
#: what the benchmark would report the run by), not of its latest evaluation. Every
#: decision a developer makes is taken on the validation set; the train set only selects
#: a run's checkpoint, the test set is the report's.
VALIDATION_METRIC = ("selected_validation_score", "max")


def _metric(kind: str, settings: dict[str, Any]) -> tuple[str, str]:
    """The metric trials of ``kind`` are judged on, and its direction."""
    if (
        kind in ("search", "confirm")
        and settings["action_mode"] == "torque"
        and task_set(settings["env_id"], "validation") is not None
    ):
        return VALIDATION_METRIC
    return METRIC[settings["action_mode"]]


#: The search spaces (Tune's distributions by name: kind and arguments). Modest ranges
#: around the shipped settings, the shapes rl-zoo3's samplers use.
SEARCH_SPACES: dict[str, dict[str, tuple[str, Any]]] = {
    "ppo": {
        "learning_rate": ("loguniform", (1e-5, 1e-3)),
        "n_steps": ("choice", ([128, 256, 512, 1024],)),
        "n_epochs": ("choice", ([5, 10, 20],)),
        "gamma": ("choice", ([0.9, 0.95, 0.99, 0.995],)),
        "gae_lambda": ("choice", ([0.9, 0.95, 0.98],)),
        "clip_range": ("choice", ([0.1, 0.2, 0.3],)),
        "ent_coef": ("loguniform", (1e-8, 1e-2)),
    },
    "sac": {
        "learning_rate": ("loguniform", (1e-5, 1e-3)),
        "batch_size": ("choice", ([64, 128, 256, 512],)),
        "tau": ("choice", ([0.005, 0.01, 0.02, 0.05],)),
        "gamma": ("choice", ([0.9, 0.95, 0.99],)),
        "train_freq": ("choice", ([1, 4, 8],)),
    },
    "td3": {
        "learning_rate": ("loguniform", (1e-5, 1e-3)),
        "batch_size": ("choice", ([64, 128, 256, 512],)),
        "tau": ("choice", ([0.005, 0.01, 0.02, 0.05],)),
        "gamma": ("choice", ([0.9, 0.95, 0.99],)),
        # White torque noise excites the gearbox: a standard deviation of 0.1 of the bound
        # costs 26 times the open loop a step on the benchmark's training contexts, 0.02
        # twice (tools/exploration_cost.py torques --std S; docs/agents.md).
        "noise_std": ("choice", ([0.01, 0.02, 0.05, 0.1],)),
    },
}
_RUNS = "runs"
#: What a metric is, where its name alone does not say it (the summaries' first line).
_MEANING = {
    VALIDATION_METRIC[0]: ": the validation score of the checkpoint the run's train set "
    "selects (its best train score so far), as the benchmark would report it"
}
_EXPERIMENT = "tune"


def _space(algo: str) -> dict[str, Any]:
    from ray import tune

    return {key: getattr(tune, kind)(*args) for key, (kind, args) in SEARCH_SPACES[algo].items()}


def _trial(config: dict[str, Any]) -> None:
    """One trial: a ``train`` run in ``root/runs/NAME``, reporting after each evaluation."""
    import torch
    from ray import tune

    torch.set_num_threads(1)
    root = Path(config["root"])
    name = config.get("name") or f"trial_{tune.get_context().get_trial_id()}"
    run = root / _RUNS / name
    overrides = {k: config[k] for k in SEARCH_SPACES[config["algo"]] if k in config}
    path = None
    if overrides:
        env_id = config["env_id"]
        raw = load_raw_hyperparams(config["algo"], env_id, config["config"])
        path = root / "configs" / f"{name}.yml"
        path.parent.mkdir(exist_ok=True)
        path.write_text(yaml.safe_dump({env_id: {**raw, **overrides}}, sort_keys=False))
    elif config["config"] is not None:
        path = Path(config["config"])
    if finished_run(run, config["timesteps"]):  # kept: report its last evaluation again
        _report_last(run)
        return
    resume = has_checkpoint(run)
    last: dict[str, Any] = {}

    def report(timesteps: int, metrics: dict[str, float]) -> None:
        # The evaluation's line is in the run's log already: the choice so far reads it.
        last.update(timesteps=timesteps, **metrics, **_selected(run))
        tune.report(dict(last))

    train(
        algo=config["algo"],
        env_id=config["env_id"],
        timesteps=config["timesteps"],
        n_envs=config["n_envs"],
        seed=int(config["seed"]),
        out=run,
        config=None if resume else path,
        resume=resume,
        eval_freq=config["eval_freq"],
        on_evaluation=report,
        validation=bool(config.get("validation", False)),
    )
    if not last:  # resumed a run with nothing left to train
        _report_last(run)


def _report_last(run: Path) -> None:
    """Report a run's last evaluation to Tune (a trial of a run trained earlier)."""
    from ray import tune

    rows = protocol_rows(run)
    if rows:
        tune.report({**rows[-1], **_selected(run)})


def _selected(run: Path) -> dict[str, float]:
    """``selected_validation_score``: the validation score of the checkpoint ``run``'s
    train set selects so far (nothing for a run evaluated on no validation set)."""
    rows = protocol_rows(run)
    if not rows or "validation_score" not in rows[-1]:
        return {}
    return {VALIDATION_METRIC[0]: float(selected_row(run)["validation_score"])}


def _seed_list(seeds: Sequence[int]) -> list[int]:
    out = [integer("seed", s, low=0) for s in seeds]
    if not out or len(set(out)) != len(out):
        raise InputError(f"seeds must be distinct integers >= 0, got {list(seeds)}")
    return out


def run_trials(
    kind: str,
    out: str | os.PathLike[str],
    *,
    algo: str = "ppo",
    action_mode: str | None = None,
    seeds: Sequence[int] = (0,),
    trials: int = 8,
    timesteps: int | None = None,
    n_envs: int | None = None,
    config: str | os.PathLike[str] | None = None,
    eval_freq: int | None = None,
    grace_period: int | None = None,
    jobs: int | None = None,
    address: str | None = None,
    search_seed: int = 0,
    env_id: str | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) the trials into ``out``; returns one row per trial.

    Parameters
    ----------
    kind : {"seeds", "search"}
    out : path
        The experiment directory (Tune's state in ``out/tune``, the runs in
        ``out/runs``). Resumed if it holds this experiment (a seed grid: with any
        seeds, the new ones join it; or only ``spurgear train`` runs ``runs/seed_NNN``);
        refused if it holds anything else.
    algo, action_mode, env_id, timesteps, n_envs, config, eval_freq
        As :func:`agents.train.train`, for every trial.
    seeds : sequence of int
        ``seeds``: one trial each. ``search``: the first is every trial's seed.
    trials : int
        ``search``: trials Optuna proposes (>= 1).
    grace_period : int, optional
        ``search``: environment steps before ASHA may stop a trial (default a quarter
        of ``timesteps``).
    jobs : int, optional
        CPUs of the Ray instance started here (default all cores).
    address : str, optional
        A Ray cluster (default ``RAY_ADDRESS``, else a new in-process instance).
    search_seed : int
        Seed of Optuna's sampler.
    """
    if kind not in KINDS:
        raise InputError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if algo not in SEARCH_SPACES:
        raise InputError(f"algo must be one of {', '.join(SEARCH_SPACES)}, got {algo!r}")
    task = resolve_task(action_mode, env_id)
    seeds = _seed_list(seeds)
    trials = integer("trials", trials, low=1)
    if timesteps is not None:
        timesteps = integer("timesteps", timesteps, low=1)
    # Refused here, before Ray starts or the directory exists (a dead address: in _run).
    load_hyperparams(algo, task.env_id, config)

    out = Path(out).resolve()
    settings = {
        "program": "gear_env",
        "command": "tune",
        "kind": kind,
        "algo": algo,
        "action_mode": task.action_mode,
        "env_id": task.env_id,
        "seeds": seeds,
        "trials": trials,
        "timesteps": timesteps,
        "n_envs": n_envs,
        # relative to the experiment's folder, as a confirmation's search: no machine's
        # paths in the record (older records hold it absolute: the same experiment)
        "config": None if config is None else os.path.relpath(Path(config).resolve(), out),
        "eval_freq": eval_freq,
        "search_seed": search_seed,
    }
    return _run(out, settings, grace_period, jobs, address)


def _run(
    out: Path, settings: dict[str, Any], grace: int | None, jobs: int | None, address: str | None
) -> list[dict[str, Any]]:
    """Record (or check) the experiment's settings in ``out``, fit its trials on Ray and
    write its summary. Refused before Ray starts or anything is written: the
    [distributed] extra missing, a cluster address where nothing answers."""
    import optuna  # noqa: F401
    import ray  # noqa: F401

    cluster = address or os.environ.get("RAY_ADDRESS")
    if cluster:
        check_ray_address(cluster)
    kind = settings["kind"]
    marker = out / "experiment.json"
    recorded = _recorded_settings(out, marker, kind, settings)
    if recorded != settings or not marker.exists():
        out.mkdir(parents=True, exist_ok=True)
        tmp = marker.with_suffix(".tmp")
        tmp.write_text(json.dumps(recorded, indent=2) + "\n")
        os.replace(tmp, marker)

    # The sweeps' Ray executor starts (and stops) an in-process instance or joins the
    # cluster of ``address`` / RAY_ADDRESS; Tune then runs on it.
    with RayExecutor(jobs, address):
        rows = _fit(kind, out, out / _EXPERIMENT, settings, grace)
    _write_summary(out, kind, settings, rows)
    return rows


def confirm_search(
    search: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    top: int = 3,
    seeds: Sequence[int] = CONFIRM_SEEDS,
    jobs: int | None = None,
    address: str | None = None,
) -> list[dict[str, Any]]:
    """Train the ``top`` trials of a finished search again, each on every one of
    ``seeds``, and choose the one of best IQM over its seeds; returns one row per run.

    A search judges each setting on one training run; a seed's luck can carry a
    setting to the top. Here the best ``top`` trials that ran the whole budget (ASHA let
    them finish), ranked by the search's own metric (where the task has a version-2
    set, the validation score of the checkpoint each run's train set selects; a search
    recorded before that metric is ranked on it from its runs), train on ``seeds`` with
    the search's budget, task and evaluations, and are judged on the same metric at the
    end of each run: IQM over the seeds with its 95 % percentile-bootstrap interval.
    ``OUT/best.yml`` is the chosen trial's settings file, ``OUT/confirm.json`` every
    candidate's values, and ``OUT/summary.md`` both tables. Resumed and refused as
    :func:`run_trials`.
    """
    search = Path(search).resolve()
    try:
        found = json.loads((search / "experiment.json").read_text())
    except (OSError, ValueError):
        raise InputError(f"{search} is not a spurgear tune experiment") from None
    if found.get("kind") != "search":
        raise InputError(f"{search} holds a {found.get('kind')!r} experiment, not a search")
    try:
        rows = json.loads((search / "trials.json").read_text())
    except (OSError, ValueError):
        raise InputError(f"{search} has no trials.json: run the search to its end") from None
    top = integer("top", top, low=1)
    seeds = _seed_list(seeds)
    metric, ranked = _ranked(search, found, rows, top)
    out = Path(out).resolve()
    settings = {
        **{k: found[k] for k in ("program", "command", "algo", "action_mode", "env_id")},
        "kind": "confirm",
        # relative to the confirmation's folder: the record holds no machine's paths
        "search": os.path.relpath(search, out),
        "candidates": [r["trial"] for r in ranked],
        "search_values": [r[metric] for r in ranked],
        "seeds": seeds,
        "timesteps": found["timesteps"],
        "n_envs": found["n_envs"],
        "config": None,
        "eval_freq": found["eval_freq"],
    }
    return _run(out, settings, None, jobs, address)


def _ranked(
    search: Path, found: dict[str, Any], rows: list[dict[str, Any]], top: int
) -> tuple[str, list[dict[str, Any]]]:
    """A search's metric and its best ``top`` trials that ran the whole budget, best
    first (``rows``: its trials.json; a trial recorded before the selected-checkpoint
    metric existed gets it from its run)."""
    metric, mode = _metric("search", found)
    if metric == VALIDATION_METRIC[0]:  # a search recorded before this metric: its runs
        for r in rows:
            run = search / _RUNS / str(r.get("trial"))
            if metric not in r and (run / "eval" / "protocol.jsonl").is_file():
                r[metric] = _selected(run).get(metric)
    done = [
        r
        for r in rows
        if not r.get("error") and isinstance(r.get(metric), (int, float)) and r.get("timesteps")
    ]
    full = max((r["timesteps"] for r in done), default=None)
    ranked = sorted(
        (r for r in done if r["timesteps"] == full),
        key=lambda r: -r[metric] if mode == "max" else r[metric],
    )[:top]
    if not ranked:
        raise InputError(f"{search}: no trial of the search finished without error")
    for r in ranked:
        if not (search / "configs" / f"{r['trial']}.yml").exists():
            raise InputError(f"{search}: trial {r['trial']} has no configs/{r['trial']}.yml")
    return metric, ranked


def _recorded_path(out: Path, settings: dict[str, Any], key: str) -> Path | None:
    """A path an experiment's record holds under ``key`` (a confirmation's ``search``
    folder, a search's or seed grid's base ``config`` file), recorded relative to the
    experiment's folder ``out``; older records hold it absolute. None where unset."""
    value = settings.get(key)
    return None if value is None else (Path(out) / value).resolve()


def _search_dir(out: Path, settings: dict[str, Any]) -> Path:
    """A confirmation's search folder (:func:`_recorded_path`)."""
    path = _recorded_path(out, settings, "search")
    if path is None:
        raise InputError(f"{out}: the confirmation's record names no search")
    return path


def _recorded_settings(
    out: Path, marker: Path, kind: str, settings: dict[str, Any]
) -> dict[str, Any]:
    """What ``out/experiment.json`` is to hold after this call's settings are accepted.

    A new ``out``: these settings. An experiment with the same settings: resumed. A seed
    grid whose settings differ only in its seeds: the new seeds join it (its state is its
    run directories, one a seed; the record lists every seed it holds). A folder holding
    only the ``runs/`` of ``spurgear train`` (serial sittings of ``spurgear benchmark``):
    adopted as a seed grid, its runs resumed or kept. A folder holding only a
    confirmation's runs (``CANDIDATE_seed_NNN``, each trained with its candidate's
    settings file and one of the seeds): adopted as this confirmation, its runs resumed or
    kept (a confirmation judged again, under another ranking of the same search, without
    training again). Anything else is refused.
    """
    if not out.exists():
        return settings
    if not marker.exists():
        runs = out / "runs"
        adoptable = (
            kind in ("seeds", "confirm")
            and [p.name for p in out.iterdir()] == ["runs"]
            and runs.is_dir()
            and all(
                _run_seed(kind, settings, p.name) is not None and is_train_run(p)
                for p in runs.iterdir()
            )
        )
        if not adoptable:
            raise InputError(f"{out} exists and is not a spurgear tune experiment")
        held = []
        for run in sorted(runs.iterdir()):
            recorded = read_run_config(run)
            trained = (recorded.get("algo"), run_task(recorded).env_id, int(recorded["seed"]))
            seed = _run_seed(kind, settings, run.name)
            if trained != (settings["algo"], settings["env_id"], seed):
                raise InputError(
                    f"{run} was trained with --algo {trained[0]} --env {trained[1]} --seed "
                    f"{trained[2]}: it is not seed {seed} of this "
                    + ("grid" if kind == "seeds" else "confirmation")
                )
            if kind == "confirm":
                candidate = run.name.rsplit("_seed_", 1)[0]
                path = _search_dir(out, settings) / "configs" / f"{candidate}.yml"
                wanted = yaml.safe_load(path.read_text())[settings["env_id"]]
                if recorded.get("hyperparams") != wanted:
                    raise InputError(f"{run} was not trained with {path}'s settings")
            held.append(seed)
        if kind == "confirm":
            return settings
        return {**settings, "seeds": sorted(set(settings["seeds"]) | set(held))}
    try:
        old = json.loads(marker.read_text())
    except (OSError, ValueError):
        raise InputError(f"{out}: cannot read {marker.name}") from None
    ignored = {"seeds"} if kind == "seeds" else set()
    for key in ("search", "config"):  # the same path, written absolute by an older release
        if key in old and _recorded_path(out, old, key) == _recorded_path(out, settings, key):
            ignored.add(key)
    changed = sorted(k for k in settings if k not in ignored and old.get(k) != settings[k])
    if changed or set(old) != set(settings):
        changed = changed or sorted(set(old) ^ set(settings))
        raise InputError(f"{out} holds another experiment (differs in {', '.join(changed)})")
    if kind == "seeds":
        return {**settings, "seeds": sorted(set(old["seeds"]) | set(settings["seeds"]))}
    return old


def _seed_run_name(name: str) -> int | None:
    """The seed of a seed grid's run directory name ``seed_NNN``; None for any other."""
    digits = name.removeprefix("seed_")
    return int(digits) if name.startswith("seed_") and digits.isdigit() else None


def _run_seed(kind: str, settings: dict[str, Any], name: str) -> int | None:
    """The seed of a run directory named as one of ``kind``'s trials (a seed grid's
    ``seed_NNN``; a confirmation's ``CANDIDATE_seed_NNN`` for one of its candidates and
    seeds); None for any other name."""
    if kind == "seeds":
        return _seed_run_name(name)
    candidate, sep, digits = name.rpartition("_seed_")
    if not (sep and digits.isdigit() and candidate in settings["candidates"]):
        return None
    return int(digits) if int(digits) in settings["seeds"] else None


def _fit(
    kind: str, out: Path, state: Path, settings: dict[str, Any], grace: int | None
) -> list[dict[str, Any]]:
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch

    metric, mode = _metric(kind, settings)
    config = _recorded_path(out, settings, "config")
    base = {
        "root": str(out),
        "algo": settings["algo"],
        "env_id": settings["env_id"],
        "timesteps": settings["timesteps"],
        "n_envs": settings["n_envs"],
        "config": None if config is None else str(config),
        "eval_freq": settings["eval_freq"],
        "validation": metric == VALIDATION_METRIC[0],
    }
    trainable = tune.with_resources(_trial, {"cpu": 1})
    # A seed grid's state is its run directories: every trial resumes its run or, when
    # finished, reports its last evaluation again, so a fresh Tuner is a resume that also
    # retrains a run deleted since (Tune's restored state would call it finished). A
    # search restores Tune's state, the searcher's included.
    if kind == "search" and Path(state).exists() and tune.Tuner.can_restore(str(state)):
        tuner = tune.Tuner.restore(str(state), trainable, resume_errored=True)
    elif kind in ("seeds", "confirm"):
        space = {
            **base,
            "seed": tune.grid_search(settings["seeds"]),
            "name": tune.sample_from(lambda config: f"seed_{config['seed']:03d}"),
        }
        if kind == "confirm":  # each candidate's settings file on each seed
            folder = _search_dir(out, settings) / "configs"
            files = [str(folder / f"{name}.yml") for name in settings["candidates"]]
            space["config"] = tune.grid_search(files)
            space["name"] = tune.sample_from(
                lambda config: f"{Path(config['config']).stem}_seed_{config['seed']:03d}"
            )
        tuner = tune.Tuner(
            trainable,
            param_space=space,
            run_config=tune.RunConfig(storage_path=str(out), name=_EXPERIMENT, verbose=0),
        )
    else:
        total = settings["timesteps"] or 100_000
        space = {**base, "seed": settings["seeds"][0], "name": None, **_space(settings["algo"])}
        tuner = tune.Tuner(
            trainable,
            param_space=space,
            tune_config=tune.TuneConfig(
                metric=metric,
                mode=mode,
                num_samples=settings["trials"],
                search_alg=OptunaSearch(seed=settings["search_seed"]),
                scheduler=ASHAScheduler(
                    time_attr="timesteps",
                    max_t=total,
                    grace_period=grace or max(1, total // 4),
                    reduction_factor=2,
                ),
            ),
            run_config=tune.RunConfig(storage_path=str(out), name=_EXPERIMENT, verbose=0),
        )
    grid = tuner.fit()
    rows = []
    for result in grid:
        cfg = result.config or {}
        name = cfg.get("name") or (
            f"trial_{result.metrics.get('trial_id')}" if result.metrics else ""
        )
        row: dict[str, Any] = {"trial": name, "seed": cfg.get("seed")}
        if kind == "confirm":
            row["candidate"] = Path(cfg["config"]).stem if cfg.get("config") else None
        for key in SEARCH_SPACES[settings["algo"]]:
            if key in cfg:
                row[key] = cfg[key]
        metrics = result.metrics or {}
        row["timesteps"] = metrics.get("timesteps")
        row[metric] = metrics.get(metric)
        for key in ("score", "validation_score"):  # the last evaluation's, for the record
            if key != metric and key in metrics:
                row[key] = metrics[key]
        row["error"] = "" if result.error is None else str(result.error).splitlines()[0]
        rows.append(row)
    return sorted(rows, key=lambda r: str(r["trial"]))


def _write_summary(
    out: Path, kind: str, settings: dict[str, Any], rows: list[dict[str, Any]]
) -> None:
    from baselines.scores import interquartile_mean, iqm_confidence_interval

    metric, mode = _metric(kind, settings)
    values = [r[metric] for r in rows if isinstance(r.get(metric), (int, float))]
    lines = [
        f"# spurgear tune {kind}: {settings['algo']} on {settings['env_id']}",
        "",
        f"{len(rows)} trials; {metric} at each trial's last evaluation "
        f"({'higher' if mode == 'max' else 'lower'} is better){_MEANING.get(metric, '')}.",
        "",
    ]
    if values and kind == "seeds":
        ci = iqm_confidence_interval(values)
        ci_text = "" if ci is None else f", 95 % bootstrap CI [{ci[0]:.2f}, {ci[1]:.2f}]"
        lines += [f"IQM {interquartile_mean(values):.2f}{ci_text}.", ""]
    keys = list(rows[0]) if rows else []
    lines.append("| " + " | ".join(keys) + " |")
    lines.append("|" + "---|" * len(keys))
    for r in rows:
        cells = [
            f"{v:.4g}" if isinstance(v, float) and math.isfinite(v) else str(v) for v in r.values()
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if kind == "search" and values:
        best = (max if mode == "max" else min)(
            (r for r in rows if isinstance(r.get(metric), (int, float))), key=lambda r: r[metric]
        )
        lines += ["", f"Best: {best['trial']} ({metric} {best[metric]:.4g})."]
    files = [("trials.json", json.dumps(rows, indent=2) + "\n")]
    if kind == "confirm":
        record, text = _confirmation(settings, rows, metric, mode)
        lines += text
        files.append(("confirm.json", json.dumps(record, indent=2) + "\n"))
        if record["chosen"] is not None:
            chosen = _search_dir(out, settings) / "configs" / f"{record['chosen']}.yml"
            files.append(("best.yml", chosen.read_text()))
    files.append(("summary.md", "\n".join(lines) + "\n"))
    for name, text in files:
        tmp = out / f".{name}.tmp"
        tmp.write_text(text)
        os.replace(tmp, out / name)


def _confirmation(
    settings: dict[str, Any], rows: list[dict[str, Any]], metric: str, mode: str
) -> tuple[dict[str, Any], list[str]]:
    """A confirmation's choice: per candidate, its search value and the IQM of its
    seeds' values with an interval; the chosen candidate (best IQM; a candidate with a
    failed or missing seed is not chosen). Returns (record, markdown lines)."""
    from baselines.scores import interquartile_mean, iqm_confidence_interval

    seeds = settings["seeds"]
    table, usable = [], {}
    for name, value in zip(settings["candidates"], settings["search_values"], strict=True):
        mine = {r["seed"]: r.get(metric) for r in rows if r.get("candidate") == name}
        per_seed = [mine.get(s) for s in seeds]
        entry: dict[str, Any] = {"candidate": name, "search": value, "per_seed": per_seed}
        if all(isinstance(v, (int, float)) for v in per_seed):
            ci = iqm_confidence_interval(per_seed)
            entry.update(iqm=interquartile_mean(per_seed), ci95=None if ci is None else list(ci))
            usable[name] = entry["iqm"]
        table.append(entry)
    pick = max if mode == "max" else min
    chosen = pick(usable, key=lambda k: usable[k]) if usable else None
    lines = [
        "",
        f"## Confirmation on seeds {', '.join(map(str, seeds))}",
        "",
        f"The search's best {len(table)} trials that ran its whole budget, trained again "
        f"on each seed; {metric} at each run's last evaluation{_MEANING.get(metric, '')}.",
        "",
        f"| candidate | {metric} in the search | per seed | IQM [95 % interval] |",
        "|---|---|---|---|",
    ]
    for e in table:
        cells = ", ".join("failed" if v is None else f"{v:.3f}" for v in e["per_seed"])
        iqm = "-" if "iqm" not in e else f"{e['iqm']:.3f}"
        if e.get("ci95"):
            iqm += f" [{e['ci95'][0]:.3f}, {e['ci95'][1]:.3f}]"
        lines.append(f"| {e['candidate']} | {e['search']:.3f} | {cells} | {iqm} |")
    lines += [
        "",
        f"Chosen: {chosen} (OUT/best.yml)."
        if chosen
        else "Chosen: none (every candidate has a failed seed).",
    ]
    record = {"metric": metric, "seeds": seeds, "candidates": table, "chosen": chosen}
    return record, lines
