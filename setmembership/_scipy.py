"""The scipy functions the library uses, imported on first use.

``scipy.optimize`` and ``scipy.spatial`` take about as long to import as numba
itself; an estimator in a control loop that never asks for an LP centre or a
polytope volume should not pay for them at ``import setmembership``.
"""

__all__ = ["linprog", "convex_hull", "halfspace_intersection", "solve_triangular"]


def linprog(*args, **kwargs):
    """:func:`scipy.optimize.linprog`."""
    from scipy.optimize import linprog as _linprog

    return _linprog(*args, **kwargs)


def convex_hull(*args, **kwargs):
    """:class:`scipy.spatial.ConvexHull`."""
    from scipy.spatial import ConvexHull

    return ConvexHull(*args, **kwargs)


def halfspace_intersection(*args, **kwargs):
    """:class:`scipy.spatial.HalfspaceIntersection`."""
    from scipy.spatial import HalfspaceIntersection

    return HalfspaceIntersection(*args, **kwargs)


def solve_triangular(*args, **kwargs):
    """:func:`scipy.linalg.solve_triangular`."""
    from scipy.linalg import solve_triangular as _solve_triangular

    return _solve_triangular(*args, **kwargs)
