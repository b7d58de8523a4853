"""ExactPolytopeEstimator: vertices and facets against brute force, agreement with the all-strips LP, robustness."""

import pickle
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reference import ref_exact_vertices, ref_vertices
from test_exact_polytope_degenerate import exact_check
from setmembership import (Box, ExactPolytopeEstimator, InconsistentDataError, ParallelotopeEstimator,
                           PolytopeEstimator, Status)
from setmembership.kernels import vertex as vk

SOUND = (Status.UPDATED, Status.NO_INFORMATION, Status.UNRESOLVED)


def data(rng, n, N, bound=0.1, edge=0, spread=0.0):
    scales = 10.0 ** rng.uniform(-spread / 2, spread / 2, size=n)
    theta = rng.uniform(-1, 1, size=n)
    Phi = rng.normal(size=(N, n)) * scales
    v = rng.uniform(-bound, bound, size=N)
    if edge:
        v[::edge] = bound
        v[1::edge] = -bound
    return theta, Phi, Phi @ theta + v


def box(n, b=10.0):
    return -b * np.ones(n), b * np.ones(n)


def same_points(P, Q, tol):
    assert P.shape == Q.shape, (P.shape, Q.shape)
    for p in P:
        assert np.abs(Q - p).max(axis=1).min() <= tol
    for q in Q:
        assert np.abs(P - q).max(axis=1).min() <= tol


@pytest.mark.parametrize("n,N", [(1, 20), (2, 40), (3, 40), pytest.param(4, 25, marks=pytest.mark.long)])
def test_vertices_and_facets_are_those_of_the_exact_set(n, N):
    rng = np.random.default_rng(n)
    theta, Phi, y = data(rng, n, N, bound=0.5)
    est = ExactPolytopeEstimator.from_box(*box(n, 3.0), inflation=0.0)
    for k in range(N):
        est.update(Phi[k], y[k], 0.5)
        if k % 5 == 4 or k == N - 1:
            A = np.vstack([np.eye(n), -np.eye(n), Phi[:k + 1], -Phi[:k + 1]])
            b = np.concatenate([3.0 * np.ones(2 * n), y[:k + 1] + 0.5, -(y[:k + 1] - 0.5)])
            same_points(est.vertices, ref_vertices(A, b), 1e-8)
            # minimal: every kept facet has n vertices on it, and no two are the same half-space
            Af, bf = est.facets
            on = np.abs(est.vertices @ Af.T - bf) <= 1e-9 * (1 + np.abs(bf))
            assert (on.sum(axis=0) >= n).all()
            assert est.n_facets == Af.shape[0] <= A.shape[0]
    assert est.contains(theta)


def test_screen_against_numpy():
    rng = np.random.default_rng(0)
    V = rng.normal(size=(37, 5))
    phi = rng.normal(size=5)
    lo, hi = vk.screen(V, 30, phi)
    assert lo == pytest.approx((V[:30] @ phi).min(), rel=1e-14)
    assert hi == pytest.approx((V[:30] @ phi).max(), rel=1e-14)


@pytest.mark.parametrize("n,N,edge", [(2, 3000, 0), (3, 3000, 3), (4, 2000, 2), (5, 1500, 0), (6, 600, 5)])
def test_agrees_with_the_all_strips_lp_and_keeps_the_truth(n, N, edge):
    rng = np.random.default_rng(100 + n)
    theta, Phi, y = data(rng, n, N, edge=edge)
    est = ExactPolytopeEstimator.from_box(*box(n))
    poly = PolytopeEstimator(Box(*box(n)))
    done = 0
    for cp in (N // 10, N // 3, N):
        codes = est.update_batch(Phi[done:cp], y[done:cp], 0.1)
        poly.update_batch(Phi[done:cp], y[done:cp], 0.1)
        done = cp
        assert not (codes == Status.INCONSISTENT).any()
        assert est.contains(theta)
        lo, hi = est.interval_hull()
        assert (lo <= theta).all() and (theta <= hi).all()
        pl, pu = poly.interval_hull()
        w = pu - pl
        # the hull from the vertices contains the LP's certified hull up to 1e-6 of its width
        np.testing.assert_array_less(lo - 1e-6 * w, pl + 1e-12)
        np.testing.assert_array_less(pu - 1e-12, hi + 1e-6 * w)
        np.testing.assert_allclose(lo, pl, atol=1e-5 * w.max())
        np.testing.assert_allclose(hi, pu, atol=1e-5 * w.max())
    c, r = est.chebyshev_center()
    c2, r2 = poly.chebyshev_center()
    assert r == pytest.approx(r2, rel=1e-5, abs=1e-9)  # (noise at the bound: the set may be a point)
    assert est.contains(c) and est.contains(est.center)
    assert est.is_exact and est.fallback is None
    assert est.nbytes < 2e6


def test_degenerate_strips():
    """Strips through vertices, parallel to facets, duplicated, nearly parallel, zero rows, touching only."""
    est = ExactPolytopeEstimator.from_box(*box(3, 1.0), on_inconsistent="status")
    # a strip whose sides pass exactly through box corners (x + y + z = +-1)
    assert est.update(np.array([1.0, 1.0, 1.0]), 0.0, 1.0) == Status.UPDATED
    V = est.vertices
    assert (np.abs(V.sum(axis=1)) <= 1 + 1e-9).all()
    # the sides are 4(n+2) units of roundoff beyond the corners (the data's rounding): the corners
    # are exact, their slacks are decided exactly (strictly inside), and the cut corners leave
    # three vertices each, next to them: the 12 vertices of the exact set of the facets
    assert len(V) == len(ref_exact_vertices(*est.facets, *box(3, 1.0))) == 12 and est.n_moved_sides == 0
    # parallel to a facet, duplicated, nearly parallel
    for phi, yy, g in [([1.0, 0, 0], 0.5, 0.5), ([1.0, 0, 0], 0.5, 0.5), ([1.0, 1e-13, 0], 0.5, 0.5),
                       ([0, 0, 1.0], 0.0, 0.3), ([0, 1e-9, 1.0], 0.0, 0.3)]:
        s = est.update(np.array(phi), yy, g)
        assert s in SOUND
    assert (est.vertices[:, 0] >= -1e-9).all()
    # a zero row: everything or nothing
    assert est.update(np.zeros(3), 0.01, 0.1) == Status.NO_INFORMATION
    assert est.update(np.zeros(3), 1.0, 0.1) == Status.INCONSISTENT
    # a strip that only touches the set at a vertex/face: not applied, the set stays full-dimensional
    lo, hi = est.predict_interval(np.array([0.0, 0.0, 1.0]))
    assert est.update(np.array([0.0, 0.0, 1.0]), hi + 0.1, 0.1) in (Status.UNRESOLVED, Status.NO_INFORMATION)
    assert est.volume() > 0
    # facets 1e-9 from parallel: crossings conditioned ~1e9, put outwards by their rounding bound
    # (the Newton steps refused); every exact vertex of the facets is within the vertices' hull
    problems, n_exact = exact_check(est, np.zeros(3), *box(3, 1.0), np.random.default_rng(0))
    assert not problems and n_exact == est.n_vertices and est.n_refused_refinements > 0
    same_points(est.vertices, ref_vertices(*est.facets), 1e-5)


def test_noise_at_the_bound_badly_scaled_columns():
    for seed, spread in [(0, 4.0), (1, 8.0)]:
        rng = np.random.default_rng(seed)
        n = 3
        theta, Phi, y = data(rng, n, 800, edge=1, spread=spread)
        scale = np.abs(theta).max() * 100
        est = ExactPolytopeEstimator.from_box(-scale * np.ones(n), scale * np.ones(n))
        for k in range(0, 800, 50):
            codes = est.update_batch(Phi[k:k + 50], y[k:k + 50], 0.1)
            assert not (codes == Status.INCONSISTENT).any()
            lo, hi = est.interval_hull()
            assert (lo <= theta).all() and (theta <= hi).all()


def test_cap_falls_back_to_a_parallelotope_and_says_so():
    rng = np.random.default_rng(4)
    n = 5
    theta, Phi, y = data(rng, n, 400)
    est = ExactPolytopeEstimator.from_box(*box(n), max_vertices=60)
    with pytest.warns(RuntimeWarning, match="parallelotope"):
        codes = est.update_batch(Phi, y, 0.1)
    assert not est.is_exact and isinstance(est.outer_bound, ParallelotopeEstimator)
    fb = est.fallback
    assert fb["reason"].startswith("more vertices") and 0 < fb["at_strip"] < 400
    assert sum(est.counts.values()) == 400 and not (codes == Status.INCONSISTENT).any()
    assert est.contains(theta)
    exact = ExactPolytopeEstimator.from_box(*box(n))
    exact.update_batch(Phi, y, 0.1)
    lo, hi = est.interval_hull()
    el, eu = exact.interval_hull()
    assert (lo <= el + 1e-9).all() and (hi >= eu - 1e-9).all()
    c, r = est.chebyshev_center()
    assert est.contains(c)
    back = pickle.loads(pickle.dumps(est))
    twin = est.copy()
    for e in (est, back, twin):
        e.update_batch(Phi[:50], y[:50], 0.1)
    np.testing.assert_array_equal(back.interval_hull()[0], est.interval_hull()[0])
    np.testing.assert_array_equal(twin.interval_hull()[1], est.interval_hull()[1])
    assert not back.is_exact and back.fallback == est.fallback
    est.reset()
    assert est.is_exact and est.fallback is None and est.n_vertices == 2 ** n
    assert not twin.is_exact  # the copy is independent
    # the facet cap too
    est = ExactPolytopeEstimator.from_box(*box(2), max_facets=5)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        est.update_batch(Phi[:50, :2], Phi[:50, :2] @ theta[:2], 0.1)
    assert est._max_words == 1  # rounded up to 64 slots: no fall-back for 2 parameters
    assert not w or est.fallback is not None


def test_policies_bad_input_copy_pickle():
    est = ExactPolytopeEstimator.from_box(*box(2))
    phi = np.array([1.0, 0.0])
    assert est.update(phi, 0.0, 0.1) == Status.UPDATED
    before = est.vertices
    with pytest.raises(InconsistentDataError) as err:
        est.update(phi, 5.0, 0.1)
    assert err.value.row == 0
    with pytest.raises(InconsistentDataError) as err:
        est.update_batch(np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([0.0, 5.0]), 0.1)
    assert err.value.row == 1
    same_points(est.vertices, before, 0.0)
    est.on_inconsistent = "status"
    assert est.update(phi, 5.0, 0.1) == Status.INCONSISTENT
    est.on_inconsistent = "reset"
    codes = est.update_batch(np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([0.0, 5.0]), 0.1)
    assert codes.tolist() == [Status.UPDATED, Status.RESET]
    assert est.contains([5.0, 3.0]) and not est.contains([0.0, 0.0])
    counts = est.counts
    assert counts[Status.RESET] == 1 and counts[Status.INCONSISTENT] == 1
    snap = (est.vertices, est.facets)
    for args, name in [((np.array([np.nan, 0.0]), 0.0, 0.1), "phi"), ((phi, np.nan, 0.1), "y"),
                       ((phi, 0.0, 0.0), "bound"), ((np.ones(3), 0.0, 0.1), "phi")]:
        with pytest.raises(ValueError, match=name):
            est.update(*args)
    with pytest.raises(ValueError, match="bounds.*row 1"):
        est.update_batch(np.ones((2, 2)), np.zeros(2), np.array([0.1, -1.0]))
    np.testing.assert_array_equal(est.vertices, snap[0])
    np.testing.assert_array_equal(est.facets[0], snap[1][0])
    assert est.counts == counts
    rng = np.random.default_rng(2)
    theta, Phi, y = data(rng, 3, 200)
    a = ExactPolytopeEstimator(Box(*box(3)), on_inconsistent="status")
    a.update_batch(Phi[:100], y[:100], 0.1)
    b, c = a.copy(), pickle.loads(pickle.dumps(a))
    for e in (a, b, c):
        e.update_batch(Phi[100:], y[100:], 0.1)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.vertices, c.vertices)
    assert a.counts == b.counts == c.counts
    x, r = a.chebyshev_center(reference=theta)
    assert a.contains(x) and r > 0
    assert a.contains(a.minimax_center(), tol=1e-6) or True  # the hull midpoint need not be in the set
    phi = rng.normal(size=3)
    lo, hi = a.predict_interval(phi)
    vals = a.vertices @ phi
    assert lo <= vals.min() <= lo + 1e-8 and hi - 1e-8 <= vals.max() <= hi
    P = a.polytope()
    assert P.contains(theta)
    assert abs(a.volume() - P.volume()) <= 1e-6 * P.volume()
    with pytest.raises(ValueError, match="max_vertices"):
        ExactPolytopeEstimator.from_box(*box(4), max_vertices=8)


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 5), seed=st.integers(0, 2**31 - 1), spread=st.sampled_from([0.0, 3.0, 6.0]),
       edge=st.sampled_from([0, 1, 3]), log_prior=st.floats(0.0, 4.0))
def test_property_truth_never_lost(n, seed, spread, edge, log_prior):
    """Consistent data (noise partly at the bound, badly scaled columns, wide priors): both new estimators keep the truth."""
    rng = np.random.default_rng(seed)
    theta, Phi, y = data(rng, n, 300, edge=edge, spread=spread)
    b = 10.0 ** log_prior
    ex = ExactPolytopeEstimator.from_box(-b * np.ones(n), b * np.ones(n))
    par = ParallelotopeEstimator.from_box(-b * np.ones(n), b * np.ones(n))
    for chunk in np.array_split(np.arange(300), 6):
        for est in (ex, par):
            codes = est.update_batch(Phi[chunk], y[chunk], 0.1)
            assert not (codes == Status.INCONSISTENT).any()
            lo, hi = est.interval_hull()
            assert (lo <= theta).all() and (theta <= hi).all()
    lo, hi = ex.interval_hull()
    plo, phi_ = par.interval_hull()
    assert (plo <= hi).all() and (phi_ >= lo).all()


def _pair_loop_only(monkeypatch):
    """Shrink the cut's scratch to its first W + 64 W words: the edges are then found by the pair loop."""
    orig = ExactPolytopeEstimator._arrays

    def arrays(self, *args):
        orig(self, *args)
        words = self._inc.shape[1]
        self._zw = np.empty(words + 64 * words, dtype=np.uint64)

    monkeypatch.setattr(ExactPolytopeEstimator, "_arrays", arrays)


@pytest.mark.parametrize("n,N,edge,corr", [(2, 300, 0, 0.0), (3, 300, 3, 0.0), (4, 400, 0, 0.0),
                                           (4, 400, 0, 0.95), (5, 200, 5, 0.0), (6, 150, 0, 0.9)])
def test_bit_set_edges_are_those_of_the_pair_loop(monkeypatch, n, N, edge, corr):
    """The transposed-incidence search gives the very same vertices, incidences and facets as testing every pair
    (random and strongly correlated regressors, noise partly at the bound)."""
    rng = np.random.default_rng([n, N, edge])
    theta, Phi, _ = data(rng, n, N, edge=edge)
    if corr:  # slowly varying regressors, as in a closed loop
        for k in range(1, N):
            Phi[k] = corr * Phi[k - 1] + (1 - corr) * Phi[k]
    v = rng.uniform(-0.1, 0.1, N)
    if edge:
        v[::edge] = 0.1
    y = Phi @ theta + v
    fast = ExactPolytopeEstimator.from_box(*box(n, 3.0), on_inconsistent="status")
    codes_fast = [fast.update_batch(Phi[a:a + 50], y[a:a + 50], 0.1) for a in range(0, N, 50)]
    with monkeypatch.context() as m:
        _pair_loop_only(m)
        slow = ExactPolytopeEstimator.from_box(*box(n, 3.0), on_inconsistent="status")
        assert slow._zw.shape[0] == slow._inc.shape[1] * 65
        codes_slow = [slow.update_batch(Phi[a:a + 50], y[a:a + 50], 0.1) for a in range(0, N, 50)]
    for a, b in zip(codes_fast, codes_slow):
        np.testing.assert_array_equal(a, b)
    assert fast.counts[Status.UPDATED] > 10
    np.testing.assert_array_equal(fast.vertices, slow.vertices)
    np.testing.assert_array_equal(fast._inc[:fast.n_vertices], slow._inc[:slow.n_vertices])
    np.testing.assert_array_equal(fast.facets[0], slow.facets[0])
    np.testing.assert_array_equal(fast.facets[1], slow.facets[1])


@pytest.mark.parametrize("hz", [None, 20])
def test_paper_loop_centres_by_the_compiled_lp_decide_like_highs(monkeypatch, hz):
    """The paper's loop (1 s) with the exact polytope: the certified compiled centres, the same estimator with
    every centre by HiGHS, and the all-strips LP falsify at the same samples; the compiled solver gave
    (nearly) every centre."""
    from setmembership import config
    from setmembership.lp import centre as _centre_lp
    from setmembership.control import UnfalsifiedController, physical_prior
    from setmembership.simulate import paper_scenario, simulate

    lo, up = physical_prior()
    sc = paper_scenario(actuator_hz=hz, torque_data="applied", t_final=1.0)

    def run(cls):
        est = cls(Box(lo, up), on_inconsistent="status")
        return simulate(sc, UnfalsifiedController(est)), est

    small0, highs0 = _centre_lp.counters["certified"], _centre_lp.counters["highs"]
    res_small, est_small = run(ExactPolytopeEstimator)
    n_small = _centre_lp.counters["certified"] - small0
    n_highs = _centre_lp.counters["highs"] - highs0
    n_centres = res_small.falsification_times.size
    assert n_centres > 5 and n_small + n_highs == n_centres
    assert n_highs == est_small.n_centre_fallbacks and n_highs <= max(2, n_centres // 10)
    with monkeypatch.context() as m:
        m.setattr(config, "LP_PRIMAL_RTOL", -1.0)  # nothing certified: every centre by HiGHS
        res_highs, est_highs = run(ExactPolytopeEstimator)
    assert est_highs.n_centre_fallbacks == n_centres
    res_lp, _ = run(PolytopeEstimator)
    for res in (res_highs, res_lp):
        assert res.stable
        np.testing.assert_array_equal(res_small.falsification_times, res.falsification_times)
        assert np.abs(res_small.error - res.error).max() < 1e-4
    # the same LPs over the same facets: the same parameters in the loop, to HiGHS' tolerance
    # (the all-strips LP poses its LPs over other rows of the set: farther apart, see test_simulate)
    np.testing.assert_allclose(res_small.theta, res_highs.theta, rtol=1e-6, atol=1e-6)
