"""The scipy functions the library uses, imported on first use, and the LP layer on top.

``scipy.optimize`` and ``scipy.spatial`` take about as long to import as numba
itself; an estimator in a control loop that never asks for an LP centre or a
polytope volume should not pay for them at ``import setmembership``.

The LP layer (:func:`row_normalise`, :func:`support_lp`, :func:`chebyshev_lp`)
is shared by :mod:`setmembership.sets` and the polytope estimator. HiGHS works
with absolute feasibility tolerances; on thin sets with badly scaled columns
its answer can be "infeasible" (or a negative inscribed radius) for a set that
has points. An answer of that kind is therefore not final: the LP is solved
again with the variables Jacobi-scaled (powers of two, rows re-normalised), and
every primal point returned is checked against the original rows (and every
dual against the objective), other HiGHS algorithms being tried when a solve
fails numerically.
"""

import math

import numpy as np

__all__ = [
    "linprog",
    "convex_hull",
    "halfspace_intersection",
    "solve_triangular",
    "lp_options",
    "row_norms",
    "row_normalise",
    "LPResult",
    "support_lp",
    "chebyshev_lp",
    "tiebreak_lp",
    "support_or_relax",
    "sparse_coordinate_bounds",
    "sparse_counters",
    "unique_chebyshev_lp",
]


def linprog(*args, **kwargs):
    """:func:`scipy.optimize.linprog`. ``args`` and ``kwargs`` are passed on."""
    from scipy.optimize import linprog as _linprog

    return _linprog(*args, **kwargs)


def convex_hull(*args, **kwargs):
    """:class:`scipy.spatial.ConvexHull`. ``args`` and ``kwargs`` are passed on."""
    from scipy.spatial import ConvexHull

    return ConvexHull(*args, **kwargs)


def halfspace_intersection(*args, **kwargs):
    """:class:`scipy.spatial.HalfspaceIntersection`. ``args`` and ``kwargs`` are passed on."""
    from scipy.spatial import HalfspaceIntersection

    return HalfspaceIntersection(*args, **kwargs)


def solve_triangular(*args, **kwargs):
    """:func:`scipy.linalg.solve_triangular`. ``args`` and ``kwargs`` are passed on."""
    from scipy.linalg import solve_triangular as _solve_triangular

    return _solve_triangular(*args, **kwargs)


# ----------------------------------------------------------------------------
# LP layer
# ----------------------------------------------------------------------------

def row_norms(A):
    """Euclidean norms of the rows of ``A``, without underflow or overflow."""
    A = np.asarray(A, dtype=np.float64)
    if A.shape[1] == 0:
        return np.zeros(A.shape[0])
    s = np.abs(A).max(axis=1)
    safe = np.where(s > 0, s, 1.0)
    return s * np.sqrt(((A / safe[:, None]) ** 2).sum(axis=1))


def row_normalise(A, b, lower=None, upper=None):
    r"""Unit-norm rows :math:`\hat a_i = a_i/\lVert a_i\rVert`, :math:`\hat b_i = b_i/\lVert a_i\rVert`.

    ``A``, ``b``: the half-spaces ``A x <= b``; ``lower``, ``upper``: an optional box containing the set.

    Zero rows are left out (the caller decides what :math:`0 \le b_i` means).
    With a box ``[lower, upper]`` known to contain the set, each
    :math:`\hat b_i` is clipped to :math:`[h^-_i - w_i, h^+_i + w_i]`, with
    :math:`h^\pm_i` the extremes of :math:`\hat a_i^\top x` over the box and
    :math:`w_i = 1 + h^+_i - h^-_i`. Inside the box this changes no point of the
    set (a row beyond :math:`h^+` is redundant, one below :math:`h^-` makes the
    set empty either way) and keeps every right-hand side finite and of the size
    of the box: a row with a tiny :math:`a_i` would otherwise give HiGHS a
    right-hand side of 1e20 or more, which it reads as infinite (a model error
    for a lower side).

    Returns
    -------
    An, bn : ndarray
    nonzero : ndarray of bool
        Which rows of ``A`` were kept.
    """
    nrm = row_norms(A)
    nz = nrm > 0
    with np.errstate(over="ignore"):
        An = A[nz] / nrm[nz, None]
        bn = b[nz] / nrm[nz]
    if lower is not None:
        hmax = np.maximum(An * lower, An * upper).sum(axis=1)
        hmin = np.minimum(An * lower, An * upper).sum(axis=1)
        w = 1.0 + (hmax - hmin)
        bn = np.clip(bn, hmin - w, hmax + w)
    return An, bn, nz


def lp_options():
    """HiGHS options of every LP of the library: feasibility tolerances ``config.LP_SOLVER_TOL``."""
    from .. import config

    tol = config.LP_SOLVER_TOL
    return {"primal_feasibility_tolerance": tol, "dual_feasibility_tolerance": tol}


def _column_scale(An):
    """Jacobi scale of the variables: ``D_j = 2**-round(log2(rms of column j))`` (exact in binary)."""
    rms = np.sqrt((An * An).mean(axis=0)) if An.shape[0] else np.ones(An.shape[1])
    D = np.ones(An.shape[1])
    ok = rms > 0
    D[ok] = 2.0 ** -np.round(np.log2(rms[ok]))
    return D


class LPResult:
    """Outcome of :func:`support_lp` or :func:`chebyshev_lp`.

    Attributes
    ----------
    status : {"optimal", "unbounded", "infeasible", "failed"}
    x : ndarray or None
        Primal point in the original variables.
    value : float
        Objective at ``x`` (support value; for :func:`chebyshev_lp` the inscribed
        radius at ``x``, evaluated on the rows).
    lam : ndarray or None
        Dual multipliers ``>= 0`` of the original rows (support LPs only).
    violation : float
        ``max_i (a_i' x - b_i)`` on the original rows (``-inf`` without ``x``).
    results : list
        The raw scipy results, one per LP solved.
    message : str
    """

    __slots__ = ("status", "x", "value", "lam", "violation", "results", "message", "radius_lp", "dual_error")

    def __init__(self, status, x=None, value=math.nan, lam=None, violation=-math.inf, results=(), message=""):
        self.status, self.x, self.value, self.lam = status, x, value, lam
        self.violation, self.results, self.message = violation, list(results), message
        self.radius_lp = math.nan
        self.dual_error = math.inf

    def quality(self, tol):
        """Sort key: verified answers first (within ``tol``), then by the sum of primal and dual errors."""
        bad = self.violation > tol or self.dual_error > tol * (1.0 + abs(self.value))
        return (bad, max(self.violation, 0.0) + self.dual_error)


def _polish(d, An, bn, x, lam):
    """Refine an LP answer on its active rows (those with ``lam > 0``), in scaled variables.

    HiGHS' tolerances are absolute in its own scaling; on badly scaled problems its
    point can be off the active rows and its multipliers leave a dual residual
    ``An'lam - d`` large enough to spoil a certificate. A least-squares solve on the
    active rows removes both when the active set is right; each part is kept only
    if it is better (dual: ``lam >= 0`` and a smaller residual; primal: a smaller
    largest violation).
    """
    act = np.flatnonzero(lam > 0)
    if act.size == 0 or act.size > An.shape[1]:
        return x, lam
    D = _column_scale(An)
    Aa = An[act] * D
    try:
        lam_a = np.linalg.lstsq(Aa.T, d * D, rcond=None)[0]
        z = np.linalg.lstsq(Aa, bn[act] - An[act] @ x, rcond=None)[0]
    except np.linalg.LinAlgError:
        return x, lam
    if (lam_a >= 0).all():
        lam2 = np.zeros_like(lam)
        lam2[act] = lam_a
        if np.abs(An.T @ lam2 - d).sum() < np.abs(An.T @ lam - d).sum():
            lam = lam2
    x2 = x + z * D
    if np.isfinite(x2).all() and (An @ x2 - bn).max() < (An @ x - bn).max():
        x = x2
    return x, lam


# Solves tried in turn until one is verified: plain; variables Jacobi-scaled; then, for
# HiGHS failures ("solve error", "unknown" status), dual simplex without presolve and
# the interior-point method, both on the scaled variables and bounded in time.
_ATTEMPTS = (
    (False, "highs", True),
    (True, "highs", True),
    (True, "highs-ds", False),
    (True, "highs-ipm", True),
)


def _call(c, A, b, n_free, method, presolve):
    opts = lp_options()
    if not presolve:
        opts["presolve"] = False
    if method != "highs":
        # only the fallbacks: bounded in time, HiGHS can stall on a badly conditioned LP
        from .. import config

        opts["time_limit"] = config.LP_FALLBACK_TIME_LIMIT
    return linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * n_free, method=method, options=opts)


def _support_once(d, An, bn, D, method="highs", presolve=True):
    """One HiGHS solve of ``max d'x`` over unit rows, variables scaled by ``D`` (or not)."""
    n = d.shape[0]
    if D is None:
        A, b, s, c = An, bn, None, d
    else:
        B = An * D
        s = row_norms(B)
        s = np.where(s > 0, s, 1.0)
        A, b, c = B / s[:, None], bn / s, d * D
    res = _call(-c, A, b, n, method, presolve)
    if res.status == 3:
        return LPResult("unbounded", value=math.inf, results=[res], message=res.message)
    if res.status == 2:
        return LPResult("infeasible", value=-math.inf, results=[res], message=res.message)
    if res.status != 0 or res.x is None:
        return LPResult("failed", results=[res], message=res.message)
    x = np.asarray(res.x, dtype=np.float64)
    marg = getattr(getattr(res, "ineqlin", None), "marginals", None)
    lam = None if marg is None else np.maximum(-np.asarray(marg, dtype=np.float64), 0.0)
    if D is not None:
        x = x * D
        if lam is not None:
            lam = lam / s  # duals of the scaled rows -> duals of the unit rows
    if lam is not None:
        x, lam = _polish(d, An, bn, x, lam)
    x = x + 0.0  # no -0.0
    viol = float((An @ x - bn).max()) if An.shape[0] else -math.inf
    out = LPResult("optimal", x=x, value=float(d @ x), lam=lam, violation=viol, results=[res], message=res.message)
    if lam is not None:
        # objective error the dual residual allows at the size of x
        out.dual_error = float(np.abs(An.T @ lam - d) @ (np.abs(x) + 1.0))
    return out


def support_lp(d, An, bn, tol):
    r"""Maximise ``d'x`` over ``{An x <= bn}`` (unit-norm rows), with a scaled retry.

    Each optimal answer is polished on its active rows (see ``_polish``). The
    plain solve is accepted when it is unbounded, or optimal with its point
    violating no row by more than ``tol`` (distance units) and a dual residual
    that allows an objective error of at most ``tol * (1 + |value|)``.
    Otherwise (HiGHS "infeasible", a solver failure, or an answer outside these
    limits) the LP is solved again with Jacobi-scaled variables; if that is
    neither verified nor "infeasible"/"unbounded", dual simplex without
    presolve and the interior-point method follow (time-limited by
    ``config.LP_FALLBACK_TIME_LIMIT``). The best answer is returned (a verified
    one first, then the smaller primal plus dual error). An "unbounded" is only
    believed with a recession ray that checks. ``"infeasible"`` is only returned
    when no solve found a point; the caller decides with :func:`chebyshev_lp`
    whether the set is empty.

    Parameters
    ----------
    d : ndarray, shape (n,)
    An, bn : ndarray
        Unit-norm rows and finite right-hand sides (see :func:`row_normalise`).
    tol : float
        Accepted violation of the primal point, in distance units.

    Returns
    -------
    LPResult
    """
    tries, results = [], []
    for k, (scaled, method, presolve) in enumerate(_ATTEMPTS):
        if k >= 2 and any(t.status in ("infeasible", "unbounded") for t in tries):
            break  # the other algorithms only for failures and unverified optima
        r = _support_once(d, An, bn, _column_scale(An) if scaled else None, method, presolve)
        results += r.results
        if r.status == "unbounded" and not _has_ray(d, An):
            r.status = "failed"  # HiGHS' "unbounded" without a ray: numerical trouble
            r.message = "unbounded claimed without a ray: " + r.message
        tries.append(r)
        if r.status == "unbounded" or (r.status == "optimal" and not r.quality(tol)[0]):
            break
    cands = [r for r in tries if r.status == "optimal"]
    if cands:
        best = min(cands, key=lambda r: r.quality(tol))
    else:
        by_status = {r.status: r for r in tries}
        best = by_status.get("unbounded") or by_status.get("infeasible") or tries[-1]
    best.results = results
    return best


def _polish_centre(An, bn, x, res):
    """Refine a Chebyshev point on its active rows (``lam > 0``): ``a_i'x + r = b_i`` by least squares.

    Kept only if the radius evaluated on all rows grows (see ``_polish``).
    """
    marg = getattr(getattr(res, "ineqlin", None), "marginals", None)
    if marg is None:
        return x
    act = np.flatnonzero(-np.asarray(marg, dtype=np.float64) > 0)
    n = An.shape[1]
    if act.size == 0 or act.size > n + 1:
        return x
    D = _column_scale(An)
    r0 = float((bn - An @ x).min())
    M = np.hstack([An[act] * D, np.ones((act.size, 1))])
    try:
        z = np.linalg.lstsq(M, bn[act] - An[act] @ x - r0, rcond=None)[0]
    except np.linalg.LinAlgError:
        return x
    x2 = x + z[:n] * D
    if np.isfinite(x2).all() and float((bn - An @ x2).min()) > r0:
        return x2
    return x


def _has_ray(d, An):
    """Whether ``{An x <= bn}`` has a recession direction ``r`` with ``d'r > 0`` (checked).

    The LP ``max d'r`` s.t. ``An r <= 0``, ``d'r <= 1`` has no right-hand side to be
    badly scaled; its answer is accepted when the ray satisfies every row to rounding.
    """
    n = d.shape[0]
    res = _call(-d, np.vstack([An, d[None, :]]), np.r_[np.zeros(An.shape[0]), 1.0], n, "highs", True)
    if res.status != 0 or res.x is None or not -res.fun > 0.5:
        return False
    r = np.asarray(res.x, dtype=np.float64)
    size = float(np.abs(r).max())
    return bool(size > 0 and (An @ r <= 1e-12 * size).all() and d @ r > 0.5)


def _chebyshev_once(An, bn, D, method="highs", presolve=True):
    n = An.shape[1]
    if D is None:
        A, b, rc = An, bn, np.ones(An.shape[0])
    else:
        B = An * D
        s = row_norms(B)
        s = np.where(s > 0, s, 1.0)
        A, b, rc = B / s[:, None], bn / s, 1.0 / s
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    res = _call(cost, np.hstack([A, rc[:, None]]), b, n + 1, method, presolve)
    if res.status == 3:
        return LPResult("unbounded", value=math.inf, results=[res], message=res.message)
    if res.status != 0 or res.x is None:
        return LPResult("failed" if res.status != 2 else "infeasible", results=[res], message=res.message)
    x = np.asarray(res.x[:n], dtype=np.float64)
    if D is not None:
        x = x * D
    x = _polish_centre(An, bn, x, res) + 0.0
    r_eval = float((bn - An @ x).min())
    out = LPResult("optimal", x=x, value=r_eval, violation=-r_eval, results=[res], message=res.message)
    out.radius_lp = float(res.x[n])
    return out


def chebyshev_lp(An, bn, bounded=False):
    r"""Largest inscribed ball of ``{An x <= bn}`` (unit rows): ``max r`` s.t. ``An x + r <= bn``.

    ``value`` is the radius *at the returned point*, evaluated on the rows,
    :math:`\min_i (\hat b_i - \hat a_i^\top x)`: a lower bound of the optimal
    radius up to rounding, negative when the set is empty (then ``x`` nearly
    minimises the largest violation). When the plain solve gives a negative
    radius, or fails, the LP is solved again with Jacobi-scaled variables and
    the point with the larger evaluated radius is kept: HiGHS can report a
    radius of about ``-1e-10`` for a non-empty set that is thin and badly
    scaled. ``radius_lp`` holds the LP's own radius of the kept solve.

    Parameters
    ----------
    An, bn : ndarray
        Unit-norm rows and finite right-hand sides.
    bounded : bool
        The set is known to be bounded: an "unbounded" from HiGHS is then a
        numerical failure, and the next solve is tried.

    Returns
    -------
    LPResult
        ``status`` ``"optimal"``, ``"unbounded"`` (arbitrarily large balls; no
        ``x``) or ``"failed"`` (every solve failed; ``message`` says why).
    """
    tries, results = [], []
    for scaled, method, presolve in _ATTEMPTS:
        if len(tries) >= 2 and any(t.status in ("optimal", "unbounded") for t in tries):
            break  # the other algorithms only for solver failures
        r = _chebyshev_once(An, bn, _column_scale(An) if scaled else None, method, presolve)
        if bounded and r.status == "unbounded":
            r.status = "failed"
            r.message = "unbounded claimed for a bounded set: " + r.message
        tries.append(r)
        results += r.results
        if r.status == "unbounded" or (r.status == "optimal" and r.value >= 0.0):
            break
    if not any(t.status in ("optimal", "unbounded") for t in tries):
        r = _chebyshev_framed(An, bn)  # HiGHS takes |b| >= 1e20 as infinite: solve in a moved, scaled frame
        if r is not None:
            tries.append(r)
            results += r.results
    cands = [r for r in tries if r.status == "optimal"]
    if cands:
        best = max(cands, key=lambda r: r.value)
    else:
        best = next((r for r in tries if r.status == "unbounded"), tries[-1])
    best.results = results
    return best


def _chebyshev_framed(An, bn):
    r"""The Chebyshev LP in the frame :math:`x = x_0 + s z`, :math:`r = s
ho` (``None`` if no frame helps).

    :math:`x_0` is the midpoint of the axis-aligned rows' bounds (0 on an axis
    without both), :math:`s` the largest :math:`|b_i - a_i^\top x_0|`: a set far
    from the origin (entries near 1e150), or tiny, is then posed with data of
    order one. The ball's geometry is unchanged by a translation and a uniform
    scaling, so the answer is the same LP's; its radius is evaluated on the
    original rows as every answer is.
    """
    n = An.shape[1]
    lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    nz = np.abs(An) > 0
    axis = np.flatnonzero(nz.sum(axis=1) == 1)
    for i in axis:
        j = int(np.flatnonzero(nz[i])[0])
        v = bn[i] / An[i, j]
        if An[i, j] > 0:
            hi[j] = min(hi[j], v)
        else:
            lo[j] = max(lo[j], v)
    both = np.isfinite(lo) & np.isfinite(hi)
    x0 = np.where(both, 0.5 * lo + 0.5 * hi, 0.0)
    with np.errstate(over="ignore", invalid="ignore"):
        rhs = bn - An @ x0
    scale = float(np.abs(rhs).max()) if rhs.size else 0.0
    if not (math.isfinite(scale) and scale > 0.0) or (not x0.any() and 1e-8 < scale < 1e8):
        return None
    r = _chebyshev_once(An, rhs / scale, None)
    if r.status != "optimal":
        return r
    x = x0 + scale * r.x
    r_eval = float((bn - An @ x).min())
    out = LPResult("optimal", x=x, value=r_eval, violation=-r_eval, results=r.results, message=r.message)
    out.radius_lp = scale * r.radius_lp
    return out


def support_or_relax(d, An, bn, tol, chebyshev):
    r""":func:`support_lp`, and an answer for a set that HiGHS calls infeasible but is not empty.

    ``d``: the direction; ``An``, ``bn``: unit rows; ``tol`` and ``chebyshev`` as below.

    When both solves of :func:`support_lp` fail or say "infeasible",
    ``chebyshev()`` (the caller's, usually cached, :func:`chebyshev_lp` and its
    emptiness rule) decides. If it returns ``None`` the set is empty and the
    answer is ``"infeasible"``. Otherwise it returns the radius ``r`` of a
    point of the set evaluated on the rows (``r`` may be slightly negative
    within the emptiness tolerance, or ``-tol``-sized for a thin set). The
    support is then taken over the relaxed set ``{An x <= bn + delta}`` with
    ``delta = 2 max(0, -r) + tol`` (then ``delta`` ten times larger if needed),
    which contains the set: a support value or dual bound of the relaxed set
    (computed with ``bn + delta``) is an upper bound for the set itself.
    ``LPResult.message`` then says ``"relaxed by <delta>"``.

    Returns
    -------
    result : LPResult
    delta : float
        The relaxation used (0.0 when none was needed).
    """
    res = support_lp(d, An, bn, tol)
    if res.status in ("optimal", "unbounded"):
        return res, 0.0
    r = chebyshev()
    if r is None:
        return LPResult("infeasible", value=-math.inf, results=res.results, message="the set is empty"), 0.0
    results = list(res.results)
    delta = 2.0 * max(0.0, -r) + tol
    for _ in range(2):
        relaxed = support_lp(d, An, bn + delta, tol)
        results += relaxed.results
        if relaxed.status in ("optimal", "unbounded"):
            relaxed.results = results
            relaxed.message = f"relaxed by {delta:.3g}"
            return relaxed, delta
        delta *= 10.0
    raise RuntimeError(f"support LP failed on a non-empty set: {res.message}")


def tiebreak_lp(An, bn, r1, reference):
    r"""Stage 2 of the tie-broken Chebyshev centre of :math:`\{x : \hat A x \le \hat b\}` (unit rows).

    ``An``, ``bn``: the unit rows and right-hand sides.

    Among the centres whose inscribed radius is within ``config.LP_TIE_RTOL`` of
    the optimum ``r1``, the one closest to ``reference`` in the L1 norm: variables
    :math:`(x, r, t)`, minimise :math:`\sum t` subject to :math:`\hat a_i^\top x + r
    \le \hat b_i`, :math:`r \ge r_{\min}`, :math:`|x - \text{reference}| \le t`.

    Returns
    -------
    scipy.optimize.OptimizeResult
        HiGHS's result; ``x[:n]`` is the point when ``status == 0``.
    """
    from .. import config

    K, n = An.shape
    r_min = r1 - config.LP_TIE_RTOL * abs(r1)
    A2 = np.zeros((K + 1 + 2 * n, 2 * n + 1))
    A2[:K, :n] = An
    A2[:K, n] = 1.0
    A2[K, n] = -1.0
    eye = np.eye(n)
    A2[K + 1:K + 1 + n, :n] = eye
    A2[K + 1:K + 1 + n, n + 1:] = -eye
    A2[K + 1 + n:, :n] = -eye
    A2[K + 1 + n:, n + 1:] = -eye
    b2 = np.concatenate([bn, [-r_min], reference, -reference])
    c2 = np.r_[np.zeros(n + 1), np.ones(n)]
    return linprog(c2, A_ub=A2, b_ub=b2, bounds=[(None, None)] * (n + 1) + [(0, None)] * n, method="highs",
                   options=lp_options())


# ----------------------------------------------------------------------------
# Sparse LPs (the trajectory polytope)
# ----------------------------------------------------------------------------

#: Process-wide tally of the sparse LPs solved by :func:`sparse_coordinate_bounds`.
sparse_counters = {"lps": 0}


def sparse_coordinate_bounds(A, rhs, bounds, columns):
    r"""The range :math:`[\min x_j, \max x_j]` over :math:`\{x : A x \le \text{rhs}\}` of each ``j`` in ``columns``.

    Two LPs per column, by HiGHS on the sparse matrix (the options of
    :func:`lp_options`). This is the LP of a polytope with many variables and few
    entries per row (the trajectory polytope, :math:`N n` variables): the dense
    incremental simplex of :mod:`setmembership.lp.dual_simplex` would keep an
    :math:`N n \times N n` basis inverse and dense rows of that width, which does
    not fit it.

    Parameters
    ----------
    A : scipy.sparse matrix (m, p)
    rhs : ndarray (m,)
    bounds : list of (low, high)
        Variable bounds (``None`` for none), as :func:`scipy.optimize.linprog` takes them.
    columns : sequence of int

    Returns
    -------
    lower, upper : ndarray (len(columns),)

    Raises
    ------
    ValueError
        When no point satisfies the rows and bounds (an empty set).
    RuntimeError
        When HiGHS fails otherwise.
    """
    p = A.shape[1]
    cols = list(columns)
    out_lo, out_hi = np.empty(len(cols)), np.empty(len(cols))
    opts = lp_options()
    for k, j in enumerate(cols):
        for sign, out in ((1.0, out_lo), (-1.0, out_hi)):
            c = np.zeros(p)
            c[j] = sign
            res = linprog(c, A_ub=A, b_ub=rhs, bounds=bounds, method="highs", options=opts)
            sparse_counters["lps"] += 1
            if res.status == 2:
                raise ValueError("no point satisfies the rows and the bounds (empty set)")
            if res.status != 0:
                raise RuntimeError(f"sparse LP failed: {res.message}")
            out[k] = sign * res.fun
    return out_lo, out_hi


def unique_chebyshev_lp(A, b, x0):
    r"""The Chebyshev centre of :math:`\{x : A x \le b\}` by one HiGHS LP, recentred at ``x0``; ``None`` unless unique.

    HiGHS' dual simplex without presolve on :math:`\max r` s.t.
    :math:`\hat a_i^\top d + r \le (b_i - a_i^\top x_0)/\lVert a_i\rVert`. The optimum
    is unique when ``n + 1`` rows with linearly independent :math:`(\hat a_i, 1)` carry
    multipliers above ``1e-9`` times the largest (strict complementarity); then no
    tie-break is needed. The exact polytope's fallback when its compiled centre
    (:mod:`setmembership.lp.centre`) has no certificate.

    Parameters
    ----------
    A : ndarray (K, n)
        Rows (nonzero).
    b : ndarray (K,)
    x0 : ndarray (n,)
        A point inside (keeps the numbers small).

    Returns
    -------
    (x, radius) or None
        ``radius`` the evaluated radius at ``x`` (positive).
    """
    n = A.shape[1]
    nr = row_norms(A)
    An = A / nr[:, None]
    bn = (b - A @ x0) / nr
    Ac = np.hstack([An, np.ones((An.shape[0], 1))])
    c = np.zeros(n + 1)
    c[n] = -1.0
    opts = dict(lp_options(), presolve=False)
    try:
        res = linprog(c, A_ub=Ac, b_ub=bn, bounds=[(None, None)] * (n + 1), method="highs-ds", options=opts)
    except ValueError:
        return None
    if res.status != 0 or res.x is None or getattr(res, "ineqlin", None) is None:
        return None
    lam = -np.asarray(res.ineqlin.marginals, dtype=float)
    top = float(lam.max()) if lam.size else 0.0
    act = lam > 1e-9 * max(top, 1e-300)
    if int(act.sum()) < n + 1 or np.linalg.matrix_rank(Ac[act]) < n + 1:
        return None
    d = res.x[:n] + 0.0
    radius = float((bn - An @ d).min())
    if not radius > 0.0:
        return None
    return x0 + d, radius
