"""Argument handling of :class:`~chatter_gym.sim.LoopBatch`: one object or a sequence per loop,
checked with a :class:`ValueError` naming the parameter."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..validation import positive_array


def _per_loop(x, N: int) -> np.ndarray:
    """``x`` as N floats (read only): one number broadcast, or an array of N kept as it is."""
    a = np.asarray(x, dtype=float)
    return a if a.shape == (N,) else np.broadcast_to(a, (N,))


def _as_list(obj, cls, name: str) -> list:
    if isinstance(obj, cls):
        return [obj]
    if not isinstance(obj, Sequence) or isinstance(obj, (str, bytes)):
        raise ValueError(f"{name} must be a {cls.__name__} or a sequence of them, got {type(obj).__name__} {obj!r}")
    lst = list(obj)
    if not lst:
        raise ValueError(f"{name} must not be empty")
    bad = [x for x in lst if not isinstance(x, cls)]
    if bad:
        raise ValueError(f"{name} must hold chatter_gym.{cls.__name__} objects, got {type(bad[0]).__name__} {bad[0]!r}")
    return lst


def _broadcast(obj, N: int, name: str) -> list:
    if isinstance(obj, Sequence) and not isinstance(obj, (str, bytes)):
        lst = list(obj)
        if len(lst) != N:
            raise ValueError(f"{name} must have length {N}, got {len(lst)}")
        return lst
    return [obj] * N


def _finite_array(x, N: int, name: str) -> np.ndarray:
    try:
        a = np.broadcast_to(np.asarray(x, dtype=float), (N,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be one real number or {N} of them, got {x!r}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _positive_array(x, N: int, name: str) -> np.ndarray:
    """:func:`~chatter_gym.validation.positive_array`, broadcast to N (a copy)."""
    return _finite_array(positive_array(name, x), N, name)
