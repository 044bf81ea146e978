"""The realisation's own tf2ss and balancing give scipy's numbers bit for bit (they replace
``scipy.signal.tf2ss`` and ``scipy.linalg.matrix_balance`` in the hot path of env resets)."""

import warnings

import numpy as np
import pytest
from scipy import linalg, signal

from chatter_gym.params import Loop
from chatter_gym.sim import realization


def _scipy_ss(num, den):
    A, B, C, D = signal.tf2ss(np.asarray(num), np.asarray(den))
    return (np.atleast_2d(A).astype(float), np.asarray(B, float).reshape(-1), np.asarray(C, float).reshape(-1),
            float(np.asarray(D).reshape(-1)[0]))


def _same(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()  # bits: -0.0 differs from 0.0


def _random_tfs(n=400, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        K = int(rng.integers(2, 6))
        M = int(rng.integers(1, K + 1))
        den = tuple(float(x) for x in rng.choice([-1, 1], K) * 10.0 ** rng.uniform(-6, 6, K))
        num = rng.choice([-1, 1], M) * 10.0 ** rng.uniform(-6, 6, M)
        num[rng.random(M) < 0.2] = 0.0
        if num[0] == 0.0:
            num[0] = 1.0
        yield tuple(float(x) for x in num), den
    for mu in np.exp(rng.uniform(np.log(1e-5), np.log(10.0), 300)):
        yield (1.0,), (float(mu) * float(mu), 2.0 * float(mu), 1.0)  # the paper-000 actuator
    yield (1.0,), (1.0, 0.0)  # its plant
    yield (2.0, 0.0), (1.0, 3.0)  # biproper, zero coefficients (signed zeros in C)


def _random_loops(n, rng, tf_seed):
    """Loops of random plants (strictly proper) and actuators drawn from :func:`_random_tfs`."""
    tfs = list(_random_tfs(seed=tf_seed))
    for _ in range(n):
        pn, pd = tfs[rng.integers(len(tfs))]
        an, ad = tfs[rng.integers(len(tfs))]
        pn = pn[len(pn) - len(pd) + 1:] if len(pn) >= len(pd) else pn  # a strictly proper plant
        if not pn:
            continue
        try:
            yield Loop.from_coefficients(pn, pd, an, ad), (pn, pd, an, ad)
        except ValueError:  # e.g. a plant whose numerator is all zeros after the cut
            continue


@pytest.mark.parametrize("seed", [0, 1])
def test_canonical_form_is_scipys_tf2ss_bit_for_bit(seed):
    for num, den in _random_tfs(seed=seed):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = _scipy_ss(num, den)
        got = realization._canonical(num, den)
        if got is None:  # scipy trims a tiny leading coefficient here: the scipy path is used
            assert abs(num[0] / den[0]) <= 1e-14
            continue
        assert all(_same(g, r) for g, r in zip(got, ref)), (num, den)


def test_balancing_is_matrix_balance_bit_for_bit():
    rng = np.random.default_rng(3)
    mats = [realization.realize(Loop.second_order_actuator(float(mu))).T for mu in 10.0 ** rng.uniform(-5, 1, 50)]
    for n in (1, 2, 3, 5):
        for _ in range(50):
            A = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-8, 8, (n, n))
            A[rng.random((n, n)) < 0.3] = 0.0
            mats.append(A)
    for A in mats:
        _, (ref, _) = linalg.matrix_balance(A, permute=False, separate=True)
        assert _same(realization._balancing(A), ref)


def test_realize_of_the_paper_loop_is_unchanged():
    """Pinned numbers of one realisation, signed zeros included (those of the scipy route before
    it was replaced: a change here would change every trajectory)."""
    r = realization.realize(Loop.second_order_actuator(0.0123))
    A = [[-162.60162601626016, -25.819617952277085, 0.0], [256.0, 0.0, 0.0], [0.0, 206.55694361821668, 0.0]]
    assert r.A.tolist() == A and np.signbit(r.A).tolist() == [[True, True, False], [False] * 3, [False] * 3]
    assert r.Bu.tolist() == [0.125, 0.0, 0.0] and r.Bf.tolist() == [0.0, 0.0, 1.0] and r.C.tolist() == [0.0, 0.0, 1.0]
    assert r.Cu.tolist() == [0.0, 206.55694361821668, 0.0] and r.Du == 0.0
    assert np.diag(r.T).tolist() == [8.0, 0.03125, 1.0] and not np.signbit(r.Bu).any()


def test_realize_is_the_array_route_bit_for_bit():
    """realize's Python-float route (every env reset and orbit pays a realisation) against the numpy
    route it replaced (_realize_arrays: np.outer, matmuls by the diagonal scaling), signed zeros
    included, on random loops of the functions above; a static actuator takes the array route."""
    rng = np.random.default_rng(5)
    tested = 0
    for loop, (pn, pd, an, ad) in _random_loops(1500, rng, 0):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            got, ref = realization.realize(loop), realization._realize_arrays(loop)
        for field in ("A", "Bu", "Bf", "C", "Cu", "T"):
            assert _same(getattr(got, field), getattr(ref, field)), (field, pn, pd, an, ad)
        assert (got.Du, got.n_actuator, got.n_plant) == (ref.Du, ref.n_actuator, ref.n_plant)
        tested += 1
    assert tested > 1000
    static = Loop.from_coefficients((1.0,), (1.0, 2.0), (3.0,), (1.0,))
    assert realization.realize(static).n_actuator == 0 and _same(realization.realize(static).A, [[-2.0]])


def test_state_from_sigma_is_the_linalg_route_bit_for_bit():
    """state_from_sigma and C_canonical divide by the diagonal balancing instead of calling LAPACK
    (np.linalg.inv, np.linalg.solve: every env reset paid both); the same bits, signed zeros
    included, on random loops (one- and many-state plants) and initial outputs of both signs and 0."""
    rng = np.random.default_rng(11)
    tested = 0
    for loop, (pn, pd, an, ad) in _random_loops(1500, rng, 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = realization.realize(loop)
        Cc = r.C @ np.linalg.inv(r.T)
        assert _same(r.C_canonical, Cc), (pn, pd, an, ad)
        for sigma0 in (0.0, -0.0, 1.0, -3.7e-4, float(10.0 ** rng.uniform(-8, 8))):
            Cp = Cc[r.n_actuator:]
            x = np.zeros(r.n)
            x[r.n_actuator:] = Cp * sigma0 / float(Cp @ Cp)
            with np.errstate(all="ignore"):  # an all-zero output row divides 0 by 0 on both routes
                ref = np.linalg.solve(r.T, x)
                got = r.state_from_sigma(sigma0)
            assert _same(got, ref) or (np.isnan(ref).all() and np.isnan(got).all()), (sigma0, pn, pd, an, ad)
        tested += r.n_plant == 1
    assert tested > 100  # loops with the one-division route (the others run LAPACK's solve)
