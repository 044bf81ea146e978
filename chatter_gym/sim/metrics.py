r"""Chattering metrics from the kernel's streamed measurements.

Definitions (all over the measurement window, after the transient has been discarded):

``amplitude``
    :math:`\sup|\sigma|`, the papers' "accuracy" (grid points plus Hermite-interpolated extrema).
``half_peak_to_peak``
    :math:`(\max\sigma - \min\sigma)/2`.
``frequency``
    :math:`2\pi n / (t_n - t_0)` from the first and last of :math:`n+1` up markers (upward zero
    crossings of :math:`\sigma`; for a relay with hysteresis or a boundary layer, the switching into
    the mode :math:`+1`), located as every event is (``event_rtol``), so whole periods only.
``power``
    :math:`\frac{1}{t_n - t_0}\int_{t_0}^{t_n}\dot\sigma^2\,dt`, the time average over whole periods.
``power_window``
    the same average over the whole window (whole disturbance periods when :math:`F \ne 0`).
``first_harmonic``
    mean over the window's periods of :math:`\frac{2}{T}\left|\int_{T}\sigma e^{-j2\pi t/T}dt\right|`.
``power_first_harmonic``
    :math:`A_1^2\omega^2/2`, eq. (10) of ``perez-ventura-fridman`` with the measured first harmonic.

A loop with fewer than two up markers in the window is reported as not oscillating:
frequency 0, first harmonic 0, and ``power`` falls back to ``power_window``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["chattering_metrics", "METRIC_KEYS"]

METRIC_KEYS = ("amplitude", "half_peak_to_peak", "first_harmonic", "frequency", "power",
               "power_first_harmonic", "power_window")


def chattering_metrics(raw: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Turn the kernel's raw measurements (one array per column, named as in
    :meth:`~chatter_gym.sim.LoopBatch.advance`'s ``raw`` mapping) into named metric arrays."""
    nup = raw["n_up"]
    span = raw["t_last"] - raw["t_first"]
    osc = (nup >= 2) & np.isfinite(span) & (span > 0)
    wspan = raw["t_end"] - raw["t_window_start"]
    # each quotient only where its denominator is valid, 0 (or power_window) elsewhere: the same
    # divisions as masking the denominator, fewer small-array calls (this runs once per advance)
    power_window = np.divide(raw["r"], wspan, out=np.zeros_like(wspan), where=wspan > 0)
    frequency = np.divide(2 * np.pi * (nup - 1), span, out=np.zeros_like(span), where=osc)
    power = np.divide(raw["q"], span, out=power_window.copy(), where=osc)
    hcnt = raw["harmonic_count"]
    first = np.divide(raw["harmonic_sum"], hcnt, out=np.zeros_like(hcnt), where=hcnt > 0)
    amp = raw["sup"]
    hp2p = np.where(np.isfinite(raw["max"]) & np.isfinite(raw["min"]), 0.5 * (raw["max"] - raw["min"]), 0.0)
    return {
        "amplitude": amp,
        "half_peak_to_peak": hp2p,
        "first_harmonic": first,
        "frequency": frequency,
        "power": power,
        "power_first_harmonic": 0.5 * first ** 2 * frequency ** 2,
        "power_window": power_window,
        "oscillating": osc,
        "n_periods": np.where(osc, nup - 1, 0).astype(np.int64),
        "events": raw["n_events"].astype(np.int64),
        "zeno_steps": raw["zeno"].astype(np.int64),
        "t_window_start": raw["t_window_start"],
        "t_end": raw["t_end"],
    }
