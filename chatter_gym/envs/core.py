"""The batched core shared by :class:`ChatteringEnv` (N = 1) and :class:`ChatteringVectorEnv`.

Physics lives in :class:`~chatter_gym.sim.LoopBatch`, the only writer of the kernel's arrays; this
module only maps actions to gains (:meth:`LoopBatch.set_gains`), keeps per-sub-env conditions and
HB references, and turns the metrics of one ``advance`` call into observations, rewards and
infos. A single env is the 1-env case of this class, so single-versus-vector parity holds by
construction (and is tested).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..designs import K2_FACTOR, LEVANT_C1, M_FACTOR
from ..hb import design_sta_predictions
from ..hb.identify import estimate_mu_rows
from ..hb.reward import hb_reward_rule_picks_sta
from ..params import SCALE_RANGE, Disturbance, FirstOrderSMC, Loop, SuperTwisting
from ..sim import LoopBatch
from .config import EnvConfig
from .spaces import squash_log

__all__ = ["ChatteringCore", "INFO_KEYS", "AMPLITUDE_FLOOR"]

#: Kernel steps of one env decision beyond which it warns (once) and beyond which it is refused.
WARN_STEPS_PER_DECISION = 10_000_000
MAX_STEPS_PER_DECISION = 200_000_000
#: A and P are floored at this fraction of A_ref, P_ref inside the log (reward stays finite).
AMPLITUDE_FLOOR = 1e-9
#: Newton on a switch's time stops at an update below this fraction of its sub-step (the library's
#: default, 1e-13, locates it to rounding): at the env's resolution the last re-integrations of a
#: switch only confirm digits far below RK4's own error (docs/simulation.md, "The env's event
#: tolerance", has the convergence table)
EVENT_RTOL = 1e-9
#: The controller a reset's batch is built with before :meth:`LoopBatch.set_gains` writes the warm-up
#: gains (neither has a boundary layer, so the initial modes are the same).
_PLACEHOLDER = SuperTwisting(1.0, 1.0)
INFO_KEYS = ("amplitude", "frequency", "power", "sta", "k1", "k2", "M", "mu", "alpha", "Omega", "delta",
             "Delta", "A_ref", "P_ref", "reward_amplitude", "reward_power", "diverged", "oscillating",
             "robust", "t")


def _check_gains(sta: np.ndarray, k1: np.ndarray, k2: np.ndarray, M: np.ndarray) -> None:
    """The warm-up gains pass the controllers' own checks (:class:`SuperTwisting`,
    :class:`FirstOrderSMC`): the first row that does not raises their ValueError."""
    if (np.where(sta, np.minimum(k1, k2), M).min() >= SCALE_RANGE[0]
            and np.where(sta, np.maximum(k1, k2), M).max() <= SCALE_RANGE[1]):
        return
    for j in range(len(sta)):
        SuperTwisting(float(k1[j]), float(k2[j])) if sta[j] else FirstOrderSMC(float(M[j]))


class ChatteringCore:
    """N sub-envs of ``Chattering-v0`` advanced together, one ``LoopBatch.advance`` per call."""

    def __init__(self, config: EnvConfig, num_envs: int, record: bool = False):
        self.cfg = config
        self.N = int(num_envs)
        self.record = bool(record)
        self.batch: LoopBatch | None = None
        self.rngs: list[np.random.Generator | None] = [None] * self.N
        z = lambda: np.zeros(self.N)  # noqa: E731
        self.mu, self.alpha, self.Omega, self.phase = z(), z(), z(), z()
        self.A_ref, self.P_ref, self.T = z(), z(), z()
        self.k1, self.k2, self.M = z(), z(), z()
        self.sta = np.zeros(self.N, bool)
        # actions="residual": where hb_reward_rule picks STA (the base of the residual actions), at the
        # true condition ("full" observation) or at the identified mu_hat ("measured": hb_identify's design)
        self.rule_sta = np.ones(self.N, bool)
        self.residual = config.actions == "residual"
        self.identifying = self.residual and config.observation == "measured"
        # without a measurement the estimate is the geometric centre of mu_range (as hb_identify's)
        self._mu_fallback = math.sqrt(config.mu_range[0] * config.mu_range[1])
        self.mu_hat = np.full(self.N, self._mu_fallback)
        self.prev_action = np.zeros((self.N, config.action_map.dim))
        self.metrics: dict[str, np.ndarray] = {}
        self.last_record: np.ndarray | None = None
        self._warned_cost = False

    # ------------------------------------------------------------------ conditions
    def _set_conditions(self, idx: np.ndarray, mu: np.ndarray, alpha: np.ndarray, Omega: np.ndarray) -> np.ndarray:
        """Store the conditions of sub-envs ``idx`` (arrays) with their HB references; return their steps.

        The references are 000's closed forms (:func:`~chatter_gym.hb.design_sta_predictions`, the
        predictions of :func:`~chatter_gym.hb.design_sta`'s two designs at the given mu) for all
        of ``idx`` at once; everything else is array arithmetic too."""
        cfg = self.cfg
        Delta = alpha * Omega
        dA = design_sta_predictions(Delta, mu, "amplitude")
        P_ref = design_sta_predictions(Delta, mu, "power").power
        Tc = 2 * math.pi / dA.frequency  # HB period at the amplitude-optimal gains
        T = cfg.periods * Tc
        dt = np.minimum(Tc / cfg.steps_per_period, 2 * math.pi / Omega / cfg.steps_per_disturbance_period)
        self._check_cost(T / dt, mu, alpha, Omega)
        self.mu[idx], self.alpha[idx], self.Omega[idx] = mu, alpha, Omega
        self.A_ref[idx], self.P_ref[idx], self.T[idx] = dA.amplitude, P_ref, T
        if self.residual and not self.identifying:
            self.rule_sta[idx] = hb_reward_rule_picks_sta(mu, alpha, Delta, cfg.action_map.rule_c1, cfg.w_amplitude,
                                                          cfg.w_power)
        return dt

    def _check_cost(self, steps: np.ndarray, mu: np.ndarray, alpha: np.ndarray, Omega: np.ndarray) -> None:
        """Refuse a decision beyond :data:`MAX_STEPS_PER_DECISION` kernel steps; warn once above
        :data:`WARN_STEPS_PER_DECISION` (about a second per env step). Arrays: the first sub-env
        beyond a limit is named."""
        def what(j):
            return (f"condition mu={mu[j]:g}, alpha={alpha[j]:g}, Omega={Omega[j]:g} with periods={self.cfg.periods}: "
                    f"one env step would take {steps[j]:.3g} kernel steps")

        if not (steps <= MAX_STEPS_PER_DECISION).all():
            raise ValueError(f"{what(np.flatnonzero(~(steps <= MAX_STEPS_PER_DECISION))[0])}, more than "
                             f"{MAX_STEPS_PER_DECISION:.0e}; pin a smaller Omega or fewer periods")
        if not self._warned_cost and (steps > WARN_STEPS_PER_DECISION).any():
            self._warned_cost = True
            warnings.warn(f"{what(np.flatnonzero(steps > WARN_STEPS_PER_DECISION)[0])} (over a second each); this "
                          "warning is shown once", RuntimeWarning, stacklevel=4)

    def begin_reset(self, idx, options=None) -> None:
        """Draw new conditions for ``idx`` and install fresh loops (rng of each sub-env must be set).

        The initial state: sigma0 = s A_ref (s uniform in +-[0.5, 2]), actuator at rest, and the STA
        integrator at v0 = -F(0) (sliding-mode equilibrium of v), so the warm-up interval that
        follows starts close to chattering, not in a reaching phase.

        Each sub-env draws from its own stream (a Python loop over ``idx``); the rest is vectorised
        over ``idx``: conditions, HB references, warm-up gains and their actions as arrays, and one
        :meth:`LoopBatch.assign <chatter_gym.sim.LoopBatch.assign>` of a batch built with its gains
        set by :meth:`LoopBatch.set_gains <chatter_gym.sim.LoopBatch.set_gains>` (no controller objects)."""
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        cfg, n = self.cfg, len(idx)
        conds = [cfg.sampler.sample(self.rngs[i], options) for i in idx.tolist()]
        mu, alpha, Omega, phase = np.array([(c["mu"], c["alpha"], c["Omega"], c["phase"]) for c in conds]).reshape(-1, 4).T
        dt = self._set_conditions(idx, mu, alpha, Omega)
        self.phase[idx] = phase
        a = cfg.disturbance_scale * alpha
        x0 = np.array([c["sigma0"] if "sigma0" in c else c["sigma0_factor"] * A
                       for c, A in zip(conds, self.A_ref[idx].tolist())])
        Delta = alpha * Omega
        zero = np.zeros(n)
        if cfg.controller == "fosmc":  # the classical designs (000 eqs. 3-4) warm up
            sta, k1, k2, M = np.zeros(n, bool), zero, zero, M_FACTOR * alpha
            v0 = zero  # u = -M sign(sigma) + v in the kernel: v must be 0 for a relay
        else:
            sta, k1, k2, M = np.ones(n, bool), LEVANT_C1 * np.sqrt(Delta), K2_FACTOR * Delta, zero
            v0 = -a * np.array([math.sin(p) for p in phase.tolist()])
        _check_gains(sta, k1, k2, M)
        self.sta[idx], self.k1[idx], self.k2[idx], self.M[idx] = sta, k1, k2, M
        if self.identifying:  # nothing measured yet: the STA warm-up is encoded against an STA base
            self.rule_sta[idx] = True
        self.prev_action[idx] = cfg.action_map.gains_to_actions(sta, k1, k2, M, alpha, Delta, **self.rule_of(idx))
        loops = [Loop.second_order_actuator(m) for m in mu.tolist()]
        dists = [Disturbance(*d) for d in zip(a.tolist(), Omega.tolist(), phase.tolist())]
        sub = LoopBatch(loops, _PLACEHOLDER, dists, x0=x0, dt=dt, v0=v0)
        sub.set_gains(np.arange(n), sta, k1, k2, M)
        if self.batch is None:
            if n != self.N or np.any(idx != np.arange(self.N)):
                raise RuntimeError("the first reset must reset every sub-env")
            self.batch = sub
        else:
            self.batch.assign(idx, sub)

    def rule_of(self, idx) -> dict:
        """Keyword arguments of the action map at sub-envs ``idx``: the rule's family for
        ``"residual"`` actions (which correct it), nothing for the absolute ones."""
        return {"rule_sta": self.rule_sta[idx]} if self.residual else {}

    def apply_actions(self, idx, actions) -> None:
        """Set the gains of sub-envs ``idx`` from ``actions`` (clipped into the box), vectorised."""
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        a = np.clip(np.asarray(actions, dtype=float).reshape(len(idx), -1), -1.0, 1.0)
        if self.cfg.drift > 0:
            self._drift(idx)
        c = self.cfg.action_map.coefficients(a, **self.rule_of(idx))
        Delta = self.alpha[idx] * self.Omega[idx]
        sta = c["sta"]
        # entering FOSMC zeroes the integrator v, so entering STA afterwards starts it from 0 (the
        # honest cost of a switch; LoopBatch.set_gains)
        k1, k2, M = c["c1"] * np.sqrt(Delta), c["c2"] * Delta, c["m"] * self.alpha[idx]
        self.batch.set_gains(idx, sta, k1, k2, M)
        self.sta[idx] = sta
        self.k1[idx], self.k2[idx], self.M[idx] = np.where(sta, k1, 0.0), np.where(sta, k2, 0.0), np.where(sta, 0.0, M)
        self.prev_action[idx] = a

    def _drift(self, idx: np.ndarray) -> None:
        """Random-walk the conditions; a new mu gets a new loop with sigma and its derivatives
        continuous (:meth:`LoopBatch.replace_loops`), a new Omega keeps the disturbance phase
        Omega t + phi continuous."""
        b, cfg = self.batch, self.cfg
        new = np.array([[d[k] for k in ("mu", "alpha", "Omega")] for d in (
            cfg.sampler.drifted(self.rngs[i], {"mu": self.mu[i], "alpha": self.alpha[i], "Omega": self.Omega[i]})
            for i in idx.tolist())]).reshape(-1, 3)  # each sub-env's own stream
        mu, alpha, Omega = new.T
        old_Omega = self.Omega[idx]
        dt = self._set_conditions(idx, mu, alpha, Omega)
        b.replace_loops(idx, [Loop.second_order_actuator(m) for m in mu.tolist()], dt)
        self.phase[idx] += (old_Omega - Omega) * b.t[idx]
        b.set_disturbances(idx, cfg.disturbance_scale * alpha, Omega, self.phase[idx])

    # ------------------------------------------------------------------ simulation and outputs
    def advance(self, active) -> None:
        """One ``LoopBatch.advance``: the sub-envs in ``active`` (bool mask) run one decision
        interval, measured after ``settle_periods``; the others stand still (0 steps)."""
        active = np.asarray(active, bool)
        T = np.where(active, self.T, 0.0)
        frac = self.cfg.settle_periods / self.cfg.periods
        meas = np.where(active, frac * self.T, np.inf)
        rec_every = 0
        if self.record:
            rec_every = max(1, int(np.max(np.rint(T / self.batch.dt))) // 600)
        # LoopBatch picks the one-thread kernel for small calls and balances the threads' parts for big ones
        # the env uses neither the first harmonic nor its power: skip their projection
        m = self.batch.advance(T, measure_from=meas, record_every=rec_every, first_harmonic=False,
                               event_rtol=EVENT_RTOL)
        m["sigma_end"] = self.batch.sigma
        if active.all():  # the arrays of m are new ones, none shared: keep them (no copy)
            self.metrics = {k: v for k, v in m.items() if k != "record"}
        else:
            if not self.metrics:
                self.metrics = {k: np.zeros_like(v) for k, v in m.items() if k != "record"}
            for k in self.metrics:
                self.metrics[k][active] = m[k][active]
        if self.record and active[0]:
            self.last_record = m["record"][0]
        if self.identifying:
            self._identify(np.flatnonzero(active))

    def _identify(self, idx: np.ndarray) -> None:
        """hb_identify's step for sub-envs ``idx`` (:mod:`chatter_gym.hb.identify`): mu_hat from the interval
        just measured under the gains it applied, then hb_reward_rule's family at mu_hat and the current
        bounds, the base of the next residual action. Without a measurement, the centre of ``mu_range``."""
        m, cfg = self.metrics, self.cfg
        mu = estimate_mu_rows(self.sta[idx], self.k1[idx], self.k2[idx], self.M[idx], m["frequency"][idx],
                              m["amplitude"][idx])
        mu = np.where(np.isnan(mu) | (mu == 0.0), self._mu_fallback, mu)  # nothing to invert (or mu_hat 0)
        self.mu_hat[idx] = mu
        alpha = self.alpha[idx]
        self.rule_sta[idx] = hb_reward_rule_picks_sta(mu, alpha, alpha * self.Omega[idx], cfg.action_map.rule_c1,
                                                      cfg.w_amplitude, cfg.w_power)

    def observe(self, idx) -> np.ndarray:
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        if self.cfg.observation == "full":
            cols = [squash_log(self.mu[idx], "mu"), squash_log(self.alpha[idx], "delta"),
                    squash_log(self.alpha[idx] * self.Omega[idx], "Delta")]
        else:
            m = self.metrics
            # a NaN measurement can only come from a diverged loop: observe it as +inf (edge +1)
            g = lambda k: np.nan_to_num(m[k][idx], nan=np.inf)  # noqa: E731
            cols = [squash_log(g("amplitude"), "amplitude"), squash_log(g("frequency"), "frequency"),
                    squash_log(g("power"), "power")] + list(self.prev_action[idx].T)
            # the designer's bounds: known even when the actuator is not
            cols += [squash_log(self.alpha[idx], "delta"), squash_log(self.alpha[idx] * self.Omega[idx], "Delta")]
            if self.identifying:  # what the residual's base (hb_identify) made of the measurement
                cols += [squash_log(self.mu_hat[idx], "mu"), np.where(self.sta[idx], 1.0, -1.0),
                         np.where(self.rule_sta[idx], 1.0, -1.0)]
        if self.cfg.critic_phase:  # privileged, for a critic only: F's phase where the next interval starts
            phi = self.Omega[idx] * self.batch.t[idx] + self.phase[idx]
            cols += [np.sin(phi), np.cos(phi)]
        return np.stack(cols, axis=-1).astype(np.float32)

    def outcome(self, idx) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Reward, terminated flag and info arrays of sub-envs ``idx`` after :meth:`advance`."""
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        cfg, m = self.cfg, self.metrics
        A, P = m["amplitude"][idx], m["power"][idx]
        ok = np.isfinite(A) & np.isfinite(P) & np.isfinite(m["sigma_end"][idx])
        diverged = (m["diverged"][idx] | ~ok | (np.where(ok, A, 0) > cfg.sigma_bound)
                    | (np.abs(np.where(ok, m["sigma_end"][idx], 0)) > cfg.sigma_bound))
        Ar, Pr = self.A_ref[idx], self.P_ref[idx]
        As = np.where(ok, np.maximum(A, AMPLITUDE_FLOOR * Ar), Ar)
        Ps = np.where(ok, np.maximum(P, AMPLITUDE_FLOOR * Pr), Pr)
        rA = -cfg.w_amplitude * np.log(As / Ar)
        rP = -cfg.w_power * np.log(Ps / Pr)
        reward = np.where(diverged, -cfg.divergence_penalty, rA + rP)
        Delta = self.alpha[idx] * self.Omega[idx]
        sta = self.sta[idx]
        info = {"amplitude": np.where(ok, A, np.inf), "frequency": np.nan_to_num(m["frequency"][idx]),
                "power": np.where(ok, P, np.inf), "sta": sta.copy(), "k1": self.k1[idx], "k2": self.k2[idx],
                "M": self.M[idx], "mu": self.mu[idx], "alpha": self.alpha[idx], "Omega": self.Omega[idx],
                "delta": self.alpha[idx], "Delta": Delta, "A_ref": Ar, "P_ref": Pr,
                "reward_amplitude": np.where(diverged, 0.0, rA), "reward_power": np.where(diverged, 0.0, rP),
                "diverged": diverged, "oscillating": m["oscillating"][idx].copy(),
                "robust": np.where(sta, self.k2[idx] > Delta, self.M[idx] > self.alpha[idx]),
                "t": self.batch.t[idx].copy()}
        return reward.astype(float), diverged, info
