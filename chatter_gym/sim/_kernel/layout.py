"""Layout of the kernel's arrays: columns of the controller and metrics arrays, rows of the
per-loop work array, and the kernel's fixed limits (shared by all kernel modules)."""

from __future__ import annotations

import math

import numpy as np

# columns of the controller parameter array: the controller encoding defines them
from ..controllers import C_B, C_EPS, C_K1, C_K2, C_M, C_MSUB, C_RHO, INTEGRAL_TOL, N_CTRL  # noqa: F401

# The coefficients of a 3-state loop as one tuple of scalars (field._coefficients3), read by the
# scalar paths: A (9, row-major) from T_A, Bu, Bf and C (3 each) from T_BU, T_BF, T_C, then the
# controller's M, eps, k1, rho, k2.
T_A, T_BU, T_BF, T_C = 0, 9, 12, 15
T_M, T_EPS, T_K1, T_RHO, T_K2 = 18, 19, 20, 21, 22
N_T3 = 23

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
# The rows are numpy integers, not Python ints: numba compiles a function called from compiled code
# once per distinct *literal* argument (a Python int or bool constant), so a row constant passed to a
# non-inlined function (_advance, _copy_row, ...) would compile it again for every row it is given.
R_Z, R_FA, R_ZB, R_FB, R_K2, R_K3, R_K4, R_TMP, R_K1, R_Y, R_ZC, R_FC = (np.int64(r) for r in range(12))
N_ROWS = 12
#: constant arguments of non-inlined kernel functions, typed as their variables are (see the rows)
ZERO, ONE, FALSE, TRUE = np.int64(0), np.int64(1), np.bool_(False), np.bool_(True)
# Components of a state row after the linear state X (n of them), at column n + E_*: the STA
# integrator v, then the accumulators Q (whole periods), R (window), S and Cc (first harmonic).
E_V, E_Q, E_R, E_S, E_C = range(5)
N_EXTRA = 5
# Bits of the mask of active accumulators (``acc``).
ACC_Q, ACC_R, ACC_H = 1, 2, 4
# What a fast path returns: it reached its stop, the next step needs the careful handler, or the
# next step diverged.
STATUS_REACHED, STATUS_CAREFUL, STATUS_DIVERGED = 0, 1, 2

_MAX_EVENTS_PER_STEP = 24  # more events in one grid step: Zeno-like switching, the mode is frozen
_MAX_NEWTON = 12
_RESYNC = 64  # fast paths: the disturbance's and the harmonic's phases directly every _RESYNC steps
_TWO_PI = 2.0 * math.pi
#: ``tmark`` before the first up marker (any test against it uses NO_MARK_BELOW)
NO_MARK, NO_MARK_BELOW = -1e300, -1e299
#: the measurement starts at the first grid point at or after t_meas, up to this many steps' rounding
GRID_SNAP = 1e-9
#: a sub-step longer than LONG_STEP grid steps (a merged one) gets twice the stretch substeps
LONG_STEP = 1.01
#: near an event with |sigma|^rho, a grid point closer than MERGE_FRACTION h merges two steps
MERGE_FRACTION = 0.5
#: Newton on the event time stops when the update is below NEWTON_RTOL H + NEWTON_ATOL |t|
NEWTON_RTOL, NEWTON_ATOL = 1e-13, 2e-16
#: in a smooth mode, Newton's last update is a move along the rate when it is below MOVE_MAX H (and
#: the move's miss below Newton's tolerance): at an inflection of g the cubic term then bounds the miss
MOVE_MAX = 1e-4
#: a dip of the event function that stays above DIP_RTOL max(g_a, g_b) was no double crossing
DIP_RTOL = 1e-9
#: on the Hermite cubic in x = (t - t_a)/H: the extremum in closed form (by bisection to CUBIC_XTOL
#: where rounding puts it outside [0, 1]), the root by safeguarded Newton to CUBIC_ROOT_XTOL, two
#: ulps of x near 1 (iteration caps _MAX_BISECTIONS, _MAX_CUBIC_NEWTON)
CUBIC_XTOL, CUBIC_ROOT_XTOL = 1e-15, 4.4e-16
_MAX_BISECTIONS, _MAX_CUBIC_NEWTON = 60, 80
