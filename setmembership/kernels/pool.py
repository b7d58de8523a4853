r"""Numba kernels of the parallelotope with a pool of kept strips (private).

The set is a parallelotope :math:`\mathcal P` (the state of
:mod:`setmembership.kernels.parallelotope`, updated by its own kernel)
intersected with at most ``K`` *kept* strips

.. math:: \mathcal S = \mathcal P \cap \{\theta : p_k \le s_k^\top\theta \le q_k,\ k = 1..k_u\}.

Each strip :math:`|y - \varphi^\top\theta| \le \gamma` that cuts the
parallelotope, widened exactly as :func:`~setmembership.kernels.parallelotope.par_update`
widens it, is clipped to the certified extent :math:`[e^-, e^+]` of
:math:`\mathcal P` along :math:`\varphi` taken *before* the update (a strip
that contains :math:`\mathcal P \cap S`, hence the exact feasible set). Its
depth is the share of the extent it keeps,

.. math:: d = \frac{\min(y + \gamma, e^+) - \max(y - \gamma, e^-)}{e^+ - e^-} \in [0, 1),

and the pool keeps the ``K`` deepest strips seen: a new strip takes a free
slot, or the slot of the shallowest kept strip when it is deeper. The work per
strip is bounded (one extent, the parallelotope update, an O(K) scan),
whatever the number of strips. Dropping a kept strip, or keeping none, only
enlarges the set: :math:`\mathcal S` always contains the exact feasible set.

Conventions as in :mod:`setmembership.kernels`: explicit loops, no
allocation, no exceptions, status codes; the state (parallelotope and pool)
changes only on ``UPDATED``.
"""

import math

import numba

from .. import config
from .ellipsoid import INCONSISTENT, UPDATED, NO_INFORMATION, _check_rows
from .parallelotope import _unpack, par_extent, par_update

__all__ = ["pool_update", "pool_update_rows", "POOL_META"]

_ROUNDING_GUARD = config.ROUNDING_GUARD
_UNIT_ROUNDOFF = 2.0 ** -53
#: Entries of the pool's ``meta``: strips kept, then the number of strips the pool took.
POOL_META = 2


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def pool_update(state, n, S, plo, phi_hi, depth, meta, phi, y, bound, inflation, a2):
    r"""One strip: the parallelotope's update, then the pool (see the module notes).

    Parameters
    ----------
    state : float64 array
        The packed parallelotope state (:mod:`setmembership.kernels.parallelotope`).
    n : int
    S : float64 array (K, n)
        The kept strips' normals.
    plo, phi_hi : float64 arrays (K,)
        Their bounds, ``plo[k] <= S[k]' theta <= phi_hi[k]``.
    depth : float64 array (K,)
        The share of the parallelotope's extent each kept when it came.
    meta : float64 array (POOL_META,)
        ``[strips kept, strips taken]``.
    phi : float64 array (n,)
    y, bound, inflation : float
    a2 : float64 array (n,)
        Scratch.

    Returns
    -------
    int
        The parallelotope's status, except ``UPDATED`` also when only the pool
        took the strip (the set changed); the parallelotope's ``INCONSISTENT``,
        ``UNRESOLVED`` and ``INVALID_INPUT`` leave everything unchanged.
    """
    R, lo, hi, M, H, aux, counts, work = _unpack(state, n)
    if not (bound > 0.0 and bound < math.inf) or not (abs(y) < math.inf):
        return par_update(R, lo, hi, M, H, aux, phi, y, bound, inflation, work)  # INVALID_INPUT
    pmag = 0.0
    for j in range(n):
        pmag += abs(phi[j]) * H[j]
    guard = _ROUNDING_GUARD * (n + 2) * _UNIT_ROUNDOFF
    mid, half, err = par_extent(R, lo, hi, M, H, phi, a2)
    widen = bound + inflation * (abs(y) + bound) + guard * (abs(y) + 0.5 * pmag)  # as par_update
    st = par_update(R, lo, hi, M, H, aux, phi, y, bound, inflation, work)
    if st != UPDATED and st != NO_INFORMATION:
        return st
    if not (abs(mid) < math.inf and half < math.inf and err < math.inf):
        return st
    dlo = y - widen
    dhi = y + widen
    emin = mid - half - err
    emax = mid + half + err
    if dlo <= emin and emax <= dhi:
        return st
    nlo = dlo if dlo > emin else emin
    nhi = dhi if dhi < emax else emax
    ext = emax - emin
    if not (ext > 0.0 and ext < math.inf and nhi >= nlo):
        return st
    d = (nhi - nlo) / ext
    K = S.shape[0]
    ku = int(meta[0])
    if ku < K:
        slot = ku
        meta[0] = float(ku + 1)
    else:
        slot = 0
        for k in range(1, K):
            if depth[k] > depth[slot]:
                slot = k
        if not d < depth[slot]:
            return st
    for j in range(n):
        S[slot, j] = phi[j]
    plo[slot] = nlo
    phi_hi[slot] = nhi
    depth[slot] = d
    meta[1] += 1.0
    return UPDATED


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def pool_update_rows(state, n, S, plo, phi_hi, depth, meta, Phi, y, bounds, inflation, stop_on_inconsistent,
                     statuses, a2):
    """:func:`pool_update` for each row of ``Phi``; every row is checked first.

    Parameters
    ----------
    state, n, S, plo, phi_hi, depth, meta, inflation, a2
        As for :func:`pool_update`.
    Phi, y, bounds : float64 arrays (m, n), (m,), (m,)
        The strips :math:`|y_i - \\varphi_i^\\top\\theta| \\le \\gamma_i`.
    stop_on_inconsistent : bool
        Stop at the first inconsistent row.
    statuses : int8 array (m,)
        The status of each row processed.

    Returns
    -------
    int
        -1 when all rows were processed, else the row at which it stopped
    (an invalid row, nothing applied; or, with ``stop_on_inconsistent``, the
    first inconsistent row, the rows before it applied). The packed state's
    status counters are not touched (the caller counts).
    """
    bad = _check_rows(Phi, y, bounds, statuses)
    if bad >= 0:
        return bad
    for i in range(Phi.shape[0]):
        st = pool_update(state, n, S, plo, phi_hi, depth, meta, Phi[i], y[i], bounds[i], inflation, a2)
        statuses[i] = st
        if st == INCONSISTENT and stop_on_inconsistent:
            return i
    return -1
