r"""Periodic orbits of the nominal loop by shooting on the kernel's flow map, and their multipliers.

Unknowns :math:`(z_0, T)` with :math:`z = (x, v)` (see below). Where the
loop is odd - no disturbance, and every controller here (relay with or without hysteresis or
boundary layer, super-twisting with any :math:`\rho`, power-fractional) is an odd function of
:math:`(\sigma, v)` with its mode - a symmetric orbit satisfies :math:`z(t + T/2) = -z(t)` with the
mode flipped, and we shoot over half the period:

.. math:: G(z_0, T) = \varphi_{T/2}(z_0) + z_0 = 0 \quad\text{(symmetric)}, \qquad
          G(z_0, T) = \varphi_{T}(z_0) - z_0 = 0 \quad\text{(general)}.

The half-period symmetry does *not* hold with a disturbance (the loop is then not autonomous),
nor for orbits that have broken the symmetry (after a symmetry-breaking pitchfork, signalled by a
half-period multiplier at -1): ``symmetric=False`` shoots over the whole period.

Phase condition and section. The section :math:`\sigma = 0` (:math:`\dot\sigma > 0`) is a switching
surface: a flow map that *ends* on it is only piecewise smooth in :math:`(z_0, T)` (for the relay,
:math:`\dot x` jumps by :math:`2MB` there), so finite-difference columns would straddle the kink.
The equivalent fixed point is sought on a section through a point in the middle of an arc between
switches, where the flow map is smooth: each Newton step is orthogonal to the flow,
:math:`f(z_k)^\top \Delta z = 0`. The Floquet multipliers do not depend on the section; the
orbit's state on :math:`\sigma = 0` (the up marker: the switch into mode +1) is reported.

Jacobian: central finite differences on the event-located kernel, all :math:`2(d+1)+1` runs in one
batched call (the step is checked against the exact saltation-matrix multipliers of the relay:
studies/orbits/README.md). The monodromy :math:`D` (half-period map :math:`-\partial\varphi_{T/2}/\partial z`
or :math:`\partial\varphi_T/\partial z`) has the trivial eigenvalue 1 along :math:`f`; the multipliers are
the eigenvalues of the map it induces on :math:`\mathbb{R}^d/\mathrm{span}(f)`,
:math:`Q^\top D Q` with :math:`Q` an orthonormal basis of :math:`f^\perp` (exact when :math:`Df = f`, and
no guess of which eigenvalue is the trivial one, which fails near a fold where another one is 1).

The flow map. The loop is evaluated by the simulation kernel (:class:`~chatter_gym.sim.batch.LoopBatch`).
Everything in :mod:`chatter_gym.orbits` sees the loop only through :class:`LoopFlow`: the physics
stays written once, in the kernel. A *point* of the loop is :math:`z = (x, v)` with :math:`x` the
linear state in *reference coordinates* (the balanced canonical coordinates of a reference loop,
fixed for a whole continuation so that :math:`z` moves continuously while a plant coefficient or
:math:`\mu` changes), :math:`v` the super-twisting integrator (present only when :math:`k_2 > 0`),
and the discrete *mode* of the controller (see :mod:`chatter_gym.sim._kernel`).

:meth:`LoopFlow.advance` runs K copies of the loop from K points for K durations in ONE kernel call,
each with ``steps`` RK4 steps of ``duration / steps``: the last step lands exactly on the duration,
and the event-located kernel stays 4th order across switches, so halving the step shows the
convergence of everything computed from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from ..sim.batch import LoopBatch
from ..sim.realization import realize
from ..sim.stepsize import STEPS_PER_PERIOD, chattering_period_estimate, step_size


@dataclass(frozen=True)
class FlowOutput:
    """End points ``z (K, d)``, end modes ``(K,)``, the kernel's metric arrays, the divergence flags
    and the time of each row's last up marker (the switch into mode +1; before the first: < -1e299),
    located by the kernel's event search."""

    z: np.ndarray
    modes: np.ndarray
    metrics: dict
    diverged: np.ndarray
    last_up_marker: np.ndarray


#: Column of LoopBatch.marks that holds the time of the last up marker ([t_mark, t_prev]).
_T_MARK = 0


class LoopFlow:
    """Flow map of one loop and controller (and disturbance) on points ``z = (x, v)``.

    ``reference`` is the loop whose balanced canonical coordinates ``z`` is written in (default:
    ``loop`` itself). Two flows with the same reference share the meaning of ``z``.
    """

    def __init__(self, loop: Loop, controller, disturbance: Disturbance | None = None, *,
                 reference: Loop | None = None):
        self.loop, self.controller = loop, controller
        self.disturbance = disturbance or Disturbance()
        r = realize(loop)
        ref = realize(reference) if reference is not None else r
        if ref.n != r.n:
            raise ValueError(f"reference loop has {ref.n} states, the loop {r.n}")
        self.n = r.n
        self.has_v = isinstance(controller, SuperTwisting) and controller.k2 > 0
        self.d = self.n + int(self.has_v)
        # canonical = T_ref diag scaling of z; LoopBatch.state0 takes canonical coordinates
        self._to_canonical = ref.T
        self._from_canonical = np.linalg.inv(ref.T)
        self._r = r
        # reference-coordinate matrices (for initial guesses only: the dynamics stay in the kernel)
        S = np.linalg.solve(ref.T, r.T)  # z = S x_batch
        self.A = S @ r.A @ np.linalg.inv(S)
        self.Bu, self.C = S @ r.Bu, r.C @ np.linalg.inv(S)
        # z -> the batch's balanced state and back (LoopBatch takes canonical coordinates: r.T x_batch)
        self._z_to_x = np.linalg.solve(r.T, ref.T)
        self._x_to_z = self._from_canonical @ r.T
        # a boundary layer's kernel row depends on the step (thin layers run as the relay): no reuse
        self._layer = getattr(controller, "boundary_layer", 0.0) > 0
        #: rows of the flow's batch: a central-difference Jacobian, a metrics run and a residual (the
        #: end of a level, orbits.levels.close_level); larger calls build a batch of their own
        self.max_rows = 2 * self.d + 5
        self._batch = None

    def sigma(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(z)[..., :self.n] @ self.C

    def advance(self, z, modes, durations, steps, *, measure=False, record_every: int = 0) -> FlowOutput:
        """Advance K copies from ``z (K, d)`` in ``modes (K,)`` by ``durations (K,)`` with ``steps``
        steps each (one number, or one per row), from time 0 (the disturbance's own phase).
        ``measure``: stream the chattering metrics from the start, for every row or (a boolean per
        row) for some (else the accumulators stay idle and ``metrics`` holds only ``"diverged"`` and any
        ``"record"``)."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        K, n = z.shape[0], self.n
        if self._layer or K > self.max_rows:
            return advance_rows([self] * K, z, modes, durations, steps, measure=measure, record_every=record_every)
        durations = _check_rows(z, durations)
        b = self._restart(z, modes, durations / steps)
        dur = np.zeros(self.max_rows)  # rows beyond K take no step
        dur[:K] = durations
        any_measure = bool(np.any(measure))
        m = b.advance(dur, measure_from=_measure_from(measure, K, self.max_rows),
                      first_harmonic=any_measure, record_every=record_every, metrics=any_measure)
        out = np.empty_like(z)
        out[:, :n] = b.X[:K, :n] @ self._x_to_z.T
        if self.has_v:
            out[:, n] = b.X[:K, n]
        metrics = {k: v[:K] for k, v in m.items()}
        return FlowOutput(out, b.modes[:K].copy(), metrics, b.diverged[:K].copy(), b.marks[:K, _T_MARK].copy())

    def _restart(self, z, modes, dt):
        """The flow's own batch (built once: a LoopBatch costs more than most shooting calls), its first
        K rows set to start from ``z`` in ``modes`` at time 0 with steps ``dt``."""
        K, n = z.shape[0], self.n
        if self._batch is None:
            self._batch = LoopBatch([self.loop] * self.max_rows, [self.controller] * self.max_rows,
                                    [self.disturbance] * self.max_rows, dt=1.0)
            self._marks0 = self._batch.marks[0].copy()
        b = self._batch
        b.dt[:K] = dt
        b.X[:K, :n] = z[:, :n] @ self._z_to_x.T
        b.X[:K, n] = z[:, n] if self.has_v else 0.0
        b.modes[:K] = modes
        b.marks[:] = self._marks0
        b.t[:] = 0.0
        b.diverged[:] = False
        return b


class PeriodRecording:
    """One period of an orbit, recorded at every step, run when ``OrbitResult.trajectory`` is first
    read (plots): recording keeps the kernel from merging the two steps around an STA switch (which
    moves the metrics by ~1e-7), so it is a run of its own, and most callers never read it.
    ``flow``: a :class:`LoopFlow`, or ``(loop, controller)`` to build one only then (the closed form
    has none, and building one costs more than its orbit)."""

    def __init__(self, flow, z, mode: int, T: float, steps_per_period: int):
        self.flow, self.z, self.mode, self.T, self.spp = flow, np.array(z), int(mode), float(T), int(steps_per_period)

    def __call__(self) -> dict:
        flow = self.flow if isinstance(self.flow, LoopFlow) else LoopFlow(*self.flow)
        rec = flow.advance(self.z[None], [self.mode], self.T, self.spp, record_every=1).metrics["record"][0]
        rec = rec[np.isfinite(rec[:, 0])]
        return {"t": rec[:, 0], "sigma": rec[:, 1], "u": rec[:, 2], "ubar": rec[:, 3]}


def advance_rows(flows, z, modes, durations, steps: int, *, measure: bool = False,
                 record_every: int = 0) -> FlowOutput:
    """:meth:`LoopFlow.advance` with a flow per row (loops of one family at different parameters, all
    written in the same reference coordinates): still ONE kernel call."""
    z = np.atleast_2d(np.asarray(z, dtype=float))
    K = z.shape[0]
    f0 = flows[0]
    if len(flows) != K or any(f.d != f0.d for f in flows):
        raise ValueError("one flow per row, all of the same dimension")
    durations = _check_rows(z, durations)
    n = f0.n
    state0 = np.stack([f._to_canonical @ z[i, :n] for i, f in enumerate(flows)])
    v0 = z[:, n] if f0.has_v else 0.0
    batch = LoopBatch([f.loop for f in flows], [f.controller for f in flows], [f.disturbance for f in flows],
                      dt=durations / steps, state0=state0, v0=v0)
    modes = np.asarray(modes, dtype=np.int64)
    if np.any(batch.modes != modes):
        # only a relay with hysteresis has a mode that sigma does not determine (LoopBatch takes the
        # mode from sigma's side): the discrete part of the point, set here
        batch.modes[:] = modes
    any_measure = bool(np.any(measure))
    m = batch.advance(durations, measure_from=_measure_from(measure, K, K), first_harmonic=any_measure,
                      record_every=record_every, metrics=any_measure)
    out = np.empty_like(z)
    for i, f in enumerate(flows):
        out[i, :n] = f._from_canonical @ (f._r.T @ batch.X[i, :n])  # balanced -> canonical -> z
    if f0.has_v:
        out[:, n] = batch.X[:, n]
    return FlowOutput(out, batch.modes.copy(), m, batch.diverged.copy(), batch.marks[:, _T_MARK].copy())


def _measure_from(measure, K: int, rows: int):
    """LoopBatch's ``measure_from`` for ``rows`` rows: 0 (from the start) where ``measure``, never elsewhere
    (the rows beyond K take no step)."""
    if np.ndim(measure) == 0:
        return 0.0 if measure else np.inf
    out = np.full(rows, np.inf)
    out[:K][np.asarray(measure, dtype=bool)] = 0.0
    return out


def _check_rows(z: np.ndarray, durations) -> np.ndarray:
    durations = np.asarray(durations, dtype=float)
    if durations.shape != (z.shape[0],):
        durations = np.broadcast_to(durations, (z.shape[0],))
    # one reduction each (this runs at every shooting call): min > 0 is False for NaN too
    if not (durations.min() > 0 and np.isfinite(z.sum())):
        if not (np.all(durations > 0) and np.all(np.isfinite(z))):
            raise ValueError("durations must be > 0 and z finite")
    return durations


#: Relative step of the central differences: the step study (studies/orbits/README.md) gives the
#: multipliers of the relay to ~1e-9 for steps 1e-6 .. 1e-4 (truncation ~h^2 above, round-off ~1e-16/h below).
DEFAULT_FD_STEP = 1e-5
#: Newton stops when its relative step is below ``tol``, or below this and no longer shrinking: the
#: flow map of the event-located kernel is smooth only to ~1e-12 (event times located to 1e-13).
NOISE_FLOOR = 1e-9
#: Newton fails after this many converged steps in a row at a point whose end mode is wrong.
WRONG_MODE_FAILS = 2
#: A guess's run whose measured period holds fewer steps than this, two windows in a row, switches at
#: the step's own scale (a sliding mode, or the step's chattering): no orbit the run can hand Newton.
MIN_GUESS_STEPS_PER_PERIOD = 2.0


class NewtonFailed(RuntimeError):
    """Shooting did not converge (the message says why)."""


def scales(flow: LoopFlow, z: np.ndarray, T: float) -> np.ndarray:
    """Size of each unknown, for the FD steps and the convergence test: the linear state's sup norm
    (balanced coordinates are of comparable size), v's triangle-wave amplitude k2 T/4, and T."""
    xs = max(float(np.max(np.abs(z[:flow.n]))), 1e-300)
    s = np.full(flow.d + 1, xs)
    if flow.has_v:
        s[flow.n] = max(abs(z[flow.n]), flow.controller.k2 * T / 4.0, 1e-300)
    s[-1] = T
    return s


def shoot(flow: LoopFlow, z, T, mode: int, steps: int, symmetric: bool, eps: float = DEFAULT_FD_STEP,
          extra=None):
    r"""Residual :math:`G(z, T)` and its Jacobian :math:`(d \times (d+1))` by central differences, in one
    kernel call of :math:`2(d+1)+1` loops. Returns ``(G, J, end_mode_ok)``.

    ``extra = (durations, steps)``: more runs from ``(z, mode)`` in the same call; their end points
    are returned as a fourth item."""
    d = flow.d
    P, h = fd_points(flow, z, T, eps)
    dur = P[:, -1] / 2 if symmetric else P[:, -1]
    n_steps = np.full(P.shape[0], steps)
    if extra is not None:
        P = np.vstack([P, np.tile(P[0], (len(extra[0]), 1))])
        dur, n_steps = np.append(dur, extra[0]), np.append(n_steps, np.broadcast_to(extra[1], len(extra[0])))
    out = flow.advance(P[:, :d], np.full(P.shape[0], mode), dur, n_steps)
    if out.diverged.any():
        raise NewtonFailed("the loop diverged during shooting")
    G = out.z + P[:, :d] if symmetric else out.z - P[:, :d]
    J = fd_jacobian(G, h)
    ok = bool(out.modes[0] == (-mode if symmetric else mode))
    if extra is not None:
        return G[0], J, ok, out.z[2 * (d + 1) + 1:]
    return G[0], J, ok


def fd_points(flow: LoopFlow, z, T, eps: float = DEFAULT_FD_STEP):
    r"""The :math:`2(d+1)+1` points :math:`(z, T)` of a central-difference Jacobian, ``(z, T)`` itself
    first, then :math:`\pm h_j` in each unknown in turn, and the steps :math:`h`."""
    d = flow.d
    h = eps * scales(flow, z, T)
    P = np.tile(np.append(z, T), (2 * (d + 1) + 1, 1))
    j = np.arange(d + 1)
    P[1 + 2 * j, j] += h
    P[2 + 2 * j, j] -= h
    return P, h


def fd_jacobian(G: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The Jacobian :math:`(d \times (d+1))` from the residuals ``G`` at the :func:`fd_points` (rows
    beyond them are ignored)."""
    k = len(h)
    return ((G[1:2 * k:2] - G[2:2 * k + 1:2]) / (2 * h[:, None])).T


def newton_orbit(flow: LoopFlow, z, T, mode: int, steps: int, symmetric: bool, *, tol: float = 1e-13,
                 maxiter: int = 30, eps: float = DEFAULT_FD_STEP, jacobian=None, start=None):
    """Quasi-Newton on :math:`G = 0` with the step orthogonal to the flow. Returns ``(z, T, J, iterations)``.

    The Jacobian is evaluated by :func:`shoot` once - at the start, unless ``jacobian`` is given (e.g.
    from the same orbit at another step size) - and then updated by Broyden's rank-one secant formula,
    one loop per iteration instead of :math:`2(d+1)+1`: Newton needs an exact residual, not an exact
    Jacobian. Where an iteration does not halve the residual, the Jacobian is evaluated afresh. The
    returned ``J`` is that approximation; the multipliers need :func:`shoot` at the solution.
    ``start``: ``(G, end_mode_ok)`` at ``(z, T)`` if already known (with ``jacobian``)."""
    z = np.array(z, dtype=float)
    T = float(T)
    if jacobian is None:
        G, J, ok = shoot(flow, z, T, mode, steps, symmetric, eps)
    else:
        J = np.array(jacobian, dtype=float)
        G, ok = residual(flow, z, T, mode, steps, symmetric) if start is None else start
    sc = scales(flow, z, T)
    last, size, wrong_mode = math.inf, math.inf, 0
    for it in range(1, maxiter + 1):
        step = newton_step(flow, J, G, z, T, sc)
        z_new, T_new = z + step[:-1], T + step[-1]
        if not np.all(np.isfinite(z_new)):
            raise NewtonFailed("Newton diverged")
        size = float(np.max(np.abs(step) / sc))
        # converged, or at the noise floor of the kernel's flow map (the steps stop shrinking)
        if size <= tol or (size <= NOISE_FLOOR and size > 0.5 * last):
            if ok:
                return z_new, T_new, J, it
            # converged on a point whose end mode is wrong (no switch where the orbit has one: from a
            # guess far off, e.g. HB's near a fold): further steps stay there, so fail now, not after
            # maxiter residuals; twice in a row, so that a point on a mode's edge is not failed
            wrong_mode += 1
            if wrong_mode == WRONG_MODE_FAILS:
                raise NewtonFailed(f"Newton converged (relative step {size:.2e}) on a point whose end mode is not the "
                                   "orbit's: not a periodic orbit of this loop; try another guess")
        else:
            wrong_mode = 0
        G_new, ok = residual(flow, z_new, T_new, mode, steps, symmetric)
        if np.linalg.norm(G_new / sc[:-1]) > 0.5 * np.linalg.norm(G / sc[:-1]):
            G_new, J, ok = shoot(flow, z_new, T_new, mode, steps, symmetric, eps)
        else:  # Broyden's update, in the scaled unknowns
            u = step / sc
            J = J + np.outer(G_new - G - J @ step, u / sc) / (u @ u)
        z, T, G, last = z_new, T_new, G_new, size
    raise NewtonFailed(f"no convergence in {maxiter} Newton iterations (last relative step {size:.2e}); "
                       "if it stalls well above 1e-9 the kernel's flow map is not smooth for this loop")


def newton_step(flow: LoopFlow, J, G, z, T, sc) -> np.ndarray:
    """The step in (z, T) that solves the linearised G = 0 orthogonally to the flow, damped so that T
    never shrinks below a fifth (a first guess from HB or a short run can be far off)."""
    f = J[:, -1] / np.linalg.norm(J[:, -1])  # dG/dT = (1/2) f at the end point ~ f(z)
    aug = np.vstack([J, np.append(f, 0.0)])
    try:
        delta = np.linalg.solve(aug * sc, -np.append(G, 0.0)) * sc
    except np.linalg.LinAlgError:
        raise NewtonFailed("singular shooting Jacobian") from None
    lam = 1.0
    while T + lam * delta[-1] <= 0.2 * T:
        lam *= 0.5
    return lam * delta


def residual(flow: LoopFlow, z, T, mode: int, steps: int, symmetric: bool):
    """:math:`G(z, T)` alone (one loop) and whether the end mode is the expected one."""
    out = flow.advance(np.asarray(z)[None], [mode], T / 2 if symmetric else T, steps)
    if out.diverged.any():
        raise NewtonFailed("the loop diverged during shooting")
    G = out.z[0] + z if symmetric else out.z[0] - z
    return G, bool(out.modes[0] == (-mode if symmetric else mode))


def state_guess(guess, d: int):
    """``(z, T, mode)`` of a guess that is an :class:`~chatter_gym.orbits._results.OrbitResult` or a
    triple ``(z, T, mode)`` with z of length d (a ``ValueError`` for anything else)."""
    from ._results import OrbitResult

    if isinstance(guess, OrbitResult):
        return np.array(guess.state), guess.period, guess.mode
    try:
        z, T, mode = guess
        z = np.asarray(z, dtype=float).reshape(d)
        return z, float(T), int(mode)
    except (TypeError, ValueError):
        raise ValueError("guess must be None, a PeriodicSolution, an OrbitResult or (z, T, mode) with "
                         f"z of length {d}") from None


def guess_from_hb(flow: LoopFlow, amplitude: float, frequency: float):
    r"""Quasi-linear first guess from a harmonic-balance solution :math:`\sigma \approx a\sin\omega t`:
    :math:`x(t) = \mathrm{Re}(\hat x e^{j\omega t})`, :math:`\hat x = (j\omega I - A)^{-1}B\,\hat u` with
    :math:`C\hat x = -ja`, taken at :math:`t = T/4` (the maximum of :math:`\sigma`, mid-arc), where the
    super-twisting integrator's triangle wave passes through 0."""
    w = float(frequency)
    r = np.linalg.solve(1j * w * np.eye(flow.n) - flow.A, flow.Bu)
    xh = r * (-1j * amplitude / complex(flow.C @ r))
    z = np.zeros(flow.d)
    z[:flow.n] = np.real(1j * xh)
    c = flow.controller
    mode = 0 if (isinstance(c, FirstOrderSMC) and c.boundary_layer >= amplitude) else 1
    return z, 2 * math.pi / w, mode


def _at_the_step(window: dict, dt: float) -> bool:
    """Whether a window oscillates with fewer than MIN_GUESS_STEPS_PER_PERIOD steps per measured period."""
    f = float(window["frequency"][0])
    return bool(window["oscillating"][0]) and f > 0 and 2 * math.pi / f < MIN_GUESS_STEPS_PER_PERIOD * dt


def guess_from_simulation(loop: Loop, controller, flow: LoopFlow, *, x0: float = 1.0, periods: int = 20,
                          max_windows: int = 200, rtol: float = 1e-4, steps_per_period: int = STEPS_PER_PERIOD):
    """First guess from a run of the loop from ``x0`` until two windows agree to ``rtol``: the period
    and the state a quarter period after an upward zero crossing of sigma (mid-arc). The run's step
    is :func:`~chatter_gym.sim.stepsize.step_size` at ``steps_per_period``."""
    est = chattering_period_estimate(loop)  # one harmonic balance for both the window and the step
    W = periods * est  # window_length(loop, None, periods)
    b = LoopBatch(loop, controller, x0=x0, dt=step_size(loop, steps_per_period=steps_per_period, period_estimate=est))
    b.advance(W, measure_from=np.inf, metrics=False)
    prev = b.advance(W)
    for _ in range(max_windows):
        cur = b.advance(W)
        if cur["diverged"][0]:
            raise NewtonFailed("the simulation from x0 diverged: no stable orbit to start from")
        if _at_the_step(cur, b.dt[0]) and _at_the_step(prev, b.dt[0]):  # settled or not: nothing to hand Newton
            spp = 2 * math.pi / float(cur["frequency"][0]) / float(b.dt[0])
            raise NewtonFailed(f"the simulation from x0 switches at the step's own scale ({spp:.2g} steps per measured "
                               "period, two windows in a row): a sliding mode or the step's own chattering, no orbit "
                               "to start from; give a guess, e.g. an HB solution")
        if cur["oscillating"][0] and prev["oscillating"][0] and \
                abs(cur["frequency"][0] / prev["frequency"][0] - 1) < rtol and \
                abs(cur["amplitude"][0] / prev["amplitude"][0] - 1) < rtol:
            break
        if not cur["oscillating"][0] and abs(cur["amplitude"][0] - prev["amplitude"][0]) <= 1e-9 * prev["amplitude"][0]:
            raise NewtonFailed("the simulation from x0 does not oscillate: no stable orbit to start from")
        prev = cur
    else:
        raise NewtonFailed(f"the simulation from x0 did not settle in {max_windows} windows (a sliding mode, "
                           "chaos or a very slow transient): give a guess, e.g. an HB solution")
    # the recorded window follows the settled period: at least three of them, so that it holds the two
    # up markers its frequency needs where ``periods`` estimates do not (an estimate well short of the
    # orbit's period leaves one marker, frequency 0); where they do, it is the window W as before
    cur = b.advance(max(W, 3 * 2 * math.pi / float(cur["frequency"][0])), record_every=1)
    T = 2 * math.pi / float(cur["frequency"][0])
    rec = cur["record"][0]
    rec = rec[np.isfinite(rec[:, 0])]
    t, s = rec[:, 0], rec[:, 1]
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    k = up[-1]
    t_up = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    target = t_up + T / 4
    while target <= b.t[0]:
        target += T
    b.advance(target - b.t[0], measure_from=np.inf, metrics=False)
    xc = b.realizations[0].T @ b.X[0, :b.n]
    z = np.zeros(flow.d)
    z[:flow.n] = flow._from_canonical @ xc
    if flow.has_v:
        z[flow.n] = b.X[0, b.n]
    return z, T, int(b.modes[0])


def default_symmetric(flow: LoopFlow) -> bool:
    """The half-period symmetry holds for every controller here, but only without a disturbance."""
    return flow.disturbance.alpha == 0
