"""The compiled centre on the incremental LP's simplex (setmembership.lp.centre) against HiGHS.

Random, degenerate, thin, unbounded-direction and empty sets; the exact polytope's and the
parallelotope's centres against their HiGHS paths; a no-certificate fallback that is counted;
the same answers with numba's JIT off.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from setmembership import Box, ExactPolytopeEstimator, ParallelotopeEstimator, config, kernels
from setmembership.lp import centre as lpc
from setmembership.lp.highs import chebyshev_lp, linprog, row_norms, tiebreak_lp


def highs_cheb_in_box(An, bn, L, U):
    """max r s.t. An x + r <= bn, L <= x <= U (r free) by HiGHS: (radius, x)."""
    n = An.shape[1]
    c = np.zeros(n + 1)
    c[n] = -1.0
    res = linprog(c, A_ub=np.hstack([An, np.ones((An.shape[0], 1))]), b_ub=bn,
                  bounds=[(L[j], U[j]) for j in range(n)] + [(None, None)], method="highs",
                  options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    assert res.status == 0
    return -res.fun, res.x[:n]


def unit(A, b):
    nr = row_norms(A)
    return A / nr[:, None], b / nr


def random_polytope(rng, n, m):
    A = rng.normal(size=(m, n))
    A = np.vstack([A, np.eye(n), -np.eye(n)])
    xs = rng.normal(size=n)
    b = A @ xs + rng.uniform(0.1, 1.0, A.shape[0])
    return unit(A, b) + (xs,)


@pytest.mark.parametrize("seed", range(30))
def test_random_centres_agree_with_highs(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 9)), int(rng.integers(1, 80))
    An, bn, xs = random_polytope(rng, n, m)
    L, U = xs - 10.0, xs + 10.0
    ref = xs + rng.normal(size=n)
    r_h, _ = highs_cheb_in_box(An, bn, L, U)
    for shortcut in (True, False):
        out = lpc.tiebroken_centre(An, bn, xs, L, U, ref, unique_shortcut=shortcut)
        if out is None:  # a counted fallback (undecided uniqueness)
            continue
        x, r = out
        assert abs(r - r_h) <= 1e-9 * (1 + abs(r_h)) + 2 * config.LP_TIE_RTOL * abs(r_h)
        assert (An @ x + r <= bn + 1e-9 * (1 + np.abs(bn))).all()
        if not shortcut:
            # the tie-break's optimum is certified unique: HiGHS' tie-break point, to its tolerance
            h = tiebreak_lp(An, bn, r_h, ref)
            assert h.status == 0
            np.testing.assert_allclose(x, h.x[:n], atol=1e-6 * (1 + np.abs(x).max()))


def test_most_random_centres_are_certified():
    rng = np.random.default_rng(99)
    before = dict(lpc.counters)
    for _ in range(40):
        n, m = int(rng.integers(2, 7)), int(rng.integers(5, 60))
        An, bn, xs = random_polytope(rng, n, m)
        lpc.tiebroken_centre(An, bn, xs, xs - 10, xs + 10, xs)
    assert lpc.counters["certified"] - before["certified"] >= 36


@pytest.mark.parametrize("seed", range(6))
def test_degenerate_rows_through_the_centre(seed):
    """The cube's facets repeated and random rows tangent to its inscribed ball: all active at the optimum."""
    rng = np.random.default_rng(50 + seed)
    n = int(rng.integers(2, 7))
    Q = rng.normal(size=(3 * n, n))
    A = np.vstack([np.eye(n), -np.eye(n), np.eye(n), -np.eye(n)[:1], Q / np.linalg.norm(Q, axis=1)[:, None]])
    b = np.ones(A.shape[0])
    for ref in (np.zeros(n), 2 * np.ones(n), rng.normal(size=n)):
        for shortcut in (True, False):
            out = lpc.tiebroken_centre(A, b, 0.3 * np.ones(n), -2 * np.ones(n), 2 * np.ones(n), ref, shortcut)
            if out is None:
                continue  # counted: undecided uniqueness on this degenerate vertex
            x, r = out
            # the tie-break may move by LP_TIE_RTOL towards the reference
            np.testing.assert_allclose(x, 0.0, atol=2 * config.LP_TIE_RTOL)
            assert abs(r - 1.0) <= 2 * config.LP_TIE_RTOL


def test_long_rectangle_tiebreak_matches_highs():
    A = np.vstack([np.eye(2), -np.eye(2)])
    b = np.array([2.0, 1.0, 2.0, 1.0])
    ref = np.array([5.0, 0.3])
    out = lpc.tiebroken_centre(A, b, np.zeros(2), -3 * np.ones(2), 3 * np.ones(2), ref)
    assert out is not None
    h = tiebreak_lp(A, b, 1.0, ref)
    np.testing.assert_allclose(out[0], h.x[:2], atol=1e-9)
    assert abs(out[0][0] - 1.0) < 1e-5 and out[1] > 0.99


@pytest.mark.parametrize("width", [1e-3, 1e-6, 1e-9])
def test_thin_slabs(width):
    rng = np.random.default_rng(4)
    n = 4
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    A = np.vstack([Q, -Q])
    b = np.r_[1.0, 1.0, 1.0, 0.5 * width, 1.0, 1.0, 1.0, 0.5 * width]
    An, bn = unit(A, b)
    for shortcut in (True, False):
        out = lpc.tiebroken_centre(An, bn, np.zeros(n), -2 * np.ones(n), 2 * np.ones(n), np.zeros(n), shortcut)
        if out is None:
            continue
        x, r = out
        ref = chebyshev_lp(An, bn)
        assert abs(r - 0.5 * width) <= 1e-12 + 1e-6 * width
        assert abs(r - ref.value) <= 1e-10


def test_unbounded_direction_is_closed_by_the_box():
    """A half-strip unbounded along x_1: the box bounds the LP, the answer is HiGHS' over the same bounds."""
    A = np.array([[0.0, 1.0], [0.0, -1.0], [-1.0, 0.0]])
    b = np.array([1.0, 1.0, 0.0])
    L, U = np.array([-1.0, -2.0]), np.array([50.0, 2.0])
    out = lpc.tiebroken_centre(A, b, np.array([3.0, 0.0]), L, U, np.array([3.0, 0.5]), unique_shortcut=False)
    assert out is not None
    x, r = out
    r_h, _ = highs_cheb_in_box(A, b, L, U)
    assert abs(r - r_h) <= 2 * config.LP_TIE_RTOL and abs(r_h - 1.0) <= 1e-12
    # among the centres (x_1 >= 1, x_2 = 0) the closest to the reference in the L1 norm
    np.testing.assert_allclose(x, [3.0, 0.0], atol=1e-5)


def test_empty_set_is_not_a_centre_and_is_counted():
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([-1.0, -1.0, 1.0, 1.0])  # x_1 <= -1 and x_1 >= 1
    before = lpc.counters["reasons"].get("stage 1 radius not positive", 0)
    assert lpc.tiebroken_centre(A, b, np.zeros(2), -3 * np.ones(2), 3 * np.ones(2), np.zeros(2)) is None
    assert lpc.counters["reasons"]["stage 1 radius not positive"] == before + 1


def test_bad_box_is_refused():
    A = np.vstack([np.eye(2), -np.eye(2)])
    with pytest.raises(ValueError, match="L, U"):
        lpc.tiebroken_centre(A, np.ones(4), np.zeros(2), np.full(2, -np.inf), np.ones(2), np.zeros(2))


def _exact_with_strips(n, N, seed):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-0.5, 0.5, n)
    Phi = rng.normal(size=(N, n))
    y = Phi @ theta + rng.uniform(-0.1, 0.1, N)
    est = ExactPolytopeEstimator.from_box(-np.ones(n), np.ones(n), on_inconsistent="status")
    est.update_batch(Phi, y, 0.1)
    return est, theta


def _highs_centre(est, reference):
    A, b = est.facets
    fast = est._unique_chebyshev(A, b)
    if fast is not None:
        return fast
    return est._chebyshev_of(A, b, reference, small_lp=False)


@pytest.mark.parametrize("n,N,seed", [(2, 5, 0), (2, 200, 1), (3, 8, 2), (4, 20, 3), (4, 500, 4), (5, 60, 5)])
def test_exact_polytope_centre_is_highs_tiebroken_centre(n, N, seed):
    est, theta = _exact_with_strips(n, N, seed)
    rng = np.random.default_rng(seed)
    for ref in (None, theta, theta + rng.normal(size=n), 3.0 * np.ones(n)):
        before = est.n_centre_fallbacks
        x, r = est.chebyshev_center(ref)
        xh, rh = _highs_centre(est, est.center if ref is None else ref)
        scale = 1 + np.abs(xh).max()
        np.testing.assert_allclose(x, xh, atol=1e-7 * scale)
        assert abs(r - rh) <= 1e-7 * scale
        assert est.contains(x) and r > 0
        assert est.n_centre_fallbacks - before in (0, 1)


def test_no_certificate_falls_back_to_highs_and_is_counted(monkeypatch):
    est, theta = _exact_with_strips(3, 40, 7)
    x_small, r_small = est.chebyshev_center(theta)
    before = est.n_centre_fallbacks
    highs_before = lpc.counters["highs"]
    monkeypatch.setattr(config, "LP_PRIMAL_RTOL", -1.0)  # no answer can be certified
    x, r = est.chebyshev_center(theta)
    assert est.n_centre_fallbacks == before + 1
    assert lpc.counters["highs"] == highs_before + 1
    assert lpc.counters["reasons"]["stage 1 not certified"] >= 1
    np.testing.assert_allclose(x, x_small, atol=1e-7)
    assert abs(r - r_small) <= 1e-7


@pytest.mark.parametrize("n", [4, 12])
def test_parallelotope_centre_agrees_with_highs(n):
    rng = np.random.default_rng(8)
    par = ParallelotopeEstimator(Box(-np.ones(n), np.ones(n)))
    theta = rng.uniform(-0.5, 0.5, n)
    Phi = rng.normal(size=(50 * n, n))
    par.update_batch(Phi, Phi @ theta + rng.uniform(-0.1, 0.1, Phi.shape[0]), 0.1)
    for ref in (None, theta, 2 * np.ones(n)):
        x, r = par.chebyshev_center(ref)
        xh, rh = par._chebyshev_of(*par.halfspaces(), ref, small_lp=False)
        np.testing.assert_allclose(x, xh, atol=1e-7)
        assert abs(r - rh) <= 1e-7


def test_bad_reference_raises_and_leaves_the_set():
    est, theta = _exact_with_strips(3, 30, 9)
    V = est.vertices
    for bad in (np.array([np.nan, 0.0, 0.0]), np.zeros(2)):
        with pytest.raises(ValueError, match="reference"):
            est.chebyshev_center(bad)
    np.testing.assert_array_equal(est.vertices, V)


_JIT_OFF = r"""
import numpy as np
from setmembership.lp import centre as lpc
from setmembership.lp.highs import row_norms, tiebreak_lp
rng = np.random.default_rng(3)
for n, m in ((2, 6), (3, 10)):
    A = np.vstack([rng.normal(size=(m, n)), np.eye(n), -np.eye(n)])
    b = A @ np.zeros(n) + rng.uniform(0.2, 1.0, A.shape[0])
    nr = row_norms(A)
    An, bn = A / nr[:, None], b / nr
    out = lpc.tiebroken_centre(An, bn, np.zeros(n), -5 * np.ones(n), 5 * np.ones(n), np.ones(n), False)
    print(n, None if out is None else ' '.join(repr(float(v)) for v in (*out[0], out[1])))
A = np.vstack([np.eye(2), -np.eye(2)])
out = lpc.tiebroken_centre(A, np.array([2.0, 1.0, 2.0, 1.0]), np.zeros(2), -3 * np.ones(2), 3 * np.ones(2),
                           np.array([5.0, 0.3]))
print("rect", " ".join(repr(float(v)) for v in (*out[0], out[1])))
"""


def test_same_answers_with_the_jit_off():
    """The kernels run as plain Python (NUMBA_DISABLE_JIT=1) and give the compiled answers."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    off = subprocess.run([sys.executable, "-c", _JIT_OFF], capture_output=True, text=True, timeout=600, env=env)
    assert off.returncode == 0, off.stderr
    on = subprocess.run([sys.executable, "-c", _JIT_OFF], capture_output=True, text=True, timeout=600)
    assert on.returncode == 0, on.stderr
    lines_off, lines_on = off.stdout.split("\n"), on.stdout.split("\n")
    assert len(lines_off) == len(lines_on) >= 3
    for a, b in zip(lines_off, lines_on):
        if not a:
            continue
        va = [float(t) for t in a.split()[1:]]
        vb = [float(t) for t in b.split()[1:]]
        np.testing.assert_allclose(va, vb, rtol=0, atol=1e-12)
    assert "rect" in off.stdout and "None" not in off.stdout


def test_exact_polytope_interior_point_for_qhull():
    """The interior point of the qhull repair and rebuild: the compiled centre, HiGHS' radius; HiGHS without it."""
    est, theta = _exact_with_strips(3, 40, 12)
    A, b = est.facets
    An, bn = unit(A, b)
    lo, hi = est.interval_hull()
    x, r = est._interior_point(An, bn, est.center, lo, hi)
    ref = chebyshev_lp(An, bn)
    assert abs(r - ref.value) <= 2 * config.LP_TIE_RTOL * abs(ref.value) + 1e-12
    assert (An @ x + r <= bn + 1e-12).all()
    # an infinite box: straight to HiGHS
    x2, r2 = est._interior_point(An, bn, est.center, np.full(3, -np.inf), hi)
    assert abs(r2 - ref.value) <= 1e-9


def test_repair_gives_the_same_set_with_either_interior_point(monkeypatch):
    """A strip applied by qhull (the repair path) around the compiled centre and around HiGHS' centre."""
    rng = np.random.default_rng(13)
    phi = rng.normal(size=3)

    def repaired(use_compiled):
        est, theta = _exact_with_strips(3, 40, 12)
        y = float(phi @ est.center)
        if not use_compiled:
            monkeypatch.setattr(lpc, "tiebroken_centre", lambda *a, **k: None)
        code = est._repair(phi, y, 0.05)
        monkeypatch.undo()
        return code, est

    before = lpc.counters["certified"]
    code_c, est_c = repaired(True)
    assert lpc.counters["certified"] == before + 1  # the compiled centre gave the point
    code_h, est_h = repaired(False)
    assert code_c == code_h == kernels.UPDATED
    Vc, Vh = est_c.vertices, est_h.vertices
    assert Vc.shape == Vh.shape and Vc.shape[0] > 4
    Vc, Vh = Vc[np.lexsort(Vc.T)], Vh[np.lexsort(Vh.T)]
    np.testing.assert_allclose(Vc, Vh, atol=1e-9)
