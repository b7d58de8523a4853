import math

import numpy as np
import pytest

from setmembership.control import ComputedTorqueController, UnfalsifiedController, physical_prior
from setmembership.estimators.ellipsoid import EllipsoidEstimator
from setmembership.plants.two_link import TwoLinkArm
from setmembership.simulate import (Scenario, SimulationError, actuator_tau, paper_scenario,
                                    simulate)

from reference import ref_closed_loop_fixed_theta

LIGHT = TwoLinkArm.LIGHT_LOAD
HEAVY = TwoLinkArm.HEAVY_LOAD


def test_paper_scenario_schedule():
    sc = paper_scenario(actuator_hz=20)
    assert sc.n_samples == 5000
    np.testing.assert_allclose(sc.switch_times, 0.5 * np.arange(1, 10))
    np.testing.assert_allclose(sc.actuator_tau, 1.0 / (40.0 * math.pi))
    assert actuator_tau(5) == pytest.approx(1.0 / (10.0 * math.pi)) and actuator_tau(None) == 0.0
    np.testing.assert_array_equal(sc.theta_true([0.0, 0.499, 0.5, 1.0, 4.999]),
                                  [LIGHT, LIGHT, HEAVY, LIGHT, HEAVY])
    assert len(sc.segment_bounds()) == 10


def test_scenario_validation():
    with pytest.raises(ValueError, match="torque_data"):
        Scenario(torque_data="measured")
    with pytest.raises(ValueError, match="thetas"):
        Scenario(switch_times=[0.5], thetas=[LIGHT])
    with pytest.raises(ValueError, match="physical"):
        Scenario(thetas=[[0.5, 0.5, 0.5, 0.5]])
    with pytest.raises(ValueError, match="actuator_tau"):
        Scenario(actuator_tau=[-1.0, 0.0])
    with pytest.raises(ValueError, match="controller"):
        simulate(Scenario(), object())


@pytest.mark.parametrize("tau", [0.0, 1.0 / (10.0 * math.pi)])
def test_closed_loop_matches_scipy_reference(tau):
    sc = Scenario(t_final=0.2, thetas=[LIGHT], actuator_tau=[tau, tau], substeps=4)
    res = simulate(sc, ComputedTorqueController(HEAVY * 0.3))
    t, q, qd, u = ref_closed_loop_fixed_theta(
        HEAVY * 0.3, LIGHT, sc.q0, sc.qd0, sc.t_final, sc.sample_time, 20.0, sc.trajectory_amplitude,
        sc.trajectory_frequency, sc.disturbance_amplitude, sc.disturbance_frequency, sc.actuator_tau)
    np.testing.assert_allclose(res.t, t, atol=1e-15)
    np.testing.assert_allclose(res.q, q, atol=1e-8)
    np.testing.assert_allclose(res.qd, qd, atol=1e-6)
    np.testing.assert_allclose(res.u_commanded, u, rtol=1e-7, atol=1e-6)


def test_true_parameter_error_dynamics():
    # no disturbance, exact parameter: e'' + 2 lam e' + lam^2 e = 0 up to the ZOH of u
    sc = Scenario(t_final=0.5, thetas=[LIGHT], disturbance_amplitude=[0.0, 0.0])
    res = simulate(sc, ComputedTorqueController(LIGHT))
    e0 = sc.trajectory_amplitude * 0.0 - sc.q0
    lam = 20.0
    t = res.t[:, None]
    e_exact = (e0 + lam * e0 * t) * np.exp(-lam * t)
    assert np.abs(res.error - e_exact).max() < 5e-3 * np.abs(e0).max()
    assert np.abs(res.error[-1]).max() < 1e-3


def test_torque_data_choices_and_records():
    base = dict(t_final=0.1, thetas=[LIGHT], actuator_tau=[0.02, 0.02])
    for choice, expect in (("applied", lambda r: r.u_applied), ("commanded", lambda r: r.u_commanded),
                           ("joint", lambda r: r.u_applied + r.disturbance)):
        ctl = UnfalsifiedController(EllipsoidEstimator.from_box(*physical_prior(), on_inconsistent="status"))
        res = simulate(Scenario(torque_data=choice, **base), ctl)
        np.testing.assert_allclose(res.torque_data, expect(res), atol=1e-12)
    t = res.t
    np.testing.assert_allclose(res.disturbance, np.c_[np.sin(20 * np.pi * t), 2 * np.sin(13 * np.pi * t)],
                               atol=1e-12)
    np.testing.assert_allclose(res.error, res.q_des - res.q)
    # the regressor acceleration is the true dynamics at the sample
    arm = TwoLinkArm()
    k = 57
    np.testing.assert_allclose(res.qdd[k], arm.forward_dynamics(LIGHT, res.q[k], res.qd[k],
                                                                 res.u_applied[k] + res.disturbance[k]))
    # first-order lag: u_a(0) = 0, then approaches u
    np.testing.assert_array_equal(res.u_applied[0], 0.0)


def test_blow_up_is_reported_not_nan():
    # 10x overestimated inertia on the light arm, 1 kHz: the sampled loop explodes at once
    res = simulate(Scenario(t_final=1.0, thetas=[LIGHT]), ComputedTorqueController(HEAVY))
    assert not res.stable
    assert "blow-up at t = " in res.message
    assert 0 < res.n_samples < 1000
    for arr in (res.q, res.qd, res.u_commanded, res.theta):
        assert np.isfinite(arr).all()
    with pytest.raises(SimulationError, match="blow-up"):
        res.raise_if_unstable()


def test_ellipsoid_paper_scenario_stays_in_compiled_code():
    """The 5 s scenario with the ellipsoid leaves the compiled loop only at events.

    (Its speed is measured by benchmarks/run.py, not asserted here: timings on a
    shared machine are noise.) The progress callback runs each time the loop
    returns to Python, so it counts the returns: a handful at most (measured:
    one, at the end; the load-switch resets are handled inside), not one per sample.
    """
    ctl = UnfalsifiedController(EllipsoidEstimator.from_box(*physical_prior(), on_inconsistent="status"))
    calls = []
    res = simulate(paper_scenario(), ctl, progress=lambda k, n: calls.append((k, n)))
    assert res.stable and res.n_samples == 5000
    assert calls[-1] == (5000, 5000)
    assert len(calls) <= 20, len(calls)
    calls = []
    simulate(Scenario(t_final=0.01), ctl, progress=lambda k, n: calls.append((k, n)))
    assert calls and calls[-1] == (10, 10)
    # the controller keeps the run's records
    assert ctl.falsification_times and ctl.n_falsified_samples > 0
