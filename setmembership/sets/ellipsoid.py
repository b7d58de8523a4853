r"""The ellipsoid :math:`\{x : (x-c)^\top P^{-1} (x-c) \le 1\}` (:class:`Ellipsoid`)."""

import math

import numpy as np

from .. import config
from ..lp.highs import solve_triangular
from .._validation import as_spd_matrix, as_vector
from ._common import _frozen, _as_points, _as_tol, _as_num, _as_dims, _require_2d, _array_text
from ..kernels.ellipsoid import prior_ball_radius2
from .box import Box

__all__ = ["Ellipsoid"]


class Ellipsoid:
    r"""The ellipsoid :math:`E = \{x \in \mathbb{R}^n : (x-c)^\top P^{-1} (x-c) \le 1\}`.

    Parameters
    ----------
    center : array_like, shape (n,)
        The centre :math:`c`.
    shape : array_like, shape (n, n)
        The symmetric positive definite shape matrix :math:`P`. Its
        eigenvalues are the squared semi-axis lengths. Asymmetry up to
        ``config.SPD_SYMMETRY_RTOL`` (relative) is accepted and symmetrised.

    Raises
    ------
    ValueError
        Naming ``center`` or ``shape``: non-finite values, wrong shapes,
        ``shape`` not symmetric positive definite.

    Notes
    -----
    The Cholesky factor :math:`P = L L^\top` is computed once; the arrays
    ``center`` and ``shape`` are read-only copies.
    """

    __slots__ = ("_center", "_shape", "_chol")

    def __init__(self, center, shape):
        c = as_vector(center, "center")
        if c.shape[0] < 1:
            raise ValueError("center must have length at least 1")
        P = as_spd_matrix(shape, "shape", c.shape[0])
        self._center = _frozen(c)
        self._shape = _frozen(P)
        self._chol = _frozen(np.linalg.cholesky(P))

    # -- construction -------------------------------------------------------
    @classmethod
    def from_box(cls, lower, upper, kind="ball"):
        r"""An ellipsoid containing the box :math:`\{x : l \le x \le u\}`.

        Parameters
        ----------
        lower, upper : array_like, shape (n,)
            The box bounds, ``lower < upper`` elementwise.
        kind : {"ball", "min-volume"}
            ``"ball"`` (default): the smallest *ball* around the box, centred at
            :math:`m = (l+u)/2` with radius half the diagonal,

            .. math:: r = \tfrac12 \lVert u - l \rVert_2, \qquad P = r^2 I.

            For the box :math:`|x_j| \le b` this is the ball of radius
            :math:`b\sqrt{n}`. ``"min-volume"``: the smallest-volume ellipsoid
            around the box, axis-aligned with semi-axes
            :math:`\sqrt{n}\,(u_j - l_j)/2`, i.e.
            :math:`P = \tfrac{n}{4}\operatorname{diag}(u-l)^2` (the affine
            image of the ball of radius :math:`\sqrt n` around the unit cube).
            The two coincide when all widths are equal.

        Returns
        -------
        Ellipsoid
            Every corner of the box lies inside it in exact arithmetic (the
            shape is rounded up), on its boundary to within a few units of
            rounding.

        Raises
        ------
        ValueError
            Naming ``lower``/``upper``: invalid bounds (see :class:`Box`), or a
            box so large that the shape matrix overflows float64 (half-widths
            beyond about :math:`\sqrt{\text{float max}/n} \approx 1.3\cdot
            10^{154}/\sqrt n`). Half-widths up to that limit work: the radius
            is formed without overflow.
        """
        if kind not in ("ball", "min-volume"):
            raise ValueError(f"kind must be 'ball' or 'min-volume', got {kind!r}")
        box = Box(lower, upper)
        n = box.n
        c = box.center
        # the squared radius (or semi-axes) from the stored centre, formed without
        # intermediate overflow and rounded up: every corner is inside in exact arithmetic
        half = 0.5 * box.upper - 0.5 * box.lower
        s = float(half.max())
        with np.errstate(over="ignore", invalid="ignore"):
            if kind == "ball":
                P = prior_ball_radius2(np.ascontiguousarray(box.lower), np.ascontiguousarray(box.upper), c,
                                       0.0) * np.eye(n)
            else:
                far = np.maximum(c - box.lower, box.upper - c)
                d = n * far * far * (1.0 + 16.0 * 2.0 ** -53) + 5e-324
                P = np.diag(np.nextafter(d, np.inf))
        if not np.isfinite(P).all():
            limit = math.sqrt(np.finfo(float).max / n)
            raise ValueError(
                f"lower, upper: the box is too large for an ellipsoid in float64 (its shape matrix "
                f"would overflow); the largest half-width (upper - lower)/2 is {s:.3g}, it must stay "
                f"below about {limit:.3g} in dimension {n}"
            )
        return cls(c, P)

    # -- attributes ---------------------------------------------------------
    @property
    def center(self):
        """Centre :math:`c`, read-only array of shape (n,)."""
        return self._center

    @property
    def shape(self):
        """Shape matrix :math:`P`, read-only SPD array of shape (n, n)."""
        return self._shape

    @property
    def n(self):
        """Dimension of the space."""
        return self._center.shape[0]

    # -- queries ------------------------------------------------------------
    def contains(self, x, tol=config.CONTAINS_TOL):
        r"""Whether points lie in the ellipsoid.

        A point is inside when

        .. math:: (x-c)^\top P^{-1} (x-c) \le 1 + \mathrm{tol},

        evaluated as :math:`\lVert L^{-1}(x-c) \rVert^2` with :math:`P = L L^\top`.

        Parameters
        ----------
        x : array_like, shape (n,) or (k, n)
            One point, or ``k`` points as rows.
        tol : float, optional
            Non-negative relative slack (default ``config.CONTAINS_TOL``).

        Returns
        -------
        bool or ndarray of bool, shape (k,)
            A Python ``bool`` for one point, a boolean array for ``k`` points.
        """
        X, single = _as_points(x, "x", self.n)
        t = _as_tol(tol)
        q = self._mahalanobis2(X)
        inside = q <= 1.0 + t
        return bool(inside[0]) if single else inside

    def _mahalanobis2(self, X):
        Z = solve_triangular(self._chol, (X - self._center).T, lower=True, check_finite=False)
        return np.einsum("ij,ij->j", Z, Z)

    def log_volume(self):
        r"""Natural logarithm of the volume.

        .. math::
            \log V = \tfrac{n}{2}\log\pi - \log\Gamma\!\left(\tfrac n2 + 1\right)
                     + \tfrac12 \log\det P,
            \qquad \log\det P = 2\sum_i \log L_{ii},

        with :math:`P = L L^\top` (no determinant is formed, so it neither
        overflows nor underflows).

        Returns
        -------
        float
        """
        n = self.n
        logdet = 2.0 * float(np.sum(np.log(np.diag(self._chol))))
        return 0.5 * n * math.log(math.pi) - math.lgamma(0.5 * n + 1.0) + 0.5 * logdet

    def volume(self):
        r"""Volume :math:`V = \dfrac{\pi^{n/2}}{\Gamma(n/2+1)} \sqrt{\det P}`.

        Computed as ``exp(log_volume())``; it may under- or overflow to 0 or
        ``inf`` in high dimension, where :meth:`log_volume` stays accurate.

        Returns
        -------
        float
        """
        return math.exp(self.log_volume())

    def support(self, direction):
        r"""Support function :math:`h(d) = \max_{x \in E} d^\top x`.

        .. math:: h(d) = d^\top c + \sqrt{d^\top P d},

        with :math:`\sqrt{d^\top P d} = \lVert L^\top d \rVert_2` (computed that way).

        Parameters
        ----------
        direction : array_like, shape (n,) or (k, n)
            One direction or ``k`` directions as rows (need not be unit
            vectors; :math:`h(0) = 0`).

        Returns
        -------
        float or ndarray, shape (k,)
        """
        D, single = _as_points(direction, "direction", self.n)
        h = D @ self._center + np.linalg.norm(D @ self._chol, axis=1)
        return float(h[0]) if single else h

    def support_point(self, direction):
        r"""A maximiser of :math:`d^\top x` over the ellipsoid.

        .. math:: x^\star = c + \frac{P d}{\sqrt{d^\top P d}}
                  \quad (x^\star = c \text{ for } d = 0).

        Parameters
        ----------
        direction : array_like, shape (n,)

        Returns
        -------
        ndarray, shape (n,)
        """
        d = as_vector(direction, "direction", self.n)
        Pd = self._shape @ d
        s = math.sqrt(max(float(d @ Pd), 0.0))
        if s == 0.0:
            return self._center.copy()
        return self._center + Pd / s

    def interval_hull(self):
        r"""Tightest axis-aligned box around the ellipsoid.

        .. math:: l_i = c_i - \sqrt{P_{ii}}, \qquad u_i = c_i + \sqrt{P_{ii}},

        i.e. :math:`u_i = h(e_i)` and :math:`l_i = -h(-e_i)`.

        Returns
        -------
        lower, upper : ndarray, shape (n,)
        """
        r = np.sqrt(np.diag(self._shape))
        return self._center - r, self._center + r

    def semi_axes(self):
        r"""Semi-axis lengths and directions.

        With the eigen-decomposition :math:`P = V \operatorname{diag}(\lambda) V^\top`
        the semi-axes are :math:`\sqrt{\lambda_i}\, v_i`.

        Returns
        -------
        lengths : ndarray, shape (n,)
            :math:`\sqrt{\lambda_i}`, in decreasing order.
        axes : ndarray, shape (n, n)
            Unit directions :math:`v_i` as *columns*, in the same order.
        """
        lam, V = np.linalg.eigh(self._shape)
        order = np.argsort(lam)[::-1]
        return np.sqrt(np.clip(lam[order], 0.0, None)), V[:, order]

    def project(self, dims):
        r"""Orthogonal projection (shadow) onto the coordinates ``dims``.

        The image of :math:`E` under :math:`x \mapsto x_{\text{dims}}` is the
        ellipsoid with centre :math:`c_{\text{dims}}` and shape the
        *sub-matrix* :math:`P_{\text{dims},\text{dims}}`. This is the shadow
        of :math:`E`, not its slice through the centre (a slice would use the
        Schur complement and is smaller); the shadow is what bounds the
        projected parameters.

        Parameters
        ----------
        dims : sequence of int
            Distinct axis indices in ``[0, n)``, usually two, for plotting.

        Returns
        -------
        Ellipsoid
            Of dimension ``len(dims)``.
        """
        idx = _as_dims(dims, self.n)
        return Ellipsoid(self._center[idx], self._shape[np.ix_(idx, idx)])

    def boundary(self, num=200):
        r"""Points on the boundary of a 2-D ellipsoid, for plotting.

        :math:`x_k = c + L\,(\cos t_k, \sin t_k)^\top` with :math:`P = L L^\top`
        and ``num`` equally spaced :math:`t_k \in [0, 2\pi]`.

        Parameters
        ----------
        num : int, optional
            Number of points (at least 3); the curve is closed (first point
            repeated last).

        Returns
        -------
        ndarray, shape (num, 2)
        """
        _require_2d(self)
        num = _as_num(num)
        t = np.linspace(0.0, 2.0 * np.pi, num)
        pts = self._center + np.column_stack([np.cos(t), np.sin(t)]) @ self._chol.T
        pts[-1] = pts[0]
        return pts

    # -- value-object plumbing ----------------------------------------------
    def __repr__(self):
        return f"Ellipsoid(center={_array_text(self._center)}, shape={_array_text(self._shape)})"

    def __eq__(self, other):
        if not isinstance(other, Ellipsoid):
            return NotImplemented
        return np.array_equal(self._center, other._center) and np.array_equal(self._shape, other._shape)

    def __hash__(self):
        return hash((Ellipsoid, self._center.tobytes(), self._shape.tobytes()))

    def __reduce__(self):
        return (Ellipsoid, (np.array(self._center), np.array(self._shape)))


# ----------------------------------------------------------------------------
# Box
