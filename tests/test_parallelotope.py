"""ParallelotopeEstimator: the numba kernel against a numpy reference, soundness, the common interface."""

import pickle

import numpy as np
import pytest

from reference import ref_parallelotope_run
from setmembership import (Box, EllipsoidEstimator, ExactPolytopeEstimator, InconsistentDataError,
                           ParallelotopeEstimator, PolytopeEstimator, Status)

SOUND = (Status.UPDATED, Status.NO_INFORMATION, Status.UNRESOLVED)


def data(rng, n, N, bound=0.1, spread=0.0, edge=0, prior=10.0):
    scales = 10.0 ** rng.uniform(-spread / 2, spread / 2, size=n)
    theta = rng.uniform(-1, 1, size=n) * min(1.0, 0.5 * prior)
    Phi = rng.normal(size=(N, n)) * scales
    v = rng.uniform(-bound, bound, size=N)
    if edge:
        v[::edge] = bound
        v[1::edge] = -bound
    return theta, Phi, Phi @ theta + v


def box(n, b=10.0):
    return -b * np.ones(n), b * np.ones(n)


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_kernel_matches_the_zonotope_reference(n):
    rng = np.random.default_rng(n)
    theta, Phi, y = data(rng, n, 300)
    est = ParallelotopeEstimator.from_box(*box(n), inflation=0.0)
    codes = est.update_batch(Phi, y, 0.1)
    p, H, k = ref_parallelotope_run(*box(n), Phi, y, 0.1)
    assert int((codes == Status.UPDATED).sum()) == k
    np.testing.assert_allclose(est.center, p, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(np.abs(est.generators).sum(axis=1), np.abs(H).sum(axis=1), rtol=1e-7, atol=1e-12)
    lo, hi = est.interval_hull()
    np.testing.assert_allclose(0.5 * (hi - lo), np.abs(H).sum(axis=1), rtol=1e-7, atol=1e-12)
    assert abs(est.log_volume() - (n * np.log(2) + np.log(abs(np.linalg.det(H))))) < 1e-7


@pytest.mark.parametrize("n,spread,edge", [(2, 0, 0), (3, 0, 2), (4, 6, 3), (6, 10, 2), (5, 0, 1)])
def test_truth_inside_after_every_update(n, spread, edge):
    """Consistent data, noise partly exactly at the bound, badly scaled columns: never INCONSISTENT."""
    rng = np.random.default_rng(10 * n + edge)
    theta, Phi, y = data(rng, n, 400, spread=spread, edge=edge)
    est = ParallelotopeEstimator.from_box(*box(n, 100.0))
    for k in range(Phi.shape[0]):
        s = est.update(Phi[k], y[k], 0.1)
        assert s in SOUND
        assert est.contains(theta, tol=0.0), k
        lo, hi = est.interval_hull()
        assert (lo <= theta).all() and (theta <= hi).all()
    assert est.counts[Status.INCONSISTENT] == 0


def test_outer_bound_of_the_exact_set_and_tighter_than_the_ellipsoid():
    rng = np.random.default_rng(3)
    n = 4
    theta, Phi, y = data(rng, n, 500)
    par = ParallelotopeEstimator.from_box(*box(n))
    ell = EllipsoidEstimator.from_box(*box(n))
    poly = PolytopeEstimator(Box(*box(n)))
    for est in (par, ell, poly):
        est.update_batch(Phi, y, 0.1)
    pl, pu = poly.interval_hull()
    ql, qu = par.interval_hull()
    el, eu = ell.interval_hull()
    assert (ql <= pl + 1e-9).all() and (qu >= pu - 1e-9).all()
    assert np.median((qu - ql) / (eu - el)) < 1.0
    assert par.log_volume() < ell.log_volume()
    # every vertex of the exact set is inside the parallelotope
    exact = ExactPolytopeEstimator.from_box(*box(n))
    exact.update_batch(Phi, y, 0.1)
    for v in exact.vertices:
        assert par.contains(v, tol=1e-9)


def test_predict_interval_is_the_range_over_the_vertices():
    rng = np.random.default_rng(5)
    n = 3
    theta, Phi, y = data(rng, n, 60)
    est = ParallelotopeEstimator.from_box(*box(n))
    est.update_batch(Phi, y, 0.1)
    V = est.vertices()
    phi = rng.normal(size=n)
    lo, hi = est.predict_interval(phi)
    vals = V @ phi
    assert lo <= vals.min() <= lo + 1e-9 * (1 + abs(lo)) and hi - 1e-9 * (1 + abs(hi)) <= vals.max() <= hi
    L, U = est.predict_interval(Phi[:5])
    assert L.shape == (5,) and (L <= U).all()


def test_inconsistent_policies():
    n = 2
    phi = np.array([1.0, 0.0])
    est = ParallelotopeEstimator.from_box(*box(n))
    assert est.update(phi, 0.0, 0.1) == Status.UPDATED
    before = est.copy()
    with pytest.raises(InconsistentDataError) as err:
        est.update(phi, 5.0, 0.1)
    assert err.value.row == 0
    np.testing.assert_array_equal(est.bounds[0], before.bounds[0])
    # batch "raise": the whole call is rolled back, the error names the row
    with pytest.raises(InconsistentDataError) as err:
        est.update_batch(np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([0.0, 5.0]), 0.1)
    assert err.value.row == 1
    np.testing.assert_array_equal(est.rows, before.rows)
    np.testing.assert_array_equal(est.bounds[1], before.bounds[1])
    est.on_inconsistent = "status"
    assert est.update(phi, 5.0, 0.1) == Status.INCONSISTENT
    assert est.counts[Status.INCONSISTENT] == 1
    est.on_inconsistent = "reset"
    codes = est.update_batch(np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([0.0, 5.0]), 0.1)
    assert codes.tolist() == [Status.UPDATED, Status.RESET]
    assert est.contains([5.0, 7.0]) and not est.contains([0.0, 0.0])
    assert est.counts[Status.RESET] == 1
    with pytest.raises(ValueError, match="on_inconsistent"):
        est.on_inconsistent = "ignore"


def test_bad_input_names_the_argument_and_leaves_the_state():
    est = ParallelotopeEstimator.from_box(*box(3))
    est.update(np.array([1.0, 2.0, 3.0]), 0.5, 0.1)
    snap = est._state.copy()
    cases = [((np.array([1.0, np.nan, 0.0]), 0.0, 0.1), "phi"), ((np.ones(3), np.inf, 0.1), "y"),
             ((np.ones(3), 0.0, -1.0), "bound"), ((np.ones(2), 0.0, 0.1), "phi"),
             ((np.ones(3), "1", 0.1), "y"), ((np.ones(3), 0.0, True), "bound")]
    for args, name in cases:
        with pytest.raises(ValueError, match=name):
            est.update(*args)
        np.testing.assert_array_equal(est._state, snap)
    Phi = np.ones((3, 3))
    with pytest.raises(ValueError, match=r"bounds.*row 2"):
        est.update_batch(Phi, np.zeros(3), np.array([0.1, 0.1, 0.0]))
    with pytest.raises(ValueError, match="y must have length 3"):
        est.update_batch(Phi, np.zeros(2), 0.1)
    np.testing.assert_array_equal(est._state, snap)
    with pytest.raises(ValueError, match="lower"):
        ParallelotopeEstimator.from_box([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="inflation"):
        ParallelotopeEstimator.from_box([0.0], [1.0], inflation=0.1)


def test_copy_reset_pickle_and_centres():
    rng = np.random.default_rng(1)
    n = 4
    theta, Phi, y = data(rng, n, 100)
    est = ParallelotopeEstimator(Box(*box(n)), on_inconsistent="status")
    est.update_batch(Phi[:50], y[:50], 0.1)
    c = est.copy()
    back = pickle.loads(pickle.dumps(est))
    est.update_batch(Phi[50:], y[50:], 0.1)
    c.update_batch(Phi[50:], y[50:], 0.1)
    back.update_batch(Phi[50:], y[50:], 0.1)
    np.testing.assert_array_equal(c._state, est._state)
    np.testing.assert_array_equal(back._state[:back._n_state], est._state[:est._n_state])
    assert back.counts == est.counts and back.on_inconsistent == "status"
    x, r = est.chebyshev_center()
    assert est.contains(x) and r > 0
    x2, _ = est.chebyshev_center(reference=theta)
    assert est.contains(x2)
    assert est.contains(est.minimax_center()) and est.contains(est.center)
    assert sum(est.counts.values()) == 100
    est.reset()
    lo, hi = est.interval_hull()
    np.testing.assert_allclose(lo, -10.0)
    np.testing.assert_allclose(hi, 10.0)
    assert abs(est.volume() - 20.0 ** n) < 1e-6 * 20.0 ** n


def test_the_drift_option_runs_per_sample_in_the_compiled_rows_loop():
    # update_batch with rows_per_sample gives what one drift step and the strips per call give
    rng = np.random.default_rng(21)
    n, S = 3, 500
    W = np.diag([1e-6, 4e-6, 9e-6])
    from setmembership.sets import Ellipsoid
    a = ParallelotopeEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), drift=Ellipsoid(np.zeros(n), W))
    b = ParallelotopeEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n))
    Phi = rng.normal(size=(3 * S, n))
    y = Phi @ np.array([0.3, -0.2, 0.1]) + rng.uniform(-0.1, 0.1, 3 * S)
    a.update_batch(Phi, y, 0.1, rows_per_sample=3)
    for k in range(S):
        b.predict(Ellipsoid(np.zeros(n), W))
        b.update_batch(Phi[3 * k:3 * k + 3], y[3 * k:3 * k + 3], 0.1)
    np.testing.assert_array_equal(a.rows, b.rows)
    np.testing.assert_array_equal(a.bounds[0], b.bounds[0])
    np.testing.assert_array_equal(a.bounds[1], b.bounds[1])
    assert a.counts == b.counts


def test_shadow_is_the_convex_hull_of_the_projected_vertices():
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(7)
    est = ParallelotopeEstimator.from_box(-np.ones(4), np.ones(4))
    Phi = rng.normal(size=(40, 4))
    est.update_batch(Phi, Phi @ np.full(4, 0.2) + rng.uniform(-0.1, 0.1, 40), 0.1)
    q = est.shadow((1, 3))
    pts = est.vertices()[:, [1, 3]]
    assert q.shape[1] == 2 and 4 <= q.shape[0] <= 8  # a zonogon of at most 2n vertices
    np.testing.assert_allclose(ConvexHull(q).volume, ConvexHull(pts).volume, rtol=1e-12)
    # counter-clockwise: positive signed area
    x, y = q[:, 0], q[:, 1]
    assert 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1)) > 0
    for bad in [(0,), (1, 1), (0, 4), (-1, 2)]:
        with pytest.raises(ValueError, match="dims"):
            est.shadow(bad)
