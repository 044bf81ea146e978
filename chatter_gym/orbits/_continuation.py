r"""Pseudo-arclength continuation of periodic orbits in one parameter, with folds, period doublings
and Neimark-Sacker points.

Unknowns :math:`y = (z_0, T, p)` (scaled by their sizes at the start). A point of the branch solves
the shooting equations :math:`G(z_0, T; p) = 0` (:mod:`chatter_gym.orbits._shooting`), the phase
condition :math:`f_k^\top(z_0 - z_k) = 0` through the previous point and the arclength condition
:math:`t_k^\top(y - y_k) = \Delta s`; :math:`t` is the unit null vector of the Jacobian of the first
two (SVD), oriented along the previous one. The parameter columns are finite differences on loops
rebuilt at :math:`p \pm h`, in the same kernel call as the state columns: all loops of a family are
written in the reference coordinates of the first (:mod:`chatter_gym.orbits._shooting`).

Special points: a *fold* where :math:`dp/ds` changes sign (located by the secant method on
:math:`dp/ds` along the arclength, each trial point a corrected point of the branch); a change of
the number of multipliers outside the unit circle through :math:`+1` (fold, or a branch point
when :math:`dp/ds` keeps its sign), :math:`-1` (period doubling) or a complex pair (Neimark-Sacker),
located on the branch where the crossing multiplier has modulus 1. A symmetric branch is classified
on its half-period multipliers: a real one through :math:`-1` there is a symmetry-breaking pitchfork
(the full-period multiplier goes through :math:`+1`); a full-period :math:`-1` would need a half-period
pair at exactly :math:`\pm i`. Unstable orbits are followed like stable ones: no simulation can find them.

One-parameter families of loops and controllers, for continuation.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

from ..params import Loop, TransferFunction
from ..validation import check_finite, check_int, check_positive
from ._compiled.floquet import floquet
from ._levels import orbit_metrics
from ._orbit import orbit
from ._results import Bifurcation, Branch
from ._shooting import DEFAULT_FD_STEP, LoopFlow, NewtonFailed, advance_rows, scales


PARAMETER_HELP = ("mu (paper-000 loop), a controller field (M, hysteresis, boundary_layer, k1, k2, rho, beta), "
                  "or a coefficient plant_num[i], plant_den[i], actuator_num[i], actuator_den[i] "
                  "(index i from the highest power)")
_COEF = re.compile(r"^(plant|actuator)_(num|den)\[(\d+)\]$")


def parameter_family(loop: Loop, controller, name: str):
    """``(family, value)``: ``family(p)`` is ``(loop, controller)`` with parameter ``name`` set to ``p``,
    ``value`` its value in the given loop and controller."""
    if name == "mu":
        if loop.mu is None:
            raise ValueError("parameter 'mu' needs the paper-000 loop (Loop.second_order_actuator)")
        return (lambda p: (Loop.second_order_actuator(p), controller)), loop.mu
    fields = {f.name for f in dataclasses.fields(controller)}
    if name in fields:
        return (lambda p: (loop, dataclasses.replace(controller, **{name: p}))), float(getattr(controller, name))
    m = _COEF.match(name)
    if m:
        part, which, i = m.group(1), m.group(2), int(m.group(3))
        tf = getattr(loop, part)
        coeffs = list(getattr(tf, which))
        if i >= len(coeffs):
            raise ValueError(f"{name}: the {part} {which} has {len(coeffs)} coefficients")

        def fam(p, part=part, which=which, i=i, tf=tf):
            c = list(getattr(tf, which))
            c[i] = p
            new = TransferFunction(tuple(c), tf.den) if which == "num" else TransferFunction(tf.num, tuple(c))
            return (Loop(new, loop.actuator) if part == "plant" else Loop(loop.plant, new)), controller
        return fam, float(coeffs[i])
    raise ValueError(f"unknown continuation parameter {name!r}: use {PARAMETER_HELP}; the controller has {sorted(fields)}")


class _Family:
    def __init__(self, family, p0, guess, steps, symmetric, eps, p_scale):
        self.family, self.eps, self.steps = family, eps, steps
        loop0, ctrl0 = family(p0)
        o = orbit(loop0, ctrl0, guess=guess, symmetric=symmetric, steps=min(steps, 256), max_steps=steps)
        self.ref = loop0
        self.sym, self.mode = o.symmetric, o.mode
        self.flow0 = LoopFlow(loop0, ctrl0)
        self.d = self.flow0.d
        self.S = np.append(scales(self.flow0, np.array(o.state), o.period), p_scale)
        self.y0 = np.append(np.append(o.state, o.period), p0)

    def rescale(self, y, t):
        """Scales from the current point (orbit sizes change by decades along a branch in mu); the
        tangent re-expressed in them."""
        S_new = np.append(scales(self.flow0, y[:self.d], y[self.d]), self.S[-1])
        t = t * self.S / S_new
        self.S = S_new
        return t / np.linalg.norm(t)

    def flow(self, p):
        loop, ctrl = self.family(p)
        return LoopFlow(loop, ctrl, reference=self.ref)

    def jacobian(self, y):
        """G(y) and dG/dy (d x (d+2)) by central differences, one kernel call."""
        d = self.d
        h = self.eps * self.S
        P = np.tile(y, (2 * (d + 2) + 1, 1))
        for j in range(d + 2):
            P[1 + 2 * j, j] += h[j]
            P[2 + 2 * j, j] -= h[j]
        fl = self.flow(y[-1])
        flows = [fl] * (2 * (d + 1) + 1) + [self.flow(P[-2, -1]), self.flow(P[-1, -1])]
        dur = P[:, d] / 2 if self.sym else P[:, d]
        out = advance_rows(flows, P[:, :d], np.full(P.shape[0], self.mode), dur, self.steps)
        if out.diverged.any():
            raise NewtonFailed("the loop diverged during continuation")
        G = out.z + P[:, :d] if self.sym else out.z - P[:, :d]
        J = np.empty((d, d + 2))
        for j in range(d + 2):
            J[:, j] = (G[1 + 2 * j] - G[2 + 2 * j]) / (2 * h[j])
        ok = bool(out.modes[0] == (-self.mode if self.sym else self.mode))
        return G[0], J, ok

    def tangent(self, J, f, t_prev):
        A = np.vstack([J, np.append(f, [0.0, 0.0])]) * self.S
        t = np.linalg.svd(A)[2][-1]
        return t if t @ t_prev >= 0 else -t

    def correct(self, y_base, t_base, f_base, s, maxiter=10):
        """Corrected point at arclength ``s`` from ``y_base`` along ``t_base``: (y, J, iterations)."""
        d = self.d
        y = y_base + s * self.S * t_base
        for it in range(1, maxiter + 1):
            G, J, ok = self.jacobian(y)
            F = np.concatenate([G, [f_base @ (y[:d] - y_base[:d])], [t_base @ ((y - y_base) / self.S) - s]])
            A = np.vstack([J, np.append(f_base, [0.0, 0.0]), t_base / self.S])
            dy = np.linalg.solve(A * self.S, -F) * self.S
            y = y + dy
            if np.max(np.abs(dy / self.S)) < 1e-11 and ok:
                G, J, ok = self.jacobian(y)
                return y, J, it
        raise NewtonFailed("corrector did not converge")

    def metrics(self, y):
        d = self.d
        spp = 2 * self.steps if self.sym else self.steps
        return orbit_metrics(self.flow(y[-1]), y[:d], y[d], self.mode, spp)


def _unit(v):
    return v / np.linalg.norm(v)


#: The most the scale of the parameter may grow from a far target, relative to ``max(|p0|, 0.1)``.
_TARGET_SCALE_CAP = 10.0
#: The largest relative finite-difference step of the Jacobian's columns.
_MAX_FD_STEP = 1e-2
_END = "p1 (the end value of the parameter; orbit --to)"


def parameter_scale(p0: float, p1: float) -> float:
    """The scale of the continued parameter in the arclength: its size ``|p0|``, or a twentieth of the
    interval when that is larger (``p0 = 0.01`` toward 0.8 would otherwise crawl in steps of
    ``ds * 0.01``), but at most ``10 max(|p0|, 0.1)``: the first steps are ``ds`` times this scale, and a
    far target (``p1 = 1e6`` from 1.2) must not make them leap over the fold at 1.44.

    >>> parameter_scale(0.01, 0.8), parameter_scale(1.2, 3.0), parameter_scale(1.2, 1e6), parameter_scale(0.0, 1e6)
    (0.0395, 1.2, 12.0, 1.0)
    """
    return max(abs(p0), min(abs(p1 - p0) / 20, _TARGET_SCALE_CAP * max(abs(p0), 0.1)), 1e-3)


def check_continuation_options(family, p0, p1, *, name="p", ds=0.05, ds_max=0.2, ds_min=1e-4, max_points=200,
                               steps=512, symmetric=None, fd_step=DEFAULT_FD_STEP) -> tuple:
    """The options of :func:`continuation`, checked before any work: ``(p0, p1, ds, ds_max, ds_min,
    max_points, steps, fd_step)`` as floats and ints, or a ``ValueError`` naming the option and its valid
    range. ``p0`` and ``p1`` are finite, distinct, and ``family(p1)`` must build (a continuation toward
    ``mu = 0``, say, has no end to reach: the loop is undefined there); ``0 < ds_min <= ds`` and
    ``ds_min <= ds_max``; ``max_points >= 2`` (the start and one more point); ``steps >= 16``;
    ``0 < fd_step <= 0.01``. A ``family`` that is not a function (the pair :func:`parameter_family`
    returns, say) is a ``TypeError``.

    >>> check_continuation_options(None, 1.2, float("nan"))
    Traceback (most recent call last):
    ...
    ValueError: p1 (the end value of the parameter; orbit --to) must be a finite real number, got nan
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty text (the parameter's name), got {name!r}")
    p0 = check_finite(f"p0 (the start value of {name})", p0)
    p1 = check_finite(_END, p1)
    if p0 == p1:
        raise ValueError(f"{_END} must differ from the start value {name} = {p0:g}")
    if family is not None and not callable(family):
        raise TypeError(f"family must be a function p -> (loop, controller), e.g. the first item of "
                        f"parameter_family(loop, controller, name), got {type(family).__name__}")
    if family is not None:
        try:
            family(p1)
        except ValueError as e:
            raise ValueError(f"{_END} = {p1:g} is outside the family of {name}: {e}") from None
    ds_min = check_positive("ds_min", ds_min)
    ds_max = check_positive("ds_max", ds_max)
    ds = check_finite("ds (the first arclength step; orbit --ds)", ds)
    if ds_min > ds_max:
        raise ValueError(f"ds_min must be <= ds_max, got ds_min={ds_min:g}, ds_max={ds_max:g}")
    if not ds >= ds_min:
        raise ValueError(f"ds (the first arclength step; orbit --ds) must be >= ds_min = {ds_min:g} (and > 0), "
                         f"got {ds!r}")
    max_points = check_int("max_points (the most branch points; orbit --max-points)", max_points, 2)
    steps = check_int("steps (RK4 steps per shooting interval)", steps, 16)
    if symmetric is not None and not isinstance(symmetric, (bool, np.bool_)):
        raise ValueError(f"symmetric must be None, True or False, got {symmetric!r}")
    fd_step = check_positive("fd_step", fd_step)
    if fd_step > _MAX_FD_STEP:
        raise ValueError(f"fd_step must be in (0, {_MAX_FD_STEP:g}] (a relative finite-difference step), "
                         f"got {fd_step!r}")
    return p0, p1, ds, ds_max, ds_min, max_points, steps, fd_step


def continuation(family, p0: float, p1: float, *, name: str = "p", guess=None, ds: float = 0.05,
                 ds_max: float = 0.2, ds_min: float = 1e-4, max_points: int = 200, steps: int = 512,
                 symmetric: bool | None = None, fd_step: float = DEFAULT_FD_STEP) -> Branch:
    r"""Trace the branch of periodic orbits of ``family(p) -> (loop, controller)`` from ``p0`` toward
    ``p1`` by pseudo-arclength (``ds``: scaled arclength step, adapted up to ``ds_max``).

    The run stops when the parameter leaves the interval between ``p0`` and ``p1`` (the last point is
    then solved at ``p1`` exactly if the branch reached it), after ``max_points`` points, or when the
    step falls below ``ds_min`` (``reason`` says which). ``guess`` seeds the first orbit as in
    :func:`~chatter_gym.orbits.orbit`; ``steps``: RK4 steps per shooting interval, fixed along the branch.
    The options are checked first (:func:`check_continuation_options`: ``ValueError`` for a non-finite
    ``p1``, one the family refuses such as ``mu <= 0``, ``ds <= 0``, ``max_points < 2``, ...); the
    parameter's scale in the arclength is :func:`parameter_scale`, bounded whatever the target.
    """
    p0, p1, ds, ds_max, ds_min, max_points, steps, fd_step = check_continuation_options(
        family, p0, p1, name=name, ds=ds, ds_max=ds_max, ds_min=ds_min, max_points=max_points, steps=steps,
        symmetric=symmetric, fd_step=fd_step)
    fam = _Family(family, p0, guess, steps, symmetric, fd_step, parameter_scale(p0, p1))
    d = fam.d
    lo, hi = min(p0, p1), max(p0, p1)
    y = fam.y0.copy()
    G, J, _ = fam.jacobian(y)
    f = _unit(J[:, d])
    t = fam.tangent(J, f, np.append(np.zeros(d + 1), np.sign(p1 - p0)))
    pts, mults = [y], [floquet(J[:, :d + 1], fam.sym)[0]]
    # crossings are classified on the half-period map's multipliers of a symmetric branch: -1 there is
    # a symmetry-breaking pitchfork (+1 for the full period), a full-period -1 needs a pair at +-i
    crossing = [_classifying(J, fam.sym)]
    specials: list[Bifurcation] = []
    reason = "max_points reached"
    while len(pts) < max_points:
        try:
            y_new, J_new, its = fam.correct(y, t, f, ds)
        except (NewtonFailed, np.linalg.LinAlgError, ValueError) as e:
            # ValueError: the family rejects the trial parameter (a gain <= 0, say): a shorter step
            ds *= 0.5
            if ds < ds_min:
                reason = f"corrector failed at the smallest step ({e})"
                break
            continue
        f_new = _unit(J_new[:, d])
        t_new = fam.tangent(J_new, f_new, t)
        p_new = y_new[-1]
        if not lo - 1e-12 <= p_new <= hi + 1e-12:
            if (p_new - p1) * (p1 - p0) > 0 and (y[-1] - p1) * (p1 - p0) <= 0:
                s_end = ds * (p1 - y[-1]) / (p_new - y[-1])
                y_new, J_new, _ = _at_parameter(fam, y, t, f, s_end, p1)
                pts.append(y_new)
                mults.append(floquet(J_new[:, :d + 1], fam.sym)[0])
                crossing.append(_classifying(J_new, fam.sym))
                for b in _crossings(crossing[-2], crossing[-1], y_new, len(pts) - 1, fam, specials, fam.sym):
                    specials += _locate_crossing(fam, y, t, f, s_end, crossing[-2], crossing[-1], b, specials)
                reason = f"reached {name} = {p1:g}"
            else:
                reason = f"{name} left [{lo:g}, {hi:g}]"
            break
        if t_new[-1] * t[-1] < 0:
            specials.append(_locate_fold(fam, y, t, f, ds, len(pts)))
        pts.append(y_new)
        mults.append(floquet(J_new[:, :d + 1], fam.sym)[0])
        crossing.append(_classifying(J_new, fam.sym))
        for b in _crossings(crossing[-2], crossing[-1], y_new, len(pts) - 1, fam, specials, fam.sym):
            specials += _locate_crossing(fam, y, t, f, ds, crossing[-2], crossing[-1], b, specials)
        y, J, f, t = y_new, J_new, f_new, fam.rescale(y_new, t_new)
        ds = min(ds * 1.3, ds_max) if its <= 3 else (ds * 0.7 if its >= 6 else ds)
        if ds < ds_min:
            reason = "step fell below ds_min (the branch ends, e.g. where the orbit grazes a switching level)"
            break
    Y = np.array(pts)
    amps = np.array([fam.metrics(p)["amplitude"] for p in Y])
    # a special point's amplitude: from its neighbours on the branch (its own orbit is not measured)
    specials = [dataclasses.replace(b, amplitude=float(np.interp(b.index - 0.5, np.arange(len(amps)), amps)))
                for b in specials]
    rad = np.array([float(np.max(np.abs(m))) if len(m) else 0.0 for m in mults])
    return Branch(name, Y[:, -1], Y[:, d], amps, rad, tuple(tuple(complex(x) for x in m) for m in mults),
                  tuple(sorted(specials, key=lambda b: b.index)), reason)


def _at_parameter(fam, y, t, f, s_guess, p):
    """The branch point with parameter exactly ``p`` (Newton with p fixed, from the arclength guess)."""
    d = fam.d
    yy = y + s_guess * fam.S * t
    yy[-1] = p
    for _ in range(10):
        G, J, ok = fam.jacobian(yy)
        F = np.concatenate([G, [f @ (yy[:d] - y[:d])]])
        A = np.vstack([J[:, :d + 1], np.append(f, 0.0)])
        dz = np.linalg.solve(A * fam.S[:d + 1], -F) * fam.S[:d + 1]
        yy[:d + 1] += dz
        if np.max(np.abs(dz / fam.S[:d + 1])) < 1e-11 and ok:
            return yy, fam.jacobian(yy)[1], 0
    raise NewtonFailed(f"no orbit at the end parameter {p}")


def _locate_fold(fam, y, t, f, ds, index) -> Bifurcation:
    """Fold between ``y`` and the next point: secant on dp/ds(s), s the arclength from ``y``."""
    d = fam.d

    def tp(s):
        yy, JJ, _ = fam.correct(y, t, f, s)
        return fam.tangent(JJ, _unit(JJ[:, d]), t)[-1], yy

    a, fa = 0.0, t[-1]
    b, (fb, yb) = ds, tp(ds)
    yy = yb
    for _ in range(30):
        if fb == fa:
            break
        c = b - fb * (b - a) / (fb - fa)
        if not (min(a, b) - ds <= c <= max(a, b) + ds):
            c = 0.5 * (a + b)
        fc, yy = tp(c)
        a, fa, b, fb = b, fb, c, fc
        if abs(b - a) < 1e-10 * ds or abs(fc) < 1e-12:
            break
    return Bifurcation("fold", float(yy[-1]), math.nan, float(yy[d]), index)


def _locate_crossing(fam, y, t, f, ds, m_old, m_new, special: Bifurcation, specials) -> list:
    """Where the multiplier that crossed the unit circle between ``y`` and the next point (arclength
    ``ds``) has modulus 1, and its kind from the multiplier there (between two grid points a pair can
    meet on the real axis and one of them cross -1: the grid points alone would call that a
    Neimark-Sacker point). Regula falsi (Illinois) on log|lambda(s)| along the arclength, each trial a
    corrected branch point, lambda (a classifying multiplier) followed by continuity from the new
    point's one nearest the circle. Returns ``[]`` for a +1 crossing the fold already recorded explains."""
    d = fam.d
    lam = min(m_new, key=lambda x: abs(abs(x) - 1))
    a, ga = 0.0, math.log(abs(min(m_old, key=lambda x: abs(x - lam))))
    b, gb = ds, math.log(abs(lam))
    if ga * gb > 0:
        return [special]  # not bracketed by one multiplier (two crossed at once): keep the grid point
    yy, side = y, 0
    for _ in range(40):
        c = b - gb * (b - a) / (gb - ga)
        yy, JJ, _ = fam.correct(y, t, f, c)
        lam = min(_classifying(JJ, fam.sym), key=lambda x: abs(x - lam))
        gc = math.log(abs(lam))
        if gc * gb < 0:
            a, ga = b, gb
            side = 0
        else:
            side += 1
            if side > 1:
                ga *= 0.5  # Illinois: the retained end is halved when it is kept twice
        b, gb = c, gc
        if abs(gc) < 1e-13 or abs(b - a) < 1e-10 * ds:
            break
    kind = _kind(lam, fam.sym)
    if kind == "branch-point" and specials and specials[-1].kind == "fold" and specials[-1].index == special.index:
        return []
    return [dataclasses.replace(special, kind=kind, parameter=float(yy[-1]), period=float(yy[d]))]


def _kind(x: complex, symmetric: bool) -> str:
    """The stability change a multiplier on the unit circle makes (a half-period one if ``symmetric``)."""
    if abs(x.imag) > 1e-6 * abs(x):
        return "neimark-sacker"
    if x.real < 0:
        return "symmetry-breaking" if symmetric else "period-doubling"
    return "branch-point"


def _classifying(J, symmetric: bool) -> np.ndarray:
    """The multipliers a stability change is classified on: the half-period map's for a symmetric orbit."""
    full, half = floquet(J[:, :J.shape[0] + 1], symmetric)
    return half if symmetric else full


def _crossings(m_old, m_new, y, index, fam, specials, symmetric: bool = False) -> list:
    """Stability changes between two consecutive points, classified by the multipliers that crossed
    (for a symmetric branch, those of the half-period map: a real one through -1 breaks the symmetry)."""
    out_old = [x for x in m_old if abs(x) > 1]
    out_new = [x for x in m_new if abs(x) > 1]
    if len(out_old) == len(out_new):
        return []
    moved = out_new if len(out_new) > len(out_old) else out_old
    cands = sorted(moved, key=lambda x: abs(abs(x) - 1))[:1]
    x = cands[0]
    d = fam.d
    kind = _kind(x, symmetric)
    if kind == "branch-point" and specials and specials[-1].kind == "fold" and specials[-1].index == index:
        return []  # the fold already recorded explains the real multiplier through +1
    return [Bifurcation(kind, float(y[-1]), math.nan, float(y[d]), index)]
