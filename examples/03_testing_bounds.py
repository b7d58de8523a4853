"""Tutorial 3: unit tests on the bounds for your own plant, with hypothesis.

A set-membership estimator makes promises that can be tested on *any* data the
model class allows, not only on a hand-picked record:

1. soundness -- the true parameter is never lost, whatever the excitation and
   whatever noise within the bound (including noise exactly at +-gamma);
2. the ellipsoid is an outer bound of the exact set -- in every direction its
   support is at least the polytope's;
3. the certified interval hull brackets the truth and never grows with data;
4. data that no parameter explains are reported (``InconsistentDataError``),
   and the estimator is then left exactly as it was.

The plant here is a mass-spring-damper, ``m qdd + c qd + k q = u``, written as
a linear-in-parameter plant of ten lines. Copy the ``test_*`` functions into
your test suite (``pytest`` runs them); this script runs them once itself::

    python examples/03_testing_bounds.py
"""

import time

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from setmembership import (Box, Ellipsoid, EllipsoidEstimator, InconsistentDataError, METHODS,
                           Polytope, PolytopeEstimator)

settings.register_profile("tutorial", max_examples=25, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("tutorial")


class MassSpringDamper:
    """``m qdd + c qd + k q = u``: ``theta = [m, c, k]``, ``phi = [qdd, qd, q]``, ``y = u``."""

    n_params = 3
    n_outputs = 1

    def measurement(self, q, qd, qdd, u):
        return np.array([[qdd, qd, q]], dtype=float), np.array([u], dtype=float)

    def record(self, q, qd, qdd, u):
        return np.column_stack([qdd, qd, q]).astype(float), np.asarray(u, dtype=float)


PLANT = MassSpringDamper()
PRIOR = Box([0.0, 0.0, 0.0], [10.0, 10.0, 50.0])
GAMMA = 0.05

# strategies: a physical parameter, a record of states, noise in [-1, 1] (hypothesis tries the ends)
thetas = st.tuples(st.floats(0.1, 9.9), st.floats(0.0, 9.9), st.floats(0.0, 49.0)).map(np.array)
states = st.lists(st.tuples(st.floats(-2, 2), st.floats(-5, 5), st.floats(-20, 20)),
                  min_size=3, max_size=40).map(np.array)
noise_unit = st.floats(-1.0, 1.0)


@st.composite
def records(draw):
    theta = draw(thetas)
    x = draw(states)
    v = np.array(draw(st.lists(noise_unit, min_size=len(x), max_size=len(x)))) * GAMMA
    q, qd, qdd = x[:, 0], x[:, 1], x[:, 2]
    u = qdd * theta[0] + qd * theta[1] + q * theta[2] + v      # the truth, noise within the bound
    Phi, y = PLANT.record(q, qd, qdd, u)
    return theta, Phi, y


@given(records(), st.sampled_from(METHODS))
def test_ellipsoid_never_loses_the_truth(rec, method):
    theta, Phi, y = rec
    est = EllipsoidEstimator.from_box(PRIOR.lower, PRIOR.upper, method=method)
    est.update_batch(Phi, y, GAMMA)
    assert est.contains(theta)
    lo, hi = est.interval_hull()
    assert np.all(lo <= theta) and np.all(theta <= hi)


@given(records())
def test_polytope_never_loses_the_truth_and_is_inside_the_ellipsoid(rec):
    theta, Phi, y = rec
    poly = PolytopeEstimator(PRIOR)
    ell = EllipsoidEstimator.from_box(PRIOR.lower, PRIOR.upper)
    poly.update_batch(Phi, y, GAMMA)
    ell.update_batch(Phi, y, GAMMA)
    assert poly.contains(theta)
    # outer bound: in every direction the ellipsoid reaches at least as far as the exact set
    dirs = np.random.default_rng(0).normal(size=(8, 3))
    h_poly = Polytope(poly.A, poly.b).support(dirs)
    h_ell = Ellipsoid(ell.center, ell.shape).support(dirs)
    assert np.all(h_poly <= h_ell + 1e-7 * (1.0 + np.abs(h_ell)))


@given(records())
def test_interval_hull_brackets_the_truth_and_never_grows(rec):
    theta, Phi, y = rec
    poly = PolytopeEstimator(PRIOR)
    lo_prev, hi_prev = PRIOR.lower, PRIOR.upper
    for k in range(0, len(y), 10):
        poly.update_batch(Phi[k:k + 10], y[k:k + 10], GAMMA)
        lo, hi = poly.interval_hull()
        assert np.all(lo <= theta) and np.all(theta <= hi)
        assert np.all(lo >= lo_prev - 1e-9) and np.all(hi <= hi_prev + 1e-9)
        lo_prev, hi_prev = lo, hi


@given(records(), st.floats(3.0, 100.0))
def test_inconsistent_data_are_reported_and_change_nothing(rec, jump):
    theta, Phi, y = rec
    est = EllipsoidEstimator.from_box(PRIOR.lower, PRIOR.upper)
    est.update_batch(Phi, y, GAMMA)
    phi = np.array([1.0, 0.0, 0.0])
    # a measurement no parameter of the ellipsoid explains: beyond its extent along phi
    lo, hi = est.interval_hull()
    y_bad = hi[0] + jump * GAMMA
    before = est.center.copy(), est.shape.copy()
    try:
        est.update(phi, y_bad, GAMMA)
    except InconsistentDataError as err:
        assert err.bound == GAMMA
    else:
        raise AssertionError("inconsistent data were not reported")
    assert np.array_equal(est.center, before[0]) and np.array_equal(est.shape, before[1])


TESTS = [test_ellipsoid_never_loses_the_truth,
         test_polytope_never_loses_the_truth_and_is_inside_the_ellipsoid,
         test_interval_hull_brackets_the_truth_and_never_grows,
         test_inconsistent_data_are_reported_and_change_nothing]


if __name__ == "__main__":
    n = settings.default.max_examples
    for test in TESTS:
        t0 = time.perf_counter()
        test()  # a @given test runs all its examples when called
        print(f"passed  {test.__name__:<66} {n} examples, {time.perf_counter() - t0:.2f} s")
    print("all bound tests passed")
