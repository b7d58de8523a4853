"""The ``setmembership`` command-line tool.

Sub-commands:

* ``setmembership reproduce [--out results] [--quick] [--workers K] [--draws D] [--seed N]`` -- the
  simulation of Tsao and Safonov's paper for every controller and actuator,
  with figures, ``metrics.json`` and ``report.md``
  (:func:`setmembership.experiments.paper.reproduce`);
* ``setmembership compare --plant arx|arm [--trials N] [--samples N] [--noise X]
  [--out DIR] [--workers K]`` -- ellipsoid against exact polytope over random
  trials (:func:`setmembership.experiments.compare.compare`); with ``--drift DELTA
  [--motion walk|ramp] [--plant regression|arm]`` every estimator with a drift
  step against the exact set of a drifting parameter
  (:func:`setmembership.experiments.compare.compare_drift`);
* ``setmembership robot [ur5|panda|...|two-link] [--controllers A,B] [--trials K]
  [--t-final S] [--slow-t-final S] [--interval S] [--payload MASS|PROFILE[:MASS]]
  [--prior REL,ABS] [--seed N] [--workers K] [--out DIR]`` -- the paper's
  load-switching experiment (and a slowly varying payload) on a robot arm from
  its URDF, K perturbed runs per controller (needs the extra ``robots``;
  :func:`setmembership.experiments.robot.run_robot`);
* ``setmembership identify LOG [--robot ur5|panda|PATH.urdf] [--friction ...]
  [--cutoff HZ] [--split F] [--margin M] [--estimators ...] [--out DIR]`` --
  bounded-error identification from a measured log (NPZ or CSV) with guaranteed
  torque bands on its held-out part (:func:`setmembership.experiments.identify.identify`).

``python -m setmembership`` is the same tool.

Output directories. ``--out`` is checked before anything is computed. The
files are written into a temporary directory next to it, which then replaces
``--out`` as a whole: after a run it holds exactly that run's files; an
interrupted or failed run leaves it as it was. Missing parent directories are
created. An existing ``--out`` that holds files the command does not write is
refused (it would be deleted with the old directory).

Errors. Bad arguments and unusable output directories end the tool with one
line ``setmembership: error: ...`` on stderr and exit status 2; Ctrl-C ends it
with one line and status 130.

Progress goes to stderr: a tqdm bar on a terminal (when tqdm is installed),
plain lines otherwise (a log file gets no ``\\r`` frames).
"""

import argparse
import math
import os
import sys
import time

__all__ = ["main", "build_parser", "ProgressBar"]

_PROG = "setmembership"

#: The message shown when numba is about to compile (a cold cache).
COMPILING_MESSAGE = "compiling numba kernels (first run only: about a minute on 2 cores)..."


class ProgressBar:
    """Progress on stderr: a tqdm bar on a terminal, plain lines elsewhere.

    Nothing is shown before ``delay`` seconds (short runs print nothing),
    except the end. On a terminal the bar is tqdm's (rate, ETA); when the
    stream is not a terminal (a log file, a pipe) or tqdm is not installed,
    each update prints one plain line, at most one every ``interval`` seconds,
    so that a log never receives carriage-return frames.

    Parameters
    ----------
    label : str
        Text before the bar.
    stream : file, optional
        Default ``sys.stderr``.
    delay : float
        Seconds before anything is shown.
    unit : str
        Unit of ``done`` and ``total``.
    interval : float
        Minimum seconds between two plain lines.
    eta : bool
        Show the time left. Only meaningful when the units cost about the
        same (trials); ``reproduce``'s runs differ in cost by a factor 1000
        per simulated second, so there it would mislead.
    """

    def __init__(self, label, stream=None, delay=1.0, unit="it", interval=2.0, eta=True):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.delay = float(delay)
        self.unit = unit
        self.interval = float(interval)
        self.eta = bool(eta)
        self.t0 = self._t_rate = time.perf_counter()
        self._tqdm = None
        self._last_line = -math.inf
        self.shown = False
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty and isatty())
        self._tqdm_class = None
        if self.terminal:
            try:
                from tqdm import tqdm
            except ImportError:  # tqdm is optional (extras "paper", "compare"): plain lines then
                tqdm = None
            self._tqdm_class = tqdm

    def __call__(self, done, total, text=""):
        """Report ``done`` of ``total`` units; ``text`` names the current step."""
        if done == 0:  # (re)start of the measured work, e.g. after a warm-up: the rate counts from here
            self._t_rate = time.perf_counter()
            if self._tqdm is not None:
                self._tqdm.reset(total=total)
        if self._tqdm_class is not None:
            if self._tqdm is None:
                fmt = None if self.eta else ("{desc}: {percentage:3.0f}%|{bar}| {n:g}/{total:g} {unit} "
                                             "[{elapsed}{postfix}]")
                self._tqdm = self._tqdm_class(total=total, desc=self.label, unit=self.unit, file=self.stream,
                                              delay=self.delay, leave=True, dynamic_ncols=True, bar_format=fmt)
            self._tqdm.update(done - self._tqdm.n)
            self._tqdm.set_postfix_str(str(text)[:40])
            self.shown = True
            return
        now = time.perf_counter()
        elapsed = now - self.t0
        final = done >= total
        if not final and (elapsed < self.delay or now - self._last_line < self.interval):
            return
        self._last_line = now
        frac = 0.0 if total <= 0 else min(1.0, max(0.0, done / total))
        eta = (f", about {(now - self._t_rate) * (1 - frac) / frac:.0f} s left"
               if self.eta and 0 < frac < 1 else "")
        self.stream.write(f"{self.label}: {done:g}/{total:g} {self.unit} ({100 * frac:.0f}%), "
                          f"{elapsed:.1f} s{eta}: {text}\n")
        self.stream.flush()
        self.shown = True

    def write(self, text):
        """Print a line of ``text`` without breaking the bar."""
        if self._tqdm is not None:
            self._tqdm.write(text, file=self.stream)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self):
        """End the bar (if one was shown)."""
        if self._tqdm is not None:
            self._tqdm.close()
            self._tqdm = None


class _CompileNotice:
    """Say when numba compiles, per kernel group, and how long each group took.

    numba broadcasts ``"numba:compile"`` only on a cache miss (loading compiled
    code from the on-disk cache is silent), so nothing is said on a warm cache.
    On a cold one, :data:`COMPILING_MESSAGE` comes first, then one line per
    group (the module whose kernel starts a compilation: ``kernels.ellipsoid``,
    ``simulate``, ...) as it starts, and at the end one line with the seconds
    each group took (its kernels and everything they inline; compilations in
    worker processes are not seen here).
    """

    def __init__(self, write):
        self.write = write
        self.said = False
        self._listener = None
        self.seconds = {}  # group -> seconds of its top-level compilations

    def __enter__(self):
        try:
            from numba.core import event
        except ImportError:  # pragma: no cover - numba without the event API: say nothing
            return self

        notice = self
        stack = []
        pid = os.getpid()

        class _Listener(event.Listener):
            def on_start(self, ev):
                if os.getpid() != pid:  # a forked worker inherited the listener: only this process speaks
                    return
                if not notice.said:
                    notice.said = True
                    notice.write(COMPILING_MESSAGE)
                if not stack:  # a top-level compilation: its callees are part of it
                    group = _kernel_group(ev)
                    if group not in notice.seconds:
                        notice.seconds[group] = 0.0
                        notice.write(f"  compiling {group}")
                    stack.append((group, time.perf_counter()))
                else:
                    stack.append(None)

            def on_end(self, ev):
                if os.getpid() != pid:
                    return
                top = stack.pop() if stack else None
                if top is not None:
                    notice.seconds[top[0]] += time.perf_counter() - top[1]

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc):
        if self._listener is not None:
            from numba.core import event

            event.unregister("numba:compile", self._listener)
            if self.seconds and exc[0] is None:
                total = sum(self.seconds.values())
                parts = ", ".join(f"{g} {t:.1f} s" for g, t in sorted(self.seconds.items(), key=lambda kv: -kv[1]))
                self.write(f"compiled in {total:.1f} s ({parts}); later runs load it from the cache")
        return False


def _kernel_group(ev):
    """The module of the kernel a compile event is for, without the package prefix."""
    func = getattr(ev.data.get("dispatcher"), "py_func", None) if isinstance(ev.data, dict) else None
    module = getattr(func, "__module__", None) or "numba"
    return module[len("setmembership."):] if module.startswith("setmembership.") else module


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line ``setmembership: error: ...`` (exit status 2)."""

    def error(self, message):
        sub = self.prog[len(_PROG):].strip()
        hint = f" (see '{self.prog} --help')" if sub else f" (see '{_PROG} --help')"
        self.exit(2, f"{_PROG}: error: {message}{hint}\n")


# --- argument types: each rejects a bad value with a one-line reason ---------

def _int(text):
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def _positive_int(text):
    v = _int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _samples(text):
    v = _int(text)
    if v < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {v}")
    return v


def _seed(text):
    v = _int(text)
    if v < 0:  # numpy's generators take non-negative seeds only
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _noise(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return v


def _drift(text):
    v = _noise(text)
    if v > 1e100:
        raise argparse.ArgumentTypeError(f"must be a drift per sample below 1e100, got {text}")
    return v


def _controllers(text):
    from .experiments.robot import CONTROLLERS, PAYLOAD_CONTROLLERS

    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list of controllers")
    known = CONTROLLERS + PAYLOAD_CONTROLLERS[:-1]
    for c in names:
        if c not in known:
            raise argparse.ArgumentTypeError(f"unknown controller {c!r} (known: {', '.join(known)})")
    return list(dict.fromkeys(names))


def _payload(text):
    """``MASS``, ``PROFILE`` or ``PROFILE:MASS`` -> (profiles, mass or None)."""
    from .experiments.robot import PAYLOAD_PROFILES

    head, _, tail = text.partition(":")
    if head in PAYLOAD_PROFILES:
        profiles, mass_text = (head,), tail
    elif tail:
        raise argparse.ArgumentTypeError(f"expected MASS, PROFILE or PROFILE:MASS with PROFILE one of "
                                         f"{', '.join(PAYLOAD_PROFILES)}, got {text!r}")
    else:
        profiles, mass_text = None, head
    if not mass_text:
        return profiles, None
    try:
        mass = float(mass_text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a mass in kg or a profile ({', '.join(PAYLOAD_PROFILES)}), "
                                         f"got {text!r}") from None
    if not (math.isfinite(mass) and mass > 0):
        raise argparse.ArgumentTypeError(f"the payload mass must be a positive finite number of kg, got {mass_text}")
    return profiles, mass


def _prior(text):
    """``REL,ABS``: the prior box's relative and absolute half-widths."""
    parts = text.split(",")
    try:
        rel, ab = (float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected REL,ABS (two numbers), got {text!r}") from None
    if not (math.isfinite(rel) and math.isfinite(ab) and rel >= 0 and ab >= 0 and rel + ab > 0):
        raise argparse.ArgumentTypeError(f"REL and ABS must be finite, >= 0 and not both 0, got {text!r}")
    return rel, ab


def _check_robot(parser, args):
    """The combinations of robot's options that do not go together (reported before any work)."""
    from .experiments.robot import CONTROLLERS, PAYLOAD_CONTROLLERS

    if not args.interval < args.t_final:
        parser.error(f"--interval ({args.interval:g} s) must be below --t-final ({args.t_final:g} s): the "
                     "errors are reported after the first interval")
    if args.name not in ("two-link",) and args.controllers and "exact-polytope" in args.controllers:
        parser.error("--controllers exact-polytope needs at most 16 parameters (the two-link arm)")
    profiles = args.payload[0]
    if args.controllers and profiles:
        pool = CONTROLLERS if profiles == ("switch",) else PAYLOAD_CONTROLLERS
        if not any(c in pool for c in args.controllers):
            parser.error(f"none of --controllers runs with --payload {profiles[0]} "
                         f"(its controllers: {', '.join(pool)})")


def _fraction(text):
    v = _noise(text)
    if not v < 1:
        raise argparse.ArgumentTypeError(f"must be in (0, 1), got {text}")
    return v


def _log_file(text):
    if not os.path.isfile(text):
        raise argparse.ArgumentTypeError(f"no such file: {text}")
    if os.path.splitext(text)[1].lower() not in (".npz", ".csv"):
        raise argparse.ArgumentTypeError(f"expected a .npz or .csv log, got {text}")
    return text


def _robot_spec(text):
    if text in ("ur5", "ur10", "panda", "z1"):
        return text
    if text.lower().endswith(".urdf"):
        if not os.path.isfile(text):
            raise argparse.ArgumentTypeError(f"no such URDF file: {text}")
        return text
    raise argparse.ArgumentTypeError(f"expected ur5, ur10, panda, z1 or a path to a .urdf file, got {text!r}")


def _choices_list(allowed, allow_none=False):
    def parse(text):
        if allow_none and text == "none":
            return ()
        items = tuple(x.strip() for x in text.split(",") if x.strip())
        bad = [x for x in items if x not in allowed]
        if not items or bad or len(set(items)) != len(items):
            extra = " or none" if allow_none else ""
            raise argparse.ArgumentTypeError(f"expected a comma-separated subset of {','.join(allowed)}{extra}, "
                                             f"got {text!r}")
        return items

    return parse


def _check_compare(parser, args):
    """The combinations of compare's options that do not go together (reported before any work)."""
    if args.drift is None:
        if args.plant == "regression":
            parser.error("--plant regression goes with --drift (the drifting-parameter comparison)")
        if args.motion is not None:
            parser.error("--motion goes with --drift")
    elif args.plant == "arx":
        parser.error("--drift takes --plant regression or arm (an ARX model whose poles drift "
                     "may become unstable)")


def _out_dir(owned):
    def check(text):
        from .experiments.output import OutputDirectory, OutputDirError

        if not text:
            raise argparse.ArgumentTypeError("empty path")
        try:
            OutputDirectory(text, owned).check()
        except OutputDirError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    return check


def _replacing(path):
    """Whether writing ``path`` replaces an earlier run (an existing directory with files in it)."""
    return os.path.isdir(path) and bool(os.listdir(path))


def _figures(args, say):
    """``--no-figures`` negated, and False with a note on stderr when matplotlib is missing."""
    if getattr(args, "no_figures", False):
        return False
    from .plotting import MISSING_NOTE, available

    if not available():
        say(f"{_PROG}: note: {MISSING_NOTE}")
        return False
    return True


def _version():
    from . import __version__

    return f"{_PROG} {__version__}"


def build_parser():
    """The argument parser of the tool (one sub-parser per sub-command).

    Every argument is validated here, so that a bad value is reported before
    anything is computed.

    Returns
    -------
    argparse.ArgumentParser
    """
    from .experiments.compare import OUTPUT_FILES as COMPARE_FILES
    from .experiments.paper import OUTPUT_FILES as PAPER_FILES

    parser = _Parser(
        prog=_PROG,
        description="Set-membership estimation: reproduce the unfalsified adaptive control paper, "
                    "compare ellipsoid and polytope estimators, run the experiment on a robot arm, identify an "
                    "arm from a measured log.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="{reproduce,compare,robot,identify}", parser_class=_Parser)
    sub.required = True
    # the sub-parsers by name (filled as they are added): checks made after parsing report with the
    # sub-command's own usage and help hint
    parser.subcommands = sub.choices

    out_help = ("output directory (default: ./{}); created with its parents; an existing one is replaced "
                "as a whole once the new one is complete, and must hold only files this command writes")
    rep = sub.add_parser(
        "reproduce", help="run the paper's simulation and write figures, metrics.json, report.md",
        description="Run the two-link-arm scenario of Tsao and Safonov's unfalsified adaptive control paper "
                    "(ideal, 20 Hz, 5 Hz actuators) with the unfalsified controller (LP, ellipsoid and "
                    "validated centres), Slotine-Li and a Kalman baseline, for both readings of the torque "
                    "data; write PNG figures, metrics.json and report.md (each claim of the paper with a "
                    "computed verdict).")
    rep.add_argument("--out", default="results", type=_out_dir(PAPER_FILES), help=out_help.format("results"))
    rep.add_argument("--quick", action="store_true",
                     help="short smoke run (1 s horizon, fewer runs, one process, a few seconds after compilation)")
    rep.add_argument("--workers", type=_positive_int, default=None,
                     help="worker processes for the LP runs, >= 1 (default: min(2, CPUs); 1: no pool)")
    rep.add_argument("--draws", type=_positive_int, default=None,
                     help="draws of each cheap run, the nominal one included: every claim that reads one is also "
                          "judged on perturbed draws (disturbance phases, half-widths x (1 +- 1e-9)); >= 1 "
                          "(default 8, 3 with --quick; 1: nominal only)")
    rep.add_argument("--seed", type=_seed, default=0, help="seed of the perturbed draws, >= 0 (default 0)")
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.add_argument("--no-progress", action="store_true", help="no progress output")

    cmp_ = sub.add_parser(
        "compare", help="ellipsoid vs exact polytope over random trials",
        description="Ellipsoid (Fogel-Huang min-volume) against the exact polytope over random trials: "
                    "volume ratio, interval-hull width ratio per parameter, centre errors (ellipsoid centre, "
                    "LP inscribed-ball centre, interval-hull midpoint), containment of the truth, time per "
                    "sample (after an untimed warm-up in every process). Writes compare.json and compare.png "
                    "(with --drift: compare.json and a table; no figure).")
    cmp_.add_argument("--plant", choices=("arx", "arm", "regression"), default=None,
                      help="arx: 4-parameter ARX model (2 poles, 2 zeros); arm: the two-link arm; regression: "
                           "4 Gaussian regressors (with --drift only) (default arx, with --drift regression)")
    cmp_.add_argument("--trials", type=_positive_int, default=None,
                      help="random trials, >= 1 (default 20, with --drift 10)")
    cmp_.add_argument("--samples", type=_samples, default=None,
                      help="samples per trial, >= 2 (default 200, with --drift 300: the exact set is an LP over "
                           "all samples)")
    cmp_.add_argument("--drift", type=_drift, default=None, metavar="DELTA",
                      help="a drifting parameter, |theta_{k+1} - theta_k| <= DELTA per entry and sample, > 0: "
                           "compare every estimator with a drift step against the exact trajectory set")
    cmp_.add_argument("--motion", choices=("walk", "ramp"), default=None,
                      help="with --drift: a random walk inside the bound or a ramp at its largest speed "
                           "(default walk)")
    cmp_.add_argument("--noise", type=_noise, default=None,
                      help="noise bound, > 0 (default: 0.1 for arx, 2.0 N m for arm)")
    cmp_.add_argument("--seed", type=_seed, default=0, help="seed of the trials, >= 0 (default 0)")
    cmp_.add_argument("--out", default="compare_results", type=_out_dir(COMPARE_FILES),
                      help=out_help.format("compare_results"))
    cmp_.add_argument("--workers", type=_positive_int, default=None,
                      help="worker processes, >= 1 (default: CPUs; 1: run in this process)")
    cmp_.add_argument("--no-figures", action="store_true", help="skip the PNG figure (--drift draws none)")
    cmp_.add_argument("--no-progress", action="store_true", help="no progress output")

    from .experiments.robot import OUTPUT_FILES as ROBOT_FILES

    from .experiments.robot import CONTROLLERS, DEFAULT_CONTROLLERS, PAYLOAD_CONTROLLERS, PAYLOAD_PROFILES, ROBOTS

    rob = sub.add_parser(
        "robot", help="unfalsified control of a robot arm (URDF) over perturbed runs (extra 'robots')",
        description="Unfalsified adaptive computed-torque control of a robot arm of example-robot-data "
                    "through Pinocchio (or the paper's two-link arm): the payload switching every --interval s, "
                    "and a slowly varying payload; each controller runs --trials times with drawn disturbance "
                    "phases, strip half-widths changed by 1e-9 and drawn payloads. Writes robot_metrics.json "
                    "(every run), robot_table.md (median and range of every metric, tracks yes/no against a "
                    "stated threshold, compute per sample, real-time factor) and figures.")
    rob.add_argument("name", nargs="?", default="ur5", choices=ROBOTS,
                     help="the robot (default ur5: 6 joints, 36 base parameters)")
    rob.add_argument("--controllers", type=_controllers, default=None,
                     help="comma-separated, of: " + ", ".join(CONTROLLERS + PAYLOAD_CONTROLLERS[:-1])
                          + " (default: " + ", ".join(DEFAULT_CONTROLLERS) + ", exact-polytope on the two-link arm, "
                          "and every slowly-varying-payload controller)")
    rob.add_argument("--trials", type=_positive_int, default=10, help="runs per controller, >= 1 (default 10)")
    rob.add_argument("--t-final", type=_noise, default=2.0, help="horizon of the runs, s (default 2)")
    rob.add_argument("--slow-t-final", "--lp-t-final", dest="slow_t_final", type=_noise, default=0.6,
                     help="horizon of the validated and LP runs, s (default 0.6; their LPs grow with the data)")
    rob.add_argument("--interval", type=_noise, default=0.5,
                     help="time between payload switches, s (default 0.5); errors are reported after the first")
    rob.add_argument("--payload", type=_payload, default=(None, None), metavar="MASS|PROFILE[:MASS]",
                     help="payload mass in kg (default: the robot's, 5 kg on the UR5), and/or a profile: "
                          + " or ".join(PAYLOAD_PROFILES) + " (default both experiments)")
    rob.add_argument("--prior", type=_prior, default=None, metavar="REL,ABS",
                     help="prior box: nominal parameters +/- (REL |theta| + ABS) (default 1,1; two-link 10,1)")
    rob.add_argument("--seed", type=_seed, default=0, help="seed of the perturbed runs, >= 0 (default 0)")
    rob.add_argument("--workers", type=_positive_int, default=None,
                     help="worker processes, >= 1 (default: CPUs; 1: run in this process)")
    rob.add_argument("--out", default="robot_results", type=_out_dir(ROBOT_FILES),
                     help=out_help.format("robot_results"))
    rob.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rob.add_argument("--no-progress", action="store_true", help="no progress output")
    _identify_parser(sub, out_help)
    return parser


def _identify_parser(sub, out_help):
    from . import config
    from .experiments.identify import OUTPUT_FILES as IDENTIFY_FILES
    from .identification import ESTIMATORS

    ide = sub.add_parser(
        "identify", help="bounded-error identification from a measured log, guaranteed torque bands (extra 'robots')",
        description="From a robot log (NPZ with arrays t, q, tau and optionally qd; or CSV with columns t, q1..qn, "
                    "[qd1..qdn,] tau1..taun) to strips of the URDF arm's regressor (resampling, zero-phase "
                    "low-pass, differentiation), the smallest noise bound the training part admits (an "
                    "L-infinity fit), the estimators fed with margin times that bound, and their guaranteed "
                    "torque intervals on the held-out part. Writes identify.json, report.md, widths.md and a "
                    "figure per joint.")
    ide.add_argument("log", type=_log_file, help="the log file (.npz or .csv)")
    ide.add_argument("--robot", type=_robot_spec, default="panda",
                     help="ur5, ur10, panda, z1 (example-robot-data) or a .urdf file (default panda)")
    ide.add_argument("--friction", type=_choices_list(("viscous", "coulomb", "offset"), allow_none=True),
                     default=("viscous", "coulomb", "offset"),
                     help="friction terms per joint, comma-separated, or none (default viscous,coulomb,offset)")
    ide.add_argument("--armature", action="store_true", help="a rotor-inertia parameter per joint")
    ide.add_argument("--cutoff", type=_noise, default=config.IDENTIFY_CUTOFF_HZ,
                     help=f"low-pass cut-off, Hz (default {config.IDENTIFY_CUTOFF_HZ:g})")
    ide.add_argument("--split", type=_fraction, default=config.IDENTIFY_SPLIT,
                     help=f"share of the log used for training, in (0, 1); the rest is held out "
                          f"(default {config.IDENTIFY_SPLIT:g})")
    ide.add_argument("--margin", type=_noise, default=config.IDENTIFY_MARGIN,
                     help=f"noise bound as a multiple of the smallest consistent bound (default "
                          f"{config.IDENTIFY_MARGIN:g})")
    ide.add_argument("--estimators", type=_choices_list(ESTIMATORS), default=ESTIMATORS,
                     help=f"comma-separated subset of {','.join(ESTIMATORS)} (default all; polytope is the exact set)")
    ide.add_argument("--passes", type=_positive_int, default=1,
                     help="passes of the ellipsoid and the parallelotope over the training strips, >= 1 (later "
                          "passes in a random order tighten them; default 1)")
    ide.add_argument("--exact-rows", type=_int, default=config.IDENTIFY_EXACT_ROWS,
                     help=f"held-out rows the exact set is predicted on, about (two LPs each; default "
                          f"{config.IDENTIFY_EXACT_ROWS})")
    ide.add_argument("--out", default="identify_results", type=_out_dir(IDENTIFY_FILES),
                     help=out_help.format("identify_results"))
    ide.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ide.add_argument("--no-progress", action="store_true", help="no progress output")


def _identify(args, say):
    try:
        from .plants.urdf import URDFArm
    except ImportError as exc:
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return 2
    from .experiments.identify import identify, write_outputs
    from .identification import load_log

    if args.exact_rows < 0:
        print(f"{_PROG}: error: --exact-rows must be >= 0, got {args.exact_rows}", file=sys.stderr)
        return 2
    replacing = _replacing(args.out)
    try:
        kw = dict(friction=args.friction, armature=args.armature)
        arm = (URDFArm.from_urdf_file(args.robot, **kw) if args.robot.lower().endswith(".urdf")
               else URDFArm.from_example(args.robot, **kw))
        log = load_log(args.log, n_dof=arm.n_dof)
        if not args.no_progress:
            say(f"identify: {arm}, {log.t.size} samples")
        with _CompileNotice(say):
            result = identify(arm, log, cutoff=args.cutoff, split=args.split, margin=args.margin,
                              estimators=args.estimators, exact_rows=args.exact_rows, passes=args.passes)
    except (ValueError, ImportError) as exc:
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return 2
    files = write_outputs(result, args.out, figures=_figures(args, say))
    s = result.summary()
    print(f"smallest consistent bound s* = {s['smallest_bound']['s']:.4g} x the joint scales; bound used "
          f"{args.margin:g} s*; {s['n_train_strips']} training strips x {s['n_params']} parameters")
    for name, row in s["widths"].items():
        print(f"  {name}: median width {row['median_width_all']:.3g} N m, "
              f"{row['ratio_median_all']:.3g} x the exact set's, coverage {row['coverage_all']:.3f}, "
              f"inconsistent {s['fit'][name]['inconsistent']}")
    print(f"wrote {', '.join(files)} to {args.out}" + (" (replacing the previous run)" if replacing else ""))
    return 0


def _robot(args, bar, say):
    try:
        from .experiments.robot import render_table, run_robot

        if args.name != "two-link":
            from .plants.urdf import URDFArm  # noqa: F401  (Pinocchio is needed)
    except ImportError as exc:
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return 2
    from .experiments.output import SerialExecutor
    from .experiments.robot import PAYLOAD_PROFILES

    replacing = _replacing(args.out)
    profiles, mass = args.payload
    executor = SerialExecutor() if args.workers == 1 else None
    try:
        with _CompileNotice(say):
            m = run_robot(args.name, args.out, controllers=args.controllers, trials=args.trials,
                          t_final=args.t_final, slow_t_final=args.slow_t_final, interval=args.interval,
                          payload=mass, profiles=profiles or PAYLOAD_PROFILES, prior=args.prior, seed=args.seed,
                          workers=args.workers, executor=executor, figures=_figures(args, say), progress=bar)
    except ImportError as exc:
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return 2
    if bar is not None:
        bar.close()
    print(render_table(m))
    print(f"wrote {', '.join(m['files'])} to {args.out}" + (" (replacing the previous run)" if replacing else ""))
    return 0


def _reproduce(args, bar, say):
    from .experiments.paper import reproduce

    if args.quick and args.workers not in (None, 1):  # said, not silently dropped
        say(f"{_PROG}: note: --quick runs in one process (--workers {args.workers} not used)")
    replacing = _replacing(args.out)
    _figures(args, say)  # the note on a missing matplotlib, now; report.md says it too
    with _CompileNotice(say):
        m = reproduce(args.out, quick=args.quick, progress=bar, workers=args.workers, figures=not args.no_figures,
                      draws=args.draws, seed=args.seed)
    counts = {}
    for c in m["claims"]:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    draws = m["draws"]["count"]
    drawn = f" and {draws - 1} draws of the {len(m['draws']['runs'])} cheap ones" if draws > 1 else ""
    print(f"{len(m['runs'])} runs{drawn} in {m['wall_time_s']:.1f} s (warm-up {m['warm_up_s']:.1f} s); claims: "
          + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())))
    for c in m["claims"]:
        over = c.get("over_draws")
        spread = ""
        if over is not None and len(set(over["verdicts"])) > 1:
            spread = f" ({sum(v == c['verdict'] for v in over['verdicts'])} of {draws} draws)"
        print(f"  [{c['verdict']}{spread}] {c['claim']}")
    print(f"wrote {', '.join(m['files'])} to {args.out}" + (" (replacing the previous run)" if replacing else ""))
    return 0


def _compare_drift(args, bar, say):
    from .experiments.compare import compare_drift, render_drift_table, write_outputs
    from .experiments.output import SerialExecutor

    replacing = _replacing(args.out)
    executor = SerialExecutor() if args.workers == 1 else None
    with _CompileNotice(say):
        result = compare_drift(plant=args.plant or "regression", drift=args.drift, motion=args.motion or "walk",
                               trials=10 if args.trials is None else args.trials,
                               samples=300 if args.samples is None else args.samples, noise=args.noise,
                               seed=args.seed, executor=executor, workers=args.workers, progress=bar)
    if bar is not None:
        bar.close()
    files = write_outputs(result, args.out, figures=False)
    print(render_drift_table(result))
    print(f"wrote {', '.join(files)} to {args.out}" + (" (replacing the previous run)" if replacing else ""))
    return 0


def _compare(args, bar, say):
    from .experiments.compare import compare, write_outputs
    from .experiments.output import SerialExecutor

    if args.drift is not None:
        return _compare_drift(args, bar, say)
    replacing = _replacing(args.out)
    executor = SerialExecutor() if args.workers == 1 else None
    with _CompileNotice(say):
        summary = compare(plant=args.plant or "arx", trials=20 if args.trials is None else args.trials,
                          samples=200 if args.samples is None else args.samples, noise=args.noise,
                          seed=args.seed, executor=executor, workers=args.workers, progress=bar)
    if bar is not None:
        bar.close()
    files = write_outputs(summary, args.out, figures=_figures(args, say))
    s = summary["summary"]
    print(f"{summary['plant']}: {summary['trials']} trials x {summary['samples']} samples, noise "
          f"{summary['noise']:g}")
    print(f"  truth contained: ellipsoid {s['contains_ellipsoid']}, parallelotope {s['contains_parallelotope']}, "
          f"exact polytope {s['contains_exact_polytope']}, polytope {s['contains_polytope']}")
    for name, key in (("ellipsoid", "width_ratio_median"), ("parallelotope", "width_ratio_parallelotope_median"),
                      ("exact polytope", "width_ratio_exact_polytope_median")):
        print(f"  width ratio {name}/polytope (median per parameter): "
              + ", ".join(f"{v:.3g}" for v in s[key]))
    if s["volume_ratio_median"] is not None:
        par = s.get("volume_ratio_parallelotope_median")
        print(f"  volume ratio to the polytope (median): ellipsoid {s['volume_ratio_median']:.3g}"
              + ("" if par is None else f", parallelotope {par:.3g}"))
    print("  relative centre error (median): " + ", ".join(f"{k} {v:.3g}" for k, v in s["centre_error_median"].items()))
    print(f"  time per sample (after warm-up): ellipsoid {1e6 * s['ellipsoid_s_per_sample']:.1f} us, parallelotope "
          f"{1e6 * s['parallelotope_s_per_sample']:.1f} us, exact polytope {1e6 * s['exact_polytope_s_per_sample']:.1f} us, "
          f"polytope update {1e6 * s['polytope_s_per_sample']:.1f} us")
    print(f"  centre: LP over all strips {1e3 * s['lp_centre_s']:.2f} ms, over the exact polytope's facets "
          f"{1e3 * s['exact_centre_s']:.2f} ms ({s['exact_polytope_vertices_max']} vertices at most)")
    print(f"wrote {', '.join(files)} to {args.out}" + (" (replacing the previous run)" if replacing else ""))
    return 0


def main(argv=None):
    """Entry point of the ``setmembership`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0, 2 (bad arguments or output directory, reported on one
        line), 130 (interrupted; the output directory is unchanged).
    """
    from .experiments.output import InterruptedAfterCommit, OutputDirError

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "compare":
        _check_compare(parser.subcommands.get("compare", parser), args)
    if args.command == "robot":
        _check_robot(parser.subcommands.get("robot", parser), args)
    label = args.command
    bar = None
    if not args.no_progress and label != "identify":
        rep = label == "reproduce"
        bar = ProgressBar(label, unit="s simulated" if rep else ("runs" if label == "robot" else "trials"),
                          eta=not rep)

    def say(text):
        if bar is not None:
            bar.write(text)
        else:
            print(text, file=sys.stderr, flush=True)

    try:
        if args.command == "reproduce":
            return _reproduce(args, bar, say)
        if args.command == "robot":
            return _robot(args, bar, say)
        if args.command == "identify":
            return _identify(args, say)
        return _compare(args, bar, say)
    except (OutputDirError, OSError) as exc:  # e.g. the directory changed while computing, disk full
        if bar is not None:
            bar.close()
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return 2
    except InterruptedAfterCommit as exc:  # the new run was in place already
        if bar is not None:
            bar.close()
        left = ("" if exc.leftover is None else
                f"; the previous run was only partly deleted: remove {exc.leftover}")
        print(f"{_PROG}: interrupted after the new results were written to {args.out}{left}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(f"{_PROG}: interrupted; {args.out} was left as it was", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
