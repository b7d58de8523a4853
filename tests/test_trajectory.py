"""The trajectory LP (exact set of a drifting parameter) and the ellipsoid's drift step against it."""

import numpy as np
import pytest

from setmembership import EllipsoidEstimator
from setmembership.trajectory import trajectory_interval_hull


def walk(seed, n, N, delta, bound):
    rng = np.random.default_rng(seed)
    th = np.empty((N, n))
    th[0] = rng.uniform(-1, 1, n)
    th[1:] = th[0] + np.cumsum(rng.uniform(-delta, delta, (N - 1, n)), axis=0)
    Phi = rng.normal(size=(N, n))
    return th, Phi, np.einsum("ij,ij->i", Phi, th) + rng.uniform(-bound, bound, N)


def drifting_ellipsoid(method, Phi, y, bound, delta, n):
    # the prior box bounds theta_1: the drift steps start after the first sample
    e = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), method=method)
    e.update(Phi[0], y[0], bound)
    e.drift = delta
    for k in range(1, len(y)):
        e.update(Phi[k], y[k], bound)
    return e


@pytest.mark.parametrize("delta,limit", [(0.001, 2.7), (0.005, 2.0)])
def test_ellipsoid_with_drift_contains_the_exact_set_and_is_not_far_from_it(delta, limit):
    n, N, bound = 4, 300, 0.1
    ratios = {"min-volume": [], "min-trace": []}
    for seed in range(2):
        th, Phi, y = walk(seed, n, N, delta, bound)
        lo, hi = trajectory_interval_hull(Phi, y, bound, delta, -5 * np.ones(n), 5 * np.ones(n))
        assert (lo <= th[-1] + 1e-9).all() and (th[-1] <= hi + 1e-9).all()
        for m in ratios:
            elo, ehi = drifting_ellipsoid(m, Phi, y, bound, delta, n).interval_hull()
            assert (elo <= lo + 1e-9).all() and (hi <= ehi + 1e-9).all()  # an outer bound of the exact set
            ratios[m].append(np.mean((ehi - elo) / (hi - lo)))
    for m, r in ratios.items():
        assert np.mean(r) < limit, (m, ratios)


def test_trajectory_lp_without_drift_is_the_static_exact_set():
    from setmembership import Box, PolytopeEstimator

    n, N, bound = 3, 60, 0.2
    th, Phi, y = walk(7, n, N, 0.0, bound)
    lo, hi = trajectory_interval_hull(Phi, y, bound, 0.0, -5 * np.ones(n), 5 * np.ones(n))
    poly = PolytopeEstimator(Box(-5 * np.ones(n), 5 * np.ones(n)))
    poly.update_batch(Phi, y, bound)
    plo, phi_ = poly.interval_hull()
    np.testing.assert_allclose(lo, plo, atol=1e-7)
    np.testing.assert_allclose(hi, phi_, atol=1e-7)


def test_trajectory_lp_input_and_empty_set():
    Phi = np.ones((3, 2))
    with pytest.raises(ValueError, match="drift"):
        trajectory_interval_hull(Phi, np.zeros(3), 0.1, -1.0, -np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="bound"):
        trajectory_interval_hull(Phi, np.zeros(3), 0.0, 0.1, -np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="y"):
        trajectory_interval_hull(Phi, np.zeros(2), 0.1, 0.1, -np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="empty"):
        trajectory_interval_hull(Phi, np.array([0.0, 0.0, 100.0]), 0.1, 0.0, -np.ones(2), np.ones(2))


def test_trajectory_lp_with_several_rows_per_sample():
    from setmembership import Box, PolytopeEstimator
    from setmembership.sets import Ellipsoid

    n, N, bound = 3, 40, 0.2
    th, Phi, y = walk(8, n, 2 * N, 0.0, bound)
    # no drift: two rows per sample is the static exact set of all the rows
    lo, hi = trajectory_interval_hull(Phi, y, bound, 0.0, -5 * np.ones(n), 5 * np.ones(n), rows_per_sample=2)
    poly = PolytopeEstimator(Box(-5 * np.ones(n), 5 * np.ones(n)))
    poly.update_batch(Phi, y, bound)
    plo, phi_ = poly.interval_hull()
    np.testing.assert_allclose(lo, plo, atol=1e-7)
    np.testing.assert_allclose(hi, phi_, atol=1e-7)
    # with drift: the ellipsoid with rows_per_sample=2 is an outer bound of it
    delta = 0.01
    lo, hi = trajectory_interval_hull(Phi, y, bound, delta, -5 * np.ones(n), 5 * np.ones(n), rows_per_sample=2)
    e = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n))
    e.update(Phi[:2], y[:2], np.full(2, bound))
    e.drift = delta
    e.update_batch(Phi[2:], y[2:], bound, rows_per_sample=2)
    elo, ehi = e.interval_hull()
    assert (elo <= lo + 1e-9).all() and (hi <= ehi + 1e-9).all()
    # one row per sample (a drift step between the two rows too) is a larger set
    lo1, hi1 = trajectory_interval_hull(Phi, y, bound, delta, -5 * np.ones(n), 5 * np.ones(n))
    assert (lo1 <= lo + 1e-9).all() and (hi <= hi1 + 1e-9).all()
    with pytest.raises(ValueError, match="rows_per_sample"):
        trajectory_interval_hull(Phi[:5], y[:5], bound, delta, -np.ones(n), np.ones(n), rows_per_sample=2)
    with pytest.raises(ValueError, match="ellipsoidal"):
        trajectory_interval_hull(Phi, y, bound, Ellipsoid(np.zeros(n), np.eye(n)), -np.ones(n), np.ones(n))
