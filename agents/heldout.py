r"""The two held-out sets of the learned-schedules study, declared before any result is scored.

* ``"grid"``: the 25-cell grid of :func:`agents.compare.heldout_conditions` (alpha = 1);
* ``"random"``: :data:`RANDOM_SIZE` conditions drawn log-uniformly over the study's training ranges
  of :math:`\mu`, :math:`\Omega` *and* :math:`\alpha` (:data:`TRAINING_RANGES`, those of
  ``ChatteringResidual-v0``'s study preset and ``ChatteringMeasuredResidual-v0``), from the seed
  :data:`RANDOM_SEED`, written here before the set was scored. Regenerating the set from the seed
  gives :data:`RANDOM_CONDITIONS` (the committed list, checked by a test), so neither the seed nor
  the draws can be changed after a result without the test failing.

The draws are in :math:`\ln` space with :class:`numpy.random.Generator` (PCG64), one call
``uniform(size=(n, 3))`` (columns mu, Omega, alpha), rounded to 6 significant digits so that the
conditions read the same in JSON and in an observation.

>>> conds = random_conditions()
>>> len(conds), conds[0]["set"]
(25, 'random')
>>> all(TRAINING_RANGES["mu"][0] <= c["mu"] <= TRAINING_RANGES["mu"][1] for c in conds)
True
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RANDOM_SEED", "RANDOM_SIZE", "TRAINING_RANGES", "RANDOM_CONDITIONS", "random_conditions",
           "heldout_sets", "HELDOUT_SETS"]

#: The seed of the random held-out set (declared 2026-12-24, before the set was scored).
RANDOM_SEED = 290_029
RANDOM_SIZE = 25
#: The study's training ranges (both settings of record; alpha is the env's default range).
TRAINING_RANGES = {"mu": (4e-4, 0.25), "Omega": (0.4, 400.0), "alpha": (0.5, 2.0)}
#: Names of the held-out sets, in the order reports give them.
HELDOUT_SETS = ("grid", "random")


def _round(x: float) -> float:
    return float(f"{x:.6g}")


def random_conditions(seed: int = RANDOM_SEED, n: int = RANDOM_SIZE, ranges=None) -> list[dict]:
    """``n`` conditions log-uniform over ``ranges`` (default :data:`TRAINING_RANGES`) from ``seed``.

    Each is ``{"set": "random", "mu", "alpha", "Omega"}``; ``set`` is the held-out set's name.

    >>> random_conditions(seed=1, n=2) == random_conditions(seed=1, n=2)
    True
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    r = dict(TRAINING_RANGES if ranges is None else ranges)
    for k in ("mu", "Omega", "alpha"):
        lo, hi = map(float, r[k])
        if not 0 < lo <= hi:
            raise ValueError(f"ranges[{k!r}] must be (lo, hi) with 0 < lo <= hi, got {r[k]!r}")
    u = np.random.default_rng(int(seed)).uniform(size=(n, 3))
    out = []
    for row in u:
        c = {k: _round(math.exp(math.log(r[k][0]) + ui * (math.log(r[k][1]) - math.log(r[k][0]))))
             for k, ui in zip(("mu", "Omega", "alpha"), row)}
        out.append({"set": "random", "mu": c["mu"], "alpha": c["alpha"], "Omega": c["Omega"]})
    return out


#: The random held-out set as committed (regenerated from :data:`RANDOM_SEED` by the test).
RANDOM_CONDITIONS = (
    {"set": "random", "mu": 0.00633685, "alpha": 0.873518, "Omega": 4.80261},
    {"set": "random", "mu": 0.000472217, "alpha": 0.878868, "Omega": 321.689},
    {"set": "random", "mu": 0.000607573, "alpha": 0.701041, "Omega": 125.451},
    {"set": "random", "mu": 0.0260734, "alpha": 1.40277, "Omega": 65.2533},
    {"set": "random", "mu": 0.0018196, "alpha": 1.96829, "Omega": 0.881865},
    {"set": "random", "mu": 0.000716324, "alpha": 1.17044, "Omega": 137.986},
    {"set": "random", "mu": 0.000900994, "alpha": 1.44323, "Omega": 2.65278},
    {"set": "random", "mu": 0.00614903, "alpha": 0.803941, "Omega": 13.3269},
    {"set": "random", "mu": 0.00500859, "alpha": 1.25139, "Omega": 236.354},
    {"set": "random", "mu": 0.174557, "alpha": 0.801865, "Omega": 0.517866},
    {"set": "random", "mu": 0.000547623, "alpha": 0.683716, "Omega": 4.47635},
    {"set": "random", "mu": 0.059708, "alpha": 0.6875, "Omega": 80.9018},
    {"set": "random", "mu": 0.110161, "alpha": 1.12334, "Omega": 94.039},
    {"set": "random", "mu": 0.118912, "alpha": 1.43362, "Omega": 12.3027},
    {"set": "random", "mu": 0.00531783, "alpha": 1.17842, "Omega": 5.97531},
    {"set": "random", "mu": 0.0108075, "alpha": 1.56941, "Omega": 2.62956},
    {"set": "random", "mu": 0.000683888, "alpha": 0.805934, "Omega": 0.950805},
    {"set": "random", "mu": 0.00342141, "alpha": 1.4607, "Omega": 13.2826},
    {"set": "random", "mu": 0.00819901, "alpha": 0.77024, "Omega": 40.7547},
    {"set": "random", "mu": 0.00742168, "alpha": 0.780054, "Omega": 58.5057},
    {"set": "random", "mu": 0.019241, "alpha": 0.660414, "Omega": 42.5186},
    {"set": "random", "mu": 0.00148885, "alpha": 1.03769, "Omega": 0.437564},
    {"set": "random", "mu": 0.000645433, "alpha": 0.555848, "Omega": 0.6921},
    {"set": "random", "mu": 0.0600324, "alpha": 0.957372, "Omega": 39.2466},
    {"set": "random", "mu": 0.000427102, "alpha": 1.4016, "Omega": 5.04724},
)


def heldout_sets(mu_range=TRAINING_RANGES["mu"], Omega_range=TRAINING_RANGES["Omega"]) -> dict[str, list[dict]]:
    """``{"grid": ..., "random": ...}``: the grid (``set`` "between"/"beyond" of the ranges) and the
    random set (``set`` "random"), each a list of conditions for :func:`agents.compare.compare`.

    >>> {k: len(v) for k, v in heldout_sets().items()}
    {'grid': 25, 'random': 25}
    """
    from .compare import heldout_conditions

    return {"grid": heldout_conditions(mu_range, Omega_range), "random": [dict(c) for c in RANDOM_CONDITIONS]}
