"""Unfalsified adaptive computed-torque control (Tsao and Safonov; SPEC §3).

Each sample of a two-link arm gives two strips, one per joint,

.. math::

    \\{\\theta : |u_i - Y_i(q, \\dot q, \\ddot q)\\,\\theta| \\le \\bar d_i\\}, \\qquad i = 1, 2,

whose intersection with the prior :math:`\\Theta_0` is the *unfalsified set*:
the parameters whose computed-torque law would have met the performance goal
:math:`|u - Y\\theta| \\le \\bar d` on every sample since the last reset.
:class:`UnfalsifiedController` feeds these strips to any estimator of the
library (and to :class:`~setmembership.control.kalman.KalmanEstimator`), keeps
the parameter in the loop until the newest sample falsifies it, then puts the
estimator's centre in the loop after a computation delay:

* :class:`~setmembership.estimators.polytope.PolytopeEstimator`: the Chebyshev
  centre (largest inscribed ball, an LP), with ties broken towards the current
  parameter (the paper's LP; without the tie-break a solver may return a vertex
  of :math:`\\Theta_0` and the arm gets huge torques);
* :class:`~setmembership.estimators.ellipsoid.EllipsoidEstimator`: the centre
  of the Fogel-Huang ellipsoid (recursive, O(n^2) per strip, no LP);
* ``ValidatedEstimator``: its validated centre (ellipsoid centre when it meets
  every stored strip, else the LP centre);
* anything else with ``update``/``center``/``reset``: ``estimator.center``.

Traps handled (SPEC "Known traps"):

* **Empty unfalsified set.** A strip that misses the estimator's set (every
  parameter falsified: typical when the *commanded* torque of a lagging
  actuator is used as data) never raises inside the controller and never
  produces a bogus parameter. The event is recorded (:attr:`inconsistent_times`)
  and, by default, the offending strip is skipped: the parameter in the loop is
  kept, the set keeps the data it had. With ``auto_reset=True`` the estimator
  instead goes back to the prior and restarts from the offending sample (a
  sudden load change detected from the data alone).
* **Centres near 0 / outside the physics.** Every centre is clipped into
  ``prior_box`` (default :meth:`TwoLinkArm.physical_prior_box`, which has
  ``th1 >= 0.2``, ``th2 >= 0.1``), so the parameter in the loop never reaches
  :math:`\\theta = 0` (``u = 0``, never falsified by its own data). Build the
  estimator on the same prior (:func:`physical_prior`).
* **Non-finite centre** (a failed LP): the parameter in the loop is kept and
  the event is recorded in :attr:`centre_costs` with ``ok=False``.

The controller can be driven sample by sample from Python (:meth:`control`,
then :meth:`observe`), or by :func:`setmembership.simulate.simulate`, whose
numba loop runs the ellipsoid update inside the compiled code and returns to
Python only for LP centres and resets.
"""

import math
import time

import numpy as np

from .. import config
from .._validation import as_positive, as_vector
from ..plants.two_link import TwoLinkArm
from ..status import InconsistentDataError, Status
from .computed_torque import computed_torque

__all__ = ["UnfalsifiedController", "physical_prior", "CENTRE_METHODS", "SWITCHING_RULES",
           "ellipsoid_update_flops", "ELLIPSOID_RESETS"]

#: Accepted values of ``centre``: ``"auto"`` picks by estimator type (see module doc).
CENTRE_METHODS = ("auto", "chebyshev", "minimax", "center")

#: ``"falsification"``: switch only when the parameter in the loop is falsified
#: (the paper); ``"every-sample"``: certainty equivalence, the newest centre after
#: every sample (e.g. for the Kalman baseline).
SWITCHING_RULES = ("falsification", "every-sample")

#: How an ellipsoid estimator is reset: ``"recentre"`` (default) the smallest
#: ball centred at the parameter in the loop that contains ``prior_box``;
#: ``"prior"`` the estimator's own prior ellipsoid.
ELLIPSOID_RESETS = ("recentre", "prior")

_INCONSISTENT = int(Status.INCONSISTENT)
_RESET = int(Status.RESET)


def ellipsoid_update_flops(n, updated=True):
    """Estimated floating-point operations of one Fogel-Huang strip update.

    Counted from :func:`setmembership.kernels.ellipsoid_update`: prediction
    error ``2n``, ``P phi`` and ``G`` ``2n^2 + 2n``, weight ~20, centre ``2n``,
    upper triangle of the rank-one update ``3 n (n + 1) / 2``; a strip that
    brings no information stops after the weight.

    Parameters
    ----------
    n : int
        Number of parameters.
    updated : bool
        Whether the strip changed the ellipsoid.

    Returns
    -------
    float
    """
    base = 2 * n * n + 4 * n + 20
    if not updated:
        return float(base)
    return float(base + 2 * n + 3 * n * (n + 1) // 2)


def physical_prior(bound=config.PRIOR_BOUND, min_inertia=config.PRIOR_MIN_INERTIA):
    """The paper's prior box with the lower bounds that keep the arm's inertia positive.

    ``[-bound, bound]^4`` (the paper's ``Theta0`` for ``bound = 100``) with
    ``th1 >= 2 min_inertia`` and ``th2 >= min_inertia``
    (:meth:`TwoLinkArm.physical_prior_box`).

    Returns
    -------
    lower, upper : ndarray (4,)
    """
    return TwoLinkArm.physical_prior_box(bound, min_inertia)


def _estimator_kind(est):
    name = type(est).__name__
    if name == "EllipsoidEstimator" and hasattr(est, "_aux"):
        return "ellipsoid"
    if hasattr(est, "chebyshev_center") and not hasattr(est, "n_validations"):
        return "polytope"
    if hasattr(est, "n_validations"):
        return "validated"
    if name == "KalmanEstimator" and hasattr(est, "filter"):
        return "kalman"
    return "other"


class UnfalsifiedController:
    """Unfalsified adaptive computed-torque controller for the two-link arm.

    Parameters
    ----------
    estimator : estimator
        Any object of the estimator interface (``update``, ``update_batch``,
        ``center``, ``reset``): ``PolytopeEstimator``, ``EllipsoidEstimator``,
        ``ValidatedEstimator``, :class:`~setmembership.control.kalman.KalmanEstimator`.
        It should start from the same prior as ``prior_box``. The controller
        works on this object in place.
    dbar : array_like (2,)
        Performance bound :math:`\\bar d` per joint (the strips' half-widths);
        the paper's ``(2, 4)``.
    lam : float
        Computed-torque design gain :math:`\\lambda` (default 20).
    theta0 : array_like (4,)
        Parameter in the loop at the start (the paper's ``0.5`` each).
    delay : float
        Computation delay (s) between a falsification and the new parameter
        entering the loop (default :data:`config.DEFAULT_COMPUTATION_DELAY`).
        On a sampled loop the new parameter is used from the first sample at or
        after ``t + delay`` and never at the sample whose data produced it.
        While a computation is pending, further falsifications start no new one.
    auto_reset : bool
        When a strip misses the set: ``False`` (default) skip the strip and keep
        the set; ``True`` reset the estimator to its prior and apply the strip
        there. Either way the event is recorded in :attr:`inconsistent_times`.
    switching : str
        One of :data:`SWITCHING_RULES`.
    centre : str
        One of :data:`CENTRE_METHODS`.
    prior_box : tuple of array_like, optional
        ``(lower, upper)`` into which every centre is clipped; default
        :func:`physical_prior`.
    ellipsoid_reset : str
        One of :data:`ELLIPSOID_RESETS` (also applies to a
        :class:`~setmembership.control.kalman.KalmanEstimator`, whose mean is
        then restarted at the parameter in the loop). An ellipsoid's centre is anchored to
        where it started: reset to its prior (a ball around the prior box, centre
        near ``(50, 50, 0, 0)``) the first centre after a reset is far from any
        plausible arm and the computed torque is huge (the 5 s paper scenario
        blows up within 2 ms). Recentring the ball at the parameter in the loop
        (still containing the whole prior box, so no parameter of the prior is
        lost) makes the first updates a minimal correction of the current
        parameter: the ellipsoid analogue of the LP tie-break towards the
        current ``theta``.
    falsification_tol : float
        Relative slack of the falsification test
        :math:`|u_i - Y_i\\theta| > \\bar d_i (1 + \\text{tol})`.

    theta_fallback : array_like (4,), optional
        Physical parameter put in the loop when the unfalsified set becomes
        empty (see Notes). Default: the prior's smallest-inertia point
        ``(lower_1, lower_2, 0, 0)``; a nominal parameter of the arm tracks better.

    Attributes
    ----------
    theta : ndarray (4,)
        The parameter in the loop.
    frozen : bool
        True while switching is suspended after an empty set (until the next reset).
    falsification_times : list of float
        Times at which the parameter in the loop was falsified and a new centre
        computation started (the paper's "LP solves").
    centre_costs : list of dict
        One per centre computation: ``time``, ``wall_s``, ``iterations`` (LP
        iterations, -1 when there is no LP), ``flops`` (estimated, NaN when not
        counted), ``method``, ``ok``, ``feed_wall_s`` (time spent feeding the
        strips since the previous centre, when measured).
    inconsistent_times : list of float
        Sample times at which a strip missed the unfalsified set (empty set).
    reset_times : list of float
        Times of :meth:`reset` calls (commanded resets).

    Notes
    -----
    **Empty set fallback.** When a strip misses the unfalsified set, the data
    contradict the model class (wrong torque data, a load change the reset
    schedule does not know, a ``dbar`` that is too small), so no centre
    computed from them can be trusted. The controller then (1) records the
    sample in :attr:`inconsistent_times`; (2) puts the safe parameter
    ``theta_fallback`` in the loop from the next sample on (not the parameter
    in the loop: it was computed from the data now found contradictory); (3) without ``auto_reset``, skips the offending strip
    and suspends switching (:attr:`frozen`) until the next reset; with
    ``auto_reset``, restarts the estimator from the offending sample and goes
    on switching. A computed-torque law with a fixed, physical parameter is a
    PD-plus-feedforward controller; underestimated inertias only lower its
    gains, which is why the default fallback is the prior's smallest-inertia
    point.
    """

    def __init__(self, estimator, dbar=(2.0, 4.0), lam=20.0, theta0=(0.5, 0.5, 0.5, 0.5),
                 delay=config.DEFAULT_COMPUTATION_DELAY, auto_reset=False,
                 switching="falsification", centre="auto", prior_box=None,
                 falsification_tol=1e-12, ellipsoid_reset="recentre", theta_fallback=None):
        for attr in ("update", "update_batch", "reset", "center"):
            if not hasattr(estimator, attr):
                raise ValueError(f"estimator must have '{attr}' (the estimator interface)")
        if int(getattr(estimator, "n_params", 4)) != 4:
            raise ValueError(f"estimator must have 4 parameters, got {estimator.n_params}")
        self.estimator = estimator
        self.dbar = as_positive(as_vector(dbar, "dbar", 2), "dbar").copy()
        self.lam = float(as_positive(lam, "lam", ndim=0))
        self.theta0 = as_vector(theta0, "theta0", 4).copy()
        delay = float(np.asarray(delay, dtype=float))
        if not (delay >= 0.0 and math.isfinite(delay)):
            raise ValueError(f"delay must be finite and >= 0, got {delay}")
        self.delay = delay
        self.auto_reset = bool(auto_reset)
        if switching not in SWITCHING_RULES:
            raise ValueError(f"switching must be one of {SWITCHING_RULES}, got {switching!r}")
        self.switching = switching
        if centre not in CENTRE_METHODS:
            raise ValueError(f"centre must be one of {CENTRE_METHODS}, got {centre!r}")
        self.centre = centre
        if prior_box is None:
            prior_box = physical_prior()
        lower = as_vector(prior_box[0], "prior_box lower", 4).copy()
        upper = as_vector(prior_box[1], "prior_box upper", 4).copy()
        if not (lower < upper).all():
            raise ValueError("prior_box lower must be < upper in every component")
        self.prior_lower, self.prior_upper = lower, upper
        if not (lower <= self.theta0).all() or not (self.theta0 <= upper).all():
            raise ValueError("theta0 must lie inside prior_box")
        self.falsification_tol = float(falsification_tol)
        if ellipsoid_reset not in ELLIPSOID_RESETS:
            raise ValueError(f"ellipsoid_reset must be one of {ELLIPSOID_RESETS}, got {ellipsoid_reset!r}")
        self.ellipsoid_reset = ellipsoid_reset
        if theta_fallback is not None:
            theta_fallback = as_vector(theta_fallback, "theta_fallback", 4).copy()
            if not TwoLinkArm.is_physical(theta_fallback):
                raise ValueError("theta_fallback must be physical (TwoLinkArm.is_physical)")
        self.theta_fallback = theta_fallback
        self.frozen = False
        self.kind = _estimator_kind(estimator)
        self.theta = self.theta0.copy()
        self._pending = None  # (due time, theta)
        self.clear_records()

    # ------------------------------------------------------------- records
    def clear_records(self):
        """Forget all recorded events (not the estimator's data)."""
        self.falsification_times = []
        self.centre_costs = []
        self.inconsistent_times = []
        self.reset_times = []
        self.n_falsified_samples = 0

    def restart(self):
        """Back to the initial state: ``theta0`` in the loop, estimator reset, records cleared."""
        self.theta = self.theta0.copy()
        self._pending = None
        self._reset_estimator()
        self.clear_records()

    def reset(self, t=None):
        """Discard the data (estimator back to its prior); the parameter in the loop is kept.

        This is the paper's reset at the known load-switch times.

        Parameters
        ----------
        t : float, optional
            Time of the reset, recorded in :attr:`reset_times`.
        """
        self._reset_estimator()
        if t is not None:
            self.reset_times.append(float(t))

    def _reset_estimator(self):
        est = self.estimator
        est.reset()
        self.frozen = False
        if self.ellipsoid_reset != "recentre":
            return
        if self.kind == "ellipsoid":
            far = np.maximum(self.theta - self.prior_lower, self.prior_upper - self.theta)
            est.center = self.theta
            est.shape = np.eye(4) * (float(far @ far) * (1.0 + 1e-9))
        elif self.kind == "validated":
            est.reset(center=self.theta)
        elif self.kind == "kalman":
            est.filter.x = self.theta.reshape(-1, 1).copy()

    @property
    def pending(self):
        """``(due_time, theta)`` of a computed centre not yet in the loop, or None."""
        return self._pending

    # --------------------------------------------------------- per sample API
    def control(self, q, qd, q_des, qd_des, qdd_des, t=None):
        """Computed torque with the parameter in the loop.

        A pending centre whose due time has come (``t >= due``) enters first.
        With ``t=None`` a pending centre enters unconditionally.

        Parameters
        ----------
        q, qd : array_like (2,)
            Measured joint angles and velocities.
        q_des, qd_des, qdd_des : array_like (2,)
            Desired angles, velocities and accelerations.
        t : float, optional
            Sample time (s).

        Returns
        -------
        u : ndarray (2,)
        """
        if self._pending is not None and (t is None or t >= self._pending[0] - 1e-12):
            self.theta = self._pending[1]
            self._pending = None
        return computed_torque(self.theta, q, qd, q_des, qd_des, qdd_des, self.lam)

    def is_falsified(self, Phi, y, theta=None):
        """Whether ``theta`` (default: the one in the loop) violates a strip of this sample.

        Parameters
        ----------
        Phi : array_like (2, 4)
            Regressor ``Y(q, qd, qdd)``.
        y : array_like (2,)
            Torque data.

        Returns
        -------
        bool
            True when :math:`|y_i - \\Phi_i\\theta| > \\bar d_i(1+\\text{tol})` for some ``i``.
        """
        theta = self.theta if theta is None else as_vector(theta, "theta", 4)
        res = np.abs(np.asarray(y, dtype=float) - np.asarray(Phi, dtype=float) @ theta)
        return bool((res > self.dbar * (1.0 + self.falsification_tol)).any())

    def observe(self, t, q, qd, qdd, torque, arm=None):
        """Feed one sample to the estimator and switch if the parameter in the loop is falsified.

        Parameters
        ----------
        t : float
            Sample time (s).
        q, qd, qdd : array_like (2,)
            Measured state and acceleration.
        torque : array_like (2,)
            Torque data ``u`` (applied or commanded, the caller's choice).
        arm : TwoLinkArm, optional
            Plant whose regressor is used (default a :class:`TwoLinkArm`).

        Returns
        -------
        bool
            Whether the parameter in the loop was falsified by this sample.
        """
        arm = TwoLinkArm() if arm is None else arm
        Phi = arm.regressor(q, qd, qdd)
        y = as_vector(torque, "torque", 2)
        falsified = self.is_falsified(Phi, y)
        n_empty = len(self.inconsistent_times)
        self.feed(Phi, y, np.full(2, float(t)))
        if falsified:
            self.n_falsified_samples += 1
        if len(self.inconsistent_times) > n_empty:
            self.enter_fallback(float(t))
            return falsified
        if (falsified or self.switching == "every-sample") and self._pending is None and not self.frozen:
            theta = self.compute_centre(float(t), falsified)
            if theta is not None:
                self._pending = (float(t) + self.delay, theta)
        return falsified

    def enter_fallback(self, t):
        """Empty set at time ``t``: the safe parameter enters at the next sample (see Notes).

        Returns
        -------
        ndarray (4,)
            The safe parameter (also stored as the pending centre, due at ``t``).
        """
        theta = self.safe_theta()
        self._pending = (float(t), theta)
        if not self.auto_reset:
            self.frozen = True
        return theta

    # ------------------------------------------------------ shared machinery
    def feed(self, Phi, y, times):
        """Feed strips to the estimator with this controller's inconsistency handling.

        Parameters
        ----------
        Phi : ndarray (m, 4)
        y : ndarray (m,)
        times : ndarray (m,)
            Sample time of each row (for the records).

        Returns
        -------
        ndarray of int8 (m,)
            Status of each row: an inconsistent row is ``Status.INCONSISTENT``
            (skipped) or, with ``auto_reset``, ``Status.RESET``.
        """
        Phi = np.ascontiguousarray(Phi, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        m = Phi.shape[0]
        bounds = np.ascontiguousarray(np.resize(self.dbar, m))
        statuses = np.empty(m, dtype=np.int8)
        est = self.estimator
        i = 0
        while i < m:
            try:
                st = np.asarray(est.update_batch(Phi[i:], y[i:], bounds[i:]), dtype=np.int8)
            except InconsistentDataError as err:
                # state rolled back to before the call; rows before err.row are consistent
                j = i + int(err.row)
                if j > i:
                    statuses[i:j] = np.asarray(est.update_batch(Phi[i:j], y[i:j], bounds[i:j]),
                                               dtype=np.int8)
                statuses[j] = self._handle_inconsistent_row(Phi[j], y[j], bounds[j], times[j])
                i = j + 1
                continue
            bad = np.flatnonzero((st == _INCONSISTENT) | (st == _RESET))
            if self.auto_reset:
                first = np.flatnonzero(st == _INCONSISTENT)
                if first.size:
                    j = i + int(first[0])
                    statuses[i:j] = st[: j - i]
                    for r in bad[bad < j - i]:
                        self._record_inconsistent(times[i + r])
                    statuses[j] = self._handle_inconsistent_row(Phi[j], y[j], bounds[j], times[j])
                    i = j + 1
                    continue
            statuses[i:] = st
            for r in bad:
                self._record_inconsistent(times[i + r])
            break
        return statuses

    def safe_theta(self):
        """The parameter the empty-set fallback puts in the loop (see Notes)."""
        return self.fallback_theta()

    def fallback_theta(self):
        """``theta_fallback``, or the prior's smallest-inertia point ``(lower_1, lower_2, 0, 0)``."""
        if self.theta_fallback is not None:
            return self.theta_fallback.copy()
        th = np.array([self.prior_lower[0], self.prior_lower[1], 0.0, 0.0])
        return np.clip(th, self.prior_lower, self.prior_upper)

    def _record_inconsistent(self, t):
        t = float(t)
        if not self.inconsistent_times or self.inconsistent_times[-1] != t:
            self.inconsistent_times.append(t)


    def _handle_inconsistent_row(self, phi, y, bound, t):
        self._record_inconsistent(t)
        if not self.auto_reset:
            return _INCONSISTENT
        self._reset_estimator()
        try:
            code = int(self.estimator.update(phi, float(y), float(bound)))
        except InconsistentDataError:
            return _INCONSISTENT
        return _RESET if code != _INCONSISTENT else _INCONSISTENT

    def compute_centre(self, t, falsified=True, flops=math.nan, feed_wall_s=0.0):
        """The estimator's centre, clipped into the prior box, with its cost recorded.

        Parameters
        ----------
        t : float
            Time of the computation (recorded).
        falsified : bool
            Whether it was triggered by a falsification (recorded in
            :attr:`falsification_times`).
        flops : float
            Estimated flops to record (the ellipsoid path passes the updates'
            count since the previous centre).
        feed_wall_s : float
            Wall time spent feeding the strips that preceded this centre
            (recorded as ``feed_wall_s``).

        Returns
        -------
        ndarray (4,) or None
            None when the estimator gave a non-finite centre (the parameter in
            the loop is then kept).
        """
        if falsified:
            self.falsification_times.append(float(t))
        est = self.estimator
        method = self.centre
        if method == "auto":
            method = "chebyshev" if self.kind == "polytope" else "center"
        iterations = -1
        t0 = time.perf_counter()
        try:
            if method == "chebyshev":
                c, _radius = est.chebyshev_center(reference=self.theta)
            elif method == "minimax":
                c = est.minimax_center()
            else:
                c = est.center
        except InconsistentDataError:  # an empty set reached the centre: keep theta
            c = np.full(4, np.nan)
        wall = time.perf_counter() - t0
        last = getattr(est, "last_solve", None)
        if method in ("chebyshev",) or self.kind == "validated":
            if isinstance(last, dict):
                for key in ("iterations", "nit", "lp_iterations"):
                    if key in last:
                        iterations = int(last[key])
                        break
        c = np.array(c, dtype=float, copy=True).reshape(-1)
        ok = c.shape == (4,) and bool(np.isfinite(c).all())
        self.centre_costs.append({"time": float(t), "wall_s": wall, "iterations": iterations,
                                  "flops": float(flops), "method": method, "ok": ok,
                                  "feed_wall_s": float(feed_wall_s)})
        if not ok:
            return None
        return np.clip(c, self.prior_lower, self.prior_upper)

    def __repr__(self):
        return (f"UnfalsifiedController(estimator={type(self.estimator).__name__}, "
                f"dbar={self.dbar.tolist()}, lam={self.lam}, delay={self.delay}, "
                f"auto_reset={self.auto_reset}, switching={self.switching!r}, centre={self.centre!r})")
