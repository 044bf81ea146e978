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
{controller: fosmc, M: 1}]``); it must set the axis's own parameter, which the axis column holds.

Every value is checked against its key's type before anything expands (:mod:`.schema`: a boolean
is not a number, ``'no'`` is not a boolean, ``compute: []`` is an error, not the default); the
spec's ``name`` and its studies' names (and a heatmap's ``file``) are one path component each,
since ``name`` names the default output directory. The points are counted from the axes' lengths
first: a spec of more than :data:`~chatter_gym.sweep.schema.MAX_POINTS` points is refused unless
it sets ``max_points: N`` (a deliberate, larger bound). Any refusal is a
:class:`~chatter_gym.sweep.schema.SpecError` (a ``ValueError``) naming the file, the key path
(``studies[0].grid.c1.linspace[2]``), the value and what is valid; so are unreadable files, YAML or
JSON syntax errors (with line and column), duplicate keys and tags (``!!python/...``): a spec is
plain data, read with a safe loader.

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
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .heatmap import check_heatmap_entry
from .schema import MAX_POINTS, SpecError, check_param, check_params, component_name, describe, is_int, is_real
from .tasks import PARAMETERS, build_point

__all__ = ["COMPUTE", "MAX_POINTS", "PARAMETERS", "SWEEP_VERSION", "SpecError", "SweepSpec", "SweepTask", "count_points",
           "load_spec", "parse_spec", "read_spec_data"]

SWEEP_VERSION = 1
COMPUTE = ("simulate", "hb", "oracle")
_SPEC_KEYS = {"name", "compute", "defaults", "studies", "heatmaps", "description", "max_points"}
_STUDY_KEYS = {"name", "fixed", "grid", "points"}
#: A spec file larger than this is refused unread (hb_trust.yml is 3 kB; a list of 10^5 explicit
#: points is about 5 MB).
MAX_SPEC_BYTES = 16 * 2**20
#: ``logspace`` exponents: 10**309 is inf.
_LOG_EXPONENT = 300.0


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


def _mapping(v: Any, where: str, what: str) -> Mapping:
    if not isinstance(v, Mapping):
        raise SpecError(where, f"expected {what}, got {describe(v)}")
    for k in v:
        if not isinstance(k, str):
            raise SpecError(where, f"keys are text, got {describe(k)}")
    return v


def _keys(v: Mapping, where: str, valid: set) -> None:
    bad = sorted(set(v) - valid)
    if bad:
        raise SpecError(where, f"unknown keys {bad}; valid: {sorted(valid)}")


def _space(axis: str, values: Mapping, where: str) -> int:
    """Check a ``{linspace|logspace: [a, b, n]}`` axis; its length ``n`` (nothing is allocated)."""
    if len(values) != 1 or next(iter(values)) not in ("linspace", "logspace"):
        raise SpecError(where, f"a mapping axis must be {{linspace: [a, b, n]}} or {{logspace: [a, b, n]}}, "
                               f"got {describe(dict(values))}")
    kind, args = next(iter(values.items()))
    where = f"{where}.{kind}"
    if not isinstance(args, list) or len(args) != 3:
        raise SpecError(where, f"expected [start, stop, n], got {describe(args)}")
    for k in (0, 1):
        if not is_real(args[k]) or (kind == "logspace" and abs(args[k]) > _LOG_EXPONENT):
            valid = f"an exponent in [-{_LOG_EXPONENT:g}, {_LOG_EXPONENT:g}]" if kind == "logspace" else "a finite real number"
            raise SpecError(f"{where}[{k}]", f"expected {valid}, got {describe(args[k])}")
        # the values are real numbers: the axis's parameter must take one (not windows, not disturbed)
        check_param(axis, float(args[k]) if kind == "linspace" else 10.0 ** args[k], f"{where}[{k}]")
    if not is_int(args[2]) or args[2] < 1:
        raise SpecError(f"{where}[2]", f"expected an integer n >= 1 (the number of values), got {describe(args[2])}")
    return int(args[2])


def _axis_length(axis: Any, values: Any, where: str) -> int:
    """Check one grid axis; its number of values."""
    if not isinstance(axis, str) or axis not in PARAMETERS:
        raise SpecError(where, f"unknown parameters [{axis!r}] (a grid axis is a parameter); valid: {sorted(PARAMETERS)}")
    if isinstance(values, Mapping):
        return _space(axis, values, where)
    if not isinstance(values, list) or not values:
        raise SpecError(where, f"expected a non-empty list or {{linspace|logspace: [a, b, n]}}, got {describe(values)}")
    for j, v in enumerate(values):
        if isinstance(v, Mapping):
            check_params(_mapping(v, f"{where}[{j}]", "a mapping of parameters"), f"{where}[{j}]")
            if v.get(axis) is None:
                raise SpecError(f"{where}[{j}]", f"a mapping value of axis {axis!r} must set {axis!r} (the axis column "
                                                 f"holds it), got {describe(dict(v))}")
        else:
            check_param(axis, v, f"{where}[{j}]")
    return len(values)


def _check_study(i: int, study: Any) -> tuple[str, int]:
    """Check one study (every value); ``(name, number of points)``."""
    where = f"studies[{i}]"
    _keys(_mapping(study, where, "a mapping (a study)"), where, _STUDY_KEYS)
    name = component_name(study["name"], f"{where}.name") if study.get("name") is not None else f"study{i}"
    if study.get("fixed") is not None:
        check_params(study["fixed"], f"{where}.fixed")
    n = 0
    grid = study.get("grid")
    if grid is not None:
        _mapping(grid, f"{where}.grid", "a mapping axis -> values")
        n = math.prod(_axis_length(a, v, f"{where}.grid.{a}") for a, v in grid.items()) if grid else 0
    points = study.get("points")
    if points is not None:
        if not isinstance(points, list):
            raise SpecError(f"{where}.points", f"expected a list of mappings of parameters, got {describe(points)}")
        for j, p in enumerate(points):
            check_params(p, f"{where}.points[{j}]")
        n += len(points)
    if n == 0:
        raise SpecError(where, f"study {name!r} needs a grid (with at least one axis) or points")
    return name, n


def _check_top(data: Any) -> tuple[str, tuple, dict, list]:
    _keys(_mapping(data, "", "a mapping (the spec) at the top level"), "spec", _SPEC_KEYS)
    name = component_name(data["name"], "name") if data.get("name") is not None else "sweep"
    if data.get("description") is not None and not isinstance(data["description"], str):
        raise SpecError("description", f"expected text, got {describe(data['description'])}")
    compute = data.get("compute", ("simulate", "hb"))
    if (not isinstance(compute, (list, tuple)) or not compute or any(c not in COMPUTE for c in compute)
            or len(set(compute)) != len(compute)):
        raise SpecError("compute", f"expected a non-empty list of distinct values from {list(COMPUTE)} (omit it for "
                                   f"[simulate, hb]), got {describe(compute)}")
    defaults = data.get("defaults") or {}
    check_params(defaults, "defaults")
    studies = data.get("studies")
    if not isinstance(studies, list) or not studies:
        raise SpecError("studies", f"expected a non-empty list of studies, got {describe(studies)}")
    return name, tuple(compute), dict(defaults), studies


def count_points(data: Any) -> int:
    """The number of points ``data`` expands to, from its axes' lengths (nothing is expanded); every
    value is type-checked on the way (:class:`SpecError`).

    >>> count_points({"studies": [{"grid": {"c1": {"linspace": [1, 2, 10**5]}, "mu": {"logspace": [-3, 0, 10**5]}}}]})
    10000000000
    """
    studies = _check_top(data)[3]
    return sum(_check_study(i, st)[1] for i, st in enumerate(studies))


def _limit(data: Mapping) -> int:
    lim = data.get("max_points", MAX_POINTS)
    if not is_int(lim) or lim < 1:
        raise SpecError("max_points", f"expected an integer >= 1, got {describe(lim)}")
    return int(lim)


def _fingerprint() -> str:
    from baselines.oracle import physics_fingerprint  # the simulator's and env's sources

    return physics_fingerprint()


def task_key(study: str, point: Mapping, compute, physics: str | None = None) -> str:
    """The hash of a task (module docstring); ``physics``: the sources' fingerprint (computed if None)."""
    payload = {"version": SWEEP_VERSION, "physics": physics or _fingerprint(), "study": study,
               "compute": sorted(compute),
               "point": {k: point[k] for k in sorted(point)}}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _axis_values(values: Any) -> list:
    if isinstance(values, Mapping):
        kind, (a, b, n) = next(iter(values.items()))
        return [float(f"{v:.12g}") for v in getattr(np, kind)(float(a), float(b), int(n))]
    return values


def _study_points(study: Mapping, defaults: Mapping) -> tuple[list[dict], list[str]]:
    base = {**defaults, **dict(study.get("fixed") or {})}
    grid = dict(study.get("grid") or {})
    axes = list(grid)
    points = []
    for combo in itertools.product(*[_axis_values(grid[a]) for a in axes]) if axes else []:
        p = dict(base)
        for a, v in zip(axes, combo):
            p.update(v) if isinstance(v, Mapping) else p.__setitem__(a, v)
        points.append(p)
    points += [{**base, **extra} for extra in study.get("points") or []]
    return points, axes


def parse_spec(data: Any, *, file: str | None = None) -> SweepSpec:
    """A :class:`SweepSpec` from already-loaded data (module docstring). Every value is checked, the
    points counted (refused beyond ``max_points``, default :data:`MAX_POINTS`), then every point
    validated (loop, controller, gains), before any task runs; a refusal is a :class:`SpecError`
    naming ``file`` (if given) and the key path.

    >>> parse_spec({"studies": [{"name": "s", "grid": {"c1": {"linspace": [1, 2, True]}}}]})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    chatter_gym.sweep.schema.SpecError: studies[0].grid.c1.linspace[2]: expected an integer n >= 1 (...), got True (bool)
    """
    try:
        return _parse(data)
    except SpecError as e:
        raise (e.in_file(file) if file else e) from None


def _parse(data: Any) -> SweepSpec:
    name, compute, defaults, studies = _check_top(data)
    heatmaps = data.get("heatmaps") or []
    if not isinstance(heatmaps, list):
        raise SpecError("heatmaps", f"expected a list of heatmap entries, got {describe(heatmaps)}")
    for k, h in enumerate(heatmaps):
        check_heatmap_entry(h, f"heatmaps[{k}]")
    counted = [_check_study(i, st) for i, st in enumerate(studies)]
    total, limit = sum(n for _, n in counted), _limit(data)
    if total > limit:
        per = ", ".join(f"{s!r}: {n}" for s, n in counted)
        raise SpecError("studies", f"the spec expands to {total} points ({per}), more than max_points = {limit}; "
                                   f"set max_points: {total} in the spec if that many are meant")
    seen: dict[str, int] = {}
    for i, (sname, _) in enumerate(counted):
        if sname in seen:
            raise SpecError(f"studies[{i}].name", f"duplicate study name {sname!r} (also studies[{seen[sname]}])")
        seen[sname] = i
    for k, h in enumerate(heatmaps):
        st = h.get("study")
        unknown = [s for s in ([st] if isinstance(st, str) else st or []) if s not in seen]
        if unknown:
            raise SpecError(f"heatmaps[{k}].study", f"no study named {unknown}; the studies: {list(seen)}")
    tasks, axes = [], {}
    physics = _fingerprint()  # once: it reads every physics source
    for i, (st, (sname, _)) in enumerate(zip(studies, counted)):
        points, axes[sname] = _study_points(st, defaults)
        keys: dict[str, int] = {}
        for j, p in enumerate(points):
            where = f"studies[{i}] ({sname}) point {j}"
            try:
                build_point(p, compute, where="")
            except ValueError as e:
                raise SpecError(where, f"{e}; the point: {json.dumps(p, sort_keys=True, default=str)}") from None
            key = task_key(sname, p, compute, physics)
            if key in keys:
                raise SpecError(where, f"the same point as point {keys[key]} (a repeated axis value or extra point): "
                                       "each task must be distinct")
            keys[key] = j
            tasks.append(SweepTask(sname, j, p, key))
    return SweepSpec(name, compute, tuple(tasks), axes, tuple(dict(h) for h in heatmaps), dict(data))


def _strict_loader():
    """``yaml.SafeLoader`` (plain data, no tags) that refuses a repeated key: PyYAML keeps the last
    one silently, and ``{mu: 0.01, mu: 0.1}`` is a typo to report, not a value to choose."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def mapping(loader, node, deep=False):
        loader.flatten_mapping(node)
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node, deep=deep)
            if isinstance(key, (str, int, float, bool)):
                if key in seen:
                    raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
                seen.add(key)
        return yaml.SafeLoader.construct_mapping(loader, node, deep)

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
    return Loader


def _no_duplicates(pairs: list) -> dict:
    keys = [k for k, _ in pairs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise SpecError("", f"duplicate keys {dup}")
    return dict(pairs)


def read_spec_data(path: str | Path) -> Any:
    """The data of a spec file: JSON if it ends in ``.json``, else YAML (a safe loader: plain data,
    no tags, no repeated keys); every failure a :class:`SpecError` naming the file.

    >>> read_spec_data("/no/such/spec.yml")
    Traceback (most recent call last):
    ...
    chatter_gym.sweep.schema.SpecError: /no/such/spec.yml: no such file
    """
    import yaml

    p, f = Path(path), str(path)
    try:
        if p.is_dir():
            raise SpecError("", "is a directory, not a spec file", f)
        if not p.exists():
            raise SpecError("", "no such file", f)
        if p.stat().st_size > MAX_SPEC_BYTES:
            raise SpecError("", f"is {p.stat().st_size} bytes; a spec is at most {MAX_SPEC_BYTES} bytes", f)
        raw = p.read_bytes()
    except OSError as e:
        raise SpecError("", f"cannot be read ({e.strerror or e})", f) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SpecError("", f"is not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}): a spec is YAML or "
                            "JSON text", f) from None
    if p.suffix.lower() == ".json":
        try:
            return json.loads(text, object_pairs_hook=_no_duplicates)
        except json.JSONDecodeError as e:
            raise SpecError("", f"invalid JSON at line {e.lineno}, column {e.colno}: {e.msg}", f) from None
        except SpecError as e:
            raise e.in_file(f) from None
    try:
        return yaml.load(text, Loader=_strict_loader())  # noqa: S506 (a SafeLoader subclass)
    except yaml.MarkedYAMLError as e:
        m = e.problem_mark
        at = f" at line {m.line + 1}, column {m.column + 1}" if m is not None else ""
        tag = " (a spec is plain data: no tags such as !!python/...)" if "constructor for the tag" in str(e.problem) else ""
        ctx = f" ({e.context})" if e.context else ""
        raise SpecError("", f"invalid YAML{at}: {e.problem}{ctx}{tag}", f) from None
    except yaml.YAMLError as e:
        raise SpecError("", f"invalid YAML: {e}", f) from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read a spec file (:func:`read_spec_data`) and :func:`parse_spec` it; a :class:`SpecError`
    names the file."""
    return parse_spec(read_spec_data(path), file=str(path))
