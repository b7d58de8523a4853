"""Ellipsoid vs polytope trials on an executor."""

import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from setmembership.experiments.compare import SerialExecutor, compare, run_trial, write_outputs

TOL = 1e-6


@pytest.fixture(scope="module")
def arx_default():
    # the default executor: a process pool
    return compare(plant="arx", trials=3, samples=40, noise=0.1, seed=7, workers=2)


def test_default_executor_contains_truth_and_widths(arx_default):
    r = arx_default
    s = r["summary"]
    assert s["contains_ellipsoid"] and s["contains_polytope"]
    W = np.array([t["width_ratio"] for t in r["per_trial"]])
    assert W.shape == (3, len(r["checkpoints"]), 4)
    assert (W >= 1.0 - TOL).all()  # the ellipsoid contains the polytope, hence its hull
    assert s["volume_ratio_median"] is None or s["volume_ratio_median"] >= 1.0 - TOL
    for key in ("ellipsoid", "lp_chebyshev", "hull_midpoint"):
        assert 0.0 <= s["centre_error_median"][key] < 1.0
    assert s["ellipsoid_s_per_sample"] > 0 and s["polytope_s_per_sample"] > 0
    assert r["checkpoints"][-1] == 40


def test_parallelotope_and_exact_polytope_in_the_comparison(arx_default):
    r = arx_default
    s = r["summary"]
    assert s["contains_parallelotope"] and s["contains_exact_polytope"]
    Wp = np.array([t["width_ratio_parallelotope"] for t in r["per_trial"]])
    Wx = np.array([t["width_ratio_exact_polytope"] for t in r["per_trial"]])
    W = np.array([t["width_ratio"] for t in r["per_trial"]])
    assert Wp.shape == Wx.shape == W.shape
    assert (Wp >= 1.0 - TOL).all()  # an outer bound of the exact set
    # the recursive exact polytope is the exact set: its hull is the LP hull (up to its widening)
    np.testing.assert_allclose(Wx, 1.0, atol=1e-4)
    assert np.median(Wp[:, -1]) < np.median(W[:, -1])  # tighter than the ellipsoid here
    if s["volume_ratio_parallelotope_median"] is not None:
        assert s["volume_ratio_parallelotope_median"] >= 1.0 - TOL
    for key in ("parallelotope_s_per_sample", "exact_polytope_s_per_sample", "exact_centre_s"):
        assert s[key] > 0 and key in r["units"]
    assert s["exact_polytope_vertices_max"] >= 5 and s["exact_polytope_facets_median"] >= 5
    for p in r["projection"]:
        assert 4 <= len(p["parallelotope"]) <= 8  # the shadow of a 4-D parallelotope: a zonogon
    assert np.array(r["width_ratio_parallelotope_vs_samples"]["median"]).shape == W.shape[1:]


def test_trials_are_deterministic_whatever_the_executor(arx_default):
    with ThreadPoolExecutor(2) as ex:
        other = compare(plant="arx", trials=3, samples=40, noise=0.1, seed=7, executor=ex)
    a = [t["width_ratio"] for t in arx_default["per_trial"]]
    b = [t["width_ratio"] for t in other["per_trial"]]
    np.testing.assert_allclose(a, b, rtol=1e-12)
    assert [t["theta"] for t in arx_default["per_trial"]] == [t["theta"] for t in other["per_trial"]]
    # a different seed gives different trials
    third = compare(plant="arx", trials=1, samples=20, noise=0.1, seed=8, executor=SerialExecutor())
    assert third["per_trial"][0]["theta"] != arx_default["per_trial"][0]["theta"]


def test_arm_plant_serial(tmp_path):
    r = compare(plant="arm", trials=2, samples=25, noise=2.0, executor=SerialExecutor())
    assert r["summary"]["contains_ellipsoid"] and r["summary"]["contains_polytope"]
    assert r["summary"]["contains_parallelotope"] and r["summary"]["contains_exact_polytope"]
    assert (np.array(r["summary"]["width_ratio_min"]) >= 1.0 - TOL).all()
    assert (np.array(r["summary"]["width_ratio_parallelotope_min"]) >= 1.0 - TOL).all()
    files = write_outputs(r, str(tmp_path))
    assert files == ["compare.json", "compare.png"]
    back = json.loads((tmp_path / "compare.json").read_text())
    assert back["plant"] == "arm" and len(back["per_trial"]) == 2
    assert back["units"]["lp_centre_s"].startswith("s ") and back["units"]["centre_error"].startswith("fraction")


def test_truth_lost_when_noise_exceeds_the_bound():
    # the test can fail: data with noise above the assumed bound falsify the truth
    out = run_trial("arx", 60, 0.1, 0, 1, [60])
    assert out["contains_polytope"]
    import setmembership.experiments.compare as cmp

    orig = cmp._arx_data

    def lying(rng, samples, noise):
        theta, Phi, y, bounds, lo, up, rps = orig(rng, samples, 10 * noise)
        return theta, Phi, y, bounds / 10, lo, up, rps

    cmp._arx_data = lying
    try:
        bad = run_trial("arx", 60, 0.1, 0, 1, [60])
    finally:
        cmp._arx_data = orig
    assert not (bad["contains_polytope"] and bad["contains_ellipsoid"])
    assert not (bad["contains_exact_polytope"] and bad["contains_parallelotope"])


def test_validation():
    with pytest.raises(ValueError, match="plant"):
        compare(plant="pendulum", executor=SerialExecutor())
    with pytest.raises(ValueError, match="noise"):
        compare(plant="arx", noise=-1.0, executor=SerialExecutor())
    with pytest.raises(ValueError, match="trials"):
        compare(plant="arx", trials=0, executor=SerialExecutor())
    with pytest.raises(ValueError, match="seed"):
        compare(plant="arx", seed=-1, executor=SerialExecutor())
    with pytest.raises(ValueError, match="workers"):
        compare(plant="arx", workers=0)


def test_each_process_warms_up_once_before_timing(monkeypatch):
    import setmembership.experiments.compare as cmp

    calls = []
    real = cmp._trial

    def spy(plant, samples, *args):
        calls.append(samples)
        return real(plant, samples, *args)

    monkeypatch.setattr(cmp, "_trial", spy)
    monkeypatch.setattr(cmp, "_WARM", set())  # a fresh process
    run_trial("arx", 20, 0.1, 0, 0, [20])
    run_trial("arx", 20, 0.1, 0, 1, [20])
    # one untimed warm-up trial, then the timed trials
    assert calls == [cmp._WARM_UP_SAMPLES, 20, 20]
    assert cmp.warm_up("arx") == 0.0


def test_write_outputs_replaces_the_directory_atomically(tmp_path, monkeypatch):
    import setmembership.experiments.compare as cmp

    r = compare(plant="arx", trials=1, samples=12, executor=SerialExecutor())
    out = tmp_path / "c"
    out.mkdir()
    (out / "compare.json").write_text("old")
    (out / "compare.png").write_text("old png")
    files = write_outputs(r, str(out), figures=False)
    assert files == ["compare.json"] and sorted(p.name for p in out.iterdir()) == ["compare.json"]
    assert json.loads((out / "compare.json").read_text())["trials"] == 1

    def broken(*a, **k):
        raise KeyboardInterrupt

    (out / "compare.json").write_text("old")
    monkeypatch.setattr(cmp.json, "dump", broken)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(r, str(out), figures=False)
    assert (out / "compare.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c"]  # no temporary directory left
    (out / "notes.txt").write_text("mine")
    with pytest.raises(cmp.OutputDirError, match="notes.txt"):
        write_outputs(r, str(out), figures=False)


def test_output_through_a_symbolic_link_replaces_the_directory_it_names(tmp_path):
    r = compare(plant="arx", trials=1, samples=12, executor=SerialExecutor())
    real = tmp_path / "real"
    real.mkdir()
    (real / "compare.png").write_text("stale")
    link = tmp_path / "link"
    link.symlink_to(real)
    write_outputs(r, str(link), figures=False)
    assert link.is_symlink() and sorted(p.name for p in real.iterdir()) == ["compare.json"]


# ---------------------------------------------------------------------------
# A drifting parameter: compare_drift and ``compare --drift``


@pytest.fixture(scope="module")
def drift_walk():
    from setmembership.experiments.compare import compare_drift

    return compare_drift(plant="regression", drift=0.005, motion="walk", trials=2, samples=80, seed=3,
                         executor=SerialExecutor())


@pytest.mark.long
def test_compare_drift_every_estimator_with_a_drift_step_contains_the_exact_set(drift_walk):
    from setmembership.experiments.compare import DRIFT_ESTIMATORS, _import

    r = drift_walk
    assert r["mode"] == "drift" and r["checkpoints"] == [20, 40, 60, 80]
    for name, path, _ in DRIFT_ESTIMATORS:  # each estimator either takes part or is listed with the reason
        has_predict = callable(getattr(_import(path), "predict", None))
        assert (name in r["summary"]) == has_predict and (name in r["skipped"]) != has_predict
    assert {"ellipsoid min-volume", "ellipsoid min-trace", "parallelotope"} <= set(r["summary"])
    for name, s in r["summary"].items():
        assert s["truth_inside"] == 1.0 and s["outer_bound"] == 1.0, name
        assert s["mean_width_ratio"] >= 1.0 - TOL and s["mean_width_ratio_last"] >= 1.0 - TOL
        assert s["s_per_sample"] > 0
        assert len(s["width_ratio_vs_samples"]) == len(r["checkpoints"])
        for key in ("mean_width_ratio", "mean_width_ratio_last", "truth_inside", "outer_bound", "s_per_sample"):
            assert key in r["units"]
    assert r["summary"]["ellipsoid min-volume"]["drift_option"]  # the compiled path (drift=, rows_per_sample)
    W = np.array(r["per_trial"][0]["methods"]["ellipsoid min-volume"]["width_ratio"])
    assert W.shape == (4, 4) and (W >= 1.0 - TOL).all()
    # the ratios are against the trajectory LP of that trial: recompute one
    from setmembership.experiments.compare import _drift_data
    from setmembership.trajectory import trajectory_interval_hull

    th, Phi, y, b, lo, hi, rps = _drift_data("regression", np.random.default_rng([3, 0]), 80, 0.1,
                                             np.full(4, 0.005), "walk")
    elo, ehi = trajectory_interval_hull(Phi[:40], y[:40], b[:40], 0.005, lo, hi)
    np.testing.assert_allclose(r["per_trial"][0]["exact_width"][1], ehi - elo, rtol=1e-9)
    assert r["per_trial"][0]["theta"][1] == th[39].tolist()


def test_compare_drift_ramp_on_the_arm_and_the_outputs(tmp_path, drift_walk):
    from setmembership.experiments.compare import compare_drift, render_drift_table

    r = compare_drift(plant="arm", drift=[0.002, 0.002, 0.01, 0.01], motion="ramp", trials=1, samples=30,
                      executor=SerialExecutor())
    for name, s in r["summary"].items():
        assert s["truth_inside"] == 1.0 and s["outer_bound"] == 1.0, name
    th = np.array(r["per_trial"][0]["theta"])
    steps = np.diff(th, axis=0) / np.diff(r["checkpoints"])[:, None]
    np.testing.assert_allclose(np.abs(steps), [[0.002, 0.002, 0.01, 0.01]] * 3, rtol=1e-9)  # a ramp at full speed
    text = render_drift_table(drift_walk)
    assert "(mean, x)" in text and "(us)" in text and "ellipsoid min-volume" in text
    for name in drift_walk["skipped"]:
        assert f"skipped: {name}" in text
    assert write_outputs(drift_walk, str(tmp_path)) == ["compare.json"]
    back = json.loads((tmp_path / "compare.json").read_text())
    assert back["mode"] == "drift" and back["summary"].keys() == drift_walk["summary"].keys()


def test_compare_drift_bad_input():
    from setmembership.experiments.compare import compare_drift

    for kwargs in ({"plant": "arx"}, {"motion": "jump"}, {"drift": 0.0}, {"drift": -0.1}, {"drift": [0.1, 0.1]},
                   {"noise": -1.0}, {"samples": 1}):
        with pytest.raises(ValueError):
            compare_drift(trials=1, samples=kwargs.pop("samples", 10), executor=SerialExecutor(), **kwargs)


def test_cli_compare_drift(tmp_path, capsys):
    from setmembership.cli import main

    out = tmp_path / "res"
    assert main(["compare", "--drift", "0.002", "--trials", "1", "--samples", "20", "--workers", "1",
                 "--no-progress", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "drift box 0.002 per sample (random walk)" in text and "ellipsoid min-trace" in text
    assert json.loads((out / "compare.json").read_text())["samples"] == 20
    for bad in (["--drift", "0.01", "--plant", "arx"], ["--motion", "ramp"], ["--plant", "regression"],
                ["--drift", "nan"]):
        with pytest.raises(SystemExit) as exc:
            main(["compare", *bad, "--out", str(tmp_path / "x")])
        assert exc.value.code == 2
    assert not (tmp_path / "x").exists()
