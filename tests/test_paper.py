"""The paper reproduction: metrics of single runs, verdicts computed from the numbers, the report."""

import copy
import json
import math
import os

import pytest


from setmembership.experiments import paper


def _run(controller, estimator, hz, torque="applied", **kw):
    r = {"controller": controller, "estimator": estimator, "actuator_hz": hz, "torque_data": torque,
         "t_final": 5.0, "shortened": False, "uses_torque_data": controller != "slotine-li", "stable": True,
         "message": "completed", "falsifications_per_interval": [10] * 10,
         "theta_rel_error_end_of_interval": [0.005] * 10, "theta_settle_time_per_interval": [0.05] * 10,
         "rms_tracking_error": [0.01, 0.01], "rms_tracking_error_after_1s": [0.005, 0.005],
         "max_tracking_error_after_1s": [0.01, 0.01], "max_tracking_error_per_interval": [0.01] * 10,
         "peak_torque": [1000.0, 500.0], "rms_torque": [300.0, 100.0], "peak_applied_torque": [1000.0, 500.0],
         "empty_set_samples": 0, "centre_computations": 100, "centre_wall_s_total": 0.5,
         "centre_wall_ms_mean": 5.0, "lp_iterations_total": 1000, "kflop_per_ms": 0.8,
         "kflop_per_ms_kind": "estimated", "n_validations": None, "n_fallbacks": None, "wall_time_s": 1.0,
         "error": None}
    r.update(kw)
    return r


def _paperlike():
    runs = []
    for i, hz in enumerate((None, 20, 5)):
        runs.append(_run("unfalsified", "lp", hz, max_tracking_error_after_1s=[0.01 * (i + 1)] * 2))
        runs.append(_run("unfalsified", "ellipsoid", hz, kflop_per_ms=0.2))
        runs.append(_run("unfalsified", "lp", hz, "commanded", theta_rel_error_end_of_interval=[0.9] * 10,
                         empty_set_samples=10))
    for hz in (None, 20):
        runs.append(_run("slotine-li", None, hz, max_tracking_error_after_1s=[0.2, 0.2], peak_torque=[3000.0, 1200.0],
                         theta_rel_error_end_of_interval=[0.7] * 10))
    runs.append(_run("slotine-li", None, 5, stable=False, message="blow-up"))
    return runs


def _verdicts(runs):
    return {c["claim"].split(":")[0] + ":" + c["claim"].split(":")[1][:25]: c["verdict"]
            for c in paper.evaluate_claims(runs)}


def _verdict(runs, start):
    for c in paper.evaluate_claims(runs):
        if c["claim"].startswith(start):
            return c["verdict"], c
    raise KeyError(start)


def test_paperlike_numbers_reproduce_every_claim():
    runs = _paperlike()
    for start in ("Fig. 4: smallest", "Fig. 4: the unfalsified", "Fig. 5: unfalsified", "Fig. 5: Slotine-Li",
                  "Fig. 6: 6-18", "Fig. 6: average", "Slotine-Li with the 5 Hz"):
        assert _verdict(runs, start)[0] == "reproduced", start
    assert _verdict(runs, "Fig. 5 under the other reading")[0] == "not reproduced"


def test_verdicts_follow_the_numbers():
    runs = _paperlike()
    # 5 Hz unfalsified worse than Slotine-Li: ordering only partly holds
    r = copy.deepcopy(runs)
    r[6]["max_tracking_error_after_1s"] = [0.5, 0.5]
    v, c = _verdict(r, "Fig. 4: smallest")
    assert v == "partly" and "LP 5 Hz < SL ideal" in c["why"]
    # larger torques
    r = copy.deepcopy(runs)
    r[0]["peak_torque"] = [5000.0, 5000.0]
    assert _verdict(r, "Fig. 4: the unfalsified")[0] == "partly"
    # one actuator does not converge
    r = copy.deepcopy(runs)
    r[3]["theta_rel_error_end_of_interval"] = [0.005] * 9 + [0.05]
    assert _verdict(r, "Fig. 5: unfalsified")[0] == "partly"
    # falsification counts outside 6-18 in a few / most intervals
    r = copy.deepcopy(runs)
    r[0]["falsifications_per_interval"] = [10, 10, 47, 10, 46, 10, 10, 10, 10, 10]
    v, c = _verdict(r, "Fig. 6: 6-18")
    assert v == "partly" and "2 (47)" in c["why"]
    for x in (0, 3, 6):
        r[x]["falsifications_per_interval"] = [40] * 10
    assert _verdict(r, "Fig. 6: 6-18")[0] == "not reproduced"
    # load far from 0.8 kflop/ms
    r = copy.deepcopy(runs)
    for x in (0, 3, 6):
        r[x]["kflop_per_ms"] = 10.0
    assert _verdict(r, "Fig. 6: average")[0] == "not reproduced"
    # Slotine-Li stable at 5 Hz
    r = copy.deepcopy(runs)
    r[-1]["stable"] = True
    assert _verdict(r, "Slotine-Li with the 5 Hz")[0] == "not reproduced"
    # Slotine-Li converging
    r = copy.deepcopy(runs)
    r[9]["theta_rel_error_end_of_interval"] = [0.01] * 10
    assert _verdict(r, "Fig. 5: Slotine-Li")[0] == "not reproduced"
    # missing runs are "not measured", never a guess
    assert _verdict([], "Fig. 5: unfalsified")[0] == "not measured"


def test_run_metrics_of_an_unstable_run_has_nulls_and_is_strict_json():
    spec = {"controller": "slotine-li", "estimator": None, "actuator_hz": 5, "torque_data": "applied",
            "t_final": 1.0, "shortened": True, "heavy": False}
    res, extra = paper.run_one(spec)
    m = paper.run_metrics(spec, res, extra)
    assert m["stable"] is False and "blow-up" in m["message"]
    assert m["falsifications_per_interval"] == [None] * 10  # never completed an interval
    assert m["max_tracking_error_after_1s"] == [None, None]
    assert m["peak_torque"][0] > 1e3
    json.dumps(m, allow_nan=False)


def test_run_metrics_of_the_ellipsoid_run():
    spec = {"controller": "unfalsified", "estimator": "ellipsoid", "actuator_hz": None, "torque_data": "applied",
            "t_final": 1.0, "shortened": True, "heavy": False}
    res, extra = paper.run_one(spec)
    m = paper.run_metrics(spec, res, extra)
    assert m["stable"]
    assert all(isinstance(c, int) and c > 0 for c in m["falsifications_per_interval"][:2])
    assert m["falsifications_per_interval"][2:] == [None] * 8
    assert max(m["theta_rel_error_end_of_interval"][:2]) < 0.02
    assert 0.05 < m["kflop_per_ms"] < 1.0  # counted Fogel-Huang work per ms
    json.dumps(m, allow_nan=False)


def test_report_contains_the_table_and_the_readings():
    runs = _paperlike()
    runs[2]["shortened"] = True
    metrics = {"runs": runs, "claims": paper.evaluate_claims(runs), "wall_time_s": 12.3, "quick": False,
               "workers": 2}
    text = paper.render_report(metrics)
    assert paper.claims_table(metrics["claims"]) in text
    assert "| Claim of the paper | Paper | Measured here | Verdict | Why |" in text
    for point in ("Sampling period", "Which torque is data", "Prior Theta0", "Ellipsoid reset",
                  "Acceleration qdd", "Shortened runs"):
        assert point in text
    assert "Quick smoke run" not in text


def test_run_specs_cover_the_issue():
    specs = paper.run_specs()
    keys = {(s["controller"], s["estimator"], s["actuator_hz"], s["torque_data"]) for s in specs}
    for c, e in (("unfalsified", "lp"), ("unfalsified", "ellipsoid"), ("unfalsified", "validated"),
                 ("slotine-li", None), ("kalman", None)):
        for hz in (None, 20, 5):
            for td in ("applied", "commanded"):
                assert (c, e, hz, td) in keys
    # only the ideal-actuator commanded runs (same data as applied) are shortened
    assert all(s["actuator_hz"] is None and s["torque_data"] == "commanded" for s in specs if s["shortened"])


def test_tracks_is_measured_and_flagged():
    lost = {"controller": "unfalsified", "estimator": "ellipsoid", "actuator_hz": 20, "torque_data": "commanded",
            "t_final": 1.3, "shortened": True, "heavy": False}
    good = dict(lost, actuator_hz=None, torque_data="applied")
    m_lost = paper.run_metrics(lost, *paper.run_one(lost))
    m_good = paper.run_metrics(good, *paper.run_one(good))
    # no blow-up in either, but the commanded-torque run with a lagging actuator loses the trajectory
    assert m_lost["stable"] and m_good["stable"]
    assert max(m_lost["max_tracking_error_after_1s"]) > math.radians(paper.TRACKING_MAX_ERROR_DEG)
    assert m_lost["tracks"] is False and m_good["tracks"] is True
    short = dict(good, t_final=1.0)  # nothing after the start-up transient: not measured
    assert paper.run_metrics(short, *paper.run_one(short))["tracks"] is None
    for key, v in m_good.items():
        if isinstance(v, (int, float)) and not isinstance(v, bool) or (
                isinstance(v, list) and any(isinstance(x, float) for x in v)):
            assert key in paper.UNITS, key


def test_report_names_what_is_measured():
    runs = _paperlike()
    runs[2].update(max_tracking_error_after_1s=[4.5, 3.0], tracks=False)  # LP ideal commanded, 258 deg
    for r in runs:
        r.setdefault("tracks", r["stable"])
    metrics = {"runs": runs, "claims": paper.evaluate_claims(runs), "wall_time_s": 12.3, "warm_up_s": 6.6,
               "quick": False, "workers": 2, "files": ["metrics.json", "report.md", "fig4_tracking.png"]}
    text = paper.render_report(metrics)
    assert "| No blow-up | Tracks |" in text and "| Stable |" not in text
    assert f"below {paper.TRACKING_MAX_ERROR_DEG:g} deg" in text
    assert "do not track" in text and "unfalsified/lp ideal commanded: max \\|e\\| after 1 s 258/172 deg" in text
    assert "6.6 s warm-up" in text
    assert paper.PAPER_REFERENCE in text and "Tsao" in text and "Safonov" in text
    assert "`fig4_tracking.png`" in text and "`fig5_parameters.png`" not in text  # only files written
    for word in ("SPEC", "design card", "seed paper"):
        assert word not in text
    assert "this library's proposal: the recursive ellipsoid instead of the LP" in text


def test_figures_say_what_they_clip_and_leave_out(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from setmembership import plotting

    figs = {}
    monkeypatch.setattr(plotting, "_save", lambda fig, path: figs.setdefault(os.path.basename(path), fig) and path)
    runs = {}
    for hz in (None, 5):
        spec = {"controller": "slotine-li", "estimator": None, "actuator_hz": hz, "torque_data": "applied",
                "t_final": 0.3, "shortened": True, "heavy": False}
        runs[paper._label(spec)] = paper.run_one(spec)[0]
    assert not runs["slotine-li 5 Hz applied"].stable  # it blows up at 0.14 s
    plotting.fig4_tracking(runs, str(tmp_path / "fig4.png"))
    plotting.fig5_parameters(runs, str(tmp_path / "fig5.png"))
    torque_titles = [ax.get_title(loc="left") for ax in figs["fig4.png"].axes[2:4]]
    assert all("axis clipped" in t and "Slotine-Li, 5 Hz (blew up)" in t for t in torque_titles)
    fig5_titles = " ".join(ax.get_title() for ax in figs["fig5.png"].axes)
    assert "not shown:" in fig5_titles and "5 Hz: blew up at 0.14 s" in fig5_titles


def test_reproduce_rejects_bad_workers_before_writing(tmp_path):
    out = tmp_path / "r"
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="workers"):
            paper.reproduce(str(out), quick=True, workers=bad)
    assert not out.exists()


def test_runs_and_claim_without_known_switch_times():
    specs = paper.run_specs()
    unknown = [s for s in specs if s.get("switch_times") == "unknown"]
    assert {s["actuator_hz"] for s in unknown} == {None, 20, 5}
    assert all(s["estimator"] == "ellipsoid" and s["torque_data"] == "applied" for s in unknown)
    runs = _paperlike()
    # not told the switch times: each jump empties the set once, then the estimator restarts
    for hz in (None, 20, 5):
        runs.append(_run("unfalsified", "ellipsoid", hz, switch_times="unknown", empty_set_samples=9,
                         theta_rel_error_end_of_interval=[0.01] * 9 + [0.03 if hz == 5 else 0.01]))
    v, c = _verdict(runs, "Fig. 5 without known switch times")
    assert v == "partly" and "5 Hz" in c["why"] and "9 empty sets" in c["measured"]
    # the known-switch-times run is found by its own key, not confused with the new one
    assert paper._find(runs, "unfalsified", "ellipsoid", 5)["theta_rel_error_end_of_interval"][-1] == 0.005
    for r in runs[-3:]:
        r["theta_rel_error_end_of_interval"] = [0.01] * 10
    assert _verdict(runs, "Fig. 5 without known switch times")[0] == "reproduced"


def test_run_specs_have_the_payload_and_exact_polytope_runs():
    specs = paper.run_specs()
    payload = [s for s in specs if s["scenario"] == "payload"]
    kinds = {(s["controller"], s["estimator"], s["auto_reset"]) for s in payload}
    assert kinds == {("unfalsified", "ellipsoid-drift", False), ("unfalsified", "ellipsoid", True),
                     ("computed-torque", None, False)}
    assert {s["actuator_hz"] for s in payload} == {None, 20, 5}
    exact = [s for s in specs if s["estimator"] == "exact"]
    assert {s["actuator_hz"] for s in exact} == {None, 20, 5} and all(s["torque_data"] == "applied" for s in exact)
    # the smoke run (CI) keeps to the paper's runs
    quick = paper.run_specs(quick=True)
    assert not any(s["scenario"] == "payload" or s["estimator"] == "exact" for s in quick)
    assert all(s["t_final"] == paper.SHORT_T_FINAL for s in quick)
    labels = [paper._label(s) for s in specs]
    assert len(labels) == len(set(labels))  # every run has its own label (figures look runs up by it)


def test_payload_run_metrics_and_drift_bound():
    spec = {"controller": "unfalsified", "estimator": "ellipsoid-drift", "actuator_hz": 20, "torque_data": "applied",
            "t_final": 1.3, "shortened": True, "heavy": False, "switch_times": "none", "scenario": "payload",
            "auto_reset": False}
    res, extra = paper.run_one(spec)
    assert extra["error"] is None and res.stable
    m = paper.run_metrics(spec, res, extra)
    assert m["scenario"] == "payload" and m["empty_set_samples"] == 0  # the drift bound holds the true parameter
    assert m["theta_rel_error_median_after_1s"] is not None and m["switch_detection_delay_samples"] is None
    json.dumps(m, allow_nan=False)
    for key in ("theta_rel_error_median_after_1s", "theta_rel_error_max_after_1s", "estimator_compute_s",
                "switch_detection_delay_samples"):
        assert key in paper.UNITS
    # the same run without the drift bound loses its set to the moving parameter
    no_drift = dict(spec, estimator="ellipsoid", auto_reset=True)
    m2 = paper.run_metrics(no_drift, *paper.run_one(no_drift))
    assert m2["empty_set_samples"] > 0


def _payload_runs(drift_err, reset_err, drift_empty=0):
    runs = []
    for hz in (None, 20, 5):
        base = dict(switch_times="none", scenario="payload", theta_rel_error_median_after_1s=0.04,
                    theta_rel_error_max_after_1s=1.0)
        runs.append(_run("unfalsified", "ellipsoid-drift", hz, max_tracking_error_after_1s=[drift_err] * 2,
                         empty_set_samples=drift_empty, **base))
        runs.append(_run("unfalsified", "ellipsoid", hz, max_tracking_error_after_1s=[reset_err] * 2,
                         empty_set_samples=50, auto_reset=True, **base))
        runs.append(_run("computed-torque", None, hz, max_tracking_error_after_1s=[0.001] * 2, **base))
    return runs


def test_payload_claim_follows_the_numbers():
    runs = _paperlike() + _payload_runs(0.02, 0.05)
    v, c = _verdict(runs, "Slowly varying payload")
    assert v == "reproduced" and "drift bound max |e| 1.15 deg" in c["measured"] and "0 empty sets" in c["measured"]
    assert _verdict(_paperlike() + _payload_runs(0.05, 0.02), "Slowly varying payload")[0] == "not reproduced"
    assert _verdict(_paperlike() + _payload_runs(0.02, 0.05, drift_empty=3), "Slowly varying payload")[0] \
        == "not reproduced"
    # payload runs are never taken for the load-switching ones (same controller and estimator)
    assert paper._find(runs, "unfalsified", "ellipsoid", 5).get("scenario", "paper") == "paper"
    assert paper._find(runs, "unfalsified", "ellipsoid", 5, switch_times="none", scenario="payload")["auto_reset"]


def test_exact_polytope_claim_compares_with_the_lp():
    runs = _paperlike()
    for hz in (None, 20, 5):
        runs.append(_run("unfalsified", "exact", hz, estimator_compute_s=1.0))
    for r in runs:
        if r["estimator"] == "lp":
            r["estimator_compute_s"] = 2.0
    v, c = _verdict(runs, "The exact recursive polytope")
    assert v == "reproduced" and "ratio 0.50" in c["measured"] and "yes" in c["measured"]
    runs[-1]["falsifications_per_interval"] = [11] * 10  # 5 Hz differs from its LP run
    v, c = _verdict(runs, "The exact recursive polytope")
    assert v == "partly" and "5 Hz: same falsification counts per interval no" in c["measured"]


def test_claims_are_data_one_rule_each():
    # every rule answers None when its runs are missing, and a Claim with a known verdict otherwise;
    # evaluate_claims is the loop over the rules, in their order
    verdicts = {"reproduced", "partly", "not reproduced", "not measured"}
    assert all(rule([]) is None or rule([]).verdict in verdicts for rule in paper.CLAIM_RULES)
    runs = _paperlike()
    claims = [rule(runs) for rule in paper.CLAIM_RULES]
    assert paper.evaluate_claims(runs) == [c.as_dict() for c in claims if c is not None]
    assert all(isinstance(c, paper.Claim) and c.verdict in verdicts for c in claims if c is not None)


def test_draw_perturbation_nominal_first_then_seeded_draws():
    assert paper.draw_perturbation(0) == {"draw": 0, "phase": [0.0, 0.0], "bound_scale": 1.0}
    a, b = paper.draw_perturbation(3, seed=1), paper.draw_perturbation(3, seed=1)
    assert a == b and a != paper.draw_perturbation(4, seed=1) and a != paper.draw_perturbation(3, seed=2)
    assert all(0.0 <= p < 2 * math.pi for p in a["phase"])
    assert 0 < abs(a["bound_scale"] - 1.0) <= paper.config.REPRODUCE_DRAW_BOUND_PERTURBATION
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match="draw"):
            paper.draw_perturbation(bad)


def test_a_drawn_spec_changes_the_disturbance_phase_and_the_half_widths_only():
    spec = next(s for s in paper.run_specs() if s["estimator"] == "ellipsoid" and not s["heavy"])
    nominal_sc, nominal = paper._scenario(spec), paper._controller(spec)
    drawn = dict(spec, **paper.draw_perturbation(2))
    sc, ctl = paper._scenario(drawn), paper._controller(drawn)
    assert list(nominal_sc.disturbance_phase) == [0.0, 0.0] and list(nominal.dbar) == [2.0, 4.0]  # the paper's
    assert list(sc.disturbance_phase) == drawn["phase"]
    assert list(ctl.dbar) == [2.0 * drawn["bound_scale"], 4.0 * drawn["bound_scale"]] and ctl.dbar[0] != 2.0
    assert list(sc.disturbance_amplitude) == list(nominal_sc.disturbance_amplitude)


def test_claims_over_draws_judge_only_the_claims_that_read_a_drawn_run():
    runs = _paperlike()
    ell = [i for i, r in enumerate(runs) if r["estimator"] == "ellipsoid"]
    # two draws of the ellipsoid runs: in the second one the estimates miss the square waves
    good = {i: copy.deepcopy(runs[i]) for i in ell}
    bad = {i: dict(copy.deepcopy(runs[i]), theta_rel_error_end_of_interval=[0.9] * 10) for i in ell}
    over = paper.claims_over_draws(runs, [good, bad])
    claims = paper.evaluate_claims(runs)
    assert len(over) == len(claims)
    by = dict(zip((c["claim"] for c in claims), over))
    ell_claim = next(k for k in by if k.startswith("Fig. 5 with the ellipsoid"))
    assert by[ell_claim]["draws"] == 3 and by[ell_claim]["verdicts"][:2] == ["reproduced"] * 2
    assert by[ell_claim]["verdicts"][2] != "reproduced"
    # the Fig. 4 ordering reads only the LP and Slotine-Li runs, none of which is drawn
    assert by[next(k for k in by if k.startswith("Fig. 4: smallest"))] is None
    assert paper._over_draws(by[ell_claim]).endswith("(of 3 draws)")
    assert "reproduced in all 3 draws" == paper._over_draws({"draws": 3, "verdicts": ["reproduced"] * 3})
    assert paper.claims_over_draws(runs, []) == [None] * len(claims)  # one draw: nothing to judge again
    table = paper.claims_table([dict(c, over_draws=o) for c, o in zip(claims, over)])
    assert "| Over the draws |" in table.splitlines()[0] and "(of 3 draws)" in table


def test_reproduce_rejects_bad_draws_and_seeds_before_writing(tmp_path):
    out = tmp_path / "r"
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="draws"):
            paper.reproduce(str(out), quick=True, draws=bad)
    with pytest.raises(ValueError, match="seed"):
        paper.reproduce(str(out), quick=True, seed=-1)
    assert not out.exists()


def _fake_warm_up(log, compile_first):
    """A stand-in for paper.warm_up: logs (pid, estimator) per kind; the first call compiles a
    fresh numba function when ``compile_first`` (a cold cache, as numba announces it)."""
    import numba

    state = {"first": True}

    def fake(kinds):
        if state["first"] and compile_first:
            numba.njit(lambda x: x + 1)(1)  # a cache miss: numba's compile event
        state["first"] = False
        with open(log, "a") as fh:
            for k in kinds:
                fh.write(f"{os.getpid()} {k[1]}\n")
        return 0.0

    return fake


@pytest.mark.parametrize("cold", [True, False])
def test_warm_up_shared_compiles_the_exact_runs_in_a_helper_only_on_a_cold_cache(tmp_path, monkeypatch, cold):
    log = tmp_path / "log"
    monkeypatch.setattr(paper, "warm_up", _fake_warm_up(log, cold))
    kinds = [paper._kind(s) for s in paper.run_specs()]
    kinds = list(dict.fromkeys(kinds))
    assert paper._warm_up_shared(kinds, workers=2) >= 0.0
    rows = [line.split() for line in log.read_text().splitlines()]
    me = str(os.getpid())
    here = [est for pid, est in rows if pid == me]
    there = [est for pid, est in rows if pid != me]
    # every kind is warmed up in this process (forked workers inherit it), the exact runs last
    assert sorted(here) == sorted(["None" if k[1] is None else k[1] for k in kinds] + here[:1])
    assert here[-1] == "exact"
    # the helper process (cold cache only) warmed up the exact runs and nothing else
    assert there == (["exact"] * sum(k[1] == "exact" for k in kinds) if cold else [])


def test_warm_up_shared_with_one_worker_is_warm_up(tmp_path, monkeypatch):
    log = tmp_path / "log"
    monkeypatch.setattr(paper, "warm_up", _fake_warm_up(log, True))
    kinds = list(dict.fromkeys(paper._kind(s) for s in paper.run_specs()))
    paper._warm_up_shared(kinds, workers=1)
    rows = [line.split() for line in log.read_text().splitlines()]
    assert {pid for pid, _ in rows} == {str(os.getpid())}
    assert [est for _, est in rows] == ["None" if k[1] is None else k[1] for k in kinds]
