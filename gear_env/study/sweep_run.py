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

A rerun of the same command skips the batches already written (resume after Ctrl-C, a
killed driver or a crash); a different spec in the same directory is refused. The
directory is created atomically with its spec and marker, and a directory this program
did not write is never touched. One run at a time per directory (a lock beside it).
"""

from __future__ import annotations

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
    read_marker,
    write_marker,
)
from gear_env.support.validation import InputError

__all__ = [
    "SPEC_FILE",
    "SweepResult",
    "load_spec",
    "read_sweep",
    "run_sweep",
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
    free = shutil.disk_usage(out.parent if not out.exists() else out).free
    if need > free:
        raise InputError(
            f"the sweep's {spec.size:,} points need up to {need / 1e9:.3g} GB on disk "
            f"(results and their merge), {free / 1e9:.3g} GB are free at {out}"
        )


def _part(out: Path, index: int) -> Path:
    return out / PARTS / f"part-{index:08d}.parquet"


def _done_batches(out: Path) -> set[int]:
    parts = out / PARTS
    done = set()
    if not parts.is_dir():
        return done
    for p in parts.iterdir():
        if p.name.endswith(".tmp"):
            p.unlink()  # a write cut off by a kill: redone below
        elif p.name.startswith("part-") and p.suffix == ".parquet":
            done.add(int(p.stem.removeprefix("part-")))
    return done


def _write_part(out: Path, spec: SweepSpec, index: int, columns: dict[str, list[Any]]) -> None:
    pa = _pyarrow()
    table = pa.Table.from_pydict(columns, schema=sweep_schema(spec))
    expected = len(spec.batch_range(index))
    if table.num_rows != expected:
        raise RuntimeError(f"batch {index} returned {table.num_rows} rows, expected {expected}")
    path = _part(out, index)
    tmp = path.with_name(path.name + ".tmp")
    pa.parquet.write_table(table, tmp)
    os.replace(tmp, path)


def _merge(out: Path, spec: SweepSpec) -> int:
    """Stream the parts, in batch order, into ``sweep.parquet``; the failed points."""
    pa = _pyarrow()
    tmp = out / f".{RESULT_FILE}.tmp"
    failed = 0
    schema = sweep_schema(spec)
    with pa.parquet.ParquetWriter(tmp, schema) as writer:
        for index in range(spec.n_batches):
            table = pa.parquet.read_table(_part(out, index), schema=schema)
            failed += _refused(table)
            writer.write_table(table)
    os.replace(tmp, out / RESULT_FILE)
    shutil.rmtree(out / PARTS)
    return failed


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
        is resumed; one of another spec is refused unless ``force`` (then replaced by a
        new sweep, the old one removed only once the new one exists). Anything else is
        refused.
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
        old = load_spec(out / SPEC_FILE)
        if old.to_dict() != spec.to_dict():
            if not force:
                raise OutputExistsError(
                    f"{out} holds another sweep ({out / SPEC_FILE}); choose another --out, "
                    "or pass --force to replace it"
                )
            _check_disk(out, spec)
            _create(out, spec, replace=True)
    else:
        _check_disk(out, spec)
        _create(out, spec, replace=False)
    with TargetLock(out):
        marker = read_marker(out) or {}
        if marker.get("status") == "complete" and (out / RESULT_FILE).is_file():
            failed = _refused(read_sweep(out, columns=["error"]))
            say(f"{out}: complete, {spec.size} points; nothing to compute")
            return SweepResult(out, spec.size, 0, failed, 0.0, executor.describe())
        done = _done_batches(out)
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
