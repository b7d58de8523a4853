"""Robot arms from URDF in closed loop (Pinocchio): UR5, Panda, the robot command, its docs table."""

import json
import os

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytest.importorskip("setmembership.plants.urdf")

from setmembership.control import ComputedTorqueController, UnfalsifiedController  # noqa: E402
from setmembership.estimators.ellipsoid import EllipsoidEstimator  # noqa: E402
from setmembership.plants.urdf import URDFArm  # noqa: E402
from setmembership.simulate import compiled_plant, simulate  # noqa: E402

try:
    URDFArm.from_example("ur5")
    HAVE_EXAMPLES = True
except ImportError:  # example-robot-data not installed
    HAVE_EXAMPLES = False
needs_examples = pytest.mark.skipif(not HAVE_EXAMPLES, reason="needs example-robot-data")

DOCS_RESULTS = os.path.join(os.path.dirname(__file__), os.pardir, "docs", "_generated", "robot")


@pytest.fixture(scope="module")
def ur5():
    return URDFArm.from_example("ur5")


@needs_examples
def test_base_parameter_reduction_is_deterministic(ur5):
    # pin.randomConfiguration ignores seeds: 20 builds gave two different column sets before
    cols = {tuple(URDFArm.from_example("ur5").base_columns) for _ in range(20)}
    assert cols == {tuple(ur5.base_columns)}
    assert ur5.n_params == 36
    other = URDFArm.from_example("ur5", seed=7)
    assert other.n_params == 36  # another seed, the same rank


@needs_examples
def test_payload_becomes_base_parameters_and_aba_is_the_truth(ur5):
    th = ur5.payload_theta(5.0, [0.0, 0.0, 0.05], np.diag([0.01, 0.01, 0.02]))
    assert not np.allclose(th, ur5.theta)
    loaded = ur5.with_payload(5.0, [0.0, 0.0, 0.05], np.diag([0.01, 0.01, 0.02]))
    np.testing.assert_array_equal(loaded.theta, th)
    rng = np.random.default_rng(0)
    f = ur5.dynamics_function(th)
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2, 2, 6), rng.normal(size=6), rng.normal(size=6)
        tau = pin.rnea(loaded.model, loaded.data, q, qd, qdd)
        np.testing.assert_allclose(ur5.regressor(q, qd, qdd) @ th, tau, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(f(q, qd, tau), qdd, rtol=1e-7, atol=1e-7)
        # the regressor-built dynamics of the same parameter agrees with aba
        np.testing.assert_allclose(ur5.forward_dynamics(th, q, qd, tau), qdd, rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="mass"):
        ur5.payload_theta(-1.0)
    with pytest.raises(ValueError, match="inertia"):
        ur5.payload_theta(1.0, inertia=-np.eye(3))
    with pytest.raises(ValueError, match="name"):
        URDFArm.from_example("r2d2")


def _unfalsified(arm, sc, estimator):
    from setmembership.robot import robot_controllers

    return robot_controllers(arm, sc)[estimator]


@needs_examples
@pytest.mark.parametrize("estimator", ["ellipsoid", "validated"])
def test_ur5_load_switching_is_stable(ur5, estimator):
    from setmembership.robot import robot_scenario

    sc = robot_scenario(ur5, t_final=0.7)
    assert not compiled_plant(sc.plant)
    ctl = _unfalsified(ur5, sc, estimator)
    res = simulate(sc, ctl)
    assert res.stable, res.message
    assert res.q.shape == (700, 6) and res.theta.shape == (700, 36)
    segs = res.segments()
    assert segs[0]["falsifications"] == 0  # it starts at the URDF's (true, unloaded) parameters
    assert segs[1]["falsifications"] > 0  # the 5 kg payload falsifies them
    assert res.inconsistent_times.size == 0  # the true parameter is never falsified
    assert np.abs(res.error).max() < 0.05  # rad; measured 0.004 (validated) and 0.006 (ellipsoid)
    floor = simulate(sc, ComputedTorqueController(None, plant=ur5))
    assert np.abs(floor.error[50:]).max() < np.abs(res.error[500:]).max()


@needs_examples
def test_panda_seven_dof_closed_loop():
    panda = URDFArm.from_example("panda")
    assert panda.n_dof == 7 and panda.model.nq == 7
    from setmembership.robot import robot_scenario

    sc = robot_scenario(panda, t_final=0.6)
    lo, up = panda.physical_prior_box()
    ctl = UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"),
                                dbar=2 * sc.disturbance_amplitude, plant=panda, prior_box=(lo, up))
    res = simulate(sc, ctl)
    assert res.stable, res.message
    assert res.falsification_times.size > 0 and res.inconsistent_times.size == 0
    assert np.abs(res.error).max() < 0.05


@needs_examples
def test_robot_command_writes_table_and_metrics(tmp_path):
    from setmembership.cli import main
    from setmembership.robot import render_table

    out = tmp_path / "robot"
    assert main(["robot", "ur5", "--out", str(out), "--t-final", "0.55", "--lp-t-final", "0.52", "--no-progress",
                 "--no-figures"]) == 0
    m = json.loads((out / "robot_metrics.json").read_text())
    assert [r["controller"] for r in m["runs"]] == ["ellipsoid", "validated", "lp", "true-parameter"]
    assert m["n_params"] == 36 and all(r["stable"] for r in m["runs"])
    assert (out / "robot_table.md").read_text() == render_table(m)
    lp = m["runs"][2]
    assert lp["shortened"] and lp["compute_ms_per_falsification"] > 0 and lp["real_time_factor"] > 0
    # the slowly varying payload experiment, over the same horizon by default
    pay = m["payload"]
    assert [r["controller"] for r in pay["runs"]] == ["ellipsoid-drift", "ellipsoid-auto-reset", "true-parameter"]
    assert all(r["stable"] and r["t_final"] == 0.55 for r in pay["runs"])
    assert pay["runs"][0]["empty_set_samples"] == 0  # the drift bound holds the moving true parameter
    assert "Slowly varying payload" in (out / "robot_table.md").read_text()


@needs_examples
def test_robot_payload_scenario_moves_the_base_parameters(ur5):
    from setmembership.robot import robot_payload_controllers, robot_payload_scenario
    from setmembership.simulate import payload_drift_bound

    sc = robot_payload_scenario(ur5, t_final=0.2, payload=2.0, wobble=0.1, frequency=1.0)
    assert sc.thetas.shape == (200, 36) and not sc.reset_on_switch
    t = 0.15
    mass = 2.0 * (t / 0.2 + 0.1 * np.sin(2 * np.pi * t))
    np.testing.assert_allclose(sc.thetas[150], ur5.payload_theta(mass, [0.0, 0.0, 0.05]), rtol=1e-12, atol=1e-12)
    delta = payload_drift_bound(sc)
    assert delta.shape == (36,) and delta.max() > 0 and np.all(delta >= 0)
    ctls = robot_payload_controllers(ur5, sc)
    np.testing.assert_array_equal(ctls["ellipsoid-drift"].estimator.drift, delta)
    assert ctls["ellipsoid-auto-reset"].auto_reset and ctls["ellipsoid-auto-reset"].estimator.drift is None


def test_docs_table_is_the_commands_output():
    """docs/robots.md includes robot_table.md, written by `setmembership robot ur5 --out docs/_generated/robot`."""
    from setmembership.robot import render_table

    path = os.path.join(DOCS_RESULTS, "robot_metrics.json")
    if not os.path.exists(path):
        pytest.skip("docs/robot_results not generated")
    with open(path) as fh:
        m = json.load(fh)
    with open(os.path.join(DOCS_RESULTS, "robot_table.md")) as fh:
        assert fh.read() == render_table(m)
    assert m["robot"] == "ur5" and m["n_params"] == 36
