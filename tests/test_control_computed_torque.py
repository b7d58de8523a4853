import numpy as np
import pytest

from setmembership.control.computed_torque import ComputedTorqueController, computed_torque
from setmembership.plants.two_link import TwoLinkArm

from reference import ref_computed_torque

RNG = np.random.default_rng(3)


def _random_args():
    theta = RNG.uniform(-5, 30, 4)
    q, qd, qdes, qddes, qdddes = (RNG.uniform(-3, 3, 2) for _ in range(5))
    return theta, q, qd, qdes, qddes, qdddes


def test_matches_numpy_reference():
    for _ in range(200):
        args = _random_args()
        lam = RNG.uniform(0.1, 50)
        np.testing.assert_allclose(computed_torque(*args, lam=lam), ref_computed_torque(*args, lam),
                                   rtol=1e-12, atol=1e-9)


def test_true_parameter_gives_designed_acceleration():
    # with the true theta the closed loop accelerates exactly as v = qdd_des + 2 lam ed + lam^2 e
    arm = TwoLinkArm()
    theta = TwoLinkArm.HEAVY_LOAD
    for _ in range(50):
        _, q, qd, qdes, qddes, qdddes = _random_args()
        u = computed_torque(theta, q, qd, qdes, qddes, qdddes, lam=20.0)
        qdd = arm.forward_dynamics(theta, q, qd, u)
        v = qdddes + 40.0 * (qddes - qd) + 400.0 * (qdes - q)
        np.testing.assert_allclose(qdd, v, rtol=1e-9, atol=1e-8)
        # and its performance residual u - Y(q, qd, qdd) theta vanishes
        np.testing.assert_allclose(u - arm.regressor(q, qd, qdd) @ theta, 0.0, atol=1e-8)


def test_validation():
    args = list(_random_args())
    with pytest.raises(ValueError, match="theta"):
        computed_torque(np.ones(3), *args[1:])
    args[1] = [np.nan, 0.0]
    with pytest.raises(ValueError, match="q"):
        computed_torque(*args)
    with pytest.raises(ValueError, match="lam"):
        computed_torque(*_random_args(), lam=-1.0)
    ctl = ComputedTorqueController(TwoLinkArm.LIGHT_LOAD)
    a = _random_args()
    np.testing.assert_allclose(ctl.control(*a[1:]), computed_torque(TwoLinkArm.LIGHT_LOAD, *a[1:]))
