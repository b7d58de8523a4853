"""Recursive outer-bounding ellipsoid estimators (Fogel-Huang family)."""

import numba
import numpy as np

from .. import config, kernels
from .._validation import as_float_array, as_spd_matrix, as_vector
from ..status import INCONSISTENCY_POLICIES, InconsistentDataError, Status

__all__ = ["EllipsoidEstimator", "METHODS"]

#: Names accepted by ``method``.
METHODS = tuple(kernels.METHOD_CODES)

_STATUS = tuple(Status)  # index -> enum member, cheaper than Status(code)
_F64 = np.dtype(np.float64)

# The hot paths call the compiled specialisation of a kernel directly (its
# entry point), bypassing numba's type dispatch, which costs about 70 ns per
# argument (ellipsoid_update_rows has 13). This is safe because the arguments
# always have exactly the types below: the state arrays are created C-contiguous
# float64, and user arrays are converted (or checked) at the boundary.
_A1 = numba.types.float64[::1]
_A2 = numba.types.float64[:, ::1]
_UPDATE_SIG = (_A1, _A2, _A1, _A1, numba.types.float64, numba.types.float64, numba.types.int64,
               numba.types.boolean, numba.types.float64, _A1)
_ROWS_SIG = (_A1, _A2, _A1, _A2, _A1, _A1, numba.types.int64, numba.types.boolean,
             numba.types.float64, numba.types.boolean, numba.types.boolean, numba.types.int8[::1], _A1)
_update_entry = None
_rows_entry = None


def _entry_point(kernel, sig):
    """The compiled (or cached) specialisation of ``kernel`` for ``sig``, callable from Python."""
    compile_sig = getattr(kernel, "compile", None)
    if compile_sig is None:  # NUMBA_DISABLE_JIT: the kernel is a plain Python function
        return kernel
    return compile_sig(sig)


def _bind_update():
    global _update_entry
    _update_entry = _entry_point(kernels.ellipsoid_update, _UPDATE_SIG)
    return _update_entry


def _bind_rows():
    global _rows_entry
    _rows_entry = _entry_point(kernels.ellipsoid_update_rows, _ROWS_SIG)
    return _rows_entry


def _check_policy(on_inconsistent):
    if on_inconsistent not in INCONSISTENCY_POLICIES:
        raise ValueError(f"on_inconsistent must be one of {INCONSISTENCY_POLICIES}, got {on_inconsistent!r}")
    return on_inconsistent


def _scalar(x, name):
    """A Python float from a number or a 0-d/size-1-free scalar, or ValueError naming it."""
    if isinstance(x, np.ndarray) and x.ndim != 0:
        raise ValueError(f"{name} must be a scalar when phi is 1-D, got shape {x.shape}")
    try:
        return float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} cannot be converted to float: {exc}") from None


class EllipsoidEstimator:
    r"""Recursive set-membership estimator with an outer-bounding ellipsoid.

    The set of parameters consistent with the data, a prior intersected with
    strips :math:`S_k = \{\theta : |y_k - \varphi_k^T\theta| \le \gamma_k\}`,
    is kept inside one ellipsoid

    .. math:: E = \{\theta : (\theta - c)^T P^{-1} (\theta - c) \le 1\},

    updated with O(n^2) work per strip, however many came before. Each update
    intersects :math:`E` with the new strip and replaces the result by the
    member of the Fogel-Huang family

    .. math::

        c_+ = c + \frac{\rho\,\varepsilon}{\gamma^2 + \rho G} P\varphi, \qquad
        P_+ = s^2 \Big(P - \frac{\rho}{\gamma^2 + \rho G} P\varphi\varphi^T P\Big), \qquad
        s^2 = 1 + \rho - \frac{\rho\,\varepsilon^2}{\gamma^2 + \rho G},

    with :math:`\varepsilon = y - \varphi^T c` and :math:`G = \varphi^T P\varphi`,
    that is optimal for ``method``:

    * ``"min-volume"`` (Fogel and Huang, 1982): :math:`\rho` is the positive
      root of :math:`(n-1)g^2\rho^2 + (2n-1-g+e)g\rho + n(1-e) - g = 0`,
      :math:`g = G/\gamma^2`, :math:`e = \varepsilon^2/\gamma^2`;
    * ``"min-trace"``: :math:`\rho` minimises :math:`\operatorname{tr}P_+`;
    * ``"dasgupta-huang"`` (Dasgupta and Huang, 1987): the weight minimises the
      bound :math:`\sigma^2` of the scaled parametrisation
      :math:`(\theta-c)^T P_{DH}^{-1}(\theta-c) \le \sigma^2`, with the
      weight capped at ``config.DASGUPTA_HUANG_MAX_WEIGHT``; a step that would
      increase the volume or the trace is skipped (safeguard against the
      rule's stretching of unexcited directions).

    With ``tighten=True`` (default) the strip is first clipped to the
    ellipsoid's own extent along :math:`\varphi`; the min-volume update is then
    the smallest ellipsoid that contains :math:`E \cap S`.

    Parameters
    ----------
    center : array_like, shape (n,)
        Initial centre :math:`c`.
    shape : array_like, shape (n, n)
        Initial shape :math:`P`, symmetric positive definite. The initial
        ellipsoid must contain the prior set (see :meth:`from_box`).
    method : {"min-volume", "min-trace", "dasgupta-huang"}
        Which member of the family to take.
    tighten : bool
        Clip each strip to the ellipsoid before updating.
    on_inconsistent : {"raise", "status", "reset"}
        What to do when a strip misses the ellipsoid (every parameter is
        falsified): raise :class:`~setmembership.InconsistentDataError` and roll
        the whole call back; skip the strip and return
        :attr:`Status.INCONSISTENT`; or go back to the prior, apply the strip
        there and return :attr:`Status.RESET`.
    inflation : float
        Relative safety inflation of every updated shape (guards the
        containment guarantee against rounding).

    Attributes
    ----------
    center : ndarray, shape (n,)
        Current centre (the point estimate). Updated in place.
    shape : ndarray, shape (n, n)
        Current shape matrix. Updated in place.
    counts : dict
        Number of strips that ended with each :class:`Status`.

    Examples
    --------
    >>> import numpy as np
    >>> from setmembership import EllipsoidEstimator
    >>> est = EllipsoidEstimator.from_box([-10, -10], [10, 10])
    >>> est.update(np.array([1.0, 0.0]), 1.0, 0.1)
    <Status.UPDATED: 0>
    >>> bool(est.contains([1.0, 0.0]))
    True
    """

    def __init__(self, center, shape, method=config.DEFAULT_METHOD, tighten=True,
                 on_inconsistent=config.DEFAULT_ON_INCONSISTENT, inflation=config.SAFETY_INFLATION):
        center = as_vector(center, "center")
        n = center.shape[0]
        if n == 0:
            raise ValueError("center must have at least one entry")
        shape = as_spd_matrix(shape, "shape", n)
        if method not in kernels.METHOD_CODES:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        inflation = float(inflation)
        if not (0.0 <= inflation < 1e-3):
            raise ValueError(f"inflation must be in [0, 1e-3), got {inflation}")
        self.method = method
        self.tighten = bool(tighten)
        self.on_inconsistent = _check_policy(on_inconsistent)
        self.inflation = inflation
        self._prior_center = center.copy()
        self._prior_shape = shape.copy()
        self._center = center.copy()
        self._shape = shape.copy()
        self._aux = np.ones(1)
        self._work = kernels.workspace(n)
        self._code = kernels.METHOD_CODES[method]
        self._counts = [0, 0, 0, 0]

    # ------------------------------------------------------------------ set-up
    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        r"""Start from the smallest ball around the box ``lower <= theta <= upper``.

        The ball is centred at the box centre with radius half the box diagonal
        (for :math:`|\theta_j| \le b` that is :math:`b\sqrt{n}`), so it contains
        the box. Keyword arguments go to the constructor.
        """
        from ..sets import Ellipsoid

        ball = Ellipsoid.from_box(lower, upper)
        return cls(ball.center, ball.shape, **kwargs)

    @classmethod
    def from_ellipsoid(cls, ellipsoid, **kwargs):
        """Start from a :class:`~setmembership.sets.Ellipsoid`.

        Parameters
        ----------
        ellipsoid : Ellipsoid
            Initial set (its ``center`` and ``shape`` are copied).
        **kwargs
            Keyword arguments of the constructor (``method``, ``tighten``, ...).
        """
        return cls(ellipsoid.center, ellipsoid.shape, **kwargs)

    # ------------------------------------------------------------------- state
    @property
    def n_params(self):
        """Number of parameters ``n``."""
        return self._center.shape[0]

    @property
    def center(self):
        """Centre of the ellipsoid, the point estimate (the live array)."""
        return self._center

    @center.setter
    def center(self, value):
        self._center[:] = as_vector(value, "center", self.n_params)

    @property
    def shape(self):
        """Shape matrix :math:`P` of the ellipsoid (the live array)."""
        return self._shape

    @shape.setter
    def shape(self, value):
        self._shape[:] = as_spd_matrix(value, "shape", self.n_params)

    @property
    def scale(self):
        """Dasgupta-Huang bound :math:`\\sigma^2` (1.0 for the other methods)."""
        return float(self._aux[0])

    @property
    def counts(self):
        """Strips processed, by outcome: ``{Status.UPDATED: k, ...}``."""
        return {s: self._counts[int(s)] for s in Status}

    def reset(self):
        """Go back to the prior ellipsoid (all data discarded)."""
        self._center[:] = self._prior_center
        self._shape[:] = self._prior_shape
        self._aux[0] = 1.0

    def copy(self):
        """An independent copy with the same parameters, prior and state."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        for name in ("_prior_center", "_prior_shape", "_center", "_shape", "_aux", "_work"):
            setattr(new, name, getattr(self, name).copy())
        new._counts = list(self._counts)
        return new

    def ellipsoid(self):
        """The current ellipsoid as an immutable :class:`~setmembership.sets.Ellipsoid`."""
        from ..sets import Ellipsoid

        return Ellipsoid(self._center, self._shape)

    def contains(self, theta, tol=config.CONTAINS_TOL):
        r"""True when :math:`(\theta-c)^T P^{-1}(\theta-c) \le 1 + \text{tol}`."""
        theta = as_vector(theta, "theta", self.n_params)
        d = theta - self._center
        return bool(d @ np.linalg.solve(self._shape, d) <= 1.0 + tol)

    def interval_hull(self):
        r"""Tight per-axis bounds :math:`c_i \pm \sqrt{P_{ii}}`, as ``(lower, upper)``."""
        half = np.sqrt(np.diag(self._shape))
        return self._center - half, self._center + half

    def volume(self):
        """Volume of the ellipsoid."""
        return self.ellipsoid().volume()

    def __repr__(self):
        return (f"EllipsoidEstimator(n_params={self.n_params}, method={self.method!r}, "
                f"center={np.array2string(self._center, precision=4)})")

    # ----------------------------------------------------------------- updates
    def update(self, phi, y, bound):
        """Process one measurement.

        Parameters
        ----------
        phi : array_like, shape (n,) or (m, n)
            Regressor. A 2-D ``phi`` is a vector measurement: ``m`` strips, one
            per row, processed in order in one call.
        y : float or array_like, shape (m,)
            Measured output(s).
        bound : float or array_like, shape (m,)
            Noise bound(s) :math:`\\gamma > 0` (a scalar applies to every row).

        Returns
        -------
        Status or ndarray of int8
            For a 1-D ``phi`` the :class:`Status` of the strip, for a 2-D
            ``phi`` one status code per row.

        Raises
        ------
        ValueError
            Non-finite or non-convertible input, wrong shapes, ``bound <= 0``
            (the state is unchanged).
        InconsistentDataError
            With ``on_inconsistent="raise"``, when a strip misses the set (the
            state is as before the call).
        """
        if not (type(phi) is np.ndarray and phi.dtype == _F64 and phi.flags.c_contiguous and 0 < phi.ndim < 3):
            phi = as_float_array(phi, "phi", ndim=(1, 2), finite=False)
        if phi.ndim == 1:
            if phi.shape[0] != self._center.shape[0]:
                raise ValueError(f"phi must have length {self._center.shape[0]}, got {phi.shape[0]}")
            yf = y if type(y) is float else _scalar(y, "y")
            bf = bound if type(bound) is float else _scalar(bound, "bound")
            code = (_update_entry or _bind_update())(self._center, self._shape, self._aux, phi, yf, bf,
                                                     self._code, self.tighten, self.inflation, self._work)
            if code > kernels.INCONSISTENT:
                self._raise_invalid(phi[None, :], np.array([yf]), np.array([bf]), single=True)
            if code == kernels.INCONSISTENT:
                code = self._inconsistent_single(phi, yf, bf)
            self._counts[code] += 1
            return _STATUS[code]
        return self._update_rows(phi, y, bound)

    def update_batch(self, Phi, y, bounds):
        """Process a whole record of strips in one compiled loop.

        Parameters
        ----------
        Phi : array_like, shape (N, n)
            One regressor per row.
        y : array_like, shape (N,)
            Measurements.
        bounds : float or array_like, shape (N,)
            Noise bounds (a scalar applies to every row).

        Returns
        -------
        ndarray of int8, shape (N,)
            The status code of each row (see :class:`Status`).

        Raises
        ------
        ValueError
            Invalid input; the message names the argument and the row. The
            state is unchanged.
        InconsistentDataError
            With ``on_inconsistent="raise"``; the state is as before the call
            and the error's ``row`` attribute is the first offending row.
        """
        Phi = as_float_array(Phi, "Phi", ndim=2, finite=False)
        return self._update_rows(Phi, y, bounds, phi_name="Phi", bound_name="bounds")

    # ---------------------------------------------------------------- private
    def _coerce_rows(self, Phi, y, bounds, phi_name, bound_name):
        m, n = Phi.shape
        if n != self._center.shape[0]:
            raise ValueError(f"{phi_name} must have {self._center.shape[0]} columns, got {n}")
        if not (type(y) is np.ndarray and y.dtype == _F64 and y.ndim == 1 and y.flags.c_contiguous):
            y = as_float_array(y, "y", ndim=1, finite=False)
        if y.shape[0] != m:
            raise ValueError(f"y must have length {m} (one per row of {phi_name}), got {y.shape[0]}")
        b = bounds
        if not (type(b) is np.ndarray and b.dtype == _F64 and b.ndim == 1 and b.flags.c_contiguous):
            b = as_float_array(bounds, bound_name, ndim=(0, 1), finite=False)
        if b.ndim == 0:
            b = np.full(m, float(b))
        elif b.shape[0] != m:
            raise ValueError(f"{bound_name} must be a scalar or have length {m}, got {b.shape[0]}")
        return Phi, y, b

    def _update_rows(self, Phi, y, bounds, phi_name="phi", bound_name="bound"):
        if (type(y) is np.ndarray and type(bounds) is np.ndarray and y.dtype is _F64
                and bounds.dtype is _F64 and y.ndim == 1 and bounds.ndim == 1
                and Phi.shape[1] == self._center.shape[0] and y.shape[0] == Phi.shape[0]
                and bounds.shape[0] == Phi.shape[0] and y.flags.c_contiguous and bounds.flags.c_contiguous):
            b = bounds  # the common case, already what _coerce_rows would return
        else:
            Phi, y, b = self._coerce_rows(Phi, y, bounds, phi_name, bound_name)
        m = Phi.shape[0]
        statuses = np.empty(m, dtype=np.int8)
        policy = self.on_inconsistent
        stop = (_rows_entry or _bind_rows())(
            self._center, self._shape, self._aux, Phi, y, b, self._code, self.tighten, self.inflation,
            policy != "status", policy == "raise", statuses, self._work)
        if stop < 0:  # the common case: all rows processed in one call
            counts = self._counts
            for code in statuses.tolist():
                counts[code] += 1
            return statuses
        return self._finish_rows(Phi, y, b, statuses, stop, phi_name, bound_name)

    def _finish_rows(self, Phi, y, b, statuses, stop, phi_name, bound_name):
        """Continue :meth:`_update_rows` after the kernel stopped at row ``stop``."""
        m = Phi.shape[0]
        policy = self.on_inconsistent
        rows = _rows_entry or _bind_rows()
        start = 0
        while start < m:
            if start > 0:
                stop = rows(
                    self._center, self._shape, self._aux, Phi[start:], y[start:], b[start:], self._code,
                    self.tighten, self.inflation, policy != "status", policy == "raise",
                    statuses[start:], self._work)
            if stop < 0:
                break
            row = start + stop
            if statuses[row] == kernels.INVALID_INPUT:
                # nothing was changed by this kernel call; earlier calls only ran for "reset"
                self._raise_invalid(Phi[row:row + 1], y[row:row + 1], b[row:row + 1],
                                    row=row, phi_name=phi_name, bound_name=bound_name)
            if policy == "raise":
                self._raise_inconsistent(Phi[row], y[row], b[row], row)
            # reset: back to the prior, apply this row there, go on after it
            self.reset()
            code = kernels.ellipsoid_update(self._center, self._shape, self._aux, Phi[row], y[row],
                                            b[row], self._code, self.tighten, self.inflation, self._work)
            statuses[row] = kernels.RESET if code != kernels.INCONSISTENT else kernels.INCONSISTENT
            start = row + 1
        counts = self._counts
        for code in statuses.tolist():
            counts[code] += 1
        return statuses

    def _inconsistent_single(self, phi, y, bound):
        if self.on_inconsistent == "raise":
            self._raise_inconsistent(phi, y, bound, 0)
        if self.on_inconsistent == "status":
            return kernels.INCONSISTENT
        self.reset()
        code = kernels.ellipsoid_update(self._center, self._shape, self._aux, phi, y, bound,
                                        self._code, self.tighten, self.inflation, self._work)
        return kernels.RESET if code != kernels.INCONSISTENT else kernels.INCONSISTENT

    def _raise_inconsistent(self, phi, y, bound, row):
        eps = float(y - phi @ self._center)
        width = float(np.sqrt(max(phi @ self._shape @ phi, 0.0)))
        raise InconsistentDataError(
            f"row {row}: the strip |y - phi' theta| <= {bound:g} misses the set "
            f"(prediction error {eps:.6g}, set half-width along phi {width:.6g}): "
            "every parameter is falsified",
            row=row, residual=eps, bound=float(bound))

    @staticmethod
    def _raise_invalid(Phi, y, b, row=0, single=False, phi_name="phi", bound_name="bound"):
        where = "" if single else f" (row {row})"
        if not np.isfinite(Phi).all():
            raise ValueError(f"{phi_name} must be finite (no NaN or inf){where}")
        if not np.isfinite(y).all():
            raise ValueError(f"y must be finite (no NaN or inf){where}; got {y[0]}")
        raise ValueError(f"{bound_name} must be finite and strictly positive{where}; got {b[0]}")
