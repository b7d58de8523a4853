r"""Certificates of the LP answers: primal feasibility, dual feasibility and the duality gap.

Every LP of the library is posed as

.. math::

    \max_z\; c^\top z \quad\text{s.t.}\quad g_i^\top z \le h_i\ (i = 1..m),\qquad
    e_k^\top z \le f_k\ (k = 1..m_e),\qquad l \le z \le u,

with stored rows :math:`g_i` (acting on the first :math:`p_s` variables), a few
extra dense rows :math:`e_k` and bounds. A *constraint code* numbers all of them:
``0..p-1`` the upper bounds :math:`z_j \le u_j` (normal :math:`+e_j`), ``p..2p-1`` the
lower bounds :math:`-z_j \le -l_j`, ``2p..2p+m_e-1`` the extra rows, ``2p+m_e+i`` the
stored row :math:`i`. A basis is ``p`` codes; at its vertex :math:`z` (:math:`N_B z = f_B`)
the multipliers :math:`\lambda` solve :math:`N_B^\top\lambda = c`.

**The certificate** of an optimum (:func:`certify_basis`), with
:math:`s_i = 1 + |f_i| + |n_i|^\top|z|` the scale of constraint :math:`i`:

.. math::

    \max_i \frac{n_i^\top z - f_i}{s_i} \le \epsilon_p,\qquad
    \min_k \lambda_k \ge -\epsilon_d \max_k|\lambda_k|,\qquad
    \frac{\lVert N_B^\top\lambda - c\rVert_\infty}{\lVert c\rVert_\infty + \max_j (|N_B|^\top|\lambda|)_j} \le \epsilon_d,\qquad
    \frac{|c^\top z - f_B^\top\lambda|}{1 + |c^\top z| + |f_B|^\top|\lambda|} \le \epsilon_g,

with :math:`\epsilon_p, \epsilon_d, \epsilon_g` = ``config.LP_PRIMAL_RTOL``,
``config.LP_DUAL_RTOL``, ``config.LP_GAP_RTOL``. By weak duality no feasible point
does better than :math:`c^\top z` by more than the gap and the dual residual allow;
:func:`dual_upper_bound` turns the multipliers into a bound that holds rigorously
(rounding included) for every point of the set.

**Infeasibility** (:func:`certify_infeasible`): multipliers :math:`y \ge 0` with
:math:`N^\top y = \rho` small and :math:`f^\top y < \min_{l \le z \le u} \rho^\top z`
(Farkas): no :math:`z` in the box satisfies all constraints.

**Unboundedness** (:func:`certify_ray`): a direction :math:`d` with :math:`c^\top d > 0`
and :math:`n_i^\top d \le 0` (to rounding) for every constraint with a finite right-hand side.
"""

import math

import numba
import numpy as np

__all__ = ["constraint_dot", "constraint_rhs", "certify_basis", "verdict", "certify_infeasible", "certify_ray",
           "dual_upper_bound"]

_U = 2.0 ** -53


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def constraint_dot(code, v, G, E, p, ps, me):
    """``n_code' v``: the normal of constraint ``code`` (see the module notes) times ``v``.

    Parameters
    ----------
    code : int
    v : float64 array (p,)
    G : float64 array (m, ps)
        Stored rows.
    E : float64 array (me, p)
        Extra rows.
    p, ps, me : int
        Variables, stored-row width, extra rows.
    """
    if code < p:
        return v[code]
    if code < 2 * p:
        return -v[code - p]
    k = code - 2 * p
    t = 0.0
    if k < me:
        for j in range(p):
            t += E[k, j] * v[j]
        return t
    i = k - me
    for j in range(ps):
        t += G[i, j] * v[j]
    return t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def constraint_rhs(code, lo, up, hE, h, p, me):
    """Right-hand side ``f_code`` of constraint ``code`` (``up_j``, ``-lo_j``, ``hE_k`` or ``h_i``).

    Parameters
    ----------
    code : int
    lo, up : float64 arrays (p,)
        Bounds.
    hE : float64 array (me,)
    h : float64 array (m,)
    p, me : int
    """
    if code < p:
        return up[code]
    if code < 2 * p:
        return -lo[code - p]
    k = code - 2 * p
    if k < me:
        return hE[k]
    return h[k - me]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _abs_dot(code, v, G, E, p, ps, me):
    # |n_code|' |v|
    if code < p:
        return abs(v[code])
    if code < 2 * p:
        return abs(v[code - p])
    k = code - 2 * p
    t = 0.0
    if k < me:
        for j in range(p):
            t += abs(E[k, j] * v[j])
        return t
    i = k - me
    for j in range(ps):
        t += abs(G[i, j] * v[j])
    return t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def certify_basis(G, h, m, E, hE, lo, up, c, basis, z, lam, inb, out):
    """The certificate's numbers of the vertex ``z`` and multipliers ``lam`` of ``basis``, into ``out`` (5,).

    ``out = [primal violation, smallest multiplier / largest, dual residual, duality gap,
    smallest relative slack of the constraints outside the basis]``, each relative as in
    the module notes. ``inb`` (uint8, one per constraint code) flags the basis. O(m ps + p^2).

    Parameters
    ----------
    G, h : stored rows (first ``m`` used) and right-hand sides
    m : int
    E, hE : extra rows and right-hand sides
    lo, up : bounds
    c : objective
    basis : int64 array (p,)
    z, lam : float64 arrays (p,)
    inb : uint8 array
    out : float64 array (5,)
    """
    p = c.shape[0]
    ps = G.shape[1]
    me = E.shape[0]
    viol = -math.inf
    slack = math.inf
    for code in range(2 * p + me + m):
        f = constraint_rhs(code, lo, up, hE, h, p, me)
        if not abs(f) < math.inf:
            continue
        t = constraint_dot(code, z, G, E, p, ps, me)
        sc = 1.0 + abs(f) + _abs_dot(code, z, G, E, p, ps, me)
        e = (t - f) / sc
        if e > viol:
            viol = e
        if inb[code] == 0 and -e < slack:
            slack = -e
    top = 0.0
    low = math.inf
    for k in range(p):
        top = max(top, abs(lam[k]))
        low = min(low, lam[k])
    cn = 0.0
    for j in range(p):
        cn = max(cn, abs(c[j]))
    # residual N_B' lam - c, one variable at a time through the unit vectors
    res = 0.0
    asc = 0.0
    for j in range(p):
        t = -c[j]
        a = 0.0
        for k in range(p):
            code = basis[k]
            if code < p:
                nj = 1.0 if code == j else 0.0
            elif code < 2 * p:
                nj = -1.0 if code - p == j else 0.0
            elif code < 2 * p + me:
                nj = E[code - 2 * p, j]
            elif j < ps:
                nj = G[code - 2 * p - me, j]
            else:
                nj = 0.0
            t += nj * lam[k]
            a += abs(nj * lam[k])
        res = max(res, abs(t))
        asc = max(asc, a)
    obj = 0.0
    for j in range(p):
        obj += c[j] * z[j]
    dual = 0.0
    dsc = 1.0 + abs(obj)
    for k in range(p):
        if lam[k] == 0.0:
            continue  # no term (also for a basis bound at infinity, which only completes a working set)
        f = constraint_rhs(basis[k], lo, up, hE, h, p, me)
        dual += f * lam[k]
        dsc += abs(f * lam[k])
    lsc = cn + asc
    out[0] = viol
    out[1] = (low / top) if top > 0.0 else 0.0
    out[2] = res / lsc if lsc > 0.0 else 0.0
    out[3] = abs(obj - dual) / dsc
    out[4] = slack


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def verdict(chk, tol):
    """-1 not certified; 1 certified and unique; 0 certified, certainly not unique; 2 certified, undecided.

    ``tol = [primal, dual, gap, unique, zero, degenerate]`` (``config.LP_PRIMAL_RTOL``,
    ``LP_DUAL_RTOL``, ``LP_GAP_RTOL``, ``SMALL_LP_UNIQUE_RTOL``, ``SMALL_LP_ZERO_RTOL``,
    ``SMALL_LP_DEGENERATE_RTOL``): unique by strict complementarity on ``p`` independent
    constraints; not unique when a multiplier is zero and no other constraint is active
    (Goldman and Tucker). The verdict of every LP of the library (the incremental LP,
    :mod:`setmembership.lp.centre`, the deprecated :mod:`setmembership.lp.dense`).

    Parameters
    ----------
    chk : float64 array (5,)
        From :func:`certify_basis`.
    tol : float64 array (6,)
    """
    if not (chk[0] <= tol[0] and chk[1] >= -tol[1] and chk[2] <= tol[1] and chk[3] <= tol[2]):
        return -1
    if chk[1] > tol[3]:
        return 1
    if chk[1] < tol[4] and chk[4] > tol[5]:
        return 0
    return 2


def _normals(codes, G, E, p):
    """Dense normals (len(codes), p) of the constraint codes (Python side, small sets)."""
    me = E.shape[0]
    ps = G.shape[1]
    N = np.zeros((len(codes), p))
    for r, code in enumerate(codes):
        code = int(code)
        if code < p:
            N[r, code] = 1.0
        elif code < 2 * p:
            N[r, code - p] = -1.0
        elif code < 2 * p + me:
            N[r] = E[code - 2 * p]
        else:
            N[r, :ps] = G[code - 2 * p - me]
    return N


def _rhs_of(codes, h, hE, lo, up):
    p = lo.shape[0]
    me = hE.shape[0]
    out = np.empty(len(codes))
    for r, code in enumerate(codes):
        code = int(code)
        out[r] = up[code] if code < p else (-lo[code - p] if code < 2 * p else
                                            (hE[code - 2 * p] if code < 2 * p + me else h[code - 2 * p - me]))
    return out


def certify_infeasible(codes, y, G, h, E, hE, lo, up):
    r"""Whether ``y >= 0`` on the constraints ``codes`` proves the LP infeasible (Farkas, rounding included).

    With :math:`\rho = N^\top y` (the combination of the normals) and :math:`\phi = f^\top y`,
    every :math:`z` in the box satisfying the constraints has :math:`\rho^\top z \le \phi`;
    the certificate holds when :math:`\phi < \min_{l\le z\le u}\rho^\top z` by more than
    the rounding of both sides. Infinite bounds only allow :math:`\rho_j = 0` in that column.

    Parameters
    ----------
    codes : int array
        Constraint codes (see the module notes).
    y : float array, same length, ``>= 0``
    G, h, E, hE, lo, up
        The LP (stored rows, extra rows, bounds).

    Returns
    -------
    bool
    """
    y = np.asarray(y, dtype=np.float64)
    if len(codes) == 0 or not (y >= 0).all() or not np.isfinite(y).all():
        return False
    p = lo.shape[0]
    N = _normals(codes, G, E, p)
    f = _rhs_of(codes, h, hE, lo, up)
    if not np.isfinite(f[y > 0]).all():
        return False
    rho = N.T @ y
    phi = float(f[y > 0] @ y[y > 0])
    with np.errstate(invalid="ignore"):
        lower_box = np.where(rho > 0, rho * lo, np.where(rho < 0, rho * up, 0.0))
    if not np.isfinite(lower_box).all():
        return False
    mn = float(lower_box.sum())
    err = 8 * p * _U * (float(np.abs(y[y > 0]) @ np.abs(f[y > 0])) + float(np.abs(N.T) @ np.abs(y) @
                                                                             np.maximum(np.abs(np.where(np.isfinite(lo), lo, 0)), np.abs(np.where(np.isfinite(up), up, 0)))))
    return bool(phi + err < mn - err)


def certify_ray(d, c, G, h, E, hE, lo, up, rtol):
    r"""Whether ``d`` is a certified direction of unboundedness: :math:`c^\top d > 0` and every
    constraint with a finite right-hand side has :math:`n_i^\top d \le \text{rtol}\,|n_i|^\top|d|`.

    Parameters
    ----------
    d, c : float arrays (p,)
    G, h, E, hE, lo, up
        The LP.
    rtol : float

    Returns
    -------
    bool
    """
    d = np.asarray(d, dtype=np.float64)
    if not np.isfinite(d).all() or not float(c @ d) > 0:
        return False
    ps = G.shape[1]
    ok = np.isfinite(h)
    gd = G @ d[:ps]
    if (gd[ok] > rtol * (np.abs(G[ok]) @ np.abs(d[:ps]))).any():
        return False
    if E.shape[0]:
        ed = E @ d
        okE = np.isfinite(hE)
        if (ed[okE] > rtol * (np.abs(E[okE]) @ np.abs(d))).any():
            return False
    if (d[np.isfinite(up)] > 0).any() or (d[np.isfinite(lo)] < 0).any():
        return False
    return True


def dual_upper_bound(codes, lam, c, G, h, E, hE, lo, up, L, U):
    r"""A rigorous upper bound of :math:`\max c^\top z` over the LP's set, from multipliers ``lam >= 0``.

    For :math:`z` feasible, :math:`c^\top z = \lambda^\top N_B z - \rho^\top z \le
    \lambda^\top f_B + \max_{L \le z \le U}(-\rho^\top z)` with :math:`\rho = N_B^\top\lambda - c`;
    ``[L, U]`` must contain the set (the bounds themselves, or a smaller known box).
    Rounding of both terms is added (8 unit roundoffs of their absolute sizes).

    Parameters
    ----------
    codes : int array (p,)
    lam : float array (p,)
        Negative entries are treated as zero.
    c : float array (p,)
    G, h, E, hE, lo, up
        The LP.
    L, U : float arrays (p,)
        A box containing the set (finite where ``rho`` is nonzero).

    Returns
    -------
    bound : float
    """
    lam = np.maximum(np.asarray(lam, dtype=np.float64), 0.0)
    p = c.shape[0]
    use = lam > 0
    N = _normals(np.asarray(codes)[use], G, E, p)
    f = _rhs_of(np.asarray(codes)[use], h, hE, lo, up)
    lu = lam[use]
    base = float(f @ lu)
    rho = N.T @ lu - c
    with np.errstate(invalid="ignore"):
        t = np.where(rho > 0, -rho * L, np.where(rho < 0, -rho * U, 0.0))
    bound = base + float(t.sum())
    size = np.maximum(np.abs(np.where(np.isfinite(L), L, 0.0)), np.abs(np.where(np.isfinite(U), U, 0.0)))
    err = 8 * (p + 2) * _U * (float(np.abs(f) @ lu) + float(np.abs(rho) @ size) + float(np.abs(N.T) @ lu @ size)
                              + abs(bound))
    return bound + err if np.isfinite(bound) else math.inf
