r"""Drift bounds: the set a parameter may move by in one step (:class:`DriftSet`).

A drift bound is given as a scalar or (n,) vector of half-widths (a box), a
symmetric :class:`~setmembership.sets.Box`, or an
:class:`~setmembership.sets.Ellipsoid` centred at 0; :func:`as_drift_set`
turns any of these into the one form the estimators use.
"""

import numpy as np

from .._validation import as_drift, as_spd_matrix
from .box import Box
from .ellipsoid import Ellipsoid

__all__ = ["DriftSet", "as_drift_set"]


class DriftSet:
    """A validated drift bound per step: ``theta_{k+1} - theta_k`` in a box or an ellipsoid.

    ``kind`` is ``"box"`` (``delta``: the (n,) half-widths, ``>= 0``) or
    ``"ellipsoid"`` (``W``: the (n, n) positive definite shape of
    ``{d : d' W^{-1} d <= 1}``). Built by :func:`as_drift_set`; holds copies.
    """

    __slots__ = ("kind", "delta", "W")

    def __init__(self, kind, delta=None, W=None):
        self.kind, self.delta, self.W = kind, delta, W

    def support(self, A):
        """Support of the drift set along each row of ``A`` (m, n): ``max_{d in set} a' d`` (m,)."""
        A = np.asarray(A, dtype=float)
        if self.kind == "box":
            return np.abs(A) @ self.delta
        return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", A, self.W, A), 0.0))

    def box(self):
        """Half-widths of the smallest box containing the drift set (n,)."""
        return self.delta.copy() if self.kind == "box" else np.sqrt(np.diag(self.W))

    def is_zero(self):
        """Whether the drift set is the single point 0 (a box of zero half-widths): no drift step at all."""
        return self.kind == "box" and not self.delta.any()


def as_drift_set(value, n, name):
    """A drift bound as a :class:`DriftSet`.

    Parameters
    ----------
    value : float, array_like (n,), Box, Ellipsoid or DriftSet
        A scalar or (n,) vector of half-widths (a box), a
        :class:`~setmembership.sets.Box` symmetric about 0, or an
        :class:`~setmembership.sets.Ellipsoid` centred at 0 (an ellipsoidal
        drift bound); a :class:`DriftSet` is returned as it is.
    n : int
        The dimension of the parameter.
    name : str
        The argument's name, for the error messages.

    Returns
    -------
    DriftSet

    Raises
    ------
    ValueError
        Naming ``name``: a wrong dimension, a negative or non-finite
        half-width, a box not symmetric about 0 or an ellipsoid not centred at 0.
    """
    if isinstance(value, DriftSet):
        return value
    if isinstance(value, Ellipsoid):
        if value.n != n:
            raise ValueError(f"{name} must have dimension {n}, got {value.n}")
        if np.any(value.center != 0):
            raise ValueError(f"{name}: an ellipsoidal drift bound must be centred at 0")
        return DriftSet("ellipsoid", W=as_spd_matrix(value.shape, name, n))
    if isinstance(value, Box):
        if value.n != n:
            raise ValueError(f"{name} must have dimension {n}, got {value.n}")
        if np.any(value.lower != -value.upper):
            raise ValueError(f"{name}: a box drift bound must be symmetric about 0 (lower = -upper)")
        return DriftSet("box", delta=as_drift(value.upper, n, name))
    return DriftSet("box", delta=as_drift(value, n, name))
