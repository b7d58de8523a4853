r"""Recursive outer-bounding parallelotope (Vicino-Zappa / Chisci-Garulli-Zappa family).

A parallelotope is the intersection of ``n`` strips with linearly independent
normals,

.. math:: \mathcal P = \{\theta : l_k \le r_k^\top\theta \le h_k,\ k = 1..n\}
    = \{R^{-1}c + R^{-1}\operatorname{diag}(w)\,\xi : \|\xi\|_\infty \le 1\},

with :math:`c = (l+h)/2`, :math:`w = (h-l)/2`. Intersected with a new strip
:math:`S = \{\theta : |y - \varphi^\top\theta| \le \gamma\}`, it is replaced by
the smallest of the ``n + 1`` parallelotopes that contain
:math:`\mathcal P \cap S` and keep ``n - 1`` of its strips: the old one, or the
one where strip :math:`j` gives way to :math:`S` clipped to the extent of
:math:`\mathcal P` along :math:`\varphi`. With :math:`a = R^{-\top}\varphi` and
:math:`\sigma` the clipped strip's half-width its volume is
:math:`\operatorname{vol}(\mathcal P)\,\sigma/(|a_j| w_j)`, so :math:`j` is the
index of the largest :math:`|a_j| w_j`, and the strip is taken when
:math:`\sigma < |a_j| w_j`. References: A. Vicino and G. Zappa, "Sequential
approximation of feasible parameter sets for identification with set
membership uncertainty", IEEE Trans. Automatic Control 41(6), 1996;
L. Chisci, A. Garulli and G. Zappa, "Recursive state bounding by
parallelotopes", Automatica 32(7), 1996.

Cost: O(n^2) per strip, no LP. The normals are stored as given (data
regressors and the prior's axes) and the bounds are certified outer bounds, so
the set is sound by construction; see :mod:`setmembership.kernels.parallelotope`
for how the rounding is accounted for.
"""

import math

import numpy as np

from ..kernels import parallelotope as pk
from .. import config, kernels
from ..lp.highs import row_norms
from .._validation import (as_float_array, as_nonnegative_scalar, as_real_scalar, as_regressors,
                           as_vector, first_bad_row, one_bound, raise_invalid_row)
from ..sets.drift import as_drift_set
from .base import DriftOption, prior_from_pair
from .base import drift_option as _drift_option
from ..status import INCONSISTENCY_POLICIES, InconsistentDataError, Status

__all__ = ["ParallelotopeEstimator"]

_STATUS = {int(s): s for s in Status}
_F64 = np.dtype(np.float64)
_I8 = np.dtype(np.int8)


def _check_policy(on_inconsistent):
    if on_inconsistent not in INCONSISTENCY_POLICIES:
        raise ValueError(f"on_inconsistent must be one of {INCONSISTENCY_POLICIES}, got {on_inconsistent!r}")
    return on_inconsistent


def _check_inflation(inflation):
    inflation = as_real_scalar(inflation, "inflation")
    if not (0.0 <= inflation < 1e-3):
        raise ValueError(f"inflation must be in [0, 1e-3), got {inflation}")
    return inflation


def _prior_box(prior, upper=None):
    """``(lower, upper)`` of a prior: a Box, anything with ``interval_hull()``, or two vectors."""
    if upper is None:
        prior = prior_from_pair(prior)  # a (lower, upper) pair becomes a Box
    if upper is not None:
        lower = as_vector(prior, "lower")
        upper = as_vector(upper, "upper", lower.shape[0])
    elif hasattr(prior, "lower") and hasattr(prior, "upper"):
        lower = as_vector(prior.lower, "prior.lower")
        upper = as_vector(prior.upper, "prior.upper", lower.shape[0])
    elif hasattr(prior, "interval_hull"):
        lo, up = prior.interval_hull()
        lower = as_vector(lo, "prior.interval_hull()[0]")
        upper = as_vector(up, "prior.interval_hull()[1]", lower.shape[0])
    else:
        raise TypeError(f"prior must be a Box, a set with interval_hull(), or lower and upper; "
                        f"got {type(prior).__name__}")
    if lower.shape[0] == 0:
        raise ValueError("prior must have at least one dimension")
    if not (lower < upper).all():
        raise ValueError("lower must be strictly below upper in every entry")
    if not (np.isfinite(0.5 * upper - 0.5 * lower).all()):
        raise ValueError("the prior box is too wide for float64")
    return lower.copy(), upper.copy()


def _drift_arrays(ds, n):
    """``(kind, delta, W)`` for the kernels (the unused one a placeholder of the right shape)."""
    if ds.kind == "box":
        return pk.DRIFT_BOX, ds.delta, np.zeros((n, n))
    return pk.DRIFT_ELLIPSOID, np.zeros(n), np.ascontiguousarray(ds.W, dtype=np.float64)


def _rows_per_sample(value):
    rps = as_real_scalar(value, "rows_per_sample")
    if not (rps >= 1 and rps == int(rps)):
        raise ValueError(f"rows_per_sample must be a positive integer, got {value!r}")
    return int(rps)


class _RecursiveSet(DriftOption):
    """Shared public behaviour of the recursive set estimators (validation, policies, batches).

    A subclass provides ``_k_one(phi, y, bound) -> code`` (counts kept by the
    kernel except INCONSISTENT/INVALID_INPUT), ``_k_rows(Phi, y, b, statuses,
    stop) -> stop``, ``_snapshot()``/``_restore(snap)``, ``reset()``,
    ``_count(code)`` and ``_describe_miss(phi)`` (the set's range along phi);
    for the drift step ``_k_predict(drift_set) -> code`` (state unchanged
    unless ``UPDATED``) and ``_k_rows_drift(Phi, y, b, statuses, stop, rps,
    phase) -> stop`` (a drift step before each sample; a drift step that
    would exceed ``config.DRIFT_MAX_BOUND`` stops at its row with ``UNRESOLVED``).
    Instances keep the ``drift=`` option in ``_drift`` (``None`` or a
    :class:`~setmembership.sets.DriftSet`).
    """

    _drift = None

    # ---------------------------------------------------------------- updates
    def update(self, phi, y, bound):
        """Process one measurement.

        Parameters
        ----------
        phi : array_like, shape (n,) or (m, n)
            Regressor; a 2-D ``phi`` is a vector measurement (``m`` strips in order).
        y : float or array_like, shape (m,)
        bound : float or array_like, shape (m,)
            Noise bound(s) :math:`\\gamma > 0` (a scalar applies to every row).

        Returns
        -------
        Status or ndarray of int8
            The :class:`~setmembership.Status` of the strip, or one code per row.

        Raises
        ------
        ValueError
            Non-finite or non-real input, wrong shapes, ``bound <= 0`` (state unchanged).
        InconsistentDataError
            With ``on_inconsistent="raise"``, when a strip misses the set (state as before the call).
        """
        phi = as_float_array(phi, "phi", ndim=(1, 2), finite=False)
        if phi.ndim == 2:
            rps = None if self._drift is None else max(1, phi.shape[0])  # the call is one sample
            return self._update_rows(phi, y, bound, "phi", "bound", rps)
        if phi.shape[0] != self._n:
            raise ValueError(f"phi must have length {self._n}, got {phi.shape[0]}")
        yf = as_real_scalar(y, "y", finite=False)
        bf = as_real_scalar(bound, "bound", finite=False)
        if self._drift is not None:
            if not (np.isfinite(phi).all() and math.isfinite(yf) and 0.0 < bf < math.inf):
                # the checked path raises the error that names the argument
                self._update_rows(phi[None, :], np.array([yf]), np.array([bf]), "phi", "bound", 1, single=True)
            return self._update_one_drifting(phi, yf, bf)
        code = self._k_one(phi, yf, bf)
        if code == kernels.INVALID_INPUT:
            self._raise_invalid(phi[None, :], np.array([yf]), np.array([bf]), single=True)
        if code == kernels.INCONSISTENT:
            if self._policy == "raise":
                self._raise_inconsistent(phi, yf, bf, 0)
            if self._policy == "status":
                self._count(kernels.INCONSISTENT)
            else:
                code = self._reset_and_apply(phi, yf, bf)
        return _STATUS[code]

    def _update_one_drifting(self, phi, y, bound):
        """One valid strip with the drift option: the drift step, then the strip (the call is atomic)."""
        snap = self._snapshot() if self._policy == "raise" else None
        code = self._k_predict(self._drift)
        if code == kernels.UNRESOLVED:  # nothing changed
            raise ValueError(f"drift: the grown set would exceed {config.DRIFT_MAX_BOUND:g} in magnitude "
                             "(state unchanged)")
        code = self._k_one(phi, y, bound)
        if code == kernels.INCONSISTENT:
            if self._policy == "raise":
                try:
                    self._raise_inconsistent(phi, y, bound, 0)  # against the set the strip met
                finally:
                    self._restore(snap)
            if self._policy == "status":
                self._count(kernels.INCONSISTENT)
            else:
                code = self._reset_and_apply(phi, y, bound)
        return _STATUS[code]

    def update_batch(self, Phi, y, bound=None, *, bounds=None, rows_per_sample=1):
        """Process a record of strips in one compiled loop.

        Parameters
        ----------
        Phi : array_like, shape (N, n)
        y : array_like, shape (N,)
        bound : float or array_like, shape (N,)
            The noise bounds (> 0), as in every estimator's ``update_batch``.
        bounds : float or array_like, shape (N,), optional
            The same argument under its earlier name (keyword only; give one of the two).
        rows_per_sample : int
            With a :attr:`drift` option: rows per sample (the drift step comes
            before each sample's first row). Default 1.

        Returns
        -------
        ndarray of int8, shape (N,)
            One status code per row (see :class:`~setmembership.Status`).

        Raises
        ------
        ValueError
            Invalid input, naming the argument and the row; the state is unchanged.
        InconsistentDataError
            With ``on_inconsistent="raise"``; the state is as before the call and
            the error's ``row`` is the first offending row.
        """
        bounds = one_bound(bound, bounds)
        Phi = as_float_array(Phi, "Phi", ndim=2, finite=False)
        rps = None if self._drift is None else _rows_per_sample(rows_per_sample)
        return self._update_rows(Phi, y, bounds, "Phi", "bounds", rps)

    def _coerce_rows(self, Phi, y, bounds, phi_name, bound_name):
        m, n = Phi.shape
        if n != self._n:
            raise ValueError(f"{phi_name} must have {self._n} columns, got {n}")
        y = as_float_array(y, "y", ndim=1, finite=False)
        if y.shape[0] != m:
            raise ValueError(f"y must have length {m} (one per row of {phi_name}), got {y.shape[0]}")
        b = as_float_array(bounds, bound_name, ndim=(0, 1), finite=False)
        if b.ndim == 0:
            b = np.full(m, float(b))
        elif b.shape[0] != m:
            raise ValueError(f"{bound_name} must be a scalar or have length {m}, got {b.shape[0]}")
        return Phi, y, b

    def _update_rows(self, Phi, y, bounds, phi_name, bound_name, rps=None, single=False):
        """Rows in order; ``rps`` (with the drift option): rows per sample, a drift step before each."""
        Phi, y, b = self._coerce_rows(Phi, y, bounds, phi_name, bound_name)
        m = Phi.shape[0]
        statuses = np.empty(m, _I8)
        if m == 0:
            return statuses
        if rps is not None:
            # every row is checked before the first drift step
            bad, _ = first_bad_row(Phi, y, b)
            if bad >= 0:
                self._raise_invalid(Phi[bad:bad + 1], y[bad:bad + 1], b[bad:bad + 1], row=bad, single=single,
                                    phi_name=phi_name, bound_name=bound_name)
        snap = self._snapshot() if (self._policy == "raise" or rps is not None) else None
        start = 0
        while start < m:
            if rps is None:
                stop = self._k_rows(Phi[start:], y[start:], b[start:], statuses[start:], self._policy != "status")
            else:
                stop = self._k_rows_drift(Phi[start:], y[start:], b[start:], statuses[start:],
                                          self._policy != "status", rps, start % rps)
            if stop < 0:
                break
            row = start + stop
            if statuses[row] == kernels.INVALID_INPUT:  # found before any row was applied
                self._raise_invalid(Phi[row:row + 1], y[row:row + 1], b[row:row + 1], row=row, single=single,
                                    phi_name=phi_name, bound_name=bound_name)
            if statuses[row] == kernels.UNRESOLVED:  # a drift step beyond float64: nothing of the call is kept
                self._restore(snap)
                raise ValueError(f"drift: the grown set would exceed {config.DRIFT_MAX_BOUND:g} in magnitude "
                                 f"(row {row}; state unchanged)")
            if self._policy == "raise":
                self._restore(snap)
                tmp = self.copy()
                tmp._policy = "status"
                if row:
                    tmp._update_rows(np.ascontiguousarray(Phi[:row]), y[:row], b[:row], phi_name, bound_name, rps)
                if rps is not None and row % rps == 0:
                    tmp.predict()  # the set the row met: its sample's drift step included
                tmp._raise_inconsistent(Phi[row], y[row], b[row], row)
            statuses[row] = self._reset_and_apply(Phi[row], float(y[row]), float(b[row]))
            start = row + 1
        return statuses

    def _reset_and_apply(self, phi, y, bound):
        """The ``"reset"`` policy: back to the prior, then the strip; the row counts once, as RESET."""
        counts = self._counts_array().copy()
        self.reset()
        self._k_one(np.ascontiguousarray(phi), float(y), float(bound))
        self._counts_array()[:] = counts
        self._count(kernels.RESET)
        return kernels.RESET

    def _raise_inconsistent(self, phi, y, bound, row):
        lo, hi = self._range_along(np.ascontiguousarray(phi, dtype=float))
        raise InconsistentDataError(
            f"row {row}: the strip |y - phi' theta| <= {bound:g} (y = {y:.6g}) misses the set, whose range "
            f"along phi is [{lo:.6g}, {hi:.6g}]: every parameter is falsified",
            row=row, residual=float(y - 0.5 * (lo + hi)), bound=float(bound))

    _raise_invalid = staticmethod(raise_invalid_row)

    def _count(self, code):
        self._counts_array()[code] += 1


    def predict(self, drift=None):
        r"""Drift step: replace the set by a sound outer bound of its Minkowski sum with the drift set.

        For a parameter that may move by :math:`d \in D` before the next
        sample: every half-space :math:`a^\top\theta \le b` of the set moves out
        by the support of :math:`D` along its normal,
        :math:`b \leftarrow b + h_D(a)`, with :math:`h_D(a) = |a|^\top\delta`
        for the box :math:`[-\delta, \delta]` and
        :math:`h_D(a) = \sqrt{a^\top W a}` for the ellipsoid
        :math:`\{d : d^\top W^{-1} d \le 1\}`. Each point :math:`x + d`
        (:math:`x` in the set, :math:`d \in D`) satisfies
        :math:`a^\top(x + d) \le b + h_D(a)`, so the new set contains the sum.

        Parameters
        ----------
        drift : float, array_like (n,), Box or Ellipsoid, optional
            The drift set (see :attr:`drift`). Default: the estimator's
            :attr:`drift` option.

        Returns
        -------
        Status
            ``UPDATED``, or ``NO_INFORMATION`` for a zero drift.

        Raises
        ------
        ValueError
            A bad drift bound (negative, non-finite, wrong length, not
            centred at 0, not positive definite), none given and none set, or
            a grown set beyond ``config.DRIFT_MAX_BOUND``; the state is unchanged.
        """
        if drift is None:
            if self._drift is None:
                raise ValueError("drift must be given (the estimator has no drift option set)")
            ds = self._drift
        else:
            ds = as_drift_set(drift, self._n, "drift")
        code = self._k_predict(ds)
        if code == kernels.UNRESOLVED:
            raise ValueError(f"drift: the grown set would exceed {config.DRIFT_MAX_BOUND:g} in magnitude "
                             "(state unchanged)")
        if code == kernels.INVALID_INPUT:
            raise ValueError("drift must be finite and >= 0 (state unchanged)")
        return _STATUS[code]

    @property
    def counts(self):
        """Strips processed, by outcome: ``{Status.UPDATED: k, ...}``."""
        c = self._counts_array()
        return {s: int(c[int(s)]) for s in Status}

    @property
    def on_inconsistent(self):
        """The inconsistency policy: ``"raise"``, ``"status"`` or ``"reset"``."""
        return self._policy

    @on_inconsistent.setter
    def on_inconsistent(self, value):
        self._policy = _check_policy(value)

    @property
    def n_params(self):
        """Number of parameters ``n``."""
        return self._n

    def minimax_center(self):
        """Midpoint of the interval hull: the worst-case optimal estimate in the infinity norm."""
        lower, upper = self.interval_hull()
        return 0.5 * lower + 0.5 * upper

    def predict_interval(self, phi):
        r"""Certified range of :math:`\varphi^T\theta` over the set, for one or more regressors.

        Returns
        -------
        lower, upper : float or ndarray (m,)
        """
        Phi = as_regressors(phi, self._n)
        if Phi.ndim == 1:
            return self._range_along(Phi)
        out = np.array([self._range_along(np.ascontiguousarray(p)) for p in Phi])
        return out[:, 0].copy(), out[:, 1].copy()

    def interval_hull(self):
        """Certified per-axis bounds ``(lower, upper)`` of the set."""
        n = self._n
        lower, upper = np.empty(n), np.empty(n)
        e = np.zeros(n)
        for i in range(n):
            e[:] = 0.0
            e[i] = 1.0
            lower[i], upper[i] = self._range_along(e)
        return lower, upper

    def _chebyshev_of(self, A, b, reference, small_lp=True):
        """Largest inscribed ball of ``{A x <= b}``, ties broken towards ``reference`` (L1), as in the polytope.

        Both LPs (stage 1 and the L1 tie-break) in one compiled call by the
        incremental LP's certified bounded simplex
        (:func:`setmembership.lp.centre.tiebroken_centre`, from :attr:`center`,
        the padded interval hull as the box) unless ``small_lp`` is false or it
        has no certificate; then by HiGHS (``chebyshev_lp``, ``tiebreak_lp``).
        """
        from ..lp.highs import chebyshev_lp, tiebreak_lp

        n = self._n
        ref = self.center if reference is None else as_vector(reference, "reference", n)
        nr = row_norms(A)
        An, bn = A / nr[:, None], b / nr
        if small_lp:
            from ..lp import centre as _centre_lp

            lo, hi = self.interval_hull()
            pad = 1e-3 * (hi - lo) + 1e-9 * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
            out = _centre_lp.tiebroken_centre(An, bn, self.center, lo - pad, hi + pad, ref, unique_shortcut=False)
            if out is not None:
                return out
        res = chebyshev_lp(An, bn)
        if res.status != "optimal":
            raise RuntimeError(f"Chebyshev LP failed: {res.message}")
        x1, r1 = res.x.copy(), float(res.value)
        res2 = tiebreak_lp(An, bn, r1, ref)
        x = x1
        if res2.status == 0 and res2.x is not None:
            x2 = res2.x[:n] + 0.0
            if float((bn - An @ x2).min()) >= min(r1, 0.0) - config.LP_FEASIBILITY_TOL * (1 + np.abs(x2).max()):
                x = x2
        return x, max(float((bn - An @ x).min()), 0.0)


class ParallelotopeEstimator(_RecursiveSet):
    r"""Recursive set-membership estimator with an outer-bounding parallelotope.

    The set is kept as the intersection of ``n`` strips
    :math:`l_k \le r_k^\top\theta \le h_k` (see the module notes). Each new
    strip :math:`|y - \varphi^\top\theta| \le \gamma` is compared with the
    certified range :math:`[e^-, e^+]` of :math:`\varphi^\top\theta` over the
    parallelotope:

    * it misses the range: :attr:`Status.INCONSISTENT` (then the policy);
    * it contains the range: :attr:`Status.NO_INFORMATION`;
    * otherwise it is clipped to the range, half-width :math:`\sigma`, and
      replaces the strip :math:`j` of largest :math:`|a_j| w_j`,
      :math:`a = R^{-\top}\varphi`, :math:`w = (h-l)/2`, when that shrinks the
      volume, :math:`\sigma < |a_j| w_j` (:attr:`Status.UPDATED`); else
      :attr:`Status.NO_INFORMATION`.

    O(n^2) per strip in a numba kernel, no LP. The parallelotope always
    contains the exact feasible set (prior box :math:`\cap` all strips): each
    strip is widened by ``inflation * (|y| + gamma)`` and by the rounding
    bound of :math:`\varphi^\top\theta`, and every decision uses the certified
    range. A strip whose cut the float64 state cannot resolve gives
    :attr:`Status.UNRESOLVED` and leaves the set as it was.

    Parameters
    ----------
    prior : Box, or array_like lower bounds
        The prior box (a set with ``lower``/``upper`` or with
        ``interval_hull()``; or the lower bounds, with ``upper``).
    upper : array_like, optional
        Upper bounds, when ``prior`` is the vector of lower bounds.
    on_inconsistent : {"raise", "status", "reset"}
        What to do when a strip misses the set (as :class:`~setmembership.EllipsoidEstimator`).
    inflation : float
        Relative widening of every strip (default ``config.SAFETY_INFLATION``).
    drift : float, array_like (n,), Box or Ellipsoid, optional
        For a time-varying parameter: a bound on its change per sample, a box
        :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]` or an ellipsoid
        :math:`\{d : d^\top W^{-1} d \le 1\}` (see :attr:`drift`). Each sample is
        then preceded by the drift step :meth:`predict`.

    Examples
    --------
    >>> import numpy as np
    >>> from setmembership import ParallelotopeEstimator
    >>> est = ParallelotopeEstimator.from_box([-10, -10], [10, 10])
    >>> est.update(np.array([1.0, 1.0]), 1.0, 0.1)
    <Status.UPDATED: 0>
    >>> bool(est.contains([0.5, 0.5])), bool(est.contains([5.0, 5.0]))
    (True, False)
    """

    def __init__(self, prior, upper=None, *, on_inconsistent=config.DEFAULT_ON_INCONSISTENT,
                 inflation=config.SAFETY_INFLATION, drift=None):
        lower, upper = _prior_box(prior, upper)
        self._n = n = lower.shape[0]
        self._policy = _check_policy(on_inconsistent)
        self._inflation = _check_inflation(inflation)
        self._drift = _drift_option(drift, n)
        self._state = np.zeros(pk.state_size(n))
        R, lo, hi, M, H, aux, counts, work = self._views()
        pk.par_set_box(R, lo, hi, M, H, aux, lower, upper)
        self._n_state = 2 * n * n + 3 * n + 1
        self._prior = self._state[:self._n_state].copy()

    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        """Start from the box ``lower <= theta <= upper``; keyword arguments go to the constructor."""
        return cls(lower, upper, **kwargs)

    def _views(self):
        n = self._n
        nn = n * n
        s = self._state
        R = s[0:nn].reshape(n, n)
        lo = s[nn:nn + n]
        hi = s[nn + n:nn + 2 * n]
        M = s[nn + 2 * n:2 * nn + 2 * n].reshape(n, n)
        H = s[2 * nn + 2 * n:2 * nn + 3 * n]
        aux = s[2 * nn + 3 * n:2 * nn + 3 * n + 1]
        off = 2 * nn + 3 * n + 1
        return R, lo, hi, M, H, aux, s[off:off + pk.N_COUNTS], s[off + pk.N_COUNTS:]

    # settings
    inflation = property(lambda self: self._inflation,
                         lambda self, v: setattr(self, "_inflation", _check_inflation(v)),
                         doc="Relative widening of every strip.")

    # ------------------------------------------------------------ kernel glue
    def _k_one(self, phi, y, bound):
        code = pk.packed_update(self._state, phi, y, bound, self._n, self._inflation)
        if code < 0:
            raise ValueError(f"phi must have length {self._n}, got {phi.shape[0]}")
        return code

    def _k_rows(self, Phi, y, b, statuses, stop):
        return pk.packed_update_rows(self._state, Phi, y, b, statuses, self._n, self._inflation, stop)

    def _k_rows_drift(self, Phi, y, b, statuses, stop, rps, phase):
        kind, delta, W = _drift_arrays(self._drift, self._n)
        return pk.packed_update_rows_drift(self._state, Phi, y, b, statuses, self._n, self._inflation, stop, kind,
                                           delta, W, rps, phase)

    def _k_predict(self, ds):
        kind, delta, W = _drift_arrays(ds, self._n)
        return int(pk.packed_predict(self._state, self._n, kind, delta, W))

    def _counts_array(self):
        return self._views()[6]

    def _snapshot(self):
        return self._state[:self._n_state + pk.N_COUNTS].copy()

    def _restore(self, snap):
        self._state[:self._n_state + pk.N_COUNTS] = snap

    def _range_along(self, phi):
        lo, hi = pk.packed_extent(self._state, np.ascontiguousarray(phi, dtype=float), self._n)
        return float(lo), float(hi)

    # ------------------------------------------------------------------ state
    def reset(self):
        """Go back to the prior box (all data discarded; the counts are kept)."""
        self._state[:self._n_state] = self._prior

    def copy(self):
        """An independent copy (settings, prior, state and counts)."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new._state = self._state.copy()
        new._prior = self._prior.copy()
        return new

    def __getstate__(self):
        return {"n": self._n, "policy": self._policy, "inflation": self._inflation,
                "state": self._state[:self._n_state + pk.N_COUNTS].copy(), "prior": self._prior.copy(),
                "drift": self.drift}

    def __setstate__(self, d):
        self._n = d["n"]
        self._policy = _check_policy(d["policy"])
        self._inflation = _check_inflation(d["inflation"])
        self._drift = _drift_option(d.get("drift"), self._n)
        self._state = np.zeros(pk.state_size(self._n))
        self._n_state = 2 * self._n * self._n + 3 * self._n + 1
        self._state[:self._n_state + pk.N_COUNTS] = d["state"]
        self._prior = np.asarray(d["prior"], dtype=float).copy()

    @property
    def rows(self):
        """The strips' normals ``R`` (n, n), one per row (a copy)."""
        return self._views()[0].copy()

    @property
    def bounds(self):
        """``(l, h)``: the strips' bounds, ``l <= R theta <= h`` (copies)."""
        v = self._views()
        return v[1].copy(), v[2].copy()

    @property
    def center(self):
        r"""The parallelotope's centre :math:`R^{-1}(l+h)/2` (a new array).

        Solved by the compiled kernel the closed loop of
        :func:`setmembership.simulate.simulate` uses (the same bits either way).
        """
        out = np.empty(self._n)
        if pk.packed_center(self._state, self._n, out):
            return out
        R, lo, hi = self._views()[:3]
        return np.linalg.solve(R, 0.5 * lo + 0.5 * hi)

    def kernel_counts(self):
        """The live status counters (a view; a compiled loop that calls the kernels adds its statuses)."""
        return self._counts_array()

    def loop_state(self):
        """What a compiled loop needs to run this estimator's kernels in place.

        Returns
        -------
        state : ndarray
            The live packed state ``[R | l | h | M | H | aux | counts | work]``
            (:mod:`setmembership.kernels.parallelotope`).
        prior : ndarray
            The packed prior (a copy of the first ``2 n^2 + 3 n + 1`` entries after :meth:`reset`).
        inflation : float
        drift : tuple or None
            ``(kind, delta, W)`` of the drift option for ``par_predict``, or None.
        """
        drift = None if self._drift is None else _drift_arrays(self._drift, self._n)
        return self._state, self._prior.copy(), float(self._inflation), drift

    @property
    def generators(self):
        r"""``T = R^{-1} diag(w)``: the set is :math:`\{\text{center} + T\xi : \|\xi\|_\infty \le 1\}` (a new array)."""
        R, lo, hi = self._views()[:3]
        return np.linalg.solve(R, np.diag(0.5 * hi - 0.5 * lo))

    def contains(self, theta, tol=config.CONTAINS_TOL):
        r"""Whether :math:`l_k - \text{tol}\,s_k \le r_k^\top\theta \le h_k + \text{tol}\,s_k` for every strip.

        ``s_k = max(|r_k|_2, |l_k|, |h_k|, sum_j |r_kj theta_j|)`` (a relative tolerance).
        """
        x = as_vector(theta, "theta", self._n)
        tol = as_nonnegative_scalar(tol, "tol")
        R, lo, hi = self._views()[:3]
        v = R @ x
        scale = np.maximum.reduce([row_norms(R), np.abs(lo), np.abs(hi), np.abs(R) @ np.abs(x)])
        return bool(((v >= lo - tol * scale) & (v <= hi + tol * scale)).all())

    def halfspaces(self):
        """``(A, b)`` with the set ``{A theta <= b}`` (``2n`` rows: ``R`` then ``-R``)."""
        R, lo, hi = self._views()[:3]
        return np.vstack([R, -R]), np.concatenate([hi, -lo])

    def polytope(self):
        """The set as a :class:`~setmembership.sets.Polytope`."""
        from ..sets import Polytope

        return Polytope(*self.halfspaces())

    def vertices(self):
        """The ``2^n`` vertices, shape ``(2^n, n)`` (for small ``n``)."""
        if self._n > 16:
            raise ValueError("vertices() is for n <= 16 (2^n vertices)")
        c, T = self.center, self.generators
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * self._n, indexing="ij")).reshape(self._n, -1).T
        return c + signs @ T.T

    def shadow(self, dims):
        """The projection onto two coordinates: its vertices, counter-clockwise (a zonogon, at most ``2n``).

        Parameters
        ----------
        dims : sequence of two int
            The coordinates (e.g. ``(0, 1)``).

        Returns
        -------
        ndarray (m, 2)
        """
        from scipy.spatial import ConvexHull

        d = [int(i) for i in dims]
        if len(d) != 2 or len(set(d)) != 2 or not all(0 <= i < self._n for i in d):
            raise ValueError(f"dims must be two different coordinates in [0, {self._n}), got {dims!r}")
        pts = self.vertices()[:, d]
        return pts[ConvexHull(pts).vertices]  # 2-D: counter-clockwise

    def log_volume(self):
        r"""Natural logarithm of the volume, :math:`\sum_k \log(h_k - l_k) - \log|\det R|`."""
        R, lo, hi = self._views()[:3]
        sign, logdet = np.linalg.slogdet(R)
        return float(np.log(hi - lo).sum() - logdet)

    def volume(self):
        """Volume of the parallelotope."""
        return float(math.exp(self.log_volume()))

    def chebyshev_center(self, reference=None):
        """Centre and radius of the largest inscribed ball (an LP over the ``2n`` faces).

        Ties (a flat parallelotope has many centres) go to the point closest
        to ``reference`` in the L1 norm (default: the parallelotope's centre).

        Returns
        -------
        center : ndarray (n,)
        radius : float
        """
        return self._chebyshev_of(*self.halfspaces(), reference)

    def __repr__(self):
        return f"ParallelotopeEstimator(n_params={self._n}, center={np.array2string(self.center, precision=4)})"
