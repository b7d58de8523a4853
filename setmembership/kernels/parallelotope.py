r"""Numba kernels of the recursive parallelotope estimator (private).

The parallelotope is kept as the intersection of ``n`` strips,

.. math::

    \mathcal P = \{\theta : l_k \le r_k^\top\theta \le h_k,\ k = 1..n\},

whose normals :math:`r_k` (the rows of the nonsingular ``R``) are data
regressors (or the prior box's axes) stored exactly, with bounds
:math:`l_k < h_k`. ``M`` approximates :math:`R^{-1}` and is only a means of
computation: the set is what ``R``, ``l`` and ``h`` say, however inaccurate
``M`` is. With :math:`c = (l+h)/2` and :math:`w = (h-l)/2` the generator form
is :math:`\mathcal P = \{R^{-1}c + R^{-1}\operatorname{diag}(w)\,\xi : \|\xi\|_\infty \le 1\}`.

Extent along a regressor (:func:`par_extent`). For *any* vector
:math:`a` and :math:`\rho = \varphi - R^\top a`,
:math:`\varphi^\top\theta = a^\top R\theta + \rho^\top\theta`; with
:math:`a = M^\top\varphi` the first term ranges over
:math:`a^\top c \pm \sum_k |a_k| w_k` and the second is bounded by
:math:`|\rho|^\top H`, ``H`` a bound of :math:`|\theta|` over the set. Both
are widened by the rounding bounds of their evaluation, so the interval
returned contains :math:`\{\varphi^\top\theta : \theta \in \mathcal P\}`
in floating point too: every decision (no information, inconsistent, cut)
is taken on a certified interval.

Update (Vicino and Zappa, 1996; Chisci, Garulli and Zappa, 1996). A strip
that cuts is clipped to the set's extent, :math:`[l', h']`, half-width
:math:`\sigma`; replacing strip :math:`j` by it gives a parallelotope that
contains :math:`\mathcal P \cap S` (it drops one of the constraints), of volume

.. math:: \operatorname{vol}_+ = \operatorname{vol}\cdot \frac{\sigma}{|a_j|\,w_j},

so the best of the ``n + 1`` candidates (keep, or replace one strip) is the
:math:`j` of largest :math:`|a_j| w_j`, taken when :math:`\sigma < |a_j| w_j`.
:math:`R^{-1}` changes by a rank-one term (Sherman-Morrison):
column :math:`j` of ``M`` becomes :math:`m_j/a_j`, column :math:`k \ne j`
:math:`m_k - m_j a_k/a_j`: O(n^2). Every ``n`` updates ``M`` is formed again
from ``R`` (Gaussian elimination with partial pivoting, O(n^3)), so that it does not
drift.

Conventions as in :mod:`setmembership.kernels`: explicit loops, no
allocation, no exceptions, status codes; the state changes only on
``UPDATED``.
"""

import math

import numba

from .. import config
from . import ellipsoid as kernels
from .ellipsoid import (INCONSISTENT, INVALID_INPUT, NO_INFORMATION, UNRESOLVED, UPDATED, _check_rows, _count_kept,
                      _solve_in_place)

__all__ = ["workspace_size", "state_size", "par_extent", "par_update", "par_update_rows", "par_refresh", "par_center",
           "packed_center",
           "par_set_box", "par_predict", "par_predict_box", "par_predict_ellipsoid", "par_update_rows_drift",
           "DRIFT_BOX", "DRIFT_ELLIPSOID", "N_COUNTS"]

_ROUNDING_GUARD = config.ROUNDING_GUARD
_MIN_STRIP_RATIO = config.MIN_STRIP_RATIO
_DRIFT_MAX_BOUND = config.DRIFT_MAX_BOUND
_UNIT_ROUNDOFF = 2.0 ** -53
_TINY = 2.2250738585072014e-308
#: Number of status counters in the packed state.
N_COUNTS = kernels.N_COUNTS  # the same counters (kernels._count_kept fills them)
_BAD_SHAPE = -2
#: Drift kinds of :func:`par_predict`: a box ``[-delta, delta]``, an ellipsoid ``{d : d' W^-1 d <= 1}``.
DRIFT_BOX = 0
DRIFT_ELLIPSOID = 1


def workspace_size(n):
    """Scratch entries the kernels need for ``n`` parameters."""
    return 3 * n + 2 * n * n + 2


def state_size(n):
    """Length of the packed state ``[R | l | h | M | H | aux | counts | work]`` for ``n`` parameters."""
    return 2 * n * n + 3 * n + 1 + N_COUNTS + workspace_size(n)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _unpack(state, n):
    nn = n * n
    R = state[0:nn].reshape((n, n))
    lo = state[nn:nn + n]
    hi = state[nn + n:nn + 2 * n]
    M = state[nn + 2 * n:2 * nn + 2 * n].reshape((n, n))
    H = state[2 * nn + 2 * n:2 * nn + 3 * n]
    aux = state[2 * nn + 3 * n:2 * nn + 3 * n + 1]
    off = 2 * nn + 3 * n + 1
    counts = state[off:off + N_COUNTS]
    work = state[off + N_COUNTS:]
    return R, lo, hi, M, H, aux, counts, work


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_bound_abs(lo, hi, M, H):
    r"""``H``: a bound of :math:`|\theta_i|` over the set, :math:`2(|M c|_i + \sum_k |M_{ik}| w_k)`.

    The factor 2 covers the error of ``M`` (kept far below 1 by the refresh);
    ``H`` only scales the residual term of :func:`par_extent`, itself at the
    rounding level.
    """
    n = lo.shape[0]
    for i in range(n):
        p = 0.0
        s = 0.0
        for k in range(n):
            m = M[i, k]
            p += m * (0.5 * lo[k] + 0.5 * hi[k])
            s += abs(m) * (0.5 * hi[k] - 0.5 * lo[k])
        H[i] = 2.0 * (abs(p) + s) + _TINY


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_extent(R, lo, hi, M, H, phi, a):
    r"""Certified range of :math:`\varphi^\top\theta` over the parallelotope.

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state (rows, bounds, approximate inverse, bound of :math:`|\theta|`).
    phi : float64 array (n,)
        The direction.
    a : float64 array (n,)
        Receives :math:`a = M^\top\varphi`.

    Returns
    -------
    mid, half, err : float
        :math:`\varphi^\top\theta \in [\text{mid} - \text{half} - \text{err},
        \text{mid} + \text{half} + \text{err}]` for every point of the set,
        with ``mid`` :math:`= a^\top c`, ``half`` :math:`= \sum_k |a_k| w_k`
        and ``err`` the bound of the residual term and of the rounding.
    """
    n = lo.shape[0]
    guard = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF
    for k in range(n):
        s = 0.0
        for i in range(n):
            s += M[i, k] * phi[i]
        a[k] = s
    mid = 0.0
    half = 0.0
    mag = 0.0
    for k in range(n):
        c = 0.5 * lo[k] + 0.5 * hi[k]
        w = 0.5 * hi[k] - 0.5 * lo[k]
        mid += a[k] * c
        half += abs(a[k]) * w
        mag += abs(a[k]) * (abs(c) + w)
    # residual rho = phi - R' a, bounded with its own rounding
    res = 0.0
    for j in range(n):
        r = phi[j]
        ra = abs(phi[j])
        for k in range(n):
            t = R[k, j] * a[k]
            r -= t
            ra += abs(t)
        res += (abs(r) + guard * ra) * H[j]
    err = guard * mag + res * (1.0 + guard)
    return mid, half, err


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_refresh(R, M, work):
    """Form ``M`` = :math:`R^{-1}` again (Gaussian elimination, partial pivoting); False if ``R`` is singular.

    ``work`` needs ``2 n^2`` entries; ``M`` is written only on success.
    """
    n = R.shape[0]
    A = work[0:n * n].reshape((n, n))
    B = work[n * n:2 * n * n].reshape((n, n))
    for i in range(n):
        for j in range(n):
            A[i, j] = R[i, j]
            B[i, j] = 1.0 if i == j else 0.0
    if not _solve_in_place(A, B, n):
        return False
    for i in range(n):
        for j in range(n):
            M[i, j] = B[i, j]
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_center(R, lo, hi, out, work):
    r"""The centre :math:`R^{-1}(l+h)/2` (``lo`` = :math:`l`, ``hi`` = :math:`h`) into ``out`` (Gaussian elimination with partial pivoting on ``R``).

    The centre of :attr:`ParallelotopeEstimator.center` and of the compiled
    control loop (the same operations, so both give the same bits). ``work``
    needs ``n^2 + n`` entries; ``out`` is written only on success. Returns
    False when ``R`` is singular or the centre is not finite.
    """
    n = R.shape[0]
    A = work[0:n * n].reshape((n, n))
    B = work[n * n:n * n + n].reshape((n, 1))
    for i in range(n):
        for j in range(n):
            A[i, j] = R[i, j]
        B[i, 0] = 0.5 * lo[i] + 0.5 * hi[i]
    if not _solve_in_place(A, B, n):
        return False
    for i in range(n):
        out[i] = B[i, 0]
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_update(R, lo, hi, M, H, aux, phi, y, bound, inflation, work):
    r"""Intersect the parallelotope with one strip and keep the best of the ``n + 1`` candidates.

    The strip :math:`|y - \varphi^\top\theta| \le \gamma` is first widened by
    ``inflation * (|y| + gamma)`` and by the rounding bound of
    :math:`\varphi^\top\theta` over the set (``ROUNDING_GUARD * (n+2) * u *
    |phi|' H``), then compared with the certified extent
    :math:`[e^-, e^+]` of the set along :math:`\varphi` (:func:`par_extent`):

    * :math:`y + \gamma < e^-` or :math:`y - \gamma > e^+`: :data:`INCONSISTENT`;
    * :math:`y - \gamma \le e^-` and :math:`e^+ \le y + \gamma`: :data:`NO_INFORMATION`;
    * the set's own width along :math:`\varphi` is not above twice the error
      bound of the extent: :data:`UNRESOLVED`;
    * otherwise the clipped strip :math:`[\max(y-\gamma, e^-), \min(y+\gamma, e^+)]`
      (never narrower than ``MIN_STRIP_RATIO`` times the set's width) replaces
      strip :math:`j = \arg\max_k |a_k| w_k` if that reduces the volume
      (:data:`UPDATED`), else :data:`NO_INFORMATION`.

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state (see the module notes), updated in place.
    aux : float64 array (1,)
        Updates since ``M`` was last formed from ``R``.
    phi : float64 array (n,)
    y, bound : float
    inflation : float
        Relative widening of every strip.
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.

    Returns
    -------
    int
        A status code of :mod:`setmembership.kernels`.
    """
    n = lo.shape[0]
    if not (bound > 0.0 and bound < math.inf) or not (abs(y) < math.inf):
        return INVALID_INPUT
    pmag = 0.0
    for j in range(n):
        if not abs(phi[j]) < math.inf:
            return INVALID_INPUT
        pmag += abs(phi[j]) * H[j]
    guard = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF
    a = work[0:n]
    mid, half, err = par_extent(R, lo, hi, M, H, phi, a)
    if not (abs(mid) < math.inf and half < math.inf and err < math.inf):
        return UNRESOLVED
    widen = bound + inflation * (abs(y) + bound) + guard * (abs(y) + 0.5 * pmag)
    dlo = y - widen
    dhi = y + widen
    emin = mid - half - err
    emax = mid + half + err
    if dlo > emax or dhi < emin:
        return INCONSISTENT
    if dlo <= emin and emax <= dhi:
        return NO_INFORMATION
    if not half > 2.0 * err:
        return UNRESOLVED
    nlo = dlo if dlo > emin else emin
    nhi = dhi if dhi < emax else emax
    sigma = 0.5 * nhi - 0.5 * nlo
    floor = _MIN_STRIP_RATIO * (half + err)
    if sigma < floor:
        c = 0.5 * nlo + 0.5 * nhi
        nlo = c - floor
        nhi = c + floor
        sigma = floor
    # best candidate: the largest |a_j| w_j
    j = -1
    best = 0.0
    for k in range(n):
        v = abs(a[k]) * (0.5 * hi[k] - 0.5 * lo[k])
        if v > best:
            best = v
            j = k
    if j < 0 or not sigma < best * (1.0 - 4.0 * guard):
        return NO_INFORMATION
    aj = a[j]
    if not abs(aj) >= _TINY:
        return UNRESOLVED
    # Sherman-Morrison (row j of R replaced by phi): column j of M -> m_j / a_j,
    # column k -> m_k - m_j a_k / a_j. Checked for overflow before anything is written.
    inv = 1.0 / aj
    for i in range(n):
        mj = M[i, j] * inv
        if not abs(mj) < math.inf:
            return UNRESOLVED
        for k in range(n):
            if k != j and not abs(M[i, k] - mj * a[k]) < math.inf:
                return UNRESOLVED
    for i in range(n):
        mj = M[i, j] * inv
        for k in range(n):
            if k != j:
                M[i, k] -= mj * a[k]
        M[i, j] = mj
    for k in range(n):
        R[j, k] = phi[k]
    lo[j] = nlo
    hi[j] = nhi
    aux[0] += 1.0
    if aux[0] >= n:
        if par_refresh(R, M, work[n:n + 2 * n * n]):
            aux[0] = 0.0
    par_bound_abs(lo, hi, M, H)
    return UPDATED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_set_box(R, lo, hi, M, H, aux, lower, upper):
    """Make the state the box ``lower <= theta <= upper`` (``R = M = I``).

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state (see the module notes): the strip normals ``R`` (n, n), the
        bounds ``lo``, ``hi`` (n,), ``M`` = ``R^-1`` (n, n), ``H`` (n,) the
        magnitudes the rounding bounds use; updated in place.
    aux : float64 array (1,)
        Updates since ``M`` was formed from ``R``: set to 0.
    lower, upper : float64 arrays (n,)
        The box.
    """
    n = lo.shape[0]
    for i in range(n):
        for j in range(n):
            R[i, j] = 1.0 if i == j else 0.0
            M[i, j] = 1.0 if i == j else 0.0
        lo[i] = lower[i]
        hi[i] = upper[i]
    aux[0] = 0.0
    par_bound_abs(lo, hi, M, H)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_update_rows(R, lo, hi, M, H, aux, Phi, y, bounds, inflation, stop_on_inconsistent, statuses, work):
    """:func:`par_update` for each row of ``Phi``; every row is checked first.

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state (see the module notes): the strip normals ``R`` (n, n), the
        bounds ``lo``, ``hi`` (n,), ``M`` = ``R^-1`` (n, n), ``H`` (n,) the
        magnitudes the rounding bounds use; updated in place.
    aux : float64 array (1,)
        As in :func:`par_update`.
    Phi, y, bounds : float64 arrays (m, n), (m,), (m,)
        The strips :math:`|y_i - \\varphi_i^\\top\\theta| \\le \\gamma_i`.
    inflation : float
        Relative widening of every strip.
    stop_on_inconsistent : bool
        Stop at the first inconsistent row.
    statuses : int8 array (m,)
        The status of each row processed (written up to the row returned).
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.

    Returns
    -------
    int
        -1 when all rows were processed, else the row at which it stopped
        (an invalid row, nothing applied; or, with ``stop_on_inconsistent``,
        the first inconsistent row, the rows before it applied).
    """
    bad = _check_rows(Phi, y, bounds, statuses)
    if bad >= 0:
        return bad
    for i in range(Phi.shape[0]):
        st = par_update(R, lo, hi, M, H, aux, Phi[i], y[i], bounds[i], inflation, work)
        statuses[i] = st
        if st == INCONSISTENT and stop_on_inconsistent:
            return i
    return -1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def packed_update(state, phi, y, bound, n, inflation):
    """:func:`par_update` on the packed state; counts the outcome (not INCONSISTENT/INVALID_INPUT)."""
    if phi.shape[0] != n:
        return _BAD_SHAPE
    R, lo, hi, M, H, aux, counts, work = _unpack(state, n)
    st = par_update(R, lo, hi, M, H, aux, phi, y, bound, inflation, work)
    if st != INCONSISTENT and st != INVALID_INPUT:
        counts[st] += 1.0
    return st


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def packed_update_rows(state, Phi, y, bounds, statuses, n, inflation, stop_on_inconsistent):
    """:func:`par_update_rows` on the packed state; counts the rows applied."""
    m = Phi.shape[0]
    if Phi.shape[1] != n or y.shape[0] != m or bounds.shape[0] != m or statuses.shape[0] != m:
        return _BAD_SHAPE
    R, lo, hi, M, H, aux, counts, work = _unpack(state, n)
    stop = par_update_rows(R, lo, hi, M, H, aux, Phi, y, bounds, inflation, stop_on_inconsistent, statuses, work)
    _count_kept(counts, statuses, stop, False)  # none for a rejected batch; statuses range-checked
    return stop


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def packed_center(state, n, out):
    """:func:`par_center` on the packed ``state`` of ``n`` parameters into ``out`` (its scratch after ``n`` entries)."""
    R, lo, hi, M, H, aux, counts, work = _unpack(state, n)
    return par_center(R, lo, hi, out, work[n:])


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def packed_extent(state, phi, n):
    """``(lower, upper)`` certified bounds of :math:`\\varphi^\\top\\theta` over the packed state's set."""
    R, lo, hi, M, H, aux, counts, work = _unpack(state, n)
    mid, half, err = par_extent(R, lo, hi, M, H, phi, work[0:n])
    return mid - half - err, mid + half + err


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _drift_invalid(kind, delta, W):
    # a box needs 0 <= delta < inf; an ellipsoid a finite W with a positive diagonal
    # (positive definiteness is the wrapper's check, once)
    if kind == DRIFT_BOX:
        for j in range(delta.shape[0]):
            if not (delta[j] >= 0.0 and delta[j] < math.inf):
                return True
        return False
    if kind == DRIFT_ELLIPSOID:
        for i in range(W.shape[0]):
            for j in range(W.shape[1]):
                if not abs(W[i, j]) < math.inf:
                    return True
            if not W[i, i] > 0.0:
                return True
        return False
    return True


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _drift_is_zero(kind, delta):
    # a box of zero half-widths (checked valid, so non-negative): the drift step changes nothing
    if kind != DRIFT_BOX:
        return False
    total = 0.0
    for j in range(delta.shape[0]):
        total += delta[j]
    return total == 0.0


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _drift_support(r, kind, delta, W, guard):
    # certified upper bound of the drift set's support along r: |r|' delta, or sqrt(r' W r)
    n = r.shape[0]
    if kind == DRIFT_BOX:
        s = 0.0
        for j in range(n):
            s += abs(r[j]) * delta[j]
        return s * (1.0 + guard)
    q = 0.0
    qa = 0.0
    for i in range(n):
        t = 0.0
        ta = 0.0
        for j in range(n):
            w = W[i, j] * r[j]
            t += w
            ta += abs(w)
        q += r[i] * t
        qa += abs(r[i]) * ta
    q = q + guard * qa  # rounding of r' W r, bounded by guard * |r|' |W| |r|
    if not q > 0.0:
        return 0.0
    return math.sqrt(q) * (1.0 + guard)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_predict(R, lo, hi, M, H, kind, delta, W, work):
    r"""Drift step: widen the parallelotope to contain its Minkowski sum with the drift set :math:`D`.

    Each strip :math:`l_k \le r_k^\top\theta \le h_k` moves out by the support of
    :math:`D` along its normal,

    .. math:: h_D(r_k) = \max_{d \in D} r_k^\top d =
        \begin{cases} \sum_j |R_{kj}|\,\delta_j & D = [-\delta, \delta] \\
        \sqrt{r_k^\top W r_k} & D = \{d : d^\top W^{-1} d \le 1\} \end{cases}

    (each plus its rounding bound, and the new bounds by two units of their last
    place). Along every strip normal this is the exact extent of the sum
    (:math:`\max_{\theta \in P \oplus D} r^\top\theta = h_k + h_D(r_k)`), so the
    new parallelotope contains :math:`P \oplus D`; in generator form
    :math:`T \leftarrow T\,\operatorname{diag}(1 + h_D(r_k)/w_k)`. ``R`` and ``M``
    are unchanged, ``H`` is recomputed. Cost O(n^2) for a box, O(n^3) for an
    ellipsoid.

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state, updated in place.
    kind : int
        :data:`DRIFT_BOX` or :data:`DRIFT_ELLIPSOID`.
    delta : float64 array (n,)
        Half-widths of the box (read for a box).
    W : float64 array (n, n)
        Shape of the ellipsoid, symmetric positive definite (read for an ellipsoid).
    work : float64 array
        Scratch, at least ``n`` entries.

    Returns
    -------
    int
        :data:`UPDATED`; :data:`NO_INFORMATION` for a zero drift;
        :data:`INVALID_INPUT` for a negative or non-finite ``delta`` or a
        non-finite ``W``; :data:`UNRESOLVED` when a grown bound would exceed
        ``config.DRIFT_MAX_BOUND`` in magnitude. The state changes only on
        :data:`UPDATED`.
    """
    n = lo.shape[0]
    if _drift_invalid(kind, delta, W):
        return INVALID_INPUT
    if _drift_is_zero(kind, delta):
        return NO_INFORMATION
    guard = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF
    s = work[0:n]
    for k in range(n):
        s[k] = _drift_support(R[k], kind, delta, W, guard)
        if not (abs(lo[k] - s[k]) < _DRIFT_MAX_BOUND and abs(hi[k] + s[k]) < _DRIFT_MAX_BOUND):
            return UNRESOLVED
    for k in range(n):
        lo[k] = lo[k] - s[k] - 2.0 * _UNIT_ROUNDOFF * (abs(lo[k]) + s[k])
        hi[k] = hi[k] + s[k] + 2.0 * _UNIT_ROUNDOFF * (abs(hi[k]) + s[k])
    par_bound_abs(lo, hi, M, H)
    return UPDATED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_predict_box(R, lo, hi, M, H, delta, work):
    """:func:`par_predict` for the box ``[-delta, delta]`` (O(n^2)).

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state (see the module notes): the strip normals ``R`` (n, n), the
        bounds ``lo``, ``hi`` (n,), ``M`` = ``R^-1`` (n, n), ``H`` (n,) the
        magnitudes the rounding bounds use; updated in place.
    delta : float64 array (n,)
        Half-widths of the drift box.
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.

    Returns
    -------
    int
        As :func:`par_predict`.
    """
    return par_predict(R, lo, hi, M, H, DRIFT_BOX, delta, M, work)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_predict_ellipsoid(R, lo, hi, M, H, W, work):
    """:func:`par_predict` for the ellipsoid ``{d : d' W^-1 d <= 1}`` (O(n^3)).

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state (see the module notes): the strip normals ``R`` (n, n), the
        bounds ``lo``, ``hi`` (n,), ``M`` = ``R^-1`` (n, n), ``H`` (n,) the
        magnitudes the rounding bounds use; updated in place.
    W : float64 array (n, n)
        Shape of the drift ellipsoid (symmetric positive definite).
    work : float64 array
        Scratch of :func:`workspace_size` ``(n)`` entries.

    Returns
    -------
    int
        As :func:`par_predict`.
    """
    return par_predict(R, lo, hi, M, H, DRIFT_ELLIPSOID, lo, W, work)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def par_update_rows_drift(R, lo, hi, M, H, aux, Phi, y, bounds, inflation, stop_on_inconsistent, statuses, work,
                          kind, delta, W, rows_per_sample, phase):
    """:func:`par_update_rows` with the drift step :func:`par_predict` before each sample.

    Row ``i`` starts a sample when ``(i + phase) % rows_per_sample == 0``; its
    drift step comes first (it is kept when the row then turns out
    inconsistent: the parameter moved either way).

    Parameters
    ----------
    R, lo, hi, M, H : float64 arrays
        The state (see the module notes): the strip normals ``R`` (n, n), the
        bounds ``lo``, ``hi`` (n,), ``M`` = ``R^-1`` (n, n), ``H`` (n,) the
        magnitudes the rounding bounds use; updated in place.
    aux, Phi, y, bounds, inflation, stop_on_inconsistent, statuses, work
        As in :func:`par_update_rows`.
    kind, delta, W
        The drift set, as in :func:`par_predict`.
    rows_per_sample : int
        Rows of one sample (the measurement's dimension).
    phase : int
        Rows of the current sample already taken before this call.

    Returns
    -------
    int
        As :func:`par_update_rows`; a drift step that would leave the float64
        range stops the loop at its row with :data:`UNRESOLVED` in
        ``statuses`` (the rows and drift steps before it applied, that one not).
    """
    bad = _check_rows(Phi, y, bounds, statuses)
    if bad >= 0:
        return bad
    if Phi.shape[0] > 0 and _drift_invalid(kind, delta, W):
        statuses[0] = INVALID_INPUT
        return 0
    for i in range(Phi.shape[0]):
        if (i + phase) % rows_per_sample == 0:
            st = par_predict(R, lo, hi, M, H, kind, delta, W, work)
            if st == UNRESOLVED:
                statuses[i] = st
                return i
        st = par_update(R, lo, hi, M, H, aux, Phi[i], y[i], bounds[i], inflation, work)
        statuses[i] = st
        if st == INCONSISTENT and stop_on_inconsistent:
            return i
    return -1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def packed_predict(state, n, kind, delta, W):
    """:func:`par_predict` on the packed state (``-2``: ``delta`` or ``W`` has the wrong shape)."""
    if delta.shape[0] != n or W.shape[0] != n or W.shape[1] != n:
        return _BAD_SHAPE
    R, lo, hi, M, H, aux, counts, work = _unpack(state, n)
    return par_predict(R, lo, hi, M, H, kind, delta, W, work)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def packed_update_rows_drift(state, Phi, y, bounds, statuses, n, inflation, stop_on_inconsistent, kind, delta, W,
                             rows_per_sample, phase):
    """:func:`par_update_rows_drift` on the packed state; counts the rows applied."""
    m = Phi.shape[0]
    if Phi.shape[1] != n or y.shape[0] != m or bounds.shape[0] != m or statuses.shape[0] != m:
        return _BAD_SHAPE
    if delta.shape[0] != n or W.shape[0] != n or W.shape[1] != n or rows_per_sample < 1:
        return _BAD_SHAPE
    R, lo, hi, M, H, aux, counts, work = _unpack(state, n)
    stop = par_update_rows_drift(R, lo, hi, M, H, aux, Phi, y, bounds, inflation, stop_on_inconsistent, statuses,
                                 work, kind, delta, W, rows_per_sample, phase)
    _count_kept(counts, statuses, stop, False)  # none for a rejected batch; statuses range-checked
    return stop
