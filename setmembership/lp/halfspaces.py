r"""The LPs of a polytope :math:`\{x : \hat a_i^\top x \le \hat b_i\}` (unit rows) inside a known box.

One :class:`HalfspaceLP` holds the rows once, as :math:`(\hat a_i, 1)` acting on
:math:`(x, r)`, in an :class:`~setmembership.lp.dual_simplex.IncrementalLP`, and poses
on them, each warm-started from its own last optimal basis:

* the Chebyshev LP :math:`\max r` s.t. :math:`\hat a_i^\top x + r \le \hat b_i`,
  :math:`L \le x \le U`, :math:`r` free (its optimum is negative for an empty set);
* its tie-break: among the points with :math:`r \ge r_{\min}`, the closest to a
  reference in the L1 norm (variables :math:`(x, r, t)`, :math:`\pm(x - x_{ref}) \le t`,
  minimise :math:`\sum t`), solved by the primal simplex from the Chebyshev vertex;
* support LPs :math:`\max d^\top x` (the same rows with :math:`r` fixed at 0), with a
  rigorous dual bound.

A box :math:`[L, U]` that contains the set is required (the estimators' outer box):
it bounds the variables, so every LP has a dual feasible start of bounds.
"""

import math

import numpy as np

from .dual_simplex import IncrementalLP, _min_slack, _slacks

__all__ = ["HalfspaceLP"]

_EPS = np.finfo(float).eps


class HalfspaceLP:
    """Unit rows :math:`\\hat a_i^\\top x \\le \\hat b_i` and their warm-started LPs (see the module notes).

    Parameters
    ----------
    n : int
        Dimension of ``x``.
    capacity : int
        Initial row capacity.
    """

    def __init__(self, n, capacity=64):
        self.n = int(n)
        self.lp = IncrementalLP(self.n + 1, capacity)
        #: the owner's bookkeeping of what the rows mirror (``None``: nothing, rebuild)
        self.ends = None
        self.src = None
        self.last_tiebreak = None
        self.centre = None

    def clear(self, capacity=64):
        """Drop every row and basis (the owner rebuilds).

        Parameters
        ----------
        capacity : int
        """
        self.lp = IncrementalLP(self.n + 1, capacity)
        self.ends = None
        self.src = None
        self.last_tiebreak = None
        self.centre = None

    @property
    def m(self):
        """Number of stored rows."""
        return self.lp.m

    @property
    def rows(self):
        """``(An, bn)``: views of the stored unit rows and right-hand sides."""
        G, h = self.lp.rows
        return G[:, :self.n], h

    def add(self, An, bn):
        """Append unit rows ``An`` (k, n) with right-hand sides ``bn`` (k,).

        Parameters
        ----------
        An : array_like (k, n)
        bn : array_like (k,)
        """
        An = np.asarray(An, dtype=np.float64).reshape(-1, self.n)
        G = np.empty((An.shape[0], self.n + 1))
        G[:, :self.n] = An
        G[:, self.n] = 1.0
        self.lp.add_rows(G, bn)

    def copy(self):
        """An independent copy."""
        new = object.__new__(HalfspaceLP)
        new.n = self.n
        new.lp = self.lp.copy()
        new.ends = None if self.ends is None else self.ends.copy()
        new.src = self.src
        new.last_tiebreak = None
        new.centre = self.centre
        return new

    def slacks(self, x):
        r""":math:`\hat b_i - \hat a_i^\top x` of every stored row (summed in any order: for screens).

        Parameters
        ----------
        x : ndarray (n,)
        """
        out = np.empty(self.lp.m)
        _slacks(self.lp._G, self.lp._h, self.lp.m, np.ascontiguousarray(x, dtype=np.float64), self.n, out)
        return out

    def radius_at(self, x):
        """:math:`\\min_i(\\hat b_i - \\hat a_i^\\top x)`, the inscribed radius at ``x`` on the rows.

        Parameters
        ----------
        x : ndarray (n,)
        """
        G, h = self.lp._G, self.lp._h
        return float(_min_slack(G, h, self.lp.m, np.ascontiguousarray(x, dtype=np.float64), self.n))

    def chebyshev(self, L, U):
        """Certified Chebyshev centre: ``(x, r, solution)``, ``r`` evaluated on the rows; ``None`` if not certified.

        Parameters
        ----------
        L, U : ndarray (n,)
            A box containing the set.
        """
        n = self.n
        memo = getattr(self, "_cheb_memo", None)
        if memo is not None and memo[0] is self.lp and memo[1] == self.lp.version and np.array_equal(memo[2], L) \
                and np.array_equal(memo[3], U):
            x, r, sol = memo[4]
            return x.copy(), r, sol  # the same rows and box: the same certified answer
        c = np.zeros(n + 1)
        c[n] = 1.0
        sol = self.lp.solve(c, np.r_[L, -np.inf], np.r_[U, np.inf], key="chebyshev")
        if not (sol.certified and sol.status == "optimal"):
            return None
        x = sol.z[:n] + 0.0
        r = self.radius_at(x)
        self.centre = (x, self.lp.m) if r >= 0 else None
        self._cheb_memo = (self.lp, self.lp.version, np.array(L, dtype=float), np.array(U, dtype=float),
                           (x.copy(), r, sol))
        return x, r, sol

    def interior_point(self, L, U, point=None):
        """A point of the set or None: the last Chebyshev centre while no new row cuts it, else ``point`` or a new one.

        Parameters
        ----------
        L, U : ndarray (n,)
        point : ndarray (n,), optional
            A point known to lie in the set (e.g. the estimator's witness): used
            instead of solving a new Chebyshev LP.
        """
        if self.centre is not None:
            x, m = self.centre
            if m == self.lp.m:
                return x
            An, bn = self.rows
            if m < self.lp.m and (An[m:] @ x <= bn[m:]).all():
                self.centre = (x, self.lp.m)
                return x
        if point is not None:
            return point
        out = self.chebyshev(L, U)
        if out is None or out[1] < 0:
            return None
        return out[0]

    def tiebreak(self, r_min, reference, L, U, start):
        """The L1 tie-break towards ``reference`` over ``r >= r_min``, from the Chebyshev solution ``start``.

        Returns the point when the optimum is certified and unique (then it is the
        point of every exact solver of the same LP), else ``None``.

        Parameters
        ----------
        r_min : float
        reference : ndarray (n,)
        L, U : ndarray (n,)
        start : LPSolution
            The Chebyshev LP's optimum (its basis and vertex start the primal simplex).
        """
        from .. import config

        n = self.n
        p1, p = n + 1, 2 * n + 1
        me = 2 * n
        E = np.zeros((me, p))
        idx = np.arange(n)
        E[idx, idx] = 1.0
        E[idx, n + 1 + idx] = -1.0
        E[n + idx, idx] = -1.0
        E[n + idx, n + 1 + idx] = -1.0
        hE = np.r_[reference, -reference]
        c = np.zeros(p)
        c[n + 1:] = -1.0
        lo = np.r_[L, r_min, np.full(n, -np.inf)]
        up = np.r_[U, np.inf, np.full(n, np.inf)]
        b1 = start.basis
        basis = np.where(b1 < p1, b1, np.where(b1 < 2 * p1, b1 - p1 + p, b1 - 2 * p1 + 2 * p + me))
        x1 = start.z[:n]
        extra = np.where(x1 >= reference, 2 * p + idx, 2 * p + n + idx)
        basis = np.concatenate([basis, extra]).astype(np.int64)
        if (basis == n).any():  # the start holds the (artificial) upper bound of r: no vertex here
            basis = None
        sol = self._tiebreak_warm(c, lo, up, E, hE, x1)
        if sol is not None:
            self.last_tiebreak = sol
            return sol.z[:n] + 0.0
        if basis is None:
            sol = self.lp.solve(c, lo, up, E=E, hE=hE, mode=1)
        else:
            # the rows the tie-break can reach lie near the centre: start with the closest ones
            slack = self.slacks(x1)
            k = min(slack.size, int(config.LP_TIEBREAK_SIFT_START) * p)
            near = np.argpartition(slack, k - 1)[:k] if k < slack.size else np.arange(slack.size)
            sol = self.lp.solve_sifted(c, lo, up, E, hE, basis, near, max_rounds=int(config.LP_SIFT_MAX_ROUNDS),
                                       max_add=int(config.LP_TIEBREAK_SIFT_ADD) * p)
        self.last_tiebreak = sol
        if not (sol.certified and sol.status == "optimal" and sol.unique):
            return None
        self.lp.store_basis("tiebreak", sol.basis, p, me)
        return sol.z[:n] + 0.0

    def _tiebreak_warm(self, c, lo, up, E, hE, x1):
        """The tie-break by the dual simplex from the last tie-break's optimal basis, or None.

        Between two tie-breaks only right-hand sides change (``r_min``, the reference in
        ``hE``) and rows are added, so the last optimal basis is still dual feasible: the
        dual simplex from it, over a working set (its rows and those of least slack at
        the Chebyshev point ``x1``), ends at the new optimum in a few pivots. Returns the
        solution when it is certified on all rows and unique, else None (the primal
        simplex from the Chebyshev vertex is then used).
        """
        from .. import config

        p, me = c.shape[0], E.shape[0]
        start = self.lp.stored_basis("tiebreak", p, me)
        if start is None:
            return None
        if self.lp.m < config.LP_SIFT_MIN_ROWS:
            sol = self.lp.solve(c, lo, up, E=E, hE=hE, start=start, mode=0)
        else:
            slack = self.slacks(x1)
            k = min(slack.size - 1, int(config.LP_TIEBREAK_SIFT_START) * p)
            near = np.argpartition(slack, k)[:k]
            sol = self.lp.solve_sifted(c, lo, up, E, hE, start, near, mode=0,
                                       max_rounds=int(config.LP_SIFT_MAX_ROUNDS),
                                       max_add=int(config.LP_TIEBREAK_SIFT_ADD) * p)
        if not (sol.certified and sol.status == "optimal" and sol.unique):
            return None
        self.lp.store_basis("tiebreak", sol.basis, p, me)
        return sol

    def _near_rows(self, x0, k):
        """The ``k`` stored rows of least slack at ``x0`` (kept while the rows and ``x0`` stay the same)."""
        memo = getattr(self, "_near_memo", None)
        if memo is not None and memo[0] is self.lp and memo[1] == self.lp.version and memo[2] == k \
                and np.array_equal(memo[3], x0):
            return memo[4]
        slack = self.slacks(x0)
        near = np.argpartition(slack, k)[:k]
        self._near_memo = (self.lp, self.lp.version, k, np.array(x0, dtype=float), near)
        return near

    def _support_solve(self, c, lo, up, key, x0, start_key=None):
        """The support LP, over a working set of rows when there are many (``config.LP_SIFT_*``).

        The start is the basis stored under ``key``, else under ``start_key`` (primal
        simplex), else the point ``x0`` (primal simplex from a point) or the bounds (dual
        simplex); the working set is the rows of least slack at ``x0`` and the rows of
        the start. The optimal basis is stored under ``key``.
        """
        from .. import config

        lp = self.lp
        p = c.shape[0]
        start = lp.stored_basis(key, p, 0)
        if start is None and start_key is not None:
            start = lp.stored_basis(start_key, p, 0)
        if lp.m < config.LP_SIFT_MIN_ROWS or x0 is None:
            return lp.solve(c, lo, up, key=key, start=start, free_point=None if x0 is None else np.r_[x0, 0.0])
        k = min(lp.m - 1, int(config.LP_SIFT_START) * p)
        near = self._near_rows(x0, k)
        hot = getattr(self, "_hot", None)
        if hot is not None and hot[0] is lp:
            near = np.union1d(near, hot[1][hot[1] < lp.m])
        E0 = np.zeros((0, p))
        sol = lp.solve_sifted(c, lo, up, E0, np.zeros(0), start, near, mode=1 if start is None else 2,
                              free_point=np.r_[x0, 0.0] if start is None else None,
                              max_rounds=int(config.LP_SIFT_MAX_ROUNDS), key=key,
                              max_add=int(config.LP_SIFT_ADD) * p)
        if not sol.certified:
            sol = lp.solve(c, lo, up, key=key, free_point=np.r_[x0, 0.0])
        elif sol.status == "optimal":
            # rows binding at one support optimum are often binding at the next: keep (the latest of) them
            rows = sol.basis[sol.basis >= 2 * p] - 2 * p
            prev = hot[1] if hot is not None and hot[0] is lp else np.zeros(0, dtype=np.int64)
            self._hot = (lp, np.union1d(prev, rows)[-int(config.LP_SIFT_HOT) * p:])
        return sol

    def support(self, d, L, U, key=None, point=None):
        r"""Certified ``max d'x``: ``(cert, x, solution)`` or ``None`` (not certified).

        ``cert = (base, rho, err)``: for every point of the set in a box
        :math:`[L', U']`, :math:`d^\top x \le \text{base} + \max_{[L', U']}(-\rho^\top x)
        + \text{err}` (plus the rounding of that sum), the form of the estimators'
        dual bound. For an empty set ``cert`` is ``"infeasible"`` (certified by Farkas).

        Parameters
        ----------
        d : ndarray (n,)
        L, U : ndarray (n,)
        key : hashable, optional
            Warm-start slot (e.g. the hull's coordinate and sign).
        point : ndarray (n,), optional
            A point known to lie in the set (see :meth:`interior_point`).

        Notes
        -----
        The start is the optimum last found under ``key`` or, for a new ``key``, the
        last support optimum over these rows (primal simplex from there); the basis
        found is stored under ``key``.
        """
        n = self.n
        d = np.asarray(d, dtype=np.float64)
        c = np.r_[d, 0.0]
        lo, up = np.r_[L, 0.0], np.r_[U, 0.0]
        x0 = self.interior_point(L, U, point)
        key = key if key is not None else "support"
        sol = self._support_solve(c, lo, up, key, x0, "support-last")
        if not sol.certified:
            return None
        if sol.status == "optimal":
            self.lp.store_basis("support-last", sol.basis, n + 1, 0)
        if sol.status == "infeasible":
            return "infeasible", None, sol
        if sol.status != "optimal":
            return None
        G, h = self.lp.rows
        lam = np.maximum(sol.lam, 0.0)
        codes = sol.basis
        p = n + 1
        base = 0.0
        absb = 0.0
        rho = -c.copy()
        for k in range(p):
            code, lk = int(codes[k]), lam[k]
            if lk == 0.0:
                continue
            if code < p:
                f = up[code]
                rho[code] += lk
            elif code < 2 * p:
                f = -lo[code - p]
                rho[code - p] -= lk
            else:
                f = h[code - 2 * p]
                rho += lk * G[code - 2 * p]
            base += lk * f
            absb += abs(lk * f)
        size = 1.0 + float(np.maximum(np.abs(L), np.abs(U)).max())
        err = 8 * (p + 2) * _EPS * (absb + float(np.abs(lam).sum()) * size)
        return (base, rho[:n], err), sol.z[:n] + 0.0, sol
