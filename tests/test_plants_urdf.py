import math

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from setmembership.plants import MechanicalPlant, TwoLinkArm, theta_from_physical  # noqa: E402
from setmembership.plants.urdf import URDFArm  # noqa: E402


def two_link_urdf(me=2.0, Ie=0.25, m1=1.0, l1=1.0, I1=0.12, lc1=0.5, lce=0.6, delta_e=math.pi / 6, axis="0 0 1"):
    """The seed paper's arm as URDF: joints about ``axis``, link-2 COM at angle ``-delta_e``."""
    return f"""<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="{lc1} 0 0"/><mass value="{m1}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="{I1}"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="{lce * math.cos(delta_e)} {-lce * math.sin(delta_e)} 0"/><mass value="{me}"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="{Ie}"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0"/><axis xyz="{axis}"/><limit lower="-3.14" upper="3.14" effort="100" velocity="10"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="{l1} 0 0"/><axis xyz="{axis}"/><limit lower="-3.14" upper="3.14" effort="100" velocity="10"/></joint>
</robot>"""


def states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-3, 3, 2), rng.normal(size=2), rng.normal(size=2), rng.normal(0, 5, 2)


def test_horizontal_arm_has_four_base_parameters_and_matches_two_link_arm():
    arm = URDFArm.from_urdf_string(two_link_urdf())
    assert isinstance(arm, MechanicalPlant)
    assert (arm.n_dof, arm.n_outputs, arm.n_params) == (2, 2, 4)  # planar 2R in the horizontal plane
    ref = TwoLinkArm()
    for q, qd, qdd, _ in states(50):
        tau = arm.inverse_dynamics(arm.theta, q, qd, qdd)
        np.testing.assert_allclose(tau, pin.rnea(arm.model, arm.data, q, qd, qdd), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(tau, ref.inverse_dynamics(TwoLinkArm.LIGHT_LOAD, q, qd, qdd), rtol=1e-10, atol=1e-10)


def test_heavy_load_urdf_matches_preset():
    arm = URDFArm.from_urdf_string(two_link_urdf(me=20.0, Ie=2.5))
    for q, qd, qdd, _ in states(20, seed=1):
        np.testing.assert_allclose(
            arm.inverse_dynamics(arm.theta, q, qd, qdd),
            TwoLinkArm().inverse_dynamics(theta_from_physical(me=20.0, Ie=2.5), q, qd, qdd),
            rtol=1e-10, atol=1e-10,
        )


def test_vertical_arm_with_gravity_base_parameters_and_forward_dynamics():
    arm = URDFArm.from_urdf_string(two_link_urdf(axis="0 1 0"))  # joints about y: gravity acts
    full = 10 * 2
    assert arm.n_params < full
    for q, qd, qdd, tau in states(30, seed=2):
        W = arm.full_regressor(q, qd, qdd)
        np.testing.assert_allclose(W @ arm.full_theta, arm.regressor(q, qd, qdd) @ arm.theta, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(arm.forward_dynamics(arm.theta, q, qd, tau), pin.aba(arm.model, arm.data, q, qd, tau), rtol=1e-8, atol=1e-8)
    # base regressor has full column rank on random data: every direction is identifiable
    Phi, y = arm.record(*(np.array(c) for c in zip(*states(40, seed=3))))
    assert np.linalg.matrix_rank(Phi) == arm.n_params
    # the full regressor does not
    Wfull = np.vstack([arm.full_regressor(q, qd, qdd) for q, qd, qdd, _ in states(40, seed=3)])
    assert np.linalg.matrix_rank(Wfull) == arm.n_params < Wfull.shape[1]


def test_least_squares_on_noiseless_data_recovers_base_parameters():
    arm = URDFArm.from_urdf_string(two_link_urdf(axis="0 1 0"), gravity=[0.0, 0.0, -9.81])
    rows = [(q, qd, pin.aba(arm.model, arm.data, q, qd, tau), tau) for q, qd, _, tau in states(60, seed=4)]
    Phi, y = arm.record(*(np.array(c) for c in zip(*rows)))
    est = np.linalg.lstsq(Phi, y, rcond=None)[0]
    np.testing.assert_allclose(est, arm.theta, rtol=1e-7, atol=1e-9)


def test_bad_input():
    arm = URDFArm.from_urdf_string(two_link_urdf())
    with pytest.raises(ValueError, match="^q"):
        arm.regressor([0.0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="^theta"):
        arm.forward_dynamics(np.zeros(4), [0, 0], [0, 0], [1, 1])
    with pytest.raises(ValueError, match="^xml"):
        URDFArm.from_urdf_string("<robot")
    with pytest.raises(ValueError, match="^gravity"):
        URDFArm.from_urdf_string(two_link_urdf(), gravity=[0.0, 1.0])
