"""The command-line tool: --help everywhere, `reproduce --quick` writes every file with sane metrics."""

import json
import math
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


@pytest.mark.parametrize("args", [["--help"], ["reproduce", "--help"], ["compare", "--help"]])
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


def test_python_dash_m_entry_point():
    proc = subprocess.run([sys.executable, "-m", "setmembership", "--help"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "reproduce" in proc.stdout and "compare" in proc.stdout


def test_unknown_subcommand_fails():
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["frobnicate"])
    assert exc.value.code != 0


def test_quick_reproduce_writes_every_file(quick_run):
    code, out = quick_run
    assert code == 0
    for name in FILES:
        path = out / name
        assert path.is_file() and path.stat().st_size > 0, name
    for name in FILES:
        if name.endswith(".png"):
            assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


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


def test_quick_report_has_claims_table(quick_run):
    _, out = quick_run
    text = (out / "report.md").read_text()
    assert "| Claim of the paper | Paper | Measured here | Verdict | Why |" in text
    for claim in ("Fig. 4", "Fig. 5", "Fig. 6", "Slotine-Li with the 5 Hz actuator"):
        assert claim in text
    assert "Quick smoke run" in text
    assert "Which torque is data" in text and "Sampling period" in text


def test_progress_bar_only_after_delay(capsys):
    import io

    buf = io.StringIO()
    bar = ProgressBar("x", stream=buf, delay=60.0)
    bar(1, 10, "step")
    assert buf.getvalue() == ""  # short runs print nothing
    bar(10, 10, "done")  # the end is always shown
    bar.close()
    assert "100.0%" in buf.getvalue() and buf.getvalue().endswith("\n")


def test_cli_compare_serial(tmp_path, capsys):
    code = main(["compare", "--plant", "arx", "--trials", "2", "--samples", "30", "--workers", "1",
                 "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    assert (tmp_path / "compare.json").is_file() and (tmp_path / "compare.png").is_file()
    assert "truth contained: ellipsoid True, polytope True" in capsys.readouterr().out


def test_library_core_does_not_import_matplotlib():
    code = ("import sys, setmembership, setmembership.paper, setmembership.compare, setmembership.cli; "
            "print('matplotlib' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"
