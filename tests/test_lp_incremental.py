"""The incremental, warm-started, certified LP (setmembership.lp) against HiGHS."""

import numpy as np
import pytest
from scipy.optimize import linprog

from setmembership import Box, PolytopeEstimator, Status, config
from setmembership.lp.certify import certify_infeasible
from setmembership.lp.dual_simplex import IncrementalLP
from setmembership.lp.halfspaces import HalfspaceLP
from setmembership.lp.highs import tiebreak_lp


def highs(c, A, b, lo, up):
    bounds = [(None if not np.isfinite(l) else l, None if not np.isfinite(u) else u) for l, u in zip(lo, up)]
    return linprog(-c, A_ub=A, b_ub=b, bounds=bounds, method="highs",
                   options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})


def solve(c, A, b, lo, up, **kw):
    lp = IncrementalLP(A.shape[1])
    lp.add_rows(A, b)
    return lp.solve(c, lo, up, **kw), lp


@pytest.mark.parametrize("seed", range(6))
def test_random_lps_agree_with_highs(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(2, 9))
        m = int(rng.integers(1, 80))
        A = rng.normal(size=(m, n)) * rng.uniform(0.1, 10, size=(m, 1))
        b = rng.normal(size=m) if rng.random() < 0.3 else A @ rng.normal(size=n) * 0.1 + rng.uniform(0.1, 1, m)
        lo, up = -rng.uniform(1, 5, n), rng.uniform(1, 5, n)
        c = rng.normal(size=n)
        sol, lp = solve(c, A, b, lo, up)
        ref = highs(c, A, b, lo, up)
        assert sol.certified
        if ref.status == 0:
            assert sol.status == "optimal"
            assert abs(sol.value + ref.fun) <= 1e-8 * (1 + abs(ref.fun))
            assert (A @ sol.z - b <= 1e-9 * (1 + np.abs(b) + np.abs(A) @ np.abs(sol.z))).all()
        else:
            assert ref.status == 2 and sol.status == "infeasible"


def test_degenerate_many_rows_through_one_point_and_duplicates():
    rng = np.random.default_rng(3)
    n = 5
    x0 = rng.normal(size=n)
    D = rng.normal(size=(200, n))
    A = np.vstack([D, D[:50], D[:50] * 3.0])          # 200 rows through x0, 100 duplicates (scaled)
    b = A @ x0
    lo, up = x0 - 10, x0 + 10
    for _ in range(20):
        c = rng.normal(size=n)
        sol, _ = solve(c, A, b, lo, up)
        ref = highs(c, A, b, lo, up)
        assert sol.certified and sol.status == ref_status(ref)
        if ref.status == 0:
            assert abs(sol.value + ref.fun) <= 1e-8 * (1 + abs(ref.fun))


def ref_status(ref):
    return {0: "optimal", 2: "infeasible", 3: "unbounded"}[ref.status]


def test_thin_set():
    rng = np.random.default_rng(4)
    n = 6
    a = rng.normal(size=n)
    A = np.vstack([a, -a, rng.normal(size=(30, n))])
    b = np.r_[1.0 + 1e-9, -1.0, np.full(30, 5.0)]
    lo, up = -np.full(n, 3.0), np.full(n, 3.0)
    for _ in range(10):
        c = rng.normal(size=n)
        sol, _ = solve(c, A, b, lo, up)
        ref = highs(c, A, b, lo, up)
        assert sol.certified and sol.status == "optimal"
        assert abs(sol.value + ref.fun) <= 1e-7 * (1 + abs(ref.fun))
        assert abs(a @ sol.z - 1.0) <= 2e-9


def test_unbounded_direction_needs_the_box():
    # {x1 >= 0, x2 >= 0, x1 - x2 <= 1}: max x1 + x2 is unbounded
    A = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, -1.0]])
    b = np.array([0.0, 0.0, 1.0])
    c = np.array([1.0, 1.0])
    sol, _ = solve(c, A, b, np.full(2, -np.inf), np.full(2, np.inf))
    assert sol.status == "unbounded" and sol.certified
    assert c @ sol.ray > 0 and (A @ sol.ray <= 1e-12).all()
    sol, _ = solve(c, A, b, np.full(2, -5.0), np.full(2, 5.0))
    assert sol.status == "optimal" and sol.certified and sol.value == pytest.approx(10.0)
    # bounded without a box: max -x1 - x2 over the same set is 0
    sol, _ = solve(-c, A, b, np.full(2, -np.inf), np.full(2, np.inf))
    assert sol.status == "optimal" and sol.certified and abs(sol.value) < 1e-12


def test_infeasible_with_certificate():
    rng = np.random.default_rng(5)
    n = 4
    a = rng.normal(size=n)
    A = np.vstack([a, -a, rng.normal(size=(10, n))])
    b = np.r_[1.0, -1.0 - 1e-6, np.full(10, 2.0)]            # a'x <= 1 and a'x >= 1 + 1e-6
    lo, up = -np.full(n, 10.0), np.full(n, 10.0)
    sol, lp = solve(rng.normal(size=n), A, b, lo, up)
    assert sol.status == "infeasible" and sol.certified
    G, h = lp.rows
    assert certify_infeasible(sol.basis, sol.lam, G, h, np.zeros((0, n)), np.zeros(0), lo, up)
    # the same multipliers do not prove a feasible LP infeasible
    h2 = h.copy()
    h2[1] = -1.0 + 1e-6
    assert not certify_infeasible(sol.basis, sol.lam, G, h2, np.zeros((0, n)), np.zeros(0), lo, up)
    assert highs(np.zeros(n), A, b, lo, up).status == 2


def strips(rng, n, k, noise=1.0):
    theta = rng.normal(size=n)
    Phi = rng.normal(size=(k, n)) * rng.uniform(0.2, 5.0, size=(k, 1))
    y = Phi @ theta + rng.uniform(-noise, noise, size=k)
    return theta, Phi, y


def test_replay_of_strips_warm_chebyshev_and_tiebreak_match_highs():
    """Strips of a 36-parameter linear model added one at a time: every warm re-solve certified, its
    radius equal to a cold HiGHS solve's, the tie-broken centre equal to HiGHS' tie-break."""
    rng = np.random.default_rng(6)
    n = 36
    theta, Phi, y = strips(rng, n, 600)
    L, U = -np.full(n, 20.0), np.full(n, 20.0)
    H = HalfspaceLP(n)
    H.add(np.vstack([np.eye(n), -np.eye(n)]), np.r_[U, -L])
    warm = 0
    for k in range(Phi.shape[0]):
        nr = np.linalg.norm(Phi[k])
        H.add(np.vstack([Phi[k], -Phi[k]]) / nr, np.array([y[k] + 1.0, -(y[k] - 1.0)]) / nr)
        out = H.chebyshev(L, U)
        assert out is not None
        x, r, sol = out
        warm += sol.warm
        if k % 150 == 149:
            An, bn = H.rows
            c = np.r_[np.zeros(n), 1.0]
            ref = linprog(-c, A_ub=np.hstack([An, np.ones((An.shape[0], 1))]), b_ub=bn,
                          bounds=[(None, None)] * (n + 1), method="highs")
            assert abs(r - ref.x[n]) <= 1e-7 * abs(ref.x[n])
            r_min = r - config.LP_TIE_RTOL * abs(r)
            ref_point = np.zeros(n)
            xt = H.tiebreak(r_min, ref_point, L, U, sol)
            rt = tiebreak_lp(An, bn, r, ref_point)
            if xt is not None:  # certified and unique: the point of any exact solver
                np.testing.assert_allclose(xt, rt.x[:n], atol=1e-6 * (1 + np.abs(rt.x[:n]).max()))
    assert warm >= Phi.shape[0] - 1


def test_estimator_lps_match_the_highs_path(monkeypatch):
    """interval_hull and predict_interval by the incremental LP bound the set like HiGHS does; with
    nothing certifiable every LP goes to HiGHS and is counted."""
    rng = np.random.default_rng(7)
    n = 8
    theta, Phi, y = strips(rng, n, 200, noise=0.5)
    est = PolytopeEstimator(Box(-10 * np.ones(n), 10 * np.ones(n)))
    est.update_batch(Phi, y, 0.5)
    lo, hi = est.interval_hull()
    c, r = est.chebyshev_center()
    P = rng.normal(size=(5, n))
    plo, phi_ = est.predict_interval(P)
    assert est.n_lp_fallbacks == 0
    assert (lo <= theta).all() and (theta <= hi).all()
    ref = est.copy()
    ref._lp.clear()
    with monkeypatch.context() as mp:
        mp.setattr(config, "LP_PRIMAL_RTOL", -1.0)            # nothing certified: all by HiGHS
        lo2, hi2 = ref.interval_hull()
        plo2, phi2 = ref.predict_interval(P)
        c2, r2 = ref.chebyshev_center()
    assert ref.n_lp_fallbacks > 2 * n
    scale = 1e-7 * (1 + np.abs(hi2 - lo2).max())
    np.testing.assert_allclose(lo, lo2, atol=scale)
    np.testing.assert_allclose(hi, hi2, atol=scale)
    np.testing.assert_allclose(plo, plo2, atol=1e-7 * (1 + np.abs(plo2).max()))
    np.testing.assert_allclose(phi_, phi2, atol=1e-7 * (1 + np.abs(phi2).max()))
    assert abs(r - r2) <= 1e-7 * r2
    np.testing.assert_allclose(c, c2, atol=1e-6)


def test_estimator_lp_state_survives_copy_reset_and_rollback():
    rng = np.random.default_rng(8)
    n = 4
    theta, Phi, y = strips(rng, n, 60, noise=0.3)
    est = PolytopeEstimator(Box(-5 * np.ones(n), 5 * np.ones(n)), on_inconsistent="status")
    est.update_batch(Phi[:30], y[:30], 0.3)
    c1, r1 = est.chebyshev_center()
    twin = est.copy()
    est.update_batch(Phi[30:], y[30:], 0.3)
    c2, _ = est.chebyshev_center()
    assert est._lp.m == twin._lp.m + 2 * (est.n_strips - twin.n_strips)
    np.testing.assert_array_equal(twin.chebyshev_center(c1)[0], twin.chebyshev_center(c1)[0])
    assert abs(twin.chebyshev_center()[1] - r1) <= 1e-9 * r1
    # an inconsistent strip leaves the set (and its LP answers) as they were
    before = est.interval_hull()
    assert est.update(Phi[0], y[0] + 100.0, 0.1) == Status.INCONSISTENT
    after = est.interval_hull()
    np.testing.assert_allclose(before, after, atol=1e-9)
    est.reset()
    lo, hi = est.interval_hull()
    np.testing.assert_allclose(lo, -5 * np.ones(n), atol=1e-8)
    np.testing.assert_allclose(hi, 5 * np.ones(n), atol=1e-8)


def test_paper_loop_decides_like_highs(monkeypatch):
    """The two-link paper loop (1 s) with the all-strips polytope: the incremental LP and HiGHS for every
    LP falsify at the same samples and put the same parameters in the loop."""
    from setmembership.control import UnfalsifiedController, physical_prior
    from setmembership.simulate import paper_scenario, simulate

    lo, up = physical_prior()
    sc = paper_scenario(torque_data="applied", t_final=1.0)

    def run():
        est = PolytopeEstimator(Box(lo, up), on_inconsistent="status")
        return simulate(sc, UnfalsifiedController(est)), est

    res_inc, est_inc = run()
    with monkeypatch.context() as mp:
        mp.setattr(config, "LP_PRIMAL_RTOL", -1.0)            # nothing certified: every LP by HiGHS
        res_h, est_h = run()
    assert res_inc.falsification_times.size > 5
    assert est_h.n_lp_fallbacks > est_inc.n_lp_fallbacks
    np.testing.assert_array_equal(res_inc.falsification_times, res_h.falsification_times)
    np.testing.assert_allclose(res_inc.theta, res_h.theta, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("name", ["lp", "validated"])
def test_ur5_loop_decides_like_highs(monkeypatch, name):
    """UR5 (pinocchio), 0.55 s, past the load switch at 0.5 s: the LP and validated controllers falsify at
    the same samples and put the same parameters in the loop with the incremental LP as with every LP by
    HiGHS (nothing certifiable)."""
    pytest.importorskip("pinocchio")
    from setmembership.plants.urdf import URDFArm
    from setmembership.experiments.robot import robot_controllers, robot_scenario
    from setmembership.simulate import simulate

    arm = URDFArm.from_example("ur5")
    sc = robot_scenario(arm, t_final=0.55)

    def run():
        ctrl = robot_controllers(arm, sc)[name]
        est = ctrl.estimator
        return simulate(sc, ctrl), getattr(est, "polytope_estimator", est)

    res_inc, est_inc = run()
    with monkeypatch.context() as mp:
        mp.setattr(config, "LP_PRIMAL_RTOL", -1.0)            # nothing certified: every LP by HiGHS
        res_h, est_h = run()
    assert res_inc.falsification_times.size > 5
    assert est_h.n_lp_fallbacks > est_inc.n_lp_fallbacks
    np.testing.assert_array_equal(res_inc.falsification_times, res_h.falsification_times)
    np.testing.assert_allclose(res_inc.theta, res_h.theta, rtol=1e-6, atol=1e-6)


# ------------------------------------------------------------------ the row-scan kernels
def _ratio_case(rng, m, n, kind):
    G = rng.normal(size=(m, n))
    z = rng.normal(size=n)
    d = rng.normal(size=n)
    if kind == "degenerate":      # many rows through z: zero slack, ties of the ratio test
        h = G @ z
        h[::3] += rng.uniform(0, 1, size=h[::3].shape)
    elif kind == "parallel":      # nearly parallel rows, tiny g'd for some
        G = np.repeat(G[:5], m // 5, axis=0) + 1e-9 * rng.normal(size=(5 * (m // 5), n))
        G[::7] -= np.outer(G[::7] @ d / (d @ d), d)   # g'd ~ 0 up to rounding
        h = G @ z + rng.uniform(0, 1e-3, size=G.shape[0])
    else:
        h = G @ z + rng.uniform(0, 2, size=m)
    return G, h, z, d


@pytest.mark.parametrize("kind", ["random", "degenerate", "parallel"])
def test_primal_ratio_screen_keeps_every_row_the_exact_test_keeps(kind):
    """_ratio_may_block is False only for rows that are no candidate and cannot lower the bound; the whole
    ratio test equals the naive two-pass oracle (tests/reference.py)."""
    from setmembership.lp.dual_simplex import _primal_ratio, _ratio_may_block
    from tests.reference import ref_primal_ratio_rows

    rng = np.random.default_rng(11)
    for _ in range(30):
        G, h, z, d = _ratio_case(rng, 60, int(rng.integers(2, 40)), kind)
        m, n = G.shape
        dn = np.abs(d).max()
        gd, gn = G @ d, np.abs(G).sum(axis=1)
        r = np.maximum(h - G @ z, 0.0) / np.where(gd > 0, gd, 1.0)
        for T in np.r_[np.inf, np.quantile(r[gd > 0], [0.0, 0.1, 0.5]) if (gd > 0).any() else []]:
            for i in range(m):
                if gd[i] > 1e-11 * gn[i] * dn * (1 + 1e-9) and r[i] <= T * (1 + 1e-12) * (1 - 1e-9):
                    assert _ratio_may_block(G, i, d, z, h[i], n, dn, T)
        for bland in (False, True):
            p = n
            E, hE = np.zeros((0, p)), np.zeros(0)
            inb = np.zeros(2 * p + m, dtype=np.uint8)
            inb[:2 * p] = 1                         # bounds in the basis: only the stored rows compete
            rs = np.zeros(3 * (2 * p + m))
            q, t = _primal_ratio(np.ascontiguousarray(G), h, m, E, hE, np.full(p, -np.inf), np.full(p, np.inf), z, d,
                                 inb, p, p, 0, 1e-11, bland, rs)
            rq, rt = ref_primal_ratio_rows(G, h, z, d, 1e-11, bland)
            assert (q - 2 * p if q >= 0 else -1) == rq
            assert t == pytest.approx(rt, rel=1e-9, abs=1e-300)


def test_row_scan_kernels_match_numpy():
    from setmembership.lp.dual_simplex import _min_slack, _slacks, _violated_rows

    rng = np.random.default_rng(12)
    for m, n in [(0, 3), (1, 1), (57, 9), (400, 37)]:
        G = rng.normal(size=(m + 5, n + 1))             # a store with spare capacity and an extra column
        h = rng.normal(size=m + 5)
        x = rng.normal(size=n)
        s = h[:m] - G[:m, :n] @ x
        assert _min_slack(G, h, m, x, n) == (pytest.approx(s.min(), abs=1e-12) if m else np.inf)
        out = np.empty(m)
        _slacks(G, h, m, x, n, out)
        np.testing.assert_allclose(out, s, atol=1e-12)
        z = rng.normal(size=n + 1)
        skip = np.full(m, -1, dtype=np.int64)
        skip[::4] = 0                                   # rows already in the working set
        idx, val = np.empty(m, dtype=np.int64), np.empty(m)
        tol = 1e-11
        k = _violated_rows(G, h, m, z, n + 1, tol, skip, idx, val)
        rel = (G[:m] @ z - h[:m]) / (1 + np.abs(h[:m]) + np.abs(G[:m] * z).sum(axis=1))
        want = np.flatnonzero((rel > tol) & (skip < 0))
        np.testing.assert_array_equal(idx[:k], want)
        np.testing.assert_allclose(val[:k], rel[want], rtol=1e-12)


@pytest.mark.parametrize("kind", ["random", "thin", "degenerate"])
def test_sifted_support_lps_with_witness_match_highs(monkeypatch, kind):
    """Above LP_SIFT_MIN_ROWS rows (the working-set path): interval_hull (upper bounds, then lower ones, each
    from the last optimum) and predict_interval with the estimator's witness as the working set's point bound
    the set like HiGHS on every row, with no fallback; a second hull is warm (few pivots, degenerate optima)."""
    rng = np.random.default_rng({"random": 21, "thin": 22, "degenerate": 23}[kind])
    n = 7
    theta, Phi, y = strips(rng, n, 700, noise={"random": 1.0, "thin": 0.5, "degenerate": 0.5}[kind])
    bound = 1.0 if kind == "random" else 0.5
    if kind == "thin":                                     # nearly collinear regressors: a long, thin set
        Phi = Phi[:, :1] * np.ones(n) + 1e-3 * Phi
        y = Phi @ theta + rng.uniform(-bound, bound, size=y.size)
    if kind == "degenerate":                               # duplicated strips and strips touching theta
        Phi = np.vstack([Phi, Phi[:200]])
        y = np.r_[y, Phi[:200] @ theta + bound]
    est = PolytopeEstimator(Box(-20 * np.ones(n), 20 * np.ones(n)), on_inconsistent="status")
    assert est.offer_witness(theta)
    est.update_batch(Phi, y, bound)
    P = rng.normal(size=(6, n))
    plo, phi_ = est.predict_interval(P)
    p0 = est._lp.lp.n_pivots
    lo, hi = est.interval_hull()
    p1 = est._lp.lp.n_pivots
    assert est._lp.m > config.LP_SIFT_MIN_ROWS
    assert est.n_lp_fallbacks == 0
    lo_b, hi_b = est.interval_hull()
    assert est._lp.lp.n_pivots - p1 <= 0.1 * (p1 - p0)       # warm: each LP from its own optimum
    np.testing.assert_allclose(lo, lo_b, atol=1e-9)  # the same LPs, dual bounds over the tighter box
    np.testing.assert_allclose(hi, hi_b, atol=1e-9)
    ref = est.copy()
    ref._lp.clear()
    with monkeypatch.context() as mp:
        mp.setattr(config, "LP_PRIMAL_RTOL", -1.0)            # nothing certified: all by HiGHS
        lo2, hi2 = ref.interval_hull()
        plo2, phi2 = ref.predict_interval(P)
    assert ref.n_lp_fallbacks >= 2 * n + 12
    scale = 1e-7 * (1 + np.abs(hi2 - lo2).max())
    np.testing.assert_allclose(lo, lo2, atol=scale)
    np.testing.assert_allclose(hi, hi2, atol=scale)
    np.testing.assert_allclose(plo, plo2, atol=1e-7 * (1 + np.abs(plo2).max()))
    np.testing.assert_allclose(phi_, phi2, atol=1e-7 * (1 + np.abs(phi2).max()))
    assert (lo <= theta).all() and (theta <= hi).all()
    assert (plo <= P @ theta + 1e-9).all() and (P @ theta <= phi_ + 1e-9).all()
