r"""The exact set of a drifting parameter: the trajectory linear program.

For a parameter that moves between samples, :math:`\theta_k - \theta_{k-1} \in
[-\delta, \delta]`, measured by strips :math:`|y_k - \varphi_k^\top\theta_k| \le \gamma_k`
and known a priori to start in a box, the set of parameters consistent with the
data at sample :math:`k` is the projection onto :math:`\theta_k` of the polytope of
whole trajectories :math:`(\theta_1, \dots, \theta_N)`:

.. math::

    l \le \theta_1 \le u, \qquad
    |y_k - \varphi_k^\top\theta_k| \le \gamma_k, \qquad
    -\delta \le \theta_k - \theta_{k-1} \le \delta .

Its interval hull takes :math:`2n` linear programs in :math:`Nn` variables (sparse,
solved by HiGHS through :func:`setmembership.lp.highs.sparse_coordinate_bounds`: a
sparse LP of that width does not fit the dense incremental simplex). This is the
reference against which a recursive estimator with a drift step (:meth:`setmembership.EllipsoidEstimator.predict`) is measured: every
recursive outer bound contains it.
"""

import numpy as np

from ._validation import as_float_array, as_vector
from .sets.drift import as_drift_set

__all__ = ["trajectory_interval_hull"]


def trajectory_interval_hull(Phi, y, bound, drift, lower, upper, sample=None, rows_per_sample=1):
    r"""Exact interval hull of :math:`\theta_k` given the strips, the drift bound and the prior.

    Parameters
    ----------
    Phi : array_like, shape (N * rows_per_sample, n)
        The regressors, ``rows_per_sample`` rows per sample (measured at the
        same :math:`\theta_k`).
    y : array_like, shape (N * rows_per_sample,)
        Measurements.
    bound : float or array_like, shape (N * rows_per_sample,)
        Noise bounds :math:`\gamma > 0`.
    drift : float, array_like (n,) or Box
        Drift bound :math:`\delta \ge 0` per sample (half-widths, or a
        :class:`~setmembership.sets.Box` symmetric about 0). An ellipsoidal
        drift bound makes the exact set the projection of a second-order cone,
        not a polytope, and is refused here: its bounding box
        (half-widths :math:`\sqrt{W_{ii}}`) gives an outer reference.
    lower, upper : array_like, shape (n,)
        Prior box of :math:`\theta_1`.
    sample : int, optional
        Which :math:`\theta_k` (0-based; default the last, ``N - 1``).
    rows_per_sample : int
        Rows per sample (default 1).

    Returns
    -------
    lower, upper : ndarray (n,)
        The interval hull.

    Raises
    ------
    ValueError
        Bad input, or data that no trajectory satisfies (an empty set).
    """
    import scipy.sparse as sp

    from .lp.highs import sparse_coordinate_bounds

    Phi = as_float_array(Phi, "Phi", ndim=2)
    R, n = Phi.shape
    rps = int(rows_per_sample) if float(rows_per_sample) == int(rows_per_sample) else 0
    if rps < 1 or R % rps:
        raise ValueError(f"rows_per_sample must be a positive integer dividing the {R} rows, got {rows_per_sample!r}")
    N = R // rps
    y = as_vector(y, "y", R)
    b = as_float_array(bound, "bound", ndim=(0, 1))
    b = np.full(R, float(b)) if b.ndim == 0 else as_vector(b, "bound", R)
    if not (b > 0).all():
        raise ValueError("bound must be strictly positive")
    ds = as_drift_set(drift, n, "drift")
    if ds.kind != "box":
        raise ValueError("drift: an ellipsoidal drift bound makes the trajectory set a second-order cone program, "
                         "which this linear program does not solve; pass its bounding box for an outer reference")
    d = ds.delta
    lo = as_vector(lower, "lower", n)
    hi = as_vector(upper, "upper", n)
    k = N - 1 if sample is None else int(sample)
    if not 0 <= k < N:
        raise ValueError(f"sample must be in [0, {N}), got {sample}")
    # variables x = (theta_1, ..., theta_N), theta_j in x[j n:(j+1) n]
    rows = np.repeat(np.arange(R), n)
    cols = (np.arange(R)[:, None] // rps * n + np.arange(n)[None, :]).ravel()  # row i measures theta_{i // rps}
    S = sp.csr_matrix((Phi.ravel(), (rows, cols)), shape=(R, N * n))
    if N > 1:
        eye = sp.identity((N - 1) * n, format="csr")
        Dm = sp.hstack([sp.csr_matrix(((N - 1) * n, n)), eye]) - sp.hstack([eye, sp.csr_matrix(((N - 1) * n, n))])
        A = sp.vstack([S, -S, Dm, -Dm], format="csr")
        rhs = np.concatenate([y + b, b - y, np.tile(d, N - 1), np.tile(d, N - 1)])
    else:
        A = sp.vstack([S, -S], format="csr")
        rhs = np.concatenate([y + b, b - y])
    bounds = [(lo[j], hi[j]) for j in range(n)] + [(None, None)] * ((N - 1) * n)
    try:
        return sparse_coordinate_bounds(A, rhs, bounds, range(k * n, (k + 1) * n))
    except ValueError:
        raise ValueError("no trajectory satisfies the data, the drift bound and the prior (empty set)") from None
    except RuntimeError as err:
        raise RuntimeError(f"trajectory LP failed: {err}") from None
