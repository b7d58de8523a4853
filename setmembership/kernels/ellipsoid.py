"""Numba kernels of the recursive ellipsoid estimators.

These are the functions that do the work behind
:class:`setmembership.EllipsoidEstimator`; they are public so that an estimator
can live inside a user's own ``@numba.njit`` loop with no Python in between::

    import numba
    import numpy as np
    from setmembership import kernels

    @numba.njit
    def run(center, ud, aux, Phi, y, bound, work):
        for k in range(Phi.shape[0]):
            status = kernels.ud_update(center, ud, aux, Phi[k], y[k], bound,
                                       kernels.MIN_VOLUME, True, 1e-10, work)
            if status == kernels.INCONSISTENT:
                return k
        return -1

    n = 4
    center, ud, aux = np.zeros(n), np.empty((n, n)), np.ones(1)
    kernels.ud_from_shape(100.0 * np.eye(n), ud)   # the prior's factor
    work = kernels.workspace(n)

The state of an estimator is three arrays: ``center`` :math:`c` (n,), ``ud``
(n, n), the factor of the shape :math:`P = U D U^T` (``D`` on the diagonal,
the unit upper triangular ``U`` above it: Bierman's U-D form, which keeps
:math:`P` positive definite by construction), and ``aux`` (1,), the
Dasgupta-Huang scale. :func:`ud_from_shape` and :func:`shape_from_ud` convert
between :math:`P` and ``ud``; :func:`ellipsoid_update` accepts :math:`P`
itself (at O(n^3) per call).

Conventions (numba-stats style): explicit loops, no allocation, no exceptions.
Every kernel returns an integer status code and modifies the state arrays in
place *only* when it returns :data:`UPDATED`; on any other code the state is
exactly as it was. Inputs must be C-contiguous float64 arrays (the public
wrappers convert them once).

The ellipsoid is :math:`E = \\{\\theta : (\\theta-c)^T P^{-1} (\\theta-c) \\le 1\\}`
and a strip is :math:`S = \\{\\theta : |y - \\varphi^T\\theta| \\le \\gamma\\}`.
"""

import math

import numba
import numpy as np

from .. import config

__all__ = [
    "UPDATED",
    "NO_INFORMATION",
    "INCONSISTENT",
    "RESET",
    "INVALID_INPUT",
    "UNRESOLVED",
    "MIN_VOLUME",
    "MIN_TRACE",
    "DASGUPTA_HUANG",
    "METHOD_CODES",
    "workspace",
    "workspace_size",
    "tighten_strip",
    "min_volume_weight",
    "min_trace_weight",
    "dasgupta_huang_weight",
    "prior_ball_radius2",
    "ud_from_shape",
    "shape_from_ud",
    "ud_mahalanobis2",
    "ud_trace",
    "ud_apply_weight",
    "ud_update",
    "ud_update_rows",
    "ud_rank_one_add",
    "ud_predict_box",
    "minkowski_min_volume_weight",
    "ud_relative_singular_values",
    "ud_predict_ellipsoid",
    "ud_update_rows_drift",
    "ud_update_rows_drift_ellipsoid",
    "ellipsoid_update",
    "ellipsoid_update_rows",
    "strip_contains",
]

# Status codes (the values of setmembership.Status).
#: Status code: the ellipsoid was replaced by a smaller outer bound of its intersection with the strip.
UPDATED = 0
#: Status code: the strip does not cut the ellipsoid usefully; the state is unchanged.
NO_INFORMATION = 1
#: Status code: the strip misses the ellipsoid (every parameter falsified); the state is unchanged.
INCONSISTENT = 2
#: Status code: back to the prior, then the strip applied (the estimators' ``"reset"`` policy).
RESET = 3
#: Status code: non-finite data or a non-positive bound; the state is unchanged.
INVALID_INPUT = 4
#: Status code: the strip would cut the set, but its width along ``phi`` is at the
#: rounding level of the factored shape (scales spread beyond what float64
#: resolves), or the cut would leave the float range; the state is unchanged.
UNRESOLVED = 5

# Method codes.
#: Method code: Fogel-Huang minimal-volume weight.
MIN_VOLUME = 0
#: Method code: minimal-trace weight.
MIN_TRACE = 1
#: Method code: Dasgupta-Huang weight (minimal bound :math:`\\sigma^2`).
DASGUPTA_HUANG = 2

#: Public method names and their kernel codes.
METHOD_CODES = {"min-volume": MIN_VOLUME, "min-trace": MIN_TRACE, "dasgupta-huang": DASGUPTA_HUANG}

# Frozen into the compiled kernels (numba treats globals as constants).
_MIN_STRIP_RATIO = config.MIN_STRIP_RATIO
_DH_MAX_WEIGHT = config.DASGUPTA_HUANG_MAX_WEIGHT
_TRACE_BISECTIONS = 200
_ROUNDING_GUARD = config.ROUNDING_GUARD
_UNIT_ROUNDOFF = 2.0 ** -53
_TINY = 2.2250738585072014e-308  # smallest positive normal float64
_SUBNORMAL = 5e-324  # the smallest positive float64
# a strip update whose centre rounding would grow the set by more than this factor is not
# taken (UNRESOLVED): the set is then at the resolution of float64 around its centre
_CENTRE_GROWTH_LIMIT = 1.5

# The kernels that take arrays are compiled with ``_nrt=False`` (numba's
# reference-counting runtime off). They never allocate, so they do not need it,
# and without it the arguments and the row views ``Phi[i]`` are not
# reference-counted: with it every strip paid for about eight atomic
# increments/decrements of the arrays' reference counts, most of the cost of an
# update for small ``n`` (n = 4 in a batch: about 90 ns per strip with them,
# under 30 ns without). Callers compiled with the runtime (users' loops, the
# simulator) call them as before.


def workspace_size(n):
    """Length of the scratch array needed by the kernels for ``n`` parameters."""
    return 4 * n + 3 * n * n + 2


def workspace(n):
    """A fresh scratch array for the kernels (``n`` parameters).

    Layout: ``[0:3n]`` holds :math:`f = U^T\\varphi`, :math:`D f` and
    :math:`P\\varphi` (or the drift step's vectors); ``[3n:4n+n^2+1]`` the
    backup of the state used by :func:`ud_update_rows` to roll back;
    ``[4n+n^2+1:4n+2n^2+1]`` the factor used by :func:`ellipsoid_update` for a
    state kept as :math:`P`; the last ``n^2 + 1`` entries the drift step's copy
    of the factor (:func:`ud_predict_box`).
    """
    return np.zeros(workspace_size(int(n)), dtype=np.float64)


@numba.njit(cache=True, error_model="numpy", inline="always")
def tighten_strip(eps, bound, sqrt_g):
    """Clip a strip to the ellipsoid's own extent along ``phi``.

    In the coordinate :math:`z = \\varphi^T(\\theta - c)` the ellipsoid spans
    :math:`[-\\sqrt{G}, \\sqrt{G}]` and the strip :math:`[\\varepsilon-\\gamma,
    \\varepsilon+\\gamma]`. Their intersection is the strip
    :math:`[\\max(\\varepsilon-\\gamma, -\\sqrt G), \\min(\\varepsilon+\\gamma, \\sqrt G)]`,
    returned recentred as ``(eps', gamma')``. A strip of zero width (the strip
    only touches the ellipsoid) is widened to ``MIN_STRIP_RATIO * sqrt(G)``,
    which keeps the result an outer bound and the shape positive definite.

    Parameters
    ----------
    eps : float
        Prediction error :math:`\\varepsilon = y - \\varphi^T c`.
    bound : float
        Half-width :math:`\\gamma` of the strip.
    sqrt_g : float
        :math:`\\sqrt{G} = \\sqrt{\\varphi^T P \\varphi}`, the ellipsoid's half-width along ``phi``.

    Returns
    -------
    eps, bound : float
        The clipped strip (recentred prediction error and half-width).
    empty : bool
        True when :math:`|\\varepsilon| > \\gamma + \\sqrt{G}`.
    """
    lo = eps - bound
    hi = eps + bound
    if lo < -sqrt_g:
        lo = -sqrt_g
    if hi > sqrt_g:
        hi = sqrt_g
    if lo > hi:
        return eps, bound, True
    half = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    floor = _MIN_STRIP_RATIO * sqrt_g
    if half < floor:
        half = floor
    return mid, half, False


@numba.njit(cache=True, error_model="numpy", inline="always")
def min_volume_weight(n, g, e):
    """Fogel-Huang weight minimising the volume of the updated ellipsoid.

    The positive root of
    :math:`(n-1)g^2\\rho^2 + (2n-1-g+e)g\\rho + n(1-e) - g = 0` with
    :math:`g = G/\\gamma^2`, :math:`e = \\varepsilon^2/\\gamma^2`, computed
    without cancellation. Returns 0 when the constant term is non-negative
    (the strip does not reduce the volume) and ``inf`` for ``n == 1`` (the
    exact interval, the limit :math:`\\rho \\to \\infty`).
    """
    c0 = n * (1.0 - e) - g
    if not c0 < 0.0:
        return 0.0
    if n == 1:
        return math.inf
    a = (n - 1) * g * g
    b = (2.0 * n - 1.0 - g + e) * g
    disc = b * b - 4.0 * a * c0
    sq = math.sqrt(disc)
    if b > 0.0:
        return -2.0 * c0 / (b + sq)
    return (sq - b) / (2.0 * a)


@numba.njit(cache=True, error_model="numpy")
def _trace_derivative_sign(rho, g, e, tau):
    # sign of d trace(P+)/d rho, up to a positive factor (see min_trace_weight)
    d = 1.0 + rho * g
    return (d * d - e) * (tau * d - rho) - (d * (1.0 + rho) - rho * e)


@numba.njit(cache=True, error_model="numpy")
def min_trace_weight(g, e, tau):
    """Weight minimising :math:`\\operatorname{tr} P_+` over the Fogel-Huang family.

    With :math:`\\tau = \\gamma^2 \\operatorname{tr}P / \\lVert P\\varphi\\rVert^2`,
    :math:`d\\operatorname{tr}P_+/d\\rho` has the sign of the cubic
    :math:`F(\\rho) = ((1+\\rho g)^2 - e)(\\tau(1+\\rho g) - \\rho) - ((1+\\rho g)(1+\\rho) - \\rho e)`.
    If :math:`F(0) \\ge 0` the trace cannot decrease and 0 is returned;
    otherwise the first root of :math:`F` on :math:`(0, \\infty)` is found by
    bracketing and bisection.
    """
    if not _trace_derivative_sign(0.0, g, e, tau) < 0.0:
        return 0.0
    lo = 0.0
    hi = 1.0
    for _ in range(1100):
        if _trace_derivative_sign(hi, g, e, tau) >= 0.0:
            break
        lo = hi
        hi *= 2.0
        if not hi < math.inf:
            return math.inf
    for _ in range(_TRACE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _trace_derivative_sign(mid, g, e, tau) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@numba.njit(cache=True, error_model="numpy")
def dasgupta_huang_weight(g_dh, eps2, bound2, sigma2, max_weight):
    """Dasgupta-Huang (1987) weight :math:`\\lambda` minimising the scale :math:`\\sigma^2`.

    In the Dasgupta-Huang parametrisation the set is
    :math:`\\{(\\theta-c)^T P_{DH}^{-1}(\\theta-c) \\le \\sigma^2\\}` and
    :math:`\\sigma_+^2 = (1-\\lambda)\\sigma^2 + \\lambda\\gamma^2 -
    \\lambda(1-\\lambda)\\varepsilon^2 / (1-\\lambda+\\lambda G_{DH})`. With
    :math:`\\beta = (\\gamma^2-\\sigma^2)/\\varepsilon^2` the minimiser is
    :math:`\\nu = (1-\\beta)/2` if :math:`G_{DH} = 1`, else
    :math:`\\nu = (1 - \\sqrt{G_{DH}/(1+\\beta(G_{DH}-1))})/(1-G_{DH})`;
    the weight is :math:`\\min(\\alpha, \\nu)`, and 0 when
    :math:`\\sigma^2 + \\varepsilon^2 \\le \\gamma^2`.

    Parameters
    ----------
    g_dh : float
        :math:`G_{DH} = \\varphi^T P_{DH} \\varphi` (``G / sigma2``).
    eps2 : float
        Squared prediction error :math:`\\varepsilon^2`.
    bound2 : float
        Squared strip half-width :math:`\\gamma^2`.
    sigma2 : float
        Current scale :math:`\\sigma^2`.
    max_weight : float
        Cap :math:`\\alpha < 1` of the weight.

    Returns
    -------
    float
        The weight :math:`\\lambda \\in [0, \\alpha]`.
    """
    if sigma2 + eps2 <= bound2 or eps2 <= 0.0:
        return 0.0
    beta = (bound2 - sigma2) / eps2
    if abs(g_dh - 1.0) < 1e-12:
        nu = 0.5 * (1.0 - beta)
    else:
        inner = 1.0 + beta * (g_dh - 1.0)
        if not inner > 0.0:
            return max_weight
        nu = (1.0 - math.sqrt(g_dh / inner)) / (1.0 - g_dh)
    if not nu > 0.0:
        return 0.0
    if nu > max_weight:
        return max_weight
    return nu


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def strip_contains(phi, y, bound, theta, slack):
    """True when :math:`|y - \\varphi^T\\theta| \\le \\gamma + \\text{slack}`.

    Parameters
    ----------
    phi : float64 array (n,)
        Regressor :math:`\\varphi`.
    y, bound : float
        Measurement and strip half-width :math:`\\gamma`.
    theta : float64 array (n,)
        The point tested.
    slack : float
        Absolute slack added to the bound.
    """
    r = y
    for j in range(phi.shape[0]):
        r -= phi[j] * theta[j]
    return abs(r) <= bound + slack


# ---------------------------------------------------------------------------
# The factored shape: P = U D U', U unit upper triangular, D diagonal > 0.
# Stored in one (n, n) array ``ud``: D on the diagonal, U strictly above it
# (Bierman's storage); the entries below the diagonal are never read.


@numba.njit(cache=True)
def prior_ball_radius2(lower, upper, center, margin):
    """Squared radius of the smallest ball centred at ``center`` that contains the box.

    ``r^2 = (1 + margin) * sum_j max((c_j - l_j)^2, (u_j - c_j)^2)``, summed in
    order; when a half-width exceeds 1e150 the sum is formed on scaled values
    (no overflow of the intermediate squares). The result is rounded up: it is
    multiplied by :math:`1 + 2(n+8)u` (``u`` the unit roundoff; the float sum
    has a relative error below :math:`(n+6)u`), raised by ``(n+2)`` of the
    smallest subnormals (the squares of tiny half-widths underflow) and moved
    to the next float up, so that every corner of the box lies in the ball
    in exact arithmetic, with ``margin = 0`` too. Returns ``inf`` when ``r^2``
    itself is beyond float64, NaN for non-finite input. The kernel of
    :func:`prior_ball`, also called by the compiled control loop.

    Parameters
    ----------
    lower, upper : float64 arrays (n,)
        The box.
    center : float64 array (n,)
        Centre of the ball.
    margin : float
        Relative enlargement of the squared radius.

    Returns
    -------
    float
    """
    n = lower.shape[0]
    top = 0.0
    for j in range(n):
        a = abs(center[j] - lower[j])
        b = abs(upper[j] - center[j])
        far = a if a > b else b
        if not far < math.inf:
            return math.nan if far != far else math.inf
        if far > top:
            top = far
    r2 = 0.0
    if top <= 1e150:
        for j in range(n):
            a = center[j] - lower[j]
            b = upper[j] - center[j]
            r2 += max(a * a, b * b)
    else:
        s = 0.0
        for j in range(n):
            a = abs(center[j] - lower[j]) / top
            b = abs(upper[j] - center[j]) / top
            s += max(a * a, b * b)
        r2 = top * (top * s)
    r2 = r2 * (1.0 + margin) * (1.0 + 2.0 * (n + 8) * _UNIT_ROUNDOFF) + (n + 2) * _SUBNORMAL
    return np.nextafter(r2, math.inf)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_from_shape(shape, ud):
    """Factor a symmetric positive definite ``shape`` as :math:`P = U D U^T` into ``ud``.

    ``U`` is unit upper triangular and ``D`` diagonal; ``ud`` receives ``D`` on
    its diagonal, ``U`` above it and zeros below. Only the upper triangle of
    ``shape`` is read. Returns :data:`UPDATED`, or :data:`INVALID_INPUT` (``ud``
    unspecified) when a pivot is not positive and finite: ``shape`` is not
    numerically positive definite.
    """
    n = shape.shape[0]
    for j in range(n - 1, -1, -1):
        d = shape[j, j]
        for k in range(j + 1, n):
            d -= ud[k, k] * ud[j, k] * ud[j, k]
        if not (d > 0.0 and d < math.inf):
            return INVALID_INPUT
        ud[j, j] = d
        for i in range(j):
            s = shape[i, j]
            for k in range(j + 1, n):
                s -= ud[k, k] * ud[i, k] * ud[j, k]
            ud[i, j] = s / d
        for i in range(j + 1, n):
            ud[i, j] = 0.0
    return UPDATED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def shape_from_ud(ud, shape):
    r"""Write the shape :math:`P = U D U^T` of the factor ``ud`` into ``shape``.

    The result is exactly symmetric, and its diagonal is enlarged by
    :math:`4n(n+2)u\,P_{ii}` (``u`` the unit roundoff). That bounds the
    rounding error of forming the products (:math:`|E_{ij}| \le
    \gamma_{n+2}\sqrt{P_{ii}P_{jj}}`, because :math:`\sum_k |U_{ik}| d_k |U_{jk}|`
    is a Gram matrix with diagonal :math:`P_{ii}`), with a margin for a later
    Cholesky factorisation: the written matrix is positive definite in
    float64 however ill-conditioned :math:`P` is, and its ellipsoid contains
    the factor's (it is never smaller), at a relative cost of about
    :math:`4n^2u` on the diagonal.

    Parameters
    ----------
    ud : float64 array (n, n)
        The factor (``D`` on the diagonal, ``U`` above it).
    shape : float64 array (n, n)
        Receives :math:`P`.
    """
    n = ud.shape[0]
    margin = 1.0 + 4.0 * n * (n + 2) * _UNIT_ROUNDOFF
    for i in range(n):
        for j in range(i, n):
            # P_ij = sum_{k >= j} U_ik d_k U_jk  (U_kk = 1)
            s = 0.0
            for k in range(j, n):
                uik = 1.0 if k == i else ud[i, k]
                ujk = 1.0 if k == j else ud[j, k]
                s += uik * ud[k, k] * ujk
            if i == j:
                s *= margin
            shape[i, j] = s
            shape[j, i] = s


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_mahalanobis2(center, ud, theta, work):
    """:math:`(\\theta-c)^T P^{-1}(\\theta-c)` from the factor, by back substitution.

    With :math:`z = U^{-1}(\\theta - c)` this is :math:`\\sum_i z_i^2 / d_i`.

    Parameters
    ----------
    center : float64 array (n,)
        Centre :math:`c`.
    ud : float64 array (n, n)
        The factor of :math:`P`.
    theta : float64 array (n,)
        The point.
    work : float64 array
        Scratch of at least ``n`` entries.
    """
    n = center.shape[0]
    q = 0.0
    for i in range(n - 1, -1, -1):
        z = theta[i] - center[i]
        for j in range(i + 1, n):
            z -= ud[i, j] * work[j]
        work[i] = z
        q += z * z / ud[i, i]
    return q


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_trace(ud):
    """:math:`\\operatorname{tr} P = \\sum_j d_j (1 + \\sum_{i<j} U_{ij}^2)` from the factor ``ud`` (n, n)."""
    n = ud.shape[0]
    t = 0.0
    for j in range(n):
        s = 1.0
        for i in range(j):
            s += ud[i, j] * ud[i, j]
        t += ud[j, j] * s
    return t


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _shape_times_phi(ud, v, out):
    # out = U v (v = D U' phi), so that out = P phi; returns ||P phi||^2
    n = ud.shape[0]
    s2 = 0.0
    for i in range(n):
        s = v[i]
        for j in range(i + 1, n):
            s += ud[i, j] * v[j]
        out[i] = s
        s2 += s * s
    return s2


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_apply_weight(center, ud, work, g_abs, eps, bound, rho, inflation):
    """Apply one member of the Fogel-Huang family to the factored ellipsoid, in place.

    The update :math:`P_+ = s^2 (P - k\\,P\\varphi\\varphi^T P)`,
    :math:`k = \\rho / (\\gamma^2 + \\rho G)`, is a Kalman measurement update
    with variance :math:`r = \\gamma^2/\\rho` followed by the scaling
    :math:`s^2 = 1 + \\rho - \\varepsilon^2 / (r + G)`; it is done with Bierman's
    U-D measurement update, so the new :math:`d_j = d_j\\,\\alpha_{j-1}/\\alpha_j\\,
    s^2 (1+\\delta)` with :math:`\\alpha_j = r + \\sum_{i \\le j} d_i f_i^2 > 0` are
    positive by construction. The centre moves by
    :math:`\\varepsilon P\\varphi / (r + G)`.

    ``work[0:n]`` must hold :math:`f = U^T\\varphi`, ``work[n:2n]`` :math:`v = D f`
    (as left by :func:`ud_update`); ``work[2n:3n]`` receives :math:`P\\varphi`.
    ``rho = inf`` (only for ``n == 1``) gives the exact interval
    :math:`c + (\\varepsilon \\pm \\gamma)/\\varphi`, rounded outward (its
    half-width also covers the rounding of the new centre, :math:`2u|c_+|`).

    Rounding of the centre: the stored :math:`c_+` is the exact one rounded, by
    :math:`s` with :math:`|s_i| \\le u|c_{+,i}|`, and :math:`E(c+s, (1+\\sigma)^2P)`
    contains :math:`E(c, P)` when :math:`s^TP^{-1}s \\le \\sigma^2`. The new pivots
    are multiplied by :math:`(1+\\sigma)^2`, with :math:`\\sigma^2 = \\sum_i \\bar z_i^2/d_i`
    and :math:`\\bar z_i = 2u|c_i| + \\sum_{j>i}|U_{ij}|\\bar z_j` (a bound on
    :math:`|U^{-1}s|` by back substitution, O(n^2)); this is what keeps a set that
    is narrow against its distance from the origin sound.

    Returns the scale :math:`s^2` (times that growth), or a non-positive number
    with the state as it was when a new :math:`d_j` would not be a positive
    normal float, an entry of the new centre or factor would not be finite, or
    the centre's rounding would grow the set by more than a factor 1.5 (the
    update is beyond what float64 resolves).

    Parameters
    ----------
    center : float64 array (n,)
        Centre, updated in place.
    ud : float64 array (n, n)
        The factor, updated in place.
    work : float64 array
        Scratch holding :math:`f` and :math:`v` (see above).
    g_abs : float
        :math:`G = \\varphi^T P\\varphi` (``sum(f * v)``).
    eps, bound : float
        Prediction error and half-width of the (tightened) strip.
    rho : float
        Weight :math:`\\rho > 0`.
    inflation : float
        Safety inflation :math:`\\delta`.
    """
    n = center.shape[0]
    if rho == math.inf:
        if n != 1:
            return -1.0
        return _interval_step(center, ud, work, g_abs, eps, bound, inflation)
    return _bierman_step(center, ud, work, g_abs, eps, rho, rho / (bound * bound), inflation)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _interval_step(center, ud, work, g_abs, eps, bound, inflation):
    # n == 1: the exact interval c + (eps +- bound) / phi, rounded outward. Its half-width
    # covers the rounding of the (tightened) strip's ends, 4u (|eps| + bound + sqrt G) in
    # z = phi (theta - c), of eps / phi, and of the new centre itself, 2u |c+| (which is
    # what matters once the interval is narrow against |c|). Nothing is written unless the
    # new centre and pivot are finite (the quotient eps / phi is formed first: no overflow
    # of eps * D phi). Returns the scale d+ / d, or -1 (state unchanged).
    f = abs(work[0])  # f = U' phi = phi
    if not (f > 0.0 and g_abs > 0.0):
        return -1.0
    c_new = center[0] + eps / f * (1.0 if work[0] > 0.0 else -1.0)
    mag_z = abs(eps) + bound + math.sqrt(g_abs)
    half = bound / f * (1.0 + 4.0 * _UNIT_ROUNDOFF) + 4.0 * _UNIT_ROUNDOFF * (mag_z / f) \
        + 2.0 * _UNIT_ROUNDOFF * abs(c_new)
    d_new = half * half * (1.0 + 4.0 * _UNIT_ROUNDOFF) * (1.0 + inflation)
    if not (abs(c_new) < math.inf and d_new >= _TINY and d_new < math.inf):
        return -1.0
    scale = d_new / ud[0, 0]
    if not (scale > 0.0 and scale < math.inf):
        return -1.0
    center[0] = c_new
    ud[0, 0] = d_new
    return scale


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _bierman_step(center, ud, work, g_abs, eps, rho, q, inflation):
    # ud_apply_weight's update with q = rho / gamma^2 given (the caller may have 1/gamma)
    n = center.shape[0]
    # Bierman's recursion in alpha scaled by q (alpha_0 = q r = 1), which saves the
    # divisions by r: alpha_j = 1 + q sum_{i<=j} f_i v_i
    if not (q > 0.0 and q < math.inf):
        return -1.0
    inv_n = 1.0 / (1.0 + q * g_abs)  # alpha_0 / alpha_n = r / (r + G)
    s2 = 1.0 + rho - eps * eps * q * inv_n
    if not (s2 > 0.0 and s2 < math.inf):
        return -1.0
    factor = s2 * (1.0 + inflation)
    # Every new d_j = d_j (alpha_{j-1}/alpha_j) factor must be a positive normal float;
    # checked before anything is written. alpha_{j-1}/alpha_j lies in [r/(r+G), 1], so
    # the extreme pivots decide it, and only a borderline case needs the exact ratios.
    d_min = math.inf
    d_max = 0.0
    for j in range(n):
        d = ud[j, j]
        d_min = min(d_min, d)
        d_max = max(d_max, d)
    if not (d_min * (factor * inv_n) >= 2.0 * _TINY and d_max * (factor * _CENTRE_GROWTH_LIMIT) < math.inf):
        alpha = 1.0
        for j in range(n):
            a_new = alpha + q * (work[j] * work[n + j])
            d_new = ud[j, j] * (alpha / a_new) * factor
            if not (d_new >= _TINY and d_new * _CENTRE_GROWTH_LIMIT < math.inf):
                return -1.0
            alpha = a_new
    # the state of entry (upper triangle and centre) into the workspace's drift area, free
    # during a strip update: restored if a new entry is not finite
    bk = 4 * n + 2 * n * n + 1
    _backup_factor(center, ud, work, bk)
    # Bierman's update (one division per pivot); b accumulates P phi in work[2n:3n]
    off = 2 * n
    alpha = 1.0
    inv_prev = 1.0
    for j in range(n):
        fj = work[j]
        vj = work[n + j]
        a_new = alpha + q * (fj * vj)
        inv = 1.0 / a_new
        ud[j, j] = ud[j, j] * (alpha * inv) * factor
        lam = -q * fj * inv_prev  # -f_j / alpha_{j-1} (unscaled)
        for i in range(j):
            u_old = ud[i, j]
            ud[i, j] = u_old + work[off + i] * lam
            work[off + i] += u_old * vj
        work[off + j] = vj
        alpha = a_new
        inv_prev = inv
    step = eps * (q * inv_prev)  # eps / (r + G), q / alpha_n <= 1 / G first (no overflow)
    for i in range(n):
        center[i] += step * work[off + i]
    # The stored centre is the exact one rounded, by up to u |c_i| in each entry: the
    # ellipsoid is grown so that it contains the one around the exact centre,
    # E(c + s, (1 + sigma)^2 P) contains E(c, P) for s' P^-1 s <= sigma^2 (see
    # _centre_rounding_growth, which also checks that every new entry is finite).
    grow = _centre_rounding_growth(center, ud, work, off)
    if not (grow < _CENTRE_GROWTH_LIMIT):
        _restore_factor(center, ud, work, bk)
        return -1.0
    if grow > 1.0:
        for j in range(n):
            ud[j, j] *= grow
        s2 = s2 * grow
    return s2


@numba.njit(cache=True, error_model="numpy", inline="always", _nrt=False)
def _backup_factor(center, ud, work, off):
    # centre and upper triangle of ud (column by column) into work[off : off + n (n + 3) / 2]
    n = center.shape[0]
    k = off
    for j in range(n):
        for i in range(j + 1):
            work[k] = ud[i, j]
            k += 1
    for i in range(n):
        work[k] = center[i]
        k += 1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _restore_factor(center, ud, work, off):
    n = center.shape[0]
    k = off
    for j in range(n):
        for i in range(j + 1):
            ud[i, j] = work[k]
            k += 1
    for i in range(n):
        center[i] = work[k]
        k += 1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _centre_rounding_growth(center, ud, work, off):
    # (1 + sigma)^2 (1 + 4u) >= 1 with sigma^2 >= s' P^-1 s for every s with |s_i| <= 2u |c_i|
    # (the rounding of the stored centre, twice: the bound's own rounding), or inf when an
    # entry of the state is not finite; work[off : off + n] is scratch.
    # With z = U^-1 s, s' P^-1 s = sum_i z_i^2 / d_i, and |z| <= zbar, the back substitution
    # on |U|: zbar_i = 2u |c_i| + sum_{j>i} |U_ij| zbar_j (O(n^2)). A cheaper bound from
    # max |c|, max |U| and min d was tried: it is not invariant under a diagonal scaling of
    # the coordinates (this one is, to the bit, for powers of two), and it saved little: the
    # cost of this step is mostly its latency, on the path to the next strip.
    n = center.shape[0]
    # the back substitution column by column (independent updates of the partial sums);
    # a non-finite entry makes sig2 inf or NaN (inf * 0 included); the pivots are finite
    # (checked by the caller before they were written)
    for i in range(n):
        work[off + i] = 2.0 * _UNIT_ROUNDOFF * abs(center[i])
    sig2 = 0.0
    for j in range(n - 1, -1, -1):
        zj = work[off + j]
        sig2 += (zj / ud[j, j]) * zj
        for i in range(j):
            work[off + i] += abs(ud[i, j]) * zj
    if not (sig2 < math.inf):
        return math.inf
    if sig2 == 0.0:
        return 1.0
    sig = math.sqrt(sig2) * (1.0 + 4.0 * (n + 2) * _UNIT_ROUNDOFF)
    return (1.0 + sig) * (1.0 + sig) * (1.0 + 4.0 * _UNIT_ROUNDOFF)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_update(center, ud, aux, phi, y, bound, method, tighten, inflation, work):
    """Intersect the factored ellipsoid with one strip and replace it by an outer bound.

    The ellipsoid is :math:`\\{\\theta: (\\theta-c)^T P^{-1}(\\theta-c) \\le 1\\}`
    with :math:`P = U D U^T` kept as its factor (``ud``: ``D`` on the diagonal,
    ``U`` unit upper triangular above it; see :func:`ud_from_shape`). The shape
    stays positive definite by construction, and
    :math:`G = \\varphi^T P\\varphi = \\sum_j d_j f_j^2`, :math:`f = U^T\\varphi`,
    is a sum of non-negative terms.

    Rounding is accounted for before any decision. The strip is widened by

    * ``ROUNDING_GUARD * (n+2) * u * (|y| + sum_j |phi_j c_j|)``, a bound on the
      rounding error of :math:`\\varepsilon = y - \\varphi^T c`;
    * :math:`w = \\kappa \\sqrt{\\sum_j d_j \\bar f_j^2}` with
      :math:`\\bar f_j = |\\varphi_j| + \\sum_{i<j} |U_{ij}\\varphi_i|`,
      :math:`\\kappa` = ``ROUNDING_GUARD * (n+2) * u``: the computed
      :math:`f` is exact for a regressor :math:`\\tilde\\varphi` with
      :math:`|(\\tilde\\varphi-\\varphi)^T(\\theta-c)| \\le w` on the ellipsoid,
      so the cut stays sound.

    When the ellipsoid's half-width along :math:`\\varphi`, :math:`\\sqrt G`, is
    not above :math:`2w` (the factor cannot resolve the set along this
    regressor: the spread of scales is beyond float64), or a new pivot would
    leave the normal float range, the strip is not used and
    :data:`UNRESOLVED` is returned.

    Parameters
    ----------
    center : float64 array (n,)
        Centre :math:`c`, updated in place.
    ud : float64 array (n, n)
        The factor of :math:`P`, updated in place.
    aux : float64 array (1,)
        Dasgupta-Huang scale :math:`\\sigma^2` (start at 1.0; unused by the
        other methods).
    phi : float64 array (n,)
        Regressor :math:`\\varphi`.
    y, bound : float
        Measurement and its noise bound :math:`\\gamma > 0`.
    method : int
        :data:`MIN_VOLUME`, :data:`MIN_TRACE` or :data:`DASGUPTA_HUANG`.
    tighten : bool
        Clip the strip to the ellipsoid's extent first (:func:`tighten_strip`).
        With it the min-volume update is the smallest ellipsoid containing
        :math:`E \\cap S`.
    inflation : float
        Relative safety inflation :math:`\\delta` of the new shape.
    work : float64 array
        Scratch, at least :func:`workspace_size` ``(n)`` long.

    Returns
    -------
    int
        :data:`UPDATED`; :data:`NO_INFORMATION` (the strip contains the set,
        or no weight shrinks it; state unchanged); :data:`INCONSISTENT`
        (:math:`|\\varepsilon| > \\gamma + \\sqrt{G}` beyond rounding: the strip
        misses the ellipsoid; state unchanged); :data:`UNRESOLVED` (see
        above; state unchanged) or :data:`INVALID_INPUT` (non-finite
        ``phi``/``y``, non-positive or non-finite ``bound``; state unchanged).
    """
    # One function on purpose: the residual, f = U' phi, G and the rounding bound w come out of
    # one pass over the factor, and every later decision (invalid, inconsistent, no information,
    # unresolved, weight, step) reads them; the weight and the step are already separate kernels.
    # Read it as: one pass -> decisions on rounded quantities -> weight -> step.
    n = center.shape[0]
    if not (bound > 0.0 and bound < math.inf) or not (abs(y) < math.inf):
        return INVALID_INPUT
    guard = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF
    # one pass: eps = y - phi' c and its magnitude; f = U' phi (work[0:n]), v = D f
    # (work[n:2n]), G = f' D f, and w2 for the rounding bound w of f
    eps = y
    mag = abs(y)
    g_abs = 0.0
    w2 = 0.0
    for j in range(n):
        pj = phi[j]
        t = pj * center[j]
        eps -= t
        mag += abs(t)
        s = pj
        sa = abs(pj)
        for i in range(j):
            t = ud[i, j] * phi[i]
            s += t
            sa += abs(t)
        d = ud[j, j]
        v = d * s
        work[j] = s
        work[n + j] = v
        g_abs += v * s
        w2 += d * sa * sa
    # w2 > 0 unless phi = 0 (the pivots are positive), and finite unless phi has a
    # NaN or infinite entry or the sums overflow
    if not (w2 < math.inf and g_abs < math.inf):
        for j in range(n):
            if not abs(phi[j]) < math.inf:
                return INVALID_INPUT  # nothing was written
        return UNRESOLVED
    bnd = bound + guard * mag
    if w2 == 0.0:
        # phi = 0, or so small that sum d_j fbar_j^2 underflows: then the set's
        # half-width along phi is below sqrt(2^-1074) < 1e-160, and the strip is
        # everything or nothing
        if abs(eps) <= bnd + 1e-160:
            return NO_INFORMATION
        return INCONSISTENT
    w = guard * math.sqrt(w2)
    sqrt_g = math.sqrt(g_abs)
    if abs(eps) > bnd + w + sqrt_g * (1.0 + guard):
        return INCONSISTENT
    if bnd >= sqrt_g + abs(eps):
        return NO_INFORMATION  # the strip contains the ellipsoid
    bnd += w
    if not sqrt_g > 2.0 * w:
        # the set's width along phi is at the factor's rounding level: a cut would
        # be decided by rounding, so the (sound) ellipsoid is kept and this is said
        return UNRESOLVED
    if tighten:
        eps, bnd, empty = tighten_strip(eps, bnd, sqrt_g)
    bound2 = bnd * bnd
    inv_b = 1.0 / bnd
    g = (sqrt_g * inv_b) * (sqrt_g * inv_b)  # ratios first: bnd * bnd may underflow
    e = (eps * inv_b) * (eps * inv_b)
    if not (bound2 >= _TINY and g < math.inf):
        return UNRESOLVED  # the strip is narrower than float64 resolves against the set
    if method == MIN_VOLUME or n == 1:
        # in one dimension every method is the exact interval (trace = volume)
        rho = min_volume_weight(n, g, e)
    elif method == MIN_TRACE:
        pphi2 = _shape_times_phi(ud, work[n:2 * n], work[2 * n:3 * n])
        rho = min_trace_weight(g, e, bound2 * ud_trace(ud) / pphi2)
        if rho == math.inf:
            return NO_INFORMATION
    else:
        sigma2 = aux[0]
        lam = dasgupta_huang_weight(g_abs / sigma2, eps * eps, bound2, sigma2, _DH_MAX_WEIGHT)
        rho = lam * bound2 / ((1.0 - lam) * sigma2)
        if rho > 0.0:
            # Safeguard: the DH weight minimises the scale sigma^2, not the set. With
            # sigma^2 near gamma^2 it takes lambda -> alpha and stretches the ellipsoid
            # by s2 ~ 1/(1-alpha) across phi at every step, so that directions the data
            # do not excite grow without bound. A DH step that would increase the
            # volume or the trace is replaced by the min-volume step for this strip
            # (which never increases the volume), so the method keeps learning.
            denom = bound2 + rho * g_abs
            k_dh = rho / denom
            s2_dh = 1.0 + rho - rho * eps * eps / denom
            pphi2 = _shape_times_phi(ud, work[n:2 * n], work[2 * n:3 * n])
            trace = ud_trace(ud)
            if not (s2_dh > 0.0 and n * math.log(s2_dh) + math.log(bound2 / denom) < 0.0
                    and s2_dh * (trace - k_dh * pphi2) <= trace):
                rho = min_volume_weight(n, g, e)
        else:
            rho = min_volume_weight(n, g, e)
    if not rho > 0.0:
        return NO_INFORMATION
    if rho == math.inf:
        # n == 1: the interval, as ud_apply_weight does it (its step, called directly: ud_apply_weight
        # inlines Bierman's step too, which would be compiled a second time for this branch)
        s2 = _interval_step(center, ud, work, g_abs, eps, bnd, inflation) if n == 1 else -1.0
    else:
        s2 = _bierman_step(center, ud, work, g_abs, eps, rho, rho * inv_b * inv_b, inflation)
    if not s2 > 0.0:
        return UNRESOLVED
    if method == DASGUPTA_HUANG:
        aux[0] = aux[0] * s2 / (1.0 + rho * aux[0] / bound2)
    return UPDATED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _solve_in_place(A, B, n):
    """``B <- A^{-1} B`` by Gaussian elimination with partial pivoting (``A`` (n, n) overwritten, ``B`` (n, k)).

    The small dense solve of the vertex and parallelotope kernels (no allocation).
    Returns False when ``A`` is singular or a result is not finite.
    """
    k = B.shape[1]
    for col in range(n):
        piv = col
        best = abs(A[col, col])
        for i in range(col + 1, n):
            if abs(A[i, col]) > best:
                best = abs(A[i, col])
                piv = i
        if not best > 0.0:
            return False
        if piv != col:
            for j in range(n):
                t = A[col, j]
                A[col, j] = A[piv, j]
                A[piv, j] = t
            for c in range(k):
                t = B[col, c]
                B[col, c] = B[piv, c]
                B[piv, c] = t
        for i in range(col + 1, n):
            f = A[i, col] / A[col, col]
            if f != 0.0:
                for j in range(col, n):
                    A[i, j] -= f * A[col, j]
                for c in range(k):
                    B[i, c] -= f * B[col, c]
    for c in range(k):
        for i in range(n - 1, -1, -1):
            s = B[i, c]
            for j in range(i + 1, n):
                s -= A[i, j] * B[j, c]
            B[i, c] = s / A[i, i]
            if not abs(B[i, c]) < math.inf:
                return False
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _check_rows(Phi, y, bounds, statuses):
    # -1 when every row is finite with a positive finite bound, else the first bad row
    n = Phi.shape[1]
    for i in range(Phi.shape[0]):
        b = bounds[i]
        if not (b > 0.0 and b < math.inf) or not (abs(y[i]) < math.inf):
            statuses[i] = INVALID_INPUT
            return i
        for j in range(n):
            if not abs(Phi[i, j]) < math.inf:
                statuses[i] = INVALID_INPUT
                return i
    return -1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _save_state(center, ud, aux, work):
    # the state of entry, into the workspace's rollback area [3n : 4n + n^2 + 1]
    n = center.shape[0]
    off = 3 * n
    for i in range(n):
        work[off + i] = center[i]
        for j in range(n):
            work[off + n + i * n + j] = ud[i, j]
    work[off + n + n * n] = aux[0]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _restore_state(center, ud, aux, work):
    n = center.shape[0]
    off = 3 * n
    for i in range(n):
        center[i] = work[off + i]
        for j in range(n):
            ud[i, j] = work[off + n + i * n + j]
    aux[0] = work[off + n + n * n]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_update_rows(center, ud, aux, Phi, y, bounds, method, tighten, inflation,
                   stop_on_inconsistent, rollback, statuses, work):
    """Apply :func:`ud_update` to each row of ``Phi`` in turn.

    Every row is checked for finiteness and a positive bound *before* any
    update, so invalid input leaves the state untouched. With
    ``stop_on_inconsistent`` the loop stops at the first inconsistent row;
    with ``rollback`` the state is then restored to what it was on entry.

    Parameters
    ----------
    center, ud, aux : float64 arrays
        State, as in :func:`ud_update` (updated in place).
    Phi : float64 array (m, n)
        One regressor per row.
    y, bounds : float64 arrays (m,)
        Measurements and noise bounds.
    method, tighten, inflation
        As in :func:`ud_update`.
    stop_on_inconsistent : bool
        Stop at the first :data:`INCONSISTENT` row.
    rollback : bool
        On such a stop, restore the state of entry.
    statuses : int8 array (m,)
        Receives one status code per row.
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.

    Returns
    -------
    int
        -1 when all rows were processed, else the index of the row at which
        the loop stopped (``statuses[row]`` says why: :data:`INVALID_INPUT`
        or :data:`INCONSISTENT`).
    """
    m = Phi.shape[0]
    bad = _check_rows(Phi, y, bounds, statuses)
    if bad >= 0:
        return bad
    if rollback:
        _save_state(center, ud, aux, work)
    for i in range(m):
        st = ud_update(center, ud, aux, Phi[i], y[i], bounds[i], method, tighten, inflation, work)
        statuses[i] = st
        if st == INCONSISTENT and stop_on_inconsistent:
            if rollback:
                _restore_state(center, ud, aux, work)
            return i
    return -1


# ---------------------------------------------------------------------------
# Drift: the ellipsoid's outer bound of its Minkowski sum with a box.


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_rank_one_add(ud, c, a, scratch):
    r"""Replace the factor of :math:`P` by that of :math:`P + c\,a a^T` (``c >= 0``), in place.

    The Agee-Turner rank-one update, from the last pivot up: with
    :math:`\tilde d_j = d_j + c\,a_j^2`, :math:`U_{ij} \leftarrow U_{ij} + (c\,a_j/\tilde d_j)(a_i - a_j U_{ij})`,
    :math:`a_i \leftarrow a_i - a_j U_{ij}` and :math:`c \leftarrow c\,d_j/\tilde d_j`.
    Every :math:`\tilde d_j \ge d_j > 0`: the factor stays valid by construction.

    Parameters
    ----------
    ud : float64 array (n, n)
        The factor, updated in place.
    c : float
        Weight, ``c >= 0``.
    a : float64 array (n,)
        The vector (read only).
    scratch : float64 array
        At least ``n`` entries (receives a working copy of ``a``).
    """
    n = ud.shape[0]
    for i in range(n):
        scratch[i] = a[i]
    for j in range(n - 1, -1, -1):
        s = scratch[j]
        if s == 0.0 or c == 0.0:
            continue
        d = ud[j, j]
        d_new = d + c * s * s
        b = c * s / d_new
        for i in range(j):
            v = scratch[i] - s * ud[i, j]
            scratch[i] = v
            ud[i, j] += b * v
        c = c * d / d_new
        ud[j, j] = d_new


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _inverse_diagonal_entry(ud, i, z):
    # (P^-1)_ii = sum_k z_k^2 / d_k with U z = e_i (back substitution, z_k = 0 for k > i)
    for k in range(i, -1, -1):
        if k == i:
            z[k] = 1.0
        else:
            s = 0.0
            for j in range(k + 1, i + 1):
                s -= ud[k, j] * z[j]
            z[k] = s
    q = 0.0
    for k in range(i + 1):
        q += z[k] * z[k] / ud[k, k]
    return q


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_predict_box(ud, delta, method, inflation, work):
    r"""Replace the ellipsoid :math:`E(c, P)` by an outer bound of :math:`E \oplus [-\delta, \delta]`.

    The drift step of a time-varying parameter,
    :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]` (a box, ``delta >= 0``
    elementwise): the centre is unchanged, the shape grows. The sum of an ellipsoid
    :math:`Q` and the segment :math:`[-\delta_i, \delta_i]e_i` lies in
    :math:`(1 + 1/p)Q + (1 + p)\delta_i^2 e_i e_i^T` for every :math:`p > 0`:

    * :data:`MIN_TRACE`: the whole box at once,
      :math:`Q_+ = (\sqrt{\operatorname{tr}Q} + \sum_i\delta_i)(Q/\sqrt{\operatorname{tr}Q} + \operatorname{diag}\delta)`,
      the minimal-trace member over the sum of the segments;
    * :data:`MIN_VOLUME` and :data:`DASGUPTA_HUANG`: segment by segment, each with the
      minimal-volume weight :math:`p = [(n-1)a + \sqrt{(n-1)^2a^2 + 4na}]/(2a)`,
      :math:`a = \delta_i^2 (Q^{-1})_{ii}`.

    Each adds to the factor by rank-one updates (:func:`ud_rank_one_add`), so the
    factor stays valid; the pivots are then multiplied by ``1 + inflation``. In one
    dimension both are the exact interval. Returns :data:`UPDATED`,
    :data:`NO_INFORMATION` (``delta`` = 0: nothing to do), :data:`INVALID_INPUT`
    (a negative or non-finite ``delta``) or :data:`UNRESOLVED` (a pivot would
    overflow); the factor is unchanged unless :data:`UPDATED`.

    Parameters
    ----------
    ud : float64 array (n, n)
        The factor of :math:`P`, updated in place (the centre does not move).
    delta : float64 array (n,)
        Half-widths of the drift box.
    method : int
        Method code (see above).
    inflation : float
        Relative safety inflation of the new shape.
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.
    """
    n = ud.shape[0]
    total = 0.0
    for i in range(n):
        if not (delta[i] >= 0.0 and delta[i] < math.inf):
            return INVALID_INPUT
        total += delta[i]
    if total == 0.0:
        return NO_INFORMATION
    # the factor is saved first: if a pivot overflows it is restored (UNRESOLVED)
    off = 4 * n + 2 * n * n + 1
    for i in range(n):
        for j in range(n):
            work[off + i * n + j] = ud[i, j]
    e = work[0:n]
    z = work[n:2 * n]
    scratch = work[2 * n:3 * n]
    ok_a = True
    if method == MIN_TRACE:
        tr = ud_trace(ud)
        st = math.sqrt(tr)
        scale = (st + total) / st
        for j in range(n):
            ud[j, j] *= scale
        for i in range(n):
            if delta[i] > 0.0:
                for j in range(n):
                    e[j] = 0.0
                e[i] = 1.0
                ud_rank_one_add(ud, (st + total) * delta[i], e, scratch)
    else:
        for i in range(n):
            di = delta[i]
            if di == 0.0:
                continue
            a = di * di * _inverse_diagonal_entry(ud, i, z)
            if not a < math.inf:
                ok_a = False  # the segment dwarfs the set beyond float64: restored below
                break
            if not a > 0.0:
                a = 1e-300  # a segment negligible against the set (a underflowed): p ~ sqrt(n / a)
            if n == 1:
                p = 1.0 / math.sqrt(a)
            else:
                p = ((n - 1) * a + math.sqrt((n - 1) * (n - 1) * a * a + 4.0 * n * a)) / (2.0 * a)
            grow = 1.0 + 1.0 / p
            for j in range(n):
                ud[j, j] *= grow
            for j in range(n):
                e[j] = 0.0
            e[i] = 1.0
            ud_rank_one_add(ud, (1.0 + p) * di * di, e, scratch)
    ok = ok_a
    for j in range(n):
        ud[j, j] *= 1.0 + inflation
        if not ud[j, j] < math.inf:
            ok = False
    if not ok:
        for i in range(n):
            for j in range(n):
                ud[i, j] = work[off + i * n + j]
        return UNRESOLVED
    return UPDATED


# ---------------------------------------------------------------------------
# Drift: the ellipsoid's outer bound of its Minkowski sum with an ellipsoid.

_JACOBI_SWEEPS = 60
# columns count as orthogonal below this cosine: the singular values are then exact to about
# its square, relatively (they only choose the weight, which any value keeps sound)
_JACOBI_TOL = 1e-9


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def minkowski_min_volume_weight(sigma):
    r"""Weight :math:`p` of the minimal-volume outer ellipsoid of :math:`E(c, Q) \oplus E(0, W)`.

    In the family :math:`Q(p) = (1 + 1/p)Q + (1 + p)W`, :math:`p > 0`, the
    volume is minimal at the unique positive root of

    .. math:: \sum_i \frac{1}{p + \nu_i} = \frac{n}{p(p+1)},

    with :math:`\nu_i = \sigma_i^2` the eigenvalues of :math:`W^{-1}Q` (the
    size of :math:`Q` relative to :math:`W`). The left side times
    :math:`p(p+1)`, :math:`h(p) = \sum_i p(p+1)/(p+\nu_i)`, increases strictly
    with :math:`p` and is decreasing in every :math:`\nu_i`; with all
    :math:`\nu_i = \nu` the root is :math:`\sqrt\nu`, so the root lies in
    :math:`[\sigma_{\min}, \sigma_{\max}]`. It is found by Newton's method
    safeguarded by that bracket (a bisection step on :math:`\log p` whenever
    Newton would leave it), to a relative :math:`10^{-13}`, with every
    term evaluated as :math:`(p/\sigma_i)((p+1)/\sigma_i)/(1 + (p/\sigma_i)/\sigma_i)`
    so that no :math:`\nu_i` is formed (no overflow for :math:`\sigma_i` up to
    the float64 limit).

    Parameters
    ----------
    sigma : float64 array (n,)
        :math:`\sigma_i = \sqrt{\nu_i} > 0`, finite.

    Returns
    -------
    float
        The weight :math:`p`, or ``nan`` when a :math:`\sigma_i` is not
        positive and finite.
    """
    n = sigma.shape[0]
    lo = math.inf
    hi = 0.0
    for i in range(n):
        s = sigma[i]
        if not (s > 0.0 and s < math.inf):
            return math.nan
        lo = min(lo, s)
        hi = max(hi, s)
    if not hi > lo:
        return lo
    # safeguarded Newton on h(p) - n in the bracket (a bisection step on log p whenever
    # Newton would leave it or stalls); h'(p) = sum (p^2 + 2 p nu + nu) / (p + nu)^2, all
    # terms scaled by nu^2 (no nu is formed)
    p = lo * math.sqrt(hi / lo)
    for _ in range(200):
        h = 0.0
        dh = 0.0
        for i in range(n):
            s = sigma[i]
            r = p / s
            rs = r / s  # p / nu
            q = 1.0 + rs  # (p + nu) / nu
            h += r * ((p + 1.0) / s) / q
            dh += (rs * rs + 2.0 * rs + (1.0 / s) / s) / (q * q)
        f = h - n
        if f < 0.0:
            lo = p
        else:
            hi = p
        if f == 0.0 or hi <= lo * (1.0 + 4.0 * _UNIT_ROUNDOFF):
            break
        step = f / dh
        new = p - step
        if not (new > lo and new < hi) or abs(step) > 0.5 * (hi - lo):
            new = lo * math.sqrt(hi / lo)  # bisection on log p
        if abs(new - p) <= 1e-13 * p:
            p = new
            break
        p = new
    return p


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_relative_singular_values(ud, w_ud, sigma, work):
    r"""Square roots :math:`\sigma_i` of the eigenvalues of :math:`W^{-1}Q`, from the two factors.

    With :math:`Q = U D U^T` and :math:`W = U_W D_W U_W^T`, the matrix
    :math:`B = D_W^{-1/2} U_W^{-1} U D^{1/2}` has :math:`B B^T =
    D_W^{-1/2}U_W^{-1} Q U_W^{-T} D_W^{-1/2}`, similar to :math:`W^{-1}Q`; its
    singular values are the :math:`\sigma_i`. :math:`B` is formed by back
    substitution (:math:`O(n^3)`) and its singular values are found by
    one-sided (Hestenes) Jacobi rotations on its columns, after scaling it by
    its largest entry (no overflow); :math:`O(n^3)` per sweep, a few sweeps.

    Parameters
    ----------
    ud, w_ud : float64 arrays (n, n)
        The factors of :math:`Q` and :math:`W` (read only).
    sigma : float64 array (n,)
        Receives the :math:`\sigma_i` (unordered).
    work : float64 array
        Scratch of at least ``n * n`` entries (must not alias the factors).

    Returns
    -------
    bool
        False when a pivot of ``w_ud`` is not positive and finite, or
        :math:`B` is not finite (then ``sigma`` is unspecified).
    """
    n = ud.shape[0]
    # B, row major in work[0:n*n]: X = U_W^{-1} U (unit upper triangular), then scaled
    for j in range(n):
        for i in range(n - 1, -1, -1):
            if i > j:
                x = 0.0
            elif i == j:
                x = 1.0
            else:
                x = ud[i, j]
                for k in range(i + 1, j + 1):
                    x -= w_ud[i, k] * work[k * n + j]
            work[i * n + j] = x
    big = 0.0
    for j in range(n):
        sigma[j] = math.sqrt(ud[j, j])  # D^{1/2}, for the columns
    for i in range(n):
        dw = w_ud[i, i]
        if not (dw > 0.0 and dw < math.inf):
            return False
        ri = 1.0 / math.sqrt(dw)
        for j in range(i, n):
            v = work[i * n + j] * sigma[j] * ri
            work[i * n + j] = v
            big = max(big, abs(v))
    if not (big > 0.0 and big < math.inf):
        return False
    inv_big = 1.0 / big
    for i in range(n * n):
        work[i] *= inv_big
    # one-sided Jacobi: rotate pairs of columns until they are orthogonal. The squared
    # column norms (in sigma) are recomputed at each sweep and updated by each rotation
    # (a' = a - t g, b' = b + t g).
    for _ in range(_JACOBI_SWEEPS):
        for j in range(n):
            s2 = 0.0
            for i in range(n):
                s2 += work[i * n + j] * work[i * n + j]
            sigma[j] = s2
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = sigma[p]
                beta = sigma[q]
                gamma = 0.0
                for i in range(n):
                    gamma += work[i * n + p] * work[i * n + q]
                if gamma == 0.0 or abs(gamma) <= _JACOBI_TOL * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                if abs(zeta) > 1e150:
                    t = 0.5 / zeta
                else:
                    t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(n):
                    bp = work[i * n + p]
                    bq = work[i * n + q]
                    work[i * n + p] = c * bp - s * bq
                    work[i * n + q] = s * bp + c * bq
                sigma[p] = max(alpha - t * gamma, 0.0)
                sigma[q] = beta + t * gamma
        if not rotated:
            break
    for j in range(n):
        s2 = 0.0
        for i in range(n):
            s2 += work[i * n + j] * work[i * n + j]
        sigma[j] = math.sqrt(s2) * big
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_predict_ellipsoid(ud, w_ud, method, inflation, work):
    r"""Replace the ellipsoid :math:`E(c, Q)` by an outer bound of :math:`E \oplus \{d : d^T W^{-1} d \le 1\}`.

    The drift step of a time-varying parameter with an ellipsoidal bound on
    its change, :math:`\theta_{k+1} - \theta_k \in E(0, W)`. The support
    function of the sum is :math:`h(u) = \sqrt{u^TQu} + \sqrt{u^TWu}`, and
    :math:`(a + b)^2 \le (1 + 1/p)a^2 + (1 + p)b^2` for every :math:`p > 0`
    (Cauchy-Schwarz, equality at :math:`b/a = 1/p`) shows that

    .. math:: Q(p) = (1 + 1/p)\,Q + (1 + p)\,W

    contains the sum for every :math:`p > 0`, and touches it along the
    directions where :math:`\sqrt{u^TWu}/\sqrt{u^TQu} = 1/p` (Kurzhanski and
    Valyi, 1997; Maksarov and Norton, 1996). The weight:

    * :data:`MIN_TRACE`: :math:`p = \sqrt{\operatorname{tr}Q/\operatorname{tr}W}`,
      the minimiser of :math:`\operatorname{tr}Q(p) = (1+1/p)\operatorname{tr}Q + (1+p)\operatorname{tr}W`;
    * :data:`MIN_VOLUME` and :data:`DASGUPTA_HUANG`: the minimiser of
      :math:`\log\det Q(p) = \log\det Q + n\log(1+p) - n\log p + \sum_i\log(1 + p/\nu_i)`,
      the root of :math:`\sum_i 1/(p + \nu_i) = n/(p(p+1))` with :math:`\nu_i`
      the eigenvalues of :math:`W^{-1}Q` (:func:`minkowski_min_volume_weight`,
      :func:`ud_relative_singular_values`). This costs :math:`O(n^3)` per call
      (the eigenvalues), against :math:`O(n^2)` for the other steps.

    On the factor: the pivots of :math:`Q` are multiplied by :math:`1 + 1/p`,
    then each column :math:`u_k` of :math:`W`'s factor (:math:`W = \sum_k d_{W,k} u_k u_k^T`)
    is added by an Agee-Turner rank-one update (:func:`ud_rank_one_add`) with
    weight :math:`(1 + p)d_{W,k}`: the factor stays valid. The pivots are then
    multiplied by ``1 + inflation``. In one dimension the result is the exact
    interval, :math:`(\sqrt Q + \sqrt W)^2`.

    Parameters
    ----------
    ud : float64 array (n, n)
        The factor of :math:`Q`, updated in place (the centre does not move).
    w_ud : float64 array (n, n)
        The factor of :math:`W` (from :func:`ud_from_shape`; read only).
    method : int
        Method code (see above).
    inflation : float
        Relative safety inflation of the new shape.
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries (must not alias ``ud``).

    Returns
    -------
    int
        :data:`UPDATED`; :data:`INVALID_INPUT` (a pivot of ``w_ud`` that is not
        positive and finite); :data:`UNRESOLVED` (a pivot would overflow, or
        the weight cannot be formed). The factor is unchanged unless
        :data:`UPDATED`.
    """
    n = ud.shape[0]
    for k in range(n):
        dw = w_ud[k, k]
        if not (dw > 0.0 and dw < math.inf):
            return INVALID_INPUT
    sigma = work[n:2 * n]
    if method == MIN_TRACE:
        tq = ud_trace(ud)
        tw = ud_trace(w_ud)
        p = math.sqrt(tq) / math.sqrt(tw)
    else:
        boff = 4 * n + n * n + 1  # n * n entries, free during a drift step (see workspace)
        if not ud_relative_singular_values(ud, w_ud, sigma, work[boff:boff + n * n]):
            return UNRESOLVED
        p = minkowski_min_volume_weight(sigma)
    if not (p > 0.0 and p < math.inf):
        return UNRESOLVED
    # the factor is saved first: if a pivot overflows it is restored (UNRESOLVED)
    off = 4 * n + 2 * n * n + 1
    for i in range(n):
        for j in range(n):
            work[off + i * n + j] = ud[i, j]
    e = work[0:n]
    scratch = work[2 * n:3 * n]
    grow = 1.0 + 1.0 / p
    for j in range(n):
        ud[j, j] *= grow
    wgt = 1.0 + p
    for k in range(n):
        for i in range(n):
            e[i] = w_ud[i, k] if i < k else (1.0 if i == k else 0.0)
        ud_rank_one_add(ud, wgt * w_ud[k, k], e, scratch)
    ok = True
    for j in range(n):
        ud[j, j] *= 1.0 + inflation
        if not (ud[j, j] < math.inf):
            ok = False
    if not ok:
        for i in range(n):
            for j in range(n):
                ud[i, j] = work[off + i * n + j]
        return UNRESOLVED
    return UPDATED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_update_rows_drift(center, ud, aux, Phi, y, bounds, delta, rows_per_sample, phase, method, tighten,
                         inflation, stop_on_inconsistent, rollback, statuses, work):
    """:func:`ud_update_rows` with a drift step before each sample.

    Row ``i`` starts a sample when ``(i + phase) % rows_per_sample == 0``: before each,
    :func:`ud_predict_box` grows the ellipsoid by the drift box ``delta`` (the
    parameter may have moved by up to ``delta`` since the previous sample). The other
    arguments and the return value are those of :func:`ud_update_rows`; with
    ``rollback`` the drift steps are undone too. A drift step that would leave
    the float64 range stops the loop at that row with :data:`UNRESOLVED` in
    ``statuses`` and the state of entry restored.

    Parameters
    ----------
    center, ud, aux, Phi, y, bounds, method, tighten, inflation, stop_on_inconsistent, rollback, statuses
        As in :func:`ud_update_rows`.
    delta : float64 array (n,)
        Half-widths of the drift box per sample (``>= 0``).
    rows_per_sample : int
        Rows of ``Phi`` per sample (``>= 1``).
    phase : int
        Position of row 0 in its sample (0: it starts one).
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.
    """
    return _rows_drift(center, ud, aux, Phi, y, bounds, delta, ud, False, rows_per_sample, phase, method, tighten,
                       inflation, stop_on_inconsistent, rollback, statuses, work)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def ud_update_rows_drift_ellipsoid(center, ud, aux, Phi, y, bounds, w_ud, rows_per_sample, phase, method, tighten,
                                   inflation, stop_on_inconsistent, rollback, statuses, work):
    """:func:`ud_update_rows_drift` with an ellipsoidal drift bound :math:`\\{d : d^T W^{-1} d \\le 1\\}`.

    Before each sample :func:`ud_predict_ellipsoid` grows the ellipsoid by the drift
    ellipsoid, given by its factor ``w_ud`` (:func:`ud_from_shape` of :math:`W`). The
    other arguments and the return value are those of :func:`ud_update_rows_drift`;
    a pivot of ``w_ud`` that is not positive and finite gives :data:`INVALID_INPUT`
    in ``statuses[0]`` (return 0) with nothing applied. An empty batch returns -1
    at once (no status to write).

    Parameters
    ----------
    center, ud, aux, Phi, y, bounds, rows_per_sample, phase, method, tighten, inflation
        As in :func:`ud_update_rows_drift`.
    stop_on_inconsistent, rollback, statuses, work
        As in :func:`ud_update_rows_drift`.
    w_ud : float64 array (n, n)
        The factor of the drift ellipsoid's shape :math:`W` (read only).
    """
    return _rows_drift(center, ud, aux, Phi, y, bounds, center, w_ud, True, rows_per_sample, phase, method, tighten,
                       inflation, stop_on_inconsistent, rollback, statuses, work)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _rows_drift(center, ud, aux, Phi, y, bounds, delta, w_ud, ellipsoidal, rows_per_sample, phase, method, tighten,
                inflation, stop_on_inconsistent, rollback, statuses, work):
    # the loop of ud_update_rows_drift (a box ``delta``) and ud_update_rows_drift_ellipsoid (``w_ud``)
    n = center.shape[0]
    m = Phi.shape[0]
    if m == 0:
        return -1  # no row: nothing to do (and no status to write)
    bad = _check_rows(Phi, y, bounds, statuses)
    if bad >= 0:
        return bad
    for j in range(n):
        if ellipsoidal:
            ok = w_ud[j, j] > 0.0 and w_ud[j, j] < math.inf
        else:
            ok = delta[j] >= 0.0 and delta[j] < math.inf
        if not ok:
            statuses[0] = INVALID_INPUT
            return 0
    _save_state(center, ud, aux, work)  # always: a drift step that fails restores it
    for i in range(m):
        st = UPDATED
        if (i + phase) % rows_per_sample == 0:
            if ellipsoidal:
                st = ud_predict_ellipsoid(ud, w_ud, method, inflation, work)
            else:
                st = ud_predict_box(ud, delta, method, inflation, work)
        if st == UNRESOLVED:
            stop = True  # the grown set does not fit float64: nothing of this call is kept
        else:
            st = ud_update(center, ud, aux, Phi[i], y[i], bounds[i], method, tighten, inflation, work)
            stop = st == INCONSISTENT and stop_on_inconsistent
        statuses[i] = st
        if stop:
            if rollback or st == UNRESOLVED:
                _restore_state(center, ud, aux, work)
            return i
    return -1


# ---------------------------------------------------------------------------
# The same update for a caller who keeps the shape P itself (the state layout of
# earlier releases): P is factored, updated and multiplied back, O(n^3) per call.


@numba.njit(cache=True, error_model="numpy")
def ellipsoid_update(center, shape, aux, phi, y, bound, method, tighten, inflation, work):
    """:func:`ud_update` for a state kept as the shape matrix :math:`P` itself.

    ``shape`` is factored (:func:`ud_from_shape`), updated and written back
    (:func:`shape_from_ud`): O(n^3) per call instead of O(n^2), and the
    written-back ``shape`` carries the rounding margin of
    :func:`shape_from_ud`, so a long run of calls loses what the factor
    would keep. For long runs keep the factor and call :func:`ud_update`.
    Returns the status of :func:`ud_update` (:data:`INVALID_INPUT` also when
    ``shape`` is not positive definite).

    Parameters
    ----------
    center, aux, phi, y, bound, method, tighten, inflation
        As in :func:`ud_update`.
    shape : float64 array (n, n)
        The symmetric positive definite :math:`P`, updated in place.
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.
    """
    n = center.shape[0]
    off = 4 * n + n * n + 1  # the workspace's last n*n entries hold the factor
    ud = work[off:off + n * n].reshape((n, n))
    if ud_from_shape(shape, ud) != UPDATED:
        return INVALID_INPUT
    st = ud_update(center, ud, aux, phi, y, bound, method, tighten, inflation, work)
    if st == UPDATED:
        shape_from_ud(ud, shape)
    return st


@numba.njit(cache=True, error_model="numpy")
def ellipsoid_update_rows(center, shape, aux, Phi, y, bounds, method, tighten, inflation,
                          stop_on_inconsistent, rollback, statuses, work):
    """:func:`ud_update_rows` for a state kept as the shape matrix :math:`P` itself.

    ``shape`` is factored once, all rows are applied to the factor, and the
    result is written back (O(n^3) once per call). Same arguments and return
    value as :func:`ud_update_rows`; :data:`INVALID_INPUT` in ``statuses[0]``
    (and a return value of 0) when ``shape`` is not positive definite and the batch
    is not empty (an empty batch returns -1 at once).

    Parameters
    ----------
    center, aux, Phi, y, bounds, method, tighten, inflation, stop_on_inconsistent, rollback, statuses
        As in :func:`ud_update_rows`.
    shape : float64 array (n, n)
        The symmetric positive definite :math:`P`, updated in place.
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.
    """
    n = center.shape[0]
    off = 4 * n + n * n + 1  # the workspace's last n*n entries hold the factor
    ud = work[off:off + n * n].reshape((n, n))
    if Phi.shape[0] == 0:
        return -1  # no row: nothing to do (and no status to write)
    if ud_from_shape(shape, ud) != UPDATED:
        statuses[0] = INVALID_INPUT
        return 0
    stop = ud_update_rows(center, ud, aux, Phi, y, bounds, method, tighten, inflation,
                          stop_on_inconsistent, rollback, statuses, work)
    if stop >= 0 and (statuses[stop] == INVALID_INPUT or rollback):
        return stop  # nothing kept: the caller's shape stays bit for bit as it was
    shape_from_ud(ud, shape)
    return stop


# ---------------------------------------------------------------------------
# Packed entry points for the estimator classes. The state is one array
# [center (n) | ud (n*n) | aux (1) | counts (N_COUNTS) | workspace], so that a
# call from Python unboxes few arrays (about 70 ns each), and the strips are
# counted by outcome here rather than in Python. The user's arrays may have
# any strides (layout "A"), so the caller needs to check only their type,
# dtype and number of dimensions; lengths are checked here (BAD_SHAPE).

#: Number of status counters kept in the packed state (one per status code).
N_COUNTS = 6
_BAD_SHAPE = -2


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _unpack(state, n):
    m = n + n * n
    return (state[0:n], state[n:m].reshape((n, n)), state[m:m + 1],
            state[m + 1:m + 1 + N_COUNTS], state[m + 1 + N_COUNTS:])


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _rows_fit(Phi, y, bounds, statuses, n):
    # the lengths of a batch agree (checked here, so that the caller checks only types)
    m = Phi.shape[0]
    return Phi.shape[1] == n and y.shape[0] == m and bounds.shape[0] == m and statuses.shape[0] == m


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _count_kept(counts, statuses, stop, restored):
    # Count what was kept: all rows; or, at a stop, the rows before it -- none once the
    # state was restored, and none when the stop is a rejected batch (INVALID_INPUT:
    # every row is checked before the first update, so the statuses before the stop
    # were never written). Only entries the rows kernel wrote are read, and a status is
    # used as an index only after its range is checked.
    m = statuses.shape[0]
    if stop < 0:
        last = m
    elif stop >= m or restored or statuses[stop] == INVALID_INPUT:
        last = 0
    else:
        last = stop
    for i in range(last):
        s = statuses[i]
        if s >= 0 and s < N_COUNTS:
            counts[s] += 1.0


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _stopped_restored(statuses, stop, rollback):
    # a drift loop's stop restored the state of entry (rollback, or a drift step beyond float64)
    if stop < 0 or stop >= statuses.shape[0]:
        return False
    return rollback or statuses[stop] == UNRESOLVED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _packed_update(state, phi, y, bound, n, method, tighten, inflation):
    if phi.shape[0] != n:
        return _BAD_SHAPE
    center, ud, aux, counts, work = _unpack(state, n)
    st = ud_update(center, ud, aux, phi, y, bound, method, tighten, inflation, work)
    if st != INCONSISTENT and st != INVALID_INPUT:  # those two are settled by the caller
        counts[st] += 1.0
    return st


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _packed_update_rows(state, Phi, y, bounds, statuses, n, method, tighten, inflation,
                        stop_on_inconsistent, rollback):
    if not _rows_fit(Phi, y, bounds, statuses, n):
        return _BAD_SHAPE
    center, ud, aux, counts, work = _unpack(state, n)
    stop = ud_update_rows(center, ud, aux, Phi, y, bounds, method, tighten, inflation,
                          stop_on_inconsistent, rollback, statuses, work)
    _count_kept(counts, statuses, stop, stop >= 0 and rollback)
    return stop


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _packed_update_rows_drift(state, Phi, y, bounds, statuses, delta, rows_per_sample, phase, n, method,
                              tighten, inflation, stop_on_inconsistent, rollback):
    if not _rows_fit(Phi, y, bounds, statuses, n):
        return _BAD_SHAPE
    center, ud, aux, counts, work = _unpack(state, n)
    stop = ud_update_rows_drift(center, ud, aux, Phi, y, bounds, delta, rows_per_sample, phase, method,
                                tighten, inflation, stop_on_inconsistent, rollback, statuses, work)
    _count_kept(counts, statuses, stop, _stopped_restored(statuses, stop, rollback))
    return stop


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _packed_predict(state, delta, n, method, inflation):
    if delta.shape[0] != n:
        return _BAD_SHAPE
    center, ud, aux, counts, work = _unpack(state, n)
    return ud_predict_box(ud, delta, method, inflation, work)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _packed_update_rows_drift_ellipsoid(state, Phi, y, bounds, statuses, w_ud, rows_per_sample, phase, n, method,
                                        tighten, inflation, stop_on_inconsistent, rollback):
    if not _rows_fit(Phi, y, bounds, statuses, n) or w_ud.shape[0] != n or w_ud.shape[1] != n:
        return _BAD_SHAPE
    center, ud, aux, counts, work = _unpack(state, n)
    stop = ud_update_rows_drift_ellipsoid(center, ud, aux, Phi, y, bounds, w_ud, rows_per_sample, phase, method,
                                          tighten, inflation, stop_on_inconsistent, rollback, statuses, work)
    _count_kept(counts, statuses, stop, _stopped_restored(statuses, stop, rollback))
    return stop


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _packed_predict_ellipsoid(state, w_ud, n, method, inflation):
    if w_ud.shape[0] != n or w_ud.shape[1] != n:
        return _BAD_SHAPE
    center, ud, aux, counts, work = _unpack(state, n)
    return ud_predict_ellipsoid(ud, w_ud, method, inflation, work)
