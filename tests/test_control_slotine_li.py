import numpy as np
import pytest

from setmembership.control.slotine_li import SlotineLiController
from setmembership.simulate import paper_scenario, simulate

from reference import ref_slotine_li

RNG = np.random.default_rng(4)


def test_matches_numpy_reference():
    ctl = SlotineLiController(kd=(100.0, 80.0), lam=(20.0, 15.0))
    for _ in range(200):
        ctl.theta[:] = RNG.uniform(-5, 30, 4)
        q, qd, qdes, qddes, qdddes = (RNG.uniform(-3, 3, 2) for _ in range(5))
        u, thdot = ctl.control(q, qd, qdes, qddes, qdddes)
        u_ref, thdot_ref = ref_slotine_li(ctl.theta, q, qd, qdes, qddes, qdddes, ctl.lam, ctl.kd, ctl.gamma)
        np.testing.assert_allclose(u, u_ref, rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(thdot, thdot_ref, rtol=1e-11, atol=1e-9)


def test_step_and_reset():
    ctl = SlotineLiController()
    np.testing.assert_array_equal(ctl.theta, 0.5)
    args = [RNG.uniform(-1, 1, 2) for _ in range(5)]
    u0, thdot = ctl.control(*args)
    u = ctl.step(*args, dt=1e-3)
    np.testing.assert_allclose(u, u0)
    np.testing.assert_allclose(ctl.theta, 0.5 + 1e-3 * thdot)
    ctl.reset()
    np.testing.assert_array_equal(ctl.theta, 0.5)
    with pytest.raises(ValueError, match="gamma"):
        SlotineLiController(gamma=(0.1, -0.1, 0.1, 0.1))


def test_paper_ideal_actuator_never_within_2_percent():
    # SPEC §4 / Fig. 5: the Slotine-Li estimates are sluggish and never reach the true parameters.
    # Measured: relative error at the end of the segments 0.64 ... 2.7, never below 0.6.
    res = simulate(paper_scenario(), SlotineLiController())
    assert res.stable, res.message
    rel = res.relative_parameter_error()
    for a, b in res.scenario.segment_bounds():
        assert rel[a:b].min() > 0.02
    assert min(s["final_error"] for s in res.segments()) > 0.3


def test_paper_actuators():
    # 20 Hz: stable (paper Fig. 4 shows it); 5 Hz: unstable, as the paper reports.
    res20 = simulate(paper_scenario(actuator_hz=20), SlotineLiController())
    assert res20.stable, res20.message
    assert np.isfinite(res20.q).all()
    res5 = simulate(paper_scenario(actuator_hz=5), SlotineLiController())
    assert not res5.stable
    assert "blow-up" in res5.message and "t = " in res5.message
    assert res5.n_samples < 1000  # measured: blows up at t = 0.138 s
    assert np.isfinite(res5.q).all() and np.isfinite(res5.u_commanded).all()
