"""Hyperparameter files in rl-zoo3's format, read as data: nothing in them is executed.

rl-zoo3 writes some settings as Python expressions in strings (``policy_kwargs:
"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``, ``normalize: "{'norm_obs': True}"``)
and schedules as ``lin_<value>``. This module reads those forms with a small grammar over
:mod:`ast` and never calls ``eval``:

- literals: numbers (with a sign), strings, ``True``/``False``/``None``, lists, tuples and
  dicts with string keys;
- ``dict(key=value, ...)`` with keyword arguments only;
- the names of :data:`NAMES` (activation functions and optimisers of ``torch.nn`` and
  ``torch.optim``, spelled ``nn.X``, ``th.nn.X`` or ``torch.nn.X``, and the package's
  ``PhaseLinearExtractor``, :mod:`agents.policies`).

Everything else (calls of other names, attribute chains, subscripts, comprehensions,
lambdas, operators) is refused with an :class:`~gear_env.support.validation.InputError` naming the
file and the key. ``learning_rate`` and ``clip_range`` take a number or ``lin_<value>``
(SB3's :class:`~stable_baselines3.common.utils.LinearSchedule` from the value to 0).
``env_kwargs`` is a YAML mapping, as rl-zoo3 reads it (the older string form
``"dict(...)"`` is read by the same grammar). ``env_wrapper`` may name the package's
own wrappers only (:func:`env_wrapper`). A file ending in ``.toml`` is read as TOML
with the same layout (a table per environment id).
"""

from __future__ import annotations

import ast
import importlib
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from gear_env.support.validation import InputError, real_number

__all__ = [
    "ALGO_NAMES",
    "ASYMMETRIC_POLICY",
    "LEARNER_PENALTY",
    "NAMES",
    "NORMALIZE_KEYS",
    "PRIVILEGED_WRAPPER",
    "QUIET_START",
    "RESIDUAL_WRAPPER",
    "SCHEDULE_KEYS",
    "START_LOG_STD_KEY",
    "env_wrapper",
    "parse_expression",
    "read_config",
    "resolve_entry",
]

#: The algorithms the agents train with, by rl-zoo3's names (agents.train.ALGOS maps
#: them to SB3's and sb3-contrib's classes; here without importing torch, for the CLI).
ALGO_NAMES = ("ppo", "sac", "td3", "ppo_lstm")

#: Names an expression may use, and what they stand for (module, attribute).
NAMES: dict[str, tuple[str, str]] = {
    **{
        f"{prefix}nn.{name}": ("torch.nn", name)
        for prefix in ("", "th.", "torch.")
        for name in (
            "ReLU",
            "Tanh",
            "ELU",
            "LeakyReLU",
            "SiLU",
            "GELU",
            "Sigmoid",
            "Softplus",
            "Identity",
        )
    },
    **{
        f"{prefix}optim.{name}": ("torch.optim", name)
        for prefix in ("th.", "torch.")
        for name in ("Adam", "AdamW", "RMSprop", "SGD")
    },
    # the package's own policy parts (agents/policies.py)
    "PhaseLinearExtractor": ("agents.policies", "PhaseLinearExtractor"),
}
#: The privileged observation's wrapper (:mod:`agents.privileged`) and the one policy
#: that may be trained on it, whose actor does not read it
#: (:class:`agents.policies.AsymmetricActorCriticPolicy`).
PRIVILEGED_WRAPPER = "agents.privileged.Privileged"
#: The residual task's wrapper (:mod:`agents.residual`).
RESIDUAL_WRAPPER = "agents.residual.Residual"
ASYMMETRIC_POLICY = "AsymmetricMlpPolicy"
#: Keys whose value may be a schedule ``lin_<value>``.
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
#: Keys whose value may be an expression string.
EXPRESSION_KEYS = ("policy_kwargs", "normalize", "env_kwargs", "replay_buffer_kwargs")
#: rl-zoo3 keys spurgear train does not apply (refused rather than ignored).
UNSUPPORTED_KEYS = (
    "callback",
    "vec_env_wrapper",
    "monitor_kwargs",
    "eval_env_kwargs",
)


def _dotted(node: ast.AST) -> str | None:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return None


def _value(node: ast.AST, where: str) -> Any:
    if isinstance(node, ast.Constant) and isinstance(
        node.value, int | float | str | bool | type(None)
    ):
        return node.value
    if (
        isinstance(node, ast.UnaryOp)
        and isinstance(node.op, ast.USub | ast.UAdd)
        and isinstance(node.operand, ast.Constant)
        and isinstance(node.operand.value, int | float)
        and not isinstance(node.operand.value, bool)
    ):
        v = node.operand.value
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.List):
        return [_value(e, where) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_value(e, where) for e in node.elts)
    if isinstance(node, ast.Dict):
        out = {}
        for k, v in zip(node.keys, node.values, strict=True):
            if k is None:
                raise InputError(f"{where}: '**' unpacking is not allowed")
            key = _value(k, where)
            if not isinstance(key, str):
                raise InputError(f"{where}: dict keys must be strings, got {key!r}")
            out[key] = _value(v, where)
        return out
    if isinstance(node, ast.Call):
        if not (isinstance(node.func, ast.Name) and node.func.id == "dict"):
            raise InputError(f"{where}: only dict(...) may be called, not {ast.unparse(node)}")
        if node.args or any(k.arg is None for k in node.keywords):
            raise InputError(f"{where}: dict(...) takes keyword arguments only")
        return {k.arg: _value(k.value, where) for k in node.keywords}
    name = _dotted(node)
    if name is not None:
        if name not in NAMES:
            raise InputError(
                f"{where}: unknown name {name!r}; allowed: "
                + ", ".join(n for n in NAMES if n.startswith(("nn.", "th.optim")) or "." not in n)
            )
        module, attr = NAMES[name]
        return getattr(importlib.import_module(module), attr)
    raise InputError(
        f"{where}: {ast.unparse(node)!r} is not allowed (only literals, dict(...) and "
        "activation or optimiser names)"
    )


def parse_expression(text: str, where: str) -> Any:
    """The value of an rl-zoo3 expression string, read by the grammar of the module.

    Parameters
    ----------
    text : str
        The expression, for example ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``.
    where : str
        File and key, for the error message.

    Raises
    ------
    InputError
        On a syntax error or any construct outside the grammar.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise InputError(f"{where}: not a valid expression: {exc.msg} in {text!r}") from None
    return _value(tree.body, where)


def _schedule(value: Any, where: str) -> Any:
    from stable_baselines3.common.utils import LinearSchedule

    if isinstance(value, str):
        if value.startswith("lin_"):
            try:
                start = float(value[4:])
            except ValueError:
                start = math.nan
            if math.isfinite(start) and start > 0:
                return LinearSchedule(start, 0.0, 1.0)
        raise InputError(f"{where}: must be a positive number or 'lin_<value>', got {value!r}")
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise InputError(f"{where}: must be a positive number or 'lin_<value>', got {value!r}")
    if not math.isfinite(value):
        raise InputError(f"{where}: must be finite, got {value!r}")
    return float(value)


def read_config(path: str | Path) -> dict[str, Any]:
    """The raw mapping of a hyperparameter file (YAML, or TOML by its suffix).

    Raises
    ------
    InputError
        If the file cannot be read or parsed, or is not a mapping; the message names it.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a hyperparameter file") from None
    except OSError as exc:
        raise InputError(f"{path}: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text) if path.suffix == ".toml" else yaml.safe_load(text)
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (invalid UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"{path}: not valid YAML ({at}{what})") from None
    if not isinstance(data, Mapping):
        raise InputError(
            f"{path}: must hold a mapping of environment ids, got {type(data).__name__}"
        )
    return dict(data)


def resolve_entry(entry: Any, where: str, algo_parameters: set[str]) -> dict[str, Any]:
    """An rl-zoo3 entry with its expression strings and schedules read.

    Parameters
    ----------
    entry : mapping
        The settings of one environment id.
    where : str
        File and id, for messages.
    algo_parameters : set of str
        Keyword arguments the algorithm's constructor takes; any other key that is not an
        rl-zoo3 setting is refused as unknown.
    """
    if not isinstance(entry, Mapping):
        raise InputError(f"{where}: must be a mapping of settings, got {type(entry).__name__}")
    known = {
        "n_envs",
        "n_timesteps",
        "policy",
        "normalize",
        "env_kwargs",
        "frame_stack",
        "env_wrapper",
        LEARNER_PENALTY,
        *algo_parameters,
    }
    if "action_noise" in algo_parameters:  # rl-zoo3's exploration noise of TD3 and SAC
        known |= {*NOISE_KEYS, QUIET_START}
    if "ent_coef" in algo_parameters and "action_noise" in algo_parameters:  # SAC
        known.add(START_LOG_STD_KEY)
    hp: dict[str, Any] = {}
    for key, value in entry.items():
        at = f"{where}: {key}"
        if not isinstance(key, str):
            raise InputError(f"{where}: keys must be strings, got {key!r}")
        if key in UNSUPPORTED_KEYS:
            raise InputError(f"{at}: not supported by spurgear train (rl-zoo3 applies it)")
        if key not in known:
            raise InputError(
                f"{at}: unknown setting (not an rl-zoo3 key nor an argument of the algorithm)"
            )
        if key in EXPRESSION_KEYS and isinstance(value, str):
            value = parse_expression(value, at)
        if key in SCHEDULE_KEYS:
            value = _schedule(value, at)
        if key == "env_wrapper":
            value = env_wrapper(value, at)
        hp[key] = value
    for key in ("n_envs", "n_timesteps", "frame_stack"):
        if key in hp:
            v = hp[key]
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not (math.isfinite(v) and v >= 1 and float(v).is_integer())
            ):
                raise InputError(f"{where}: {key} must be a positive integer, got {v!r}")
            hp[key] = int(v)
    for key in ("policy_kwargs", "env_kwargs"):
        if key in hp and not isinstance(hp[key], Mapping):
            raise InputError(f"{where}: {key} must be a mapping, got {hp[key]!r}")
    if "normalize" in hp and not isinstance(hp["normalize"], bool | Mapping):
        raise InputError(
            f"{where}: normalize must be true, false or a mapping, got {hp['normalize']!r}"
        )
    if isinstance(hp.get("normalize"), Mapping):
        unknown = sorted(set(hp["normalize"]) - set(NORMALIZE_KEYS))
        if unknown:
            raise InputError(
                f"{where}: normalize: unknown VecNormalize argument(s) {', '.join(unknown)} "
                f"(known: {', '.join(NORMALIZE_KEYS)})"
            )
    if QUIET_START in hp and not isinstance(hp[QUIET_START], bool):
        raise InputError(f"{where}: {QUIET_START} must be true or false, got {hp[QUIET_START]!r}")
    wrapper = (hp.get("env_wrapper") or ("",))[0]
    if START_LOG_STD_KEY in hp:
        # SB3's SAC clamps its log standard deviation to [-20, 2]
        hp[START_LOG_STD_KEY] = real_number(
            f"{where}: {START_LOG_STD_KEY}", hp[START_LOG_STD_KEY], low=-20.0, high=2.0
        )
        if not (hp.get(QUIET_START) or wrapper == RESIDUAL_WRAPPER):
            raise InputError(
                f"{where}: {START_LOG_STD_KEY} sets the quiet start's log standard "
                f"deviation: it needs {QUIET_START}: true or the {RESIDUAL_WRAPPER} "
                "env_wrapper"
            )
    if LEARNER_PENALTY in hp:
        hp[LEARNER_PENALTY] = real_number(
            f"{where}: {LEARNER_PENALTY}", hp[LEARNER_PENALTY], low=0.0
        )
    if "policy" in hp and not isinstance(hp["policy"], str):
        raise InputError(f"{where}: policy must be a policy name, got {hp['policy']!r}")
    if (wrapper == PRIVILEGED_WRAPPER) != (hp.get("policy") == ASYMMETRIC_POLICY):
        raise InputError(
            f"{where}: the env_wrapper {PRIVILEGED_WRAPPER} and the policy "
            f"{ASYMMETRIC_POLICY} go together (a critic's privileged input that the "
            "actor must not read)"
        )
    _check_noise(hp, where)
    return hp


def env_wrapper(value: Any, where: str) -> tuple[str, dict[str, Any]] | None:
    """rl-zoo3's ``env_wrapper`` read as data: the wrapper's name and its arguments.

    rl-zoo3 writes a wrapper as its import path, alone (``agents.residual.Residual``) or
    with arguments (``{agents.residual.Residual: {base: lqg}}``), either possibly in a
    list. Only the names of :data:`agents.wrappers.WRAPPERS` are accepted (nothing is
    imported by name), one wrapper at most; ``None`` or an empty list is none.
    """
    from agents.wrappers import WRAPPERS, check_arguments

    if value is None or value == []:
        return None
    if isinstance(value, list):
        if len(value) != 1:
            raise InputError(f"{where}: one wrapper at most, got {len(value)}")
        value = value[0]
    if isinstance(value, str):
        name, kwargs = value, {}
    elif isinstance(value, Mapping) and len(value) == 1:
        name, kwargs = next(iter(value.items()))
        kwargs = {} if kwargs is None else kwargs
    else:
        raise InputError(f"{where}: must name a wrapper, or map one name to its arguments")
    if name not in WRAPPERS:
        raise InputError(
            f"{where}: unknown wrapper {name!r}; spurgear train applies {', '.join(WRAPPERS)}"
        )
    if not isinstance(kwargs, Mapping) or not all(isinstance(k, str) for k in kwargs):
        raise InputError(f"{where}: the arguments of {name} must be a mapping, got {kwargs!r}")
    try:  # the wrapper's own checks, before any environment is built
        check_arguments(name, kwargs)
    except TypeError as exc:
        raise InputError(f"{where}: {name}: {exc}") from None
    except InputError as exc:
        raise InputError(f"{where}: {name}: {exc}") from None
    return str(name), dict(kwargs)


#: What a ``normalize`` mapping may set: VecNormalize's own arguments (``training`` is
#: the package's). ``gamma``, the discount of the return whose standard deviation scales
#: the reward, is 0.99 unless the mapping sets it: rl-zoo3 takes the algorithm's
#: ``gamma`` instead; the package keeps 0.99 so that the runs it published train again as
#: they did (docs/agents.md, "Training").
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")

#: rl-zoo3's keys for an off-policy algorithm's exploration noise, and their kinds.
NOISE_KEYS = ("noise_type", "noise_std")
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
#: The package's own setting of TD3 and SAC (not rl-zoo3's): ``quiet_start: true`` starts
#: the actor at the action 0 (SAC: with a standard deviation of e^-2 of the bound), as a
#: residual actor starts at its base (agents.residual.start_at_base), instead of at
#: PyTorch's random initialisation (SAC: a standard deviation near the whole bound).
QUIET_START = "quiet_start"
#: SAC's log standard deviation at a quiet start (or a residual's start), before the
#: squashing: ``start_log_std: -4`` (default -2, agents.residual.START_LOG_STD).
START_LOG_STD_KEY = "start_log_std"
#: The package's own setting of every algorithm: ``learner_separation_penalty: P`` trains
#: on a separation penalty of P (the task's reward units) in place of the task's
#: (:class:`agents.learner_penalty.LearnerPenalty`); scores, logs and the checkpoint
#: selection keep the task's reward.
LEARNER_PENALTY = "learner_separation_penalty"


def _check_noise(hp: dict[str, Any], where: str) -> None:
    if ("noise_type" in hp) != ("noise_std" in hp):
        raise InputError(f"{where}: noise_type and noise_std go together")
    if "noise_type" not in hp:
        return
    if hp["noise_type"] not in NOISE_TYPES:
        raise InputError(
            f"{where}: noise_type must be one of {', '.join(NOISE_TYPES)}, "
            f"got {hp['noise_type']!r}"
        )
    std = hp["noise_std"]
    if (
        isinstance(std, bool)
        or not isinstance(std, int | float)
        or not (math.isfinite(std) and std > 0)
    ):
        raise InputError(f"{where}: noise_std must be a positive number, got {std!r}")


def action_noise(hp: dict[str, Any], n_actions: int) -> Any:
    """The SB3 action noise rl-zoo3 builds from ``noise_type`` and ``noise_std`` (None
    without them): Gaussian, or Ornstein-Uhlenbeck, of that standard deviation on each
    of the ``n_actions`` actions."""
    if "noise_type" not in hp:
        return None
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    kind = NormalActionNoise if hp["noise_type"] == "normal" else OrnsteinUhlenbeckActionNoise
    return kind(mean=np.zeros(n_actions), sigma=float(hp["noise_std"]) * np.ones(n_actions))
