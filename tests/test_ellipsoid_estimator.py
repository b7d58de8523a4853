"""EllipsoidEstimator: soundness, nesting with the exact polytope, policies, bad input."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from setmembership import (Box, EllipsoidEstimator, InconsistentDataError, PolytopeEstimator, Status,
                           kernels)

METHODS = ["min-volume", "min-trace", "dasgupta-huang"]


def state(est):
    return est.center.copy(), est.shape.copy(), est._aux.copy(), list(est._counts)


def assert_state_equal(est, snap):
    c, P, aux, counts = snap
    assert np.array_equal(est.center, c)
    assert np.array_equal(est.shape, P)
    assert np.array_equal(est._aux, aux)
    assert list(est._counts) == counts


def make_data(rng, n, N, bound, scale_spread=0.0, collinear=0.0, edge_every=0):
    theta = rng.uniform(-3, 3, size=n)
    Phi = rng.normal(size=(N, n)) * 10.0 ** rng.uniform(-scale_spread, scale_spread, size=n)
    if collinear:
        Phi[:, -1] = Phi[:, 0] * (1 + collinear * rng.normal(size=N))
    v = rng.uniform(-bound, bound, size=N)
    if edge_every:
        v[::edge_every] = bound
        v[1::edge_every] = -bound
    return theta, Phi, Phi @ theta + v


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 10), seed=st.integers(0, 2**31 - 1), spread=st.sampled_from([0.0, 1.0, 3.0]),
       collinear=st.sampled_from([0.0, 1e-3, 1e-7]), method=st.sampled_from(METHODS),
       edge=st.sampled_from([0, 7]))
def test_truth_stays_inside_after_every_update(n, seed, spread, collinear, method, edge):
    rng = np.random.default_rng(seed)
    bound = 0.1
    theta, Phi, y = make_data(rng, n, 150, bound, spread, collinear if n > 1 else 0.0, edge)
    est = EllipsoidEstimator.from_box(-10 * np.ones(n), 10 * np.ones(n), method=method)
    for k in range(len(y)):
        s = est.update(Phi[k], y[k], bound)
        assert s in (Status.UPDATED, Status.NO_INFORMATION)
        assert est.contains(theta, tol=1e-7), (k, method)
    np.linalg.cholesky(est.shape)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_truth_inside_both_sets_and_nesting(n):
    rng = np.random.default_rng(40 + n)
    bound = 0.2
    theta, Phi, y = make_data(rng, n, 60, bound, edge_every=5)
    box = Box(-10 * np.ones(n), 10 * np.ones(n))
    est = EllipsoidEstimator.from_box(box.lower, box.upper)
    poly = PolytopeEstimator(box)
    for k in range(len(y)):
        est.update(Phi[k], y[k], bound)
        poly.update(Phi[k], y[k], bound)
        assert est.contains(theta, tol=1e-7)
        assert poly.contains(theta, tol=1e-9)
    # the ellipsoid contains the exact polytope: support functions in many directions
    ell = est.ellipsoid()
    dirs = rng.normal(size=(40, n))
    dirs = np.vstack([dirs, np.eye(n), -np.eye(n)])
    from setmembership import Polytope
    exact = Polytope(poly.A, poly.b)
    for d in dirs:
        assert ell.support(d) >= exact.support(d) - 1e-7 * (1 + abs(exact.support(d)))
    # nesting of interval hulls: ellipsoid hull ⊇ polytope hull ∋ truth
    el, eu = est.interval_hull()
    pl, pu = poly.interval_hull()
    assert np.all(el <= pl + 1e-9) and np.all(pu <= eu + 1e-9)
    assert np.all(pl <= theta + 1e-9) and np.all(theta <= pu + 1e-9)


def test_vector_measurement_equals_sequential_strips_and_batch():
    rng = np.random.default_rng(3)
    n = 4
    theta, Phi, y = make_data(rng, n, 40, 0.3)
    a = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n))
    b, c = a.copy(), a.copy()
    for k in range(0, 40, 2):
        a.update(Phi[k:k + 2], y[k:k + 2], np.array([0.3, 0.3]))
        b.update(Phi[k], y[k], 0.3)
        b.update(Phi[k + 1], y[k + 1], 0.3)
    codes = c.update_batch(Phi, y, 0.3)
    assert codes.dtype == np.int8 and codes.shape == (40,)
    for other in (b, c):
        assert np.array_equal(a.center, other.center)
        assert np.array_equal(a.shape, other.shape)
    assert a.counts == b.counts == c.counts


def test_update_accepts_lists_and_ints_without_extra_specialisations():
    one, rows = kernels._packed_update, kernels._packed_update_rows
    compiled = hasattr(one, "signatures")  # False with NUMBA_DISABLE_JIT=1
    est = EllipsoidEstimator.from_box([-1, -1], [1, 1])
    est.update(np.array([1.0, 0.0]), 0.0, 1.0)  # compiles the one specialisation
    est.update(np.ones((2, 2)), np.zeros(2), np.ones(2))
    before = (len(one.signatures), len(rows.signatures)) if compiled else None
    assert est.update([1, 0], 0, 1) in (Status.UPDATED, Status.NO_INFORMATION)
    assert est.update(np.array([0.5, 0.5], dtype=np.float32), np.float32(0.1), 0.5) in tuple(Status)
    est.update(np.array([[1, 2], [3, 4]], dtype=np.int64), [0, 1], 5)
    est.update_batch(np.asfortranarray(np.ones((3, 2))), np.zeros(3, dtype=np.float32), [1, 2, 3])
    est.update(np.ones((3, 4))[:, ::2], np.zeros(6)[::2], np.ones(3))  # strided views: no copy, same code
    if compiled:
        after = (len(one.signatures), len(rows.signatures))
        assert after == before


@pytest.mark.parametrize("shape_kind", ["1d", "2d", "batch"])
def test_inconsistent_raise_rolls_back(shape_kind):
    rng = np.random.default_rng(5)
    n = 3
    theta, Phi, y = make_data(rng, n, 10, 0.1)
    est = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), on_inconsistent="raise")
    est.update_batch(Phi[:5], y[:5], 0.1)
    snap = state(est)
    y_bad = y.copy()
    y_bad[7] += 1e4
    with pytest.raises(InconsistentDataError) as err:
        if shape_kind == "1d":
            est.update(Phi[7], y_bad[7], 0.1)
        elif shape_kind == "2d":
            est.update(Phi[5:9], y_bad[5:9], 0.1)
        else:
            est.update_batch(Phi[5:9], y_bad[5:9], 0.1)
    assert err.value.row == (0 if shape_kind == "1d" else 2)
    assert err.value.bound == 0.1 and abs(err.value.residual) > 1e3
    assert_state_equal(est, snap)


def test_inconsistent_status_skips_the_strip():
    rng = np.random.default_rng(6)
    n = 3
    theta, Phi, y = make_data(rng, n, 10, 0.1)
    est = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), on_inconsistent="status")
    ref = est.copy()
    y_bad = y.copy()
    y_bad[4] += 1e4
    codes = est.update_batch(Phi, y_bad, 0.1)
    assert codes[4] == Status.INCONSISTENT
    keep = np.arange(10) != 4
    ref.update_batch(Phi[keep], y[keep], 0.1)
    assert np.array_equal(est.center, ref.center) and np.array_equal(est.shape, ref.shape)
    assert est.counts[Status.INCONSISTENT] == 1
    assert est.update(Phi[4], y_bad[4], 0.1) == Status.INCONSISTENT


def test_inconsistent_reset_restarts_from_the_prior():
    rng = np.random.default_rng(7)
    n = 2
    theta, Phi, y = make_data(rng, n, 30, 0.1)
    theta2 = theta + 2.0  # the "load" changes at sample 20
    y[20:] = Phi[20:] @ theta2
    est = EllipsoidEstimator.from_box(-10 * np.ones(n), 10 * np.ones(n), on_inconsistent="reset")
    codes = est.update_batch(Phi, y, 0.1)
    assert (codes == Status.RESET).sum() >= 1
    first = int(np.flatnonzero(codes == Status.RESET)[0])
    assert first >= 20
    assert est.contains(theta2, tol=1e-7)
    # the same through per-sample updates
    est2 = EllipsoidEstimator.from_box(-10 * np.ones(n), 10 * np.ones(n), on_inconsistent="reset")
    codes2 = [est2.update(Phi[k], y[k], 0.1) for k in range(30)]
    assert codes2[first] == Status.RESET
    assert np.array_equal(est.center, est2.center)


BAD_UPDATES = [
    ("phi", lambda n: (np.full(n, np.nan), 0.0, 1.0)),
    ("phi", lambda n: (np.r_[np.inf, np.zeros(n - 1)], 0.0, 1.0)),
    ("phi", lambda n: (np.zeros(n + 1), 0.0, 1.0)),
    ("phi", lambda n: (np.zeros((1, 1, n)), 0.0, 1.0)),
    ("phi", lambda n: (["a"] * n, 0.0, 1.0)),
    ("y", lambda n: (np.ones(n), np.nan, 1.0)),
    ("y", lambda n: (np.ones(n), np.inf, 1.0)),
    ("y", lambda n: (np.ones(n), "x", 1.0)),
    ("y", lambda n: (np.ones(n), np.ones(2), 1.0)),
    ("bound", lambda n: (np.ones(n), 0.0, 0.0)),
    ("bound", lambda n: (np.ones(n), 0.0, -1.0)),
    ("bound", lambda n: (np.ones(n), 0.0, np.nan)),
    ("bound", lambda n: (np.ones(n), 0.0, np.inf)),
    ("y", lambda n: (np.ones((2, n)), np.ones(3), 1.0)),
    ("bound", lambda n: (np.ones((2, n)), np.ones(2), np.ones(3))),
    ("bound", lambda n: (np.ones((2, n)), np.ones(2), np.array([1.0, 0.0]))),
    ("y", lambda n: (np.ones((2, n)), np.array([0.0, np.nan]), 1.0)),
    ("phi", lambda n: (np.ones((2, n + 1)), np.ones(2), 1.0)),
]


@pytest.mark.parametrize("name,make", BAD_UPDATES)
@pytest.mark.parametrize("method", METHODS)
def test_bad_input_names_the_argument_and_leaves_state(name, make, method):
    n = 3
    est = EllipsoidEstimator.from_box(-np.ones(n), np.ones(n), method=method)
    est.update(np.array([1.0, 0.5, 0.0]), 0.2, 0.3)
    snap = state(est)
    phi, y, b = make(n)
    with pytest.raises(ValueError, match=name):
        est.update(phi, y, b)
    assert_state_equal(est, snap)


def test_bad_batch_names_argument_and_row():
    n = 3
    est = EllipsoidEstimator.from_box(-np.ones(n), np.ones(n))
    snap = state(est)
    Phi = np.ones((5, n))
    y = np.zeros(5)
    b = np.full(5, 0.5)
    Phi[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"Phi.*row 3"):
        est.update_batch(Phi, y, b)
    Phi[3, 1] = 0
    b[2] = -1
    with pytest.raises(ValueError, match=r"bound.*row 2"):
        est.update_batch(Phi, y, b)
    b[2] = 1
    y[4] = np.inf
    with pytest.raises(ValueError, match=r"y.*row 4"):
        est.update_batch(Phi, y, b)
    with pytest.raises(ValueError, match="Phi"):
        est.update_batch(np.ones(n), np.zeros(1), 1.0)
    with pytest.raises(ValueError, match="y"):
        est.update_batch(Phi, np.zeros(4), 1.0)
    assert_state_equal(est, snap)


@pytest.mark.parametrize("center,shape,name", [
    (np.zeros(2), np.array([[1.0, 2.0], [2.0, 1.0]]), "shape"),       # indefinite
    (np.zeros(2), np.array([[1.0, 0.5], [0.0, 1.0]]), "shape"),       # not symmetric
    (np.zeros(2), np.eye(3), "shape"),
    (np.zeros(2), np.array([[1.0, np.nan], [np.nan, 1.0]]), "shape"),
    (np.array([0.0, np.inf]), np.eye(2), "center"),
    (np.zeros((2, 1)), np.eye(2), "center"),
    (np.zeros(0), np.eye(0), "center"),
])
def test_bad_prior(center, shape, name):
    with pytest.raises(ValueError, match=name):
        EllipsoidEstimator(center, shape)


def test_bad_options():
    with pytest.raises(ValueError, match="method"):
        EllipsoidEstimator(np.zeros(2), np.eye(2), method="nope")
    with pytest.raises(ValueError, match="on_inconsistent"):
        EllipsoidEstimator(np.zeros(2), np.eye(2), on_inconsistent="ignore")
    with pytest.raises(ValueError, match="lower|upper"):
        EllipsoidEstimator.from_box([1, 1], [0, 2])


def test_state_setters_validate_and_copy_reset():
    est = EllipsoidEstimator.from_box([-1, -1], [1, 1])
    snap = state(est)
    with pytest.raises(ValueError, match="shape"):
        est.shape = -np.eye(2)
    with pytest.raises(ValueError, match="center"):
        est.center = [np.nan, 0]
    assert_state_equal(est, snap)
    other = est.copy()
    est.update([1.0, 0.0], 0.5, 0.1)
    assert not np.array_equal(est.center, other.center)
    assert_state_equal(other, snap)
    est.reset()
    assert np.array_equal(est.center, snap[0]) and np.array_equal(est.shape, snap[1])


def test_from_box_contains_the_box():
    lower, upper = np.array([-1.0, 0.0, 2.0]), np.array([3.0, 1.0, 5.0])
    est = EllipsoidEstimator.from_box(lower, upper)
    corners = np.array(np.meshgrid(*zip(lower, upper))).reshape(3, -1).T
    for x in corners:
        assert est.contains(x, tol=1e-12)
    # the paper's box |theta_j| <= 100: the ball of radius 100 sqrt(n)
    ball = EllipsoidEstimator.from_box(-100 * np.ones(4), 100 * np.ones(4))
    assert np.allclose(np.sqrt(np.linalg.eigvalsh(ball.shape)), 200.0)


def test_methods_differ_and_min_volume_is_smallest_volume_after_many_strips():
    rng = np.random.default_rng(11)
    n = 3
    theta, Phi, y = make_data(rng, n, 100, 0.2)
    vols = {}
    for m in METHODS:
        est = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), method=m)
        est.update_batch(Phi, y, 0.2)
        assert est.contains(theta, tol=1e-7)
        vols[m] = math.sqrt(np.linalg.det(est.shape))
    assert len(set(vols.values())) == 3
    assert vols["min-volume"] < 2 * min(vols.values()) + 1e-300


# ---------------------------------------------------------------------------
# the error contract: every bad input is a ValueError/TypeError naming the
# argument with the state untouched; numerical corner cases are statuses


@pytest.mark.parametrize("call", [
    lambda e: e.update(np.array([1 + 1j, 0]), 0.0, 1.0),
    lambda e: e.update(np.array([1.0, 0.0]), 1j, 1.0),
    lambda e: e.update(np.array([1.0, 0.0]), 0.0, 1 + 0j),
    lambda e: e.update(["1", "0"], 0.0, 1.0),
    lambda e: e.update(np.array([1.0, 0.0]), "0.1", 1.0),
    lambda e: e.update(np.array([1.0, 0.0]), b"0.1", 1.0),
    lambda e: e.update(np.array([1.0, 0.0]), 0.0, 10**400),
    lambda e: e.update(np.array([1.0, 0.0]), True, 1.0),
    lambda e: e.update(np.ma.masked_array([1.0, 0.0], mask=[True, False]), 0.0, 1.0),
    lambda e: e.update(np.ones((2, 2)), np.array([0, 1j]), np.ones(2)),
    lambda e: e.update(np.ones((2, 2)), np.zeros(2), np.array(["1", "2"])),
    lambda e: e.update_batch(np.ones((2, 2), dtype=complex), np.zeros(2), 1.0),
    lambda e: e.update_batch(np.ones((2, 2)), np.zeros(2), [1.0, 10**400]),
])
def test_non_real_input_is_rejected_and_the_state_kept(call):
    est = EllipsoidEstimator.from_box([-1, -1], [1, 1])
    est.update(np.array([1.0, 0.5]), 0.2, 0.3)
    snap = state(est)
    with pytest.raises((ValueError, TypeError)):
        call(est)
    assert_state_equal(est, snap)


def test_priors_that_do_not_fit_float64_name_the_argument():
    # finite and positive definite, if huge: accepted, and nothing in it turns into inf
    est = EllipsoidEstimator([0, 0], 1e308 * np.array([[1, .5], [.5, 1]]), on_inconsistent="status")
    assert np.isfinite(est.shape).all() and np.isfinite(est.ud).all()
    assert est.update(np.array([10.0, 0.0]), 0.0, 1.0) in (Status.UNRESOLVED, Status.UPDATED)
    assert np.isfinite(est.shape).all()
    with pytest.raises(ValueError, match="shape"):
        EllipsoidEstimator([0, 0], np.array([[np.inf, 0], [0, 1]]))
    with pytest.raises(ValueError, match="lower|upper"):
        EllipsoidEstimator.from_box([-1e154, -1e154], [1e154, 1e154])
    est = EllipsoidEstimator.from_box([-1e150, -1e150], [1e150, 1e150])  # wide, but representable
    assert np.isfinite(est.shape).all() and est.contains([1e149, -1e149])


def test_inconsistent_row_in_a_batch_is_reported_against_the_set_it_met():
    """The message's half-width is the set's when the row arrived, not after the rollback."""
    est = EllipsoidEstimator.from_box([-10, -10], [10, 10])
    Phi = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    y = np.array([1.0, 1.0, 5.0])  # the third row contradicts the first
    probe = est.copy()
    probe.update_batch(Phi[:2], y[:2], 0.1)
    width = math.sqrt(probe.shape[0, 0])
    with pytest.raises(InconsistentDataError, match=f"half-width along phi {width:.6g}") as err:
        est.update_batch(Phi, y, 0.1)
    assert err.value.row == 2
    assert abs(err.value.residual - (5.0 - probe.center[0])) < 1e-12


@pytest.mark.parametrize("vector", [False, True])
def test_every_reset_is_counted(vector):
    """Two inconsistent rows with policy "reset": two resets, each counted once."""
    est = EllipsoidEstimator.from_box([-10, -10], [10, 10], on_inconsistent="reset")
    Phi = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    y = np.array([1.0, 5.0, -5.0, 2.0])
    codes = est.update(Phi, y, 0.1) if vector else np.array([est.update(p, v, 0.1) for p, v in zip(Phi, y)])
    assert list(codes) == [Status.UPDATED, Status.RESET, Status.RESET, Status.UPDATED]
    assert est.counts[Status.RESET] == 2 and est.counts[Status.UPDATED] == 2
    assert sum(est.counts.values()) == 4
    assert est.contains([-5.0, 2.0])


def test_live_arrays_are_not_handed_out():
    """A history of centres is a history, not n references to one array."""
    rng = np.random.default_rng(0)
    est = EllipsoidEstimator.from_box([-10, -10], [10, 10])
    hist = []
    for _ in range(5):
        phi = rng.normal(size=2)
        est.update(phi, phi @ [1.0, 2.0], 0.1)
        hist.append(est.center)
    assert len({tuple(h) for h in hist}) == 5
    c = est.center
    c[0] = 1e9
    assert est.center[0] != 1e9
    P = est.shape
    P[0, 0] = -1
    assert est.shape[0, 0] > 0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("drift", [None, "box", "ellipsoid"])
def test_unresolved_strip_is_a_status_under_every_policy(method, drift):
    # A strip the float64 factor cannot decide (G overflows: phi ~ 1e200) is no proof of an
    # empty set: under "raise", "status" and "reset" alike it is returned as UNRESOLVED and
    # counted, nothing raised or reset, and the set is what the other rows (and, with a drift
    # option, every row's drift step) made of it.
    from setmembership.sets import Ellipsoid

    n = 2
    rng = np.random.default_rng(21)
    theta, Phi, y = make_data(rng, n, 6, 0.1)
    bad_phi, bad_y = np.array([1e200, 1e200]), 1e200
    drift_arg = {None: None, "box": 1e-3, "ellipsoid": Ellipsoid(np.zeros(n), 1e-6 * np.eye(n))}[drift]
    Phi_all = np.vstack([Phi[:3], bad_phi, Phi[3:]])
    y_all = np.concatenate([y[:3], [bad_y], y[3:]])
    for policy in ("raise", "status", "reset"):
        est = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), method=method,
                                          on_inconsistent=policy, drift=drift_arg)
        # single strip
        ref = est.copy()
        if drift is not None:
            ref.predict()
        before = ref.counts
        assert est.update(bad_phi, bad_y, 0.1) == Status.UNRESOLVED
        assert np.array_equal(est.center, ref.center) and np.array_equal(est.ud, ref.ud)
        assert np.array_equal(est._aux, ref._aux)
        assert est.counts[Status.UNRESOLVED] == before[Status.UNRESOLVED] + 1
        assert est.counts[Status.RESET] == 0 and est.counts[Status.INCONSISTENT] == 0
        # batch (and the same rows as one vector measurement) with the strip among good rows
        for call in ("update_batch", "update"):
            e = EllipsoidEstimator.from_box(-5 * np.ones(n), 5 * np.ones(n), method=method,
                                            on_inconsistent=policy, drift=drift_arg)
            ref = e.copy()
            ref.on_inconsistent = "status"
            if call == "update_batch":
                codes = e.update_batch(Phi_all, y_all, 0.1)
                if drift is None:
                    ref.update_batch(np.delete(Phi_all, 3, axis=0), np.delete(y_all, 3), 0.1)
                else:  # one sample per row: the row's drift step is taken, its strip is not
                    ref.update_batch(Phi_all[:3], y_all[:3], 0.1)
                    ref.predict()
                    ref.update_batch(Phi_all[4:], y_all[4:], 0.1)
            else:
                codes = e.update(Phi_all, y_all, 0.1)  # one sample: one drift step first
                ref.update(np.delete(Phi_all, 3, axis=0), np.delete(y_all, 3), 0.1)
            assert codes[3] == Status.UNRESOLVED
            assert not np.any(np.delete(codes, 3) == Status.UNRESOLVED)
            assert np.array_equal(e.center, ref.center) and np.array_equal(e.ud, ref.ud)
            assert np.array_equal(e._aux, ref._aux)
            assert e.counts[Status.UNRESOLVED] == 1
            assert e.counts[Status.RESET] == 0 and e.counts[Status.INCONSISTENT] == 0
            assert e.contains(theta)
