"""One control law (sim/_kernel/law.py): the 3-state scalar field the scalar paths run on gives the
generic right-hand side's numbers bit for bit, for every controller family, every mode, a carried
|sigma|^rho or none, and every accumulator mask; the recorded control is the law's."""

import numpy as np
import pytest

from chatter_gym import FirstOrderSMC, PowerFractional, SuperTwisting
from chatter_gym.sim._kernel import layout
from chatter_gym.sim._kernel.field import _coefficients3, _control, _field3, _o_dist, _rhs, pack_parameters
from chatter_gym.sim._kernel.law import control
from chatter_gym.sim._kernel.stretch3 import _rhs3
from chatter_gym.sim.controllers import controller_row

FAMILIES = {
    "sta": lambda g: SuperTwisting(g, 2.0 * g, rho=0.5),
    "sta rho 1/3": lambda g: SuperTwisting(g, 0.5 * g, rho=1 / 3),
    "pfsm": lambda g: PowerFractional(g, rho=0.7),
    "relay": lambda g: FirstOrderSMC(g),
    "hysteresis": lambda g: FirstOrderSMC(g, hysteresis=1e-3),
    "boundary layer": lambda g: FirstOrderSMC(g, boundary_layer=1e-2),
}


def _bits(*x):
    """The bit patterns of floats (NaN and the sign of 0 included)."""
    return list(np.array(x, dtype=np.float64).view(np.int64))


def _loop(rng, family):
    A = rng.normal(size=(3, 3)) * 10 ** rng.uniform(-1, 3, size=(3, 3))
    Bu, Bf, C = (rng.normal(size=3) for _ in range(3))
    ctrl = controller_row(FAMILIES[family](10 ** rng.uniform(-1, 1.5)))
    dist = np.array([rng.uniform(0, 2), rng.uniform(1, 30), rng.uniform(0, 6)])
    P = np.zeros(_o_dist(3) + 3)
    pack_parameters(A, Bu, Bf, C, np.zeros(3), 0.0, ctrl, dist, P, 3)
    return P


@pytest.mark.parametrize("family", FAMILIES)
def test_the_scalar_field_equals_the_generic_one_bit_for_bit(family):
    rng = np.random.default_rng(sorted(FAMILIES).index(family))
    W = np.zeros((layout.N_ROWS, 3 + layout.N_EXTRA))
    for _ in range(40):
        P = _loop(rng, family)
        cf = _coefficients3(P)
        z = rng.normal(size=4) * 10 ** rng.uniform(-8, 1)
        W[layout.R_Z, :4] = z
        t, F, tmark, tprev = rng.uniform(0, 5), rng.normal(), rng.uniform(-1, 0), rng.uniform(0.01, 1)
        for mode in ((-1, 0, 1) if family == "boundary layer" else (-1, 1)):  # mode 0: inside the layer
            for qv in (-1.0, abs(rng.normal())):
                for acc in range(8):
                    sig, dsig = _rhs(W, layout.R_Z, layout.R_K1, P, 3, t, F, mode, acc, tmark, tprev, qv)
                    d0, d1, d2, dv, s3, ds3 = _field3(z[0], z[1], z[2], z[3], F, mode, qv, cf)
                    assert _bits(s3, ds3) == _bits(sig, dsig)
                    assert _bits(d0, d1, d2, dv) == _bits(*W[layout.R_K1, :4])
                    row = (*z, 0.0, 0.0, 0.0, 0.0)
                    f, s3, ds3 = _rhs3(row, t, F, mode, acc, tmark, tprev, qv, cf)
                    assert _bits(s3, ds3) == _bits(sig, dsig)
                    if acc:
                        assert _bits(*f) == _bits(*W[layout.R_K1, :8])
                    else:  # the generic field leaves idle accumulator rates unwritten; the scalar one gives 0
                        assert _bits(*f) == _bits(*W[layout.R_K1, :4], 0.0, 0.0, 0.0, 0.0)
                u = _control(W, layout.R_Z, sig, P, 3, mode)
                assert _bits(u) == _bits(control(sig, z[3], mode, -1.0, cf[layout.T_M], cf[layout.T_EPS], cf[layout.T_K1],
                                    cf[layout.T_RHO]))


def test_the_coefficients_of_a_3_state_loop_are_read_through_their_names():
    rng = np.random.default_rng(5)
    P = _loop(rng, "sta")
    cf = _coefficients3(P)
    assert len(cf) == layout.N_T3
    assert list(cf[layout.T_A:layout.T_A + 9]) == list(P[:9])
    assert list(cf[layout.T_BU:layout.T_BU + 3]) == list(P[9:12])
    assert list(cf[layout.T_BF:layout.T_BF + 3]) == list(P[12:15])
    assert list(cf[layout.T_C:layout.T_C + 3]) == list(P[15:18])
    ok = 9 + 4 * 3 + 1
    assert [cf[layout.T_M], cf[layout.T_EPS], cf[layout.T_K1], cf[layout.T_RHO], cf[layout.T_K2]] == \
        [P[ok + layout.C_M], P[ok + layout.C_EPS], P[ok + layout.C_K1], P[ok + layout.C_RHO], P[ok + layout.C_K2]]
