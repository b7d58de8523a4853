"""Behaviour of the unfalsified controller in the seed paper's scenario (SPEC §3, §4).

Measured figures (1 kHz, 4 RK4 substeps, dbar = (2, 4), lam = 20, delay 1 ms):

* LP Chebyshev centre, ideal actuator, applied torque: relative parameter error
  at the end of every 0.5 s segment 0.10 % ... 0.55 %; centre computations per
  segment 9 ... 47 (9 after a light -> heavy switch, ~46 after heavy -> light;
  15 in the first segment).
* Ellipsoid centre (min-volume), ideal: end-of-segment error 0.09 % ... 0.89 %;
  4 ... 15 centre computations per segment.
* Ellipsoid, 20 Hz / 5 Hz actuator, applied torque: stable, errors <= 0.43 % /
  1.34 %.
* Commanded torque with 20 Hz / 5 Hz actuators: the set is empty from the first
  samples on (thousands of empty-set samples reported), the fallback holds the
  arm, nothing diverges.
"""

import numpy as np
import pytest

from setmembership.control import KalmanEstimator, UnfalsifiedController, physical_prior
from setmembership.estimators.ellipsoid import EllipsoidEstimator
from setmembership.estimators.polytope import PolytopeEstimator
from setmembership.plants.two_link import TwoLinkArm
from setmembership.sets import Box
from setmembership.simulate import paper_scenario, simulate
from setmembership.status import Status

LO, UP = physical_prior()


def ellipsoid_controller(**kw):
    return UnfalsifiedController(EllipsoidEstimator.from_box(LO, UP, on_inconsistent="status"), **kw)


def polytope_controller(**kw):
    return UnfalsifiedController(PolytopeEstimator(Box(LO, UP), on_inconsistent="status"), **kw)


@pytest.fixture(scope="module")
def lp_ideal():
    return simulate(paper_scenario(), polytope_controller())


@pytest.fixture(scope="module")
def ell_ideal():
    return simulate(paper_scenario(), ellipsoid_controller())


def test_lp_centre_within_2_percent_each_segment(lp_ideal):
    res = lp_ideal
    assert res.stable, res.message
    segs = res.segments()
    assert len(segs) == 10
    for s in segs:
        assert s["final_error"] < 0.02, s
        assert 5 <= s["falsifications"] <= 60, s
        assert s["inconsistent"] == 0
    # the true parameter is never falsified: no empty set, estimates are square waves
    assert res.inconsistent_times.size == 0
    assert res.reset_times.tolist() == pytest.approx(list(0.5 * np.arange(1, 10)))
    # centre costs recorded for every falsification, with LP iterations
    cc = res.centre_costs
    assert cc["time"].size == res.falsification_times.size > 0
    assert (cc["iterations"] > 0).all() and (cc["wall_s"] > 0).all()


def test_lp_tie_break_keeps_torques_sane(lp_ideal):
    # without the tie-break a solver may return a vertex of Theta0 (theta = +-100);
    # the largest torque the heavy arm needs is ~1.7e3 N m, vertices would give ~1e4 and more
    assert np.abs(lp_ideal.u_commanded).max() < 2500
    assert (lp_ideal.theta >= LO - 1e-9).all() and (lp_ideal.theta <= UP + 1e-9).all()


def test_ellipsoid_centre_each_segment(ell_ideal):
    res = ell_ideal
    assert res.stable, res.message
    for s in res.segments():
        assert s["final_error"] < 0.015, s  # measured max 0.89 %
        assert 2 <= s["falsifications"] <= 25, s  # measured 4 ... 15
    # tracking after the first segment: RMS error ~1e-3 rad
    rms = np.array([s["rms_error"] for s in res.segments()[1:]])
    assert rms.max() < 0.01
    # per-sample work of the recursive estimator (paper: ~0.8 kflop per ms for the LP)
    assert np.nanmean(res.estimator_flops) < 500
    assert res.centre_costs["flops"].size == res.falsification_times.size


def test_unfalsified_tracks_better_than_slotine_li(ell_ideal):
    from setmembership.control import SlotineLiController

    sl = simulate(paper_scenario(), SlotineLiController())
    rms_unf = np.sqrt(np.mean(ell_ideal.error[500:] ** 2))
    rms_sl = np.sqrt(np.mean(sl.error[500:] ** 2))
    assert rms_unf < 0.1 * rms_sl
    # ... without larger torques (Fig. 4)
    assert np.abs(ell_ideal.u_commanded).max() <= np.abs(sl.u_commanded).max()


@pytest.mark.parametrize("hz, tol", [(20, 0.01), (5, 0.03)])
def test_lagging_actuators_applied_torque_stable(hz, tol):
    res = simulate(paper_scenario(actuator_hz=hz), ellipsoid_controller())
    assert res.stable, res.message
    assert res.inconsistent_times.size == 0
    for s in res.segments():
        assert s["final_error"] < tol, s


def test_lagging_actuator_applied_torque_lp_stable():
    sc = paper_scenario(actuator_hz=5, t_final=1.0)
    res = simulate(sc, polytope_controller())
    assert res.stable, res.message
    assert all(s["final_error"] < 0.03 for s in res.segments())


@pytest.mark.parametrize("hz", [20, 5])
def test_commanded_torque_reports_empty_set_and_does_not_diverge(hz):
    res = simulate(paper_scenario(actuator_hz=hz, torque_data="commanded"), ellipsoid_controller())
    assert res.stable, res.message
    # an empty set in every 0.5 s interval; after it the estimator gets no data
    # until the next reset (status -1), on the compiled path as on the Python one
    assert res.inconsistent_times.size >= 10
    assert "empty" in res.message
    assert (res.status == Status.INCONSISTENT).sum() >= 10
    assert (res.status == -1).sum() > 1000
    assert np.abs(res.q).max() < 20.0 and np.isfinite(res.u_commanded).all()
    # the fallback parameter is physical (the smallest-inertia point of the prior)
    assert TwoLinkArm.is_physical(res.theta[-1])


def test_commanded_torque_lp_and_nominal_fallback():
    sc = paper_scenario(actuator_hz=20, torque_data="commanded", t_final=1.0)
    res = simulate(sc, polytope_controller())
    assert res.stable and res.inconsistent_times.size > 0 and "empty" in res.message
    ctl = ellipsoid_controller(theta_fallback=TwoLinkArm.LIGHT_LOAD)
    res = simulate(paper_scenario(actuator_hz=20, torque_data="commanded"), ctl)
    assert res.stable
    assert np.sqrt(np.mean(res.error ** 2)) < 0.5  # measured 0.24 rad
    assert ctl.frozen or ctl.inconsistent_times


def test_kalman_certainty_equivalence_baseline():
    kf = KalmanEstimator.from_box(LO, UP, rows_per_sample=2)
    res = simulate(paper_scenario(t_final=1.0), UnfalsifiedController(kf, switching="every-sample"))
    assert res.stable, res.message
    for s in res.segments():
        assert s["final_error"] < 0.02, s  # measured 0.1 %


def test_auto_reset_detects_load_switch_from_data():
    # no commanded resets: the heavy load makes the light-load set empty; auto_reset restarts
    sc = paper_scenario(t_final=1.0)
    sc.reset_on_switch = False
    res = simulate(sc, ellipsoid_controller(auto_reset=True))
    assert res.stable, res.message
    assert res.reset_times.size == 0
    assert res.inconsistent_times.size >= 1
    assert 0.5 <= res.inconsistent_times[0] < 0.52
    assert res.segments()[-1]["final_error"] < 0.02


def test_python_api_falsify_and_switch_after_delay():
    arm = TwoLinkArm()
    ctl = ellipsoid_controller(delay=2e-3)
    ctl.restart()
    q, qd, qdd = np.array([0.4, 0.3]), np.array([0.5, -0.2]), np.array([3.0, -1.0])
    tau = arm.inverse_dynamics(TwoLinkArm.LIGHT_LOAD, q, qd, qdd)
    assert ctl.observe(0.0, q, qd, qdd, tau)  # theta0 = 0.5 is falsified by the light arm's data
    assert ctl.falsification_times == [0.0] and ctl.pending is not None
    np.testing.assert_array_equal(ctl.theta, 0.5)
    ctl.control(q, qd, q, qd, qdd, t=1e-3)
    np.testing.assert_array_equal(ctl.theta, 0.5)  # still in the computation delay
    ctl.control(q, qd, q, qd, qdd, t=2e-3)
    assert not np.allclose(ctl.theta, 0.5)
    assert not ctl.is_falsified(arm.regressor(q, qd, qdd), tau)
    ctl.reset(t=0.5)
    assert ctl.reset_times == [0.5]


def test_validation():
    est = EllipsoidEstimator.from_box(LO, UP)
    with pytest.raises(ValueError, match="dbar"):
        UnfalsifiedController(est, dbar=(2.0, -1.0))
    with pytest.raises(ValueError, match="theta0"):
        UnfalsifiedController(est, theta0=(0.0, 0.0, 0.0, 0.0))  # outside the physical prior box
    with pytest.raises(ValueError, match="switching"):
        UnfalsifiedController(est, switching="sometimes")
    with pytest.raises(ValueError, match="estimator"):
        UnfalsifiedController(object())
    with pytest.raises(ValueError, match="theta_fallback"):
        UnfalsifiedController(est, theta_fallback=(0.5, 0.5, 0.5, 0.5))  # not physical
