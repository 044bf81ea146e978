r"""When a run has diverged: the state bounds of a :class:`~chatter_gym.sim.batch.LoopBatch` scaled
to each loop's own scales, so that a large but finite orbit is not called diverged and a loop that
grows without bound is (:func:`scale_divergence_bounds`, called by :func:`~chatter_gym.sim.simulate`
before a run)."""

from __future__ import annotations

import math

import numpy as np

from .stepsize import _efforts, fastest_time_scale

__all__ = ["scale_divergence_bounds"]


def scale_divergence_bounds(batch, ctrls, slow) -> None:
    """Divergence relative to the loop's own scales: a state component may reach the bound times
    the larger of the largest canonical component of the initial state (``1e12`` for sigma0 = 1 on
    1/s; ``1e61`` for a lag of time constant 1e49 s, whose canonical state is 1e49 sigma) and the
    component's response to the constant part of the control and the disturbance on the loop's time
    scales (:func:`_response_scales`: the orbit of the STA at mu = 1e4 is 6e8 times sigma0 = 1, and a
    canonical component of it reached 1e12: diverged; the integral part is left out, as k2 times the
    slowest time scale, 1e49, would hide the lag's unresolved first steps, :mod:`.budget`), and
    ``v`` the bound times the control's own scale, its constant part plus ``k2`` over the slowest
    time scale (in one step of that lag's dt = 3e47 s, ``v`` moves by 3e47: both ended the run at t = 0)."""
    for i, r in enumerate(batch.realizations):
        k = r.n
        P, rate = _efforts(ctrls[i], float(batch.sigma[i]) or 1.0, batch.disturbances[i])
        u_scale = P + rate * slow[i]
        scale = np.maximum(float(np.max(np.abs(r.T @ batch.X[i, :k]), initial=0.0)),
                           _response_scales(r, P + batch.disturbances[i].alpha, slow[i],
                                            fastest_time_scale(batch.loops[i])))
        batch.state_bounds[i, :k] *= np.where(scale > 1.0, scale, 1.0)
        if u_scale > 1.0 and math.isfinite(u_scale):
            batch.state_bounds[i, k] *= u_scale


def _response_scales(r, u_scale: float, slow: float, fast: float) -> np.ndarray:
    """The largest response of each canonical state component to an input of size ``u_scale`` at
    frequencies from 1/``slow`` to 1/``fast`` (30 log-spaced points; 0 where not finite)."""
    out = np.zeros(r.n)
    if not (u_scale > 0 and math.isfinite(u_scale) and 0 < fast <= slow and math.isfinite(slow)):
        return out
    eye = np.eye(r.n)
    with np.errstate(all="ignore"):
        for w in np.logspace(-math.log10(slow), -math.log10(fast), 30):
            try:
                g = np.abs(r.T @ np.linalg.solve(1j * w * eye - r.A, r.Bu)) * u_scale
            except np.linalg.LinAlgError:
                continue
            out = np.maximum(out, np.where(np.isfinite(g), g, 0.0))
    return out
