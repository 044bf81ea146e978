r"""The work of one sweep point: a pure function of its parameters (:func:`compute_point`).

* ``simulate``: undisturbed loops by :func:`~chatter_gym.sim.simulate` (steady-state
  criterion of that module; ``max_windows``); disturbed loops by the reproduction's
  :func:`~chatter_gym.reproduce.runner.run_limsup` (warm-up, then ``windows`` windows of 20
  chattering periods rounded up to whole disturbance periods): ``sim_amplitude`` is sup|sigma|
  over all windows (lim sup), ``sim_frequency`` and ``sim_power`` those of the last window.
* ``hb``: :func:`~chatter_gym.hb.harmonic_balance` (describing function, F = 0: HB has no
  disturbance term), its predicted (stable) solution; NaN where HB predicts none.
* both: ``err_amplitude``, ``err_frequency``, ``err_power`` = HB / simulation - 1.
* ``oracle``: :func:`baselines.oracle.compute_oracle` of the env condition (mu, alpha, Omega)
  (paper 000's loop only), given the request (cache key and payload) that the driver made with
  :func:`oracle_request_of` (the key hashes the driver's sources; a worker may hold them
  elsewhere); the full search result is returned under ``oracle_record`` so that the driver can
  write it into the oracle cache.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..designs import K2_FACTOR, LEVANT_C1, M_FACTOR
from ..envs.registration import EPISODE_STEPS
from ..params import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from ..validation import check_int, check_positive
from .schema import check_params

__all__ = ["PARAMETERS", "RESULT_COLUMNS", "build_point", "compute_point", "oracle_request_of"]

#: Every parameter a point may set, with its default (None: derived or not used; spec.py explains them).
PARAMETERS = {
    "plant": "integrator", "plant_num": None, "plant_den": None, "actuator_order": 2, "mu": 0.01,
    "actuator_num": None, "actuator_den": None, "alpha": 1.0, "Omega": None, "mu_Omega": None,
    "disturbed": False, "controller": "sta", "k1": None, "c1": None, "k2": None, "c2": None, "rho": None,
    "M": None, "m": None, "beta": None, "windows": 10, "max_windows": 200, "dt_factor": 1.0,
    "hb_constant": "exact", "seed": 0, "n_episodes": 1, "max_episode_steps": EPISODE_STEPS,
    "oracle_budget": None,
}
RESULT_COLUMNS = {
    "simulate": ("sim_amplitude", "sim_frequency", "sim_power", "sim_oscillating", "sim_steady", "sim_diverged",
                 "sim_dt"),
    "hb": ("hb_amplitude", "hb_frequency", "hb_power", "hb_stable", "hb_solutions"),
    "errors": ("err_amplitude", "err_frequency", "err_power"),
    "oracle": ("oracle_controller", "oracle_reward", "oracle_c1", "oracle_c2", "oracle_m"),
}


def _get(p: Mapping, key: str):
    v = p.get(key)
    return PARAMETERS[key] if v is None else v


def _loop(p: Mapping) -> Loop:
    if p.get("actuator_num") is not None or p.get("actuator_den") is not None:
        act = (p.get("actuator_num") or [1.0], p.get("actuator_den") or [1.0])
    else:
        n, mu = check_int("actuator_order", _get(p, "actuator_order"), 0), float(_get(p, "mu"))
        if not mu > 0:
            raise ValueError(f"mu must be > 0, got {mu!r}")
        act = ([1.0], list(np.poly1d([mu, 1.0]) ** n) if n else [1.0])
    if p.get("plant_num") is not None or p.get("plant_den") is not None:
        if p.get("plant_num") is None or p.get("plant_den") is None:
            raise ValueError("plant_num and plant_den go together")
        plant = (p["plant_num"], p["plant_den"])
    elif _get(p, "plant") == "integrator":
        plant = ([1.0], [1.0, 0.0])
    else:
        raise ValueError(f"plant must be 'integrator' (or give plant_num/plant_den), got {p.get('plant')!r}")
    return Loop.from_coefficients(*plant, *act)


def _bounds(p: Mapping) -> tuple[float, float, float]:
    """``(alpha, Omega, Delta)``; Omega from ``Omega`` or ``mu_Omega / mu`` (default 1)."""
    alpha = check_positive("alpha", _get(p, "alpha"))
    if p.get("Omega") is not None and p.get("mu_Omega") is not None:
        raise ValueError("give Omega or mu_Omega, not both")
    if p.get("mu_Omega") is not None:
        mu = check_positive("mu (mu_Omega / mu is Omega)", _get(p, "mu"))
        Omega = check_positive("Omega = mu_Omega / mu", float(p["mu_Omega"]) / mu)
    else:
        Omega = check_positive("Omega", _get(p, "Omega") or 1.0)
    # Delta scales the gains: an overflow here would be an infinite gain later
    return alpha, Omega, check_positive("Delta = alpha * Omega", alpha * Omega)


def _gain(p: Mapping, raw: str, scaled: str, scale: float, default: float | None) -> float:
    if p.get(raw) is not None and p.get(scaled) is not None:
        raise ValueError(f"give {raw} or {scaled}, not both")
    if p.get(raw) is not None:
        return float(p[raw])
    if p.get(scaled) is not None:
        return float(p[scaled]) * scale
    if default is None:
        raise ValueError(f"the controller needs {raw} or {scaled}")
    return default * scale


def _controller(p: Mapping, alpha: float, Delta: float):
    family = _get(p, "controller")
    if family == "sta":
        rho = 0.5 if p.get("rho") is None else float(p["rho"])
        return SuperTwisting(_gain(p, "k1", "c1", math.sqrt(Delta), LEVANT_C1), _gain(p, "k2", "c2", Delta, K2_FACTOR),
                             rho)
    if family == "fosmc":
        return FirstOrderSMC(_gain(p, "M", "m", alpha, M_FACTOR))
    if family == "pfsm":
        return PowerFractional(float(_get(p, "beta") if p.get("beta") is not None else 1.0),
                               1.0 / 3.0 if p.get("rho") is None else float(p["rho"]))
    raise ValueError(f"controller must be sta, fosmc or pfsm, got {family!r}")


def build_point(p: Mapping, compute=("simulate", "hb"), where: str = "point") -> dict:
    """Loop, controller, disturbance and derived columns of a point (``ValueError`` naming
    ``where`` on bad parameters; every value is first checked against its parameter's type and range,
    :func:`~chatter_gym.sweep.schema.check_params`: ``disturbed: 'no'`` is an error, not ``True``)."""
    try:
        check_params(p, where or "point")
        alpha, Omega, Delta = _bounds(p)
        loop, ctrl = _loop(p), _controller(p, alpha, Delta)
        dist = Disturbance(alpha, Omega) if bool(_get(p, "disturbed")) else None
        if "oracle" in compute and (p.get("plant_num") is not None or p.get("actuator_num") is not None
                                    or _get(p, "plant") != "integrator" or _get(p, "actuator_order") != 2):
            raise ValueError("oracle: only paper 000's loop (plant integrator, actuator_order 2) is an env condition")
        if "oracle" in compute:
            oracle_request_of(p)  # validates the budget and the episode arguments
    except ValueError as e:
        raise ValueError(f"{where}: {e}" if where else str(e)) from None
    derived = {"delta": alpha, "Omega_value": Omega, "Delta": Delta, "k1": getattr(ctrl, "k1", None),
               "k2": getattr(ctrl, "k2", None), "M": getattr(ctrl, "M", None)}
    return {"loop": loop, "controller": ctrl, "disturbance": dist, "derived": derived}


def _simulate(b: dict, p: Mapping) -> dict:
    from ..reproduce.cells import SimSpec
    from ..reproduce.runner import run_limsup
    from ..sim import simulate, step_size

    if b["disturbance"] is None:
        dt = step_size(b["loop"]) * float(_get(p, "dt_factor"))
        r = simulate(b["loop"], b["controller"], dt=dt, max_windows=int(_get(p, "max_windows")))
        return {"sim_amplitude": r.amplitude, "sim_frequency": r.frequency, "sim_power": r.power,
                "sim_oscillating": r.oscillating, "sim_steady": r.steady, "sim_diverged": r.diverged,
                "sim_dt": r.dt}
    spec = SimSpec(b["loop"], b["controller"], b["disturbance"], kind="limsup", dt_factor=float(_get(p, "dt_factor")))
    r = run_limsup([spec], windows=int(_get(p, "windows")))[0]
    return {"sim_amplitude": r.amplitude, "sim_frequency": r.frequency, "sim_power": r.power,
            "sim_oscillating": bool(r.frequency > 0), "sim_steady": None, "sim_diverged": not math.isfinite(r.amplitude),
            "sim_dt": r.dt, "sim_window_min": r.window_min}


def _hb(b: dict, p: Mapping) -> dict:
    from ..hb import harmonic_balance

    res = harmonic_balance(b["loop"], b["controller"], constant=str(_get(p, "hb_constant")))
    s = res.predicted()
    nan = math.nan
    return {"hb_amplitude": s.amplitude if s else nan, "hb_frequency": s.frequency if s else nan,
            "hb_power": s.power if s else nan, "hb_stable": bool(s.stable) if s else None,
            "hb_solutions": len(res.solutions)}


def oracle_request_of(params: Mapping) -> tuple[str, dict]:
    """The oracle request of a point: ``(key, payload)`` of :func:`baselines.oracle.oracle_request`
    (``oracle_budget``: a mapping of :class:`baselines.oracle.OracleBudget` fields)."""
    from baselines.oracle import OracleBudget, oracle_request

    alpha, Omega, _ = _bounds(params)
    cond = {"mu": float(_get(params, "mu")), "alpha": alpha, "Omega": Omega}
    budget = params.get("oracle_budget")
    if budget is not None and not isinstance(budget, Mapping):
        raise ValueError(f"oracle_budget must be a mapping of OracleBudget fields, got {budget!r}")
    try:
        budget = OracleBudget(**dict(budget or {}))
    except (TypeError, ValueError) as e:
        raise ValueError(f"oracle_budget: {e}") from None
    return oracle_request(cond, env_kwargs={"max_episode_steps": int(_get(params, "max_episode_steps"))},
                          seed=int(_get(params, "seed")), n_episodes=int(_get(params, "n_episodes")), budget=budget)


def _oracle(request: tuple[str, dict] | None, p: Mapping) -> dict:
    from baselines.oracle import compute_oracle

    data = compute_oracle(*(request or oracle_request_of(p)))
    return {"oracle_controller": data["controller"], "oracle_reward": data["reward"], "oracle_c1": data["c1"],
            "oracle_c2": data["c2"], "oracle_m": data["m"], "oracle_record": data}


def _rel(hb: float, sim: float) -> float:
    return hb / sim - 1.0 if math.isfinite(hb) and math.isfinite(sim) and sim != 0 else math.nan


def compute_point(params: Mapping, compute, oracle_request: tuple[str, dict] | None = None) -> dict:
    """Every requested quantity of one point (see the module docstring); derived columns included."""
    b = build_point(params, compute)
    out = dict(b["derived"])
    if "simulate" in compute:
        out.update(_simulate(b, params))
    if "hb" in compute:
        out.update(_hb(b, params))
    if "simulate" in compute and "hb" in compute:
        for q in ("amplitude", "frequency", "power"):
            out[f"err_{q}"] = _rel(out[f"hb_{q}"], out[f"sim_{q}"])
    if "oracle" in compute:
        out.update(_oracle(oracle_request, params))
    return out
