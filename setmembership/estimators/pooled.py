r"""A recursive parallelotope that keeps a bounded pool of its deepest strips.

The set is the recursive parallelotope :math:`\mathcal P` of
:class:`~setmembership.ParallelotopeEstimator` intersected with at most ``K``
kept strips,

.. math:: \mathcal S = \mathcal P \cap \{\theta : p_k \le s_k^\top\theta \le q_k,\ k \le K\}.

Every strip that cuts the parallelotope is clipped to the parallelotope's
certified extent along its regressor (so it contains the exact feasible set);
its *depth* is the share of that extent it keeps, and the pool keeps the
``K`` deepest strips seen (a deeper strip replaces the shallowest kept one).
The parallelotope itself is updated as by
:class:`~setmembership.ParallelotopeEstimator` (Vicino and Zappa, 1996).
The work per strip is bounded: the parallelotope's O(n^2) update, one more
extent and an O(K) scan, however many strips have come.

A parallelotope of ``n`` strips keeps only ``n`` of the constraints the
data gave; at many parameters that is loose. The kept strips are those that
cut most when they came: the prediction over :math:`\mathcal S` (a linear
program over its ``2(n + K)`` half-spaces and the prior box, certified by
its dual as in :class:`~setmembership.PolytopeEstimator`) is much narrower;
``benchmarks/tighter_sets.py`` measures it against the exact set.

Predictions and the interval hull cost two small LPs per direction (over the
``n + K`` strips, not over all the data); the update needs none.
"""

import numpy as np

from .. import config, kernels
from ..kernels import parallelotope as pk
from ..kernels import pool as plk
from ..kernels.ellipsoid import _count_kept
from .._validation import as_nonnegative_scalar, as_regressors, as_vector
from .parallelotope import ParallelotopeEstimator, _check_inflation, _check_policy

__all__ = ["PooledParallelotopeEstimator"]

_EPS = np.finfo(float).eps


def _check_keep(keep, n):
    if keep is None:
        return config.POOL_KEEP_FACTOR * n
    if isinstance(keep, bool) or not isinstance(keep, (int, np.integer)) or keep < 1:
        raise ValueError(f"keep must be a positive integer (strips kept), got {keep!r}")
    return int(keep)


class PooledParallelotopeEstimator(ParallelotopeEstimator):
    r"""Recursive parallelotope plus a bounded pool of its deepest strips (see the module notes).

    Each strip :math:`|y - \varphi^\top\theta| \le \gamma` updates the
    parallelotope exactly as :class:`~setmembership.ParallelotopeEstimator`
    does; if it cuts the parallelotope's certified range :math:`[e^-, e^+]`,
    it is clipped to it and offered to the pool with depth
    :math:`(\min(y+\gamma, e^+) - \max(y-\gamma, e^-)) / (e^+ - e^-)`; the pool
    keeps the ``keep`` deepest. :attr:`Status.UPDATED` when the parallelotope
    or the pool changed. The set :math:`\mathcal S` (parallelotope
    :math:`\cap` kept strips) always contains the exact feasible set.

    :meth:`predict_interval` and :meth:`interval_hull` are over
    :math:`\mathcal S` (certified LP bounds, intersected with the
    parallelotope's own range); :attr:`center`, :attr:`rows`,
    :attr:`bounds` and :attr:`generators` describe the parallelotope part.

    Parameters
    ----------
    prior : Box, or array_like lower bounds
        As for :class:`~setmembership.ParallelotopeEstimator`.
    upper : array_like, optional
    keep : int, optional
        Strips kept in the pool (default ``config.POOL_KEEP_FACTOR * n``).
    on_inconsistent : {"raise", "status", "reset"}
    inflation : float

    Examples
    --------
    >>> import numpy as np
    >>> from setmembership import PooledParallelotopeEstimator
    >>> est = PooledParallelotopeEstimator.from_box([-10, -10], [10, 10], keep=4)
    >>> est.update(np.array([1.0, 1.0]), 1.0, 0.1)
    <Status.UPDATED: 0>
    >>> lo, hi = est.predict_interval(np.array([1.0, 1.0]))
    >>> bool(0.89 < lo < 0.91 and 1.09 < hi < 1.11)
    True
    """

    def __init__(self, prior, upper=None, *, keep=None, on_inconsistent=config.DEFAULT_ON_INCONSISTENT,
                 inflation=config.SAFETY_INFLATION):
        super().__init__(prior, upper, on_inconsistent=on_inconsistent, inflation=inflation)
        lower, up = self._box = self._prior_box_of_state()
        self._keep = K = _check_keep(keep, self._n)
        self._S = np.zeros((K, self._n))
        self._plo = np.zeros(K)
        self._phi_hi = np.zeros(K)
        self._depth = np.zeros(K)
        self._meta = np.zeros(plk.POOL_META)
        self._a2 = np.zeros(self._n)
        self._lp = None  # (signature, PolytopeEstimator) of the last prediction

    def _prior_box_of_state(self):
        lo, hi = self._views()[1:3]
        return lo.copy(), hi.copy()

    @classmethod
    def from_box(cls, lower, upper, **kwargs):
        """Start from the box ``lower <= theta <= upper``; keyword arguments go to the constructor."""
        return cls(lower, upper, **kwargs)

    @property
    def keep(self):
        """Strips the pool keeps at most."""
        return self._keep

    @property
    def drift(self):
        """Always ``None``: this estimator has no drift step."""
        return None

    @drift.setter
    def drift(self, value):
        if value is not None:
            raise ValueError("drift: PooledParallelotopeEstimator has no drift step (use ParallelotopeEstimator)")

    def predict(self, drift=None):
        """Not available: the kept strips have no drift step (always raises ``ValueError``).

        Parameters
        ----------
        drift : optional
            Ignored.
        """
        raise ValueError("drift: PooledParallelotopeEstimator has no drift step (use ParallelotopeEstimator)")

    def loop_state(self):
        """Not available: a compiled loop would update the parallelotope and not the pool."""
        raise TypeError("PooledParallelotopeEstimator has no compiled-loop state (its pool is updated by "
                        "update / update_batch only)")

    # ------------------------------------------------------------ kernel glue
    def _pool_args(self):
        return self._S, self._plo, self._phi_hi, self._depth, self._meta

    def _k_one(self, phi, y, bound):
        if phi.shape[0] != self._n:
            raise ValueError(f"phi must have length {self._n}, got {phi.shape[0]}")
        code = plk.pool_update(self._state, self._n, *self._pool_args(), np.ascontiguousarray(phi, np.float64),
                               float(y), float(bound), self._inflation, self._a2)
        if code != kernels.INCONSISTENT and code != kernels.INVALID_INPUT:
            self._counts_array()[code] += 1
        return code

    def _k_rows(self, Phi, y, b, statuses, stop):
        Phi = np.ascontiguousarray(Phi, np.float64)
        y = np.ascontiguousarray(y, np.float64)
        b = np.ascontiguousarray(b, np.float64)
        out = plk.pool_update_rows(self._state, self._n, *self._pool_args(), Phi, y, b, self._inflation, stop,
                                   statuses, self._a2)
        _count_kept(self._counts_array(), statuses, out, False)
        return out

    def _snapshot(self):
        return (super()._snapshot(), self._S.copy(), self._plo.copy(), self._phi_hi.copy(), self._depth.copy(),
                self._meta.copy())

    def _restore(self, snap):
        base, S, plo, phi_hi, depth, meta = snap
        super()._restore(base)
        self._S[:], self._plo[:], self._phi_hi[:], self._depth[:], self._meta[:] = S, plo, phi_hi, depth, meta

    # ------------------------------------------------------------------ state
    def reset(self):
        """Go back to the prior box, with an empty pool (the counts are kept)."""
        super().reset()
        for a in self._pool_args():
            a[...] = 0.0

    def copy(self):
        """An independent copy (settings, prior, state, pool and counts)."""
        new = super().copy()
        new._S, new._plo, new._phi_hi = self._S.copy(), self._plo.copy(), self._phi_hi.copy()
        new._depth, new._meta, new._a2 = self._depth.copy(), self._meta.copy(), np.zeros(self._n)
        new._box = (self._box[0].copy(), self._box[1].copy())
        new._lp = None
        return new

    def __getstate__(self):
        d = super().__getstate__()
        d.update(keep=self._keep, box=self._box, S=self._S.copy(), plo=self._plo.copy(), phi_hi=self._phi_hi.copy(),
                 depth=self._depth.copy(), meta=self._meta.copy())
        return d

    def __setstate__(self, d):
        super().__setstate__(d)
        self._keep = int(d["keep"])
        self._box = (np.asarray(d["box"][0], float).copy(), np.asarray(d["box"][1], float).copy())
        self._S, self._plo, self._phi_hi = d["S"].copy(), d["plo"].copy(), d["phi_hi"].copy()
        self._depth, self._meta = d["depth"].copy(), d["meta"].copy()
        self._a2 = np.zeros(self._n)
        self._lp = None

    @property
    def pool(self):
        """``(S, p, q)``: the kept strips ``p <= S theta <= q`` (copies, one row per kept strip)."""
        k = int(self._meta[0])
        return self._S[:k].copy(), self._plo[:k].copy(), self._phi_hi[:k].copy()

    @property
    def n_kept(self):
        """Strips in the pool now."""
        return int(self._meta[0])

    # ------------------------------------------------------------ the set
    def halfspaces(self):
        """``(A, b)`` with the set ``{A theta <= b}``: the parallelotope's ``2n`` rows, then the kept strips'."""
        A, b = super().halfspaces()
        S, p, q = self.pool
        return np.vstack([A, S, -S]), np.concatenate([b, q, -p])

    def contains(self, theta, tol=config.CONTAINS_TOL):
        """Whether ``theta`` is in the parallelotope and in every kept strip.

        Parameters
        ----------
        theta : array_like (n,)
        tol : float
            Relative tolerance, as for :meth:`ParallelotopeEstimator.contains`.
        """
        x = as_vector(theta, "theta", self._n)
        tol = as_nonnegative_scalar(tol, "tol")
        if not super().contains(x, tol):
            return False
        S, p, q = self.pool
        if not S.shape[0]:
            return True
        v = S @ x
        scale = np.maximum.reduce([np.sqrt((S * S).sum(1)), np.abs(p), np.abs(q), np.abs(S) @ np.abs(x)])
        return bool(((v >= p - tol * scale) & (v <= q + tol * scale)).all())

    def _strip_lp(self):
        """The set as a :class:`~setmembership.PolytopeEstimator` (prior box, parallelotope strips, kept strips), cached."""
        from .polytope import PolytopeEstimator

        sig = (self._snapshot()[0].tobytes(), self._S.tobytes(), self._plo.tobytes(), self._phi_hi.tobytes())
        if self._lp is not None and self._lp[0] == sig:
            return self._lp[1]
        R, lo, hi = self._views()[:3]
        S, p, q = self.pool
        rows = np.vstack([R, S])
        low = np.concatenate([lo, p])
        up = np.concatenate([hi, q])
        # [mid - half, mid + half] contains [low, up] in floating point (outward by a few roundings)
        mid = 0.5 * low + 0.5 * up
        half = (0.5 * up - 0.5 * low) + 4.0 * _EPS * (np.abs(low) + np.abs(up)) + np.finfo(float).tiny
        est = PolytopeEstimator(self._box, on_inconsistent="status")
        est.update_batch(rows, mid, bounds=half)
        self._lp = (sig, est)
        return est

    def predict_interval(self, phi):
        r"""Certified range of :math:`\varphi^T\theta` over the set (parallelotope :math:`\cap` kept strips).

        Two LPs per row over the ``n + K`` strips and the prior box
        (:meth:`PolytopeEstimator.predict_interval`), intersected with the
        parallelotope's own certified range.

        Parameters
        ----------
        phi : array_like, shape (n,) or (m, n)

        Returns
        -------
        lower, upper : float or ndarray (m,)
        """
        Phi = as_regressors(phi, self._n)
        plo, phi_ = super().predict_interval(Phi)
        if self.n_kept == 0:
            return plo, phi_
        lo, hi = self._strip_lp().predict_interval(Phi)
        lo, hi = np.maximum(lo, plo), np.minimum(hi, phi_)
        if Phi.ndim == 1:
            return float(lo), float(hi)
        return lo, hi

    def interval_hull(self):
        """Certified per-axis bounds ``(lower, upper)`` of the set (two LPs per axis)."""
        return self.predict_interval(np.eye(self._n))

    def _unsupported(self, what):
        raise NotImplementedError(f"{what} of the pooled set is not available: see halfspaces() or polytope(); "
                                  "the parallelotope part alone is ParallelotopeEstimator's")

    def vertices(self):
        """Not available for the pooled set (its vertices are not the parallelotope's)."""
        self._unsupported("vertices()")

    def shadow(self, dims):
        """Not available for the pooled set.

        Parameters
        ----------
        dims : sequence of two int
        """
        self._unsupported("shadow()")

    def log_volume(self):
        """Not available for the pooled set (the parallelotope's volume is only an upper bound of it)."""
        self._unsupported("log_volume()")

    def volume(self):
        """Not available for the pooled set."""
        self._unsupported("volume()")

    def __repr__(self):
        return (f"PooledParallelotopeEstimator(n_params={self._n}, keep={self._keep}, kept={self.n_kept}, "
                f"center={np.array2string(self.center, precision=4)})")
