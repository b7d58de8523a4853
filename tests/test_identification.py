"""The estimators identify the parameters of the other plants (ARX, single link).

The plant interface is generic: the same estimator calls that serve the arm
identify an ARX model and a one-link arm with friction and gravity. Noise is
uniform in its bound (and at the bound for some samples); the truth must stay
inside every set, and the centres must converge.
"""

import math

import numpy as np
import pytest

from setmembership import Box, EllipsoidEstimator, PolytopeEstimator, Status, ValidatedEstimator
from setmembership.plants import ARXModel, SingleLink

ARX_THETA = np.array([-1.5, 0.7, 1.0, 0.5])  # poles 0.75 +- 0.37j (stable), two zeros


def arx_data(seed, N=600, bound=0.05, edges=False):
    rng = np.random.default_rng(seed)
    model = ARXModel(2, 2)
    u = rng.uniform(-1, 1, N)  # white, persistently exciting
    v = rng.uniform(-bound, bound, N)
    if edges:  # noise exactly at the bound (enough of these pin the exact set to the truth)
        v[::25] = bound
    y = model.simulate(ARX_THETA, u, v)
    return model, u, y, bound


@pytest.mark.parametrize("method", ["min-volume", "min-trace"])
def test_arx_identified_by_the_ellipsoid(method):
    model, u, y, bound = arx_data(1, edges=True)
    Phi, Y = model.record(u, y)
    est = EllipsoidEstimator.from_box(-5 * np.ones(4), 5 * np.ones(4), method=method)
    for k in range(len(Y)):  # per sample, as in a loop
        st = est.update(Phi[k:k + 1], Y[k:k + 1], bound)
        assert st[0] in (Status.UPDATED, Status.NO_INFORMATION)
        assert est.contains(ARX_THETA, tol=1e-7)
    err = np.linalg.norm(est.center - ARX_THETA) / np.linalg.norm(ARX_THETA)
    assert err < 0.02, err  # measured 0.10 % (min-volume), 0.11 % (min-trace)


def test_arx_identified_by_the_polytope_and_validated():
    model, u, y, bound = arx_data(2, N=300)
    Phi, Y = model.record(u, y)
    box = Box(-5 * np.ones(4), 5 * np.ones(4))
    poly = PolytopeEstimator(box)
    val = ValidatedEstimator(box)
    poly.update_batch(Phi, Y, bound)
    val.update_batch(Phi, Y, bound)
    assert poly.contains(ARX_THETA) and val.contains(ARX_THETA)
    lo, hi = poly.interval_hull()
    assert np.all(lo <= ARX_THETA) and np.all(ARX_THETA <= hi)
    assert np.all(hi - lo < 0.02)  # measured 0.002-0.006
    c, r = poly.chebyshev_center()
    assert np.linalg.norm(c - ARX_THETA) / np.linalg.norm(ARX_THETA) < 0.005  # measured 0.08 %
    assert np.linalg.norm(val.center - ARX_THETA) / np.linalg.norm(ARX_THETA) < 0.005


def single_link_data(theta, T=6.0, dt=1e-3, bound=0.05, seed=3):
    """RK4 trajectory of the single link under a multisine torque; torque data with bounded noise."""
    link = SingleLink()
    rng = np.random.default_rng(seed)

    def torque(t):
        return np.array([3.0 * math.sin(2.0 * t) + 1.5 * math.sin(7.0 * t) + 0.8 * math.sin(13.0 * t)])

    def f(t, x):
        return np.array([x[1], link.forward_dynamics(theta, x[:1], x[1:], torque(t))[0]])

    x, t = np.array([0.2, 0.0]), 0.0
    rows = []
    for _ in range(int(T / dt)):
        dx = f(t, x)
        rows.append((x[:1].copy(), x[1:].copy(), dx[1:].copy(), torque(t)))
        k1 = dx
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    q, qd, qdd, u = (np.array(c) for c in zip(*rows))
    Phi, y = link.record(q, qd, qdd, u)
    y = y + rng.uniform(-bound, bound, y.shape)  # torque measured with bounded noise
    return link, Phi, y, bound


def test_single_link_identified_with_friction_and_gravity():
    theta = SingleLink.theta_from_physical(mass=2.0, com_distance=0.4, inertia_com=0.05, viscous=0.3,
                                           coulomb=0.5)
    link, Phi, y, bound = single_link_data(theta)
    assert (Phi[:, 2] > 0).any() and (Phi[:, 2] < 0).any()  # both friction signs excited
    lower, upper = SingleLink.physical_prior_box(bound=20.0)
    est = EllipsoidEstimator.from_box(lower, upper)
    for k in range(0, len(y), 1):
        est.update(Phi[k], y[k], bound)
    assert est.contains(theta, tol=1e-7)
    err = np.abs(est.center - theta) / np.abs(theta)
    assert np.all(err < 0.01), err  # measured <= 0.05 % per parameter
    poly = PolytopeEstimator(Box(lower, upper))
    poly.update_batch(Phi[::10], y[::10], bound)
    assert poly.contains(theta)
    c, _ = poly.chebyshev_center()
    assert np.all(np.abs(c - theta) / np.abs(theta) < 0.01)  # measured <= 0.2 %
