import numpy as np
import pytest

from setmembership.plants import (
    ARXModel,
    LinearInParameterPlant,
    MechanicalPlant,
    SingleLink,
    TwoLinkArm,
    arx_record_into,
    arx_regressor_into,
    arx_simulate_into,
    stack_measurements,
)

from reference import ref_arx_record, ref_arx_simulate

# a stable second-order system: poles 0.75 +- 0.37j
THETA = np.array([-1.5, 0.7, 1.0, 0.5])
ORDERS = [(2, 2, 1), (1, 3, 2), (3, 1, 0), (0, 2, 1), (2, 0, 1)]


def random_theta(rng, na, nb):
    a = rng.uniform(-0.3, 0.3, na)  # small enough to be stable
    return np.concatenate([a, rng.normal(size=nb)])


@pytest.mark.parametrize("na, nb, delay", ORDERS)
def test_simulate_matches_transfer_function_reference(na, nb, delay):
    rng = np.random.default_rng(na * 100 + nb * 10 + delay)
    model = ARXModel(na, nb, delay)
    theta = random_theta(rng, na, nb)
    u, v = rng.normal(size=300), rng.uniform(-0.1, 0.1, 300)
    y = model.simulate(theta, u, v)
    np.testing.assert_allclose(y, ref_arx_simulate(theta, u, v, na, nb, delay), rtol=1e-12, atol=1e-12)
    out = np.empty(300)
    assert arx_simulate_into(theta, u, v, na, nb, delay, out) == 0
    np.testing.assert_array_equal(out, y)


@pytest.mark.parametrize("na, nb, delay", ORDERS)
def test_record_matches_reference_and_regressor_identity(na, nb, delay):
    rng = np.random.default_rng(7 + na + nb + delay)
    model = ARXModel(na, nb, delay)
    theta = random_theta(rng, na, nb)
    u, v = rng.normal(size=200), rng.uniform(-0.1, 0.1, 200)
    y = model.simulate(theta, u, v)
    for start in (None, 0, 5):
        Phi, yk = model.record(u, y, start=start)
        s = model.n_lag if start is None else start
        np.testing.assert_array_equal(Phi, ref_arx_record(u, y, na, nb, delay, s))
        np.testing.assert_array_equal(yk, y[s:])
        # y_k = phi_k' theta + v_k, exactly the equation error
        np.testing.assert_allclose(yk - Phi @ theta, v[s:], atol=1e-12)
    out = np.empty((200, model.n_params))
    arx_record_into(u, y, na, nb, delay, 0, out)
    np.testing.assert_array_equal(out, model.record(u, y, start=0)[0])


def test_sign_convention():
    # y_k = -a1 y_{k-1} + b1 u_{k-1}: a1 = -0.5, b1 = 2, impulse input
    model = ARXModel(1, 1)
    y = model.simulate([-0.5, 2.0], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(y, [0.0, 2.0, 1.0, 0.5])
    Phi, _ = model.measurement([3.0], [4.0], 0.0)
    np.testing.assert_array_equal(Phi, [[-3.0, 4.0]])
    assert model.n_lag == 1 and ARXModel(2, 3, delay=2).n_lag == 4 and ARXModel(2, 1, delay=0).n_lag == 2


def test_measurement_equals_record_rows():
    model = ARXModel(2, 2, delay=1)
    rng = np.random.default_rng(3)
    u = rng.normal(size=30)
    y = model.simulate(THETA, u)
    Phi, yk = model.record(u, y)
    samples = [(y[k - 1 : k - 3 : -1] if k >= 3 else y[k - 1 :: -1], u[k - 1 : k - 3 : -1] if k >= 3 else u[k - 1 :: -1], y[k]) for k in range(2, 30)]
    Phi2, y2 = stack_measurements(model, samples)
    np.testing.assert_array_equal(Phi, Phi2)
    np.testing.assert_array_equal(yk, y2)
    out = np.empty((1, 4))
    arx_regressor_into(np.array([y[4], y[3]]), np.array([u[4], u[3]]), out)
    np.testing.assert_array_equal(out[0], Phi[3])


def test_least_squares_on_noiseless_data_recovers_theta():
    model = ARXModel(2, 2)
    u = np.random.default_rng(4).normal(size=500)
    y = model.simulate(THETA, u)
    Phi, yk = model.record(u, y)
    est = np.linalg.lstsq(Phi, yk, rcond=None)[0]
    np.testing.assert_allclose(est, THETA, rtol=1e-10)


class _NormalEquations:
    """A stand-in estimator with the library's update(phi, y, bound) call shape."""

    def __init__(self, n):
        self.A = np.zeros((n, n))
        self.b = np.zeros(n)

    def update(self, phi, y, bound):
        phi = np.atleast_2d(phi)
        self.A += phi.T @ phi
        self.b += phi.T @ np.atleast_1d(y)
        return np.zeros(len(phi), dtype=np.int8)

    @property
    def center(self):
        return np.linalg.solve(self.A, self.b)


def _identify(plant, samples, bound):
    """Plant-agnostic driver: only the protocol is used."""
    est = _NormalEquations(plant.n_params)
    for s in samples:
        Phi, y = plant.measurement(*s)
        assert Phi.shape == (plant.n_outputs, plant.n_params)
        est.update(Phi, y, bound)
    return est.center


def test_one_driver_identifies_every_plant():
    rng = np.random.default_rng(5)
    # ARX
    arx = ARXModel(2, 2)
    u = rng.normal(size=200)
    y = arx.simulate(THETA, u)
    samples = [(y[k - 1 : k - 3 : -1], u[k - 1 : k - 3 : -1], y[k]) for k in range(3, 200)]
    np.testing.assert_allclose(_identify(arx, samples, 0.1), THETA, rtol=1e-9)
    # mechanical plants
    for plant, theta in ((TwoLinkArm(), TwoLinkArm.LIGHT_LOAD), (SingleLink(), np.array([0.4, 0.2, 0.3, 5.0]))):
        d = plant.n_dof
        samples = []
        for _ in range(60):
            q, qd, tau = rng.uniform(-3, 3, d), rng.normal(size=d), rng.normal(0, 5, d)
            samples.append((q, qd, plant.forward_dynamics(theta, q, qd, tau), tau))
        np.testing.assert_allclose(_identify(plant, samples, 0.1), theta, rtol=1e-9)


def test_protocol_membership():
    model = ARXModel(2, 2)
    assert isinstance(model, LinearInParameterPlant) and not isinstance(model, MechanicalPlant)
    assert (model.n_params, model.n_outputs) == (4, 1)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: ARXModel(-1, 2), "na"),
        (lambda: ARXModel(1.5, 2), "na"),
        (lambda: ARXModel(2, True), "nb"),
        (lambda: ARXModel(2, 2, delay=-1), "delay"),
        (lambda: ARXModel(0, 0), "na"),
        (lambda: ARXModel(2, 2).simulate([1, 2, 3], np.zeros(5)), "theta"),
        (lambda: ARXModel(2, 2).simulate(THETA, [0.0, np.nan]), "u"),
        (lambda: ARXModel(2, 2).simulate(THETA, np.zeros(5), np.zeros(4)), "noise"),
        (lambda: ARXModel(2, 2).record(np.zeros(5), np.zeros(6)), "y"),
        (lambda: ARXModel(2, 2).record(np.zeros(5), np.zeros(5), start=-1), "start"),
        (lambda: ARXModel(2, 2).measurement([1.0], [1.0, 2.0], 0.0), "y_past"),
        (lambda: ARXModel(2, 2).measurement([1.0, 2.0], [1.0], 0.0), "u_past"),
        (lambda: ARXModel(2, 2).measurement([1.0, 2.0], [1.0, 2.0], [0.0]), "y"),
    ],
)
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        call()
