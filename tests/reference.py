

# ---------------------------------------------------------------------------
# plants: plain-numpy references (two-link arm, single link, ARX)
# ---------------------------------------------------------------------------
import math as _math

import numpy as _np


def ref_two_link_inertia(theta, q):
    """H(theta, q) of the two-link arm, straight from the formula (SPEC §2)."""
    th1, th2, th3, th4 = theta
    a = th3 * _np.cos(q[1]) + th4 * _np.sin(q[1])
    return _np.array([[th1 + 2 * a, th2 + a], [th2 + a, th2]])


def ref_two_link_coriolis(theta, q, qd, step=1e-6):
    """C(theta, q, qd) from the Christoffel symbols of the inertia matrix.

    ``C_kj = sum_i 0.5 (dH_kj/dq_i + dH_ki/dq_j - dH_ij/dq_k) qd_i`` with
    central finite differences of :func:`ref_two_link_inertia` (accurate to ~1e-9).
    """
    q = _np.asarray(q, float)
    dH = []
    for i in range(2):
        e = _np.zeros(2)
        e[i] = step
        dH.append((ref_two_link_inertia(theta, q + e) - ref_two_link_inertia(theta, q - e)) / (2 * step))
    C = _np.zeros((2, 2))
    for k in range(2):
        for j in range(2):
            C[k, j] = sum(0.5 * (dH[i][k, j] + dH[j][k, i] - dH[k][i, j]) * qd[i] for i in range(2))
    return C


def ref_two_link_regressor(q, qd, qdd):
    """Y(q, qd, qdd) by linearity: column j is H(e_j) qdd + C(e_j) qd (exact formula for C)."""
    Y = _np.zeros((2, 4))
    for j in range(4):
        e = _np.zeros(4)
        e[j] = 1.0
        h = e[2] * _np.sin(q[1]) - e[3] * _np.cos(q[1])
        C = _np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
        Y[:, j] = ref_two_link_inertia(e, q) @ qdd + C @ qd
    return Y


def ref_two_link_slotine_li_regressor(q, qd, qr_d, qr_dd):
    """Y_r by linearity: column j is H(e_j) qr_dd + C(e_j, q, qd) qr_d."""
    Y = _np.zeros((2, 4))
    for j in range(4):
        e = _np.zeros(4)
        e[j] = 1.0
        h = e[2] * _np.sin(q[1]) - e[3] * _np.cos(q[1])
        C = _np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
        Y[:, j] = ref_two_link_inertia(e, q) @ qr_dd + C @ qr_d
    return Y


def ref_two_link_forward_dynamics(theta, q, qd, tau):
    """qdd = solve(H, tau - C qd)."""
    h = theta[2] * _np.sin(q[1]) - theta[3] * _np.cos(q[1])
    C = _np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
    return _np.linalg.solve(ref_two_link_inertia(theta, q), _np.asarray(tau) - C @ qd)


def ref_two_link_kinetic_energy(q, qd, me, Ie, m1=1.0, l1=1.0, I1=0.12, lc1=0.5, lce=0.6, delta_e=_math.pi / 6):
    """Kinetic energy of the physical arm from the link kinematics.

    Link 1: centre of mass at ``lc1 (cos q1, sin q1)``. Link 2 (with its end
    effector): centre of mass at ``l1 (cos q1, sin q1) + lce (cos a, sin a)``,
    ``a = q1 + q2 - delta_e``.
    """
    q1, q2 = q
    w1, w2 = qd
    v1 = lc1 * w1
    a = q1 + q2 - delta_e
    vx = -l1 * _np.sin(q1) * w1 - lce * _np.sin(a) * (w1 + w2)
    vy = l1 * _np.cos(q1) * w1 + lce * _np.cos(a) * (w1 + w2)
    return 0.5 * (m1 * v1**2 + I1 * w1**2 + me * (vx**2 + vy**2) + Ie * (w1 + w2) ** 2)


def ref_single_link_regressor(q, qd, qdd):
    """[[qdd, qd, sign(qd), sin q]] of the single link."""
    return _np.array([[qdd[0], qd[0], _np.sign(qd[0]), _np.sin(q[0])]])


def ref_single_link_forward_dynamics(theta, q, qd, tau):
    """(tau - b qd - fc sign(qd) - mgl sin q) / J."""
    J, b, fc, mgl = theta
    return _np.array([(tau[0] - b * qd[0] - fc * _np.sign(qd[0]) - mgl * _np.sin(q[0])) / J])


def ref_arx_simulate(theta, u, noise, na, nb, delay):
    """ARX output by transfer functions: y = (B/A) u + (1/A) v, A = [1, a], B = [0]*delay + b."""
    from scipy.signal import lfilter

    A = _np.concatenate([[1.0], theta[:na]])
    B = _np.concatenate([_np.zeros(delay), theta[na:]]) if nb else _np.zeros(1)
    return lfilter(B, A, u) + lfilter([1.0], A, noise)


def ref_arx_record(u, y, na, nb, delay, start):
    """ARX regressor rows phi_k (k = start .. N-1) by zero-padding the record."""
    pad = na + nb + delay + 1
    up = _np.concatenate([_np.zeros(pad), u])
    yp = _np.concatenate([_np.zeros(pad), y])
    rows = []
    for k in range(start, len(y)):
        rows.append([-yp[pad + k - i] for i in range(1, na + 1)] + [up[pad + k - delay - i] for i in range(nb)])
    return _np.array(rows, dtype=float).reshape(len(y) - start, na + nb)


# --- control and closed loop (setmembership.control, setmembership.simulate) ---

def _ref_hc(theta, q, qd):
    th1, th2, th3, th4 = theta
    c, s = _np.cos(q[1]), _np.sin(q[1])
    H = _np.array([[th1 + 2 * th3 * c + 2 * th4 * s, th2 + th3 * c + th4 * s],
                   [th2 + th3 * c + th4 * s, th2]])
    h = th3 * s - th4 * c
    C = _np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
    return H, C


def ref_computed_torque(theta, q, qd, q_des, qd_des, qdd_des, lam):
    """u = H(th,q)[qdd_des + 2 lam ed + lam^2 e] + C(th,q,qd) qd, e = q_des - q (SPEC §3)."""
    q, qd = _np.asarray(q, float), _np.asarray(qd, float)
    e = _np.asarray(q_des, float) - q
    ed = _np.asarray(qd_des, float) - qd
    H, C = _ref_hc(theta, q, qd)
    return H @ (_np.asarray(qdd_des, float) + 2 * lam * ed + lam ** 2 * e) + C @ qd


def ref_slotine_li(theta_hat, q, qd, q_des, qd_des, qdd_des, lam, kd, gamma):
    """Slotine-Li (SPEC §4): returns (u, theta_hat_dot); Y_r from H qr_dd + C(q,qd) qr_d = Y_r th."""
    q, qd = _np.asarray(q, float), _np.asarray(qd, float)
    Lam, KD, G = _np.diag(lam), _np.diag(kd), _np.diag(gamma)
    qt = q - _np.asarray(q_des, float)
    qtd = qd - _np.asarray(qd_des, float)
    s = qtd + Lam @ qt
    qr_d = _np.asarray(qd_des, float) - Lam @ qt
    qr_dd = _np.asarray(qdd_des, float) - Lam @ qtd
    # Y_r column j = H(e_j) qr_dd + C(e_j) qr_d (linear in theta)
    Yr = _np.zeros((2, 4))
    for j in range(4):
        ej = _np.zeros(4)
        ej[j] = 1.0
        H, C = _ref_hc(ej, q, qd)
        Yr[:, j] = H @ qr_dd + C @ qr_d
    return Yr @ theta_hat - KD @ s, -G @ Yr.T @ s


def ref_closed_loop_fixed_theta(theta_ctrl, theta_true, q0, qd0, t_final, ts, lam, amp, freq,
                                dist_amp, dist_freq, tau):
    """Computed torque with a fixed parameter, ZOH at ts, first-order actuators, scipy solve_ivp.

    Returns (t, q, qd, u) at the samples.
    """
    from scipy.integrate import solve_ivp

    w = 2 * _np.pi * freq
    n = int(round(t_final / ts))
    x = _np.concatenate([q0, qd0, _np.zeros(2)]).astype(float)
    T, Q, QD, U = [], [], [], []
    for k in range(n):
        t = k * ts
        qdes = amp * (1 - _np.cos(w * t))
        qddes = amp * w * _np.sin(w * t)
        qdddes = amp * w * w * _np.cos(w * t)
        u = ref_computed_torque(theta_ctrl, x[:2], x[2:4], qdes, qddes, qdddes, lam)
        for i in range(2):
            if tau[i] == 0:
                x[4 + i] = u[i]
        T.append(t)
        Q.append(x[:2].copy())
        QD.append(x[2:4].copy())
        U.append(u)

        def f(tt, xx, u=u):
            H, C = _ref_hc(theta_true, xx[:2], xx[2:4])
            d = dist_amp * _np.sin(2 * _np.pi * dist_freq * tt)
            qdd = _np.linalg.solve(H, xx[4:6] + d - C @ xx[2:4])
            za = _np.array([(u[i] - xx[4 + i]) / tau[i] if tau[i] > 0 else 0.0 for i in range(2)])
            return _np.concatenate([xx[2:4], qdd, za])

        sol = solve_ivp(f, (t, t + ts), x, rtol=1e-10, atol=1e-12)
        x = sol.y[:, -1].copy()
    return _np.array(T), _np.array(Q), _np.array(QD), _np.array(U)


# ---------------------------------------------------------------------------
# ellipsoid kernels: plain-numpy references (no numba, no shortcuts)
# ---------------------------------------------------------------------------


import math

import numpy as np


def family_update(c, P, phi, eps, gamma, rho):
    """One member of the Fogel-Huang family, written straight from the formulas."""
    b = P @ phi
    G = phi @ b
    D = gamma**2 + rho * G
    s2 = 1.0 + rho - rho * eps**2 / D
    return c + rho * eps / D * b, s2 * (P - rho / D * np.outer(b, b))


def tighten(eps, gamma, G):
    lo, hi = max(eps - gamma, -math.sqrt(G)), min(eps + gamma, math.sqrt(G))
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def min_volume_rho(n, g, e):
    """Positive root of the Fogel-Huang quadratic via numpy.roots."""
    c0 = n * (1 - e) - g
    if c0 >= 0:
        return 0.0
    roots = np.roots([(n - 1) * g * g, (2 * n - 1 - g + e) * g, c0])
    roots = roots[np.isreal(roots)].real
    return float(roots[roots > 0].max())


def ellipsoid_update(c, P, phi, y, gamma, tighten_strip=True):
    """Min-volume update with numpy: returns (c+, P+, status) with 0/1/2 codes."""
    n = c.size
    eps = y - phi @ c
    G = phi @ P @ phi
    if abs(eps) > gamma + math.sqrt(G):
        return c, P, 2
    if tighten_strip:
        # the clipped strip is recentred: the new eps is measured from the same centre
        eps, gamma = tighten(eps, gamma, G)
    g, e = G / gamma**2, eps**2 / gamma**2
    if n == 1:
        if n * (1 - e) - g >= 0:
            return c, P, 1
        b = P @ phi
        return c + eps * b / G, P * gamma**2 / G, 0
    rho = min_volume_rho(n, g, e)
    if rho == 0:
        return c, P, 1
    c2, P2 = family_update(c, P, phi, eps, gamma, rho)
    return c2, P2, 0


def mvee(points, tol=1e-9, max_iter=100000):
    """Minimum-volume ellipsoid around points (rows), Todd-Yildirim with away steps.

    Returns (center, shape) with the convention (x-c)' shape^-1 (x-c) <= 1.
    """
    N, d = points.shape
    Q = np.vstack([points.T, np.ones(N)])
    u = np.full(N, 1.0 / N)
    for _ in range(max_iter):
        X = Q @ (u[:, None] * Q.T)
        M = np.einsum("ij,ji->i", Q.T, np.linalg.solve(X, Q))
        jp = int(np.argmax(M))
        support = np.flatnonzero(u > 0)
        jm = int(support[np.argmin(M[support])])
        if max(M[jp] - d - 1, d + 1 - M[jm]) <= tol * (d + 1):
            break
        if M[jp] - d - 1 >= d + 1 - M[jm]:
            j, kappa = jp, M[jp]
            beta = (kappa - d - 1) / ((d + 1) * (kappa - 1))
        else:
            j, kappa = jm, M[jm]
            beta = max((kappa - d - 1) / ((d + 1) * (kappa - 1)), -u[jm] / (1 - u[jm]))
        u *= 1 - beta
        u[j] += beta
        u[u < 0] = 0.0
    c = points.T @ u
    S = (points.T * u) @ points - np.outer(c, c)
    return c, S * d


def ellipse_strip_boundary(c, P, phi, y, gamma, num=4000):
    """Points on the boundary of a 2-D ellipse cut by a strip (for the MVEE check)."""
    L = np.linalg.cholesky(P)
    t = np.linspace(0, 2 * np.pi, num, endpoint=False)
    ring = c + (L @ np.vstack([np.cos(t), np.sin(t)])).T
    r = y - ring @ phi
    pts = [ring[np.abs(r) <= gamma]]
    # the strip's edges inside the ellipse
    normal = phi / np.linalg.norm(phi)
    along = np.array([-normal[1], normal[0]])
    Pinv = np.linalg.inv(P)
    for level in (y - gamma, y + gamma):
        x0 = normal * level / np.linalg.norm(phi)
        # x = x0 + s*along inside the ellipse: quadratic in s
        d0 = x0 - c
        a = along @ Pinv @ along
        b = 2 * along @ Pinv @ d0
        cc = d0 @ Pinv @ d0 - 1
        disc = b * b - 4 * a * cc
        if disc <= 0:
            continue
        s1, s2 = (-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)
        s = np.linspace(s1, s2, num // 4)
        pts.append(x0 + np.outer(s, along))
    return np.vstack(pts)


# ---------------------------------------------------------------------------
# parallelotope and exact polytope: plain-numpy references
# ---------------------------------------------------------------------------


def ref_parallelotope_run(lower, upper, Phi, y, bound):
    """Zonotope-form parallelotope update (Bravo, Alamo and Camacho 2006), one strip at a time.

    ``Z = {p + H xi : |xi|_inf <= 1}``; for a strip: ``a = H' phi``, ``s = |a|_1``,
    ``yhat = phi' p``, clip ``[y - bound, y + bound]`` to ``[yhat - s, yhat + s]``, and
    with ``j = argmax |a_j|`` replace ``H`` by ``H - lambda a'`` (column ``j`` by
    ``sigma lambda``), ``lambda = H e_j / a_j``, ``p += lambda (d - yhat)`` when
    ``sigma < |a_j|``. Returns ``(p, H, number of updates)``; raises on an empty set.
    """
    lower, upper = _np.asarray(lower, float), _np.asarray(upper, float)
    p = 0.5 * (lower + upper)
    H = _np.diag(0.5 * (upper - lower))
    k = 0
    for phi, yy in zip(_np.asarray(Phi, float), _np.asarray(y, float)):
        a = H.T @ phi
        s = _np.abs(a).sum()
        yh = phi @ p
        lo, hi = max(yy - bound, yh - s), min(yy + bound, yh + s)
        if lo > hi:
            raise RuntimeError("empty")
        d, sig = 0.5 * (lo + hi), 0.5 * (hi - lo)
        j = int(_np.argmax(_np.abs(a)))
        if not sig < abs(a[j]) * (1 - 1e-12):  # (the strip may contain Z up to rounding)
            continue
        lam = H[:, j] / a[j]
        p = p + lam * (d - yh)
        Hn = H - _np.outer(lam, a)
        Hn[:, j] = sig * lam
        H = Hn
        k += 1
    return p, H, k


def ref_vertices(A, b, tol=1e-9):
    """Vertices of ``{A x <= b}`` by brute force: every n-subset of rows, solved and checked."""
    import itertools

    A, b = _np.asarray(A, float), _np.asarray(b, float)
    m, n = A.shape
    out = []
    for rows in itertools.combinations(range(m), n):
        S = A[list(rows)]
        if abs(_np.linalg.det(S)) < 1e-12:
            continue
        x = _np.linalg.solve(S, b[list(rows)])
        if (A @ x <= b + tol * (1 + _np.abs(b))).all():
            if not any(_np.allclose(x, v, atol=1e-8) for v in out):
                out.append(x)
    return _np.array(out)


def ref_exact_vertices(A, b, lower, upper):
    r"""Vertices of ``{lower <= x <= upper, A x <= b}`` in exact rational arithmetic (``fractions.Fraction``).

    Every float is converted exactly; the box's ``2^n`` corners are cut by each row
    in turn (double description, Motzkin et al. 1953) with exact signs and the
    combinatorial adjacency test on exact incidences (``u, w`` adjacent when no
    other vertex lies on every row that both lie on): no tolerance anywhere.
    Returns a list of tuples of Fractions (empty if the set is empty).
    """
    import itertools
    from fractions import Fraction as Fr

    lower = [Fr(float(x)) for x in lower]
    upper = [Fr(float(x)) for x in upper]
    n = len(lower)
    rows = []
    for j in range(n):
        e = [Fr(0)] * n
        e[j] = Fr(1)
        rows.append((tuple(e), upper[j]))
        e = [Fr(0)] * n
        e[j] = Fr(-1)
        rows.append((tuple(e), -lower[j]))
    for a, bb in zip(_np.asarray(A, float), _np.asarray(b, float)):
        rows.append((tuple(Fr(float(x)) for x in a), Fr(float(bb))))
    verts = []
    for corner in itertools.product(*[(lower[j], upper[j]) for j in range(n)]):
        verts.append(corner)
    inc = [frozenset(f for f, (a, bb) in enumerate(rows[:2 * n]) if sum(x * y for x, y in zip(a, v)) == bb)
           for v in verts]
    for f in range(2 * n, len(rows)):
        a, bb = rows[f]
        s = [sum(x * y for x, y in zip(a, v)) - bb for v in verts]
        if all(t <= 0 for t in s):
            # redundant here: still recorded as an incidence where it is tight
            inc = [z | {f} if t == 0 else z for z, t in zip(inc, s)]
            continue
        keep = [i for i, t in enumerate(s) if t <= 0]
        if not keep:
            return []
        nv, ninc = [], []
        for i in keep:
            nv.append(verts[i])
            ninc.append(inc[i] | {f} if s[i] == 0 else inc[i])
        for u in (i for i, t in enumerate(s) if t < 0):
            for w in (i for i, t in enumerate(s) if t > 0):
                Z = inc[u] & inc[w]
                if len(Z) < n - 1:
                    continue
                if any(Z <= inc[v] for v in range(len(verts)) if v != u and v != w):
                    continue
                su, sw = s[u], s[w]
                nv.append(tuple((sw * x - su * y) / (sw - su) for x, y in zip(verts[u], verts[w])))
                ninc.append(Z | {f})
        verts, inc = nv, ninc
    return verts


def ref_primal_ratio_rows(G, h, z, d, ptol_rel, bland=False):
    """Naive Harris two-pass ratio test over stored rows only (the oracle of ``dual_simplex._primal_ratio``).

    Rows with ``g'd > 1e-11 |g|_1 |d|_inf`` take part; pass 1: the relaxed bound
    ``tmax = min (max(h - g'z, 0) + ptol (1 + |h| + sum |g z|)) / g'd``; pass 2: among the
    rows with ratio ``<= tmax``, the largest ``g'd``. Returns ``(row or -1, ratio)``.
    """
    import numpy as _np

    dn = float(_np.abs(d).max())
    gd = _np.array([sum(float(g[j] * d[j]) for j in range(len(d))) for g in G])
    gz = _np.array([sum(float(g[j] * z[j]) for j in range(len(z))) for g in G])
    gn = _np.abs(G).sum(axis=1)
    az = _np.abs(G * z).sum(axis=1)
    ok = gd > 1e-11 * gn * dn
    if not ok.any():
        return -1, 0.0
    sl = _np.maximum(h - gz, 0.0)
    r = _np.where(ok, sl / _np.where(ok, gd, 1.0), _np.inf)
    rr = r if bland else _np.where(ok, (sl + ptol_rel * (1.0 + _np.abs(h) + az)) / _np.where(ok, gd, 1.0), _np.inf)
    tmax = rr.min()
    cand = _np.flatnonzero(ok & (r <= tmax))
    if bland:
        return int(cand[_np.argmin(r[cand])]), float(r[cand].min())
    best = int(cand[_np.argmax(gd[cand])])
    return best, float(r[best])


def ref_pooled_run(lower, upper, Phi, y, bound, keep):
    """The pooled parallelotope in plain numpy: :func:`ref_parallelotope_run`'s update plus the pool.

    Before each update, a strip that cuts the zonotope's range ``[yhat - s, yhat + s]``
    is clipped to it, with depth ``(hi - lo) / (2 s)``; the pool keeps the ``keep``
    deepest (a deeper strip replaces the shallowest kept one, the first of equals).
    Returns ``(kept row indices in slot order, their clipped bounds (k, 2))``.
    """
    lower, upper = _np.asarray(lower, float), _np.asarray(upper, float)
    p = 0.5 * (lower + upper)
    H = _np.diag(0.5 * (upper - lower))
    slots, depth, bnds = [], [], []
    for i, (phi, yy) in enumerate(zip(_np.asarray(Phi, float), _np.asarray(y, float))):
        a = H.T @ phi
        s = _np.abs(a).sum()
        yh = phi @ p
        lo, hi = max(yy - bound, yh - s), min(yy + bound, yh + s)
        if lo > hi:
            raise RuntimeError("empty")
        if lo > yh - s or hi < yh + s:
            d = (hi - lo) / (2 * s)
            if len(slots) < keep:
                slots.append(i), depth.append(d), bnds.append((lo, hi))
            else:
                k = int(_np.argmax(depth))
                if d < depth[k]:
                    slots[k], depth[k], bnds[k] = i, d, (lo, hi)
        dd, sig = 0.5 * (lo + hi), 0.5 * (hi - lo)
        j = int(_np.argmax(_np.abs(a)))
        if not sig < abs(a[j]) * (1 - 1e-12):
            continue
        lam = H[:, j] / a[j]
        p = p + lam * (dd - yh)
        Hn = H - _np.outer(lam, a)
        Hn[:, j] = sig * lam
        H = Hn
    return _np.array(slots, dtype=int), _np.array(bnds).reshape(-1, 2)
