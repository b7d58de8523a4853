r"""An incremental, warm-started, certified simplex over a growing set of half-spaces (numba).

**The LP.** :math:`\max c^\top z` over :math:`g_i^\top z \le h_i` (stored rows, a
growable store), a few extra dense rows and the bounds :math:`l \le z \le u`
(constraint codes as in :mod:`setmembership.lp.certify`). The Chebyshev centre of
:math:`\{x : a_i^\top x \le b_i\}` is the case :math:`z = (x, r)`,
:math:`g_i = (a_i, 1)/\lVert a_i\rVert`, :math:`c = e_r`, :math:`x` in a known outer box;
a support function :math:`\max d^\top x` is the same store with :math:`r` fixed at 0.

**The method** works on the *inequality form*: a basis :math:`B` is a set of
:math:`p` linearly independent constraints (rows or bounds), its vertex solves
:math:`N_B z = f_B` and its multipliers :math:`N_B^\top\lambda = c`. The inverse
:math:`N_B^{-1}` (:math:`p \times p`, :math:`p = n + 1` for the centre) is kept
and updated by one rank-one (product-form) step per pivot, refactorised
every ``config.LP_REFACTOR_EVERY`` pivots and at the end.

* **Dual simplex** (basis dual feasible, :math:`\lambda \ge 0`): the most violated
  constraint :math:`q` (relative violation, all stored rows scanned: O(m p_s)) enters;
  with :math:`v = N_B^{-\top} n_q`, the leaving :math:`k` minimises
  :math:`\lambda_k / v_k` over :math:`v_k > 0` (Harris' two-pass test: the largest
  pivot among near-ties); :math:`\lambda \leftarrow \lambda - t v`,
  :math:`\lambda_q = t`, the vertex moves along column :math:`k` of :math:`N_B^{-1}`.
  No :math:`v_k > 0` proves the LP infeasible (Farkas: :math:`n_q - v^\top N_B = 0`,
  :math:`f_q - v^\top f_B < 0`). Adding constraints leaves :math:`\lambda` unchanged,
  so the last optimal basis is a dual feasible start: a new strip that cuts the
  current optimum costs a few pivots, one that does not cut it none.
* **Primal simplex** (basis primal feasible, used for a new objective over the same
  rows: the tie-break, the 2n hull LPs, predictions): the most negative
  :math:`\lambda_k` leaves along :math:`d = -N_B^{-1} e_k` to the first constraint
  met (Harris' test), O(m p_s) per pivot. No blocking constraint: unbounded.
* **Anti-cycling.** After ``p`` pivots in a row that did not move (degenerate),
  Bland's rule (smallest constraint code entering and on ties leaving) until one
  moves; Bland's rule terminates.

Cost per pivot: the scan :math:`O(m p_s)` plus :math:`O(p^2)` for the update.
Memory: the store is :math:`m \times p_s` doubles: 100 000 strips (200 000
half-spaces) at 64 parameters take 200 000 x 65 x 8 bytes = 104 MB (the
estimator's own strip store another 51 MB).

The kernels return status codes, never raise, and allocate nothing.
"""

import math

import numba
import numpy as np

from .certify import _normals, certify_basis, certify_infeasible, certify_ray, constraint_dot, constraint_rhs, verdict

__all__ = ["OPTIMAL", "UNBOUNDED", "INFEASIBLE", "ITERATION_LIMIT", "NUMERICAL", "NO_START", "STATUS_NAMES",
           "refactor", "simplex", "LPSolution", "IncrementalLP"]

#: Status codes of :func:`simplex`.
OPTIMAL = 0
UNBOUNDED = 1
INFEASIBLE = 2
ITERATION_LIMIT = 3
NUMERICAL = 4
NO_START = 5  # the start basis is neither dual nor primal feasible

_K = 16  # length of the short list of the dual pricing

STATUS_NAMES = {OPTIMAL: "optimal", UNBOUNDED: "unbounded", INFEASIBLE: "infeasible",
                ITERATION_LIMIT: "iteration limit", NUMERICAL: "numerical failure", NO_START: "no feasible start"}


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _normal_into(code, out, G, E, p, ps, me):
    for j in range(p):
        out[j] = 0.0
    if code < p:
        out[code] = 1.0
    elif code < 2 * p:
        out[code - p] = -1.0
    elif code < 2 * p + me:
        for j in range(p):
            out[j] = E[code - 2 * p, j]
    else:
        i = code - 2 * p - me
        for j in range(ps):
            out[j] = G[i, j]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def refactor(G, h, E, hE, lo, up, c, basis, Binv, z, lam, M):
    """``Binv <- N_B^{-1}`` (partial pivoting), ``z <- Binv f_B``, ``lam <- Binv' c``; False if singular.

    Parameters
    ----------
    G, h, E, hE, lo, up, c
        The LP (see the module notes).
    basis : int64 array (p,)
    Binv, M : float64 arrays (p, p)
        Out: the inverse; scratch.
    z, lam : float64 arrays (p,)
        Out: the vertex and its multipliers.
    """
    p = c.shape[0]
    ps = G.shape[1]
    me = E.shape[0]
    for k in range(p):
        _normal_into(basis[k], M[k], G, E, p, ps, me)
        for j in range(p):
            Binv[k, j] = 1.0 if k == j else 0.0
    # Gauss-Jordan with partial pivoting on M, same operations on Binv
    for col in range(p):
        piv = col
        best = abs(M[col, col])
        for i in range(col + 1, p):
            if abs(M[i, col]) > best:
                best = abs(M[i, col])
                piv = i
        if not best > 1e-14:
            return False
        if piv != col:
            for j in range(p):
                t = M[col, j]
                M[col, j] = M[piv, j]
                M[piv, j] = t
                t = Binv[col, j]
                Binv[col, j] = Binv[piv, j]
                Binv[piv, j] = t
        d = M[col, col]
        for j in range(p):
            M[col, j] /= d
            Binv[col, j] /= d
        for i in range(p):
            if i != col:
                f = M[i, col]
                if f != 0.0:
                    for j in range(p):
                        M[i, j] -= f * M[col, j]
                        Binv[i, j] -= f * Binv[col, j]
    for i in range(p):
        t = 0.0
        for k in range(p):
            t += Binv[i, k] * constraint_rhs(basis[k], lo, up, hE, h, p, me)
        z[i] = t
        if not abs(t) < math.inf:
            return False
    for k in range(p):
        t = 0.0
        for i in range(p):
            t += Binv[i, k] * c[i]
        lam[k] = t
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False, fastmath={"reassoc", "contract"})
def _rowdot(G, i, v, ps):
    # g_i' v, reassociated (vectorised): only used to screen rows, decisions recompute exactly
    t = 0.0
    for j in range(ps):
        t += G[i, j] * v[j]
    return t


@numba.njit(cache=True, error_model="numpy", _nrt=False, fastmath={"reassoc", "contract"})
def _ratio_may_block(G, i, d, z, f, ps, dn, tmax):
    # False only when stored row i can neither be a candidate of the primal ratio test nor lower its
    # bound tmax: g'd is not above 1e-11 |g|_1 |d|_inf, or the ratio max(f - g'z, 0) / g'd exceeds
    # tmax (1 + 1e-12). One reassociated (vectorised) pass forms g'd, g'z, |g|_1 and sum |g_j z_j|,
    # |g_j d_j|; the screen allows for their rounding (at most 2 ps eps times the absolute sums,
    # a loose bound of the reassociated sums' error), so every row the exact test keeps passes it.
    gd = 0.0
    gz = 0.0
    gn = 0.0
    az = 0.0
    ad = 0.0
    for j in range(ps):
        g = G[i, j]
        gd += g * d[j]
        gz += g * z[j]
        gn += abs(g)
        az += abs(g * z[j])
        ad += abs(g * d[j])
    e = 2.3e-16 * 2.0 * (ps + 2)
    ed = e * ad
    if not gd + ed > 1e-11 * (gn * (1.0 - e)) * dn:
        return False
    if tmax == math.inf:
        return True
    sl = f - gz - e * az - e * abs(f)
    if sl <= 0.0:
        return True
    return not sl > tmax * (1.0 + 2e-12) * (gd + ed)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _obj(c, z, p):
    t = 0.0
    for j in range(p):
        t += c[j] * z[j]
    return t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _pivot(Binv, v, kk, p):
    # column kk of the new inverse: col_kk / v_kk; others: col_j - col_kk v_j / v_kk
    piv = v[kk]
    for i in range(p):
        Binv[i, kk] /= piv
    for j in range(p):
        if j != kk and v[j] != 0.0:
            f = v[j]
            for i in range(p):
                Binv[i, j] -= Binv[i, kk] * f


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _fixed_violation(code, G, h, E, hE, lo, up, z, p, ps, me):
    # relative violation (t - f) / (1 + |f| + |n|'|z|) of a bound or extra row (code < 2p + me);
    # -inf for a bound at infinity (no constraint)
    f = constraint_rhs(code, lo, up, hE, h, p, me)
    if not abs(f) < math.inf:
        return -math.inf
    t = constraint_dot(code, z, G, E, p, ps, me)
    a = 0.0
    if code < 2 * p:
        a = abs(z[code % p])
    else:
        for j in range(p):
            a += abs(E[code - 2 * p, j] * z[j])
    return (t - f) / (1.0 + abs(f) + a)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _row_violation(G, h, i, z, ps, tol):
    # relative violation of stored row i, as _fixed_violation's; -inf when a cheap screen shows it
    # is not above tol (most rows: the exact relative value is formed only for the others)
    f = h[i]
    t = _rowdot(G, i, z, ps)
    if not t - f > tol * (1.0 + abs(f)) * 0.5:
        return -math.inf
    t = 0.0
    a = 0.0
    for j in range(ps):
        g = G[i, j] * z[j]
        t += g
        a += abs(g)
    return (t - f) / (1.0 + abs(f) + a)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _violated_rows(G, h, m, z, ps, tol, skip, idx, val):
    r"""Stored rows ``i < m`` with ``skip[i] < 0`` whose relative violation at ``z`` exceeds ``tol``.

    The relative violation is :func:`_row_violation`'s, :math:`(g_i^\top z - h_i) /
    (1 + |h_i| + \sum_j |g_{ij} z_j|)`; the rows go to ``idx``, their violations to
    ``val``; returns their number. One pass over the rows, single-threaded and
    without temporaries (a BLAS product over a store of some MB is bound by memory
    and, threaded on a busy machine, costs several times more).
    """
    cnt = 0
    for i in range(m):
        if skip[i] >= 0:
            continue
        e = _row_violation(G, h, i, z, ps, tol)
        if e > tol:
            idx[cnt] = i
            val[cnt] = e
            cnt += 1
    return cnt


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _min_slack(G, h, m, x, n):
    r""":math:`\min_{i < m}(h_i - \sum_{j < n} G_{ij} x_j)` (``inf`` when ``m = 0``), in one pass."""
    best = math.inf
    for i in range(m):
        t = h[i]
        for j in range(n):
            t -= G[i, j] * x[j]
        if t < best:
            best = t
    return best


@numba.njit(cache=True, error_model="numpy", _nrt=False, fastmath={"reassoc", "contract"})
def _slacks(G, h, m, x, n, out):
    """``out[i] = h_i - sum_{j < n} G_ij x_j`` for ``i < m`` (reassociated: a screen, e.g. a working set)."""
    for i in range(m):
        t = 0.0
        for j in range(n):
            t += G[i, j] * x[j]
        out[i] = h[i] - t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _price(G, h, m, E, hE, lo, up, z, inb, p, ps, me, tol, bland):
    # most violated constraint outside the basis (relative violation > tol); Bland: the smallest code
    best = tol
    q = -1
    for code in range(2 * p + me):
        if inb[code]:
            continue
        e = _fixed_violation(code, G, h, E, hE, lo, up, z, p, ps, me)
        if e > best:
            best = e
            q = code
            if bland:
                return q
    off = 2 * p + me
    for i in range(m):
        if inb[off + i]:
            continue
        e = _row_violation(G, h, i, z, ps, tol)
        if e > best:
            best = e
            q = off + i
            if bland:
                return q
    return q


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _keep_top(cand, vals, cnt, K, code, e):
    # keep the K largest violations seen (codes in cand, values in vals); returns the new count
    if cnt < K:
        cand[cnt] = code
        vals[cnt] = e
        return cnt + 1
    lo = 0
    for k in range(1, K):
        if vals[k] < vals[lo]:
            lo = k
    if e > vals[lo]:
        cand[lo] = code
        vals[lo] = e
    return cnt


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _price_dse(G, h, m, E, hE, lo, up, z, inb, p, ps, me, tol, Binv, cand, vals, K):
    # the K most violated constraints (relative violation > tol), then among them the largest
    # violation^2 / (1 + |N_B^-T n_q|^2): dual steepest edge on a short list (the norm of the dual
    # edge of q is sqrt(1 + |v|^2), v = N_B^-T n_q)
    cnt = 0
    for code in range(2 * p + me):
        if inb[code]:
            continue
        e = _fixed_violation(code, G, h, E, hE, lo, up, z, p, ps, me)
        if e > tol:
            cnt = _keep_top(cand, vals, cnt, K, code, e)
    off = 2 * p + me
    for i in range(m):
        if inb[off + i]:
            continue
        e = _row_violation(G, h, i, z, ps, tol)
        if e > tol:
            cnt = _keep_top(cand, vals, cnt, K, off + i, e)
    q = -1
    best = -1.0
    for c in range(cnt):
        code = int(cand[c])
        w = 1.0
        for k in range(p):
            t = 0.0
            if code < p:
                t = Binv[code, k]
            elif code < 2 * p:
                t = -Binv[code - p, k]
            elif code < off:
                for i in range(p):
                    t += E[code - 2 * p, i] * Binv[i, k]
            else:
                for i in range(ps):
                    t += G[code - off, i] * Binv[i, k]
            w += t * t
        score = vals[c] * vals[c] / w
        if score > best:
            best = score
            q = code
    return q


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _primal_violation(G, h, m, E, hE, lo, up, z, inb, p, ps, me, tol):
    # True when some constraint is violated by more than tol (relative)
    return _price(G, h, m, E, hE, lo, up, z, inb, p, ps, me, tol, True) >= 0


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _dual_step(G, h, m, E, hE, lo, up, basis, Binv, z, lam, inb, a, v, q, p, ps, me, dtol, bland):
    # one dual pivot with entering constraint q; returns (leaving position or -1 infeasible, step t)
    _normal_into(q, a, G, E, p, ps, me)
    vmax = 0.0
    for k in range(p):
        t = 0.0
        for i in range(p):
            t += a[i] * Binv[i, k]
        v[k] = t
        vmax = max(vmax, abs(t))
    ptol = 1e-9 * vmax
    lmax = 0.0
    for k in range(p):
        lmax = max(lmax, abs(lam[k]))
    lt = dtol * (lmax + 1e-300)
    # Harris pass 1: the largest step the relaxed multipliers allow
    tmax = math.inf
    for k in range(p):
        if v[k] > ptol:
            r = (max(lam[k], 0.0) + lt) / v[k]
            if r < tmax:
                tmax = r
    if tmax == math.inf:
        return -1, 0.0
    kk = -1
    bestv = 0.0
    bestr = math.inf
    for k in range(p):
        if v[k] > ptol:
            r = max(lam[k], 0.0) / v[k]
            if bland:
                if kk < 0 or r < bestr * (1.0 - 1e-12) or (r <= bestr * (1.0 + 1e-12) and basis[k] < basis[kk]):
                    kk, bestr = k, r
            elif r <= tmax and v[k] > bestv:
                kk, bestv = k, v[k]
    t = max(lam[kk], 0.0) / v[kk]
    f = constraint_rhs(q, lo, up, hE, h, p, me)
    s = (f - constraint_dot(q, z, G, E, p, ps, me)) / v[kk]
    for i in range(p):
        z[i] += s * Binv[i, kk]
    for k in range(p):
        lam[k] -= t * v[k]
    lam[kk] = t
    _pivot(Binv, v, kk, p)
    inb[basis[kk]] = 0
    basis[kk] = q
    inb[q] = 1
    return kk, t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _primal_ratio(G, h, m, E, hE, lo, up, z, d, inb, p, ps, me, ptol_rel, bland, rs):
    # first constraint met along z + t d (Harris two-pass); returns (code or -1, step).
    # Pass 1 scans the constraints once, keeps (code, exact ratio, g'd) of the candidates in
    # rs (3 per candidate) and the relaxed bound tmax; pass 2 looks at the candidates only.
    dn = 0.0
    for j in range(p):
        dn = max(dn, abs(d[j]))
    tmax = math.inf
    nall = 2 * p + me + m
    cnt = 0
    for code in range(nall):
        if inb[code]:
            continue
        f = constraint_rhs(code, lo, up, hE, h, p, me)
        if not abs(f) < math.inf:
            continue
        if code >= 2 * p + me:
            i = code - 2 * p - me
            if not _ratio_may_block(G, i, d, z, f, ps, dn, tmax):
                continue
            gd = 0.0
            gz = 0.0
            gn = 0.0
            az = 0.0
            for j in range(ps):
                gd += G[i, j] * d[j]
                gz += G[i, j] * z[j]
                gn += abs(G[i, j])
                az += abs(G[i, j] * z[j])
        else:
            gd = constraint_dot(code, d, G, E, p, ps, me)
            if not gd > 0.0:
                continue
            gz = constraint_dot(code, z, G, E, p, ps, me)
            gn = 1.0
            az = 0.0
            if code >= 2 * p:
                gn = 0.0
                for j in range(p):
                    gn += abs(E[code - 2 * p, j])
                    az += abs(E[code - 2 * p, j] * z[j])
            else:
                az = abs(z[code % p])
        if not gd > 1e-11 * gn * dn:
            continue
        sl = f - gz
        if sl < 0.0:
            sl = 0.0
        r = sl / gd
        rr = r if bland else (sl + ptol_rel * (1.0 + abs(f) + az)) / gd
        if rr < tmax:
            tmax = rr
        if r <= tmax * (1.0 + 1e-12):
            rs[3 * cnt] = code
            rs[3 * cnt + 1] = r
            rs[3 * cnt + 2] = gd
            cnt += 1
    if tmax == math.inf:
        return -1, 0.0
    best = -1
    bestgd = 0.0
    bestr = math.inf
    for k in range(cnt):
        code = int(rs[3 * k])
        r = rs[3 * k + 1]
        gd = rs[3 * k + 2]
        if bland:
            if r <= tmax * (1.0 + 1e-12) and (best < 0 or r < bestr * (1.0 - 1e-12)):
                best, bestr = code, r
        elif r <= tmax and gd > bestgd:
            best, bestgd, bestr = code, gd, r
    return best, bestr


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def simplex(G, h, m, E, hE, lo, up, c, basis, Binv, z, lam, inb, work, mode, max_iter, tols, refactor_every, nfree,
            info, rs):
    """Dual or primal simplex from ``basis`` (see the module notes); returns ``(status, iterations)``.

    Parameters
    ----------
    G, h : float64 arrays (cap, ps), (cap,)
        Stored rows; the first ``m`` are used.
    m : int
    E, hE : float64 arrays (me, p), (me,)
        Extra rows.
    lo, up : float64 arrays (p,)
        Bounds (``-inf``/``inf`` allowed where no basis needs them).
    c : float64 array (p,)
    basis : int64 array (p,)
        In: the start; out: the final basis (constraint codes).
    Binv : float64 array (p, p)
        Out: ``N_B^{-1}`` of the final basis (refactorised).
    z, lam : float64 arrays (p,)
        Out: vertex and multipliers.
    inb : uint8 array (>= 2p + me + m)
        Scratch: basis membership.
    work : float64 array (p*p + 3p + 32,)
        Scratch.
    mode : int
        0 dual simplex (the start must be dual feasible), 1 primal (primal feasible),
        2 whichever the start allows (dual first).
    max_iter : int
    tols : float64 array (3,)
        ``[primal pricing, dual (Harris, start check), dual pricing (primal simplex)]`` relative tolerances.
    refactor_every : int
    nfree : int
        The first ``nfree`` extra rows are *free* (primal mode): equations that fix the
        start point, which leave the basis first, in whichever direction improves the
        objective, and never enter (a primal start from any feasible point, not only a vertex).
    rs : float64 array (>= 3 (2p + me + m),)
        Scratch of the primal ratio test.
    info : float64 array (p + 2,)
        Out: ``info[0]`` the entering code of an infeasibility proof (``v`` in
        ``info[2:]``), or the leaving position of an unbounded ray (ray in ``info[2:]``).
    """
    # One function on purpose: the dual and the primal iterations share the basis inverse, its
    # product-form updates and refactorisation, and the pricing scans over the stored rows; the
    # ratio tests and the refactorisation are separate kernels, what stays is the pivot loop.
    p = c.shape[0]
    ps = G.shape[1]
    me = E.shape[0]
    ncode = 2 * p + me + m
    for i in range(ncode):
        inb[i] = 0
    for k in range(p):
        if basis[k] < 0 or basis[k] >= ncode or inb[basis[k]]:
            return NUMERICAL, 0
        inb[basis[k]] = 1
    for k in range(nfree):
        inb[2 * p + k] = 1  # free rows never enter
    M = work[0:p * p].reshape((p, p))
    a = work[p * p:p * p + p]
    v = work[p * p + p:p * p + 2 * p]
    d = work[p * p + 2 * p:p * p + 3 * p]
    cand = work[p * p + 3 * p:p * p + 3 * p + _K]
    vals = work[p * p + 3 * p + _K:p * p + 3 * p + 2 * _K]
    if not refactor(G, h, E, hE, lo, up, c, basis, Binv, z, lam, M):
        return NUMERICAL, 0
    ptol = tols[0]
    dtol = tols[1]
    lmax = 0.0
    for k in range(p):
        lmax = max(lmax, abs(lam[k]))
    cn = 0.0
    for j in range(p):
        cn = max(cn, abs(c[j]))
    dual_ok = True
    for k in range(p):
        if lam[k] < -dtol * (lmax + cn):
            dual_ok = False
    if mode == 0 and not dual_ok:
        return NO_START, 0
    if mode == 2:
        if dual_ok:
            mode = 0
        elif not _primal_violation(G, h, m, E, hE, lo, up, z, inb, p, ps, me, ptol):
            mode = 1
        else:
            return NO_START, 0
    stalled = 0
    since = 0
    for it in range(max_iter):
        bland = stalled >= p
        if since >= refactor_every:
            if not refactor(G, h, E, hE, lo, up, c, basis, Binv, z, lam, M):
                return NUMERICAL, it
            since = 0
        if mode == 0:
            if bland:
                q = _price(G, h, m, E, hE, lo, up, z, inb, p, ps, me, ptol, True)
            else:
                q = _price_dse(G, h, m, E, hE, lo, up, z, inb, p, ps, me, ptol, Binv, cand, vals, _K)
            if q < 0:
                if since > 0:
                    since = refactor_every  # certify on a fresh factorisation: one more look
                    continue
                return OPTIMAL, it
            f = constraint_rhs(q, lo, up, hE, h, p, me)
            gap = constraint_dot(q, z, G, E, p, ps, me) - f
            kk, t = _dual_step(G, h, m, E, hE, lo, up, basis, Binv, z, lam, inb, a, v, q, p, ps, me, dtol, bland)
            if kk < 0:
                if since > 0:
                    since = refactor_every
                    continue
                info[0] = q
                for k in range(p):
                    info[2 + k] = v[k]
                return INFEASIBLE, it
            # a pivot that lowers the objective by no more than rounding counts as degenerate
            stalled = stalled + 1 if t * gap <= 1e-13 * (1.0 + abs(_obj(c, z, p))) else 0
        else:
            lmax = 0.0
            for k in range(p):
                lmax = max(lmax, abs(lam[k]))
            kk = -1
            sgn = -1.0
            for k in range(p):
                if 2 * p <= basis[k] < 2 * p + nfree:
                    kk = k
                    sgn = 1.0 if lam[k] >= 0.0 else -1.0
                    break
            bests = 0.0
            for k in range(p):
                if nfree > 0 and kk >= 0 and 2 * p <= basis[kk] < 2 * p + nfree:
                    break
                if lam[k] < -tols[2] * (lmax + cn):
                    # steepest edge: lam_k^2 / |column k of N_B^-1|^2 (the edge direction)
                    w = 0.0
                    for i in range(p):
                        w += Binv[i, k] * Binv[i, k]
                    sc = lam[k] * lam[k] / w
                    if kk < 0 or (bland and basis[k] < basis[kk]) or (not bland and sc > bests):
                        kk = k
                        bests = sc
            if kk < 0:
                if since > 0:
                    since = refactor_every
                    continue
                return OPTIMAL, it
            for i in range(p):
                d[i] = sgn * Binv[i, kk]
            q, t = _primal_ratio(G, h, m, E, hE, lo, up, z, d, inb, p, ps, me, ptol, bland, rs)
            if q < 0 and sgn > 0 and lam[kk] == 0.0 and 2 * p <= basis[kk] < 2 * p + nfree:
                sgn = -1.0  # a free row with no multiplier: either direction, try the other
                for i in range(p):
                    d[i] = -d[i]
                q, t = _primal_ratio(G, h, m, E, hE, lo, up, z, d, inb, p, ps, me, ptol, bland, rs)
            if q < 0:
                info[0] = kk
                for k in range(p):
                    info[2 + k] = d[k]
                return UNBOUNDED, it
            _normal_into(q, a, G, E, p, ps, me)
            for k in range(p):
                s = 0.0
                for i in range(p):
                    s += a[i] * Binv[i, k]
                v[k] = s
            if v[kk] == 0.0:
                return NUMERICAL, it
            lk = lam[kk]
            for i in range(p):
                z[i] += t * d[i]
            _pivot(Binv, v, kk, p)
            if not 2 * p <= basis[kk] < 2 * p + nfree:
                inb[basis[kk]] = 0
            basis[kk] = q
            inb[q] = 1
            # multipliers of the new basis: lam - (lam_kk / v_kk) v, and lam_kk / v_kk at kk (O(p))
            tl = lk / v[kk]
            for k in range(p):
                lam[k] -= tl * v[k]
            lam[kk] = tl
            stalled = stalled + 1 if t * sgn * lk <= 1e-13 * (1.0 + abs(_obj(c, z, p))) else 0
        since += 1
    return ITERATION_LIMIT, max_iter


# ----------------------------------------------------------------------------
# The persistent LP object
# ----------------------------------------------------------------------------

class LPSolution:
    """Outcome of :meth:`IncrementalLP.solve`.

    Attributes
    ----------
    status : str
        ``"optimal"``, ``"unbounded"``, ``"infeasible"`` or ``"failed"`` (no certified answer).
    certified : bool
        The answer carries a certificate (:mod:`setmembership.lp.certify`): an optimum
        its primal, dual and gap checks, ``"infeasible"`` a Farkas combination,
        ``"unbounded"`` a ray.
    z : ndarray or None
        The optimal vertex.
    value : float
        ``c'z`` (``inf`` unbounded, ``-inf`` infeasible).
    basis : ndarray of int
        Constraint codes of the final basis.
    lam : ndarray
        Their multipliers.
    unique : bool or None
        At a certified optimum: unique, certainly not unique, or undecided.
    checks : ndarray
        The certificate's numbers (:func:`~setmembership.lp.certify.certify_basis`).
    pivots : int
    ray : ndarray or None
        The certified direction when unbounded.
    warm : bool
        Whether the solve started from a stored basis.
    """

    __slots__ = ("status", "certified", "z", "value", "basis", "lam", "unique", "checks", "pivots", "ray", "warm",
                 "message")

    def __init__(self, status, certified=False, z=None, value=math.nan):
        self.status, self.certified, self.z, self.value = status, certified, z, value
        self.basis = np.zeros(0, dtype=np.int64)
        self.lam = np.zeros(0)
        self.unique = None
        self.checks = np.full(5, np.nan)
        self.pivots = 0
        self.ray = None
        self.warm = False
        self.message = ""

    @property
    def nit(self):
        """Pivots (the name of scipy's iteration count)."""
        return self.pivots

    def __repr__(self):
        return (f"LPSolution(status={self.status!r}, value={self.value!r}, certified={self.certified}, "
                f"pivots={self.pivots}, warm={self.warm})")


_EMPTY_E = np.zeros((0, 1))


class IncrementalLP:
    r"""A growing store of rows :math:`g_i^\top z \le h_i` and warm-started, certified LPs over it.

    Parameters
    ----------
    width : int
        Number of variables the stored rows act on (``p_s``); an LP may have more
        variables (zero coefficients in the stored rows) and a few extra dense rows.
    capacity : int
        Initial row capacity (doubles when full).

    Notes
    -----
    Bases are kept per ``key`` (any hashable) in a form that survives added rows:
    the next :meth:`solve` with that key starts from it. Adding rows keeps a stored
    basis dual feasible; changing right-hand sides (:meth:`set_rhs`) too. Rows can be
    dropped from the end (:meth:`truncate`); bases that used them are forgotten.
    The tolerances are ``config.LP_PRIMAL_RTOL``, ``LP_DUAL_RTOL``, ``LP_GAP_RTOL``
    (certificate), ``LP_PRICE_RTOL`` (pricing), ``LP_REFACTOR_EVERY`` and
    ``LP_MAX_ITER_FACTOR``.
    """

    def __init__(self, width, capacity=64):
        self.ps = int(width)
        cap = max(int(capacity), 1)
        self._G = np.zeros((cap, self.ps))
        self._h = np.zeros(cap)
        self.m = 0
        self._bases = {}
        self._inb = np.zeros(cap + 64, dtype=np.uint8)
        self._rs = np.zeros(3 * (cap + 64))
        self.n_solves = 0
        self.n_pivots = 0
        self.n_cold = 0
        #: changes whenever the rows or right-hand sides change (a cached answer is stale)
        self.version = 0

    # ---------------------------------------------------------------- rows
    @property
    def rows(self):
        """``(G, h)``: views of the stored rows."""
        return self._G[:self.m], self._h[:self.m]

    @property
    def nbytes(self):
        """Bytes held by the row store (capacity included)."""
        return int(self._G.nbytes + self._h.nbytes + self._inb.nbytes + self._rs.nbytes)

    def add_rows(self, G, h):
        """Append rows ``G`` (k, width) with right-hand sides ``h`` (k,); returns the index of the first.

        Parameters
        ----------
        G : array_like (k, width)
        h : array_like (k,)
        """
        G = np.ascontiguousarray(G, dtype=np.float64).reshape(-1, self.ps)
        h = np.ascontiguousarray(h, dtype=np.float64).reshape(-1)
        k = G.shape[0]
        need = self.m + k
        if need > self._G.shape[0]:
            cap = self._G.shape[0]
            while cap < need:
                cap *= 2
            G2 = np.zeros((cap, self.ps))
            h2 = np.zeros(cap)
            G2[:self.m], h2[:self.m] = self._G[:self.m], self._h[:self.m]
            self._G, self._h = G2, h2
        self._G[self.m:need] = G
        self._h[self.m:need] = h
        first = self.m
        self.m = need
        self.version += 1
        return first

    def truncate(self, m):
        """Keep the first ``m`` rows; stored bases that used a dropped row are forgotten.

        Parameters
        ----------
        m : int
        """
        m = int(m)
        if m >= self.m:
            return
        self.m = m
        self.version += 1
        self._bases = {k: b for k, b in self._bases.items() if not (b >= m).any()}

    def set_rhs(self, h):
        """Replace the right-hand sides of all stored rows (the bases stay dual feasible).

        Parameters
        ----------
        h : array_like (m,)
        """
        h = np.asarray(h, dtype=np.float64)
        if h.shape != (self.m,):
            raise ValueError(f"h must have shape ({self.m},), got {h.shape}")
        self._h[:self.m] = h
        self.version += 1

    def forget(self, key=None):
        """Forget the stored basis of ``key`` (all of them for ``None``).

        Parameters
        ----------
        key : hashable, optional
        """
        if key is None:
            self._bases = {}
        else:
            self._bases.pop(key, None)

    def copy(self):
        """An independent copy (rows and bases)."""
        new = object.__new__(IncrementalLP)
        new.__dict__.update(self.__dict__)
        new._G, new._h, new._inb, new._rs = self._G.copy(), self._h.copy(), self._inb.copy(), self._rs.copy()
        new._bases = {k: b.copy() for k, b in self._bases.items()}
        return new

    # --------------------------------------------------------------- bases
    def stored_basis(self, key, p, me):
        """The basis stored under ``key`` as kernel codes for ``p`` variables and ``me`` extra rows, or None.

        Parameters
        ----------
        key : hashable
        p, me : int
        """
        b = self._bases.get(key)
        if b is None or b.shape[0] != p:
            return None
        return np.where(b >= 0, b + 2 * p + me, -b - 1).astype(np.int64)

    def store_basis(self, key, codes, p, me):
        """Store kernel codes ``codes`` (for ``p`` variables, ``me`` extra rows) under ``key``.

        Parameters
        ----------
        key : hashable
        codes : int array (p,)
        p, me : int
        """
        codes = np.asarray(codes, dtype=np.int64)
        off = 2 * p + me
        self._bases[key] = np.where(codes >= off, codes - off, -codes - 1)

    @staticmethod
    def cold_basis(c, lo, up):
        """A dual feasible basis of bounds: ``z_j <= u_j`` where ``c_j > 0``, else ``-z_j <= -l_j``.

        Where the bound needed is infinite it is replaced by an artificial one (returned
        ``lo``, ``up`` copies, and the codes of the artificial bounds).

        Parameters
        ----------
        c, lo, up : float arrays (p,)
        """
        p = c.shape[0]
        lo, up = lo.copy(), up.copy()
        fin = np.concatenate([lo[np.isfinite(lo)], up[np.isfinite(up)]])
        M = 1e6 * (1.0 + (float(np.abs(fin).max()) if fin.size else 0.0))
        codes = np.empty(p, dtype=np.int64)
        art = []
        for j in range(p):
            use_up = c[j] > 0 or (c[j] == 0 and not np.isfinite(lo[j]) and np.isfinite(up[j]))
            if use_up:
                codes[j] = j
                if not np.isfinite(up[j]):
                    up[j] = max(M, lo[j] + M) if np.isfinite(lo[j]) else M
                    art.append(j)
            else:
                codes[j] = p + j
                if not np.isfinite(lo[j]):
                    lo[j] = min(-M, up[j] - M) if np.isfinite(up[j]) else -M
                    art.append(p + j)
        return codes, lo, up, art

    # --------------------------------------------------------------- solve
    def solve(self, c, lower, upper, key=None, E=None, hE=None, start=None, mode=2, free_point=None):
        """Maximise ``c'z`` over the stored rows, the extra rows ``E z <= hE`` and ``lower <= z <= upper``.

        The start is ``start`` (kernel codes), else the basis stored under ``key``, else
        the bounds (:meth:`cold_basis`). A warm start that fails (neither dual nor
        primal feasible, numerical trouble, no certificate) is retried cold. Every
        answer is certified or reported ``"failed"``.

        Parameters
        ----------
        c : array_like (p,), ``p >= width``
        lower, upper : array_like (p,)
        key : hashable, optional
            Where the optimal basis is stored (and the start is looked up).
        E, hE : array_like (me, p), (me,), optional
        start : int array (p,), optional
        mode : int
            0 dual, 1 primal, 2 whichever the start allows.
        free_point : array_like (p,), optional
            A feasible point: when no stored basis works, the primal simplex starts
            there (free rows ``z_j = free_point_j`` leave first), before the bounds are tried.

        Returns
        -------
        LPSolution
        """
        from .. import config

        c = np.ascontiguousarray(c, dtype=np.float64)
        p = c.shape[0]
        lo = np.ascontiguousarray(lower, dtype=np.float64)
        up = np.ascontiguousarray(upper, dtype=np.float64)
        if E is None:
            E = np.zeros((0, p))
            hE = np.zeros(0)
        E = np.ascontiguousarray(E, dtype=np.float64)
        hE = np.ascontiguousarray(hE, dtype=np.float64)
        me = E.shape[0]
        ncode = 3 * p + me + self.m
        if self._inb.shape[0] < ncode:
            self._inb = np.zeros(2 * ncode, dtype=np.uint8)
        if self._rs.shape[0] < 3 * ncode:
            self._rs = np.zeros(6 * ncode)
        self.n_solves += 1
        tried = []
        if start is not None:
            tried.append((np.array(start, dtype=np.int64), mode))
        elif key is not None:
            b = self.stored_basis(key, p, me)
            if b is not None:
                tried.append((b, mode))
        if free_point is not None:
            tried.append((np.ascontiguousarray(free_point, dtype=np.float64), -1))
        tried.append((None, 0))
        sol = None
        for basis0, md in tried:
            sol = self._solve_from(c, lo, up, E, hE, basis0, md, config)
            sol.warm = basis0 is not None and md >= 0
            if sol.certified:
                break
        if sol.certified and sol.status == "optimal" and key is not None:
            self.store_basis(key, sol.basis, p, me)
        return sol

    def solve_sifted(self, c, lower, upper, E, hE, start, near, mode=1, max_rounds=20, free_point=None, key=None,
                     max_add=None):
        """:meth:`solve` from ``start`` over the rows ``near`` first, adding the rows its answer violates.

        The LP over a subset of the rows is a relaxation: when its optimum satisfies
        every stored row it is optimal for the whole LP. Rows it violates are added and
        the subset LP is solved again from its last basis (still dual feasible: the dual
        simplex, a few pivots). Each pivot scans only the subset. The answer is certified
        on all rows (and returned in the codes of this LP).

        Parameters
        ----------
        c, lower, upper, E, hE, start, mode
            As in :meth:`solve` (``start`` in the codes of this LP; its rows must be in ``near``).
        near : int array
            Indices of the stored rows to start with.
        max_rounds : int
            Rounds of adding violated rows before the whole LP is solved instead.
        free_point : array_like (p,), optional
            Start there instead (``start`` None), as in :meth:`solve`.
        key : hashable, optional
            Where the certified optimal basis is stored.
        max_add : int, optional
            At most this many violated rows (the most violated, relatively) are added per
            round (all of them when None).
        """
        from .. import config

        c = np.ascontiguousarray(c, dtype=np.float64)
        p = c.shape[0]
        lo = np.ascontiguousarray(lower, dtype=np.float64)
        up = np.ascontiguousarray(upper, dtype=np.float64)
        E = np.ascontiguousarray(E, dtype=np.float64)
        hE = np.ascontiguousarray(hE, dtype=np.float64)
        me = E.shape[0]
        off = 2 * p + me
        G, h = self.rows
        sub = np.unique(np.asarray(near, dtype=np.int64))
        if start is not None:
            sub = np.union1d(sub, start[start >= off] - off)
        pos = np.full(self.m, -1, dtype=np.int64)
        pos[sub] = np.arange(sub.size)
        vidx = np.empty(self.m, dtype=np.int64)
        vval = np.empty(self.m)
        tmp = IncrementalLP(self.ps, max(sub.size * 2, 16))
        tmp.add_rows(G[sub], h[sub])
        basis = None if start is None else np.where(start >= off, pos[np.maximum(start - off, 0)] + off, start)
        sol = None
        for _ in range(max_rounds):
            sol = tmp.solve(c, lo, up, E=E, hE=hE, start=basis, mode=mode, free_point=free_point)
            self.n_pivots += sol.pivots
            if sol.status != "optimal":
                break
            z = np.ascontiguousarray(sol.z[:self.ps])
            cnt = _violated_rows(self._G, self._h, self.m, z, self.ps, config.LP_PRICE_RTOL, pos, vidx, vval)
            if not cnt:
                break
            new, rel = vidx[:cnt], vval[:cnt]
            if max_add is not None and new.size > max_add:
                new = new[np.argpartition(-rel, max_add - 1)[:max_add]]
            new = new.copy()
            pos[new] = sub.size + np.arange(new.size)
            sub = np.concatenate([sub, new])
            tmp.add_rows(G[new], h[new])
            basis, mode = sol.basis, 2
        else:
            sol = None
        self.n_solves += 1
        if sol is None or sol.status != "optimal":
            return self.solve(c, lo, up, E=E, hE=hE, start=start, mode=1, free_point=free_point, key=key)
        full = np.where(sol.basis >= off, sub[np.maximum(sol.basis - off, 0)] + off, sol.basis)
        chk = np.full(5, np.nan)
        ncode = 2 * p + me + self.m
        if self._inb.shape[0] < ncode:
            self._inb = np.zeros(2 * ncode, dtype=np.uint8)
        self._inb[:] = 0
        self._inb[full] = 1
        vtol = np.array([config.LP_PRIMAL_RTOL, config.LP_DUAL_RTOL, config.LP_GAP_RTOL,
                         config.SMALL_LP_UNIQUE_RTOL, config.SMALL_LP_ZERO_RTOL, config.SMALL_LP_DEGENERATE_RTOL])
        certify_basis(self._G, self._h, self.m, E, hE, lo, up, c, full, sol.z, sol.lam, self._inb, chk)
        v = int(verdict(chk, vtol))
        out = LPSolution("optimal" if v >= 0 else "failed", certified=v >= 0, z=sol.z, value=sol.value)
        out.basis, out.lam, out.checks, out.pivots = full, sol.lam, chk, sol.pivots
        out.unique = {1: True, 0: False}.get(v)
        out.warm = True
        if v < 0:
            out.message = "optimum not certified on all rows"
        elif key is not None:
            self.store_basis(key, full, p, me)
        return out

    def _recession_ray(self, c, lo, up, E, hE):
        cone = IncrementalLP(self.ps, max(self.m, 1))
        G, h = self.rows
        fin = np.isfinite(h)
        cone.add_rows(G[fin], np.zeros(int(fin.sum())))
        dlo = np.where(np.isfinite(lo), 0.0, -1.0)
        dup = np.where(np.isfinite(up), 0.0, 1.0)
        finE = np.isfinite(hE)
        sol = cone.solve(c, dlo, dup, E=E[finE], hE=np.zeros(int(finE.sum())))
        if sol.status == "optimal" and sol.certified and sol.value > 0:
            return sol.z
        return np.zeros_like(c)

    def _run(self, c, E, hE, lo, up, basis, Binv, z, lam, work, mode, max_iter, tols, info, config, nfree=0):
        r"""The kernel, with the dual simplex on perturbed costs and a primal cleanup on the true ones.

        A dual feasible start gets :math:`c' = c + N_B^\top\delta` with small positive
        :math:`\delta` (``config.LP_COST_PERTURBATION`` times ``1 + max lambda``, spread
        deterministically): every multiplier of the start is then positive, and the
        ties that make a dual simplex stall on many nearly parallel rows are broken.
        The optimal basis for :math:`c'` is primal feasible; the primal simplex on
        :math:`c` from it (usually no pivot) ends at the optimum of the true LP, which
        is the one certified.
        """
        p = c.shape[0]
        G, h = self._G, self._h
        every = int(config.LP_REFACTOR_EVERY)
        if mode == 1:
            eps = config.LP_RHS_PERTURBATION
            if eps <= 0 or self.m == 0:
                return simplex(G, h, self.m, E, hE, lo, up, c, basis, Binv, z, lam, self._inb, work, 1, max_iter,
                               tols, every, nfree, info, self._rs)
            # primal simplex on rows relaxed by small, spread amounts (no degenerate vertex, the start
            # stays feasible), then the dual simplex on the true rows from its optimal basis
            m = self.m
            hp = h.copy()
            hp[:m] += eps * (1.0 + np.abs(h[:m])) * (0.5 + np.modf(np.arange(1, m + 1) * 0.7548776662466927)[0])
            code, it = simplex(G, hp, m, E, hE, lo, up, c, basis, Binv, z, lam, self._inb, work, 1, max_iter, tols,
                               every, nfree, info, self._rs)
            if code != OPTIMAL:
                return code, it
            if nfree and ((basis >= 2 * p) & (basis < 2 * p + nfree)).any():
                return NUMERICAL, it
            code, it2 = self._run(c, E, hE, lo, up, basis, Binv, z, lam, work, 0, max_iter, tols, info, config, nfree)
            return code, it + it2
        M = np.empty((p, p))
        if not refactor(G, h, E, hE, lo, up, c, basis, Binv, z, lam, M):
            return NUMERICAL, 0
        top = float(np.abs(lam).max()) + float(np.abs(c).max())
        if (lam < -config.LP_DUAL_RTOL * top).any():
            if mode == 0:
                return NO_START, 0
            return simplex(G, h, self.m, E, hE, lo, up, c, basis, Binv, z, lam, self._inb, work, 2, max_iter, tols,
                           every, nfree, info, self._rs)
        eps = config.LP_COST_PERTURBATION
        if eps > 0:
            delta = eps * top * (0.5 + np.modf(np.arange(1, p + 1) * 0.6180339887498949)[0])
            delta += np.maximum(-lam, 0.0)
            cp = c + _normals(basis, G[:self.m], E, p).T @ delta
            code, it = simplex(G, h, self.m, E, hE, lo, up, cp, basis, Binv, z, lam, self._inb, work, 0, max_iter,
                               tols, every, nfree, info, self._rs)
            if code != OPTIMAL:
                return code, it
        else:
            it = 0
        code, it2 = simplex(G, h, self.m, E, hE, lo, up, c, basis, Binv, z, lam, self._inb, work, 1, max_iter, tols,
                            every, nfree, info, self._rs)
        return code, it + it2

    def _solve_from(self, c, lo, up, E, hE, basis0, mode, config):
        p = c.shape[0]
        me = E.shape[0]
        art = []
        nfree = 0
        E_run, hE_run = E, hE
        if basis0 is None:
            basis, lo_k, up_k, art = self.cold_basis(c, lo, up)
            self.n_cold += 1
        elif mode == -1:
            # primal start from a feasible point: free rows z_j = point_j (fixed variables: a bound)
            z0 = basis0
            freej = np.flatnonzero(~(lo == up))
            nfree = freej.size
            Ef = np.zeros((nfree, p))
            Ef[np.arange(nfree), freej] = 1.0
            E_run = np.ascontiguousarray(np.vstack([Ef, E]))
            hE_run = np.ascontiguousarray(np.concatenate([z0[freej], hE]))
            basis = np.empty(p, dtype=np.int64)
            basis[freej] = 2 * p + np.arange(nfree)
            fixed = np.flatnonzero(lo == up)
            basis[fixed] = fixed
            lo_k, up_k = lo, up
            mode = 1
        else:
            basis, lo_k, up_k = basis0.copy(), lo, up
        tols = np.array([config.LP_PRICE_RTOL, config.LP_DUAL_RTOL, config.LP_PRICE_RTOL])
        vtol = np.array([config.LP_PRIMAL_RTOL, config.LP_DUAL_RTOL, config.LP_GAP_RTOL,
                         config.SMALL_LP_UNIQUE_RTOL, config.SMALL_LP_ZERO_RTOL, config.SMALL_LP_DEGENERATE_RTOL])
        Binv = np.empty((p, p))
        z = np.empty(p)
        lam = np.empty(p)
        work = np.empty(p * p + 3 * p + 2 * _K)
        info = np.zeros(p + 2)
        chk = np.full(5, np.nan)
        max_iter = int(config.LP_MAX_ITER_FACTOR * (self.m + 2 * p + me) + 10 * p)
        pivots = 0
        for _grow in range(4):
            code, it = self._run(c, E_run, hE_run, lo_k, up_k, basis, Binv, z, lam, work, mode, max_iter, tols, info,
                                 config, nfree)
            pivots += int(it)
            self.n_pivots += int(it)
            if nfree:
                off = 2 * p
                if code == OPTIMAL and ((basis >= off) & (basis < off + nfree)).any():
                    code = NUMERICAL  # a free row could not leave
                basis = np.where(basis >= off + nfree, basis - nfree, basis)
                nfree = 0
            if code != OPTIMAL or not art:
                break
            # an artificial bound that carries a multiplier limits the optimum: move it out, warm
            pos = [k for k in range(p) if basis[k] in art and lam[k] > 0]
            if not pos:
                break
            if _grow == 3:
                # still binding: look for a ray, max c'd over the recession cone (rows with right-hand
                # side 0, d in a unit box that respects the finite bounds)
                d = self._recession_ray(c, lo, up, E, hE)
                out = LPSolution("unbounded", value=math.inf)
                out.certified = certify_ray(d, c, self.rows[0], self.rows[1], E, hE, lo, up, config.LP_PRIMAL_RTOL)
                if not out.certified:
                    out.status = "failed"
                    out.message = "an artificial bound stays binding and its column is no ray"
                out.ray, out.pivots = d, pivots
                return out
            for j in range(p):
                if j in art:
                    up_k[j] *= 1e4
                if p + j in art:
                    lo_k[j] *= 1e4
            mode = 0
        G, h = self.rows
        if code == OPTIMAL:
            self._inb[:] = 0
            self._inb[basis] = 1
            certify_basis(self._G, self._h, self.m, E, hE, lo_k, up_k, c, basis, z, lam, self._inb, chk)
            v = int(verdict(chk, vtol))
            out = LPSolution("optimal", certified=v >= 0, z=z.copy(), value=float(c @ z))
            out.basis, out.lam, out.checks, out.pivots = basis.copy(), lam.copy(), chk, pivots
            out.unique = {1: True, 0: False}.get(v)
            if not out.certified:
                out.status = "failed"
                out.message = "optimum not certified"
            return out
        if code == INFEASIBLE:
            q = int(info[0])
            y = np.concatenate([[1.0], np.maximum(-info[2:2 + p], 0.0)])
            codes = np.concatenate([[q], basis])
            uses_art = any(codes[i] in art and y[i] > 0 for i in range(len(codes)))
            out = LPSolution("infeasible", value=-math.inf)
            out.certified = (not uses_art) and certify_infeasible(codes, y, G, h, E, hE, lo, up)
            out.basis, out.lam, out.pivots = codes, y, pivots
            if not out.certified:
                out.status = "failed"
                out.message = "infeasibility not certified"
            return out
        if code == UNBOUNDED:
            d = info[2:2 + p].copy()
            out = LPSolution("unbounded", value=math.inf)
            out.certified = certify_ray(d, c, G, h, E, hE, lo, up, config.LP_PRIMAL_RTOL)
            out.ray, out.pivots = d, pivots
            if not out.certified:
                out.status = "failed"
                out.message = "ray not certified"
            return out
        out = LPSolution("failed")
        out.pivots = pivots
        out.message = STATUS_NAMES[int(code)]
        return out
