"""Tracking a drifting parameter: the ellipsoid's drift step against the exact trajectory set.

A parameter that moves between samples by at most ``delta`` per entry (here a
random walk, the worst case the bound allows spread evenly) is measured by strips
``|y_k - phi_k' theta_k| <= gamma``. Three estimators see the same data:

* an ellipsoid that assumes a constant parameter: the data soon contradict it
  and, with ``on_inconsistent="status"``, it reports the rows it cannot use;
* the same ellipsoid with the drift option, ``drift=delta``: before each sample it
  grows by the drift box (``predict``), and it tracks the parameter;
* the exact set of the drifting parameter at the last sample, the projection of
  the trajectory polytope over all samples (``trajectory_interval_hull``; 2n LPs).

Then the same parameter, but the bound on its change an ellipsoid
``{d : d' W^-1 d <= 1}`` (a ball here), which ``drift=`` also takes: its steps
are drawn inside the ball, and the ellipsoid with the ball as its drift bound is
set against the one given only the ball's bounding box.

Run from the repository root: ``python examples/05_drifting_parameters.py``.
``python examples/05_drifting_parameters.py compare DELTA`` prints instead what
``setmembership compare --drift DELTA --trials 5 --workers 1`` prints (every estimator
with a drift step against the exact set, 5 trials of 300 samples), without writing files.
"""

import sys

import numpy as np

from setmembership import EllipsoidEstimator, Status
from setmembership.sets import Ellipsoid
from setmembership.trajectory import trajectory_interval_hull


def random_walk(rng, n, N, delta, bound):
    theta = np.empty((N, n))
    theta[0] = rng.uniform(-1, 1, n)
    theta[1:] = theta[0] + np.cumsum(rng.uniform(-delta, delta, (N - 1, n)), axis=0)
    Phi = rng.normal(size=(N, n))
    return theta, Phi, np.einsum("ij,ij->i", Phi, theta) + rng.uniform(-bound, bound, N)


def main():
    n, N, bound = 4, 300, 0.1
    lower, upper = -5 * np.ones(n), 5 * np.ones(n)
    print(f"random walk, n = {n}, {N} samples, |noise| <= {bound}, prior box [-5, 5]^{n}")
    print(f"{'delta':>7}  {'estimator':<26} {'mean width':>10} {'x exact':>8} {'truth in':>8} "
          f"{'rows unused':>11}")
    notes = []
    for delta in (0.001, 0.005):
        rng = np.random.default_rng(0)
        theta, Phi, y = random_walk(rng, n, N, delta, bound)
        lo, hi = trajectory_interval_hull(Phi, y, bound, delta, lower, upper)
        exact = float(np.mean(hi - lo))
        print(f"{delta:>7}  {'exact (trajectory LP)':<26} {exact:>10.4f} {1.0:>8.2f} "
              f"{str(bool(((lo <= theta[-1]) & (theta[-1] <= hi)).all())):>8} {'-':>11}")
        for method, drift in (("min-volume", None), ("min-volume", delta), ("min-trace", delta)):
            est = EllipsoidEstimator.from_box(lower, upper, method=method, on_inconsistent="status")
            est.update(Phi[0], y[0], bound)  # the prior box bounds theta_1
            est.drift = drift
            unused = sum(est.update(Phi[k], y[k], bound) == Status.INCONSISTENT for k in range(1, N))
            elo, ehi = est.interval_hull()
            width = float(np.mean(ehi - elo))
            name = f"{method}, " + ("constant" if drift is None else "drift step")
            print(f"{delta:>7}  {name:<26} {width:>10.4f} {width / exact:>8.2f} "
                  f"{str(est.contains(theta[-1])):>8} {unused:>11}")
            if drift is None and width < exact:
                notes.append(f"delta = {delta}: the constant-parameter ellipsoid is narrower than the exact set "
                             f"({width / exact:.2f}x): its bounds claim more than the data allow"
                             + ("" if est.contains(theta[-1]) else f", it lost the truth, and {unused} rows "
                                "contradicted it"))
            if drift is not None:
                assert (elo <= lo + 1e-9).all() and (hi <= ehi + 1e-9).all()  # an outer bound of the exact set
    print()
    print("With the drift step the ellipsoid contains the exact set at the last sample (checked).")
    for note in notes:
        print(note + ".")
    ellipsoidal_bound(n, N, bound, lower, upper)


def ellipsoidal_bound(n, N, bound, lower, upper):
    r = 0.005
    W = r * r * np.eye(n)  # the ball of radius r: |theta_{k+1} - theta_k| <= r
    rng = np.random.default_rng(1)
    u = rng.normal(size=(N - 1, n))
    u *= r * rng.uniform(size=(N - 1, 1)) ** (1 / n) / np.linalg.norm(u, axis=1, keepdims=True)
    theta = np.empty((N, n))
    theta[0] = rng.uniform(-1, 1, n)
    theta[1:] = theta[0] + np.cumsum(u, axis=0)
    Phi = rng.normal(size=(N, n))
    y = np.einsum("ij,ij->i", Phi, theta) + rng.uniform(-bound, bound, N)
    print()
    print(f"steps inside the ball of radius {r} (an ellipsoidal drift bound), n = {n}, {N} samples")
    print(f"  {'estimator':<44} {'mean width':>10} {'log volume':>10} {'truth in':>8}")
    for method in ("min-volume", "min-trace"):
        for name, drift in (("ball", Ellipsoid(np.zeros(n), W)), ("its bounding box", r)):
            est = EllipsoidEstimator.from_box(lower, upper, method=method)
            est.update(Phi[0], y[0], bound)
            est.drift = drift
            est.update_batch(Phi[1:], y[1:], bound)
            elo, ehi = est.interval_hull()
            print(f"  {method + ', drift bound: ' + name:<44} {float(np.mean(ehi - elo)):>10.4f} "
                  f"{est.log_volume():>10.3f} {str(est.contains(theta[-1])):>8}")


def compare_table(delta):
    from setmembership.experiments.compare import SerialExecutor, compare_drift, render_drift_table

    print(render_drift_table(compare_drift(drift=delta, trials=5, executor=SerialExecutor())))


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "compare":
        compare_table(float(sys.argv[2]))
    else:
        main()
