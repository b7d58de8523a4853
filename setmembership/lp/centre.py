r"""The tie-broken Chebyshev centre of a small polytope in one compiled call, on the incremental LP's simplex.

The exact polytope's facets (tens to a few hundred rows) and the parallelotope's
:math:`2n` rows are given anew at each call; there is no store to grow and no
basis to keep, and the Python set-up of :class:`~setmembership.lp.halfspaces.HalfspaceLP`
(about 0.2 ms) would be most of the time at small :math:`n`. :func:`tiebroken_centre`
poses the same two LPs as :meth:`HalfspaceLP.chebyshev` and :meth:`HalfspaceLP.tiebreak`
and solves them in one compiled call by the same kernels: the bounded simplex
:func:`setmembership.lp.dual_simplex.simplex` (dual on perturbed costs, then a primal
cleanup on the true ones, as ``IncrementalLP`` does) and the certificate
:func:`setmembership.lp.certify.certify_basis` with its :func:`~setmembership.lp.certify.verdict`.

**Stage 1** (variables :math:`(x, r)`, :math:`p = n + 1`):

.. math:: \max r \quad\text{s.t.}\quad \hat a_i^\top x + r \le \hat b_i,\quad L \le x \le U,

from the bounds' basis (:math:`x_j \ge L_j`, an artificial :math:`r \le M`), which is
dual feasible; the answer must be certified, the artificial bound out of the basis and
the evaluated radius positive. With ``unique_shortcut`` a certified *unique* optimum is
the centre.

**Stage 2** (the tie-break, variables :math:`(x, r, t)`, :math:`p = 2n + 1`):
:math:`\max -\sum_j t_j` s.t. the same rows, :math:`r \ge r_{\min} = r_1 -
\text{LP\_TIE\_RTOL}\,|r_1|`, :math:`\pm(x_j - x^{ref}_j) \le t_j`, by the primal simplex
from the stage-1 vertex (its basis, plus for each :math:`j` the side of
:math:`|x_j - x^{ref}_j|` that is active there). Its optimum must be certified and
unique: then it is the point of every exact solver of the same LP.

Cost: each pivot scans the :math:`K` rows (:math:`O(K p)`) and updates the
:math:`p \times p` basis inverse (:math:`O(p^2)`); stage 1 takes about :math:`p`
pivots from the bounds. A ``None`` answer (counted in :data:`counters`, by reason)
sends the caller to HiGHS.
"""

import math
import threading

import numba
import numpy as np

from .certify import certify_basis, verdict
from .dual_simplex import _K, OPTIMAL, _normal_into, refactor, simplex

__all__ = ["centre_kernel", "tiebroken_centre", "counters", "REASONS"]

#: Process-wide tallies of :func:`tiebroken_centre`: centres it gave, and the calls that had
#: to go to HiGHS, by reason.
counters = {"certified": 0, "highs": 0, "reasons": {}}

#: The reason of each negative code of :func:`centre_kernel`.
REASONS = {-1: "stage 1 not certified", -2: "stage 1 radius not positive", -3: "stage 1 uniqueness undecided",
           -4: "tie-break not certified", -5: "tie-break optimum not unique",
           -6: "tie-break uniqueness undecided", -7: "stage 1 at the artificial bound"}

_BAD_BOX = -100  # not a reason: the box argument is refused
_MODES = np.array([0, 1, 0], dtype=np.int64)  # dual, primal, no free rows (see centre_kernel)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _perturbed_costs(G, h, E, hE, lo, up, c, cp, basis, Binv, z, lam, M, dtol, eps):
    # IncrementalLP._run's start from a dual feasible basis: c' = c + N_B' delta (delta > 0, spread), so
    # that the dual simplex on c' does not stall; False when the basis is singular or not dual feasible
    p = c.shape[0]
    ps = G.shape[1]
    me = E.shape[0]
    if not refactor(G, h, E, hE, lo, up, c, basis, Binv, z, lam, M):
        return False
    top = 0.0
    cn = 0.0
    for k in range(p):
        top = max(top, abs(lam[k]))
        cn = max(cn, abs(c[k]))
    top += cn
    for k in range(p):
        if lam[k] < -dtol * top:
            return False
    for j in range(p):
        cp[j] = c[j]
    for k in range(p):
        frac = (k + 1) * 0.6180339887498949
        frac -= math.floor(frac)
        delta = eps * top * (0.5 + frac) + max(-lam[k], 0.0)
        _normal_into(basis[k], M[0], G, E, p, ps, me)  # M is scratch here
        for j in range(p):
            cp[j] += M[0, j] * delta
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _min_slack(An, bn, x):
    K, n = An.shape
    r = math.inf
    for i in range(K):
        t = bn[i]
        for j in range(n):
            t -= An[i, j] * x[j]
        r = min(r, t)
    return r


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _stage2_setup(n, ref, x1, basis1, E, hE, c2, lo2, up2, basis2, L, U, r_min):
    # the tie-break's extra rows, bounds, objective and start basis (stage-1 codes mapped)
    p1 = n + 1
    p2 = 2 * n + 1
    me = 2 * n
    for k in range(me):
        for j in range(p2):
            E[k, j] = 0.0
    for j in range(n):
        E[j, j] = 1.0
        E[j, n + 1 + j] = -1.0
        E[n + j, j] = -1.0
        E[n + j, n + 1 + j] = -1.0
        hE[j] = ref[j]
        hE[n + j] = -ref[j]
    for j in range(p2):
        c2[j] = -1.0 if j > n else 0.0
        lo2[j] = -math.inf
        up2[j] = math.inf
    for j in range(n):
        lo2[j] = L[j]
        up2[j] = U[j]
    lo2[n] = r_min
    for k in range(p1):
        b = basis1[k]
        if b == n:
            return False  # the (artificial) upper bound of r: no vertex of the tie-break here
        if b < p1:
            basis2[k] = b
        elif b < 2 * p1:
            basis2[k] = b - p1 + p2
        else:
            basis2[k] = b - 2 * p1 + 2 * p2 + me
    for j in range(n):
        basis2[p1 + j] = 2 * p2 + j if x1[j] >= ref[j] else 2 * p2 + n + j
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _point_start(An, bn, x0, lo, up, basis, Ef, hEf):
    # the primal start at (x0 clipped to the box, min_i slack_i): free rows z = that point
    # (IncrementalLP's free_point start); False if the point is not finite
    p = basis.shape[0]
    n = p - 1
    for k in range(p):
        for j in range(p):
            Ef[k, j] = 1.0 if k == j else 0.0
        basis[k] = 2 * p + k
    for j in range(n):
        hEf[j] = min(max(x0[j], lo[j]), up[j])
    hEf[n] = _min_slack(An, bn, hEf[:n])
    return abs(hEf[n]) < math.inf


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def centre_kernel(An, bn, x0, L, U, ref, unique_shortcut, G, V1, B1, E1, hE1, V2, Binv2, E2, hE2, work, info, chk,
                  basis1, basis2, inb, rs, ic, tols, vtol, tie_rtol, feas_tol, every, iter_factor, eps, xout):
    r"""Both stages (see the module notes) in one call; returns ``(code, radius)``, the centre in ``xout``.

    Code 1: the unique stage-1 optimum; 2: the tie-break's point; negative: the reason
    to ask HiGHS (:data:`REASONS`), or -100 for a box that is not finite with ``L <= U``.
    Every array the simplex kernel sees is a whole C-contiguous array (or a row of one),
    as in :class:`~setmembership.lp.dual_simplex.IncrementalLP`, so that the kernels
    compiled for it serve here too.

    Parameters
    ----------
    An, bn : float64 arrays (K, n), (K,)
        Unit rows and right-hand sides.
    x0 : float64 array (n,)
        The start of stage 1 (a point of the set keeps the numbers small; any point works).
    L, U : float64 arrays (n,)
        A box containing the set.
    ref : float64 array (n,)
        Tie-break reference.
    unique_shortcut : bool
    G : float64 array (K, n + 1)
        Scratch: the stored rows ``(a_i, 1)``.
    V1 : float64 array (7, n + 1)
        Scratch of stage 1: vertex, multipliers, objective, perturbed objective, bounds, the start point.
    B1 : float64 array (3, n + 1, n + 1)
        Scratch of stage 1: basis inverse, factorisation, the free rows.
    E1, hE1 : float64 arrays (0, n + 1), (0,)
        Stage 1's (empty) extra rows.
    V2 : float64 array (6, 2n + 1)
        Scratch of stage 2 (as ``V1``, the fourth row the tie-break's point).
    Binv2 : float64 array (2n + 1, 2n + 1)
    E2, hE2 : float64 arrays (2n, 2n + 1), (2n,)
        Scratch: the tie-break's rows :math:`\pm x_j - t_j \le \pm x^{ref}_j`.
    work : float64 array ((2n+1)^2 + 3 (2n+1) + 32,)
    info : float64 array (2n + 3,)
    chk : float64 array (5,)
    basis1, basis2 : int64 arrays (n + 1,), (2n + 1,)
    inb : uint8 array (>= 6n + 2 + K)
    rs : float64 array (>= 3 (6n + 2 + K))
    ic : int64 array (3,)
        ``[0, 1, 0]``: the simplex modes and no free rows, as run-time integers.
    tols, vtol : float64 arrays (3,), (6,)
        Pricing and certificate tolerances (as ``IncrementalLP``).
    tie_rtol, feas_tol : float
        ``config.LP_TIE_RTOL``, ``config.LP_FEASIBILITY_TOL``.
    every, iter_factor : int
        ``config.LP_REFACTOR_EVERY``, ``config.LP_MAX_ITER_FACTOR``.
    eps : float
        ``config.LP_COST_PERTURBATION``.
    xout : float64 array (n,)
    """
    # One function on purpose (about 170 lines with this docstring): every kernel it calls is
    # linked into it at compile time, so the simplex and the certificate are called from here
    # only (one call site each); the set-up steps are separate kernels.
    K, n = An.shape
    p1 = n + 1
    p2 = 2 * n + 1
    me = 2 * n
    for j in range(n):
        if not (abs(L[j]) < math.inf and abs(U[j]) < math.inf and L[j] <= U[j]):
            return _BAD_BOX, 0.0
    z1, lam1, c1, cp1, lo1, up1, hEf = V1[0], V1[1], V1[2], V1[3], V1[4], V1[5], V1[6]
    Binv1, M1, Ef = B1[0], B1[1], B1[2]
    z2, lam2, c2, x2, lo2, up2 = V2[0], V2[1], V2[2], V2[3], V2[4], V2[5]
    # stage 1: rows (a_i, 1), bounds L <= x <= U (r free; an artificial r <= Mr for the bounds' start)
    fin = 0.0
    for i in range(K):
        for j in range(n):
            G[i, j] = An[i, j]
        G[i, n] = 1.0
    for j in range(n):
        fin = max(fin, abs(L[j]), abs(U[j]))
        lo1[j] = L[j]
        up1[j] = U[j]
        c1[j] = 0.0
    lo1[n] = -math.inf
    up1[n] = 1e6 * (1.0 + fin)
    c1[n] = 1.0
    max_iter = iter_factor * (K + 2 * p2 + me) + 10 * p2
    # Up to four simplex runs from one call site and one certificate call (each function that
    # calls a kernel pays for linking it at compile time): step 0 stage 1 by the primal simplex
    # from the point (free rows); if that fails, step 1 the dual simplex on perturbed costs from
    # the bounds' basis (dual feasible) and step 2 the primal cleanup on the true costs; step 3
    # the tie-break by the primal simplex from the stage-1 vertex.
    step = 0
    if not _point_start(An, bn, x0, lo1, up1, basis1, Ef, hEf):
        step = 1
        for j in range(n):
            basis1[j] = p1 + j
        basis1[n] = n
        if not _perturbed_costs(G, bn, E1, hE1, lo1, up1, c1, cp1, basis1, Binv1, z1, lam1, M1, tols[1], eps):
            return -1, 0.0
    r1 = 0.0
    while True:
        if step == 3:
            E, hE, lo, up, cc, basis, Binv, z, lam = E2, hE2, lo2, up2, c2, basis2, Binv2, z2, lam2
            mode, nf = ic[1], ic[2]
        elif step == 0:
            E, hE, lo, up, cc, basis, Binv, z, lam = Ef, hEf, lo1, up1, c1, basis1, Binv1, z1, lam1
            mode, nf = ic[1], p1
        else:
            E, hE, lo, up, basis, Binv, z, lam = E1, hE1, lo1, up1, basis1, Binv1, z1, lam1
            cc = cp1 if step == 1 else c1
            mode = ic[0] if step == 1 else ic[1]
            nf = ic[2]
        code, it = simplex(G, bn, K, E, hE, lo, up, cc, basis, Binv, z, lam, inb, work, mode, max_iter, tols, every,
                           nf, info, rs)
        if step == 0:
            ok = code == OPTIMAL
            for k in range(p1):
                if basis1[k] >= 3 * p1:
                    basis1[k] -= p1  # a row: its code without the free rows
                elif basis1[k] >= 2 * p1:
                    ok = False  # a free row could not leave
            if not ok:
                step = 1
                for j in range(n):
                    basis1[j] = p1 + j
                basis1[n] = n
                if not _perturbed_costs(G, bn, E1, hE1, lo1, up1, c1, cp1, basis1, Binv1, z1, lam1, M1, tols[1],
                                        eps):
                    return -1, 0.0
                continue
        elif step == 1:
            if code != OPTIMAL:
                return -1, 0.0
            step = 2
            continue
        elif code != OPTIMAL:
            return (-1 if step == 2 else -4), 0.0
        if step != 3:
            for k in range(p1):
                if basis1[k] == n:
                    return -7, 0.0
            E, hE, cc = E1, hE1, c1  # certified on the LP itself (no free rows, true costs)
        for i in range(2 * cc.shape[0] + E.shape[0] + K):
            inb[i] = 0
        for k in range(cc.shape[0]):
            inb[basis[k]] = 1
        certify_basis(G, bn, K, E, hE, lo, up, cc, basis, z, lam, inb, chk)
        v = verdict(chk, vtol)
        if step == 3:
            break
        # stage 1 answered
        if v < 0:
            return -1, 0.0
        for j in range(n):
            xout[j] = z1[j] + 0.0
        r1 = _min_slack(An, bn, xout)
        if not r1 > 0.0:
            return -2, 0.0
        if unique_shortcut:
            if v == 2:
                return -3, 0.0
            if v == 1:
                return 1, r1
        r_min = r1 - tie_rtol * abs(r1)
        if not _stage2_setup(n, ref, xout, basis1, E2, hE2, c2, lo2, up2, basis2, L, U, r_min):
            return -4, 0.0
        step = 3
    # the tie-break answered
    if v < 0:
        return -4, 0.0
    if v != 1:
        return (-5 if v == 0 else -6), 0.0
    xmax = 0.0
    for j in range(n):
        x2[j] = z2[j] + 0.0
        xmax = max(xmax, abs(x2[j]))
    if _min_slack(An, bn, x2) >= min(r1, 0.0) - feas_tol * (1.0 + xmax):
        for j in range(n):
            xout[j] = x2[j]
    return 2, max(_min_slack(An, bn, xout), 0.0)


_LOCAL = threading.local()


def _scratch(K, n):
    """The kernel's scratch arrays for ``K`` rows in dimension ``n`` (kept per thread; the kernel initialises them)."""
    cache = getattr(_LOCAL, "scratch", None)
    if cache is None or cache[0] != (K, n):
        p1, p2, me = n + 1, 2 * n + 1, 2 * n
        ncode = 2 * p2 + me + K
        arrays = (np.empty((K, p1)), np.empty((7, p1)), np.empty((3, p1, p1)), np.empty((0, p1)), np.empty(0),
                  np.empty((6, p2)), np.empty((p2, p2)), np.empty((me, p2)), np.empty(me),
                  np.empty(p2 * p2 + 3 * p2 + 2 * _K), np.empty(p2 + 2), np.empty(5), np.empty(p1, dtype=np.int64),
                  np.empty(p2, dtype=np.int64), np.empty(ncode + 1, dtype=np.uint8), np.empty(3 * ncode + 3))
        cache = _LOCAL.scratch = ((K, n), arrays)
    return cache[1]


def tiebroken_centre(An, bn, x0, L, U, reference, unique_shortcut=True):
    r"""The tie-broken Chebyshev centre of :math:`\{x : \hat A x \le \hat b\}` (unit rows) in the box :math:`[L, U]`.

    See the module notes. ``[L, U]`` must contain the set (an outer box, e.g. the
    interval hull of the vertices, padded): where the centres lie at a distance
    :math:`r_{\min} > 0` from every facet the box bounds are inactive, and the answer
    is that of the same LPs without them. The point of stage 2 is accepted, as in
    the HiGHS path, when its evaluated radius is at least
    :math:`\min(r_1, 0) - \text{LP\_FEASIBILITY\_TOL}(1 + \lVert x\rVert_\infty)`.

    Parameters
    ----------
    An : array_like (K, n)
        Unit rows.
    bn : array_like (K,)
        Their right-hand sides.
    x0 : array_like (n,)
        Where stage 1 starts (clipped to the box): a point of the set keeps the
        numbers small, any point works.
    L, U : array_like (n,)
        A box containing the set (finite).
    reference : array_like (n,)
        The tie-break reference.
    unique_shortcut : bool
        Accept a certified unique stage-1 optimum without the tie-break.

    Returns
    -------
    (x, radius) or None
        ``radius`` the evaluated radius at ``x`` (clipped at 0 for the tie-broken
        point); ``None``, counted in :data:`counters` by reason, when no certified
        answer was found (the caller then solves with HiGHS).
    """
    from .. import config

    An = np.ascontiguousarray(An, dtype=np.float64)
    bn = np.ascontiguousarray(bn, dtype=np.float64)
    K, n = An.shape
    L = np.ascontiguousarray(L, dtype=np.float64).reshape(n)
    U = np.ascontiguousarray(U, dtype=np.float64).reshape(n)
    ref = np.ascontiguousarray(reference, dtype=np.float64).reshape(n)
    x0 = np.ascontiguousarray(x0, dtype=np.float64).reshape(n)
    tols = np.array([config.LP_PRICE_RTOL, config.LP_DUAL_RTOL, config.LP_PRICE_RTOL])
    vtol = np.array([config.LP_PRIMAL_RTOL, config.LP_DUAL_RTOL, config.LP_GAP_RTOL, config.SMALL_LP_UNIQUE_RTOL,
                     config.SMALL_LP_ZERO_RTOL, config.SMALL_LP_DEGENERATE_RTOL])
    x = np.empty(n)
    code, radius = centre_kernel(An, bn, x0, L, U, ref, bool(unique_shortcut), *_scratch(K, n), _MODES, tols, vtol,
                                 float(config.LP_TIE_RTOL), float(config.LP_FEASIBILITY_TOL),
                                 int(config.LP_REFACTOR_EVERY), int(config.LP_MAX_ITER_FACTOR),
                                 float(config.LP_COST_PERTURBATION), x)
    if code == _BAD_BOX:
        raise ValueError("L, U must be a finite box with L <= U")
    if code < 0:
        reason = REASONS[int(code)]
        counters["highs"] += 1
        counters["reasons"][reason] = counters["reasons"].get(reason, 0) + 1
        return None
    counters["certified"] += 1
    return x, float(radius)
