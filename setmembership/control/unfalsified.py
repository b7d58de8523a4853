"""Unfalsified adaptive computed-torque control (Tsao and Safonov) on any mechanical plant.

Each sample of a mechanical plant gives one strip per joint,

.. math::

    \\{\\theta : |u_i - Y_i(q, \\dot q, \\ddot q)\\,\\theta| \\le \\bar d_i\\}, \\qquad i = 1, \\dots, n_{dof},

whose intersection with the prior :math:`\\Theta_0` is the *unfalsified set*:
the parameters whose computed-torque law would have met the performance goal
:math:`|u - Y\\theta| \\le \\bar d` on every sample since the last reset.
:class:`UnfalsifiedController` feeds these strips to any estimator of the
library (and to :class:`~setmembership.estimators.kalman.KalmanEstimator`), keeps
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
* anything else of the estimator protocol
  (:class:`~setmembership.estimators.base.Estimator`): ``estimator.center``.

**The point that enters the loop** (``centre`` and ``reference``):

=================================  =====================================  ==========================
point                              options                                cost per falsification
=================================  =====================================  ==========================
the recursive set's own centre     ``centre="center"`` (``"auto"`` for    free (ellipsoid); one
(ellipsoid, parallelotope)         these estimators)                      n x n solve (parallelotope)
Chebyshev centre, ties to the      ``centre="chebyshev"`` (``"auto"``     an LP over the set's faces
parameter in the loop (the paper)  for the polytopes)                     (all strips since a reset)
Chebyshev centre, ties to the      ``centre="chebyshev",                  the same
estimator's default reference      reference="own"``
Chebyshev centre, ties to a        ``centre="chebyshev",                  the same, plus the
recursive set's centre             reference=EllipsoidEstimator(...)``    companion's updates
interval-hull midpoint             ``centre="minimax"``                   2n extents (parallelotope)
                                                                          or 2n LPs (polytope)
the point of the set nearest (L1)  ``centre="nearest",                    a containment test; an LP
to a companion's estimate          reference=estimator``                  when the estimate is outside
=================================  =====================================  ==========================

``centre="nearest"`` (estimators with ``nearest_point``: the all-strips
polytope) puts in the loop the point of the unfalsified set closest to the
reference (``reference="theta"``: the parameter in the loop, the smallest
change; a companion: its estimate, e.g. a recursive least-squares estimate,
which is returned as it is whenever the data since the reset do not falsify
it). The loop thus gets the guarantee of the set (the point meets every strip
since the reset) and the tracking of the point estimate.

A ``reference`` estimator is a *companion*: it is given the same strips as
``estimator`` (with its own inconsistency policy, which should be
``"status"``) and reset with it; only its ``center`` is used, as the point
the Chebyshev LP's ties are broken towards (a centre inside the exact set
that follows the data, where the parameter in the loop lags a falsification
behind). Which point tracks best is a question of measurement: see the robots
page of the documentation.

The switching rule itself (falsification test, delay, freeze after an empty
set, resets) is :mod:`setmembership.control.switching`, compiled steps over a
named state that this controller owns and that the compiled closed loop of
:func:`setmembership.simulate.simulate` runs too.

Traps handled (known traps of the paper's scenario):

* **Empty unfalsified set.** A strip that misses the estimator's set (every
  parameter falsified: typical when the *commanded* torque of a lagging
  actuator is used as data) never raises inside the controller and never
  produces a bogus parameter. The event is recorded (:attr:`inconsistent_times`)
  and, by default, the offending strip is skipped: the parameter in the loop is
  kept, the set keeps the data it had. With ``auto_reset=True`` the estimator
  instead goes back to the prior, restarts from the offending sample and the
  most recent ones, and its centre enters the loop (a sudden load change
  detected from the data alone).
* **Centres near 0 / outside the physics.** Every centre is clipped into
  ``prior_box`` (default the plant's ``physical_prior_box()``; for the
  two-link arm ``th1 >= 0.2``, ``th2 >= 0.1``), so the parameter in the loop
  never reaches :math:`\\theta = 0` (``u = 0``, never falsified by its own
  data). Build the estimator on the same prior (:func:`physical_prior`).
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
from ..estimators.base import default_centre, is_compiled, reset_at
from ..status import InconsistentDataError, Status
from . import switching as sw
from .computed_torque import computed_torque

__all__ = ["UnfalsifiedController", "physical_prior", "CENTRE_METHODS", "REFERENCES", "SWITCHING_RULES",
           "ellipsoid_update_flops", "parallelotope_update_flops", "ELLIPSOID_RESETS"]

#: Accepted values of ``centre``: ``"auto"`` picks by estimator type (see module doc).
CENTRE_METHODS = ("auto", "chebyshev", "minimax", "center", "nearest")

#: Accepted strings of ``reference`` (the Chebyshev centre's tie-break): the parameter
#: in the loop (the paper), or the estimator's own default (``reference=None``).
REFERENCES = ("theta", "own")

#: ``"falsification"``: switch only when the parameter in the loop is falsified
#: (the paper); ``"every-sample"``: certainty equivalence, the newest centre after
#: every sample (e.g. for the Kalman baseline).
SWITCHING_RULES = ("falsification", "every-sample")

#: How an estimator is reset: ``"recentre"`` (default) restarted around the
#: parameter in the loop (an ellipsoid: the smallest ball centred there that
#: contains ``prior_box``); ``"prior"`` the estimator's own prior.
ELLIPSOID_RESETS = ("recentre", "prior")

_INCONSISTENT = int(Status.INCONSISTENT)
_RESET = int(Status.RESET)
_ESTIMATOR_MEMBERS = ("n_params", "update", "update_batch", "reset", "copy", "center", "contains",
                      "interval_hull")


def ellipsoid_update_flops(n, updated=True):
    """Estimated floating-point operations of one Fogel-Huang strip update.

    Counted from :func:`setmembership.kernels.ud_update` (the factored shape):
    the prediction error with its magnitude, :math:`f = U^T\\varphi` with the
    rounding bound of :math:`f`, :math:`D f` and :math:`G`: ``2 n^2 + 8 n``;
    the decisions about 20. A strip that cuts adds the tightening and the
    weight (about 25), the pivot check ``2n`` and Bierman's update with the
    centre, ``2 n^2 + 8 n + 10``. Divisions and square roots count as one
    operation each.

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
    base = 2 * n * n + 8 * n + 20
    if not updated:
        return float(base)
    return float(base + 2 * n * n + 10 * n + 35)


def parallelotope_update_flops(n, updated=True):
    """Estimated floating-point operations of one parallelotope strip update.

    Counted from :func:`setmembership.kernels.parallelotope.par_update`: the
    certified extent (:math:`a = M^T\\varphi`, ``2 n^2``; the residual
    :math:`\\varphi - R^T a` with its rounding bound, ``4 n^2``; the range,
    ``12 n``) and the decisions, about ``6 n^2 + 15 n + 20``. A strip that
    cuts adds the overflow check and the Sherman-Morrison update of ``M``
    (``4 n^2``), the bound ``H`` (``6 n^2``) and the refresh of ``M`` every
    ``n`` updates (about ``3 n^2`` per update): ``13 n^2 + 10 n + 20``.

    Parameters
    ----------
    n : int
        Number of parameters.
    updated : bool
        Whether the strip changed the parallelotope.

    Returns
    -------
    float
    """
    base = 6 * n * n + 15 * n + 20
    if not updated:
        return float(base)
    return float(base + 13 * n * n + 10 * n + 20)


def physical_prior(bound=config.PRIOR_BOUND, min_inertia=config.PRIOR_MIN_INERTIA):
    """The paper's prior box with the lower bounds that keep the two-link arm's inertia positive.

    ``[-bound, bound]^4`` (the paper's ``Theta0`` for ``bound = 100``) with
    ``th1 >= 2 min_inertia`` and ``th2 >= min_inertia``
    (:meth:`~setmembership.plants.two_link.TwoLinkArm.physical_prior_box`).
    Other plants have their own ``physical_prior_box``.

    Returns
    -------
    lower, upper : ndarray (4,)
    """
    from ..plants.two_link import TwoLinkArm

    return TwoLinkArm.physical_prior_box(bound, min_inertia)


def _default_plant():
    from ..plants.two_link import TwoLinkArm

    return TwoLinkArm()


class UnfalsifiedController:
    """Unfalsified adaptive computed-torque controller for a mechanical plant.

    Parameters
    ----------
    estimator : Estimator
        Any object of the estimator protocol
        (:class:`~setmembership.estimators.base.Estimator`): ``PolytopeEstimator``,
        ``EllipsoidEstimator``, ``ValidatedEstimator``,
        :class:`~setmembership.estimators.kalman.KalmanEstimator`. It should
        start from the same prior as ``prior_box``. The controller works on
        this object in place.
    dbar : array_like (n_dof,), optional
        Performance bound :math:`\\bar d` per joint (the strips' half-widths).
        Default: the paper's ``(2, 4)`` for the default plant; required for
        other plants.
    lam : float
        Computed-torque design gain :math:`\\lambda` (default 20).
    theta0 : array_like (n_params,), optional
        Parameter in the loop at the start. Default: the paper's ``0.5`` each
        for the default plant, the safe parameter (``theta_fallback``) otherwise.
    delay : float
        Computation delay (s) between a falsification and the new parameter
        entering the loop (default :data:`config.DEFAULT_COMPUTATION_DELAY`).
        On a sampled loop the new parameter is used from the first sample at or
        after ``t + delay`` and never at the sample whose data produced it.
        While a computation is pending, further falsifications start no new one.
    auto_reset : bool
        When a strip misses the set: ``False`` (default) skip the strip and keep
        the set; ``True`` restart the estimator from its prior with the
        offending sample and re-apply the most recent samples (see
        ``replay_samples``). Either way the event is recorded in
        :attr:`inconsistent_times`.
    switching : str
        One of :data:`SWITCHING_RULES`.
    centre : str
        One of :data:`CENTRE_METHODS`.
    prior_box : tuple of array_like, optional
        ``(lower, upper)`` into which every centre is clipped; default the
        plant's ``physical_prior_box()``.
    ellipsoid_reset : str
        One of :data:`ELLIPSOID_RESETS` (through
        :func:`~setmembership.estimators.base.reset_at`, which also restarts a
        validated or Kalman estimator at the parameter in the loop). An
        ellipsoid's centre is anchored to where it started: reset to its prior
        (a ball around the prior box, centre near ``(50, 50, 0, 0)`` for the
        two-link arm) the first centre after a reset is far from any plausible
        arm and the computed torque is huge (the 5 s paper scenario blows up
        within 2 ms). Recentring the ball at the parameter in the loop (still
        containing the whole prior box, so no parameter of the prior is lost)
        makes the first updates a minimal correction of the current parameter:
        the ellipsoid analogue of the LP tie-break towards the current ``theta``.
    falsification_tol : float
        Relative slack of the falsification test
        :math:`|u_i - Y_i\\theta| > \\bar d_i (1 + \\text{tol})`.
    theta_fallback : array_like (n_params,), optional
        Physical parameter put in the loop when the unfalsified set becomes
        empty (see Notes). Default: the plant's ``safe_parameter(lower, upper)``
        (two-link arm: the prior's smallest-inertia point ``(lower_1, lower_2,
        0, 0)``); a nominal parameter of the arm tracks better.
    plant : MechanicalPlant, optional
        The plant whose regressor gives the strips and the computed torque
        :math:`Y(q, \\dot q, v)\\theta` (default: Tsao and Safonov's two-link arm).
    replay_samples : int
        With ``auto_reset``: after a restart, re-apply up to this many of the
        most recent samples, newest first (default
        :data:`config.AUTO_RESET_REPLAY_SAMPLES`; 0: none). See Notes.
    reference : str or Estimator
        With ``centre="chebyshev"``: the point the LP's ties are broken
        towards: ``"theta"`` (default, the parameter in the loop),
        ``"own"`` (the estimator's default), or a companion estimator of the
        same size, fed the same strips and reset with this one, whose
        ``center`` is the reference (not with ``auto_reset``). With
        ``centre="nearest"``: the point whose nearest point of the set enters
        the loop (``"own"`` is the parameter in the loop too). See the module notes.

    Attributes
    ----------
    theta : ndarray (n_params,)
        The parameter in the loop (a copy; assigning sets it).
    frozen : bool
        True while switching is suspended after an empty set (until the next reset).
    state : SwitchState
        The switching rule's state (:mod:`setmembership.control.switching`).
    falsification_times : list of float
        Times at which the parameter in the loop was falsified and a new centre
        computation started (the paper's "LP solves").
    centre_costs : list of dict
        One per centre computation: ``time``, ``wall_s`` (NaN when not
        measured: the compiled ellipsoid centre is free, its cost is the
        per-sample update), ``iterations`` (LP iterations, -1 when there is no
        LP), ``flops`` (estimated, NaN when not counted), ``method``, ``ok``,
        ``feed_wall_s`` (time spent feeding the strips since the previous
        centre, when measured).
    inconsistent_times : list of float
        Sample times at which a strip missed the unfalsified set (empty set).
    reset_times : list of float
        Times of :meth:`reset` calls (commanded resets).
    n_falsified_samples : int
        Samples that falsified the parameter in the loop.

    Notes
    -----
    **Empty set fallback.** When a strip misses the unfalsified set, the data
    contradict the model class (wrong torque data, a load change the reset
    schedule does not know, a ``dbar`` that is too small), so no centre
    computed from them can be trusted. The controller then (1) records the
    sample in :attr:`inconsistent_times`; without ``auto_reset`` it (2) puts
    the safe parameter ``theta_fallback`` in the loop from the next sample on
    (not the parameter in the loop: it was computed from the data now found
    contradictory) and (3) skips the offending strip, gives the estimator no
    more data and suspends switching (:attr:`frozen`) until the next reset.
    With ``auto_reset`` the data are taken as a change of the load: the
    estimator restarts from the offending sample (see below), a centre of the
    restarted set is computed at once and enters after the computation delay
    (instead of the safe parameter: that set rests on the new data only, as
    after a commanded reset at a known switch time), and switching goes on.

    **Restart with re-application** (``auto_reset``). A load jump at sample
    :math:`k_j` is found only at the first sample :math:`k_d \\ge k_j` whose
    strips miss the old set; samples :math:`k_j, \\dots, k_d - 1` belong to
    the new load but were spent shrinking the old set. The restarted set
    therefore takes, in order, the offending strip, the other strips of
    sample :math:`k_d`, then samples :math:`k_d - 1, k_d - 2, \\dots` as
    wholes (at most ``replay_samples``, none from before the last reset or
    restart), stopping at the first sample inconsistent with it,

    .. math::

        \\Theta_0 \\cap S_{k_d} \\cap S_{k_d - 1} \\cap \\dots \\cap S_{k_d - r},
        \\qquad S_{k_d - r - 1} \\cap (\\cdot) = \\emptyset ,

    where :math:`S_k` is the intersection of the strips of sample :math:`k`:
    that sample predates the jump (a pre-jump sample that happens to be
    consistent with the restarted set is taken too; the first one that is not
    ends the search). With a drift bound each re-applied sample is preceded by
    its drift step (the parameter moves within the same symmetric bound going
    back in time). The compiled loop of :func:`setmembership.simulate.simulate`
    and :meth:`feed` make the same decisions.

    A computed-torque law with a fixed, physical parameter
    is a PD-plus-feedforward controller; underestimated inertias only lower its
    gains, which is why the default fallback is the prior's smallest-inertia
    point.
    """

    def __init__(self, estimator, dbar=None, lam=20.0, theta0=None,
                 delay=config.DEFAULT_COMPUTATION_DELAY, auto_reset=False,
                 switching="falsification", centre="auto", prior_box=None,
                 falsification_tol=config.FALSIFICATION_TOL, ellipsoid_reset="recentre", theta_fallback=None,
                 plant=None, replay_samples=config.AUTO_RESET_REPLAY_SAMPLES, reference="theta"):
        for attr in _ESTIMATOR_MEMBERS:
            if not hasattr(estimator, attr):
                raise ValueError(f"estimator must have '{attr}' (the estimator protocol, "
                                 "setmembership.estimators.base.Estimator)")
        default_plant = plant is None
        self.plant = _default_plant() if default_plant else plant
        for attr in ("n_dof", "n_params", "regressor"):
            if not hasattr(self.plant, attr):
                raise ValueError(f"plant must have '{attr}' (a MechanicalPlant)")
        n = int(estimator.n_params)
        if n != int(self.plant.n_params):
            raise ValueError(f"estimator must have the plant's {self.plant.n_params} parameters, got {n}")
        self.estimator = estimator
        self.n_params = n
        self.n_dof = int(self.plant.n_dof)
        if dbar is None:
            if not default_plant:
                raise ValueError(f"dbar is required (one bound per joint, {self.n_dof}) for {self.plant!r}")
            dbar = (2.0, 4.0)
        self.dbar = as_positive(as_vector(dbar, "dbar", self.n_dof), "dbar").copy()
        self.lam = float(as_positive(lam, "lam", ndim=0))
        delay = float(np.asarray(delay, dtype=float))
        if not (delay >= 0.0 and math.isfinite(delay)):
            raise ValueError(f"delay must be finite and >= 0, got {delay}")
        self.delay = delay
        self.auto_reset = bool(auto_reset)
        replay = np.asarray(replay_samples)
        if replay.ndim != 0 or not np.isreal(replay) or not (replay >= 0) or int(replay) != replay:
            raise ValueError(f"replay_samples must be an integer >= 0, got {replay_samples!r}")
        self.replay_samples = int(replay)
        # auto_reset: the strips of the most recent samples (Phi, y, bounds, times), for the restarts
        self._history = None
        if switching not in SWITCHING_RULES:
            raise ValueError(f"switching must be one of {SWITCHING_RULES}, got {switching!r}")
        self.switching = switching
        if centre not in CENTRE_METHODS:
            raise ValueError(f"centre must be one of {CENTRE_METHODS}, got {centre!r}")
        if centre == "nearest" and not hasattr(estimator, "nearest_point"):
            raise ValueError(f"centre='nearest' needs an estimator with nearest_point (e.g. PolytopeEstimator), "
                             f"got {type(estimator).__name__}")
        self.centre = centre
        if prior_box is None:
            if not hasattr(self.plant, "physical_prior_box"):
                raise ValueError(f"prior_box is required: {self.plant!r} has no physical_prior_box()")
            prior_box = self.plant.physical_prior_box()
        lower = as_vector(prior_box[0], "prior_box lower", n).copy()
        upper = as_vector(prior_box[1], "prior_box upper", n).copy()
        if not (lower < upper).all():
            raise ValueError("prior_box lower must be < upper in every component")
        self.prior_lower, self.prior_upper = lower, upper
        self.falsification_tol = float(falsification_tol)
        if ellipsoid_reset not in ELLIPSOID_RESETS:
            raise ValueError(f"ellipsoid_reset must be one of {ELLIPSOID_RESETS}, got {ellipsoid_reset!r}")
        self.ellipsoid_reset = ellipsoid_reset
        is_physical = getattr(self.plant, "is_physical", None)
        if theta_fallback is not None:
            theta_fallback = as_vector(theta_fallback, "theta_fallback", n).copy()
            if is_physical is not None and not is_physical(theta_fallback):
                raise ValueError(f"theta_fallback must be physical ({type(self.plant).__name__}.is_physical)")
        self.theta_fallback = theta_fallback
        if theta0 is None:
            theta0 = np.full(n, 0.5) if default_plant else self.fallback_theta()
        self.theta0 = as_vector(theta0, "theta0", n).copy()
        if not (lower <= self.theta0).all() or not (self.theta0 <= upper).all():
            raise ValueError("theta0 must lie inside prior_box")
        if isinstance(reference, str):
            if reference not in REFERENCES:
                raise ValueError(f"reference must be one of {REFERENCES} or an estimator, got {reference!r}")
        else:
            for attr in ("n_params", "update_batch", "reset", "center"):
                if not hasattr(reference, attr):
                    raise ValueError(f"reference must be one of {REFERENCES} or an estimator (with '{attr}')")
            if int(reference.n_params) != n:
                raise ValueError(f"reference must have the plant's {n} parameters, got {reference.n_params}")
            if self.auto_reset:
                raise ValueError("reference: a companion estimator does not go with auto_reset")
            if reference is estimator:
                raise ValueError("reference must be another estimator than estimator (or 'own')")
        self.reference = reference
        #: whether the estimator's update runs inside the compiled loop
        self.compiled = is_compiled(estimator)
        self.state = sw.new_switch_state(self.theta0)
        self._fallback = self.fallback_theta()
        #: wall time (s) spent in :meth:`feed` since the last :meth:`restart` (the estimator's and the companion's updates)
        self.feed_wall_s = 0.0

    # ------------------------------------------------------------- state
    @property
    def theta(self):
        """The parameter in the loop (a copy)."""
        return self.state.theta.copy()

    @theta.setter
    def theta(self, value):
        self.state.theta[:] = as_vector(value, "theta", self.n_params)

    @property
    def frozen(self):
        """Whether switching (and data) are suspended after an empty set, until the next reset."""
        return bool(self.state.flags["frozen"][0])

    @property
    def pending(self):
        """``(due_time, theta)`` of a computed centre not yet in the loop, or None."""
        s = self.state
        f = s.flags[0]
        return (float(f["due"]), s.pending_theta.copy()) if f["pending"] else None

    def reserve(self, n_samples):
        """Make room in the records for ``n_samples`` more samples (the compiled loop writes without checks)."""
        self.state = sw.grow_switch_state(self.state, int(n_samples) + 2)

    # ------------------------------------------------------------- records
    @property
    def falsification_times(self):
        """Times of the falsifications that started a centre computation (list of float)."""
        s = self.state
        return s.fals_log[:s.flags["n_fals"][0], 0].tolist()

    @property
    def falsification_flops(self):
        """Estimator flops counted since the previous falsification, one per falsification (list)."""
        s = self.state
        return s.fals_log[:s.flags["n_fals"][0], 1].tolist()

    @property
    def inconsistent_times(self):
        """Sample times with an empty set (list of float)."""
        s = self.state
        return s.incons_log[:s.flags["n_incons"][0]].tolist()

    @property
    def reset_times(self):
        """Times of the commanded resets (list of float)."""
        s = self.state
        return s.reset_log[:s.flags["n_reset"][0]].tolist()

    @property
    def n_falsified_samples(self):
        """Samples that falsified the parameter in the loop."""
        return int(self.state.flags["n_falsified"][0])

    @property
    def centre_costs(self):
        """One dict per centre computation (see the class attributes)."""
        s = self.state
        method = self._centre_method()
        out = []
        for row in s.centre_log[:s.flags["n_centre"][0]]:
            d = dict(zip(sw.CENTRE_COLUMNS, row.tolist()))
            d["iterations"] = int(d["iterations"])
            d["ok"] = bool(d["ok"])
            d["method"] = method
            out.append(d)
        return out

    def centre_cost_arrays(self):
        """:attr:`centre_costs` as arrays: ``{column: ndarray}`` (``iterations`` int64, ``ok`` bool)."""
        s = self.state
        log = s.centre_log[:s.flags["n_centre"][0]]
        out = {name: log[:, i].copy() for i, name in enumerate(sw.CENTRE_COLUMNS)}
        out["iterations"] = out["iterations"].astype(np.int64)
        out["ok"] = out["ok"].astype(bool)
        return out

    def clear_records(self):
        """Forget all recorded events (not the estimator's data, not the parameter in the loop)."""
        f = self.state.flags
        for name in ("n_fals", "n_incons", "n_reset", "n_centre", "n_falsified"):
            f[name][0] = 0
        f["flops"][0] = 0.0

    def restart(self):
        """Back to the initial state: ``theta0`` in the loop, estimator reset, records cleared."""
        self.state = sw.new_switch_state(self.theta0, self.state.incons_log.shape[0])
        self._history = None
        self.feed_wall_s = 0.0
        self._reset_estimator()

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
            self.state = sw.grow_switch_state(self.state, 1)
            sw.reset_event(self.state.flags[0], self.state.reset_log, float(t))

    def _reset_estimator(self):
        self.state.flags["frozen"][0] = False
        if not isinstance(self.reference, str):
            reset_at(self.reference, self.state.theta.copy(), self.prior_lower, self.prior_upper)
        if self.ellipsoid_reset == "recentre":
            reset_at(self.estimator, self.state.theta.copy(), self.prior_lower, self.prior_upper)
        else:
            self.estimator.reset()

    # --------------------------------------------------------- per sample API
    def control(self, q, qd, q_des, qd_des, qdd_des, t=None):
        """Computed torque :math:`Y(q, \\dot q, v)\\theta` with the parameter in the loop.

        A pending centre whose due time has come (``t >= due``) enters first.
        With ``t=None`` a pending centre enters unconditionally.

        Parameters
        ----------
        q, qd : array_like (n_dof,)
            Measured joint positions and velocities.
        q_des, qd_des, qdd_des : array_like (n_dof,)
            Desired positions, velocities and accelerations.
        t : float, optional
            Sample time (s).

        Returns
        -------
        u : ndarray (n_dof,)
        """
        s = self.state
        sw.begin_sample(s.theta, s.pending_theta, s.flags[0], math.inf if t is None else float(t))
        return computed_torque(self.state.theta, q, qd, q_des, qd_des, qdd_des, self.lam, plant=self.plant)

    def is_falsified(self, Phi, y, theta=None):
        """Whether ``theta`` (default: the one in the loop) violates a strip of this sample.

        Parameters
        ----------
        Phi : array_like (n_dof, n_params)
            Regressor ``Y(q, qd, qdd)``.
        y : array_like (n_dof,)
            Torque data.

        Returns
        -------
        bool
            True when :math:`|y_i - \\Phi_i\\theta| > \\bar d_i(1+\\text{tol})` for some ``i``.
        """
        theta = self.state.theta if theta is None else as_vector(theta, "theta", self.n_params)
        Phi = np.ascontiguousarray(Phi, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        return bool(sw.is_falsified(theta, Phi, y, self.dbar, self.falsification_tol))

    def observe(self, t, q, qd, qdd, torque, arm=None):
        """Feed one sample to the estimator and switch if the parameter in the loop is falsified.

        Parameters
        ----------
        t : float
            Sample time (s).
        q, qd, qdd : array_like (n_dof,)
            Measured state and acceleration.
        torque : array_like (n_dof,)
            Torque data ``u`` (applied or commanded, the caller's choice).
        arm : MechanicalPlant, optional
            Plant whose regressor is used (default: the controller's ``plant``).

        Returns
        -------
        bool
            Whether the parameter in the loop was falsified by this sample.
        """
        plant = self.plant if arm is None else arm
        Phi = np.ascontiguousarray(plant.regressor(q, qd, qdd), dtype=float)
        y = np.ascontiguousarray(as_vector(torque, "torque", self.n_dof))
        return self.observe_rows(float(t), Phi, y)

    def observe_rows(self, t, Phi, y):
        """:meth:`observe` on a sample given as its strips ``(Phi, y)`` (rows: joints).

        Parameters
        ----------
        t : float
        Phi : ndarray (n_dof, n_params)
        y : ndarray (n_dof,)

        Returns
        -------
        bool
            Whether the parameter in the loop was falsified.
        """
        self.state = s = sw.grow_switch_state(self.state, 2)
        t = float(t)
        fals = bool(sw.sample_falsified(s.theta, s.flags[0], Phi, y, self.dbar, self.falsification_tol))
        empty = False
        if not s.flags["frozen"][0]:
            n_empty = int(s.flags["n_incons"][0])
            self.feed(Phi, y, np.full(Phi.shape[0], t))
            s = self.state
            empty = int(s.flags["n_incons"][0]) > n_empty
        action = sw.after_data(s.pending_theta, s.flags[0], s.fals_log, t, fals, empty,
                               self.switching == "every-sample", self.auto_reset, self._fallback)
        if action == sw.NEED_CENTRE:
            flops = float(s.fals_log[s.flags["n_fals"][0] - 1, 1]) if fals else math.nan
            self.compute_centre(t, t + self.delay, flops=flops)
        return fals

    # ------------------------------------------------------ shared machinery
    def feed(self, Phi, y, times):
        """Feed strips to the estimator with this controller's inconsistency handling.

        Parameters
        ----------
        Phi : ndarray (m, n_params)
        y : ndarray (m,)
        times : ndarray (m,)
            Sample time of each row (for the records).

        Returns
        -------
        ndarray of int8 (m,)
            Status of each row: an inconsistent row is ``Status.INCONSISTENT``
            (skipped) or, with ``auto_reset``, ``Status.RESET``; the empty sets
            are logged in :attr:`inconsistent_times`.

        Notes
        -----
        Rows with the same time are one sample. With ``auto_reset`` an
        inconsistent row restarts the estimator with its sample and re-applies
        the most recent samples (this call's and the previous calls', see the
        class Notes), as the compiled loop does. An estimator with a drift
        option (``estimator.drift`` not None) gets one sample per call, so that
        its drift step comes once per sample, as in the compiled loop.
        """
        t0 = time.perf_counter()
        try:
            return self._feed(Phi, y, times)
        finally:
            self.feed_wall_s += time.perf_counter() - t0

    def _feed(self, Phi, y, times):
        Phi = np.ascontiguousarray(Phi, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        times = np.ascontiguousarray(np.resize(np.asarray(times, dtype=float), Phi.shape[0]))
        m = Phi.shape[0]
        self.state = sw.grow_switch_state(self.state, m)
        bounds = np.ascontiguousarray(np.resize(self.dbar, m))
        self._feed_companion(Phi, y, bounds)
        if self.centre == "nearest" and not isinstance(self.reference, str) and m:
            # the companion's new estimate, if the set holds it, spares the estimator the LP that
            # decides whether the new strips empty the set (offer_witness checks it exactly)
            offer = getattr(self.estimator, "offer_witness", None)
            if offer is not None:
                offer(self.reference.center)
        if getattr(self.estimator, "drift", None) is None or m == 0:
            statuses = self._feed_rows(Phi, y, bounds, times)
            if self.auto_reset:
                self._remember(Phi, y, bounds, times)
            return statuses
        statuses = np.empty(m, dtype=np.int8)
        starts = np.flatnonzero(np.r_[True, times[1:] != times[:-1]])
        for a, b in zip(starts, np.r_[starts[1:], m]):
            statuses[a:b] = self._feed_rows(Phi[a:b], y[a:b], bounds[a:b], times[a:b])
            if self.auto_reset:
                self._remember(Phi[a:b], y[a:b], bounds[a:b], times[a:b])
        return statuses

    def _feed_companion(self, Phi, y, bounds):
        """The same strips to a companion ``reference`` estimator (its statuses are its own business)."""
        ref = self.reference
        if isinstance(ref, str) or Phi.shape[0] == 0:
            return
        if getattr(ref, "drift", None) is not None:
            n = self.n_dof
            ref.update_batch(Phi, y, bounds, rows_per_sample=n)
        else:
            ref.update_batch(Phi, y, bounds)

    def _feed_rows(self, Phi, y, bounds, times):
        """:meth:`feed` on prepared arrays (one sample at a time for a drifting estimator)."""
        m = Phi.shape[0]
        statuses = np.empty(m, dtype=np.int8)
        est = self.estimator
        kw = self._sample_kw(m)
        i = 0
        while i < m:
            try:
                st = np.asarray(est.update_batch(Phi[i:], y[i:], bounds[i:], **kw), dtype=np.int8)
            except InconsistentDataError as err:
                # state rolled back to before the call; rows before err.row are consistent
                j = i + int(err.row)
                if j > i:
                    statuses[i:j] = np.asarray(est.update_batch(Phi[i:j], y[i:j], bounds[i:j], **kw),
                                               dtype=np.int8)
                if self.auto_reset:
                    i = self._restart_and_replay(Phi, y, bounds, times, j, statuses)
                else:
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
                        sw.log_inconsistent(self.state.flags[0], self.state.incons_log, float(times[i + r]))
                    i = self._restart_and_replay(Phi, y, bounds, times, j, statuses)
                    continue
            statuses[i:] = st
            for r in bad:
                sw.log_inconsistent(self.state.flags[0], self.state.incons_log, float(times[i + r]))
            break
        return statuses

    # ------------------------------------------------ restart with re-application
    def _remember(self, Phi, y, bounds, times):
        """Keep the strips of the last ``replay_samples`` samples (plus this call's) for the restarts."""
        h = self._history
        if h is not None:
            Phi, y, bounds, times = (np.concatenate([a, b]) for a, b in zip(h, (Phi, y, bounds, times)))
        keep = self.replay_samples
        if keep == 0 or times.shape[0] == 0:
            self._history = None
            return
        starts = np.flatnonzero(np.r_[True, times[1:] != times[:-1]])  # first row of each sample
        first = int(starts[-keep]) if starts.shape[0] > keep else 0
        self._history = tuple(np.ascontiguousarray(a[first:]) for a in (Phi, y, bounds, times))

    def _sample_kw(self, rows):
        # an estimator with a drift option: one drift step before the sample's rows (as the compiled loop)
        return {"rows_per_sample": rows} if getattr(self.estimator, "drift", None) is not None else {}

    def _apply_sample(self, Phi, y, bounds):
        """Apply one sample's strips if none of them misses the set (tried on a copy first); whether applied."""
        trial = self.estimator.copy()
        try:
            st = np.asarray(trial.update_batch(Phi, y, bounds, **self._sample_kw(Phi.shape[0])))
        except InconsistentDataError:
            return False
        if ((st == _INCONSISTENT) | (st == _RESET)).any():
            return False
        self.estimator.update_batch(Phi, y, bounds, **self._sample_kw(Phi.shape[0]))
        return True

    def _restart_and_replay(self, Phi, y, bounds, times, j, statuses):
        """``auto_reset``: row ``j`` missed the set; restart with its sample, re-apply recent samples.

        The same steps as the compiled loop
        (:func:`setmembership.simulate._restart_and_replay`): the estimator
        restarts (:meth:`_reset_estimator`); the offending row, then the
        other rows of its sample, are applied (``statuses`` of those rows are
        written: ``RESET`` for row ``j``); then the previous samples, newest
        first, each as a whole, at most ``replay_samples``, none from before
        the last reset or restart, stopping at the first one that misses the
        set. Returns the index of the first row after the sample.
        """
        m = Phi.shape[0]
        tj = times[j]
        a = j
        while a > 0 and times[a - 1] == tj:
            a -= 1
        b = j + 1
        while b < m and times[b] == tj:
            b += 1
        f = self.state.flags[0]
        sw.log_inconsistent(f, self.state.incons_log, float(tj))
        self._reset_estimator()
        order = [j] + [r for r in range(a, b) if r != j]
        try:
            st = np.asarray(self.estimator.update_batch(Phi[order], y[order], bounds[order],
                                                        **self._sample_kw(len(order))), dtype=np.int8)
        except InconsistentDataError:  # a "raise" estimator: apply the rows one by one, skipping misses
            st = np.empty(len(order), dtype=np.int8)
            for r, row in enumerate(order):
                try:
                    st[r] = int(self.estimator.update(Phi[row], float(y[row]), float(bounds[row])))
                except InconsistentDataError:
                    st[r] = _INCONSISTENT
        for r, row in enumerate(order):
            code = int(st[r])
            if r == 0:
                code = _RESET if code != _INCONSISTENT else _INCONSISTENT
            elif code == _INCONSISTENT:
                sw.log_inconsistent(f, self.state.incons_log, float(tj))
            statuses[row] = code
        if self.replay_samples > 0:
            h = self._history
            parts = [(Phi[:a], y[:a], bounds[:a], times[:a])] if h is None else \
                [h, (Phi[:a], y[:a], bounds[:a], times[:a])]
            hP, hy, hb, ht = (np.concatenate([p[i] for p in parts]) for i in range(4))
            end, done = ht.shape[0], 0
            while end > 0 and done < self.replay_samples and bool(sw.replay_allowed(f, float(ht[end - 1]))):
                start = end - 1
                while start > 0 and ht[start - 1] == ht[end - 1]:
                    start -= 1
                if not self._apply_sample(hP[start:end], hy[start:end], hb[start:end]):
                    break
                end, done = start, done + 1
        f["replay_from"] = float(tj)
        return b

    def safe_theta(self):
        """The parameter the empty-set fallback puts in the loop (see Notes)."""
        return self.fallback_theta()

    def fallback_theta(self):
        """``theta_fallback``, or the plant's ``safe_parameter(lower, upper)`` (the prior's lower corner without one)."""
        if self.theta_fallback is not None:
            return self.theta_fallback.copy()
        safe = getattr(self.plant, "safe_parameter", None)
        th = safe(self.prior_lower, self.prior_upper) if safe is not None else self.prior_lower.copy()
        return np.clip(np.asarray(th, dtype=float), self.prior_lower, self.prior_upper)

    def _handle_inconsistent_row(self, phi, y, bound, t):
        # without auto_reset: the row is skipped and logged (auto_reset: _restart_and_replay)
        sw.log_inconsistent(self.state.flags[0], self.state.incons_log, float(t))
        return _INCONSISTENT

    def _centre_method(self):
        return default_centre(self.estimator) if self.centre == "auto" else self.centre

    def compute_centre(self, t, due, flops=math.nan, feed_wall_s=0.0):
        """The estimator's centre, clipped into the prior box, scheduled at ``due``, with its cost recorded.

        Called after :func:`~setmembership.control.switching.after_data` (or
        :func:`~setmembership.control.switching.start_centre`) asked for a centre.

        Parameters
        ----------
        t : float
            Time of the computation (recorded).
        due : float
            Time from which the centre is used.
        flops : float
            Estimated flops to record.
        feed_wall_s : float
            Wall time spent feeding the strips that preceded this centre
            (recorded as ``feed_wall_s``).

        Returns
        -------
        ndarray (n_params,) or None
            The scheduled (clipped) centre; None when the estimator gave a
            non-finite centre (the parameter in the loop is then kept).
        """
        est = self.estimator
        method = self._centre_method()
        iterations = -1
        t0 = time.perf_counter()
        try:
            if method in ("chebyshev", "nearest"):
                ref = self.reference
                if isinstance(ref, str):
                    point = self.state.theta.copy() if ref == "theta" else None
                else:
                    point = ref.center
                if method == "nearest":
                    c = est.nearest_point(self.state.theta.copy() if point is None else point)
                else:
                    c, _radius = est.chebyshev_center(reference=point)
            elif method == "minimax":
                c = est.minimax_center()
            else:
                c = est.center
        except InconsistentDataError:  # an empty set reached the centre: keep theta
            c = np.full(self.n_params, np.nan)
        wall = time.perf_counter() - t0
        last = getattr(est, "last_solve", None)
        if isinstance(last, dict) and (method in ("chebyshev", "nearest") or "fallback" in last):
            for key in ("iterations", "nit", "lp_iterations"):
                if key in last:
                    iterations = int(last[key])
                    break
        c = np.array(c, dtype=float, copy=True).reshape(-1)
        if c.shape != (self.n_params,):
            c = np.full(self.n_params, np.nan)
        self.state = s = sw.grow_switch_state(self.state, 1)
        ok = sw.accept_centre(s.pending_theta, s.flags[0], s.centre_log, float(t), c, self.prior_lower,
                              self.prior_upper, float(due), float(flops), wall, float(iterations),
                              float(feed_wall_s))
        return s.pending_theta.copy() if ok else None

    def __repr__(self):
        return (f"UnfalsifiedController(estimator={type(self.estimator).__name__}, "
                f"dbar={self.dbar.tolist()}, lam={self.lam}, delay={self.delay}, "
                f"auto_reset={self.auto_reset}, switching={self.switching!r}, centre={self.centre!r}"
                + ("" if isinstance(self.reference, str) and self.reference == "theta" else
                   f", reference={self.reference if isinstance(self.reference, str) else type(self.reference).__name__}")
                + ")")
