r"""Numba kernels of the exact recursive polytope (private): a double-description step per cut.

The feasible set :math:`\Theta = \{\theta : A\theta \le b\}` is kept *minimal*
and in both descriptions (Walter and Piet-Lahanier, 1989):

* facets: rows ``A[f]``, ``b[f]`` in slots ``f`` with ``alive[f] = 1``, each a
  side of a data strip (or of the prior box), stored as given;
* vertices: ``V[i]`` for ``i < nv``, with their incidence ``inc[i]`` (a bit
  set over facet slots, ``W`` 64-bit words: bit ``f`` is set when vertex ``i``
  lies on facet ``f``).

A strip :math:`\underline y \le \varphi^\top\theta \le \overline y` is first
*screened* against the vertices, O(n nv), no allocation: with
:math:`m = \min_i \varphi^\top v_i` and :math:`M = \max_i \varphi^\top v_i`
it gives no information when :math:`\underline y \le m` and
:math:`M \le \overline y`, it is inconsistent when
:math:`\underline y > M` or :math:`\overline y < m`, and it cuts otherwise.
Only a cutting side :math:`a^\top\theta \le \beta` changes the
representation (:func:`cut`), by one double-description step (Motzkin et al.,
1953; Fukuda and Prodon, 1996):

* the signed distances :math:`s_i = a^\top v_i - \beta` split the vertices
  into inside (:math:`s_i < 0`), on (:math:`s_i = 0`) and outside, each by a
  certain sign: :math:`|s_i| > \tau`, or, for a vertex that is exactly the
  vertex of its facets (residuals exactly zero), the exact sign of
  :math:`s_i` (error-free products and sums). When a vertex is still
  undecided, or no vertex would stay strictly inside, the side moves outwards
  (:math:`\beta \leftarrow \beta + \delta`) until every vertex is inside or
  outside by more than :math:`\tau` (counted in ``meta[1]``);
* inside and on vertices are kept (on ones get the new facet's bit);
* every *edge* from an inside vertex :math:`u` to an outside vertex :math:`w`
  gives the new vertex :math:`u + t(w - u)`, :math:`t = (e - s_u)/(s_w - s_u)`
  (at most 1; :math:`e = 4(n+2)u\kappa` bounds the rounding of each
  :math:`s`, so :math:`t` is the far end of the crossing's uncertainty and a
  poorly determined crossing, on an edge nearly parallel to the side, is put
  outwards), on the facets :math:`Z = F(u) \cap F(w)` and the new one. :math:`u, w` are adjacent
  exactly when no other vertex lies on all of :math:`Z` (the combinatorial
  test; :math:`|Z| \ge n - 1` is checked first, with bit counts). When
  :math:`|Z| = n - 1` and :math:`u` or :math:`w` is simple (on exactly ``n``
  facets, whose normals are then independent) the face of :math:`Z` is a
  segment and the pair is an edge without the search. The incidence is also
  kept transposed for the step (per facet, the bit set of its vertices), so
  that the neighbours of a simple outside vertex :math:`w` are read off as
  the inside vertices on all but one of its ``n`` facets (``n`` ANDs of bit
  sets over the vertices, instead of a test against every inside vertex),
  and the search "no other vertex on all of :math:`Z`" is the AND of the
  bit sets of :math:`Z`'s facets. On the correlated data of a closed loop
  (simple polytopes of about 1000 vertices, a cut removing about 100 of
  them) the pair loop was the step's cost;
* a new vertex on exactly ``n`` facets is refined by one Newton step on those
  facets' equations (so that its error does not accumulate over the cuts);
  a step larger than :math:`10^{-13}` of the scale is refused (nearly
  dependent facets: it is then no more accurate than the crossing; counted in
  ``meta[2]``);
* facets left with fewer than ``n`` vertices are not facets any more
  (redundant): their slots are freed.

Redundant constraints therefore disappear by construction, and the facet
list stays minimal. Everything is decided on the combinatorics and on certain
signs; where a sign is not certain the step enlarges the set (a side moved
out, a crossing put outwards), so the vertices are those of an outer bound of
the exact set. :math:`\tau = \text{VERTEX\_RTOL}\,(|\beta| + \sum_j |a_j|
\max_i |v_{ij}|)` and :math:`\kappa = \tau / \text{VERTEX\_RTOL}`; a side
that would leave no vertex is not applied.

Conventions as in :mod:`setmembership.kernels`: explicit loops, status codes,
no exceptions, no allocation (scratch arrays are passed in).
"""

import math

import numba
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros
from numba.extending import intrinsic

from .. import config
from .ellipsoid import (INCONSISTENT, INVALID_INPUT, NO_INFORMATION, UNRESOLVED, UPDATED, _check_rows,
                      _solve_in_place)

__all__ = ["FULL_VERTICES", "FULL_FACETS", "REPAIR", "cut", "screen", "vp_update", "vp_update_rows", "set_box",
           "VERTEX_RTOL", "INCONSISTENT_RTOL", "HULL_RTOL"]

#: Kernel code (not a Status): the cut needs more vertex slots than allocated; the sides
#: applied so far are kept (each side is atomic), the strip can be applied again.
FULL_VERTICES = 6
#: Kernel code: no free facet slot.
FULL_FACETS = 7
#: Kernel code: the double-description step found its result inconsistent (see
#: :func:`cut`); nothing was written, the caller recomputes the cut another way.
REPAIR = 8

#: Relative tolerance of the vertex classification (``config.EXACT_VERTEX_RTOL``; see the
#: module notes). A vertex closer to a cutting hyperplane than this is kept as lying on
#: it, so a sliver of that thickness (along a) may be missed.
VERTEX_RTOL = config.EXACT_VERTEX_RTOL
#: A strip counts as inconsistent only when it misses the vertices by more than this
#: (``config.EXACT_INCONSISTENT_RTOL``, relative, same scale as VERTEX_RTOL).
INCONSISTENT_RTOL = config.EXACT_INCONSISTENT_RTOL
#: Relative widening of the vertices' bounds (interval hull, ranges): ``config.EXACT_HULL_RTOL``.
HULL_RTOL = config.EXACT_HULL_RTOL

_ROUNDING_GUARD = config.ROUNDING_GUARD
_VERTEX_RTOL = VERTEX_RTOL
_UNIT_ROUNDOFF = 2.0 ** -53

_ONE = np.uint64(1)
_ZERO = np.uint64(0)


@intrinsic
def _ctpop(typingctx, x):
    # the CPU's population count (llvm.ctpop)
    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])
    return x(x), codegen


if numba.config.DISABLE_JIT:
    # the kernels run as Python (coverage of their source): the same counts in Python
    def _popcount(x):
        return int(x).bit_count()

    def _ctz(x):
        x = int(x)
        return (x & -x).bit_length() - 1
else:
    @numba.njit(cache=True, error_model="numpy", inline="always")
    def _popcount(x):
        return np.int64(_ctpop(x))

    @numba.njit(cache=True, error_model="numpy", inline="always")
    def _ctz(x):
        # index of the lowest set bit of a non-zero word
        return np.int64(trailing_zeros(x))


@numba.njit(cache=True, error_model="numpy", inline="always")
def _bit(f):
    return _ONE << np.uint64(f & 63)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _refine(x, incx, A, b, n, work, cap):
    # one Newton step on the n facets of a simple vertex: x += A_F^-1 (b_F - A_F x); not taken
    # when every residual is within the rounding of its own evaluation (4 u (|b_f| + |a_f|'|x|)):
    # the step would then only move x by rounding noise
    W = incx.shape[0]
    Mx = work[0:n * n].reshape((n, n))
    r = work[n * n:n * n + n]
    k = 0
    settled = True
    for w in range(W):
        word = incx[w]
        while word != _ZERO:
            f = w * 64 + _ctz(word)
            word &= word - _ONE
            if k >= n:
                return False
            s = b[f]
            sc = abs(b[f])
            for j in range(n):
                Mx[k, j] = A[f, j]
                s -= A[f, j] * x[j]
                sc += abs(A[f, j] * x[j])
            r[k] = s
            if abs(s) > 4.0 * _UNIT_ROUNDOFF * sc:
                settled = False
            k += 1
    if k != n or settled:
        return False
    if _solve_in_place(Mx, r[:n].reshape((n, 1)), n):
        for j in range(n):
            if not abs(r[j]) <= cap:
                # a large step: the facets are nearly dependent and the step no more accurate
                # than the conservative crossing; x is kept
                return True
        for j in range(n):
            x[j] += r[j]
    return False


@numba.njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _new_vertex(V, Vb, incb, zw, W, s, u, wv, k, n, fw, fb, err):
    # the point where the edge [u, wv] crosses the hyperplane, on Z = zw[:W] and the new facet;
    # s[u] < 0 < s[wv] are each known to within err: the crossing is at most at
    # t = (err - s[u]) / (s[wv] - s[u]) along the edge, and it is put there (outwards)
    su = s[u]
    sw = s[wv]
    t = (err - su) / (sw - su)
    if t > 1.0:
        t = 1.0
    for j in range(n):
        Vb[k, j] = V[u, j] + t * (V[wv, j] - V[u, j])
    for w in range(W):
        incb[k, w] = zw[w]
    incb[k, fw] |= fb
    return k + 1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _only_pair(zw, W, R0, VW, nw, nv, u, wv):
    # the combinatorial adjacency test with the transposed incidence: no vertex other than
    # u and wv lies on every facet of Z = zw[:W] (AND of the facets' vertex bit sets)
    for q in range(nw):
        if q == nw - 1 and (nv & 63) != 0:
            t = (_ONE << np.uint64(nv & 63)) - _ONE
        else:
            t = ~_ZERO
        for w in range(W):
            word = zw[w]
            while word != _ZERO:
                t &= zw[R0 + (w * 64 + _ctz(word)) * VW + q]
                word &= word - _ONE
        if q == (u >> 6):
            t &= ~_bit(u)
        if q == (wv >> 6):
            t &= ~_bit(wv)
        if t != _ZERO:
            return False
    return True


@numba.njit(cache=True, error_model="numpy", inline="always")
def _two_sum(x, y):
    # x + y = t + e exactly (Knuth)
    t = x + y
    z = t - x
    return t, (x - (t - z)) + (y - z)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _two_prod(x, y):
    # x y = p + e exactly (Dekker's split; the caller rules out overflow and underflow)
    p = x * y
    c = 134217729.0 * x
    xh = c - (c - x)
    xl = x - xh
    c = 134217729.0 * y
    yh = c - (c - y)
    yl = y - yh
    return p, xl * yl - (((p - xh * yh) - xl * yh) - xh * yl)


@numba.njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _grow(buf, m, g):
    # add g to the non-overlapping expansion buf[:m] (Shewchuk's grow-expansion): exact
    for c in range(m):
        g, h = _two_sum(g, buf[c])
        buf[c] = h
    buf[m] = g
    return m + 1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _exact_sum(arow, x, beta, n, buf):
    # arow'x - beta in exact arithmetic: the 2n + 1 terms (products split exactly) summed
    # exactly into an expansion in buf (2n + 1 entries, increasing magnitudes); returns
    # (ok, value) with value of the exact sum's sign (zero only when the sum is), rounded;
    # ok False when a product could overflow or underflow (not decided)
    m = 0
    for j in range(n):
        xv = arow[j]
        yv = x[j]
        p = xv * yv
        if p != 0.0 and not (1e-280 < abs(p) < 1e280 and abs(xv) < 1e280 and abs(yv) < 1e280):
            return False, 0.0
        p, e = _two_prod(xv, yv)
        m = _grow(buf, m, p)
        m = _grow(buf, m, e)
    if not abs(beta) < 1e280:
        return False, 0.0
    m = _grow(buf, m, -beta)
    t = 0.0
    for c in range(m):
        t += buf[c]
    return True, t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _exact_slack(V, inc, i, A, b, alive, a, beta, n, buf):
    # (ok, a'v_i - beta exactly, rounded with its sign): ok when v_i is exactly the vertex of
    # its facets (>= n of them, each residual exactly zero); buf holds 2n + 1 entries
    W = inc.shape[1]
    k = 0
    for w in range(W):
        word = inc[i, w]
        while word != _ZERO:
            f = w * 64 + _ctz(word)
            word &= word - _ONE
            if alive[f] == 0:
                return False, 0.0
            ok, r = _exact_sum(A[f], V[i], b[f], n, buf)
            if not ok or r != 0.0:
                return False, 0.0
            k += 1
    if k < n:
        return False, 0.0
    return _exact_sum(a, V[i], beta, n, buf)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def cut(V, inc, nv, A, b, alive, a, beta, tol, Vb, incb, s, idx, zw, work, meta):
    r"""Intersect the polytope with the half-space :math:`a^\top\theta \le \beta` (one double-description step).

    Parameters
    ----------
    V, inc : arrays (vcap, n) float64 and (vcap, W) uint64
        Vertices and incidence; the first ``nv`` rows are used. Updated in place on success.
    nv : int
        Number of vertices.
    A, b, alive : arrays (64 W, n), (64 W,), (64 W,) uint8
        Facet slots. A free slot receives the new facet.
    a, beta : float64 array (n,), float
        The half-space.
    tol : float
        Classification tolerance :math:`\tau`.
    Vb, incb : arrays like ``V``, ``inc``
        Scratch for the new vertex set.
    s : float64 array (vcap,)
        Scratch (signed distances).
    idx : int64 array (2 vcap,)
        Scratch (indices of inside and outside vertices).
    zw : uint64 array (W + 64 W + (64 W + 2) ceil(vcap / 64) + n,)
        Scratch: ``Z``, the vertex count of each facet slot, then the incidence
        transposed (for each facet slot the bit set of its vertices), the bit set
        of the inside vertices, one of candidates and ``n`` offsets. With only the first
        ``W + 64 W`` words the edges are found by the pair loop alone (same
        result, slower).
    work : float64 array (n^2 + 2n + 1,)
        Scratch of the refinement and of the exact sums.
    meta : int64 array (3,)
        Counters, incremented on ``UPDATED``: ``meta[1]`` sides moved out (an undecided
        vertex, or a flat result), ``meta[2]`` Newton steps refused.

    Returns
    -------
    code, nv_new : int
        ``UPDATED``; ``NO_INFORMATION`` (no vertex outside); ``UNRESOLVED``
        (no vertex strictly inside: not applied); :data:`FULL_VERTICES` or
        :data:`FULL_FACETS` (not applied). Only ``UPDATED`` changes the arrays.
    """
    # One function on purpose: a double-description step is atomic (only UPDATED changes the
    # arrays), and its phases -- classify the vertices with certain signs, find the edges that cross
    # the plane through the incidence bit sets, write the new vertex set into the scratch, swap --
    # share that scratch and its early exits (FULL_VERTICES, FULL_FACETS, UNRESOLVED) must leave the
    # polytope untouched; the refinement (_refine) and the exact sums (_exact_slack) are separate.
    n = V.shape[1]
    W = inc.shape[1]
    vcap = V.shape[0]
    # facet numbers are decoded from incidence bits (up to 64 W) and index A, b, alive;
    # vertex numbers up to nv index V, inc, s: refuse arrays that cannot hold them
    if not (0 <= nv <= vcap and A.shape[0] >= 64 * W and b.shape[0] >= 64 * W and alive.shape[0] >= 64 * W
            and inc.shape[0] >= vcap and s.shape[0] >= vcap and idx.shape[0] >= 2 * vcap
            and Vb.shape[0] >= vcap and incb.shape[0] >= vcap and incb.shape[1] >= W
            and zw.shape[0] >= W + 64 * W):
        return INVALID_INPUT, nv
    for i in range(nv):
        t = -beta
        for j in range(n):
            t += a[j] * V[i, j]
        s[i] = t
    # A vertex with |s_i| <= tau is undecided, unless it is exactly the vertex of its facets
    # (their residuals exactly zero, by error-free sums: _exact_slack): then s_i is computed
    # exactly and its sign decides (zero: on the new facet). If an undecided vertex remains,
    # or no vertex would be strictly inside (a flat set), the side moves out: delta grows
    # until every vertex is inside or outside by more than tau. Either way every vertex is
    # classified by a certain sign (s_i < 0 inside, s_i = 0 on, s_i > 0 outside), so no
    # incidence is a guess; the result is an outer bound of the exact cut.
    delta = 0.0
    undecided = False
    n_in = 0
    n_out = 0
    for i in range(nv):
        t = s[i]
        if not (t > tol or t < -tol) and not undecided:
            ok, t = _exact_slack(V, inc, i, A, b, alive, a, beta, n, work)
            if ok:
                s[i] = t
            else:
                undecided = True
        if t > 0.0:
            n_out += 1
        elif t < 0.0:
            n_in += 1
    if n_out == 0 and not undecided:
        return NO_INFORMATION, nv
    if undecided or n_in == 0:
        moved = True
        while moved:
            moved = False
            for i in range(nv):
                t = s[i] - delta
                if t >= -tol and t <= tol:
                    delta = s[i] + 2.0 * tol
                    moved = True
        n_in = 0
        n_out = 0
        for i in range(nv):
            t = s[i] - delta
            s[i] = t
            if t > tol:
                n_out += 1
            elif t < -tol:
                n_in += 1
        if n_out == 0:
            return NO_INFORMATION, nv
        if n_in == 0:
            return UNRESOLVED, nv
        beta += delta
    fslot = -1
    for f in range(alive.shape[0]):
        if alive[f] == 0:
            fslot = f
            break
    if fslot < 0:
        return FULL_FACETS, nv
    fw = fslot >> 6
    fb = _bit(fslot)
    # the error allowed for each s_i: the rounding of a'v - beta, with the scale kappa = tol / VERTEX_RTOL
    err = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF * (tol / _VERTEX_RTOL)
    # lists of inside and outside vertices
    pi = 0
    po = vcap
    for i in range(nv):
        if s[i] < 0.0:
            idx[pi] = i
            pi += 1
        elif s[i] > 0.0:
            idx[po] = i
            po += 1
    # kept vertices (inside and on)
    k = 0
    for i in range(nv):
        if s[i] <= 0.0:
            for j in range(n):
                Vb[k, j] = V[i, j]
            for w in range(W):
                incb[k, w] = inc[i, w]
            if s[i] == 0.0:
                incb[k, fw] |= fb
            k += 1
    n_kept = k
    # new vertices on the edges that cross the hyperplane
    need = n - 1
    F = alive.shape[0]
    VW = (vcap + 63) >> 6
    R0 = W + F
    use_bits = n >= 2 and zw.shape[0] >= R0 + F * VW + 2 * VW + n
    nw = (nv + 63) >> 6
    if use_bits:
        # the incidence transposed: row f (zw[R0 + f VW:]) is the bit set of the vertices on
        # facet slot f; then the bit set of the inside vertices
        IN0 = R0 + F * VW
        C0 = IN0 + VW
        L0 = C0 + VW
        for f in range(F):
            if alive[f] != 0:
                for q in range(nw):
                    zw[R0 + f * VW + q] = _ZERO
        for i in range(nv):
            bi = _bit(i)
            qi = i >> 6
            for w in range(W):
                word = inc[i, w]
                while word != _ZERO:
                    f = w * 64 + _ctz(word)
                    if alive[f] == 0:
                        use_bits = False  # a bit of a free slot: rows not cleared, use the pair loop
                    zw[R0 + f * VW + qi] |= bi
                    word &= word - _ONE
        for q in range(nw):
            zw[IN0 + q] = _ZERO
        for qi in range(pi):
            i = idx[qi]
            zw[IN0 + (i >> 6)] |= _bit(i)
    for qo in range(vcap, po):
        wv = idx[qo]
        cw = 0
        for w in range(W):
            cw += _popcount(inc[wv, w])
        if use_bits and cw == n:
            # a simple outside vertex: its neighbours are the other vertices on n - 1 of its
            # n facets; candidates = inside vertices on all but one of them (bit sets, in
            # increasing index order, as the pair loop below would visit them)
            p = 0
            for w in range(W):
                word = inc[wv, w]
                while word != _ZERO:
                    zw[L0 + p] = np.uint64(R0 + (w * 64 + _ctz(word)) * VW)
                    p += 1
                    word &= word - _ONE
            for q in range(nw):
                ins = zw[IN0 + q]
                acc = _ZERO
                if ins != _ZERO and ((zw[zw[L0] + q] | zw[zw[L0 + 1] + q]) & ins) != _ZERO:
                    # OR over the dropped facet of the AND of the others: prefix and suffix ANDs
                    pre = ins
                    for drop in range(n):
                        t = pre
                        for l in range(drop + 1, n):
                            t &= zw[zw[L0 + l] + q]
                        acc |= t
                        pre &= zw[zw[L0 + drop] + q]
                zw[C0 + q] = acc
            for q in range(nw):
                word = zw[C0 + q]
                while word != _ZERO:
                    u = q * 64 + _ctz(word)
                    word &= word - _ONE
                    cnt = 0
                    for w in range(W):
                        z = inc[u, w] & inc[wv, w]
                        zw[w] = z
                        cnt += _popcount(z)
                    if cnt < need:
                        continue
                    if cnt > need and not _only_pair(zw, W, R0, VW, nw, nv, u, wv):
                        continue
                    if k >= vcap:
                        return FULL_VERTICES, nv
                    k = _new_vertex(V, Vb, incb, zw, W, s, u, wv, k, n, fw, fb, err)
            continue
        for qi in range(pi):
            u = idx[qi]
            cnt = 0
            for w in range(W):
                z = inc[u, w] & inc[wv, w]
                zw[w] = z
                cnt += _popcount(z)
            if cnt < need:
                continue
            simple = False
            if cnt == need:
                # |Z| = n - 1 and u or w simple (on exactly n facets, whose normals are then
                # independent): Z has rank n - 1, its face is a segment, the edge [u, w]
                cu = 0
                for w in range(W):
                    cu += _popcount(inc[u, w])
                simple = cu == n or cw == n
            if not simple:
                if use_bits:
                    if not _only_pair(zw, W, R0, VW, nw, nv, u, wv):
                        continue
                else:
                    adjacent = True
                    for v in range(nv):
                        if v == u or v == wv:
                            continue
                        inside_all = True
                        for w in range(W):
                            if (inc[v, w] & zw[w]) != zw[w]:
                                inside_all = False
                                break
                        if inside_all:
                            adjacent = False
                            break
                    if not adjacent:
                        continue
            if k >= vcap:
                return FULL_VERTICES, nv
            k = _new_vertex(V, Vb, incb, zw, W, s, u, wv, k, n, fw, fb, err)
    # the new facet
    for j in range(n):
        A[fslot, j] = a[j]
    b[fslot] = beta
    alive[fslot] = 1
    # Newton step for the new simple vertices (steps larger than 1e-13 of the vertices' scale
    # refused: nearly dependent facets)
    amax = 0.0
    for j in range(n):
        amax = max(amax, abs(a[j]))
    cap = 0.1 * tol / amax
    refused = 0
    for i in range(n_kept, k):
        cnt = 0
        for w in range(W):
            cnt += _popcount(incb[i, w])
        if cnt == n and _refine(Vb[i], incb[i], A, b, n, work, cap):
            refused += 1
    # Consistency (the combinatorics can be misled by vertices closer than tau, e.g. where
    # many strips meet at the truth): every vertex is on >= n facets; the new facet has >= n
    # vertices; an old facet with a vertex strictly inside the half-space stays a facet.
    # Otherwise nothing is written and REPAIR is returned (the caller recomputes the cut).
    for i in range(k):
        cnt = 0
        for w in range(W):
            cnt += _popcount(incb[i, w])
        if cnt < n:
            alive[fslot] = 0
            return REPAIR, nv
    # vertices per facet, counts in zw[W:]: from the set bits (O(k n)), or with the transposed
    # incidence, the kept vertices of each facet by popcounts over its vertex bit set (the
    # outside vertices masked out), the on vertices for the new facet, then the new vertices
    for f in range(F):
        zw[W + f] = _ZERO
    if use_bits:
        for q in range(nw):
            zw[C0 + q] = _ZERO
        for qo in range(vcap, po):
            i = idx[qo]
            zw[C0 + (i >> 6)] |= _bit(i)
        for f in range(F):
            if alive[f] != 0:
                t = 0
                for q in range(nw):
                    t += _popcount(zw[R0 + f * VW + q] & ~zw[C0 + q])
                zw[W + f] = np.uint64(t)
        zw[W + fslot] = np.uint64(n_kept - pi)
        first = n_kept
    else:
        first = 0
    for i in range(first, k):
        for w in range(W):
            word = incb[i, w]
            while word != _ZERO:
                zw[W + w * 64 + _ctz(word)] += _ONE
                word &= word - _ONE
    for f in range(F):
        if alive[f] == 0 or np.int64(zw[W + f]) >= n:
            continue
        if f == fslot:
            alive[fslot] = 0
            return REPAIR, nv
        w = f >> 6
        bt = _bit(f)
        for i in range(n_kept):
            if incb[i, w] & bt:
                t = -beta
                for j in range(n):
                    t += a[j] * Vb[i, j]
                if t < -tol:
                    alive[fslot] = 0
                    return REPAIR, nv
    # facets with fewer than n vertices are gone (redundant)
    for f in range(F):
        if alive[f] == 0 or np.int64(zw[W + f]) >= n:
            continue
        alive[f] = 0
        w = f >> 6
        bt = _bit(f)
        for i in range(k):
            incb[i, w] &= ~bt
    for i in range(k):
        for j in range(n):
            V[i, j] = Vb[i, j]
        for w in range(W):
            inc[i, w] = incb[i, w]
    if delta > 0.0:
        meta[1] += 1
    meta[2] += refused
    return UPDATED, k


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def screen(V, nv, phi):
    """``(min, max)`` of :math:`\\varphi^\\top v` over the first ``nv`` vertices: O(n nv), no allocation.

    Parameters
    ----------
    V : float64 array (vcap, n)
        Vertices.
    nv : int
        Number of vertices in use.
    phi : float64 array (n,)
        The direction.

    Returns
    -------
    (float, float)
    """
    n = V.shape[1]
    lo = math.inf
    hi = -math.inf
    for i in range(nv):
        t = 0.0
        for j in range(n):
            t += phi[j] * V[i, j]
        if t < lo:
            lo = t
        if t > hi:
            hi = t
    return lo, hi


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _vmax(V, nv, vmax):
    # vmax[0:n] = max_i |v_ij|, vmax[n:2n] = min_i v_ij, vmax[2n:3n] = max_i v_ij (the vertices' box)
    n = V.shape[1]
    for j in range(n):
        vmax[j] = 0.0
        vmax[n + j] = math.inf
        vmax[2 * n + j] = -math.inf
    for i in range(nv):
        for j in range(n):
            t = V[i, j]
            if abs(t) > vmax[j]:
                vmax[j] = abs(t)
            if t < vmax[n + j]:
                vmax[n + j] = t
            if t > vmax[2 * n + j]:
                vmax[2 * n + j] = t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def vp_update(V, inc, meta, A, b, alive, vmax, phi, y, bound, inflation, Vb, incb, s, idx, zw, work, neg):
    r"""Screen one strip against the vertices and, when it cuts, apply its sides.

    The strip :math:`|y - \varphi^\top\theta| \le \gamma` is widened by
    ``inflation * (|y| + gamma)`` and by ``ROUNDING_GUARD * (n+2) * u *
    sum_j |phi_j| max_i |v_ij|`` (the rounding of a measurement
    :math:`y = \varphi^\top\theta + v` made in float64). With the scale
    :math:`\kappa = |y| + \gamma + \sum_j|\varphi_j|\max_i|v_{ij}|` and
    :math:`m, M` from :func:`screen`:

    * :math:`\underline y > M + \epsilon\kappa` or :math:`\overline y < m - \epsilon\kappa`
      (:math:`\epsilon` = ``INCONSISTENT_RTOL``): :data:`INCONSISTENT`;
    * :math:`\overline y < M - \tau` cuts from above, :math:`\underline y > m + \tau`
      from below (:math:`\tau = \text{VERTEX\_RTOL}\,\kappa`); each cutting side
      is applied by :func:`cut`;
    * no side cuts: :data:`NO_INFORMATION`; sides that cut but leave no vertex
      strictly inside: :data:`UNRESOLVED` (nothing applied).

    Before the screen, the range of :math:`\varphi^\top\theta` over the vertices'
    bounding box (``vmax[n:3n]``) is compared with the strip in O(n): most
    strips contain it once the set is small, and stop there.

    ``meta[0]`` is the number of vertices; ``vmax`` holds ``max_i |v_ij|``, then
    the box ``min_i v_ij``, ``max_i v_ij`` (``3n`` entries).

    Parameters
    ----------
    V, inc, meta, A, b, alive, vmax : arrays
        The state: vertices ``V`` (vcap, n), incidence ``inc`` (vcap, W)
        uint64, ``meta`` int64 (3,) (``meta[0]`` the vertex count, then the
        counters of :func:`cut`), facet slots ``A`` (64 W, n), ``b`` (64 W,),
        ``alive`` (64 W,) uint8, ``vmax`` (3n,); updated in place.
    phi, y, bound : float64 array (n,), float, float
        The strip.
    inflation : float
        Relative widening of the strip.
    Vb, incb, s, idx, zw, work, neg : arrays
        Scratch, as in :func:`cut` (``neg`` (n,) holds the negated regressor).

    Returns
    -------
    int
        A status code, or :data:`FULL_VERTICES` / :data:`FULL_FACETS` (the
        sides applied before are kept; applying the strip again is harmless);
        :data:`INVALID_INPUT` also when ``meta[0]`` exceeds the capacity.
    """
    n = V.shape[1]
    if not (bound > 0.0 and bound < math.inf) or not (abs(y) < math.inf):
        return INVALID_INPUT
    mag = 0.0
    for j in range(n):
        if not abs(phi[j]) < math.inf:
            return INVALID_INPUT
        mag += abs(phi[j]) * vmax[j]
    nv = meta[0]
    if not 0 <= nv <= V.shape[0]:  # the vertex count indexes V: never trust it unchecked
        return INVALID_INPUT
    guard = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF
    widen = bound + inflation * (abs(y) + bound) + guard * mag
    dlo = y - widen
    dhi = y + widen
    scale = abs(y) + widen + mag
    # the vertices' box first, O(n): a strip that contains the box's range gives no information
    bmid = 0.0
    bhalf = 0.0
    for j in range(n):
        c = 0.5 * vmax[n + j] + 0.5 * vmax[2 * n + j]
        r = 0.5 * vmax[2 * n + j] - 0.5 * vmax[n + j]
        bmid += phi[j] * c
        bhalf += abs(phi[j]) * r
    if dlo <= bmid - bhalf and bmid + bhalf <= dhi:
        return NO_INFORMATION
    m, M = screen(V, nv, phi)
    tinc = INCONSISTENT_RTOL * scale
    if dlo > M + tinc or dhi < m - tinc:
        return INCONSISTENT
    tol = VERTEX_RTOL * scale
    cut_hi = dhi < M - tol
    cut_lo = dlo > m + tol
    if not (cut_hi or cut_lo):
        return NO_INFORMATION
    applied = False
    unresolved = False
    if cut_hi:
        code, k = cut(V, inc, nv, A, b, alive, phi, dhi, tol, Vb, incb, s, idx, zw, work, meta)
        if code == UPDATED:
            nv = k
            meta[0] = k
            applied = True
        elif code == UNRESOLVED:
            unresolved = True
        elif code != NO_INFORMATION:
            return code
    if cut_lo:
        for j in range(n):
            neg[j] = -phi[j]
        code, k = cut(V, inc, nv, A, b, alive, neg, -dlo, tol, Vb, incb, s, idx, zw, work, meta)
        if code == UPDATED:
            nv = k
            meta[0] = k
            applied = True
        elif code == UNRESOLVED:
            unresolved = True
        elif code != NO_INFORMATION:
            if applied:
                _vmax(V, nv, vmax)
            return code
    if applied:
        _vmax(V, nv, vmax)
        return UPDATED
    if unresolved:
        return UNRESOLVED
    return NO_INFORMATION


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def vp_update_rows(V, inc, meta, A, b, alive, vmax, counts, Phi, y, bounds, inflation, stop_on_inconsistent,
                   statuses, Vb, incb, s, idx, zw, work, neg):
    """:func:`vp_update` for each row; rows checked first; counts the outcomes of the rows applied.

    Parameters
    ----------
    V, inc, meta, A, b, alive, vmax : arrays
        The state: vertices ``V`` (vcap, n), incidence ``inc`` (vcap, W)
        uint64, ``meta`` int64 (3,) (``meta[0]`` the vertex count, then the
        counters of :func:`cut`), facet slots ``A`` (64 W, n), ``b`` (64 W,),
        ``alive`` (64 W,) uint8, ``vmax`` (3n,); updated in place.
    counts : float64 array
        Outcome counters, indexed by status code.
    Phi, y, bounds : float64 arrays (m, n), (m,), (m,)
        The strips.
    inflation : float
        Relative widening of every strip.
    stop_on_inconsistent : bool
        Stop at the first inconsistent row.
    statuses : int8 array (m,)
        The status of each row processed.
    Vb, incb, s, idx, zw, work, neg : arrays
        Scratch, as in :func:`cut` (``neg`` (n,) holds the negated regressor).

    Returns
    -------
    int
        -1 when all rows were processed, else the row at which it stopped:
        an invalid row (nothing applied), an inconsistent row (with
        ``stop_on_inconsistent``), or a row that needs more room
        (:data:`FULL_VERTICES` / :data:`FULL_FACETS` in ``statuses``; the
        rows before it are applied and counted).
    """
    bad = _check_rows(Phi, y, bounds, statuses)
    if bad >= 0:
        return bad
    for i in range(Phi.shape[0]):
        st = vp_update(V, inc, meta, A, b, alive, vmax, Phi[i], y[i], bounds[i], inflation, Vb, incb, s, idx,
                       zw, work, neg)
        statuses[i] = st
        if st == FULL_VERTICES or st == FULL_FACETS or st == REPAIR or st == INVALID_INPUT:
            return i
        if st == INCONSISTENT:
            if stop_on_inconsistent:
                return i
        else:
            counts[st] += 1.0
    return -1


def set_box(lower, upper, vcap, n_words):
    """Arrays of the box ``lower <= theta <= upper``: ``(V, inc, meta, A, b, alive, vmax)``.

    Facet slot ``j`` is :math:`\\theta_j \\le u_j`, slot ``n + j`` is
    :math:`-\\theta_j \\le -l_j`; the ``2^n`` corners are the vertices.

    Parameters
    ----------
    lower, upper : array_like (n,)
        The box.
    vcap : int
        Vertex capacity (rows of ``V``), at least ``2^n``.
    n_words : int
        Words of 64 bits per incidence row: ``64 n_words`` facet slots, at least ``2n``.

    Returns
    -------
    tuple of arrays
    """
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    n = lower.shape[0]
    nv = 1 << n
    F = 64 * n_words
    if vcap < nv or F < 2 * n:
        raise ValueError("capacity below the prior box's vertices or facets")
    V = np.zeros((vcap, n))
    inc = np.zeros((vcap, n_words), dtype=np.uint64)
    bits = (np.arange(nv)[:, None] >> np.arange(n)[None, :]) & 1  # 1: upper face
    V[:nv] = np.where(bits == 1, upper[None, :], lower[None, :])
    for i in range(nv):
        for j in range(n):
            f = j if bits[i, j] else n + j
            inc[i, f >> 6] |= np.uint64(1) << np.uint64(f & 63)
    A = np.zeros((F, n))
    bb = np.zeros(F)
    alive = np.zeros(F, dtype=np.uint8)
    A[:n] = np.eye(n)
    bb[:n] = upper
    A[n:2 * n] = -np.eye(n)
    bb[n:2 * n] = -lower
    alive[:2 * n] = 1
    meta = np.array([nv, 0, 0], dtype=np.int64)
    vmax = np.concatenate([np.maximum(np.abs(lower), np.abs(upper)), lower, upper])
    return V, inc, meta, A, bb, alive, vmax


# ---------------------------------------------------------------------------
# The drift step (time-varying parameters): every facet moves out by the drift
# set's support along its normal.

from .parallelotope import _drift_invalid, _drift_is_zero, _drift_support  # noqa: E402

__all__ += ["vp_shift"]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def vp_shift(V, inc, meta, A, b, alive, vmax, kind, delta, W, bnew, Vb, work, vabs):
    r"""Drift step: move every facet out by the drift set's support, :math:`b_f \leftarrow b_f + h_D(a_f)`.

    :math:`h_D(a) = |a|^\top\delta` for the box :math:`[-\delta, \delta]`,
    :math:`\sqrt{a^\top W a}` for the ellipsoid :math:`\{d : d^\top W^{-1} d \le 1\}`
    (each with its rounding bound, and the new right-hand side by two units of
    its last place). The shifted polytope contains the Minkowski sum of the old
    one and :math:`D` (for every point :math:`x + d`,
    :math:`a_f^\top(x + d) \le b_f + h_D(a_f)`); for ``n >= 2`` it is larger
    than the sum, which has extra facets.

    The vertices are moved without a new double-description when the
    combinatorics cannot change: every vertex is simple (on exactly ``n``
    facets) and its moved position :math:`v' = v + A_F^{-1}(b'_F - A_F v)`
    (one Newton step on its own facets, exact for this linear system) is
    strictly inside every other facet, by more than the classification
    tolerance :math:`\tau = \text{VERTEX\_RTOL}\,(|b'_f| + \sum_j |a_{fj}|
    \max_i |v'_{ij}|)`. Along the path :math:`b + t\,h`, :math:`0 \le t \le 1`,
    each :math:`v'(t)` and each slack :math:`a_f^\top v'(t) - b_f - t h_f` is
    affine in :math:`t`, negative at both ends, hence throughout: no vertex
    meets another facet, no basis changes, and the old incidences describe the
    new polytope. O(nv (n^3 + F n)), no allocation.

    Parameters
    ----------
    V, inc, meta, A, b, alive, vmax : arrays
        The state (see the module notes), updated in place on :data:`UPDATED`.
    kind : int
        ``DRIFT_BOX`` or ``DRIFT_ELLIPSOID`` (:mod:`setmembership.kernels.parallelotope`).
    delta : float64 array (n,)
        The box's half-widths (read for a box).
    W : float64 array (n, n)
        The ellipsoid's shape, symmetric positive definite (read for an ellipsoid).
    bnew : float64 array (F,)
        Receives the shifted right-hand sides of every slot (also when the
        vertices cannot be moved in place: the caller rebuilds from them).
    Vb : float64 array (vcap, n)
        Scratch for the moved vertices.
    work : float64 array
        Scratch, ``n * n + n`` entries.
    vabs : float64 array (n,)
        Scratch.

    Returns
    -------
    int
        :data:`UPDATED`; :data:`NO_INFORMATION` (zero drift, nothing changed);
        :data:`INVALID_INPUT` (a negative or non-finite drift);
        :data:`UNRESOLVED` (a shifted bound beyond ``config.DRIFT_MAX_BOUND``; nothing changed);
        :data:`REPAIR` (the combinatorics may change: nothing changed, ``bnew``
        holds the shifted facets for the caller's rebuild).
    """
    n = V.shape[1]
    F = A.shape[0]
    if _drift_invalid(kind, delta, W):
        return INVALID_INPUT
    if _drift_is_zero(kind, delta):
        return NO_INFORMATION
    guard = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF
    for f in range(F):
        bnew[f] = b[f]
        if alive[f]:
            h = _drift_support(A[f], kind, delta, W, guard)
            t = b[f] + h + 2.0 * _UNIT_ROUNDOFF * (abs(b[f]) + h)
            if not abs(t) < config.DRIFT_MAX_BOUND:
                return UNRESOLVED
            bnew[f] = t
    nv = meta[0]
    nw = inc.shape[1]
    Mx = work[0:n * n].reshape((n, n))
    r = work[n * n:n * n + n]
    for i in range(nv):
        k = 0
        for w in range(nw):
            word = inc[i, w]
            if word == _ZERO:
                continue
            for bitpos in range(64):
                if (word >> np.uint64(bitpos)) & _ONE:
                    f = w * 64 + bitpos
                    if f >= F or not alive[f]:
                        continue
                    if k >= n:
                        return REPAIR  # a degenerate vertex (on more than n facets)
                    s = bnew[f]
                    for j in range(n):
                        Mx[k, j] = A[f, j]
                        s -= A[f, j] * V[i, j]
                    r[k] = s
                    k += 1
        if k != n:
            return REPAIR
        if not _solve_in_place(Mx, r[:n].reshape((n, 1)), n):
            return REPAIR
        for j in range(n):
            Vb[i, j] = V[i, j] + r[j]
    for j in range(n):
        vabs[j] = 0.0
    for i in range(nv):
        for j in range(n):
            if abs(Vb[i, j]) > vabs[j]:
                vabs[j] = abs(Vb[i, j])
    for f in range(F):
        if not alive[f]:
            continue
        mag = abs(bnew[f])
        for j in range(n):
            mag += abs(A[f, j]) * vabs[j]
        tol = _VERTEX_RTOL * mag
        wf = f >> 6
        bf = _bit(f)
        for i in range(nv):
            if inc[i, wf] & bf:
                continue
            s = -bnew[f]
            for j in range(n):
                s += A[f, j] * Vb[i, j]
            if not s < -tol:
                return REPAIR
    for i in range(nv):
        for j in range(n):
            V[i, j] = Vb[i, j]
    for f in range(F):
        b[f] = bnew[f]
    _vmax(V, nv, vmax)
    return UPDATED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def vp_rebuild(V, inc, meta, A, b, alive, vmax, Af, bf, alivef, lower, upper, Vb, incb, s, idx, zw, work):
    r"""The polytope :math:`\{x : l \le x \le u,\ a_f^\top x \le b_f,\ f \text{ alive in } (Af, bf)\}` by double description.

    ``V, inc, meta, A, b, alive, vmax`` (all-zero arrays of the estimator's
    capacity) receive the box ``lower <= x <= upper``, then each facet is
    applied by :func:`cut` (facets it makes redundant, the box's faces among
    them, are freed and their slots reused; the faces that remain are facets of
    the result). The other arrays are not touched.

    Parameters
    ----------
    V, inc, meta, A, b, alive, vmax : arrays
        The state to fill, as in :func:`vp_update`.
    Af, bf, alivef : arrays
        The facets to apply (slots as ``A``, ``b``, ``alive``).
    lower, upper : float64 arrays (n,)
        The box the rebuild starts from.
    Vb, incb, s, idx, zw, work : arrays
        Scratch, as in :func:`cut`.

    Returns
    -------
    int
        :data:`UPDATED`; :data:`REPAIR` when a cut failed; a FULL code; or
        :data:`INVALID_INPUT` for arrays too small for the box's faces.
    """
    n = V.shape[1]
    nw = inc.shape[1]
    nv = 1 << n
    if nw < (2 * n + 63) // 64 or A.shape[0] < 64 * nw or b.shape[0] < 64 * nw or alive.shape[0] < 64 * nw:
        return INVALID_INPUT  # the box's face numbers (up to 2n) index inc's words and the facet slots
    if V.shape[0] < nv or A.shape[0] < 2 * n:
        return FULL_VERTICES
    for i in range(nv):
        for w in range(nw):
            inc[i, w] = _ZERO
        for j in range(n):
            if (i >> j) & 1:
                V[i, j] = upper[j]
                f = j
            else:
                V[i, j] = lower[j]
                f = n + j
            inc[i, f >> 6] |= _bit(f)
    for f in range(A.shape[0]):
        alive[f] = 0
        b[f] = 0.0
        for j in range(n):
            A[f, j] = 0.0
    for j in range(n):
        A[j, j] = 1.0
        b[j] = upper[j]
        A[n + j, j] = -1.0
        b[n + j] = -lower[j]
        alive[j] = 1
        alive[n + j] = 1
    scale_x = 0.0
    for j in range(n):
        scale_x = max(scale_x, abs(lower[j]), abs(upper[j]))
    for f in range(Af.shape[0]):
        if not alivef[f]:
            continue
        mag = abs(bf[f])
        for j in range(n):
            mag += abs(Af[f, j]) * scale_x
        tol = _VERTEX_RTOL * mag
        code, k = cut(V, inc, nv, A, b, alive, Af[f], bf[f], tol, Vb, incb, s, idx, zw, work, meta)
        if code == UPDATED:
            nv = k
        elif code == FULL_VERTICES or code == FULL_FACETS:
            return code
        elif code != NO_INFORMATION:
            return REPAIR
    meta[0] = nv
    _vmax(V, nv, vmax)
    return UPDATED


__all__ += ["vp_rebuild"]
