r"""The exact feasible set, recursively: a polytope kept minimal, in facets and vertices.

:class:`ExactPolytopeEstimator` keeps the same set as
:class:`~setmembership.estimators.polytope.PolytopeEstimator` (prior box
:math:`\cap` every strip) but not as the list of all strips: it keeps the
*minimal* description of the current set, its facets and its vertices, and
updates it recursively (E. Walter and H. Piet-Lahanier, "Exact recursive
polyhedral description of the feasible parameter set for bounded-error
models", IEEE Trans. Automatic Control 34(8), 1989).

Each strip :math:`\underline y \le \varphi^\top\theta \le \overline y` is
screened in a numba kernel against the vertices, O(n x vertices) and
allocation-free: with :math:`m = \min_v \varphi^\top v` and
:math:`M = \max_v \varphi^\top v`,

* :math:`\underline y \le m` and :math:`M \le \overline y`: no information;
* :math:`M < \underline y` or :math:`m > \overline y`: inconsistent (empty set);
* otherwise the strip cuts, and only then does one double-description step
  per cutting side replace the vertices beyond it by the points where the
  edges cross it, drop the facets it makes redundant and add its own
  (:mod:`setmembership.kernels.vertex`).

Few strips cut once the set is small (for n = 4 and 1000 random strips
about 6 %), so the mean cost per strip is close to the screen's. The interval
hull and the range of any :math:`\varphi^\top\theta` come from the vertices
without an LP; the Chebyshev (inscribed-ball) centre is one LP over the few
facets.

The number of vertices grows quickly with ``n`` (hundreds at n = 6, thousands
at n = 8). Past ``max_vertices`` (or ``max_facets``) the estimator falls back
to an outer bound: a :class:`~setmembership.ParallelotopeEstimator` started
from the interval hull of the current vertices, which then takes all later
strips. The fall-back is reported by a ``RuntimeWarning`` and by
:attr:`ExactPolytopeEstimator.fallback`; :meth:`ExactPolytopeEstimator.reset`
returns to the exact description.
"""

import math
import warnings

import numpy as np

from ..lp import centre as _centre_lp
from ..kernels import vertex as vk
from .. import config, kernels
from ..lp.highs import row_norms
from .._validation import as_float_array, as_nonnegative_scalar, as_vector
from .parallelotope import (ParallelotopeEstimator, _check_inflation, _check_policy, _drift_arrays, _drift_option,
                            _prior_box, _RecursiveSet)

__all__ = ["ExactPolytopeEstimator"]

_N_COUNTS = 6
_FULL = (vk.FULL_VERTICES, vk.FULL_FACETS)


class ExactPolytopeEstimator(_RecursiveSet):
    r"""Exact recursive set-membership estimator: the feasible polytope in facets and vertices.

    Parameters
    ----------
    prior : Box, or array_like lower bounds
        The prior box (a set with ``lower``/``upper``; or the lower bounds,
        with ``upper``). Its ``2^n`` corners are the first vertices. Another
        set with ``interval_hull()`` (a polytope, an ellipsoid) is replaced by
        its interval hull, a box that contains it: the description is then
        exact for that box, not for the set.
    upper : array_like, optional
        Upper bounds, when ``prior`` is the vector of lower bounds.
    on_inconsistent : {"raise", "status", "reset"}
        What to do when a strip misses the set (as the other estimators).
    inflation : float
        Relative widening of every strip, ``gamma + inflation (|y| + gamma)``
        (default 0: the facets are the data's strips as given; the
        classification tolerance and the widened hull below absorb the
        rounding of data with noise exactly at the bound).
    max_vertices : int
        Complexity cap: more vertices than this switch to the outer-bounding
        parallelotope (see the module notes). The default
        (``config.EXACT_MAX_VERTICES``, 4000) is above what
        random data gave for n <= 7 here (n = 6: at most about 700) and is
        reached at n = 8 (a cut then costs milliseconds).
    max_facets : int
        Cap on the number of facet slots (rounded up to a multiple of 64;
        default ``config.EXACT_MAX_FACETS``).
    drift : float, array_like (n,), Box or Ellipsoid, optional
        For a time-varying parameter: a bound on its change per sample, a box
        :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]` or an ellipsoid
        :math:`\{d : d^\top W^{-1} d \le 1\}` (see :attr:`drift`). Each sample
        is then preceded by the drift step :meth:`predict`.

    Attributes
    ----------
    fallback : dict or None
        ``None`` while the description is exact; after a fall-back,
        ``{"at_strip": k, "reason": ..., "n_vertices": ..., "n_facets": ...}``
        (``k`` strips had been processed).
    n_rebuilds : int
        Drift steps (:meth:`predict`) whose vertices had to be rebuilt because
        the combinatorics changed (see the notes), since construction.
    n_moved_sides, n_refused_refinements : int
        Conservative decisions of the cuts since construction (see the notes):
        sides moved outwards because a vertex was undecided, and Newton steps
        refused on nearly dependent facets.

    Notes
    -----
    **Tolerances.** Vertices are computed in float64 (each new one refined by a
    Newton step on its facets). A side cuts when it is beyond a vertex by
    more than :math:`\tau = 10^{-12}\kappa`,
    :math:`\kappa = |y| + \gamma + \sum_j |\varphi_j|\max_v|v_j|`; a strip is
    inconsistent when it misses every vertex by more than
    :math:`10^{-9}\kappa`. A vertex within :math:`\tau` of a cutting
    hyperplane is classified by the exact sign of :math:`a^\top v - \beta`
    when it is exactly the vertex of its facets (residuals exactly zero,
    error-free sums); otherwise, and when no vertex would stay strictly inside
    (a flat set), the side is moved outwards until every vertex is inside or
    outside by more than :math:`\tau` (:attr:`n_moved_sides`). A side that
    would leave no vertex is not applied (:attr:`Status.UNRESOLVED`). An edge
    crossing the side gives its new vertex at the far end of the crossing's
    rounding uncertainty (outwards), and a Newton step larger than
    :math:`10^{-13}` of the scale is refused (nearly dependent facets;
    :attr:`n_refused_refinements`). So every decision is either certain or
    enlarges the set. :meth:`interval_hull` and :meth:`predict_interval` widen
    the vertices' bounds by :math:`10^{-9}(\max_v |v_j| + \text{width}_j)`
    for the vertices' rounding. When a double-description step
    finds its own result inconsistent (a vertex on fewer than ``n`` facets, a
    facet that should stay but has fewer than ``n`` vertices), that strip is
    applied by qhull instead (:attr:`n_repairs` counts these).

    **Statuses.** ``UPDATED`` (at least one side cut), ``NO_INFORMATION``,
    ``INCONSISTENT``/``RESET`` (policies), ``UNRESOLVED`` (see above).

    **Drift step.** :meth:`predict` moves every facet out by the drift set's
    support along its normal, :math:`b_f \leftarrow b_f + h_D(a_f)`: a sound
    outer bound of the Minkowski sum with the drift set :math:`D`, with no more
    facets than before (the exact sum with a box has up to ``2^n`` times as many
    vertices after each step, and with an ellipsoid is not a polytope). When no
    vertex can meet another facet on the way (every vertex simple and strictly
    inside the facets it is not on, after the move) the vertices move in place
    in a numba kernel, :func:`setmembership.kernels.vertex.vp_shift`
    (O(nv (n^3 + n F))). Otherwise the description is rebuilt
    (:attr:`n_rebuilds` counts these) by the double-description step, in
    numba (:func:`~setmembership.kernels.vertex.vp_rebuild`); qhull's
    half-space intersection only if that fails. Sharp vertices move further
    than the drift (by :math:`h/\sin` of half their angle), so the shifted
    facets alone would be loose where the set is thin; the result is therefore
    also cut by the old interval hull grown by the drift set's bounding box
    (it contains the exact sum too): in the rebuild it is the starting box,
    after an in-place move its ``n`` axis strips are applied as data would be.
    The complexity cap applies as for a cut (the fall-back parallelotope
    starts from the interval hull before the step and takes the step itself).

    Examples
    --------
    >>> import numpy as np
    >>> from setmembership import ExactPolytopeEstimator
    >>> est = ExactPolytopeEstimator.from_box([-1, -1], [1, 1])
    >>> est.update(np.array([1.0, 1.0]), 0.0, 0.5)
    <Status.UPDATED: 0>
    >>> est.n_vertices, est.n_facets
    (6, 6)
    """

    #: The centre the unfalsified controller asks for by default: the Chebyshev
    #: centre, tie-broken towards the parameter in the loop (Tsao and Safonov's choice).
    preferred_centre = "chebyshev"
    #: Centres that the compiled LP solver could not certify and HiGHS computed.
    n_centre_fallbacks = 0

    def __init__(self, prior, upper=None, *, on_inconsistent=config.DEFAULT_ON_INCONSISTENT,
                 inflation=0.0, max_vertices=config.EXACT_MAX_VERTICES,
                 max_facets=config.EXACT_MAX_FACETS, drift=None):
        lower, upper = _prior_box(prior, upper)
        n = lower.shape[0]
        if n > 16:
            raise ValueError(f"the prior box has 2^n corners: n = {n} is beyond this estimator (n <= 16)")
        self._n = n
        self._policy = _check_policy(on_inconsistent)
        self._inflation = _check_inflation(inflation)
        max_vertices = int(max_vertices)
        if max_vertices < (1 << n):
            raise ValueError(f"max_vertices must be at least 2^n = {1 << n} (the prior box's corners)")
        max_facets = int(max_facets)
        if max_facets < 2 * n + 1:
            raise ValueError(f"max_facets must be at least 2n + 1 = {2 * n + 1}")
        self._max_vertices = max_vertices
        self._max_words = -(-max_facets // 64)
        self._lower, self._upper = lower, upper
        self._counts = np.zeros(_N_COUNTS)
        self._drift = _drift_option(drift, n)
        self.n_rebuilds = 0
        self._set_prior()

    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        """Start from the box ``lower <= theta <= upper``; keyword arguments go to the constructor."""
        return cls(lower, upper, **kwargs)

    # ------------------------------------------------------------------ storage
    def _set_prior(self):
        n = self._n
        vcap = min(self._max_vertices, max(64, 4 << n))
        words = min(self._max_words, max(1, -(-(4 * n + 8) // 64)))
        self._alloc(vcap, words)
        self.fallback = None
        self._par = None
        self._n_seen = 0
        self.n_repairs = 0

    def _alloc(self, vcap, words):
        V, inc, meta, A, b, alive, vmax = vk.set_box(self._lower, self._upper, vcap, words)
        self._arrays(V, inc, meta, A, b, alive, vmax)

    def _arrays(self, V, inc, meta, A, b, alive, vmax):
        n = self._n
        vcap, words = inc.shape
        self._V, self._inc, self._meta, self._A, self._b, self._alive, self._vmax = V, inc, meta, A, b, alive, vmax
        self._Vb = np.empty_like(V)
        self._incb = np.empty_like(inc)
        self._s = np.empty(vcap)
        self._idx = np.empty(2 * vcap, dtype=np.int64)
        self._zw = np.empty(words + 64 * words + (64 * words + 2) * (-(-vcap // 64)) + n, dtype=np.uint64)
        self._work = np.empty(n * n + 2 * n + 1)
        self._neg = np.empty(n)

    def _grow(self, code):
        """More room after a FULL code; False when the cap is reached."""
        vcap, words = self._inc.shape
        nv = int(self._meta[0])
        if code == vk.FULL_VERTICES:
            if vcap >= self._max_vertices:
                return False
            vcap = min(self._max_vertices, 2 * vcap)
        else:
            if words >= self._max_words:
                return False
            words = min(self._max_words, 2 * words)
        V = np.zeros((vcap, self._n))
        V[:nv] = self._V[:nv]
        inc = np.zeros((vcap, words), dtype=np.uint64)
        inc[:nv, :self._inc.shape[1]] = self._inc[:nv]
        F = 64 * words
        A = np.zeros((F, self._n))
        A[:self._A.shape[0]] = self._A
        b = np.zeros(F)
        b[:self._b.shape[0]] = self._b
        alive = np.zeros(F, dtype=np.uint8)
        alive[:self._alive.shape[0]] = self._alive
        self._arrays(V, inc, self._meta, A, b, alive, self._vmax)
        return True

    def _enter_fallback(self, code, at_strip, reason=None):
        lower, upper = self._hull()
        reason = reason or ("more vertices than max_vertices" if code == vk.FULL_VERTICES
                            else "more facets than max_facets")
        self.fallback = {"at_strip": int(at_strip), "reason": reason, "n_vertices": self.n_vertices,
                         "n_facets": self.n_facets}
        par = ParallelotopeEstimator.from_box(lower, upper, on_inconsistent=self._policy,
                                              inflation=self._inflation)
        par._counts_array()[:] = self._counts
        self._par = par
        warnings.warn(f"ExactPolytopeEstimator (n = {self._n}): {reason} after {at_strip} strips "
                      f"({self.fallback['n_vertices']} vertices, {self.fallback['n_facets']} facets); "
                      "continuing with an outer-bounding parallelotope (see the attribute 'fallback')",
                      RuntimeWarning, stacklevel=4)

    # ------------------------------------------------------------ kernel glue
    def _kernel_one(self, phi, y, bound):
        return vk.vp_update(self._V, self._inc, self._meta, self._A, self._b, self._alive, self._vmax, phi, y,
                            bound, self._inflation, self._Vb, self._incb, self._s, self._idx, self._zw,
                            self._work, self._neg)

    def _k_one(self, phi, y, bound):
        if self._par is not None:
            return self._par._k_one(phi, y, bound)
        while True:
            code = self._kernel_one(phi, y, bound)
            if code == vk.REPAIR:
                code = self._repair(phi, y, bound)
            if code not in _FULL:
                break
            if not self._grow(code):
                self._enter_fallback(code, self._n_seen)
                return self._par._k_one(phi, y, bound)
        if code != kernels.INCONSISTENT and code != kernels.INVALID_INPUT:
            self._counts[code] += 1
            self._n_seen += 1
        return code

    def _repair(self, phi, y, bound):
        """Apply the strip with qhull (``scipy.spatial.HalfspaceIntersection``) when the kernel's step found itself inconsistent.

        The facets and both (widened) sides of the strip are intersected by qhull
        around an interior point (the Chebyshev centre, one LP); vertices closer
        than the classification tolerance are merged and their incidences joined;
        facets with fewer than ``n`` vertices are dropped. Returns a status code
        (:data:`~setmembership.kernels.UPDATED`, or
        :data:`~setmembership.kernels.UNRESOLVED` when the result would be flat:
        the strip is then not used), or a FULL code.
        """
        from scipy.spatial import HalfspaceIntersection, QhullError

        self.n_repairs += 1
        n = self._n
        mag = float(np.abs(phi) @ self._vmax[:n])
        guard = config.ROUNDING_GUARD * (n + 2) * 2.0 ** -53
        widen = bound + self._inflation * (abs(y) + bound) + guard * mag
        A0, b0 = self.facets
        A = np.vstack([A0, phi, -phi])
        b = np.concatenate([b0, [y + widen, -(y - widen)]])
        nr = row_norms(A)
        ok = nr > 0
        A, b, nr = A[ok], b[ok], nr[ok]
        lo, hi = self._hull()  # the old set's box contains the new one
        inner = self._interior_point(A / nr[:, None], b / nr, self.center, lo, hi)
        scale = abs(y) + widen + mag
        if inner is None or not inner[1] > vk.VERTEX_RTOL * scale / max(float(np.abs(phi).max()), 1e-300):
            return kernels.UNRESOLVED
        try:
            hs = HalfspaceIntersection(np.hstack([A, -b[:, None]]), inner[0])
        except QhullError:
            return kernels.UNRESOLVED
        return self._install(hs.intersections, hs.dual_facets, A, b)

    def _k_rows_drift(self, Phi, y, b, statuses, stop, rps, phase):
        """:meth:`_k_rows` with a drift step before each sample (rows checked by the caller)."""
        m = Phi.shape[0]
        i = 0
        while i < m:
            if (i + phase) % rps == 0:
                code = self._k_predict(self._drift)
                if code == kernels.UNRESOLVED:
                    statuses[i] = code
                    return i
            j = min(m, i + rps - (i + phase) % rps)  # the end of this sample
            r = self._k_rows(Phi[i:j], y[i:j], b[i:j], statuses[i:j], stop)
            if r >= 0:
                return i + r
            i = j
        return -1

    def _k_rows(self, Phi, y, b, statuses, stop):
        if self._par is not None:
            return self._par._k_rows(Phi, y, b, statuses, stop)
        start = 0
        m = Phi.shape[0]
        while start < m:
            r = vk.vp_update_rows(self._V, self._inc, self._meta, self._A, self._b, self._alive, self._vmax,
                                  self._counts, Phi[start:], y[start:], b[start:], self._inflation, stop,
                                  statuses[start:], self._Vb, self._incb, self._s, self._idx, self._zw,
                                  self._work, self._neg)
            if r < 0:
                self._n_seen += m - start
                return -1
            row = start + r
            code = statuses[row]
            if code == vk.REPAIR:
                self._n_seen += r
                code = self._repair(np.ascontiguousarray(Phi[row]), float(y[row]), float(b[row]))
                if code not in _FULL:
                    statuses[row] = code
                    self._counts[code] += 1
                    self._n_seen += 1
                    start = row + 1
                    continue
                self._n_seen -= r
            if code not in _FULL:
                if code != kernels.INVALID_INPUT:
                    self._n_seen += r
                return row
            self._n_seen += r
            start = row
            if not self._grow(code):
                self._enter_fallback(code, self._n_seen)
                rest = self._par._k_rows(Phi[start:], y[start:], b[start:], statuses[start:], stop)
                return -1 if rest < 0 else start + rest
        return -1

    def _counts_array(self):
        return self._counts if self._par is None else self._par._counts_array()

    def _snapshot(self):
        return self.copy()

    def _restore(self, snap):
        self.__dict__.update(snap.__dict__)

    # -------------------------------------------------------------- the set
    def reset(self):
        """Back to the prior box and to the exact description (all data discarded; counts kept)."""
        counts = self._counts_array().copy()
        self._set_prior()
        self._counts = counts

    def copy(self):
        """An independent copy (settings, state, counts, fall-back)."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        nv = int(self._meta[0])
        V, inc = self._V.copy(), self._inc.copy()
        new._arrays(V, inc, self._meta.copy(), self._A.copy(), self._b.copy(), self._alive.copy(),
                    self._vmax.copy())
        new._counts = self._counts.copy()
        new._par = None if self._par is None else self._par.copy()
        new.fallback = None if self.fallback is None else dict(self.fallback)
        del nv
        return new

    def __getstate__(self):
        nv = int(self._meta[0])
        d = {k: v for k, v in self.__dict__.items()
             if k not in ("_V", "_inc", "_Vb", "_incb", "_s", "_idx", "_zw", "_work", "_neg")}
        d["_V"] = self._V[:nv].copy()
        d["_inc"] = self._inc[:nv].copy()
        d["_vcap"] = self._V.shape[0]
        return d

    def __setstate__(self, d):
        d = dict(d)
        Vs, incs, vcap = d.pop("_V"), d.pop("_inc"), d.pop("_vcap")
        if d["_meta"].shape[0] < 3:  # pickled before the counters of the conservative steps
            d["_meta"] = np.concatenate([d["_meta"], np.zeros(3 - d["_meta"].shape[0], np.int64)])
        self.__dict__.update(d)
        V = np.zeros((vcap, self._n))
        V[:Vs.shape[0]] = Vs
        inc = np.zeros((vcap, incs.shape[1]), dtype=np.uint64)
        inc[:incs.shape[0]] = incs
        self._arrays(V, inc, self._meta, self._A, self._b, self._alive, self._vmax)

    @property
    def is_exact(self):
        """Whether the set is the exact description (False after a fall-back)."""
        return self._par is None

    @property
    def outer_bound(self):
        """The parallelotope that took over after a fall-back, else ``None``."""
        return self._par

    @property
    def n_moved_sides(self):
        """Cutting sides moved outwards because a vertex was within the classification tolerance (see the notes)."""
        return int(self._meta[1])

    @property
    def n_refused_refinements(self):
        """New vertices whose Newton refinement was refused (nearly dependent facets; see the notes)."""
        return int(self._meta[2])

    @property
    def n_vertices(self):
        """Number of vertices of the current polytope."""
        return int(self._meta[0])

    @property
    def n_facets(self):
        """Number of facets of the current polytope (its minimal description)."""
        return int(self._alive.sum())

    @property
    def vertices(self):
        """The vertices, shape ``(n_vertices, n)`` (a copy)."""
        return self._V[:int(self._meta[0])].copy()

    @property
    def facets(self):
        """``(A, b)``: the facets, the set is ``{A theta <= b}`` (copies; the prior box's and the strips' sides)."""
        if self._par is not None:
            return self._par.halfspaces()
        keep = self._alive.astype(bool)
        return self._A[keep].copy(), self._b[keep].copy()

    def halfspaces(self):
        """``(A, b)`` of the current set (the facets, or the parallelotope's ``2n`` faces after a fall-back)."""
        return self.facets

    @property
    def nbytes(self):
        """Bytes of the arrays holding the state (vertices, incidence, facets, scratch)."""
        return sum(a.nbytes for a in (self._V, self._inc, self._A, self._b, self._alive, self._Vb, self._incb,
                                      self._s, self._idx, self._zw, self._work, self._neg, self._vmax))

    def _hull(self):
        V = self._V[:int(self._meta[0])]
        lo, hi = V.min(axis=0), V.max(axis=0)
        pad = vk.HULL_RTOL * (np.maximum(np.abs(lo), np.abs(hi)) + (hi - lo))
        return lo - pad, hi + pad

    def interval_hull(self):
        """Per-axis bounds ``(lower, upper)`` from the vertices (no LP), widened by the vertices' tolerance."""
        if self._par is not None:
            return self._par.interval_hull()
        return self._hull()

    def _range_along(self, phi):
        if self._par is not None:
            return self._par._range_along(phi)
        lo, hi = vk.screen(self._V, int(self._meta[0]), np.ascontiguousarray(phi, dtype=float))
        pad = vk.HULL_RTOL * float(np.abs(phi) @ self._vmax[:self._n])
        return float(lo - pad), float(hi + pad)

    @property
    def center(self):
        """The mean of the vertices: a point of the set, cheap (O(n x vertices)); a new array."""
        if self._par is not None:
            return self._par.center
        return self._V[:int(self._meta[0])].mean(axis=0)

    def chebyshev_center(self, reference=None):
        r"""Centre and radius of the largest inscribed ball: an LP over the facets.

        Ties are broken towards ``reference`` (L1 norm; default :attr:`center`),
        as :meth:`setmembership.PolytopeEstimator.chebyshev_center` does. With
        unit rows :math:`\hat a_i = a_i/\lVert a_i\rVert`, stage 1 is

        .. math:: r^* = \max_{x, r}\; r \quad\text{s.t.}\quad \hat a_i^\top x + r \le \hat b_i,

        solved around :attr:`center`; when its optimum is unique (strict
        complementarity) it is the answer. Otherwise stage 2 picks, among the
        points with :math:`r \ge r^* - \text{LP\_TIE\_RTOL}\,|r^*|`, the one
        closest to ``reference`` in the L1 norm. Both stages are solved in one
        compiled call by the incremental LP's bounded simplex
        (:func:`setmembership.lp.centre.tiebroken_centre`, the vertices' padded
        interval hull as the box), whose every answer carries a certificate
        (primal and dual feasibility, duality gap) and a decided uniqueness;
        without one, HiGHS solves the same LPs (:attr:`n_centre_fallbacks`
        counts these calls).

        Parameters
        ----------
        reference : array_like, shape (n,), optional

        Returns
        -------
        center : ndarray (n,)
        radius : float
        """
        if self._par is not None:
            return self._par.chebyshev_center(reference)
        A, b = self.facets
        x0 = self.center
        ref = x0 if reference is None else as_vector(reference, "reference", self._n)
        nr = row_norms(A)
        lo, hi = self._hull()
        pad = 1e-3 * (hi - lo) + 1e-9 * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
        small = _centre_lp.tiebroken_centre(A / nr[:, None], b / nr, x0, lo - pad, hi + pad, ref)
        if small is not None:
            return small
        self.n_centre_fallbacks += 1
        fast = self._unique_chebyshev(A, b)
        if fast is not None:
            return fast
        return self._chebyshev_of(A, b, ref, small_lp=False)

    def _unique_chebyshev(self, A, b):
        """One LP (HiGHS dual simplex, no presolve), recentred at :attr:`center`; ``None`` unless the optimum is unique.

        The optimum is unique when ``n + 1`` rows with linearly independent
        ``[a_i / |a_i|, 1]`` carry positive multipliers (strict complementarity);
        then no tie-break is needed and the second LP is saved.
        """
        from ..lp.highs import unique_chebyshev_lp

        return unique_chebyshev_lp(A, b, self.center)

    def contains(self, theta, tol=config.CONTAINS_TOL):
        r"""Whether ``theta`` satisfies every facet, :math:`a^\top x - b \le \text{tol}\max(\|a\|, |b|, |a|^\top|x|)`.

        Parameters
        ----------
        theta : array_like, shape (n,)
        tol : float
        """
        if self._par is not None:
            return self._par.contains(theta, tol)
        x = as_vector(theta, "theta", self._n)
        tol = as_nonnegative_scalar(tol, "tol")
        A, b = self.facets
        scale = np.maximum.reduce([row_norms(A), np.abs(b), np.abs(A) @ np.abs(x)])
        return bool((A @ x - b <= tol * scale).all())

    def polytope(self):
        """The set as a :class:`~setmembership.sets.Polytope` (its facets)."""
        from ..sets import Polytope

        return Polytope(*self.facets)

    def volume(self):
        """Volume, from the vertices (qhull's convex hull); 0 for a flat set."""
        if self._par is not None:
            return self._par.volume()
        if self._n == 1:
            lo, hi = self._hull()
            return float(hi[0] - lo[0])
        from scipy.spatial import ConvexHull, QhullError

        try:
            return float(ConvexHull(self.vertices).volume)
        except QhullError:
            return 0.0

    def log_volume(self):
        """Natural logarithm of :meth:`volume` (``-inf`` for a flat set)."""
        v = self.volume()
        return math.log(v) if v > 0 else -math.inf

    def __repr__(self):
        mode = "exact" if self._par is None else "fallback: parallelotope"
        return (f"ExactPolytopeEstimator(n_params={self._n}, n_vertices={self.n_vertices}, "
                f"n_facets={self.n_facets}, {mode})")


    # ------------------------------------------------------------- drift step

    def _k_predict(self, ds):
        """The drift step on the state: facets shifted, vertices moved (or rebuilt by qhull); a status code."""
        if self._par is not None:
            return self._par._k_predict(ds)
        kind, delta, W = _drift_arrays(ds, self._n)
        # the old interval hull grown by the drift set's bounding box contains the exact sum too:
        # it trims what the shifted facets leave at sharp vertices (see _clip_to_box)
        lower, upper = self._hull()
        dbar = ds.box()
        lower, upper = lower - dbar, upper + dbar
        bnew = np.empty_like(self._b)
        code = vk.vp_shift(self._V, self._inc, self._meta, self._A, self._b, self._alive, self._vmax, kind, delta,
                           W, bnew, self._Vb, self._work, self._neg)
        if code != vk.REPAIR:
            if code == kernels.UPDATED:
                self._clip_to_box(lower, upper)
            return code
        self.n_rebuilds += 1
        code = self._rebuild_dd(bnew, lower, upper)
        if code == kernels.UPDATED:
            return code
        keep = self._alive.astype(bool)
        eye = np.eye(self._n)
        A = np.vstack([self._A[keep], eye, -eye])
        b = np.concatenate([bnew[keep], upper, -lower])
        while True:
            code = self._rebuild(A, b)
            if code not in _FULL:
                break
            if not self._grow(code):
                # the old (unshifted) description is intact: the parallelotope starts from its
                # interval hull and takes the drift step itself
                self._enter_fallback(code, self._n_seen)
                return self._par._k_predict(ds)
        if code == kernels.UNRESOLVED:
            self._enter_fallback(code, self._n_seen, reason="the drift step could not rebuild the vertices")
            return self._par._k_predict(ds)
        return code

    def _clip_to_box(self, lower, upper):
        """Cut the shifted set by the box ``[lower, upper]``, which contains the exact sum (not counted as data).

        Shifting every facet by the drift set's support is sound but loose where
        facets meet at a sharp angle: a thin set grows along its long vertices
        far beyond the sum. The old interval hull grown by the drift set's
        bounding box also contains the sum (``x + d`` with ``x`` in the old set
        and ``d`` in the drift set), so each of its ``n`` axis strips is applied
        as a strip of data would be (a cut only where it removes something). A
        strip that cannot be applied (no room, or unresolved) is left out: the
        set without it is still sound.
        """
        n = self._n
        phi = np.zeros(n)
        for j in range(n):
            phi[:] = 0.0
            phi[j] = 1.0
            y, half = 0.5 * lower[j] + 0.5 * upper[j], 0.5 * upper[j] - 0.5 * lower[j]
            if not (half > 0.0 and np.isfinite(y) and np.isfinite(half)):
                continue
            while True:
                code = self._kernel_one(phi, y, half)
                if code == vk.REPAIR:
                    code = self._repair(phi, y, half)
                if code not in _FULL or not self._grow(code):
                    break

    def _rebuild_dd(self, bnew, lower, upper):
        """The shifted polytope within the box ``[lower, upper]`` by double description (numba); a status code.

        The box (the old interval hull grown by the drift set's bounding box)
        contains the exact sum; :func:`~setmembership.kernels.vertex.vp_rebuild`
        cuts it by every shifted facet. ``REPAIR`` (or a FULL code): not done,
        the state unchanged.
        """
        V, inc = np.zeros_like(self._V), np.zeros_like(self._inc)
        A, b, alive = np.zeros_like(self._A), np.zeros_like(self._b), np.zeros_like(self._alive)
        meta, vmax = self._meta.copy(), np.empty_like(self._vmax)
        code = vk.vp_rebuild(V, inc, meta, A, b, alive, vmax, self._A, bnew, self._alive, lower, upper, self._Vb,
                             self._incb, self._s, self._idx, self._zw, self._work)
        if code == kernels.UPDATED:
            self._V[:], self._inc[:], self._A[:], self._b[:], self._alive[:] = V, inc, A, b, alive
            self._meta[:], self._vmax[:] = meta, vmax
        return code

    def _rebuild(self, A, b):
        """The vertices and facets of ``{A x <= b}`` by qhull around its Chebyshev centre (as :meth:`_repair`)."""
        from scipy.spatial import HalfspaceIntersection, QhullError

        n = self._n
        if n == 1:
            a = A[:, 0]
            up, dn = np.flatnonzero(a > 0), np.flatnonzero(a < 0)
            if up.size == 0 or dn.size == 0:
                return kernels.UNRESOLVED
            iu, idn = up[np.argmin(b[up] / a[up])], dn[np.argmax(b[dn] / a[dn])]
            hi, lo = b[iu] / a[iu], b[idn] / a[idn]
            if not lo < hi:
                return kernels.UNRESOLVED
            return self._install(np.array([[lo], [hi]]), [[int(idn)], [int(iu)]], A, b)
        nr = row_norms(A)
        scale = float(np.abs(b / nr).max()) + float(self._vmax[:n].max())
        # interior point: the mean of the old vertices is inside the old set, which the shifted one
        # contains; the Chebyshev LP only when it is too close to a facet for qhull
        x0 = self._V[:int(self._meta[0])].mean(axis=0)
        if not float(((b - A @ x0) / nr).min()) > 1e-6 * scale:
            # the box rows [lower, upper] are the last 2n rows of A x <= b (see _k_predict)
            inner = self._interior_point(A / nr[:, None], b / nr, x0, -b[-n:], b[-2 * n:-n])
            if inner is None or not inner[1] > vk.VERTEX_RTOL * scale:
                return kernels.UNRESOLVED
            x0 = inner[0]
        try:
            hs = HalfspaceIntersection(np.hstack([A, -b[:, None]]), x0)
        except QhullError:
            return kernels.UNRESOLVED
        return self._install(hs.intersections, hs.dual_facets, A, b)

    @staticmethod
    def _interior_point(An, bn, x0, lo, hi):
        """A point deep inside ``{An x <= bn}`` (unit rows) for qhull, and its radius; ``None`` if none was found.

        The Chebyshev centre by :func:`setmembership.lp.centre.tiebroken_centre` in the
        box ``[lo, hi]`` (padded; it must contain the set), the tie-break towards ``x0``
        when the centre is not unique; HiGHS (``lp.highs.chebyshev_lp``) when that has no
        certificate (counted in ``lp.centre.counters``).
        """
        from ..lp.highs import chebyshev_lp

        pad = 1e-3 * (hi - lo) + 1e-9 * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
        if np.isfinite(lo).all() and np.isfinite(hi).all() and (lo <= hi).all():
            out = _centre_lp.tiebroken_centre(An, bn, x0, lo - pad, hi + pad, x0)
            if out is not None:
                return out
        res = chebyshev_lp(An, bn)
        if res.status != "optimal":
            return None
        return res.x, float(res.value)

    def _install(self, pts, dual, A, b):
        """Make the qhull result the state: points ``pts`` on the halfspaces ``dual`` (indices into ``A x <= b``).

        Points closer than the classification tolerance are merged, incidences
        completed geometrically, facets with fewer than ``n`` vertices dropped.
        Returns :data:`~setmembership.kernels.UPDATED` or a FULL code (nothing written).
        """
        n = self._n
        # merge points closer than the tolerance, joining their incidences
        tolp = vk.VERTEX_RTOL * (1.0 + np.abs(pts).max(axis=0))
        verts, incs = [], []
        for p, fac in zip(pts, dual):
            for i, q in enumerate(verts):
                if (np.abs(p - q) <= tolp).all():
                    incs[i] |= set(fac)
                    break
            else:
                verts.append(p)
                incs.append(set(fac))
        # incidence completed geometrically, then facets with >= n vertices kept
        V = np.array(verts)
        slack = np.abs(V @ A.T - b) <= vk.VERTEX_RTOL * (np.abs(b) + np.abs(V) @ np.abs(A).T)
        for i in range(len(verts)):
            incs[i] |= set(np.flatnonzero(slack[i]).tolist())
        cnt = np.zeros(A.shape[0], dtype=int)
        for fac in incs:
            for f in fac:
                cnt[f] += 1
        keep = np.flatnonzero(cnt >= n)
        nv = V.shape[0]
        vcap, words = self._inc.shape
        if nv > vcap:
            return vk.FULL_VERTICES
        if keep.size > 64 * words:
            return vk.FULL_FACETS
        slot = {int(f): k for k, f in enumerate(keep)}
        self._V[:nv] = V
        self._inc[:] = 0
        for i, fac in enumerate(incs):
            for f in fac:
                k = slot.get(int(f))
                if k is not None:
                    self._inc[i, k >> 6] |= np.uint64(1) << np.uint64(k & 63)
        self._A[:] = 0.0
        self._b[:] = 0.0
        self._alive[:] = 0
        self._A[:keep.size] = A[keep]
        self._b[:keep.size] = b[keep]
        self._alive[:keep.size] = 1
        self._meta[0] = nv
        self._vmax[:] = np.concatenate([np.abs(V).max(axis=0), V.min(axis=0), V.max(axis=0)])
        return kernels.UPDATED


del as_float_array
