"""The estimator protocol, and the prior ball shared by the estimators and the control loop.

Every estimator of the library (:class:`~setmembership.estimators.ellipsoid.EllipsoidEstimator`,
:class:`~setmembership.estimators.polytope.PolytopeEstimator`,
:class:`~setmembership.estimators.validated.ValidatedEstimator`,
:class:`~setmembership.estimators.kalman.KalmanEstimator`) satisfies
:class:`Estimator`, a :class:`typing.Protocol` (structural, like the plant
protocol :class:`~setmembership.plants.base.MechanicalPlant`): a user's
estimator needs no inheritance from this library, only these members::

    est.n_params                          # int
    est.update(phi, y, bound)             # one row or the rows of one sample -> Status / statuses
    est.update_batch(Phi, y, bound)       # many rows -> statuses (int8)
    est.reset()                           # back to the prior
    est.copy()                            # independent copy
    est.center                            # point estimate, shape (n,)
    est.contains(theta)                   # bool
    est.interval_hull()                   # (lower, upper)

An estimator that can also run *inside* a compiled loop satisfies
:class:`CompiledEstimator`: ``kernel_state()`` returns its live ``(center, ud,
aux)`` arrays for :func:`setmembership.kernels.ud_update`, and ``method``,
``tighten``, ``inflation`` give the kernel's scalar arguments
(:class:`~setmembership.estimators.ellipsoid.EllipsoidEstimator` does).

Where an estimator's interface differs, the adapters here bridge it, so that no
other module needs to know estimator classes:

* :func:`reset_at` restarts an estimator around a given point (the control
  loop's "recentre" reset);
* :func:`default_centre` names the centre the unfalsified controller asks for.

:func:`prior_ball` is the smallest ball centred at a point that contains a
box: the ellipsoid's starting set and its recentred resets.
"""

import inspect
from typing import Protocol, runtime_checkable

import numpy as np

from .. import config
from .._validation import as_vector
from ..kernels.ellipsoid import prior_ball_radius2  # re-exported: its home before it moved to the kernels
from ..sets.box import Box
from ..sets.drift import as_drift_set

__all__ = ["DriftOption", "Estimator", "CompiledEstimator", "prior_ball", "prior_ball_radius2", "prior_from_pair",
           "reset_at",
           "default_centre", "is_compiled"]


@runtime_checkable
class Estimator(Protocol):
    """What every estimator of the library provides (structural: no inheritance needed).

    ``isinstance(obj, Estimator)`` checks that the members are present (not
    their signatures).

    Attributes
    ----------
    n_params : int
        Length of the parameter vector.
    center : ndarray, shape (n_params,)
        The point estimate (a copy).

    Methods
    -------
    update(phi, y, bound) -> Status or ndarray of int8
        One row (1-D ``phi``) or the rows of one sample (2-D ``phi``).
    update_batch(Phi, y, bound) -> ndarray of int8
        Rows in order.
    reset()
        Discard the data (back to the prior).
    copy() -> estimator
        An independent copy.
    contains(theta) -> bool
        Whether ``theta`` is in the estimator's set.
    interval_hull() -> (lower, upper)
        Bounds of the set along each coordinate.

    Notes
    -----
    The ``on_inconsistent`` policy (``"raise"``, ``"status"``, ``"reset"``)
    applies only to a strip *proven* to miss the set beyond the rounding
    error of the computation (:attr:`Status.INCONSISTENT`). A strip the
    estimator cannot decide in float64 (:attr:`Status.UNRESOLVED`) is no
    proof of an empty set: under every policy it is returned as a status and
    counted, and the set is left as it was (with a drift option, as the
    sample's drift step left it). It never raises and never resets.
    """

    n_params: int

    @property
    def center(self):  # pragma: no cover - protocol
        """The point estimate, shape ``(n_params,)``."""

    def update(self, phi, y, bound):  # pragma: no cover - protocol
        ...

    def update_batch(self, Phi, y, bound):  # pragma: no cover - protocol
        ...

    def reset(self):  # pragma: no cover - protocol
        ...

    def copy(self):  # pragma: no cover - protocol
        ...

    def contains(self, theta):  # pragma: no cover - protocol
        ...

    def interval_hull(self):  # pragma: no cover - protocol
        ...


@runtime_checkable
class CompiledEstimator(Estimator, Protocol):
    """An :class:`Estimator` whose update can run inside a numba loop.

    Methods
    -------
    kernel_state() -> (center, ud, aux)
        The live state arrays of :func:`setmembership.kernels.ud_update`
        (views of the estimator's own storage: a compiled loop updates the
        estimator in place).

    Attributes
    ----------
    method : str
        A key of :data:`setmembership.kernels.METHOD_CODES`.
    tighten : bool
    inflation : float
    """

    method: str
    tighten: bool
    inflation: float

    def kernel_state(self):  # pragma: no cover - protocol
        ...


def prior_from_pair(prior):
    """A prior given as a ``(lower, upper)`` pair of vectors as a :class:`~setmembership.sets.Box`.

    Every set estimator accepts its prior as a ``Box`` or as such a pair;
    anything else is returned as it is, for the estimator's own checks.

    Parameters
    ----------
    prior : Box, set, or tuple of two array_like (n,)

    Returns
    -------
    Box or the object given
    """
    if isinstance(prior, tuple) and len(prior) == 2 and all(np.ndim(v) == 1 for v in prior):
        return Box(prior[0], prior[1])
    return prior


def is_compiled(est):
    """Whether ``est`` can run inside the compiled loop (:class:`CompiledEstimator`)."""
    return isinstance(est, CompiledEstimator)



def prior_ball(lower, upper, center=None, margin=config.PRIOR_BALL_MARGIN):
    """The smallest ball centred at ``center`` that contains the box ``[lower, upper]``.

    Parameters
    ----------
    lower, upper : array_like (n,)
        The box, ``lower < upper`` in every entry.
    center : array_like (n,), optional
        Centre of the ball (default the box centre, formed as
        ``lower / 2 + upper / 2`` so that huge boxes do not overflow). It may
        lie outside the box.
    margin : float
        Relative enlargement of the squared radius (default
        ``config.PRIOR_BALL_MARGIN``), so that the box's corners stay inside
        after rounding.

    Returns
    -------
    center : ndarray (n,)
    shape : ndarray (n, n)
        ``r^2 I`` (for an ellipsoid's U-D factor this is also the factor).

    Raises
    ------
    ValueError
        ``lower``/``upper``/``center`` malformed, ``lower >= upper`` somewhere,
        or the squared radius overflows float64 (the message names the box).
    """
    lower = as_vector(lower, "lower")
    upper = as_vector(upper, "upper", lower.shape[0])
    if lower.shape[0] == 0:
        raise ValueError("lower must have at least one entry")
    if not (lower < upper).all():
        raise ValueError("lower must be strictly below upper in every entry")
    if center is None:
        c = 0.5 * lower + 0.5 * upper
    else:
        c = as_vector(center, "center", lower.shape[0]).copy()
    margin = float(margin)
    if not (0.0 <= margin < 1.0):
        raise ValueError(f"margin must be in [0, 1), got {margin}")
    r2 = prior_ball_radius2(np.ascontiguousarray(lower), np.ascontiguousarray(upper), c, margin)
    if not r2 < np.finfo(float).max:
        raise ValueError("the box lower..upper is too wide around center: the squared radius of the ball "
                         "overflows float64")
    return c, np.eye(lower.shape[0]) * r2


def reset_at(est, center, lower, upper):
    """Discard ``est``'s data and restart it around ``center`` (the "recentre" reset).

    An ellipsoid-type estimator (a ``center`` setter and a ``shape`` setter)
    restarts as :func:`prior_ball` ``(lower, upper, center)``; an estimator
    whose ``reset`` takes ``center`` (the validated and the Kalman
    estimators) is reset with it; any other is reset to its prior.

    Parameters
    ----------
    est : Estimator
    center : ndarray (n,)
    lower, upper : ndarray (n,)
        The prior box the restarted set must contain.
    """
    cls = type(est)
    if isinstance(getattr(cls, "center", None), property) and cls.center.fset is not None \
            and isinstance(getattr(cls, "shape", None), property) and cls.shape.fset is not None:
        est.reset()
        c, shape = prior_ball(lower, upper, center)
        est.center = c
        est.shape = shape
        return
    try:
        takes_center = "center" in inspect.signature(est.reset).parameters
    except (TypeError, ValueError):  # a builtin without a signature
        takes_center = False
    if takes_center:
        est.reset(center=center)
    else:
        est.reset()


def default_centre(est):
    """The centre the unfalsified controller asks ``est`` for with ``centre="auto"``.

    The estimator's ``preferred_centre`` attribute when it has one (the exact
    polytopes say ``"chebyshev"``: their ``center`` is not the paper's LP centre
    with the tie-break towards the parameter in the loop), else ``"center"``.
    """
    return getattr(est, "preferred_centre", "center")


def drift_option(value, n):
    """The ``drift=`` option: ``None`` or a validated drift set (:func:`setmembership.sets.as_drift_set`)."""
    return None if value is None else as_drift_set(value, n, "drift")


def drift_public(ds):
    """The drift option as the user sees it: ``None``, the box's half-widths (a copy), or an ``Ellipsoid``."""
    if ds is None:
        return None
    if ds.kind == "box":
        return ds.delta.copy()
    from ..sets import Ellipsoid

    return Ellipsoid(np.zeros(ds.W.shape[0]), ds.W.copy())


class DriftOption:
    """The ``drift`` option of an estimator that keeps it as ``self._drift`` (a drift set or ``None``)."""

    @property
    def drift(self):
        r"""Drift bound per sample (a copy): the box's half-widths, an ``Ellipsoid``, or ``None``.

        Set it to a scalar or ``(n,)`` vector of half-widths (the box
        :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]`), a
        :class:`~setmembership.sets.Box` symmetric about 0, an
        :class:`~setmembership.sets.Ellipsoid` centred at 0 (the drift set
        :math:`\{d : d^\top W^{-1} d \le 1\}`), or ``None``. When set, every
        sample (:meth:`update` call, or ``rows_per_sample`` rows of
        :meth:`update_batch`) is preceded by :meth:`predict` with it.
        """
        return drift_public(self._drift)

    @drift.setter
    def drift(self, value):
        self._drift = drift_option(value, self.n_params)
