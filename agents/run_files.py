"""The files of a run directory, read without running anything they hold.

A Stable-Baselines3 ``model.zip`` keeps its settings in a JSON member, ``data``, in which
SB3 stores with cloudpickle what JSON cannot hold (the spaces, the schedules, classes,
the last observation). Unpickling any of them can run code. :func:`load_model` builds
each such entry from the run's own ``config.yml`` and task instead and hands them to SB3
as ``custom_objects``, so that SB3 unpickles nothing; an entry this table does not know
is refused (``trust=True`` lets SB3 unpickle it). The networks' ``.pth`` members are
read by SB3 with ``torch.load(weights_only=True)``, which holds tensors only.

The observation and reward normalisation statistics are written as plain arrays
(``vecnormalize.npz``, read with ``allow_pickle=False``), not as VecNormalize's pickle.
A run written before that holds ``vecnormalize.pkl``: it is read only with
``trust=True`` and a warning, and :func:`convert_run` rewrites it once.

A published models folder (``runs/results/models``) carries ``MANIFEST.json``: the
SHA-256 of every file. A run inside such a folder is checked against it before anything
is read (:func:`verify_manifest`).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import pickle
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.utils import FloatSchedule
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.config import action_noise
from gear_env.support.memory import check_memory
from gear_env.support.validation import InputError

__all__ = [
    "MANIFEST",
    "NORMALIZATION",
    "TrustWarning",
    "UntrustedFileError",
    "convert_run",
    "load_model",
    "load_normalization",
    "read_run_config",
    "save_normalization",
    "verify_manifest",
    "write_manifest",
]

#: The statistics file of a run, beside its model.
NORMALIZATION = "vecnormalize.npz"
#: The pickled statistics of runs written before the npz (read only when trusted).
LEGACY_NORMALIZATION = "vecnormalize.pkl"
#: The hashes of a published models folder.
MANIFEST = "MANIFEST.json"
#: A model archive may hold at most this many bytes once decompressed (the shipped
#: models hold 0.1-1.1 MB); a larger one is refused before it is read.
MAX_ARCHIVE_BYTES = 256 * 2**20
#: Per member, at most this ratio of decompressed to compressed size (zip bombs reach
#: 1000 and more; SB3's members compress by less than 10).
MAX_COMPRESSION_RATIO = 200
_TRUST_HINT = "pass --trust (trust=True) only if you trust where the run came from"


class TrustWarning(UserWarning):
    """A file that can run code was read because the caller trusted it."""


class UntrustedFileError(InputError):
    """A file would have to be unpickled (it can run code) and the caller did not trust it."""


def read_run_config(run: str | os.PathLike[str]) -> dict[str, Any]:
    """A run's ``config.yml`` as data (``yaml.safe_load``), checked to be a run's.

    Raises
    ------
    InputError
        No such file, not YAML, not a mapping, or without ``algo`` and ``hyperparams``.
    """
    import yaml

    path = Path(run) / "config.yml"
    try:
        config = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{run} is not a spurgear train run (no config.yml)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise InputError(f"{path}: not valid YAML{where}") from None
    if not isinstance(config, dict):
        raise InputError(f"{path} must hold a mapping, not {type(config).__name__}")
    for key, kind in (("algo", str), ("hyperparams", dict)):
        if not isinstance(config.get(key), kind):
            raise InputError(f"{path}: {key} is missing or not a {kind.__name__}")
    return config


# ---------------------------------------------------------------- model.zip
def _read_data(path: Path) -> dict[str, Any]:
    """The ``data`` member of a model archive as JSON, after refusing what is not a zip or
    would decompress to more than the caps allow (one opening of the archive)."""
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
            total = sum(i.file_size for i in infos)
            if total > MAX_ARCHIVE_BYTES:
                raise InputError(
                    f"{path} decompresses to {total / 2**20:.0f} MiB, more than the "
                    f"{MAX_ARCHIVE_BYTES / 2**20:.0f} MiB a model may hold: refused"
                )
            for info in infos:
                if info.file_size > MAX_COMPRESSION_RATIO * max(info.compress_size, 1024):
                    raise InputError(
                        f"{path}: member {info.filename} decompresses {info.file_size} "
                        f"bytes from {info.compress_size} (a zip bomb?): refused"
                    )
            check_memory(total, f"loading {path}")
            if "data" not in {i.filename for i in infos}:
                raise InputError(f"{path} holds no 'data' member: not an SB3 model")
            raw = archive.read("data")
    except zipfile.BadZipFile:
        raise InputError(f"{path} is not a zip archive (damaged or not an SB3 model)") from None
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    try:
        data = json.loads(raw.decode())
    except (UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: its 'data' member is not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: its 'data' member is not a JSON object")
    return data


def _default(cls: type, name: str, fallback: Any) -> Any:
    parameter = inspect.signature(cls.__init__).parameters.get(name)
    if parameter is None or parameter.default is inspect.Parameter.empty:
        return fallback
    return parameter.default


def _stand_ins(cls: type, hyperparams: dict[str, Any], spaces: tuple[Any, Any]) -> dict[str, Any]:
    """What each cloudpickled entry of an SB3 ``data`` member is, built from the run's
    settings: the same objects training made, or None where SB3 rebuilds them."""
    from agents.policies import policy_argument

    policy = hyperparams.get("policy", "MlpPolicy")
    if not isinstance(policy, str):
        raise InputError(f"policy must be a policy name, got {policy!r}")
    chosen = policy_argument(cls, policy)
    learning_rate = hyperparams.get("learning_rate", _default(cls, "learning_rate", 3e-4))
    return {
        "policy_class": cls.policy_aliases[chosen] if isinstance(chosen, str) else chosen,
        "observation_space": spaces[0],
        "action_space": spaces[1],
        "policy_kwargs": dict(hyperparams.get("policy_kwargs") or {}),
        "learning_rate": learning_rate,
        "lr_schedule": FloatSchedule(learning_rate),
        "clip_range": hyperparams.get("clip_range", _default(cls, "clip_range", 0.2)),
        "clip_range_vf": hyperparams.get("clip_range_vf", _default(cls, "clip_range_vf", None)),
        "train_freq": hyperparams.get("train_freq", _default(cls, "train_freq", 1)),
        # SB3 rebuilds these from None: the buffers' classes from the spaces, the episode
        # statistics and the last observation at the next learn().
        "rollout_buffer_class": None,
        "replay_buffer_class": None,
        # the exploration noise training used (rl-zoo3's noise_type and noise_std)
        "action_noise": action_noise(hyperparams, int(np.prod(spaces[1].shape or (1,)))),
        "_last_obs": None,
        "_last_episode_starts": None,
        "_last_original_obs": None,
        "ep_info_buffer": None,
        "ep_success_buffer": None,
    }


def load_model(
    cls: Any,
    path: str | os.PathLike[str],
    *,
    hyperparams: dict[str, Any],
    spaces: tuple[Any, Any],
    trust: bool = False,
    **kwargs: Any,
) -> Any:
    """``cls.load(path, **kwargs)`` with nothing unpickled from ``path``.

    Parameters
    ----------
    cls : type
        The SB3 algorithm (``PPO``, ``SAC``).
    path : path
        The ``model.zip``.
    hyperparams : dict
        The run's resolved settings (:func:`agents.config.resolve_entry` of its
        ``config.yml``): the policy, schedules and ``policy_kwargs`` come from them.
    spaces : (observation_space, action_space)
        The spaces of the run's environment as training saw it (normalised, stacked).
    trust : bool
        Let SB3 unpickle entries this loader does not know (with a :class:`TrustWarning`).
    **kwargs
        Passed to ``cls.load`` (``env``, ``device``, ...).

    Raises
    ------
    InputError
        Not a zip, too large, an unknown pickled entry without ``trust``, or weights that
        do not fit the run's settings.
    """
    path = Path(path)
    data = _read_data(path)
    stand_ins = _stand_ins(cls, hyperparams, spaces)
    custom: dict[str, Any] = {}
    unknown = []
    for key, value in data.items():
        if isinstance(value, dict) and ":serialized:" in value:
            if key in stand_ins:
                custom[key] = stand_ins[key]
            else:
                unknown.append(key)
    if unknown and not trust:
        raise UntrustedFileError(
            f"{path}: the entries {', '.join(unknown)} of its 'data' are pickled objects "
            f"this loader does not know; unpickling them could run code: {_TRUST_HINT}"
        )
    if unknown:
        warnings.warn(f"{path}: unpickling {', '.join(unknown)} (trusted)", TrustWarning, 2)
    try:
        return cls.load(path, custom_objects=custom, **kwargs)
    except (RuntimeError, KeyError) as exc:
        raise InputError(f"{path} does not fit its run's settings: {exc}") from None


# ---------------------------------------------------------------- normalisation
_FLAGS = ("norm_obs", "norm_reward")
_NUMBERS = ("clip_obs", "clip_reward", "gamma", "epsilon")


def save_normalization(vecnorm: VecNormalize, path: str | os.PathLike[str]) -> None:
    """Write VecNormalize's statistics and settings as plain arrays (npz, atomically)."""
    path = Path(path)
    # Without norm_obs VecNormalize keeps no observation statistics (and a loaded one
    # has no env to forward a missing attribute to): read its own dict.
    state = vars(vecnorm)
    arrays: dict[str, Any] = {}
    if "obs_rms" in state:
        if isinstance(state["obs_rms"], dict):  # pragma: no cover - no gear_env id has Dict obs
            raise InputError("dictionary observations: the statistics have no npz form here")
        arrays |= {
            "obs_mean": state["obs_rms"].mean,
            "obs_var": state["obs_rms"].var,
            "obs_count": np.float64(state["obs_rms"].count),
        }
    arrays |= {
        "ret_mean": np.asarray(vecnorm.ret_rms.mean, dtype=np.float64),
        "ret_var": np.asarray(vecnorm.ret_rms.var, dtype=np.float64),
        "ret_count": np.float64(vecnorm.ret_rms.count),
        **{k: np.bool_(state[k]) for k in _FLAGS},
        **{k: np.float64(state[k]) for k in _NUMBERS},
    }
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}.npz")
    try:
        np.savez(tmp, **arrays)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _from_npz(path: Path, venv: VecEnv, training: bool) -> VecNormalize:
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(f"{path} is not a statistics file of spurgear train: {exc}") from None
    needed = {"ret_mean", "ret_var", "ret_count", *_FLAGS, *_NUMBERS}
    for key in needed & set(arrays):
        if arrays[key].shape != ():
            raise InputError(f"{path}: {key} must be a single number")
    if "norm_obs" in arrays and bool(arrays["norm_obs"]):
        needed |= {"obs_mean", "obs_var", "obs_count"}
    missing = sorted(needed - set(arrays))
    if missing:
        raise InputError(f"{path} lacks {', '.join(missing)}")
    for key, value in arrays.items():
        if value.dtype.kind not in "fb" or not np.all(np.isfinite(value)):
            raise InputError(f"{path}: {key} must be finite numbers")
    shape = venv.observation_space.shape
    if "obs_mean" in arrays and (arrays["obs_mean"].shape, arrays["obs_var"].shape) != (
        shape,
        shape,
    ):
        raise InputError(
            f"{path} holds statistics of shape {arrays['obs_mean'].shape}; the run's "
            f"environment observes {shape}"
        )
    vecnorm = VecNormalize(
        venv,
        training=training,
        **{k: bool(arrays[k]) for k in _FLAGS},
        **{k: float(arrays[k]) for k in _NUMBERS},
    )
    if vecnorm.norm_obs:
        vecnorm.obs_rms.mean = arrays["obs_mean"].astype(np.float64)
        vecnorm.obs_rms.var = arrays["obs_var"].astype(np.float64)
        vecnorm.obs_rms.count = float(arrays["obs_count"])
    vecnorm.ret_rms.mean = arrays["ret_mean"].astype(np.float64)
    vecnorm.ret_rms.var = arrays["ret_var"].astype(np.float64)
    vecnorm.ret_rms.count = float(arrays["ret_count"])
    return vecnorm


def load_normalization(
    path: str | os.PathLike[str], venv: VecEnv, *, training: bool, trust: bool = False
) -> VecNormalize:
    """The statistics at ``path`` (``.npz``) around ``venv``; a legacy ``.pkl`` of the
    same stem only with ``trust`` (a :class:`TrustWarning`), else refused."""
    path = Path(path)
    legacy = path.with_suffix(".pkl")
    if path.exists():
        return _from_npz(path, venv, training)
    if not legacy.exists():
        raise InputError(f"{path} not found")
    if not trust:
        raise UntrustedFileError(
            f"{legacy} is a pickle, which can run code when loaded: {_TRUST_HINT}, or "
            f"convert the run once with `spurgear convert-run {path.parent} --trust`"
        )
    warnings.warn(f"unpickling {legacy} (trusted)", TrustWarning, 2)
    vecnorm = VecNormalize.load(str(legacy), venv)
    vecnorm.training = training
    return vecnorm


def has_normalization(directory: Path, stem: str = "vecnormalize") -> bool:
    """True if ``directory`` holds statistics named ``stem`` (npz or legacy pkl)."""
    return (directory / f"{stem}.npz").exists() or (directory / f"{stem}.pkl").exists()


def convert_run(run: str | os.PathLike[str], *, trust: bool = False) -> list[Path]:
    """Rewrite every pickled statistics file of a run as npz (the pickle removed).

    Reading a pickle can run code, so this needs ``trust=True``. Returns the npz files
    written.
    """
    run = Path(run)
    if not trust:
        raise UntrustedFileError(f"converting {run} unpickles its statistics: {_TRUST_HINT}")
    if not (run / "config.yml").is_file():
        raise InputError(f"{run} is not a spurgear train run (no config.yml)")
    written = []
    for legacy in sorted(run.rglob("*vecnormalize*.pkl")):
        with legacy.open("rb") as fh:
            stats = pickle.load(fh)  # trusted by the caller; VecNormalize without its env
        if not isinstance(stats, VecNormalize):
            raise InputError(f"{legacy} does not hold VecNormalize statistics")
        target = legacy.with_suffix(".npz")
        save_normalization(stats, target)
        legacy.unlink()
        written.append(target)
    return written


# ---------------------------------------------------------------- manifest
def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(2**20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(root: str | os.PathLike[str]) -> Path:
    """Write ``root/MANIFEST.json``: the SHA-256 of every file under ``root``."""
    root = Path(root)
    files = {
        p.relative_to(root).as_posix(): _sha256(p)
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != MANIFEST and ".tmp" not in p.name
    }
    text = json.dumps({"algorithm": "sha256", "files": files}, indent=1) + "\n"
    tmp = root / f".{MANIFEST}.tmp-{os.getpid()}"
    tmp.write_text(text)
    os.replace(tmp, root / MANIFEST)
    return root / MANIFEST


def _manifest_of(run: Path) -> Path | None:
    for parent in (run, *run.parents[:3]):
        if (parent / MANIFEST).is_file():
            return parent / MANIFEST
    return None


def verify_manifest(
    run: str | os.PathLike[str], read: Callable[[Path], bool] | None = None
) -> bool:
    """Check every file of ``run`` against the manifest of the folder it lies in.

    Returns False if no manifest covers ``run`` (a run of your own), True if every file
    matches. ``read(path)`` selects the files to check (default all of the run's).

    Raises
    ------
    InputError
        A file changed, added or missing since the manifest was written.
    """
    run = Path(run).resolve()
    manifest = _manifest_of(run)
    if manifest is None:
        return False
    root = manifest.parent
    try:
        listed = json.loads(manifest.read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(f"{manifest} is damaged: cannot check {run}") from None
    prefix = run.relative_to(root).as_posix()
    prefix = "" if prefix == "." else prefix + "/"
    mine = {k: v for k, v in listed.items() if k.startswith(prefix)}
    present = {
        p.relative_to(root).as_posix(): p
        for p in run.rglob("*")
        if p.is_file() and p.name != MANIFEST and (read is None or read(p))
    }
    for name, path in present.items():
        if name not in mine:
            raise InputError(f"{path} is not in {manifest}: added after publication")
        if _sha256(path) != mine[name]:
            raise InputError(f"{path} does not match its SHA-256 in {manifest}: changed")
    if read is None:
        gone = sorted(set(mine) - set(present))
        if gone:
            raise InputError(f"{root / gone[0]} is listed in {manifest} but missing")
    return True
