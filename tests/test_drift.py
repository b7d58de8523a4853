"""Time-varying parameters: the ellipsoid's drift step (outer bound of E + box)."""

import math

import numpy as np
import pytest

from setmembership import EllipsoidEstimator, InconsistentDataError, Status, kernels
from setmembership.sets import Box, Ellipsoid

METHODS = ["min-volume", "min-trace", "dasgupta-huang"]


def factor(P):
    ud = np.empty_like(P)
    assert kernels.ud_from_shape(P, ud) == kernels.UPDATED
    return ud


def shape(ud):
    P = np.empty_like(ud)
    kernels.shape_from_ud(ud, P)
    return P


def test_rank_one_add_matches_numpy():
    rng = np.random.default_rng(0)
    for n in (1, 2, 5, 8):
        A = rng.normal(size=(n, n))
        P = A @ A.T + 0.1 * np.eye(n)
        a = rng.normal(size=n)
        c = rng.uniform(0.1, 3)
        ud = factor(P)
        kernels.ud_rank_one_add(ud, c, a, np.empty(n))
        U = np.triu(ud, 1) + np.eye(n)
        np.testing.assert_allclose(U @ np.diag(np.diag(ud)) @ U.T, P + c * np.outer(a, a), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method", [kernels.MIN_VOLUME, kernels.MIN_TRACE])
def test_predict_contains_the_minkowski_sum_in_every_direction(method):
    """Support function of the new ellipsoid >= that of E + box, sampled in many directions."""
    rng = np.random.default_rng(1 + method)
    for _ in range(100):
        n = int(rng.integers(1, 8))
        A = rng.normal(size=(n, n))
        P = A @ A.T * 10.0 ** rng.uniform(-3, 3) + 1e-3 * np.eye(n)
        delta = rng.uniform(0, 1, n) * (rng.uniform(size=n) < 0.7)
        ud = factor(P)
        st = kernels.ud_predict_box(ud, delta, method, 0.0, kernels.workspace(n))
        assert st == (kernels.UPDATED if delta.sum() > 0 else kernels.NO_INFORMATION)
        P2 = shape(ud)
        D = rng.normal(size=(2000, n))
        D = np.vstack([D, np.eye(n), np.sign(rng.normal(size=(50, n)))])  # the box's own corners too
        exact = np.sqrt(np.einsum("ij,jk,ik->i", D, P, D)) + np.abs(D) @ delta
        new = np.sqrt(np.einsum("ij,jk,ik->i", D, P2, D))
        assert (new >= exact * (1 - 1e-12)).all()


def test_min_trace_closed_form_and_min_volume_weight_is_optimal():
    rng = np.random.default_rng(2)
    n = 4
    A = rng.normal(size=(n, n))
    P = A @ A.T + 0.1 * np.eye(n)
    delta = np.array([0.3, 0.0, 1.2, 0.05])
    ud = factor(P)
    kernels.ud_predict_box(ud, delta, kernels.MIN_TRACE, 0.0, kernels.workspace(n))
    t = math.sqrt(np.trace(P))
    np.testing.assert_allclose(shape(ud), (t + delta.sum()) * (P / t + np.diag(delta)), rtol=1e-10)
    # one segment: the min-volume member beats every other p of the family
    d = np.array([0.0, 0.7, 0.0, 0.0])
    ud = factor(P)
    kernels.ud_predict_box(ud, d, kernels.MIN_VOLUME, 0.0, kernels.workspace(n))
    best = np.linalg.slogdet(shape(ud))[1]
    e = np.eye(n)[1]
    for p in np.geomspace(1e-3, 1e3, 400):
        Q = (1 + 1 / p) * P + (1 + p) * 0.49 * np.outer(e, e)
        assert np.linalg.slogdet(Q)[1] >= best - 1e-9


def test_one_dimension_is_the_exact_interval():
    for method in (kernels.MIN_VOLUME, kernels.MIN_TRACE):
        ud = np.array([[4.0]])
        kernels.ud_predict_box(ud, np.array([0.5]), method, 0.0, kernels.workspace(1))
        assert abs(ud[0, 0] - 2.5 ** 2) < 1e-12


def random_walk(rng, n, N, delta, bound, speed=1.0):
    theta = np.empty((N, n))
    theta[0] = rng.uniform(-1, 1, n)
    steps = rng.uniform(-1, 1, size=(N - 1, n)) * delta * speed
    theta[1:] = theta[0] + np.cumsum(steps, axis=0)
    Phi = rng.normal(size=(N, n))
    y = np.einsum("ij,ij->i", Phi, theta) + rng.uniform(-bound, bound, N)
    return theta, Phi, y


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("batch", [False, True])
def test_a_random_walk_inside_the_drift_bound_is_never_lost(method, batch):
    rng = np.random.default_rng(3)
    n, N, bound = 3, 100_000, 0.1
    delta = np.array([1e-3, 5e-3, 0.0])
    theta, Phi, y = random_walk(rng, n, N, delta, bound)
    est = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), method=method, drift=delta)
    if batch:
        for k in range(0, N, 1000):
            codes = est.update_batch(Phi[k:k + 1000], y[k:k + 1000], bound)
            assert not (codes == Status.INCONSISTENT).any()
            assert est.contains(theta[k + 999], tol=1e-7)
    else:
        for k in range(N):
            s = est.update(Phi[k], y[k], bound)
            if k % 97 == 0:
                assert est.contains(theta[k], tol=1e-7), k
            assert s != Status.INCONSISTENT
    # it tracks: the set stays small, the centre near the moving truth
    lo, hi = est.interval_hull()
    assert (hi - lo).max() < 1.0
    assert np.abs(est.center - theta[-1]).max() < 0.5


def test_drift_per_sample_of_several_rows_and_per_call():
    rng = np.random.default_rng(4)
    n, bound = 2, 0.1
    delta = np.full(n, 2e-3)
    theta, Phi, y = random_walk(rng, n, 4000, delta, bound)
    # each sample has two rows measured at the same theta
    Phi2 = rng.normal(size=(4000, n))
    y2 = np.einsum("ij,ij->i", Phi2, theta) + rng.uniform(-bound, bound, 4000)
    rows = np.empty((8000, n))
    rows[0::2], rows[1::2] = Phi, Phi2
    ys = np.empty(8000)
    ys[0::2], ys[1::2] = y, y2
    a = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), drift=delta)
    b = a.copy()
    a.update_batch(rows, ys, bound, rows_per_sample=2)
    for k in range(4000):
        b.update(rows[2 * k:2 * k + 2], ys[2 * k:2 * k + 2], np.full(2, bound))
    np.testing.assert_allclose(a.center, b.center, rtol=1e-12, atol=1e-12)
    assert a.contains(theta[-1], tol=1e-7)


def test_a_truth_that_drifts_faster_is_reported():
    rng = np.random.default_rng(5)
    n, bound = 2, 0.05
    delta = np.full(n, 1e-4)
    theta, Phi, y = random_walk(rng, n, 20000, delta, bound, speed=100.0)
    est = EllipsoidEstimator.from_box(-50 * np.ones(n), 50 * np.ones(n), drift=delta, on_inconsistent="status")
    codes = est.update_batch(Phi, y, bound)
    assert (codes == Status.INCONSISTENT).any()
    est = EllipsoidEstimator.from_box(-50 * np.ones(n), 50 * np.ones(n), drift=delta)
    with pytest.raises(InconsistentDataError):
        est.update_batch(Phi, y, bound)


def test_predict_validates_and_keeps_the_state():
    est = EllipsoidEstimator.from_box([-1, -1], [1, 1])
    ud = est.ud
    for bad in ([-1.0, 0.0], [np.nan, 0.0], [1.0, 2.0, 3.0], "x"):
        with pytest.raises(ValueError, match="drift"):
            est.predict(bad)
    with pytest.raises(ValueError, match="drift"):
        est.predict()  # no option set
    with pytest.raises(ValueError, match="drift"):
        EllipsoidEstimator.from_box([-1, -1], [1, 1], drift=-0.1)
    assert np.array_equal(est.ud, ud)
    assert est.predict(0.0) == Status.NO_INFORMATION
    assert est.predict([0.1, 0.0]) == Status.UPDATED
    assert est.contains([1.0 + 0.099, 1.0]) and est.contains([-1.099, -1.0])
    huge = EllipsoidEstimator.from_box([-1e150, -1e150], [1e150, 1e150])
    ud = huge.ud
    with pytest.raises(ValueError, match="float64"):
        huge.predict(1e300)
    assert np.array_equal(huge.ud, ud)


def test_parallelotope_predict_contains_the_minkowski_sum_and_tracks_a_walk():
    from setmembership import ParallelotopeEstimator

    rng = np.random.default_rng(8)
    n = 3
    est = ParallelotopeEstimator(Box(-5 * np.ones(n), 5 * np.ones(n)))
    th = rng.uniform(-1, 1, n)
    for _ in range(60):
        phi = rng.normal(size=n)
        est.update(phi, phi @ th + rng.uniform(-0.1, 0.1), 0.1)
    V = est.vertices()
    delta = np.array([0.01, 0.0, 0.03])
    corners = np.array(np.meshgrid(*[[-d, d] for d in delta])).reshape(n, -1).T
    assert est.predict(delta) == Status.UPDATED
    grown = (V[:, None, :] + corners[None, :, :]).reshape(-1, n)  # every vertex of the exact sum
    assert all(est.contains(x, tol=1e-9) for x in grown)
    assert est.predict(0.0) == Status.NO_INFORMATION
    with pytest.raises(ValueError, match="drift"):
        est.predict([-1.0, 0.0, 0.0])
    # a random walk inside the bound is never lost
    d = np.array([1e-3, 5e-3, 2e-3])
    theta, Phi, y = random_walk(np.random.default_rng(9), n, 20000, d, 0.1)
    est = ParallelotopeEstimator(Box(-5 * np.ones(n), 5 * np.ones(n)), on_inconsistent="status")
    est.update(Phi[0], y[0], 0.1)
    for k in range(1, 20000):
        est.predict(d)
        assert est.update(Phi[k], y[k], 0.1) != Status.INCONSISTENT
        if k % 199 == 0:
            assert est.contains(theta[k], tol=1e-9), k
    lo, hi = est.interval_hull()
    assert (hi - lo).max() < 2.0


# ---------------------------------------------------------------------------
# An ellipsoidal drift bound {d : d' W^-1 d <= 1}


def random_spd(rng, n, scale):
    A = rng.normal(size=(n, n))
    return (A @ A.T + 0.05 * np.eye(n)) * scale


def support(P, D):
    return np.sqrt(np.einsum("ij,jk,ik->i", D, P, D))


def ell_step(P, W, method):
    ud = factor(P)
    st = kernels.ud_predict_ellipsoid(ud, factor(W), method, 0.0, kernels.workspace(P.shape[0]))
    return st, ud


def reference_weight(P, W, method):
    """The weight p from the equations, by numpy/scipy (eigenvalues of W^-1 P, brentq)."""
    from scipy.optimize import brentq

    n = P.shape[0]
    if method == kernels.MIN_TRACE:
        return math.sqrt(np.trace(P) / np.trace(W))
    nu = np.linalg.eigvals(np.linalg.solve(W, P)).real
    f = lambda p: np.sum(p * (p + 1) / (p + nu)) - n  # noqa: E731
    return brentq(f, math.sqrt(nu.min()) * (1 - 1e-12), math.sqrt(nu.max()) * (1 + 1e-12), xtol=1e-300, rtol=1e-14)


@pytest.mark.parametrize("method", [kernels.MIN_VOLUME, kernels.MIN_TRACE])
def test_ellipsoidal_drift_contains_the_sum_in_thousands_of_directions(method):
    """h(u) of the new ellipsoid >= sqrt(u'Pu) + sqrt(u'Wu), the support function of the exact sum."""
    rng = np.random.default_rng(20 + method)
    tight = []
    for _ in range(150):
        n = int(rng.integers(1, 8))
        P = random_spd(rng, n, 10.0 ** rng.uniform(-3, 3))
        W = random_spd(rng, n, 10.0 ** rng.uniform(-5, 2))
        st, ud = ell_step(P, W, method)
        assert st == kernels.UPDATED
        D = np.vstack([rng.normal(size=(3000, n)), np.eye(n)])
        exact = support(P, D) + support(W, D)
        new = support(shape(ud), D)
        assert (new >= exact * (1 - 1e-12)).all()
        # the bound of the family touches the sum where sqrt(u'Wu)/sqrt(u'Pu) = 1/p: never far above it
        tight.append((new / exact).min())
    assert np.median(tight) < 1.01


@pytest.mark.parametrize("method", [kernels.MIN_VOLUME, kernels.MIN_TRACE])
def test_ellipsoidal_drift_takes_the_optimal_member_of_the_family(method):
    rng = np.random.default_rng(22 + method)
    for _ in range(40):
        n = int(rng.integers(2, 7))
        P = random_spd(rng, n, 10.0 ** rng.uniform(-2, 2))
        W = random_spd(rng, n, 10.0 ** rng.uniform(-4, 1))
        st, ud = ell_step(P, W, method)
        p = reference_weight(P, W, method)
        Q = shape(ud)
        # the result is the member of the family for the equations' p ...
        np.testing.assert_allclose(Q, (1 + 1 / p) * P + (1 + p) * W, rtol=1e-9, atol=1e-12 * np.abs(Q).max())
        # ... and no other p does better in its criterion
        crit = (lambda M: np.linalg.slogdet(M)[1]) if method == kernels.MIN_VOLUME else np.trace
        best = crit(Q)
        for q in np.geomspace(p / 100, p * 100, 300):
            assert crit((1 + 1 / q) * P + (1 + q) * W) >= best - 1e-9 * max(1.0, abs(best))


def test_min_volume_weight_root_and_bracket():
    # equal eigenvalues: the root is sqrt(nu); a spread: inside [sigma_min, sigma_max], and the equation holds
    assert kernels.minkowski_min_volume_weight(np.full(3, 7.0)) == 7.0
    rng = np.random.default_rng(24)
    for _ in range(200):
        n = int(rng.integers(1, 9))
        sigma = 10.0 ** rng.uniform(-150, 150, n)
        p = kernels.minkowski_min_volume_weight(sigma)
        assert sigma.min() <= p <= sigma.max()
        if sigma.max() / sigma.min() < 1e100:
            nu = sigma ** 2
            lhs = np.sum(p * (p + 1) / (p + nu))
            assert abs(lhs - n) <= 1e-9 * n
    for bad in ([1.0, 0.0], [1.0, np.nan], [np.inf, 1.0], [-1.0, 2.0]):
        assert math.isnan(kernels.minkowski_min_volume_weight(np.array(bad)))


@pytest.mark.parametrize("method", [kernels.MIN_VOLUME, kernels.MIN_TRACE, kernels.DASGUPTA_HUANG])
def test_ellipsoidal_drift_degenerate_cases(method):
    rng = np.random.default_rng(25)
    n = 4
    P = random_spd(rng, n, 1.0)
    D = rng.normal(size=(3000, n))
    for scale in (1e-24, 1e-12, 1e12, 1e24):  # W tiny and W huge against P
        W = random_spd(rng, n, scale)
        st, ud = ell_step(P, W, method)
        assert st == kernels.UPDATED
        new = support(shape(ud), D)
        exact = support(P, D) + support(W, D)
        assert (new >= exact * (1 - 1e-12)).all()
        big = P if scale < 1 else W
        assert (new <= support(big, D) * (1 + 1e-4)).all()  # nothing much above the dominant term
    # W proportional to P: the sum is the ellipsoid (1 + sqrt c)^2 P, exactly in the family
    for c in (1e-6, 0.3, 50.0):
        st, ud = ell_step(P, c * P, method)
        np.testing.assert_allclose(shape(ud), (1 + math.sqrt(c)) ** 2 * P, rtol=1e-10)
    # one dimension: the exact interval, (sqrt q + sqrt w)^2
    for q, w in ((4.0, 0.25), (1e-20, 3.0), (5e10, 1e-10)):
        st, ud = ell_step(np.array([[q]]), np.array([[w]]), method)
        assert st == kernels.UPDATED
        assert abs(ud[0, 0] - (math.sqrt(q) + math.sqrt(w)) ** 2) <= 1e-14 * ud[0, 0]


def test_ellipsoidal_drift_kernel_statuses_leave_the_factor_as_it_was():
    n = 3
    P = random_spd(np.random.default_rng(26), n, 1.0)
    ud = factor(P)
    before = ud.copy()
    bad = factor(np.eye(n))
    bad[1, 1] = -1.0
    for method in (kernels.MIN_VOLUME, kernels.MIN_TRACE):
        assert kernels.ud_predict_ellipsoid(ud, bad, method, 0.0, kernels.workspace(n)) == kernels.INVALID_INPUT
        assert np.array_equal(ud, before)
        bad[1, 1] = np.nan
        assert kernels.ud_predict_ellipsoid(ud, bad, method, 0.0, kernels.workspace(n)) == kernels.INVALID_INPUT
        assert np.array_equal(ud, before)
        bad[1, 1] = -1.0
    huge = factor(1e308 * np.eye(n))
    hb = huge.copy()
    for method in (kernels.MIN_VOLUME, kernels.MIN_TRACE):
        assert kernels.ud_predict_ellipsoid(huge, factor(1e308 * np.eye(n)), method, 0.0,
                                            kernels.workspace(n)) == kernels.UNRESOLVED
        assert np.array_equal(huge, hb)


@pytest.mark.long
def test_ellipsoidal_drift_kernels_run_inside_a_users_njit_loop():
    import numba

    @numba.njit
    def run(center, ud, aux, w_ud, Phi, y, bound, work):
        for k in range(Phi.shape[0]):
            kernels.ud_predict_ellipsoid(ud, w_ud, kernels.MIN_VOLUME, 1e-10, work)
            st = kernels.ud_update(center, ud, aux, Phi[k], y[k], bound, kernels.MIN_VOLUME, True, 1e-10, work)
            if st == kernels.INCONSISTENT:
                return k
        return -1

    rng = np.random.default_rng(27)
    n, N, bound = 3, 3000, 0.1
    W = np.diag([1e-3, 2e-3, 5e-4]) ** 2
    theta, Phi, y = ellipsoid_walk(rng, W, N, bound)
    est = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), drift=Ellipsoid(np.zeros(n), W))
    center, ud, aux = np.zeros(n), factor(25.0 * n * np.eye(n)), np.ones(1)
    assert run(center, ud, aux, factor(W), Phi, y, bound, kernels.workspace(n)) == -1
    est.update_batch(Phi, y, bound)
    np.testing.assert_allclose(center, est.center, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ud, est.ud, rtol=1e-9, atol=1e-14)



def ellipsoid_walk(rng, W, N, bound, speed=1.0):
    """A parameter whose steps are uniform in the ellipsoid {d : d' W^-1 d <= 1} (times ``speed``)."""
    n = W.shape[0]
    L = np.linalg.cholesky(W)
    u = rng.normal(size=(N - 1, n))
    u *= (rng.uniform(size=(N - 1, 1)) ** (1 / n)) / np.linalg.norm(u, axis=1, keepdims=True)
    theta = np.empty((N, n))
    theta[0] = rng.uniform(-1, 1, n)
    theta[1:] = theta[0] + np.cumsum(speed * u @ L.T, axis=0)
    Phi = rng.normal(size=(N, n))
    return theta, Phi, np.einsum("ij,ij->i", Phi, theta) + rng.uniform(-bound, bound, N)


@pytest.mark.parametrize("method", METHODS)
def test_a_walk_inside_an_ellipsoidal_drift_bound_is_never_lost(method):
    rng = np.random.default_rng(28)
    n, N, bound = 3, 50_000, 0.1
    A = rng.normal(size=(n, n))
    W = (A @ A.T + 0.1 * np.eye(n)) * 1e-6
    theta, Phi, y = ellipsoid_walk(rng, W, N, bound)
    drift = Ellipsoid(np.zeros(n), W)
    est = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), method=method, drift=drift)
    one = est.copy()
    for k in range(0, N, 1000):
        codes = est.update_batch(Phi[k:k + 1000], y[k:k + 1000], bound)
        assert not (codes == Status.INCONSISTENT).any()
        assert est.contains(theta[k + 999], tol=1e-7)
    for k in range(3000):  # sample by sample: the same steps
        assert one.update(Phi[k], y[k], bound) != Status.INCONSISTENT
    again = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), method=method, drift=drift)
    again.update_batch(Phi[:3000], y[:3000], bound)
    np.testing.assert_allclose(one.center, again.center, rtol=1e-12, atol=1e-12)
    lo, hi = est.interval_hull()
    assert (hi - lo).max() < 1.0
    assert isinstance(est.drift, Ellipsoid) and np.array_equal(est.drift.shape, W)
    import pickle

    back = pickle.loads(pickle.dumps(est))
    assert np.array_equal(back.drift.shape, W) and np.array_equal(back.ud, est.ud)


def test_an_ellipsoidal_drift_is_tighter_than_its_bounding_box_for_a_flat_ellipsoid():
    # a drift that is large along one diagonal direction only: its box is much fatter
    rng = np.random.default_rng(29)
    n, N, bound = 3, 3000, 0.1
    v = np.ones(n) / math.sqrt(n)
    W = 1e-4 * np.outer(v, v) + 1e-10 * np.eye(n)
    theta, Phi, y = ellipsoid_walk(rng, W, N, bound)
    ell = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), drift=Ellipsoid(np.zeros(n), W))
    box = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), drift=np.sqrt(np.diag(W)))
    ell.update_batch(Phi, y, bound)
    box.update_batch(Phi, y, bound)
    assert ell.contains(theta[-1]) and box.contains(theta[-1])
    assert ell.log_volume() < box.log_volume() - 0.4  # measured: 0.63 (1.9 times smaller)


def test_ellipsoidal_drift_rows_per_sample_and_a_faster_truth_is_reported():
    rng = np.random.default_rng(30)
    n, bound = 2, 0.05
    W = np.diag([1e-4, 2e-4]) ** 2
    theta, Phi, y = ellipsoid_walk(rng, W, 4000, bound)
    Phi2 = rng.normal(size=(4000, n))
    y2 = np.einsum("ij,ij->i", Phi2, theta) + rng.uniform(-bound, bound, 4000)
    rows = np.empty((8000, n))
    rows[0::2], rows[1::2] = Phi, Phi2
    ys = np.empty(8000)
    ys[0::2], ys[1::2] = y, y2
    a = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), drift=Ellipsoid(np.zeros(n), W))
    b = a.copy()
    a.update_batch(rows, ys, bound, rows_per_sample=2)
    for k in range(4000):
        b.update(rows[2 * k:2 * k + 2], ys[2 * k:2 * k + 2], np.full(2, bound))
    np.testing.assert_allclose(a.center, b.center, rtol=1e-12, atol=1e-12)
    assert a.contains(theta[-1], tol=1e-7)
    theta, Phi, y = ellipsoid_walk(rng, W, 20000, bound, speed=100.0)
    est = EllipsoidEstimator.from_box(-50 * np.ones(n), 50 * np.ones(n), drift=Ellipsoid(np.zeros(n), W),
                                      on_inconsistent="status")
    assert (est.update_batch(Phi, y, bound) == Status.INCONSISTENT).any()
    est = EllipsoidEstimator.from_box(-50 * np.ones(n), 50 * np.ones(n), drift=Ellipsoid(np.zeros(n), W))
    with pytest.raises(InconsistentDataError):
        est.update_batch(Phi, y, bound)


def test_ellipsoidal_drift_bad_input_leaves_the_state_unchanged():
    est = EllipsoidEstimator.from_box([-1, -1], [1, 1])
    est.update(np.array([1.0, 0.5]), 0.2, 0.1)
    state = (est.center, est.ud)
    bads = [Ellipsoid([0.1, 0.0], np.eye(2)),  # not centred at 0
            Ellipsoid([0.0, 0.0, 0.0], np.eye(3)),  # wrong dimension
            Box([-1.0, -2.0], [1.0, 1.0])]  # a box not symmetric about 0
    for bad in bads:
        with pytest.raises(ValueError, match="drift"):
            est.predict(bad)
        with pytest.raises(ValueError, match="drift"):
            EllipsoidEstimator.from_box([-1, -1], [1, 1], drift=bad)
        assert np.array_equal(est.center, state[0]) and np.array_equal(est.ud, state[1])
    with pytest.raises(ValueError, match="drift"):
        est.drift = Ellipsoid([0.0, 0.0, 0.0], np.eye(3))
    assert est.drift is None
    # a symmetric Box is a box drift, and the same step as its half-widths
    a, b = est.copy(), est.copy()
    a.predict(Box([-0.1, -0.2], [0.1, 0.2]))
    b.predict([0.1, 0.2])
    assert np.array_equal(a.ud, b.ud)
    # overflow: an error, nothing changed
    huge = EllipsoidEstimator.from_box([-5e153, -5e153], [5e153, 5e153])  # P = 5e307 I
    ud = huge.ud
    with pytest.raises(ValueError, match="float64"):
        huge.predict(Ellipsoid([0.0, 0.0], 1.5e308 * np.eye(2)))
    assert np.array_equal(huge.ud, ud)
    huge.drift = Ellipsoid([0.0, 0.0], 1.5e308 * np.eye(2))
    with pytest.raises(ValueError, match="float64"):
        huge.update_batch(np.ones((3, 2)), np.zeros(3), 1.0)
    assert np.array_equal(huge.ud, ud)
    assert huge.counts[Status.UPDATED] == 0
