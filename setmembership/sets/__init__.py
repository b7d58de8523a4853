r"""Convex sets used by the estimators: ellipsoids, polytopes and boxes.

Three immutable value objects:

* :class:`Ellipsoid` -- :math:`\{x : (x-c)^\top P^{-1} (x-c) \le 1\}` with centre
  :math:`c` and symmetric positive definite *shape* :math:`P`;
* :class:`Polytope` -- :math:`\{x : A x \le b\}` (an H-representation; it may be
  empty or unbounded);
* :class:`Box` -- :math:`\{x : l \le x \le u\}` with :math:`l < u` elementwise.

All three offer the same core interface:

``n``
    the dimension;
``contains(x, tol)``
    membership of one point ``(n,)`` (returns ``bool``) or of many points
    ``(k, n)`` (returns a boolean array ``(k,)``);
``volume()`` / ``log_volume()``
    Lebesgue measure in :math:`\mathbb{R}^n`;
``support(direction)``
    the support function :math:`h(d) = \max_{x \in S} d^\top x` of one
    direction ``(n,)`` or of many ``(k, n)``; ``support_point`` gives a maximiser;
``interval_hull()``
    the tightest axis-aligned box ``(lower, upper)`` containing the set;
``project(dims)``
    the orthogonal projection (shadow) onto some coordinates, a set of the same
    kind, typically 2-D for plotting;
``boundary(num)``
    points on the boundary of a 2-D set, for plotting (this module never
    imports matplotlib).

Polytope computations use linear programs solved by HiGHS through
:func:`scipy.optimize.linprog` and, in low dimension, Qhull through
:class:`scipy.spatial.HalfspaceIntersection` and :class:`scipy.spatial.ConvexHull`.
Tolerances are in :mod:`setmembership.config`.

The arrays held by a set are private copies marked read-only; a set never
changes after construction. Equality (``==``) compares representations
exactly (two different H-representations of the same polytope are not equal).
"""

from .box import Box
from .drift import DriftSet, as_drift_set
from .ellipsoid import Ellipsoid
from .polytope import Polytope

__all__ = ["Ellipsoid", "Polytope", "Box", "DriftSet", "as_drift_set"]
