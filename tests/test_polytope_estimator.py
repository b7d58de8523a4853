"""Tests of PolytopeEstimator: the exact unfalsified set and its LP centres."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from setmembership import config
from setmembership.estimators.polytope import PolytopeEstimator
from setmembership.sets import Box, Ellipsoid, Polytope
from setmembership.status import InconsistentDataError, Status


# --------------------------------------------------------------- helpers
def make_problem(rng, n, m, scale_spread=0.0, bound=1.0, exact_edge=0.0):
    """Random strips around a truth; noise uniform in [-bound, bound], some exactly at +-bound."""
    theta = rng.uniform(-1.0, 1.0, n)
    col_scale = 10.0 ** rng.uniform(-scale_spread, scale_spread, n)
    Phi = rng.normal(size=(m, n)) * col_scale
    g = bound * 10.0 ** rng.uniform(-1, 0.5, m)
    v = rng.uniform(-1.0, 1.0, m) * g
    edge = rng.random(m) < exact_edge
    v[edge] = np.where(rng.random(edge.sum()) < 0.5, -1.0, 1.0) * g[edge]
    y = Phi @ theta + v
    return theta, Phi, y, g


def box(n, half=100.0):
    return Box(-half * np.ones(n), half * np.ones(n))


def state_arrays(est):
    """Everything an estimator holds, for bit-for-bit comparisons."""
    out = {}
    for k, v in est.__dict__.items():
        if isinstance(v, np.ndarray):
            out[k] = v.copy()
        elif k != "n_solves" and isinstance(v, (int, float, str, bool, type(None))):
            out[k] = v
    return out


def assert_same_state(before, after):
    assert before.keys() == after.keys()
    for k in before:
        a, b = before[k], after[k]
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape and a.dtype == b.dtype, k
            assert a.tobytes() == b.tobytes(), k
        else:
            assert a == b or (a != a and b != b), k


def vertices_2d(A, b, tol=1e-9):
    """All vertices of {A x <= b} in 2-D by intersecting every pair of lines (brute force)."""
    pts = []
    for i, j in itertools.combinations(range(A.shape[0]), 2):
        M = A[[i, j]]
        if abs(np.linalg.det(M)) < 1e-12 * np.linalg.norm(M[0]) * np.linalg.norm(M[1]):
            continue
        x = np.linalg.solve(M, b[[i, j]])
        scale = np.maximum(np.abs(b), np.abs(A) @ np.abs(x)) + 1.0
        if (A @ x - b <= tol * scale).all():
            pts.append(x)
    return np.array(pts)


def inscribed_radius(A, b, x):
    return float(((b - A @ x) / np.linalg.norm(A, axis=1)).min())


# ------------------------------------------------------------ soundness
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize("spread", [0.0, 3.0])
def test_truth_always_inside(n, spread):
    rng = np.random.default_rng(100 * n + int(spread))
    for trial in range(3):
        theta, Phi, y, g = make_problem(rng, n, 40, scale_spread=spread, exact_edge=0.2)
        est = PolytopeEstimator(box(n))
        for i in range(Phi.shape[0]):
            st_ = est.update(Phi[i], y[i], g[i])
            assert st_ in (Status.UPDATED, Status.NO_INFORMATION)
            assert est.contains(theta)
            # the witness (when there is one: a degenerate set may have none) is inside exactly
            assert est.witness is None or est.contains(est.witness, tol=0.0)
        lo, hi = est.interval_hull()
        assert (lo <= theta).all() and (theta <= hi).all()
        c, r = est.chebyshev_center()
        assert est.contains(c) and r >= 0


def test_truth_inside_nearly_collinear_regressors():
    rng = np.random.default_rng(7)
    n = 4
    theta = rng.uniform(-1, 1, n)
    base = rng.normal(size=n)
    est = PolytopeEstimator(box(n), on_inconsistent="raise")
    for i in range(200):
        phi = base + 1e-6 * rng.normal(size=n)
        g = 0.5
        y = phi @ theta + g * (1.0 if i % 3 == 0 else -1.0 if i % 3 == 1 else rng.uniform(-1, 1))
        est.update(phi, y, g)
        assert est.contains(theta)
    lo, hi = est.interval_hull()
    assert (lo <= theta).all() and (theta <= hi).all()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 6), m=st.integers(1, 30),
       spread=st.floats(0.0, 4.0))
def test_truth_inside_property(seed, n, m, spread):
    rng = np.random.default_rng(seed)
    theta, Phi, y, g = make_problem(rng, n, m, scale_spread=spread, exact_edge=0.5)
    est = PolytopeEstimator(box(n))
    statuses = est.update(Phi, y, g)
    assert not np.isin(statuses, [Status.INCONSISTENT, Status.RESET]).any()
    assert est.contains(theta)
    lo, hi = est.interval_hull()
    assert (lo <= theta).all() and (theta <= hi).all()


def test_update_batch_equals_sequential():
    rng = np.random.default_rng(3)
    theta, Phi, y, g = make_problem(rng, 3, 300)
    g[:20] = 1e4                         # a few strips that contain the prior: NO_INFORMATION
    seq = PolytopeEstimator(box(3))
    s1 = np.array([seq.update(Phi[i], y[i], g[i]) for i in range(len(y))], dtype=np.int8)
    bat = PolytopeEstimator(box(3))
    s2 = bat.update_batch(Phi, y, g)
    assert s2.dtype == np.int8
    np.testing.assert_array_equal(s1, s2)
    assert (s2[:20] == Status.NO_INFORMATION).all()
    np.testing.assert_array_equal(seq.A, bat.A)
    np.testing.assert_array_equal(seq.b, bat.b)
    assert bat.n_strips == 280 and bat.n_constraints == 6 + 2 * 280


# ------------------------------------------------------------- storage
def test_storage_amortised_doubling_and_halfspaces():
    rng = np.random.default_rng(1)
    theta, Phi, y, g = make_problem(rng, 2, 1000)
    est = PolytopeEstimator(box(2))
    buffers = set()
    for i in range(len(y)):
        est.update(Phi[i], y[i], g[i])
        buffers.add(id(est._phi))
    assert len(buffers) <= 1 + int(np.ceil(np.log2(1000 / 64))) + 1
    m = est.n_strips
    A, b = est.A, est.b
    assert A.shape == (4 + 2 * m, 2) and b.shape == (4 + 2 * m,)
    assert est.n_constraints == A.shape[0]
    phi, lo, hi = est.strips
    np.testing.assert_array_equal(A[4:4 + m], phi)
    np.testing.assert_array_equal(A[4 + m:], -phi)
    np.testing.assert_array_equal(b[4:4 + m], hi)
    np.testing.assert_array_equal(b[4 + m:], -lo)
    assert est.contains(theta)


def test_polytope_prior_and_reset_copy():
    A = np.array([[1.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    b = np.array([2.0, 0.0, 0.0])                       # a triangle
    est = PolytopeEstimator(Polytope(A, b))
    lo, hi = est.interval_hull()
    np.testing.assert_allclose(lo, [0, 0], atol=1e-9)
    np.testing.assert_allclose(hi, [2, 2], atol=1e-9)
    assert est.update(np.array([1.0, 0.0]), 0.5, 0.25) == Status.UPDATED
    cp = est.copy()
    est.update(np.array([0.0, 1.0]), 0.5, 0.25)
    assert cp.n_strips == 1 and est.n_strips == 2
    est.reset()
    fresh = PolytopeEstimator(Polytope(A, b))
    np.testing.assert_array_equal(est.A, fresh.A)
    np.testing.assert_array_equal(est.b, fresh.b)
    np.testing.assert_array_equal(est.center, fresh.center)
    with pytest.raises(ValueError, match="bounded"):
        PolytopeEstimator(Polytope(np.array([[1.0, 0.0]]), np.array([1.0])))
    with pytest.raises(ValueError, match="empty"):
        PolytopeEstimator(Polytope(np.array([[1.0], [-1.0]]), np.array([-1.0, -1.0])))


# -------------------------------------------------------- status logic
def test_no_information_closed_form_and_exact():
    est = PolytopeEstimator(box(2, 1.0))
    # strip |y - x1 - x2| <= 3 contains the box [-1, 1]^2 (extent of x1 + x2 is [-2, 2])
    assert est.update(np.array([1.0, 1.0]), 0.5, 2.5) == Status.NO_INFORMATION
    assert est.n_strips == 0
    assert est.update(np.array([1.0, 0.0]), 0.0, 0.5) == Status.UPDATED    # |x1| <= 0.5
    # |x1| <= 0.8 contains the set but not the box: cheap test says UPDATED (stored) ...
    assert est.update(np.array([1.0, 0.0]), 0.0, 0.8) == Status.UPDATED
    assert est.n_strips == 2
    # ... the exact test says NO_INFORMATION (and does not store it)
    ex = PolytopeEstimator(box(2, 1.0), exact_status=True)
    ex.update(np.array([1.0, 0.0]), 0.0, 0.5)
    assert ex.update(np.array([1.0, 0.0]), 0.0, 0.8) == Status.NO_INFORMATION
    assert ex.n_strips == 1
    # after interval_hull the tighter outer box makes the cheap test see it too
    est.interval_hull()
    assert est.update(np.array([1.0, 0.0]), 0.0, 0.9) == Status.NO_INFORMATION


def test_witness_avoids_lp():
    est = PolytopeEstimator(box(2))
    n0 = est.n_solves
    assert est.update(np.array([1.0, 0.0]), 0.0, 1.0) == Status.UPDATED   # contains the prior centre 0
    assert est.n_solves == n0                                              # no LP
    assert est.update(np.array([1.0, 0.0]), 0.9, 0.2) == Status.UPDATED   # misses the witness
    assert est.n_solves == n0 + 1                                          # one feasibility LP
    assert est.last_solve["kind"] == "feasibility"
    assert est.contains(est.witness, tol=0.0)


def test_zero_regressor_rows():
    est = PolytopeEstimator(box(2), on_inconsistent="status")
    assert est.update(np.zeros(2), 0.5, 1.0) == Status.NO_INFORMATION
    assert est.update(np.zeros(2), 2.0, 1.0) == Status.INCONSISTENT
    assert est.n_strips == 0


def test_degenerate_set_radius_zero():
    est = PolytopeEstimator(box(2, 2.0))
    assert est.update(np.array([1.0, 0.0]), 0.25, 0.25) == Status.UPDATED   # 0 <= x1 <= 0.5
    assert est.update(np.array([1.0, 0.0]), 0.75, 0.25) == Status.UPDATED   # 0.5 <= x1 <= 1
    c, r = est.chebyshev_center()
    assert r == pytest.approx(0.0, abs=1e-9)
    assert est.last_solve["status"] == "degenerate"
    assert est.interval_hull()[0][0] == pytest.approx(0.5, abs=1e-9)
    assert c[0] == pytest.approx(0.5, abs=1e-9) and abs(c[1]) <= 2.0
    assert est.contains(c)
    assert not est.is_empty()


def test_nearly_touching_is_consistent_clearly_disjoint_is_not():
    est = PolytopeEstimator(box(1, 2.0), on_inconsistent="status")
    est.update(np.array([1.0]), 0.25, 0.25)                                # [0, 0.5]
    assert est.update(np.array([1.0]), 0.75 + 1e-12, 0.25) == Status.UPDATED  # gap 1e-12: within tol
    assert est.update(np.array([1.0]), 0.8, 0.25) == Status.INCONSISTENT       # gap 0.05


# ------------------------------------------------------- inconsistency
def _setup_inconsistent(policy):
    est = PolytopeEstimator(box(2), on_inconsistent=policy)
    est.update(np.array([1.0, 0.0]), 0.0, 1.0)      # |x1| <= 1
    est.update(np.array([0.0, 1.0]), 0.0, 1.0)      # |x2| <= 1
    est.chebyshev_center()
    Phi = np.array([[1.0, 1.0], [1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    y = np.array([0.5, 0.0, 5.0, 0.2])              # row 2: x1 in [4, 6] misses |x1| <= 1
    g = np.array([1.0, 1.0, 1.0, 0.5])
    return est, Phi, y, g


@pytest.mark.parametrize("batch", [False, True])
def test_inconsistent_raise_rolls_back(batch):
    est, Phi, y, g = _setup_inconsistent("raise")
    before = state_arrays(est)
    A0, b0 = est.A, est.b
    with pytest.raises(InconsistentDataError) as info:
        (est.update_batch if batch else est.update)(Phi, y, g)
    assert info.value.row == 2
    assert info.value.bound == 1.0
    assert np.isfinite(info.value.residual) and abs(info.value.residual) > 1.0
    assert_same_state(before, state_arrays(est))
    np.testing.assert_array_equal(est.A, A0)
    np.testing.assert_array_equal(est.b, b0)
    # single strip too
    with pytest.raises(InconsistentDataError) as info:
        est.update(np.array([1.0, 0.0]), 5.0, 1.0)
    assert info.value.row == 0
    assert_same_state(before, state_arrays(est))


@pytest.mark.parametrize("batch", [False, True])
def test_inconsistent_status_skips_only_offending_row(batch):
    est, Phi, y, g = _setup_inconsistent("status")
    m0 = est.n_strips
    s = (est.update_batch if batch else est.update)(Phi, y, g)
    np.testing.assert_array_equal(s, [Status.UPDATED, Status.UPDATED, Status.INCONSISTENT, Status.UPDATED])
    assert est.n_strips == m0 + 3
    phi, lo, hi = est.strips
    assert not np.any((phi == [1.0, 0.0]).all(axis=1) & (lo == 4.0))
    assert est.contains(np.array([0.0, 0.2]))


@pytest.mark.parametrize("batch", [False, True])
def test_inconsistent_reset(batch):
    est, Phi, y, g = _setup_inconsistent("reset")
    s = (est.update_batch if batch else est.update)(Phi, y, g)
    np.testing.assert_array_equal(s, [Status.UPDATED, Status.UPDATED, Status.RESET, Status.UPDATED])
    assert est.n_strips == 2                          # the offending strip on the prior, then row 3
    assert est.contains(np.array([5.0, 0.2]))         # x1 in [4, 6] now; old |x1| <= 1 gone
    assert not est.contains(np.array([0.0, 0.2]))
    # a strip that misses even the prior: reset, not stored, INCONSISTENT
    assert est.update(np.array([1.0, 0.0]), 500.0, 1.0) == Status.INCONSISTENT
    assert est.n_strips == 0


def test_batch_statuses_match_sequential_with_many_inconsistencies():
    rng = np.random.default_rng(11)
    theta, Phi, y, g = make_problem(rng, 3, 200)
    bad = rng.choice(200, 15, replace=False)
    y[bad] += rng.choice([-1, 1], 15) * 50.0
    for policy in ("status", "reset"):
        seq = PolytopeEstimator(box(3), on_inconsistent=policy)
        s1 = np.array([seq.update(Phi[i], y[i], g[i]) for i in range(200)], dtype=np.int8)
        bat = PolytopeEstimator(box(3), on_inconsistent=policy)
        s2 = bat.update_batch(Phi, y, g)
        np.testing.assert_array_equal(s1, s2)
        assert (s1 == Status.INCONSISTENT).any() or (s1 == Status.RESET).any()
        np.testing.assert_array_equal(seq.A, bat.A)
        np.testing.assert_array_equal(seq.b, bat.b)


# ------------------------------------------------- Chebyshev centre
@pytest.mark.parametrize("n", [2, 3, 4])
def test_chebyshev_ball_is_inscribed_and_optimal(n):
    rng = np.random.default_rng(20 + n)
    theta, Phi, y, g = make_problem(rng, n, 50, scale_spread=2.0)
    est = PolytopeEstimator(box(n))
    est.update_batch(Phi, y, g)
    c, r = est.chebyshev_center()
    A, b = est.A, est.b
    slack = b - A @ c
    assert (slack >= r * np.linalg.norm(A, axis=1) - 1e-12).all()
    # optimality: no random perturbation of the centre gives a bigger ball
    for _ in range(200):
        x = c + rng.normal(size=n) * r
        assert inscribed_radius(A, b, x) <= est.last_solve["radius_lp"] + 1e-9
    assert r >= est.last_solve["radius_lp"] * (1 - 2 * config.LP_TIE_RTOL)
    s = est.last_solve
    assert s["kind"] == "chebyshev" and s["n_constraints"] == A.shape[0]
    assert s["iterations"] > 0 and s["wall_s"] > 0 and s["status"] == "optimal"


def test_chebyshev_radius_against_grid_2d():
    rng = np.random.default_rng(5)
    theta, Phi, y, g = make_problem(rng, 2, 12)
    est = PolytopeEstimator(box(2, 3.0))
    est.update_batch(Phi, y, g)
    c, r = est.chebyshev_center()
    A, b = est.A, est.b
    lo, hi = est.interval_hull()
    h = 2e-3 * (hi - lo).max()
    X, Y = np.meshgrid(np.arange(lo[0], hi[0] + h, h), np.arange(lo[1], hi[1] + h, h))
    P = np.column_stack([X.ravel(), Y.ravel()])
    rad = ((b[None, :] - P @ A.T) / np.linalg.norm(A, axis=1)).min(axis=1)
    best = rad.max()
    assert r >= best - 1e-9                      # LP is at least as good as the grid
    assert r <= best + h                         # and the grid comes within one spacing


@pytest.mark.parametrize("n", [2, 4, 6])
def test_tie_break_single_strip_in_box(n):
    rng = np.random.default_rng(n)
    phi = rng.normal(size=n)
    y, g = 0.3, 0.01
    centres = []
    for _ in range(2):
        est = PolytopeEstimator(box(n))
        est.update(phi, y, g)
        c, r = est.chebyshev_center()
        centres.append(c)
        assert r == pytest.approx(g / np.linalg.norm(phi), rel=1e-5)
        assert np.abs(c).max() < 5.0                       # not a vertex like -100
        assert abs(phi @ c - y) <= 1e-5 * g + 1e-12       # on the strip's mid-plane
        # closest in L1 to the default reference (the prior's centre, 0):
        # the L1 distance from 0 to {phi'x = y} is |y| / ||phi||_inf
        assert np.abs(c).sum() == pytest.approx(abs(y) / np.abs(phi).max(), rel=1e-4)
    np.testing.assert_array_equal(centres[0], centres[1])   # deterministic
    # an explicit reference
    ref = rng.uniform(-50, 50, n)
    c, r = est.chebyshev_center(reference=ref)
    dist = abs(y - phi @ ref) / np.abs(phi).max()
    assert np.abs(c - ref).sum() == pytest.approx(dist, rel=1e-4)
    # default reference is now the previous centre: asking again does not move it
    c2, _ = est.chebyshev_center()
    np.testing.assert_allclose(c2, c, atol=1e-7)
    np.testing.assert_allclose(est.center, c2)


def test_center_property_lazy():
    est = PolytopeEstimator(box(2))
    est.update(np.array([1.0, 2.0]), 1.0, 0.5)
    n0 = est.n_solves
    c = est.center
    assert est.n_solves == n0 + 2
    np.testing.assert_array_equal(est.center, c)
    assert est.n_solves == n0 + 2                # cached
    est.update(np.array([1.0, -2.0]), 0.0, 0.5)
    est.center
    assert est.n_solves > n0 + 2                 # recomputed after a change


# ------------------------------------------------------ interval hull
def test_interval_hull_against_vertices_and_sampling_2d():
    rng = np.random.default_rng(9)
    for trial in range(4):
        theta, Phi, y, g = make_problem(rng, 2, 8, bound=3.0)
        est = PolytopeEstimator(box(2, 10.0))
        est.update_batch(Phi, y, g)
        lo, hi = est.interval_hull()
        V = vertices_2d(est.A, est.b)
        np.testing.assert_allclose(lo, V.min(axis=0), atol=1e-8)
        np.testing.assert_allclose(hi, V.max(axis=0), atol=1e-8)
        assert (lo <= V.min(axis=0)).all() and (hi >= V.max(axis=0)).all()   # certified outer
        S = rng.uniform(V.min(axis=0) - 1, V.max(axis=0) + 1, size=(20000, 2))
        inside = (S @ est.A.T <= est.b).all(axis=1)
        assert inside.any()
        assert (S[inside] >= lo).all() and (S[inside] <= hi).all()
        np.testing.assert_allclose(est.minimax_center(), 0.5 * (lo + hi))
        assert est.last_solve["kind"] == "interval_hull" and est.last_solve["n_lps"] == 4


def test_interval_hull_matches_sets_polytope():
    rng = np.random.default_rng(4)
    theta, Phi, y, g = make_problem(rng, 4, 60, scale_spread=1.0)
    est = PolytopeEstimator(box(4))
    est.update_batch(Phi, y, g)
    lo, hi = est.interval_hull()
    lo2, hi2 = Polytope(est.A, est.b).interval_hull()
    np.testing.assert_allclose(lo, lo2, atol=1e-7)
    np.testing.assert_allclose(hi, hi2, atol=1e-7)
    assert (lo <= theta).all() and (theta <= hi).all()


# ------------------------------------------------------------ pruning
def _pruning_problem(seed=2, n=2, m=150):
    rng = np.random.default_rng(seed)
    theta, Phi, y, g = make_problem(rng, n, m, bound=0.5)
    est = PolytopeEstimator(box(n))
    est.update_batch(Phi, y, g)
    return theta, est


def test_prune_with_ellipsoid_keeps_set():
    theta, est = _pruning_problem()
    lo, hi = est.interval_hull()
    _, r = est.chebyshev_center()
    ref = est.copy()
    ref._outer_lower, ref._outer_upper = ref._prior_lower.copy(), ref._prior_upper.copy()
    ell = Ellipsoid.from_box(lo - 1e-6, hi + 1e-6)          # contains the set
    before = ref.n_constraints
    removed = ref.prune(ellipsoid=ell)
    assert removed > 0 and ref.n_constraints == before - removed
    assert removed >= 4                                     # the prior box rows at least
    lo2, hi2 = ref.interval_hull()
    np.testing.assert_allclose(lo2, lo, atol=1e-9)
    np.testing.assert_allclose(hi2, hi, atol=1e-9)
    _, r2 = ref.chebyshev_center()
    assert r2 == pytest.approx(r, rel=1e-5)
    assert ref.contains(theta)
    # the same points are in and out (away from the boundary)
    rng = np.random.default_rng(0)
    S = rng.uniform(lo - 0.1, hi + 0.1, size=(5000, 2))
    a1 = (S @ est.A.T <= est.b - 1e-9).all(axis=1)
    a2 = (S @ ref.A.T <= ref.b - 1e-9).all(axis=1)
    b1 = (S @ est.A.T <= est.b + 1e-9).all(axis=1)
    b2 = (S @ ref.A.T <= ref.b + 1e-9).all(axis=1)
    assert (a1 <= b2).all() and (a2 <= b1).all()


def test_prune_ellipsoid_formula_against_loop():
    """The vectorised pre-filter removes exactly the rows a plain loop says are redundant."""
    theta, est = _pruning_problem(seed=8, n=3, m=60)
    c = est.center
    P = np.diag([0.3, 0.4, 0.5]) ** 2
    # make sure the ellipsoid contains the set by shrinking the set to it first
    est.update(np.eye(3), c, 0.29)
    est._outer_lower, est._outer_upper = est._prior_lower.copy(), est._prior_upper.copy()
    A, b = est.A, est.b
    expected = sum(a @ c + np.sqrt(a @ P @ a) <= b_ - 1e-12 * (abs(b_) + abs(a @ c) + np.sqrt(a @ P @ a))
                   for a, b_ in zip(A, b))
    removed = est.prune(ellipsoid=Ellipsoid(c, P))
    assert removed == expected > 0


def test_prune_exact_and_duplicates():
    theta, est = _pruning_problem(seed=3, n=2, m=60)
    phi = np.array([0.3, -0.7])
    est.update(phi, phi @ theta, 0.002)
    est.update(phi, phi @ theta, 0.002)                     # duplicate strip (cuts the set)
    lo, hi = est.interval_hull()
    _, r = est.chebyshev_center()
    n_before = est.n_constraints
    removed = est.prune(exact=True)
    assert removed > 0 and est.n_constraints == n_before - removed
    p, l, h = est.strips
    dup = (p == phi).all(axis=1)
    assert dup.sum() == 1                                   # one copy of the duplicate kept
    # in 2-D every remaining half-space is an edge: it supports a vertex
    V = vertices_2d(est.A, est.b)
    assert len(V) >= est.n_constraints
    lo2, hi2 = est.interval_hull()
    np.testing.assert_allclose(lo2, lo, atol=1e-9)
    np.testing.assert_allclose(hi2, hi, atol=1e-9)
    _, r2 = est.chebyshev_center()
    assert r2 == pytest.approx(r, rel=1e-5)
    assert est.contains(theta)
    assert est.prune(exact=True) == 0                        # nothing left to remove


def test_prune_rejects_ellipsoid_not_containing_set():
    theta, est = _pruning_problem()
    before = state_arrays(est)
    with pytest.raises(ValueError, match="contain"):
        est.prune(ellipsoid=Ellipsoid(est.witness + 10.0, np.eye(2) * 0.01))
    assert_same_state(before, state_arrays(est))


# ----------------------------------------------------------- bad input
BAD_SINGLE = [
    (dict(phi=[np.nan, 1.0], y=0.0, bound=1.0), "phi"),
    (dict(phi=[np.inf, 1.0], y=0.0, bound=1.0), "phi"),
    (dict(phi=[1.0, 1.0, 1.0], y=0.0, bound=1.0), "phi"),
    (dict(phi=[[[1.0, 1.0]]], y=0.0, bound=1.0), "phi"),
    (dict(phi=1.0, y=0.0, bound=1.0), "phi"),
    (dict(phi=["a", 1.0], y=0.0, bound=1.0), "phi"),
    (dict(phi=[1.0, 1.0], y=np.nan, bound=1.0), "y"),
    (dict(phi=[1.0, 1.0], y=[0.0], bound=1.0), "y"),
    (dict(phi=[1.0, 1.0], y="x", bound=1.0), "y"),
    (dict(phi=[1.0, 1.0], y=0.0, bound=0.0), "bound"),
    (dict(phi=[1.0, 1.0], y=0.0, bound=-1.0), "bound"),
    (dict(phi=[1.0, 1.0], y=0.0, bound=np.inf), "bound"),
    (dict(phi=[1.0, 1.0], y=0.0, bound=[1.0]), "bound"),
    (dict(phi=[[1.0, 1.0]], y=0.0, bound=1.0), "y"),
    (dict(phi=[[1.0, 1.0], [1.0, 0.0]], y=[0.0], bound=1.0), "y"),
    (dict(phi=[[1.0, 1.0], [1.0, 0.0]], y=[0.0, 0.0], bound=[1.0, 1.0, 1.0]), "bound"),
    (dict(phi=[[1.0, 1.0], [1.0, np.nan]], y=[0.0, 0.0], bound=1.0), "phi row 1"),
    (dict(phi=[[1.0, 1.0], [1.0, 0.0]], y=[0.0, np.inf], bound=1.0), "y row 1"),
    (dict(phi=[[1.0, 1.0], [1.0, 0.0]], y=[0.0, 0.0], bound=[1.0, 0.0]), "bound row 1"),
    (dict(phi=[[1.0, 1.0], [1.0, 0.0]], y=[0.0, 0.0], bound=-2.0), "bound"),
]


@pytest.mark.parametrize("kwargs,name", BAD_SINGLE)
def test_bad_input_update(kwargs, name):
    rng = np.random.default_rng(0)
    theta, Phi, y, g = make_problem(rng, 2, 30)
    est = PolytopeEstimator(box(2))
    est.update_batch(Phi, y, g)
    est.chebyshev_center()
    before = state_arrays(est)
    with pytest.raises(ValueError, match=name):
        est.update(**kwargs)
    assert_same_state(before, state_arrays(est))


@pytest.mark.parametrize("row", [0, 3, 7])
@pytest.mark.parametrize("what", ["Phi", "y", "bounds"])
def test_bad_input_batch_names_row(row, what):
    rng = np.random.default_rng(1)
    theta, Phi, y, g = make_problem(rng, 3, 10)
    est = PolytopeEstimator(box(3))
    est.update_batch(Phi[:5], y[:5], g[:5])
    before = state_arrays(est)
    Phi, y, g = Phi.copy(), y.copy(), g.copy()
    if what == "Phi":
        Phi[row, 1] = np.nan
    elif what == "y":
        y[row] = -np.inf
    else:
        g[row] = 0.0
    with pytest.raises(ValueError, match=f"{what} row {row}"):
        est.update_batch(Phi, y, g)
    assert_same_state(before, state_arrays(est))
    with pytest.raises(ValueError, match="Phi"):
        est.update_batch(Phi[0], y[0], g[0])               # 1-D is not a batch
    with pytest.raises(ValueError, match="Phi"):
        est.update_batch(Phi[:, :2], y, g)
    assert_same_state(before, state_arrays(est))


def test_bad_arguments_elsewhere():
    est = PolytopeEstimator(box(2))
    with pytest.raises(ValueError, match="on_inconsistent"):
        PolytopeEstimator(box(2), on_inconsistent="ignore")
    with pytest.raises(ValueError, match="prior"):
        PolytopeEstimator(object())
    with pytest.raises(ValueError, match="theta"):
        est.contains([0.0, np.nan])
    with pytest.raises(ValueError, match="theta"):
        est.contains([0.0])
    with pytest.raises(ValueError, match="reference"):
        est.chebyshev_center(reference=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="ellipsoid"):
        est.prune(ellipsoid=np.eye(2))


def test_empty_call_and_repr():
    est = PolytopeEstimator(box(3))
    s = est.update_batch(np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    assert s.shape == (0,) and s.dtype == np.int8
    assert "n_strips=0" in repr(est)
    assert est.n_params == 3 and not est.is_empty()


def test_inflation_margin():
    exact = PolytopeEstimator(box(2), inflation=0.0)
    exact.update(np.array([1.0, 2.0]), 3.0, 0.5)
    np.testing.assert_array_equal(exact.b[4:], [3.5, -2.5])
    est = PolytopeEstimator(box(2))
    est.update(np.array([1.0, 2.0]), 3.0, 0.5)
    widen = config.SAFETY_INFLATION * 3.5
    np.testing.assert_allclose(est.b[4:], [3.5 + widen, -2.5 + widen], rtol=0, atol=1e-15)
    assert est.b[4] > 3.5
    with pytest.raises(ValueError, match="inflation"):
        PolytopeEstimator(box(2), inflation=-1.0)


def test_zero_row_inside_a_batch():
    Phi = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    y = np.array([0.0, 3.0, 0.0, 0.1])
    g = np.array([1.0, 1.0, 1.0, 1.0])
    est = PolytopeEstimator(box(2), on_inconsistent="status")
    np.testing.assert_array_equal(est.update_batch(Phi, y, g),
                                  [Status.UPDATED, Status.INCONSISTENT, Status.UPDATED, Status.NO_INFORMATION])
    assert est.n_strips == 2
    strict = PolytopeEstimator(box(2))
    with pytest.raises(InconsistentDataError) as info:
        strict.update_batch(Phi, y, g)
    assert info.value.row == 1 and strict.n_strips == 0


# ------------------------------------------- thin, badly scaled sets
def exact_thin_problem(seed, n=8, m=500, decades=8.0):
    """Strips with noise exactly at +-bound whose float data hold the truth *exactly*.

    Column scales are powers of two spread over ``decades``; entries and truth are
    short dyadic numbers, so ``Phi @ theta`` and ``y -+ bound`` are computed without
    rounding and the truth lies exactly on the boundary of every strip. The exact
    set is then about 1e-10 wide.
    """
    rng = np.random.default_rng(seed)
    half = decades * np.log2(10.0) / 2
    scale = 2.0 ** np.round(np.linspace(-half, half, n))
    Phi = rng.integers(-512, 513, size=(m, n)) * scale
    theta = rng.integers(-512, 513, size=n) / 1024.0
    v = np.where(rng.random(m) < 0.5, -1.0, 1.0)
    y = Phi @ theta + v
    return theta, Phi, y, np.ones(m)


def exactly_inside(A, b, x):
    """``A x <= b`` in rational arithmetic (the float data taken as exact)."""
    from fractions import Fraction

    xf = [Fraction(float(v)) for v in x]
    for row, bi in zip(A.tolist(), b.tolist()):
        if sum(Fraction(a) * v for a, v in zip(row, xf) if a) > Fraction(bi):
            return False
    return True


@pytest.mark.parametrize("inflation", [0.0, config.SAFETY_INFLATION])
@pytest.mark.parametrize("seed,decades", [(0, 8.0), (1, 10.0)])
def test_thin_badly_scaled_set_hull_and_center(seed, decades, inflation):
    # HiGHS called this non-empty set infeasible: interval_hull raised RuntimeError
    theta, Phi, y, g = exact_thin_problem(seed, decades=decades)
    n = Phi.shape[1]
    est = PolytopeEstimator(box(n), inflation=inflation)
    st_ = est.update(Phi, y, g)
    assert not np.isin(st_, [Status.INCONSISTENT, Status.RESET]).any()
    assert exactly_inside(est.A, est.b, theta)
    assert not est.is_empty()
    lo, hi = est.interval_hull()
    assert (lo <= theta).all() and (theta <= hi).all()
    assert est.last_solve["status"] in ("optimal", "degenerate")
    c, r = est.chebyshev_center()
    assert r >= 0 and est.contains(c, tol=1e-6)
    assert est.last_solve["radius_lp"] >= -est._empty_tol(c)
    assert (lo - 1e-9 <= c).all() and (c <= hi + 1e-9).all()


def test_tiny_regressor_is_normalised_before_the_lp():
    # phi = [1e-20, 0]: y/|phi| = 5e20 reached HiGHS, which read it as infinite (model error)
    for policy in ("status", "reset"):
        est = PolytopeEstimator(Box([-1.0, -1.0], [1.0, 1.0]), on_inconsistent=policy)
        before = state_arrays(est)
        assert est.update([1e-20, 0.0], 5.0, 0.1) == Status.INCONSISTENT
        assert_same_state(before, state_arrays(est))
    est = PolytopeEstimator(Box([-1.0, -1.0], [1.0, 1.0]), on_inconsistent="raise")
    before = state_arrays(est)
    with pytest.raises(InconsistentDataError):
        est.update([1e-20, 0.0], 5.0, 0.1)
    with pytest.raises(InconsistentDataError):
        est.update_batch([[1.0, 0.0], [1e-20, 0.0]], [0.0, 5.0], 0.1)
    assert_same_state(before, state_arrays(est))
    est.on_inconsistent = "status"
    # a tiny but legal row that is consistent: stored, the set and its LPs stay sound
    assert est.update([1e-20, 0.0], 0.5e-20, 0.1e-20) == Status.UPDATED       # 0.4 <= x1 <= 0.6
    assert est.update([1e-300, 1e-300], 0.0, 1e-301) == Status.UPDATED        # |x1 + x2| <= 0.1
    assert est.update([5e-324, 0.0], 0.0, 5e-324) in (Status.UPDATED, Status.NO_INFORMATION)
    lo, hi = est.interval_hull()
    np.testing.assert_allclose([lo[0], hi[0], lo[1], hi[1]], [0.4, 0.6, -0.7, -0.3], atol=1e-9)
    c, r = est.chebyshev_center()
    assert est.contains(c) and r == pytest.approx(0.1 / np.sqrt(2), rel=1e-6)
    assert est.prune(exact=True) >= 0 and est.contains(c)
    assert est.update([1e-20, 0.0], 0.0, 0.1e-20) == Status.INCONSISTENT      # |x1| <= 0.1 misses


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 6), decades=st.floats(4.0, 12.0),
       m=st.integers(20, 200))
def test_thin_sets_property(seed, n, decades, m):
    theta, Phi, y, g = exact_thin_problem(seed, n=n, m=m, decades=decades)
    est = PolytopeEstimator(box(n), inflation=0.0, on_inconsistent="status")
    st_ = est.update(Phi, y, g)
    assert not (st_ == Status.INCONSISTENT).any()
    lo, hi = est.interval_hull()
    assert (lo <= theta).all() and (theta <= hi).all()
    c, r = est.chebyshev_center()
    assert r >= 0


def test_symmetric_api_from_box_keyword_options_counts_predict_interval():
    from setmembership import EllipsoidEstimator
    from setmembership.sets import Polytope

    rng = np.random.default_rng(11)
    n = 3
    theta = rng.uniform(-1, 1, n)
    Phi = rng.normal(size=(30, n))
    y = Phi @ theta + rng.uniform(-0.1, 0.1, 30)
    est = PolytopeEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), on_inconsistent="status")
    with pytest.raises(TypeError):
        PolytopeEstimator(Box([-1, -1], [1, 1]), "status")  # options are keyword-only
    est.update_batch(Phi[:20], y[:20], bound=0.1)
    est.update_batch(Phi[20:25], y[20:25], bounds=0.1)  # the earlier keyword
    for k in range(25, 30):
        est.update(Phi[k], y[k], 0.1)
    assert sum(est.counts.values()) == 30
    copy = est.copy()
    est.update(Phi[0], y[0] + 100.0, 0.1)
    assert est.counts[Status.INCONSISTENT] == 1 and copy.counts[Status.INCONSISTENT] == 0
    # the prediction interval brackets the noise-free output, inside the ellipsoid's
    ell = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n))
    ell.update_batch(Phi, y, 0.1)
    phi = rng.normal(size=n)
    a, b = est.predict_interval(phi)
    ea, eb = ell.predict_interval(phi)
    assert ea - 1e-9 <= a <= phi @ theta + 1e-9 and phi @ theta - 1e-9 <= b <= eb + 1e-9
    lo, hi = est.predict_interval(Phi[:4])
    assert (lo <= Phi[:4] @ theta + 1e-9).all() and (Phi[:4] @ theta <= hi + 1e-9).all()
    assert isinstance(est.polytope(), Polytope) and est.polytope().contains(theta)
    with pytest.raises(ValueError, match="phi"):
        est.predict_interval(np.ones(n + 1))
    c = est.center
    c[0] = 1e9
    assert est.center[0] != 1e9  # a copy, not the live array


def test_predict_moves_every_row_by_its_support_clipped_to_the_grown_box_and_keeps_the_witness():
    rng = np.random.default_rng(31)
    n = 3
    est = PolytopeEstimator.from_box(-np.ones(n), np.ones(n))
    Phi = rng.normal(size=(40, n))
    est.update_batch(Phi, Phi @ np.array([0.2, -0.1, 0.4]) + rng.uniform(-0.1, 0.1, 40), 0.1)
    lower, upper = est.interval_hull()       # a tight outer box
    c = est.center                           # caches the Chebyshev centre
    A, b, w = est.A, est.b, est.witness
    delta = np.array([0.01, 0.02, 0.0])
    assert est.predict(delta) == Status.UPDATED
    A2, b2 = est.A, est.b
    np.testing.assert_array_equal(A, A2)
    h = np.abs(A) @ delta
    assert (b2 <= b + h + 1e-12 * (1 + np.abs(b))).all()
    # every row is moved by its support or clipped to the grown outer box, whichever is tighter
    # (the prior's rows come in to the box: the set lies in it)
    box_max = np.maximum(A * (lower - delta), A * (upper + delta)).sum(axis=1)
    assert (b2 >= np.minimum(b + h, box_max) - 1e-12 * (1 + np.abs(b))).all()
    np.testing.assert_array_equal(est.witness, w)   # still in the (larger) set
    assert est.contains(c)
    lo2, up2 = est.interval_hull()
    assert (lo2 <= lower - delta + 1e-9).all() and (up2 >= upper + delta - 1e-9).all()
    assert (lo2 >= lower - delta - 1e-9).all() and (up2 <= upper + delta + 1e-9).all()


def test_direction_chain_is_a_permutation_of_nearby_directions():
    from setmembership.estimators.polytope import _direction_chain

    rng = np.random.default_rng(3)
    for k in (0, 1, 2, 5, 300, 600):
        R = rng.normal(size=(k, 4))
        if k > 3:
            R[3] = 0.0
        o = _direction_chain(R, block=256)
        np.testing.assert_array_equal(np.sort(o), np.arange(k))
    # two groups of nearly equal directions: the chain visits each group in one run
    base = rng.normal(size=(2, 6))
    R = np.vstack([base[i % 2] + 1e-3 * rng.normal(size=6) for i in range(20)])
    o = _direction_chain(R)
    assert np.count_nonzero(np.diff(o % 2)) == 1


def test_predict_interval_returns_rows_in_the_order_given():
    rng = np.random.default_rng(4)
    n = 5
    theta = rng.normal(size=n)
    Phi = rng.normal(size=(80, n))
    est = PolytopeEstimator(Box(-10 * np.ones(n), 10 * np.ones(n)), on_inconsistent="status")
    est.update_batch(Phi, Phi @ theta + rng.uniform(-0.5, 0.5, 80), 0.5)
    P = rng.normal(size=(9, n))
    lo, hi = est.predict_interval(P)
    for i in range(9):
        li, hi_i = est.predict_interval(P[i])
        assert abs(li - lo[i]) <= 1e-9 * (1 + abs(li)) and abs(hi_i - hi[i]) <= 1e-9 * (1 + abs(hi_i))


def _l1_projection_oracle(A, b, lower, upper, ref):
    """min ||x - ref||_1 over {A x <= b, lower <= x <= upper}: HiGHS on (x, t), the naive LP."""
    from scipy.optimize import linprog

    n = ref.shape[0]
    I = np.eye(n)
    A_ub = np.block([[A, np.zeros((A.shape[0], n))], [I, -I], [-I, -I]])
    b_ub = np.r_[b, ref, -ref]
    res = linprog(np.r_[np.zeros(n), np.ones(n)], A_ub=A_ub, b_ub=b_ub,
                  bounds=[(lo, hi) for lo, hi in zip(lower, upper)] + [(0, None)] * n, method="highs")
    assert res.status == 0
    return res.x[:n], float(res.fun)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nearest_point_is_the_l1_projection(seed):
    """nearest_point: the reference itself when the strips hold it (no LP), else a point of the set at the
    L1 distance of the naive projection LP (the optimum may not be unique, its value is)."""
    rng = np.random.default_rng(seed)
    n, m = 5, 12
    theta = rng.normal(size=n)
    est = PolytopeEstimator(Box(-5 * np.ones(n), 5 * np.ones(n)), on_inconsistent="status")
    Phi = rng.normal(size=(m, n))
    y = Phi @ theta + rng.uniform(-0.5, 0.5, m)
    est.update_batch(Phi, y, 0.5)
    inside = est.nearest_point(theta)
    assert np.array_equal(inside, theta) and est.last_solve["status"] == "inside"
    assert est.last_solve["n_lps"] == 0
    for _ in range(3):
        ref = theta + rng.normal(scale=2.0, size=n)
        x = est.nearest_point(ref)
        assert est.contains(x, tol=1e-7)
        A, b = est.A, est.b
        _, dist = _l1_projection_oracle(A, b, -5 * np.ones(n), 5 * np.ones(n), ref)
        assert np.abs(x - ref).sum() == pytest.approx(dist, rel=1e-6, abs=1e-9)
        c, _ = est.chebyshev_center(reference=ref)
        assert np.abs(x - ref).sum() <= np.abs(c - ref).sum() + 1e-9


def test_nearest_point_validates_and_reports_an_empty_set():
    est = PolytopeEstimator(Box(-np.ones(2), np.ones(2)), on_inconsistent="status")
    with pytest.raises(ValueError, match="reference"):
        est.nearest_point([0.0, np.nan])
    with pytest.raises(ValueError, match="reference"):
        est.nearest_point([0.0, 0.0, 0.0])
    assert np.array_equal(est.nearest_point([0.5, -0.5]), [0.5, -0.5])
    x = est.nearest_point([3.0, 0.25])  # outside the prior box: its nearest point
    assert x == pytest.approx([1.0, 0.25], abs=1e-9)
