"""A Kalman-filter (recursive least-squares) parameter estimator, the baseline users know.

The parameters follow a random walk and each strip's row is a scalar
measurement:

.. math::

    \\theta_{k+1} = \\theta_k + w_k, \\; w_k \\sim N(0, Q); \\qquad
    y_{k,i} = \\varphi_{k,i}^T \\theta_k + v_{k,i}, \\; v_{k,i} \\sim N(0, r_{k,i}),

with the noise variance taken from the strip's bound: ``r = bound**2 / 3``
(the variance of a uniform distribution on ``[-bound, bound]``; set
``noise_model="bound"`` for ``r = bound**2``). With ``Q = 0`` this is
recursive least squares with prior :math:`N(\\theta_0, P_0)`.

:class:`KalmanEstimator` satisfies the estimator protocol of the set-membership
estimators (:class:`~setmembership.estimators.base.Estimator`: ``update``,
``update_batch``, ``center``, ``reset``, ``copy``, ``n_params``, ``contains``,
``interval_hull``), so it plugs into
:class:`~setmembership.control.unfalsified.UnfalsifiedController`; with
``switching="every-sample"`` that is the classical certainty-equivalence
adaptive controller. It never reports ``INCONSISTENT``: a Gaussian model has no
empty set, which is exactly the difference to set membership. ``contains`` and
``interval_hull`` refer to a ``k_sigma`` confidence ellipsoid, not a guarantee.

The filter is filterpy's :class:`filterpy.kalman.KalmanFilter` (optional
dependency ``filterpy``, imported when an estimator is built). filterpy runs in
plain numpy: one sample (predict plus a 2-row update) takes on the order of
0.1 ms, so a 5000-sample simulation spends about half a second in the filter.
"""

import numpy as np

from .._validation import as_float_array, as_positive, as_spd_matrix, as_vector, one_bound
from ..sets.drift import as_drift_set
from ..status import Status

__all__ = ["KalmanEstimator", "GaussianBaseline", "drift_covariance"]

_NOISE_MODELS = ("uniform", "bound")


def _kalman_filter_class():
    try:
        from filterpy.kalman import KalmanFilter
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "KalmanEstimator needs the optional dependency 'filterpy' "
            "(pip install filterpy, or pip install setmembership[compare])") from exc
    return KalmanFilter


def drift_covariance(drift, n):
    r"""Covariance of a drift ``d`` uniform on the drift set (the Kalman model of a drift bound).

    A box :math:`[-\delta, \delta]`: :math:`\operatorname{diag}(\delta^2/3)`; an
    ellipsoid :math:`\{d : d^\top W^{-1} d \le 1\}` in :math:`n` dimensions:
    :math:`W/(n + 2)`.

    Parameters
    ----------
    drift : float, array_like (n,), Box or Ellipsoid
        The drift bound (:func:`setmembership.sets.as_drift_set`).
    n : int
        Number of parameters.

    Returns
    -------
    ndarray (n, n)
    """
    ds = as_drift_set(drift, n, "drift")
    if ds.kind == "box":
        return np.diag(ds.delta ** 2 / 3.0)
    return ds.W / (n + 2.0)


class GaussianBaseline:
    """What the Gaussian baselines share: a prior ``N(mean, covariance)`` and a ``k_sigma`` ellipsoid.

    Subclasses (:class:`KalmanEstimator`,
    :class:`~setmembership.estimators.least_squares.LeastSquaresEstimator`) keep
    ``_prior_mean`` and give ``center``, ``_variances()`` (the diagonal of the
    posterior covariance) and ``_quadratic(d)`` (:math:`d^\\top P^{-1} d`).
    ``contains`` and ``interval_hull`` refer to that confidence ellipsoid, not
    to a guarantee.
    """

    @staticmethod
    def _prior(mean, covariance):
        """The checked prior ``(mean, covariance)``: a scalar or a diagonal covariance is expanded."""
        mean = as_vector(mean, "mean")
        n = mean.shape[0]
        if n == 0:
            raise ValueError("mean must have at least one entry")
        cov = as_float_array(covariance, "covariance", ndim=(0, 1, 2))
        if cov.ndim == 0:
            cov = as_positive(cov, "covariance", ndim=0) * np.eye(n)
        elif cov.ndim == 1:
            cov = np.diag(as_positive(as_vector(cov, "covariance", n), "covariance"))
        return mean, as_spd_matrix(cov, "covariance", n)

    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        """Prior mean at the box centre, diagonal covariance of a uniform distribution on the box.

        ``P0 = diag((upper - lower)**2 / 12)``. Keyword arguments go to the constructor.
        """
        lower = as_vector(lower, "lower")
        upper = as_vector(upper, "upper", lower.shape[0])
        if not (lower < upper).all():
            raise ValueError("lower must be < upper in every component")
        return cls(0.5 * (lower + upper), (upper - lower) ** 2 / 12.0, **kwargs)

    @property
    def n_params(self):
        """Number of parameters."""
        return self._prior_mean.shape[0]

    def contains(self, theta, tol=0.0, k_sigma=3.0):
        """Whether ``theta`` lies in the ``k_sigma`` confidence ellipsoid (not a guarantee).

        Parameters
        ----------
        theta : array_like (n,)
        tol : float
            Relative slack on the squared radius ``k_sigma**2``.
        k_sigma : float
            Radius of the ellipsoid in standard deviations.
        """
        d = as_vector(theta, "theta", self.n_params) - self.center
        return bool(self._quadratic(d) <= k_sigma ** 2 * (1.0 + tol))

    def interval_hull(self, k_sigma=3.0):
        """``mean -/+ k_sigma * sqrt(diag P)``, as ``(lower, upper)`` (``P`` the posterior covariance)."""
        half = k_sigma * np.sqrt(self._variances())
        c = self.center
        return c - half, c + half

    def _rows(self, Phi, y, bound, bounds):
        """The checked rows ``(Phi, y, b)`` of an ``update_batch`` and their statuses (``NO_INFORMATION``
        for zero rows, ``UPDATED`` otherwise)."""
        Phi = as_float_array(Phi, "Phi", ndim=2)
        m, n = Phi.shape
        if n != self.n_params:
            raise ValueError(f"Phi must have {self.n_params} columns, got {n}")
        y = as_vector(y, "y", m)
        name = "bound" if bounds is None else "bounds"
        b = as_positive(one_bound(bound, bounds), name, ndim=(0, 1))
        b = np.full(m, float(b)) if b.ndim == 0 else as_vector(b, name, m)
        statuses = np.full(m, int(Status.UPDATED), dtype=np.int8)
        if m:
            statuses[~(np.abs(Phi).max(axis=1) > 0)] = int(Status.NO_INFORMATION)
        return Phi, y, b, statuses


class KalmanEstimator(GaussianBaseline):
    """Random-walk Kalman filter on the parameters, with the estimator interface.

    Parameters
    ----------
    mean : array_like (n,)
        Prior mean :math:`\\theta_0`.
    covariance : array_like (n, n) or (n,) or float
        Prior covariance :math:`P_0` (a vector is its diagonal, a scalar a
        multiple of the identity).
    process_noise : float or array_like (n,)
        Diagonal of :math:`Q`, added at each predict step (0: recursive least
        squares).
    rows_per_sample : int
        Rows that make up one sample: the filter predicts once per sample, i.e.
        before every ``rows_per_sample`` rows (2 for the two-link arm: the call
        ``update(Phi (2, n), y (2,), bound)`` is one sample).
    noise_model : {"uniform", "bound"}
        Measurement variance ``bound**2 / 3`` or ``bound**2``.
    drift : float, array_like (n,), Box or Ellipsoid, optional
        A drift bound per sample, as the set-membership estimators take it
        (:meth:`predict`); the process noise is then its covariance
        (:func:`drift_covariance`) instead of ``process_noise``.

    Attributes
    ----------
    filter : filterpy.kalman.KalmanFilter
        The underlying filter (``filter.x`` is an ``(n, 1)`` column).
    """

    def __init__(self, mean, covariance, process_noise=0.0, rows_per_sample=1, noise_model="uniform", drift=None):
        mean, cov = self._prior(mean, covariance)
        n = mean.shape[0]
        qn = as_float_array(process_noise, "process_noise", ndim=(0, 1))
        qn = np.full(n, float(qn)) if qn.ndim == 0 else as_vector(qn, "process_noise", n)
        if (qn < 0).any():
            raise ValueError(f"process_noise must be >= 0, got {qn}")
        Q = np.diag(qn)
        if drift is not None:
            if qn.any():
                raise ValueError("give process_noise or drift, not both")
            Q = drift_covariance(drift, n)
        if int(rows_per_sample) != rows_per_sample or rows_per_sample < 1:
            raise ValueError(f"rows_per_sample must be a positive integer, got {rows_per_sample}")
        if noise_model not in _NOISE_MODELS:
            raise ValueError(f"noise_model must be one of {_NOISE_MODELS}, got {noise_model!r}")
        KalmanFilter = _kalman_filter_class()
        self.rows_per_sample = int(rows_per_sample)
        self.noise_model = noise_model
        self._prior_mean = mean.copy()
        self._prior_cov = cov.copy()
        self._Q = Q
        self.filter = KalmanFilter(dim_x=n, dim_z=1)
        self.filter.F = np.eye(n)
        self.filter.Q = self._Q.copy()
        self._row_phase = 0
        self.reset()

    # ------------------------------------------------------------------ state
    @property
    def center(self):
        """Posterior mean (a copy, shape (n,))."""
        return self.filter.x[:, 0].copy()

    @property
    def covariance(self):
        """Posterior covariance (a copy)."""
        return self.filter.P.copy()

    def reset(self, center=None):
        """Back to the prior covariance (all data discarded).

        Parameters
        ----------
        center : array_like (n,), optional
            Mean to restart from (default: the prior mean), e.g. the parameter
            currently in a control loop.
        """
        mean = self._prior_mean if center is None else as_vector(center, "center", self.n_params)
        self.filter.x = mean.reshape(-1, 1).copy()
        self.filter.P = self._prior_cov.copy()
        self._row_phase = 0

    def copy(self):
        """An independent copy."""
        new = KalmanEstimator(self._prior_mean, self._prior_cov, 0.0, self.rows_per_sample, self.noise_model)
        new._Q = self._Q.copy()
        new.filter.Q = self.filter.Q.copy()
        new.filter.x = self.filter.x.copy()
        new.filter.P = self.filter.P.copy()
        new._row_phase = self._row_phase
        return new

    def _quadratic(self, d):
        return float(d @ np.linalg.solve(self.filter.P, d))

    def _variances(self):
        return np.diag(self.filter.P)

    def __repr__(self):
        return f"KalmanEstimator(n_params={self.n_params}, center={np.array2string(self.center, precision=4)})"

    # ----------------------------------------------------------------- updates
    def predict(self, drift=None):
        r"""Drift step of the random walk: :math:`P \leftarrow P + \operatorname{Cov}(d)`.

        The Kalman counterpart of the set-membership estimators' ``predict``:
        the parameter moves by ``d`` before the next sample, taken uniform on
        the drift set (:func:`drift_covariance`), so its covariance is added.
        Unlike theirs, the result is not a guarantee: a Gaussian model keeps no
        set. The mean does not move.

        Parameters
        ----------
        drift : float, array_like (n,), Box or Ellipsoid, optional
            The drift bound (as the set-membership estimators take it); default:
            the process noise ``Q`` of the constructor.

        Returns
        -------
        Status
            ``UPDATED``, or ``NO_INFORMATION`` for a zero drift.

        Raises
        ------
        ValueError
            A negative or non-finite drift, or a wrong length (state unchanged).
        """
        Q = self._Q if drift is None else drift_covariance(drift, self.n_params)
        if not Q.any():
            return Status.NO_INFORMATION
        self.filter.P = self.filter.P + Q
        return Status.UPDATED

    def update(self, phi, y, bound):
        """Process one row (1-D ``phi``) or the rows of one vector measurement (2-D ``phi``).

        Parameters
        ----------
        phi : array_like (n,) or (m, n)
            Regressor row(s).
        y : float or array_like (m,)
            Measurement(s).
        bound : float or array_like (m,)
            Noise bound(s); the measurement noise variance is derived from it.

        Returns
        -------
        Status or ndarray of int8
            ``Status.UPDATED`` for each row (``NO_INFORMATION`` for a zero row).
        """
        phi = as_float_array(phi, "phi", ndim=(1, 2))
        if phi.ndim == 1:
            st = self.update_batch(phi[None, :], np.atleast_1d(np.asarray(y, dtype=float)),
                                   np.atleast_1d(np.asarray(bound, dtype=float)))
            return Status(int(st[0]))
        return self.update_batch(phi, y, bound)

    def update_batch(self, Phi, y, bound=None, *, bounds=None):
        """Process rows in order; the filter predicts before every ``rows_per_sample`` rows.

        Parameters
        ----------
        Phi : array_like (m, n)
        y : array_like (m,)
        bound : float or array_like (m,)
            Noise bounds (> 0), converted to variances by ``noise_model``.
        bounds : float or array_like (m,), optional
            The same argument under its earlier name (keyword only; give one of the two).

        Returns
        -------
        ndarray of int8 (m,)
        """
        Phi, y, b, statuses = self._rows(Phi, y, bound, bounds)
        m = Phi.shape[0]
        var = b ** 2 / 3.0 if self.noise_model == "uniform" else b ** 2
        kf = self.filter
        i = 0
        while i < m:
            if self._row_phase == 0:
                kf.predict()
            take = min(self.rows_per_sample - self._row_phase, m - i)
            H = Phi[i:i + take]
            nz = statuses[i:i + take] == int(Status.UPDATED)
            if nz.any():
                kf.update(y[i:i + take][nz].reshape(-1, 1), R=np.diag(var[i:i + take][nz]), H=H[nz])
            self._row_phase = (self._row_phase + take) % self.rows_per_sample
            i += take
        return statuses
