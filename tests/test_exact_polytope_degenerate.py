"""ExactPolytopeEstimator on near-degenerate cuts, checked in exact rational arithmetic.

Strips nearly parallel to a facet, coinciding with one, very thin, through vertices, with the
noise exactly at the bound: the vertex list must still span the set of its own facets. Every
vertex of ``prior box ∩ facets``, enumerated in ``fractions.Fraction`` (``ref_exact_vertices``),
must lie in the interval hull and in every ``predict_interval``; the truth must satisfy every
facet and lie in both, exactly.

A longer run: ``SETMEMBERSHIP_LONG_TESTS=1``.
"""

import os
from fractions import Fraction as Fr

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reference import ref_exact_vertices
from setmembership import ExactPolytopeEstimator, Status

LONG = os.environ.get("SETMEMBERSHIP_LONG_TESTS", "") not in ("", "0")
KINDS = ("random", "parallel", "facet", "thin", "vertex", "vertex_parallel")


def _exact_dot(a, x):
    return sum(Fr(float(p)) * Fr(float(q)) for p, q in zip(a, x))


def _consistent(phi, y, gamma, theta):
    """``y`` moved towards ``phi' theta`` by units in the last place until ``|y - phi' theta| <= gamma`` exactly.

    The noise is then at the bound as nearly as float64 allows, and the truth is in the strip
    in exact arithmetic (``y = phi' theta + gamma`` rounded may miss it by half a unit of ``y``).
    """
    t = _exact_dot(phi, theta)
    g = Fr(float(gamma))
    for _ in range(8):
        if abs(Fr(float(y)) - t) <= g:
            return phi, y, gamma
        y = float(np.nextafter(y, float(t)))
    # gamma below the rounding of phi' theta: the bound grows to the exact residual, rounded up
    gamma = float(abs(Fr(float(y)) - t))
    while Fr(gamma) < abs(Fr(float(y)) - t):
        gamma = float(np.nextafter(gamma, np.inf))
    return phi, y, max(gamma, 5e-324)


def degenerate_strip(rng, est, theta, kind):
    """One strip (see :func:`_degenerate_strip`), with the truth in it exactly."""
    phi, y, gamma = _degenerate_strip(rng, est, theta, kind)
    return _consistent(phi, y, gamma, theta)


def _degenerate_strip(rng, est, theta, kind):
    """One strip ``(phi, y, gamma)`` consistent with ``theta`` (noise at ``+-gamma`` or inside), of a near-degenerate kind.

    * ``random``: a random regressor, the noise at ``+-gamma``;
    * ``parallel``: a facet's normal tilted by ``1e-6 .. 1e-14`` (relative), the noise at ``+-gamma``;
    * ``facet``: a facet's normal exactly (or scaled by a power of two, or negated);
    * ``thin``: a random or facet regressor, ``gamma`` 1e-11 .. 1e-14 of ``|y|``;
    * ``vertex``: a side through the truth and the other through a vertex of the set;
    * ``vertex_parallel``: a side through a vertex, nearly parallel to one of its facets.
    """
    n = theta.shape[0]
    A, b = est.facets
    V = est.vertices
    scale = 1.0 + np.abs(theta).max()
    gamma = float(10.0 ** rng.uniform(-3, 0)) * scale
    sign = rng.choice([-1.0, 1.0])
    if kind == "random":
        phi = rng.normal(size=n)
    elif kind in ("parallel", "facet", "thin", "vertex_parallel"):
        f = rng.integers(A.shape[0])
        phi = A[f].copy()
        if kind == "parallel" or kind == "vertex_parallel":
            phi = phi + 10.0 ** rng.uniform(-14, -6) * np.abs(phi).max() * rng.normal(size=n)
        elif kind == "facet":
            phi = phi * rng.choice([1.0, -1.0, 2.0, 0.5, -4.0])
        else:
            if rng.random() < 0.5:
                phi = rng.normal(size=n)
        if kind == "thin":
            gamma = float(10.0 ** rng.uniform(-14, -11)) * (abs(float(phi @ theta)) + np.abs(phi).max() * scale)
    else:
        phi = rng.normal(size=n)
    if kind in ("vertex", "vertex_parallel") and V.shape[0] > 0:
        v = V[rng.integers(V.shape[0])]
        p, q = float(phi @ v), float(phi @ theta)
        gamma = 0.5 * abs(p - q)
        if not gamma > 1e-300:
            gamma = 1e-3 * scale
        return phi, 0.5 * p + 0.5 * q, gamma
    if kind == "facet" and rng.random() < 0.5:
        # the strip's side on the facet itself (when the truth is close enough to be consistent)
        f_val = float(phi @ theta)
        return phi, f_val + sign * gamma, gamma
    return phi, float(phi @ theta) + sign * gamma, gamma


def exact_check(est, theta, lower, upper, rng, n_dirs=6):
    """Problems of the estimator's vertex list against its facets, in exact arithmetic; ``(problems, n_exact)``.

    ``problems`` lists strings (empty when sound): an exact vertex of ``prior ∩ facets``
    outside :meth:`interval_hull` or outside :meth:`predict_interval` along a facet normal
    or a random direction; the truth outside a facet, the interval hull or a predicted interval.
    """
    out = []
    A, b = est.facets
    for f in range(A.shape[0]):
        if _exact_dot(A[f], theta) > Fr(float(b[f])):
            out.append(f"truth outside facet {f}")
    X = ref_exact_vertices(A, b, lower, upper)
    lo, hi = est.interval_hull()
    for j in range(theta.shape[0]):
        L, H = Fr(float(lo[j])), Fr(float(hi[j]))
        if not L <= Fr(float(theta[j])) <= H:
            out.append(f"truth outside the interval hull on axis {j}")
        if X:
            m = min(x[j] for x in X)
            M = max(x[j] for x in X)
            if m < L or M > H:
                w = float(max(L - m, M - H)) / (float(hi[j] - lo[j]) + abs(float(hi[j])) + 1e-300)
                out.append(f"exact vertex outside the interval hull on axis {j} by {w:.3g} (relative)")
    dirs = [A[f] for f in range(A.shape[0])] + [rng.normal(size=theta.shape[0]) for _ in range(n_dirs)]
    for d in dirs:
        pl, ph = est.predict_interval(d)
        L, H = Fr(float(pl)), Fr(float(ph))
        t = _exact_dot(d, theta)
        if not L <= t <= H:
            out.append("truth outside predict_interval")
        if X:
            vals = [_exact_dot(d, x) for x in X]
            if min(vals) < L or max(vals) > H:
                w = float(max(L - min(vals), max(vals) - H)) / (float(ph - pl) + abs(float(ph)) + 1e-300)
                out.append(f"exact vertex outside predict_interval by {w:.3g} (relative)")
    return out, len(X)


def run_trial(seed, n, n_strips, kinds=KINDS):
    """One random near-degenerate sequence; ``(problems, n_updates, est)`` (problems with the step they appeared at)."""
    rng = np.random.default_rng(seed)
    scale = 10.0 ** rng.uniform(-2, 3)
    lower, upper = -scale * np.ones(n), scale * np.ones(n)
    # the truth inside, on a face, or at a corner of the prior
    theta = rng.uniform(-0.8, 0.8, size=n) * scale
    r = rng.random()
    if r < 0.2:
        theta[0] = upper[0]
    elif r < 0.3:
        theta = upper.copy()
    est = ExactPolytopeEstimator.from_box(lower, upper, on_inconsistent="status")
    problems = []
    updates = 0
    for k in range(n_strips):
        kind = kinds[rng.integers(len(kinds))]
        phi, y, gamma = degenerate_strip(rng, est, theta, kind)
        if not (np.isfinite(phi).all() and np.isfinite(y) and gamma > 0 and np.isfinite(gamma)):
            continue
        code = est.update(phi, y, gamma)
        updates += 1
        if code == Status.INCONSISTENT:
            problems.append(f"step {k} ({kind}): inconsistent")
            break
        p, _ = exact_check(est, theta, lower, upper, rng, n_dirs=2)
        if p:
            problems += [f"step {k} ({kind}): {q}" for q in p]
            break
    return problems, updates, est


N_TRIALS = 400 if LONG else 25


@settings(max_examples=N_TRIALS, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 5), n_strips=st.integers(3, 8))
def test_property_vertex_hull_spans_the_exact_set(seed, n, n_strips):
    problems, _, _ = run_trial(seed, n, n_strips)
    assert not problems, problems
