r"""Sweep specifications (YAML, data only) and the points they expand to.

A spec names what to compute and one or more *studies*, each a grid and/or a list of points::

    name: hb-trust
    compute: [simulate, hb]          # any of simulate, hb, oracle
    defaults: {mu: 0.01}             # every point (optional)
    studies:
      - name: paper000
        fixed: {controller: sta, c2: 1.1, alpha: 1.0}
        grid:                        # Cartesian product, first axis slowest
          mu_Omega: {logspace: [-3, 1, 13]}
          c1: {linspace: [1.0, 3.0, 9]}
          disturbed: [false, true]
        points: [{mu_Omega: 0.2, c1: 2.127, disturbed: true}]   # extra points (optional)
    heatmaps:                        # drawn after the run (optional)
      - {study: paper000, columns: [err_amplitude], x: mu_Omega, y: c1, facet: disturbed}

Axis values are lists or ``{linspace: [a, b, n]}`` / ``{logspace: [a, b, n]}`` (numpy's). A value
that is a mapping is merged into the point (e.g. ``controller: [{controller: sta, k1: 0.6, k2: 0.8},
{controller: fosmc, M: 1}]``); the axis column then holds the mapping's value under the axis name.

Point parameters (:data:`PARAMETERS`; anything else is an error):

* loop: ``plant`` ``"integrator"`` (1/s, paper 000) or ``plant_num``/``plant_den``; actuator
  ``1/(mu s + 1)^actuator_order`` (defaults ``mu = 0.01``, order 2) or ``actuator_num``/``actuator_den``;
* bounds and disturbance: ``alpha`` (= delta), ``Omega`` or ``mu_Omega`` (Omega = mu_Omega / mu);
  Delta = alpha Omega scales the gains; ``disturbed`` applies F = alpha sin(Omega t) (default
  false: the gains are designed for the bounds, the loop runs undisturbed);
* controller: ``controller`` sta | fosmc | pfsm; STA ``k1`` or ``c1`` (k1 = c1 sqrt(Delta)), ``k2``
  or ``c2`` (k2 = c2 Delta), ``rho``; FOSMC ``M`` or ``m`` (M = m delta); PFSM ``beta``, ``rho``;
* measurement: ``windows`` (disturbed runs), ``max_windows`` (undisturbed), ``dt_factor``,
  ``hb_constant`` (exact | paper); oracle: ``seed``, ``n_episodes``, ``max_episode_steps``,
  ``oracle_budget`` (a mapping of ``baselines.oracle.OracleBudget`` fields).

Each point's task key is a hash of the study name, the point, ``compute``, :data:`SWEEP_VERSION`
and the simulator's source fingerprint: a rerun of the same spec recognises finished tasks, and a
changed simulator invalidates them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .tasks import PARAMETERS, build_point

__all__ = ["COMPUTE", "PARAMETERS", "SWEEP_VERSION", "SweepSpec", "SweepTask", "load_spec", "parse_spec"]

SWEEP_VERSION = 1
COMPUTE = ("simulate", "hb", "oracle")
_SPEC_KEYS = {"name", "compute", "defaults", "studies", "heatmaps", "description"}
_STUDY_KEYS = {"name", "fixed", "grid", "points"}


@dataclass(frozen=True)
class SweepTask:
    """One point of one study: ``index`` (its place in the study), ``params`` (the values the spec
    sets), ``key`` (the task hash)."""

    study: str
    index: int
    params: dict
    key: str


@dataclass(frozen=True)
class SweepSpec:
    """A parsed spec: ``tasks`` in spec order, ``axes`` (study name -> its grid axes), ``heatmaps``
    (entries for :func:`~chatter_gym.sweep.heatmap.heatmap_from_spec`), ``source`` (the data)."""

    name: str
    compute: tuple[str, ...]
    tasks: tuple[SweepTask, ...]
    axes: dict
    heatmaps: tuple[dict, ...]
    source: dict


def _axis_values(name: str, values: Any) -> list:
    if isinstance(values, Mapping):
        if len(values) != 1 or next(iter(values)) not in ("linspace", "logspace"):
            raise ValueError(f"grid.{name}: a mapping must be {{linspace: [a, b, n]}} or {{logspace: [a, b, n]}}, "
                             f"got {values!r}")
        kind, args = next(iter(values.items()))
        if not (isinstance(args, list) and len(args) == 3 and isinstance(args[2], int) and args[2] >= 1):
            raise ValueError(f"grid.{name}.{kind}: expected [start, stop, n] with integer n >= 1, got {args!r}")
        return [float(f"{v:.12g}") for v in getattr(np, kind)(float(args[0]), float(args[1]), args[2])]
    if not isinstance(values, list) or not values:
        raise ValueError(f"grid.{name}: expected a non-empty list or linspace/logspace, got {values!r}")
    return values


def _assign(point: dict, axis: str, value: Any) -> None:
    if isinstance(value, Mapping):
        point.update(value)
        point.setdefault(axis, value.get(axis, json.dumps(value, sort_keys=True)))
    else:
        point[axis] = value


def _check_point(where: str, point: Mapping) -> None:
    unknown = sorted(set(point) - set(PARAMETERS))
    if unknown:
        raise ValueError(f"{where}: unknown parameters {unknown}; valid: {sorted(PARAMETERS)}")


def _fingerprint() -> str:
    from baselines.oracle import physics_fingerprint  # the simulator's and env's sources

    return physics_fingerprint()


def task_key(study: str, point: Mapping, compute, physics: str | None = None) -> str:
    """The hash of a task (module docstring); ``physics``: the sources' fingerprint (computed if None)."""
    payload = {"version": SWEEP_VERSION, "physics": physics or _fingerprint(), "study": study,
               "compute": sorted(compute),
               "point": {k: point[k] for k in sorted(point)}}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _study_points(i: int, study: Mapping, defaults: Mapping) -> tuple[str, list[dict], list[str]]:
    if not isinstance(study, Mapping):
        raise ValueError(f"studies[{i}]: expected a mapping, got {study!r}")
    bad = sorted(set(study) - _STUDY_KEYS)
    if bad:
        raise ValueError(f"studies[{i}]: unknown keys {bad}; valid: {sorted(_STUDY_KEYS)}")
    name = str(study.get("name") or f"study{i}")
    base = {**defaults, **dict(study.get("fixed") or {})}
    grid = dict(study.get("grid") or {})
    axes = list(grid)
    values = [_axis_values(a, grid[a]) for a in axes]
    points = []
    for combo in itertools.product(*values) if axes else []:
        p = dict(base)
        for a, v in zip(axes, combo):
            _assign(p, a, v)
        points.append(p)
    for j, extra in enumerate(study.get("points") or []):
        if not isinstance(extra, Mapping):
            raise ValueError(f"studies[{i}].points[{j}]: expected a mapping, got {extra!r}")
        points.append({**base, **extra})
    if not points:
        raise ValueError(f"studies[{i}] ({name}): needs a grid or points")
    for j, p in enumerate(points):
        _check_point(f"studies[{i}] ({name}) point {j}", p)
    return name, points, axes


def parse_spec(data: Mapping) -> SweepSpec:
    """A :class:`SweepSpec` from already-loaded YAML data (module docstring); every point is
    validated here (loop, controller, gains), before any task runs."""
    if not isinstance(data, Mapping):
        raise ValueError(f"spec: expected a mapping, got {type(data).__name__}")
    bad = sorted(set(data) - _SPEC_KEYS)
    if bad:
        raise ValueError(f"spec: unknown keys {bad}; valid: {sorted(_SPEC_KEYS)}")
    compute = tuple(data.get("compute") or ("simulate", "hb"))
    wrong = [c for c in compute if c not in COMPUTE]
    if wrong or len(set(compute)) != len(compute):
        raise ValueError(f"compute: expected distinct values from {list(COMPUTE)}, got {list(compute)}")
    defaults = dict(data.get("defaults") or {})
    _check_point("defaults", defaults)
    studies = data.get("studies")
    if not isinstance(studies, list) or not studies:
        raise ValueError("studies: expected a non-empty list of studies")
    tasks, axes, seen = [], {}, set()
    physics = _fingerprint()  # once: it reads every physics source
    keys: dict[str, int] = {}
    for i, st in enumerate(studies):
        name, points, ax = _study_points(i, st, defaults)
        if name in seen:
            raise ValueError(f"studies[{i}]: duplicate study name {name!r}")
        seen.add(name)
        axes[name] = ax
        for j, p in enumerate(points):
            build_point(p, compute, where=f"study {name!r} point {j}")
            key = task_key(name, p, compute, physics)
            if key in keys:
                raise ValueError(f"study {name!r} point {j}: the same point as point {keys[key]} (a repeated axis value "
                                 "or extra point): each task must be distinct")
            keys[key] = j
            tasks.append(SweepTask(name, j, p, key))
    heatmaps = tuple(dict(h) for h in data.get("heatmaps") or ())
    return SweepSpec(str(data.get("name") or "sweep"), compute, tuple(tasks), axes, heatmaps, dict(data))


def load_spec(path: str | Path) -> SweepSpec:
    """Read a YAML spec with ``yaml.safe_load`` (data only) and :func:`parse_spec` it."""
    import yaml

    path = Path(path)
    if not path.exists():
        raise ValueError(f"spec: no such file {str(path)!r}")
    return parse_spec(yaml.safe_load(path.read_text()))
