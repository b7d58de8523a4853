r"""The polyhedron :math:`\{x : A x \le b\}` (:class:`Polytope`), computed with HiGHS and Qhull."""

import math
import warnings

import numpy as np

from .. import config
from ..lp.highs import chebyshev_lp, convex_hull, halfspace_intersection, row_normalise, support_or_relax
from .._validation import as_matrix, as_vector
from ._common import _frozen, _as_points, _as_tol, _as_num, _as_dims, _require_2d, _array_text, _monotone_chain, _polygon_halfspaces, _closed_polygon_boundary, _box_bounds

__all__ = ["Polytope"]


class Polytope:
    r"""The polyhedron :math:`Q = \{x \in \mathbb{R}^n : A x \le b\}`.

    It may be empty or unbounded; methods say what they return then.

    Parameters
    ----------
    A : array_like, shape (m, n)
        Constraint normals as rows, ``m >= 1``. Zero rows are allowed
        (:math:`0 \le b_i` is vacuous when :math:`b_i \ge 0` and makes the set
        empty otherwise).
    b : array_like, shape (m,)
        Right-hand sides.

    Raises
    ------
    ValueError
        Naming ``A`` or ``b``: non-finite values, wrong shapes, no rows.

    Notes
    -----
    Linear programs are solved by HiGHS (``scipy.optimize.linprog(method="highs")``)
    on the row-normalised system :math:`\hat a_i = a_i/\lVert a_i\rVert_2`,
    :math:`\hat b_i = b_i/\lVert a_i\rVert_2` (zero rows left out; norms
    computed without underflow, so a tiny row is still a row; a row whose
    :math:`\hat b_i` overflows is vacuous for :math:`+\infty` and empties the
    set for :math:`-\infty`), with feasibility tolerances
    ``config.LP_SOLVER_TOL``. An "infeasible" from HiGHS on a polytope that
    :meth:`is_empty` finds non-empty is retried with scaled variables (see
    :meth:`support`).
    """

    __slots__ = ("_A", "_b", "_An", "_bn", "_zero_infeasible", "_cheb")

    def __init__(self, A, b):
        A = as_matrix(A, "A")
        m, n = A.shape
        if m < 1:
            raise ValueError("A must have at least one row")
        if n < 1:
            raise ValueError("A must have at least one column")
        b = as_vector(b, "b", m)
        self._A = _frozen(A)
        self._b = _frozen(b)
        # norms without underflow: a tiny row is still a row
        An, bn, nz = row_normalise(A, b)
        # a tiny row whose b/|a| overflows: +inf is vacuous, -inf empties the set
        keep = np.isfinite(bn)
        self._An = _frozen(An[keep])
        self._bn = _frozen(bn[keep])
        self._zero_infeasible = bool((b[~nz] < 0).any() or (bn == -np.inf).any())
        self._cheb = None

    # -- construction -------------------------------------------------------
    @classmethod
    def from_box(cls, lower, upper):
        r"""The box :math:`\{l \le x \le u\}` as a polytope (see :meth:`Box.as_polytope`).

        Parameters
        ----------
        lower, upper : array_like, shape (n,)

        Returns
        -------
        Polytope
        """
        lo, hi = _box_bounds(lower, upper)
        n = lo.shape[0]
        return cls(np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([hi, -lo]))

    def intersect(self, other):
        r"""Intersection with another polytope or box: the rows stacked.

        .. math:: Q \cap Q' = \left\{x : \begin{bmatrix}A\\A'\end{bmatrix} x
                  \le \begin{bmatrix}b\\b'\end{bmatrix}\right\}.

        No redundancy is removed.

        Parameters
        ----------
        other : Polytope or Box
            Of the same dimension.

        Returns
        -------
        Polytope
        """
        if not isinstance(other, Polytope) and hasattr(other, "as_polytope"):  # a Box
            other = other.as_polytope()
        if not isinstance(other, Polytope):
            raise ValueError(f"other must be a Polytope or Box, got {type(other).__name__}")
        if other.n != self.n:
            raise ValueError(f"other must have dimension {self.n}, got {other.n}")
        return Polytope(np.vstack([self._A, other._A]), np.concatenate([self._b, other._b]))

    # -- attributes ---------------------------------------------------------
    @property
    def A(self):
        """Constraint matrix, read-only array (m, n)."""
        return self._A

    @property
    def b(self):
        """Right-hand sides, read-only array (m,)."""
        return self._b

    @property
    def n(self):
        """Dimension of the space."""
        return self._A.shape[1]

    @property
    def n_constraints(self):
        """Number of rows ``m``."""
        return self._A.shape[0]

    # -- LP based queries ---------------------------------------------------
    def chebyshev_ball(self):
        r"""Centre and radius of the largest inscribed Euclidean ball.

        Solves the LP (HiGHS) over :math:`(x, r)` with :math:`r` free,

        .. math:: \max r \quad \text{s.t.}\quad \hat a_i^\top x + r \le \hat b_i,

        i.e. :math:`r^\star = \max_x \min_i (\hat b_i - \hat a_i^\top x)`, the
        largest :math:`r` with the ball :math:`\{\lVert y - x\rVert \le r\}`
        inside :math:`Q`. This is the LP "Chebyshev centre" (largest *inscribed*
        ball), not the estimation-theoretic one (centre of the smallest
        enclosing ball).

        Returns
        -------
        center : ndarray, shape (n,)
            A maximiser :math:`x^\star` (not unique in general; whatever HiGHS
            returns).
        radius : float
            :math:`r^\star`, evaluated at ``center`` on the normalised rows,
            :math:`\min_i(\hat b_i - \hat a_i^\top x^\star)` (so the ball of that
            radius around ``center`` is inscribed up to rounding). ``0`` (up to
            solver tolerance) for a flat, non-empty polytope; **negative** for an empty one (then ``center``
            minimises the largest normalised violation
            :math:`\max_i(\hat a_i^\top x - \hat b_i)`); ``-inf`` when a zero row
            has a negative right-hand side; ``+inf`` when the polytope contains
            arbitrarily large balls (``center`` is then some feasible point).

        Notes
        -----
        When HiGHS gives a negative radius or fails, the LP is solved again
        with the variables scaled by powers of two (Jacobi scaling, rows
        re-normalised) and the centre with the larger evaluated radius is kept:
        on thin polytopes with badly scaled columns HiGHS reports radii of
        about ``-1e-10`` for sets that have points.
        """
        if self._cheb is None:
            self._cheb = self._solve_chebyshev()
        c, r = self._cheb
        return c.copy(), r

    def _solve_chebyshev(self):
        n = self.n
        An, bn = self._An, self._bn
        if An.shape[0] == 0:
            r = -math.inf if self._zero_infeasible else math.inf
            return _frozen(np.zeros(n)), r
        res = chebyshev_lp(An, bn)
        if res.status == "optimal":
            center, r = res.x, res.value
        elif res.status == "unbounded":
            x = self._support_lp(np.zeros(n), relax=False)[1]
            center, r = (x if x is not None else np.zeros(n)), math.inf
        else:
            raise RuntimeError(f"Chebyshev-ball LP failed: {res.message}")
        if self._zero_infeasible:
            r = -math.inf
        return _frozen(center), r

    def _empty_tol(self):
        return config.LP_FEASIBILITY_TOL * (max(1.0, float(np.abs(self._bn).max())) if self._bn.size else 1.0)

    def is_empty(self, tol=config.LP_FEASIBILITY_TOL):
        r"""Whether the polytope has no point.

        Empty when the Chebyshev radius (see :meth:`chebyshev_ball`) satisfies
        :math:`r^\star < -\mathrm{tol}\cdot\max(1, \max_i|\hat b_i|)`; a flat
        (lower-dimensional) polytope is *not* empty.

        Parameters
        ----------
        tol : float, optional
            Non-negative slack in normalised distance units (default
            ``config.LP_FEASIBILITY_TOL``).

        Returns
        -------
        bool
        """
        t = _as_tol(tol)
        _, r = self.chebyshev_ball()
        scale = max(1.0, float(np.abs(self._bn).max())) if self._bn.size else 1.0
        return bool(r < -t * scale)

    def contains(self, x, tol=config.CONTAINS_TOL):
        r"""Whether points satisfy all constraints.

        A point is inside when, for every row :math:`i`,

        .. math::
            a_i^\top x - b_i \le \mathrm{tol}\cdot
            \max\Bigl(\lVert a_i\rVert_2,\ |b_i|,\ \textstyle\sum_j |a_{ij} x_j|\Bigr),

        i.e. a slack of ``tol`` in distance units for a problem of unit scale,
        and relative to the size of the terms (their rounding error) when they
        are large.

        Parameters
        ----------
        x : array_like, shape (n,) or (k, n)
            One point, or ``k`` points as rows.
        tol : float, optional
            Non-negative slack (default ``config.CONTAINS_TOL``).

        Returns
        -------
        bool or ndarray of bool, shape (k,)
        """
        X, single = _as_points(x, "x", self.n)
        t = _as_tol(tol)
        A, b = self._A, self._b
        viol = X @ A.T - b
        scale = np.maximum(np.maximum(np.linalg.norm(A, axis=1), np.abs(b)), np.abs(X) @ np.abs(A).T)
        inside = (viol <= t * scale).all(axis=1)
        return bool(inside[0]) if single else inside

    def support(self, direction):
        r"""Support function :math:`h(d) = \max\{d^\top x : A x \le b\}`, one LP each.

        Parameters
        ----------
        direction : array_like, shape (n,) or (k, n)

        Returns
        -------
        float or ndarray, shape (k,)
            ``+inf`` where the polytope is unbounded in direction ``d``,
            ``-inf`` (every direction) when it is empty, exactly when
            :meth:`is_empty` is true.

        Notes
        -----
        HiGHS' "infeasible" is not taken as final: the LP is solved again with
        scaled variables, and if HiGHS still refuses while :meth:`is_empty` is
        false (a polytope thinner than the solver's tolerance), the support of
        the polytope relaxed by about the emptiness tolerance is returned (an
        upper bound). A maximiser is accepted when it violates no normalised
        row by more than ``config.LP_FEASIBILITY_TOL * max(1, max|b_hat|)``.
        """
        D, single = _as_points(direction, "direction", self.n)
        h = np.array([self._support_one(d)[0] for d in D])
        return float(h[0]) if single else h

    def _support_one(self, d):
        if self._zero_infeasible:
            return -math.inf, None
        if self._An.shape[0] == 0:
            return (0.0, np.zeros(self.n)) if not d.any() else (math.inf, None)
        return self._support_lp(d)

    def _support_lp(self, d, relax=True):
        """``(h(d), maximiser)``: ``(+inf, None)`` unbounded, ``(-inf, None)`` empty."""
        res, _ = self._support_result(d, relax)
        if res.status == "optimal":
            return res.value + 0.0, res.x
        if res.status == "unbounded":
            return math.inf, None
        if res.status == "infeasible":
            return -math.inf, None
        raise RuntimeError(f"support LP failed: {res.message}")

    def _support_result(self, d, relax=True):
        """``(LPResult, delta)`` of ``max d'x``; ``delta > 0`` when solved on the relaxed set.

        HiGHS' "infeasible" is final only when :meth:`is_empty` agrees; otherwise
        (a thin, badly scaled set) the support is taken over the set relaxed by
        about the emptiness tolerance (see ``lp.highs.support_or_relax``).
        """
        tol = self._empty_tol()

        def cheb():
            if not relax or self.is_empty():
                return None
            return self.chebyshev_ball()[1]

        return support_or_relax(d, self._An, self._bn, tol, cheb)

    def support_point(self, direction):
        r"""A maximiser of :math:`d^\top x` over the polytope (a vertex when HiGHS returns one).

        Parameters
        ----------
        direction : array_like, shape (n,)

        Returns
        -------
        ndarray, shape (n,)

        Raises
        ------
        ValueError
            If the polytope is empty or unbounded in that direction.
        """
        d = as_vector(direction, "direction", self.n)
        h, x = self._support_one(d)
        if x is None:
            what = "empty" if h == -math.inf else "unbounded in this direction"
            raise ValueError(f"polytope is {what}; no support point")
        return x

    def interval_hull(self):
        r"""Tightest axis-aligned box: :math:`u_i = h(e_i)`, :math:`l_i = -h(-e_i)` (2n LPs), certified.

        Each bound is the LP dual bound rather than the LP value: with the
        multipliers :math:`\lambda \ge 0` of the LP for direction :math:`d`
        and the residual :math:`\rho = \hat A^\top\lambda - d`, every point of
        the polytope satisfies :math:`d^\top x \le \lambda^\top \hat b -
        \rho^\top x`. The last term is bounded over a box :math:`B` around the
        LP values; when every bound so obtained lies inside :math:`B` (and
        :math:`\lVert\rho\rVert_1 < 1/2`) the polytope lies in :math:`B`, so
        the bounds hold for every point, not only up to the solver's
        tolerance. Thin or badly scaled polytopes are handled as in
        :meth:`support` (scaled retry; support over the set relaxed by about
        the emptiness tolerance when HiGHS calls a non-empty set infeasible).
        Should the certificate not close (a partly unbounded polytope, or a
        large residual), the LP values are returned.

        Returns
        -------
        lower, upper : ndarray, shape (n,)
            ``-inf``/``+inf`` entries where the polytope is unbounded; for an
            empty polytope (exactly when :meth:`is_empty` is true)
            ``lower = +inf`` and ``upper = -inf`` (the empty interval,
            consistent with :math:`h \equiv -\infty`). For a polytope that is
            empty by less than the emptiness tolerance (a degenerate one) the
            two bounds of a coordinate may cross; they are then returned in
            order (``lower <= upper``).
        """
        n = self.n
        if self._zero_infeasible or self.is_empty():
            return np.full(n, math.inf), np.full(n, -math.inf)
        if self._An.shape[0] == 0:
            return np.full(n, -math.inf), np.full(n, math.inf)
        eye = np.eye(n)
        dirs = np.vstack([eye, -eye])
        sols = [self._support_result(d) for d in dirs]
        vals = np.array([r.value if r.status in ("optimal", "unbounded") else -math.inf for r, _ in sols])
        if (vals == -math.inf).any():  # not for a non-empty set; keep the contract if it happens
            return np.full(n, math.inf), np.full(n, -math.inf)
        h = self._certify(dirs, sols, vals)
        upper, lower = h[:n], -h[n:]
        lower, upper = np.minimum(lower, upper), np.maximum(lower, upper)
        return lower + 0.0, upper + 0.0  # + 0.0 turns -0.0 into 0.0

    def _certify(self, dirs, sols, vals):
        """Dual bounds of the support LPs in ``dirs``, or the LP values where they do not close."""
        n = self.n
        An, bn = self._An, self._bn
        eps = np.finfo(float).eps
        lam = [r.lam for r, _ in sols]
        if (vals == math.inf).any() or any(x is None for x in lam):
            return vals
        rhos = [An.T @ lm - d for lm, d in zip(lam, dirs)]
        if max(float(np.abs(r).sum()) for r in rhos) >= 0.5:
            return vals
        base = np.array([float(lm @ (bn + delta)) for lm, (_, delta) in zip(lam, sols)])
        err = np.array([8 * eps * float(np.abs(lm) @ (np.abs(bn) + delta)) for lm, (_, delta) in zip(lam, sols)])
        upper, lower = vals[:n].copy(), -vals[n:]
        for _ in range(60):  # a contraction (|rho|_1 < 1/2): the box settles within a few rounds
            L, U = np.minimum(lower, upper), np.maximum(lower, upper)
            big = np.maximum(np.abs(L), np.abs(U))
            cert = np.array([b + np.maximum(-r * L, -r * U).sum() + e + 8 * eps * (abs(b) + np.abs(r) @ big)
                             for b, r, e in zip(base, rhos, err)])
            cu, cl = cert[:n], -cert[n:]
            if (cu <= U).all() and (cl >= L).all():
                # every x of the polytope has excess t outside [L, U] with t <= |rho|_1 t, so t = 0
                return cert
            # enlarge the box past the bounds found (by the same amount again) and check again
            upper = np.maximum(U, cu + (cu - U).clip(0.0) + 4 * eps * np.abs(cu))
            lower = np.minimum(L, cl - (L - cl).clip(0.0) - 4 * eps * np.abs(cl))
        return vals

    # -- exact low-dimensional geometry ------------------------------------
    def _check_exact_dim(self, what):
        if self.n > config.POLYTOPE_VOLUME_MAX_DIM:
            raise ValueError(
                f"Polytope.{what}() enumerates vertices and is limited to dimension "
                f"<= config.POLYTOPE_VOLUME_MAX_DIM = {config.POLYTOPE_VOLUME_MAX_DIM}; "
                f"this polytope has n={self.n}"
            )

    def _full_dim_status(self):
        """``("empty" | "unbounded" | "flat" | "full", center, lower, upper)``."""
        center, r = self.chebyshev_ball()
        if self.is_empty():
            return "empty", center, None, None
        if r == math.inf:
            return "unbounded", center, None, None
        lower, upper = self.interval_hull()
        if not (np.isfinite(lower).all() and np.isfinite(upper).all()):
            return "unbounded", center, lower, upper
        width = float((upper - lower).max())
        if r <= config.POLYTOPE_DEGENERATE_RTOL * width or width <= 0.0:
            return "flat", center, lower, upper
        return "full", center, lower, upper

    def vertices(self):
        r"""Vertices of a bounded, full-dimensional polytope, in low dimension.

        Qhull's halfspace intersection (:class:`scipy.spatial.HalfspaceIntersection`)
        from the Chebyshev centre as interior point, reduced to the extreme
        points by :class:`scipy.spatial.ConvexHull`. For ``n = 1`` the two
        interval end points.

        Returns
        -------
        ndarray, shape (k, n)
            In no particular order (for ``n = 2`` use :meth:`boundary`).

        Raises
        ------
        ValueError
            If ``n > config.POLYTOPE_VOLUME_MAX_DIM``, or the polytope is empty,
            unbounded or flat (no interior point).
        """
        self._check_exact_dim("vertices")
        status, center, lower, upper = self._full_dim_status()
        if status != "full":
            raise ValueError(f"polytope is {status}; vertices() needs a bounded full-dimensional polytope")
        return self._vertices_from_interior(center, lower, upper)

    def _vertices_from_interior(self, center, lower, upper):
        if self.n == 1:
            return np.array([[lower[0]], [upper[0]]])
        halfspaces = np.hstack([self._An, -self._bn[:, None]])
        hs = halfspace_intersection(halfspaces, np.asarray(center, dtype=np.float64))
        pts = hs.intersections
        hull = convex_hull(pts)
        return np.ascontiguousarray(pts[hull.vertices])

    def volume(self):
        r"""Exact volume in low dimension.

        The vertices are found as in :meth:`vertices` and the volume of their
        convex hull is Qhull's (:attr:`scipy.spatial.ConvexHull.volume`); for
        ``n = 1`` the interval length.

        Returns
        -------
        float
            ``0.0`` for an empty or flat polytope (Chebyshev radius below
            ``config.POLYTOPE_DEGENERATE_RTOL`` times the largest width),
            ``inf`` for an unbounded one.

        Raises
        ------
        ValueError
            If ``n > config.POLYTOPE_VOLUME_MAX_DIM`` (vertex enumeration can be
            exponential in ``n``; use an enclosing ellipsoid or the interval
            hull instead).
        """
        self._check_exact_dim("volume")
        status, center, lower, upper = self._full_dim_status()
        if status in ("empty", "flat"):
            return 0.0
        if status == "unbounded":
            return math.inf
        if self.n == 1:
            return float(upper[0] - lower[0])
        pts = self._vertices_from_interior(center, lower, upper)
        return float(convex_hull(pts).volume)

    def log_volume(self):
        """``log(volume())`` (``-inf`` for an empty or flat polytope).

        Returns
        -------
        float
        """
        v = self.volume()
        return math.log(v) if v > 0 else -math.inf

    def project(self, dims):
        r"""Exact orthogonal projection (shadow) onto one or two coordinates.

        For two coordinates the shadow polygon
        :math:`\{(x_i, x_j) : x \in Q\}` is found by support-function LPs with
        edge refinement: start from the support points in the 8 directions
        :math:`(\cos k\pi/4, \sin k\pi/4)`; then, for every edge of the convex
        hull of the points found so far, solve the LP in the edge's outward
        normal :math:`w`; if :math:`h_Q(w)` exceeds the edge's offset by more
        than ``config.PROJECTION_RTOL`` times the polygon's size the new
        support point is added, otherwise the edge is a true edge of the
        shadow. It stops when every edge is confirmed, so the result is exact
        up to LP tolerance, with one LP per vertex and edge of the shadow. It
        never forms the full polytope's vertices, so it works in any
        dimension. Should more than ``config.PROJECTION_MAX_LPS`` LPs be
        needed, a ``RuntimeWarning`` is issued and the polygon found so far
        (an inner approximation) is returned. For one coordinate the interval
        :math:`[-h(-e_i), h(e_i)]`.

        Parameters
        ----------
        dims : sequence of int
            One or two distinct axis indices in ``[0, n)``.

        Returns
        -------
        Polytope
            In 1-D or 2-D, with unit-norm rows; a flat shadow (a segment or a
            point) is represented exactly by pairs of opposite half-spaces.

        Raises
        ------
        ValueError
            For more than two ``dims``, or if the polytope is empty or unbounded.
        """
        idx = _as_dims(dims, self.n)
        if idx.size > 2:
            raise ValueError(f"Polytope.project supports one or two dims, got {idx.size}")
        if self.is_empty():
            raise ValueError("polytope is empty; it has no projection")
        if idx.size == 1:
            e = np.zeros(self.n)
            e[idx[0]] = 1.0
            hi, _ = self._support_one(e)
            lo, _ = self._support_one(-e)
            if not (math.isfinite(hi) and math.isfinite(lo)):
                raise ValueError("polytope is unbounded; it has no bounded projection")
            return Polytope([[1.0], [-1.0]], [hi, lo])
        verts = self._shadow_vertices(idx)
        A, b = _polygon_halfspaces(verts)
        return Polytope(A, b)

    def _shadow_vertices(self, idx):
        """CCW vertices of the exact 2-D shadow on coordinates ``idx``."""
        n = self.n

        def lift(w):
            d = np.zeros(n)
            d[idx] = w
            return d

        def query(w):
            h, x = self._support_one(lift(w))
            if x is None:
                if h == math.inf:
                    raise ValueError("polytope is unbounded; it has no bounded projection")
                raise ValueError("polytope is empty; it has no projection")
            return x[idx]

        angles = np.arange(8) * (np.pi / 4)
        points = [query(np.array([np.cos(a), np.sin(a)])) for a in angles]
        n_lps = len(points)
        confirmed = set()
        while True:
            hull = _monotone_chain(np.array(points))
            if hull.shape[0] == 1:
                return hull
            size = float(np.ptp(hull, axis=0).max() + np.abs(hull).max())
            tol = config.PROJECTION_RTOL * size
            added = False
            h = hull.shape[0]
            for i in range(h):
                a, c = hull[i], hull[(i + 1) % h]
                key = (tuple(a), tuple(c))
                if key in confirmed:
                    continue
                e = c - a
                w = np.array([e[1], -e[0]]) / np.linalg.norm(e)
                if n_lps >= config.PROJECTION_MAX_LPS:
                    warnings.warn(
                        f"Polytope.project stopped after config.PROJECTION_MAX_LPS="
                        f"{config.PROJECTION_MAX_LPS} LPs; the polygon returned is an inner "
                        "approximation of the shadow",
                        RuntimeWarning,
                        stacklevel=3,
                    )
                    return hull
                p = query(w)
                n_lps += 1
                if w @ p > w @ a + tol:
                    points.append(p)
                    added = True
                else:
                    confirmed.add(key)
            if not added:
                return hull

    def boundary(self, num=200):
        """Points on the boundary of a bounded 2-D polytope, for plotting.

        The closed polygon through its vertices (found as in :meth:`project`,
        counter-clockwise, first point repeated last), with extra points spread
        evenly along the perimeter.

        Parameters
        ----------
        num : int, optional
            Number of points (at least 3; never fewer than the closed vertex
            cycle).

        Returns
        -------
        ndarray, shape (max(num, k + 1), 2)
            ``k`` is the number of vertices.

        Raises
        ------
        ValueError
            If the polytope is not 2-D, or is empty or unbounded.
        """
        _require_2d(self)
        num = _as_num(num)
        if self.is_empty():
            raise ValueError("polytope is empty; it has no boundary")
        verts = self._shadow_vertices(np.array([0, 1]))
        return _closed_polygon_boundary(verts, num)

    # -- value-object plumbing ----------------------------------------------
    def __repr__(self):
        if self._A.size <= 64:
            return f"Polytope(A={_array_text(self._A)}, b={_array_text(self._b)})"
        return f"<Polytope n={self.n} with {self.n_constraints} constraints>"

    def __eq__(self, other):
        if not isinstance(other, Polytope):
            return NotImplemented
        return (self._A.shape == other._A.shape and np.array_equal(self._A, other._A)
                and np.array_equal(self._b, other._b))

    def __hash__(self):
        return hash((Polytope, self._A.shape, self._A.tobytes(), self._b.tobytes()))

    def __reduce__(self):
        return (Polytope, (np.array(self._A), np.array(self._b)))
