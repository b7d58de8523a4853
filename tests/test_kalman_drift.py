"""The Kalman baseline's drift step: the covariance of a drift uniform on the drift set."""

import numpy as np
import pytest

pytest.importorskip("filterpy")

from setmembership.estimators.kalman import KalmanEstimator, drift_covariance  # noqa: E402
from setmembership.sets import Box, Ellipsoid  # noqa: E402
from setmembership.status import Status  # noqa: E402


def test_drift_covariance_matches_samples_uniform_on_the_set():
    rng = np.random.default_rng(3)
    n = 3
    delta = np.array([0.1, 0.5, 2.0])
    d = rng.uniform(-delta, delta, size=(200000, n))
    np.testing.assert_allclose(np.cov(d.T), drift_covariance(delta, n), atol=0.02 * delta.max() ** 2)
    L = np.array([[1.0, 0.0, 0.0], [0.5, 2.0, 0.0], [-0.3, 0.2, 0.7]])
    W = L @ L.T
    u = rng.normal(size=(200000, n))
    u /= np.linalg.norm(u, axis=1)[:, None]
    r = rng.uniform(size=200000) ** (1.0 / n)  # uniform in the unit ball
    samples = (u * r[:, None]) @ L.T
    np.testing.assert_allclose(np.cov(samples.T), drift_covariance(Ellipsoid(np.zeros(n), W), n), atol=0.01 * W.max())
    np.testing.assert_allclose(drift_covariance(Box(-delta, delta), n), np.diag(delta ** 2 / 3))


def test_predict_adds_the_drift_covariance_and_keeps_the_mean():
    kf = KalmanEstimator.from_box([-1.0, -1.0], [1.0, 1.0])
    kf.update([1.0, 0.5], 0.3, 0.1)
    P, c = kf.covariance, kf.center
    assert kf.predict([0.1, 0.2]) == Status.UPDATED
    np.testing.assert_allclose(kf.covariance, P + np.diag([0.01, 0.04]) / 3)
    np.testing.assert_array_equal(kf.center, c)
    assert kf.predict(0.0) == Status.NO_INFORMATION
    np.testing.assert_allclose(kf.covariance, P + np.diag([0.01, 0.04]) / 3)


@pytest.mark.parametrize("bad", [-0.1, np.nan, np.inf, [0.1, 0.2, 0.3], Box([0.0, -1.0], [1.0, 1.0])])
def test_bad_drift_names_the_argument_and_changes_nothing(bad):
    kf = KalmanEstimator.from_box([-1.0, -1.0], [1.0, 1.0])
    P = kf.covariance
    with pytest.raises(ValueError, match="drift"):
        kf.predict(bad)
    np.testing.assert_array_equal(kf.covariance, P)


def test_drift_option_is_the_process_noise_of_every_sample():
    a = KalmanEstimator.from_box([-1.0, -1.0], [1.0, 1.0], drift=[0.1, 0.2])
    b = KalmanEstimator.from_box([-1.0, -1.0], [1.0, 1.0], process_noise=np.array([0.01, 0.04]) / 3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        phi = rng.normal(size=2)
        a.update(phi, 0.1, 0.1)
        b.update(phi, 0.1, 0.1)
    np.testing.assert_allclose(a.covariance, b.covariance)
    np.testing.assert_allclose(a.copy().covariance, a.covariance)
    np.testing.assert_array_equal(a.copy().filter.Q, a.filter.Q)
    with pytest.raises(ValueError, match="process_noise or drift"):
        KalmanEstimator.from_box([-1.0, -1.0], [1.0, 1.0], drift=0.1, process_noise=0.1)
