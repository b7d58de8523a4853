"""The ellipsoid estimator with centres validated against the stored strips."""

import time
import warnings

import numba
import numpy as np

from .. import config
from .._validation import as_real_scalar, one_bound
from ..sets.drift import as_drift_set
from ..sets import Box, Ellipsoid, Polytope
from ..status import INCONSISTENCY_POLICIES, InconsistentDataError, Status
from .base import DriftOption, prior_ball, prior_from_pair
from .ellipsoid import EllipsoidEstimator
from .polytope import PolytopeEstimator

__all__ = ["ValidatedEstimator", "first_violated_strip"]

_COUNTED = tuple(Status)
_ELLIPSOIDAL_DRIFT = []  # whether EllipsoidEstimator.predict takes an ellipsoidal drift set (probed once)


def _ellipsoid_part_drift(ds):
    r"""The drift argument for the ellipsoid part: the set itself, or the box around an ellipsoidal one.

    An ellipsoidal drift set goes to :meth:`EllipsoidEstimator.predict` as an
    :class:`~setmembership.sets.Ellipsoid` when that method takes one; otherwise
    its bounding box, :math:`\bar\delta_i = \sqrt{W_{ii}}`, which contains it
    (a sound, looser step).
    """
    if ds.kind == "box":
        return ds.delta
    if not _ELLIPSOIDAL_DRIFT:
        try:
            EllipsoidEstimator.from_box([-1.0], [1.0]).predict(Ellipsoid(np.zeros(1), np.full((1, 1), 1e-2)))
            _ELLIPSOIDAL_DRIFT.append(True)
        except (TypeError, ValueError):
            _ELLIPSOIDAL_DRIFT.append(False)
    if _ELLIPSOIDAL_DRIFT[0]:
        return Ellipsoid(np.zeros(ds.W.shape[0]), ds.W)
    return ds.box()


class _Part:
    """One part of a ValidatedEstimator under its old attribute name.

    Called, it gives the part's set; attribute access reaches the part itself,
    with a DeprecationWarning that names the new attribute.
    """

    def __init__(self, part, make_set, new_name):
        object.__setattr__(self, "_part", part)
        object.__setattr__(self, "_make_set", make_set)
        object.__setattr__(self, "_new_name", new_name)

    def __call__(self):
        return self._make_set()

    def __getattr__(self, name):
        warnings.warn(f"ValidatedEstimator.{self._new_name.split('_')[0]}.{name}: the part is now "
                      f"ValidatedEstimator.{self._new_name} (calling ValidatedEstimator."
                      f"{self._new_name.split('_')[0]}() gives its set)", DeprecationWarning, stacklevel=2)
        return getattr(self._part, name)


@numba.njit(cache=True)
def first_violated_strip(Phi, lo, hi, theta, rtol):
    """Index of the first strip ``lo_i <= Phi_i theta <= hi_i`` (rows of ``Phi``) that ``theta`` violates, or -1.

    A strip passes with a slack of ``rtol * (|lo_i| + |hi_i| + sum_j |Phi_ij theta_j|)``
    (infinite ``lo``/``hi``, left by pruning, always pass).
    """
    m, n = Phi.shape
    for i in range(m):
        v = 0.0
        mag = 0.0
        for j in range(n):
            t = Phi[i, j] * theta[j]
            v += t
            mag += abs(t)
        slack = rtol * mag
        if lo[i] > -np.inf:
            slack += rtol * abs(lo[i])
            if v < lo[i] - slack:
                return i
        if hi[i] < np.inf:
            if v > hi[i] + slack + rtol * abs(hi[i]):
                return i
    return -1


class ValidatedEstimator(DriftOption):
    r"""Ellipsoid every sample, its centre validated by the stored data, the LP as fallback.

    This is the design's point: the recursive ellipsoid (O(n^2) per strip)
    runs on every sample; the strips are also stored (an exact
    :class:`PolytopeEstimator` on the same data). When a centre is needed
    (:attr:`center`), the ellipsoid centre :math:`c` is checked against every
    stored strip,

    .. math:: |y_i - \varphi_i^T c| \le \gamma_i \quad \text{for all stored } i,

    and against the prior. If it passes, :math:`c` is unfalsified by all the
    data and is returned (cost O(N n), no LP). If it fails, the ellipsoid
    centre is itself falsified, and the polytope's Chebyshev centre (largest
    inscribed ball, tie-broken towards :math:`c`) is returned instead: the
    *fallback*. The counters :attr:`n_validations` and :attr:`n_fallbacks`
    say how often each happened.

    Parameters
    ----------
    prior : Box or Polytope
        The prior set :math:`\Theta_0`. The ellipsoid starts as the smallest
        ball around the prior's interval hull.
    method : {"min-volume", "min-trace", "dasgupta-huang"}
        Ellipsoid update (see :class:`EllipsoidEstimator`).
    on_inconsistent : {"raise", "status", "reset"}
        Policy for data that falsify every parameter (both parts apply it).
    tighten : bool
        Strip tightening in the ellipsoid update.
    prune_every : int or None
        Every this many stored strips, drop those made redundant by the
        ellipsoid (the O(n^2) pre-filter of :meth:`PolytopeEstimator.prune`),
        which bounds the memory and the cost of validation. ``None``: never.
    drift : float, array_like (n,), Box or Ellipsoid, optional
        For a time-varying parameter: a bound on its change per sample, a box
        :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]` or an ellipsoid
        :math:`\{d : d^\top W^{-1} d \le 1\}` (see :attr:`drift`). Each sample is
        then preceded by the drift step :meth:`predict` of both parts.

    Attributes
    ----------
    ellipsoid_estimator : EllipsoidEstimator
        The recursive part.
    polytope_estimator : PolytopeEstimator
        The exact part (the stored strips).
    counts : dict
        Number of strips that ended with each :class:`Status` (as returned).
    n_validations : int
        Centres requested.
    n_fallbacks : int
        Centres for which the ellipsoid centre was falsified and the LP centre
        was used.
    n_prunes_deferred : int
        Prunes put off because no point of the stored set inside the ellipsoid
        was at hand (this happens once the set has collapsed to rounding level).
    last_solve : dict
        ``{"wall_s", "iterations", "fallback", "violated_row"}`` of the last
        centre computation (``iterations`` 0 when no LP was solved).

    Notes
    -----
    Costs: :meth:`update` is the ellipsoid's O(n^2) per strip plus storing the
    strip; :attr:`center` is O(N n) for N stored strips, plus one LP when the
    ellipsoid centre is falsified; :meth:`interval_hull` and
    :meth:`predict_interval` solve 2n (2 per row) LPs unless ``exact=False``,
    which gives the ellipsoid's bounds for free (wider, still sound).

    **Drift.** :meth:`predict` takes the drift step in both parts: the
    ellipsoid grows to an outer bound of its sum with the drift set, the
    stored half-spaces move out by the drift set's support
    (:meth:`PolytopeEstimator.predict`). Each part is then a sound outer bound
    of the exact set of the drifting parameter, so the design's logic holds:
    a strip that misses the ellipsoid is inconsistent with the data *and* the
    drift bound; a centre that satisfies every (moved) stored half-space is a
    point of the polytope part. The ellipsoid need not contain the polytope
    part any more (the moved half-spaces are looser than the exact sum), so a
    prune may drop half-spaces that the moved polytope still needed: the
    polytope part then grows, still a sound bound, and its intersection with
    the ellipsoid is unchanged.
    """

    def __init__(self, prior, *, method=config.DEFAULT_METHOD, on_inconsistent=config.DEFAULT_ON_INCONSISTENT,
                 tighten=True, prune_every=None, drift=None):
        prior = prior_from_pair(prior)
        if not isinstance(prior, (Box, Polytope)):
            raise ValueError(f"prior must be a Box, a (lower, upper) pair of vectors or a Polytope, "
                             f"got {type(prior).__name__}")
        if prune_every is not None and (int(prune_every) != prune_every or prune_every < 1):
            raise ValueError(f"prune_every must be a positive integer or None, got {prune_every!r}")
        self.prior = prior
        if on_inconsistent not in INCONSISTENCY_POLICIES:
            raise ValueError(f"on_inconsistent must be one of {INCONSISTENCY_POLICIES}, got {on_inconsistent!r}")
        self._policy = on_inconsistent
        # the parts report; this class applies the policy to both at once
        self.polytope_estimator = PolytopeEstimator(prior, on_inconsistent="raise")
        lower, upper = prior.interval_hull()
        self._prior_lower = np.asarray(lower, dtype=float).copy()
        self._prior_upper = np.asarray(upper, dtype=float).copy()
        self.ellipsoid_estimator = EllipsoidEstimator.from_box(lower, upper, method=method, tighten=tighten,
                                                     on_inconsistent="status")
        n = self.ellipsoid_estimator.n_params
        self._backup = np.empty(n + n * n + 1)  # the ellipsoid's state, saved before each update
        self._backup_counts = None
        self.prune_every = None if prune_every is None else int(prune_every)
        self.n_validations = 0
        self.n_fallbacks = 0
        self.n_prunes_deferred = 0
        self._counts = [0] * len(_COUNTED)
        self.last_solve = {"wall_s": 0.0, "iterations": 0, "fallback": False, "violated_row": -1}
        self._center = None
        self._since_prune = 0
        self._drifted = False  # a drift step since the last reset: the prior rows have moved
        self.drift = drift

    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        """Start from the prior box ``lower <= theta <= upper``; keyword arguments go to the constructor.

        Parameters
        ----------
        lower, upper : array_like (n,)
            The prior box (``lower < upper`` in every entry).
        **kwargs
            Keyword arguments of the constructor (``method``, ``on_inconsistent``, ...).
        """
        return cls(Box(lower, upper), **kwargs)

    # ------------------------------------------------------------------ state
    @property
    def n_params(self):
        """Number of parameters."""
        return self.ellipsoid_estimator.n_params

    @property
    def on_inconsistent(self):
        """The inconsistency policy (applied to both parts at once)."""
        return self._policy

    @property
    def method(self):
        """The ellipsoid update method."""
        return self.ellipsoid_estimator.method

    @property
    def center(self):
        """The validated centre (computed on first access after new data; see class docs)."""
        if self._center is None:
            self._center = self._validated_center()
        return self._center.copy()

    @property
    def n_strips(self):
        """Strips stored by the exact part."""
        return self.polytope_estimator.n_strips

    def reset(self, center=None):
        """Discard the data.

        Parameters
        ----------
        center : array_like of shape (n,), optional
            Without it the ellipsoid goes back to the ball around the prior.
            With it the ellipsoid restarts as the smallest ball centred at
            ``center`` that contains the prior's interval hull (so that the
            first centres after a reset stay near ``center``, e.g. the
            parameter currently in a control loop).
        """
        if center is not None:
            c, shape = prior_ball(self._prior_lower, self._prior_upper, center)
        self.ellipsoid_estimator.reset()
        self.polytope_estimator.reset()
        if center is not None:
            self.ellipsoid_estimator.center = c
            self.ellipsoid_estimator.shape = shape
        self._center = None
        self._since_prune = 0
        self._drifted = False

    def copy(self):
        """An independent copy."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.ellipsoid_estimator = self.ellipsoid_estimator.copy()
        new._backup = self._backup.copy()
        new.polytope_estimator = self.polytope_estimator.copy()
        new._counts = list(self._counts)
        new.last_solve = dict(self.last_solve)
        new._center = None if self._center is None else self._center.copy()
        return new

    def contains(self, theta, tol=config.CONTAINS_TOL):
        """Whether ``theta`` is in the exact unfalsified set (the stored strips and the prior).

        Parameters
        ----------
        theta : array_like (n,)
        tol : float
            Relative tolerance, as in :meth:`PolytopeEstimator.contains`.
        """
        return self.polytope_estimator.contains(theta, tol)

    def interval_hull(self, exact=True):
        """Interval hull of the unfalsified set, as ``(lower, upper)``.

        Parameters
        ----------
        exact : bool
            True (default): the exact hull of the stored strips and the prior
            (2n LPs, milliseconds). False: the ellipsoid's per-axis bounds
            (O(n^2), no LP; wider, still sound).
        """
        if not exact:
            return self.ellipsoid_estimator.interval_hull()
        return self.polytope_estimator.interval_hull()

    def predict_interval(self, phi, exact=True):
        r"""Range of :math:`\varphi^T\theta` over the unfalsified set.

        Parameters
        ----------
        phi : array_like, shape (n,) or (m, n)
            Regressor(s) of the outputs to predict.
        exact : bool
            True (default): over the exact set (2 LPs per row). False: over the
            ellipsoid (no LP; wider, still sound).

        Returns
        -------
        lower, upper : float or ndarray (m,)
        """
        if not exact:
            return self.ellipsoid_estimator.predict_interval(phi)
        return self.polytope_estimator.predict_interval(phi)

    @property
    def counts(self):
        """Strips processed, by the outcome returned: ``{Status.UPDATED: k, ...}``."""
        return {s: self._counts[i] for i, s in enumerate(_COUNTED)}

    # the two parts under their old names: called, each gives its set (as
    # EllipsoidEstimator.ellipsoid() does); their attributes still reach the part
    @property
    def ellipsoid(self):
        """The current ellipsoid: ``ellipsoid()`` gives the :class:`~setmembership.sets.Ellipsoid`.

        (Attribute access, ``ellipsoid.center``, still reaches the recursive part,
        now :attr:`ellipsoid_estimator`, with a ``DeprecationWarning``.)
        """
        return _Part(self.ellipsoid_estimator, self.ellipsoid_estimator.ellipsoid, "ellipsoid_estimator")

    @property
    def polytope(self):
        """The exact set: ``polytope()`` gives the :class:`~setmembership.sets.Polytope` of the stored strips and the prior.

        (Attribute access, ``polytope.n_strips``, still reaches the exact part, now
        :attr:`polytope_estimator`, with a ``DeprecationWarning``.)
        """
        return _Part(self.polytope_estimator, self._polytope_set, "polytope_estimator")

    def _polytope_set(self):
        return Polytope(self.polytope_estimator.A, self.polytope_estimator.b)

    def chebyshev_center(self, reference=None):
        """The exact part's Chebyshev centre (largest inscribed ball), as ``(center, radius)``.

        Parameters
        ----------
        reference : array_like (n,), optional
            Tie-break target (default: the ellipsoid centre).
        """
        if reference is None:
            reference = self.ellipsoid_estimator.center
        return self.polytope_estimator.chebyshev_center(reference=reference)

    def __repr__(self):
        return (f"ValidatedEstimator(n_params={self.n_params}, method={self.method!r}, "
                f"n_strips={self.n_strips}, n_fallbacks={self.n_fallbacks}/{self.n_validations})")

    # ------------------------------------------------------------- drift step

    def predict(self, drift=None):
        r"""Drift step in both parts: each becomes a sound outer bound of its sum with the drift set.

        The ellipsoid part: :meth:`EllipsoidEstimator.predict` (an ellipsoidal
        drift set is passed on as such when that method takes one, else as its
        bounding box). The polytope part: :meth:`PolytopeEstimator.predict`
        (every stored half-space moves out by the drift set's support along its
        normal). The validated centre is computed again when asked for.

        Parameters
        ----------
        drift : float, array_like (n,), Box or Ellipsoid, optional
            The drift set (see :attr:`drift`). Default: the :attr:`drift` option.

        Returns
        -------
        Status
            ``UPDATED``, or ``NO_INFORMATION`` for a zero drift.

        Raises
        ------
        ValueError
            A bad drift bound, none given and none set, or a grown set beyond
            ``config.DRIFT_MAX_BOUND`` in magnitude (or, for the ellipsoid part, the
            float64 range); both parts are then unchanged.
        """
        if drift is None:
            if self._drift is None:
                raise ValueError("drift must be given (the estimator has no drift option set)")
            ds = self._drift
        else:
            ds = as_drift_set(drift, self.n_params, "drift")
        return self._predict(ds)

    def _predict(self, ds):
        if ds.is_zero():
            return Status.NO_INFORMATION
        self._save_ellipsoid()
        self.ellipsoid_estimator.predict(_ellipsoid_part_drift(ds))  # ValueError: unchanged
        try:
            self.polytope_estimator.predict(ds)
        except BaseException:
            self._restore_ellipsoid()
            raise
        self._drifted = True
        self._center = None
        return Status.UPDATED

    def _update_drifting(self, phi, y, bound, batch, rps=None):
        """Both parts, sample by sample (``rps`` rows each; default: the call is one sample), the drift step first.

        The call is atomic: on an error both parts are as before it.
        """
        P, Y, G, scalar = self.polytope_estimator._validate_rows(phi, y, bound, batch)  # ValueError: unchanged
        m = Y.shape[0]
        rps = max(1, m) if rps is None else rps
        out = np.empty(m, dtype=np.int8)
        if m == 0:
            return out
        saved = self.copy()
        try:
            for i in range(0, m, rps):
                j = min(m, i + rps)
                self._predict(self._drift)
                try:
                    out[i:j] = self._update(P[i:j], Y[i:j], G[i:j], batch=True)
                except InconsistentDataError as err:
                    row = err.row + i
                    msg, prefix = str(err), f"row {err.row}:"
                    if msg.startswith(prefix):
                        msg = f"row {row}:" + msg[len(prefix):]
                    raise InconsistentDataError(msg, row=row, residual=err.residual, bound=err.bound) from None
        except BaseException:
            self.__dict__.update(saved.__dict__)
            raise
        return out

    # ---------------------------------------------------------------- updates
    def update(self, phi, y, bound):
        """Process one measurement in both parts (same signature as :meth:`EllipsoidEstimator.update`).

        The ellipsoid runs first. The ellipsoid is an outer bound of the exact
        set, so a strip that misses it also empties the exact set; the exact
        part additionally finds emptiness the ellipsoid cannot see. Either way
        the policy applies to both parts, which stay consistent: with
        ``"raise"`` both are rolled back to before the call; with ``"status"``
        the offending strip is skipped by both; with ``"reset"`` both restart
        from the prior at the offending strip.

        Parameters
        ----------
        phi : array_like, shape (n,) or (m, n)
            Regressor row(s).
        y : float or array_like, shape (m,)
            Measured output(s).
        bound : float or array_like, shape (m,)
            Noise bound(s) :math:`\\gamma > 0`.

        Returns
        -------
        Status or ndarray of int8
        """
        if self._drift is not None:  # the call is one sample
            st = self._update_drifting(phi, y, bound, False)
        else:
            st = self._update(phi, y, bound, batch=False)
        self._count(st)
        single = np.ndim(phi) == 1  # valid after _update accepted phi
        return Status(int(st[0])) if single else st

    def update_batch(self, Phi, y, bound=None, *, bounds=None, rows_per_sample=1):
        """Process a whole record in both parts (see :meth:`EllipsoidEstimator.update_batch`).

        Parameters
        ----------
        Phi : array_like, shape (N, n)
        y : array_like, shape (N,)
        bound : float or array_like, shape (N,)
        bounds : float or array_like, shape (N,), optional
            The earlier name of ``bound``, still accepted.
        rows_per_sample : int
            With a :attr:`drift` option: rows per sample (the drift step of both
            parts comes before each sample's first row). Default 1.

        Returns
        -------
        ndarray of int8, shape (N,)
        """
        if self._drift is not None:
            rps = as_real_scalar(rows_per_sample, "rows_per_sample")
            if not (rps >= 1 and rps == int(rps)):
                raise ValueError(f"rows_per_sample must be a positive integer, got {rows_per_sample!r}")
            st = self._update_drifting(Phi, y, one_bound(bound, bounds), True, int(rps))
            self._count(st)
            return st
        st = self._update(Phi, y, one_bound(bound, bounds), batch=True)
        self._count(st)
        return st

    def _count(self, statuses):
        for code in np.asarray(statuses).tolist():
            self._counts[_COUNTED.index(code)] += 1

    # ---------------------------------------------------------------- private
    def _update(self, phi, y, bound, batch):
        self._save_ellipsoid()
        if batch:
            st_e = self.ellipsoid_estimator.update_batch(phi, y, bound)  # validates; ValueError leaves it unchanged
        else:
            st_e = np.atleast_1d(np.asarray(self.ellipsoid_estimator.update(phi, y, bound), dtype=np.int8))
        self._center = None
        if not (st_e == Status.INCONSISTENT).any():
            try:
                st_p = (self.polytope_estimator.update_batch(phi, y, bound) if batch
                        else np.atleast_1d(np.asarray(self.polytope_estimator.update(phi, y, bound), dtype=np.int8)))
            except InconsistentDataError:  # the exact part rolled itself back
                self._restore_ellipsoid()
                if self._policy == "raise":
                    raise
                return self._slow_path(phi, y, bound)
            except Exception:
                self._restore_ellipsoid()
                raise
            # a strip the ellipsoid part cannot resolve (UNRESOLVED) is still decided by the exact part,
            # which keeps every strip: nothing is lost, so the combined status is UPDATED or NO_INFORMATION
            st = np.where((st_e == Status.UPDATED) | (st_p == Status.UPDATED), Status.UPDATED,
                          Status.NO_INFORMATION).astype(np.int8)
            self._after_update(st)
            return st
        self._restore_ellipsoid()
        if self._policy == "raise":
            row = int(np.flatnonzero(st_e == Status.INCONSISTENT)[0])
            Phi, Y, B = self._rows(phi, y, bound)
            self.ellipsoid_estimator._raise_inconsistent(Phi[row], Y[row], B[row], row)
        return self._slow_path(phi, y, bound)

    def _save_ellipsoid(self):
        """Back up the ellipsoid's state into preallocated arrays (no allocation per sample)."""
        self._backup_counts = self.ellipsoid_estimator._snapshot_into(self._backup)

    def _restore_ellipsoid(self):
        self.ellipsoid_estimator._restore_from(self._backup, self._backup_counts)

    def _rows(self, phi, y, bound):
        Phi = np.ascontiguousarray(np.atleast_2d(np.asarray(phi, dtype=float)))
        Y = np.ascontiguousarray(np.atleast_1d(np.asarray(y, dtype=float)))
        B = np.ascontiguousarray(np.broadcast_to(np.asarray(bound, dtype=float), Y.shape))
        return Phi, Y, B

    def _slow_path(self, phi, y, bound):
        """Row by row, for calls in which some strip empties the set ("status" and "reset")."""
        Phi, Y, B = self._rows(phi, y, bound)
        out = np.empty(Y.shape[0], dtype=np.int8)
        for i in range(Y.shape[0]):
            code = self._one_row(Phi[i], Y[i], B[i])
            if code == Status.INCONSISTENT and self._policy == "reset":
                self.ellipsoid_estimator.reset()
                self.polytope_estimator.reset()
                code = self._one_row(Phi[i], Y[i], B[i])
                code = Status.RESET if code != Status.INCONSISTENT else Status.INCONSISTENT
            out[i] = code
        self._after_update(out)
        return out

    def _one_row(self, phi, y, b):
        """Both parts on one strip; on inconsistency neither part changes."""
        self._save_ellipsoid()
        st_e = self.ellipsoid_estimator.update(phi, y, b)
        if st_e == Status.INCONSISTENT:
            return Status.INCONSISTENT
        try:
            st_p = self.polytope_estimator.update(phi, y, b)
        except InconsistentDataError:
            self._restore_ellipsoid()
            return Status.INCONSISTENT
        return Status.UPDATED if Status.UPDATED in (st_e, st_p) else Status.NO_INFORMATION

    def _after_update(self, st):
        if self.prune_every is None:
            return
        self._since_prune += int(np.size(st))
        if self._since_prune >= self.prune_every:
            self._since_prune = 0
            e = self.ellipsoid_estimator
            # The ellipsoid contains the exact set; the stored strips are widened by the
            # polytope's inflation, so once the set has collapsed (noise at the bound) a
            # witness of the stored set can lie just outside the ellipsoid and the prune's
            # sanity check would refuse it. The ellipsoid centre, when it satisfies every
            # stored strip, is a witness inside the ellipsoid; otherwise this prune waits.
            w = self.polytope_estimator.witness
            if w is not None and not e.contains(w, tol=1e-6) and not self.polytope_estimator.offer_witness(e.center):
                self.n_prunes_deferred += 1
                return
            self.polytope_estimator.prune(ellipsoid=e.ellipsoid())

    def _validated_center(self):
        t0 = time.perf_counter()
        self.n_validations += 1
        c = self.ellipsoid_estimator.center.copy()
        Phi, lo, hi = self.polytope_estimator.strips
        row = first_violated_strip(Phi, lo, hi, c, config.VALIDATION_TOL)
        if self._drifted:  # the prior's rows have moved with the drift: check the moved ones
            A0, b0 = self.polytope_estimator._A0, self.polytope_estimator._b0
            in_prior = first_violated_strip(A0, np.full(b0.shape[0], -np.inf), b0, c, config.VALIDATION_TOL) < 0
        else:
            in_prior = self.prior.contains(c)
        if row < 0 and in_prior:
            self.last_solve = {"wall_s": time.perf_counter() - t0, "iterations": 0, "fallback": False,
                               "violated_row": -1}
            self.polytope_estimator.offer_witness(c)
            return c
        self.n_fallbacks += 1
        centre, _ = self.polytope_estimator.chebyshev_center(reference=c)
        lp = self.polytope_estimator.last_solve
        self.last_solve = {"wall_s": time.perf_counter() - t0, "iterations": int(lp.get("iterations", 0)),
                           "fallback": True, "violated_row": int(row)}
        return np.asarray(centre, dtype=float).copy()
