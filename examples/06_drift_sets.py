"""Time-varying parameters on every set estimator: a box and an ellipsoidal drift set.

A parameter random-walks, ``theta_{k+1} - theta_k`` in a drift set ``D``, and is
measured by strips ``|y_k - phi_k' theta_k| <= gamma``. Every estimator gets the
drift option (``drift=``): before each sample it replaces its set by a sound outer
bound of the set plus ``D`` (``predict``), then takes the strip. Two drift sets:

* the box ``[-delta, delta]^n`` (``drift=delta``);
* the ball of radius ``delta`` (``drift=Ellipsoid(0, delta^2 I)``), the largest
  ellipsoid inside that box.

The exact set of the drifting parameter is the projection of the trajectory
polytope (``trajectory_interval_hull``, 2n LPs over all samples). For the ball,
the reference is the trajectory set of the box of half-width ``delta / sqrt(n)``
inside the ball: a subset of the exact set, so "x ref" overstates the ratio to
the exact set there. (The ellipsoid estimator's drift step is measured by
``examples/05_drifting_parameters.py``.)

Run from the repository root: ``python examples/06_drift_sets.py``.
"""

import numpy as np

from setmembership import ExactPolytopeEstimator, ParallelotopeEstimator, PolytopeEstimator, Status, ValidatedEstimator
from setmembership.sets import Box, Ellipsoid
from setmembership.trajectory import trajectory_interval_hull


def random_walk(rng, n, N, step, bound):
    theta = np.empty((N, n))
    theta[0] = rng.uniform(-1, 1, n)
    theta[1:] = theta[0] + np.cumsum(step(N - 1), axis=0)
    Phi = rng.normal(size=(N, n))
    return theta, Phi, np.einsum("ij,ij->i", Phi, theta) + rng.uniform(-bound, bound, N)


def main():
    n, N, bound, delta = 4, 300, 0.1, 0.005
    lower, upper = -5 * np.ones(n), 5 * np.ones(n)
    print(f"random walk, n = {n}, {N} samples, |noise| <= {bound}, prior box [-5, 5]^{n}, delta = {delta}")
    print(f"{'drift set':<10} {'estimator':<24} {'mean width':>10} {'x ref':>6} {'truth in':>8} {'rows unused':>11}")
    for kind in ("box", "ball"):
        rng = np.random.default_rng(0)
        if kind == "box":
            drift, ref_drift = delta, delta

            def step(m):
                return rng.uniform(-delta, delta, (m, n))
        else:
            drift, ref_drift = Ellipsoid(np.zeros(n), delta ** 2 * np.eye(n)), delta / np.sqrt(n)

            def step(m):
                u = rng.normal(size=(m, n))
                u /= np.linalg.norm(u, axis=1)[:, None]
                return delta * u * rng.uniform(size=(m, 1)) ** (1.0 / n)
        theta, Phi, y = random_walk(rng, n, N, step, bound)
        lo, hi = trajectory_interval_hull(Phi, y, bound, ref_drift, lower, upper)
        ref = float(np.mean(hi - lo))
        name = "exact (trajectory LP)" if kind == "box" else "inner box (trajectory)"
        print(f"{kind:<10} {name:<24} {ref:>10.4f} {1.0:>6.2f} {'-':>8} {'-':>11}")
        estimators = {
            "parallelotope": ParallelotopeEstimator.from_box(lower, upper, drift=drift, on_inconsistent="status"),
            "exact polytope": ExactPolytopeEstimator.from_box(lower, upper, drift=drift, on_inconsistent="status"),
            "polytope (all strips)": PolytopeEstimator.from_box(lower, upper, drift=drift, on_inconsistent="status"),
            "validated": ValidatedEstimator(Box(lower, upper), drift=drift, on_inconsistent="status"),
        }
        for label, est in estimators.items():
            codes = est.update_batch(Phi, y, bound)
            elo, ehi = est.interval_hull()
            width = float(np.mean(ehi - elo))
            assert (elo <= lo + 1e-9).all() and (ehi >= hi - 1e-9).all(), label  # contains the reference
            unused = int((codes == Status.INCONSISTENT).sum())
            print(f"{kind:<10} {label:<24} {width:>10.4f} {width / ref:>6.2f} "
                  f"{str(bool(est.contains(theta[-1]))):>8} {unused:>11}")
    print()
    print("Every estimate contains its reference set at the last sample (checked) and the truth.")


if __name__ == "__main__":
    main()
