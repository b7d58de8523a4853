"""The deprecated dense simplex (setmembership.lp.dense) against HiGHS, while it exists.

The estimators' centres no longer use it (they use setmembership.lp.centre, tested in
test_lp_centre.py); these tests keep the module honest until it is removed.
"""

import warnings

import numpy as np
import pytest

from setmembership import ExactPolytopeEstimator

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from setmembership.lp import dense as _small_lp
from setmembership.lp.highs import chebyshev_lp, linprog, row_norms, tiebreak_lp


def highs(c, A, b):
    """max c'x s.t. A x <= b by HiGHS: (status, value)."""
    res = linprog(-c, A_ub=A, b_ub=b, bounds=[(None, None)] * A.shape[1], method="highs")
    status = {0: "optimal", 2: "infeasible", 3: "unbounded"}.get(res.status, "failed")
    return status, (-res.fun if res.status == 0 else None)


def check_against_highs(c, A, b):
    mine = _small_lp.solve(c, A, b)
    status, value = highs(c, A, b)
    assert mine.status == status, (mine, status)
    assert mine.certified, mine.checks
    if status == "optimal":
        assert abs(mine.value - value) <= 1e-8 * (1 + abs(value))
        assert (A @ mine.x - b <= 1e-9 * (1 + np.abs(b) + np.abs(A) @ np.abs(mine.x))).all()
        # the multipliers are a dual certificate: A'lam = c, lam >= 0, b'lam = value
        np.testing.assert_allclose(A.T @ mine.lam, c, atol=1e-9 * (1 + np.abs(c).max()))
        assert (mine.lam >= 0).all() and abs(b @ mine.lam - mine.value) <= 1e-8 * (1 + abs(value))
    if status == "unbounded":
        assert c @ mine.ray > 0 and (A @ mine.ray <= 1e-12 * np.abs(mine.ray).max() * np.abs(A).sum(1)).all()
    return mine


@pytest.mark.parametrize("seed", range(40))
def test_random_lps_agree_with_highs(seed):
    rng = np.random.default_rng(seed)
    m, n = int(rng.integers(3, 120)), int(rng.integers(1, 10))
    A = rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-2, 2, size=(m, 1))
    x0 = rng.normal(size=n)
    b = A @ x0 + rng.uniform(0, 1, m)
    c = rng.normal(size=n)
    check_against_highs(c, A, b)


@pytest.mark.parametrize("seed", range(10))
def test_degenerate_lps(seed):
    """Many rows through the optimal vertex (and duplicated rows): a certified optimum, HiGHS' value."""
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(2, 7))
    xs = rng.normal(size=n)
    # rows active at xs: positive combinations of n base normals (the optimum for c = sum of them)
    base = rng.normal(size=(n, n))
    mix = rng.uniform(0, 1, size=(3 * n, n))
    A = np.vstack([base, mix @ base, base[:2], rng.normal(size=(20, n))])
    b = A @ xs
    b[-20:] += rng.uniform(0.1, 1, 20)
    c = base.sum(axis=0) + 0.0
    mine = check_against_highs(c, A, b)
    assert np.abs(mine.x - xs).max() <= 1e-8 * (1 + np.abs(xs).max()) or mine.unique is not True


def test_cube_with_a_diagonal_objective_and_tied_corners():
    n = 6
    A = np.vstack([np.eye(n), -np.eye(n), np.ones((1, n)), -np.ones((1, n))])
    b = np.r_[np.ones(2 * n), 2.0, 2.0]
    for c in (np.ones(n), np.r_[1.0, np.zeros(n - 1)], np.zeros(n)):
        check_against_highs(c, A, b)


@pytest.mark.parametrize("seed", range(8))
def test_unbounded_lps(seed):
    rng = np.random.default_rng(200 + seed)
    n = int(rng.integers(2, 6))
    A = rng.normal(size=(n - 1, n))
    b = rng.uniform(0, 1, n - 1)
    c = rng.normal(size=n)
    mine = check_against_highs(c, A, b)
    assert mine.status == "unbounded"


@pytest.mark.parametrize("seed", range(8))
def test_infeasible_lps(seed):
    rng = np.random.default_rng(300 + seed)
    n = int(rng.integers(1, 6))
    a = rng.normal(size=(1, n))
    A = np.vstack([a, -a, rng.normal(size=(5, n))])
    b = np.r_[-1.0, -1.0, rng.uniform(0, 1, 5)]  # a'x <= -1 and a'x >= 1
    mine = check_against_highs(rng.normal(size=n), A, b)
    assert mine.status == "infeasible"


@pytest.mark.parametrize("width", [1e-3, 1e-6, 1e-9])
def test_thin_sets_chebyshev_radius(width):
    """A slab thin in one rotated direction: the radius is half the width, as HiGHS says."""
    rng = np.random.default_rng(4)
    n = 4
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    A = np.vstack([Q, -Q])
    b = np.r_[1.0, 1.0, 1.0, 0.5 * width, 1.0, 1.0, 1.0, 0.5 * width]
    An, bn = A / row_norms(A)[:, None], b / row_norms(A)
    res, x, r = _small_lp.chebyshev(An, bn, np.zeros(n))
    assert res.certified
    ref = chebyshev_lp(An, bn)
    assert abs(r - 0.5 * width) <= 1e-12 + 1e-9 * width
    assert abs(r - ref.value) <= 1e-10


def test_uniqueness_is_decided_or_left_open():
    # triangle: unique centre
    A = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 1.0]])
    b = np.array([0.0, 0.0, 1.0])
    An, bn = A / row_norms(A)[:, None], b / row_norms(A)
    res, x, r = _small_lp.chebyshev(An, bn, np.array([0.2, 0.2]))
    assert res.certified and res.unique is True
    # a long rectangle: every centre on a segment, certainly not unique
    A = np.vstack([np.eye(2), -np.eye(2)])
    b = np.array([2.0, 1.0, 2.0, 1.0])
    res, x, r = _small_lp.chebyshev(A, b, np.array([0.3, 0.1]))
    assert res.certified and res.unique is False and abs(r - 1.0) < 1e-14
    # the square: the centre is unique but four rows are active at it (undecided here)
    b = np.ones(4)
    res, x, r = _small_lp.chebyshev(A, b, np.array([0.3, 0.1]))
    assert res.certified and res.unique in (None, True)
    np.testing.assert_allclose(x, 0.0, atol=1e-14)


def test_tiebreak_matches_highs_on_the_rectangle():
    A = np.vstack([np.eye(2), -np.eye(2)])
    b = np.array([2.0, 1.0, 2.0, 1.0])
    ref = np.array([5.0, 0.3])
    out = _small_lp.tiebroken_centre(A, b, np.zeros(2), ref)
    assert out is not None
    r1 = 1.0
    h = tiebreak_lp(A, b, r1, ref)
    np.testing.assert_allclose(out[0], h.x[:2], atol=1e-9)
    assert abs(out[0][0] - 1.0) < 1e-5 and out[1] > 0.99


def test_iteration_limit_is_reported_and_not_certified():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(40, 4))
    b = A @ rng.normal(size=4) + 1.0
    res = _small_lp.maximise(rng.normal(size=4), A, b, np.linalg.lstsq(A, b - 1.0, rcond=None)[0], max_iter=1)
    assert res.status == "iteration limit" and not res.certified


def _exact_with_strips(n, N, seed):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-0.5, 0.5, n)
    Phi = rng.normal(size=(N, n))
    y = Phi @ theta + rng.uniform(-0.1, 0.1, N)
    est = ExactPolytopeEstimator.from_box(-np.ones(n), np.ones(n), on_inconsistent="status")
    est.update_batch(Phi, y, 0.1)
    return est, theta


@pytest.mark.parametrize("n,N,seed", [(2, 30, 10), (3, 60, 11), (4, 300, 12), (6, 80, 13)])
def test_compiled_centre_is_the_composition_of_the_two_lps(n, N, seed):
    """centre_kernel (both stages in one call) against chebyshev() then tiebreak() and the same decisions."""
    est, theta = _exact_with_strips(n, N, seed)
    A, b = est.facets
    nr = row_norms(A)
    An, bn = A / nr[:, None], b / nr
    x0 = est.center
    for ref in (theta, theta + 1.0, x0):
        res1, x1, r1 = _small_lp.chebyshev(An, bn, x0)
        assert res1.certified and r1 > 0
        for shortcut in (True, False):
            out = _small_lp.tiebroken_centre(An, bn, x0, ref, unique_shortcut=shortcut)
            if shortcut and res1.unique:
                expected = x1
            else:
                if shortcut and res1.unique is None:
                    assert out is None
                    continue
                res2, x2 = _small_lp.tiebreak(An, bn, r1, ref, x1)
                if not (res2.certified and res2.unique):
                    assert out is None
                    continue
                expected = x2 if (bn - An @ x2).min() >= min(r1, 0.0) - 1e-9 * (1 + np.abs(x2).max()) else x1
            assert out is not None
            np.testing.assert_allclose(out[0], expected, rtol=0, atol=1e-12 * (1 + np.abs(expected).max()))
