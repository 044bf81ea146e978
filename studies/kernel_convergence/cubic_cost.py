"""What the Hermite cubic's extremum and root cost in the careful step, per call (issue 27, item 3).

The kernel finds sup|sigma| inside a step where sigma's rate changes sign (two extrema a chattering
period, ``events._track_extrema``), a possible double crossing (``events._dip_below``), and the first
guess of every switch's time (``events._cubic_root``). Timed side by side in one run, best of
``REPEATS`` loops of ``CALLS`` calls over random cubics of a step (numba, one thread):

* the extremum in closed form (``_cubic_extremum``) against the bisection it replaced
  (``_bisected_extremum``, kept as its fallback);
* the root by the kernel's rule (stop at p = 0 or an update within ``CUBIC_ROOT_XTOL``) against the
  rule before 161f879 (an iterate at p = 0 taken as a bracket's end, a tolerance of 1e-16, below an
  ulp of x near 1: ``_root_before``, a copy kept here), with the mean number of iterations of each.

Run from the repository root: ``python -m studies.kernel_convergence.cubic_cost``.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from chatter_gym.sim._kernel.events import _bisected_extremum, _cubic_extremum, _cubic_root, _hermite
from chatter_gym.sim._kernel.layout import _MAX_CUBIC_NEWTON, CUBIC_ROOT_XTOL

CALLS, REPEATS, SEED = 200_000, 7, 0


@njit(cache=True)
def _root_before(c0, c1, c2, c3, lo, hi):
    """``_cubic_root`` as it was before 161f879, returning (root, iterations)."""
    x = 0.5 * (lo + hi)
    it = 0
    while it < _MAX_CUBIC_NEWTON:
        it += 1
        p = c0 + x * (c1 + x * (c2 + x * c3))
        if p > 0.0:
            lo = x
        else:
            hi = x
        dp = c1 + x * (2.0 * c2 + 3.0 * c3 * x)
        xn = x - p / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) < 1e-16 or hi - lo < 1e-16:
            x = xn
            break
        x = xn
    return x, it


@njit(cache=True)
def _root_iterations(c0, c1, c2, c3, lo, hi):
    """The kernel's rule (``_cubic_root``'s loop, the same steps) counting its iterations: (root,
    iterations); :func:`main` checks that the root is ``_cubic_root``'s, bit for bit."""
    x = 0.5 * (lo + hi)
    for it in range(1, _MAX_CUBIC_NEWTON + 1):
        p = c0 + x * (c1 + x * (c2 + x * c3))
        if p == 0.0:
            return x, it
        if p > 0.0:
            lo = x
        else:
            hi = x
        dp = c1 + x * (2.0 * c2 + 3.0 * c3 * x)
        xn = x - p / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not (lo <= xn <= hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= CUBIC_ROOT_XTOL or hi - lo <= CUBIC_ROOT_XTOL:
            return xn, it
        x = xn
    return x, _MAX_CUBIC_NEWTON


def _cubics(rng, n, event):
    """n Hermite cubics of a unit step: an event's trial (g from > 0 to < 0) or an extremum inside
    (the rate changes sign)."""
    out = np.empty((n, 4))
    for i in range(n):
        if event:
            ga, gb = rng.uniform(0.05, 2.0), -rng.uniform(0.05, 2.0)
            da, db = -rng.uniform(0.5, 3.0), -rng.uniform(0.5, 3.0)
        else:
            ga, gb = rng.normal(size=2)
            da = rng.uniform(0.05, 3.0)
            db = -rng.uniform(0.05, 3.0)
        out[i] = _hermite(ga, da, gb, db, 1.0)
    return out


@njit(cache=True)
def _loop(C, kind):
    acc = 0.0
    for i in range(C.shape[0]):
        c0, c1, c2, c3 = C[i, 0], C[i, 1], C[i, 2], C[i, 3]
        if kind == 0:
            acc += _cubic_extremum(c0, c1, c2, c3)
        elif kind == 1:
            acc += _bisected_extremum(c1, c2, c3)
        elif kind == 2:
            acc += _cubic_root(c0, c1, c2, c3, 0.0, 1.0)
        else:
            acc += _root_before(c0, c1, c2, c3, 0.0, 1.0)[0]
    return acc


def main() -> None:
    rng = np.random.default_rng(SEED)
    ext, ev = _cubics(rng, CALLS, False), _cubics(rng, CALLS, True)
    best = {k: np.inf for k in range(4)}
    for _ in range(REPEATS):  # interleaved, so that both sides see the machine's same spells
        for k in range(4):
            C = ext if k < 2 else ev
            t0 = time.perf_counter()
            _loop(C, k)
            best[k] = min(best[k], time.perf_counter() - t0)
    ns = {k: 1e9 * best[k] / CALLS for k in best}
    counted = [_root_iterations(*c, 0.0, 1.0) for c in ev[:20000]]
    if any(x != _cubic_root(*c, 0.0, 1.0) for (x, _), c in zip(counted, ev)):
        raise AssertionError("the counting copy is no longer the kernel's _cubic_root: update it")
    n_new = np.mean([it for _, it in counted])
    n_old = np.mean([_root_before(*c, 0.0, 1.0)[1] for c in ev[:20000]])
    moved = max(abs(_cubic_root(*c, 0.0, 1.0) - _root_before(*c, 0.0, 1.0)[0]) for c in ev[:20000])
    print(f"extremum, closed form          {ns[0]:6.1f} ns per call")
    print(f"extremum, bisection (before)   {ns[1]:6.1f} ns per call   ratio {ns[0] / ns[1]:.3f}")
    print(f"event root, the kernel's rule  {ns[2]:6.1f} ns per call   {n_new:.2f} iterations")
    print(f"event root, the rule before    {ns[3]:6.1f} ns per call   {n_old:.2f} iterations   ratio "
          f"{ns[2] / ns[3]:.3f}")
    print(f"largest difference of the two roots: {moved:.1e}")


if __name__ == "__main__":
    main()
