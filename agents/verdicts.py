r"""Per-cell verdicts as statistics: the learned schedule against a reference over K paired episodes.

A *cell* is one (policy pair, condition). Under the ``"paired"`` scoring protocol (:data:`SCORING`)
every policy is scored on the same :data:`PAIRED_EPISODES` episode seeds (common random numbers:
the same initial state, phase and warm-up for every policy), so the per-episode difference
``d_e = learned_e - reference_e`` removes the noise both share. A cell's verdict rests on the mean
of ``d`` and its percentile bootstrap interval (episodes resampled with replacement, seeded):

* **at least as good**: mean difference >= -tol (the tolerance, :data:`agents.rules.TOLERANCE`);
* **better**: the interval's lower end > 0;
* **worse**: the interval's upper end < -tol.

"Better" implies "at least as good"; "worse" excludes it. A cell in neither "better" nor "worse"
is not resolved by K episodes either way. Against *both rules at once* a cell is at least as good
(better) when it is so against each rule, and worse when it is worse against either
(:func:`both`).

The ``"legacy"`` protocol is the one-episode scoring the study was first published with (episode
seed 0, the oracle searched on that same episode): with K = 1 the interval is the point, so
"at least as good" is the published ``learned >= reference - tol`` exactly.

Portability (:func:`undecided`): a cell whose class changes when the scoring is repeated with the
action map's coefficients or the kernel's inputs moved by one ulp is *undecided*: it counts in no
class, and the report gives how many cells are undecided.

>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> ref = rng.normal(0.0, 1.0, size=(3, 16))          # 3 cells x 16 episodes, shared noise
>>> learned = ref + np.array([[0.05], [0.0], [-0.05]]) + rng.normal(0, 0.005, size=(3, 16))
>>> v = cell_verdicts(learned, ref, tol=0.01)
>>> v["better"].tolist(), v["at_least"].tolist(), v["worse"].tolist()
([True, False, False], [True, True, False], [False, False, True])
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from chatter_gym.validation import check_int

__all__ = ["SCORING", "PAIRED_EPISODES", "SCORING_SEED", "SEARCH_SEED", "CLASSES", "check_scoring",
           "scoring_settings", "check_resampling", "paired_bootstrap_ci", "cell_verdicts", "both", "undecided", "class_fractions",
           "episodes_needed"]

#: The scoring protocols: ``"paired"`` (K episodes per cell, CRN, references searched on other
#: seeds) and ``"legacy"`` (one episode at seed 0, the oracle searched on it: the published reports').
SCORING = ("paired", "legacy")
#: K of the paired protocol, chosen from the measured spread of the paired differences
#: (studies/learned_schedules/README.md, "The paired protocol"; ``protocol spread``): over setting
#: A's 3 seeds x 50 held-out cells at 32 episodes, the median sd of ``learned - reference`` per
#: episode, over the cells where the two differ, is 0.026 (mu* rule), 0.021 (``hb_reward_rule``)
#: and 0.019 (``oracle_table``), so K = 27, 18 and 15 put the 95 % interval's half-width within the
#: tolerance at the median cell (:func:`episodes_needed`); 32 is the next power of two above the
#: largest, and 16 would leave the median cell against either rule unresolved at one tolerance.
PAIRED_EPISODES = 32
#: First episode seed of the scoring (episodes ``SCORING_SEED + e``, e < K) ...
SCORING_SEED = 0
#: ... and of the oracle's search, far from the scoring's seeds so that the oracle is not fitted to
#: the episodes it is scored on (``oracle_table`` is searched on its own seed,
#: :data:`baselines.table.TABLE_SEED`, also disjoint).
SEARCH_SEED = 100_000
#: Verdict classes of :func:`cell_verdicts` (and of every fraction a report gives).
CLASSES = ("at_least", "better", "worse")


def check_scoring(scoring: str) -> str:
    """``scoring`` if it names a protocol of :data:`SCORING`, else a ``ValueError``."""
    if scoring not in SCORING:
        raise ValueError(f"scoring must be one of {SCORING}, got {scoring!r}")
    return scoring


def scoring_settings(scoring: str, n_episodes: int | None = None, seed: int | None = None) -> dict:
    """The evaluation's ``n_episodes``, ``seed``, ``search_seed`` and ``search_episodes`` under ``scoring``.

    Under ``"paired"`` the scoring's episodes ``seed + e`` (e < K) must meet neither the oracle's
    search episodes (:data:`SEARCH_SEED` + e) nor ``oracle_table``'s (:data:`baselines.table.TABLE_SEED`
    + e), else a ``ValueError``: no reference is scored on the episodes it was fitted to.

    >>> scoring_settings("legacy")
    {'n_episodes': 1, 'seed': 0, 'search_seed': 0, 'search_episodes': 1}
    >>> scoring_settings("paired")["search_seed"] != scoring_settings("paired")["seed"]
    True
    """
    if check_scoring(scoring) == "legacy":
        k = 1 if n_episodes is None else check_int("n_episodes", n_episodes, 1)
        s = 0 if seed is None else check_int("seed", seed, 0)
        return {"n_episodes": k, "seed": s, "search_seed": s, "search_episodes": k}
    k = PAIRED_EPISODES if n_episodes is None else check_int("n_episodes", n_episodes, 1)
    if k < 2:
        raise ValueError(f"n_episodes must be >= 2 under the paired scoring (a bootstrap needs spread), got {k}")
    s = SCORING_SEED if seed is None else check_int("seed", seed, 0)
    from baselines.table import TABLE_EPISODES as tn
    from baselines.table import TABLE_SEED as t0

    if s < SEARCH_SEED + k and SEARCH_SEED < s + k or s < t0 + tn and t0 < s + k:
        raise ValueError(f"seed: the paired scoring's episodes {s}..{s + k - 1} must not meet the oracle's search "
                         f"episodes {SEARCH_SEED}..{SEARCH_SEED + k - 1} nor oracle_table's {t0}..{t0 + tn - 1}; "
                         f"give a seed in 0..{t0 - k}")
    return {"n_episodes": k, "seed": s, "search_seed": SEARCH_SEED, "search_episodes": k}


def _paired(learned, reference) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(learned, float), np.asarray(reference, float)
    if a.ndim == 1:
        a, b = a[:, None], b[:, None] if b.ndim == 1 else b
    if a.ndim != 2 or a.shape != b.shape or a.shape[1] < 1:
        raise ValueError(f"learned and reference must be (cells, episodes) arrays of one shape, got "
                         f"{np.shape(learned)} and {np.shape(reference)}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("learned and reference must be finite (a diverged episode scores the penalty)")
    return a, b


def check_resampling(reps, confidence) -> None:
    """The bootstrap's arguments (this module's and :func:`agents.aggregate.stratified_bootstrap_ci`'s):
    ``reps`` an integer >= 1, ``confidence`` in (0, 1); else a ValueError naming the argument.

    >>> check_resampling(2000, 0.95)
    >>> check_resampling(2000, 1.0)
    Traceback (most recent call last):
    ...
    ValueError: confidence must be in (0, 1), got 1.0
    """
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ValueError(f"reps must be an integer >= 1, got {reps!r}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")


def paired_bootstrap_ci(diff, *, reps: int = 2000, confidence: float = 0.95,
                        seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(mean, low, high)`` per cell of the paired differences ``diff`` (cells, episodes).

    The percentile interval of the mean over ``reps`` bootstrap resamples of the episodes (with
    replacement, the same episode indices for every cell, seeded). One episode gives the point as
    its interval.

    >>> m, lo, hi = paired_bootstrap_ci([[1.0, 1.0, 1.0]])
    >>> float(m[0]), float(lo[0]), float(hi[0])
    (1.0, 1.0, 1.0)
    """
    d = np.asarray(diff, float)
    if d.ndim != 2 or d.shape[1] < 1:
        raise ValueError(f"diff must be a (cells, episodes) array, got shape {d.shape}")
    check_resampling(reps, confidence)
    mean = d.mean(axis=1)
    k = d.shape[1]
    if k == 1:
        return mean, mean.copy(), mean.copy()
    idx = np.random.default_rng(seed).integers(0, k, size=(reps, k))
    boot = d[:, idx].mean(axis=2)  # (cells, reps)
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(boot, [tail, 100 - tail], axis=1)
    return mean, low, high


def cell_verdicts(learned, reference, *, tol: float | None = None, reps: int = 2000, confidence: float = 0.95,
                  seed: int = 0) -> dict[str, np.ndarray]:
    """The verdict of every cell (module docstring) from paired rewards (cells, episodes).

    Returns ``mean`` (the mean difference), ``ci_low``, ``ci_high`` and the bool arrays of
    :data:`CLASSES`. "At least as good" compares the two means (``learned >= reference - tol``),
    which is the published rule exactly when there is one episode.

    >>> v = cell_verdicts([[0.5]], [[0.505]], tol=0.01)  # one episode: the legacy rule
    >>> bool(v["at_least"][0]), bool(v["better"][0]), bool(v["worse"][0])
    (True, False, False)
    """
    from .rules import TOLERANCE

    tol = TOLERANCE if tol is None else float(tol)
    if not tol >= 0:
        raise ValueError(f"tol must be >= 0, got {tol!r}")
    a, b = _paired(learned, reference)
    mean, low, high = paired_bootstrap_ci(a - b, reps=reps, confidence=confidence, seed=seed)
    return {"mean": mean, "ci_low": low, "ci_high": high, "at_least": a.mean(axis=1) >= b.mean(axis=1) - tol,
            "better": low > 0, "worse": high < -tol}


def both(first: Mapping[str, np.ndarray], second: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Verdicts against two references at once: at least as good / better against each, worse against either.

    >>> t, f = np.array([True]), np.array([False])
    >>> both({"at_least": t, "better": t, "worse": f}, {"at_least": t, "better": f, "worse": f})
    {'at_least': array([ True]), 'better': array([False]), 'worse': array([False])}
    """
    return {"at_least": np.asarray(first["at_least"]) & np.asarray(second["at_least"]),
            "better": np.asarray(first["better"]) & np.asarray(second["better"]),
            "worse": np.asarray(first["worse"]) | np.asarray(second["worse"])}


def _label(v: Mapping[str, np.ndarray]) -> np.ndarray:
    """One label per cell: 2 better, 1 at least as good (not better), 0 neither, -1 worse."""
    at, bet, wor = (np.asarray(v[c], bool) for c in CLASSES)
    return np.where(bet, 2, np.where(at, 1, np.where(wor, -1, 0)))


def undecided(base: Mapping[str, np.ndarray], perturbed: Sequence[Mapping[str, np.ndarray]]) -> np.ndarray:
    """Cells whose verdict (its class) differs between ``base`` and any of ``perturbed`` (the same
    scoring with one-ulp changes of the action map's coefficients or of the kernel's inputs).

    >>> t, f = np.array([True, True]), np.array([False, False])
    >>> undecided({"at_least": t, "better": f, "worse": f},
    ...           [{"at_least": np.array([True, False]), "better": f, "worse": f}]).tolist()
    [False, True]
    """
    ref = _label(base)
    out = np.zeros(ref.shape, bool)
    for p in perturbed:
        lab = _label(p)
        if lab.shape != ref.shape:
            raise ValueError(f"perturbed verdicts must have the base's {ref.shape[0]} cells, got {lab.shape[0]}")
        out |= lab != ref
    return out


def class_fractions(v: Mapping[str, np.ndarray], undecided_cells=None) -> dict[str, float]:
    """Fraction of cells in each class of :data:`CLASSES` and ``undecided``; an undecided cell
    counts in no class (the denominator is every cell, so it lowers each fraction).

    >>> t = np.array([True, True, False, False])
    >>> class_fractions({"at_least": t, "better": t, "worse": ~t}, np.array([True, False, False, False]))
    {'at_least': 0.25, 'better': 0.25, 'worse': 0.5, 'undecided': 0.25}
    """
    n = len(np.asarray(v["at_least"]))
    und = np.zeros(n, bool) if undecided_cells is None else np.asarray(undecided_cells, bool)
    if und.shape != (n,):
        raise ValueError(f"undecided_cells must have one entry per cell ({n}), got shape {und.shape}")
    out = {c: float(np.mean(np.asarray(v[c], bool) & ~und)) if n else math.nan for c in CLASSES}
    out["undecided"] = float(und.mean()) if n else math.nan
    return out


def episodes_needed(sd: float, half_width: float, confidence: float = 0.95) -> int:
    r"""Episodes K for a normal interval of the mean difference of half-width ``half_width`` when the
    per-episode difference has standard deviation ``sd``: :math:`K = \lceil (z\,sd/h)^2 \rceil`.

    >>> episodes_needed(0.02, 0.01)   # z = 1.96: (3.92)^2 = 15.4
    16
    """
    from statistics import NormalDist

    if not (sd >= 0 and half_width > 0):
        raise ValueError(f"sd must be >= 0 and half_width > 0, got {sd!r}, {half_width!r}")
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    return max(1, math.ceil((z * sd / half_width) ** 2 - 1e-12))
