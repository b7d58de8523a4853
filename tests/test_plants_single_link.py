import math

import numpy as np
import pytest

from setmembership import config
from setmembership.plants import (
    OK,
    SINGULAR_INERTIA,
    MechanicalPlant,
    SingleLink,
    single_link_forward_dynamics_into,
    single_link_regressor_into,
    single_link_regressor_stack_into,
    stack_measurements,
)

from reference import ref_single_link_forward_dynamics, ref_single_link_regressor

LINK = SingleLink()
THETA = SingleLink.theta_from_physical(mass=2.0, com_distance=0.4, inertia_com=0.05, viscous=0.3, coulomb=0.5)


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-4, 4, 1), rng.normal(0, 2, 1), rng.normal(0, 5, 1), rng.normal(0, 5, 1)


def test_theta_from_physical():
    J, b, fc, mgl = THETA
    assert J == pytest.approx(0.05 + 2.0 * 0.4**2, rel=1e-15)
    assert (b, fc) == (0.3, 0.5)
    assert mgl == pytest.approx(2.0 * config.STANDARD_GRAVITY * 0.4, rel=1e-15)
    # a frictionless point mass: small oscillations at sqrt(g / l)
    th = SingleLink.theta_from_physical(mass=1.0, com_distance=0.5)
    assert math.sqrt(th[3] / th[0]) == pytest.approx(math.sqrt(config.STANDARD_GRAVITY / 0.5), rel=1e-14)
    with pytest.raises(ValueError, match="mass"):
        SingleLink.theta_from_physical(mass=-1.0, com_distance=0.4)
    with pytest.raises(ValueError, match="coulomb"):
        SingleLink.theta_from_physical(mass=1.0, com_distance=0.4, coulomb=np.nan)


def test_regressor_identity_and_kernels_vs_reference():
    out_y, out_a = np.empty((1, 4)), np.empty(1)
    for q, qd, qdd, tau in random_states(300):
        assert single_link_regressor_into(q, qd, qdd, out_y) == OK
        np.testing.assert_array_equal(out_y, ref_single_link_regressor(q, qd, qdd))
        u = LINK.regressor(q, qd, qdd) @ THETA
        J, b, fc, mgl = THETA
        assert u[0] == pytest.approx(J * qdd[0] + b * qd[0] + fc * np.sign(qd[0]) + mgl * math.sin(q[0]), rel=1e-14)
        assert single_link_forward_dynamics_into(THETA, q, qd, tau, out_a) == OK
        np.testing.assert_allclose(out_a, ref_single_link_forward_dynamics(THETA, q, qd, tau), rtol=1e-14)
        # forward and inverse dynamics are inverse to each other
        np.testing.assert_allclose(LINK.inverse_dynamics(THETA, q, qd, LINK.forward_dynamics(THETA, q, qd, tau)), tau, rtol=1e-12, atol=1e-12)


def test_sign_of_zero_velocity_is_zero():
    Y = LINK.regressor([0.3], [0.0], [1.0])
    np.testing.assert_array_equal(Y, [[1.0, 0.0, 0.0, math.sin(0.3)]])
    assert LINK.regressor([0.3], [-1e-300], [1.0])[0, 2] == -1.0


def test_forward_dynamics_rejects_non_positive_inertia():
    out = np.full(1, 3.0)
    bad = np.array([0.0, 1.0, 1.0, 1.0])
    assert single_link_forward_dynamics_into(bad, np.zeros(1), np.zeros(1), np.ones(1), out) == SINGULAR_INERTIA
    assert out[0] == 3.0
    with pytest.raises(ValueError, match="theta"):
        LINK.forward_dynamics(bad, [0.0], [0.0], [1.0])


def rk4_trajectory(theta, T=4.0, dt=1e-3, x0=(0.2, 0.0)):
    """Closed-form-free reference trajectory: RK4 with a sinusoidal torque."""
    def f(t, x):
        u = np.array([3.0 * math.sin(2.0 * t) + 1.5 * math.sin(7.0 * t)])
        return np.array([x[1], LINK.forward_dynamics(theta, x[:1], x[1:], u)[0]]), u

    x = np.array(x0, float)
    qs, qds, qdds, us = [], [], [], []
    t = 0.0
    for _ in range(int(T / dt)):
        dx, u = f(t, x)
        qs.append(x[:1].copy()); qds.append(x[1:].copy()); qdds.append(dx[1:].copy()); us.append(u)
        k1 = dx
        k2 = f(t + dt / 2, x + dt / 2 * k1)[0]
        k3 = f(t + dt / 2, x + dt / 2 * k2)[0]
        k4 = f(t + dt, x + dt * k3)[0]
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    return np.array(qs), np.array(qds), np.array(qdds), np.array(us)


def test_least_squares_on_simulated_trajectory_recovers_theta():
    q, qd, qdd, u = rk4_trajectory(THETA)
    assert (qd > 0).any() and (qd < 0).any()  # friction sign is excited
    Phi, y = LINK.record(q, qd, qdd, u)
    assert Phi.shape == (len(q), 4) and y.shape == (len(q),)
    est = np.linalg.lstsq(Phi, y, rcond=None)[0]
    np.testing.assert_allclose(est, THETA, rtol=1e-8)


def test_protocol_record_and_measurement():
    assert isinstance(LINK, MechanicalPlant)
    assert (LINK.n_params, LINK.n_outputs, LINK.n_dof) == (4, 1, 1)
    samples = list(random_states(20, seed=3))
    q, qd, qdd, tau = (np.array(c) for c in zip(*samples))
    Phi, y = LINK.record(q, qd, qdd, tau)
    Phi2, y2 = stack_measurements(LINK, samples)
    np.testing.assert_array_equal(Phi, Phi2)
    np.testing.assert_array_equal(y, y2)
    out = np.empty((20, 4))
    single_link_regressor_stack_into(q, qd, qdd, out)
    np.testing.assert_array_equal(out, Phi)


def test_physical_prior_box():
    lower, upper = SingleLink.physical_prior_box()
    assert lower[0] == config.PRIOR_MIN_INERTIA and np.all(lower[1:] == 0.0)
    assert np.all(lower <= THETA) and np.all(THETA <= upper)
    assert not np.all(lower <= 0.0)  # theta = 0 excluded (J > 0)
    with pytest.raises(ValueError, match="min_inertia"):
        SingleLink.physical_prior_box(min_inertia=-1.0)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: LINK.regressor(0.3, [0.0], [0.0]), "q"),
        (lambda: LINK.regressor([0.3, 0.1], [0.0], [0.0]), "q"),
        (lambda: LINK.regressor([0.3], [np.nan], [0.0]), "qd"),
        (lambda: LINK.forward_dynamics([1, 0, 0], [0.0], [0.0], [0.0]), "theta"),
        (lambda: LINK.forward_dynamics(THETA, [0.0], [0.0], [np.inf]), "tau"),
        (lambda: LINK.record(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 2)), np.zeros((3, 1))), "qdd"),
        (lambda: LINK.record(np.zeros(3), np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1))), "q"),
    ],
)
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        call()
