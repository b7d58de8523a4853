r"""Recursive least squares in information form: the Kalman baseline without process noise, by batches.

With a Gaussian prior :math:`\theta \sim N(\theta_0, P_0)` and rows
:math:`y_i = \varphi_i^\top\theta + v_i`, :math:`v_i \sim N(0, r_i)`, the posterior
after the rows :math:`i \in I` is :math:`N(\hat\theta, H^{-1})` with

.. math::

    H = P_0^{-1} + \sum_{i \in I} \frac{\varphi_i\varphi_i^\top}{r_i}, \qquad
    H\hat\theta = P_0^{-1}\theta_0 + \sum_{i \in I} \frac{\varphi_i\,y_i}{r_i},

the noise variance taken from the strip's bound as
:class:`~setmembership.estimators.kalman.KalmanEstimator` does by default,
:math:`r = \bar d^2/3` (uniform on :math:`[-\bar d, \bar d]`). In exact arithmetic
this is that Kalman filter with ``process_noise=0``; a batch of ``m`` rows costs one
``m n^2`` product instead of ``m`` Kalman updates (each ``O(n^3)`` in filterpy),
and the centre one Cholesky solve when it is asked for. :math:`H` is a positive
definite prior information plus positive semidefinite terms (kept as that sum,
factored when the centre or the covariance is needed).

It satisfies the estimator protocol, so it plugs into
:class:`~setmembership.control.unfalsified.UnfalsifiedController` as an estimator
or as the ``reference`` companion of ``centre="nearest"`` (the robots'
``lp-rls`` controller). ``contains`` and ``interval_hull`` refer to a
``k_sigma`` confidence ellipsoid, not a guarantee.
"""

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from .._validation import as_vector
from ..status import Status
from .kalman import GaussianBaseline

__all__ = ["LeastSquaresEstimator"]


class LeastSquaresEstimator(GaussianBaseline):
    """Recursive least squares with a Gaussian prior, information form (see the module notes).

    Parameters
    ----------
    mean : array_like (n,)
        Prior mean :math:`\\theta_0`.
    covariance : float, array_like (n,) or (n, n)
        Prior covariance :math:`P_0` (a scalar or a diagonal are expanded);
        symmetric positive definite.

    Notes
    -----
    Bad input (non-finite rows, wrong shapes, non-positive bounds) raises
    ``ValueError`` naming the argument, and the state is left as it was.
    """

    def __init__(self, mean, covariance):
        mean, cov = self._prior(mean, covariance)
        n = mean.shape[0]
        self._prior_mean = mean.copy()
        self._prior_cov = cov
        self._H0 = cho_solve(cho_factor(cov, lower=True), np.eye(n))
        self._H0 = 0.5 * (self._H0 + self._H0.T)
        self.reset()

    # ------------------------------------------------------------------ state
    def _factor(self):
        if self._chol is None:
            self._chol = cho_factor(self._H, lower=True)
        return self._chol

    @property
    def center(self):
        """Posterior mean :math:`\\hat\\theta = H^{-1} h` (a copy, shape (n,))."""
        if self._center is None:
            self._center = cho_solve(self._factor(), self._h)
        return self._center.copy()

    @property
    def covariance(self):
        """Posterior covariance :math:`H^{-1}` (a new array)."""
        return cho_solve(self._factor(), np.eye(self.n_params))

    @property
    def information(self):
        """The information matrix :math:`H` (a copy)."""
        return self._H.copy()

    def reset(self, center=None):
        """Back to the prior (all data discarded), its mean ``center`` if given.

        Parameters
        ----------
        center : array_like (n,), optional
            Mean to restart from (default: the prior mean), e.g. the parameter
            currently in a control loop.
        """
        mean = self._prior_mean if center is None else as_vector(center, "center", self.n_params)
        self._H = self._H0.copy()
        self._h = self._H0 @ mean
        self._chol = None
        self._center = mean.copy()

    def copy(self):
        """An independent copy."""
        new = object.__new__(LeastSquaresEstimator)
        new._prior_mean = self._prior_mean.copy()
        new._prior_cov = self._prior_cov.copy()
        new._H0 = self._H0.copy()
        new._H = self._H.copy()
        new._h = self._h.copy()
        new._chol = None
        new._center = None if self._center is None else self._center.copy()
        return new

    def _quadratic(self, d):
        return float(d @ self._H @ d)

    def _variances(self):
        return np.diag(self.covariance)

    def __repr__(self):
        return f"LeastSquaresEstimator(n_params={self.n_params})"

    # ----------------------------------------------------------------- updates
    def update(self, phi, y, bound):
        """Process one row ``phi`` (n,) with measurement ``y`` and noise bound ``bound``.

        Returns
        -------
        Status
            ``UPDATED`` (``NO_INFORMATION`` for a zero row).
        """
        phi = as_vector(phi, "phi", self.n_params)
        st = self.update_batch(phi[None, :], np.atleast_1d(np.asarray(y, dtype=float)),
                               np.atleast_1d(np.asarray(bound, dtype=float)))
        return Status(int(st[0]))

    def update_batch(self, Phi, y, bound=None, *, bounds=None, rows_per_sample=1):
        """Process rows: :math:`H \\mathrel{+}= \\Phi^\\top R^{-1}\\Phi`, :math:`h \\mathrel{+}= \\Phi^\\top R^{-1} y`.

        Parameters
        ----------
        Phi : array_like (m, n)
        y : array_like (m,)
        bound : float or array_like (m,)
            Noise bounds (> 0), variances ``bound**2 / 3``.
        bounds : float or array_like (m,), optional
            The same argument under its other name (keyword only; give one of the two).
        rows_per_sample : int
            Accepted for the protocol of the drifting estimators; without
            process noise the grouping does not matter.

        Returns
        -------
        ndarray of int8 (m,)
            ``UPDATED`` per row, ``NO_INFORMATION`` for zero rows.
        """
        Phi, y, b, statuses = self._rows(Phi, y, bound, bounds)
        if Phi.shape[0]:
            W = Phi * (3.0 / (b * b))[:, None]
            G = W.T @ Phi
            self._H += 0.5 * (G + G.T)
            self._h += W.T @ y
            self._chol = None
            self._center = None
        return statuses
