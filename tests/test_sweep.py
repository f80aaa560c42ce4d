"""`spurgear sweep`: the design, the points, the directory (resume, refusals), the heat
maps, and the executors (local, processes and Ray give the same table; a Ray worker
killed mid-sweep and a killed driver lose no point and duplicate none)."""

import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from gear_env.study import sweep_run
from gear_env.study.executors import LocalExecutor, ProcessExecutor, make_executor
from gear_env.study.paper_runs import SteadyTask, run_parallel, steady_metrics
from gear_env.study.sweep_design import Axis, Batch, SweepSpec, evaluate_batch, parse_axis
from gear_env.study.sweep_figures import heatmap_grid
from gear_env.study.sweep_run import SPEC_FILE, load_spec, read_sweep, run_sweep
from gear_env.support.atomic import OutputExistsError
from gear_env.support.validation import InputError

SPURGEAR = [sys.executable, "-m", "gear_env.cli"]


def small_spec(**kw):
    axes = (parse_axis("contact_ratio=1.6:2.1:4"), parse_axis("mesh_frequency=570,833"))
    return SweepSpec(axes=axes, batch_size=3, **kw)


# ------------------------------------------------------------------ the design
def test_axis_parsing_and_refusals():
    assert parse_axis("contact_ratio=1.6:2.1:3").grid() == (1.6, 1.85, 2.1)
    assert parse_axis("mesh_frequency=570, 833").values == (570.0, 833.0)
    assert parse_axis("mesh=rectangular,fourier").values == ("rectangular", "fourier")
    for bad, why in [
        ("nonsense=1:2:3", "unknown sweep axis"),
        ("contact_ratio", "NAME=LOW"),
        ("contact_ratio=2:1:3", "above high"),
        ("contact_ratio=1:2:x", "not numbers"),
        ("contact_ratio=1:nan:3", "not finite"),
        ("mesh=rectangular,soft", "not one of"),
        ("mesh_frequency=570,570", "repeat"),
        ("contact_ratio=1.6:2.1:0", "num must be"),
    ]:
        with pytest.raises(InputError, match=why):
            parse_axis(bad)
    with pytest.raises(InputError, match="needs num"):
        SweepSpec(axes=(parse_axis("contact_ratio=1.6:2.1"),))
    with pytest.raises(InputError, match="do not give points"):
        SweepSpec(axes=(parse_axis("contact_ratio=1.6:2.1:3"),), points=5)
    with pytest.raises(InputError, match="points >= 1"):
        SweepSpec(axes=(parse_axis("contact_ratio=1.6:2.1"),), design="random")
    with pytest.raises(InputError, match="faults need mesh = potential_energy"):
        SweepSpec(axes=(parse_axis("fault_kind=none,crack"), parse_axis("fault_size=0.001")))
    with pytest.raises(InputError, match="swept together"):
        SweepSpec(axes=(parse_axis("fault_kind=none,crack"),), mesh="potential_energy")
    with pytest.raises(InputError, match="more than"):
        SweepSpec(
            axes=tuple(
                Axis(n, low=0.1, high=1.0, num=10**6)
                for n in ("face_width", "load_torque", "contact_ratio")
            )
        )


def test_grid_order_random_streams_and_spec_file_round_trip(tmp_path):
    spec = small_spec()
    assert spec.size == 8 and spec.n_batches == 3
    import pickle

    # A task is small whatever the axes' lengths (the cached grid is not sent).
    long = SweepSpec(axes=(Axis("contact_ratio", low=1.6, high=2.1, num=100_000),))
    assert len(pickle.dumps(Batch(long, 7))) < 2000
    assert pickle.loads(pickle.dumps(long)).point(77_777) == long.point(77_777)
    # Row-major over the axes as given: the last axis varies fastest.
    assert [spec.point(i) for i in (0, 1, 2)] == [
        {"contact_ratio": 1.6, "mesh_frequency": 570.0},
        {"contact_ratio": 1.6, "mesh_frequency": 833.0},
        {"contact_ratio": spec.axes[0].grid()[1], "mesh_frequency": 570.0},
    ]
    rand = SweepSpec(
        axes=(parse_axis("contact_ratio=1.6:2.1"), parse_axis("mesh=rectangular,fourier")),
        design="random",
        points=50,
        seed=3,
        batch_size=7,
    )
    other_batching = SweepSpec(**{**rand.__dict__, "batch_size": 13})
    assert [rand.point(i) for i in range(50)] == [other_batching.point(i) for i in range(50)]
    draws = [rand.point(i)["contact_ratio"] for i in range(50)]
    assert 1.6 <= min(draws) and max(draws) <= 2.1 and len(set(draws)) == 50
    import tomli_w

    path = tmp_path / "s.toml"
    # Axis order survives the file (TOML writers put plain values before tables).
    mixed = SweepSpec(
        axes=(parse_axis("contact_ratio=1.6:2.1:4"), parse_axis("mesh_frequency=570,833"))
    )
    path.write_text(tomli_w.dumps(mixed.to_dict()))
    assert load_spec(path).to_dict() == mixed.to_dict()
    # The hand-written form: an [axes] table in document order.
    path.write_text(
        "[axes]\ncontact_ratio = {low = 1.6, high = 2.1, num = 4}\nmesh_frequency = [570, 833]\n"
    )
    assert load_spec(path).names == ("contact_ratio", "mesh_frequency")
    path.write_text('design = "grid"\nexec = "import os"\n[axes]\nface_width = [0.016]\n')
    with pytest.raises(InputError, match="unknown keys"):
        load_spec(path)


def test_a_point_is_the_study_steady_state_and_refusals_are_kept():
    cols = evaluate_batch(Batch(small_spec(), 0))
    assert cols["point"] == [0, 1, 2] and cols["error"] == ["", "", ""]
    direct = steady_metrics(SteadyTask("balanced", 1.6, 833.0))
    for key in ("y1_rms", "dte_ptp", "dynamic_factor"):
        assert cols[key][1] == direct[key]
    geo = SweepSpec(axes=(parse_axis("contact_ratio=1.7,2.3"),), mesh="potential_energy")
    cols = evaluate_batch(Batch(geo, 0))
    assert cols["error"][0] == "" and abs(cols["contact_ratio_realised"][0] - 1.7) < 1e-9
    assert "interference" in cols["error"][1] or "reach" in cols["error"][1]
    assert math.isnan(cols["y1_rms"][1])


# ------------------------------------------------------------------ the directory
def test_sweep_directory_resumes_and_refuses_what_is_not_its_own(tmp_path):
    spec = small_spec()
    whole = run_sweep(spec, tmp_path / "whole")
    assert whole.computed == 8 and whole.failed == 0
    reference = read_sweep(tmp_path / "whole")
    assert reference.column("point").to_pylist() == list(range(8))

    calls = []

    def interrupted(batch):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(batch.index)
        return evaluate_batch(batch)

    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, evaluate=interrupted)
    assert read_sweep(out).num_rows == 6 and not (out / "sweep.parquet").exists()
    resumed = run_sweep(spec, out)
    assert resumed.computed == 2
    assert read_sweep(out).equals(reference)
    assert read_sweep(out, columns=["error", "y1_rms"]).column_names == ["y1_rms", "error"]
    assert not (out / "parts").exists()
    assert run_sweep(spec, out).computed == 0  # complete: nothing to do

    other = small_spec(samples_per_mesh=32)
    with pytest.raises(OutputExistsError, match="another sweep"):
        run_sweep(other, out)
    assert run_sweep(other, out, force=True).computed == 8
    assert load_spec(out / SPEC_FILE) == other

    stranger = tmp_path / "mine"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("keep")
    with pytest.raises(OutputExistsError):
        run_sweep(spec, stranger, force=True)
    assert os.listdir(stranger) == ["notes.txt"]


def test_a_sweep_that_cannot_fit_on_the_disk_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_run.shutil, "disk_usage", lambda p: type("U", (), {"free": 100})())
    with pytest.raises(InputError, match="GB on disk"):
        run_sweep(small_spec(), tmp_path / "s")
    assert not (tmp_path / "s").exists()


def test_heat_map_reduces_the_other_axes():
    spec = SweepSpec(
        axes=(
            parse_axis("contact_ratio=1.6:2.1:3"),
            parse_axis("mesh_frequency=570,833"),
            parse_axis("load_torque=20,40"),
        )
    )
    import pyarrow as pa

    rng = np.random.default_rng(0)
    values = rng.random(spec.size)
    table = pa.table(
        {
            "contact_ratio": [spec.point(i)["contact_ratio"] for i in range(spec.size)],
            "mesh_frequency": [spec.point(i)["mesh_frequency"] for i in range(spec.size)],
            "load_torque": [spec.point(i)["load_torque"] for i in range(spec.size)],
            "y1_rms": values,
        }
    )
    ex, _, cells = heatmap_grid(spec, table, "contact_ratio", "mesh_frequency", "y1_rms")
    assert cells.shape == (2, 3) and np.allclose(ex[1:-1], [1.725, 1.975])
    v = values.reshape(3, 2, 2)  # contact ratio, frequency, load
    assert np.array_equal(cells, v.max(axis=2).T)
    _, _, mean = heatmap_grid(spec, table, "contact_ratio", "mesh_frequency", "y1_rms", "mean")
    assert np.allclose(mean, v.mean(axis=2).T)
    with pytest.raises(InputError, match="not an axis"):
        heatmap_grid(spec, table, "face_width", "mesh_frequency", "y1_rms")


# ------------------------------------------------------------------ executors
@pytest.mark.e2e
def test_executors_agree_and_ray_is_asked_for_by_name(monkeypatch):
    tasks = [SteadyTask("balanced", e, 700.0) for e in (1.6, 1.8, 2.0)]
    serial = run_parallel(steady_metrics, tasks, LocalExecutor(), "t", quiet=True)
    assert run_parallel(steady_metrics, tasks, 2, "t", quiet=True) == serial
    with ProcessExecutor(2) as pool:
        got = dict(pool.imap_unordered(steady_metrics, tasks))
    assert [got[i] for i in range(3)] == serial
    with pytest.raises(InputError, match="executor must be one of"):
        make_executor("dask")
    with pytest.raises(InputError, match="address is for the ray executor"):
        make_executor("local", address="ray://x:10001")
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(InputError, match=r"gear_env\[distributed\]"):
        make_executor("ray")


def _kill_first_task(killed):
    """SIGKILL the first Ray worker seen running a task (its title is ray::_ray_call)."""
    deadline = time.monotonic() + 60
    while not killed and time.monotonic() < deadline:
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as fh:
                    cmd = fh.read()
            except OSError:
                continue
            if cmd.startswith(b"ray::_ray_call"):
                os.kill(int(pid), signal.SIGKILL)
                killed.append(int(pid))
                return
        time.sleep(0.01)


@pytest.mark.e2e
@pytest.mark.xdist_group("ray")
def test_ray_gives_the_local_table_even_when_a_worker_is_killed(ray_instance, tmp_path):
    from gear_env.study.executors import RayExecutor

    spec = SweepSpec(
        axes=(parse_axis("contact_ratio=1.6:2.1:8"),), mode="transient", duration=0.2, batch_size=2
    )
    local = run_sweep(spec, tmp_path / "local")
    killed = []
    with RayExecutor() as ray_pool:
        assert ray_pool.workers == 2
        killer = threading.Thread(target=_kill_first_task, args=(killed,), daemon=True)
        killer.start()
        remote = run_sweep(spec, tmp_path / "ray", ray_pool)
        killer.join(timeout=1)
        # The reproduction's path: run_parallel on Ray, in task order.
        tasks = [SteadyTask("balanced", e, 833.0) for e in (1.65, 1.95)]
        assert run_parallel(steady_metrics, tasks, ray_pool, "t", True) == [
            steady_metrics(t) for t in tasks
        ]
    assert killed, "no Ray worker was seen running a task"
    assert ray_instance.is_initialized()  # a borrowed instance is left running
    assert remote.computed == local.computed == 8
    table = read_sweep(tmp_path / "ray")
    assert table.column("point").to_pylist() == list(range(8))  # each point exactly once
    assert table.equals(read_sweep(tmp_path / "local"))


# ------------------------------------------------------------------ the command
def _sweep_cmd(out, *extra):
    return [
        *SPURGEAR,
        "sweep",
        "--out",
        str(out),
        "--axis",
        "contact_ratio=1.6:2.1:12",
        "--mode",
        "transient",
        "--duration",
        "0.1",
        "--batch-size",
        "1",
        "--executor",
        "local",
        "--quiet",
        *extra,
    ]


def _wait_for_parts(out, n, proc):
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / "parts").glob("part-*.parquet"))) >= n:
            return
        time.sleep(0.01)
    raise AssertionError(f"no {n} parts before the run ended ({proc.poll()})")


@pytest.mark.e2e
@pytest.mark.parametrize("how", ["SIGKILL", "SIGINT"])
def test_command_resumes_after_a_killed_or_interrupted_driver(tmp_path, how):
    out = tmp_path / "s"
    proc = subprocess.Popen(
        _sweep_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    _wait_for_parts(out, 3, proc)
    proc.send_signal(getattr(signal, how))
    _, err = proc.communicate(timeout=60)
    if how == "SIGINT":
        assert proc.returncode == 130 and "rerun the same command to resume" in err
    assert not (out / "sweep.parquet").exists()
    written = len(list((out / "parts").glob("part-*.parquet")))
    assert 3 <= written < 12
    done = subprocess.run(_sweep_cmd(out), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    table = pq.read_table(out / "sweep.parquet")
    assert table.column("point").to_pylist() == list(range(12))
    assert all(e == "" for e in table.column("error").to_pylist())
    fresh = SweepSpec(
        axes=(parse_axis("contact_ratio=1.6:2.1:12"),),
        mode="transient",
        duration=0.1,
        batch_size=1,
    )
    assert load_spec(out / SPEC_FILE) == fresh
    again = evaluate_batch(Batch(fresh, 7))
    assert table.slice(7, 1).column("y1_rms").to_pylist() == again["y1_rms"]


@pytest.mark.e2e
def test_command_line_errors_are_one_line(tmp_path):
    run = subprocess.run(
        [*SPURGEAR, "sweep", "--out", str(tmp_path / "x")], capture_output=True, text=True
    )
    assert run.returncode == 2 and "give the sweep with --axis" in run.stderr
    run = subprocess.run(
        [
            *SPURGEAR,
            "sweep",
            "--out",
            str(tmp_path / "x"),
            "--axis",
            "speed=1:2:3",
            "--executor",
            "local",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2 and "unknown sweep axis 'speed'" in run.stderr
    assert not (tmp_path / "x").exists()


def test_backlash_and_tip_relief_are_axes_and_their_contact_metrics_columns():
    spec = SweepSpec(
        axes=(
            parse_axis("tip_relief=0,5e-7"),
            parse_axis("backlash=50e-6"),
            parse_axis("load_torque=5"),
            parse_axis("mesh_damping_factor=4e-7"),
            parse_axis("mesh_frequency=3400"),
        ),
    )
    cols = evaluate_batch(Batch(spec, 0))
    assert cols["error"] == ["", ""]
    assert cols["gap_fraction"][0] == 0.0 and cols["impacts_per_mesh"][0] == 0.0
    assert cols["gap_fraction"][1] > 0.3 and cols["impacts_per_mesh"][1] == pytest.approx(1.0)
    assert spec.to_dict()["tip_relief_length"] == 0.8


def _instance_processes(driver: int) -> list[int]:
    from gear_env.study.ray_watchdog import session_processes

    return session_processes(driver, "")


@pytest.mark.e2e
@pytest.mark.skipif(not hasattr(os, "pidfd_open"), reason="needs pidfds (Linux 5.3+)")
@pytest.mark.parametrize("how", ["SIGKILL", "SIGTERM"])
def test_a_killed_ray_sweep_takes_its_ray_down(tmp_path, how):
    pytest.importorskip("ray")
    from gear_env.study.ray_watchdog import GRACE_S, wait_for_exits

    out = tmp_path / "s"
    cmd = _sweep_cmd(out)
    cmd[cmd.index("local")] = "ray"
    proc = subprocess.Popen([*cmd, "--jobs", "2"], stderr=subprocess.PIPE, text=True)
    _wait_for_parts(out, 2, proc)
    ray_processes = _instance_processes(proc.pid)
    assert len(ray_processes) >= 4  # the GCS, the raylet, the agents, the workers
    proc.send_signal(getattr(signal, how))
    _, err = proc.communicate(timeout=120)
    if how == "SIGTERM":  # the command's own cleanup: one line, status 143
        assert proc.returncode == 143 and err.strip().splitlines() == [
            "spurgear sweep: terminated"
        ]
    # Waited on the processes' ends (pidfds); the bound only catches a hang. Without the
    # watchdog the agents and idle workers outlived a SIGKILL by 60 s.
    assert wait_for_exits(ray_processes, timeout=10 * GRACE_S + 30) == []
