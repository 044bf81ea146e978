"""stable-baselines3 ``VecEnv`` over the native Gymnasium vector env (SB3 is imported here only).

SB3 expects same-step autoreset: the step that ends an episode returns the next episode's first
observation and puts the last one in ``infos[i]["terminal_observation"]``, with
``infos[i]["TimeLimit.truncated"]`` telling a time limit from a termination (for bootstrapping).

:func:`make_sb3_vec_env` wraps the adapter in SB3's ``VecMonitor``, so every finished episode puts
Monitor's ``info["episode"] = {"r", "l", "t"}`` in its step info: PPO logs ``rollout/ep_rew_mean``
and ``ep_len_mean``, and ``evaluate_policy`` counts whole episodes (no Monitor warning).
"""

from __future__ import annotations

from collections.abc import MutableMapping, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .registration import ENV_ID, EPISODE_STEPS, env_kwargs_of
from .vector import ChatteringVectorEnv

__all__ = ["InfoRow", "SB3VecEnv", "info_columns", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    """Wrap a :class:`ChatteringVectorEnv` in ``"same_step"`` autoreset mode as an SB3 ``VecEnv``."""

    def __init__(self, venv: ChatteringVectorEnv):
        if venv.autoreset_mode.name != "SAME_STEP":
            raise ValueError("venv must use autoreset_mode='same_step' (SB3's convention)")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed_value: int | None = None

    def reset(self) -> np.ndarray:
        obs, info = self.venv.reset(seed=self._seed_value)
        self._seed_value = None  # SB3 seeds once; later resets continue the streams
        self.reset_infos = _split(info, self.num_envs)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        done = terminated | truncated
        final_obs = info.get("final_obs")
        infos = _split(info.get("final_info", info) if done.any() else info, self.num_envs)
        live = _split(info, self.num_envs) if done.any() else infos
        for i in range(self.num_envs):
            if done[i]:
                infos[i]["terminal_observation"] = final_obs[i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                self.reset_infos[i] = live[i]
            else:
                infos[i] = live[i]
        return obs, reward.astype(np.float32), done, infos

    def seed(self, seed: int | None = None):
        self._seed_value = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None] * self.num_envs


class _Deleted:
    """What a key deleted from an :class:`InfoRow` holds: one object, which pickle and copy keep."""

    __slots__ = ()

    def __reduce__(self):
        return "_DELETED"


_DELETED = _Deleted()


class InfoRow(MutableMapping):
    """Sub-env ``i``'s info: a mapping over row ``i`` of the vector env's info arrays.

    SB3 wants one dict per sub-env each step, and PPO reads two keys of it (``episode``,
    ``is_success``; ``terminal_observation`` and ``TimeLimit.truncated`` where an episode ended), so
    the entries are read from the arrays when asked for (as Python scalars, as ``.item()`` gives)
    instead of built for every sub-env and key each step. The arrays are the vector env's, which it
    makes anew each step and never writes again after returning them. A key whose ``_key`` mask is
    False for sub-env i is not in its row; the masks themselves, ``final_obs`` and ``final_info``
    are no entries. Assignment and deletion stay in the row (``VecMonitor``'s ``info["episode"] =
    ...`` and the adapter's ``terminal_observation``); :meth:`to_dict` and ``dict(row)`` give a plain
    dict (for ``json.dumps``, say).

    >>> import numpy as np
    >>> row = InfoRow({"amplitude": np.array([0.5, 0.25]), "_amplitude": np.array([True, True])}, 1)
    >>> row["amplitude"], dict(row, episode=1)
    (0.25, {'amplitude': 0.25, 'episode': 1})
    """

    __slots__ = ("_info", "_i", "_own")

    def __init__(self, info: dict[str, Any], i: int):
        self._info = info  # the vector env's info of the step (dict of arrays and masks), shared by its rows
        self._i = i
        self._own: dict[str, Any] | None = None  # what was assigned or deleted in this row

    def _column(self, k: object) -> Any:
        """Key k's values over the sub-envs if row i has it, else _DELETED."""
        if not _is_entry(k):
            return _DELETED
        info = self._info
        values = info.get(k, _DELETED)
        if values is not _DELETED:
            mask = info.get("_" + k)
            if mask is not None and not mask.item(self._i):
                return _DELETED
        return values

    def get(self, k: str, default: Any = None) -> Any:
        own = self._own  # PPO asks every row for "episode" each step: no KeyError raised and caught
        if own is not None and k in own:
            v = own[k]
            return default if v is _DELETED else v
        values = self._column(k)
        if values is _DELETED:
            return default
        return _entry(values, self._i)

    def __getitem__(self, k: str) -> Any:
        v = self.get(k, _DELETED)
        if v is _DELETED:
            raise KeyError(k)
        return v

    def __contains__(self, k: object) -> bool:
        return self.get(k, _DELETED) is not _DELETED

    def __setitem__(self, k: str, v: Any) -> None:
        if self._own is None:
            self._own = {}
        self._own[k] = v

    def __delitem__(self, k: str) -> None:
        if k not in self:
            raise KeyError(k)
        self[k] = _DELETED

    def __iter__(self):
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        """A plain dict of the row (for ``json.dumps``, say): its entries in the info's order, then
        what was assigned to the row."""
        out = {}
        for k in self._info:
            values = self._column(k)
            if values is not _DELETED:
                out[k] = _entry(values, self._i)
        for k, v in (self._own or {}).items():
            if v is _DELETED:
                out.pop(k, None)
            else:
                out[k] = v
        return out

    def copy(self) -> InfoRow:
        """A row of its own over the same arrays (``VecMonitor`` copies the info of an episode's
        end, then assigns its ``episode``): what is assigned to one is not in the other."""
        row = InfoRow(self._info, self._i)
        if self._own:
            row._own = dict(self._own)
        return row

    __copy__ = copy

    def __repr__(self) -> str:
        return repr(self.to_dict())


def _is_entry(k: object) -> bool:
    """Whether info key k is an entry of a sub-env's row: not a ``_key`` mask, ``final_obs`` or
    ``final_info`` (Gymnasium's vector-info bookkeeping, which SB3's infos carry otherwise)."""
    return type(k) is str and k[:1] != "_" and k != "final_obs" and k != "final_info"


def _entry(values: Any, i: int) -> Any:
    """Entry i of a column, a Python scalar where it is a number (as ``.item()`` gives)."""
    if type(values) is np.ndarray and values.ndim == 1:
        return values.item(i)  # one call, not an indexing and an .item()
    v = values[i]
    return v.item() if isinstance(v, np.generic) else v


def _split(info: dict, n: int) -> list[InfoRow]:
    """Gymnasium's dict of arrays (with ``_key`` masks) into SB3's list of per-env mappings: one
    :class:`InfoRow` per sub-env over the same dict, nothing converted until asked for (this runs
    every step; ``benchmarks/bench_env.py --python-layer`` times it beside a copy of the arrays)."""
    return [InfoRow(info, i) for i in range(n)]


def info_columns(rows: Sequence[Any], keys: Sequence[str]) -> dict[str, np.ndarray]:
    """The values of ``keys`` (numbers) in ``rows`` as float arrays (NaN where a row lacks the key; a bool
    as 0 or 1): where the rows are :class:`InfoRow` rows, read from the vector env's arrays behind
    them, one concatenation and one gather a key for all of them, any number of steps at once.

    A callback that reads a few keys of every sub-env each step (``agents.callbacks.PhysicsLogger``)
    keeps the step's rows and reads them this way at the end of a rollout, not one Python lookup
    per sub-env and key. Other mappings (plain dicts, rows with one of ``keys`` assigned) are read
    row by row.

    >>> import numpy as np
    >>> rows = _split({"k": np.array([1.0, 2.0]), "_k": np.array([True, False])}, 2)
    >>> info_columns(rows + [{"k": 5}], ["k", "x"])
    {'k': array([ 1., nan,  5.]), 'x': array([nan, nan, nan])}
    """
    rows = list(rows)
    infos: dict[int, dict] = {}  # the infos behind the rows, by id
    size: dict[int, int] = {}  # rows an info has: its arrays' length (or the rows that point into it)
    row_info, row_index, plain = [], [], []  # the rows read from arrays (their info's id, index); the others
    for j, row in enumerate(rows):
        if type(row) is InfoRow and (row._own is None or not any(k in row._own for k in keys)):
            key = id(row._info)
            if key not in infos:
                infos[key] = row._info
                size[key] = next((len(v) for k in keys if isinstance(v := row._info.get(k), np.ndarray) and v.ndim),
                                 0)
            if row._i >= size[key]:  # an info with no arrays (no key of ours)
                size[key] = row._i + 1
            row_info.append(key)
            row_index.append(row._i)
        else:
            plain.append(j)
    offset, at = {}, 0
    for key in infos:
        offset[key], at = at, at + size[key]
    pos = np.array([offset[key] for key in row_info], dtype=np.int64) + np.array(row_index, dtype=np.int64)
    from_arrays = np.ones(len(rows), bool)
    from_arrays[plain] = False
    everyone = np.ones(max(size.values(), default=0), bool)
    out: dict[str, np.ndarray] = {}
    for k in keys:
        col = np.empty(len(rows))
        if len(pos):
            entry = _is_entry(k)
            parts, masks = [], []  # one concatenation each, for every info at once
            for key, info in infos.items():
                values = info.get(k) if entry else None
                if values is None:
                    parts.append(np.full(size[key], np.nan))
                    masks.append(everyone[:size[key]])
                else:
                    parts.append(values)
                    mask = info.get("_" + k)
                    masks.append(everyone[:size[key]] if mask is None else mask)
            values, mask = np.concatenate(parts).astype(float), np.concatenate(masks)
            col[from_arrays] = (values if mask.all() else np.where(mask, values, np.nan))[pos]
        for j in plain:
            v = rows[j].get(k)
            col[j] = np.nan if v is None else float(v)
        out[k] = col
    return out


def make_sb3_vec_env(num_envs: int = 8, seed: int | None = None, max_episode_steps: int = EPISODE_STEPS,
                     env_id: str = ENV_ID, **kwargs: Any) -> VecMonitor:
    """An SB3 ``VecEnv`` of ``num_envs`` sub-envs of ``env_id`` with episode statistics.

    ``kwargs`` are env arguments on top of the id's built-in ones (e.g. ``env_id=
    "ChatteringHybrid-v0"`` is the hybrid family in the robust box). The result is
    ``VecMonitor(SB3VecEnv(...))``: Monitor semantics, ``info["episode"]`` at each episode end.
    """
    venv = ChatteringVectorEnv(num_envs, max_episode_steps=max_episode_steps, autoreset_mode="same_step",
                               **env_kwargs_of(env_id, kwargs))
    env = SB3VecEnv(venv)
    if seed is not None:
        env.seed(seed)
    return VecMonitor(env)
