"""Running a design-space sweep into a directory: written as it goes, resumable.

The sweep directory (see docs/scale-out.md):

``sweep.toml``
    The spec (:meth:`SweepSpec.to_dict`), written once when the directory is created.
``.spurgear-run.json``
    The marker: program, command ``sweep``, version, ``status`` (``running``/``complete``).
``parts/part-BBBBBBBB.parquet``
    The results of batch B, one Parquet file each, written as the batch arrives (a
    temporary file renamed into place: a file there is whole). ``parts/`` is a Parquet
    dataset other tools read as one table (pyarrow, pandas, polars, DuckDB).
``sweep.parquet``
    When every batch is in: all points in point order, one row each, streamed from the
    parts (never all in memory); ``parts/`` is then removed.

Every part and the merged file carry, in their Parquet metadata, the SHA-256 of the
spec they were computed for (:func:`spec_digest`) and, for a part, its batch number and
first point. A rerun checks each part against the spec before it skips it, and the merge
checks that every point is there exactly once: a part of another spec (``sweep.toml``
edited: another sweep), a part copied over another or cut short is refused, naming the
part and the command that repairs it. A point the model refuses is a row with its
reason in ``error``, never the end of the sweep.

A rerun of the same command skips the batches already written (resume after Ctrl-C, a
killed driver or a crash); a different spec in the same directory is refused. The
directory is created atomically with its spec and marker, and a directory this program
did not write is never touched. One run at a time per directory (a lock beside it).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gear_env.study.executors import Executor, LocalExecutor, progress_bar
from gear_env.study.sweep_design import (
    CATEGORICAL,
    METRICS,
    Batch,
    SweepSpec,
    evaluate_batch,
)
from gear_env.support.atomic import (
    OutputExistsError,
    TargetLock,
    atomic_directory,
    prepare_output,
    read_marker,
    write_marker,
)
from gear_env.support.validation import InputError

__all__ = [
    "SPEC_FILE",
    "SweepResult",
    "check_target",
    "load_spec",
    "read_sweep",
    "run_sweep",
    "spec_digest",
    "sweep_schema",
]

#: The spec of a sweep directory.
SPEC_FILE = "sweep.toml"
#: The results of a completed sweep.
RESULT_FILE = "sweep.parquet"
PARTS = "parts"
_COMMAND = "sweep"
#: Bytes per result cell on disk, an upper bound (Parquet compresses below 8).
_BYTES_PER_CELL = 9


def _pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:  # pragma: no cover - a core dependency
        raise InputError("spurgear sweep writes Parquet: pip install pyarrow") from None
    return pyarrow


def spec_digest(spec: SweepSpec) -> str:
    """The SHA-256 of a spec's canonical form: two specs are the same sweep if equal."""
    text = json.dumps(spec.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class DamagedSweepError(InputError):
    """A file of a sweep directory does not hold what the spec says it should."""


def sweep_schema(spec: SweepSpec) -> Any:
    """The Arrow schema of the results: point, axes, metrics, error."""
    pa = _pyarrow()
    fields = [pa.field("point", pa.int64())]
    for name in spec.names:
        fields.append(pa.field(name, pa.string() if name in CATEGORICAL else pa.float64()))
    for name in METRICS:
        column = f"{name}_realised" if name in spec.names else name
        fields.append(pa.field(column, pa.float64()))
    fields.append(pa.field("error", pa.string()))
    return pa.schema(fields)


@dataclass
class SweepResult:
    """What a run of :func:`run_sweep` did.

    Attributes
    ----------
    path : Path
        The sweep directory.
    points : int
        Points of the sweep.
    computed : int
        Points computed by this run (the rest were there already).
    failed : int
        Points the model refused (NaN metrics, an ``error`` message), in the whole sweep.
    seconds : float
        Wall time of this run's computing, s.
    executor : str
        Where it ran (:meth:`Executor.describe`).
    """

    path: Path
    points: int
    computed: int
    failed: int
    seconds: float
    executor: str

    @property
    def rate(self) -> float:
        """Points computed per second by this run."""
        return self.computed / self.seconds if self.seconds > 0 else math.nan


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """A spec from a TOML file (data only: read with tomllib, never evaluated)."""
    import tomllib

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path} is not valid TOML: {exc}") from None
    return SweepSpec.from_dict(data, where=str(path))


def _is_sweep(directory: Path) -> bool:
    marker = read_marker(directory)
    return (
        marker is not None
        and marker.get("command") == _COMMAND
        and (directory / SPEC_FILE).is_file()
    )


def _create(out: Path, spec: SweepSpec, replace: bool) -> None:
    import tomli_w

    with atomic_directory(out, replace=replace, command=_COMMAND) as tmp:
        (tmp / SPEC_FILE).write_text(tomli_w.dumps(spec.to_dict()))
        (tmp / PARTS).mkdir()
    write_marker(out, _COMMAND, "running")


def _check_disk(out: Path, spec: SweepSpec) -> None:
    """Refuse a sweep whose results cannot fit on the disk (parts and merged file)."""
    cells = spec.size * (len(sweep_schema(spec)) + 1)
    need = 2 * cells * _BYTES_PER_CELL
    existing = next(p for p in (out, *out.parents) if p.exists())  # the parents may be new
    free = shutil.disk_usage(existing).free
    if need > free:
        raise InputError(
            f"the sweep's {spec.size:,} points need up to {need / 1e9:.3g} GB on disk "
            f"(results and their merge), {free / 1e9:.3g} GB are free at {out}"
        )


def _part(out: Path, index: int) -> Path:
    return out / PARTS / f"part-{index:08d}.parquet"


def _repair_hint(path: Path) -> str:
    return (
        f"remove it (rm {path}) and rerun the same spurgear sweep command, which computes "
        "that batch again"
    )


def _check_part(path: Path, spec: SweepSpec, digest: str, index: int) -> None:
    """Refuse a part that is not batch ``index`` of ``spec``, whole."""
    pa = _pyarrow()
    try:
        meta = pa.parquet.read_schema(path).metadata or {}
        points = pa.parquet.read_table(path, columns=["point"]).column("point").to_pylist()
    except (OSError, pa.ArrowException) as exc:
        raise DamagedSweepError(f"{path} is damaged ({exc}): {_repair_hint(path)}") from None
    if meta.get(b"gear_env.spec_sha256", b"").decode() != digest:
        raise DamagedSweepError(
            f"{path} was computed for another spec than {path.parent.parent / SPEC_FILE} "
            f"(was the spec edited? that is another sweep: --force starts it over); "
            f"or {_repair_hint(path)}"
        )
    if meta.get(b"gear_env.batch", b"").decode() != str(index):
        raise DamagedSweepError(
            f"{path} holds batch {meta.get(b'gear_env.batch', b'?').decode()}, not {index} "
            f"(copied over?): {_repair_hint(path)}"
        )
    if points != list(spec.batch_range(index)):
        raise DamagedSweepError(
            f"{path} holds {len(points)} rows, not the points "
            f"{spec.batch_range(index).start}..{spec.batch_range(index).stop - 1} of batch "
            f"{index}: {_repair_hint(path)}"
        )


def _done_batches(out: Path, spec: SweepSpec) -> set[int]:
    """The batches whose parts are there and whole; refuses a damaged or foreign part."""
    parts = out / PARTS
    done: set[int] = set()
    if not parts.is_dir():
        return done
    digest = spec_digest(spec)
    for p in sorted(parts.iterdir()):
        if p.name.endswith(".tmp"):
            p.unlink()  # a write cut off by a kill: redone below
            continue
        stem = p.stem.removeprefix("part-")
        if not (p.name.startswith("part-") and p.suffix == ".parquet" and stem.isdigit()):
            raise DamagedSweepError(
                f"{p} is not a part of this sweep (parts are part-BBBBBBBB.parquet): move it "
                "out of the sweep directory and rerun"
            )
        index = int(stem)
        if index >= spec.n_batches:
            raise DamagedSweepError(
                f"{p} is batch {index}, but the spec has {spec.n_batches} batches: "
                f"{_repair_hint(p)}"
            )
        _check_part(p, spec, digest, index)
        done.add(index)
    return done


def _metadata(spec: SweepSpec, **extra: Any) -> dict[bytes, bytes]:
    items = {"spec_sha256": spec_digest(spec), **extra}
    return {f"gear_env.{k}".encode(): str(v).encode() for k, v in items.items()}


def _write_part(out: Path, spec: SweepSpec, index: int, columns: dict[str, list[Any]]) -> None:
    pa = _pyarrow()
    schema = sweep_schema(spec).with_metadata(
        _metadata(spec, batch=index, first_point=spec.batch_range(index).start)
    )
    table = pa.Table.from_pydict(columns, schema=schema)
    if table.column("point").to_pylist() != list(spec.batch_range(index)):
        raise RuntimeError(f"batch {index} returned other points than its own")
    path = _part(out, index)
    tmp = path.with_name(path.name + ".tmp")
    pa.parquet.write_table(table, tmp)
    os.replace(tmp, path)


def _merge(out: Path, spec: SweepSpec) -> int:
    """Stream the parts, in batch order, into ``sweep.parquet``; the failed points.

    Each part is checked first (:func:`_check_part`): every point exactly once."""
    pa = _pyarrow()
    tmp = out / f".{RESULT_FILE}.tmp"
    digest = spec_digest(spec)
    for index in range(spec.n_batches):
        path = _part(out, index)
        if not path.is_file():
            raise DamagedSweepError(
                f"{path} is missing: rerun the same spurgear sweep command to compute it"
            )
        _check_part(path, spec, digest, index)
    failed = 0
    schema = sweep_schema(spec)
    with pa.parquet.ParquetWriter(tmp, schema.with_metadata(_metadata(spec))) as writer:
        for index in range(spec.n_batches):
            table = pa.parquet.read_table(_part(out, index), schema=schema)
            failed += _refused(table)
            writer.write_table(table)
    os.replace(tmp, out / RESULT_FILE)
    shutil.rmtree(out / PARTS)
    return failed


def _check_result(out: Path, spec: SweepSpec) -> None:
    """Refuse a merged file of another spec or of the wrong size."""
    pa = _pyarrow()
    path = out / RESULT_FILE
    try:
        meta = pa.parquet.read_schema(path).metadata or {}
        rows = pa.parquet.read_metadata(path).num_rows
    except (OSError, pa.ArrowException) as exc:
        raise DamagedSweepError(
            f"{path} is damaged ({exc}): rerun with --force to compute the sweep again"
        ) from None
    if meta.get(b"gear_env.spec_sha256", b"").decode() != spec_digest(spec) or rows != spec.size:
        raise DamagedSweepError(
            f"{path} holds {rows} rows of another spec than {out / SPEC_FILE} (was the spec "
            "edited? that is another sweep): rerun with --force to compute it again"
        )


def _consistent(out: Path, spec: SweepSpec) -> bool:
    """True if what ``out`` holds was computed for ``spec`` (so resuming is safe)."""
    try:
        if (out / RESULT_FILE).is_file():
            _check_result(out, spec)
        else:
            _done_batches(out, spec)
    except DamagedSweepError:
        return False
    return True


def read_sweep(path: str | os.PathLike[str], columns: Sequence[str] | None = None) -> Any:
    """The results of a sweep directory as a pyarrow Table, in point order.

    A sweep still running or interrupted gives the points written so far. ``columns``
    reads only those (names not in the sweep are left out), so a summary or a figure of
    a large sweep does not load every metric.
    """
    pa = _pyarrow()
    path = Path(path)
    if not _is_sweep(path):
        raise InputError(f"{path} is not a spurgear sweep directory")
    spec = load_spec(path / SPEC_FILE)
    schema = sweep_schema(spec)
    if columns is not None:
        schema = pa.schema([f for f in schema if f.name in set(columns)])
    names = schema.names
    if (path / RESULT_FILE).is_file():
        return pa.parquet.read_table(path / RESULT_FILE, columns=names, schema=schema)
    parts = sorted((path / PARTS).glob("part-*.parquet"))
    if not parts:
        return schema.empty_table()
    return pa.concat_tables(pa.parquet.read_table(p, columns=names, schema=schema) for p in parts)


def _refused(table: Any) -> int:
    """Points of a table the model refused (a non-empty ``error``)."""
    import pyarrow.compute as pc

    return int(pc.sum(pc.not_equal(table.column("error"), "")).as_py() or 0)


def check_target(spec: SweepSpec, out: str | os.PathLike[str], force: bool = False) -> None:
    """Refuse ``out`` for ``spec`` now, before an executor starts: what :func:`run_sweep`
    would refuse (another sweep without ``force``, a directory that is not a sweep, too
    little disk), and an unwritable parent."""
    out = Path(out)
    if out.exists() and _is_sweep(out):
        _same_spec(out, spec, force)
        return
    prepare_output(out, _COMMAND)
    _check_disk(out, spec)


def _same_spec(out: Path, spec: SweepSpec, force: bool) -> bool:
    """Whether the sweep in ``out`` is ``spec``'s; another one is refused without force."""
    same = load_spec(out / SPEC_FILE).to_dict() == spec.to_dict()
    if not same and not force:
        raise OutputExistsError(
            f"{out} holds another sweep ({out / SPEC_FILE}); choose another --out, "
            "or pass --force to replace it"
        )
    return same


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike[str],
    executor: Executor | None = None,
    force: bool = False,
    quiet: bool = False,
    evaluate: Callable[[Batch], dict[str, list[Any]]] = evaluate_batch,
    log: Callable[[str], object] | None = None,
) -> SweepResult:
    """Run (or resume) ``spec`` into the directory ``out``.

    Parameters
    ----------
    spec : SweepSpec
    out : path
        The sweep directory. A new path is created; a sweep directory of the same spec
        is resumed; one of another spec, or whose parts were computed for another, is
        refused unless ``force`` (then replaced by a new sweep, the old one removed only
        once the new one exists). Anything else is refused.
    executor : Executor, optional
        Where the batches run (default :class:`LocalExecutor`); kept open.
    quiet : bool
        No progress bar (it is shown only on a terminal anyway).
    evaluate : callable
        The batch function (default :func:`evaluate_batch`; tests wrap it).
    log : callable, optional
        Receives one-line progress messages (resume, merge).

    Returns
    -------
    SweepResult

    Notes
    -----
    Ctrl-C (KeyboardInterrupt) stops the run after the batches already written; the
    exception propagates, and the same call resumes.
    """
    out = Path(out)
    executor = executor or LocalExecutor()
    say = log or (lambda message: None)
    if out.exists() and _is_sweep(out):
        same = _same_spec(out, spec, force)
        if force and not (same and _consistent(out, spec)):
            _check_disk(out, spec)
            _create(out, spec, replace=True)
    else:
        _check_disk(out, spec)
        _create(out, spec, replace=False)
    with TargetLock(out):
        marker = read_marker(out) or {}
        if marker.get("status") == "complete" and (out / RESULT_FILE).is_file():
            _check_result(out, spec)
            failed = _refused(read_sweep(out, columns=["error"]))
            say(f"{out}: complete, {spec.size} points; nothing to compute")
            return SweepResult(out, spec.size, 0, failed, 0.0, executor.describe())
        if not (out / PARTS).is_dir():
            # Marked complete, but its merged file was removed: compute it again.
            say(f"{out}: {RESULT_FILE} is missing; computing the sweep again")
            (out / PARTS).mkdir()
            write_marker(out, _COMMAND, "running")
        done = _done_batches(out, spec)
        todo = [Batch(spec, b) for b in range(spec.n_batches) if b not in done]
        if done:
            have = sum(len(spec.batch_range(b)) for b in done)
            say(f"{out}: resuming, {have} of {spec.size} points already written")
        computed = 0
        t0 = time.perf_counter()
        remaining = sum(len(spec.batch_range(b.index)) for b in todo)
        with progress_bar(remaining, "sweep", "pt", quiet) as bar:
            for i, columns in executor.imap_unordered(evaluate, todo):
                index = todo[i].index
                _write_part(out, spec, index, columns)
                n = len(spec.batch_range(index))
                computed += n
                bar.update(n)
        seconds = time.perf_counter() - t0
        failed = _merge(out, spec)
        write_marker(out, _COMMAND, "complete")
        say(f"{out / RESULT_FILE}: {spec.size} points, {failed} refused by the model")
    return SweepResult(out, spec.size, computed, failed, seconds, executor.describe())
