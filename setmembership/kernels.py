"""Numba kernels of the recursive ellipsoid estimators.

These are the functions that do the work behind
:class:`setmembership.EllipsoidEstimator`; they are public so that an estimator
can live inside a user's own ``@numba.njit`` loop with no Python in between::

    import numba
    from setmembership import kernels

    @numba.njit
    def run(center, shape, aux, Phi, y, bound, work):
        for k in range(Phi.shape[0]):
            status = kernels.ellipsoid_update(center, shape, aux, Phi[k], y[k], bound,
                                              kernels.MIN_VOLUME, True, 1e-10, work)
            if status == kernels.INCONSISTENT:
                return k
        return -1

Conventions (numba-stats style): explicit loops, no allocation, no exceptions.
Every kernel returns an integer status code and modifies the state arrays in
place *only* when it returns :data:`UPDATED`; on any other code the state is
exactly as it was. Inputs must be C-contiguous float64 arrays (the public
wrappers convert them once).

The ellipsoid is :math:`E = \\{\\theta : (\\theta-c)^T P^{-1} (\\theta-c) \\le 1\\}`
with ``center`` :math:`c` and ``shape`` :math:`P`; a strip is
:math:`S = \\{\\theta : |y - \\varphi^T\\theta| \\le \\gamma\\}`.
"""

import math

import numba
import numpy as np

from . import config

__all__ = [
    "UPDATED",
    "NO_INFORMATION",
    "INCONSISTENT",
    "RESET",
    "INVALID_INPUT",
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
    "apply_weight",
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
    return 2 * n + n * n + 2


def workspace(n):
    """A fresh scratch array for the kernels (``n`` parameters).

    Layout: ``[0:n]`` holds :math:`P\\varphi`; the rest is the backup of the
    state used by :func:`ellipsoid_update_rows` to roll back.
    """
    return np.zeros(workspace_size(int(n)), dtype=np.float64)


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _trace_derivative_sign(rho, g, e, tau):
    # sign of d trace(P+)/d rho, up to a positive factor (see min_trace_weight)
    d = 1.0 + rho * g
    return (d * d - e) * (tau * d - rho) - (d * (1.0 + rho) - rho * e)


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True, _nrt=False)
def apply_weight(center, shape, pphi, g_abs, eps, bound, rho, inflation):
    """Apply one member of the Fogel-Huang family in place.

    .. math::

        c_+ = c + \\frac{\\rho\\,\\varepsilon}{\\gamma^2 + \\rho G} P\\varphi, \\qquad
        P_+ = (1+\\delta)\\, s^2 \\Big(P - \\frac{\\rho}{\\gamma^2+\\rho G}
              (P\\varphi)(P\\varphi)^T\\Big), \\qquad
        s^2 = 1 + \\rho - \\frac{\\rho\\,\\varepsilon^2}{\\gamma^2 + \\rho G}

    (``rho = inf`` gives the limit, used for ``n == 1``; :math:`\\delta` is the
    safety inflation). ``pphi`` holds :math:`P\\varphi`, ``g_abs`` is
    :math:`G = \\varphi^T P \\varphi`. Only the upper triangle is computed and
    mirrored, so the result is exactly symmetric. Returns ``s2`` (the scale),
    or a non-positive number without touching the state when the update would
    not be safely positive definite.

    Parameters
    ----------
    center : float64 array (n,)
        Centre :math:`c`, updated in place.
    shape : float64 array (n, n)
        Shape :math:`P`, updated in place.
    pphi : float64 array (n,)
        :math:`P\\varphi`.
    g_abs : float
        :math:`G = \\varphi^T P\\varphi`.
    eps, bound : float
        Prediction error :math:`\\varepsilon` and half-width :math:`\\gamma` of the
        (tightened) strip.
    rho : float
        Weight :math:`\\rho \\ge 0` (``inf`` allowed for ``n == 1``).
    inflation : float
        Safety inflation :math:`\\delta`.
    """
    n = center.shape[0]
    bound2 = bound * bound
    if rho == math.inf:
        # the limit rho -> inf exists only for n == 1: the exact interval
        if n != 1:
            return -1.0
        scale = bound2 / g_abs * (1.0 + inflation)
        center[0] += eps * pphi[0] / g_abs
        shape[0, 0] = shape[0, 0] * scale
        return scale
    denom = bound2 + rho * g_abs
    k = rho / denom
    s2 = 1.0 + rho - rho * eps * eps / denom
    if not (s2 > 0.0 and s2 < math.inf and k >= 0.0):
        return -1.0
    # positive definiteness of the new diagonal, checked before writing anything
    for i in range(n):
        if not shape[i, i] - k * pphi[i] * pphi[i] > 0.0:
            return -1.0
    step = k * eps
    for i in range(n):
        center[i] += step * pphi[i]
    factor = s2 * (1.0 + inflation)
    for i in range(n):
        ki = k * pphi[i]
        for j in range(i, n):
            v = factor * (shape[i, j] - ki * pphi[j])
            shape[i, j] = v
            shape[j, i] = v
    return s2


@numba.njit(cache=True, _nrt=False)
def _trace_and_pphi2(shape, pphi, n):
    # trace(P) and ||P phi||^2 (pphi holds P phi), for the min-trace weight and the DH safeguard
    trace = 0.0
    pphi2 = 0.0
    for i in range(n):
        trace += shape[i, i]
        pphi2 += pphi[i] * pphi[i]
    return trace, pphi2


@numba.njit(cache=True, _nrt=False)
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


@numba.njit(cache=True, _nrt=False)
def ellipsoid_update(center, shape, aux, phi, y, bound, method, tighten, inflation, work):
    """Intersect the ellipsoid with one strip and replace it by an outer bound.

    Parameters
    ----------
    center : float64 array (n,)
        Centre :math:`c`, updated in place.
    shape : float64 array (n, n)
        Shape :math:`P` (symmetric positive definite), updated in place.
    aux : float64 array (1,)
        Dasgupta-Huang scale :math:`\\sigma^2` (start at 1.0; unused by the
        other methods).
    phi : float64 array (n,)
        Regressor :math:`\\varphi`.
    y, bound : float
        Measurement and its noise bound :math:`\\gamma > 0`. The bound is
        widened by ``ROUNDING_GUARD * (n+2) * u * (|y| + sum_j |phi_j c_j|)``
        (``u`` the unit roundoff), a bound on the rounding error of
        :math:`\\varepsilon`, so that no cut is decided by rounding.
    method : int
        :data:`MIN_VOLUME`, :data:`MIN_TRACE` or :data:`DASGUPTA_HUANG`.
    tighten : bool
        Clip the strip to the ellipsoid's extent first (:func:`tighten_strip`).
        With it the min-volume update is the smallest ellipsoid containing
        :math:`E \\cap S`.
    inflation : float
        Relative safety inflation :math:`\\delta` of the new shape.
    work : float64 array
        Scratch, at least :func:`workspace_size` long.

    Returns
    -------
    int
        :data:`UPDATED`, :data:`NO_INFORMATION` (state unchanged),
        :data:`INCONSISTENT` (:math:`|\\varepsilon| > \\gamma + \\sqrt{G}`: the
        strip misses the ellipsoid; state unchanged) or :data:`INVALID_INPUT`
        (non-finite ``phi``/``y``, non-positive or non-finite ``bound``; state
        unchanged).
    """
    n = center.shape[0]
    if not (bound > 0.0 and bound < math.inf) or not (abs(y) < math.inf):
        return INVALID_INPUT
    for j in range(n):
        if not abs(phi[j]) < math.inf:
            return INVALID_INPUT
    # prediction error, and a bound on its rounding error: the strip is widened by
    # it so that a cut is never decided by rounding (an ellipsoid narrower than
    # this along phi gets NO_INFORMATION instead of a cut through the truth)
    eps = y
    mag = abs(y)
    for j in range(n):
        eps -= phi[j] * center[j]
        mag += abs(phi[j] * center[j])
    bound = bound + _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF * mag
    # P phi and G = phi' P phi, with a bound on the rounding error of G
    g_abs = 0.0
    g_mag = 0.0
    phi_mag = 0.0
    for i in range(n):
        s = 0.0
        sa = 0.0
        for j in range(n):
            t = shape[i, j] * phi[j]
            s += t
            sa += abs(t)
        work[i] = s
        g_abs += phi[i] * s
        g_mag += abs(phi[i]) * sa
        phi_mag += abs(phi[i])
    if phi_mag == 0.0:
        # phi = 0: the strip is everything or nothing
        if abs(eps) <= bound:
            return NO_INFORMATION
        return INCONSISTENT
    g_err = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF * g_mag
    if abs(eps) > bound + math.sqrt(max(g_abs, 0.0) + g_err):
        return INCONSISTENT
    if not g_abs > 4.0 * g_err:
        # the ellipsoid is flat along phi to within rounding: a cut would be
        # decided by rounding noise, so the (sound) ellipsoid is kept as it is
        return NO_INFORMATION
    sqrt_g = math.sqrt(g_abs)
    if tighten:
        eps, bound, empty = tighten_strip(eps, bound, sqrt_g)
    bound2 = bound * bound
    g = g_abs / bound2
    e = eps * eps / bound2
    if method == MIN_VOLUME:
        rho = min_volume_weight(n, g, e)
    elif method == MIN_TRACE and n == 1:
        rho = min_volume_weight(n, g, e)  # in one dimension trace = volume: the exact interval
    elif method == MIN_TRACE:
        trace, pphi2 = _trace_and_pphi2(shape, work, n)
        rho = min_trace_weight(g, e, bound2 * trace / pphi2)
        if rho == math.inf and n != 1:
            return NO_INFORMATION
    else:
        sigma2 = aux[0]
        lam = dasgupta_huang_weight(g_abs / sigma2, eps * eps, bound2, sigma2, _DH_MAX_WEIGHT)
        rho = lam * bound2 / ((1.0 - lam) * sigma2)
        if rho > 0.0:
            # Safeguard: the DH weight minimises the scale sigma^2, not the set. With
            # sigma^2 near gamma^2 it takes lambda -> alpha and stretches the ellipsoid
            # by s2 ~ 1/(1-alpha) across phi at every step, so that directions the data
            # do not excite grow without bound (until the shape is numerically
            # singular). A step that would increase the volume or the trace (the sum
            # of squared semi-axes) is skipped: the old, sound set is kept.
            denom = bound2 + rho * g_abs
            k_dh = rho / denom
            s2_dh = 1.0 + rho - rho * eps * eps / denom
            trace, pphi2 = _trace_and_pphi2(shape, work, n)
            if not (s2_dh > 0.0 and n * math.log(s2_dh) + math.log(bound2 / denom) < 0.0
                    and s2_dh * (trace - k_dh * pphi2) <= trace):
                return NO_INFORMATION
    if not rho > 0.0:
        return NO_INFORMATION
    s2 = apply_weight(center, shape, work, g_abs, eps, bound, rho, inflation)
    if not s2 > 0.0:
        return NO_INFORMATION
    if method == DASGUPTA_HUANG:
        aux[0] = aux[0] * s2 / (1.0 + rho * aux[0] / bound2)
    return UPDATED


@numba.njit(cache=True, _nrt=False)
def ellipsoid_update_rows(center, shape, aux, Phi, y, bounds, method, tighten, inflation,
                          stop_on_inconsistent, rollback, statuses, work):
    """Apply :func:`ellipsoid_update` to each row of ``Phi`` in turn.

    Every row is checked for finiteness and a positive bound *before* any
    update, so invalid input leaves the state untouched. With
    ``stop_on_inconsistent`` the loop stops at the first inconsistent row;
    with ``rollback`` the state is then restored to what it was on entry.

    Parameters
    ----------
    center, shape, aux : float64 arrays
        State, as in :func:`ellipsoid_update` (updated in place).
    Phi : float64 array (m, n)
        One regressor per row.
    y, bounds : float64 arrays (m,)
        Measurements and noise bounds.
    method, tighten, inflation
        As in :func:`ellipsoid_update`.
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
        or :data:`INCONSISTENT`). ``statuses`` receives one code per row.
    """
    n = center.shape[0]
    m = Phi.shape[0]
    for i in range(m):
        b = bounds[i]
        if not (b > 0.0 and b < math.inf) or not (abs(y[i]) < math.inf):
            statuses[i] = INVALID_INPUT
            return i
        for j in range(n):
            if not abs(Phi[i, j]) < math.inf:
                statuses[i] = INVALID_INPUT
                return i
    off = 2 * n
    if rollback:
        for i in range(n):
            work[n + i] = center[i]
            for j in range(n):
                work[off + i * n + j] = shape[i, j]
        work[off + n * n] = aux[0]
    for i in range(m):
        st = ellipsoid_update(center, shape, aux, Phi[i], y[i], bounds[i], method, tighten,
                              inflation, work)
        statuses[i] = st
        if st == INCONSISTENT and stop_on_inconsistent:
            if rollback:
                for r in range(n):
                    center[r] = work[n + r]
                    for j in range(n):
                        shape[r, j] = work[off + r * n + j]
                aux[0] = work[off + n * n]
            return i
    return -1
