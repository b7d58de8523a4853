"""Tutorial 4: bring your own linear-in-parameter plant (ARX).

Part A identifies the library's ``ARXModel`` from a bounded-noise record.
Part B writes a plant of one's own -- a Hammerstein model with a cubic input
nonlinearity -- that follows the ``LinearInParameterPlant`` protocol (two
attributes and two methods, no inheritance) and is estimated the same way.

Run: ``python examples/04_arx_plant.py``.
"""

import numpy as np

from setmembership import Box, EllipsoidEstimator, PolytopeEstimator
from setmembership.plants import ARXModel, LinearInParameterPlant, stack_measurements


def report(name, theta, ell, poly):
    lo_e, hi_e = ell.interval_hull()
    lo_p, hi_p = poly.interval_hull()
    print(f"  {name}")
    print(f"    {'':6}{'true':>9}{'ellipsoid centre':>18}{'ellipsoid bounds':>22}{'polytope bounds':>22}")
    for j, t in enumerate(theta):
        print(f"    th{j + 1:<4}{t:9.4f}{ell.center[j]:18.4f}   [{lo_e[j]:8.4f}, {hi_e[j]:8.4f}]"
              f"   [{lo_p[j]:8.4f}, {hi_p[j]:8.4f}]")
    ok = ell.contains(theta) and poly.contains(theta) and np.all((lo_p <= theta) & (theta <= hi_p))
    print(f"    truth inside both sets: {ok}")
    return ok


# ---------------------------------------------------------------------------
# Part A: the library's ARX model
# ---------------------------------------------------------------------------


def part_a(n=500, gamma=0.05, seed=0):
    rng = np.random.default_rng(seed)
    model = ARXModel(na=2, nb=2)                      # y_k = -a1 y_{k-1} - a2 y_{k-2} + b1 u_{k-1} + b2 u_{k-2} + v_k
    theta = np.array([-1.5, 0.7, 1.0, 0.5])           # [a1, a2, b1, b2]: a stable, lightly damped pole pair
    u = rng.choice([-1.0, 1.0], size=n)               # a random binary input excites every direction
    v = rng.uniform(-gamma, gamma, size=n)            # unknown-but-bounded equation error
    y = model.simulate(theta, u, v)
    Phi, yk = model.record(u, y)                      # rows phi_k = [-y_{k-1}, -y_{k-2}, u_{k-1}, u_{k-2}]
    prior = Box(-5 * np.ones(4), 5 * np.ones(4))
    ell = EllipsoidEstimator.from_box(prior.lower, prior.upper)
    poly = PolytopeEstimator(prior)
    st_e = ell.update_batch(Phi, yk, gamma)
    poly.update_batch(Phi, yk, gamma)
    print(f"Part A: ARXModel(na=2, nb=2), {Phi.shape[0]} strips, |v| <= {gamma}")
    print(f"  ellipsoid statuses: {np.bincount(st_e, minlength=4)[:2]} (UPDATED, NO_INFORMATION)")
    return report("ARX(2, 2)", theta, ell, poly)


# ---------------------------------------------------------------------------
# Part B: a plant of your own
# ---------------------------------------------------------------------------


class Hammerstein:
    """``y_k = -a y_{k-1} + b1 u_{k-1} + b3 u_{k-1}^3 + v_k``; ``theta = [a, b1, b3]``.

    Nonlinear in the input, linear in the parameters: that is all a
    set-membership estimator needs.
    """

    n_params = 3
    n_outputs = 1

    def measurement(self, y_prev, u_prev, y):
        """One sample: ``Phi`` (1, 3) and ``y`` (1,)."""
        return np.array([[-y_prev, u_prev, u_prev * u_prev * u_prev]]), np.array([float(y)])

    def record(self, u, y):
        """A whole record: rows ``k = 1 .. N-1``."""
        u, y = np.asarray(u, float), np.asarray(y, float)
        return np.column_stack([-y[:-1], u[:-1], u[:-1] * u[:-1] * u[:-1]]), y[1:].copy()

    def simulate(self, theta, u, v):
        """The true system (for this tutorial's data)."""
        y = np.zeros(len(u))
        for k in range(1, len(u)):
            y[k] = -theta[0] * y[k - 1] + theta[1] * u[k - 1] + theta[2] * u[k - 1] ** 3 + v[k]
        return y


def part_b(n=300, gamma=0.02, seed=1):
    rng = np.random.default_rng(seed)
    plant = Hammerstein()
    assert isinstance(plant, LinearInParameterPlant)  # the protocol is structural
    theta = np.array([-0.8, 0.6, -0.15])
    u = rng.uniform(-2.0, 2.0, size=n)
    v = rng.uniform(-gamma, gamma, size=n)
    y = plant.simulate(theta, u, v)
    Phi, yk = plant.record(u, y)
    # the same rows, sample by sample, through the protocol's measurement()
    Phi2, y2 = stack_measurements(plant, ((y[k - 1], u[k - 1], y[k]) for k in range(1, n)))
    assert np.array_equal(Phi, Phi2) and np.array_equal(yk, y2)
    prior = Box(-3 * np.ones(3), 3 * np.ones(3))
    ell = EllipsoidEstimator.from_box(prior.lower, prior.upper)
    poly = PolytopeEstimator(prior)
    for k in range(Phi.shape[0]):                     # an online loop: one strip per sample
        ell.update(Phi[k], yk[k], gamma)
    poly.update_batch(Phi, yk, gamma)
    print(f"Part B: own Hammerstein plant (protocol check passed), {Phi.shape[0]} strips, |v| <= {gamma}")
    return report("Hammerstein", theta, ell, poly)


if __name__ == "__main__":
    ok = part_a()
    ok = part_b() and ok
    assert ok
