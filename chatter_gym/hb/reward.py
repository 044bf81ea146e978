r"""The env's reward as harmonic balance predicts it, and the model-based design for it.

``Chattering-v0`` rewards :math:`r = -w_A\ln(A/A_{ref}) - w_P\ln(P/P_{ref})`. :func:`hb_predicted_reward`
evaluates it on 000's closed forms (eqs. 12-14 for the relay, 16-18 for the STA) with the env's
own references (:func:`~chatter_gym.hb.design_sta`); :func:`sta_hb_reward_c1` maximises it over
:math:`c_1 = k_1/\sqrt\Delta` at :math:`k_2 = 1.1\Delta` (``sta_hb_reward``; condition-independent
on this loop, 1.737 for :math:`w_A = w_P = 1`), and :func:`hb_reward_rule_picks_sta` is the family
choice of ``hb_reward_rule`` (000's :math:`\mu^*` construction with the reward in place of the
amplitude). One copy for the baselines (:mod:`baselines.model_based`) and the env's residual
actions (:class:`~chatter_gym.envs.residual.ResidualActionMap`), so both make the same choice.
"""

from __future__ import annotations

import math

import numpy as np

from ..designs import K2_FACTOR, M_FACTOR
from ..params import FirstOrderSMC, SuperTwisting, check_positive
from .closed_form import fosmc_closed_form_arrays, sta_closed_form_arrays
from .describing_functions import power_constant
from .design import design_sta_predictions

__all__ = ["hb_predicted_reward", "hb_predicted_rewards", "sta_hb_reward_c1", "hb_reward_rule_picks_sta"]


def hb_predicted_reward(controller: SuperTwisting | FirstOrderSMC, mu: float, Delta: float,
                        w_amplitude: float = 1.0, w_power: float = 1.0) -> float:
    r"""The env's reward as harmonic balance predicts it for ``controller`` at :math:`\mu`, :math:`\Delta`.

    :math:`A`, :math:`P` from 000 eqs. (12)-(14) (relay) or (16)-(18) (STA); the references as in
    the env (HB amplitude at the amplitude-optimal, HB power at the power-optimal STA, :math:`k_2 = 1.1\Delta`).
    One element of :func:`hb_predicted_rewards`.
    """
    sta = isinstance(controller, SuperTwisting)
    gains = (controller.k1, controller.k2, 1.0) if sta else (1.0, 1.0, controller.M)
    return float(hb_predicted_rewards(sta, *gains, check_positive("mu", mu), check_positive("Delta", Delta),
                                      w_amplitude, w_power))


def hb_predicted_rewards(sta, k1, k2, M, mu, Delta, w_amplitude: float = 1.0, w_power: float = 1.0) -> np.ndarray:
    r""":func:`hb_predicted_reward` for arrays (broadcast): the STA :math:`(k_1, k_2)` where ``sta``,
    the relay of gain :math:`M` elsewhere (the other family's gains are not read), at
    :math:`\mu`, :math:`\Delta`. The same bits element by element as one call per element
    (:func:`~chatter_gym.hb.design_sta_predictions` for the references, the closed forms' array
    formulas, numpy's logarithm in both); the env's ``"measured"`` residual actions evaluate
    :func:`hb_reward_rule_picks_sta` for all sub-envs at once with it.

    >>> import numpy as np
    >>> r = hb_predicted_rewards([True, False], 1.737 * np.sqrt(10.0), 11.0, 1.1, 0.01, 10.0)
    >>> print(np.round(r, 4))
    [-0.0692 -1.5325]
    """
    return _rewards(sta, k1, k2, M, mu, *_references(mu, Delta), w_amplitude, w_power)


def _references(mu, Delta):
    """The env's reference amplitude and power at (mu, Delta): the HB amplitude at the amplitude-optimal
    STA, the HB power at the power-optimal one."""
    return (design_sta_predictions(Delta, mu, "amplitude").amplitude,
            design_sta_predictions(Delta, mu, "power").power)


def _rewards(sta, k1, k2, M, mu, ref_A, ref_P, w_amplitude, w_power):
    """:func:`hb_predicted_rewards` against the references ``ref_A``, ``ref_P`` (:func:`_references`)."""
    sta = np.asarray(sta, dtype=bool)
    k1, k2, M = (np.where(sta, k1, 1.0), np.where(sta, k2, 1.0), np.where(sta, 1.0, M))
    if not all(((g > 0) & (g < math.inf)).all() for g in (k1, k2, M)):
        raise ValueError("k1, k2 (where sta) and M (elsewhere) must be finite and > 0, got "
                         f"k1={k1!r}, k2={k2!r}, M={M!r}")
    mu = np.asarray(mu, dtype=float)
    sA, _, sP, _, _ = sta_closed_form_arrays(k1, k2, mu, power_constant(0.5))
    fA, _, fP = fosmc_closed_form_arrays(M, mu)
    A, P = np.where(sta, sA, fA), np.where(sta, sP, fP)
    return -w_amplitude * np.log(A / ref_A) - w_power * np.log(P / ref_P)


def sta_hb_reward_c1(w_amplitude: float = 1.0, w_power: float = 1.0, c2: float = K2_FACTOR,
                     c1_range: tuple[float, float] = (0.5, 8.0)) -> float:
    r""":math:`c_1 = k_1/\sqrt\Delta` maximising the HB-predicted reward at :math:`k_2 = c_2\Delta`.

    Condition-independent on 000's loop (:math:`A\propto\mu^2\Delta`, :math:`P\propto\mu^2\Delta^2`
    at :math:`k_1 = c_1\sqrt\Delta`), and in closed form: with :math:`a = (c k_1)^2`,
    :math:`b = 16k_2/\pi`, :math:`S = a + b`, eqs. (16) and (18) give :math:`A\propto S^2/a`,
    :math:`P\propto S^3/a`, so the reward :math:`-w_A\ln A - w_P\ln P` + const has

    .. math:: \frac{dr}{da} = \frac{w_A + w_P}{a} - \frac{2w_A + 3w_P}{S} = 0
              \iff a = b\,\frac{w_A + w_P}{w_A + 2w_P},

    its one maximum (:math:`dr/da` falls from :math:`+\infty` to negative values), which gives eq. (20)
    for :math:`w_P = 0` and eq. (23) for :math:`w_A = 0`. Clipped into ``c1_range`` (the action box),
    where the reward is largest at the nearer bound.

    Examples
    --------
    Equal weights give ``sta_hb_reward``'s :math:`k_1 = 1.737\sqrt\Delta`; one objective alone gives
    paper 000's amplitude- or power-optimal coefficient (Remarks 2-3 with the exact constant):

    >>> print(f"{sta_hb_reward_c1():.3f} {sta_hb_reward_c1(1.0, 0.0):.3f} {sta_hb_reward_c1(0.0, 1.0):.3f}")
    1.737 2.127 1.504
    """
    wa = check_positive("w_amplitude", w_amplitude, allow_zero=True)
    wp = check_positive("w_power", w_power, allow_zero=True)
    if wa == 0 and wp == 0:
        raise ValueError("w_amplitude and w_power must not both be 0 (the reward would not depend on c1)")
    lo, hi = (check_positive("c1_range", v) for v in c1_range)
    if not lo < hi:
        raise ValueError(f"c1_range must be (lo, hi) with 0 < lo < hi, got {c1_range!r}")
    b = 16 * check_positive("c2", c2) / math.pi
    c1 = math.sqrt(b * (wa + wp) / (wa + 2 * wp)) / power_constant(0.5)
    return min(max(c1, lo), hi)


def hb_reward_rule_picks_sta(mu, delta, Delta, c1: float, w_amplitude: float = 1.0, w_power: float = 1.0):
    r"""Whether ``hb_reward_rule`` applies the STA :math:`(c_1\sqrt\Delta, 1.1\Delta)` at the condition:
    its HB-predicted reward is at least that of FOSMC :math:`M = 1.1\delta` (eq. 3).

    Numbers give a ``bool``; arrays (broadcast) a bool array, the same choice element by element.

    >>> print(hb_reward_rule_picks_sta(0.01, 1.0, 10.0, 1.737), hb_reward_rule_picks_sta([0.01, 1.0], 1.0, 10.0, 1.737))
    True [ True False]
    """
    Delta = np.asarray(Delta, dtype=float)
    refs = _references(mu, Delta)  # the same for both families: computed once
    sta = _rewards(True, c1 * np.sqrt(Delta), K2_FACTOR * Delta, 1.0, mu, *refs, w_amplitude, w_power)
    fosmc = _rewards(False, 1.0, 1.0, M_FACTOR * np.asarray(delta, dtype=float), mu, *refs, w_amplitude, w_power)
    picks = ~(fosmc > sta)
    return bool(picks) if picks.ndim == 0 else picks
