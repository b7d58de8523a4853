"""The command-line tool: --help everywhere, `reproduce --quick` writes every file with sane metrics."""

import json
import math
import os
import subprocess
import sys

import pytest

from setmembership.cli import ProgressBar, build_parser, main

FILES = ("metrics.json", "report.md", "fig4_tracking.png", "fig5_parameters.png", "fig6_falsifications.png",
         "sets_projections.png")
KEYS = ("controller", "estimator", "actuator_hz", "torque_data", "stable", "falsifications_per_interval",
        "theta_rel_error_end_of_interval", "rms_tracking_error", "max_tracking_error_after_1s", "peak_torque",
        "rms_torque", "wall_time_s")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    code = main(["reproduce", "--quick", "--out", str(out), "--no-progress"])
    return code, out


@pytest.mark.parametrize("args", [["--help"], ["reproduce", "--help"], ["compare", "--help"], ["robot", "--help"]])
def test_help_of_every_subcommand(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "usage: setmembership" in text
    if args[0] == "reproduce":
        assert "--quick" in text and "--out" in text
    if args[0] == "compare":
        assert "--plant" in text and "--trials" in text and "--workers" in text
    if args[0] == "robot":
        for opt in ("--controllers", "--trials", "--t-final", "--interval", "--payload", "--prior", "--seed",
                    "--workers"):
            assert opt in text


def test_python_dash_m_entry_point():
    proc = subprocess.run([sys.executable, "-m", "setmembership", "--help"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "reproduce" in proc.stdout and "compare" in proc.stdout


def test_unknown_subcommand_fails():
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["frobnicate"])
    assert exc.value.code != 0


@pytest.mark.long
def test_quick_reproduce_writes_every_file(quick_run):
    code, out = quick_run
    assert code == 0
    for name in FILES:
        path = out / name
        assert path.is_file() and path.stat().st_size > 0, name
    for name in FILES:
        if name.endswith(".png"):
            assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.long
def test_quick_metrics_are_sane(quick_run):
    _, out = quick_run
    text = (out / "metrics.json").read_text()
    # strict JSON: NaN / Infinity would be parsed as constants; missing numbers are null
    m = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    runs = m["runs"]
    assert {r["controller"] for r in runs} == {"unfalsified", "slotine-li", "kalman"}
    assert {r["estimator"] for r in runs if r["controller"] == "unfalsified"} == {"lp", "ellipsoid", "validated"}
    assert {r["actuator_hz"] for r in runs} == {None, 20, 5}
    assert {r["torque_data"] for r in runs} == {"applied", "commanded"}
    for r in runs:
        for key in KEYS:
            assert key in r, key
        assert len(r["falsifications_per_interval"]) == 10
        assert len(r["theta_rel_error_end_of_interval"]) == 10
        for key in ("rms_tracking_error", "max_tracking_error_after_1s", "peak_torque", "rms_torque"):
            assert len(r[key]) == 2
        assert all(c is None or (isinstance(c, int) and c >= 0) for c in r["falsifications_per_interval"])
        assert isinstance(r["stable"], bool)
    lp = [r for r in runs if r["controller"] == "unfalsified" and r["estimator"] == "lp"
          and r["actuator_hz"] is None and r["torque_data"] == "applied"]
    assert len(lp) == 1
    lp = lp[0]
    assert lp["stable"]
    ends = [e for e in lp["theta_rel_error_end_of_interval"] if e is not None]
    assert len(ends) >= 2 and max(ends) < 0.02  # converged in every simulated interval
    assert all(c >= 1 for c in lp["falsifications_per_interval"][:2])
    # Slotine-Li with the 5 Hz actuator blows up and still has an entry
    sl5 = [r for r in runs if r["controller"] == "slotine-li" and r["actuator_hz"] == 5]
    assert sl5 and not sl5[0]["stable"]
    assert all(math.isfinite(r["wall_time_s"]) for r in runs if r["wall_time_s"] is not None)


@pytest.mark.long
def test_quick_metrics_have_units(quick_run):
    _, out = quick_run
    m = json.loads((out / "metrics.json").read_text())
    units = m["units"]
    assert units["max_tracking_error_after_1s"].startswith("rad")
    assert units["theta_rel_error_end_of_interval"].startswith("fraction")
    assert units["peak_torque"].startswith("N m")

    def numeric(v):
        return isinstance(v, (int, float)) and not isinstance(v, bool) or (
            isinstance(v, list) and any(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v))

    for r in m["runs"]:
        missing = [k for k, v in r.items() if numeric(v) and k not in units]
        assert not missing, missing  # every number says its unit
    for k in ("wall_time_s", "warm_up_s", "tracking_max_error_deg"):
        assert k in units and isinstance(m[k], (int, float))


@pytest.mark.long
def test_quick_report_has_claims_table(quick_run):
    _, out = quick_run
    text = (out / "report.md").read_text()
    assert "| Claim of the paper | Paper | Measured here | Verdict | Over the draws | Why |" in text
    for claim in ("Fig. 4", "Fig. 5", "Fig. 6", "Slotine-Li with the 5 Hz actuator"):
        assert claim in text
    assert "Quick smoke run" in text
    assert "Which torque is data" in text and "Sampling period" in text


def test_progress_bar_only_after_delay():
    import io

    buf = io.StringIO()
    bar = ProgressBar("x", stream=buf, delay=60.0)
    bar(1, 10, "step")
    assert buf.getvalue() == ""  # short runs print nothing
    bar(10, 10, "done")  # the end is always shown
    bar.close()
    assert "10/10" in buf.getvalue() and "(100%)" in buf.getvalue() and buf.getvalue().endswith("\n")


def test_progress_to_a_non_terminal_is_plain_lines():
    import io

    buf = io.StringIO()  # not a terminal, like a redirected stderr
    bar = ProgressBar("reproduce", stream=buf, delay=0.0, unit="s simulated", interval=0.0)
    for k in range(6):
        bar(k, 5, f"run {k}")
    bar.write("a message")
    bar.close()
    text = buf.getvalue()
    assert "\r" not in text and "\x1b" not in text  # no carriage-return frames, no terminal codes
    lines = text.splitlines()
    assert len(lines) == 7 and lines[-2].startswith("reproduce: 5/5 s simulated (100%)")
    assert lines[-1] == "a message"


def test_progress_on_a_terminal_uses_tqdm():
    import io

    pytest.importorskip("tqdm")

    class Tty(io.StringIO):
        def isatty(self):
            return True

    buf = Tty()
    bar = ProgressBar("compare", stream=buf, delay=0.0, unit="trials")
    for k in range(4):
        bar(k, 3, "t")
    bar.close()
    assert bar._tqdm_class is not None
    assert "\r" in buf.getvalue() and "3/3" in buf.getvalue()


def test_compile_notice_only_when_numba_compiles(capsys):
    import numba

    from setmembership.cli import COMPILING_MESSAGE, _CompileNotice

    @numba.njit  # a fresh function: compiles on its first call
    def f(x):
        return x + 1

    said = []
    with _CompileNotice(said.append) as notice:
        f(1)
        f(2.0)  # a second compilation: the message once, the group once
    assert said[:2] == [COMPILING_MESSAGE, "  compiling test_cli"], said
    assert len(said) == 3 and said[2].startswith("compiled in ") and "test_cli" in said[2], said
    assert list(notice.seconds) == ["test_cli"] and notice.seconds["test_cli"] > 0
    said.clear()
    with _CompileNotice(said.append):
        f(3)  # compiled already: nothing to wait for
    assert said == []


def _one_error_line(capsys, args):
    """Run the CLI; it must exit 2 with one line `setmembership: error: ...` and no traceback."""
    with pytest.raises(SystemExit) as exc:
        main(args)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("setmembership: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("args, expect", [
    (["compare", "--noise", "0"], "--noise"),
    (["compare", "--noise", "nan"], "--noise"),
    (["compare", "--noise", "inf"], "--noise"),
    (["compare", "--noise", "-0.1"], "--noise"),
    (["compare", "--noise", "abc"], "--noise"),
    (["compare", "--workers", "0"], "--workers"),
    (["compare", "--seed", "-1"], "--seed"),
    (["compare", "--trials", "0"], "--trials"),
    (["compare", "--samples", "1"], "--samples"),
    (["compare", "--trials", "2.5"], "--trials"),
    (["compare", "--plant", "pendulum"], "--plant"),
    (["reproduce", "--workers", "0"], "--workers"),
    (["reproduce", "--draws", "0"], "--draws"),
    (["reproduce", "--seed", "-1"], "--seed"),
    (["reproduce", "--workers", "-3"], "--workers"),
    (["frobnicate"], "invalid choice"),
    ([], "required"),
    (["robot", "r2d2"], "invalid choice"),
    (["robot", "--trials", "0"], "--trials"),
    (["robot", "--trials", "1.5"], "--trials"),
    (["robot", "--controllers", "ellipsoid,kalmann"], "unknown controller 'kalmann'"),
    (["robot", "--controllers", ","], "--controllers"),
    (["robot", "--t-final", "0"], "--t-final"),
    (["robot", "--slow-t-final", "inf"], "--slow-t-final"),
    (["robot", "--interval", "-1"], "--interval"),
    (["robot", "--interval", "2", "--t-final", "2"], "--interval (2 s) must be below --t-final"),
    (["robot", "--payload", "0"], "positive"),
    (["robot", "--payload", "heavy"], "--payload"),
    (["robot", "--payload", "spiral:3"], "PROFILE one of switch, ramp"),
    (["robot", "--payload", "ramp:-2"], "positive"),
    (["robot", "--payload", "ramp", "--controllers", "ellipsoid"], "none of --controllers runs with --payload ramp"),
    (["robot", "--prior", "1"], "REL,ABS"),
    (["robot", "--prior", "0,0"], "not both 0"),
    (["robot", "--prior", "1,nan"], "--prior"),
    (["robot", "--seed", "-1"], "--seed"),
    (["robot", "--workers", "0"], "--workers"),
    (["robot", "ur5", "--controllers", "exact-polytope"], "at most 16 parameters"),
])
def test_bad_arguments_are_one_line_errors(capsys, args, expect):
    assert expect in _one_error_line(capsys, args)


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_bad_output_directories_are_one_line_errors(capsys, tmp_path, command):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert "not a directory" in _one_error_line(capsys, [command, "--out", str(afile)])
    assert "not a directory" in _one_error_line(capsys, [command, "--out", str(afile / "sub")])
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious")
    assert "thesis.tex" in _one_error_line(capsys, [command, "--out", str(foreign)])
    assert (foreign / "thesis.tex").read_text() == "precious"


def test_unwritable_output_fails_before_computing(capsys, tmp_path, monkeypatch):
    import setmembership.experiments.compare as cmp

    def never(*a, **k):
        raise AssertionError("computed although the output directory is unusable")

    monkeypatch.setattr(cmp, "compare", never)
    if os.path.isdir("/proc/self"):  # Linux: /proc refuses new directories, even to root
        line = _one_error_line(capsys, ["compare", "--out", "/proc/no/such/dir"])
        assert "cannot create /proc/no/such/dir" in line and "does not accept new directories" in line
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.geteuid() != 0:  # root may write anywhere
            assert "cannot write" in _one_error_line(capsys, ["compare", "--out", str(locked / "out")])
    finally:
        locked.chmod(0o700)


def test_bad_arguments_in_a_subprocess_exit_2_without_traceback():
    proc = subprocess.run([sys.executable, "-m", "setmembership", "compare", "--noise", "0"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "setmembership: error: argument --noise: must be a positive finite number, got 0 "
        "(see 'setmembership compare --help')"]


def test_version(capsys):
    import setmembership

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"setmembership {setmembership.__version__}"


def _tiny_specs(quick=False, t_final=5.0):
    """Two cheap runs instead of the reproduction's thirty (the output logic is what is tested)."""
    return [{"controller": c, "estimator": e, "actuator_hz": None, "torque_data": "applied", "t_final": 0.2,
             "shortened": True, "heavy": False} for c, e in (("unfalsified", "ellipsoid"), ("slotine-li", None))]


def _old_run(path):
    path.mkdir(parents=True)
    for name in ("metrics.json", "report.md", "fig4_tracking.png", "fig5_parameters.png", "fig6_falsifications.png"):
        (path / name).write_text(f"old {name}")
    return {p.name: p.read_text() for p in path.iterdir()}


def _leftovers(parent):
    return [p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name]


def test_interrupted_reproduce_leaves_the_old_directory_intact(tmp_path, monkeypatch, capsys):
    from setmembership import plotting
    from setmembership.experiments import paper

    out = tmp_path / "r"
    before = _old_run(out)
    monkeypatch.setattr(paper, "run_specs", _tiny_specs)
    written = []

    def interrupt(runs, path):  # Ctrl-C after fig4 and fig5 are written, as in the user's report
        written.extend(os.listdir(os.path.dirname(path)))
        raise KeyboardInterrupt

    monkeypatch.setattr(plotting, "fig6_falsifications", interrupt)
    code = main(["reproduce", "--out", str(out), "--no-progress"])
    assert code == 130
    assert "fig4_tracking.png" in written and "fig5_parameters.png" in written  # the interruption was late
    assert {p.name: p.read_text() for p in out.iterdir()} == before
    assert _leftovers(tmp_path) == []
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"setmembership: interrupted; {out} was left as it was"


def test_reproduce_replaces_the_old_directory_as_a_whole(tmp_path, monkeypatch, capsys):
    from setmembership.experiments import paper

    out = tmp_path / "r"
    _old_run(out)
    monkeypatch.setattr(paper, "run_specs", _tiny_specs)
    assert main(["reproduce", "--out", str(out), "--no-progress", "--no-figures"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "report.md"]  # no stale figures
    report = (out / "report.md").read_text()
    assert ".png" not in report and "No figures were written" in report
    assert json.loads((out / "metrics.json").read_text())["files"] == ["metrics.json", "report.md"]
    assert "replacing the previous run" in capsys.readouterr().out
    assert _leftovers(tmp_path) == []


def test_output_under_a_missing_root_is_created(tmp_path):
    out = tmp_path / "a" / "b" / "c"
    code = main(["compare", "--plant", "arx", "--trials", "1", "--samples", "12", "--workers", "1",
                 "--out", str(out), "--no-progress", "--no-figures"])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["compare.json"]
    assert _leftovers(out.parent) == []


@pytest.mark.long
def test_user_text_has_no_in_house_words(quick_run, capsys):
    _, out = quick_run
    texts = [(out / "report.md").read_text()]
    for args in (["--help"], ["reproduce", "--help"], ["compare", "--help"]):
        with pytest.raises(SystemExit):
            main(args)
        texts.append(capsys.readouterr().out)
    for text in texts:
        for word in ("SPEC", "design card", "seed paper"):
            assert word not in text


def test_cli_compare_serial(tmp_path, capsys):
    code = main(["compare", "--plant", "arx", "--trials", "2", "--samples", "30", "--workers", "1",
                 "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    assert (tmp_path / "compare.json").is_file() and (tmp_path / "compare.png").is_file()
    assert "truth contained: ellipsoid True, parallelotope True, exact polytope True, polytope True" in capsys.readouterr().out


def test_library_core_does_not_import_matplotlib():
    code = ("import sys, setmembership, setmembership.experiments.paper, setmembership.experiments.compare, setmembership.cli; "
            "print('matplotlib' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


def test_quick_says_that_it_does_not_use_workers(tmp_path, monkeypatch, capsys):
    from setmembership.experiments import paper

    monkeypatch.setattr(paper, "run_specs", _tiny_specs)
    assert main(["reproduce", "--quick", "--workers", "2", "--out", str(tmp_path / "q"), "--no-progress",
                 "--no-figures"]) == 0
    assert "--quick runs in one process (--workers 2 not used)" in capsys.readouterr().err


def test_compare_without_matplotlib_skips_the_figure_and_says_so(tmp_path, capsys, monkeypatch):
    from setmembership import plotting

    monkeypatch.setattr(plotting, "available", lambda: False)
    out = tmp_path / "new"
    out.mkdir()  # an empty directory: nothing is replaced
    code = main(["compare", "--plant", "arx", "--trials", "2", "--samples", "30", "--workers", "1",
                 "--out", str(out), "--no-progress"])
    cap = capsys.readouterr()
    assert code == 0
    assert (out / "compare.json").is_file() and not (out / "compare.png").exists()
    assert "figures skipped: matplotlib is not installed" in cap.err
    assert "replacing the previous run" not in cap.out
    assert main(["compare", "--plant", "arx", "--trials", "2", "--samples", "30", "--workers", "1",
                 "--out", str(out), "--no-progress", "--no-figures"]) == 0
    assert "(replacing the previous run)" in capsys.readouterr().out


def test_interrupt_during_the_final_delete_says_the_new_run_is_in_place(tmp_path, capsys, monkeypatch):
    import shutil

    import setmembership.experiments.output as output_dir

    out = tmp_path / "res"
    assert main(["compare", "--plant", "arx", "--trials", "2", "--samples", "30", "--workers", "1",
                 "--out", str(out), "--no-progress", "--no-figures"]) == 0
    capsys.readouterr()
    real_rmtree = shutil.rmtree
    calls = []

    def interrupted_once(path, *a, **k):
        calls.append(path)
        if ".old-" in os.path.basename(path) and len(calls) == 1:
            raise KeyboardInterrupt
        return real_rmtree(path, *a, **k)

    monkeypatch.setattr(output_dir.shutil, "rmtree", interrupted_once)
    assert main(["compare", "--plant", "arx", "--trials", "3", "--samples", "30", "--workers", "1",
                 "--out", str(out), "--no-progress", "--no-figures"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interrupted after the new results were written to" in err[0], err
    assert json.loads((out / "compare.json").read_text())["trials"] == 3  # the new run is in place
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".res")]  # no hidden leftovers


def test_a_status_prints_its_name():
    from setmembership import Status

    assert str(Status.UPDATED) == "UPDATED" and f"{Status.UNRESOLVED}" == "UNRESOLVED"
    assert f"{Status.RESET:d}" == "3" and Status.INCONSISTENT == 2


def test_robot_two_link_multi_trial_run(tmp_path, capsys):
    """`robot two-link`: K perturbed runs per controller, medians and ranges of the per-run numbers,
    the table written from the JSON; the two-link arm needs no Pinocchio (the compiled loop)."""
    import numpy as np

    from setmembership.experiments.robot import render_table

    out = tmp_path / "two"
    assert main(["robot", "two-link", "--trials", "3", "--t-final", "1.2", "--interval", "0.4",
                 "--controllers", "ellipsoid,parallelotope,exact-polytope,lp-rls,true-parameter,"
                 "parallelotope-payload-drift", "--workers", "1", "--no-progress", "--no-figures", "--out", str(out)]) == 0
    m = json.loads((out / "robot_metrics.json").read_text())
    assert (out / "robot_table.md").read_text() == render_table(m)
    assert "median [min, max]" in capsys.readouterr().out
    runs = m["switch"]["runs"]
    assert [r["controller"] for r in runs] == [c for c in ("ellipsoid", "parallelotope", "exact-polytope", "lp-rls",
                                                           "true-parameter") for _ in range(3)]
    lp_rls = [r for r in runs if r["controller"] == "lp-rls"]
    assert all(r["stable"] and r["tracks"] and r["compute_s"] > 0 for r in lp_rls)
    assert "(all of them)" in m["switch"]["compute_kind"]["lp-rls"]
    for name, summ in m["switch"]["summary"].items():
        rms = [r["rms_after_mrad"] for r in runs if r["controller"] == name]
        assert summ["runs"] == 3 and summ["rms_after_mrad"]["median"] == pytest.approx(float(np.median(rms)))
        assert summ["rms_after_mrad"]["min"] == min(rms) and summ["rms_after_mrad"]["max"] == max(rms)
        assert summ["tracking_runs"] == sum(r["tracks"] for r in runs if r["controller"] == name)
        # three switching intervals of 0.4 s in 1.2 s
        assert len(summ["falsifications_per_interval_median"]) == 3
    # trial 0 is the nominal experiment, the others are drawn (the same draws for every controller)
    pert = {r["trial"]: r["perturbation"] for r in runs if r["controller"] == "ellipsoid"}
    assert pert[0]["phase"] == [0.0, 0.0] and pert[0]["bound_scale"] == 1.0
    assert pert[1]["phase"] != pert[2]["phase"] and 0 < abs(pert[1]["bound_scale"] - 1.0) <= 1e-9
    assert all(r["perturbation"] == pert[r["trial"]] for r in runs)
    floor = [r for r in runs if r["controller"] == "true-parameter"]
    assert all(r["tracks"] and r["falsifications"] == 0 for r in floor)
    assert all(r["empty_set_samples"] == 0 for r in runs)  # the true parameter is never falsified
    pay = m["ramp"]["runs"]
    assert {r["controller"] for r in pay} == {"parallelotope-payload-drift", "true-parameter"}
    assert all(r["empty_set_samples"] == 0 for r in pay)  # the drift set holds the moving true parameter


def test_robot_runs_on_any_executor():
    """run_robot on a thread pool gives the per-run numbers of the serial executor (the runs are deterministic)."""
    from concurrent.futures import ThreadPoolExecutor

    from setmembership.experiments.compare import SerialExecutor
    from setmembership.experiments.robot import run_robot

    import tempfile

    kw = dict(controllers=["ellipsoid", "true-parameter"], trials=2, t_final=0.6, interval=0.3,
              profiles=("switch",), figures=False)
    with tempfile.TemporaryDirectory() as tmp:
        a = run_robot("two-link", os.path.join(tmp, "a"), executor=SerialExecutor(), **kw)
        with ThreadPoolExecutor(2) as pool:
            b = run_robot("two-link", os.path.join(tmp, "b"), executor=pool, **kw)
    key = ("controller", "trial", "rms_after_mrad", "max_after_mrad", "falsifications")
    assert [[r[k] for k in key] for r in a["switch"]["runs"]] == [[r[k] for k in key] for r in b["switch"]["runs"]]
    with pytest.raises(ValueError, match="trials"):
        run_robot("two-link", "unused", trials=0, **{k: v for k, v in kw.items() if k != "trials"})
    with pytest.raises(ValueError, match="name"):
        run_robot("r2d2", "unused", **kw)
