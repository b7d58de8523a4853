r"""A small dense LP solver in numba, with a certificate for every answer (deprecated).

**Deprecated.** The library's centres use :mod:`setmembership.lp.centre` (the same
LPs on the incremental LP's bounded simplex and its certifier,
:mod:`setmembership.lp.certify`); nothing in the library calls this module, and it
will be removed. Importing it warns.

The LPs of a centre of the exact polytope are tiny: ``n + 1`` variables (the
Chebyshev ball) or ``2n + 1`` (its tie-break), tens to a few hundred rows.
HiGHS solves them in well under a millisecond, but a call of
:func:`scipy.optimize.linprog` costs about 2 ms of set-up and checking around
it; in a closed loop that asks for a centre at every falsification this was
most of the estimator's time. This module solves them in compiled code and
*certifies* each answer; an answer without a certificate is not used (the
caller then asks HiGHS, see :func:`tiebroken_centre`).

**The method.** :func:`active_set_lp` maximises :math:`c^\top z` subject to
:math:`G z \le h` from a feasible point :math:`z_0` (primal simplex in
inequality form, dense). The working set :math:`B` holds linearly independent
rows active at :math:`z`:

* while :math:`|B| < p` the step is along the projection of :math:`c` on the
  null space of :math:`G_B` (modified Gram-Schmidt) to the first row it meets,
  which joins :math:`B`;
* at a vertex (:math:`|B| = p`) the multipliers solve
  :math:`G_B^\top\lambda = c`; all :math:`\lambda \ge 0` is optimal, else the
  row with the most negative one leaves along :math:`G_B d = -e_q`
  (:math:`c^\top d = -\lambda_q > 0`) to the first row met (ratio test);
* after ``p`` steps that did not move (degenerate vertex), Bland's rule
  (smallest row index, for the leaving row and among ties in the ratio test)
  until a step moves, so the method cannot cycle.

**The certificate** (:func:`certificate`, the shared certifier
:func:`setmembership.lp.certify.certify_basis` on this LP with free variables): at
the final vertex :math:`z` (the solution of :math:`G_B z = h_B`) and with
:math:`\lambda` on :math:`B` (zero elsewhere),

.. math::

    \max_i \frac{g_i^\top z - h_i}{1 + |h_i| + |g_i|^\top |z|} \le \epsilon_p,\qquad
    \lambda \ge -\epsilon_d \max_k \lambda_k,\qquad
    \frac{\lVert G_B^\top\lambda - c\rVert_\infty}{\lVert c\rVert_\infty + |G_B|^\top|\lambda|} \le \epsilon_d,\qquad
    \frac{|c^\top z - h_B^\top\lambda|}{1 + |c^\top z| + |h_B|^\top|\lambda|} \le \epsilon_g,

with :math:`\epsilon_p, \epsilon_d, \epsilon_g` =
``config.SMALL_LP_PRIMAL_RTOL``, ``SMALL_LP_DUAL_RTOL``, ``SMALL_LP_GAP_RTOL``:
``z`` is feasible, ``lambda`` is dual feasible, and by weak duality no
feasible point does better than :math:`c^\top z` by more than the gap and the
dual residual allow.

**Uniqueness.** The optimum is unique when the rows of :math:`B` all carry
multipliers above ``config.SMALL_LP_UNIQUE_RTOL`` times the largest (strict
complementarity on ``p`` independent rows: any other optimum would lie on
them all). It is certainly *not* unique when a multiplier of :math:`B` is
below ``config.SMALL_LP_ZERO_RTOL`` times the largest and no other row is
active at :math:`z` (slack above ``config.SMALL_LP_DEGENERATE_RTOL``; the
multipliers are then the only ones, and by Goldman and Tucker's theorem a
strictly complementary optimum leaves that row inactive: a second optimum).
Anything in between is *undecided*, and the caller does not guess.

Everything is O(m p) per step plus O(p^3) for the small solves; no exception
in the kernels (status codes), scratch arrays passed in.
"""

import math
import warnings

import numba
import numpy as np

from .. import config
from ..kernels import _solve_in_place
from .certify import certify_basis, verdict

warnings.warn("setmembership.lp.dense is deprecated: the centres use setmembership.lp.centre (the incremental "
              "LP's simplex and certifier); this module will be removed", DeprecationWarning, stacklevel=2)

__all__ = [
    "OPTIMAL",
    "UNBOUNDED",
    "INFEASIBLE",
    "ITERATION_LIMIT",
    "NUMERICAL",
    "SmallLPResult",
    "active_set_lp",
    "certificate",
    "maximise",
    "solve",
    "chebyshev",
    "tiebreak",
    "tiebroken_centre",
    "centre_kernel",
    "counters",
]

#: Status codes of :func:`active_set_lp`.
OPTIMAL = 0
UNBOUNDED = 1
INFEASIBLE = 2
ITERATION_LIMIT = 3
NUMERICAL = 4

_STATUS_NAMES = {OPTIMAL: "optimal", UNBOUNDED: "unbounded", INFEASIBLE: "infeasible",
                 ITERATION_LIMIT: "iteration limit", NUMERICAL: "numerical failure"}

#: Process-wide tallies of :func:`tiebroken_centre`: centres given by this solver, and
#: the calls that had to go to HiGHS, by reason.
counters = {"small_lp": 0, "highs": 0, "reasons": {}}


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _dot_row(G, i, d, p):
    t = 0.0
    for j in range(p):
        t += G[i, j] * d[j]
    return t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _ratio_test(G, h, z, d, inb, m, p, bland):
    # first row met along z + alpha d (alpha >= 0); ties to the largest g'd, or the smallest index (Bland)
    dn = 0.0
    for j in range(p):
        if abs(d[j]) > dn:
            dn = abs(d[j])
    best = math.inf
    row = -1
    best_gd = 0.0
    for i in range(m):
        if inb[i]:
            continue
        gd = 0.0
        gn = 0.0
        for j in range(p):
            gd += G[i, j] * d[j]
            gn += abs(G[i, j])
        if not gd > 1e-13 * gn * dn:
            continue
        sl = h[i] - _dot_row(G, i, z, p)
        if sl < 0.0:
            sl = 0.0
        a = sl / gd
        if a < best * (1.0 - 1e-12) or row < 0:
            best, row, best_gd = a, i, gd
        elif a <= best * (1.0 + 1e-12) and not bland and gd > best_gd:
            if a < best:
                best = a
            row, best_gd = i, gd
    return row, best


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def active_set_lp(G, h, c, z, basis, inb, lam, d, work, max_iter):
    """Maximise ``c'z`` s.t. ``G z <= h`` from the feasible point ``z`` (see the module notes).

    Parameters
    ----------
    G, h, c : float64 arrays (m, p), (m,), (p,)
    z : float64 array (p,)
        In: a feasible point. Out: the last point (the optimal vertex, or the start of the ray).
    basis : int64 array (p,)
        Out: the working set (row indices), its size is returned.
    inb : uint8 array (m,)
        Scratch (zeroed here): membership of the working set.
    lam : float64 array (p,)
        Out: multipliers of the working-set rows (at an optimum).
    d : float64 array (p,)
        Out: the last direction (a ray of improvement when UNBOUNDED).
    work : float64 array (2 p^2 + 2 p,)
        Scratch.
    max_iter : int

    Returns
    -------
    status, nb, iterations : int
    """
    m, p = G.shape
    for i in range(m):
        inb[i] = 0
    Q = work[0:p * p].reshape((p, p))
    M = work[p * p:2 * p * p].reshape((p, p))
    cn = 0.0
    for j in range(p):
        cn = max(cn, abs(c[j]))
    nb = 0
    stalled = 0
    for it in range(max_iter):
        bland = stalled >= p
        q = -1
        if nb < p:
            # projection of c on the null space of the working rows (Q: orthonormal rows)
            for k in range(nb):
                bi = basis[k]
                for j in range(p):
                    Q[k, j] = G[bi, j]
                for l in range(k):
                    t = 0.0
                    for j in range(p):
                        t += Q[l, j] * Q[k, j]
                    for j in range(p):
                        Q[k, j] -= t * Q[l, j]
                nrm = 0.0
                for j in range(p):
                    nrm += Q[k, j] * Q[k, j]
                nrm = math.sqrt(nrm)
                if not nrm > 0.0:
                    return NUMERICAL, nb, it
                for j in range(p):
                    Q[k, j] /= nrm
            for j in range(p):
                d[j] = c[j]
            for k in range(nb):
                t = 0.0
                for j in range(p):
                    t += Q[k, j] * d[j]
                for j in range(p):
                    d[j] -= t * Q[k, j]
            dn = 0.0
            for j in range(p):
                dn = max(dn, abs(d[j]))
            if not dn > 1e-13 * cn:
                # c lies in the span of the working rows: least-squares multipliers
                for k in range(nb):
                    for l in range(nb):
                        t = 0.0
                        for j in range(p):
                            t += G[basis[k], j] * G[basis[l], j]
                        M[k, l] = t
                    t = 0.0
                    for j in range(p):
                        t += G[basis[k], j] * c[j]
                    lam[k] = t
                if nb > 0 and not _solve_in_place(M, lam[:nb].reshape((nb, 1)), nb):
                    return NUMERICAL, nb, it
                q = _leaving(lam, nb, basis, bland)
                if q < 0:
                    return OPTIMAL, nb, it
                inb[basis[q]] = 0
                for k in range(q, nb - 1):
                    basis[k] = basis[k + 1]
                nb -= 1
                continue
        else:
            # at a vertex: multipliers from G_B' lam = c
            for k in range(p):
                for j in range(p):
                    M[j, k] = G[basis[k], j]
                lam[k] = c[k]
            if not _solve_in_place(M, lam[:p].reshape((p, 1)), p):
                return NUMERICAL, nb, it
            q = _leaving(lam, p, basis, bland)
            if q < 0:
                return OPTIMAL, nb, it
            # leave row q: G_B d = -e_q
            for k in range(p):
                for j in range(p):
                    M[k, j] = G[basis[k], j]
                d[k] = -1.0 if k == q else 0.0
            if not _solve_in_place(M, d[:p].reshape((p, 1)), p):
                return NUMERICAL, nb, it
        row, alpha = _ratio_test(G, h, z, d, inb, m, p, bland)
        if row < 0:
            return UNBOUNDED, nb, it
        if alpha > 0.0:
            for j in range(p):
                z[j] += alpha * d[j]
            stalled = 0
        else:
            stalled += 1
        if q >= 0:
            inb[basis[q]] = 0
            basis[q] = row
        else:
            basis[nb] = row
            nb += 1
        inb[row] = 1
    return ITERATION_LIMIT, nb, max_iter


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _leaving(lam, nb, basis, bland):
    # the working row to drop: the most negative multiplier (Bland: the smallest row index)
    top = 0.0
    for k in range(nb):
        top = max(top, abs(lam[k]))
    q = -1
    for k in range(nb):
        if lam[k] < -1e-12 * top:
            if q < 0:
                q = k
            elif bland:
                if basis[k] < basis[q]:
                    q = k
            elif lam[k] < lam[q]:
                q = k
    return q


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _vertex(G, h, basis, z, work):
    # z <- the solution of G_B z = h_B (the exact vertex of the working set); False if singular
    p = G.shape[1]
    M = work[0:p * p].reshape((p, p))
    r = work[2 * p * p:2 * p * p + p]
    for k in range(p):
        for j in range(p):
            M[k, j] = G[basis[k], j]
        r[k] = h[basis[k]]
    if not _solve_in_place(M, r[:p].reshape((p, 1)), p):
        return False
    for j in range(p):
        z[j] = r[j]
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def certificate(G, h, c, z, basis, nb, lam, inb, work, out):
    """The certificate's numbers (see the module notes), written to ``out`` (float64, 5), by the shared certifier.

    The LP is ``max c'z`` s.t. ``G z <= h``; ``basis[:nb]`` holds the working rows and
    ``lam`` their multipliers. It is :func:`setmembership.lp.certify.certify_basis` on
    the same LP with free variables (bounds at infinity): the rows of the working set
    become the constraint codes ``2p + i``, and a working set of ``nb < p`` rows is
    completed by ``p - nb`` bounds at infinity with zero multipliers (they take no part
    in the checks); the uniqueness verdict is then :func:`setmembership.lp.certify.verdict`.
    ``basis`` is changed during the call and restored, ``lam[nb:]`` set to 0;
    ``inb`` (uint8, ``2p + m``) and ``work`` (float64, ``>= 2p``) are scratch.

    ``out = [primal violation, smallest multiplier / largest, dual residual,
    duality gap, smallest slack of the rows outside the basis]``, each relative
    as in the module notes (the slack relative to ``1 + |h_i| + |g_i|'|z|``).
    """
    m, p = G.shape
    lo = work[0:p]
    up = work[p:2 * p]
    E = work[0:0].reshape((0, p))
    hE = work[0:0]
    for j in range(p):
        lo[j] = -math.inf
        up[j] = math.inf
    for k in range(nb):
        basis[k] += 2 * p
    for k in range(nb, p):
        basis[k] = k  # the bound z_k <= inf: no constraint, multiplier 0
        lam[k] = 0.0
    for i in range(2 * p + m):
        inb[i] = 0
    for k in range(p):
        inb[basis[k]] = 1
    certify_basis(G, h, m, E, hE, lo, up, c, basis, z, lam, inb, out)
    for k in range(nb):
        basis[k] -= 2 * p


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _solve_certified(G, h, c, z, basis, inb, lam, d, work, chk, max_iter, tol):
    # active_set_lp, then at an optimum the exact vertex of the basis, the certificate and the verdict
    # (the shared ones of setmembership.lp.certify); inb: uint8 (2p + m), the rows' flags at 2p..
    m, p = G.shape
    code, nb, it = active_set_lp(G, h, c, z, basis, inb[2 * p:2 * p + m], lam, d, work, max_iter)
    if code != OPTIMAL:
        return code, nb, it, -1
    p = G.shape[1]
    if nb == p:
        for j in range(p):
            d[j] = z[j]
        if _vertex(G, h, basis, d, work):
            finite = True
            for j in range(p):
                if not abs(d[j]) < math.inf:
                    finite = False
            if finite:
                for j in range(p):
                    z[j] = d[j]
    certificate(G, h, c, z, basis, nb, lam, inb, work, chk)
    return code, nb, it, verdict(chk, tol)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _chebyshev_lp(An, bn, x0, G, h, c, z):
    # max r s.t. An d + r <= bn - An x0, from d = 0, r = min(bn - An x0)
    K, n = An.shape
    rmin = math.inf
    for i in range(K):
        t = bn[i]
        for j in range(n):
            G[i, j] = An[i, j]
            t -= An[i, j] * x0[j]
        G[i, n] = 1.0
        h[i] = t
        rmin = min(rmin, t)
    for j in range(n + 1):
        c[j] = 0.0
        z[j] = 0.0
    c[n] = 1.0
    z[n] = rmin


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _tiebreak_lp(An, bn, r_min, ref, xs, G, h, c, z):
    # variables (d, r, t), d = x - ref: max -sum t s.t. An d + r <= bn - An ref, -r <= -r_min,
    # d - t <= 0, -d - t <= 0; from d = xs - ref, r = max(its radius, r_min), t = |d|
    K, n = An.shape
    p = 2 * n + 1
    for i in range(G.shape[0]):
        for j in range(p):
            G[i, j] = 0.0
    rad = math.inf
    for i in range(K):
        t = bn[i]
        e = 0.0
        for j in range(n):
            G[i, j] = An[i, j]
            t -= An[i, j] * ref[j]
            e += An[i, j] * (xs[j] - ref[j])
        G[i, n] = 1.0
        h[i] = t
        rad = min(rad, t - e)
    G[K, n] = -1.0
    h[K] = -r_min
    for j in range(n):
        G[K + 1 + j, j] = 1.0
        G[K + 1 + j, n + 1 + j] = -1.0
        G[K + 1 + n + j, j] = -1.0
        G[K + 1 + n + j, n + 1 + j] = -1.0
        h[K + 1 + j] = 0.0
        h[K + 1 + n + j] = 0.0
    for j in range(p):
        c[j] = 0.0
    for j in range(n):
        c[n + 1 + j] = -1.0
        z[j] = xs[j] - ref[j]
        z[n + 1 + j] = abs(z[j])
    z[n] = max(rad, r_min)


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
def centre_kernel(An, bn, x0, ref, unique_shortcut, fw, iw, inb, tol, tie_rtol, feas_tol, iter_factor, xout):
    """Both stages of :func:`tiebroken_centre` in one compiled call (scratch ``fw``, ``iw``, ``inb``).

    Inputs: unit rows ``An``, ``bn``; stage-1 start ``x0``; tie-break reference ``ref``; ``unique_shortcut`` as in :func:`tiebroken_centre`; certificate tolerances ``tol`` (:func:`_tolerances`); ``tie_rtol`` (``config.LP_TIE_RTOL``), ``feas_tol`` (``config.LP_FEASIBILITY_TOL``), ``iter_factor`` (``config.SMALL_LP_MAX_ITER_FACTOR``).

    Returns ``(code, radius)``: code 1 (the unique stage-1 optimum) or 2 (the
    tie-break's point) with the centre in ``xout``; a negative code is the
    reason to ask HiGHS (see ``_REASONS``).
    """
    K, n = An.shape
    p1 = n + 1
    p2 = 2 * n + 1
    m2 = K + 1 + 2 * n
    o = 0
    G1 = fw[o:o + K * p1].reshape((K, p1))
    o += K * p1
    h1 = fw[o:o + K]
    o += K
    c1 = fw[o:o + p1]
    z1 = fw[o + p1:o + 2 * p1]
    lam1 = fw[o + 2 * p1:o + 3 * p1]
    d1 = fw[o + 3 * p1:o + 4 * p1]
    o += 4 * p1
    w1 = fw[o:o + 2 * p1 * p1 + 2 * p1]
    o += 2 * p1 * p1 + 2 * p1
    G2 = fw[o:o + m2 * p2].reshape((m2, p2))
    o += m2 * p2
    h2 = fw[o:o + m2]
    o += m2
    c2 = fw[o:o + p2]
    z2 = fw[o + p2:o + 2 * p2]
    lam2 = fw[o + 2 * p2:o + 3 * p2]
    d2 = fw[o + 3 * p2:o + 4 * p2]
    o += 4 * p2
    w2 = fw[o:o + 2 * p2 * p2 + 2 * p2]
    o += 2 * p2 * p2 + 2 * p2
    chk = fw[o:o + 5]
    b1 = iw[0:p1]
    b2 = iw[p1:p1 + p2]
    _chebyshev_lp(An, bn, x0, G1, h1, c1, z1)
    code, nb, it, v = _solve_certified(G1, h1, c1, z1, b1, inb[:2 * p1 + K], lam1, d1, w1, chk, iter_factor * (K + p1), tol)
    if code != OPTIMAL or v < 0:
        return -1, 0.0
    for j in range(n):
        xout[j] = x0[j] + (z1[j] + 0.0)
    r1 = _min_slack(An, bn, xout)
    if not r1 > 0.0:
        return -2, 0.0
    if unique_shortcut:
        if v == 2:
            return -3, 0.0
        if v == 1:
            return 1, r1
    r_min = r1 - tie_rtol * abs(r1)
    _tiebreak_lp(An, bn, r_min, ref, xout, G2, h2, c2, z2)
    code, nb, it, v = _solve_certified(G2, h2, c2, z2, b2, inb[:2 * p2 + m2], lam2, d2, w2, chk, iter_factor * (m2 + p2), tol)
    if code != OPTIMAL or v < 0:
        return -4, 0.0
    if v != 1:
        return -5 if v == 0 else -6, 0.0
    # the tie-break's point (d2 as scratch), kept as in ParallelotopeEstimator._chebyshev_of
    xmax = 0.0
    for j in range(n):
        d2[j] = ref[j] + z2[j] + 0.0
        xmax = max(xmax, abs(d2[j]))
    if _min_slack(An, bn, d2[:n]) >= min(r1, 0.0) - feas_tol * (1.0 + xmax):
        for j in range(n):
            xout[j] = d2[j]
    return 2, max(_min_slack(An, bn, xout), 0.0)


_REASONS = {-1: "stage 1 not certified", -2: "stage 1 radius not positive", -3: "stage 1 uniqueness undecided",
            -4: "tie-break not certified", -5: "tie-break optimum not unique",
            -6: "tie-break uniqueness undecided"}


def _tolerances():
    return np.array([config.SMALL_LP_PRIMAL_RTOL, config.SMALL_LP_DUAL_RTOL, config.SMALL_LP_GAP_RTOL,
                     config.SMALL_LP_UNIQUE_RTOL, config.SMALL_LP_ZERO_RTOL, config.SMALL_LP_DEGENERATE_RTOL])


class SmallLPResult:
    """Outcome of :func:`maximise` / :func:`solve`.

    Attributes
    ----------
    status : str
        ``"optimal"``, ``"unbounded"``, ``"infeasible"``, ``"iteration limit"`` or
        ``"numerical failure"``.
    x : ndarray or None
        The optimal vertex (or, when unbounded, a feasible point of the ray).
    ray : ndarray or None
        When unbounded: a direction with ``G ray <= 0`` (checked) and ``c'ray > 0``.
    value : float
        ``c'x`` (``inf`` when unbounded, ``-inf`` when infeasible).
    lam : ndarray or None
        Multipliers of all rows (zero off the working set) at an optimum.
    basis : ndarray of int
        The working set (row indices).
    certified : bool
        Whether the answer meets the certificate of the module notes (for
        ``"unbounded"``: the ray checks; for ``"infeasible"``: the phase-1 LP's
        optimum is certified and positive).
    unique : bool or None
        At a certified optimum: ``True`` unique, ``False`` certainly not unique,
        ``None`` undecided (see the module notes).
    iterations : int
    checks : dict
        The certificate's numbers.
    """

    __slots__ = ("status", "x", "ray", "value", "lam", "basis", "certified", "unique", "iterations", "checks")

    def __init__(self, status, x=None, value=math.nan, iterations=0):
        self.status, self.x, self.value, self.iterations = status, x, value, iterations
        self.ray = self.lam = None
        self.basis = np.zeros(0, dtype=np.int64)
        self.certified = False
        self.unique = None
        self.checks = {}

    def __repr__(self):
        return (f"SmallLPResult(status={self.status!r}, value={self.value!r}, certified={self.certified}, "
                f"unique={self.unique}, iterations={self.iterations})")


def maximise(c, G, h, z0, max_iter=None):
    r"""Maximise :math:`c^\top z` subject to :math:`G z \le h`, starting from the feasible point ``z0``.

    Parameters
    ----------
    c : array_like (p,)
    G : array_like (m, p)
    h : array_like (m,)
    z0 : array_like (p,)
        A point with ``G z0 <= h`` (to rounding; it is not checked here, the
        certificate checks the answer).
    max_iter : int, optional
        Default ``config.SMALL_LP_MAX_ITER_FACTOR * (m + p)``.

    Returns
    -------
    SmallLPResult
    """
    G = np.ascontiguousarray(G, dtype=np.float64)
    h = np.ascontiguousarray(h, dtype=np.float64)
    c = np.ascontiguousarray(c, dtype=np.float64)
    z = np.array(z0, dtype=np.float64)
    m, p = G.shape
    if max_iter is None:
        max_iter = config.SMALL_LP_MAX_ITER_FACTOR * (m + p)
    basis = np.zeros(p, dtype=np.int64)
    inb = np.zeros(2 * p + m, dtype=np.uint8)
    lam = np.zeros(p)
    d = np.zeros(p)
    work = np.empty(2 * p * p + 2 * p)
    chk = np.full(5, np.nan)
    code, nb, it, verdict = _solve_certified(G, h, c, z, basis, inb, lam, d, work, chk, int(max_iter), _tolerances())
    if code == UNBOUNDED:
        out = SmallLPResult("unbounded", x=z, value=math.inf, iterations=it)
        out.ray = d.copy()
        size = float(np.abs(d).max())
        gn = np.abs(G).sum(axis=1)
        out.certified = bool(size > 0 and c @ d > 0
                             and (G @ d <= config.SMALL_LP_PRIMAL_RTOL * gn * size).all())
        return out
    if code != OPTIMAL:
        return SmallLPResult(_STATUS_NAMES[code], x=z, iterations=it)
    out = SmallLPResult("optimal", x=z, value=float(c @ z), iterations=it)
    full = np.zeros(m)
    full[basis[:nb]] = lam[:nb]
    out.lam, out.basis = full, basis[:nb].copy()
    out.checks = {"primal": float(chk[0]), "min_multiplier": float(chk[1]), "dual_residual": float(chk[2]),
                  "gap": float(chk[3]), "min_other_slack": float(chk[4])}
    out.certified = verdict >= 0
    out.unique = {1: True, 0: False}.get(int(verdict))
    return out


def solve(c, A, b, max_iter=None):
    r"""Maximise :math:`c^\top x` subject to :math:`A x \le b` (free variables), from scratch.

    ``max_iter`` caps the iterations of each phase (default as in :func:`maximise`).

    Phase 1 maximises :math:`-s` subject to :math:`A x - s \le b`,
    :math:`s \ge 0`, from :math:`x = 0`, :math:`s = \max(0, \max_i -b_i)`; a
    certified positive optimum :math:`s^*` proves the LP infeasible (its
    multipliers :math:`\lambda \ge 0` give :math:`A^\top\lambda = 0`,
    :math:`b^\top\lambda = -s^* < 0`). Phase 2 is :func:`maximise` from the
    phase-1 point.

    Returns
    -------
    SmallLPResult
    """
    A = np.ascontiguousarray(A, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    c = np.ascontiguousarray(c, dtype=np.float64)
    m, n = A.shape
    z = np.zeros(n)
    if m and (b < 0).any():
        G1 = np.zeros((m + 1, n + 1))
        G1[:m, :n] = A
        G1[:m, n] = -1.0
        G1[m, n] = -1.0
        h1 = np.r_[b, 0.0]
        c1 = np.zeros(n + 1)
        c1[n] = -1.0
        z1 = np.zeros(n + 1)
        z1[n] = max(0.0, float(-b.min()))
        r1 = maximise(c1, G1, h1, z1, max_iter)
        if r1.status != "optimal":
            return SmallLPResult(r1.status, iterations=r1.iterations)
        s = float(r1.x[n])
        scale = 1.0 + float(np.abs(b).max())
        if s > config.SMALL_LP_PRIMAL_RTOL * scale:
            out = SmallLPResult("infeasible", value=-math.inf, iterations=r1.iterations)
            out.certified = r1.certified
            out.checks = r1.checks
            return out
        z = r1.x[:n].copy()
        it0 = r1.iterations
    else:
        it0 = 0
    out = maximise(c, A, b, z, max_iter)
    out.iterations += it0
    return out


def chebyshev(An, bn, x0):
    r"""Largest inscribed ball of :math:`\{x : \hat A x \le \hat b\}` (unit rows), solved around ``x0``.

    ``An``, ``bn``: the unit rows and their right-hand sides.

    The LP :math:`\max r` s.t. :math:`\hat a_i^\top d + r \le \hat b_i - \hat a_i^\top x_0`
    in :math:`(d, r)` from :math:`d = 0`, :math:`r = \min_i(\hat b_i - \hat a_i^\top x_0)`
    (feasible for any ``x0``; a point inside keeps the numbers small).

    Returns
    -------
    result : SmallLPResult
        Over ``(d, r)``.
    x : ndarray or None
        ``x0 + d`` at the optimum.
    radius : float
        :math:`\min_i(\hat b_i - \hat a_i^\top x)`, the radius evaluated at ``x``.
    """
    An = np.ascontiguousarray(An, dtype=np.float64)
    bn = np.ascontiguousarray(bn, dtype=np.float64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    K, n = An.shape
    G, h, c, z0 = np.empty((K, n + 1)), np.empty(K), np.empty(n + 1), np.empty(n + 1)
    _chebyshev_lp(An, bn, x0, G, h, c, z0)
    res = maximise(c, G, h, z0)
    if res.status != "optimal":
        return res, None, math.nan
    x = x0 + (res.x[:n] + 0.0)
    return res, x, float(_min_slack(An, bn, x))


def tiebreak(An, bn, r1, reference, x_start):
    r"""The tie-break of :func:`setmembership.lp.highs.tiebreak_lp`, solved from ``x_start``.

    ``An``, ``bn``: the unit rows and right-hand sides; ``r1`` the stage-1 radius.

    Variables :math:`(x, r, t)` (shifted by ``reference``), maximise
    :math:`-\sum_j t_j` s.t. :math:`\hat a_i^\top x + r \le \hat b_i`,
    :math:`r \ge r_{\min} = r_1 - \text{LP\_TIE\_RTOL}\,|r_1|`,
    :math:`\pm(x - \text{reference}) \le t` (the bounds :math:`t \ge 0` of the
    HiGHS formulation are implied and left out, which keeps the vertex where
    :math:`x_j = \text{reference}_j` non-degenerate). Start: ``x_start``, its
    evaluated radius, :math:`t = |x_{start} - \text{reference}|`.

    Returns
    -------
    result : SmallLPResult
    x : ndarray or None
    """
    An = np.ascontiguousarray(An, dtype=np.float64)
    bn = np.ascontiguousarray(bn, dtype=np.float64)
    reference = np.ascontiguousarray(reference, dtype=np.float64)
    K, n = An.shape
    r_min = r1 - config.LP_TIE_RTOL * abs(r1)
    p = 2 * n + 1
    G, h, c, z0 = np.empty((K + 1 + 2 * n, p)), np.empty(K + 1 + 2 * n), np.empty(p), np.empty(p)
    _tiebreak_lp(An, bn, r_min, reference, np.ascontiguousarray(x_start, dtype=np.float64), G, h, c, z0)
    res = maximise(c, G, h, z0)
    if res.status != "optimal":
        return res, None
    return res, reference + res.x[:n] + 0.0


def _give_up(reason):
    counters["highs"] += 1
    counters["reasons"][reason] = counters["reasons"].get(reason, 0) + 1
    return None


def tiebroken_centre(An, bn, x0, reference, unique_shortcut=True):
    r"""The tie-broken Chebyshev centre by this solver, or ``None`` when it cannot certify it.

    ``An``, ``bn``: the unit rows and their right-hand sides.

    Both stages run in one compiled call (:func:`centre_kernel`, the same
    builders, solver and certificate as :func:`chebyshev` and :func:`tiebreak`).
    Stage 1 is :func:`chebyshev` around ``x0``. With ``unique_shortcut`` a
    certified unique optimum is the answer (as
    ``ExactPolytopeEstimator._unique_chebyshev`` does with HiGHS). Otherwise,
    when stage 1 is certified (and, with the shortcut, certainly not unique),
    stage 2 is :func:`tiebreak` towards ``reference`` from the stage-1 point,
    and its optimum must be certified and unique: then it is the point HiGHS'
    tie-break would give (its LP has the same feasible set and the same
    unique optimum). The point is accepted as in
    ``ParallelotopeEstimator._chebyshev_of``: when its evaluated radius is at
    least :math:`\min(r_1, 0) - \text{LP\_FEASIBILITY\_TOL}(1 + \lVert x\rVert_\infty)`.

    Returns ``None`` (and counts the reason in :data:`counters`) when stage 1
    has no certificate or no positive radius, its uniqueness is undecided, or
    stage 2 has no certificate or is not unique: the caller then solves with
    HiGHS.

    Returns
    -------
    (x, radius) or None
        ``radius`` as the HiGHS path gives it: the evaluated radius at ``x``,
        clipped at 0 for the tie-broken point.
    """
    An = np.ascontiguousarray(An, dtype=np.float64)
    bn = np.ascontiguousarray(bn, dtype=np.float64)
    K, n = An.shape
    p1, p2, m2 = n + 1, 2 * n + 1, K + 1 + 2 * n
    fw = np.empty(K * p1 + K + 4 * p1 + 2 * p1 * p1 + 2 * p1 + m2 * p2 + m2 + 4 * p2 + 2 * p2 * p2 + 2 * p2 + 5)
    iw = np.empty(p1 + p2, dtype=np.int64)
    inb = np.empty(2 * p2 + m2, dtype=np.uint8)
    x = np.empty(n)
    code, radius = centre_kernel(An, bn, np.ascontiguousarray(x0, dtype=np.float64),
                                 np.ascontiguousarray(reference, dtype=np.float64), bool(unique_shortcut), fw, iw,
                                 inb, _tolerances(), float(config.LP_TIE_RTOL), float(config.LP_FEASIBILITY_TOL),
                                 int(config.SMALL_LP_MAX_ITER_FACTOR), x)
    if code < 0:
        return _give_up(_REASONS[int(code)])
    counters["small_lp"] += 1
    return x, float(radius)
