"""Identification from a robot log: friction columns, log checks, strips, the smallest bound, predictions, the command.

Synthetic logs come from :func:`setmembership.identification.synthetic_log` on a
small two-link URDF arm (gravity acting), with known parameters; no network.
"""

import json
import os
import sys

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

sys.path.insert(0, os.path.dirname(__file__))
from test_plants_urdf import two_link_urdf  # noqa: E402

from setmembership import PolytopeEstimator, Status, config  # noqa: E402
from setmembership.experiments.identify import identify  # noqa: E402
from setmembership.identification import (check_log, load_log, log_to_strips, predict_intervals,  # noqa: E402
                                          fit_estimators, save_log, smallest_bound, synthetic_log)
from setmembership.plants import ARXModel, SingleLink, TwoLinkArm, parameter_names  # noqa: E402
from setmembership.plants.urdf import URDFArm  # noqa: E402
from setmembership.sets import Box  # noqa: E402

FRICTION = ("viscous", "coulomb", "offset")
CLEAN = dict(stribeck=0.0, ripple=0.0, q_noise=0.0, qd_noise=0.0, tau_noise=0.0, q_step=0.0, tau_step=0.0,
             jitter=0.0, dropout=0.0)


def arm2(friction=FRICTION, armature=False):
    return URDFArm.from_urdf_string(two_link_urdf(axis="0 1 0"), friction=friction, armature=armature)


@pytest.fixture(scope="module")
def noisy_log():
    """4 s at about 500 Hz, irregular (jitter, dropouts), model error, noise, quantisation, no velocities."""
    arm = arm2()
    return arm, synthetic_log(arm, duration=5.0, rate=500.0, seed=3, velocities=False, substep=2e-3)


# --- friction and armature columns -------------------------------------------

def test_regressor_times_parameters_is_rnea_plus_friction():
    arm = URDFArm.from_example("ur5", friction=FRICTION, armature=True)
    assert arm.n_params == arm.n_base + 4 * arm.n_dof
    rng = np.random.default_rng(0)
    fv, fc, off, ia = (rng.uniform(0.1, 1, 6) for _ in range(4))
    th = arm.theta_with(viscous=fv, coulomb=fc, offset=off, armature=ia)
    model = arm.model.copy()
    model.armature = ia
    data = model.createData()
    for _ in range(20):
        q, qd, qdd = rng.uniform(-2, 2, 6), rng.normal(size=6), rng.normal(size=6)
        qd[0] = 0.5 * config.COULOMB_DEAD_BAND  # inside the dead band: no Coulomb torque
        ref = pin.rnea(model, data, q, qd, qdd) + fv * qd + fc * np.where(np.abs(qd) > config.COULOMB_DEAD_BAND,
                                                                              np.sign(qd), 0.0) + off
        np.testing.assert_allclose(arm.regressor(q, qd, qdd) @ th, ref, rtol=1e-10, atol=1e-10)
        # the true dynamics of that parameter inverts the regressor
        tau = rng.normal(0, 5, 6)
        acc = arm.dynamics_function(th)(q, qd, tau)
        np.testing.assert_allclose(arm.regressor(q, qd, acc) @ th, tau, rtol=1e-9, atol=1e-9)


def test_friction_columns_layout_names_and_prior():
    arm = arm2(friction=("offset", "viscous"))  # order of the argument does not matter
    assert arm.friction == ("viscous", "offset")
    Y = arm.regressor([0.1, 0.2], [0.3, -0.4], [0.0, 0.0])
    np.testing.assert_allclose(Y[:, arm.n_base:], [[0.3, 0, 1, 0], [0, -0.4, 0, 1]])
    names = parameter_names(arm)
    assert len(names) == arm.n_params == len(set(names))
    assert names[arm.n_base:] == ("viscous.j1", "viscous.j2", "offset.j1", "offset.j2")
    lo, hi = arm.physical_prior_box(1.0, 2.0)
    assert lo.shape == hi.shape == (arm.n_params,) and (lo < arm.theta).all() and (arm.theta < hi).all()
    with pytest.raises(ValueError, match="friction"):
        arm2(friction=("stiction",))
    with pytest.raises(ValueError, match="coulomb is not a term"):
        arm.theta_with(coulomb=1.0)


def test_every_plant_names_its_parameters():
    for plant, n in ((TwoLinkArm(), 4), (SingleLink(), 4), (ARXModel(2, 3), 5), (arm2(), arm2().n_params)):
        names = parameter_names(plant)
        assert len(names) == n == plant.n_params and len(set(names)) == n
    assert parameter_names(ARXModel(2, 1)) == ("a1", "a2", "b1")


# --- bad logs -----------------------------------------------------------------

def good(N=50, d=2):
    t = np.arange(N) * 1e-3
    return t, np.zeros((N, d)), np.zeros((N, d))


@pytest.mark.parametrize("edit, message", [
    (lambda t, q, tau: (t.__setitem__(7, t[6]), (t, q, tau))[1], r"^t row 7 is not after row 6"),
    (lambda t, q, tau: (q.__setitem__((5, 1), np.nan), (t, q, tau))[1], r"^q2 row 5 is nan"),
    (lambda t, q, tau: (tau.__setitem__((9, 0), np.inf), (t, q, tau))[1], r"^tau1 row 9 is inf"),
    (lambda t, q, tau: (t, q, tau[:, :1]), r"^tau has 1 columns, q has 2"),
    (lambda t, q, tau: (t, q[:-1], tau), r"^q must have one row per sample"),
])
def test_bad_logs_get_one_line_errors(edit, message):
    with pytest.raises(ValueError, match=message) as exc:
        check_log(*edit(*good()))
    assert "\n" not in str(exc.value)


def test_robot_with_other_joint_count_is_named():
    with pytest.raises(ValueError, match="q has 2 columns; the robot has 7 joints"):
        check_log(*good(), n_dof=7)


def test_csv_and_npz_round_trip_and_file_errors(tmp_path, noisy_log):
    _, log = noisy_log
    for ext in ("csv", "npz"):
        p = tmp_path / f"log.{ext}"
        save_log(p, log)
        back = load_log(p, n_dof=2)
        np.testing.assert_array_equal(back.t, log.t)
        np.testing.assert_array_equal(back.tau, log.tau)
        assert back.qd is None
    text = (tmp_path / "log.csv").read_text().splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([text[0], text[1], text[2] + ",1.0"] + text[3:]) + "\n")
    with pytest.raises(ValueError, match=r"row 1 has 6 columns; the header has 5"):
        load_log(bad)
    bad.write_text("\n".join([text[0], text[1].replace(text[1].split(",")[3], "abc", 1)] + text[2:]) + "\n")
    with pytest.raises(ValueError, match=r"tau1 row 0 is not a number"):
        load_log(bad)
    bad.write_text("\n".join(["t,q1,q2,tau1"] + text[1:]) + "\n")
    with pytest.raises(ValueError, match="lacks tau2"):
        load_log(bad)
    np.savez(tmp_path / "no_tau.npz", t=log.t, q=log.q)
    with pytest.raises(ValueError, match="no array 'tau'"):
        load_log(tmp_path / "no_tau.npz")


# --- log -> strips --------------------------------------------------------------

@pytest.mark.parametrize("velocities", [True, False])
def test_clean_log_gives_strips_of_the_true_parameter(velocities):
    arm = arm2(friction=("viscous", "offset"))
    log = synthetic_log(arm, duration=4.0, rate=500.0, seed=1, velocities=velocities, substep=2e-3, **CLEAN)
    st = log_to_strips(arm, log, 5.0)
    rec = st.record
    assert rec.velocities == ("measured" if velocities else "differentiated")
    assert rec.decimation == 10 and rec.n_strips == 2 * rec.n_samples == st.y.size
    assert rec.edge_samples == 300  # 3 periods of 5 Hz at 2 ms
    r = st.y - st.Phi @ log.meta["theta"]
    # what is left is the low-pass filter acting on the nonlinear terms: measured 0.078 N m of a 20 N m std torque
    assert np.abs(r).max() < 0.01 * 20.0, np.abs(r).max()


def test_irregular_noisy_log_pipeline(noisy_log):
    arm, log = noisy_log
    dt = np.diff(log.t)
    assert dt.max() > 3 * dt.min()  # irregular
    st = log_to_strips(arm, log, 5.0)
    assert st.Phi.shape == (st.y.size, arm.n_params) and np.isfinite(st.Phi).all()
    # the truth explains the torque up to the model error (Stribeck 0.3 N m, ripple 0.1 N m) and the noise
    r = st.y - st.Phi @ log.meta["theta"]
    assert np.abs(r).max() < 1.5, np.abs(r).max()
    with pytest.raises(ValueError, match="Nyquist"):
        log_to_strips(arm, log, 400.0)


# --- the smallest bound -----------------------------------------------------------

def test_smallest_bound_brute_check_and_estimators():
    rng = np.random.default_rng(5)
    m, n, d = 300, 4, 2
    Phi = rng.normal(size=(m, n))
    theta = rng.normal(size=n)
    scale = np.array([1.0, 3.0])
    y = Phi @ theta + np.tile(scale, m // d) * rng.uniform(-0.2, 0.2, m)
    sb = smallest_bound(Phi, y, scale, n_dof=d)
    c = np.tile(scale, m // d)
    # at s* the minimax parameter is in every strip; s* is the LP optimum
    assert np.abs(y - Phi @ sb.theta).max() <= sb.s * c.max()
    assert abs(sb.s - sb.s_lp) < 1e-7 * sb.s and sb.s < 0.2
    # the least-squares fit and random perturbations of theta* do no better (brute check)
    for th in [np.linalg.lstsq(Phi, y, rcond=None)[0]] + [sb.theta + 1e-3 * rng.normal(size=n) for _ in range(200)]:
        assert (np.abs(y - Phi @ th) / c).max() >= sb.s * (1 - 1e-9)
    active = sum(len(a["rows"]) for a in sb.active)
    assert n + 1 <= active <= 3 * (n + 1)
    box = Box(-10 * np.ones(n), 10 * np.ones(n))
    # 1.001 s*: consistent; 0.99 s*: the exact set says INCONSISTENT
    est = PolytopeEstimator(box, on_inconsistent="status")
    assert not (est.update_batch(Phi, y, bounds=1.001 * sb.s * c) == int(Status.INCONSISTENT)).any()
    est = PolytopeEstimator(box, on_inconsistent="status")
    assert (est.update_batch(Phi, y, bounds=0.99 * sb.s * c) == int(Status.INCONSISTENT)).any()


def test_smallest_bound_respects_the_prior_box_and_checks_input():
    rng = np.random.default_rng(6)
    Phi = rng.normal(size=(100, 3))
    y = Phi @ np.array([1.0, 2.0, 3.0]) + rng.uniform(-0.1, 0.1, 100)
    free = smallest_bound(Phi, y)
    boxed = smallest_bound(Phi, y, lower=[-5, -5, -5], upper=[5, 5, 0.0])
    assert boxed.theta[2] <= 0.0 and boxed.s > 5 * free.s
    with pytest.raises(ValueError, match="scale"):
        smallest_bound(Phi, y, np.ones(7))
    with pytest.raises(ValueError, match="finite"):
        smallest_bound(Phi, np.where(np.arange(100) == 3, np.nan, y))


# --- predictions ------------------------------------------------------------------------

def test_prediction_intervals_nest_and_cover(noisy_log):
    arm, log = noisy_log
    res = identify(arm, log, cutoff=5.0, margin=1.05, exact_rows=16)
    for name, f in res.fit.items():
        assert f["inconsistent"] == 0, name  # no false INCONSISTENT at 1.05 s*
    ex = res.predictions["polytope"]
    assert ex.rows.size >= 16 and set(ex.rows % 2) == {0, 1}
    for name in ("ellipsoid", "parallelotope", "validated"):
        p = res.predictions[name]
        pos = {int(r): i for i, r in enumerate(p.rows)}
        i = np.array([pos[int(r)] for r in ex.rows])
        # every outer set's interval contains the exact set's
        assert (p.lower[i] <= ex.lower + 1e-7).all() and (ex.upper - 1e-7 <= p.upper[i]).all(), name
        cover = (res.test.y[p.rows] >= p.lower - p.bound) & (res.test.y[p.rows] <= p.upper + p.bound)
        np.testing.assert_array_equal(cover, p.inside)
    tab = res.width_table()
    assert tab["polytope"]["ratio_median_all"] == pytest.approx(1.0)
    assert tab["parallelotope"]["ratio_median_all"] >= 1.0 and tab["ellipsoid"]["ratio_median_all"] >= 1.0
    s = res.summary()
    assert s["smallest_bound"]["s"] == res.bound.s and len(s["parameter_names"]) == arm.n_params
    json.dumps(s)


def test_more_passes_keep_outer_bounds(noisy_log):
    arm, log = noisy_log
    st = log_to_strips(arm, log, 5.0)
    lo, hi = arm.physical_prior_box(1.0, 2.0)
    sb = smallest_bound(st.Phi, st.y, st.scales, lower=lo, upper=hi, n_dof=2)
    g = 1.05 * sb.s * np.tile(st.scales, st.y.size // 2)
    one, _ = fit_estimators(st.Phi, st.y, g, lo, hi, ["ellipsoid", "parallelotope", "polytope"])
    three, info = fit_estimators(st.Phi, st.y, g, lo, hi, ["ellipsoid", "parallelotope"], passes=3)
    assert all(f["inconsistent"] == 0 for f in info.values())
    rows = st.Phi[::37]
    elo, ehi = one["polytope"].predict_interval(rows)
    for name in ("ellipsoid", "parallelotope"):
        l1, h1 = one[name].predict_interval(rows)
        l3, h3 = three[name].predict_interval(rows)
        assert (l3 <= elo + 1e-7).all() and (ehi - 1e-7 <= h3).all(), name
        assert np.median(h3 - l3) < np.median(h1 - l1), name
    with pytest.raises(ValueError, match="passes"):
        fit_estimators(st.Phi, st.y, g, lo, hi, ["ellipsoid"], passes=0)


def test_witness_skips_the_lp_only_when_it_is_in_every_strip(noisy_log):
    arm, log = noisy_log
    st = log_to_strips(arm, log, 5.0)
    lo, hi = arm.physical_prior_box(1.0, 2.0)
    sb = smallest_bound(st.Phi, st.y, st.scales, lower=lo, upper=hi, n_dof=2)
    c = np.tile(st.scales, st.y.size // 2)
    ests, info = fit_estimators(st.Phi, st.y, 1.05 * sb.s * c, lo, hi, ["validated", "polytope"], witness=sb.theta)
    assert ests["polytope"].n_solves == 0 and ests["validated"].polytope_estimator.n_solves == 0
    assert all(f["inconsistent"] == 0 for f in info.values())
    ests, info = fit_estimators(st.Phi, st.y, 0.99 * sb.s * c, lo, hi, ["validated", "polytope"], witness=sb.theta)
    assert all(f["inconsistent"] > 0 for f in info.values())


def test_fit_estimators_rejects_unknown_names(noisy_log):
    arm, _ = noisy_log
    lo, hi = arm.physical_prior_box()
    with pytest.raises(ValueError, match="unknown estimator"):
        fit_estimators(np.ones((2, arm.n_params)), np.zeros(2), np.ones(2), lo, hi, ["kalman"])
    assert predict_intervals({}, np.ones((2, 3)), np.zeros(2), np.ones(2)) == {}


# --- the command ---------------------------------------------------------------------------

def test_identify_command_end_to_end(tmp_path, noisy_log, capsys):
    from setmembership.cli import main

    _, log = noisy_log
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(two_link_urdf(axis="0 1 0"))
    save_log(tmp_path / "log.csv", log)
    out = tmp_path / "out"
    rc = main(["identify", str(tmp_path / "log.csv"), "--robot", str(urdf), "--cutoff", "5", "--exact-rows", "8",
               "--passes", "2",
               "--out", str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert sorted(os.listdir(out)) == ["identify.json", "joint1.png", "joint2.png", "report.md", "widths.md"]
    s = json.loads((out / "identify.json").read_text())
    assert s["units"]["torque"].startswith("N m") and s["n_dof"] == 2
    assert "parallelotope / exact" in (out / "widths.md").read_text()
    assert "smallest consistent bound" in text


@pytest.mark.parametrize("args, message", [
    (["--robot", "kuka"], "--robot: expected ur5"),
    (["--split", "1.5"], "--split: must be in (0, 1)"),
    (["--friction", "viscous,stiction"], "--friction: expected a comma-separated subset"),
    (["--estimators", "kalman"], "--estimators: expected a comma-separated subset"),
    (["--margin", "-1"], "--margin: must be a positive finite number"),
])
def test_identify_bad_arguments(tmp_path, noisy_log, capsys, args, message):
    from setmembership.cli import main

    _, log = noisy_log
    save_log(tmp_path / "log.npz", log)
    with pytest.raises(SystemExit) as exc:
        main(["identify", str(tmp_path / "log.npz"), "--out", str(tmp_path / "o")] + args)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_identify_bad_log_is_one_line(tmp_path, capsys):
    from setmembership.cli import main

    t, q, tau = good(200, 6)
    q[17, 2] = np.nan
    np.savez(tmp_path / "log.npz", t=t, q=q, tau=tau)
    rc = main(["identify", str(tmp_path / "log.npz"), "--robot", "ur5", "--out", str(tmp_path / "o"),
               "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "q3 row 17 is nan" in err and err.count("\n") == 1
    with pytest.raises(SystemExit):
        main(["identify", str(tmp_path / "missing.npz")])
