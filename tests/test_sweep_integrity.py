"""A sweep directory whose parts were damaged, copied or written for another spec is refused
by name; refused points are rows with their reason (docs/reliability.md)."""

from __future__ import annotations

import math
import shutil

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import tomli_w

from gear_env.study.sweep_design import SweepSpec, parse_axis
from gear_env.study.sweep_run import (
    PARTS,
    SPEC_FILE,
    DamagedSweepError,
    load_spec,
    read_sweep,
    run_sweep,
    spec_digest,
)


def _spec(batch: int = 2, **axes: str) -> SweepSpec:
    given = axes or {"contact_ratio": "1.6:2.0:3", "mesh_frequency": "570,833"}
    axes = tuple(parse_axis(f"{k}={v}") for k, v in given.items())
    return SweepSpec(axes=axes, batch_size=batch)


class _Stop(Exception):
    pass


def _partial(spec: SweepSpec, out, batches: int) -> None:
    """Run ``spec`` into ``out`` and stop after ``batches`` parts are written."""
    from gear_env.study.sweep_design import evaluate_batch

    done = []

    def evaluate(batch):
        if len(done) == batches:
            raise _Stop
        done.append(batch.index)
        return evaluate_batch(batch)

    with pytest.raises(_Stop):
        run_sweep(spec, out, quiet=True, evaluate=evaluate)


def _part(out, index: int):
    return out / PARTS / f"part-{index:08d}.parquet"


def test_a_part_copied_over_another_is_refused(tmp_path):
    spec, out = _spec(), tmp_path / "s"
    _partial(spec, out, 2)
    shutil.copy2(_part(out, 0), _part(out, 1))
    with pytest.raises(DamagedSweepError, match=r"part-00000001\.parquet holds batch 0, not 1"):
        run_sweep(spec, out, quiet=True)
    with pytest.raises(DamagedSweepError, match=r"\(rm .*part-00000001\.parquet\) and rerun"):
        run_sweep(spec, out, quiet=True)


def test_a_part_cut_short_is_refused_and_the_named_repair_works(tmp_path):
    spec, out = _spec(), tmp_path / "s"
    _partial(spec, out, 2)
    path = _part(out, 1)
    table = pq.read_table(path)
    pq.write_table(table.slice(0, 1), path)  # half its rows, its metadata kept
    with pytest.raises(DamagedSweepError, match=r"holds 1 rows, not the points 2\.\.3"):
        run_sweep(spec, out, quiet=True)
    path.unlink()  # the repair the message names
    result = run_sweep(spec, out, quiet=True)
    assert read_sweep(out).column("point").to_pylist() == list(range(spec.size))
    assert result.computed == spec.size - 2


def test_an_edited_spec_is_another_sweep(tmp_path):
    spec, out = _spec(), tmp_path / "s"
    _partial(spec, out, 2)
    # batch_size changed in sweep.toml: the parts hold other point ranges.
    data = spec.to_dict() | {"batch_size": 3}
    (out / SPEC_FILE).write_text(tomli_w.dumps(data))
    edited = load_spec(out / SPEC_FILE)
    assert spec_digest(edited) != spec_digest(spec)
    with pytest.raises(DamagedSweepError, match="computed for another spec"):
        run_sweep(edited, out, quiet=True)
    # A smaller spec in place of sweep.toml: the same.
    smaller = _spec(contact_ratio="1.6:2.0:2", mesh_frequency="570,833")
    (out / SPEC_FILE).write_text(tomli_w.dumps(smaller.to_dict()))
    with pytest.raises(DamagedSweepError, match="computed for another spec"):
        run_sweep(smaller, out, quiet=True)
    # --force starts the edited spec over, and its table is its own.
    run_sweep(smaller, out, quiet=True, force=True)
    assert read_sweep(out).num_rows == smaller.size


def test_a_finished_sweep_of_another_spec_or_a_stray_part_is_refused(tmp_path):
    spec, out = _spec(), tmp_path / "s"
    run_sweep(spec, out, quiet=True)
    other = _spec(batch=3)
    (out / SPEC_FILE).write_text(tomli_w.dumps(other.to_dict()))
    with pytest.raises(DamagedSweepError, match="of another spec"):
        run_sweep(other, out, quiet=True)
    # A deleted sweep.parquet of a complete sweep: computed again, not a traceback.
    (out / SPEC_FILE).write_text(tomli_w.dumps(spec.to_dict()))
    (out / "sweep.parquet").unlink()
    assert run_sweep(spec, out, quiet=True).computed == spec.size
    # A stray file among the parts is named, not read as a batch number.
    spec2, out2 = _spec(), tmp_path / "t"
    _partial(spec2, out2, 1)
    (out2 / PARTS / "part-x.parquet").write_bytes(b"")
    with pytest.raises(DamagedSweepError, match=r"part-x\.parquet is not a part of this sweep"):
        run_sweep(spec2, out2, quiet=True)


def test_points_the_model_refuses_are_rows_with_their_reason(tmp_path):
    spec = _spec(batch=4, mesh_frequency="0:600:3", tip_relief="-1e-6,0")
    result = run_sweep(spec, tmp_path / "s", quiet=True)
    table = read_sweep(tmp_path / "s").to_pydict()
    rows = list(zip(table["mesh_frequency"], table["tip_relief"], table["error"], strict=True))
    assert result.points == 6 and result.failed == 4
    for f, relief, error in rows:
        if f == 0.0:
            assert "mesh_frequency must be positive" in error
        elif relief < 0:
            assert "tip_relief must be a finite number >= 0" in error
        else:
            assert error == ""
    assert all(math.isnan(v) for v, e in zip(table["y1_rms"], table["error"], strict=True) if e)
    # The merged file says which spec it holds.
    meta = pq.read_schema(tmp_path / "s" / "sweep.parquet").metadata
    assert meta[b"gear_env.spec_sha256"].decode() == spec_digest(spec)
    assert isinstance(pa.__version__, str)


def test_a_sweep_creates_the_parents_of_its_directory(tmp_path):
    from gear_env.cli import main

    out = tmp_path / "runs" / "sweeps" / "first"
    argv = ["sweep", "--axis", "contact_ratio=1.6:1.7:2", "--executor", "local", "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    assert read_sweep(out).num_rows == 2
