"""Drift sets (a box or an ellipsoid) on the polytope-family estimators: ``predict`` and the ``drift=`` option.

The estimators: the parallelotope and the exact recursive polytope (recursive,
O(n^2) and O(vertices) per step), the all-strips polytope and the validated
estimator (LP-based). The exact set of a drifting parameter is the trajectory LP
(:func:`setmembership.trajectory.trajectory_interval_hull`, box drift); for an
ellipsoidal drift set it is compared with the trajectory set of a box inside the
ellipsoid, a subset of the exact set, which every sound estimate must contain too.
"""

import pickle

import numpy as np
import pytest

from setmembership import (ExactPolytopeEstimator, InconsistentDataError, ParallelotopeEstimator, PolytopeEstimator,
                           Status, ValidatedEstimator)
from setmembership.sets import Box, Ellipsoid
from setmembership.trajectory import trajectory_interval_hull

ALL = ["parallelotope", "exact", "polytope", "validated"]
RECURSIVE = ["parallelotope", "exact"]
LP_BASED = ["polytope", "validated"]
KINDS = ["box", "ellipsoid"]


def make(name, n, prior=5.0, **kw):
    lower, upper = -prior * np.ones(n), prior * np.ones(n)
    if name == "parallelotope":
        return ParallelotopeEstimator.from_box(lower, upper, **kw)
    if name == "exact":
        return ExactPolytopeEstimator.from_box(lower, upper, **kw)
    if name == "polytope":
        return PolytopeEstimator.from_box(lower, upper, **kw)
    return ValidatedEstimator(Box(lower, upper), **kw)


def spd(rng, n, size):
    """A random positive definite W with eigenvalues in [0.3, 1] size^2."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (Q * (size ** 2 * rng.uniform(0.3, 1.0, n))) @ Q.T


def drift_of(kind, n, size, rng):
    """``(drift argument, sampler of steps, half-widths of a box inside the drift set)``."""
    if kind == "box":
        delta = size * np.linspace(0.5, 1.0, n)

        def steps(r, N):
            return r.uniform(-delta, delta, (N, n))

        return delta, steps, delta
    W = spd(rng, n, size)
    L = np.linalg.cholesky(W)

    def steps(r, N):
        u = r.normal(size=(N, n))
        u /= np.linalg.norm(u, axis=1)[:, None]
        radius = np.where(r.uniform(size=N) < 0.5, 1.0, r.uniform(size=N) ** (1.0 / n))  # half on the boundary
        return (u * radius[:, None]) @ L.T

    inner = np.full(n, np.sqrt(np.linalg.eigvalsh(W).min() / n))  # the box of half-diagonal sqrt(lambda_min)
    return Ellipsoid(np.zeros(n), W), steps, inner


def walk(rng, n, N, steps, bound, speed=1.0, rows=1):
    """A truth that moves by ``speed`` times a step of the drift set per sample, ``rows`` strips per sample."""
    theta = np.empty((N, n))
    theta[0] = rng.uniform(-1, 1, n)
    theta[1:] = theta[0] + speed * np.cumsum(steps(rng, N - 1), axis=0)
    th = np.repeat(theta, rows, axis=0)
    Phi = rng.normal(size=(N * rows, n))
    y = np.einsum("ij,ij->i", Phi, th) + rng.uniform(-bound, bound, N * rows)
    return theta, Phi, y


def hull(est):
    return est.interval_hull()


def state(est):
    """Enough of an estimator's state to tell a change."""
    if isinstance(est, ValidatedEstimator):
        A, b = est.polytope_estimator.A, est.polytope_estimator.b
        return [A, b, est.ellipsoid_estimator.center, est.ellipsoid_estimator.ud]
    if isinstance(est, PolytopeEstimator):
        return [est.A, est.b]
    if isinstance(est, ExactPolytopeEstimator):
        A, b = est.facets
        return [A, b, est.vertices]
    return [est.rows, *est.bounds]


def same_state(a, b):
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b))


# ---------------------------------------------------------------- soundness
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.long) if n == "exact" else n for n in RECURSIVE])
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("batch", [False, True])
def test_a_random_walk_inside_the_drift_set_is_never_lost_over_1e5_samples(name, kind, batch):
    """10^5 samples (n = 3); per sample one strip, or in batches of 1000 samples of two strips each
    (``rows_per_sample=2``). The truth is checked every 97 samples (per sample) or at the end of
    every batch, and no strip may be reported inconsistent."""
    rng = np.random.default_rng({"box": 1, "ellipsoid": 2}[kind] + 10 * batch)
    n, N, bound = 3, 100_000, 0.1
    drift, steps, _ = drift_of(kind, n, 2e-3, rng)
    rows = 2 if batch else 1
    theta, Phi, y = walk(rng, n, N, steps, bound, rows=rows)
    est = make(name, n, drift=drift)
    if batch:
        for k in range(0, N, 1000):
            codes = est.update_batch(Phi[rows * k:rows * (k + 1000)], y[rows * k:rows * (k + 1000)], bound,
                                     rows_per_sample=rows)
            assert not (codes == Status.INCONSISTENT).any(), k
            assert est.contains(theta[k + 999], tol=1e-7), k
    else:
        for k in range(N):
            assert est.update(Phi[k], y[k], bound) != Status.INCONSISTENT, k
            if k % 97 == 0:
                assert est.contains(theta[k], tol=1e-7), k
    assert est.contains(theta[-1], tol=1e-7)
    lo, hi = hull(est)
    assert (lo <= theta[-1]).all() and (theta[-1] <= hi).all()
    assert (hi - lo).max() < 1.0  # it tracks: the set stays small
    if name == "exact":
        assert est.is_exact


@pytest.mark.parametrize("name", LP_BASED)
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("batch", [False, True])
def test_lp_based_estimators_keep_a_random_walk_inside_the_drift_set(name, kind, batch):
    """1500 samples, not 10^5: these estimators keep every strip, each drift step moves all of them
    (O(rows n)) and a consistency LP runs whenever the witness point leaves a new strip, so the cost
    of a sample grows with the samples seen (the validated estimator prunes every 100 strips here,
    which bounds it). Per sample, or in batches of 100 samples of two strips each."""
    rng = np.random.default_rng({"box": 3, "ellipsoid": 4}[kind] + 10 * batch)
    n, N, bound = 3, 1500, 0.1
    drift, steps, _ = drift_of(kind, n, 2e-3, rng)
    rows = 2 if batch else 1
    theta, Phi, y = walk(rng, n, N, steps, bound, rows=rows)
    kw = {"prune_every": 100} if name == "validated" else {}
    est = make(name, n, drift=drift, **kw)
    if batch:
        for k in range(0, N, 100):
            codes = est.update_batch(Phi[rows * k:rows * (k + 100)], y[rows * k:rows * (k + 100)], bound,
                                     rows_per_sample=rows)
            assert not (codes == Status.INCONSISTENT).any(), k
            assert est.contains(theta[k + 99], tol=1e-7), k
    else:
        for k in range(N):
            assert est.update(Phi[k], y[k], bound) != Status.INCONSISTENT, k
            if k % 37 == 0:
                assert est.contains(theta[k], tol=1e-7), k
    lo, hi = hull(est)
    assert (lo <= theta[-1]).all() and (theta[-1] <= hi).all()
    if name == "validated":
        assert est.ellipsoid_estimator.contains(theta[-1], tol=1e-7)
        c = est.center  # the validated centre is a point of the polytope part
        assert est.contains(c, tol=1e-7)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("kind", KINDS)
def test_a_truth_that_drifts_much_faster_is_reported(name, kind):
    rng = np.random.default_rng(5)
    n, bound = 2, 0.05
    N = 3000 if name in RECURSIVE else 400
    drift, steps, _ = drift_of(kind, n, 1e-4, rng)
    theta, Phi, y = walk(rng, n, N, steps, bound, speed=300.0)
    est = make(name, n, prior=50.0, drift=drift, on_inconsistent="status")
    codes = est.update_batch(Phi, y, bound)
    assert (codes == Status.INCONSISTENT).any()
    est = make(name, n, prior=50.0, drift=drift, on_inconsistent="reset")
    codes = est.update_batch(Phi, y, bound)
    assert (codes == Status.RESET).any()
    est = make(name, n, prior=50.0, drift=drift)
    with pytest.raises(InconsistentDataError) as err:
        est.update_batch(Phi, y, bound)
    row = err.value.row
    assert 0 < row < N
    before = state(est)
    assert same_state(before, state(make(name, n, prior=50.0)))  # rolled back to the prior: nothing kept
    # the rows before the offending one, alone, are accepted
    est.update_batch(Phi[:row], y[:row], bound)
    with pytest.raises(InconsistentDataError) as err2:
        est.update(Phi[row], y[row], bound)
    assert err2.value.row == 0


# ------------------------------------------------ against the exact drifting set
@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("size", [0.001, 0.005])
def test_the_hull_contains_the_exact_trajectory_sets_hull_at_checkpoints(name, kind, size):
    """N = 300, n = 4, |noise| <= 0.1; checkpoints after 100, 200 and 300 samples. For an ellipsoidal
    drift set the reference is the trajectory set of a box inside it (a subset of the exact set)."""
    rng = np.random.default_rng(7)
    n, N, bound = 4, 300, 0.1
    drift, steps, inner = drift_of(kind, n, size, rng)
    theta, Phi, y = walk(rng, n, N, steps, bound)
    lower, upper = -5 * np.ones(n), 5 * np.ones(n)
    est = make(name, n, drift=drift)
    done = 0
    for k in (99, 199, 299):
        est.update_batch(Phi[done:k + 1], y[done:k + 1], bound)
        done = k + 1
        lo, hi = trajectory_interval_hull(Phi[:k + 1], y[:k + 1], bound, inner, lower, upper)
        elo, ehi = hull(est)
        pad = 1e-7 * (1 + np.abs(lo) + np.abs(hi))
        assert (elo <= lo + pad).all() and (ehi >= hi - pad).all(), (k, elo - lo, ehi - hi)
        assert (elo <= theta[k]).all() and (theta[k] <= ehi).all()
        if kind == "box":
            ratio = np.mean(ehi - elo) / np.mean(hi - lo)
            assert ratio < 4.0, ratio  # measured 1.2 to 2.3


# ------------------------------------------------------------- the drift step
def support(est, u):
    """(min, max) of u' theta over the estimator's set."""
    lo, hi = est.predict_interval(u)
    return np.asarray(lo), np.asarray(hi)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("kind", KINDS)
def test_predict_contains_the_minkowski_sum_in_every_direction(name, kind):
    rng = np.random.default_rng(8)
    n = 3
    drift, steps, _ = drift_of(kind, n, 0.05, rng)
    theta, Phi, y = walk(rng, n, 30, lambda r, N: np.zeros((N, n)), 0.1)
    est = make(name, n)
    est.update_batch(Phi, y, 0.1)
    U = rng.normal(size=(40, n))
    lo0, hi0 = support(est, U)
    if kind == "box":
        h = np.abs(U) @ drift
    else:
        h = np.sqrt(np.einsum("ij,jk,ik->i", U, drift.shape, U))
    assert est.predict(drift) == Status.UPDATED
    lo1, hi1 = support(est, U)
    tol = 1e-9 * (1 + np.abs(hi0) + np.abs(lo0))
    assert (hi1 >= hi0 + h - tol).all() and (lo1 <= lo0 - h + tol).all()
    assert est.predict(0.0) == Status.NO_INFORMATION
    assert est.predict(np.zeros(n)) == Status.NO_INFORMATION


def test_the_parallelotope_moves_each_strip_by_exactly_the_support():
    rng = np.random.default_rng(9)
    n = 3
    est = make("parallelotope", n)
    theta, Phi, y = walk(rng, n, 40, lambda r, N: np.zeros((N, n)), 0.1)
    est.update_batch(Phi, y, 0.1)
    W = spd(rng, n, 0.03)
    R = est.rows
    l0, h0 = est.bounds
    est.predict(Ellipsoid(np.zeros(n), W))
    l1, h1 = est.bounds
    s = np.sqrt(np.einsum("ij,jk,ik->i", R, W, R))
    np.testing.assert_allclose(h1 - h0, s, rtol=1e-12)
    np.testing.assert_allclose(l0 - l1, s, rtol=1e-12)
    assert (h1 - h0 >= s).all() and (l0 - l1 >= s).all()  # rounded outwards
    np.testing.assert_array_equal(est.rows, R)


@pytest.mark.parametrize("kind", KINDS)
def test_the_exact_polytope_stays_a_valid_description_after_drift_steps(kind):
    """After each drift step: every vertex satisfies every facet, lies on at least n of them,
    and the vertices are those qhull finds for the facets."""
    from scipy.spatial import HalfspaceIntersection

    rng = np.random.default_rng(10)
    n = 3
    drift, steps, _ = drift_of(kind, n, 3e-3, rng)
    theta, Phi, y = walk(rng, n, 400, steps, 0.1)
    est = make("exact", n, drift=drift)
    for k in range(400):
        est.update(Phi[k], y[k], 0.1)
        if k % 40 == 39:
            A, b = est.facets
            V = est.vertices
            slack = A @ V.T - b[:, None]
            scale = 1 + np.abs(b)[:, None] + np.abs(A) @ np.abs(V).T
            assert (slack <= 1e-9 * scale).all()
            on = np.abs(slack) <= 1e-9 * scale
            assert (on.sum(axis=0) >= n).all() and (on.sum(axis=1) >= n).all()
            hs = HalfspaceIntersection(np.hstack([A, -b[:, None]]), V.mean(axis=0))
            P = hs.intersections
            d = np.abs(P[:, None, :] - V[None, :, :]).max(axis=2)
            assert (d.min(axis=1) < 1e-7).all() and (d.min(axis=0) < 1e-7).all()
    assert est.n_rebuilds > 0  # the combinatorics changed at some drift steps (rebuilt)
    assert est.contains(theta[-1], tol=1e-7)


def test_the_exact_polytope_falls_back_under_its_cap_and_keeps_drifting():
    rng = np.random.default_rng(11)
    n = 3
    delta = np.full(n, 1e-3)
    theta, Phi, y = walk(rng, n, 300, lambda r, N: r.uniform(-delta, delta, (N, n)), 0.1)
    est = ExactPolytopeEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), drift=delta, max_vertices=8)
    with pytest.warns(RuntimeWarning, match="parallelotope"):
        codes = est.update_batch(Phi, y, 0.1)
    assert not est.is_exact and est.outer_bound is not None
    assert not (codes == Status.INCONSISTENT).any()
    assert est.contains(theta[-1], tol=1e-7)
    l0, h0 = est.outer_bound.bounds
    assert est.predict() == Status.UPDATED  # the parallelotope's drift step
    l1, h1 = est.outer_bound.bounds
    assert (l1 < l0).all() and (h1 > h0).all()
    est.reset()
    assert est.is_exact and est.drift is not None


# ---------------------------------------------------- batches and samples
@pytest.mark.parametrize("name", ALL)
def test_rows_per_sample_in_a_batch_is_one_update_call_per_sample(name):
    rng = np.random.default_rng(12)
    n, bound = 2, 0.1
    drift, steps, _ = drift_of("box", n, 2e-3, rng)
    S = 1000 if name in RECURSIVE else 100
    theta, Phi, y = walk(rng, n, S, steps, bound, rows=2)
    a = make(name, n, drift=drift)
    b = a.copy()
    a.update_batch(Phi, y, bound, rows_per_sample=2)
    for k in range(S):
        b.update(Phi[2 * k:2 * k + 2], y[2 * k:2 * k + 2], np.full(2, bound))
    la, ha = hull(a)
    lb, hb = hull(b)
    np.testing.assert_allclose(la, lb, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ha, hb, rtol=1e-12, atol=1e-12)
    assert a.contains(theta[-1], tol=1e-7)
    # one drift step per sample: rows_per_sample=1 on the same rows drifts twice as often (a larger set)
    c = make(name, n, drift=drift)
    c.update_batch(Phi, y, bound)
    lc, hc = hull(c)
    assert np.mean(hc - lc) > np.mean(ha - la)


@pytest.mark.parametrize("name", ALL)
def test_rows_per_sample_is_validated(name):
    est = make(name, 2, drift=0.01)
    for bad in (0, 1.5, -2, np.nan):
        with pytest.raises(ValueError, match="rows_per_sample"):
            est.update_batch(np.ones((2, 2)), np.zeros(2), 0.1, rows_per_sample=bad)


# -------------------------------------------------- bad input, copy, pickle
BAD = [-0.1, [np.nan, 0.0], [0.1, np.inf], [0.1, 0.1, 0.1], "x", Box([-0.1, -0.2], [0.1, 0.1]),
       Ellipsoid([0.1, 0.0], np.eye(2)), Ellipsoid(np.zeros(3), np.eye(3))]


@pytest.mark.parametrize("name", ALL)
def test_bad_drift_input_raises_naming_drift_and_leaves_the_state(name):
    rng = np.random.default_rng(13)
    n = 2
    est = make(name, n, drift=0.01)
    theta, Phi, y = walk(rng, n, 20, lambda r, N: np.zeros((N, n)), 0.1)
    est.update_batch(Phi, y, 0.1)
    before = state(est)
    for bad in BAD:
        with pytest.raises(ValueError, match="drift"):
            est.predict(bad)
        assert same_state(before, state(est))
        with pytest.raises(ValueError, match="drift"):
            est.drift = bad
        np.testing.assert_array_equal(est.drift, np.full(n, 0.01))  # the option is kept
        with pytest.raises(ValueError, match="drift"):
            make(name, n, drift=bad)
    # a grown set beyond float64
    with pytest.raises(ValueError, match="drift"):
        est.predict(1e308)
    assert same_state(before, state(est))
    with pytest.raises(ValueError, match="drift"):  # in the drift step of an update
        big = make(name, n, drift=1e308)
        big.update_batch(Phi, y, 0.1)
    # no drift given and none set
    est.drift = None
    assert est.drift is None
    with pytest.raises(ValueError, match="drift"):
        est.predict()
    # invalid rows with the option set: nothing applied, not even the drift step
    est.drift = 0.01
    with pytest.raises(ValueError, match="phi|Phi"):
        est.update_batch(np.array([[1.0, 0.0], [np.nan, 1.0]]), np.zeros(2), 0.1)
    assert same_state(before, state(est))
    with pytest.raises(ValueError, match="bound"):
        est.update(np.array([1.0, 0.0]), 0.0, -1.0)
    assert same_state(before, state(est))


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("kind", KINDS)
def test_copy_and_pickle_keep_the_drift_option(name, kind):
    rng = np.random.default_rng(14)
    n = 3
    drift, steps, _ = drift_of(kind, n, 2e-3, rng)
    theta, Phi, y = walk(rng, n, 60, steps, 0.1)
    est = make(name, n, drift=drift)
    est.update_batch(Phi[:30], y[:30], 0.1)
    for other in (est.copy(), pickle.loads(pickle.dumps(est))):
        if kind == "box":
            np.testing.assert_array_equal(other.drift, drift)
        else:
            assert isinstance(other.drift, Ellipsoid)
            np.testing.assert_array_equal(other.drift.shape, drift.shape)
            np.testing.assert_array_equal(other.drift.center, np.zeros(n))
        other.update_batch(Phi[30:], y[30:], 0.1)
    ref = est.copy()
    ref.update_batch(Phi[30:], y[30:], 0.1)
    for other in (est.copy(), pickle.loads(pickle.dumps(est))):
        other.update_batch(Phi[30:], y[30:], 0.1)
        np.testing.assert_allclose(hull(other)[0], hull(ref)[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(hull(other)[1], hull(ref)[1], rtol=1e-12, atol=1e-12)
    # the copy's option is its own
    c = est.copy()
    c.drift = None
    assert est.drift is not None
    # the drift property gives a copy
    d = est.drift
    if kind == "box":
        d[:] = 1.0
        np.testing.assert_array_equal(est.drift, drift)


def test_a_drift_step_past_the_exact_polytopes_cap_falls_back_soundly(monkeypatch):
    """The wiring of the cap in the drift step: the in-place move refused, both rebuilds out of room
    and no room to grow: the parallelotope takes over from the interval hull and takes the step."""
    from setmembership.kernels import vertex as vk

    rng = np.random.default_rng(15)
    n = 3
    delta = np.array([0.01, 0.02, 0.03])
    est = make("exact", n)
    theta, Phi, y = walk(rng, n, 50, lambda r, N: np.zeros((N, n)), 0.1)
    est.update_batch(Phi, y, 0.1)
    V = est.vertices
    monkeypatch.setattr(vk, "vp_shift", lambda *args: vk.REPAIR)
    monkeypatch.setattr(est, "_rebuild_dd", lambda bnew, lower, upper: vk.FULL_VERTICES)
    monkeypatch.setattr(est, "_rebuild", lambda A, b: vk.FULL_VERTICES)
    est._max_vertices = est._V.shape[0]  # no room to grow
    with pytest.warns(RuntimeWarning, match="max_vertices"):
        assert est.predict(delta) == Status.UPDATED
    assert not est.is_exact and est.fallback["reason"] == "more vertices than max_vertices"
    lo, hi = est.interval_hull()
    assert (lo <= V.min(axis=0) - delta).all() and (hi >= V.max(axis=0) + delta).all()
    for v in V:  # the old vertices plus any corner of the drift box
        for s in (-1.0, 1.0):
            assert est.contains(v + s * delta, tol=1e-9)


@pytest.mark.parametrize("kind", ["box", "ellipsoid"])
def test_exact_polytope_drift_step_keeps_the_interval_hull_of_the_sum(kind):
    """A thin set and a drift much wider than it: shifted facets alone run ahead at the sharp
    vertices; cut by the old hull grown by the drift's bounding box, the interval hull is the sum's
    (for a box: old hull +/- delta exactly; for an ellipsoid: within it, and containing the sum)."""
    rng = np.random.default_rng(4)
    n = 3
    est = ExactPolytopeEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), on_inconsistent="status")
    Phi = rng.normal(size=(60, n))
    est.update_batch(Phi, Phi @ np.zeros(n) + rng.uniform(-0.1, 0.1, 60), 0.1)
    lo, hi = est.interval_hull()
    V = est.vertices
    dbar = np.array([0.1, 0.05, 0.2])
    drift = dbar if kind == "box" else Ellipsoid(np.zeros(n), np.diag(dbar ** 2))
    assert est.predict(drift) == Status.UPDATED
    lo2, hi2 = est.interval_hull()
    tol = 1e-8 * (1 + np.abs(lo) + np.abs(hi))
    assert (lo2 >= lo - dbar - tol).all() and (hi2 <= hi + dbar + tol).all()
    # the sum's extremes along the axes are inside: every old vertex moved by the drift set's axis extremes
    for v in V:
        for j in range(n):
            for s in (-1.0, 1.0):
                d = np.zeros(n)
                d[j] = s * dbar[j]
                assert est.contains(v + d, tol=1e-9)
    if kind == "box":
        np.testing.assert_allclose(lo2, lo - dbar, atol=1e-7)
        np.testing.assert_allclose(hi2, hi + dbar, atol=1e-7)
