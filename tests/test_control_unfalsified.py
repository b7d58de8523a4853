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


def _jump_record(rng, n_before=40, n_hidden=3, n_after=5, tiny_before=0):
    """Strips of the light arm, then of the heavy arm: the first ``n_hidden`` heavy samples (and the
    last ``tiny_before`` light ones) have tiny regressors (consistent with anything), so the jump is
    found ``n_hidden`` samples late."""
    arm = TwoLinkArm()
    samples = []
    for k in range(n_before + n_hidden + n_after):
        th = TwoLinkArm.LIGHT_LOAD if k < n_before else TwoLinkArm.HEAVY_LOAD
        q, qd, qdd = rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2), rng.uniform(-20, 20, 2)
        if n_before - tiny_before <= k < n_before + n_hidden:
            qd, qdd = qd * 1e-3, qdd * 1e-3
        Phi = arm.regressor(q, qd, qdd)
        y = Phi @ th + rng.uniform(-1, 1, 2) * np.array([2.0, 4.0]) * 0.5
        samples.append((Phi, y, np.full(2, k * 1e-3)))
    return samples


def _expected_restart(ctl0, samples, k, window, row=0):
    """The restart at sample k written out with the estimator API: reset at theta, the offending
    row first, the sample's other row, then whole samples newest first until one misses the set."""
    from setmembership.estimators.base import reset_at

    est = ctl0.estimator.copy()
    reset_at(est, ctl0.theta, LO, UP)
    Phi, y, _ = samples[k]
    order = [row, 1 - row]
    st0 = est.update_batch(Phi[order], y[order], np.array([2.0, 4.0])[order])
    assert st0[0] != Status.INCONSISTENT
    n = 0
    for j in range(k - 1, max(-1, k - 1 - window), -1):
        trial = est.copy()
        st = trial.update_batch(samples[j][0], samples[j][1], np.array([2.0, 4.0]))
        if (st == Status.INCONSISTENT).any():
            break
        est = trial
        n += 1
    return est, n


@pytest.mark.parametrize("window", [0, 2, 100])
def test_auto_reset_restart_reapplies_the_recent_samples(window):
    rng = np.random.default_rng(11)
    samples = _jump_record(rng)
    ctl = ellipsoid_controller(auto_reset=True, replay_samples=window)
    ctl.restart()
    for k, (Phi, y, t) in enumerate(samples):
        before = (ctl.estimator.copy(), ctl.theta)
        st = ctl.feed(Phi, y, t)
        if Status.RESET in st:
            break
    else:
        pytest.fail("the jump was never found")
    assert k == 43  # found 3 samples late (the heavy samples 40-42 fit the light set)
    assert st[0] == Status.RESET  # the offending row is the first (taken first after the restart)
    ref_ctl = ellipsoid_controller(auto_reset=True)
    ref_ctl.estimator = before[0]
    ref_ctl.theta = before[1]
    expected, n_replayed = _expected_restart(ref_ctl, samples, k, window)
    np.testing.assert_array_equal(ctl.estimator.center, expected.center)
    np.testing.assert_array_equal(ctl.estimator.ud, expected.ud)
    assert n_replayed == min(window, 3) or (window == 100 and n_replayed >= 3)
    assert bool(expected.contains(TwoLinkArm.HEAVY_LOAD))
    assert ctl.inconsistent_times == [k * 1e-3]


def test_auto_reset_replay_never_crosses_a_reset_or_restart():
    from setmembership.control import switching as sw

    ctl = ellipsoid_controller(auto_reset=True)
    ctl.restart()
    f = ctl.state.flags[0]
    assert sw.replay_allowed(f, 0.0)
    ctl.reset(0.25)  # a commanded reset: samples before it are never re-applied
    assert not sw.replay_allowed(f, 0.249) and sw.replay_allowed(f, 0.25)
    samples = _jump_record(np.random.default_rng(11))
    for k, (Phi, y, t) in enumerate(samples):
        st = ctl.feed(Phi, y, t)
        if Status.RESET in st:
            break
    f = ctl.state.flags[0]
    assert f["replay_from"] == k * 1e-3  # the restart is the new floor
    assert not sw.replay_allowed(f, (k - 1) * 1e-3)
    with pytest.raises(ValueError, match="replay_samples"):
        ellipsoid_controller(auto_reset=True, replay_samples=-1)
    with pytest.raises(ValueError, match="replay_samples"):
        ellipsoid_controller(auto_reset=True, replay_samples=1.5)


def test_chebyshev_reference_options_and_companion_estimator():
    """centre="chebyshev": ties to the parameter in the loop, to the estimator's own default, or to a
    companion estimator's centre; the companion sees the same strips and is reset with the estimator."""
    from setmembership import Box, EllipsoidEstimator, PolytopeEstimator

    lo, up = physical_prior()
    seen = []

    class Recording(PolytopeEstimator):
        def chebyshev_center(self, reference=None):
            seen.append(None if reference is None else np.array(reference))
            return super().chebyshev_center(reference=reference)

    rng = np.random.default_rng(1)
    Phi, y = rng.normal(size=(2, 4)), rng.normal(size=2)
    for reference in ("theta", "own", "companion"):
        comp = EllipsoidEstimator.from_box(lo, up, on_inconsistent="status") if reference == "companion" else None
        ctl = UnfalsifiedController(Recording(Box(lo, up), on_inconsistent="status"), centre="chebyshev",
                                    reference=comp if comp is not None else reference)
        ctl.feed(Phi, y, np.zeros(2))
        seen.clear()
        ctl.compute_centre(0.0, 0.001)
        if reference == "theta":
            np.testing.assert_array_equal(seen[0], ctl.theta)
        elif reference == "own":
            assert seen[0] is None
        else:
            assert sum(comp.counts.values()) == 2  # the same strips
            np.testing.assert_array_equal(seen[0], comp.center)
            before = comp.center
            ctl.reset(0.5)
            assert not np.array_equal(comp.center, before)  # restarted with the estimator
            assert "reference=EllipsoidEstimator" in repr(ctl)
    est = PolytopeEstimator(Box(lo, up))
    with pytest.raises(ValueError, match="reference"):
        UnfalsifiedController(est, reference="ellipsoid")
    with pytest.raises(ValueError, match="reference"):
        UnfalsifiedController(est, reference=est)
    with pytest.raises(ValueError, match="auto_reset"):
        UnfalsifiedController(est, reference=EllipsoidEstimator.from_box(lo, up), auto_reset=True)
    with pytest.raises(ValueError, match="parameters"):
        UnfalsifiedController(est, reference=EllipsoidEstimator.from_box([0.0] * 3, [1.0] * 3))
