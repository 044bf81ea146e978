"""Hyperparameter files and command-line overrides for training (YAML is data, never code).

The file ``agents/hyperparams/ppo.yml`` has a ``default:`` block and one block per env id; each
block may carry ``presets: {name: {...}}``. The resolved configuration of a run is the deep merge

    default  <  default.presets[preset]  <  env block  <  env block.presets[preset]  <  overrides

Values on the command line (``key:value``) are parsed with :func:`yaml.safe_load` of the value
string, so ``n_steps:64``, ``net_arch:[32,32]`` and ``c2_range:[1.1,8]`` are typed data; nothing is
ever passed to ``eval``.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from chatter_gym.envs.registration import ENV_ID

__all__ = ["HYPERPARAMS_FILE", "load_hyperparams", "parse_overrides", "validate_config", "ACTIVATIONS", "LinearSchedule"]

HYPERPARAMS_FILE = Path(__file__).with_name("hyperparams") / "ppo.yml"

#: Activation functions by name (YAML holds names; the classes are looked up here).
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU", "gelu": "GELU",
               "silu": "SiLU"}

#: Keys of a resolved config that are PPO constructor arguments (the rest configure the run).
PPO_KEYS = ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
            "ent_coef", "vf_coef", "max_grad_norm", "target_kl", "normalize_advantage", "use_sde",
            "sde_sample_freq")


def deep_merge(base: Mapping, update: Mapping) -> dict:
    """``base`` updated by ``update``, recursing into nested mappings (inputs are not modified)."""
    out = copy.deepcopy(dict(base))
    for k, v in update.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def parse_value(text: str, name: str = "value") -> Any:
    """A command-line value as YAML data; numbers such as ``1e-3`` become floats.

    PyYAML follows YAML 1.1, where ``1e-3`` (no dot) is a string; such a string that ``float``
    accepts is converted, so ``learning_rate:1e-3`` means what it says.

    Raises
    ------
    ValueError
        If ``text`` is not YAML: the message starts with ``name`` and gives the column.

    >>> parse_value("[32, 32]"), parse_value("1e-3")
    ([32, 32], 0.001)
    >>> parse_value("[32,", "--hyperparams net_arch")
    Traceback (most recent call last):
    ...
    ValueError: --hyperparams net_arch: not YAML: column 5: expected the node content, but found '<stream end>'
    """
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = "" if mark is None else f"column {mark.column + 1}: "
        problem = getattr(e, "problem", None) or e
        tag = " (plain data only: no tags such as !!python/...)" if "constructor for the tag" in str(problem) else ""
        raise ValueError(f"{name}: not YAML: {where}{problem}{tag}") from None
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def parse_overrides(items: Iterable[str] | Mapping | None, name: str = "overrides") -> dict:
    """``["key:value", ...]`` into a dict; a dotted key ``a.b:1`` sets a nested entry.

    Raises
    ------
    ValueError
        If an item has no ``:``, an empty key, a value that is not YAML, or a dotted key below a
        key that holds a value (``a:1 a.b:2``); the message names ``name`` and the item.

    >>> parse_overrides(["n_steps:64", "policy_kwargs.net_arch:[32,32]"], "--hyperparams")
    {'n_steps': 64, 'policy_kwargs': {'net_arch': [32, 32]}}
    """
    if items is None:
        return {}
    if isinstance(items, Mapping):
        return dict(items)
    out: dict = {}
    for item in items:
        key, sep, text = str(item).partition(":")
        key = key.strip()
        if not sep or not key or "" in key.split("."):
            raise ValueError(f"{name}: expected key:value (a dotted key a.b:value for a nested entry), got {item!r}")
        node = out
        *parents, leaf = key.split(".")
        for i, p in enumerate(parents):
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ValueError(f"{name}: {item!r} sets a key below {'.'.join(parents[:i + 1])!r}, which an "
                                 f"earlier item set to {node!r}")
        node[leaf] = parse_value(text, f"{name} {item!r}")
    return out


def _block(tree: Mapping, key: str, preset: str | None) -> dict:
    block = dict(tree.get(key) or {})
    presets = block.pop("presets", {}) or {}
    if preset is not None and preset in presets:
        block = deep_merge(block, presets[preset] or {})
    return block


def _preset_names(tree: Mapping) -> set[str]:
    names: set[str] = set()
    for block in tree.values():
        if isinstance(block, Mapping):
            names.update((block.get("presets") or {}).keys())
    return names


def load_hyperparams(env_id: str = ENV_ID, preset: str | None = None,
                     overrides: Mapping | None = None, path: str | Path | None = None) -> dict:
    """The resolved configuration for ``env_id`` (see the module docstring for the merge order).

    Parameters
    ----------
    env_id : str
        Block of the file to use on top of ``default``; an id without a block uses ``default``.
    preset : str or None
        Name of a preset (``"quick"``, ``"full"``, ...); ``None`` uses the blocks only.
    overrides : mapping or None
        Final overrides (already parsed), deep-merged last.
    path : path or None
        Hyperparameter file; default :data:`HYPERPARAMS_FILE`.

    Raises
    ------
    ValueError
        If ``preset`` is not defined anywhere in the file, or the file is not a mapping.
    """
    tree = yaml.safe_load(Path(path or HYPERPARAMS_FILE).read_text())
    if not isinstance(tree, Mapping) or "default" not in tree:
        raise ValueError(f"hyperparameter file {path or HYPERPARAMS_FILE} must be a mapping with a 'default' block")
    if preset is not None and preset not in _preset_names(tree):
        raise ValueError(f"preset must be one of {sorted(_preset_names(tree))}, got {preset!r}")
    cfg = _block(tree, "default", preset)
    if env_id != "default":
        cfg = deep_merge(cfg, _block(tree, env_id, preset))
    return deep_merge(cfg, overrides or {})


def policy_kwargs_from_config(policy_kwargs: Mapping | None) -> dict:
    """YAML ``policy_kwargs`` (plain data) into SB3 ``policy_kwargs`` (activation and feature
    extractor by name: :data:`ACTIVATIONS`, :data:`agents.features.FEATURE_EXTRACTORS`).

    Raises
    ------
    ValueError
        If ``activation_fn`` or ``features_extractor_class`` is not a known name.
    """
    import torch.nn as nn

    kw = dict(policy_kwargs or {})
    fx = kw.get("features_extractor_class")
    if fx is not None:
        from .features import FEATURE_EXTRACTORS

        if not isinstance(fx, str) or fx not in FEATURE_EXTRACTORS:
            raise ValueError(f"policy_kwargs.features_extractor_class must be one of {sorted(FEATURE_EXTRACTORS)}, "
                             f"got {fx!r}")
        kw["features_extractor_class"] = FEATURE_EXTRACTORS[fx]
    act = kw.get("activation_fn")
    if act is not None:
        if not isinstance(act, str) or act.lower() not in ACTIVATIONS:
            raise ValueError(f"policy_kwargs.activation_fn must be one of {sorted(ACTIVATIONS)}, got {act!r}")
        kw["activation_fn"] = getattr(nn, ACTIVATIONS[act.lower()])
    return kw


#: Names usable as ``policy`` in ``ppo.yml``: SB3's own, and :mod:`agents.asymmetric`'s.
POLICY_NAMES = ("MlpPolicy", "AsymmetricMlpPolicy")

#: Largest number of parallel sub-envs a run may ask for (memory grows with it).
MAX_N_ENVS = 1024

# name -> (test, valid range as text); checked on the resolved config before anything is written
_RANGES = {
    "learning_rate": (lambda v: (_real(v) and v > 0) or _linear_rate(v) is not None,
                      "a number > 0 or 'lin_<number > 0>' (linear decay to 0, RL Zoo's notation)"),
    "n_epochs": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "gamma": (lambda v: _real(v) and 0 < v <= 1, "a number in (0, 1]"),
    "gae_lambda": (lambda v: _real(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "clip_range": (lambda v: _real(v) and v > 0, "a number > 0"),
    "ent_coef": (lambda v: _real(v) and v >= 0, "a number >= 0"),
    "vf_coef": (lambda v: _real(v) and v >= 0, "a number >= 0"),
    "max_grad_norm": (lambda v: _real(v) and v > 0, "a number > 0"),
    "target_kl": (lambda v: v is None or (_real(v) and v > 0), "null or a number > 0"),
    "eval_freq": (lambda v: _int(v) and v >= 0, "an integer >= 0 (0: no evaluation)"),
    "checkpoint_freq": (lambda v: _int(v) and v >= 0, "an integer >= 0 (0: no checkpoints)"),
    "eval_seed": (lambda v: _int(v) and v >= 0, "an integer >= 0"),
    "torch_threads": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "sim_threads": (lambda v: _int(v) and v >= 1, "an integer >= 1"),
    "n_envs": (lambda v: _int(v) and 1 <= v <= MAX_N_ENVS, f"an integer in [1, {MAX_N_ENVS}]"),
}


class LinearSchedule:
    """SB3 schedule decaying linearly from ``initial`` at the start to 0 at the end of the run
    (``progress_remaining`` goes from 1 to 0); a class, so that a saved model pickles it by name."""

    def __init__(self, initial: float):
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial

    def __repr__(self) -> str:
        return f"LinearSchedule({self.initial!r})"


def _linear_rate(v) -> float | None:
    if not (isinstance(v, str) and v.startswith("lin_")):
        return None
    try:
        x = float(v[4:])
    except ValueError:
        return None
    return x if _real(x) and x > 0 else None


def learning_rate_from_config(value):
    """A config's ``learning_rate`` for SB3: a number as it is, ``"lin_<x>"`` as :class:`LinearSchedule` (x)."""
    x = _linear_rate(value)
    return value if x is None else LinearSchedule(x)


def ppo_kwargs_from_config(cfg: Mapping) -> dict:
    """The PPO constructor's arguments of a resolved config (:data:`PPO_KEYS`; schedules built)."""
    kw = {k: cfg[k] for k in PPO_KEYS if k in cfg}
    if "learning_rate" in kw:
        kw["learning_rate"] = learning_rate_from_config(kw["learning_rate"])
    return kw


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _real(v) -> bool:
    import math

    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def validate_config(cfg: Mapping) -> None:
    """Check a resolved configuration's values against their valid ranges.

    Raises
    ------
    ValueError
        Naming the first key out of range, with its range.
    """
    for key, (ok, text) in _RANGES.items():
        if key in cfg and not ok(cfg[key]):
            raise ValueError(f"{key} must be {text}, got {cfg[key]!r}")
    n_steps, n_envs, batch = cfg.get("n_steps"), cfg.get("n_envs"), cfg.get("batch_size")
    if "n_steps" in cfg and not (_int(n_steps) and n_steps >= 1 and n_steps * n_envs > 1):
        raise ValueError(f"n_steps must be an integer >= 1 with n_steps * n_envs > 1, got {n_steps!r}")
    if "batch_size" in cfg and not (_int(batch) and 2 <= batch <= n_steps * n_envs):
        raise ValueError(f"batch_size must be an integer in [2, n_steps * n_envs = {n_steps * n_envs}], got {batch!r}")
    if "policy" in cfg and cfg["policy"] not in POLICY_NAMES:
        raise ValueError(f"policy must be one of {list(POLICY_NAMES)}, got {cfg['policy']!r}")
    if not isinstance(cfg.get("policy_kwargs") or {}, Mapping):
        raise ValueError(f"policy_kwargs must be a mapping (e.g. policy_kwargs.net_arch:[64,64]), "
                         f"got {cfg['policy_kwargs']!r}")
    arch = (cfg.get("policy_kwargs") or {}).get("net_arch")
    layers = arch if isinstance(arch, list) else [*(arch or {}).get("pi", []), *(arch or {}).get("vf", [])] \
        if isinstance(arch, Mapping) else None
    if arch is not None and (layers is None or not all(_int(n) and n >= 1 for n in layers)):
        raise ValueError(f"policy_kwargs.net_arch must be a list of layer widths >= 1 (or {{pi: [...], vf: [...]}}), "
                         f"got {arch!r}")
