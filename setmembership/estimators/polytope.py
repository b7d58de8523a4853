r"""The exact unfalsified set: a prior polytope intersected with every data strip.

For the model :math:`y_k = \varphi_k^\top \theta + v_k`, :math:`|v_k| \le \gamma_k`, each
sample defines the strip

.. math::

    S_k = \{\theta : y_k - \gamma_k \le \varphi_k^\top \theta \le y_k + \gamma_k\},

and the set of parameters not falsified by the data is the convex polytope
:math:`\Theta_k = \Theta_0 \cap S_1 \cap \dots \cap S_k`. :class:`PolytopeEstimator` keeps
it exactly (every inequality, in preallocated arrays that grow by doubling) and answers
questions about it with linear programs solved by HiGHS through
:func:`scipy.optimize.linprog`.

Two different points are both called "Chebyshev centre" in the literature:

* :meth:`PolytopeEstimator.chebyshev_center` -- the centre of the largest *inscribed*
  Euclidean ball (a linear program; Tsao and Safonov's choice);
* :meth:`PolytopeEstimator.minimax_center` -- the estimation-theoretic Chebyshev centre,
  the centre of the smallest *enclosing* ball, i.e. the worst-case optimal estimate. In
  the infinity norm it is the midpoint of the interval hull (tight per-axis bounds).
"""

import time

import numpy as np

from .. import config
from ..lp.halfspaces import HalfspaceLP
from ..lp.highs import LPResult, chebyshev_lp, row_normalise, row_norms, support_lp, support_or_relax, tiebreak_lp
from .._validation import (as_float_array, as_matrix, as_nonnegative_scalar, as_real_scalar,
                           as_regressors, as_vector, first_bad_row, one_bound)
from ..sets.drift import as_drift_set
from ..status import INCONSISTENCY_POLICIES, InconsistentDataError, Status
from .base import DriftOption, prior_from_pair

__all__ = ["PolytopeEstimator"]

_INITIAL_CAPACITY = 64
_EPS = np.finfo(float).eps
_U = 2.0 ** -53


def _support_up(ds, A):
    """Upper bound of the drift set's support along each row of ``A``, rounding included."""
    m, n = A.shape
    guard = config.ROUNDING_GUARD * (n + 2) * _U
    if m == 0:
        return np.zeros(0)
    if ds.kind == "box":
        return (np.abs(A) @ ds.delta) * (1.0 + guard)
    q = np.einsum("ij,jk,ik->i", A, ds.W, A)
    qa = np.einsum("ij,jk,ik->i", np.abs(A), np.abs(ds.W), np.abs(A))
    return np.sqrt(np.maximum(q + guard * qa, 0.0)) * (1.0 + guard)


def _box_max_up(A, L, U):
    """Upper bound of ``max a' x`` over the box ``[L, U]`` for each row ``a`` of ``A``, rounding included."""
    n = A.shape[1]
    t = np.maximum(A * L, A * U).sum(axis=1)
    return t + config.ROUNDING_GUARD * (n + 2) * _U * (np.abs(A) @ np.maximum(np.abs(L), np.abs(U)))


def _direction_chain(rows, block=256):
    """An order of ``rows`` in which each row's direction is the closest (largest cosine) to the last one's.

    Greedy, from the first row, within blocks of ``block`` rows (O(block^2 n) per block).
    Zero rows keep their place in the chain's search (cosine 0).
    """
    k = rows.shape[0]
    if k <= 2:
        return np.arange(k)
    nrm = np.linalg.norm(rows, axis=1)
    U = rows / np.where(nrm > 0, nrm, 1.0)[:, None]
    order = []
    for b0 in range(0, k, block):
        left = list(range(b0, min(k, b0 + block)))
        cur = left.pop(0) if not order else left.pop(int(np.argmax(U[left] @ U[order[-1]])))
        order.append(cur)
        while left:
            cur = left.pop(int(np.argmax(U[left] @ U[cur])))
            order.append(cur)
    return np.array(order, dtype=np.int64)


def _prior_description(prior):
    """``(A, b, box_lower, box_upper)`` of a prior set; the box is ``None`` for a polytope."""
    if hasattr(prior, "lower") and hasattr(prior, "upper"):
        lower = as_vector(prior.lower, "prior.lower")
        upper = as_vector(prior.upper, "prior.upper", lower.shape[0])
        if lower.shape[0] == 0:
            raise ValueError("prior must have at least one dimension")
        if not (lower <= upper).all():
            raise ValueError("prior.lower must not exceed prior.upper")
        n = lower.shape[0]
        A = np.vstack([np.eye(n), -np.eye(n)])
        b = np.concatenate([upper, -lower])
        return A, b, lower.copy(), upper.copy()
    if hasattr(prior, "as_polytope"):
        prior = prior.as_polytope()
    if hasattr(prior, "A") and hasattr(prior, "b"):
        A = as_matrix(prior.A, "prior.A")
        if A.shape[1] == 0 or A.shape[0] == 0:
            raise ValueError(f"prior.A must have at least one row and one column, got shape {A.shape}")
        b = as_vector(prior.b, "prior.b", A.shape[0])
        if not (np.abs(A).sum(axis=1) > 0).all():
            raise ValueError("prior.A must not have a zero row")
        return A.copy(), b.copy(), None, None
    raise ValueError(f"prior must be a Box, a (lower, upper) pair of vectors or a Polytope, "
                     f"got {type(prior).__name__}")


def _record(kind, t0, results, n_constraints, status):
    results = [r for item in results for r in (item.results if hasattr(item, "results") else [item])]
    return {
        "kind": kind,
        "wall_s": time.perf_counter() - t0,
        "iterations": int(sum(int(getattr(r, "nit", 0) or 0) for r in results)),
        "n_lps": len(results),
        "n_constraints": int(n_constraints),
        "status": status,
    }


class PolytopeEstimator(DriftOption):
    r"""Exact set-membership estimator: prior :math:`\cap` all strips, with LP centres.

    Parameters
    ----------
    prior : Box or Polytope
        The prior set :math:`\Theta_0`. Anything with ``lower``/``upper`` is treated as a
        box (closed-form extents); anything with ``as_polytope()`` or ``A``/``b`` as the
        polytope :math:`\{\theta : A\theta \le b\}`. It must be bounded and non-empty.
    on_inconsistent : {"raise", "status", "reset"}
        What to do with a strip that misses the current set (see :meth:`update`).
    exact_status : bool
        Decide ``Status.NO_INFORMATION`` exactly with two LPs per strip (the extent of
        the set along ``phi``) instead of the cheap closed-form test only.
    inflation : float
        Floating-point safety margin: each strip is stored as
        :math:`|y - \varphi^\top\theta| \le \gamma + \text{inflation}\,(|y| + \gamma)`.
        Data generated with noise exactly at :math:`\pm\gamma` put the truth on the
        boundary, where rounding in ``y`` alone can put it an ulp outside; the margin
        (default ``config.SAFETY_INFLATION``, far below any practical effect) keeps
        "truth inside" true in floating point. ``0`` stores the strips as given.
    drift : float, array_like (n,), Box or Ellipsoid, optional
        For a time-varying parameter: a bound on its change per sample, a box
        :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]` or an ellipsoid
        :math:`\{d : d^\top W^{-1} d \le 1\}` (see :attr:`drift`). Each sample is
        then preceded by the drift step :meth:`predict`.

    Notes
    -----
    **Storage.** Strips are kept as rows ``phi`` and two sides ``lo = y - bound``,
    ``hi = y + bound`` in arrays whose capacity doubles when full, so an update costs
    O(n) amortised and never copies the history. :attr:`A`, :attr:`b` assemble the
    half-space description (prior rows, then ``phi' th <= hi`` and ``-phi' th <= -lo``
    for every stored strip) on request. :meth:`prune` may drop single sides.

    ``n_solves`` counts the LPs solved (a diagnostic: it is not rolled back).

    **Statuses** (per strip, in order; exact up to the LP tolerance described below):

    * ``NO_INFORMATION`` -- the strip contains a known outer box of the set (the prior's
      interval hull, or the last computed :meth:`interval_hull`), tested in closed form
      in O(n): :math:`y-\gamma \le \min_{\theta\in B}\varphi^\top\theta` and
      :math:`\max_{\theta\in B}\varphi^\top\theta \le y+\gamma`. Such a strip provably
      changes nothing and is *not stored*. A strip that contains the set but not the box
      is reported ``UPDATED`` (stored, harmless) unless ``exact_status=True``, which
      adds two LPs (certified extents of the set along ``phi``).
    * ``UPDATED`` -- the set is non-empty after the strip. Decided in O(n) when the
      strip contains the *witness*, a point known to lie in the set (initially the
      prior's Chebyshev centre, later the centre of the last feasibility LP); otherwise
      by one Chebyshev LP, whose centre becomes the new witness.
    * ``INCONSISTENT`` -- the Chebyshev LP with the strip gives an inscribed radius
      :math:`r^* < -\tau(1+\|\theta^*\|_\infty)` with ``tau = config.LP_FEASIBILITY_TOL``
      (radius in parameter units, rows normalised): every parameter is falsified by more
      than the solver's tolerance. A set that is empty by less than that is treated as
      a degenerate, non-empty set, so data that are consistent (noise exactly at
      :math:`\pm\gamma` included) are never declared inconsistent.
    * ``RESET`` -- policy ``"reset"``: data discarded, back to the prior, then the strip
      applied.

    **Drift.** :meth:`predict` moves every stored half-space out by the drift set's
    support along its normal and intersects it with the known outer box grown by
    the drift set's bounding box (both contain the Minkowski sum of the set and the
    drift set), O(rows n) per step, no LP. The set is then a sound outer bound of
    the exact set of a drifting parameter (the trajectory polytope's projection,
    :func:`setmembership.trajectory.trajectory_interval_hull`), not that set:
    the stored rows cannot represent the extra facets of the sum.
    """

    _drift = None

    #: The centre the unfalsified controller asks for by default: the Chebyshev
    #: centre, tie-broken towards the parameter in the loop (Tsao and Safonov's choice).
    preferred_centre = "chebyshev"

    def __init__(self, prior, *, on_inconsistent=config.DEFAULT_ON_INCONSISTENT, exact_status=False,
                 inflation=config.SAFETY_INFLATION, drift=None):
        if on_inconsistent not in INCONSISTENCY_POLICIES:
            raise ValueError(f"on_inconsistent must be one of {INCONSISTENCY_POLICIES}, got {on_inconsistent!r}")
        inflation = as_real_scalar(inflation, "inflation")
        if not 0.0 <= inflation < 1e-3:
            raise ValueError(f"inflation must be a float in [0, 1e-3), got {inflation}")
        self.inflation = inflation
        prior = prior_from_pair(prior)
        A0, b0, lower, upper = _prior_description(prior)
        self.on_inconsistent = on_inconsistent
        self.exact_status = bool(exact_status)
        self._n = A0.shape[1]
        self.drift = drift
        self._prior_A = A0
        self._prior_b = b0
        self._prior_is_box = lower is not None
        self.last_solve = {}
        self.n_solves = 0
        self.n_lp_fallbacks = 0        # LPs the incremental solver could not certify (solved by HiGHS)
        self._counts = [0] * (max(int(c) for c in Status) + 1)
        if lower is not None:
            self._prior_lower, self._prior_upper = lower, upper
            self._prior_center = 0.5 * (lower + upper)
            self._prior_radius = float(0.5 * (upper - lower).min())
        else:
            self._init_polytope_prior()
        self._cap = _INITIAL_CAPACITY
        self._phi = np.zeros((self._cap, self._n))
        self._lo = np.zeros(self._cap)
        self._hi = np.zeros(self._cap)
        self._nrm = np.zeros(self._cap)
        self._set_prior_state()

    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        """Start from the prior box ``lower <= theta <= upper`` (as :meth:`EllipsoidEstimator.from_box`).

        Parameters
        ----------
        lower, upper : array_like, shape (n,)
            The box, ``lower < upper`` elementwise.
        **kwargs
            Keyword arguments of the constructor.
        """
        from ..sets import Box

        return cls(Box(lower, upper), **kwargs)

    # ------------------------------------------------------------------ state
    def _init_polytope_prior(self):
        A0, b0 = self._prior_A, self._prior_b
        self._prior_nrm = row_norms(A0)
        An, bn, _ = row_normalise(A0, b0)
        if not np.isfinite(bn).all():
            raise ValueError("prior.b / |prior.A row| overflows: a row of prior.A is too small for its b")
        n = self._n
        res = chebyshev_lp(An, bn)
        if res.status == "unbounded":
            raise ValueError("prior must be bounded")
        if res.status != "optimal":
            raise ValueError(f"prior: Chebyshev LP failed ({res.message})")
        x, r = res.x, res.value
        if r < -config.LP_FEASIBILITY_TOL * (1.0 + np.abs(x).max()):
            raise ValueError("prior is empty")
        tol = config.LP_FEASIBILITY_TOL * (1.0 + float(np.abs(bn).max()))
        lower, upper = np.empty(n), np.empty(n)
        for j in range(n):
            for sign, out in ((-1.0, lower), (1.0, upper)):
                c = np.zeros(n)
                c[j] = sign
                rj, _ = support_or_relax(c, An, bn, tol, lambda: r)
                if rj.status == "unbounded":
                    raise ValueError("prior must be bounded")
                if rj.status != "optimal":
                    raise ValueError(f"prior: interval-hull LP failed ({rj.message})")
                out[j] = rj.x[j]
        pad = 1e-9 * (1.0 + np.maximum(np.abs(lower), np.abs(upper)))
        self._prior_lower, self._prior_upper = lower - pad, upper + pad
        self._prior_center = x.copy()
        self._prior_radius = max(float(r), 0.0)

    def _set_prior_state(self):
        self._A0 = self._prior_A.copy()
        self._b0 = self._prior_b.copy()
        self._nrm0 = row_norms(self._A0)
        self._m = 0
        self._outer_lower = self._prior_lower.copy()
        self._outer_upper = self._prior_upper.copy()
        self._witness = self._prior_center.copy()
        self._center = None            # cached Chebyshev centre of the current set
        self._radius = None
        self._reference = None         # last tie-broken centre (default tie-break reference)
        # the incremental LP over the current rows (a cache: rebuilt on demand)
        self._lp = HalfspaceLP(self._n)

    def _snapshot(self):
        return (self._m, self._cap, self._phi, self._lo, self._hi, self._nrm, self._A0, self._b0, self._nrm0,
                self._witness, self._center, self._radius, self._reference,
                self._outer_lower, self._outer_upper)

    def _restore(self, snap):
        self._lp.clear()  # rows may have changed in place: the LP is rebuilt when next asked for
        (self._m, self._cap, self._phi, self._lo, self._hi, self._nrm, self._A0, self._b0, self._nrm0,
         self._witness, self._center, self._radius, self._reference,
         self._outer_lower, self._outer_upper) = snap

    def _ensure_capacity(self, extra):
        need = self._m + extra
        if need <= self._cap:
            return
        cap = self._cap
        while cap < need:
            cap *= 2
        m = self._m
        phi = np.zeros((cap, self._n))
        phi[:m] = self._phi[:m]
        lo, hi, nrm = np.zeros(cap), np.zeros(cap), np.zeros(cap)
        lo[:m], hi[:m], nrm[:m] = self._lo[:m], self._hi[:m], self._nrm[:m]
        self._phi, self._lo, self._hi, self._nrm, self._cap = phi, lo, hi, nrm, cap

    def reset(self):
        """Discard all data: back to the prior (the state of a new estimator)."""
        self._set_prior_state()

    def copy(self):
        """An independent deep copy (arrays copied, settings shared by value)."""
        new = object.__new__(PolytopeEstimator)
        for key, val in self.__dict__.items():
            if isinstance(val, (np.ndarray, HalfspaceLP)):
                val = val.copy()
            elif isinstance(val, (dict, list)):
                val = type(val)(val)
            new.__dict__[key] = val
        return new

    # ----------------------------------------------------------- properties
    @property
    def n_params(self):
        """Dimension ``n`` of the parameter vector."""
        return self._n

    @property
    def n_strips(self):
        """Number of stored strips (strips reported NO_INFORMATION are not stored)."""
        return self._m

    @property
    def n_constraints(self):
        """Number of half-spaces in :attr:`A` (prior rows + up to 2 per strip)."""
        m = self._m
        return int(self._A0.shape[0] + np.isfinite(self._hi[:m]).sum() + np.isfinite(self._lo[:m]).sum())

    @property
    def A(self):
        """Half-space matrix of the current set, shape ``(n_constraints, n)`` (a new array)."""
        return self._halfspaces()[0]

    @property
    def b(self):
        """Right-hand side of the current set, shape ``(n_constraints,)`` (a new array)."""
        return self._halfspaces()[1]

    @property
    def strips(self):
        """``(phi, lo, hi)`` copies of the stored strips (``lo``/``hi`` may be -inf/+inf after pruning)."""
        m = self._m
        return self._phi[:m].copy(), self._lo[:m].copy(), self._hi[:m].copy()

    @property
    def center(self):
        """The last Chebyshev centre (largest inscribed ball), computed lazily."""
        if self._center is None:
            self.chebyshev_center()
        return self._center.copy()

    @property
    def witness(self):
        """A point known to lie in the current set (copy), or ``None``."""
        return None if self._witness is None else self._witness.copy()

    def offer_witness(self, theta):
        """Adopt ``theta`` as the witness point if it satisfies every constraint exactly.

        A good witness (e.g. a validated ellipsoid centre) lets later updates
        decide non-emptiness without an LP.

        Returns
        -------
        bool
            Whether ``theta`` was adopted.
        """
        x = as_vector(theta, "theta", self._n)
        if self._verifies(x):
            self._witness = x.copy()
            return True
        return False

    def _halfspaces(self, m=None, normalise=False):
        """``(A, b)`` of prior rows + finite strip sides of the first ``m`` strips."""
        m = self._m if m is None else m
        phi, lo, hi, nrm = self._phi[:m], self._lo[:m], self._hi[:m], self._nrm[:m]
        up, dn = np.isfinite(hi), np.isfinite(lo)
        A = np.concatenate([self._A0, phi[up], -phi[dn]])
        b = np.concatenate([self._b0, hi[up], -lo[dn]])
        if normalise:
            # unit rows, right-hand sides clipped to the outer box (the set is inside it):
            # a tiny phi would otherwise give HiGHS a right-hand side it reads as infinite
            nr = np.concatenate([self._nrm0, nrm[up], nrm[dn]])
            A = A / nr[:, None]
            with np.errstate(over="ignore"):
                b = b / nr
            b = self._clip_to_box(A, b)
        return A, b

    def _clip_to_box(self, An, bn):
        """Right-hand sides of unit rows clipped to ``[h- - w, h+ + w]`` over the outer box.

        The set lies in the outer box, where a row beyond its maximum ``h+`` is redundant
        and one below its minimum ``h-`` empties the set either way, so the set is
        unchanged; the margin ``w = 1 + h+ - h-`` keeps an empty set clearly empty.
        """
        L, U = self._outer_lower, self._outer_upper
        hmax = np.maximum(An * L, An * U).sum(axis=1)
        hmin = np.minimum(An * L, An * U).sum(axis=1)
        w = 1.0 + (hmax - hmin)
        return np.clip(bn, hmin - w, hmax + w)

    # ------------------------------------------------------------------- LPs
    def _lp_rhs(self, lo, hi, nrm, b0, nrm0):
        """Unit right-hand sides of the rows the incremental LP holds (prior, then per strip up, down)."""
        up, dn = np.isfinite(hi), np.isfinite(lo)
        with np.errstate(over="ignore", invalid="ignore"):
            bu = np.where(up, hi / nrm, 0.0)
            bd = np.where(dn, -lo / nrm, 0.0)
        both = np.stack([bu, bd], axis=1)[np.stack([up, dn], axis=1)]
        big = config.DRIFT_MAX_BOUND
        return np.clip(np.concatenate([b0 / nrm0, both]), -big, big)

    def _lp_sync(self, m):
        """Make the incremental LP hold the prior rows and the first ``m`` strips (appended, or rebuilt)."""
        lp = self._lp
        if lp.ends is None:
            lp.clear(capacity=max(64, 2 * (self._A0.shape[0] + 2 * m)))
            lp.add(self._A0 / self._nrm0[:, None], self._lp_rhs(np.zeros(0), np.zeros(0), np.ones(0), self._b0,
                                                                 self._nrm0))
            lp.ends = np.zeros(0, dtype=np.int64)
            lp.src = (self._lo, self._hi, self._b0)
        k = lp.ends.shape[0]
        if k > m:
            lp.lp.truncate(int(lp.ends[m - 1]) if m > 0 else self._A0.shape[0])
            lp.ends = lp.ends[:m].copy()
        elif k < m:
            phi, lo, hi, nrm = self._phi[k:m], self._lo[k:m], self._hi[k:m], self._nrm[k:m]
            up, dn = np.isfinite(hi), np.isfinite(lo)
            rows = np.stack([phi, -phi], axis=1) / nrm[:, None, None]
            sel = np.stack([up, dn], axis=1)
            lp.add(rows[sel], self._lp_rhs(lo, hi, nrm, np.zeros(0), np.ones(0))[0:][:int(sel.sum())])
            start = lp.m - int(sel.sum())
            lp.ends = np.concatenate([lp.ends, start + np.cumsum(sel.sum(axis=1))])
        if lp.src[0] is not self._lo or lp.src[1] is not self._hi or lp.src[2] is not self._b0:
            # a drift step gave new right-hand sides: same rows, the bases stay dual feasible
            lp.lp.set_rhs(self._lp_rhs(self._lo[:m], self._hi[:m], self._nrm[:m], self._b0, self._nrm0))
            lp.src = (self._lo, self._hi, self._b0)

    def _lp_truncate(self):
        """Drop from the incremental LP the strips staged beyond ``n_strips`` (not kept)."""
        if self._lp.ends is not None and self._lp.ends.shape[0] > self._m:
            self._lp_sync(self._m)

    def _cheb_lp(self, m=None):
        """Stage-1 Chebyshev LP over the first ``m`` strips: ``(x, r, res, An, bn)``.

        ``r`` is the inscribed radius at ``x`` evaluated on the normalised rows
        (``lp.highs.chebyshev_lp``: solved again with scaled variables when HiGHS
        gives a negative radius); ``res`` is the ``LPResult``.
        """
        m = self._m if m is None else m
        self._lp_sync(m)
        out = self._lp.chebyshev(self._outer_lower, self._outer_upper)
        self.n_solves += 1
        if out is not None:
            x, r, sol = out
            An, bn = self._lp.rows
            return x, r, sol, An, bn
        self.n_lp_fallbacks += 1
        return self._cheb_lp_on(*self._halfspaces(m, normalise=True))

    def _support_bound(self, c, key):
        """Certified upper bound of ``max c'x`` over the set and the maximiser, incremental LP first.

        Returns ``(bound, x, res)`` as :meth:`_max_certified` (which is the HiGHS fallback,
        counted in ``n_lp_fallbacks``), and sets ``self._cert`` the same way.
        """
        self._lp_sync(self._m)
        out = self._lp.support(c, self._outer_lower, self._outer_upper, key, point=self._witness)
        if out is not None:
            cert, x, sol = out
            self.n_solves += 1
            if isinstance(cert, str):
                self._cert = None
                return -np.inf, None, sol
            self._cert = cert
            return self._dual_bound(cert, self._outer_lower, self._outer_upper), x, sol
        self.n_lp_fallbacks += 1
        return self._max_certified(c, *self._halfspaces(normalise=True))

    def _empty_tol(self, x):
        return config.LP_FEASIBILITY_TOL * (1.0 + float(np.abs(x).max()))

    def _verifies(self, x, m=None):
        """True when ``x`` satisfies every constraint exactly (in floating point)."""
        m = self._m if m is None else m
        if not (self._A0 @ x <= self._b0).all():
            return False
        v = self._phi[:m] @ x
        return bool(((v <= self._hi[:m]) & (v >= self._lo[:m])).all())

    def _max_certified(self, c, An, bn):
        """Certified upper bound of ``max c'x`` over ``{An x <= bn}`` and the LP maximiser.

        From the LP dual ``lam >= 0``: ``c'x <= lam'bn - rho'x`` with
        ``rho = An'lam - c`` for every feasible ``x``, and the last term is bounded over
        the known outer box. Returns ``(bound, x, res)``; ``bound = inf`` if unbounded,
        ``-inf`` if the set is empty. When HiGHS calls a set infeasible that the
        Chebyshev LP finds non-empty (a thin, badly scaled set), the bound is that of
        the set relaxed by about the emptiness tolerance, hence still an upper bound.
        """
        tol = config.LP_FEASIBILITY_TOL * (1.0 + float(np.abs(bn).max()))
        self._cert = None  # (lam'b, rho, rounding) of this LP, for re-evaluation over a smaller box
        cheb = {}

        def radius():
            if "r" not in cheb:
                x, r, res, _, _ = self._cheb_lp_on(An, bn)
                cheb["r"] = None if r < -self._empty_tol(x) else r
            return cheb["r"]

        try:
            res, delta = support_or_relax(c, An, bn, tol, radius)
        except RuntimeError:
            # every solve failed on a set known to be non-empty: the outer box still bounds it
            self._cert = None
            L, U = self._outer_lower, self._outer_upper
            return float(np.maximum(c * L, c * U).sum()), None, None
        self.n_solves += len(res.results)
        if res.status == "unbounded":
            return np.inf, None, res
        if res.status == "infeasible":
            return -np.inf, None, res
        if res.status != "optimal" or res.lam is None:
            raise RuntimeError(f"support LP failed: {res.message}")
        lam = res.lam
        b = bn + delta
        rho = An.T @ lam - c
        base = float(lam @ b)
        self._cert = (base, rho, 8 * _EPS * float(np.abs(lam) @ np.abs(b)))
        return self._dual_bound(self._cert, self._outer_lower, self._outer_upper), res.x, res

    @staticmethod
    def _dual_bound(cert, L, U):
        """``lam'b + max over [L, U] of -rho'x``, rounded up: valid when the set lies in ``[L, U]``."""
        base, rho, err = cert
        bound = base + float(np.maximum(-rho * L, -rho * U).sum())
        return bound + err + 8 * _EPS * (float(np.abs(rho) @ np.maximum(np.abs(L), np.abs(U))) + abs(bound))

    def _cheb_lp_on(self, An, bn):
        res = chebyshev_lp(An, bn, bounded=True)
        self.n_solves += len(res.results)
        if res.status != "optimal":
            raise RuntimeError(f"Chebyshev LP failed: {res.message}")
        return res.x.copy(), float(res.value), res, An, bn

    def chebyshev_center(self, reference=None):
        r"""Centre and radius of the largest inscribed ball, with a deterministic tie-break.

        Stage 1 (rows normalised by their norms, right-hand sides clipped to the outer box):

        .. math::

            r^* = \max_{\theta, r}\; r \quad\text{s.t.}\quad
            a_i^\top\theta + r\,\|a_i\|_2 \le b_i \ \ \forall i.

        Stage 2 (tie-break; with few strips the maximiser is far from unique and a
        solver may return a point at the prior's boundary): among centres with
        :math:`r \ge r^* - \text{LP\_TIE\_RTOL}\,|r^*|`, the one closest to
        ``reference`` in the **L1 norm** (auxiliary variables :math:`t \ge \pm(\theta - \theta_{ref})`,
        minimise :math:`\sum_j t_j`). Both stages are LPs solved by HiGHS, so the result
        is deterministic. This is the centre of the largest *inscribed* ball; for the
        worst-case optimal estimate (smallest *enclosing* ball) see :meth:`minimax_center`.

        Parameters
        ----------
        reference : array_like of shape (n,), optional
            Tie-break target. Default: the previous tie-broken centre, else the prior's
            centre.

        Returns
        -------
        center : ndarray of shape (n,)
            Always a point of the set (within the LP tolerance), also when the set is
            degenerate.
        radius : float
            Inscribed radius at ``center`` (>= 0); 0 for a degenerate (flat) set, which
            is then flagged by ``last_solve["status"] == "degenerate"``.
            ``last_solve["radius_lp"]`` is the stage-1 radius evaluated at the stage-1
            point; for a set thinner than the solver's tolerance it may be slightly
            negative (down to ``-config.LP_FEASIBILITY_TOL * (1 + |x|_inf)``, the
            emptiness threshold).

        Notes
        -----
        When HiGHS gives a negative stage-1 radius (it does so on thin, badly scaled
        sets that do have points), the LP is solved again with the variables scaled by
        powers of two (Jacobi scaling, rows re-normalised) and the point with the larger
        radius, evaluated on the original rows, is kept.

        Raises
        ------
        InconsistentDataError
            If the set is empty (cannot happen through :meth:`update`, whose policies
            keep the set non-empty).
        """
        n = self._n
        if reference is None:
            ref = self._reference if self._reference is not None else self._prior_center
        else:
            ref = as_vector(reference, "reference", n)
        t0 = time.perf_counter()
        x1, r1, res1, An, bn = self._cheb_lp()
        K = An.shape[0]
        if r1 < -self._empty_tol(x1):
            self.last_solve = _record("chebyshev", t0, [res1], K, "infeasible")
            raise InconsistentDataError(f"the feasible set is empty (inscribed radius {r1:.3g})",
                                        row=-1, residual=float("nan"), bound=float("nan"))
        results = [res1]
        x, An, bn = self._tiebreak_stage(x1, r1, res1, r1 - config.LP_TIE_RTOL * abs(r1), r1, min(r1, 0.0), ref,
                                         An, bn, results)
        slack = bn - An @ x
        radius = float(slack.min())
        degenerate = r1 <= self._empty_tol(x1)
        self.last_solve = _record("chebyshev", t0, results, K, "degenerate" if degenerate else "optimal")
        self.last_solve["radius_lp"] = r1
        radius = max(radius, 0.0)
        self._center, self._radius = x, radius
        self._reference = x.copy()
        if self._verifies(x):
            self._witness = x.copy()
        return x.copy(), radius

    def _tiebreak_stage(self, x1, r1, res1, r_incremental, r_highs, r_accept, ref, An, bn, results):
        """Stage 2 of a centre: the point with inscribed radius >= the floor nearest (L1) to ``ref``.

        The incremental LP warm-started from stage 1 (floor ``r_incremental``);
        HiGHS over the normalised rows (floor ``r_highs``) when stage 1 came from
        HiGHS or the incremental answer is not certified or not unique (counted in
        ``n_lp_fallbacks``). The stage-2 point replaces ``x1`` only if its slack on
        the rows is at least ``r_accept`` (numerical trouble on a thin set keeps
        the stage-1 point). Appends the LP records to ``results``; returns the
        point and the rows ``(An, bn)`` it was checked against.
        """
        x2 = None
        if not isinstance(res1, LPResult):
            x2 = self._lp.tiebreak(r_incremental, ref, self._outer_lower, self._outer_upper, res1)
            self.n_solves += 1
            results.append(self._lp.last_tiebreak)
            if x2 is None:  # not certified or not unique: HiGHS decides, over the rows it was always given
                self.n_lp_fallbacks += 1
                An, bn = self._halfspaces(normalise=True)
        if x2 is None:
            res2 = tiebreak_lp(An, bn, r_highs, ref)
            self.n_solves += 1
            results.append(res2)
            if res2.status == 0 and res2.x is not None:
                x2 = res2.x[:self._n] + 0.0
        if x2 is not None and float((bn - An @ x2).min()) >= r_accept - self._empty_tol(x2):
            return x2, An, bn
        return x1, An, bn

    def nearest_point(self, reference):
        r"""The point of the set closest to ``reference`` in the L1 norm (``reference`` itself when inside).

        .. math::

            \hat\theta = \arg\min_{\theta \in \Theta} \|\theta - \theta_{ref}\|_1 ,

        an LP: the tie-break of :meth:`chebyshev_center` with the radius
        bound :math:`r \ge 0` instead of :math:`r \ge r^*(1 - \text{LP\_TIE\_RTOL})`,
        so every point of the set competes. A reference that satisfies every
        constraint in floating point is returned as it is, without an LP (the
        common case for a good point estimate), and becomes the witness point
        (:meth:`offer_witness`); otherwise the Chebyshev LP is solved first (its
        optimum starts the tie-break, and decides emptiness).

        Parameters
        ----------
        reference : array_like of shape (n,)

        Returns
        -------
        ndarray of shape (n,)
            A point of the set (within the LP tolerance); ``last_solve["status"]``
            is ``"inside"`` when ``reference`` was returned as it is.

        Raises
        ------
        InconsistentDataError
            If the set is empty.
        """
        ref = as_vector(reference, "reference", self._n)
        t0 = time.perf_counter()
        if self._verifies(ref):
            self.last_solve = _record("nearest", t0, [], self._m, "inside")
            self._witness = ref.copy()
            return ref.copy()
        x1, r1, res1, An, bn = self._cheb_lp()
        if r1 < -self._empty_tol(x1):
            self.last_solve = _record("nearest", t0, [res1], An.shape[0], "infeasible")
            raise InconsistentDataError(f"the feasible set is empty (inscribed radius {r1:.3g})",
                                        row=-1, residual=float("nan"), bound=float("nan"))
        r_min = min(r1, 0.0)
        results = [res1]
        x, An, bn = self._tiebreak_stage(x1, r1, res1, r_min, r_min, r_min, ref, An, bn, results)
        self.last_solve = _record("nearest", t0, results, An.shape[0], "optimal")
        return x.copy()

    def interval_hull(self):
        r"""Tight per-axis bounds of the set: ``2n`` LPs, results certified by LP duality.

        Each bound is :math:`\max_{\theta \in \Theta} \pm\theta_j`, returned as the dual
        bound (see ``_max_certified``), so ``lower <= theta <= upper`` holds for every
        point of the set, not only up to the solver's tolerance. The hull is remembered
        as an outer box for the cheap NO_INFORMATION test of later strips.

        A thin, badly scaled set that HiGHS calls infeasible is not taken as empty: the
        LP is solved again with scaled variables and, should HiGHS still refuse, the
        emptiness is decided by the Chebyshev LP (the rule of :meth:`is_empty`). If the
        set is not empty by that rule, the bounds are those of the set relaxed by about
        the emptiness tolerance, which contains it, so they still hold for every point.

        Raises
        ------
        InconsistentDataError
            If the set is empty (cannot happen through :meth:`update`).

        Returns
        -------
        lower, upper : ndarray of shape (n,)
        """
        n = self._n
        t0 = time.perf_counter()
        self._lp_sync(self._m)
        An = self._lp.rows[0]
        lower, upper = np.empty(n), np.empty(n)
        results, certs = [], [None] * (2 * n)
        # the n upper bounds, then the n lower ones: each LP starts from the last optimum,
        # whose vertex is nearer after a bound of the same sign (fewer pivots than alternating)
        for s, sign in enumerate((1.0, -1.0)):
            for j in range(n):
                e = np.zeros(n)
                e[j] = sign
                v, _, r = self._support_bound(e, ("hull", j, int(sign)))
                certs[2 * j + s] = self._cert if np.isfinite(v) else None
                if r is not None:
                    results.append(r)
                if s == 0:
                    upper[j] = v
                else:
                    lower[j] = -v
        # the bounds found are certified, so they are an outer box too: bound the dual
        # residual term over it instead of over the old box (tighter, no new LP)
        for _ in range(3):
            if not (lower <= upper).all():
                break
            L = np.maximum(self._outer_lower, lower)
            U = np.minimum(self._outer_upper, upper)
            for j in range(n):
                if certs[2 * j] is not None:
                    upper[j] = min(upper[j], self._dual_bound(certs[2 * j], L, U))
                if certs[2 * j + 1] is not None:
                    lower[j] = max(lower[j], -self._dual_bound(certs[2 * j + 1], L, U))
        gap = lower - upper
        if (gap > self._empty_tol(np.maximum(np.abs(lower), np.abs(upper)))).any():
            self.last_solve = _record("interval_hull", t0, results, An.shape[0], "infeasible")
            raise InconsistentDataError("the feasible set is empty", row=-1)
        status = "optimal"
        if (gap > 0).any():  # empty by less than the tolerance: a degenerate set, keep both bounds
            lower, upper = np.minimum(lower, upper), np.maximum(lower, upper)
            status = "degenerate"
        self.last_solve = _record("interval_hull", t0, results, An.shape[0], status)
        self._outer_lower = np.maximum(self._outer_lower, lower)
        self._outer_upper = np.minimum(self._outer_upper, upper)
        return lower, upper

    def minimax_center(self):
        r"""The estimation-theoretic Chebyshev centre in the infinity norm: midpoint of the interval hull.

        The point :math:`c_j = (\underline\theta_j + \overline\theta_j)/2` minimises the
        worst-case error :math:`\max_{\theta\in\Theta}|\theta_j - c_j|` of every
        coordinate at once, hence the worst-case infinity-norm error: it is a centre of
        the smallest *enclosing* infinity-norm ball (the worst-case optimal estimate).
        Not to be confused with :meth:`chebyshev_center`, the centre of the largest
        *inscribed* Euclidean ball. Costs ``2n`` LPs.

        Returns
        -------
        center : ndarray of shape (n,)
        """
        lower, upper = self.interval_hull()
        return 0.5 * (lower + upper)

    def contains(self, theta, tol=config.CONTAINS_TOL):
        r"""Whether ``theta`` satisfies every constraint up to a relative tolerance.

        Row ``a'x <= b`` of :attr:`A`, :attr:`b` passes when
        :math:`a^\top x - b \le \text{tol}\cdot\max(\|a\|_2, |b|, \sum_j|a_j x_j|)`
        (the rule of :meth:`setmembership.sets.Polytope.contains`).

        Parameters
        ----------
        theta : array_like of shape (n,)
        tol : float
            Relative tolerance (>= 0).

        Returns
        -------
        bool
        """
        x = as_vector(theta, "theta", self._n)
        tol = as_nonnegative_scalar(tol, "tol")
        A, b = self._halfspaces()
        m = self._m
        up, dn = np.isfinite(self._hi[:m]), np.isfinite(self._lo[:m])
        nr = np.concatenate([self._nrm0, self._nrm[:m][up], self._nrm[:m][dn]])
        scale = np.maximum(np.maximum(nr, np.abs(b)), np.abs(A) @ np.abs(x))
        return bool((A @ x - b <= tol * scale).all())

    def is_empty(self):
        """Whether the set is empty (False whenever a witness point is known; else one LP)."""
        if self._witness is not None and self._verifies(self._witness):
            return False
        x, r, _, _, _ = self._cheb_lp()
        return r < -self._empty_tol(x)

    # ------------------------------------------------------------ drift step

    def predict(self, drift=None):
        r"""Drift step: replace the set by a sound outer bound of its Minkowski sum with the drift set :math:`D`.

        Every stored half-space :math:`a^\top\theta \le b` (the prior's rows and
        both sides of every strip) becomes

        .. math:: a^\top\theta \le \min\bigl(b + h_D(a),\ \max_{x \in B'} a^\top x\bigr),
            \qquad B' = [L - \bar\delta,\ U + \bar\delta],

        with :math:`h_D(a) = |a|^\top\delta` for the box :math:`[-\delta, \delta]`,
        :math:`h_D(a) = \sqrt{a^\top W a}` for the ellipsoid
        :math:`\{d : d^\top W^{-1} d \le 1\}`, :math:`[L, U]` the known outer box of
        the set and :math:`\bar\delta` the half-widths of the drift set's bounding
        box (each bound rounded outwards). For :math:`x` in the set and :math:`d \in D`,
        :math:`a^\top(x + d) \le b + h_D(a)` and :math:`x + d \in B'`, so the new set
        contains the sum; :math:`B'` becomes the outer box. O(rows n) per step, no LP;
        the Chebyshev centre is computed again when asked for, the witness point is
        kept (it is still in the set).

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
            A bad drift bound (negative, non-finite, wrong length, not centred at 0,
            not positive definite), none given and none set, or a grown set beyond
            ``config.DRIFT_MAX_BOUND`` in magnitude; the state is unchanged.
        """
        if drift is None:
            if self._drift is None:
                raise ValueError("drift must be given (the estimator has no drift option set)")
            ds = self._drift
        else:
            ds = as_drift_set(drift, self._n, "drift")
        return self._predict(ds)

    def _predict(self, ds):
        if ds.is_zero():
            return Status.NO_INFORMATION
        n, m = self._n, self._m
        guard = config.ROUNDING_GUARD * (n + 2) * _U
        box = ds.box() * (1.0 + guard)

        def out(b, s):  # b + s rounded up (infinite b, a pruned side, stays infinite)
            return b + s + 2 * _U * (np.abs(b) + s)

        with np.errstate(invalid="ignore", over="ignore"):
            L = self._outer_lower - box
            U = self._outer_upper + box
            L = L - 2 * _U * np.abs(L)
            U = U + 2 * _U * np.abs(U)
            b0 = np.minimum(out(self._b0, _support_up(ds, self._A0)), _box_max_up(self._A0, L, U))
            phi = self._phi[:m]
            s = _support_up(ds, phi)
            hi = self._hi[:m]
            lo = self._lo[:m]
            hi = np.where(np.isfinite(hi), np.minimum(out(hi, s), _box_max_up(phi, L, U)), hi)
            lo = np.where(np.isfinite(lo), -np.minimum(out(-lo, s), _box_max_up(-phi, L, U)), lo)
        big = config.DRIFT_MAX_BOUND
        if not ((np.abs(L) < big).all() and (np.abs(U) < big).all() and (np.abs(b0) < big).all()
                and not np.isnan(hi).any() and not np.isnan(lo).any()
                and (np.abs(hi[np.isfinite(self._hi[:m])]) < big).all()
                and (np.abs(lo[np.isfinite(self._lo[:m])]) < big).all()):
            raise ValueError(f"drift: the grown set would exceed {big:g} in magnitude (state unchanged)")
        # new arrays, not writes into the old ones: a snapshot taken before stays valid
        new_lo, new_hi = self._lo.copy(), self._hi.copy()
        new_lo[:m], new_hi[:m] = lo, hi
        self._lo, self._hi, self._b0 = new_lo, new_hi, b0
        self._outer_lower, self._outer_upper = L, U
        self._invalidate()
        if self._witness is not None and not self._verifies(self._witness):
            self._witness = None
        return Status.UPDATED

    def _apply_drifting(self, P, Y, G, rps):
        """:meth:`_apply` with the drift step before each sample of ``rps`` rows."""
        m = P.shape[0]
        status = np.empty(m, dtype=np.int8)
        if m == 0:
            return status
        saved = self.copy()
        for i in range(0, m, rps):
            j = min(m, i + rps)
            try:
                self._predict(self._drift)
                status[i:j] = self._apply(P[i:j], Y[i:j], G[i:j])
            except InconsistentDataError as err:
                self._restore_all(saved)
                row = err.row + i
                msg = str(err)
                prefix = f"row {err.row}:"
                if msg.startswith(prefix):
                    msg = f"row {row}:" + msg[len(prefix):]
                raise InconsistentDataError(msg, row=row, residual=err.residual, bound=err.bound) from None
            except BaseException:
                self._restore_all(saved)
                raise
        return status

    def _restore_all(self, saved):
        n_solves = self.n_solves
        self.__dict__.update(saved.__dict__)
        self.n_solves = n_solves  # a diagnostic, not rolled back

    # ---------------------------------------------------------------- update
    def _validate_rows(self, phi, y, bound, batch):
        """``(P, Y, G, scalar)`` as float arrays, or ``ValueError`` naming the argument (and row)."""
        n = self._n
        pname = "Phi" if batch else "phi"
        bname = "bounds" if batch else "bound"
        P = as_float_array(phi, pname, finite=False)
        pd = P.ndim
        if pd not in ((2,) if batch else (1, 2)):
            want = "2-D (m, n)" if batch else "1-D (n,) or 2-D (m, n)"
            raise ValueError(f"{pname} must be {want} with n = {n}, got {pd}-D")
        if pd == 1:
            if P.shape[0] != n:
                raise ValueError(f"{pname} must have length {n}, got {P.shape[0]}")
            if not np.isfinite(P).all():
                raise ValueError(f"{pname} must be finite (no NaN or inf)")
            yy = as_real_scalar(y, "y")
            gg = as_real_scalar(bound, bname, positive=True)
            return P[None, :], np.array([yy]), np.array([gg]), True
        if P.shape[1] != n:
            raise ValueError(f"{pname} must have shape (m, {n}), got {P.shape}")
        m = P.shape[0]
        Y = as_float_array(y, "y", finite=False)
        if Y.ndim != 1:
            raise ValueError(f"y must be 1-D of length {m} (one per row of {pname})")
        if Y.shape[0] != m:
            raise ValueError(f"y must have length {m} (one per row of {pname}), got {Y.shape[0]}")
        G = as_float_array(bound, bname, finite=False)
        if G.ndim == 0:
            G = np.full(m, as_real_scalar(bound, bname, positive=True))
        elif G.ndim == 1:
            if G.shape[0] != m:
                raise ValueError(f"{bname} must be a scalar or have length {m}, got length {G.shape[0]}")
        else:
            raise ValueError(f"{bname} must be a scalar or 1-D of length {m}, got {G.ndim}-D")
        i, what = first_bad_row(P, Y, G)
        if i >= 0:
            arg = {"phi": pname, "y": "y", "bound": bname}[what]
            why = "must be strictly positive and finite" if what == "bound" else "must be finite (no NaN or inf)"
            raise ValueError(f"{arg} row {i} {why}")
        return P, Y, G, False

    def update(self, phi, y, bound):
        r"""Intersect the set with the strip(s) :math:`|y - \varphi^\top\theta| \le \gamma`.

        Parameters
        ----------
        phi : array_like of shape (n,) or (m, n)
            Regressor row, or ``m`` rows of a vector measurement.
        y : float or array_like of shape (m,)
        bound : float or array_like of shape (m,)
            Noise bound(s) :math:`\gamma > 0`; a scalar applies to all rows.

        Returns
        -------
        Status or ndarray of int8 of shape (m,)
            A :class:`Status` for 1-D ``phi``, else one code per row (see the class notes).
            Rows are processed in order with the semantics of one-at-a-time updates.

        Raises
        ------
        ValueError
            Bad input (naming the argument and row); the state is unchanged. Numbers are
            real: complex values, strings and bytes, masked arrays, integers beyond the
            float64 range and a ``bool`` for ``y`` or ``bound`` are rejected (see
            :mod:`setmembership._validation`). A tiny but non-zero ``phi`` is legal: rows
            are normalised before any LP and their right-hand sides clipped to the known
            outer box, which leaves the set unchanged.
        InconsistentDataError
            Policy ``"raise"`` and a strip misses the set; the state is rolled back to
            before the call. ``row``, ``residual`` (``y - phi' w`` at the witness/centre
            ``w``) and ``bound`` describe the first offending row.
        """
        P, Y, G, scalar = self._validate_rows(phi, y, bound, batch=False)
        if self._drift is not None:  # the call is one sample: its drift step first
            st = self._apply_drifting(P, Y, G, max(1, P.shape[0]))
        else:
            st = self._apply(P, Y, G)
        self._count(st)
        return Status(int(st[0])) if scalar else st

    def update_batch(self, Phi, y, bound=None, *, bounds=None, rows_per_sample=1):
        r"""Add many strips at once, checking consistency with one LP at the end.

        All rows are validated first. Rows whose strip contains the known outer box are
        ``NO_INFORMATION`` (not stored); all others are stored at once and, unless the
        witness point satisfies all of them (no LP), one Chebyshev LP decides
        consistency. If they are consistent every stored row is ``UPDATED``. If not,
        the first offending row is located by bisection over prefixes (O(log m) LPs;
        rows before the first witness violation are known consistent) and the policy
        is applied to it: ``"raise"`` rolls back the whole call; ``"status"`` drops that
        row (``INCONSISTENT``) and goes on with the rest; ``"reset"`` discards all data,
        applies that row to the prior (``RESET``) and goes on with the rest. The
        statuses are identical to those of ``m`` successive :meth:`update` calls.

        Parameters
        ----------
        Phi : array_like of shape (m, n)
        y : array_like of shape (m,)
        bound : float or array_like of shape (m,)
            Noise bounds, as in :meth:`update`.
        bounds : float or array_like of shape (m,), optional
            The earlier name of ``bound``, still accepted.
        rows_per_sample : int
            With a :attr:`drift` option: rows per sample (the drift step comes
            before each sample's first row; then one consistency check per
            sample instead of one per call). Default 1.

        Returns
        -------
        ndarray of int8 of shape (m,)
        """
        P, Y, G, _ = self._validate_rows(Phi, y, one_bound(bound, bounds), batch=True)
        if self._drift is not None:
            rps = as_real_scalar(rows_per_sample, "rows_per_sample")
            if not (rps >= 1 and rps == int(rps)):
                raise ValueError(f"rows_per_sample must be a positive integer, got {rows_per_sample!r}")
            st = self._apply_drifting(P, Y, G, int(rps))
            self._count(st)
            return st
        st = self._apply(P, Y, G)
        self._count(st)
        return st

    def _count(self, statuses):
        counts = self._counts
        for code in statuses.tolist():
            counts[code] += 1

    @property
    def counts(self):
        """Strips processed, by outcome: ``{Status.UPDATED: k, ...}`` (as for the other estimators)."""
        return {s: self._counts[int(s)] for s in Status}

    def predict_interval(self, phi):
        r"""Range of :math:`\varphi^\top\theta` over the exact set (two LPs per row).

        Parameters
        ----------
        phi : array_like, shape (n,) or (m, n)
            Regressor(s) of the outputs to predict.

        Returns
        -------
        lower, upper : float or ndarray (m,)
            Bounds on the noise-free output; add :math:`\pm\gamma` for a
            measured one. The empty set gives ``(inf, -inf)``.
        """
        Phi = as_regressors(phi, self._n)
        rows = np.atleast_2d(Phi)
        # each LP starts from the optimum of the row solved before it: solve the rows in an
        # order of nearby directions (fewer pivots), return them in the order given
        order = _direction_chain(rows)
        upper, lower = np.empty(rows.shape[0]), np.empty(rows.shape[0])
        for i in order:
            upper[i] = self._support_bound(rows[i], "predict+")[0]
        for i in order:
            lower[i] = -self._support_bound(-rows[i], "predict-")[0]
        if not (lower <= upper).all():  # the set is empty (certified): no output is possible
            lower, upper = np.full_like(lower, np.inf), np.full_like(upper, -np.inf)
        if Phi.ndim == 1:
            return float(lower[0]), float(upper[0])
        return lower, upper

    def polytope(self):
        """The current set as an immutable :class:`~setmembership.sets.Polytope` (prior rows and stored strips)."""
        from ..sets import Polytope

        return Polytope(self.A, self.b)

    def _apply(self, P, Y, G):
        m = P.shape[0]
        status = np.full(m, Status.UPDATED, dtype=np.int8)
        if m == 0:
            return status
        snap = self._snapshot()
        m0 = self._m
        self._ensure_capacity(m)
        # rows are staged in the buffers past n_strips; keep what was there for a rollback
        buffers = (self._phi, self._lo, self._hi, self._nrm)
        tails = tuple(buf[m0:m0 + m].copy() for buf in buffers)
        try:
            start = 0
            while start < m:
                start = self._apply_segment(P, Y, G, start, status)
        except BaseException:
            self._restore(snap)
            for buf, saved in zip(buffers, tails):
                buf[m0:m0 + m] = saved
            raise
        self._lp_truncate()
        # rows staged but not kept (INCONSISTENT ones) leave no trace in the buffers
        k = self._m
        if self._phi is buffers[0]:
            for buf, saved in zip(buffers, tails):
                if k < m0 + m:
                    buf[max(k, m0):m0 + m] = saved[max(k, m0) - m0:]
        else:  # "reset" gave fresh buffers
            for buf in (self._phi, self._lo, self._hi, self._nrm):
                buf[k:] = 0.0
        return status

    def _box_no_info(self, P, lo, hi):
        """Rows whose strip contains the outer box (closed form, O(n) per row)."""
        L, U = self._outer_lower, self._outer_upper
        pmin = np.minimum(P * L, P * U).sum(axis=1)
        pmax = np.maximum(P * L, P * U).sum(axis=1)
        return (lo <= pmin) & (pmax <= hi)

    def _exact_no_info(self, phi, lo, hi):
        """Two certified support LPs: does the strip contain the current set?"""
        up = self._support_bound(phi, "extent+")[0]
        if not up <= hi:
            return False
        dn = self._support_bound(-phi, "extent-")[0]
        return -dn >= lo

    def _store(self, P, lo, hi):
        k = P.shape[0]
        m = self._m
        self._phi[m:m + k] = P
        self._lo[m:m + k] = lo
        self._hi[m:m + k] = hi
        self._nrm[m:m + k] = row_norms(P)

    def _feasible_prefix(self, k):
        """Chebyshev LP over stored strips + the first ``k`` staged ones; sets the witness if feasible."""
        t0 = time.perf_counter()
        x, r, res, An, _ = self._cheb_lp(self._m + k)
        ok = r >= -self._empty_tol(x)
        self.last_solve = _record("feasibility", t0, [res], An.shape[0], "feasible" if ok else "infeasible")
        return ok, x

    def _apply_segment(self, P, Y, G, start, status):
        """Process rows ``start..`` until the first inconsistent one; return the next start."""
        self._lp_truncate()
        widen = G[start:] + self.inflation * (np.abs(Y[start:]) + G[start:])
        lo_all = Y[start:] - widen
        hi_all = Y[start:] + widen
        Pr = P[start:]
        idx = np.arange(start, P.shape[0])
        if self.exact_status:  # one row at a time: NO_INFORMATION decided by LP
            i = int(idx[0])
            lo, hi = lo_all[:1], hi_all[:1]
            noinfo = self._box_no_info(Pr[:1], lo, hi)[0] or self._exact_no_info(Pr[0], lo[0], hi[0])
            if noinfo:
                status[i] = Status.NO_INFORMATION
                return i + 1
            Pr, lo_all, hi_all, idx = Pr[:1], lo, hi, idx[:1]
        noinfo = self._box_no_info(Pr, lo_all, hi_all)
        status[idx[noinfo]] = Status.NO_INFORMATION
        keep = ~noinfo
        Pc, loc, hic, idc = Pr[keep], lo_all[keep], hi_all[keep], idx[keep]
        c = Pc.shape[0]
        if c == 0:
            return int(idx[-1]) + 1
        # A zero row that survives the box test has |y| > bound: inconsistent by itself.
        # Stage only the rows before it; it is handled once they are accepted.
        zero = ~(np.abs(Pc).max(axis=1) > 0)
        zero_row = -1
        if zero.any():
            z = int(np.argmax(zero))
            zero_row, zphi, zlo, zhi = int(idc[z]), Pc[z].copy(), loc[z], hic[z]
            Pc, loc, hic, idc = Pc[:z], loc[:z], hic[:z], idc[:z]
            c = z
            if c == 0:
                return self._inconsistent(zero_row, zphi, zlo, zhi, P, Y, G, status)
        end = zero_row if zero_row >= 0 else int(idx[-1]) + 1
        self._store(Pc, loc, hic)
        w = self._witness
        if w is not None:
            v = Pc @ w
            viol = ~((v >= loc) & (v <= hic))
        else:
            viol = np.ones(c, dtype=bool)
        if not viol.any():
            self._m += c
            self._invalidate()
            return end
        first_viol = int(np.argmax(viol))
        ok, x = self._feasible_prefix(c)
        if ok:
            self._accept(c, x)
            return end
        # bisection: prefixes of length <= first_viol are feasible (the witness is in them)
        good, bad = first_viol, c          # feasible(good) known True, feasible(bad) False
        xg = None
        while bad - good > 1:
            mid = (good + bad) // 2
            okm, xm = self._feasible_prefix(mid)
            if okm:
                good, xg = mid, xm
            else:
                bad = mid
        k = bad - 1                        # index (within the staged rows) of the offending row
        row = int(idc[k])
        if k > 0:
            self._accept(k, xg)
        return self._inconsistent(row, Pc[k], loc[k], hic[k], P, Y, G, status)

    def _accept(self, k, x):
        """Make ``k`` staged strips permanent; ``x`` (may be None) a candidate witness."""
        if k == 0:
            return
        self._m += k
        self._invalidate()
        if x is not None and self._verifies(x):
            self._witness = x.copy()
        elif self._witness is not None and not self._verifies(self._witness):
            self._witness = None

    def _invalidate(self):
        self._center = None
        self._radius = None

    def _inconsistent(self, row, phi, lo, hi, P, Y, G, status):
        y, g = float(Y[row]), float(G[row])
        ref = self._witness if self._witness is not None else (
            self._center if self._center is not None else self._prior_center)
        residual = float(Y[row] - phi @ ref)
        if self.on_inconsistent == "raise":
            raise InconsistentDataError(
                f"row {row}: the strip |y - phi'theta| <= {g:.6g} (y = {float(Y[row]):.6g}) misses the feasible "
                f"set; residual at the current point {residual:.6g}", row=row, residual=residual, bound=g)
        if self.on_inconsistent == "status":
            status[row] = Status.INCONSISTENT
            return row + 1
        # reset: back to the prior (fresh buffers, so that nothing of the old state is
        # overwritten), then apply the strip there
        self._set_prior_state()
        self._phi = np.zeros_like(self._phi)
        self._lo, self._hi, self._nrm = np.zeros_like(self._lo), np.zeros_like(self._hi), np.zeros_like(self._nrm)
        st = np.full(1, Status.UPDATED, dtype=np.int8)
        saved = self.on_inconsistent
        self.on_inconsistent = "status"
        try:
            self._apply_segment(phi[None, :], np.array([y]), np.array([g]), 0, st)
        finally:
            self.on_inconsistent = saved
        status[row] = Status.INCONSISTENT if st[0] == Status.INCONSISTENT else Status.RESET
        return row + 1

    # ----------------------------------------------------------------- prune
    def prune(self, ellipsoid=None, exact=False):
        r"""Remove redundant half-spaces; the set itself is unchanged. Returns how many were removed.

        Three filters, cheapest first:

        * the known outer box :math:`[L, U]` (prior hull or last :meth:`interval_hull`):
          :math:`a^\top x \le b` is redundant when :math:`\sum_j \max(a_j L_j, a_j U_j) \le b`;
        * ``ellipsoid`` (centre :math:`c`, shape :math:`P`, any ellipsoid
          :math:`\{x:(x-c)^\top P^{-1}(x-c)\le 1\}` that *contains the set*, e.g. the
          ellipsoid of an :class:`EllipsoidEstimator` fed the same data): redundant when
          :math:`a^\top c + \sqrt{a^\top P a} \le b` (vectorised, O(n^2) per row);
        * ``exact=True``: row :math:`i` is redundant when
          :math:`\max\{a_i^\top x : \text{other rows}\} \le b_i`, one LP per row,
          rows removed one after another (so only one of two duplicates goes).

        Each side of a strip is a half-space of its own; a strip goes when both have gone.

        Parameters
        ----------
        ellipsoid : object with ``center`` and ``shape``, optional
            Must contain the current set (the caller's guarantee; a sanity check that it
            contains the witness point raises ``ValueError`` otherwise).
        exact : bool

        Returns
        -------
        int
            Number of half-spaces removed.
        """
        n, m = self._n, self._m
        c = P = None
        if ellipsoid is not None:
            if not (hasattr(ellipsoid, "center") and hasattr(ellipsoid, "shape")):
                raise ValueError("ellipsoid must have 'center' and 'shape'")
            c = as_vector(ellipsoid.center, "ellipsoid.center", n)
            P = as_matrix(ellipsoid.shape, "ellipsoid.shape", (n, n))
            if self._witness is not None:
                d = self._witness - c
                try:
                    q = float(d @ np.linalg.solve(P, d))
                except np.linalg.LinAlgError:
                    raise ValueError("ellipsoid.shape must be positive definite") from None
                if not q <= 1.0 + 1e-6:
                    raise ValueError("ellipsoid does not contain the feasible set (its witness point is outside)")
        t0 = time.perf_counter()
        A0, b0 = self._A0, self._b0
        phi, lo, hi = self._phi[:m], self._lo[:m].copy(), self._hi[:m].copy()
        keep0 = np.ones(A0.shape[0], dtype=bool)
        L, U = self._outer_lower, self._outer_upper

        def box_max(R):
            return np.maximum(R * L, R * U).sum(axis=1)

        def margin(b, scale):  # b shrunk by a rounding-level amount (inf stays inf)
            with np.errstate(invalid="ignore"):
                return np.where(np.isfinite(b), b - 1e-12 * (np.abs(b) + scale), b)

        # outer box
        s0 = box_max(A0)
        keep0 &= ~(s0 <= margin(b0, np.abs(s0)))
        smax, smin = box_max(phi), -box_max(-phi)
        hi[smax <= margin(hi, np.abs(smax))] = np.inf
        lo[-smin <= margin(-lo, np.abs(smin))] = -np.inf
        if ellipsoid is not None:
            sq0 = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", A0, P, A0), 0.0))
            v0 = A0 @ c + sq0
            keep0 &= ~(v0 <= margin(b0, np.abs(A0 @ c) + sq0))
            sq = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", phi, P, phi), 0.0))
            pc = phi @ c
            hi[pc + sq <= margin(hi, np.abs(pc) + sq)] = np.inf
            lo[-pc + sq <= margin(-lo, np.abs(pc) + sq)] = -np.inf
        results = []
        if exact:
            # half-spaces as (kind, index): kind 0 prior row, 1 upper side, 2 lower side
            rows = [(0, i) for i in np.flatnonzero(keep0)]
            rows += [(1, i) for i in np.flatnonzero(np.isfinite(hi))]
            rows += [(2, i) for i in np.flatnonzero(np.isfinite(lo))]
            nr0, nrm = self._nrm0, self._nrm[:m]

            def assemble():
                up, dn = np.isfinite(hi), np.isfinite(lo)
                A = np.concatenate([A0[keep0] / nr0[keep0, None], phi[up] / nrm[up, None], -phi[dn] / nrm[dn, None]])
                with np.errstate(over="ignore"):
                    b = np.concatenate([b0[keep0] / nr0[keep0], hi[up] / nrm[up], -lo[dn] / nrm[dn]])
                return A, self._clip_to_box(A, b)

            for kind, i in rows:
                if kind == 0:
                    a, bi = A0[i] / nr0[i], b0[i] / nr0[i]
                    keep0[i] = False
                elif kind == 1:
                    a, bi = phi[i] / nrm[i], hi[i] / nrm[i]
                    saved, hi[i] = hi[i], np.inf
                else:
                    a, bi = -phi[i] / nrm[i], -lo[i] / nrm[i]
                    saved, lo[i] = lo[i], -np.inf
                An, bn = assemble()
                res = support_lp(a, An, bn, config.LP_FEASIBILITY_TOL * (1.0 + float(np.abs(bn).max())))
                self.n_solves += len(res.results)
                results.append(res)
                redundant = res.status == "optimal" and res.value <= bi + 1e-9 * (1.0 + abs(bi))
                if not redundant:
                    if kind == 0:
                        keep0[i] = True
                    elif kind == 1:
                        hi[i] = saved
                    else:
                        lo[i] = saved
        before = self.n_constraints
        alive = np.isfinite(lo) | np.isfinite(hi)
        k = int(alive.sum())
        self._phi[:k] = phi[alive]
        nrm_new = self._nrm[:m][alive]
        self._lo[:k], self._hi[:k], self._nrm[:k] = lo[alive], hi[alive], nrm_new
        self._m = k
        self._lp.clear()
        self._A0, self._b0, self._nrm0 = A0[keep0].copy(), b0[keep0].copy(), self._nrm0[keep0].copy()
        removed = before - self.n_constraints
        self.last_solve = _record("prune", t0, results, self.n_constraints, "optimal")
        self.last_solve["removed"] = removed
        return removed

    def __repr__(self):
        return (f"PolytopeEstimator(n_params={self._n}, n_strips={self._m}, "
                f"n_constraints={self.n_constraints}, on_inconsistent={self.on_inconsistent!r})")
