"""Hostile input, kills and races: each case of docs/reliability.md, table-driven."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import gear_env
from gear_env.cli import main
from gear_env.dynamics.simulation import simulation_memory
from gear_env.support.atomic import (
    MARKER,
    TMP_MARKER,
    OutputError,
    atomic_directory,
    results_directory,
)
from gear_env.support.memory import MemoryLimitError

SPURGEAR = [sys.executable, "-m", "gear_env.cli"]


# ---------------------------------------------------------------- the command line
def _configs(tmp: Path) -> dict[str, Path]:
    texts = {
        # Each of these reached __import__ or os.system through eval before.
        "subclasses.yml": (
            'SpurGear-v0:\n  policy_kwargs: "().__class__.__base__.__subclasses__()"\n'
        ),
        "import.yml": (
            "SpurGear-v0:\n  policy_kwargs: \"__import__('os').system('touch "
            f"{tmp / 'PWNED'}')\"\n"
        ),
        "lambda.yml": 'SpurGear-v0:\n  normalize: "(lambda: 1)()"\n',
        "attr.yml": 'SpurGear-v0:\n  policy_kwargs: "dict(activation_fn=nn.Module.__init__)"\n',
        "malformed.yml": "SpurGear-v0: [\n",
        "malformed.toml": "[x\n",
        "syntax.yml": 'SpurGear-v0:\n  policy_kwargs: "dict(net_arch=[64,"\n',
        "rate.yml": "SpurGear-v0:\n  learning_rate: exp_3\n",
        "unknown.yml": "SpurGear-v0:\n  n_epochz: 3\n",
        "refused.yml": "SpurGear-v0:\n  batch_size: 1\n  n_timesteps: 64\n",
        "list.yml": "- 1\n- 2\n",
        "fault3.toml": "fault = 3\n[axes]\ncontact_ratio = [1.6]\n",
    }
    out = {}
    for name, text in texts.items():
        (tmp / name).write_text(text)
        out[name] = tmp / name
    (tmp / "binary.toml").write_bytes(bytes(range(128, 256)))
    out["binary.toml"] = tmp / "binary.toml"
    return out


CLI_CASES = [
    (["simulate", "--params", "{tmp}"], "is a directory"),
    (["simulate", "--params", "{binary.toml}"], "not a valid TOML file"),
    (
        ["simulate", "--out", "/proc/gear_env_x", "--duration", "0.01"],
        "cannot write /proc/gear_env_x",
    ),
    (["evaluate", "zero", "--seed", "-1"], "--seed: must be at least 0"),
    (["evaluate", "zero", "--episodes", "1"], "--episodes: must be at least 2"),
    (
        ["simulate", "--contact-ratio", "1e308"],
        "contact_ratio must be a finite number >= 1 and <=",
    ),
    (["simulate", "--contact-ratio", "50"], "contact_ratio must be a finite number >= 1 and <="),
    (["simulate", "--contact-ratio", "abc"], "--contact-ratio: not a number"),
    (["simulate", "--duration", "2500"], "needs about"),
    (["simulate", "--duration", "1e4"], "needs about"),
    (["simulate", "--samples-per-mesh", "1000000"], "needs about"),
    (["simulate", "--mesh", "fourier", "--n-harmonics", "100000000"], "n_harmonics must be"),
    (["train", "--timesteps", "-5"], "--timesteps: must be at least 1"),
    (["train", "--timesteps", "0"], "--timesteps: must be at least 1"),
    (["train", "--n-envs", "0"], "--n-envs: must be at least 1"),
    (["train", "--config", "{subclasses.yml}"], "policy_kwargs: only dict(...) may be called"),
    (["train", "--config", "{import.yml}"], "policy_kwargs: only dict(...) may be called"),
    (["train", "--config", "{lambda.yml}"], "normalize: only dict(...) may be called"),
    (["train", "--config", "{attr.yml}"], "unknown name 'nn.Module.__init__'"),
    (["train", "--config", "{malformed.yml}"], "malformed.yml: not valid YAML (line 2"),
    (["train", "--config", "{malformed.toml}"], "malformed.toml: not valid TOML"),
    (["train", "--config", "{binary.toml}"], "binary.toml: not a text file"),
    (["train", "--config", "{syntax.yml}"], "policy_kwargs: not a valid expression"),
    (["train", "--config", "{rate.yml}"], "learning_rate: must be a positive number or 'lin_"),
    (["train", "--config", "{unknown.yml}"], "n_epochz: unknown setting"),
    (["train", "--config", "{refused.yml}"], "refused by PPO"),
    (["train", "--config", "{list.yml}"], "must hold a mapping of environment ids"),
    (["sweep", "--spec", "{fault3.toml}", "--out", "{tmp}/sw"], "fault must be a mapping"),
    (
        [
            "sweep",
            *("--axis", "contact_ratio=1.6:1.7:2", "--axis", "mesh_frequency=500,600"),
            *("--heatmap", "contact_ratio,nope", "--executor", "local", "--out", "{tmp}/sw"),
        ],
        "'nope' is not an axis of the sweep",  # before the sweep, not after it
    ),
    (
        ["sweep", "--axis", "contact_ratio=1.6:1.7:2", "--executor", "ray", "--out", "{tmp}"],
        "refusing to mix a new run into it (--force replaces only such runs)",
    ),
    # Bounded requests: refused on their estimate, before any work.
    (["train", "--timesteps", "1e12"], "--timesteps 1000000000000 would take at least"),
    (["speed-sweep", "--points", "1e9", "--out", "{tmp}/ss"], "would take at least 12.7 years"),
    (["evaluate", "all", "--episodes", "1e12"], "would take at least"),
    (["tune", "seeds", "--seeds", "0:1000000000000", "--out", "{tmp}/t"], "more than 10,000"),
    (["tune", "seeds", "--seeds", "5:5", "--out", "{tmp}/t"], "names no seed"),
    (["tune", "seeds", "--config", "{unknown.yml}", "--out", "{tmp}/t"], "n_epochz: unknown"),
    (["tune", "seeds", "--address", "127.0.0.1:1", "--out", "{tmp}/t"], "no Ray cluster at"),
    (["tune", "confirm", "--out", "{tmp}/t"], "--search DIR goes with confirm"),
    (["tune", "seeds", "--search", "{tmp}", "--out", "{tmp}/t"], "goes with confirm"),
    (["tune", "seeds", "--search-seed", "3", "--out", "{tmp}/t"], "--search-seed goes with"),
    (
        ["tune", "confirm", "--search", "{tmp}", "--search-seed", "3", "--out", "{tmp}/t"],
        "--search-seed is not one of its options",
    ),
    (
        ["tune", "confirm", "--search", "{tmp}", "--timesteps", "9", "--out", "{tmp}/t"],
        "the search's own settings: --timesteps is not one of its options",
    ),
    (["tune", "confirm", "--search", "{tmp}", "--out", "{tmp}/t"], "not a spurgear tune exp"),
    (
        [
            "sweep",
            "--axis",
            "contact_ratio=1.6:1.7:2",
            "--executor",
            "ray",
            "--address",
            "ray://127.0.0.1:1",
            "--out",
            "{tmp}/sw",
        ],
        "no Ray cluster at ray://127.0.0.1:1",
    ),
    (["train", "--config", "{tmp}/missing.yml"], "No such file or directory"),
]


@pytest.mark.parametrize(("argv", "expected"), CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_user_mistakes_end_in_one_line_and_status_2(argv, expected, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("GEAR_ENV_MAX_MEMORY", "8G")  # the same refusals on any machine
    files = _configs(tmp_path)
    names = {"tmp": str(tmp_path), **{k: str(v) for k, v in files.items()}}
    for key, value in names.items():
        argv = [a.replace("{" + key + "}", value) for a in argv]
    if argv[0] == "train" and "--out" not in argv:
        argv += ["--out", str(tmp_path / "run")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"spurgear {argv[0]}: error: "), err
    assert expected in last, err
    assert "Traceback" not in err and ".tmp-" not in err
    assert not (tmp_path / "PWNED").exists()
    assert not (tmp_path / "run").exists()  # a refused train leaves no directory
    for made in ("ss", "t", "sw"):  # nor a refused sweep or experiment
        assert not (tmp_path / made).exists()


def test_existing_out_is_refused_before_the_simulation(tmp_path, capsys):
    out = tmp_path / "one"
    out.mkdir()
    assert main(["simulate", "--duration", "0.01", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "dynamic_factor" not in captured.out  # nothing was simulated
    assert "exists" in captured.err


# ---------------------------------------------------------------- the Python API
def _api_cases():
    p = gear_env.GearboxParams.paper().balanced()
    return [
        (lambda: p.replace(pinion_addendum_coefficient=5.0), "infeasible gear geometry"),
        (lambda: gear_env.simulate(p, contact_ratio=50.0), "<= 3.8812"),
        (lambda: gear_env.simulate(p, contact_ratio=1e6), "<= 3.8812"),
        (lambda: gear_env.simulate(p, contact_ratio="1.9"), "contact_ratio must be a finite"),
        (lambda: gear_env.simulate(p, duration="1"), "duration must be a finite number"),
        (lambda: gear_env.simulate(p, initial_state=[math.nan] * 12), "must be finite"),
        (lambda: gear_env.simulate(p, initial_state=[0.0] * 6), r"shape \(12,\)"),
        (lambda: gear_env.addendum_for_contact_ratio(p, "abc"), "contact_ratio must be a finite"),
        (lambda: gear_env.addendum_for_contact_ratio("p", 1.7), "params must be a GearboxParams"),
        (lambda: gear_env.GearboxParams.from_dict([1, 2]), "must be a mapping"),
        (lambda: gym.make("SpurGear-v0", contact_ratio=50.0), "<= 3.8812"),
        (
            lambda: gear_env.simulate(p, mesh="fourier", substeps=10**7),
            r"10000000 substeps each\) needs about",
        ),
        (
            lambda: _reset(gym.make("SpurGear-v0")).step(np.array([object()], dtype=object)),
            "action must be numbers, got an array of dtype object",
        ),
        # Physics the exact maps cannot resolve, and a context outside the observation box.
        (
            lambda: gear_env.simulate(p.replace(coupling_stiffness=1e25)),
            "beyond the 1e[+]09 the exact maps resolve",
        ),
        (
            lambda: gear_env.simulate(p.replace(pinion_mass=1e-15, gear_mass=1e-15)),
            "beyond the 1e[+]09 the exact maps resolve",
        ),
        (
            lambda: gym.make("SpurGearBenchmark-v0").reset(options={"mesh_frequency": 1e12}),
            "observed as 6.67e[+]09, outside the observation bound",
        ),
        (
            lambda: gym.make("SpurGear-v0", control_periods_per_mesh=10**6),
            r"control_periods_per_mesh=1000000 \(1000000 maps per period\) needs about",
        ),
    ]


def _reset(env):
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("case", range(len(_api_cases())))
def test_bad_values_are_refused_naming_them(case):
    func, message = _api_cases()[case]
    with pytest.raises(ValueError, match=message):
        func()


def test_more_jobs_than_cores_warn():
    from gear_env.study.executors import OversubscribedWarning, ProcessExecutor

    with pytest.warns(OversubscribedWarning, match=f"more than the {os.cpu_count()} cores"):
        ProcessExecutor((os.cpu_count() or 1) + 1).close()


def test_a_dead_cluster_address_is_refused_within_its_timeout():
    import socket

    from gear_env.study.executors import check_ray_address

    # A listening socket that never accepts: the connection is queued, not refused ...
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(0)
        check_ray_address(f"127.0.0.1:{server.getsockname()[1]}", timeout=5.0)
    # ... a closed port is refused at once, and an address that drops packets (TEST-NET,
    # RFC 5737) times out after the bound, both as one InputError.
    for address in (f"127.0.0.1:{_closed_port()}", "ray://192.0.2.1:10001"):
        with pytest.raises(ValueError, match="no Ray cluster at"):
            check_ray_address(address, timeout=0.5)
    with pytest.raises(ValueError, match="HOST:PORT"):
        check_ray_address("nonsense")


def _closed_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_binary_toml_names_the_file(tmp_path):
    path = tmp_path / "p.toml"
    path.write_bytes(b"\xff\xfe\x00[gearbox]")
    with pytest.raises(ValueError, match=r"p\.toml: not a valid TOML file"):
        gear_env.GearboxParams.load(path)


def _peak_bytes(func) -> int:
    """The Python-heap peak while ``func`` runs (the work a refusal did, not its time)."""
    tracemalloc.start()
    try:
        func()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


def _refused(func, error, match):
    def run():
        with pytest.raises(error, match=match):
            func()

    return run


def test_huge_requests_are_refused_before_allocating(monkeypatch):
    monkeypatch.setenv("GEAR_ENV_MAX_MEMORY", "8G")
    p = gear_env.GearboxParams.paper().balanced()
    # Each would take gigabytes; refused, they allocate less than 64 MB.
    for kwargs in ({"duration": 2500.0}, {"samples_per_mesh": 1_000_000}):
        refusal = _refused(lambda k=kwargs: gear_env.simulate(p, **k), MemoryLimitError, "needs")
        assert _peak_bytes(refusal) < 64 * 2**20
    native = "vector_entry_point"
    vector = _refused(
        lambda: gym.make_vec("SpurGear-v0", num_envs=10**9, vectorization_mode=native),
        MemoryLimitError,
        r"num_envs=1000000000\) needs about",
    )
    assert _peak_bytes(vector) < 64 * 2**20
    monkeypatch.setenv("GEAR_ENV_MAX_MEMORY", "lots")
    with pytest.raises(ValueError, match="GEAR_ENV_MAX_MEMORY must be bytes"):
        gear_env.simulate(p, duration=0.01)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"duration": 2.0},
        {"duration": 0.5, "samples_per_mesh": 512},
        {"duration": 0.1, "mesh": "fourier", "n_harmonics": 2000},
        {"duration": 0.02, "mesh": "fourier", "n_harmonics": 20, "substeps": 64},
        pytest.param({"duration": 0.005, "method": "radau"}, marks=pytest.mark.slow),
    ],
)
def test_memory_estimate_bounds_the_measured_peak(kwargs):
    p = gear_env.GearboxParams.paper().balanced()
    gear_env.simulate(p, **{**kwargs, "duration": 0.002})  # imports and caches first
    tracemalloc.start()
    try:
        sim = gear_env.simulate(p, **kwargs)
        sim.metrics()
        sim.psd("y1")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    fourier = kwargs.get("mesh") == "fourier"
    substeps = kwargs.get("substeps", sim.mesh.default_substeps)
    estimate = simulation_memory(sim.t.size, sim.samples_per_mesh, fourier, substeps)
    assert peak <= estimate
    if "mesh" not in kwargs and "method" not in kwargs:
        assert estimate < 3 * peak  # an estimate, not a wild guess


# ---------------------------------------------------------------- environments
def test_a_failed_reset_leaves_the_env_as_it_was():
    env = gym.make("SpurGear-v0")
    env.reset(seed=3)
    expected = env.step(np.array([0.4], dtype=np.float32))
    env.reset(seed=3)
    for options in ({"load_torque": 1e6}, [1, 2], {"contact_ratio": "1.9"}, {"phase": -1}):
        with pytest.raises(ValueError):
            env.reset(seed=9, options=options)
    got = env.step(np.array([0.4], dtype=np.float32))
    np.testing.assert_array_equal(got[0], expected[0])
    assert got[1] == expected[1]


def test_a_failed_unseeded_reset_does_not_move_the_generator():
    # The reset draws the point, then refuses it (its vibration is beyond the bound):
    # the generator is put back, so a failed reset changes nothing, its draws included.
    env = gym.make("SpurGear-v0", load_torque_range=(20.0, 1e6))
    env.reset(seed=1, options={"load_torque": 20.0})
    for _ in range(50):
        state = env.unwrapped.np_random.bit_generator.state
        try:
            env.reset()
        except ValueError:
            assert env.unwrapped.np_random.bit_generator.state == state
            break
    else:
        pytest.fail("no drawn point was refused")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"load_torque": 1e6}, "beyond a tenth of the observation bound"),
        ([1, 2], "reset options must be a mapping"),
        ({"contact_ratio": "1.9"}, "reset option contact_ratio must be a finite number"),
        ({"contact_ratio": 50.0}, "<= 3.8812"),
        ({"mesh_frequency": -1.0}, "reset option mesh_frequency must be positive"),
        ({"speed": 1.0}, "unknown reset option"),
    ],
)
def test_reset_options_are_checked(options, message):
    env = gym.make("SpurGear-v0")
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


def test_observations_stay_in_the_declared_space_at_accepted_loads():
    env = gym.make("SpurGear-v0")
    obs, _ = env.reset(seed=0, options={"load_torque": 2000.0})
    for _ in range(64):
        obs, *_ = env.step(np.array([1.0], dtype=np.float32))
        assert env.observation_space.contains(obs)


def test_contact_ratio_mode_points_stay_inside_the_ranges():
    env = gym.make("SpurGearContactRatio-v0")
    with pytest.raises(ValueError, match="reset option mesh_frequency must be a finite number"):
        env.reset(options={"mesh_frequency": 5000.0})
    obs, _ = env.reset(options={"mesh_frequency": 1000.0})
    assert env.observation_space.contains(obs)


def test_vector_env_needs_a_reset():
    venv = gym.make_vec("SpurGear-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros((2, 1)))
    venv.reset(seed=0)
    venv.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="beyond a tenth"):
        venv.reset(options=[{}, {"load_torque": 1e6}])
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        venv.reset(seed=-1)


# ---------------------------------------------------------------- output directories
def test_a_directory_that_appears_during_the_run_is_never_replaced(tmp_path):
    for content in ("user.txt", None):  # a user's folder, and an empty one
        target = tmp_path / f"out_{content}"
        with pytest.raises(OutputError, match="appeared during the run"):
            with atomic_directory(target, command="simulate") as tmp:
                (tmp / "result.txt").write_text("new")
                target.mkdir()
                if content:
                    (target / content).write_text("mine")
        if content:
            assert (target / content).read_text() == "mine"
        assert sorted(p.name for p in target.iterdir()) == ([content] if content else [])
        assert not list(tmp_path.glob(".out_*"))


def test_force_replaces_only_a_completed_run_of_the_same_command(tmp_path):
    target = tmp_path / "out"
    target.write_text("a regular file")
    with pytest.raises(OutputError, match="not a directory"):
        with atomic_directory(target, replace=True, command="simulate"):
            pass
    assert target.read_text() == "a regular file"
    target.unlink()
    target.mkdir()
    (target / "notes.txt").write_text("a user's folder")
    with pytest.raises(OutputError, match="not a completed `spurgear simulate` run"):
        with atomic_directory(target, replace=True, command="simulate"):
            pass
    assert (target / "notes.txt").exists()
    other = tmp_path / "other"
    with atomic_directory(other, command="stiffness") as tmp:
        (tmp / "k.csv").write_text("1")
    with pytest.raises(OutputError, match="not a completed `spurgear simulate` run"):
        with atomic_directory(other, replace=True, command="simulate"):
            pass
    with atomic_directory(other, replace=True, command="stiffness") as tmp:
        (tmp / "k.csv").write_text("2")
    assert (other / "k.csv").read_text() == "2"
    assert json.loads((other / MARKER).read_text())["command"] == "stiffness"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other", "out"]


def test_two_runs_to_one_target_do_not_both_write(tmp_path):
    target = tmp_path / "out"
    with atomic_directory(target, command="simulate") as tmp:
        (tmp / "a").write_text("first")
        with pytest.raises(OutputError, match="another spurgear run is writing"):
            with atomic_directory(target, command="simulate"):
                pass
    assert (target / "a").read_text() == "first"
    assert not (tmp_path / ".out.lock").exists()


def test_a_failing_block_leaves_the_target_as_it_was(tmp_path):
    target = tmp_path / "out"
    with atomic_directory(target, command="simulate") as tmp:
        (tmp / "a").write_text("first")
    with pytest.raises(RuntimeError):
        with atomic_directory(target, replace=True, command="simulate") as tmp:
            (tmp / "a").write_text("second")
            raise RuntimeError("boom")
    assert (target / "a").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.e2e
def test_stale_temporaries_of_dead_runs_are_removed_and_nothing_else(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    pid = int(dead.stdout)
    stale = tmp_path / f".out.tmp-{pid}-abc"
    stale.mkdir()
    (stale / TMP_MARKER).write_text(json.dumps({"program": "gear_env", "pid": pid}))
    alive = tmp_path / f".out.tmp-{os.getpid()}-def"
    alive.mkdir()
    (alive / TMP_MARKER).write_text(json.dumps({"program": "gear_env", "pid": os.getpid()}))
    foreign = tmp_path / ".out.tmp-1-user"
    foreign.mkdir()
    with atomic_directory(tmp_path / "out", command="simulate"):
        pass
    assert not stale.exists() and alive.exists() and foreign.exists()


def test_result_folders_replace_only_their_own_files(tmp_path):
    mine = tmp_path / "results"
    with results_directory(mine, "evaluate") as write:
        write("t.md", "1")
    # replaced only when asked (the command's --force)
    with results_directory(mine, "evaluate") as write, pytest.raises(OutputError, match="--force"):
        write("t.md", "2")
    assert (mine / "t.md").read_text() == "1"
    with results_directory(mine, "evaluate", replace=True) as write:
        write("t.md", "2")
    assert (mine / "t.md").read_text() == "2"
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "t.md").write_text("keep")
    with results_directory(theirs, "evaluate", replace=True) as write:
        write("new.md", "added")  # adding is fine
        with pytest.raises(OutputError, match="refusing to replace it"):
            write("t.md", "overwritten")
    assert (theirs / "t.md").read_text() == "keep"
    assert not [p for p in theirs.iterdir() if ".tmp-" in p.name]
    # A parent the call creates is ours too: a summary written beside the per-task
    # folders (spurgear evaluate --set all) is replaced by the next run (it was refused).
    nested = tmp_path / "bench" / "task"
    with results_directory(nested, "evaluate") as write:
        write("scores.md", "1")
    with results_directory(nested.parent, "evaluate") as write:
        write("summary.md", "1")
    with results_directory(nested.parent, "evaluate", replace=True) as write:
        write("summary.md", "2")
    assert (nested.parent / "summary.md").read_text() == "2"
    # ... but a parent that existed keeps its files
    with results_directory(theirs / "sub", "evaluate") as write:
        write("x.md", "1")
    with results_directory(theirs, "evaluate", replace=True) as write:
        with pytest.raises(OutputError):
            write("t.md", "overwritten")


# ---------------------------------------------------------------- kills
def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_reproduce(tmp_path: Path, workers: int = 2) -> tuple[subprocess.Popen, list[int]]:
    proc = subprocess.Popen(
        [*SPURGEAR, "reproduce", "--out", str(tmp_path / "paper"), "--quiet", "--jobs", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        found = [
            c
            for c in _children(proc.pid)
            if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text()
        ]
        if len(found) >= workers:
            return proc, found
        time.sleep(0.005)
    proc.kill()
    pytest.fail("reproduce started no worker processes within 60 s")


def _wait_for_exits(pids: list[int], timeout: float = 300.0) -> list[int]:
    """The processes still running once each has exited or ``timeout`` s passed: a bound
    for a hung test only (the wait is on the exits, pidfds: under load the workers may
    take long to be scheduled, not to notice)."""
    from gear_env.study.ray_watchdog import wait_for_exits

    return [p for p in wait_for_exits(pids, timeout) if _alive(p)]


@pytest.mark.e2e
@pytest.mark.skipif(not hasattr(os, "pidfd_open"), reason="needs pidfds (Linux 5.3+)")
def test_sigkill_takes_the_workers_down_and_the_next_run_cleans_up(tmp_path):
    proc, workers = _start_reproduce(tmp_path)
    proc.kill()
    proc.wait()
    assert _wait_for_exits(workers) == []
    assert list(tmp_path.glob(".paper.tmp-*"))  # what the kill left ...
    with atomic_directory(tmp_path / "paper", command="reproduce"):
        pass
    assert not list(tmp_path.glob(".paper.tmp-*"))  # ... the next run removes


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
@pytest.mark.parametrize(
    ("sig", "status", "word", "started"),
    [
        (signal.SIGTERM, 143, "terminated", 2),
        (signal.SIGINT, 130, "interrupted", 2),
        # As soon as the first worker exists: the others are still being spawned.
        (signal.SIGTERM, 143, "terminated", 1),
        (signal.SIGINT, 130, "interrupted", 1),
    ],
)
@pytest.mark.e2e
def test_sigterm_and_ctrl_c_clean_up_and_exit_with_one_line(tmp_path, sig, status, word, started):
    proc, workers = _start_reproduce(tmp_path, started)
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)  # Ctrl-C reaches the whole foreground group
    else:
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    assert err.strip().splitlines() == [f"spurgear reproduce: {word}"]
    assert not any(_alive(w) for w in workers)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_missing_layer_says_which_extra_brings_it(monkeypatch, capsys):
    import sys as _sys

    for name in ("baselines.linear", "baselines.figures"):
        monkeypatch.delitem(_sys.modules, name, raising=False)
    monkeypatch.setitem(_sys.modules, "control", None)  # as if not installed
    assert main(["modal"]) == 2
    assert capsys.readouterr().err.strip() == (
        "spurgear modal: error: needs control: pip install 'gear_env[control]'"
    )
