"""PooledParallelotopeEstimator: the kernel against the numpy reference, the protocol, soundness."""

import pickle

import numpy as np
import pytest
from reference import ref_pooled_run

from setmembership import InconsistentDataError, ParallelotopeEstimator, PooledParallelotopeEstimator, Status
from setmembership.identification import ESTIMATORS, fit_estimators


def _data(n=4, m=200, seed=0, gamma=0.1):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-1, 1, n)
    Phi = rng.standard_normal((m, n))
    y = Phi @ theta + rng.uniform(-gamma, gamma, m)
    return theta, Phi, y, gamma


@pytest.mark.parametrize("seed, n, keep", [(0, 3, 2), (1, 4, 6), (2, 6, 12)])
def test_pool_matches_numpy_reference(seed, n, keep):
    theta, Phi, y, g = _data(n, 150, seed)
    lo, hi = -5 * np.ones(n), 5 * np.ones(n)
    est = PooledParallelotopeEstimator.from_box(lo, hi, keep=keep)
    est.update_batch(Phi, y, g)
    idx, bnds = ref_pooled_run(lo, hi, Phi, y, g, keep)
    S, p, q = est.pool
    assert S.shape[0] == idx.size == keep
    np.testing.assert_array_equal(S, Phi[idx])  # the same strips, in the same slots
    np.testing.assert_allclose(p, bnds[:, 0], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(q, bnds[:, 1], rtol=1e-7, atol=1e-9)


def test_parallelotope_part_is_the_parallelotope():
    theta, Phi, y, g = _data(5, 300, 3)
    a = PooledParallelotopeEstimator.from_box(-3 * np.ones(5), 3 * np.ones(5), keep=7)
    b = ParallelotopeEstimator.from_box(-3 * np.ones(5), 3 * np.ones(5))
    a.update_batch(Phi, y, g)
    b.update_batch(Phi, y, g)
    np.testing.assert_array_equal(a.rows, b.rows)
    np.testing.assert_array_equal(a.bounds[0], b.bounds[0])


def test_predictions_contain_truth_and_are_tighter():
    theta, Phi, y, g = _data(6, 400, 4)
    lo0, hi0 = -3 * np.ones(6), 3 * np.ones(6)
    a = PooledParallelotopeEstimator.from_box(lo0, hi0)
    b = ParallelotopeEstimator.from_box(lo0, hi0)
    st = a.update_batch(Phi, y, g)
    b.update_batch(Phi, y, g)
    assert not (st == Status.INCONSISTENT).any()
    assert a.contains(theta)
    T = np.random.default_rng(9).standard_normal((30, 6))
    lo, hi = a.predict_interval(T)
    plo, phi_ = b.predict_interval(T)
    t = T @ theta
    assert ((lo <= t) & (t <= hi)).all()
    assert ((lo >= plo) & (hi <= phi_)).all() and np.median((hi - lo) / (phi_ - plo)) < 0.9
    hlo, hhi = a.interval_hull()
    assert ((hlo <= theta) & (theta <= hhi)).all()
    x, r = a.chebyshev_center()
    assert a.contains(x)


def test_validation_names_argument_and_keeps_state():
    theta, Phi, y, g = _data(3, 50, 5)
    est = PooledParallelotopeEstimator.from_box(-2 * np.ones(3), 2 * np.ones(3), keep=4)
    est.update_batch(Phi, y, g)
    before = est.halfspaces(), est.counts
    bad = Phi[:5].copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="Phi"):
        est.update_batch(bad, y[:5], g)
    with pytest.raises(ValueError, match="bound"):
        est.update(Phi[0], y[0], -1.0)
    with pytest.raises(ValueError, match="phi"):
        est.update(np.ones(4), 0.0, 1.0)
    after = est.halfspaces(), est.counts
    np.testing.assert_array_equal(before[0][0], after[0][0])
    np.testing.assert_array_equal(before[0][1], after[0][1])
    assert before[1] == after[1]
    for keep in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="keep"):
            PooledParallelotopeEstimator.from_box(-np.ones(3), np.ones(3), keep=keep)
    with pytest.raises(ValueError, match="drift"):
        est.predict(0.1)
    with pytest.raises(TypeError, match="compiled"):
        est.loop_state()


def test_inconsistent_policies():
    lo, hi = -np.ones(2), np.ones(2)
    est = PooledParallelotopeEstimator.from_box(lo, hi, keep=2)
    est.update(np.array([1.0, 0.0]), 0.5, 0.1)
    snap = est.halfspaces()
    with pytest.raises(InconsistentDataError):
        est.update(np.array([1.0, 0.0]), -0.5, 0.1)
    np.testing.assert_array_equal(est.halfspaces()[1], snap[1])
    est.on_inconsistent = "status"
    assert est.update(np.array([1.0, 0.0]), -0.5, 0.1) == Status.INCONSISTENT
    assert est.counts[Status.INCONSISTENT] == 1
    est.on_inconsistent = "reset"
    assert est.update(np.array([1.0, 0.0]), -0.5, 0.1) == Status.RESET
    assert est.n_kept == 1  # the prior again, then the strip


def test_copy_pickle_reset():
    theta, Phi, y, g = _data(4, 120, 6)
    est = PooledParallelotopeEstimator.from_box(-2 * np.ones(4), 2 * np.ones(4), keep=5)
    est.update_batch(Phi, y, g)
    T = np.random.default_rng(1).standard_normal((5, 4))
    ref = est.predict_interval(T)
    for other in (est.copy(), pickle.loads(pickle.dumps(est))):
        np.testing.assert_allclose(other.predict_interval(T), ref, rtol=1e-9)
        other.update_batch(Phi[:20] * 1.01, y[:20], g)
    np.testing.assert_allclose(est.predict_interval(T), ref, rtol=1e-9)
    est.reset()
    assert est.n_kept == 0
    np.testing.assert_allclose(est.interval_hull()[0], -2 * np.ones(4))


def test_identification_knows_pooled():
    assert "pooled" in ESTIMATORS
    theta, Phi, y, g = _data(4, 100, 7)
    ests, info = fit_estimators(Phi, y, np.full(100, g), -3 * np.ones(4), 3 * np.ones(4), ["pooled"])
    assert isinstance(ests["pooled"], PooledParallelotopeEstimator) and info["pooled"]["inconsistent"] == 0
