r"""STA gain design from the harmonic-balance prediction (000 sections III.E-F, IV).

For :math:`W = 1/(s(\mu s+1)^2)` the amplitude (eq. 19) and power (eq. 22) are minimised over
:math:`k_1` at fixed :math:`k_2` by

.. math:: k_1 = \sqrt{\frac{16k_2}{\pi c^2}}\ \text{(eq. 20, } 2.028\sqrt{k_2}),\qquad
          k_1 = \sqrt{\frac{8k_2}{\pi c^2}}\ \text{(eq. 23, } 1.434\sqrt{k_2}),

and with :math:`k_2 = 1.1\Delta` these are Remarks 2-3's :math:`2.127\sqrt\Delta`, :math:`1.504\sqrt\Delta`
(computed here, never copied). The printed predictions (e.g. :math:`P = 7.8464\Delta^2\mu^2`,
Utkin's :math:`28246.93\mu^2`) are those of the *rounded* gain :math:`2.127\sqrt\Delta` with
:math:`c = 1.1128`: reproduce them with ``round_coefficient=3, constant="paper"``.
Critical actuator time constants: eqs. (26), (29). For a general loop the same objectives are
minimised numerically over :math:`\log k_1` on the general solver's prediction.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..designs import M_FACTOR
from ..params import SCALE_RANGE, SuperTwisting, check_positive
from ..validation import positive_array
from .closed_form import ClosedForm, fosmc_closed_form, sta_closed_form, sta_closed_form_arrays
from .describing_functions import power_constant
from .solver import harmonic_balance

__all__ = ["StaDesign", "k1_min_amplitude", "k1_min_power", "design_sta", "design_sta_predictions", "critical_mu",
           "finite_time_conditions", "fosmc_prediction", "OBJECTIVES"]

OBJECTIVES = ("amplitude", "power")


def _objective(objective: str) -> str:
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    return objective


def _k1_bounds(k1_bounds) -> tuple[float, float]:
    """``k1_bounds`` as ``(lo, hi)`` with ``0 < lo < hi`` (in scale), or a ValueError naming it."""
    form = "a pair (lo, hi) of numbers with 0 < lo < hi, in units of sqrt(k2), e.g. (1e-3, 1e3)"
    if isinstance(k1_bounds, (str, bytes)):
        raise ValueError(f"k1_bounds must be {form}, got {k1_bounds!r}")
    try:
        pair = tuple(k1_bounds)
    except TypeError:
        raise ValueError(f"k1_bounds must be {form}, got {k1_bounds!r}") from None
    if len(pair) != 2:
        raise ValueError(f"k1_bounds must be {form}, got {k1_bounds!r}")
    lo, hi = (check_positive("k1_bounds", v) for v in pair)
    if not lo < hi:
        raise ValueError(f"k1_bounds must be {form}, got {k1_bounds!r} (lo >= hi)")
    return lo, hi


def _k1_optimal(k2, objective: str, c: float):
    """eqs. (20) and (23), elementwise on a number or an array (unchecked), with :math:`c = c(1/2)`."""
    return np.sqrt((16 if objective == "amplitude" else 8) * k2 / (math.pi * c ** 2))


def k1_min_amplitude(k2: float, constant: str = "exact") -> float:
    """eq. (20): the k1 minimising A/mu^2 (eq. 19) for given k2."""
    return float(_k1_optimal(check_positive("k2", k2), "amplitude", power_constant(0.5, constant)))


def k1_min_power(k2: float, constant: str = "exact") -> float:
    """eq. (23): the k1 minimising P/mu^2 (eq. 22) for given k2."""
    return float(_k1_optimal(check_positive("k2", k2), "power", power_constant(0.5, constant)))


def finite_time_conditions(k1: float, k2: float, Delta: float) -> dict:
    """Remark 4 / eq. (25) (Moreno): k1 > sqrt(2 k2) (printed 1.414 sqrt(k2)) and k2 > Delta."""
    ok1, ok2 = k1 > math.sqrt(2.0) * math.sqrt(k2), k2 > Delta
    return {"k1_gt_sqrt2_sqrt_k2": ok1, "k2_gt_Delta": ok2, "finite_time_stable": ok1 and ok2}


def critical_mu(M: float, k1: float, k2: float, objective: str = "amplitude", constant: str = "exact") -> float:
    r"""The :math:`\mu^*` at which FOSMC (gain M) and STA (k1, k2) have equal predicted amplitude (eq. 26)
    or power (eq. 29). Below it the STA chatters less, above it the FOSMC.

    Examples
    --------
    With :math:`\delta = \Delta = 1`, :math:`M = 1.1\delta` and Remark 2's gains, 000 eqs. (27)
    and (34) give :math:`\mu^* = 0.125\,\delta/\Delta` (amplitude) and 0.1768 (power):

    >>> print(f"{critical_mu(1.1, 2.127, 1.1):.4f}", f"{critical_mu(1.1, 2.127, 1.1, 'power'):.4f}")
    0.1250 0.1768
    """
    M, k1, k2 = check_positive("M", M), check_positive("k1", k1), check_positive("k2", k2)
    a = (power_constant(0.5, constant) * k1) ** 2
    S = a + 16 * k2 / math.pi
    if _objective(objective) == "amplitude":
        return 8 * M * a / (math.pi * S ** 2)              # eq. (26)
    return 8 * M * math.sqrt(a) / (math.pi * S ** 1.5)     # eq. (29)


@dataclass(frozen=True)
class StaDesign:
    """A designed STA and its HB prediction; ``k1_coefficient = k1/sqrt(Delta)``."""

    objective: str
    k1: float
    k2: float
    k1_coefficient: float
    Delta: float
    mu: float | None
    amplitude: float | None
    frequency: float | None
    power: float | None
    finite_time: dict
    mu_star_amplitude: float | None = None
    mu_star_power: float | None = None
    fosmc_M: float | None = None

    @property
    def controller(self) -> SuperTwisting:
        return SuperTwisting(self.k1, self.k2)

    def to_dict(self) -> dict:
        return asdict(self)


def _k2_in_scale(k2):
    """``k2`` (a number or an array) if every value is in scale, else the ValueError naming the first."""
    ok = np.ravel(np.logical_and(SCALE_RANGE[0] <= k2, k2 <= SCALE_RANGE[1]))
    if not ok.all():
        k = float(np.ravel(k2)[np.flatnonzero(~ok)[0]])
        raise ValueError(f"Delta, k2_factor: k2 = k2_factor * Delta = {k:.3g} is out of scale [{SCALE_RANGE[0]:g}, "
                         f"{SCALE_RANGE[1]:g}]; lower Delta (alpha * Omega) or k2_factor")
    return k2


def design_sta(Delta: float, mu: float | None = 0.01, objective: str = "amplitude", *, delta: float | None = None,
               k2_factor: float = 1.1, constant: str = "exact", round_coefficient: int | None = None,
               loop=None, k1_bounds: tuple[float, float] = (1e-3, 1e3)) -> StaDesign:
    r"""Design :math:`k_2 = k_{2,f}\Delta` and :math:`k_1` minimising the HB ``objective``.

    Without ``loop``: paper 000's loop, eqs. (20)/(23), predictions from eqs. (16)-(18) at ``mu``
    (None: gains only). ``round_coefficient`` rounds :math:`k_1/\sqrt\Delta` as the paper does (3).
    With ``delta`` the FOSMC gain :math:`M = 1.1\delta` and the critical :math:`\mu^*` are reported.
    With ``loop`` (anything :func:`harmonic_balance` accepts): numerical minimisation of the stable
    predicted amplitude/power over :math:`k_1 \in` ``k1_bounds`` times :math:`\sqrt{k_2}`
    (``(lo, hi)``, :math:`0 < lo < hi`; checked first, with or without ``loop``).
    A :class:`UserWarning` is issued when Remark 4's finite-time conditions fail.

    Examples
    --------
    Paper 000's Remark 2 (:math:`k_1 = 2.127\sqrt\Delta`, computed) and the Table II prediction
    at :math:`\Delta = 10`, :math:`\mu = 0.01` (:math:`5.602\cdot10^{-3}`, 70.711, :math:`7.846\cdot10^{-2}`),
    with :math:`\mu^* = 0.125\,\delta/\Delta` for :math:`\delta = 1` (eq. 27):

    >>> d = design_sta(Delta=10.0, mu=0.01, delta=1.0)
    >>> print(f"{d.k1_coefficient:.3f} {d.amplitude:.4g} {d.frequency:.5g} {d.power:.4g} {d.mu_star_amplitude:.4g}")
    2.127 0.005602 70.711 0.07846 0.0125

    Remark 3, the power-optimal gain: :math:`k_1 = 1.504\sqrt\Delta`.

    >>> print(f"{design_sta(Delta=10.0, objective='power').k1_coefficient:.3f}")
    1.504
    """
    Delta = check_positive("Delta", Delta)
    mu = None if mu is None else check_positive("mu", mu)
    k1_lo, k1_hi = _k1_bounds(k1_bounds)  # before any work, also where no loop uses it
    k2 = _k2_in_scale(check_positive("k2_factor", k2_factor) * Delta)
    objective = _objective(objective)
    if loop is None:
        k1 = (k1_min_amplitude if objective == "amplitude" else k1_min_power)(k2, constant)
        if round_coefficient is not None:
            if isinstance(round_coefficient, bool) or not isinstance(round_coefficient, (int, np.integer)) \
                    or not 0 <= round_coefficient <= 15:
                raise ValueError(f"round_coefficient (--round) must be an integer in [0, 15] (decimals of "
                                 f"k1/sqrt(Delta)), got {round_coefficient!r}")
            k1 = round(k1 / math.sqrt(Delta), int(round_coefficient)) * math.sqrt(Delta)
            if k1 <= 0:
                raise ValueError(f"round_coefficient (--round) = {round_coefficient} rounds k1/sqrt(Delta) to 0; "
                                 "use more decimals")
        pred = sta_closed_form(k1, k2, mu, constant) if mu is not None else None
    else:
        def cost(u: float) -> float:
            sol = harmonic_balance(loop, SuperTwisting(math.exp(u) * math.sqrt(k2), k2), constant=constant).predicted()
            return math.inf if sol is None else math.log(getattr(sol, objective))

        lo, hi = math.log(k1_lo), math.log(k1_hi)
        r = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if not math.isfinite(r.fun):
            raise ValueError("loop: the HB solver predicts no periodic solution for any k1 in k1_bounds")
        if min(r.x - lo, hi - r.x) < 1e-6 * (hi - lo):
            # e.g. relative degree 2: A and P fall monotonically as k1 grows, no finite optimum
            raise ValueError(f"loop, k1_bounds: for this loop the predicted {objective} has no interior minimum "
                             f"over k1 in {k1_bounds} sqrt(k2) (monotone in k1)")
        k1 = math.exp(r.x) * math.sqrt(k2)
        pred = harmonic_balance(loop, SuperTwisting(k1, k2), constant=constant).predicted()
        mu = getattr(loop, "mu", None)
    ft = finite_time_conditions(k1, k2, Delta)
    if not ft["finite_time_stable"]:
        warnings.warn(f"design k1={k1:.6g}, k2={k2:.6g} violates Remark 4 (k1 > 1.414 sqrt(k2), k2 > Delta)",
                      UserWarning, stacklevel=2)
    M = mus_a = mus_p = None
    if delta is not None:
        M = fosmc_gain(delta)  # eq. (3)
        mus_a = critical_mu(M, k1, k2, "amplitude", constant)
        mus_p = critical_mu(M, k1, k2, "power", constant)
    return StaDesign(objective, k1, k2, k1 / math.sqrt(Delta), Delta, mu,
                     pred.amplitude if pred else None, pred.frequency if pred else None,
                     pred.power if pred else None, ft, mus_a, mus_p, M)


def design_sta_predictions(Delta, mu, objective: str = "amplitude", *, k2_factor: float = 1.1,
                           constant: str = "exact") -> ClosedForm:
    r"""The HB prediction of :func:`design_sta` ``(Delta, mu, objective)`` on paper 000's loop, for
    arrays of conditions at once: :math:`k_2 = k_{2,f}\Delta`, :math:`k_1` of eq. (20) or (23),
    then eqs. (16)-(18). A :class:`ClosedForm` of arrays (``Delta`` and ``mu`` broadcast), the same
    bits as :func:`design_sta` element by element (tested); the env computes its references with
    it, one call per reset of any number of sub-envs. Out-of-scale gains raise :func:`design_sta`'s
    ValueError for the first offending element.

    Examples
    --------
    Table II's prediction at :math:`\Delta = 10`, :math:`\mu = 0.01` (as :func:`design_sta`'s
    example) beside :math:`\mu = 0.02`: the amplitude scales as :math:`\mu^2`, the frequency as
    :math:`1/\mu`.

    >>> p = design_sta_predictions([10.0, 10.0], [0.01, 0.02])
    >>> print(p.amplitude, p.frequency)
    [0.00560225 0.02240902] [70.71067812 35.35533906]
    """
    Delta, mu = positive_array("Delta", Delta), positive_array("mu", mu)
    c = power_constant(0.5, constant)
    k2 = _k2_in_scale(check_positive("k2_factor", k2_factor) * Delta)
    return ClosedForm(*sta_closed_form_arrays(_k1_optimal(k2, _objective(objective), c), k2, mu, c))


def fosmc_prediction(delta: float, mu: float):
    """FOSMC with M = 1.1 delta (eq. 3) on paper 000's loop (eqs. 12-14)."""
    return fosmc_closed_form(fosmc_gain(delta), mu)


def fosmc_gain(delta: float) -> float:
    r""":math:`M = 1.1\,\delta` (eq. 3), checked in scale with a message that names ``delta``."""
    M = M_FACTOR * check_positive("delta", delta)
    if not SCALE_RANGE[0] <= M <= SCALE_RANGE[1]:
        raise ValueError(f"delta: the FOSMC gain M = {M_FACTOR} delta = {M:.3g} is out of scale [{SCALE_RANGE[0]:g}, "
                         f"{SCALE_RANGE[1]:g}]")
    return M

