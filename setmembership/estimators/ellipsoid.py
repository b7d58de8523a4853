"""Recursive outer-bounding ellipsoid estimators (Fogel-Huang family)."""

import numba
import numpy as np

from .. import config, kernels
from .._validation import (as_float_array, as_real_scalar, as_regressors, as_spd_matrix, as_vector,
                           one_bound, raise_invalid_row)
from ..sets.drift import as_drift_set
from ..status import INCONSISTENCY_POLICIES, InconsistentDataError, Status
from .base import prior_ball

__all__ = ["EllipsoidEstimator", "METHODS"]

#: Names accepted by ``method``.
METHODS = tuple(kernels.METHOD_CODES)

_STATUS = {int(s): s for s in Status}  # code -> enum member, cheaper than Status(code)
_F64 = np.dtype(np.float64)
_I8 = np.dtype(np.int8)
_empty = np.empty

# The hot paths call the compiled specialisation of a kernel directly (its
# entry point), bypassing numba's type dispatch. This is safe because the
# arguments always have exactly the types below: the packed state is created
# C-contiguous float64, and user arrays are converted (or checked) at the
# boundary. The state is one array (centre, factor, scale, workspace) so that
# each call unboxes few arrays (about 70 ns each).
_A1 = numba.types.float64[::1]
_ANY1 = numba.types.float64[:]     # the user's arrays: any strides
_ANY2 = numba.types.float64[:, :]
_I64 = numba.types.int64
_UPDATE_SIG = (_A1, _ANY1, numba.types.float64, numba.types.float64, _I64, _I64,
               numba.types.boolean, numba.types.float64)
_ROWS_SIG = (_A1, _ANY2, _ANY1, _ANY1, numba.types.int8[::1], _I64, _I64, numba.types.boolean,
             numba.types.float64, numba.types.boolean, numba.types.boolean)
_DRIFT_ROWS_SIG = (_A1, _ANY2, _ANY1, _ANY1, numba.types.int8[::1], _A1, _I64, _I64, _I64, _I64,
                   numba.types.boolean, numba.types.float64, numba.types.boolean, numba.types.boolean)
_PREDICT_SIG = (_A1, _A1, _I64, _I64, numba.types.float64)
_A2 = numba.types.float64[:, ::1]
_DRIFT_ELL_ROWS_SIG = (_A1, _ANY2, _ANY1, _ANY1, numba.types.int8[::1], _A2, _I64, _I64, _I64, _I64,
                       numba.types.boolean, numba.types.float64, numba.types.boolean, numba.types.boolean)
_PREDICT_ELL_SIG = (_A1, _A2, _I64, _I64, numba.types.float64)
_update_entry = None
_rows_entry = None
_drift_rows_entry = None
_predict_entry = None
_drift_ell_rows_entry = None
_predict_ell_entry = None


def _entry_point(kernel, sig):
    """The compiled (or cached) specialisation of ``kernel`` for ``sig``, callable from Python."""
    compile_sig = getattr(kernel, "compile", None)
    if compile_sig is None:  # NUMBA_DISABLE_JIT: the kernel is a plain Python function
        return kernel
    return compile_sig(sig)


def _bind_update():
    global _update_entry
    _update_entry = _entry_point(kernels._packed_update, _UPDATE_SIG)
    return _update_entry


def _bind_rows():
    global _rows_entry
    _rows_entry = _entry_point(kernels._packed_update_rows, _ROWS_SIG)
    return _rows_entry


def _bind_drift():
    global _drift_rows_entry, _predict_entry
    _drift_rows_entry = _entry_point(kernels._packed_update_rows_drift, _DRIFT_ROWS_SIG)
    _predict_entry = _entry_point(kernels._packed_predict, _PREDICT_SIG)
    return _drift_rows_entry


def _bind_drift_ellipsoid():
    global _drift_ell_rows_entry, _predict_ell_entry
    _drift_ell_rows_entry = _entry_point(kernels._packed_update_rows_drift_ellipsoid, _DRIFT_ELL_ROWS_SIG)
    _predict_ell_entry = _entry_point(kernels._packed_predict_ellipsoid, _PREDICT_ELL_SIG)
    return _drift_ell_rows_entry


def _check_policy(on_inconsistent):
    if on_inconsistent not in INCONSISTENCY_POLICIES:
        raise ValueError(f"on_inconsistent must be one of {INCONSISTENCY_POLICIES}, got {on_inconsistent!r}")
    return on_inconsistent


def _half_widths(ud, Phi):
    r"""Half-widths :math:`\sqrt{\varphi^T P\varphi} = \lVert D^{1/2} U^T\varphi\rVert` of the ellipsoid
    along the row(s) of ``Phi``, from the factor."""
    F = Phi @ (np.triu(ud, 1) + np.eye(ud.shape[0]))  # rows f = U' phi
    return np.sqrt((F * F) @ np.diag(ud))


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
      weight capped at ``config.DASGUPTA_HUANG_MAX_WEIGHT``; where that
      step would increase the volume or the trace, the min-volume step is
      taken for that strip instead (the rule alone stretches directions the
      data do not excite).

    The shape is kept factored, :math:`P = U D U^T` (Bierman's U-D form:
    ``U`` unit upper triangular, ``D`` diagonal and positive by
    construction), and updated with Bierman's measurement update, so it stays
    positive definite however ill-conditioned it gets; :attr:`shape` forms
    :math:`P` on request. Every decision (cut, no cut, empty) allows for the
    rounding error of the quantities it is taken on; a strip that the
    float64 factor cannot resolve returns :attr:`Status.UNRESOLVED` and
    leaves the (sound) set as it was.

    With ``tighten=True`` (default) the strip is first clipped to the
    ellipsoid's own extent along :math:`\varphi`; the min-volume update is then
    the smallest ellipsoid that contains :math:`E \cap S`.

    Parameters
    ----------
    center : array_like, shape (n,), or Box, Ellipsoid or Polytope
        Initial centre :math:`c`; or a prior set, in which case ``shape`` is
        omitted and the estimator starts from the set itself (an ellipsoid)
        or from the smallest ball around its interval hull (a box or a
        polytope; see :meth:`from_box`).
    shape : array_like, shape (n, n)
        Initial shape :math:`P`, symmetric positive definite. The initial
        ellipsoid must contain the prior set.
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
    drift : float, array_like (n,), Box or Ellipsoid, optional
        For a time-varying parameter: a bound on its change per sample,
        :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]` (half-widths
        :math:`\delta`, or a :class:`~setmembership.sets.Box` symmetric about
        0), or :math:`\theta_{k+1} - \theta_k \in \{d : d^T W^{-1} d \le 1\}`
        (an :class:`~setmembership.sets.Ellipsoid` centred at 0). Each sample
        is then preceded by the drift step :meth:`predict`, and the estimator
        tracks the parameter instead of assuming it constant.

    Attributes
    ----------
    center : ndarray, shape (n,)
        Current centre (the point estimate); a copy.
    shape : ndarray, shape (n, n)
        Current shape matrix :math:`P`, formed from the factor; a copy.
    ud : ndarray, shape (n, n)
        The factor: ``D`` on the diagonal, ``U`` above it; a copy.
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

    def __init__(self, center, shape=None, *, method=config.DEFAULT_METHOD, tighten=True,
                 on_inconsistent=config.DEFAULT_ON_INCONSISTENT, inflation=config.SAFETY_INFLATION, drift=None):
        if shape is None:
            center, shape = self._prior_set(center)
        center = as_vector(center, "center")
        n = center.shape[0]
        if n == 0:
            raise ValueError("center must have at least one entry")
        shape = as_spd_matrix(shape, "shape", n)
        self._n = n
        self._configure(method, tighten, on_inconsistent, inflation)
        self.drift = drift
        self._alloc(n)
        self._set_state(center, shape, "shape")
        self._prior = self._state[:self._n_state].copy()

    def _alloc(self, n):
        # one array: centre (n) | factor U-D (n*n) | Dasgupta-Huang scale (1) |
        # counts by status | kernel workspace (see kernels._unpack)
        m = n + n * n
        self._n_state = m + 1
        self._state = np.zeros(m + 1 + kernels.N_COUNTS + kernels.workspace_size(n))
        self._center = self._state[:n]
        self._ud = self._state[n:m].reshape(n, n)
        self._aux = self._state[m:m + 1]
        self._counts = self._state[m + 1:m + 1 + kernels.N_COUNTS]

    def _set_state(self, center, shape, name):
        ud = np.zeros_like(shape)
        if kernels.ud_from_shape(np.ascontiguousarray(shape), ud) != kernels.UPDATED:
            raise ValueError(f"{name} is not numerically positive definite (a U-D pivot is not positive)")
        self._center[:] = center
        self._ud[:] = ud
        self._aux[0] = 1.0

    def _configure(self, method, tighten, on_inconsistent, inflation):
        """Validate the settings and bind the kernels' scalar arguments to them."""
        if method not in kernels.METHOD_CODES:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        inflation = as_real_scalar(inflation, "inflation")
        if not (0.0 <= inflation < 1e-3):
            raise ValueError(f"inflation must be in [0, 1e-3), got {inflation}")
        self._method = method
        self._tighten = bool(tighten)
        self._policy = _check_policy(on_inconsistent)
        self._inflation = inflation
        self._code = kernels.METHOD_CODES[method]
        base = (self._n, self._code, self._tighten, inflation)
        self._one_args = base
        self._rows_args = base + (self._policy != "status", self._policy == "raise")

    # the settings: plain attributes to read and set, validated when set
    method = property(lambda self: self._method,
                      lambda self, v: self._configure(v, self._tighten, self._policy, self._inflation),
                      doc="The member of the Fogel-Huang family (see :data:`METHODS`).")
    tighten = property(lambda self: self._tighten,
                       lambda self, v: self._configure(self._method, v, self._policy, self._inflation),
                       doc="Whether each strip is clipped to the ellipsoid first.")
    on_inconsistent = property(lambda self: self._policy,
                               lambda self, v: self._configure(self._method, self._tighten, v, self._inflation),
                               doc='The inconsistency policy: "raise", "status" or "reset".')
    inflation = property(lambda self: self._inflation,
                         lambda self, v: self._configure(self._method, self._tighten, self._policy, v),
                         doc="Relative safety inflation of every updated shape.")

    @property
    def drift(self):
        """Drift bound per sample, or ``None``.

        The half-widths ``delta`` (an ndarray copy) of a box bound,
        ``theta_{k+1} - theta_k`` in ``[-delta, delta]``; or, for an
        ellipsoidal bound, the :class:`~setmembership.sets.Ellipsoid` centred at
        0. When set, every sample (:meth:`update` call, or ``rows_per_sample``
        rows of :meth:`update_batch`) is preceded by :meth:`predict` with it.
        """
        if self._drift is None:
            return None
        if self._drift_ell:
            from ..sets import Ellipsoid

            return Ellipsoid(np.zeros(self._n), self._drift_W)
        return self._drift.copy()

    @drift.setter
    def drift(self, value):
        if value is None:
            self._drift, self._drift_ell, self._drift_W = None, False, None
            return
        kind, arg, W = self._drift_argument(value)
        self._drift, self._drift_ell, self._drift_W = arg, kind, W

    def _drift_argument(self, value):
        """``(ellipsoidal, kernel argument, W)`` of a drift bound: the box's half-widths, or W's factor."""
        ds = as_drift_set(value, self._n, "drift")
        if ds.kind == "box":
            return False, ds.delta, None
        W = ds.W
        w_ud = np.zeros_like(W)
        if kernels.ud_from_shape(np.ascontiguousarray(W), w_ud) != kernels.UPDATED:
            raise ValueError("drift: the drift ellipsoid's shape is not numerically positive definite "
                             "(a U-D pivot is not positive)")
        return True, w_ud, W.copy()

    @staticmethod
    def _prior_set(prior):
        from ..sets import Box, Ellipsoid, Polytope

        if isinstance(prior, Ellipsoid):
            return prior.center, prior.shape
        if isinstance(prior, (Box, Polytope)):
            lower, upper = prior.interval_hull()
            return prior_ball(lower, upper, margin=0.0)
        raise TypeError("shape is required unless the first argument is a Box, Ellipsoid or Polytope, "
                        f"got {type(prior).__name__} without a shape")

    # ------------------------------------------------------------------ set-up
    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        r"""Start from the smallest ball around the box ``lower <= theta <= upper``.

        The ball is centred at the box centre with radius half the box diagonal
        (for :math:`|\theta_j| \le b` that is :math:`b\sqrt{n}`), so it contains
        the box. Keyword arguments go to the constructor.
        """
        return cls(*prior_ball(lower, upper, margin=0.0), **kwargs)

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
        """Centre of the ellipsoid, the point estimate (a copy: it does not change with later updates)."""
        return self._center.copy()

    @center.setter
    def center(self, value):
        self._center[:] = as_vector(value, "center", self.n_params)

    @property
    def shape(self):
        """Shape matrix :math:`P = U D U^T` of the ellipsoid (a new array, formed from the factor)."""
        P = np.empty((self.n_params, self.n_params))
        kernels.shape_from_ud(self._ud, P)
        return P

    @shape.setter
    def shape(self, value):
        P = as_spd_matrix(value, "shape", self.n_params)
        c = self._center.copy()
        self._set_state(c, P, "shape")

    @property
    def ud(self):
        """The factor of the shape (a copy): ``D`` on the diagonal, unit upper triangular ``U`` above it."""
        return np.triu(self._ud)

    @property
    def scale(self):
        """Dasgupta-Huang bound :math:`\\sigma^2` (1.0 for the other methods)."""
        return float(self._aux[0])

    @property
    def counts(self):
        """Strips processed, by outcome: ``{Status.UPDATED: k, ...}``."""
        return {s: int(self._counts[int(s)]) for s in Status}

    def predict(self, drift=None):
        r"""Drift step: replace the ellipsoid by an outer bound of its sum with the drift set.

        For a parameter that may move before the next sample. The centre stays;
        the shape grows.

        * A box ``[-drift, drift]`` (half-widths :math:`\delta_i`): for
          ``method="min-trace"`` the min-trace outer bound of the sum,
          :math:`P_+ = (\sqrt{\operatorname{tr}P} + \sum_i\delta_i)(P/\sqrt{\operatorname{tr}P} + \operatorname{diag}\delta)`;
          otherwise segment by segment with the min-volume weight
          (:func:`setmembership.kernels.ud_predict_box`). O(n^2) per segment.
        * An ellipsoid :math:`\{d : d^T W^{-1} d \le 1\}`:
          :math:`P_+ = (1 + 1/p)P + (1 + p)W` with
          :math:`p = \sqrt{\operatorname{tr}P/\operatorname{tr}W}` for
          ``method="min-trace"`` (the min-trace member), otherwise the
          min-volume :math:`p`, the positive root of
          :math:`\sum_i 1/(p + \nu_i) = n/(p(p+1))` with :math:`\nu_i` the
          eigenvalues of :math:`W^{-1}P`
          (:func:`setmembership.kernels.ud_predict_ellipsoid`). The eigenvalues
          make the min-volume step O(n^3) per sample (plus the n rank-one
          adds); the min-trace one needs only the two traces.

        The factor stays valid.

        Parameters
        ----------
        drift : float, array_like (n,), Box or Ellipsoid, optional
            Half-widths of the drift box (``>= 0``), a
            :class:`~setmembership.sets.Box` symmetric about 0, or an
            :class:`~setmembership.sets.Ellipsoid` centred at 0. Default: the
            estimator's :attr:`drift` option.

        Returns
        -------
        Status
            ``UPDATED``, or ``NO_INFORMATION`` for a zero (box) drift.

        Raises
        ------
        ValueError
            A negative or non-finite drift, a wrong dimension, a box not
            symmetric about 0 or an ellipsoid not centred at 0, or none given
            and none set; a grown shape that overflows float64. The state is
            then unchanged.
        """
        if drift is None:
            if self._drift is None:
                raise ValueError("drift must be given (the estimator has no drift option set)")
            ellipsoidal, arg = self._drift_ell, self._drift
        else:
            ellipsoidal, arg, _ = self._drift_argument(drift)
        if ellipsoidal:
            if _predict_ell_entry is None:
                _bind_drift_ellipsoid()
            code = _predict_ell_entry(self._state, arg, self._n, self._code, self._inflation)
        else:
            if _predict_entry is None:
                _bind_drift()
            code = _predict_entry(self._state, arg, self._n, self._code, self._inflation)
        if code == kernels.UNRESOLVED:
            raise ValueError("drift: the grown ellipsoid does not fit float64 (state unchanged)")
        return _STATUS[code]

    def kernel_state(self):
        """The live state arrays ``(center, ud, aux)`` for :func:`setmembership.kernels.ud_update`.

        These are views of the estimator's own storage: a user's ``@numba.njit``
        loop that passes them to the kernels updates this estimator in place
        (with the workspace from :func:`setmembership.kernels.workspace`).
        The ``counts`` are not updated by such a loop.
        """
        return self._center, self._ud, self._aux

    def kernel_counts(self):
        """The live counters by status code (float64, :data:`setmembership.kernels.N_COUNTS` entries).

        A compiled loop that calls the kernels on :meth:`kernel_state` adds its
        statuses here (``counts[code] += 1``) so that :attr:`counts` stays right.
        """
        return self._counts

    def reset(self):
        """Go back to the prior ellipsoid (all data discarded)."""
        self._state[:self._n_state] = self._prior

    def copy(self):
        """An independent copy with the same parameters, prior and state."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new._alloc(self.n_params)
        new._state[:] = self._state
        new._prior = self._prior.copy()
        new._drift = None if self._drift is None else self._drift.copy()
        new._drift_W = None if self._drift_W is None else self._drift_W.copy()
        return new

    def __getstate__(self):
        return {"method": self.method, "tighten": self.tighten, "on_inconsistent": self.on_inconsistent,
                "inflation": self.inflation, "state": self._state[:self._n_state].copy(),
                "prior": self._prior.copy(), "counts": self._counts.tolist(), "n": self.n_params,
                "drift": self.drift}

    def __setstate__(self, d):
        self._n = d["n"]
        self._configure(d["method"], d["tighten"], d["on_inconsistent"], d["inflation"])
        self.drift = d.get("drift")
        self._alloc(d["n"])
        self._state[:self._n_state] = d["state"]
        self._prior = np.asarray(d["prior"], dtype=float).copy()
        self._counts[:len(d["counts"])] = d["counts"]

    def _snapshot_into(self, buf):
        """Copy the state (not the workspace) into a preallocated ``buf``; counts returned."""
        np.copyto(buf, self._state[:self._n_state])
        return self._counts.copy()

    def _restore_from(self, buf, counts):
        self._state[:self._n_state] = buf
        self._counts[:] = counts

    def ellipsoid(self):
        """The current ellipsoid as an immutable :class:`~setmembership.sets.Ellipsoid`."""
        from ..sets import Ellipsoid

        return Ellipsoid(self._center, self.shape)

    def mahalanobis2(self, theta):
        r""":math:`(\theta-c)^T P^{-1}(\theta-c)`, computed from the factor (back substitution)."""
        theta = as_vector(theta, "theta", self.n_params)
        return float(kernels.ud_mahalanobis2(self._center, self._ud, theta, np.empty(self.n_params)))

    def contains(self, theta, tol=config.CONTAINS_TOL):
        r"""True when :math:`(\theta-c)^T P^{-1}(\theta-c) \le 1 + \text{tol}` (from the factor)."""
        return self.mahalanobis2(theta) <= 1.0 + tol

    def interval_hull(self):
        r"""Tight per-axis bounds :math:`c_i \pm \sqrt{P_{ii}}`, as ``(lower, upper)`` (O(n^2), no LP)."""
        half = _half_widths(self._ud, np.eye(self.n_params))
        return self._center - half, self._center + half

    def predict_interval(self, phi):
        r"""Range of :math:`\varphi^T\theta` over the ellipsoid: :math:`\varphi^T c \pm \sqrt{\varphi^T P \varphi}`.

        Parameters
        ----------
        phi : array_like, shape (n,) or (m, n)
            Regressor(s) of the outputs to predict.

        Returns
        -------
        lower, upper : float or ndarray (m,)
            Bounds on the noise-free output; add :math:`\pm\gamma` for a
            measured one.
        """
        Phi = as_regressors(phi, self.n_params)
        half = _half_widths(self._ud, Phi)
        mid = Phi @ self._center
        if Phi.ndim == 1:
            return float(mid - half), float(mid + half)
        return mid - half, mid + half

    def log_volume(self):
        """Natural logarithm of the volume (from the factor: no overflow for wide sets)."""
        from math import lgamma, log, pi

        n = self.n_params
        return 0.5 * n * log(pi) - lgamma(0.5 * n + 1.0) + 0.5 * float(np.log(np.diag(self._ud)).sum())

    def volume(self):
        """Volume of the ellipsoid."""
        return float(np.exp(self.log_volume()))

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
            Non-finite or non-real input, wrong shapes, ``bound <= 0`` (the
            state is unchanged).
        TypeError
            Input that is not numeric (strings, bytes, complex).
        InconsistentDataError
            With ``on_inconsistent="raise"``, when a strip misses the set (the
            state is as before the call).
        """
        if self._drift is not None:
            return self._update_drifting(phi, y, bound)
        if type(phi) is np.ndarray and phi.dtype is _F64:
            nd = phi.ndim
            if nd == 2 and type(y) is np.ndarray and type(bound) is np.ndarray and y.dtype is _F64 \
                    and bound.dtype is _F64 and y.ndim == 1 and bound.ndim == 1:
                # the common vector case: shapes are checked by the kernel
                statuses = _empty(phi.shape[0], _I8)
                stop = (_rows_entry or _bind_rows())(self._state, phi, y, bound, statuses, *self._rows_args)
                if stop == -1:
                    return statuses
                if stop >= 0:  # an invalid row (nothing applied) or a policy to apply
                    self._finish_rows(phi, y, bound, statuses, stop, "phi", "bound")
                    return statuses
                return self._update_rows(phi, y, bound)  # a length mismatch: the checked path says which
            if nd != 1:
                return self._update_rows(as_float_array(phi, "phi", ndim=(1, 2), finite=False), y, bound)
        else:
            phi = as_float_array(phi, "phi", ndim=(1, 2), finite=False)
            if phi.ndim == 2:
                return self._update_rows(phi, y, bound)
        yf = y if type(y) is float else as_real_scalar(y, "y", finite=False)
        bf = bound if type(bound) is float else as_real_scalar(bound, "bound", finite=False)
        code = (_update_entry or _bind_update())(self._state, phi, yf, bf, *self._one_args)
        if code < 0:
            raise ValueError(f"phi must have length {self._n}, got {phi.shape[0]}")
        if code == kernels.INCONSISTENT:
            code = self._inconsistent_single(phi, yf, bf)
            self._counts[code] += 1
        elif code == kernels.INVALID_INPUT:
            self._raise_invalid(phi[None, :], np.array([yf]), np.array([bf]), single=True)
        return _STATUS[code]

    def update_batch(self, Phi, y, bound=None, *, bounds=None, rows_per_sample=1):
        """Process a whole record of strips in one compiled loop.

        Parameters
        ----------
        Phi : array_like, shape (N, n)
            One regressor per row.
        y : array_like, shape (N,)
            Measurements.
        bound : float or array_like, shape (N,)
            Noise bounds (a scalar applies to every row), as in :meth:`update`.
        bounds : float or array_like, shape (N,), optional
            The earlier name of ``bound``, still accepted.
        rows_per_sample : int
            With a :attr:`drift` option: rows per sample (the drift step comes
            before each sample's first row). Default 1.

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
        bound = one_bound(bound, bounds)
        Phi = as_float_array(Phi, "Phi", ndim=2, finite=False)
        if self._drift is not None:
            rps = as_real_scalar(rows_per_sample, "rows_per_sample")
            if not (rps >= 1 and rps == int(rps)):
                raise ValueError(f"rows_per_sample must be a positive integer, got {rows_per_sample!r}")
            Phi, y, b = self._coerce_rows(Phi, y, bound, "Phi", "bound")
            return self._drift_rows(Phi, y, b, int(rps), "Phi", "bound")
        return self._update_rows(Phi, y, bound, phi_name="Phi", bound_name="bound")

    # ---------------------------------------------------------------- private
    def _coerce_rows(self, Phi, y, bounds, phi_name, bound_name):
        m, n = Phi.shape
        if n != self._center.shape[0]:
            raise ValueError(f"{phi_name} must have {self._center.shape[0]} columns, got {n}")
        if not (type(y) is np.ndarray and y.dtype is _F64 and y.ndim == 1):
            y = as_float_array(y, "y", ndim=1, finite=False)
        if y.shape[0] != m:
            raise ValueError(f"y must have length {m} (one per row of {phi_name}), got {y.shape[0]}")
        b = bounds
        if not (type(b) is np.ndarray and b.dtype is _F64 and b.ndim == 1):
            b = as_float_array(bounds, bound_name, ndim=(0, 1), finite=False)
        if b.ndim == 0:
            b = np.full(m, float(b))
        elif b.shape[0] != m:
            raise ValueError(f"{bound_name} must be a scalar or have length {m}, got {b.shape[0]}")
        return Phi, y, b

    def _update_rows(self, Phi, y, bounds, phi_name="phi", bound_name="bound"):
        Phi, y, b = self._coerce_rows(Phi, y, bounds, phi_name, bound_name)
        statuses = _empty(Phi.shape[0], _I8)
        stop = (_rows_entry or _bind_rows())(self._state, Phi, y, b, statuses, *self._rows_args)
        if stop >= 0:  # an invalid or (with "raise"/"reset") an inconsistent row
            self._finish_rows(Phi, y, b, statuses, stop, phi_name, bound_name)
        return statuses

    def _finish_rows(self, Phi, y, b, statuses, stop, phi_name, bound_name):
        """Continue :meth:`_update_rows` after the kernel stopped at row ``stop``."""
        m = Phi.shape[0]
        policy = self.on_inconsistent
        rows = _rows_entry or _bind_rows()
        start = 0
        while True:
            row = start + stop
            if statuses[row] == kernels.INVALID_INPUT:
                # found before any row was applied: every row is checked before the first update
                self._raise_invalid(Phi[row:row + 1], y[row:row + 1], b[row:row + 1],
                                    row=row, phi_name=phi_name, bound_name=bound_name)
            if policy == "raise":
                # the kernel rolled the state back: report the row against the set it met
                self._raise_inconsistent(Phi[row], y[row], b[row], row, replay=(Phi[:row], y[:row], b[:row]))
            # reset: back to the prior, apply this row there, go on after it
            statuses[row] = self._reset_and_apply(Phi[row], y[row], b[row])
            self._counts[kernels.RESET] += 1
            start = row + 1
            if start >= m:
                return
            stop = rows(self._state, Phi[start:], y[start:], b[start:], statuses[start:],
                        *self._one_args, True, False)
            if stop < 0:
                return

    def _update_drifting(self, phi, y, bound):
        """:meth:`update` with the drift option: the call is one sample, its drift step first."""
        phi = as_float_array(phi, "phi", ndim=(1, 2), finite=False)
        if phi.ndim == 1:
            if phi.shape[0] != self._n:
                raise ValueError(f"phi must have length {self._n}, got {phi.shape[0]}")
            yf = as_real_scalar(y, "y", finite=False)
            bf = as_real_scalar(bound, "bound", finite=False)
            st = self._drift_rows(phi[None, :], np.array([yf]), np.array([bf]), 1, "phi", "bound", single=True)
            return _STATUS[int(st[0])]
        Phi, y, b = self._coerce_rows(phi, y, bound, "phi", "bound")
        return self._drift_rows(Phi, y, b, max(1, Phi.shape[0]), "phi", "bound")

    def _drift_rows(self, Phi, y, b, rps, phi_name, bound_name, single=False):
        if self._drift_ell:
            entry = _drift_ell_rows_entry or _bind_drift_ellipsoid()
        else:
            entry = _drift_rows_entry or _bind_drift()
        statuses = _empty(Phi.shape[0], _I8)
        stop_incons, rollback = self._rows_args[4], self._rows_args[5]
        stop = entry(self._state, Phi, y, b, statuses, self._drift, rps, 0, *self._one_args, stop_incons, rollback)
        start = 0
        while stop >= 0:
            row = start + stop
            code = statuses[row]
            if code == kernels.INVALID_INPUT:
                self._raise_invalid(Phi[row:row + 1], y[row:row + 1], b[row:row + 1], row=row, single=single,
                                    phi_name=phi_name, bound_name=bound_name)
            if code == kernels.UNRESOLVED:
                raise ValueError(f"drift: the grown ellipsoid does not fit float64 (row {row}; state unchanged)")
            if self._policy == "raise":
                # report against the set the row met: the rows before it and its drift step
                at = self.copy()
                at.on_inconsistent = "status"
                at._drift_rows(np.ascontiguousarray(Phi[:row]), y[:row], b[:row], rps, phi_name, bound_name)
                if row % rps == 0:
                    at.predict()
                self._raise_inconsistent(Phi[row], y[row], b[row], row, at=at)
            statuses[row] = self._reset_and_apply(Phi[row], y[row], b[row])
            self._counts[kernels.RESET] += 1
            start = row + 1
            if start >= Phi.shape[0]:
                break
            stop = entry(self._state, Phi[start:], y[start:], b[start:], statuses[start:], self._drift, rps,
                         start % rps, *self._one_args, True, False)
        return statuses

    def _reset_and_apply(self, phi, y, bound):
        """The ``"reset"`` policy: back to the prior, then the strip (skipped if it misses the prior too).

        The strip's own outcome at the prior is not counted: the row counts once, as RESET.
        """
        self.reset()
        counts = self._counts.copy()
        (_update_entry or _bind_update())(self._state, phi, float(y), float(bound), *self._one_args)
        self._counts[:] = counts
        return kernels.RESET

    def _inconsistent_single(self, phi, y, bound):
        if self.on_inconsistent == "raise":
            self._raise_inconsistent(phi, y, bound, 0)
        if self.on_inconsistent == "status":
            return kernels.INCONSISTENT
        return self._reset_and_apply(phi, y, bound)

    def _raise_inconsistent(self, phi, y, bound, row, replay=None, at=None):
        center, ud = (self._center, self._ud) if at is None else (at._center, at._ud)
        if replay is not None and replay[0].shape[0]:
            # the set as it was when the row arrived: the rows before it, applied to a copy
            tmp = self.copy()
            tmp.on_inconsistent = "status"
            tmp._update_rows(np.ascontiguousarray(replay[0]), replay[1], replay[2])
            center, ud = tmp._center, tmp._ud
        eps = float(y - phi @ center)
        width = float(_half_widths(ud, phi))
        raise InconsistentDataError(
            f"row {row}: the strip |y - phi' theta| <= {bound:g} misses the set "
            f"(prediction error {eps:.6g}, set half-width along phi {width:.6g}): "
            "every parameter is falsified",
            row=row, residual=eps, bound=float(bound))

    _raise_invalid = staticmethod(raise_invalid_row)
