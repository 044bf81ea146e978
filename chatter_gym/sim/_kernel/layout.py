"""Layout of the kernel's arrays: columns of the controller and metrics arrays, rows of the
per-loop work array, and the kernel's fixed limits (shared by all kernel modules)."""

from __future__ import annotations

import math

# columns of the controller parameter array: the controller encoding defines them
from ..controllers import C_B, C_EPS, C_K1, C_K2, C_M, C_MSUB, C_RHO, N_CTRL  # noqa: E402,F401

# columns of the metrics array
(M_NUP, M_TFIRST, M_TLAST, M_Q, M_SUP, M_MAX, M_MIN, M_HSUM, M_HCNT, M_R, M_TR0, M_NEV,
 M_ZENO, M_DIVERGED, M_TDIV, M_TEND) = range(16)
N_METRICS = 16
#: names of the metric columns, in column order (the raw measurements handed to sim.metrics)
METRIC_COLUMNS = ("n_up", "t_first", "t_last", "q", "sup", "max", "min", "harmonic_sum", "harmonic_count", "r",
                  "t_window_start", "n_events", "zeno", "diverged", "t_diverged", "t_end")
# columns of the marker memory (persists across calls, as the state does)
K_TMARK, K_TPREV = 0, 1

# Rows of the per-loop work array W (one 2-D array instead of many 1-D ones: every array passed
# to or bound in a jitted function costs reference counting, which dominated the step time).
R_Z, R_FA, R_ZB, R_FB, R_K2, R_K3, R_K4, R_TMP, R_K1, R_Y, R_ZC, R_FC = range(12)
N_ROWS = 12
# components of a state row beyond the linear state X (n) : v, Q, R, S, Cc
N_EXTRA = 5

_MAX_EVENTS_PER_STEP = 24
_MAX_NEWTON = 12
_RESYNC = 64  # fast path: recompute the disturbance phase directly every _RESYNC steps
_TWO_PI = 2.0 * math.pi
