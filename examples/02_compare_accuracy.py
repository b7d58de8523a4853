"""Tutorial 2: ellipsoid against polytope accuracy on your own data.

Your data are rows ``phi_k``, outputs ``y_k`` and noise bounds ``gamma_k`` with
``|y_k - phi_k' theta| <= gamma_k``. Give them as a CSV file (columns
``phi_1 ... phi_n, y, gamma``, no header)::

    python examples/02_compare_accuracy.py mydata.csv [theta_1 ... theta_n]

(the optional true parameter adds the error columns). Without a file the script
makes a small synthetic record (n = 3, 400 rows, uniform noise) and compares:

* the three recursive ellipsoids (min-volume, min-trace, Dasgupta-Huang) and
* the exact polytope (Chebyshev centre = largest inscribed ball; minimax centre
  = midpoint of the interval hull),

at a few record lengths: distance of each point estimate to the truth, the
mean width of the interval hull (tight per-axis bounds), the volume of the set,
and whether the truth is inside.
"""

import sys
import time

import numpy as np

from setmembership import METHODS, Box, EllipsoidEstimator, PolytopeEstimator


def synthetic(n_rows=400, seed=1):
    rng = np.random.default_rng(seed)
    theta = np.array([1.2, -0.6, 0.25])
    Phi = rng.normal(size=(n_rows, 3))
    gamma = np.full(n_rows, 0.2)
    y = Phi @ theta + rng.uniform(-1.0, 1.0, n_rows) * gamma
    return Phi, y, gamma, theta


def load(path, theta=None):
    data = np.loadtxt(path, delimiter=",", ndmin=2)
    Phi, y, gamma = data[:, :-2], data[:, -2], data[:, -1]
    return Phi, y, gamma, None if theta is None else np.asarray(theta, dtype=float)


def compare(Phi, y, gamma, theta=None, checkpoints=(25, 100, 400), prior_halfwidth=10.0):
    n = Phi.shape[1]
    prior = Box(-prior_halfwidth * np.ones(n), prior_halfwidth * np.ones(n))
    ells = {m: EllipsoidEstimator.from_box(prior.lower, prior.upper, method=m) for m in METHODS}
    poly = PolytopeEstimator(prior)
    for est in ells.values():  # compile the kernels first, so that the timings are the updates'
        est.copy().update_batch(Phi[:1], y[:1], gamma[:1])
    rows = []
    done = 0
    for stop in checkpoints:
        stop = min(stop, Phi.shape[0])
        if stop <= done:
            continue
        sl = slice(done, stop)
        for name, est in ells.items():
            t0 = time.perf_counter()
            est.update_batch(Phi[sl], y[sl], gamma[sl])
            wall = time.perf_counter() - t0
            lo, hi = est.interval_hull()
            rows.append((stop, f"ellipsoid {name}", est.center.copy(), hi - lo, est.volume(), wall,
                         None if theta is None else est.contains(theta)))
        t0 = time.perf_counter()
        poly.update_batch(Phi[sl], y[sl], gamma[sl])
        cheb, _radius = poly.chebyshev_center()
        lo, hi = poly.interval_hull()
        wall = time.perf_counter() - t0
        vol = poly_volume(poly)
        inside = None if theta is None else poly.contains(theta)
        rows.append((stop, "polytope Chebyshev", cheb, hi - lo, vol, wall, inside))
        rows.append((stop, "polytope minimax", 0.5 * (lo + hi), hi - lo, vol, 0.0, inside))
        done = stop
    return rows


def poly_volume(poly):
    from setmembership import Polytope

    return Polytope(poly.A, poly.b).volume()


def main(argv):
    if len(argv) > 1:
        theta = [float(v) for v in argv[2:]] or None
        Phi, y, gamma, theta = load(argv[1], theta)
        print(f"data: {argv[1]}, {Phi.shape[0]} rows, n = {Phi.shape[1]}")
    else:
        Phi, y, gamma, theta = synthetic()
        print(f"synthetic data: {Phi.shape[0]} rows, n = 3, |noise| <= 0.2, theta = {theta}")
    rows = compare(Phi, y, gamma, theta)
    head = f"{'rows':>5}  {'estimator':<26}{'|centre-theta|':>15}{'mean width':>12}{'volume':>11}{'wall s':>9}  inside"
    print(head)
    print("-" * len(head))
    last = None
    for stop, name, c, width, vol, wall, inside in rows:
        if last is not None and stop != last:
            print()
        last = stop
        err = "" if theta is None else f"{np.linalg.norm(c - theta):15.5f}"
        print(f"{stop:5d}  {name:<26}{err:>15}{width.mean():12.5f}{vol:11.3g}{wall:9.4f}  {inside}")
    # what the table must show: every set holds the truth; the polytope is the smallest
    if theta is not None:
        assert all(r[6] for r in rows), "a set lost the true parameter"
    final = [r for r in rows if r[0] == rows[-1][0]]
    assert min(r[4] for r in final if r[1].startswith("ellipsoid")) >= final[-1][4]
    print("\nThe polytope is the exact feasible set: every ellipsoid contains it, so its volume and")
    print("widths are lower bounds for theirs; the ellipsoids cost O(n^2) per row, whatever the history.")


if __name__ == "__main__":
    main(sys.argv)
