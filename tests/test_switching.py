"""The unfalsified switching rule is written once: the compiled loop and the Python API decide alike."""

import math

import numpy as np
import pytest

from setmembership.control import UnfalsifiedController, physical_prior
from setmembership.control import switching as sw
from setmembership.estimators.ellipsoid import EllipsoidEstimator
from setmembership.plants.two_link import TwoLinkArm
from setmembership.simulate import Scenario, paper_scenario, payload_drift_bound, payload_scenario, simulate

LO, UP = physical_prior()


def controller(**kw):
    return UnfalsifiedController(EllipsoidEstimator.from_box(LO, UP, on_inconsistent="status"), **kw)


def replay(res, ctl):
    """Drive ``ctl`` from Python (control, then observe) on the data of a compiled run; per-sample theta."""
    sc = res.scenario
    ts = sc.sample_time
    resets = set(int(k) for k in sc.switch_samples()) if sc.reset_on_switch else set()
    ctl.restart()
    thetas = np.empty_like(res.theta)
    fals = np.empty(res.n_samples, dtype=bool)
    arm = TwoLinkArm()
    for k in range(res.n_samples):
        t = k * ts
        if k in resets and 0 < k < sc.n_samples:
            ctl.reset(t)
        ctl.control(res.q[k], res.qd[k], res.q_des[k], res.q_des[k] * 0, res.q_des[k] * 0, t=t)
        thetas[k] = ctl.theta
        fals[k] = ctl.observe_rows(t, arm.regressor(res.q[k], res.qd[k], res.qdd[k]), res.torque_data[k])
    return thetas, fals


def early_jump_scenario(t_switch, me):
    """Light load, then payload ``me`` from ``t_switch`` on (no commanded reset): the set is still
    loose at the jump, so it is found a few samples late and the restart re-applies samples."""
    th = TwoLinkArm.payload_theta(me, me / 8)
    return Scenario(t_final=0.6, switch_times=[t_switch], thetas=[TwoLinkArm.LIGHT_LOAD, th], reset_on_switch=False)


@pytest.mark.parametrize("hz, torque, auto_reset, early", [(None, "applied", False, None),
                                                           (20, "commanded", False, None),
                                                           (None, "applied", True, None),
                                                           (None, "applied", True, (0.01, 20.0)),
                                                           (None, "applied", True, (0.1, 2.1))])
def test_compiled_and_python_paths_decide_identically(hz, torque, auto_reset, early):
    if early is None:
        sc = paper_scenario(actuator_hz=hz, torque_data=torque, t_final=1.2)
    else:
        sc = early_jump_scenario(*early)
    if auto_reset:
        sc.reset_on_switch = False
    compiled = controller(auto_reset=auto_reset)
    res = simulate(sc, compiled)
    assert res.stable, res.message
    if early is not None:
        # the re-application is exercised: without it the same run decides differently
        res0 = simulate(sc, controller(auto_reset=True, replay_samples=0))
        assert not np.array_equal(res0.theta, res.theta)
    python = controller(auto_reset=auto_reset)
    thetas, fals = replay(res, python)
    np.testing.assert_array_equal(fals, res.falsified)
    np.testing.assert_array_equal(thetas, res.theta)  # bit for bit: the same decisions, the same centres
    assert python.falsification_times == compiled.falsification_times
    assert python.inconsistent_times == compiled.inconsistent_times
    assert python.reset_times == compiled.reset_times
    assert python.frozen == compiled.frozen
    assert python.n_falsified_samples == compiled.n_falsified_samples == int(res.falsified.sum())
    np.testing.assert_array_equal(python.estimator.center, compiled.estimator.center)
    if torque == "commanded":
        assert compiled.inconsistent_times  # the empty-set path was exercised
    if auto_reset:
        assert compiled.inconsistent_times and not compiled.reset_times


@pytest.mark.parametrize("auto_reset, margin", [(False, 1.5), (True, 1.5), (True, 0.05)])
def test_compiled_and_python_paths_decide_identically_with_a_drift_bound(auto_reset, margin):
    """The slowly varying payload with a drifting ellipsoid: the drift step once per sample on both paths
    (a bound too small, margin 0.05, empties the set and exercises the restarts with their drift steps)."""
    sc = payload_scenario(actuator_hz=20, t_final=0.8)
    delta = payload_drift_bound(sc, margin=margin)

    def drifting(**kw):
        return UnfalsifiedController(EllipsoidEstimator.from_box(LO, UP, on_inconsistent="status", drift=delta),
                                     auto_reset=auto_reset, **kw)

    compiled = drifting()
    res = simulate(sc, compiled)
    assert res.stable, res.message
    python = drifting()
    thetas, fals = replay(res, python)
    np.testing.assert_array_equal(fals, res.falsified)
    np.testing.assert_array_equal(thetas, res.theta)
    assert python.falsification_times == compiled.falsification_times
    assert python.inconsistent_times == compiled.inconsistent_times
    np.testing.assert_array_equal(python.estimator.center, compiled.estimator.center)
    np.testing.assert_array_equal(python.estimator.ud, compiled.estimator.ud)
    if margin < 1:
        assert compiled.inconsistent_times  # the restarts were exercised, with re-applied samples:
        assert not np.array_equal(simulate(sc, drifting(replay_samples=0)).theta, res.theta)
    else:
        assert not compiled.inconsistent_times  # a valid bound never loses the moving parameter


def test_step_functions_delay_freeze_and_reset():
    s = sw.new_switch_state(np.zeros(2), capacity=4)
    f = s.flags[0]  # the named scalars, a record: the steps change s.flags in place
    fb = np.array([1.0, 1.0])
    # falsified, nothing pending: a centre is wanted and the falsification logged
    assert sw.after_data(s.pending_theta, f, s.fals_log, 0.0, True, False, False, False, fb) == sw.NEED_CENTRE
    assert sw.accept_centre(s.pending_theta, f, s.centre_log, 0.0, np.array([5.0, -5.0]), np.array([-1.0, -1.0]),
                            np.array([2.0, 2.0]), 0.002, 10.0, math.nan, -1.0, math.nan)
    # pending: further falsifications start nothing; not due yet at 1 ms
    assert sw.after_data(s.pending_theta, f, s.fals_log, 0.001, True, False, False, False, fb) == sw.NOTHING
    assert not sw.begin_sample(s.theta, s.pending_theta, f, 0.001)
    assert sw.begin_sample(s.theta, s.pending_theta, f, 0.002)
    np.testing.assert_array_equal(s.theta, [2.0, -1.0])  # clipped into the box
    # empty set: fallback at once, frozen until a reset
    assert sw.after_data(s.pending_theta, f, s.fals_log, 0.003, True, True, False, False, fb) == sw.FALLBACK
    assert s.flags["frozen"][0] and s.flags["pending"][0]
    assert sw.after_data(s.pending_theta, f, s.fals_log, 0.004, True, False, False, False, fb) == sw.NOTHING
    assert sw.begin_sample(s.theta, s.pending_theta, f, 0.004)
    np.testing.assert_array_equal(s.theta, fb)
    sw.reset_event(f, s.reset_log, 0.5)
    assert not s.flags["frozen"][0]
    assert s.fals_log[:s.flags["n_fals"][0], 0].tolist() == [0.0]
    assert s.reset_log[:s.flags["n_reset"][0]].tolist() == [0.5]
    assert s.flags["n_falsified"][0] == 0  # counted by sample_falsified, not by the decision
    # a non-finite centre is logged, not scheduled
    assert not sw.accept_centre(s.pending_theta, f, s.centre_log, 0.6, np.array([np.nan, 0.0]), -np.ones(2),
                                np.ones(2), 0.7, 0.0, 0.0, 0.0, 0.0)
    assert not s.flags["pending"][0] and s.centre_log[s.flags["n_centre"][0] - 1, 5] == 0.0
    # logs grow on the Python side
    big = sw.grow_switch_state(s, 100)
    assert big.incons_log.shape[0] >= 100 and big.fals_log[0, 0] == 0.0 and big.flags["n_reset"][0] == 1
