"""Helpers shared by the set classes: argument checks, read-only copies, 2-D polygons."""

import numpy as np

from .._validation import as_float_array, as_nonnegative_scalar, as_vector

__all__ = []


def _frozen(arr):
    """A private read-only copy of ``arr``."""
    out = np.array(arr, dtype=np.float64, copy=True, order="C")
    out.flags.writeable = False
    return out


def _as_points(x, name, n):
    """``x`` as a 2-D ``(k, n)`` float array and whether it was a single point."""
    arr = as_float_array(x, name, ndim=(1, 2))
    if arr.shape[-1] != n:
        want = f"({n},) or (k, {n})"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.ndim == 1:
        return arr.reshape(1, n), True
    return arr, False


def _as_tol(tol):
    return as_nonnegative_scalar(tol, "tol")


def _as_num(num, minimum=3):
    if isinstance(num, (bool, np.bool_)) or not isinstance(num, (int, np.integer)):
        raise ValueError(f"num must be an integer, got {num!r}")
    if num < minimum:
        raise ValueError(f"num must be at least {minimum}, got {num}")
    return int(num)


def _as_dims(dims, n):
    """Validate ``dims``: a non-empty sequence of distinct axis indices in ``[0, n)``."""
    try:
        items = list(dims)
    except TypeError:
        raise ValueError(f"dims must be a sequence of axis indices, got {dims!r}") from None
    if not items:
        raise ValueError("dims must not be empty")
    out = []
    for d in items:
        if isinstance(d, (bool, np.bool_)) or not isinstance(d, (int, np.integer)):
            raise ValueError(f"dims must hold integers, got {d!r}")
        if not 0 <= int(d) < n:
            raise ValueError(f"dims entries must lie in [0, {n}), got {int(d)}")
        out.append(int(d))
    if len(set(out)) != len(out):
        raise ValueError(f"dims must be distinct, got {out}")
    return np.array(out, dtype=np.intp)


def _require_2d(obj):
    if obj.n != 2:
        raise ValueError(
            f"boundary() needs a 2-D set, this {type(obj).__name__} has n={obj.n}; "
            "use project(dims) first"
        )


def _array_text(arr):
    return repr(arr.tolist()) if arr.size <= 64 else np.array2string(arr, threshold=16)


def _monotone_chain(points):
    """Convex hull of 2-D points, counter-clockwise, collinear points removed.

    Returns a ``(h, 2)`` array: ``h = 1`` for a single point, ``h = 2`` for a
    segment.
    """
    pts = np.unique(points, axis=0)  # sorted lexicographically
    if pts.shape[0] <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])
    return hull


def _polygon_halfspaces(vertices):
    """H-representation (unit-norm rows) of the convex hull of CCW polygon vertices.

    Handles a point (``h = 1``) and a segment (``h = 2``) as well.
    """
    h = vertices.shape[0]
    if h == 1:
        p = vertices[0]
        A = np.vstack([np.eye(2), -np.eye(2)])
        return A, np.concatenate([p, -p])
    if h == 2:
        p, q = vertices
        u = (q - p) / np.linalg.norm(q - p)
        nrm = np.array([u[1], -u[0]])
        A = np.vstack([nrm, -nrm, u, -u])
        return A, np.array([nrm @ p, -(nrm @ p), u @ q, -(u @ p)])
    rows, rhs = [], []
    for i in range(h):
        a, c = vertices[i], vertices[(i + 1) % h]
        e = c - a
        nrm = np.array([e[1], -e[0]]) / np.linalg.norm(e)
        rows.append(nrm)
        rhs.append(nrm @ a)
    return np.array(rows), np.array(rhs)


def _closed_polygon_boundary(vertices, num):
    """Points along a closed polygon through all ``vertices`` (CCW), first == last."""
    cyc = np.vstack([vertices, vertices[:1]])
    seg = np.linalg.norm(np.diff(cyc, axis=0), axis=1)
    s_vert = np.concatenate([[0.0], np.cumsum(seg)])
    total = s_vert[-1]
    extra = max(num - cyc.shape[0], 0)
    if total == 0.0 or extra == 0:
        return cyc
    s_extra = np.linspace(0.0, total, extra + 2)[1:-1]
    s = np.sort(np.concatenate([s_vert, s_extra]))
    x = np.interp(s, s_vert, cyc[:, 0])
    y = np.interp(s, s_vert, cyc[:, 1])
    out = np.column_stack([x, y])
    out[-1] = out[0]
    return out


# ----------------------------------------------------------------------------
# Ellipsoid


def _box_bounds(lower, upper):
    """``lower`` and ``upper`` as float vectors of one length n >= 1 with upper > lower elementwise."""
    lo = as_vector(lower, "lower")
    if lo.shape[0] < 1:
        raise ValueError("lower must have length at least 1")
    hi = as_vector(upper, "upper", lo.shape[0])
    bad = ~(hi > lo)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"upper must be strictly greater than lower; at index {i}: "
            f"lower={lo[i]}, upper={hi[i]}"
        )
    return lo, hi
