"""Identification from a robot log, end to end: time per stage, smallest bound, widths against the exact set.

A 21 s log of the Panda (7 joints, 43 base + 21 friction parameters) from
:func:`setmembership.identification.synthetic_log` (model error, noise,
quantisation, irregular sampling), about 10k training strips. Prints:

* the time of each stage of :func:`setmembership.experiments.identify.identify`
  (log to strips, the smallest bound LP, each estimator's training updates and
  held-out predictions); the exact set's interval on a subsample of held-out
  rows (two LPs over all strips per row);
* the smallest bound and whether any estimator reports INCONSISTENT at
  ``--margin`` (default 1.05) times it;
* per estimator: median interval width and its median ratio to the exact set's,
  coverage of the held-out torques.

Run from the repository root: ``python benchmarks/identify.py [--exact-rows 28]``
(the first run also compiles the numba kernels; the figures are those of a
warm cache when ``--warm`` repeats the run).
"""

import argparse
import time

import numpy as np

from setmembership.experiments.identify import identify, render_widths
from setmembership.identification import synthetic_log
from setmembership.plants.urdf import URDFArm


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=21.0)
    ap.add_argument("--exact-rows", type=int, default=28, help="held-out rows of the exact interval (4 samples)")
    ap.add_argument("--margin", type=float, default=1.05)
    ap.add_argument("--passes", type=int, default=1, help="passes of the recursive estimators")
    ap.add_argument("--warm", action="store_true", help="run identify twice, report the second")
    args = ap.parse_args()
    arm = URDFArm.from_example("panda", friction=("viscous", "coulomb", "offset"))
    t0 = time.perf_counter()
    log = synthetic_log(arm, duration=args.duration, seed=0)
    print(f"synthetic log: {log.t.size} samples, dt {1e3 * np.diff(log.t).min():.2f}-{1e3 * np.diff(log.t).max():.2f} ms, "
          f"generated in {time.perf_counter() - t0:.1f} s")
    for rep in range(2 if args.warm else 1):
        t0 = time.perf_counter()
        res = identify(arm, log, margin=args.margin, exact_rows=args.exact_rows, passes=args.passes)
        total = time.perf_counter() - t0
    s = res.summary()
    print(f"{s['n_train_strips']} training strips x {s['n_params']} parameters, {s['n_test_strips']} held-out strips")
    sb = s["smallest_bound"]
    print(f"smallest bound s* = {sb['s']:.4g} x per-joint LS residual std ({sb['wall_s']:.1f} s); at {args.margin:g} s*: "
          + ", ".join(f"{k} {v['inconsistent']} inconsistent" for k, v in s["fit"].items()))
    print(f"identify end to end: {total:.1f} s")
    for k, v in s["timings_s"].items():
        print(f"  {k:24s} {v:8.3f} s")
    print(f"exact interval: {s['prediction_wall_s']['polytope'] / max(1, s['prediction_rows']['polytope']):.2f} s per row "
          f"({s['prediction_rows']['polytope']} rows)")
    pe = res.estimators.get("polytope")
    if pe is not None and res.predictions["polytope"].rows.size:
        # the same rows again from the same state (a copy whose LP rows are rebuilt): wall and CPU
        # time, the CPU time being what a machine shared with other work does not inflate
        twin = pe.copy()
        twin._lp.clear()
        rows = res.predictions["polytope"].rows
        t0, c0 = time.perf_counter(), time.process_time()
        twin.predict_interval(res.test.Phi[rows])
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"exact interval again: {wall / rows.size * 1e3:.0f} ms wall, {cpu / rows.size * 1e3:.0f} ms CPU per row, "
              f"{twin._lp.lp.n_pivots / (2 * rows.size):.0f} pivots per LP, {twin.n_lp_fallbacks} HiGHS fallbacks")
    for k, v in s["fit"].items():
        print(f"  {k:14s} {v['us_per_strip']:8.1f} us per strip")
    print(render_widths(res))


if __name__ == "__main__":
    main()
