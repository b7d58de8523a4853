"""The estimator protocol (estimators/base.py), its adapters and the prior ball."""

import numpy as np
import pytest

from setmembership import (EllipsoidEstimator, ExactPolytopeEstimator, ParallelotopeEstimator, PolytopeEstimator,
                           ValidatedEstimator)
from setmembership.estimators.base import (CompiledEstimator, Estimator, default_centre, is_compiled, prior_ball,
                                           reset_at)
from setmembership.sets import Box

LO, UP = np.array([0.2, 0.1, -100.0, -100.0]), np.full(4, 100.0)


def estimators():
    out = [EllipsoidEstimator.from_box(LO, UP), PolytopeEstimator(Box(LO, UP)), ValidatedEstimator(Box(LO, UP)),
           ParallelotopeEstimator(Box(LO, UP)), ExactPolytopeEstimator(Box(LO, UP))]
    pytest.importorskip("filterpy")
    from setmembership.estimators.kalman import KalmanEstimator

    return out + [KalmanEstimator.from_box(LO, UP, rows_per_sample=2)]


def test_every_estimator_satisfies_the_protocol():
    for est in estimators():
        assert isinstance(est, Estimator), type(est).__name__
        assert est.n_params == 4
        assert est.center.shape == (4,)
        lo, up = est.interval_hull()
        assert np.shape(lo) == (4,) and np.shape(up) == (4,)
        assert isinstance(est.copy(), type(est))
    kinds = [is_compiled(e) for e in estimators()]
    assert kinds == [True, False, False, False, False, False]
    assert isinstance(estimators()[0], CompiledEstimator)
    # the two exact polytopes give the paper's tie-broken Chebyshev centre by default
    assert [default_centre(e) for e in estimators()] == ["center", "chebyshev", "center", "center", "chebyshev",
                                                        "center"]


def test_kalman_estimator_moved_old_path_still_works():
    pytest.importorskip("filterpy")
    from setmembership.control import KalmanEstimator as A
    from setmembership.control.kalman import KalmanEstimator as B
    from setmembership.estimators.kalman import KalmanEstimator as C

    assert A is B is C
    kf = C.from_box(LO, UP)
    kf.reset(center=np.ones(4))
    np.testing.assert_array_equal(kf.center, 1.0)
    kf.reset()
    np.testing.assert_allclose(kf.center, 0.5 * (LO + UP))


def test_prior_ball_contains_the_box_and_is_smallest():
    c, P = prior_ball(LO, UP)
    np.testing.assert_allclose(c, 0.5 * (LO + UP))
    r2 = P[0, 0]
    np.testing.assert_array_equal(P, r2 * np.eye(4))
    half = 0.5 * (UP - LO)
    assert r2 == pytest.approx(float(half @ half), rel=2e-9) and r2 >= half @ half
    # centred elsewhere: the farthest corner decides
    th = np.array([3.34, 0.97, 1.04, 0.6])
    c, P = prior_ball(LO, UP, th)
    far = np.maximum(th - LO, UP - th)
    assert P[0, 0] >= far @ far and P[0, 0] == pytest.approx(far @ far, rel=2e-9)
    corners = np.array(np.meshgrid(*zip(LO, UP))).reshape(4, -1).T
    assert (((corners - th) ** 2).sum(axis=1) <= P[0, 0]).all()


def test_prior_ball_no_overflow_and_errors_name_arguments():
    big = 1e152  # above 1e150: the scaled path; the squares of the half-widths alone would not overflow yet
    c, P = prior_ball([-big, -big], [big, big], margin=0.0)
    assert P[0, 0] == pytest.approx(2 * big * big) and np.isfinite(P).all()
    with pytest.raises(ValueError, match="overflows"):
        prior_ball([-1e160, -1e160], [1e160, 1e160])
    with pytest.raises(ValueError, match="lower"):
        prior_ball([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="upper"):
        prior_ball([0.0, 0.0], [1.0])
    with pytest.raises(ValueError, match="center"):
        prior_ball([0.0, 0.0], [1.0, 1.0], center=[np.nan, 0.0])


def test_reset_at_recentres_every_kind():
    th = np.array([3.34, 0.97, 1.04, 0.6])
    for est in estimators():
        reset_at(est, th, LO, UP)
        if isinstance(est, (EllipsoidEstimator, ValidatedEstimator)) or type(est).__name__ == "KalmanEstimator":
            np.testing.assert_allclose(est.center, th)
    e = EllipsoidEstimator.from_box(LO, UP)
    reset_at(e, th, LO, UP)
    np.testing.assert_allclose(e.shape, prior_ball(LO, UP, th)[1])


def test_every_set_estimator_takes_a_lower_upper_pair_and_the_same_batch_argument():
    import inspect

    lo, up = [-1.0, -2.0], [1.0, 2.0]
    made = [PolytopeEstimator((lo, up)), ValidatedEstimator((lo, up)), ParallelotopeEstimator((lo, up)),
            ExactPolytopeEstimator((lo, up)), PolytopeEstimator.from_box(lo, up), ValidatedEstimator.from_box(lo, up)]
    for est in made:
        got_lo, got_up = est.interval_hull()
        assert np.allclose(got_lo, lo) and np.allclose(got_up, up), type(est).__name__
    with pytest.raises(ValueError, match="lower"):
        PolytopeEstimator(([1.0, 0.0], [0.0, 1.0]))  # lower above upper: the Box's own error
    Phi = np.array([[1.0, 0.5], [0.2, -1.0]])
    y = Phi @ np.array([0.3, 0.4])
    for est in estimators() + made:
        params = list(inspect.signature(est.update_batch).parameters)
        assert params[:3] == ["Phi", "y", "bound"], (type(est).__name__, params)
        if est.n_params == 2:
            est.update_batch(Phi, y, 0.1)
            est.update_batch(Phi, y, bounds=0.1)  # the earlier keyword still works
            with pytest.raises(TypeError):
                est.update_batch(Phi, y, 0.1, bounds=0.1)


def test_least_squares_is_the_kalman_filter_without_process_noise():
    """Information form by batches = filterpy's Kalman filter row by row (Q = 0), to rounding."""
    pytest.importorskip("filterpy")
    from setmembership.estimators.kalman import KalmanEstimator
    from setmembership.estimators.least_squares import LeastSquaresEstimator
    from setmembership.status import Status

    rng = np.random.default_rng(4)
    n = 6
    A = rng.normal(size=(n, n))
    P0 = A @ A.T + 0.1 * np.eye(n)
    mean = rng.normal(size=n)
    ls, kf = LeastSquaresEstimator(mean, P0), KalmanEstimator(mean, P0)
    Phi = rng.normal(size=(40, n))
    Phi[3] = 0.0
    y = Phi @ rng.normal(size=n) + rng.uniform(-0.1, 0.1, 40)
    b = rng.uniform(0.1, 0.3, 40)
    st = ls.update_batch(Phi[:25], y[:25], b[:25])
    assert st[3] == int(Status.NO_INFORMATION) and (np.delete(st, 3) == int(Status.UPDATED)).all()
    for i in range(25, 40):
        assert ls.update(Phi[i], y[i], b[i]) == Status.UPDATED
    kf.update_batch(Phi, y, b)
    np.testing.assert_allclose(ls.center, kf.center, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(ls.covariance, kf.covariance, rtol=1e-7, atol=1e-12)
    c = ls.copy()
    ls.reset(center=np.zeros(n))
    assert np.array_equal(ls.center, np.zeros(n)) and not np.array_equal(c.center, ls.center)
    np.testing.assert_allclose(ls.covariance, P0, rtol=1e-9)
    before = ls.information
    for bad, match in (((Phi[:2, :3], y[:2], b[:2]), "Phi"), ((Phi[:2], y[:1], b[:2]), "y"),
                       ((Phi[:2], y[:2], -b[:2]), "bound"), ((Phi[:2] * np.nan, y[:2], b[:2]), "Phi")):
        with pytest.raises(ValueError, match=match):
            ls.update_batch(*bad)
    assert np.array_equal(ls.information, before)
    with pytest.raises(ValueError, match="covariance"):
        LeastSquaresEstimator(mean, -P0)
