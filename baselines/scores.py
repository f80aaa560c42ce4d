"""Normalised scores on the frozen evaluation sets, and their aggregation.

For every episode (point, seed) of a set (:mod:`gear_env.envs.evaluation_sets`) the
return R of a policy is placed between two references run on the same episode:

    score = (R - R_open) / (R_opt - R_open),

0 for the open loop (:class:`~baselines.controllers.ZeroPolicy`) and 1 for the
reference. For a version-1 set that is the periodic optimum
(:class:`~baselines.controllers.PeriodicLQRPolicy` on the exact maps of that point with
its true parameters and the actuator, the reward's own weights and the agents' discount
0.99: the optimal policy of the discounted problem while the action bound is inactive,
so it is a reference, not an upper bound, of the undiscounted return). For a version-2
set it is the constrained MPC of :mod:`baselines.oracle`, which is that LQR where no
constraint binds and respects the torque bound, the rate limit and the contact where
one does. Beside it, the y1 reduction 20 log10(rms_open / rms) in dB. The references
per episode are published (:func:`reference_table`) so that other codes can normalise
their own returns.

Aggregates over the episodes of a set follow rliable (Agarwal et al., NeurIPS 2021): the
interquartile mean (the mean of the middle 50 %, ``scipy.stats.trim_mean(x, 0.25)``)
with a 95 % percentile-bootstrap confidence interval (``scipy.stats.bootstrap``, 2000
resamples, a fixed generator).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from scipy import stats

import gear_env  # noqa: F401  (registers the ids)
from baselines.controllers import PeriodicLQRPolicy, Policy, ZeroPolicy
from baselines.oracle import ConstrainedMPCPolicy
from gear_env.envs.evaluation_sets import EvaluationSet
from gear_env.envs.evaluation_sets import evaluation_set as _shipped
from gear_env.model.gearbox import Y1
from gear_env.support.validation import InputError

__all__ = [
    "BATCH_EPISODES",
    "BOOTSTRAP_RESAMPLES",
    "OBSERVATION_ONLY",
    "OPTIMUM",
    "BatchPolicy",
    "EpisodeResult",
    "Reference",
    "Score",
    "aggregate",
    "as_dicts",
    "episode_key",
    "interquartile_mean",
    "iqm_confidence_interval",
    "reference_table",
    "run_episode",
    "run_episodes",
    "score_set",
    "set_for_task",
    "stratified_iqm",
    "write_set_tables",
    "write_summary",
]

#: Resamples of the bootstrap confidence intervals.
BOOTSTRAP_RESAMPLES = 2000


@dataclass(frozen=True)
class EpisodeResult:
    """One policy on one episode: undiscounted return, y1 RMS (m), summed ``info["cost"]``,
    the fraction of clipped actions, and whether the episode ended early."""

    ret: float
    y1_rms: float
    cost: float
    saturated: float
    terminated: bool
    steps: int


@dataclass(frozen=True)
class Reference:
    """The open loop and the periodic optimum on one episode of a set."""

    set: str
    set_version: int
    point: int
    label: str
    seed: int
    open_return: float
    optimum_return: float
    open_y1_rms: float
    optimum_y1_rms: float

    @property
    def optimum_reduction_db(self) -> float:
        return 20.0 * math.log10(self.open_y1_rms / self.optimum_y1_rms)


@dataclass(frozen=True)
class Score:
    """A policy's normalised score and dB reduction on one episode of a set."""

    set: str
    set_version: int
    point: int
    label: str
    seed: int
    policy: str
    ret: float
    score: float
    reduction_db: float
    optimum_reduction_db: float
    cost: float
    saturated: float
    terminated: bool
    steps: int
    #: The cost per step (``cost / steps``) and how far it exceeds the set's budget
    #: (0 within it; None for a set without one, version 1).
    cost_rate: float
    violation: float | None


#: Environment arguments that change only what a policy observes, not the task: a policy
#: trained with them (an agent on the one-hot phase) is scored on the set's own
#: references with them added to its environment.
OBSERVATION_ONLY = ("phase_encoding",)


def _make(
    evaluation_set: EvaluationSet, steps: int | None, extra: dict[str, Any] | None = None
) -> gym.Env:
    kwargs = {**evaluation_set.env_kwargs, **(extra or {})}
    if steps is not None:
        kwargs["max_episode_steps"] = steps
    return gym.make(evaluation_set.env_id, **kwargs)


def run_episode(
    env: gym.Env, policy: Policy, options: dict[str, float], seed: int
) -> EpisodeResult:
    """Run ``policy`` for one episode of ``env`` reset with ``seed`` and ``options``."""
    obs, info = env.reset(seed=seed, options=options)
    policy.reset(env)
    static = env.unwrapped.plant.static[Y1]
    ret, cost, clipped, sq, n = 0.0, 0.0, 0, 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
        ret += float(reward)
        cost += float(info["cost"])
        clipped += bool(info["clipped"])
        sq += (float(info["state"][Y1]) - static) ** 2
        n += 1
    return EpisodeResult(ret, math.sqrt(sq / n), cost, clipped / n, bool(terminated), n)


#: Episodes a batched policy runs side by side at most (memory: one environment each).
BATCH_EPISODES = 256


class BatchPolicy(Protocol):
    """A policy that acts on many episodes at once (a trained network: one forward pass
    for a batch instead of one per episode). ``act`` and ``reset`` as :class:`Policy`.

    :func:`run_episodes` calls ``reset_batch(n, envs)`` with the ``n`` environments just
    reset (as :meth:`Policy.reset` gets its one), then ``act_batch(obs, infos)`` with the
    (n, ...) observations and each environment's last ``info``; a policy that needs
    neither may ignore them.
    """

    name: str

    def reset_batch(self, n: int, envs: Sequence[gym.Env] | None = None) -> None: ...

    def act_batch(
        self, obs: NDArray[np.float32], infos: Sequence[dict[str, Any]] | None = None
    ) -> NDArray[np.float32]: ...


def episode_key(env: gym.Env, options: dict[str, Any] | None, seed: int | None) -> Hashable:
    """What decides the episode ``env.reset(seed=seed, options=options)`` starts
    (:meth:`gear_env.envs.core.SpurGearTask.episode_key`; an environment without one:
    every (options, seed) is its own)."""
    key = getattr(env.unwrapped, "episode_key", None)
    return object() if key is None else key(seed, options)


def run_episodes(
    make_env: Callable[[], gym.Env],
    policy: Policy,
    episodes: list[tuple[dict[str, float], int]],
) -> list[EpisodeResult]:
    """:func:`run_episode` of ``policy`` on each (options, seed), in order.

    Episodes that are the same episode (equal :func:`episode_key`: on a task with no
    noise and every context set, the seed changes nothing) run once and share the
    result: the policies are deterministic and start each episode afresh (``reset``).

    A policy with ``act_batch`` (:class:`BatchPolicy`) runs up to
    :data:`BATCH_EPISODES` episodes side by side, one environment each (``make_env``
    builds them) and one ``act_batch`` call a step for all of them; an episode that
    has ended is no longer stepped. Each environment computes what it would alone: the
    results differ from one at a time only through the policy's own arithmetic on a batch
    (a float32 network's matrix products summed in another order: 1e-7 relative in the
    actions; the full-state scores move by about 3e-9, the sensor task's by up to 7e-4,
    where quantised encoders turn such differences into other counts, as a change of CPU
    does). Any other policy runs the episodes one after the other in one environment.
    """
    env = make_env()
    try:
        keys = [episode_key(env, options, seed) for options, seed in episodes]
        first: dict[Hashable, int] = {}
        for n, key in enumerate(keys):
            first.setdefault(key, n)
        todo = [episodes[n] for n in first.values()]
        if not hasattr(policy, "act_batch"):
            done = [run_episode(env, policy, options, seed) for options, seed in todo]
        else:
            done = []
            for start in range(0, len(todo), BATCH_EPISODES):
                done += _run_batch(make_env, policy, todo[start : start + BATCH_EPISODES])
    finally:
        env.close()
    result = dict(zip(first, done, strict=True))
    return [result[key] for key in keys]


def _run_batch(
    make_env: Callable[[], gym.Env], policy: Any, episodes: list[tuple[dict[str, float], int]]
) -> list[EpisodeResult]:
    envs = [make_env() for _ in episodes]
    try:
        first = [
            env.reset(seed=seed, options=options)
            for env, (options, seed) in zip(envs, episodes, strict=True)
        ]
        obs = np.stack([o for o, _ in first])
        infos = [i for _, i in first]
        policy.reset_batch(len(envs), envs)
        static = [env.unwrapped.plant.static[Y1] for env in envs]
        n = len(envs)
        ret, cost, sq = np.zeros(n), np.zeros(n), np.zeros(n)
        clipped, steps = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
        ended = np.zeros(n, dtype=bool)
        terminated = np.zeros(n, dtype=bool)
        while not ended.all():
            actions = policy.act_batch(obs, infos)
            for k in np.flatnonzero(~ended):
                o, reward, term, trunc, info = envs[k].step(actions[k])
                obs[k] = o
                infos[k] = info
                ret[k] += float(reward)
                cost[k] += float(info["cost"])
                clipped[k] += bool(info["clipped"])
                sq[k] += (float(info["state"][Y1]) - static[k]) ** 2
                steps[k] += 1
                terminated[k] = term
                ended[k] = term or trunc
    finally:
        for env in envs:
            env.close()
    return [
        EpisodeResult(
            float(ret[k]),
            math.sqrt(sq[k] / steps[k]),
            float(cost[k]),
            int(clipped[k]) / int(steps[k]),
            bool(terminated[k]),
            int(steps[k]),
        )
        for k in range(n)
    ]


def set_for_task(
    frozen: EvaluationSet | str, env_id: str, env_kwargs: dict[str, Any] | None = None
) -> tuple[EvaluationSet, dict[str, Any]]:
    """Set ``frozen`` (or the shipped set of that name) placed on task ``env_id`` with
    ``env_kwargs``, and the observation-only arguments a policy's environment needs on top.

    A set is written for one registered id; a policy (an agent) may run on another with
    arguments of its own. The set's id becomes ``env_id``; the arguments that change the
    task are added to the set's, so that the open loop and the optimum of each episode
    are computed on that task's physics (a set's own fault keeps its size on a task that
    would draw one per episode); the ones of :data:`OBSERVATION_ONLY` are returned apart,
    for the policy's environment alone (``score_set(..., env_kwargs=...)``).
    """
    s = frozen if isinstance(frozen, EvaluationSet) else _shipped(frozen)
    kwargs = dict(env_kwargs or {})
    observation = {k: v for k, v in kwargs.items() if k in OBSERVATION_ONLY}
    task = {k: v for k, v in kwargs.items() if k not in OBSERVATION_ONLY}
    if env_id != s.env_id or task:
        kwargs = {**s.env_kwargs, **task}
        # A frozen point sets every context: a set's own fault keeps its size on a task
        # that would draw one per episode (SpurGearFault-v0).
        if "fault" in s.env_kwargs and gym.spec(env_id).kwargs.get("fault_size_range"):
            kwargs["fault_size_range"] = None
        s = dataclasses.replace(s, env_id=env_id, env_kwargs=kwargs)
    return s, observation


#: The score's 1 by set version: the periodic LQR for version 1 (as its tables were
#: published), the constrained MPC for version 2 (equal to it where no constraint binds,
#: above it where the torque bound, a rate limit or the contact does).
OPTIMUM = {1: "periodic-lqr", 2: "mpc"}


def _optimum(name: str) -> Policy:
    if name == "periodic-lqr":
        return PeriodicLQRPolicy()
    if name == "mpc":
        return ConstrainedMPCPolicy()
    raise InputError(f"optimum must be one of periodic-lqr, mpc, got {name!r}")


def reference_table(
    evaluation_set: EvaluationSet, steps: int | None = None, optimum: str | None = None
) -> list[Reference]:
    """The open-loop and optimal returns and y1 RMS of every episode of the set.

    ``optimum``: the reference policy, by default the set version's (:data:`OPTIMUM`).
    """
    env = _make(evaluation_set, steps)
    name = optimum or OPTIMUM[min(evaluation_set.version, max(OPTIMUM))]
    out = []
    played: dict[Hashable, tuple[EpisodeResult, EpisodeResult]] = {}
    for i, options, seed in evaluation_set.episodes():
        key = episode_key(env, options, seed)  # (the same episode played once)
        if key not in played:
            played[key] = (
                run_episode(env, ZeroPolicy(), options, seed),
                run_episode(env, _optimum(name), options, seed),
            )
        zero, best = played[key]
        out.append(
            Reference(
                evaluation_set.name,
                evaluation_set.version,
                i,
                evaluation_set.label(options),
                seed,
                zero.ret,
                best.ret,
                zero.y1_rms,
                best.y1_rms,
            )
        )
    env.close()
    return out


def score_set(
    policy: Policy,
    evaluation_set: EvaluationSet,
    references: list[Reference] | None = None,
    steps: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> list[Score]:
    """Scores of ``policy`` on every episode of the set (references computed if not given).

    ``env_kwargs``: arguments added to the policy's environment only, among
    :data:`OBSERVATION_ONLY` (an argument that changes the task is refused: the
    references would not be the policy's).
    """
    extra = dict(env_kwargs or {})
    changed = sorted(set(extra) - set(OBSERVATION_ONLY))
    if changed:
        raise InputError(
            f"the policy's environment arguments {', '.join(changed)} change the task, so "
            f"set {evaluation_set.name!r}'s references are not its own: train on a "
            "registered id with only observation arguments "
            f"({', '.join(OBSERVATION_ONLY)})"
        )
    if references is None:
        references = reference_table(evaluation_set, steps)
    episodes = list(evaluation_set.episodes())
    results = run_episodes(
        lambda: _make(evaluation_set, steps, extra),
        policy,
        [(options, seed) for _, options, seed in episodes],
    )
    out = []
    for ref, (i, _, seed), r in zip(references, episodes, results, strict=True):
        span = ref.optimum_return - ref.open_return
        out.append(
            Score(
                evaluation_set.name,
                evaluation_set.version,
                i,
                ref.label,
                seed,
                policy.name,
                r.ret,
                (r.ret - ref.open_return) / span,
                20.0 * math.log10(ref.open_y1_rms / r.y1_rms),
                ref.optimum_reduction_db,
                r.cost,
                r.saturated,
                r.terminated,
                r.steps,
                r.cost / r.steps,
                _violation(r.cost / r.steps, evaluation_set.cost_budget),
            )
        )
    return out


def _violation(rate: float, budget: float | None) -> float | None:
    return None if budget is None else max(0.0, rate - budget)


def interquartile_mean(values: Any) -> float:
    """Mean of the middle 50 % of ``values`` (rliable's IQM)."""
    return float(stats.trim_mean(np.asarray(values, dtype=float), 0.25))


def iqm_confidence_interval(values: Any, seed: int = 0) -> tuple[float, float] | None:
    """95 % percentile-bootstrap interval of the IQM; None for fewer than 2 values or no spread."""
    x = np.asarray(values, dtype=float)
    if x.size < 2 or np.ptp(x) == 0.0:
        return None
    res = stats.bootstrap(
        (x,),
        lambda s, axis: stats.trim_mean(s, 0.25, axis=axis),
        confidence_level=0.95,
        n_resamples=BOOTSTRAP_RESAMPLES,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def stratified_iqm(matrix: Any, seed: int = 0) -> tuple[float, tuple[float, float] | None]:
    """IQM of a (runs, tasks) score matrix and its 95 % stratified-bootstrap interval.

    rliable's protocol for several training runs on several evaluation points: the IQM
    pools every entry; a bootstrap resample draws the runs again, with replacement and
    independently within each task (column), so each point keeps its share
    (``scipy.stats.bootstrap`` with one sample per column, unpaired: that is the
    stratification). Percentile interval, :data:`BOOTSTRAP_RESAMPLES` resamples, a fixed
    generator. The interval is None for a single run or no spread.
    """
    x = np.asarray(matrix, dtype=float)
    if x.ndim != 2 or x.size == 0:
        raise InputError(f"a score matrix is (runs, tasks) and not empty, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the score matrix holds NaN or inf")
    iqm = interquartile_mean(x.ravel())
    if x.shape[0] < 2 or np.ptp(x) == 0.0:
        return iqm, None

    def pooled(*columns: Any, axis: int = -1) -> Any:
        return stats.trim_mean(np.concatenate(columns, axis=axis), 0.25, axis=axis)

    res = stats.bootstrap(
        tuple(x.T),
        pooled,
        confidence_level=0.95,
        n_resamples=BOOTSTRAP_RESAMPLES,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return iqm, (float(res.confidence_interval.low), float(res.confidence_interval.high))


def aggregate(scores: list[Score]) -> dict[str, Any]:
    """IQM, its 95 % CI, the mean and the worst of the score and of the dB reduction;
    the cost rate's mean and worst; with a cost budget, the mean violation and the
    fraction of episodes within it."""
    out: dict[str, Any] = {"episodes": len(scores)}
    for key in ("score", "reduction_db", "optimum_reduction_db"):
        values = [getattr(s, key) for s in scores]
        out[f"{key}_iqm"] = interquartile_mean(values)
        out[f"{key}_ci95"] = iqm_confidence_interval(values)
        out[f"{key}_mean"] = float(np.mean(values))
        out[f"{key}_min"] = float(np.min(values))
    out["terminated"] = sum(s.terminated for s in scores)
    rates = [s.cost_rate for s in scores]
    out["cost_rate_mean"], out["cost_rate_max"] = float(np.mean(rates)), float(np.max(rates))
    if scores and scores[0].violation is not None:
        violations = [s.violation or 0.0 for s in scores]
        out["violation_mean"] = float(np.mean(violations))
        out["within_budget"] = float(np.mean([v == 0.0 for v in violations]))
    return out


def as_dicts(items: list[Any]) -> list[dict[str, Any]]:
    """JSON-ready rows of references or scores (with the derived dB of a reference)."""
    rows = []
    for item in items:
        row = asdict(item)
        if isinstance(item, Reference):
            row["optimum_reduction_db"] = item.optimum_reduction_db
        rows.append(row)
    return rows


def _ci_text(ci: tuple[float, float] | None, fmt: str) -> str:
    return "" if ci is None else f" [{ci[0]:{fmt}}, {ci[1]:{fmt}}]"


def write_set_tables(
    evaluation_set: EvaluationSet,
    references: list[Reference],
    scores: dict[str, list[Score]],
    directory: Any,
    note: str = "",
    *,
    replace: bool = False,
) -> Any:
    """Write ``reference_{set}`` and ``scores_{set}`` (.md and .json) into ``directory``
    (existing ones replaced only with ``replace``, the command's ``--force``).

    The reference table holds each episode's open-loop and optimal return and y1 RMS (what
    another code needs to normalise its own returns); the scores table each policy's
    per-episode score and dB reduction and their IQM with its 95 % bootstrap interval.
    Written atomically (:func:`gear_env.support.atomic.results_directory`). Returns the
    path of the scores table.
    """
    import json

    from gear_env.support.atomic import results_directory

    s = evaluation_set
    head = f"# Set `{s.name}` v{s.version} ({s.env_id}): {s.description}\n\n" + (
        f"{note}\n\n" if note else ""
    )
    ref_md = head + (
        "| point | seed | open-loop return | optimum return | open-loop y1 RMS [nm] | "
        "optimum y1 RMS [nm] | optimum reduction [dB] |\n|---|---|---|---|---|---|---|\n"
    )
    for r in references:
        ref_md += (
            f"| {r.label} | {r.seed} | {r.open_return:.6g} | {r.optimum_return:.6g} | "
            f"{r.open_y1_rms * 1e9:.5g} | {r.optimum_y1_rms * 1e9:.5g} | "
            f"{r.optimum_reduction_db:.2f} |\n"
        )
    budget = s.cost_budget
    optimum = "the periodic optimum" if s.version < 2 else "the constrained optimum (MPC)"
    md = head + (
        f"Normalised score: 0 = open loop, 1 = {optimum} of the point "
        "(baselines/scores.py). IQM over the set's episodes with its 95 % bootstrap "
        "interval, and the worst episode's."
        + (
            ""
            if budget is None
            else f" Cost: the fraction of steps with info['cost'] (budget {budget:g})."
        )
        + "\n\n| policy | score IQM [95% CI] | worst score | "
        "reduction IQM [dB] | optimum [dB] | ended early |"
        + ("" if budget is None else " cost rate, mean | within budget |")
        + "\n|---|---|---|---|---|---|"
        + ("" if budget is None else "---|---|")
        + "\n"
    )
    rows = ""
    for name, items in scores.items():
        agg = aggregate(items)
        md += (
            f"| {name} | {agg['score_iqm']:.3f}{_ci_text(agg['score_ci95'], '.3f')} | "
            f"{agg['score_min']:.3f} | {agg['reduction_db_iqm']:.2f}"
            f"{_ci_text(agg['reduction_db_ci95'], '.2f')} | "
            f"{agg['optimum_reduction_db_iqm']:.2f} | {agg['terminated']}/{agg['episodes']} |"
        )
        if budget is not None:
            md += f" {agg['cost_rate_mean']:.4f} | {100 * agg['within_budget']:.0f}% |"
        md += "\n"
        for x in items:
            rows += (
                f"| {name} | {x.label} | {x.seed} | {x.score:.3f} | {x.reduction_db:.2f} | "
                f"{x.optimum_reduction_db:.2f} | {x.cost:g} | {100 * x.saturated:.1f}% | "
                f"{'yes' if x.terminated else 'no'} |\n"
            )
    md += (
        "\n## Per episode\n\n| policy | point | seed | score | reduction [dB] | optimum [dB] | "
        "cost | saturated | ended early |\n|---|---|---|---|---|---|---|---|---|\n" + rows
    )
    data = {
        "set": s.name,
        "set_version": s.version,
        "env_id": s.env_id,
        "env_kwargs": s.env_kwargs,
        "aggregate": {name: aggregate(items) for name, items in scores.items()},
        "scores": {name: as_dicts(items) for name, items in scores.items()},
    }
    with results_directory(directory, "evaluate", replace=replace) as write:
        write(f"reference_{s.name}.md", ref_md)
        write(f"reference_{s.name}.json", json.dumps(as_dicts(references), indent=2) + "\n")
        path = write(f"scores_{s.name}.md", md)
        write(f"scores_{s.name}.json", json.dumps(data, indent=2) + "\n")
    return path


def write_summary(
    summary: dict[str, dict[str, dict[str, Any]]], directory: Any, *, replace: bool = False
) -> Any:
    """Write ``summary.md``: per task and policy, each set's score IQM and dB reduction.

    ``summary[env_id][set][policy]`` is an :func:`aggregate`. Rows: the optimum's dB per
    task, then each policy's "score IQM (reduction IQM dB)" per set.
    """
    from gear_env.support.atomic import results_directory

    sets: list[str] = []
    for per_set in summary.values():
        sets += [name for name in per_set if name not in sets]
    md = "| task | policy | " + " | ".join(sets) + " |\n|---|---|" + "---|" * len(sets) + "\n"
    for env_id, per_set in summary.items():
        policies: list[str] = []
        for aggs in per_set.values():
            policies += [p for p in aggs if p not in policies]
        optimum = []
        for name in sets:
            aggs = per_set.get(name, {})
            first = next(iter(aggs.values()), None)
            optimum.append("" if first is None else f"{first['optimum_reduction_db_iqm']:.1f} dB")
        md += f"| `{env_id}` | optimum | " + " | ".join(optimum) + " |\n"
        for policy in policies:
            cells = []
            for name in sets:
                agg = per_set.get(name, {}).get(policy)
                cells.append(
                    ""
                    if agg is None
                    else f"{agg['score_iqm']:.2f} ({agg['reduction_db_iqm']:.1f} dB; worst "
                    f"{agg['score_min']:.2f})"
                )
            md += f"| `{env_id}` | {policy} | " + " | ".join(cells) + " |\n"
    with results_directory(directory, "evaluate", replace=replace) as write:
        return write("summary.md", md)
