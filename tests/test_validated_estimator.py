"""ValidatedEstimator: ellipsoid every sample, centres validated, LP fallback."""

import numpy as np
import pytest

from setmembership import Box, InconsistentDataError, Polytope, Status, ValidatedEstimator
from setmembership.estimators.validated import first_violated_strip


def data(seed, n=4, N=120, bound=0.2):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-3, 3, n)
    Phi = rng.normal(size=(N, n))
    return theta, Phi, Phi @ theta + rng.uniform(-bound, bound, N)


def test_first_violated_strip_matches_numpy():
    rng = np.random.default_rng(0)
    Phi = rng.normal(size=(50, 3))
    x = rng.normal(size=3)
    v = Phi @ x
    lo, hi = v - 0.1, v + 0.1
    assert first_violated_strip(Phi, lo, hi, x, 0.0) == -1
    hi[17] = v[17] - 1e-3
    lo[30] = v[30] + 1e-3
    assert first_violated_strip(Phi, lo, hi, x, 0.0) == 17
    hi[17] = np.inf
    assert first_violated_strip(Phi, lo, hi, x, 0.0) == 30
    lo[30] = -np.inf
    assert first_violated_strip(Phi, lo, hi, x, 0.0) == -1


def test_centre_is_always_unfalsified_and_counters_add_up():
    theta, Phi, y = data(1)
    n = theta.size
    est = ValidatedEstimator(Box(-10 * np.ones(n), 10 * np.ones(n)))
    for k in range(0, len(y), 2):
        st = est.update(Phi[k:k + 2], y[k:k + 2], 0.2)
        assert st.shape == (2,)
        c = est.center
        assert est.contains(c, tol=1e-7)            # unfalsified by every stored strip
        assert est.ellipsoid_estimator.contains(theta, tol=1e-7)
        assert est.contains(theta, tol=1e-9)
        if est.last_solve["fallback"]:
            assert est.last_solve["violated_row"] >= 0 or not est.prior.contains(est.ellipsoid_estimator.center)
        else:
            assert np.array_equal(c, est.ellipsoid_estimator.center)
    assert est.n_validations == len(y) // 2
    assert 0 < est.n_fallbacks < est.n_validations
    assert np.linalg.norm(est.center - theta) < 0.2 * np.linalg.norm(theta)


def test_centre_is_cached_until_new_data():
    theta, Phi, y = data(2)
    est = ValidatedEstimator(Box(-10 * np.ones(4), 10 * np.ones(4)))
    est.update_batch(Phi[:20], y[:20], 0.2)
    c1 = est.center
    c2 = est.center
    assert np.array_equal(c1, c2) and est.n_validations == 1
    est.update(Phi[20], y[20], 0.2)
    est.center
    assert est.n_validations == 2


def test_raise_policy_rolls_back_both_parts():
    theta, Phi, y = data(3)
    est = ValidatedEstimator(Box(-10 * np.ones(4), 10 * np.ones(4)), on_inconsistent="raise")
    est.update_batch(Phi[:30], y[:30], 0.2)
    c, P, m = est.ellipsoid_estimator.center.copy(), est.ellipsoid_estimator.shape.copy(), est.n_strips
    y_bad = y[30:34].copy()
    y_bad[2] += 1e4
    with pytest.raises(InconsistentDataError) as err:
        est.update_batch(Phi[30:34], y_bad, 0.2)
    assert err.value.row == 2
    assert np.array_equal(est.ellipsoid_estimator.center, c) and np.array_equal(est.ellipsoid_estimator.shape, P)
    assert est.n_strips == m


def test_inconsistency_only_the_exact_part_sees():
    """Two contradicting strips that both cut the (large) ellipsoid: only the polytope knows."""
    est = ValidatedEstimator(Box(-10 * np.ones(2), 10 * np.ones(2)), on_inconsistent="status")
    assert est.update(np.array([1.0, 0.0]), 0.0, 0.1) == Status.UPDATED
    st = est.update(np.array([1.0, 0.0]), 1.0, 0.1)   # |theta_1| <= 0.1 and |theta_1 - 1| <= 0.1
    assert st == Status.INCONSISTENT
    assert est.n_strips == 1
    # the ellipsoid did not take the skipped strip either
    assert est.ellipsoid_estimator.contains([0.05, 0.0])


def test_reset_policy_restarts_both_parts():
    theta, Phi, y = data(4, n=2, N=60)
    y[30:] = Phi[30:] @ (theta + 3.0)
    est = ValidatedEstimator(Box(-10 * np.ones(2), 10 * np.ones(2)), on_inconsistent="reset")
    st = est.update_batch(Phi, y, 0.2)
    first = int(np.flatnonzero(st == Status.RESET)[0])
    assert first >= 30
    assert est.contains(theta + 3.0)
    assert est.ellipsoid_estimator.contains(theta + 3.0, tol=1e-7)
    assert est.n_strips <= 60 - first


def test_reset_with_centre_and_prune():
    theta, Phi, y = data(5, N=400)
    est = ValidatedEstimator(Box(-10 * np.ones(4), 10 * np.ones(4)), prune_every=100)
    est.update_batch(Phi, y, 0.2)
    assert est.n_strips < 400
    assert est.contains(theta)
    est.reset(center=theta)
    assert est.n_strips == 0
    assert np.array_equal(est.ellipsoid_estimator.center, theta)
    corners = np.array(np.meshgrid(*[[-10, 10]] * 4)).reshape(4, -1).T
    assert all(est.ellipsoid_estimator.contains(x, tol=1e-12) for x in corners)


def test_polytope_prior_and_bad_input():
    A = np.vstack([np.eye(2), -np.eye(2), [[1.0, 1.0]]])
    b = np.array([5.0, 5.0, 5.0, 5.0, 3.0])
    est = ValidatedEstimator(Polytope(A, b))
    with pytest.raises(ValueError, match="bound"):
        est.update(np.ones(2), 0.0, -1.0)
    with pytest.raises(ValueError, match="phi"):
        est.update(np.ones(3), 0.0, 1.0)
    assert est.n_strips == 0
    with pytest.raises(ValueError, match="prior"):
        ValidatedEstimator(np.eye(2))
    with pytest.raises(ValueError, match="on_inconsistent"):
        ValidatedEstimator(Box([0, 0], [1, 1]), on_inconsistent="nope")


def test_every_estimator_pickles_with_its_state():
    """Estimators travel to worker processes (compare's executors) intact."""
    import pickle

    from setmembership import EllipsoidEstimator, PolytopeEstimator

    theta, Phi, y = data(6, n=3, N=40)
    box = Box(-10 * np.ones(3), 10 * np.ones(3))
    for est in (EllipsoidEstimator.from_box(box.lower, box.upper), PolytopeEstimator(box),
                ValidatedEstimator(box)):
        est.update_batch(Phi[:20], y[:20], 0.2)
        clone = pickle.loads(pickle.dumps(est))
        assert np.array_equal(clone.center, est.center)
        a = est.update_batch(Phi[20:], y[20:], 0.2)
        b = clone.update_batch(Phi[20:], y[20:], 0.2)
        assert np.array_equal(a, b) and np.array_equal(clone.center, est.center)


def test_symmetric_api_counts_intervals_and_parts():
    import warnings

    from setmembership.sets import Ellipsoid, Polytope

    rng = np.random.default_rng(3)
    n = 3
    theta = rng.uniform(-1, 1, n)
    Phi = rng.normal(size=(40, n))
    y = Phi @ theta + rng.uniform(-0.1, 0.1, 40)
    est = ValidatedEstimator(Box(-5 * np.ones(n), 5 * np.ones(n)))
    est.update_batch(Phi[:30], y[:30], bound=0.1)
    est.update_batch(Phi[30:35], y[30:35], bounds=0.1)  # the earlier keyword still works
    for k in range(35, 40):
        est.update(Phi[k], y[k], 0.1)
    assert sum(est.counts.values()) == 40
    # intervals: the exact ones inside the ellipsoid's, the truth inside both
    lo, hi = est.interval_hull()
    elo, ehi = est.interval_hull(exact=False)
    assert (elo <= lo + 1e-9).all() and (hi <= ehi + 1e-9).all()
    assert (lo <= theta).all() and (theta <= hi).all()
    phi = rng.normal(size=n)
    a, b = est.predict_interval(phi)
    ea, eb = est.predict_interval(phi, exact=False)
    assert ea <= a + 1e-9 <= phi @ theta + 2e-9 and phi @ theta <= b + 1e-9 <= eb + 2e-9
    rows = rng.normal(size=(3, n))
    lo3, hi3 = est.predict_interval(rows)
    assert lo3.shape == (3,) and (lo3 <= rows @ theta + 1e-9).all() and (rows @ theta <= hi3 + 1e-9).all()
    # ellipsoid() gives the set on both estimators; the parts under their new names
    assert isinstance(est.ellipsoid(), Ellipsoid) and isinstance(est.ellipsoid_estimator.ellipsoid(), Ellipsoid)
    assert isinstance(est.polytope(), Polytope) and est.polytope().contains(theta)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert np.array_equal(est.ellipsoid.center, est.ellipsoid_estimator.center)  # the old spelling
    assert any(issubclass(w.category, DeprecationWarning) for w in caught)
    with pytest.raises(TypeError):
        ValidatedEstimator(Box(-np.ones(2), np.ones(2)), "min-volume")  # options are keyword-only
    with pytest.raises(TypeError, match="both"):
        est.update_batch(Phi[:1], y[:1], 0.1, bounds=0.1)


def test_ellipsoid_estimator_from_a_set():
    from setmembership import EllipsoidEstimator
    from setmembership.sets import Ellipsoid

    box = Box([-1.0, 0.0], [1.0, 2.0])
    a = EllipsoidEstimator(box)
    b = EllipsoidEstimator.from_box(box.lower, box.upper)
    assert np.array_equal(a.center, b.center) and np.array_equal(a.shape, b.shape)
    e = EllipsoidEstimator(Ellipsoid([0.0, 1.0], np.diag([2.0, 3.0])), method="min-trace")
    assert e.method == "min-trace" and np.allclose(e.shape, np.diag([2.0, 3.0]), rtol=1e-12)
    with pytest.raises(TypeError):
        EllipsoidEstimator([0.0, 0.0])
    with pytest.raises(TypeError):
        EllipsoidEstimator(np.zeros(2), np.eye(2), "min-trace")  # options are keyword-only


def test_a_drifting_parameter_that_leaves_the_prior_is_validated_against_the_moved_prior_rows():
    # the truth walks out of the prior box [-1, 1]^2; with the drift option the prior's rows move
    # with it, so the ellipsoid centre (near the truth, outside the original prior) is unfalsified
    rng = np.random.default_rng(0)
    n, N, bound, delta = 2, 80, 0.05, 0.01
    theta = 0.9 + delta * np.arange(N)[:, None] * np.ones(n)   # ends at 1.69 in both entries
    Phi = rng.normal(size=(N, n))
    y = np.einsum("ij,ij->i", Phi, theta) + rng.uniform(-bound, bound, N)
    est = ValidatedEstimator(Box(-np.ones(n), np.ones(n)), drift=delta)
    codes = est.update_batch(Phi, y, bound)
    assert not (codes == Status.INCONSISTENT).any()
    c = est.center
    assert (c > 1.0).any()                      # outside the original prior
    assert not est.last_solve["fallback"]       # validated: no LP
    assert est.contains(c) and est.contains(theta[-1], tol=1e-7)
    assert est.ellipsoid_estimator.contains(theta[-1], tol=1e-7)
    # without the drift option the same data empty the constant-parameter set
    with pytest.raises(InconsistentDataError):
        ValidatedEstimator(Box(-np.ones(n), np.ones(n))).update_batch(Phi, y, bound)
    # a predict of both parts, atomic on bad input
    A, b = est.polytope_estimator.A, est.polytope_estimator.b
    with pytest.raises(ValueError, match="drift"):
        est.predict([0.1, -0.1])
    np.testing.assert_array_equal(est.polytope_estimator.b, b)
    assert est.predict() == Status.UPDATED
    assert (est.polytope_estimator.b >= b).all() and est.polytope_estimator.A.shape == A.shape


def test_from_box_like_the_other_estimators():
    from setmembership import ValidatedEstimator
    from setmembership.sets import Box

    est = ValidatedEstimator.from_box([-1.0, -2.0], [1.0, 2.0], method="min-trace", on_inconsistent="status")
    ref = ValidatedEstimator(Box([-1.0, -2.0], [1.0, 2.0]), method="min-trace", on_inconsistent="status")
    assert est.method == "min-trace" and est.on_inconsistent == "status"
    np.testing.assert_array_equal(est.prior.lower, ref.prior.lower)
    np.testing.assert_array_equal(est.prior.upper, ref.prior.upper)
    Phi = np.array([[1.0, 0.5], [0.2, -1.0]])
    y = Phi @ [0.3, -0.4]
    np.testing.assert_array_equal(est.update_batch(Phi, y, 0.1), ref.update_batch(Phi, y, 0.1))
    np.testing.assert_array_equal(est.center, ref.center)
    with pytest.raises(ValueError):
        ValidatedEstimator.from_box([1.0], [0.0])
