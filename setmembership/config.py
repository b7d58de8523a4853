"""Defaults and tolerances, in one place.

Every numerical tolerance the library uses is defined here so that it can be
read, documented and (if really needed) changed in one spot. The values are
plain module attributes; functions read them at call time unless the value is
baked into a constructor default.
"""

__all__ = [
    "DEFAULT_METHOD",
    "DEFAULT_ON_INCONSISTENT",
    "SAFETY_INFLATION",
    "CONTAINS_TOL",
    "SPD_SYMMETRY_RTOL",
    "LP_TIE_RTOL",
    "LP_FEASIBILITY_TOL",
    "VALIDATION_TOL",
    "DEFAULT_COMPUTATION_DELAY",
    "DEFAULT_SAMPLE_TIME",
    "MIN_STRIP_RATIO",
    "DASGUPTA_HUANG_MAX_WEIGHT",
    "POLYTOPE_VOLUME_MAX_DIM",
    "ROUNDING_GUARD",
    "POLYTOPE_DEGENERATE_RTOL",
    "LP_SOLVER_TOL",
    "PROJECTION_MAX_LPS",
    "PROJECTION_RTOL",
    "PRIOR_MIN_INERTIA",
    "PRIOR_BOUND",
    "STANDARD_GRAVITY",
    "BASE_PARAMETER_RTOL",
    "SIM_MAX_STATE",
    "SIM_MAX_TORQUE",
    "REPRODUCE_CONVERGED_REL_ERROR",
    "REPRODUCE_SLUGGISH_REL_ERROR",
    "REPRODUCE_LOAD_FACTOR",
    "REPRODUCE_WORKERS",
    "EXACT_VERTEX_RTOL",
    "EXACT_INCONSISTENT_RTOL",
    "EXACT_HULL_RTOL",
    "EXACT_MAX_VERTICES",
    "EXACT_MAX_FACETS",
    "PRIOR_BALL_MARGIN",
    "FALSIFICATION_TOL",
    "DUE_TIME_TOL",
    "SMALL_LP_PRIMAL_RTOL",
    "SMALL_LP_DUAL_RTOL",
    "SMALL_LP_GAP_RTOL",
    "SMALL_LP_UNIQUE_RTOL",
    "SMALL_LP_ZERO_RTOL",
    "SMALL_LP_DEGENERATE_RTOL",
    "SMALL_LP_MAX_ITER_FACTOR",
]

#: Ellipsoid update used when none is named.
DEFAULT_METHOD = "min-volume"

#: What an estimator does when a strip misses the set (everything falsified):
#: ``"raise"`` (InconsistentDataError), ``"status"`` (keep the set, return
#: Status.INCONSISTENT) or ``"reset"`` (back to the prior, then apply the strip).
DEFAULT_ON_INCONSISTENT = "raise"

#: Relative inflation of every updated ellipsoid shape. The Fogel-Huang update is
#: exact in real arithmetic; this margin (far below any practical effect on
#: volume) keeps the guarantee "truth inside" true in floating point too.
SAFETY_INFLATION = 1e-10

#: Default tolerance of ``contains`` tests: a point is inside when its
#: constraint value exceeds the boundary by at most this (relative) amount.
CONTAINS_TOL = 1e-9

#: Relative asymmetry accepted in a user-supplied shape matrix.
SPD_SYMMETRY_RTOL = 1e-10

#: Chebyshev-centre tie-break: among centres whose inscribed radius is within
#: this relative distance of the optimum, the one closest to a reference point.
LP_TIE_RTOL = 1e-6

#: Absolute slack with which an LP solution counts as feasible.
LP_FEASIBILITY_TOL = 1e-9

#: Slack (relative to the bound) allowed when a validated estimator checks that
#: its ellipsoid centre is unfalsified by the stored strips.
VALIDATION_TOL = 1e-9

#: Seconds between a falsification and the new parameter entering the loop.
DEFAULT_COMPUTATION_DELAY = 1e-3

#: Controller sampling period in seconds (1 kHz).
DEFAULT_SAMPLE_TIME = 1e-3

#: A tightened strip is never narrower than this fraction of the ellipsoid's
#: half-width along ``phi`` (a strip that only touches the ellipsoid would give
#: a singular shape); widening a strip keeps the bound sound.
MIN_STRIP_RATIO = 1e-9

#: Upper limit ``alpha < 1`` of the Dasgupta-Huang weight ``lambda``.
DASGUPTA_HUANG_MAX_WEIGHT = 0.9

#: Highest dimension in which a polytope's volume is computed exactly.
POLYTOPE_VOLUME_MAX_DIM = 8

#: Smallest inertia (kg m^2) admitted by the plants' physical priors
#: (``TwoLinkArm.physical_prior_box``: ``th2`` and ``th1 - th2``;
#: ``SingleLink.physical_prior_box``: ``J``). Far below any real link, far enough
#: from zero that the prior excludes ``theta = 0`` (which gives ``u = 0`` and is
#: never falsified by its own data).
PRIOR_MIN_INERTIA = 0.1

#: Half edge of the default prior box ``[-PRIOR_BOUND, PRIOR_BOUND]^n`` of the
#: plants' physical priors (Tsao and Safonov's prior box ``Theta0`` has edge 200).
PRIOR_BOUND = 100.0

#: Gravitational acceleration (m/s^2) used by ``SingleLink.theta_from_physical``.
STANDARD_GRAVITY = 9.80665

#: Base-parameter reduction of ``plants.urdf.URDFArm``: a pivoted-QR diagonal
#: entry below this fraction of the largest one counts as zero (the column is
#: a combination of the base columns, or never excited).
BASE_PARAMETER_RTOL = 1e-8

#: A polytope whose largest inscribed ball has a radius below this fraction of
#: its largest interval-hull width is treated as flat (degenerate): its volume
#: is 0.
POLYTOPE_DEGENERATE_RTOL = 1e-10

#: Primal and dual feasibility tolerance passed to HiGHS by the LPs in
#: ``sets`` (support functions, interval hulls, Chebyshev balls). 1e-10 is the
#: tightest value HiGHS accepts; its default (1e-7) is too loose for bounds.
LP_SOLVER_TOL = 1e-10

#: Most LPs ``sets.Polytope.project`` solves to find the exact 2-D shadow of a
#: polytope; if exceeded it warns and returns the (inner) polygon found so far.
PROJECTION_MAX_LPS = 2000

#: Relative tolerance (of the shadow's size) below which a support LP no longer
#: counts as pushing an edge of the projected polygon outwards.
PROJECTION_RTOL = 1e-9

#: Closed-loop simulation (``setmembership.simulate``): a state component
#: (``|q|`` rad, ``|qd|`` rad/s, actuator torque) beyond this, or a non-finite
#: one, stops the simulation as a blow-up.
SIM_MAX_STATE = 1e4

#: Closed-loop simulation: a commanded torque beyond this (or non-finite) stops
#: the simulation as a blow-up.
SIM_MAX_TORQUE = 1e8

#: Each strip given to an ellipsoid kernel is widened by
#: ``ROUNDING_GUARD * (n+2) * u * (|y| + sum_j |phi_j c_j|)`` (u = 2**-53), a
#: multiple of the rounding error bound of the prediction error. Without it a
#: set that has collapsed to (almost) a point is cut by rounding noise and can
#: lose the truth; with it the ellipsoid stops shrinking at that scale.
ROUNDING_GUARD = 4.0

#: Reproduction of the paper (``setmembership.experiments.paper``): an unfalsified run counts
#: as converged in an interval when the relative parameter error just before the
#: load switch is below this (Fig. 5 "crisp square waves").
REPRODUCE_CONVERGED_REL_ERROR = 0.02

#: Reproduction: Slotine-Li counts as "never reaching the true parameters" when
#: its end-of-interval relative error stays above this in every interval.
REPRODUCE_SLUGGISH_REL_ERROR = 0.10

#: Reproduction: a computing-load estimate within this factor of the paper's
#: figure counts as the same order of magnitude.
REPRODUCE_LOAD_FACTOR = 3.0

#: Reproduction: worker processes for the expensive (LP) runs; ``None`` means
#: ``min(2, os.cpu_count())``.
REPRODUCE_WORKERS = None

#: Relative enlargement of the squared radius of ``estimators.base.prior_ball``
#: (the ball around the prior box an ellipsoid restarts from): the box's corners
#: stay inside after the rounding of the radius.
PRIOR_BALL_MARGIN = 1e-9

#: Relative slack of the unfalsified controller's falsification test
#: ``|y_i - Y_i theta| > dbar_i (1 + tol)``: a residual exactly at the bound
#: (rounding) does not falsify.
FALSIFICATION_TOL = 1e-12

#: A pending centre due at time ``t_due`` enters the loop at the first sample
#: time ``t >= t_due - DUE_TIME_TOL`` (s): sample times built as ``k * ts`` and
#: due times built as ``t + delay`` may differ by rounding.
DUE_TIME_TOL = 1e-12


#: Seconds allowed to each fallback LP solve (dual simplex without presolve,
#: interior point) tried after the plain and the scaled solve of an LP both
#: failed numerically; on a badly conditioned LP they can stall.
LP_FALLBACK_TIME_LIMIT = 0.5

#: Exact recursive polytope (``ExactPolytopeEstimator``): a vertex is taken to lie on a
#: cutting hyperplane ``a' theta = beta`` when ``|a' v - beta|`` is below this times
#: ``kappa = |y| + gamma + sum_j |phi_j| max_v |v_j|`` (about 4500 unit roundoffs of the
#: scale of ``a' v``); a side cuts only beyond it.
EXACT_VERTEX_RTOL = 1e-12

#: Exact recursive polytope: a strip is inconsistent only when it misses every vertex
#: by more than this times ``kappa`` (see ``EXACT_VERTEX_RTOL``).
EXACT_INCONSISTENT_RTOL = 1e-9

#: Exact recursive polytope: the interval hull and the ranges from the vertices are
#: widened by this times ``max_v |v_j| + width_j`` (rounding of the vertices, slivers
#: thinner than the classification tolerance).
EXACT_HULL_RTOL = 1e-9

#: Exact recursive polytope: default complexity cap (vertices); beyond it the estimator
#: continues with an outer-bounding parallelotope and says so.
EXACT_MAX_VERTICES = 4000

#: Exact recursive polytope: default number of facet slots (rounded up to a multiple of 64).
EXACT_MAX_FACETS = 512

#: The deprecated dense simplex (``setmembership.lp.dense``; the library's LPs use the
#: ``LP_*`` tolerances below, and the ``SMALL_LP_UNIQUE/ZERO/DEGENERATE_RTOL`` of the
#: uniqueness verdict of ``setmembership.lp.certify``): an answer is certified when no row is violated by more than this times
#: ``1 + |h_i| + |g_i|'|z|``.
SMALL_LP_PRIMAL_RTOL = 1e-9

#: Small LP solver: accepted dual residual ``|G_B' lam - c|_inf`` relative to
#: ``|c|_inf + |G_B|'|lam|`` (and negative multipliers down to this times the largest).
SMALL_LP_DUAL_RTOL = 1e-9

#: Small LP solver: accepted duality gap ``|c'z - h_B' lam|`` relative to
#: ``1 + |c'z| + |h_B|'|lam|``.
SMALL_LP_GAP_RTOL = 1e-9

#: Small LP solver: the optimum is taken as unique when every multiplier of the final
#: basis is above this times the largest (strict complementarity; HiGHS' answer is
#: tested at 1e-9, so the two agree on the cases decided here).
SMALL_LP_UNIQUE_RTOL = 1e-7

#: Small LP solver: a multiplier below this times the largest is zero; with no other
#: row active the optimum is then certainly not unique. Between this and
#: ``SMALL_LP_UNIQUE_RTOL`` the question is left to HiGHS.
SMALL_LP_ZERO_RTOL = 1e-12

#: Small LP solver: a row outside the basis with relative slack below this counts as
#: active (the vertex is degenerate and a zero multiplier then decides nothing).
SMALL_LP_DEGENERATE_RTOL = 1e-9

#: Small LP solver: iteration cap, this times ``rows + variables``.
SMALL_LP_MAX_ITER_FACTOR = 20

__all__ += ["SMALL_LP_PRIMAL_RTOL", "SMALL_LP_DUAL_RTOL", "SMALL_LP_GAP_RTOL", "SMALL_LP_UNIQUE_RTOL",
            "SMALL_LP_ZERO_RTOL", "SMALL_LP_DEGENERATE_RTOL", "SMALL_LP_MAX_ITER_FACTOR"]

#: Unfalsified control with ``auto_reset``: when a strip empties the set and the
#: estimator restarts from its prior (a load jump found from the data alone), the
#: restarted set takes the offending sample and then re-applies up to this many
#: of the most recent samples, newest first, stopping at the first one that is
#: inconsistent with it (that sample predates the jump) and never before the last
#: reset or restart. The samples between the jump and its detection are thus not
#: lost. 0: no re-application (the restarted set starts from the offending sample).
AUTO_RESET_REPLAY_SAMPLES = 100

__all__ += ["AUTO_RESET_REPLAY_SAMPLES"]

#: Slowly varying payload: the drift bound per sample is this factor times the
#: largest change of each true parameter between consecutive samples
#: (``simulate.payload_drift_bound``).
PAYLOAD_DRIFT_MARGIN = 1.5

__all__ += ["PAYLOAD_DRIFT_MARGIN"]

#: The payload-shaped prior of a least-squares reference (``robot.payload_covariance``):
#: standard deviation of the payload mass as a multiple of the experiment's payload, the
#: payload's extent (m: first moments up to mass x extent, inertias up to mass x extent^2),
#: and the standard deviation of every base parameter across the payload's directions.
PAYLOAD_PRIOR_MASS_FACTOR = 2.0
PAYLOAD_PRIOR_REACH = 0.1
PAYLOAD_PRIOR_ACROSS = 1e-3

__all__ += ["PAYLOAD_PRIOR_MASS_FACTOR", "PAYLOAD_PRIOR_REACH", "PAYLOAD_PRIOR_ACROSS"]

#: Drift steps (``predict`` of the parallelotope, the polytopes and the validated
#: estimator): a step that would take a bound of the set beyond this magnitude is
#: refused (``ValueError``, state unchanged). The vertex, extent and LP computations
#: on the grown set need headroom below the float64 maximum (about 1.8e308).
DRIFT_MAX_BOUND = 1e300
__all__ += ["DRIFT_MAX_BOUND"]

#: Incremental LP (``setmembership.lp``): an optimum is certified when no constraint is
#: violated by more than this times ``1 + |f_i| + |n_i|'|z|`` (see ``lp.certify``).
LP_PRIMAL_RTOL = 1e-9

#: Incremental LP: accepted negative multiplier (relative to the largest) and dual
#: residual ``|N_B' lam - c|_inf`` relative to ``|c|_inf + max_j (|N_B|'|lam|)_j``.
LP_DUAL_RTOL = 1e-9

#: Incremental LP: accepted duality gap ``|c'z - f_B' lam|`` relative to ``1 + |c'z| + |f_B|'|lam|``.
LP_GAP_RTOL = 1e-9

#: Incremental LP: a constraint enters the basis (dual simplex) when violated by more
#: than this relative amount (below ``LP_PRIMAL_RTOL``, so that an optimum passes the
#: certificate); the primal ratio test (Harris) allows the same relative infeasibility.
LP_PRICE_RTOL = 1e-11

#: Incremental LP: pivots between refactorisations of the basis inverse.
LP_REFACTOR_EVERY = 50

#: Incremental LP: iteration cap, this times ``rows + 2 variables``.
LP_MAX_ITER_FACTOR = 5

__all__ += ["LP_PRIMAL_RTOL", "LP_DUAL_RTOL", "LP_GAP_RTOL", "LP_PRICE_RTOL", "LP_REFACTOR_EVERY",
            "LP_MAX_ITER_FACTOR"]

#: Incremental LP: the dual simplex runs on costs perturbed so that every multiplier of
#: its start grows by this times ``1 + max lambda`` (times 0.5..1.5, deterministic), then
#: the primal simplex cleans up on the true costs (the answer certified is the true LP's).
LP_COST_PERTURBATION = 1e-7

__all__ += ["LP_COST_PERTURBATION"]

#: Incremental LP: the primal simplex runs on rows relaxed by this times ``1 + |h_i|``
#: (times 0.5..1.5, deterministic), then the dual simplex restores the true rows from its
#: optimal basis (the answer certified is the true LP's).
LP_RHS_PERTURBATION = 0.0

__all__ += ["LP_RHS_PERTURBATION"]

#: Coulomb friction columns of :class:`~setmembership.plants.urdf.URDFArm`: the
#: regressor entry is ``sign(qd)`` for ``|qd| > COULOMB_DEAD_BAND`` (rad/s or m/s)
#: and 0 inside the dead band (a joint at rest, or nearly, carries no Coulomb
#: torque in the model; a stiction torque there is model error, covered by the bound).
COULOMB_DEAD_BAND = 1e-3

#: ``identify``: defaults of the log-to-strips pipeline
#: (:func:`setmembership.identification.log_to_strips`): the low-pass cut-off (Hz),
#: the Butterworth order, the filter edge dropped at each end (in periods of the
#: cut-off), the rate after decimation (in multiples of the cut-off).
IDENTIFY_CUTOFF_HZ = 10.0
IDENTIFY_FILTER_ORDER = 4
IDENTIFY_EDGE_PERIODS = 3.0
IDENTIFY_RATE_PER_CUTOFF = 10.0

#: ``identify``: the noise bound used is this margin times the smallest consistent
#: bound; the share of the log kept for training (the rest is held out); the prior
#: box ``theta0 +/- (relative |theta0| + absolute)`` around the URDF's nominal values.
IDENTIFY_MARGIN = 1.05
IDENTIFY_SPLIT = 0.7
IDENTIFY_PRIOR_RELATIVE = 1.0
IDENTIFY_PRIOR_ABSOLUTE = 2.0

#: ``identify``: the exact set's prediction interval costs two LPs over all strips
#: per held-out row; it is computed on at most this many held-out rows (evenly spread).
IDENTIFY_EXACT_ROWS = 14

__all__ += ["COULOMB_DEAD_BAND", "IDENTIFY_CUTOFF_HZ", "IDENTIFY_FILTER_ORDER", "IDENTIFY_EDGE_PERIODS",
            "IDENTIFY_RATE_PER_CUTOFF", "IDENTIFY_MARGIN", "IDENTIFY_SPLIT", "IDENTIFY_PRIOR_RELATIVE",
            "IDENTIFY_PRIOR_ABSOLUTE", "IDENTIFY_EXACT_ROWS"]

#: Working set (sifting) of the incremental LP's support and tie-break LPs: the LP is
#: first solved over the ``LP_SIFT_START * p`` stored rows of least slack at the current
#: interior point (``p`` variables), then at most ``LP_SIFT_ADD * p`` of the rows its
#: optimum violates (the most violated) are added and it is solved again from its last
#: basis, until no stored row is violated; the answer is certified on all rows. Below
#: ``LP_SIFT_MIN_ROWS`` stored rows the whole LP is solved directly.
LP_SIFT_START = 16
LP_SIFT_ADD = 8
LP_SIFT_MIN_ROWS = 1000
#: Rounds of adding violated rows before the whole LP is solved instead.
LP_SIFT_MAX_ROUNDS = 200

__all__ += ["LP_SIFT_START", "LP_SIFT_ADD", "LP_SIFT_MIN_ROWS", "LP_SIFT_MAX_ROUNDS"]
#: The same for the tie-break LP (``p = 2n + 1`` variables): start and added rows per round, times ``p``.
LP_TIEBREAK_SIFT_START = 4
LP_TIEBREAK_SIFT_ADD = 1000000

__all__ += ["LP_TIEBREAK_SIFT_START", "LP_TIEBREAK_SIFT_ADD"]
#: Rows that were binding at earlier support optima stay in the support LPs' working set
#: (at most ``LP_SIFT_HOT * p`` of them).
LP_SIFT_HOT = 8

__all__ += ["LP_SIFT_HOT"]

#: Reproduction: draws of each cheap (compiled-loop) run, the nominal one included. The
#: unfalsified loop is chaotic: one draw of it can mislead, so every claim that reads these
#: runs is also judged on the perturbed draws (disturbance phases drawn, half-widths scaled by
#: ``1 + REPRODUCE_DRAW_BOUND_PERTURBATION u``, ``u`` uniform in [-1, 1]).
REPRODUCE_DRAWS = 8
#: Draws of a ``quick`` reproduction.
REPRODUCE_QUICK_DRAWS = 3
#: Reproduction: relative change of the strips' half-widths in a perturbed draw.
REPRODUCE_DRAW_BOUND_PERTURBATION = 1e-9
__all__ += ["REPRODUCE_DRAWS", "REPRODUCE_QUICK_DRAWS", "REPRODUCE_DRAW_BOUND_PERTURBATION"]

#: Strips kept by :class:`~setmembership.PooledParallelotopeEstimator`, per parameter
#: (``keep = POOL_KEEP_FACTOR * n`` unless given): the deepest cuts of the parallelotope.
POOL_KEEP_FACTOR = 8

__all__ += ["POOL_KEEP_FACTOR"]
