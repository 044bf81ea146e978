r"""Chattering metrics from the kernel's streamed measurements.

Definitions (all over the measurement window, after the transient has been discarded):

``amplitude``
    :math:`\sup|\sigma|`, the papers' "accuracy" (grid points plus Hermite-interpolated extrema).
``half_peak_to_peak``
    :math:`(\max\sigma - \min\sigma)/2`.
``frequency``
    :math:`2\pi n / (t_n - t_0)` from the first and last of :math:`n+1` up markers (upward zero
    crossings of :math:`\sigma`; for a relay with hysteresis or a boundary layer, the switching into
    the mode :math:`+1`), located to machine precision, so whole periods only.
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

import numpy as np

from . import kernel as K

__all__ = ["chattering_metrics", "METRIC_KEYS"]

METRIC_KEYS = ("amplitude", "half_peak_to_peak", "first_harmonic", "frequency", "power",
               "power_first_harmonic", "power_window")


def chattering_metrics(met: np.ndarray) -> dict[str, np.ndarray]:
    """Turn the kernel's raw ``(N, 16)`` measurement array into named metric arrays."""
    met = np.atleast_2d(met)
    nup = met[:, K.M_NUP]
    span = met[:, K.M_TLAST] - met[:, K.M_TFIRST]
    osc = (nup >= 2) & np.isfinite(span) & (span > 0)
    wspan = met[:, K.M_TEND] - met[:, K.M_TR0]
    with np.errstate(invalid="ignore", divide="ignore"):
        power_window = np.where(wspan > 0, met[:, K.M_R] / np.where(wspan > 0, wspan, 1.0), 0.0)
        safe_span = np.where(osc, span, 1.0)
        frequency = np.where(osc, 2 * np.pi * (nup - 1) / safe_span, 0.0)
        power = np.where(osc, met[:, K.M_Q] / safe_span, power_window)
        hcnt = met[:, K.M_HCNT]
        first = np.where(hcnt > 0, met[:, K.M_HSUM] / np.where(hcnt > 0, hcnt, 1.0), 0.0)
    amp = met[:, K.M_SUP]
    hp2p = np.where(np.isfinite(met[:, K.M_MAX]) & np.isfinite(met[:, K.M_MIN]),
                    0.5 * (met[:, K.M_MAX] - met[:, K.M_MIN]), 0.0)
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
        "events": met[:, K.M_NEV].astype(np.int64),
        "zeno_steps": met[:, K.M_ZENO].astype(np.int64),
        "t_window_start": met[:, K.M_TR0],
        "t_end": met[:, K.M_TEND],
    }
