"""Standing hostile test: the truth stays in every set estimator, checked in exact rational arithmetic.

Each trial draws a truth, a prior box around it (the truth often on a corner,
the box often thin against the truth's magnitude), and strips whose noise is
often exactly at the bound; magnitudes of theta, phi and y reach 1e150. A row
is used only when it is consistent with the truth *exactly*: y is the float
nearest to the rational phi' theta + v, and the row is kept when
|y - phi' theta| <= gamma holds in fractions. After the rows:

* the ellipsoid: (theta - c)' P^-1 (theta - c) <= 1 with the stored centre
  and U-D factor, in fractions (z = U^-1 (theta - c) by exact back substitution);
* the parallelotope: lo <= R theta <= hi for its stored strips, in fractions;
* the pooled parallelotope: the parallelotope as above and ``p <= S theta <= q`` for
  every kept strip, in fractions, then its interval hull and predict_interval;
* the all-strips polytope: its interval hull and predict_interval contain the truth;
* the validated estimator: both parts as above.

An INCONSISTENT status on such data is a loss too. The default run is a few
seconds; ``SETMEMBERSHIP_LONG_TESTS=1`` runs the long version (tests marked
``long``), which prints trials, updates and losses per estimator
(``pytest -s``).
"""

import math
from fractions import Fraction

import numpy as np
import pytest
from conftest import examples
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

from setmembership import (EllipsoidEstimator, ParallelotopeEstimator, PolytopeEstimator,
                           PooledParallelotopeEstimator, Status, ValidatedEstimator)
from setmembership.sets import Box, Ellipsoid

STATS = {}


def _stat(name, key, k=1):
    STATS.setdefault(name, {"trials": 0, "updates": 0, "losses": 0})[key] += k


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    if STATS:
        print("\nhostile exact-arithmetic test (trials / updates / losses):")
        for name, s in sorted(STATS.items()):
            print(f"  {name:32s} {s['trials']:7d} {s['updates']:9d} {s['losses']:6d}")


# ---------------------------------------------------------------- exact checks
def _q(x):
    return Fraction(float(x))


def ellipsoid_excess(center, ud, theta):
    """(theta - c)' P^-1 (theta - c) - 1 in fractions, P = U D U' from the factor ``ud``."""
    n = len(center)
    x = [_q(theta[i]) - _q(center[i]) for i in range(n)]
    z = [Fraction(0)] * n
    q = Fraction(0)
    for i in range(n - 1, -1, -1):
        t = x[i]
        for j in range(i + 1, n):
            t -= _q(ud[i, j]) * z[j]
        z[i] = t
        q += t * t / _q(ud[i, i])
    return q - 1


def dot_exact(phi, theta):
    return sum((_q(a) * _q(b) for a, b in zip(phi, theta)), Fraction(0))


def parallelotope_violation(est, theta):
    """Largest violation of lo <= R theta <= hi (fractions), <= 0 when the truth is inside."""
    R, lo, hi = est._views()[:3]
    worst = Fraction(-1)
    for k in range(R.shape[0]):
        t = dot_exact(R[k], theta)
        worst = max(worst, _q(lo[k]) - t, t - _q(hi[k]))
    return worst


def hull_misses(lower, upper, theta):
    return any(not (lower[j] <= theta[j] <= upper[j]) for j in range(len(theta)))


def interval_misses(lo, hi, phi, theta):
    t = dot_exact(phi, theta)
    return not (_q(lo) <= t <= _q(hi))


# ---------------------------------------------------------------- data
def make_case(rng, n, theta_exp, phi_exp, thin_exp, gamma_exp, m, corner, axis_rows):
    """A truth, a prior box containing it and ``m`` rows consistent with it in exact arithmetic."""
    theta = rng.choice([-1.0, 1.0], n) * 10.0 ** (theta_exp + rng.uniform(-1, 1, n))
    theta[rng.random(n) < 0.15] = 0.0
    scale = max(float(np.abs(theta).max()), 10.0 ** theta_exp)
    width = scale * 10.0 ** (-thin_exp)
    if corner:  # the truth on a corner of the box (on the prior ball of the ellipsoids)
        side = rng.random(n) < 0.5
        lower = np.where(side, theta, theta - width)
        upper = np.where(side, theta + width, theta)
    else:
        lower = theta - width * rng.uniform(0.0, 1.0, n)
        upper = theta + width * rng.uniform(0.0, 1.0, n)
    lower = np.minimum(lower, theta)
    upper = np.maximum(upper, theta)
    if not (lower < upper).all():
        return None
    rows, ys, bounds = [], [], []
    tries = 0
    while len(rows) < m and tries < 4 * m:
        tries += 1
        if axis_rows and rng.random() < 0.3:  # a strip along a facet of the box, through its vertices
            phi = np.zeros(n)
            phi[rng.integers(n)] = rng.choice([-1.0, 1.0]) * 10.0 ** phi_exp
        else:
            phi = rng.normal(size=n) * 10.0 ** (phi_exp + rng.uniform(-1, 1, n))
            if rng.random() < 0.2 and n > 1:  # nearly parallel to the previous row
                if rows:
                    phi = rows[-1] * (1.0 + 1e-9 * rng.normal(size=n))
        pt = dot_exact(phi, theta)
        extent = float(np.abs(phi) @ (upper - lower))
        if not (extent > 0 and math.isfinite(extent)):
            continue
        gamma = extent * 10.0 ** (-gamma_exp * rng.uniform(0.2, 1.0))
        if not (gamma > 0 and math.isfinite(gamma)):
            continue
        kind = rng.integers(4)
        v = {0: Fraction(gamma), 1: -Fraction(gamma), 2: Fraction(0)}.get(int(kind))
        if v is None:
            v = Fraction(float(rng.uniform(-gamma, gamma)))
        y = float(pt + v)
        if not math.isfinite(y):
            continue
        if abs(Fraction(y) - pt) > Fraction(gamma):  # not consistent after rounding: skip it
            continue
        rows.append(phi)
        ys.append(y)
        bounds.append(gamma)
    if not rows:
        return None
    return theta, lower, upper, np.array(rows), np.array(ys), np.array(bounds)


case_params = st.fixed_dictionaries({
    "seed": st.integers(0, 2 ** 32 - 1),
    "n": st.sampled_from([1, 1, 2, 3, 4, 6]),
    "theta_exp": st.sampled_from([-3, 0, 3, 8, 15, 40, 100, 150]),
    "phi_exp": st.sampled_from([-3, 0, 5, 20, 100]),
    "thin_exp": st.sampled_from([0, 2, 6, 9, 11, 13]),
    "gamma_exp": st.sampled_from([1, 3, 6]),
    "m": st.integers(1, 12),
    "corner": st.booleans(),
    "axis_rows": st.booleans(),
})


def _case(p):
    if p["theta_exp"] + p["phi_exp"] > 280:
        p = dict(p, phi_exp=0)
    return make_case(np.random.default_rng(p["seed"]), p["n"], p["theta_exp"], p["phi_exp"], p["thin_exp"],
                     p["gamma_exp"], p["m"], p["corner"], p["axis_rows"])


# ---------------------------------------------------------------- runs
def run_ellipsoid(case, method, drift=False):
    theta, lower, upper, Phi, y, b = case
    name = f"ellipsoid {method}"
    est = EllipsoidEstimator.from_box(lower, upper, method=method, on_inconsistent="status")
    _stat(name, "trials")
    losses = []
    if ellipsoid_excess(est.center, est.ud, theta) > 0:
        losses.append(("prior", float(ellipsoid_excess(est.center, est.ud, theta))))
    for i in range(Phi.shape[0]):
        st_ = est.update(Phi[i], y[i], b[i])
        if st_ == Status.UPDATED:
            _stat(name, "updates")
        exc = ellipsoid_excess(est.center, est.ud, theta)
        if st_ == Status.INCONSISTENT or exc > 0:
            losses.append((i, int(st_), float(exc)))
            break
    _stat(name, "losses", bool(losses))
    return losses


def run_parallelotope(case):
    theta, lower, upper, Phi, y, b = case
    est = ParallelotopeEstimator(lower, upper, on_inconsistent="status")
    _stat("parallelotope", "trials")
    losses = []
    for i in range(Phi.shape[0]):
        st_ = est.update(Phi[i], y[i], b[i])
        if st_ == Status.UPDATED:
            _stat("parallelotope", "updates")
        viol = parallelotope_violation(est, theta)
        if st_ == Status.INCONSISTENT or viol > 0:
            losses.append((i, int(st_), float(viol)))
            break
    _stat("parallelotope", "losses", bool(losses))
    return losses


def pool_violation(est, theta):
    """Largest violation of p <= S theta <= q over the kept strips (fractions), <= 0 when the truth is inside."""
    S, p, q = est.pool
    worst = Fraction(-1)
    for k in range(S.shape[0]):
        t = dot_exact(S[k], theta)
        worst = max(worst, _q(p[k]) - t, t - _q(q[k]))
    return worst


def run_pooled(case):
    theta, lower, upper, Phi, y, b = case
    name = "pooled parallelotope"
    est = PooledParallelotopeEstimator(lower, upper, keep=2, on_inconsistent="status")
    _stat(name, "trials")
    losses = []
    for i in range(Phi.shape[0]):
        st_ = est.update(Phi[i], y[i], b[i])
        if st_ == Status.UPDATED:
            _stat(name, "updates")
        viol = max(parallelotope_violation(est, theta), pool_violation(est, theta))
        if st_ == Status.INCONSISTENT or viol > 0:
            losses.append((i, int(st_), float(viol)))
            break
    if not losses and est.n_kept:
        lo, hi = est.interval_hull()
        if hull_misses(lo, hi, theta):
            losses.append(("hull", lo.tolist(), hi.tolist()))
        plo, phi_ = est.predict_interval(Phi[-1])
        if interval_misses(plo, phi_, Phi[-1], theta):
            losses.append(("predict_interval", float(plo), float(phi_)))
    _stat(name, "losses", bool(losses))
    return losses


def run_polytope(case, name="polytope (all strips)", cls=PolytopeEstimator):
    theta, lower, upper, Phi, y, b = case
    est = cls(Box(lower, upper), on_inconsistent="status")
    _stat(name, "trials")
    st_ = est.update_batch(Phi, y, b)
    _stat(name, "updates", int((np.asarray(st_) == Status.UPDATED).sum()))
    losses = []
    if (np.asarray(st_) == Status.INCONSISTENT).any():
        losses.append(("inconsistent", np.asarray(st_).tolist()))
    else:
        lo, hi = est.interval_hull()
        if hull_misses(lo, hi, theta):
            losses.append(("hull", lo.tolist(), hi.tolist()))
        plo, phi_ = est.predict_interval(Phi[-1])
        if interval_misses(plo, phi_, Phi[-1], theta):
            losses.append(("predict_interval", float(plo), float(phi_)))
        if cls is ValidatedEstimator:
            e = est.ellipsoid_estimator
            exc = ellipsoid_excess(e.center, e.ud, theta)
            if exc > 0:
                losses.append(("ellipsoid part", float(exc)))
    _stat(name, "losses", bool(losses))
    return losses


# no shrinking: a failure is reported at once with the case that showed it (each case is
# a seed and a handful of settings; shrinking the LP-based checks takes minutes)
SETTINGS = dict(deadline=None, derandomize=True, database=None,
                phases=[Phase.explicit, Phase.reuse, Phase.generate],
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@pytest.mark.parametrize("method", ["min-volume", "min-trace", "dasgupta-huang"])
@settings(max_examples=examples(40, 600), **SETTINGS)
@given(p=case_params)
def test_ellipsoid_keeps_truth_exactly(method, p):
    case = _case(p)
    if case is not None:
        assert run_ellipsoid(case, method) == []


@settings(max_examples=examples(40, 600), **SETTINGS)
@given(p=case_params)
def test_parallelotope_keeps_truth_exactly(p):
    case = _case(p)
    if case is not None:
        assert run_parallelotope(case) == []


@settings(max_examples=examples(40, 600), **SETTINGS)
@given(p=case_params)
def test_pooled_parallelotope_keeps_truth_exactly(p):
    case = _case(p)
    if case is not None:
        assert run_pooled(case) == []


# Holes of the all-strips polytope found by this test with the HiGHS-only LP path, closed since
# its LPs are the certified incremental ones (outer support bounds from the dual): with n = 3, |phi| ~ 1e20
# and a set 1e-11 thin, predict_interval excludes the truth by 2e-6 of its width (seed 90,
# theta_exp -3, phi_exp 20, thin_exp 11, m 10, corner); with n = 1, theta ~ 1e40 and
# phi ~ 1e-3, the Chebyshev LP reports "unbounded" for the bounded set (seed 0) and
# update_batch raises RuntimeError.
@settings(max_examples=examples(8, 200), **SETTINGS)
@given(p=case_params)
def test_polytope_keeps_truth(p):
    case = _case(p)
    if case is not None:
        assert run_polytope(case) == []


@settings(max_examples=examples(6, 150), **SETTINGS)
@given(p=case_params)
# found by the long run: HiGHS took the right-hand sides near 1e150 for infinite ("model error")
@example(p={"n": 6, "m": 1, "phi_exp": 5, "thin_exp": 9, "theta_exp": 150, "gamma_exp": 3, "seed": 233288,
            "corner": False, "axis_rows": True})
def test_validated_keeps_truth(p):
    case = _case(p)
    if case is not None:
        assert run_polytope(case, "validated", ValidatedEstimator) == []


# ---------------------------------------------------------------- the reported cases
def test_from_box_contains_its_corners_exactly():
    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(1, 5))
        lo = rng.normal(size=n) * 10.0 ** rng.uniform(-5, 150, n)
        up = lo + np.abs(rng.normal(size=n)) * 10.0 ** rng.uniform(-12, 0) * np.maximum(1.0, np.abs(lo))
        if not (lo < up).all():
            continue
        corners = np.array(np.meshgrid(*zip(lo, up), indexing="ij")).reshape(n, -1).T
        e = EllipsoidEstimator.from_box(lo, up)
        for kind in ("ball", "min-volume"):
            E = Ellipsoid.from_box(lo, up, kind)
            for x in corners:
                assert ellipsoid_excess(e.center, e.ud, x) <= 0
                assert ellipsoid_excess(E.center, np.diag(np.diag(E.shape)), x) <= 0


@pytest.mark.parametrize("method", ["min-volume", "min-trace", "dasgupta-huang"])
def test_interval_step_at_large_magnitude(method):
    est = EllipsoidEstimator.from_box([-4329233743334194.5], [-4319429623770376.5], method=method)
    assert est.update(np.array([-445039.1153280836]), 1.9223151384878656e21, 16460227504.02684) == Status.UPDATED
    assert ellipsoid_excess(est.center, est.ud, [-4319429623770376.5]) <= 0


@pytest.mark.parametrize("method", ["min-volume", "min-trace", "dasgupta-huang"])
def test_interval_step_does_not_overflow(method):
    est = EllipsoidEstimator.from_box([-1e150], [1e150], method=method)
    st_ = est.update([100.0], 5e151, 1e140)
    assert np.isfinite(est.center).all() and np.isfinite(est.ud).all()
    if st_ == Status.UPDATED:
        assert ellipsoid_excess(est.center, est.ud, [5e149]) <= 0


def _far_from_origin(trials, seed, method="dasgupta-huang"):
    # n = 6, a set 1e11 narrower than its distance from the origin, the truth on the prior ball
    rng = np.random.default_rng(seed)
    for trial in range(trials):
        n = 6
        theta = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(5, 9, n)
        width = float(np.abs(theta).max()) * 10.0 ** -rng.uniform(9, 12)
        lower, upper = theta.copy(), theta + width
        est = EllipsoidEstimator.from_box(lower, upper, method=method, on_inconsistent="status")
        _stat(f"far from origin n=6 {method}", "trials")
        lost = False
        for _ in range(10):
            phi = rng.normal(size=n)
            gamma = float(np.abs(phi) @ (upper - lower)) * 10.0 ** -rng.uniform(0.5, 2)
            v = Fraction(gamma) * int(rng.choice([-1, 1]))
            y = float(dot_exact(phi, theta) + v)
            if abs(Fraction(y) - dot_exact(phi, theta)) > Fraction(gamma):
                continue
            st_ = est.update(phi, y, gamma)
            _stat(f"far from origin n=6 {method}", "updates", int(st_ == Status.UPDATED))
            if st_ == Status.INCONSISTENT or ellipsoid_excess(est.center, est.ud, theta) > 0:
                lost = True
                break
        _stat(f"far from origin n=6 {method}", "losses", int(lost))
        assert not lost, trial


def test_far_from_origin_thin_set_dasgupta_huang():
    _far_from_origin(20, 3)


@pytest.mark.long
@pytest.mark.parametrize("method", ["min-volume", "min-trace", "dasgupta-huang"])
def test_far_from_origin_thin_set_long(method):
    _far_from_origin(400, 11, method)


def test_non_finite_never_updated():
    # updates whose result would leave float64 are refused with the state unchanged
    for n in (1, 2, 4):
        est = EllipsoidEstimator.from_box(-1e150 * np.ones(n), 1e150 * np.ones(n), on_inconsistent="status")
        for k in range(30):
            phi = np.full(n, 10.0 ** (k * 10 - 150))
            before = est._state[:est._n_state].copy()
            st_ = est.update(phi, 1e300 if k % 2 else -1e300, 10.0 ** (k * 10 - 10))
            if st_ != Status.UPDATED:
                np.testing.assert_array_equal(est._state[:est._n_state], before)
            assert np.isfinite(est.center).all() and np.isfinite(est.ud).all()
