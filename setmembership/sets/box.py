r"""The axis-aligned box :math:`\{x : l \le x \le u\}` (:class:`Box`)."""

import numpy as np

from .. import config
from .._validation import as_vector
from ._common import _frozen, _as_points, _as_tol, _as_num, _as_dims, _require_2d, _array_text, _closed_polygon_boundary, _box_bounds
from .polytope import Polytope

__all__ = ["Box"]


class Box:
    r"""The axis-aligned box :math:`B = \{x : l \le x \le u\}`.

    Parameters
    ----------
    lower, upper : array_like, shape (n,)
        Bounds :math:`l` and :math:`u`, finite, with ``lower < upper``
        elementwise (a box is full-dimensional).

    Raises
    ------
    ValueError
        Naming ``lower`` or ``upper``: non-finite values, wrong shapes,
        ``upper <= lower`` anywhere.
    """

    __slots__ = ("_lower", "_upper")

    def __init__(self, lower, upper):
        lo, hi = _box_bounds(lower, upper)
        self._lower = _frozen(lo)
        self._upper = _frozen(hi)

    @property
    def lower(self):
        """Lower bounds :math:`l`, read-only array (n,)."""
        return self._lower

    @property
    def upper(self):
        """Upper bounds :math:`u`, read-only array (n,)."""
        return self._upper

    @property
    def n(self):
        """Dimension of the space."""
        return self._lower.shape[0]

    @property
    def center(self):
        r"""Midpoint :math:`(l+u)/2`, shape (n,) (a new array; no overflow near the float64 limit)."""
        return 0.5 * self._lower + 0.5 * self._upper

    @property
    def widths(self):
        r"""Edge lengths :math:`u - l`, shape (n,) (a new array)."""
        return self._upper - self._lower

    def as_polytope(self):
        r"""The same set as a :class:`Polytope`.

        Returns
        -------
        Polytope
            With :math:`A = \begin{bmatrix} I \\ -I \end{bmatrix}`,
            :math:`b = \begin{bmatrix} u \\ -l \end{bmatrix}` (rows in this order).
        """
        n = self.n
        return Polytope(np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([self._upper, -self._lower]))

    def contains(self, x, tol=config.CONTAINS_TOL):
        r"""Whether points lie in the box.

        Each bound is treated as the half-space it is (the rows of
        :meth:`as_polytope`), so a point is inside when, for every :math:`i`,

        .. math::
            x_i - u_i \le \mathrm{tol}\cdot\max(1, |u_i|, |x_i|), \qquad
            l_i - x_i \le \mathrm{tol}\cdot\max(1, |l_i|, |x_i|),

        the same rule as :meth:`Polytope.contains`.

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
        ax = np.abs(X)
        s_hi = np.maximum(np.maximum(1.0, np.abs(self._upper)), ax)
        s_lo = np.maximum(np.maximum(1.0, np.abs(self._lower)), ax)
        ok = (X - self._upper <= t * s_hi) & (self._lower - X <= t * s_lo)
        inside = ok.all(axis=1)
        return bool(inside[0]) if single else inside

    def volume(self):
        r"""Volume :math:`\prod_i (u_i - l_i)`.

        Returns
        -------
        float
        """
        return float(np.prod(self.widths))

    def log_volume(self):
        r"""Log-volume :math:`\sum_i \log(u_i - l_i)`.

        Returns
        -------
        float
        """
        return float(np.sum(np.log(self.widths)))

    def support(self, direction):
        r"""Support function :math:`h(d) = \max_{x \in B} d^\top x = \sum_i \max(d_i u_i, d_i l_i)`.

        Parameters
        ----------
        direction : array_like, shape (n,) or (k, n)

        Returns
        -------
        float or ndarray, shape (k,)
        """
        D, single = _as_points(direction, "direction", self.n)
        h = np.maximum(D * self._upper, D * self._lower).sum(axis=1)
        return float(h[0]) if single else h

    def support_point(self, direction):
        r"""A maximiser of :math:`d^\top x` over the box: :math:`x_i = u_i` if
        :math:`d_i > 0`, :math:`l_i` if :math:`d_i < 0`, the midpoint if :math:`d_i = 0`.

        Parameters
        ----------
        direction : array_like, shape (n,)

        Returns
        -------
        ndarray, shape (n,)
        """
        d = as_vector(direction, "direction", self.n)
        return np.where(d > 0, self._upper, np.where(d < 0, self._lower, self.center))

    def interval_hull(self):
        """The box itself: ``(lower, upper)`` (new arrays).

        Returns
        -------
        lower, upper : ndarray, shape (n,)
        """
        return self._lower.copy(), self._upper.copy()

    def project(self, dims):
        """Projection onto the coordinates ``dims``: the box of those bounds.

        Parameters
        ----------
        dims : sequence of int
            Distinct axis indices in ``[0, n)``.

        Returns
        -------
        Box
            ``Box(lower[dims], upper[dims])``.
        """
        idx = _as_dims(dims, self.n)
        return Box(self._lower[idx], self._upper[idx])

    def vertices(self):
        """The corners of a 2-D box, counter-clockwise from ``(l_0, l_1)``.

        Returns
        -------
        ndarray, shape (4, 2)
        """
        _require_2d(self)
        (l0, l1), (u0, u1) = self._lower, self._upper
        return np.array([[l0, l1], [u0, l1], [u0, u1], [l0, u1]])

    def boundary(self, num=200):
        """Points on the boundary of a 2-D box, for plotting.

        The closed polygon through the four corners (first point repeated
        last), with extra points spread evenly along the perimeter.

        Parameters
        ----------
        num : int, optional
            Number of points (at least 3; never fewer than the 5 of the
            closed corner cycle).

        Returns
        -------
        ndarray, shape (max(num, 5), 2)
        """
        _require_2d(self)
        num = _as_num(num)
        return _closed_polygon_boundary(self.vertices(), num)

    def __repr__(self):
        return f"Box(lower={_array_text(self._lower)}, upper={_array_text(self._upper)})"

    def __eq__(self, other):
        if not isinstance(other, Box):
            return NotImplemented
        return np.array_equal(self._lower, other._lower) and np.array_equal(self._upper, other._upper)

    def __hash__(self):
        return hash((Box, self._lower.tobytes(), self._upper.tobytes()))

    def __reduce__(self):
        return (Box, (np.array(self._lower), np.array(self._upper)))
