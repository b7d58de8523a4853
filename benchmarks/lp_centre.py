"""The tie-broken Chebyshev centres of the exact polytope and the parallelotope: the compiled centre on the
incremental LP's simplex (``setmembership.lp.centre``) against the former dense simplex
(``setmembership.lp.dense``) and HiGHS, in one run.

    python benchmarks/lp_centre.py [--repeat 7]

For each case the three solvers get the same unit rows, start point, reference and box;
the time is the best of ``--repeat`` batches (interleaved), per centre. The answers are
compared (largest coordinate difference, radius difference) and each solver's verdict
(``None``: no certified answer, the estimator would ask HiGHS) is shown.
"""

import argparse
import time
import warnings

import numpy as np


def exact_case(n, N, seed):
    from setmembership import ExactPolytopeEstimator

    rng = np.random.default_rng(seed)
    theta = rng.uniform(-0.5, 0.5, n)
    Phi = rng.normal(size=(N, n))
    est = ExactPolytopeEstimator.from_box(-np.ones(n), np.ones(n), on_inconsistent="status")
    est.update_batch(Phi, Phi @ theta + rng.uniform(-0.1, 0.1, N), 0.1)
    A, b = est.facets
    lo, hi = est.interval_hull()
    return A, b, est.center, theta, lo, hi, True


def par_case(n, N, seed):
    from setmembership import Box, ParallelotopeEstimator

    rng = np.random.default_rng(seed)
    theta = rng.uniform(-0.5, 0.5, n)
    Phi = rng.normal(size=(N, n))
    par = ParallelotopeEstimator(Box(-np.ones(n), np.ones(n)))
    par.update_batch(Phi, Phi @ theta + rng.uniform(-0.1, 0.1, N), 0.1)
    A, b = par.halfspaces()
    lo, hi = par.interval_hull()
    return A, b, par.center, theta, lo, hi, False


def best_time(f, repeat, k):
    f()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(k):
            f()
        ts.append((time.perf_counter() - t0) / k)
    return min(ts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    from setmembership.lp import centre
    from setmembership.lp.highs import chebyshev_lp, row_norms, tiebreak_lp

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from setmembership.lp import dense

    def highs(An, bn, ref, shortcut):
        res = chebyshev_lp(An, bn)
        if shortcut:
            return res.x, res.value
        res2 = tiebreak_lp(An, bn, float(res.value), ref)
        return res2.x[:An.shape[1]], float((bn - An @ res2.x[:An.shape[1]]).min())

    cases = [("exact polytope", exact_case, 4, 200), ("exact polytope", exact_case, 4, 2000),
             ("parallelotope", par_case, 4, 200), ("parallelotope", par_case, 36, 1000)]
    print(f"{'set':16s} {'n':>3s} {'rows':>5s} {'ref':>6s}  {'dense us':>9s} {'centre us':>9s} {'HiGHS us':>9s}"
          f"  {'dense/centre':>12s} {'HiGHS/centre':>12s}  {'|dx|':>8s} {'|dr|':>8s}  verdicts (dense, centre)")
    for name, mk, n, N in cases:
        A, b, x0, theta, lo, hi, shortcut = mk(n, N, 1)
        nr = row_norms(A)
        An, bn = A / nr[:, None], b / nr
        pad = 1e-3 * (hi - lo) + 1e-9 * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
        L, U = lo - pad, hi + pad
        for label, ref in (("centre", x0), ("theta", theta + 0.3)):
            k = max(1, int(2000 / (1 + A.shape[0] * n / 10)))
            f_d = lambda: dense.tiebroken_centre(An, bn, x0, ref, unique_shortcut=shortcut)  # noqa: E731
            f_c = lambda: centre.tiebroken_centre(An, bn, x0, L, U, ref, unique_shortcut=shortcut)  # noqa: E731
            f_h = lambda: highs(An, bn, ref, shortcut)  # noqa: E731
            td = best_time(f_d, args.repeat, k)
            tc = best_time(f_c, args.repeat, k)
            th = best_time(f_h, max(2, args.repeat // 2), max(1, k // 20))
            od, oc = f_d(), f_c()
            dx = dr = float("nan")
            if od is not None and oc is not None:
                dx = float(np.abs(od[0] - oc[0]).max())
                dr = abs(od[1] - oc[1])
            print(f"{name:16s} {n:3d} {A.shape[0]:5d} {label:>6s}  {td * 1e6:9.1f} {tc * 1e6:9.1f} {th * 1e6:9.1f}"
                  f"  {td / tc:12.2f} {th / tc:12.2f}  {dx:8.1e} {dr:8.1e}  "
                  f"({'ok' if od is not None else 'None'}, {'ok' if oc is not None else 'None'})")
    print("counters: centre", centre.counters, " dense", dense.counters)


if __name__ == "__main__":
    main()
