import math

import numba
import numpy as np
import pytest

from setmembership import config
from setmembership.plants import (
    OK,
    SINGULAR_INERTIA,
    LinearInParameterPlant,
    MechanicalPlant,
    TwoLinkArm,
    coriolis_into,
    forward_dynamics_into,
    inertia_into,
    regressor_into,
    regressor_stack_into,
    slotine_li_regressor_into,
    stack_measurements,
    theta_from_physical,
)

from reference import (
    ref_two_link_coriolis,
    ref_two_link_forward_dynamics,
    ref_two_link_inertia,
    ref_two_link_kinetic_energy,
    ref_two_link_regressor,
    ref_two_link_slotine_li_regressor,
)

ARM = TwoLinkArm()


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        theta = physical_theta(rng)  # H positive definite (forward dynamics defined)
        yield (
            theta,
            rng.uniform(-math.pi, math.pi, 2),
            rng.normal(0, 3, 2),
            rng.normal(0, 10, 2),
        )


def physical_theta(rng):
    return theta_from_physical(
        me=rng.uniform(0.1, 30),
        Ie=rng.uniform(0.0, 3),
        m1=rng.uniform(0.1, 5),
        l1=rng.uniform(0.2, 2),
        I1=rng.uniform(0, 1),
        lc1=rng.uniform(0, 1),
        lce=rng.uniform(0.05, 1),
        delta_e=rng.uniform(-math.pi, math.pi),
    )


# ---------------------------------------------------------------------------
# regressor identities
# ---------------------------------------------------------------------------


def test_regressor_residual_is_zero_on_random_states():
    for theta, q, qd, qdd in random_states(300):
        H = ARM.inertia(theta, q)
        C = ARM.coriolis(theta, q, qd)
        Y = ARM.regressor(q, qd, qdd)
        lhs = Y @ theta
        rhs = H @ qdd + C @ qd
        scale = 1.0 + np.abs(rhs).max()
        assert np.abs(lhs - rhs).max() <= 1e-12 * scale


def test_slotine_li_regressor_identity_and_reduction_to_y():
    rng = np.random.default_rng(1)
    for theta, q, qd, qdd in random_states(300, seed=2):
        qr_d, qr_dd = rng.normal(0, 3, 2), rng.normal(0, 10, 2)
        Yr = ARM.slotine_li_regressor(q, qd, qr_d, qr_dd)
        rhs = ARM.inertia(theta, q) @ qr_dd + ARM.coriolis(theta, q, qd) @ qr_d
        assert np.abs(Yr @ theta - rhs).max() <= 1e-12 * (1 + np.abs(rhs).max())
        np.testing.assert_allclose(ARM.slotine_li_regressor(q, qd, qd, qdd), ARM.regressor(q, qd, qdd), rtol=1e-14, atol=1e-13)


def test_dH_dt_minus_2C_is_skew_symmetric():
    dt = 1e-6
    for theta, q, qd, _ in random_states(200, seed=3):
        dH = (ARM.inertia(theta, q + dt * qd) - ARM.inertia(theta, q - dt * qd)) / (2 * dt)
        N = dH - 2 * ARM.coriolis(theta, q, qd)
        scale = 1 + np.abs(N).max()
        assert np.abs(N + N.T).max() <= 1e-7 * scale
        # analytic dH/dt = dH/dq2 * qd2: then exactly skew
        h = theta[2] * math.sin(q[1]) - theta[3] * math.cos(q[1])
        dH_exact = np.array([[-2 * h, -h], [-h, 0.0]]) * qd[1]
        N = dH_exact - 2 * ARM.coriolis(theta, q, qd)
        assert np.abs(N + N.T).max() <= 1e-12 * scale
        x = np.random.default_rng(0).normal(size=2)
        assert abs(x @ N @ x) <= 1e-12 * scale * (x @ x)


def test_skew_check_can_fail_on_a_wrong_coriolis():
    # the test above would catch a sign error in C (here in C21)
    theta, q, qd, _ = next(random_states(1, seed=4))
    dt = 1e-6
    dH = (ARM.inertia(theta, q + dt * qd) - ARM.inertia(theta, q - dt * qd)) / (2 * dt)
    wrong = ARM.coriolis(theta, q, qd)
    wrong[1, 0] = -wrong[1, 0]
    N = dH - 2 * wrong
    assert np.abs(N + N.T).max() > 1e-3


# ---------------------------------------------------------------------------
# kernels against the plain-numpy references
# ---------------------------------------------------------------------------


def test_kernels_match_references():
    rng = np.random.default_rng(5)
    H, C, Y, Yr, qdd_out = np.empty((2, 2)), np.empty((2, 2)), np.empty((2, 4)), np.empty((2, 4)), np.empty(2)
    for theta, q, qd, qdd in random_states(200, seed=6):
        qr_d, qr_dd, tau = rng.normal(size=2), rng.normal(size=2), rng.normal(0, 20, 2)
        assert inertia_into(theta, q, H) == OK
        np.testing.assert_allclose(H, ref_two_link_inertia(theta, q), rtol=1e-14, atol=1e-14)
        assert coriolis_into(theta, q, qd, C) == OK
        np.testing.assert_allclose(C, ref_two_link_coriolis(theta, q, qd), rtol=1e-7, atol=1e-7)
        assert regressor_into(q, qd, qdd, Y) == OK
        np.testing.assert_allclose(Y, ref_two_link_regressor(q, qd, qdd), rtol=1e-13, atol=1e-12)
        assert slotine_li_regressor_into(q, qd, qr_d, qr_dd, Yr) == OK
        np.testing.assert_allclose(Yr, ref_two_link_slotine_li_regressor(q, qd, qr_d, qr_dd), rtol=1e-13, atol=1e-12)
        assert forward_dynamics_into(theta, q, qd, tau, qdd_out) == OK
        np.testing.assert_allclose(qdd_out, ref_two_link_forward_dynamics(theta, q, qd, tau), rtol=1e-10, atol=1e-12)


def test_kernels_are_callable_from_users_jitted_loops():
    @numba.njit
    def torque_sum(theta, q, qd, qdd, n):
        Y = np.empty((2, 4))
        acc = 0.0
        for _ in range(n):
            regressor_into(q, qd, qdd, Y)
            for i in range(2):
                for j in range(4):
                    acc += Y[i, j] * theta[j]
        return acc

    theta, q, qd, qdd = next(random_states(1, seed=7))
    expected = 3 * (ARM.regressor(q, qd, qdd) @ theta).sum()
    assert torque_sum(theta, q, qd, qdd, 3) == pytest.approx(expected, rel=1e-12)


# ---------------------------------------------------------------------------
# forward dynamics
# ---------------------------------------------------------------------------


def test_forward_dynamics_inverts_inverse_dynamics():
    rng = np.random.default_rng(8)
    for theta, q, qd, _ in random_states(200, seed=9):
        tau = rng.normal(0, 20, 2)
        qdd = ARM.forward_dynamics(theta, q, qd, tau)
        back = ARM.inertia(theta, q) @ qdd + ARM.coriolis(theta, q, qd) @ qd
        np.testing.assert_allclose(back, tau, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(ARM.inverse_dynamics(theta, q, qd, qdd), tau, rtol=1e-10, atol=1e-10)


def test_forward_dynamics_reports_non_positive_definite_inertia():
    out = np.full(2, 7.0)
    q, qd, tau = np.array([0.1, 0.2]), np.zeros(2), np.ones(2)
    assert forward_dynamics_into(np.zeros(4), q, qd, tau, out) == SINGULAR_INERTIA
    assert forward_dynamics_into(np.array([1.0, 1.0, 0.0, 0.0]), q, qd, tau, out) == SINGULAR_INERTIA  # det = 0
    assert forward_dynamics_into(np.array([1.0, -1.0, 0.0, 0.0]), q, qd, tau, out) == SINGULAR_INERTIA
    np.testing.assert_array_equal(out, [7.0, 7.0])
    with pytest.raises(ValueError, match="theta"):
        ARM.forward_dynamics(np.zeros(4), q, qd, tau)


# ---------------------------------------------------------------------------
# physical parameters and presets
# ---------------------------------------------------------------------------


def test_presets_are_the_papers_values():
    light, heavy = TwoLinkArm.LIGHT_LOAD, TwoLinkArm.HEAVY_LOAD
    np.testing.assert_allclose(light, [3.34, 0.97, 1.2 * math.cos(math.pi / 6), 0.6], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(heavy, [30.07, 9.7, 12.0 * math.cos(math.pi / 6), 6.0], rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(light, [3.34, 0.97, 1.0392, 0.6], atol=1e-4)
    np.testing.assert_allclose(heavy, [30.07, 9.7, 10.3923, 6.0], atol=1e-4)
    np.testing.assert_array_equal(light, theta_from_physical(me=2, Ie=0.25))
    np.testing.assert_array_equal(heavy, theta_from_physical(me=20, Ie=2.5))
    np.testing.assert_array_equal(light, TwoLinkArm.theta_from_physical(2.0, 0.25))
    assert light.dtype == np.float64 and light.shape == (4,)
    with pytest.raises(ValueError):
        light[0] = 0.0  # read-only: a shared class attribute


def test_presets_work_through_the_validated_methods():
    q, qd = np.array([0.4, 0.4]), np.array([0.1, -0.2])
    tau = np.array([1.0, 2.0])
    qdd = ARM.forward_dynamics(TwoLinkArm.HEAVY_LOAD, q, qd, tau)
    np.testing.assert_allclose(ARM.regressor(q, qd, qdd) @ TwoLinkArm.HEAVY_LOAD, tau, atol=1e-10)


def test_theta_from_physical_matches_the_kinetic_energy():
    rng = np.random.default_rng(10)
    for _ in range(100):
        phys = dict(
            me=rng.uniform(0.1, 30), Ie=rng.uniform(0, 3), m1=rng.uniform(0.1, 5), l1=rng.uniform(0.2, 2),
            I1=rng.uniform(0, 1), lc1=rng.uniform(0, 1), lce=rng.uniform(0.05, 1), delta_e=rng.uniform(-3, 3),
        )
        theta = theta_from_physical(**phys)
        q, qd = rng.uniform(-3, 3, 2), rng.normal(size=2)
        T = ref_two_link_kinetic_energy(q, qd, **phys)
        assert 0.5 * qd @ ARM.inertia(theta, q) @ qd == pytest.approx(T, rel=1e-12, abs=1e-12)


def test_theta_from_physical_rejects_bad_values():
    with pytest.raises(ValueError, match="me"):
        theta_from_physical(me=-1.0, Ie=0.25)
    with pytest.raises(ValueError, match="Ie"):
        theta_from_physical(me=1.0, Ie=float("nan"))
    with pytest.raises(ValueError, match="lce"):
        theta_from_physical(me=1.0, Ie=0.2, lce="x")


def test_is_physical_matches_positive_definiteness_over_q():
    rng = np.random.default_rng(11)
    q2 = np.linspace(-math.pi, math.pi, 721)
    for _ in range(300):
        theta = rng.uniform(-3, 3, 4)
        theta[0] = rng.uniform(-1, 8)
        min_eig = min(np.linalg.eigvalsh(ref_two_link_inertia(theta, [0.0, a]))[0] for a in q2)
        margin = (theta[0] - theta[1]) * theta[1] - theta[2] ** 2 - theta[3] ** 2
        if abs(margin) < 1e-3:
            continue  # too close to the boundary for the grid
        assert TwoLinkArm.is_physical(theta) == (min_eig > 0)
    assert TwoLinkArm.is_physical(TwoLinkArm.LIGHT_LOAD)
    assert TwoLinkArm.is_physical(TwoLinkArm.HEAVY_LOAD)
    assert not TwoLinkArm.is_physical(np.zeros(4))


def test_physical_prior_excludes_zero_and_contains_physical_arms():
    lower, upper = TwoLinkArm.physical_prior_box()
    np.testing.assert_array_equal(upper, np.full(4, config.PRIOR_BOUND))
    assert lower[1] == config.PRIOR_MIN_INERTIA and lower[0] == 2 * config.PRIOR_MIN_INERTIA
    assert not (np.all(lower <= 0.0) and np.all(0.0 <= upper))  # theta = 0 is outside
    A, b = TwoLinkArm.physical_prior_polytope()
    assert A.shape == (9, 4) and b.shape == (9,)
    assert (A @ np.zeros(4) > b).any()
    for theta in (TwoLinkArm.LIGHT_LOAD, TwoLinkArm.HEAVY_LOAD, np.full(4, 0.5) + [0.2, 0, 0, 0]):
        assert np.all(lower <= theta) and np.all(theta <= upper)
        assert np.all(A @ theta <= b)
    rng = np.random.default_rng(12)
    for _ in range(200):
        theta = physical_theta(rng)
        inside = theta[1] >= config.PRIOR_MIN_INERTIA and theta[0] - theta[1] >= config.PRIOR_MIN_INERTIA
        if inside and np.abs(theta).max() <= config.PRIOR_BOUND:
            assert np.all(A @ theta <= b + 1e-12)
        assert TwoLinkArm.is_physical(theta) or theta[1] == 0 or theta[0] - theta[1] < 1e-9
    with pytest.raises(ValueError, match="min_inertia"):
        TwoLinkArm.physical_prior_box(min_inertia=0.0)
    with pytest.raises(ValueError, match="bound"):
        TwoLinkArm.physical_prior_box(bound=0.1, min_inertia=0.1)


# ---------------------------------------------------------------------------
# protocol, record, identification
# ---------------------------------------------------------------------------


def test_protocol_and_record():
    assert isinstance(ARM, MechanicalPlant) and isinstance(ARM, LinearInParameterPlant)
    assert (ARM.n_params, ARM.n_outputs, ARM.n_dof) == (4, 2, 2)
    rng = np.random.default_rng(13)
    N = 50
    q, qd, qdd, tau = (rng.normal(size=(N, 2)) for _ in range(4))
    Phi, y = ARM.record(q, qd, qdd, tau)
    assert Phi.shape == (2 * N, 4) and y.shape == (2 * N,)
    for k in range(N):
        np.testing.assert_array_equal(Phi[2 * k : 2 * k + 2], ARM.regressor(q[k], qd[k], qdd[k]))
        np.testing.assert_array_equal(y[2 * k : 2 * k + 2], tau[k])
    Phi2, y2 = stack_measurements(ARM, zip(q, qd, qdd, tau))
    np.testing.assert_array_equal(Phi, Phi2)
    np.testing.assert_array_equal(y, y2)
    M, t = ARM.measurement(q[0], qd[0], qdd[0], tau[0])
    assert M.shape == (2, 4) and t.shape == (2,)
    t[0] = 99.0
    assert tau[0, 0] != 99.0  # measurement returns copies
    out = np.empty((2 * N, 4))
    regressor_stack_into(q, qd, qdd, out)
    np.testing.assert_array_equal(out, Phi)


def test_least_squares_on_noiseless_data_recovers_theta():
    rng = np.random.default_rng(14)
    theta = TwoLinkArm.HEAVY_LOAD
    N = 40
    q, qd = rng.uniform(-3, 3, (N, 2)), rng.normal(0, 2, (N, 2))
    tau = rng.normal(0, 20, (N, 2))
    qdd = np.array([ARM.forward_dynamics(theta, q[k], qd[k], tau[k]) for k in range(N)])
    Phi, y = ARM.record(q, qd, qdd, tau)
    est = np.linalg.lstsq(Phi, y, rcond=None)[0]
    np.testing.assert_allclose(est, theta, rtol=1e-9)


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: ARM.regressor([0.0], [0, 0], [0, 0]), "q"),
        (lambda: ARM.regressor([0.0, 0.0], [0, np.nan], [0, 0]), "qd"),
        (lambda: ARM.regressor([0.0, 0.0], [0, 0], [[0, 0]]), "qdd"),
        (lambda: ARM.inertia([1, 2, 3], [0, 0]), "theta"),
        (lambda: ARM.coriolis([1, 1, 0, 0], [0, 0], [np.inf, 0]), "qd"),
        (lambda: ARM.slotine_li_regressor([0, 0], [0, 0], [0, 0, 0], [0, 0]), "qr_d"),
        (lambda: ARM.slotine_li_regressor([0, 0], [0, 0], [0, 0], "ab"), "qr_dd"),
        (lambda: ARM.forward_dynamics(TwoLinkArm.LIGHT_LOAD, [0, 0], [0, 0], [1, 2, 3]), "tau"),
        (lambda: ARM.record(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((4, 2)), np.zeros((3, 2))), "qdd"),
        (lambda: ARM.record(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(6)), "tau"),
        (lambda: ARM.measurement([0, 0], [0, 0], [0, 0], [1.0]), "tau"),
    ],
)
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        call()
