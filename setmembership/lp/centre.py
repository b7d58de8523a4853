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


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _perturbed_solve(G, h, m, E, hE, lo, up, c, cp, basis, Binv, z, lam, inb, work, M, max_iter, tols, every,
                     info, rs, eps):
    # IncrementalLP._run from a dual feasible start: the dual simplex on c' = c + N_B' delta
    # (delta > 0, spread), then the primal simplex on c from its optimal basis
    p = c.shape[0]
    ps = G.shape[1]
    me = E.shape[0]
    if not refactor(G, h, E, hE, lo, up, c, basis, Binv, z, lam, M):
        return 4, 0
    top = 0.0
    cn = 0.0
    for k in range(p):
        top = max(top, abs(lam[k]))
        cn = max(cn, abs(c[k]))
    top += cn
    for k in range(p):
        if lam[k] < -tols[1] * top:
            return 5, 0
    a = work[0:p]
    for j in range(p):
        cp[j] = c[j]
    for k in range(p):
        frac = (k + 1) * 0.6180339887498949
        frac -= math.floor(frac)
        delta = eps * top * (0.5 + frac) + max(-lam[k], 0.0)
        _normal_into(basis[k], a, G, E, p, ps, me)
        for j in range(p):
            cp[j] += a[j] * delta
    code, it = simplex(G, h, m, E, hE, lo, up, cp, basis, Binv, z, lam, inb, work, 0, max_iter, tols, every, 0,
                       info, rs)
    if code != OPTIMAL:
        return code, it
    code, it2 = simplex(G, h, m, E, hE, lo, up, c, basis, Binv, z, lam, inb, work, 1, max_iter, tols, every, 0,
                        info, rs)
    return code, it + it2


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
def _stage1_from_point(G, h, m, An, x0, lo, up, c, basis, Binv, z, lam, inb, work, Ef, hEf, max_iter, tols, every,
                       info, rs):
    # the primal simplex from the point (x0, min_i slack_i(x0)): free rows z = that point leave the
    # basis first (IncrementalLP's free_point start); the basis is returned without them
    p = c.shape[0]
    n = p - 1
    for k in range(p):
        for j in range(p):
            Ef[k, j] = 1.0 if k == j else 0.0
        basis[k] = 2 * p + k
    for j in range(n):
        hEf[j] = min(max(x0[j], lo[j]), up[j])
    hEf[n] = _min_slack(An, h, hEf[:n])
    if not abs(hEf[n]) < math.inf:
        return 4
    code, it = simplex(G, h, m, Ef, hEf, lo, up, c, basis, Binv, z, lam, inb, work, 1, max_iter, tols, every, p,
                       info, rs)
    if code != OPTIMAL:
        return code
    for k in range(p):
        if basis[k] >= 2 * p + p:
            basis[k] -= p
        elif basis[k] >= 2 * p:
            return 4  # a free row could not leave
    return OPTIMAL


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def centre_kernel(An, bn, x0, L, U, ref, unique_shortcut, G, fw, iw, inb, rs, tols, vtol, tie_rtol, feas_tol, every,
                  iter_factor, eps, xout):
    """Both stages (see the module notes) in one call; returns ``(code, radius)``, the centre in ``xout``.

    Code 1: the unique stage-1 optimum; 2: the tie-break's point; negative: the reason
    to ask HiGHS (:data:`REASONS`), or -100 for a box that is not finite with ``L <= U``.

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
    fw : float64 array
        Scratch (:func:`_work_sizes`).
    iw : int64 array (3n + 2,)
        Scratch: the two bases.
    inb : uint8 array (>= 5n + 2 + K)
    rs : float64 array (>= 3 (6n + 2 + K))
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
    K, n = An.shape
    p1 = n + 1
    p2 = 2 * n + 1
    me = 2 * n
    o = 0
    Binv = fw[o:o + p2 * p2].reshape((p2, p2))
    o += p2 * p2
    M = fw[o:o + p2 * p2].reshape((p2, p2))
    o += p2 * p2
    work = fw[o:o + p2 * p2 + 3 * p2 + 2 * _K]
    o += p2 * p2 + 3 * p2 + 2 * _K
    z = fw[o:o + p2]
    lam = fw[o + p2:o + 2 * p2]
    c = fw[o + 2 * p2:o + 3 * p2]
    cp = fw[o + 3 * p2:o + 4 * p2]
    lo = fw[o + 4 * p2:o + 5 * p2]
    up = fw[o + 5 * p2:o + 6 * p2]
    info = fw[o + 6 * p2:o + 7 * p2 + 2]
    o += 7 * p2 + 2
    Eflat = fw[o:o + me * p2]
    E = Eflat.reshape((me, p2))
    Ef = Eflat[:p1 * p1].reshape((p1, p1))
    o += me * p2
    hE = fw[o:o + me]
    o += me
    chk = fw[o:o + 5]
    basis1 = iw[0:p1]
    basis2 = iw[p1:p1 + p2]
    for j in range(n):
        if not (abs(L[j]) < math.inf and abs(U[j]) < math.inf and L[j] <= U[j]):
            return _BAD_BOX, 0.0
    # stage 1: rows (a_i, 1), bounds L <= x <= U (r free; an artificial r <= Mr for the bounds' start)
    fin = 0.0
    for i in range(K):
        for j in range(n):
            G[i, j] = An[i, j]
        G[i, n] = 1.0
    for j in range(n):
        fin = max(fin, abs(L[j]), abs(U[j]))
    for j in range(n):
        lo[j] = L[j]
        up[j] = U[j]
        c[j] = 0.0
    lo[n] = -math.inf
    up[n] = 1e6 * (1.0 + fin)
    c[n] = 1.0
    E1 = fw[o:o].reshape((0, p1))
    hE1 = hE[0:0]
    Bv1 = fw[0:p1 * p1].reshape((p1, p1))
    max_iter = iter_factor * (K + 2 * p2 + me) + 10 * p2
    code = _stage1_from_point(G, bn, K, An, x0, lo[:p1], up[:p1], c[:p1], basis1, Bv1, z[:p1], lam[:p1], inb,
                              work, Ef, hE[0:p1], max_iter, tols, every, info, rs)
    if code != OPTIMAL:
        # the dual simplex from the bounds' basis (dual feasible), as IncrementalLP's cold start
        for j in range(n):
            basis1[j] = p1 + j
        basis1[n] = n
        M1 = fw[p2 * p2:p2 * p2 + p1 * p1].reshape((p1, p1))
        code, it = _perturbed_solve(G, bn, K, E1, hE1, lo[:p1], up[:p1], c[:p1], cp[:p1], basis1, Bv1, z[:p1],
                                    lam[:p1], inb, work, M1, max_iter, tols, every, info, rs, eps)
    if code != OPTIMAL:
        return -1, 0.0
    for k in range(p1):
        if basis1[k] == n:
            return -7, 0.0
    for i in range(2 * p1 + K):
        inb[i] = 0
    for k in range(p1):
        inb[basis1[k]] = 1
    certify_basis(G, bn, K, E1, hE1, lo[:p1], up[:p1], c[:p1], basis1, z[:p1], lam[:p1], inb, chk)
    v = verdict(chk, vtol)
    if v < 0:
        return -1, 0.0
    for j in range(n):
        xout[j] = z[j] + 0.0
    r1 = _min_slack(An, bn, xout)
    if not r1 > 0.0:
        return -2, 0.0
    if unique_shortcut:
        if v == 2:
            return -3, 0.0
        if v == 1:
            return 1, r1
    # stage 2: the L1 tie-break by the primal simplex from the stage-1 vertex
    r_min = r1 - tie_rtol * abs(r1)
    if not _stage2_setup(n, ref, xout, basis1, E, hE, c, lo, up, basis2, L, U, r_min):
        return -4, 0.0
    code, it = simplex(G, bn, K, E, hE, lo, up, c, basis2, Binv, z, lam, inb, work, 1, max_iter, tols, every, 0,
                       info, rs)
    if code != OPTIMAL:
        return -4, 0.0
    for i in range(2 * p2 + me + K):
        inb[i] = 0
    for k in range(p2):
        inb[basis2[k]] = 1
    certify_basis(G, bn, K, E, hE, lo, up, c, basis2, z, lam, inb, chk)
    v = verdict(chk, vtol)
    if v < 0:
        return -4, 0.0
    if v != 1:
        return (-5 if v == 0 else -6), 0.0
    xmax = 0.0
    for j in range(n):
        cp[j] = z[j] + 0.0
        xmax = max(xmax, abs(cp[j]))
    if _min_slack(An, bn, cp[:n]) >= min(r1, 0.0) - feas_tol * (1.0 + xmax):
        for j in range(n):
            xout[j] = cp[j]
    return 2, max(_min_slack(An, bn, xout), 0.0)


def _work_sizes(K, n):
    p2 = 2 * n + 1
    me = 2 * n
    nf = 2 * p2 * p2 + p2 * p2 + 3 * p2 + 2 * _K + 7 * p2 + 2 + me * p2 + me + 5
    ncode = 2 * p2 + me + K
    return nf, ncode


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
    nf, ncode = _work_sizes(K, n)
    G = np.empty((K, n + 1))
    fw = np.empty(nf)
    iw = np.empty(3 * n + 2, dtype=np.int64)
    inb = np.empty(ncode + 1, dtype=np.uint8)
    rs = np.empty(3 * ncode + 3)
    tols = np.array([config.LP_PRICE_RTOL, config.LP_DUAL_RTOL, config.LP_PRICE_RTOL])
    vtol = np.array([config.LP_PRIMAL_RTOL, config.LP_DUAL_RTOL, config.LP_GAP_RTOL, config.SMALL_LP_UNIQUE_RTOL,
                     config.SMALL_LP_ZERO_RTOL, config.SMALL_LP_DEGENERATE_RTOL])
    x = np.empty(n)
    code, radius = centre_kernel(An, bn, x0, L, U, ref, bool(unique_shortcut), G, fw, iw, inb, rs, tols, vtol,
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
