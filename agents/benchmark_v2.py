"""``spurgear benchmark --spec agents/benchmark_v2.toml``: the agents' table on protocol v2.

The version-2 protocol (docs/agents.md, "Protocol version 2"): every entry trains its
seeds for the table's largest budget, evaluating on its task's ``train`` set every
``selection_interval`` steps and keeping a checkpoint there; at each budget ``B`` of the
table (the same for every entry) a seed's model is the checkpoint with the best
``train`` score among those at or before ``B`` (the model a run stopped at ``B`` would
have kept). Those models are scored on the sealed ``test`` sets of the task, read here
only (:func:`agents.benchmark.report_set`), beside the classical controllers on the same
episodes, with rliable's estimates (:mod:`baselines.statistics`), the cost rate against
the set's budget, and a check of the reference: on every test episode no seed of the
entry may score above the reference's 1 (the constrained MPC, :data:`REFERENCE_SLACK`).
The test-score learning curve is the same choice made at each point of ``curve``.

Each seed is published on its own, atomically, when it is trained and scored:
``OUT/seeds/NAME/seed_NNN.json`` (its checkpoints and per-episode scores at every budget
and curve point) and ``OUT/models/NAME/budget_B/seed_NNN`` (plain SB3 run folders, with
``MANIFEST.json`` over ``OUT/models``); each entry when all its seeds are:
``OUT/entries/NAME.json`` (every score per budget, seed and episode, the baselines and the
references, the statistics, the command, the entry's digest); the table
(``OUT/agents.md``, ``OUT/agents.json``, ``OUT/agents_test_curves.png``) is assembled
from every entry published, and names the entries not run yet. A rerun skips an entry
or a seed whose published digest matches the spec (``force`` reruns it) and continues an
interrupted training from ``WORK``; ``max_seeds`` spreads an entry's seeds over several
runs. So the one command regenerates the table, in one go or over several sessions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.benchmark import (
    BASELINES,
    QUICK_SEEDS,
    QUICK_STEPS,
    Entry,
    check_published,
    cost_summary,
    iqm_bands,
    json_default,
    parse_entry,
    publish_model,
    quick_timesteps,
    report_set,
    score_statistics,
    shown_path,
    train_seeds,
    wall_times,
)
from agents.protocol_log import protocol_scores, select_at
from agents.run_files import write_manifest
from agents.selection import SetJudge
from agents.train import load_agent, load_checkpoint, resolve_task
from baselines.scores import Reference, Score, as_dicts, interquartile_mean, stratified_iqm
from gear_env.envs.evaluation_sets import task_set
from gear_env.support.atomic import OutputExistsError, read_marker, results_directory
from gear_env.support.validation import InputError, integer

__all__ = [
    "ERROR_STRATA",
    "MODEL_SCALES",
    "REFERENCE_SLACK",
    "SPEC_V2",
    "Spec",
    "budget_wall_times",
    "learning_verdict",
    "load_spec_v2",
    "model_error",
    "run_benchmark_v2",
]

#: The shipped protocol-2 table (``spurgear benchmark --spec agents/benchmark_v2.toml``).
SPEC_V2 = Path(__file__).parent / "benchmark_v2.toml"

#: How far above the reference's 1 a seed may score on one episode before the check of
#: the reference fails: the MPC is optimal over its horizon, not over the episode, and
#: a float32 policy's episode return is exact to about 1e-6 relative (tests/test_published.py).
REFERENCE_SLACK = 1e-3
#: The largest seed count an entry's published seeds are recognised under when its
#: count changes (:attr:`Spec.seed_digests`).
MAX_SEED_COUNT = 256
#: Default folders of a version-2 table: (published, training runs), and a quick run's.
FOLDERS_V2 = (Path("runs/results/v2"), Path("runs/benchmark-v2"))
QUICK_FOLDERS_V2 = (
    Path("runs/scratch/benchmark-v2-quick"),
    Path("runs/scratch/benchmark-v2-quick-work"),
)
#: Quick mode: report-set episodes kept (the first points, the first seed).
QUICK_POINTS = 2
#: Classical controllers beside the agents (full state: feedforward, FxLMS, the
#: periodic LQR on the true model clipped at the bound; the full-state tasks add the
#: periodic LQR on the nominal model, the sensor task the LQG: :func:`_baselines`).
BASELINES_V2 = (*BASELINES, "periodic-lqr")
#: The classical controllers that know only what a real one can (the nominal model at
#: the observed contexts, the sensors it is given): the ones "Where learning wins"
#: measures an agent against. Feedforward and the periodic LQR read the true plant.
NOMINAL_MODEL = ("fxlms", "lqg", "nominal-lqr")

#: The nominal model's parameters a context may scale (1: the nominal model). The error
#: of the nominal-model controllers' model on a context: the largest |ln s| of them
#: (:func:`model_error`).
MODEL_SCALES = ("mesh_stiffness_scale", "bearing_stiffness_scale", "damping_scale")
#: "By the nominal model's error": a set's contexts in this many groups of equal size.
ERROR_STRATA = 4

_KEYS = {"version", "budgets", "selection_interval", "curve", "entries"}
_ENTRY_KEYS = {"title", "algo", "env", "config", "seeds", "report"}


@dataclass(frozen=True)
class Spec:
    """A version-2 benchmark file: common budgets, the selection grid, the entries."""

    path: Path
    budgets: tuple[int, ...]
    selection_interval: int
    curve: tuple[int, ...]
    entries: dict[str, Entry]
    #: Per entry, the SHA-256 of what decides its numbers (its table, the budgets, the
    #: grid, the curve): a published entry is reused only while it matches.
    digests: dict[str, str]
    #: Per entry, the digests of the same entry with any other number of seeds (1 to
    #: :data:`MAX_SEED_COUNT`): a seed's numbers do not depend on how many seeds the
    #: entry has (each seed's streams are its own), so a seed published by one of them
    #: is kept when the count changes, and the entry is assembled again from its seeds.
    seed_digests: dict[str, frozenset[str]]


def is_v2(path: str | Path | None) -> bool:
    """True if the benchmark file at ``path`` declares ``version = 2``."""
    if path is None:
        return False
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8")).get("version") == 2
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot read the benchmark table: {exc}") from None


def _steps_list(where: str, raw: Any) -> tuple[int, ...]:
    if not isinstance(raw, list) or not raw:
        raise InputError(f"{where} must be a non-empty list of step counts")
    values = tuple(integer(f"{where}[{i}]", v, low=1) for i, v in enumerate(raw))
    if list(values) != sorted(set(values)):
        raise InputError(f"{where} must be increasing without repeats, got {list(values)}")
    return values


def load_spec_v2(path: str | Path) -> Spec:
    """A version-2 benchmark file, checked.

    Raises
    ------
    InputError
        Naming the file and the key: an unknown key, budgets or curve points that are
        not multiples of ``selection_interval``, a curve beyond the largest budget, an
        entry on a task without version-2 sets, or what :func:`agents.benchmark.load_spec`
        refuses.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot read the benchmark table: {exc}") from None
    unknown = set(data) - _KEYS
    if unknown:
        raise InputError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}")
    if data.get("version") != 2:
        raise InputError(f"{path}: version must be 2, got {data.get('version')!r}")
    budgets = _steps_list(f"{path}: budgets", data.get("budgets"))
    interval = integer(f"{path}: selection_interval", data.get("selection_interval"), low=1)
    curve = _steps_list(f"{path}: curve", data.get("curve", list(budgets)))
    for where, values in (("budgets", budgets), ("curve", curve)):
        off = [v for v in values if v % interval]
        if off:
            raise InputError(
                f"{path}: {where} {off} are not multiples of selection_interval {interval}: "
                "a budget's choice is made among the evaluations at or before it"
            )
    if curve[-1] > budgets[-1]:
        raise InputError(f"{path}: curve reaches {curve[-1]}, beyond the largest budget")
    raw = data.get("entries")
    if not isinstance(raw, dict) or not raw:
        raise InputError(f"{path}: no [entries.NAME] tables")
    entries, digests, seed_digests = {}, {}, {}
    for name, item in raw.items():
        where = f"{path}: entries.{name}"
        entry = parse_entry(name, where, item, _ENTRY_KEYS)
        task = resolve_task(env_id=entry.env)
        default = task_set(task.env_id, "test")
        if task.action_mode != "torque" or default is None:
            raise InputError(
                f"{where}: {task.env_id} has no version-2 sets (the tasks that do: "
                "gear_env/data/evaluation_sets_v2.toml)"
            )
        report = tuple(str(s) for s in item.get("report", [default]))
        for set_name in report:
            if report_set(set_name).env_id != task.env_id:
                raise InputError(f"{where}: set {set_name!r} is not {task.env_id}'s")
        entries[name] = dataclasses.replace(entry, timesteps=budgets[-1], report=report)
        decided = {
            "entry": item,
            "config": entry.config.read_text(encoding="utf-8"),
            "budgets": budgets,
            "selection_interval": interval,
            "curve": curve,
        }
        digests[name] = _digest(decided)
        seed_digests[name] = frozenset(
            _digest({**decided, "entry": {**item, "seeds": k}})
            for k in range(1, MAX_SEED_COUNT + 1)
        ) | {digests[name]}
    return Spec(path, budgets, interval, curve, entries, digests, seed_digests)


def _digest(decided: dict[str, Any]) -> str:
    """The SHA-256 of what decides an entry's numbers, written as sorted JSON."""
    return hashlib.sha256(json.dumps(decided, sort_keys=True, default=str).encode()).hexdigest()


def budget_wall_times(run: Path, budgets: Sequence[int]) -> dict[str, float] | None:
    """A run's training wall time to each budget [s], keyed by the budget: the time of
    its last evaluation at or before it (``eval/protocol.jsonl``'s ``wall_time_s``, the
    evaluations included). None for a run trained before the protocol recorded it."""
    try:
        walls = protocol_scores(run, "wall_time_s")
    except KeyError:
        return None
    out = {}
    for b in budgets:
        seen = [t for t in walls if t <= b]
        if not seen:
            raise InputError(f"{run}: no evaluation at or before {b} steps")
        out[str(b)] = walls[max(seen)]
    return out


def _quick(spec: Spec, entry: Entry) -> Spec:
    """Quick mode: the budgets one and two selection evaluations of the entry."""
    q = quick_timesteps(entry)
    return dataclasses.replace(spec, budgets=(q, 2 * q), selection_interval=q, curve=(q, 2 * q))


def _quick_set(name: str) -> Any:
    full = report_set(name)
    return dataclasses.replace(
        full,
        points=full.points[:QUICK_POINTS],
        seeds=full.seeds[:1],
        distributions=full.distributions[:QUICK_POINTS],
    )


def _baselines(env_id: str) -> tuple[str, ...]:
    sensors = resolve_task(env_id=env_id).kwargs.get("observation") == "sensors"
    return (*BASELINES_V2, "lqg") if sensors else (*BASELINES_V2, "nominal-lqr")


def _has_baselines(record: dict[str, Any], env_id: str) -> bool:
    """Whether a published entry holds every classical controller the table now names
    (an entry published before one was added is re-derived from its seeds' records)."""
    return all(set(_baselines(env_id)) <= set(s["baselines"]) for s in record["sets"].values())


def _judge(
    entry: Entry,
    set_name: str,
    env_kwargs: dict[str, Any],
    quick: bool,
    judges: dict,
    references: list[Reference] | None = None,
    shared: dict[str, list[Reference]] | None = None,
) -> SetJudge:
    """The judge of ``set_name``, shared by the seeds of a run through ``judges``: with
    the ``references`` the entry published before, else those another entry of its task
    published (``shared``: :func:`_shared_references`; computed again if they are not of
    this set's episodes), else references computed here."""
    key = (set_name, entry.env, json.dumps(env_kwargs, sort_keys=True, default=str))
    if key not in judges:
        frozen = _quick_set(set_name) if quick else report_set(set_name)
        steps = QUICK_STEPS if quick else None
        judge = None
        if references is None and (shared or {}).get(set_name) is not None:
            try:
                judge = SetJudge(frozen, entry.env, env_kwargs, steps, shared[set_name])
            except InputError:  # another version of the set: not this set's references
                pass
        if judge is None:
            judge = SetJudge(frozen, entry.env, env_kwargs, steps=steps, references=references)
        judges[key] = judge
    return judges[key]


def _shared_references(
    published: Path, entry: Entry, name: str, quick: bool
) -> dict[str, list[Reference]]:
    """Per report set of ``entry``, the references another entry published for the same
    task and set (the first by name). The references (the open loop and the constrained
    MPC on each episode) depend on the task, the set and the episode length only, not on
    the agent, so every entry of a table is normalised by one computation of them, and a
    new entry does not compute the MPC on the set's episodes again."""
    found: dict[str, list[Reference]] = {}
    for path in sorted(published.glob("*.json")):
        if path.stem == name:
            continue
        record = json.loads(path.read_text())
        if record.get("env") != entry.env or record.get("quick") != quick:
            continue
        for set_name in entry.report:
            if set_name not in found and set_name in record.get("sets", {}):
                found[set_name] = _as_references(record["sets"][set_name]["references"])
    return found


def _as_references(rows: list[dict[str, Any]]) -> list[Reference]:
    """References from their published rows (fields a later version dropped ignored)."""
    names = {f.name for f in dataclasses.fields(Reference)}
    return [Reference(**{k: v for k, v in r.items() if k in names}) for r in rows]


def _published_set(
    previous: dict[str, Any] | None, set_name: str
) -> tuple[list[Reference] | None, dict[str, list[Score]]]:
    """The references and the baselines' per-episode scores of ``set_name`` in the entry
    record published before (none without one): re-deriving an entry for a controller
    the table now names plays only that controller."""
    if previous is None or set_name not in previous.get("sets", {}):
        return None, {}
    old = previous["sets"][set_name]
    references = _as_references(old["references"])
    baselines = {
        name: [Score(**row) for row in b["scores"]] for name, b in old["baselines"].items()
    }
    return references, baselines


def _records_from_entry(
    previous: dict[str, Any], seeds: list[int], spec: Spec, models: Path
) -> dict[int, dict[str, Any]]:
    """Seed records rebuilt from an entry record published before seeds had records of
    their own (``OUT/seeds``): each seed's per-episode scores and chosen checkpoint at
    every budget, and its published model's ``env_kwargs``. Their curve points between
    the budgets are the entry's (its per-seed IQMs: the per-episode scores there were
    not kept). Re-deriving such an entry for a new controller then scores only the
    controller; nothing is retrained or published again."""
    records = {}
    for s in seeds:
        name = f"seed_{s:03d}"
        model = models / f"budget_{spec.budgets[-1]}" / name
        sets: dict[str, Any] = {}
        for set_name, old in previous["sets"].items():
            sets[set_name] = {
                b: {
                    "timesteps": int(old["budgets"][b]["selected_timesteps"][name]),
                    "scores": old["budgets"][b]["agents"][name],
                }
                for b in map(str, spec.budgets)
            }
        records[s] = {
            "digest": previous["digest"],
            "quick": previous["quick"],
            "seed": s,
            "wall_time_s": previous["wall_time_s"][s],
            "env_kwargs": load_agent(model).env_kwargs,
            "sets": sets,
        }
    return records


def _score_seed(
    entry: Entry,
    spec: Spec,
    run: Path,
    selection: dict[int, float],
    quick: bool,
    judges: dict | None = None,
    shared: dict[str, list[Reference]] | None = None,
) -> dict[str, Any]:
    """One seed's scores on its entry's report sets at every budget and curve point: the
    checkpoint chosen there (``selection``: its train-set score at each evaluation) and
    its per-episode scores, JSON-ready (``shared``: as :func:`_judge`)."""
    judges = {} if judges is None else judges
    points = sorted(set(spec.budgets) | set(spec.curve))
    chosen = {t: select_at(selection, t) for t in points}
    env_kwargs = load_checkpoint(run, chosen[points[0]]).env_kwargs
    sets: dict[str, Any] = {}
    for set_name in entry.report:
        judge = _judge(entry, set_name, env_kwargs, quick, judges, shared=shared)
        by_checkpoint: dict[int, list[dict[str, Any]]] = {}
        for t in sorted(set(chosen.values())):
            by_checkpoint[t] = as_dicts(judge.scores(load_checkpoint(run, t)))
        sets[set_name] = {
            str(t): {"timesteps": chosen[t], "scores": by_checkpoint[chosen[t]]} for t in points
        }
    return {"env_kwargs": env_kwargs, "sets": sets}


def _score_entry_v2(
    entry: Entry,
    spec: Spec,
    seeds: list[dict[str, Any]],
    quick: bool,
    judges: dict | None = None,
    previous: dict[str, Any] | None = None,
    shared: dict[str, list[Reference]] | None = None,
) -> dict[str, Any]:
    """Every budget's and curve point's statistics of the entry on its report sets from
    its seeds' records (:func:`_score_seed`, in seed order), beside the baselines and the
    reference on the same episodes. ``previous``: the entry's record published before,
    whose references and baseline scores are reused (the seeds were scored against
    those references); ``shared``: as :func:`_judge`."""
    from baselines.policies import make_policy

    judges = {} if judges is None else judges
    names = [f"seed_{r['seed']:03d}" for r in seeds]
    env_kwargs = seeds[0]["env_kwargs"]
    sets: dict[str, Any] = {}
    for set_name in entry.report:
        references, played = _published_set(previous, set_name)
        judge = _judge(entry, set_name, env_kwargs, quick, judges, references, shared)

        def scores(i: int, t: int, set_name: str = set_name) -> list[Score]:
            return [Score(**row) for row in seeds[i]["sets"][set_name][str(t)]["scores"]]

        def chosen(i: int, t: int, set_name: str = set_name) -> int:
            return int(seeds[i]["sets"][set_name][str(t)]["timesteps"])

        others = {
            name: played[name] if name in played else judge.scores(make_policy(name))
            for name in _baselines(entry.env)
        }
        matrices = {k: np.array([[s.score for s in v]]) for k, v in others.items()}
        budgets = {}
        for b in spec.budgets:
            per_seed = [scores(i, b) for i in range(len(seeds))]
            score = np.array([[s.score for s in seed] for seed in per_seed])
            db = np.array([[s.reduction_db for s in seed] for seed in per_seed])
            optimum_db = np.array([s.optimum_reduction_db for s in per_seed[0]])
            stats = score_statistics(score, matrices)
            stats["cost"] = cost_summary(per_seed, judge.set.cost_budget)
            worst = score.max(axis=0)
            budgets[str(b)] = {
                "selected_timesteps": {n: chosen(i, b) for i, n in enumerate(names)},
                "statistics": stats,
                "by_distribution": _by_distribution(score, judge.set),
                "reduction_db_iqm": interquartile_mean(db.ravel()),
                "fraction_of_optimum_db_iqm": interquartile_mean(
                    (db / optimum_db[None, :]).ravel()
                ),
                "reference_check": {
                    "max_score": float(worst.max()),
                    "episodes_above": int(np.sum(worst > 1.0 + REFERENCE_SLACK)),
                    "slack": REFERENCE_SLACK,
                },
                "agents": {n: as_dicts(p) for n, p in zip(names, per_seed, strict=True)},
            }

        def curve_point(i: int, k: int, set_name: str = set_name) -> float:
            t = spec.curve[k]
            if str(t) in seeds[i]["sets"][set_name]:
                return interquartile_mean([s.score for s in scores(i, t)])
            # (a record rebuilt from the entry's: its curve was published, not its scores)
            assert previous is not None
            return float(previous["sets"][set_name]["curve"]["per_seed"][k][i])

        curve = [[curve_point(i, k) for i in range(len(seeds))] for k in range(len(spec.curve))]
        sets[set_name] = {
            "set_version": judge.set.version,
            "episodes": len(judge.references),
            "distributions": list(judge.set.distributions),
            "references": as_dicts(judge.references),
            "baselines": {
                k: {
                    "score_iqm": interquartile_mean([s.score for s in v]),
                    "reduction_db_iqm": interquartile_mean([s.reduction_db for s in v]),
                    "cost_rate_mean": float(np.mean([s.cost_rate for s in v])),
                    "scores": as_dicts(v),
                }
                for k, v in others.items()
            },
            "budgets": budgets,
            "curve": {"timesteps": list(spec.curve), "per_seed": curve, **iqm_bands(curve)},
        }
    return sets


def _by_distribution(score: Any, frozen: Any) -> dict[str, Any]:
    """The score's IQM and stratified interval over the episodes of each distribution
    (interpolation: inside the training box; extrapolation: beyond it)."""
    kinds = np.array([frozen.distributions[i] for i, _, _ in frozen.episodes()])
    out = {}
    for kind in dict.fromkeys(kinds):
        iqm, ci = stratified_iqm(score[:, kinds == kind])
        out[str(kind)] = {"iqm": iqm, "ci95": ci, "episodes": int(np.sum(kinds == kind))}
    return out


def _publish_checkpoint(run: Path, steps: int, score: float, target: Path) -> None:
    """A run's checkpoint after ``steps`` as a loadable run folder."""
    folder = run / "checkpoints"
    record = {"timesteps": steps, "score": score, "chosen": "best train score up to the budget"}
    publish_model(
        run,
        folder / f"model_{steps}_steps.zip",
        folder / f"model_vecnormalize_{steps}_steps.npz",
        target,
        json.dumps(record, indent=2) + "\n",
    )


def _command(spec: Spec, name: str | None, quick: bool) -> str:
    return (
        f"spurgear benchmark --spec {shown_path(spec.path)}"
        + (f" --entries {name}" if name else "")
        + (" --quick" if quick else "")
    )


def _published_record(
    path: Path, digests: frozenset[str], quick: bool, what: str = "its entry"
) -> dict[str, Any] | None:
    """A published record (a seed's, or an entry's: ``what``) if it is of one of the
    entry versions ``digests`` (this one, or it with another seed count:
    :attr:`Spec.seed_digests`); None if there is none; refused when it is another
    version's."""
    if not path.exists():
        return None
    record = json.loads(path.read_text())
    if record.get("digest") in digests and record.get("quick") == quick:
        return record
    raise OutputExistsError(
        f"{path} was made from another version of {what}: pass --force to rerun it"
    )


def run_benchmark_v2(
    spec_path: str | Path,
    out: str | Path | None = None,
    work: str | Path | None = None,
    entries: list[str] | None = None,
    quick: bool = False,
    jobs: int = 1,
    address: str | None = None,
    force: bool = False,
    max_seeds: int | None = None,
) -> Path:
    """Run the entries not yet published (or all of ``entries`` with ``force``), then
    assemble the table from every published entry; returns ``OUT/agents.md``.

    Parameters are :func:`agents.benchmark.run_benchmark`'s; ``force`` reruns the named
    (or all) entries even where a matching one is published; ``max_seeds`` trains at
    most that many of an entry's unpublished seeds in this run (each is published on its
    own, ``OUT/seeds/NAME/seed_NNN.json`` and its models; the entry is published when
    all its seeds are), so that an entry longer than one sitting spreads over several.
    """
    spec = load_spec_v2(spec_path)
    names = list(spec.entries) if entries is None else list(entries)
    for name in names:
        if name not in spec.entries:
            known = ", ".join(spec.entries)
            raise InputError(f"unknown benchmark entry {name!r}; known: {known}")
    jobs = integer("jobs", jobs, low=1)
    if max_seeds is not None:
        max_seeds = integer("max_seeds", max_seeds, low=1)
    folders = QUICK_FOLDERS_V2 if quick else FOLDERS_V2
    out = folders[0] if out is None else Path(out)
    work = folders[1] if work is None else Path(work)
    published = out / "entries"
    if out.exists() and (read_marker(out) or {}).get("command") != "benchmark":
        raise OutputExistsError(
            f"{out} exists and was not made by spurgear benchmark: choose another --out"
        )
    with results_directory(out, "benchmark", accept=("benchmark",)):
        pass  # created and marked before any model goes in
    for name in names:
        entry = spec.entries[name]
        digest = spec.digests[name]
        done = published / f"{name}.json"
        previous = None
        kept = spec.seed_digests[name]
        if not force:
            record = _published_record(done, kept, quick, f"entry {name}")
            current = record is not None and record["digest"] == digest
            if current and _has_baselines(record, entry.env):
                continue  # (else its seeds are published: the entry is scored again)
            previous = record
        used = _quick(spec, entry) if quick else spec
        seeds = list(range(QUICK_SEEDS if quick else entry.seeds))
        seed_dir = out / "seeds" / name
        models = out / "models" / name
        records = {
            s: None if force else _published_record(seed_dir / f"seed_{s:03d}.json", kept, quick)
            for s in seeds
        }
        if previous is not None and any(records[s] is None for s in seeds):
            # published before its seeds had records: never retrained for a new controller
            had = range(int(previous["seeds"]))  # (the entry's count then)
            missing = [s for s in seeds if records[s] is None and s in had]
            records.update(_records_from_entry(previous, missing, used, models))
        todo = [s for s in seeds if records[s] is None][:max_seeds]
        root = work / name
        judges: dict = {}
        shared = _shared_references(published, entry, name, quick)
        if todo:
            check_published(
                [models / f"budget_{b}" / f"seed_{s:03d}" for b in used.budgets for s in todo]
            )
            train_seeds(
                entry,
                root,
                todo,
                used.budgets[-1],
                jobs,
                address,
                eval_freq=used.selection_interval,
            )
        for s in todo:
            run = root / "runs" / f"seed_{s:03d}"
            selection = protocol_scores(run)
            scored = _score_seed(entry, used, run, selection, quick, judges, shared)
            for b in used.budgets:
                t = select_at(selection, b)
                _publish_checkpoint(run, t, selection[t], models / f"budget_{b}" / run.name)
            records[s] = {
                "digest": digest,
                "quick": quick,
                "seed": s,
                "wall_time_s": wall_times([run])[0],
                **scored,
            }
            to_budget = budget_wall_times(run, used.budgets)
            if to_budget is not None:
                records[s]["budget_wall_time_s"] = to_budget
            write_manifest(out / "models")
            with results_directory(
                seed_dir, "benchmark", accept=("benchmark",), replace=True
            ) as w:
                w(f"seed_{s:03d}.json", json.dumps(records[s], indent=1) + "\n")
        if any(records[s] is None for s in seeds):
            continue  # the rest of its seeds in a later run
        ordered = [records[s] for s in seeds]
        sets = _score_entry_v2(entry, used, ordered, quick, judges, previous, shared)
        record = {
            "command": _command(spec, name, quick),
            "digest": digest,
            "quick": quick,
            "title": entry.title,
            "algo": entry.algo,
            "env": entry.env,
            "config": shown_path(entry.config),
            "seeds": len(seeds),
            "budgets": list(used.budgets),
            "selection_interval": used.selection_interval,
            "train_command": dataclasses.replace(entry, timesteps=used.budgets[-1])
            .command(0)
            .removesuffix(" --seed 0")
            + f" --eval-freq {used.selection_interval} --seed S",
            "wall_time_s": [r["wall_time_s"] for r in ordered],
            "sets": sets,
        }
        if all("budget_wall_time_s" in r for r in ordered):
            record["budget_wall_time_s"] = {
                str(b): [r["budget_wall_time_s"][str(b)] for r in ordered] for b in used.budgets
            }
        with results_directory(published, "benchmark", accept=("benchmark",), replace=True) as w:
            w(f"{name}.json", json.dumps(record, indent=1, default=json_default) + "\n")
    return _assemble(spec, out, quick)


def _assemble(spec: Spec, out: Path, quick: bool) -> Path:
    """The table of every published entry of the spec."""
    entries, missing = {}, []
    for name in spec.entries:
        path = out / "entries" / f"{name}.json"
        record = json.loads(path.read_text()) if path.exists() else None
        if record is None or record.get("digest") != spec.digests[name]:
            missing.append(name)
        else:
            entries[name] = record
    names = dict.fromkeys(n for e in entries.values() for n in e["sets"])  # (each read once)
    frozen = {n: _quick_set(n) if quick else report_set(n) for n in names}
    by_error = {
        name: {set_name: _by_model_error(s, frozen[set_name]) for set_name, s in e["sets"].items()}
        for name, e in entries.items()
    }
    summary = {
        "command": _command(spec, None, quick),
        "protocol": 2,
        "quick": quick,
        "budgets": list(spec.budgets),
        "entries": entries,
        "by_model_error": by_error,
        "missing": missing,
    }
    with results_directory(out, "benchmark", accept=("benchmark",), replace=True) as write:
        write("agents_test_curves.png", lambda p: _plot(entries, p))
        write("agents.json", json.dumps(summary, indent=1, default=json_default) + "\n")
        return write("agents.md", _markdown_v2(summary))


def _plot(entries: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.benchmark import band_line, finish_figure

    fig, ax = plt.subplots(figsize=(7, 4))
    for name, e in entries.items():
        for set_name, s in e["sets"].items():
            c = s["curve"]
            band_line(ax, np.array(c["timesteps"]) / 1e6, c, f"{name} ({set_name})", marker="o")
    finish_figure(
        plt,
        fig,
        ax,
        path,
        "environment steps [millions]",
        "test score (IQM over seeds)",
        "Test score of the checkpoint a run stopped there would keep",
        reference="the reference (constrained MPC)",
    )


def _markdown_v2(summary: dict[str, Any]) -> str:
    from baselines.statistics import format_estimate

    def est(d: dict[str, Any]) -> str:
        return format_estimate((d["point"], d["ci95"]))

    lines = [
        "# Agents on the sealed version-2 test sets (`spurgear benchmark`, protocol 2)",
        "",
        f"Command: `{summary['command']}`."
        + (
            " Quick mode: two seeds, budgets of one and two evaluations, the first "
            f"{QUICK_POINTS} points of each set with one seed and {QUICK_STEPS}-step episodes: "
            "a pipeline check, not a result."
            if summary["quick"]
            else ""
        ),
        "",
        "Per entry and budget, each seed's checkpoint with the best score on its task's "
        "`train` set among those at or before the budget, scored on every episode of the "
        "sealed `test` set (64 contexts: 32 inside the training box, 32 beyond it; 3 "
        "episodes each). Normalised score: 0 = open loop, 1 = the constrained MPC on the "
        "same episode. Estimates over (seeds x episodes) with 95 % stratified-bootstrap "
        "intervals of 10 000 resamples (docs/agents.md, 'Protocol version 2').",
        "",
        "| entry | set | budget | seeds | IQM | mean | optimality gap | IQM inside / beyond "
        "the training box | P(> FxLMS) | P(> periodic LQR) | max score / episodes above 1 | "
        "cost rate |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, e in summary["entries"].items():
        for set_name, s in e["sets"].items():
            for b, at in s["budgets"].items():
                st, ref = at["statistics"], at["reference_check"]
                agg, imp = st["aggregates"], st["improvement_over"]
                parts = at["by_distribution"]
                split = " / ".join(
                    f"{parts[k]['iqm']:.2f}" if k in parts else "-"
                    for k in ("interpolation", "extrapolation")
                )
                lines.append(
                    f"| {name} | {set_name} | {int(b) / 1e6:g} M | {e['seeds']} | "
                    f"{est(agg['iqm'])} | {est(agg['mean'])} | {est(agg['optimality_gap'])} | "
                    f"{split} | "
                    f"{est(imp['fxlms'])} | {est(imp['periodic-lqr'])} | "
                    f"{ref['max_score']:.3f} / {ref['episodes_above']} | "
                    f"{st['cost']['rate_mean']:.4f} |"
                )
    lines += [
        "",
        "## Classical controllers on the same episodes",
        "",
        "| set | controller | score IQM | reduction IQM [dB] | cost rate |",
        "|---|---|---|---|---|",
    ]
    seen = set()
    for e in summary["entries"].values():
        for set_name, s in e["sets"].items():
            if set_name in seen:
                continue
            seen.add(set_name)
            for k, v in s["baselines"].items():
                lines.append(
                    f"| {set_name} | {k} | {v['score_iqm']:.2f} | {v['reduction_db_iqm']:.2f} | "
                    f"{v['cost_rate_mean']:.4f} |"
                )
    lines += _where_learning_wins(summary["entries"], est)
    lines += _model_error_lines(summary, est)
    lines += ["", "## Entries", ""]
    for name, e in summary["entries"].items():
        wall = np.array(e["wall_time_s"]) / 60.0
        to_budget = "".join(
            f"; to {int(b) / 1e6:g} M: {np.mean(v) / 60.0:.1f} min a seed "
            f"(max {max(v) / 60.0:.1f})"
            for b, v in e.get("budget_wall_time_s", {}).items()
        )
        lines.append(
            f"- **{name}**: {e['title']}; `{e['train_command']}` for seeds 0 to "
            f"{e['seeds'] - 1}; published by `{e['command']}`; {wall.mean():.1f} min a seed "
            f"(max {wall.max():.1f}){to_budget}."
        )
    if summary["missing"]:
        lines += ["", "Not run yet: " + ", ".join(summary["missing"]) + "."]
    return "\n".join(lines) + "\n"


def learning_verdict(agent: dict[str, Any], best: float, improvement: dict[str, Any]) -> str:
    """Whether an agent beats a controller of score IQM ``best``: "wins" when its IQM's
    interval lies above ``best`` and so does P(agent > controller)'s above 0.5, "loses"
    when both lie below, else "neither" (the intervals overlap)."""
    low, high = agent["ci95"]
    p_low, p_high = improvement["ci95"]
    if low > best and p_low > 0.5:
        return "wins"
    if high < best and p_high < 0.5:
        return "loses"
    return "neither"


def _where_learning_wins(entries: dict[str, Any], est: Callable[[dict], str]) -> list[str]:
    """Each entry at its largest budget against the best classical controller that knows
    only the nominal model (:data:`NOMINAL_MODEL`), and the true-plant periodic LQR."""
    lines = [
        "",
        "## Where learning wins",
        "",
        "Each entry at its largest budget against the best of the classical controllers "
        "that know only the nominal model at the observed contexts (FxLMS, the nominal "
        "periodic LQR, the LQG), on the same episodes. *wins*: the agent's IQM interval "
        "lies above that controller's IQM and P(agent > it) above 0.5; *loses*: both "
        "below; *neither*: the intervals overlap. The periodic LQR on the true plant "
        "(clipped at the bound) and the constrained MPC (1) know the hidden model.",
        "",
        "| set | entry | agent IQM | best nominal-model controller | its IQM | "
        "P(agent > it) | agent | periodic LQR, true plant |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, e in entries.items():
        for set_name, s in e["sets"].items():
            best = _best_nominal(s)
            if best is None:
                continue
            known = s["baselines"]
            budget = max(s["budgets"], key=int)
            st = s["budgets"][budget]["statistics"]
            iqm, imp = st["aggregates"]["iqm"], st["improvement_over"][best]
            lines.append(
                f"| {set_name} | {name} ({int(budget) / 1e6:g} M) | {est(iqm)} | {best} | "
                f"{known[best]['score_iqm']:.2f} | {est(imp)} | "
                f"{learning_verdict(iqm, known[best]['score_iqm'], imp)} | "
                f"{s['baselines']['periodic-lqr']['score_iqm']:.2f} |"
            )
    return lines


def _best_nominal(s: dict[str, Any]) -> str | None:
    """The nominal-model controller (:data:`NOMINAL_MODEL`) of highest score IQM in a
    published set record; None if it has none."""
    known = {k: v for k, v in s["baselines"].items() if k in NOMINAL_MODEL}
    return max(known, key=lambda k: known[k]["score_iqm"]) if known else None


def model_error(point: dict[str, float]) -> float:
    """The error of the nominal model on a context: the largest |ln s| of its
    :data:`MODEL_SCALES` (0 where it sets none)."""
    return max((abs(math.log(point[k])) for k in MODEL_SCALES if k in point), default=0.0)


def _by_model_error(s: dict[str, Any], frozen: Any) -> list[dict[str, Any]]:
    """A published set record's agent (its largest budget) against its best nominal-model
    controller, in :data:`ERROR_STRATA` groups of the set's contexts ``frozen.points``
    by :func:`model_error`: the group's range, both score IQMs over its episodes (the
    agent's over seeds too) and P(agent > controller) with its interval. Empty where the set
    varies no model scale or there is no nominal-model controller."""
    from baselines.statistics import improvement_estimate

    best = _best_nominal(s)
    errors = np.array([model_error(p) for p in frozen.points])
    if best is None or np.ptp(errors) == 0:
        return []
    version = getattr(frozen, "version", None)
    if s.get("set_version") is not None and version is not None and s["set_version"] != version:
        raise InputError(
            f"a published set record of version {s['set_version']} read with the set's "
            f"version {version}"
        )
    agents = s["budgets"][max(s["budgets"], key=int)]["agents"]
    rows = list(agents.values())
    point_of = np.array([r["point"] for r in rows[0]])
    theirs_rows = s["baselines"][best]["scores"]
    if (
        any([r["point"] for r in seed] != point_of.tolist() for seed in rows)
        or [r["point"] for r in theirs_rows] != point_of.tolist()
    ):
        raise InputError("a published set record's episodes are not in one order")
    if point_of.max() >= len(errors):
        raise InputError(f"a published set record names context {point_of.max()} of {len(errors)}")
    score = np.array([[r["score"] for r in seed] for seed in rows])
    theirs = np.array([[r["score"] for r in theirs_rows]])
    order = np.argsort(errors, kind="stable")
    out = []
    for group in np.array_split(order, min(ERROR_STRATA, len(order))):
        cols = np.isin(point_of, group)
        point, ci = improvement_estimate(score[:, cols], theirs[:, cols])
        out.append(
            {
                "controller": best,
                "error_range": [float(errors[group].min()), float(errors[group].max())],
                "contexts": len(group),
                "episodes": int(cols.sum()),
                "agent_iqm": interquartile_mean(score[:, cols].ravel()),
                "controller_iqm": interquartile_mean(theirs[:, cols].ravel()),
                "improvement": {"point": point, "ci95": ci},
            }
        )
    return out


def _model_error_lines(summary: dict[str, Any], est: Callable[[dict], str]) -> list[str]:
    """The markdown of :func:`_by_model_error` for every entry and set that has it."""
    lines = [
        "",
        "## By the nominal model's error",
        "",
        f"Each test set's contexts in {ERROR_STRATA} groups of equal size by the error of "
        "the nominal model on them: the largest |ln s| of the mesh stiffness, bearing "
        "stiffness and damping scales the context applies to the plant (the nominal-model "
        "controllers assume 1). Per group, the score IQM of the entry at its largest "
        "budget (over seeds and episodes) and of the controller of 'Where learning wins' "
        "on the same episodes, and P(agent > it) with its 95 % interval. The groups "
        "differ in the other context variables too (speed and load beyond the training "
        "box are drawn with larger model errors).",
        "",
        "| set | entry | model error | contexts | agent IQM | controller | its IQM | "
        "P(agent > it) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    count = len(lines)
    for name, sets in summary.get("by_model_error", {}).items():
        for set_name, groups in sets.items():
            for g in groups:
                low, high = g["error_range"]
                lines.append(
                    f"| {set_name} | {name} | {low:.2f}-{high:.2f} | {g['contexts']} | "
                    f"{g['agent_iqm']:.3f} | {g['controller']} | {g['controller_iqm']:.3f} | "
                    f"{est(g['improvement'])} |"
                )
    return lines if len(lines) > count else []
