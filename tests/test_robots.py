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
    from setmembership.experiments.robot import robot_controllers

    return robot_controllers(arm, sc)[estimator]


@needs_examples
@pytest.mark.parametrize("estimator", ["ellipsoid", "validated"])
def test_ur5_load_switching_is_stable(ur5, estimator):
    from setmembership.experiments.robot import robot_scenario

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
    from setmembership.experiments.robot import robot_scenario

    sc = robot_scenario(panda, t_final=0.6)
    lo, up = panda.physical_prior_box()
    ctl = UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"),
                                dbar=2 * sc.disturbance_amplitude, plant=panda, prior_box=(lo, up))
    res = simulate(sc, ctl)
    assert res.stable, res.message
    assert res.falsification_times.size > 0 and res.inconsistent_times.size == 0
    assert np.abs(res.error).max() < 0.05


@needs_examples
def test_robot_command_multi_trial_run_on_the_ur5(tmp_path):
    from setmembership.cli import main
    from setmembership.experiments.robot import render_table

    out = tmp_path / "robot"
    assert main(["robot", "ur5", "--out", str(out), "--trials", "2", "--t-final", "0.6", "--slow-t-final", "0.52",
                 "--controllers", "parallelotope,validated,lp-rls,true-parameter,parallelotope-payload-drift",
                 "--payload", "4", "--prior", "1,0.5", "--seed", "3", "--workers", "1", "--no-progress"]) == 0
    m = json.loads((out / "robot_metrics.json").read_text())
    assert m["n_params"] == 36 and m["trials"] == 2 and m["seed"] == 3 and m["prior"] == [1.0, 0.5]
    assert (out / "robot_table.md").read_text() == render_table(m)
    runs = m["switch"]["runs"]
    assert [r["controller"] for r in runs] == (["parallelotope"] * 2 + ["validated"] * 2 + ["lp-rls"] * 2
                                               + ["true-parameter"] * 2)
    assert all(r["stable"] and r["empty_set_samples"] == 0 for r in runs)
    assert {r["t_final"] for r in runs if r["controller"] == "validated"} == {0.52}  # the slow ones are shorter
    assert {r["t_final"] for r in runs if r["controller"] == "lp-rls"} == {0.6}  # lp-rls is not a slow one
    assert all(r["tracks"] for r in runs if r["controller"] == "lp-rls")
    assert runs[1]["perturbation"]["payload"] != 4.0 and runs[0]["perturbation"]["payload"] == 4.0
    par = m["switch"]["summary"]["parallelotope"]
    assert par["real_time_factor"]["median"] > 0 and par["falsifications"]["min"] > 0
    assert "compiled updates and centres replayed" in m["switch"]["compute_kind"]["parallelotope"]
    assert [r["controller"] for r in m["ramp"]["runs"]] == ["parallelotope-payload-drift"] * 2 + ["true-parameter"] * 2
    for f in ("robot_tracking.png", "robot_falsifications.png", "robot_boxplots.png", "robot_payload.png"):
        assert (out / f).is_file() and f in m["files"]


@needs_examples
def test_z1_floor_tracks_with_its_scaled_disturbance():
    """The Z1 had no settings of its own: 0.5 N m on joints of 3e-4 kg m^2 made even the true parameter
    miss by 350 mrad (611 before). Its disturbance is now scaled to its joints' inertias."""
    from setmembership.experiments.robot import GENERIC_DISTURBANCE_ACCELERATION, _config, robot_scenario

    z1 = URDFArm.from_example("z1")
    cfg = _config(z1, None)
    assert np.all(np.asarray(cfg["disturbance"]) < 0.5) and GENERIC_DISTURBANCE_ACCELERATION > 0
    lo, hi = z1.model.lowerPositionLimit[:z1.n_dof], z1.model.upperPositionLimit[:z1.n_dof]
    q0 = np.asarray(cfg["offset"])
    assert np.all(q0 >= lo) and np.all(q0 + 0.6 <= hi)  # the swing stays inside the joint limits
    sc = robot_scenario(z1, t_final=0.7)
    res = simulate(sc, ComputedTorqueController(None, plant=z1))
    assert res.stable and np.abs(res.error[res.t >= 0.5]).max() < 0.02  # rad; measured 5.5 mrad over 2 s


@needs_examples
def test_robot_payload_scenario_moves_the_base_parameters(ur5):
    from setmembership.experiments.robot import robot_payload_controllers, robot_payload_scenario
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
    # the drift set shaped like the payload holds every true step, and is thin across the payload's direction
    from setmembership.experiments.robot import payload_direction_drift

    W = payload_direction_drift(sc).shape
    steps = np.diff(sc.thetas, axis=0)
    assert np.all(np.einsum("ij,ij->i", steps, np.linalg.solve(W, steps.T).T) <= 1.0)
    ev = np.linalg.eigvalsh(W)
    assert ev[-1] > 1e10 * ev[0]
    assert ctls["parallelotope-payload-drift"].estimator.drift.shape.shape == (36, 36)


@pytest.mark.parametrize("robot, n_params", [("ur5", 36), ("panda", 43)])
def test_docs_tables_are_the_commands_output(robot, n_params):
    """docs/robots.md includes robot_table.md of `setmembership robot ROBOT --out docs/_generated/robot/ROBOT`."""
    from setmembership.experiments.robot import render_table, summarize

    for sub in (robot, robot + "_slow"):
        path = os.path.join(DOCS_RESULTS, sub, "robot_metrics.json")
        if not os.path.exists(path):
            pytest.skip(f"docs/_generated/robot/{sub} not generated")
        with open(path) as fh:
            m = json.load(fh)
        with open(os.path.join(DOCS_RESULTS, sub, "robot_table.md")) as fh:
            assert fh.read() == render_table(m)
        assert m["robot"] == robot and m["n_params"] == n_params
        for prof in ("switch", "ramp"):
            if m.get(prof):  # the medians are those of the per-run numbers kept in the JSON
                assert summarize(m[prof]["runs"]) == m[prof]["summary"]


@needs_examples
def test_payload_directions_span_the_payload_and_shape_the_prior(ur5):
    """theta(payload) = theta_0 + G pi exactly, and the payload-shaped covariance is large only along G."""
    from setmembership.experiments.robot import payload_covariance, payload_directions

    G = payload_directions(ur5)
    assert G.shape == (36, 10) and np.linalg.matrix_rank(G) == 10
    com = np.array([0.01, -0.02, 0.05])
    pi = 4.0 * np.r_[1.0, com, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    pi[4:] = 4.0 * np.array([com[1] ** 2 + com[2] ** 2, -com[0] * com[1], com[0] ** 2 + com[2] ** 2,
                             -com[0] * com[2], -com[1] * com[2], com[0] ** 2 + com[1] ** 2])
    d = ur5.payload_theta(4.0, com) - ur5.payload_theta(0.0)
    np.testing.assert_allclose(G @ pi, d, atol=1e-12)
    P = payload_covariance(ur5, 10.0, reach=0.1, across=1e-3)
    ev = np.linalg.eigvalsh(P)
    assert ev[:26] == pytest.approx(1e-6, rel=1e-6) and ev[-1] > 10.0  # 26 = 36 - 10 directions at across^2
    for bad in (dict(mass=0.0), dict(mass=1.0, reach=-1.0), dict(mass=1.0, across=np.nan)):
        with pytest.raises(ValueError, match="positive"):
            payload_covariance(ur5, **bad)


def test_payload_directions_of_the_two_link_arm():
    from setmembership.plants.two_link import TwoLinkArm
    from setmembership.experiments.robot import payload_directions

    arm = TwoLinkArm()
    G = payload_directions(arm)
    np.testing.assert_allclose(G @ [18.0, 2.0], arm.payload_theta(20.0, 2.25) - arm.payload_theta(2.0, 0.25),
                               atol=1e-12)


@needs_examples
def test_lp_rls_puts_only_unfalsified_points_in_the_loop(ur5):
    """lp-rls: every parameter that enters the loop meets every strip since the last reset (the set's
    guarantee), although it is the least-squares estimate whenever that one does; no empty set."""
    from setmembership.experiments.robot import robot_controllers, robot_scenario

    sc = robot_scenario(ur5, t_final=0.7)
    ctl = robot_controllers(ur5, sc, ["lp-rls"])["lp-rls"]
    res = simulate(sc, ctl)
    assert res.stable and res.inconsistent_times.size == 0
    assert res.segments()[1]["falsifications"] > 0
    ts = sc.sample_time
    resets = [0] + [int(round(t / ts)) for t in res.reset_times]
    entered = np.flatnonzero(np.any(res.theta[1:] != res.theta[:-1], axis=1)) + 1
    assert entered.size > 0
    statuses = [c["method"] for c in ctl.centre_costs]
    assert set(statuses) == {"nearest"}
    for k in entered:
        start = max(r for r in resets if r <= k - 1)
        Phi = np.stack([ur5.regressor(res.q[j], res.qd[j], res.qdd[j]) for j in range(start, k)])
        r = res.torque_data[start:k] - np.einsum("kij,j->ki", Phi, res.theta[k])
        assert (np.abs(r) <= ctl.dbar * (1 + 1e-7) + 1e-9).all(), k
    assert np.abs(res.error[500:]).max() < 0.05


def test_nearest_centre_needs_a_polytope():
    from setmembership.plants.two_link import TwoLinkArm

    arm = TwoLinkArm()
    lo, up = arm.physical_prior_box()
    with pytest.raises(ValueError, match="nearest_point"):
        UnfalsifiedController(EllipsoidEstimator.from_box(lo, up), centre="nearest")
