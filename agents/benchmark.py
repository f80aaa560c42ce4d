"""``spurgear benchmark``: the agents' results table, rerun end to end.

The table's entries are data (``agents/benchmark.toml``): per entry an algorithm, a
registered id, a hyperparameter file, the number of training seeds, the timesteps, and
the frozen sets it is reported on. For each entry the command

1. trains every seed (``WORK/ENTRY/runs/seed_NNN``, a ``spurgear train`` run each; one
   after the other in this process, or as Ray Tune trials with ``jobs`` > 1 or a
   cluster address, :func:`agents.tune.run_trials`). Each run keeps the checkpoint
   with the best normalised score on the frozen ``train`` set (``best/``); a finished
   run is kept, an interrupted one resumed, so a rerun continues;
2. scores each seed's selected model on every episode of the ``report`` sets
   (``heldout``), beside the open loop (0), the periodic optimum (1) and the baselines
   on the same episodes (:class:`agents.selection.SetJudge`);
3. aggregates the (seeds, episodes) matrix of the normalised score and of the dB
   reduction as rliable does: the interquartile mean with a 95 % stratified-bootstrap
   interval (:func:`baselines.scores.stratified_iqm`); and the agents' dB as a fraction
   of the optimum's on the same episodes;
4. draws the learning curves (the ``train``-set score at each evaluation: IQM over the
   seeds with its 95 % bootstrap band) and a generalisation sweep (the score against
   the mesh frequency from 350 to 950 Hz, the training box being 450-750 Hz);
5. publishes each seed's selected model as a run directory (``OUT/models/ENTRY/
   seed_NNN``: ``model.zip``, ``vecnormalize.npz``, ``config.yml``, ``selection.json``)
   that ``spurgear evaluate`` and :func:`evaluate_published` load, and the folder's
   SHA-256 manifest (``OUT/models/MANIFEST.json``), checked whenever one is loaded;
6. writes ``OUT/agents.md`` and ``OUT/agents.json`` (every number per seed and
   episode, the wall time per seed, the command), ``OUT/agents_learning_curves.png`` and
   ``OUT/agents_speed_sweep.png``.

``OUT`` (default ``runs/results``) holds what is published, ``WORK`` (default
``runs/benchmark``) the training runs (checkpoints, TensorBoard logs), which are not.
A folder that holds a table (``agents.json``) is replaced only by the command that made
it, and only with ``force``.

``quick=True`` runs the same pipeline with 2 seeds, one PPO rollout (or 1000 SAC steps)
each and 256-step report episodes: a test of the pipeline, not a result. Its folders are
scratch ones by default (``runs/scratch/benchmark-quick`` and ``...-work``), never the
published ones.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.protocol_log import protocol_scores, sittings_wall_time
from agents.run_files import (
    NORMALIZATION,
    has_normalization,
    read_run_config,
    write_manifest,
)
from agents.selection import SetJudge
from agents.train import (
    HYPERPARAMS,
    ON_POLICY,
    finished_run,
    load_agent,
    load_hyperparams,
    resolve_task,
    train,
)
from baselines.scores import (
    as_dicts,
    interquartile_mean,
    iqm_confidence_interval,
    stratified_iqm,
)
from gear_env.envs.evaluation_sets import evaluation_set
from gear_env.envs.registration import BENCHMARK
from gear_env.support.atomic import (
    OutputExistsError,
    read_marker,
    results_directory,
    write_marker,
)
from gear_env.support.validation import InputError, integer

__all__ = [
    "SPEC",
    "Entry",
    "benchmark_folders",
    "evaluate_published",
    "load_spec",
    "run_benchmark",
]

#: The shipped table.
SPEC = Path(__file__).parent / "benchmark.toml"
#: Baselines scored beside the agents on the report sets (the sensor task adds LQG).
BASELINES = ("feedforward", "fxlms")
#: The training speeds of the benchmark ids [Hz] (shaded in the sweep's figure).
BENCHMARK_SPEEDS = BENCHMARK["mesh_frequency_range"]
#: Design tasks: held-out operating points (the first of an episode reset with seed
#: DESIGN_SEED + i; training uses the run seed's independent streams
#: (gear_env.support.seeding), the protocol 10000 + i).
DESIGN_POINTS = 64
DESIGN_SEED = 20_000
QUICK_DESIGN_POINTS = 4
#: The normalised scores the figures show at most (down to as far below the open loop as
#: the optimum is above it); what lies outside is in agents.md and agents.json.
SCORE_AXIS = (-1.0, 1.25)
#: Quick mode: seeds, report-episode length.
QUICK_SEEDS = 2
QUICK_STEPS = 256


@dataclass(frozen=True)
class Entry:
    """One row group of the table (see ``agents/benchmark.toml``)."""

    name: str
    title: str
    algo: str
    env: str
    config: Path
    seeds: int
    timesteps: int | None
    report: tuple[str, ...]

    def command(self, seed: int) -> str:
        """The ``spurgear train`` command of one seed."""
        steps = "" if self.timesteps is None else f" --timesteps {self.timesteps}"
        config = shown_path(self.config)
        return (
            f"spurgear train --algo {self.algo} --env {self.env} --config {config}"
            f"{steps} --seed {seed}"
        )


def shown_path(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


_ENTRY_KEYS = {"title", "algo", "env", "config", "seeds", "timesteps", "report"}


def load_spec(path: str | Path | None = None) -> dict[str, Entry]:
    """The entries of a benchmark file (default the shipped one), checked.

    Raises
    ------
    InputError
        Naming the file and the entry, on an unknown key, an unknown id, algorithm or
        set, or a hyperparameter file without an entry for the id.
    """
    path = SPEC if path is None else Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot read the benchmark table: {exc}") from None
    raw = data.get("entries")
    if not isinstance(raw, dict) or not raw:
        raise InputError(f"{path}: no [entries.NAME] tables")
    out = {}
    for name, item in raw.items():
        where = f"{path}: entries.{name}"
        entry = parse_entry(name, where, item, _ENTRY_KEYS)
        report = tuple(str(s) for s in item.get("report", ["heldout"]))
        for name_ in report:
            report_set(name_)
        timesteps = item.get("timesteps")
        out[name] = dataclasses.replace(
            entry,
            timesteps=None
            if timesteps is None
            else integer(f"{where} timesteps", timesteps, low=1),
            report=report,
        )
    return out


def parse_entry(name: str, where: str, item: Any, keys: set[str]) -> Entry:
    """An entry table, checked: a table, of ``keys`` only, with an algorithm, an id, a
    hyperparameter file holding an entry for the id, and seeds; its timesteps and report
    sets are the caller's (None and () here)."""
    if not isinstance(item, dict):
        raise InputError(f"{where} must be a table")
    unknown = set(item) - keys
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    for key in ("algo", "env", "config", "seeds"):
        if key not in item:
            raise InputError(f"{where}: missing {key}")
    config = Path(str(item["config"]))
    if not config.is_absolute() and not config.exists():
        config = HYPERPARAMS / config
    task = resolve_task(env_id=str(item["env"]))
    load_hyperparams(str(item["algo"]), task.env_id, config)  # refuses a bad entry now
    return Entry(
        name=name,
        title=str(item.get("title", name)),
        algo=str(item["algo"]),
        env=task.env_id,
        config=config,
        seeds=integer(f"{where} seeds", item["seeds"], low=1),
        timesteps=None,
        report=(),
    )


def report_set(name: str) -> Any:
    """A report set by name, a sealed one included: this command is the report, the one
    reader of the version-2 test sets (tests/test_evaluation_sets.py holds the rest of
    agents/ and baselines/ to that)."""
    return evaluation_set(name, unseal=True)


def quick_timesteps(entry: Entry) -> int:
    hp = load_hyperparams(entry.algo, entry.env, entry.config)
    if entry.algo in ON_POLICY:
        return int(hp.get("n_steps", 2048)) * int(hp.get("n_envs", 1))
    return 1000


def train_seeds(
    entry: Entry,
    root: Path,
    seeds: list[int],
    timesteps: int | None,
    jobs: int,
    address: Any,
    eval_freq: int | None = None,
) -> None:
    runs = root / "runs"
    if jobs > 1 or address is not None:
        from agents.tune import run_trials

        run_trials(
            "seeds",
            root,
            algo=entry.algo,
            env_id=entry.env,
            seeds=seeds,
            timesteps=timesteps,
            config=entry.config,
            jobs=jobs,
            address=address,
            eval_freq=eval_freq,
        )
        return
    for seed in seeds:
        run = runs / f"seed_{seed:03d}"
        if finished_run(run, timesteps):
            continue
        train(
            algo=entry.algo,
            env_id=entry.env,
            timesteps=timesteps,
            seed=seed,
            out=run,
            config=None if run.exists() else entry.config,
            resume=run.exists(),
            eval_freq=eval_freq,
        )


def _curve(runs: list[Path], key: str = "score") -> dict[str, list[Any]]:
    """The protocol's ``key`` at each evaluation (torque: the ``train``-set score): IQM
    over the seeds and its band."""
    per_run = [protocol_scores(run, key) for run in runs]
    common = sorted(set.intersection(*(set(p) for p in per_run)))
    return {"timesteps": common, **iqm_bands([[p[t] for p in per_run] for t in common])}


def iqm_bands(columns: Any) -> dict[str, list[float]]:
    """Per column of per-seed values: the IQM and its 95 % bootstrap interval (the IQM
    itself at both ends where there is no interval)."""
    out: dict[str, list[float]] = {"iqm": [], "low": [], "high": []}
    for values in columns:
        iqm = interquartile_mean(values)
        ci = iqm_confidence_interval(values)
        out["iqm"].append(iqm)
        out["low"].append(iqm if ci is None else ci[0])
        out["high"].append(iqm if ci is None else ci[1])
    return out


def _plot_curves(curves: dict[str, dict[str, list[Any]]], path: Path) -> None:
    from gear_env.support.plotting import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for name, c in curves.items():
        band_line(ax, np.array(c["timesteps"]) / 1e6, c, name)
    ax.axhline(0.0, color="0.5", lw=0.8, ls=":", label="open loop")
    finish_figure(
        plt,
        fig,
        ax,
        path,
        "environment steps [millions]",
        "normalised score on `train` (IQM over seeds)",
        "Learning curves, 95 % bootstrap band over the seeds",
    )


def band_line(ax: Any, x: Any, c: dict[str, list[float]], name: str, **style: Any) -> None:
    (line,) = ax.plot(x, c["iqm"], label=name, **style)
    ax.fill_between(x, c["low"], c["high"], color=line.get_color(), alpha=0.25)


def finish_figure(
    plt: Any,
    fig: Any,
    ax: Any,
    path: Path,
    xlabel: str,
    ylabel: str,
    title: str,
    reference: str = "periodic optimum",
) -> None:
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label=reference)
    bottom, top = ax.get_ylim()
    low, high = SCORE_AXIS
    if bottom < low or top > high:  # one failing seed's band would flatten every curve
        ax.set_ylim(max(bottom, low), min(top, high))
        note = f"axis cut to [{low:g}, {high:g}]; every value is in agents.json"
        ax.text(0.01, 0.01, note, transform=ax.transAxes, fontsize=7, color="0.4")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def check_published(targets: list[Path]) -> None:
    """Refuse, before any work, to publish over a folder this command did not publish."""
    for target in targets:
        if target.exists() and (read_marker(target) or {}).get("command") != "benchmark":
            raise OutputExistsError(f"{target} exists and was not published by spurgear benchmark")


def publish_model(
    run: Path, model: Path, stats: Path, target: Path, selection: str | None
) -> None:
    """Copy one model of a run, with its statistics (``stats``, npz, where the run
    normalises) and ``selection.json``'s text, as a loadable run directory (replacing
    only a model this command published before)."""
    check_published([target])
    if not stats.exists() and has_normalization(stats.parent, stats.stem):
        raise InputError(
            f"{stats.parent} holds pickled statistics: convert the run first "
            f"(spurgear convert-run {run} --trust), then rerun"
        )
    tmp = target.with_name(f".{target.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    write_marker(tmp, "benchmark")
    shutil.copy2(run / "config.yml", tmp / "config.yml")
    shutil.copy2(model, tmp / "model.zip")
    if stats.exists():
        shutil.copy2(stats, tmp / NORMALIZATION)
    if selection is not None:
        (tmp / "selection.json").write_text(selection)
    if target.exists():
        shutil.rmtree(target)
    tmp.rename(target)


def _publish(run: Path, target: Path, selection: bool = True) -> None:
    """A run's selected model (``best/``); ``selection``: torque runs' train-set choice
    (design runs: EvalCallback's, no record)."""
    best = run / "best"
    record = (best / "selection.json").read_text() if selection else None
    publish_model(run, best / "best_model.zip", best / NORMALIZATION, target, record)


#: Mesh frequencies of the generalisation sweep [Hz]: the training box is 450-750 Hz.
SWEEP_FREQUENCIES = tuple(float(f) for f in range(350, 951, 50))
QUICK_SWEEP_FREQUENCIES = (400.0, 600.0, 900.0)


def _speed_sweep(
    entry: Entry, agents: list[Any], frequencies: tuple[float, ...], steps: int | None
) -> dict[str, list[float]]:
    """Score (IQM over the seeds, band) against the mesh frequency, the rest of the first
    report set's first point kept (its load, gearbox and fault): how far the agents carry
    beyond the speeds they trained on."""
    base = report_set(entry.report[0])
    sweep = dataclasses.replace(
        base,
        name="speed_sweep",
        description=f"the first point of {base.name} at other mesh frequencies",
        points=tuple(dict(base.points[0], mesh_frequency=f) for f in frequencies),
        seeds=(0,),
    )
    judge = SetJudge(sweep, entry.env, agents[0].env_kwargs, steps=steps)
    per_seed = np.array([[s.score for s in judge.scores(a)] for a in agents])
    return {
        "mesh_frequency": list(frequencies),
        **iqm_bands(per_seed.T),
        "optimum_reduction_db": [r.optimum_reduction_db for r in judge.references],
    }


def _plot_sweeps(sweeps: dict[str, dict[str, list[float]]], path: Path) -> None:
    from gear_env.support.plotting import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    low, high = BENCHMARK_SPEEDS
    ax.axvspan(low, high, color="0.9", label="training speeds")
    for name, c in sweeps.items():
        band_line(ax, c["mesh_frequency"], c, name, marker="o")
    finish_figure(
        plt,
        fig,
        ax,
        path,
        "mesh frequency [Hz]",
        "normalised score (IQM over seeds)",
        "The selected agents beyond their training speeds",
    )


class _FixedDesign:
    """Always the same design action (a reference beside a design agent)."""

    def __init__(self, action: Any, name: str) -> None:
        self.action, self.name = action, name

    def reset(self, env: Any) -> None:
        pass

    def act(self, obs: Any, info: Any) -> Any:
        return self.action


def _fixed_designs(env_id: str) -> list[_FixedDesign]:
    """The lowest and the highest design of the task's design space."""
    import gymnasium as gym

    space = gym.spec(env_id).kwargs.get("design_space", "grid")
    if space == "continuous":
        return [
            _FixedDesign(np.array([-1.0], dtype=np.float32), "lowest design"),
            _FixedDesign(np.array([1.0], dtype=np.float32), "highest design"),
        ]
    env = gym.make(env_id)
    n = int(env.action_space.n)
    env.close()
    return [
        _FixedDesign(np.array(0), "lowest design"),
        _FixedDesign(np.array(n - 1), "highest design"),
    ]


def _score_design(
    entry: Entry, runs: list[Path], points: int
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Design tasks: each seed's regret against brute force on held-out operating points."""
    from baselines.evaluate import design_episodes

    agents = [load_agent(run, "best") for run in runs]
    first = design_episodes(agents[0], points, DESIGN_SEED, entry.env)
    best = first["best"]
    per_seed = [first] + [
        design_episodes(a, points, DESIGN_SEED, entry.env, best) for a in agents[1:]
    ]
    regret = np.array([p["regrets"] for p in per_seed])
    iqm, ci = stratified_iqm(regret)
    fixed = {
        f.name: design_episodes(f, points, DESIGN_SEED, entry.env, best)["regrets"]
        for f in _fixed_designs(entry.env)
    }
    aggregates = {
        "points": points,
        "first_seed": DESIGN_SEED,
        "seeds": len(runs),
        "regret_iqm": iqm,
        "regret_ci95": ci,
        "regret_mean": float(regret.mean()),
        "regret_max": float(regret.max()),
        "baselines": {
            name: {"regret_iqm": interquartile_mean(v), "regret_mean": float(np.mean(v))}
            for name, v in fixed.items()
        },
    }
    results = {
        "agents": {run.name: p["regrets"] for run, p in zip(runs, per_seed, strict=True)},
        "best_rewards": best,
        "baselines": fixed,
    }
    return aggregates, results


def _score_entry(
    entry: Entry, runs: list[Path], agents: list[Any], steps: int | None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Per report set: the agents' (one per run) per-seed scores, the baselines', the
    aggregates."""
    from baselines.policies import make_policy

    env_kwargs = agents[0].env_kwargs
    sensors = resolve_task(env_id=entry.env).kwargs.get("observation") == "sensors"
    baselines = (*BASELINES, "lqg") if sensors else BASELINES
    results: dict[str, Any] = {}
    aggregates: dict[str, Any] = {}
    for set_name in entry.report:
        judge = SetJudge(report_set(set_name), entry.env, env_kwargs, steps=steps)
        per_seed = [judge.scores(a) for a in agents]
        score = np.array([[s.score for s in seed] for seed in per_seed])
        db = np.array([[s.reduction_db for s in seed] for seed in per_seed])
        optimum_db = np.array([s.optimum_reduction_db for s in per_seed[0]])
        score_iqm, score_ci = stratified_iqm(score)
        db_iqm, db_ci = stratified_iqm(db)
        fraction_iqm, fraction_ci = stratified_iqm(db / optimum_db[None, :])
        others = {}
        for name in baselines:
            items = judge.scores(make_policy(name))
            others[name] = {
                "score_iqm": interquartile_mean([s.score for s in items]),
                "reduction_db_iqm": interquartile_mean([s.reduction_db for s in items]),
                "scores": as_dicts(items),
                "matrix": np.array([[s.score for s in items]]),
            }
        stats = score_statistics(score, {k: v.pop("matrix") for k, v in others.items()})
        stats["cost"] = cost_summary(per_seed, judge.set.cost_budget)
        aggregates[set_name] = {
            "set_version": judge.set.version,
            "seeds": len(runs),
            "episodes": score.shape[1],
            "score_iqm": score_iqm,
            "score_ci95": score_ci,
            "reduction_db_iqm": db_iqm,
            "reduction_db_ci95": db_ci,
            "fraction_of_optimum_db_iqm": fraction_iqm,
            "fraction_of_optimum_db_ci95": fraction_ci,
            "optimum_reduction_db_iqm": interquartile_mean(optimum_db),
            "ended_early": int(sum(s.terminated for seed in per_seed for s in seed)),
            "baselines": {
                k: {"score_iqm": v["score_iqm"], "reduction_db_iqm": v["reduction_db_iqm"]}
                for k, v in others.items()
            },
            "statistics": stats,
        }
        results[set_name] = {
            "agents": {
                run.name: as_dicts(items) for run, items in zip(runs, per_seed, strict=True)
            },
            "references": as_dicts(judge.references),
            "baselines": {k: v["scores"] for k, v in others.items()},
        }
    return aggregates, results


#: Thresholds of the performance profiles (normalised score).
PROFILE_TAUS = tuple(round(0.1 * k, 1) for k in range(13))


def score_statistics(score: Any, baselines: dict[str, Any]) -> dict[str, Any]:
    """rliable's estimates of a (seeds, episodes) score matrix (baselines.statistics):
    IQM, mean, median and optimality gap with 10 000-resample stratified intervals, the
    probability that a seed beats each baseline on an episode, the performance profile."""
    from baselines.statistics import aggregate_estimates, improvement_estimate, profile_estimates

    def pair(estimate: Any) -> dict[str, Any]:
        return {"point": estimate[0], "ci95": estimate[1]}

    profile, band = profile_estimates(score, PROFILE_TAUS)
    return {
        "aggregates": {k: pair(v) for k, v in aggregate_estimates(score).items()},
        "improvement_over": {
            k: pair(improvement_estimate(score, m)) for k, m in baselines.items()
        },
        "profile": {
            "tau": list(PROFILE_TAUS),
            "fraction": profile.tolist(),
            "band": None if band is None else band.tolist(),
        },
    }


def cost_summary(per_seed: list[Any], budget: float | None) -> dict[str, Any]:
    """The agents' cost per step over every (seed, episode), and against the budget."""
    rates = np.array([s.cost_rate for seed in per_seed for s in seed])
    out: dict[str, Any] = {"budget": budget, "rate_mean": float(rates.mean())}
    out["rate_max"] = float(rates.max())
    if budget is not None:
        out["within_budget"] = float(np.mean(rates <= budget))
        out["violation_mean"] = float(np.mean(np.maximum(rates - budget, 0.0)))
    return out


def wall_times(runs: list[Path]) -> list[float]:
    return [sittings_wall_time(run) for run in runs]


def _ci(ci: Any, fmt: str) -> str:
    return "" if ci is None else f" [{ci[0]:{fmt}}, {ci[1]:{fmt}}]"


def _markdown(summary: dict[str, Any]) -> str:
    lines = [
        "# Agents on the frozen sets (`spurgear benchmark`)",
        "",
        f"Command: `{summary['command']}`."
        + (" Quick mode: a pipeline check, not a result." if summary["quick"] else ""),
        "",
        "Per entry, every training seed's checkpoint selected on its task's frozen train "
        "set, scored on every episode of the report set. Normalised score: 0 = open loop, "
        "1 = the set version's reference of the episode (version 1: the periodic optimum; "
        "version 2: the constrained MPC). IQM over (seeds x episodes) with its 95 % "
        "stratified-bootstrap interval (rliable's protocol); '% of optimum dB': the agent's "
        "dB reduction over the optimum's on the same episode, IQM.",
        "",
        "| entry | set | seeds | score IQM [95% CI] | reduction IQM [dB] [95% CI] | "
        "% of optimum dB [95% CI] | optimum [dB] | feedforward | FxLMS | LQG | "
        "wall time / seed [min] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, e in summary["entries"].items():
        wall = np.array(e["wall_time_s"]) / 60.0
        for set_name, a in e["aggregates"].items():
            ff, fx = a["baselines"]["feedforward"], a["baselines"]["fxlms"]
            lqg = a["baselines"].get("lqg")
            lqg_text = (
                "-"
                if lqg is None
                else f"{lqg['score_iqm']:.3f} ({lqg['reduction_db_iqm']:.1f} dB)"
            )
            frac_ci = a["fraction_of_optimum_db_ci95"]
            frac_text = (
                "" if frac_ci is None else f" [{100 * frac_ci[0]:.0f}, {100 * frac_ci[1]:.0f}]"
            )
            lines.append(
                f"| {name} | {set_name} v{a['set_version']} | {a['seeds']} | "
                f"{a['score_iqm']:.3f}{_ci(a['score_ci95'], '.3f')} | "
                f"{a['reduction_db_iqm']:.2f}{_ci(a['reduction_db_ci95'], '.2f')} | "
                f"{100 * a['fraction_of_optimum_db_iqm']:.0f}{frac_text} | "
                f"{a['optimum_reduction_db_iqm']:.2f} | "
                f"{ff['score_iqm']:.3f} ({ff['reduction_db_iqm']:.1f} dB) | "
                f"{fx['score_iqm']:.3f} ({fx['reduction_db_iqm']:.1f} dB) | {lqg_text} | "
                f"{wall.mean():.1f} (max {wall.max():.1f}) |"
            )
    lines += _statistics_markdown(summary)
    if summary["designs"]:
        lines += [
            "",
            "## Design tasks",
            "",
            "Regret against the brute force's best design (lower is better, 0 = the "
            "optimum) on held-out operating points (seeds 20000 + i of the task's own "
            "distribution; training and selection use other seeds), IQM over (seeds x "
            "points) with its 95 % stratified-bootstrap interval.",
            "",
            "| entry | seeds x points | regret IQM [95% CI] | mean | max | lowest design "
            "(IQM) | highest design (IQM) | wall time / seed [min] |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, e in summary["designs"].items():
            a = e["aggregates"]
            wall = np.array(e["wall_time_s"]) / 60.0
            low, high = a["baselines"]["lowest design"], a["baselines"]["highest design"]
            lines.append(
                f"| {name} | {a['seeds']} x {a['points']} | {a['regret_iqm']:.4f}"
                f"{_ci(a['regret_ci95'], '.4f')} | {a['regret_mean']:.4f} | "
                f"{a['regret_max']:.4f} | {low['regret_iqm']:.4f} | {high['regret_iqm']:.4f} | "
                f"{wall.mean():.1f} (max {wall.max():.1f}) |"
            )
    lines += ["", "## Entries", ""]
    for name, e in {**summary["entries"], **summary["designs"]}.items():
        chosen = e.get("selected_timesteps")
        lines += [
            f"- **{name}**: {e['title']}; `{e['command']}` for seeds 0 to {e['seeds'] - 1}; "
            f"{e['timesteps']} steps per seed."
            + (
                ""
                if chosen is None
                else " Selected checkpoints (steps): " + ", ".join(str(s) for s in chosen) + "."
            )
        ]
    lines += ["", "## Per seed (report sets)", ""]
    lines += ["| entry | set | seed | score IQM | reduction IQM [dB] |", "|---|---|---|---|---|"]
    for name, e in summary["entries"].items():
        for set_name, per in e["per_seed"].items():
            for seed, row in per.items():
                lines.append(
                    f"| {name} | {set_name} | {seed} | {row['score_iqm']:.3f} | "
                    f"{row['reduction_db_iqm']:.2f} |"
                )
    return "\n".join(lines) + "\n"


def _statistics_markdown(summary: dict[str, Any]) -> list[str]:
    """The rliable estimates of every entry and set, to two decimals."""
    from baselines.statistics import format_estimate

    lines = [
        "",
        "## Statistics (rliable's recommendations)",
        "",
        "Over (seeds x episodes): IQM, mean, median and optimality gap (1 - the mean of "
        "min(score, 1)) with 95 % stratified-bootstrap intervals of 10 000 resamples; "
        "P(agent > baseline): the probability that a seed's score beats the baseline's on "
        "an episode; the cost rate: the fraction of steps with info['cost'], against the "
        "set's budget where it has one.",
        "",
        "| entry | set | IQM | mean | median | optimality gap | P(> feedforward) | "
        "P(> FxLMS) | cost rate (within budget) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, e in summary["entries"].items():
        for set_name, a in e["aggregates"].items():
            st = a.get("statistics")
            if st is None:
                continue
            agg, imp, cost = st["aggregates"], st["improvement_over"], st["cost"]

            def text(d: dict[str, Any]) -> str:
                return format_estimate((d["point"], d["ci95"]))

            budget = (
                ""
                if cost["budget"] is None
                else f" ({100 * cost['within_budget']:.0f}% within {cost['budget']:g})"
            )
            lines.append(
                f"| {name} | {set_name} | {text(agg['iqm'])} | {text(agg['mean'])} | "
                f"{text(agg['median'])} | {text(agg['optimality_gap'])} | "
                f"{text(imp['feedforward'])} | {text(imp['fxlms'])} | "
                f"{cost['rate_mean']:.4f}{budget} |"
            )
    return lines


#: Default folders: (published, training runs), and those of a quick run.
FOLDERS = (Path("runs/results"), Path("runs/benchmark"))
QUICK_FOLDERS = (Path("runs/scratch/benchmark-quick"), Path("runs/scratch/benchmark-quick-work"))


def benchmark_folders(
    quick: bool, out: str | Path | None = None, work: str | Path | None = None
) -> tuple[Path, Path]:
    """(out, work) of a run: the given ones, else the defaults (quick: scratch ones)."""
    folders = QUICK_FOLDERS if quick else FOLDERS
    return (
        folders[0] if out is None else Path(out),
        folders[1] if work is None else Path(work),
    )


def _check_replace(out: Path, command: str, force: bool) -> None:
    """Refuse to replace a table made by another command, or any table without force."""
    path = out / "agents.json"
    if not path.exists():
        return
    try:
        made_by = json.loads(path.read_text()).get("command")
    except (OSError, ValueError, AttributeError):
        made_by = None
    if made_by != command:
        raise OutputExistsError(
            f"{out} holds the table of `{made_by}`, not of `{command}`: it is replaced only "
            "by the command that made it; choose another --out"
        )
    if not force:
        raise OutputExistsError(
            f"{out} holds the results of `{command}`; pass --force to replace them"
        )


def run_benchmark(
    out: str | Path | None = None,
    work: str | Path | None = None,
    entries: list[str] | None = None,
    quick: bool = False,
    jobs: int = 1,
    address: str | None = None,
    spec: str | Path | None = None,
    force: bool = False,
) -> Path:
    """Train, evaluate, aggregate and publish the table's entries; returns summary.md.

    Parameters
    ----------
    out : path, optional
        Where the table, the figure and the models are published (default
        ``runs/results``; quick: ``runs/scratch/benchmark-quick``).
    work : path, optional
        Where the training runs go; a rerun continues them (default ``runs/benchmark``;
        quick: ``runs/scratch/benchmark-quick-work``).
    entries : list of str, optional
        Names of the entries to run (default all).
    quick : bool
        2 seeds, one rollout each, 256-step report episodes (see the module docstring).
    jobs : int
        1: seeds one after the other in this process; more: Ray Tune trials on that
        many CPUs.
    address : str, optional
        A Ray cluster to run the seeds on.
    spec : path, optional
        Another benchmark file (default ``agents/benchmark.toml``).
    force : bool
        Replace the table in ``out`` if this same command made it (else refused).
    """
    table = load_spec(spec)
    names = list(table) if entries is None else list(entries)
    for name in names:
        if name not in table:
            raise InputError(f"unknown benchmark entry {name!r}; known: {', '.join(table)}")
    jobs = integer("jobs", jobs, low=1)
    out, work = benchmark_folders(quick, out, work)
    steps = QUICK_STEPS if quick else None
    summary: dict[str, Any] = {
        "command": "spurgear benchmark"
        + (f" --entries {','.join(names)}" if entries is not None else "")
        + (" --quick" if quick else ""),
        "quick": quick,
        "entries": {},
        "designs": {},
    }
    # Created and marked (or checked) before the models go in; runs/results is an
    # `evaluate` folder, and this command's files there are its own.
    accept = ("benchmark", "evaluate")
    _check_replace(out, summary["command"], force)
    for name in names:  # a model folder of someone else's is refused before any work
        seeds = range(QUICK_SEEDS if quick else table[name].seeds)
        check_published([out / "models" / name / f"seed_{s:03d}" for s in seeds])
    with results_directory(out, "benchmark", accept=accept, replace=True):
        pass
    curves, sweeps = {}, {}
    for name in names:
        entry = table[name]
        seeds = list(range(QUICK_SEEDS if quick else entry.seeds))
        timesteps = quick_timesteps(entry) if quick else entry.timesteps
        root = work / name
        train_seeds(entry, root, seeds, timesteps, jobs, address)
        runs = [root / "runs" / f"seed_{s:03d}" for s in seeds]
        config = read_run_config(runs[0])
        common = {
            "title": entry.title,
            "algo": entry.algo,
            "env": entry.env,
            "config": shown_path(entry.config),
            "seeds": len(seeds),
            "timesteps": int(config["timesteps"]),
            "command": entry.command(0).removesuffix(" --seed 0") + " --seed S",
            "wall_time_s": wall_times(runs),
        }
        if resolve_task(env_id=entry.env).action_mode != "torque":
            points = QUICK_DESIGN_POINTS if quick else DESIGN_POINTS
            aggregates, results = _score_design(entry, runs, points)
            summary["designs"][name] = {
                **common,
                "aggregates": aggregates,
                "curve": _curve(runs, "mean_regret"),
                "results": results,
            }
            for run in runs:
                _publish(run, out / "models" / name / run.name, selection=False)
            continue
        agents = [load_agent(r, "best") for r in runs]
        aggregates, results = _score_entry(entry, runs, agents, steps)
        curves[name] = _curve(runs)
        frequencies = QUICK_SWEEP_FREQUENCIES if quick else SWEEP_FREQUENCIES
        sweeps[name] = _speed_sweep(entry, agents, frequencies, steps)
        per_seed: dict[str, Any] = {}
        for set_name, res in results.items():
            per_seed[set_name] = {}
            for seed, rows in res["agents"].items():
                per_seed[set_name][seed] = {
                    "score_iqm": interquartile_mean([r["score"] for r in rows]),
                    "reduction_db_iqm": interquartile_mean([r["reduction_db"] for r in rows]),
                }
        summary["entries"][name] = {
            **common,
            "selected_timesteps": [
                int(json.loads((r / "best" / "selection.json").read_text())["timesteps"])
                for r in runs
            ],
            "aggregates": aggregates,
            "per_seed": per_seed,
            "curve": curves[name],
            "speed_sweep": sweeps[name],
            "results": results,
        }
        for run in runs:
            _publish(run, out / "models" / name / run.name)
    write_manifest(out / "models")
    with results_directory(out, "benchmark", accept=accept, replace=True) as write:
        write("agents_learning_curves.png", lambda p: _plot_curves(curves, p))
        write("agents_speed_sweep.png", lambda p: _plot_sweeps(sweeps, p))
        write("agents.json", json.dumps(summary, indent=2, default=json_default) + "\n")
        return write("agents.md", _markdown(summary))


def json_default(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    raise TypeError(f"not JSON: {type(value).__name__}")


def evaluate_published(
    model_dir: str | Path, set_name: Any = "heldout", steps: int | None = None
) -> list[Any]:
    """The scores of a published model (``OUT/models/ENTRY/seed_NNN``, or a protocol-2
    ``OUT/models/ENTRY/budget_B/seed_NNN``) on a frozen set (a name, or a set)."""
    agent = load_agent(model_dir, "model")  # checks the folder's manifest first
    frozen = report_set(set_name) if isinstance(set_name, str) else set_name
    judge = SetJudge(frozen, agent.env_id, agent.env_kwargs, steps=steps)
    return judge.scores(agent)
