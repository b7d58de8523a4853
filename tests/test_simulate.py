import math

import numpy as np
import pytest

from setmembership.control import ComputedTorqueController, UnfalsifiedController, physical_prior
from setmembership.estimators.ellipsoid import EllipsoidEstimator
from setmembership.estimators.parallelotope import ParallelotopeEstimator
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


# --- one loop for every mechanical plant -------------------------------------------------------

from setmembership.control import SlotineLiController  # noqa: E402
from setmembership.control.computed_torque import computed_torque  # noqa: E402
from setmembership.plants.single_link import SingleLink  # noqa: E402
from setmembership.simulate import compiled_plant  # noqa: E402


def test_computed_torque_is_regressor_times_theta():
    arm = TwoLinkArm()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd, qdes, qddes, qdddes = rng.normal(size=(5, 2))
        u = computed_torque(HEAVY, q, qd, qdes, qddes, qdddes, 20.0)
        v = qdddes + 40.0 * (qddes - qd) + 400.0 * (qdes - q)
        np.testing.assert_allclose(u, arm.regressor(q, qd, v) @ HEAVY, rtol=1e-12, atol=1e-9)
        # any plant through its regressor (a subclass is not compiled in: the generic path)
        np.testing.assert_allclose(computed_torque(HEAVY, q, qd, qdes, qddes, qdddes, 20.0, plant=SingleLinkPair()),
                                   u, rtol=1e-12, atol=1e-9)


class SingleLinkPair(TwoLinkArm):
    """The two-link arm seen as a user's plant (not compiled into the loop)."""


def single_link_scenario(plant=None):
    link = SingleLink() if plant is None else plant
    th = link.theta_from_physical(mass=1.5, com_distance=0.4, inertia_com=0.02, viscous=0.3, coulomb=0.5)
    heavy = link.payload_theta(mass=4.0, com_distance=0.45, inertia_com=0.05, viscous=0.3, coulomb=0.5)
    return Scenario(plant=link, t_final=1.0, switch_times=[0.5], thetas=[th, heavy], disturbance_amplitude=0.2,
                    disturbance_frequency=7.0)


@pytest.mark.long
def test_single_link_closed_loop_compiled_and_python_loops_agree():
    sc = single_link_scenario()
    assert compiled_plant(sc.plant) and sc.q0.shape == (1,)
    lo, up = SingleLink.physical_prior_box(bound=20.0, min_inertia=0.01)
    ctl = UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), dbar=[0.4],
                                plant=sc.plant, prior_box=(lo, up))
    res = simulate(sc, ctl)
    assert res.stable, res.message
    assert res.q.shape == (1000, 1) and res.theta.shape == (1000, 4)
    assert res.falsification_times.size > 0 and res.inconsistent_times.size == 0
    assert np.abs(res.error[300:]).max() < 0.05
    floor = simulate(sc, ComputedTorqueController(None, plant=sc.plant))
    np.testing.assert_array_equal(floor.theta, floor.theta_true)  # the oracle follows the switch
    assert np.abs(floor.error[300:]).max() < 0.01

    class UserLink(SingleLink):
        """Not compiled in: the loop with Python around the dynamics."""

    sc2 = single_link_scenario(plant=UserLink())
    assert not compiled_plant(sc2.plant)
    ctl2 = UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), dbar=[0.4],
                                 plant=sc2.plant, prior_box=(lo, up))
    res2 = simulate(sc2, ctl2)
    assert res2.stable
    # same decisions, the same run up to the rounding of numpy's RK4 against the compiled one
    assert abs(res2.falsification_times.size - res.falsification_times.size) <= 2
    np.testing.assert_allclose(res2.q, res.q, atol=1e-6)


def test_two_link_arm_python_loop_matches_compiled_loop():
    sc = paper_scenario(t_final=0.6)
    a = simulate(sc, ComputedTorqueController(None))
    sc2 = paper_scenario(t_final=0.6)
    sc2.plant = SingleLinkPair()
    b = simulate(sc2, ComputedTorqueController(None, plant=sc2.plant))
    assert a.stable and b.stable
    np.testing.assert_allclose(b.q, a.q, atol=1e-9)
    np.testing.assert_allclose(b.u_commanded, a.u_commanded, rtol=1e-9, atol=1e-6)


def test_generic_scenario_validation():
    link = SingleLink()
    th = link.theta_from_physical(1.0, 0.3)
    with pytest.raises(ValueError, match="q0"):
        Scenario(plant=link, thetas=[th], q0=[0.0, 0.0])
    with pytest.raises(ValueError, match="thetas"):
        Scenario(plant=link)
    with pytest.raises(ValueError, match="payloads"):
        Scenario(plant=link, switch_times=[0.5], payloads=[{"mass": 1.0, "com_distance": 0.3}])
    with pytest.raises(ValueError, match="plant"):
        Scenario(plant=object())
    sc = Scenario(plant=link, switch_times=[0.5], payloads=[(1.0, 0.3), {"mass": 2.0, "com_distance": 0.3}])
    np.testing.assert_allclose(sc.thetas[1], link.theta_from_physical(2.0, 0.3))
    # Slotine-Li needs the optional Slotine-Li regressor, which the single link does not have
    with pytest.raises(ValueError, match="Slotine-Li regressor"):
        simulate(sc, SlotineLiController())
    # a controller built for another plant is refused
    with pytest.raises(ValueError, match="controller"):
        simulate(sc, UnfalsifiedController(EllipsoidEstimator.from_box(*physical_prior())))
    with pytest.raises(ValueError, match="dbar"):
        UnfalsifiedController(EllipsoidEstimator.from_box(*link.physical_prior_box()), plant=link)


def test_compiled_loop_counts_the_ellipsoid_statuses_and_applies_its_drift():
    from setmembership import EllipsoidEstimator, Status
    from setmembership.control import UnfalsifiedController, physical_prior
    from setmembership.simulate import paper_scenario, simulate

    lo, up = physical_prior()
    sc = paper_scenario(t_final=1.0)
    plain = EllipsoidEstimator.from_box(lo, up, on_inconsistent="status")
    res = simulate(sc, UnfalsifiedController(plain))
    fed = res.status[res.status >= 0]
    assert sum(plain.counts.values()) == fed.size > 0
    assert plain.counts[Status.UPDATED] == int((fed == Status.UPDATED).sum())
    # the same run with a drift option: the compiled loop grows the set before every sample
    drifting = EllipsoidEstimator.from_box(lo, up, on_inconsistent="status", drift=1e-3)
    res_d = simulate(sc, UnfalsifiedController(drifting))
    assert res_d.stable
    assert not np.array_equal(res_d.theta, res.theta)
    assert drifting.log_volume() > plain.log_volume()


def test_paper_scenario_without_known_switch_times_tracks():
    """Not told when the load switches: a jump empties the set, the estimator restarts (auto_reset)."""
    from setmembership import EllipsoidEstimator
    from setmembership.control import UnfalsifiedController, physical_prior
    from setmembership.simulate import paper_scenario, simulate

    lo, up = physical_prior()
    sc = paper_scenario(t_final=2.0)
    sc.reset_on_switch = False
    res = simulate(sc, UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"),
                                             auto_reset=True))
    assert res.stable
    assert len(res.inconsistent_times) == 3  # one empty set per switch (at 0.5, 1.0, 1.5 s), each found
    assert all(any(0 <= t - s < 0.1 for t in res.inconsistent_times) for s in (0.5, 1.0, 1.5))
    after = res.t >= 1.0
    assert np.degrees(np.abs(res.error[after]).max()) < 5.0


def test_exact_recursive_polytope_in_the_loop_decides_like_the_all_strips_lp():
    """The paper's scenario with the exact recursive polytope's Chebyshev centre: the same
    falsifications, at the same samples, and the parameters in the loop of the LP over all strips
    (to the LPs' tolerance: the two LPs are posed over different rows of the same set)."""
    from setmembership import Box, ExactPolytopeEstimator, PolytopeEstimator

    lo, up = physical_prior()
    sc = paper_scenario(actuator_hz=20, t_final=1.0)
    runs = [simulate(sc, UnfalsifiedController(cls(Box(lo, up), on_inconsistent="status")))
            for cls in (PolytopeEstimator, ExactPolytopeEstimator)]
    assert all(r.stable for r in runs)
    np.testing.assert_array_equal(runs[0].falsification_times, runs[1].falsification_times)
    np.testing.assert_allclose(runs[0].theta, runs[1].theta, rtol=1e-4, atol=1e-4)


def test_payload_scenario_and_its_drift_bound():
    from setmembership import EllipsoidEstimator, config
    from setmembership.control import UnfalsifiedController, physical_prior
    from setmembership.plants.two_link import TwoLinkArm
    from setmembership.simulate import payload_drift_bound, payload_profile, payload_scenario, simulate

    sc = payload_scenario(actuator_hz=20, t_final=1.5)
    assert sc.n_samples == 1500 and sc.thetas.shape == (1500, 4) and not sc.reset_on_switch
    me, rate = payload_profile(sc.sample_time * np.arange(sc.n_samples))
    np.testing.assert_allclose(sc.thetas[700], TwoLinkArm.payload_theta(me[700], 0.125 * me[700]))
    np.testing.assert_allclose(sc.theta_true(0.7), sc.thetas[700])
    assert rate == pytest.approx(18.0 / 5.0 + 2.0 * np.pi)
    # the parameter map is linear in the mass: the bound is |dtheta/dme| max|dme/dt| Ts (sampled), times the margin
    dth = TwoLinkArm.payload_theta(1.0, 0.125) - TwoLinkArm.payload_theta(0.0, 0.0)
    delta = payload_drift_bound(sc)
    assert np.all(delta <= config.PAYLOAD_DRIFT_MARGIN * np.abs(dth) * rate * sc.sample_time * (1 + 1e-9))
    assert np.all(delta >= 0.9 * config.PAYLOAD_DRIFT_MARGIN * np.abs(dth) * rate * sc.sample_time)
    # with it the ellipsoid never loses the moving true parameter; without it the set empties
    lo, up = physical_prior()
    est = EllipsoidEstimator.from_box(lo, up, on_inconsistent="status", drift=delta)
    res = simulate(sc, UnfalsifiedController(est))
    assert res.stable and res.inconsistent_times.size == 0
    assert est.contains(sc.thetas[-1])
    res0 = simulate(sc, UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"),
                                              auto_reset=True))
    assert res0.inconsistent_times.size > 0
    with pytest.raises(ValueError, match="profile"):
        payload_scenario(t_final=0.1, profile=lambda t: (np.full(t.shape, -1.0), 0.0))
    with pytest.raises(ValueError, match="profile"):
        payload_scenario(t_final=0.1, profile=lambda t: (np.full(t.shape, np.nan), 0.0))


def test_ellipsoidal_drift_bound_in_the_closed_loop():
    """An ellipsoid with an ellipsoidal drift bound runs through its own update calls (the
    compiled loop's drift step is the box's): the same loop, the set tracks the payload."""
    from setmembership.sets import Ellipsoid
    from setmembership.status import Status
    from setmembership.simulate import payload_drift_bound, payload_scenario, simulate

    sc = payload_scenario(t_final=0.4)
    d = payload_drift_bound(sc)
    lo, up = physical_prior()
    # the smallest ellipsoid around the drift box: axes 2 d
    est = EllipsoidEstimator.from_box(lo, up, on_inconsistent="status", drift=Ellipsoid(np.zeros(4), np.diag(4 * d**2)))
    res = simulate(sc, UnfalsifiedController(est, auto_reset=True))
    assert res.stable
    assert len(res.falsification_times) > 0
    assert len(res.inconsistent_times) == 0
    assert est.counts[Status.UPDATED] > 0
    # the truth at the end is inside the tracked set
    assert est.contains(sc.thetas[-1])


class _PythonPathParallelotope(ParallelotopeEstimator):
    """A subclass is not compiled into the loop: the controller's Python path (external mode)."""


def _narrow_two_link_prior(sc, margin=5.0):
    # the paper's prior box centre (about (50, 50, 0, 0)) is no arm: a parallelotope's first centre
    # there blows the loop up within 2 ms, so a box of +-margin around the scenario's parameters
    lo = np.maximum(sc.thetas.min(axis=0) - margin, [0.2, 0.1, -np.inf, -np.inf])
    return lo, sc.thetas.max(axis=0) + margin


@pytest.mark.parametrize("drift", [None, 1e-4])
def test_parallelotope_in_the_compiled_loop_matches_its_python_path_bit_for_bit(drift):
    """The parallelotope's update and centre inside the compiled loop give exactly the run of the
    controller's Python path (strips fed by update_batch at each falsification, est.center)."""
    from setmembership.simulate import _MODE_EXTERNAL, _MODE_PARALLELOTOPE, _controller_setup

    sc = paper_scenario(t_final=1.5)
    lo, up = _narrow_two_link_prior(sc)
    runs, ests = [], []
    for cls, mode in ((ParallelotopeEstimator, _MODE_PARALLELOTOPE), (_PythonPathParallelotope, _MODE_EXTERNAL)):
        est = cls.from_box(lo, up, on_inconsistent="status", drift=drift)
        ctl = UnfalsifiedController(est, prior_box=(lo, up))
        assert _controller_setup(ctl, sc)[2].mode == mode
        runs.append(simulate(sc, ctl))
        ests.append(est)
    a, b = runs
    assert a.stable and b.stable and a.falsification_times.size > 5
    for key in ("theta", "q", "qd", "u_commanded", "torque_data", "falsification_times", "reset_times"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    # the compiled loop counted its statuses into the estimator; the centres are the estimator's own
    assert sum(ests[0].counts.values()) == int((a.status >= 0).sum())
    assert np.isfinite(a.estimator_flops).all() and np.isnan(b.estimator_flops).all()
    # the centre kernel against numpy's solve of R c = (l + h) / 2
    est = ests[0]
    lo_, hi_ = est.bounds
    np.testing.assert_allclose(est.center, np.linalg.solve(est.rows, 0.5 * lo_ + 0.5 * hi_), rtol=1e-10, atol=1e-12)
