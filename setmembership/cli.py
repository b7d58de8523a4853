"""The ``setmembership`` command-line tool.

Sub-commands:

* ``setmembership reproduce [--out results] [--quick] [--workers K]`` -- the
  seed paper's simulation for every controller and actuator, with figures,
  ``metrics.json`` and ``report.md`` (:func:`setmembership.paper.reproduce`);
* ``setmembership compare --plant arx|arm [--trials N] [--samples N] [--noise X]
  [--out DIR] [--workers K]`` -- ellipsoid against exact polytope over random
  trials (:func:`setmembership.compare.compare`).

``python -m setmembership`` is the same tool.
"""

import argparse
import sys
import time

__all__ = ["main", "build_parser", "ProgressBar"]


class ProgressBar:
    """A tiny progress bar on stderr, shown only once a run has taken more than ``delay`` seconds.

    Parameters
    ----------
    label : str
        Text before the bar.
    stream : file, optional
        Default ``sys.stderr``.
    delay : float
        Seconds before the bar first appears (short runs print nothing).
    width : int
        Characters of the bar.
    """

    def __init__(self, label, stream=None, delay=1.0, width=30):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.delay = float(delay)
        self.width = int(width)
        self.t0 = time.perf_counter()
        self.shown = False
        self._last = ""

    def __call__(self, done, total, text=""):
        """Update the bar: ``done`` of ``total`` units, ``text`` the current step."""
        elapsed = time.perf_counter() - self.t0
        if elapsed < self.delay and done < total:
            return
        frac = 0.0 if total <= 0 else min(1.0, max(0.0, done / total))
        n = int(round(frac * self.width))
        line = (f"\r{self.label} [{'#' * n}{'.' * (self.width - n)}] {100 * frac:5.1f}% "
                f"{elapsed:5.1f}s {str(text)[:40]:<40}")
        if line != self._last:
            self.stream.write(line)
            self.stream.flush()
            self._last = line
            self.shown = True

    def close(self):
        """End the bar's line (if it was shown)."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def build_parser():
    """The argument parser of the tool (one sub-parser per sub-command).

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="setmembership",
        description="Set-membership estimation: reproduce the unfalsified adaptive control paper, "
                    "compare ellipsoid and polytope estimators.")
    sub = parser.add_subparsers(dest="command", metavar="{reproduce,compare}")
    sub.required = True

    rep = sub.add_parser(
        "reproduce", help="run the paper's simulation and write figures, metrics.json, report.md",
        description="Run the seed paper's two-link-arm scenario (ideal, 20 Hz, 5 Hz actuators) with the "
                    "unfalsified controller (LP, ellipsoid and validated centres), Slotine-Li and a Kalman "
                    "baseline, for both readings of the torque data; write PNG figures, metrics.json and "
                    "report.md (each claim of the paper with a computed verdict).")
    rep.add_argument("--out", default="results", help="output directory (default: ./results)")
    rep.add_argument("--quick", action="store_true",
                     help="short smoke run (1 s horizon, fewer runs, a few seconds after compilation)")
    rep.add_argument("--workers", type=int, default=None,
                     help="worker processes for the LP runs (default: min(2, CPUs); 1: no pool)")
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")

    cmp_ = sub.add_parser(
        "compare", help="ellipsoid vs exact polytope over random trials",
        description="Ellipsoid (Fogel-Huang min-volume) against the exact polytope over random trials: "
                    "volume ratio, interval-hull width ratio per parameter, centre errors (ellipsoid centre, "
                    "LP inscribed-ball centre, interval-hull midpoint), containment of the truth, time per "
                    "sample. Writes compare.json and compare.png.")
    cmp_.add_argument("--plant", choices=("arx", "arm"), default="arx",
                      help="arx: 4-parameter ARX model (2 poles, 2 zeros); arm: the two-link arm (default arx)")
    cmp_.add_argument("--trials", type=int, default=20, help="random trials (default 20)")
    cmp_.add_argument("--samples", type=int, default=200, help="samples per trial (default 200)")
    cmp_.add_argument("--noise", type=float, default=None,
                      help="noise bound (default: 0.1 for arx, 2.0 N m for arm)")
    cmp_.add_argument("--seed", type=int, default=0, help="seed of the trials (default 0)")
    cmp_.add_argument("--out", default="compare_results", help="output directory (default ./compare_results)")
    cmp_.add_argument("--workers", type=int, default=None,
                      help="worker processes (default: CPUs; 1: run in this process)")
    cmp_.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    cmp_.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _reproduce(args):
    from .paper import reproduce

    bar = None if args.no_progress else ProgressBar("reproduce")
    try:
        m = reproduce(args.out, quick=args.quick, progress=bar, workers=args.workers,
                      figures=not args.no_figures)
    finally:
        if bar is not None:
            bar.close()
    counts = {}
    for c in m["claims"]:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    print(f"{len(m['runs'])} runs in {m['wall_time_s']:.1f} s; claims: "
          + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())))
    for c in m["claims"]:
        print(f"  [{c['verdict']}] {c['claim']}")
    print(f"wrote {', '.join(m['files'])} to {args.out}")
    return 0


def _compare(args):
    from .compare import compare, write_outputs

    if args.trials < 1 or args.samples < 2:
        print("setmembership compare: --trials must be >= 1 and --samples >= 2", file=sys.stderr)
        return 2
    bar = None if args.no_progress else ProgressBar("compare")
    executor = None
    try:
        if args.workers == 1:
            from .compare import SerialExecutor

            executor = SerialExecutor()
        summary = compare(plant=args.plant, trials=args.trials, samples=args.samples, noise=args.noise,
                          seed=args.seed, executor=executor, workers=args.workers, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    files = write_outputs(summary, args.out, figures=not args.no_figures)
    s = summary["summary"]
    print(f"{summary['plant']}: {summary['trials']} trials x {summary['samples']} samples, noise "
          f"{summary['noise']:g}")
    print(f"  truth contained: ellipsoid {s['contains_ellipsoid']}, polytope {s['contains_polytope']}")
    print("  width ratio ellipsoid/polytope (median per parameter): "
          + ", ".join(f"{v:.3g}" for v in s["width_ratio_median"]))
    if s["volume_ratio_median"] is not None:
        print(f"  volume ratio ellipsoid/polytope (median): {s['volume_ratio_median']:.3g}")
    print("  relative centre error (median): " + ", ".join(f"{k} {v:.3g}" for k, v in s["centre_error_median"].items()))
    print(f"  time per sample: ellipsoid {1e6 * s['ellipsoid_s_per_sample']:.1f} us, polytope update "
          f"{1e6 * s['polytope_s_per_sample']:.1f} us, LP centre {1e3 * s['lp_centre_s']:.2f} ms")
    print(f"wrote {', '.join(files)} to {args.out}")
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
        Exit status.
    """
    args = build_parser().parse_args(argv)
    if args.command == "reproduce":
        return _reproduce(args)
    return _compare(args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
