"""The simulation of Tsao and Safonov's unfalsified adaptive control paper (:data:`PAPER_REFERENCE`), in one call.

:func:`reproduce` runs the paper's 5 s scenario (load switching between
``me = 2`` and ``me = 20`` every 0.5 s, estimator reset at every switch) for the
three actuators of the paper (ideal, 20 Hz, 5 Hz) with

* the unfalsified controller with the paper's LP centre (Chebyshev centre of the
  exact polytope, :class:`~setmembership.estimators.polytope.PolytopeEstimator`),
* the unfalsified controller with the ellipsoid centre (this library's
  proposal, :class:`~setmembership.estimators.ellipsoid.EllipsoidEstimator`)
  and with the validated centre (``ValidatedEstimator``),
* the Slotine-Li adaptive controller (the paper's baseline),
* a Kalman-filter certainty-equivalence baseline (filterpy),

each with both readings of the torque data (``"applied"``: the actuator's
output; ``"commanded"``: the controller's output); beyond the paper, with the
applied torque: the ellipsoid without known switch times (``auto_reset``), the
exact recursive polytope
(:class:`~setmembership.estimators.exact_polytope.ExactPolytopeEstimator`)
next to the LP, and a slowly varying payload
(:func:`~setmembership.simulate.payload_scenario`: the ellipsoid with a drift
bound, with ``auto_reset`` only, and computed torque with the true
parameter). It writes

* ``metrics.json`` -- one entry per run (see :func:`run_metrics`), with
  ``null`` wherever a number does not exist (an interval never reached because
  the run blew up or was shortened; NaN is not valid JSON);
* ``report.md`` -- each claim of the paper next to the measured value, with a
  verdict *computed* from the metrics (:func:`evaluate_claims`), and the
  readings taken where the paper is ambiguous;
* PNG figures (:mod:`setmembership.plotting`).

Output directory. Everything is written into a temporary directory next to
``out`` that replaces ``out`` as a whole at the end
(:class:`setmembership.experiments.output.OutputDirectory`): ``out`` never mixes two
runs, an interrupted run leaves it as it was, and an existing ``out`` may hold
only the files listed in :data:`OUTPUT_FILES`.

Timing. Before any run is timed, each kind of run is simulated for
:data:`WARM_UP_T_FINAL` s (:func:`warm_up`), in this process and in each
worker process, so that numba compilation (or loading compiled code from the
cache) and lazy imports are charged to the warm-up, not to the first run.
On a cold cache, with more than one worker, a helper process compiles the
exact polytope's runs beside this process (:func:`_warm_up_shared`).

Budget. The LP runs dominate the cost (a few seconds each); they run on a
process pool (``workers``) after the cheap runs have compiled the numba
kernels in the parent process. With the ideal actuator the applied and the
commanded torque are the same signal, so the commanded-torque LP and validated
runs with the ideal actuator are shortened to :data:`SHORT_T_FINAL` (their
metrics have ``null`` for the intervals not simulated); the report says so.
"""

import json
from dataclasses import dataclass
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .. import config

__all__ = [
    "PAPER",
    "PAPER_REFERENCE",
    "SHORT_T_FINAL",
    "TRACKING_MAX_ERROR_DEG",
    "WARM_UP_T_FINAL",
    "OUTPUT_FILES",
    "UNITS",
    "warm_up",
    "run_specs",
    "run_one",
    "run_metrics",
    "Claim",
    "CLAIM_RULES",
    "evaluate_claims",
    "draw_perturbation",
    "claims_over_draws",
    "render_report",
    "claims_table",
    "set_snapshots",
    "reproduce",
]

#: The paper reproduced, cited as in docs/references.md: the copy this reproduction
#: was built from is an OCR scan without its title page (no title, venue or year),
#: so the conference paper is described and its journal version cited.
PAPER_REFERENCE = ("T. C. Tsao and M. G. Safonov, conference paper on the unfalsified adaptive control of a "
                   "two-link robot arm (computed-torque controller, parameters adjusted by linear programming; "
                   "venue and year not on the copy used here); journal version: T. C. Tsao and M. G. Safonov, "
                   "\"Unfalsified direct adaptive control of a two-link robot arm\", International Journal of "
                   "Adaptive Control and Signal Processing, 2001")

#: What the paper reports, as numbers the verdicts are computed against.
PAPER = {
    "falsifications_per_interval": (6, 18),
    "kflop_per_ms": 0.8,
    "interval_s": 0.5,
}

#: Horizon (s) of the shortened runs (see the module docstring).
SHORT_T_FINAL = 1.0

#: A run "tracks" when, after the 1 s start-up transient, the largest tracking
#: error of either joint stays below this (deg). The runs that follow the
#: trajectory stay below about 30 deg (5 Hz actuator); the runs that lose it
#: (commanded torque as data with a lagging actuator) exceed 170 deg.
TRACKING_MAX_ERROR_DEG = 45.0

#: Horizon (s) of the untimed warm-up runs (:func:`warm_up`): long enough for
#: the first falsifications, hence the first LP solves.
WARM_UP_T_FINAL = 0.1

#: The files :func:`reproduce` writes (an existing output directory may hold only these).
OUTPUT_FILES = ("metrics.json", "report.md", "fig4_tracking.png", "fig5_parameters.png",
                "fig6_falsifications.png", "sets_projections.png", "payload.png")

#: Units of the numbers in ``metrics.json`` (run keys, then top-level keys). Angles
#: are radians and parameter errors fractions there; ``report.md`` shows degrees
#: and percent.
UNITS = {
    "draw": "index of the draw (0: the nominal run; see draw_perturbation)",
    "bound_scale": "factor of the strips' half-widths in a perturbed draw",
    "phase": "rad, the disturbance's phase per joint in a perturbed draw",
    "actuator_hz": "Hz (null: ideal actuator)",
    "t_final": "s (simulated)",
    "falsifications_per_interval": "count per 0.5 s load interval",
    "theta_rel_error_end_of_interval": "fraction, |theta - theta*| / |theta*| (report.md: percent)",
    "theta_settle_time_per_interval": "s after the load switch",
    "rms_tracking_error": "rad, per joint (report.md: deg)",
    "rms_tracking_error_after_1s": "rad, per joint (report.md: deg)",
    "max_tracking_error_after_1s": "rad, per joint (report.md: deg)",
    "max_tracking_error_per_interval": "rad, worse joint, per 0.5 s interval",
    "peak_torque": "N m, per joint (commanded)",
    "rms_torque": "N m, per joint (commanded)",
    "peak_applied_torque": "N m, per joint (actuator output)",
    "empty_set_samples": "count (samples)",
    "centre_computations": "count",
    "centre_wall_s_total": "s (wall clock)",
    "centre_wall_ms_mean": "ms (wall clock)",
    "lp_iterations_total": "count (HiGHS simplex iterations)",
    "kflop_per_ms": "kflop per ms of simulated time",
    "n_validations": "count",
    "n_fallbacks": "count",
    "wall_time_s": "s (wall clock; per run: after the warm-up; top level: the whole command)",
    "warm_up_s": "s (wall clock: compilation or cache loading, lazy imports)",
    "tracking_max_error_deg": "deg (threshold of `tracks`)",
    "theta_rel_error_median_after_1s": "fraction, median over the samples after 1 s",
    "theta_rel_error_max_after_1s": "fraction, max over the samples after 1 s",
    "estimator_compute_s": "s (wall clock: feeding the strips plus the centre computations; null when the "
                           "estimator runs inside the compiled loop)",
    "switch_detection_delay_samples": "samples from each load switch to the first empty set (switch times unknown)",
}

_ACTUATORS = (None, 20, 5)
_TORQUES = ("applied", "commanded")
_N_INTERVALS = 10


def _label(spec):
    act = "ideal" if spec["actuator_hz"] is None else f"{spec['actuator_hz']} Hz"
    est = f"/{spec['estimator']}" if spec["estimator"] else ""
    unknown = " (switch times unknown)" if spec.get("switch_times", "known") == "unknown" else ""
    if spec.get("scenario", "paper") == "payload":
        unknown = " (slowly varying payload" + (", auto_reset)" if spec.get("auto_reset") else ")")
    return f"{spec['controller']}{est} {act} {spec['torque_data']}{unknown}"


def run_specs(quick=False, t_final=5.0):
    """The runs of the reproduction, cheapest first.

    Parameters
    ----------
    quick : bool
        Smoke run: every controller and actuator of the paper, applied torque
        only for the LP/validated/Kalman runs, horizon :data:`SHORT_T_FINAL`;
        without the slowly varying payload and exact polytope runs.
    t_final : float
        Horizon of the full runs (s).

    Returns
    -------
    list of dict
        Keys ``controller``, ``estimator``, ``actuator_hz``, ``torque_data``,
        ``t_final``, ``shortened`` (bool), ``heavy`` (bool: worth a worker),
        ``switch_times`` (``"known"``: reset at the switches, ``"unknown"``:
        ``auto_reset`` instead, ``"none"``: no switches), ``scenario``
        (``"paper"``: the load switches, :func:`~setmembership.simulate.paper_scenario`;
        ``"payload"``: the slowly varying payload,
        :func:`~setmembership.simulate.payload_scenario`), ``auto_reset``.

    Notes
    -----
    The slowly varying payload runs: the unfalsified ellipsoid with the drift
    bound :func:`~setmembership.simulate.payload_drift_bound`
    (``"ellipsoid-drift"``), the ellipsoid with ``auto_reset`` only, and
    computed torque with the true parameter of every sample
    (``"computed-torque"``, the floor). The exact recursive polytope
    (``"exact"``) runs with the applied torque, next to the LP over all strips.
    """
    specs = []

    def add(controller, estimator, hz, torque, tf, heavy, switch_times="known", scenario="paper",
            auto_reset=None):
        specs.append({"controller": controller, "estimator": estimator, "actuator_hz": hz,
                      "torque_data": torque, "t_final": float(tf), "shortened": tf < t_final,
                      "heavy": heavy, "switch_times": switch_times, "scenario": scenario,
                      "auto_reset": switch_times == "unknown" if auto_reset is None else bool(auto_reset)})

    short = min(SHORT_T_FINAL, t_final)
    if quick:
        t_final = short
    for hz in _ACTUATORS:
        for td in _TORQUES:
            add("unfalsified", "ellipsoid", hz, td, t_final, False)
            add("slotine-li", None, hz, td, t_final, False)
        # the controller is not told when the load switches: a jump shows as an empty set,
        # which resets the estimator (auto_reset)
        add("unfalsified", "ellipsoid", hz, "applied", t_final, False, switch_times="unknown")
        if quick:  # the smoke run keeps to the paper's runs
            continue
        # a slowly varying payload: drift bound, auto_reset only, the true parameter (the floor)
        add("unfalsified", "ellipsoid-drift", hz, "applied", t_final, False, switch_times="none",
            scenario="payload", auto_reset=False)
        add("unfalsified", "ellipsoid", hz, "applied", t_final, False, switch_times="none", scenario="payload",
            auto_reset=True)
        add("computed-torque", None, hz, "applied", t_final, False, switch_times="none", scenario="payload")
    for hz in _ACTUATORS:
        for td in _TORQUES:
            if quick and td == "commanded" and hz is None:
                continue
            if quick and td == "commanded":
                add("unfalsified", "lp", hz, td, t_final, False)
                continue
            tf = short if (td == "commanded" and hz is None) else t_final
            add("kalman", None, hz, td, tf, True)
            add("unfalsified", "validated", hz, td, tf, True)
            add("unfalsified", "lp", hz, td, tf, True)
            if td == "applied" and not quick:
                add("unfalsified", "exact", hz, td, tf, True)
    # the longest first on the pool
    order = {"exact": 0, "lp": 1, "validated": 2, None: 3, "ellipsoid": 4}
    specs.sort(key=lambda s: (s["heavy"], -s["t_final"] if s["heavy"] else 0,
                              order.get(s["estimator"], 2) if s["heavy"] else 0))
    heavy = [s for s in specs if s["heavy"]]
    heavy.sort(key=lambda s: (-s["t_final"], s["actuator_hz"] or 0, order.get(s["estimator"], 2)))
    return [s for s in specs if not s["heavy"]] + heavy


def _scenario(spec):
    """The :class:`~setmembership.simulate.Scenario` of a run of :func:`run_specs`."""
    from ..simulate import paper_scenario, payload_scenario

    if spec.get("scenario", "paper") == "payload":
        sc = payload_scenario(actuator_hz=spec["actuator_hz"], t_final=spec["t_final"])
    else:
        sc = paper_scenario(actuator_hz=spec["actuator_hz"], torque_data=spec["torque_data"], t_final=spec["t_final"])
        if spec.get("switch_times", "known") == "unknown":
            sc.reset_on_switch = False
    if spec.get("phase") is not None:  # a perturbed draw (draw_perturbation)
        sc.disturbance_phase = np.asarray(spec["phase"], dtype=float).copy()
    return sc


def _controller(spec, scenario=None):
    from ..control import (ComputedTorqueController, KalmanEstimator, SlotineLiController, UnfalsifiedController,
                          physical_prior)
    from ..estimators.ellipsoid import EllipsoidEstimator
    from ..estimators.polytope import PolytopeEstimator
    from ..sets import Box

    lo, up = physical_prior()
    kind, est = spec["controller"], spec["estimator"]
    if scenario is None:
        scenario = _scenario(spec)
    # the strips' half-widths: twice the disturbance amplitude (the paper's (2, 4)), scaled in a perturbed draw
    dbar = 2.0 * np.asarray(scenario.disturbance_amplitude, dtype=float) * float(spec.get("bound_scale", 1.0))
    auto_reset = spec.get("auto_reset")
    auto_reset = spec.get("switch_times", "known") == "unknown" if auto_reset is None else bool(auto_reset)
    if kind == "slotine-li":
        return SlotineLiController()
    if kind == "computed-torque":
        return ComputedTorqueController(None)  # the true parameter of every sample
    if kind == "kalman":
        kf = KalmanEstimator.from_box(lo, up, rows_per_sample=2)
        return UnfalsifiedController(kf, dbar=dbar, switching="every-sample")
    if est == "lp":
        return UnfalsifiedController(PolytopeEstimator(Box(lo, up), on_inconsistent="status"), dbar=dbar)
    if est == "ellipsoid":
        return UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), dbar=dbar,
                                     auto_reset=auto_reset)
    if est == "ellipsoid-drift":
        from ..simulate import payload_drift_bound

        delta = payload_drift_bound(scenario)
        return UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status", drift=delta),
                                     dbar=dbar, auto_reset=auto_reset)
    if est == "exact":
        from ..estimators.exact_polytope import ExactPolytopeEstimator

        return UnfalsifiedController(ExactPolytopeEstimator.from_box(lo, up, on_inconsistent="status"), dbar=dbar)
    if est == "validated":
        from ..estimators.validated import ValidatedEstimator

        return UnfalsifiedController(ValidatedEstimator(Box(lo, up), on_inconsistent="status"), dbar=dbar)
    raise ValueError(f"unknown run {spec}")


def draw_perturbation(draw, seed=0):
    """The perturbation of draw ``draw`` of a cheap run: disturbance phases and a half-width factor.

    The unfalsified loop is chaotic: a change of the strips' half-widths in
    the ninth digit can move a run's tracking error by a factor of several.
    Draw 0 is the nominal run (phases 0, factor 1). Draw ``d > 0`` draws from
    ``numpy.random.default_rng((seed, d))`` the disturbance phases
    :math:`\\phi_i` uniform in :math:`[0, 2\\pi)` (the disturbance
    :math:`d_i = A_i \\sin(2\\pi f_i t + \\phi_i)` keeps its amplitude and
    frequency) and the factor :math:`1 + \\epsilon u` of the half-widths
    :math:`\\bar d = 2 A`, with ``u`` uniform in [-1, 1] and
    :math:`\\epsilon` = ``config.REPRODUCE_DRAW_BOUND_PERTURBATION``. Every
    cheap run of a draw shares its perturbation, so that the controllers are
    compared on the same disturbance.

    Parameters
    ----------
    draw, seed : int

    Returns
    -------
    dict
        ``draw``, ``phase`` (list of 2, rad) and ``bound_scale``.
    """
    if int(draw) != draw or draw < 0:
        raise ValueError(f"draw must be a non-negative integer, got {draw}")
    if draw == 0:
        return {"draw": 0, "phase": [0.0, 0.0], "bound_scale": 1.0}
    rng = np.random.default_rng((int(seed), int(draw)))
    phase = rng.uniform(0.0, 2.0 * math.pi, 2)
    scale = 1.0 + config.REPRODUCE_DRAW_BOUND_PERTURBATION * rng.uniform(-1.0, 1.0)
    return {"draw": int(draw), "phase": phase.tolist(), "bound_scale": float(scale)}


def _draw_count(draws, quick):
    """The checked number of draws of the cheap runs (the nominal one included)."""
    if draws is None:
        draws = config.REPRODUCE_QUICK_DRAWS if quick else config.REPRODUCE_DRAWS
    if isinstance(draws, bool) or int(draws) != draws or draws < 1:
        raise ValueError(f"draws must be a positive integer, got {draws}")
    return int(draws)


_WARM = set()  # kinds of run warmed up in this process (each worker process has its own)


def _kind(spec):
    return (spec["controller"], spec["estimator"], spec.get("switch_times", "known"), spec.get("scenario", "paper"),
            bool(spec.get("auto_reset", False)))


def warm_up(kinds):
    """Simulate each kind of run for :data:`WARM_UP_T_FINAL` s, untimed, once per process.

    The first run of a kind in a process compiles its numba code (or loads it
    from the cache) and makes the lazy imports (scipy's LP solver, filterpy);
    without a warm-up that time would be charged to the first timed run.

    Parameters
    ----------
    kinds : iterable of (str, str or None)
        ``(controller, estimator)`` pairs, as in :func:`run_specs`.

    Returns
    -------
    float
        Seconds spent (0 when every kind was already warm in this process).
    """
    t0 = time.perf_counter()
    for kind in kinds:
        kind = tuple(kind)
        if kind in _WARM:
            continue
        run_one({"controller": kind[0], "estimator": kind[1], "actuator_hz": 5, "torque_data": "applied",
                 "t_final": WARM_UP_T_FINAL, "switch_times": kind[2] if len(kind) > 2 else "known",
                 "scenario": kind[3] if len(kind) > 3 else "paper", "auto_reset": kind[4] if len(kind) > 4 else None})
        _WARM.add(kind)
    return time.perf_counter() - t0


#: Estimators whose runs a helper process compiles on a cold cache, beside this one
#: (:func:`_warm_up_shared`): the exact polytope's vertex kernels, the largest group of
#: compiled code that no other run needs.
_HELPER_ESTIMATORS = ("exact",)


def _compiles(fn):
    """``fn()``, and whether numba compiled anything meanwhile (it announces only cache misses)."""
    try:
        from numba.core import event
    except ImportError:  # pragma: no cover - numba without the event API: nothing is shared out
        return fn(), False
    seen = []

    class _Listener(event.Listener):
        def on_start(self, ev):
            seen.append(True)

        def on_end(self, ev):
            pass

    listener = _Listener()
    event.register("numba:compile", listener)
    try:
        out = fn()
    finally:
        event.unregister("numba:compile", listener)
    return out, bool(seen)


def _compile_helper(kinds):
    """Helper process of :func:`_warm_up_shared`: compile ``kinds`` into numba's on-disk cache."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's (it ends this process)
    warm_up(kinds)


def _warm_up_shared(kinds, workers):
    """:func:`warm_up` of ``kinds`` in this process; on a cold cache, with ``workers > 1``, the
    compilation of the :data:`_HELPER_ESTIMATORS` runs is shared out to a helper process.

    The first kind is warmed up here alone: it compiles the closed loop that every
    kind uses. If that compiled anything (the cache is cold), a forked helper process
    (it inherits the compiled loop) warms up the helper's kinds, which writes their
    compiled code to numba's on-disk cache, while this process warms up the others;
    then this process warms up the helper's kinds too, from the cache (or compiling
    what the helper could not cache). On a warm cache, or without ``fork``, this is
    :func:`warm_up`. The runs and their results are the same either way; only the
    compilation is spread over two cores.

    Returns the seconds spent, as :func:`warm_up`.
    """
    import multiprocessing

    t0 = time.perf_counter()
    kinds = list(kinds)
    mine = [k for k in kinds if k[1] not in _HELPER_ESTIMATORS]
    theirs = [k for k in kinds if k[1] in _HELPER_ESTIMATORS and tuple(k) not in _WARM]
    if workers < 2 or not mine or not theirs or "fork" not in multiprocessing.get_all_start_methods():
        return warm_up(kinds)
    _, cold = _compiles(lambda: warm_up(mine[:1]))
    helper = None
    if cold:
        helper = multiprocessing.get_context("fork").Process(target=_compile_helper, args=(theirs,), daemon=True)
        helper.start()
    try:
        warm_up(mine)
        if helper is not None:
            helper.join()
    finally:
        if helper is not None and helper.is_alive():  # an error or Ctrl-C here: the helper ends too
            helper.terminate()
            helper.join()
    warm_up(theirs)
    return time.perf_counter() - t0


def _worker_init(kinds):
    """Worker start: leave Ctrl-C to the parent (no traceback per worker), then warm up."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up(kinds)


def _stop_pool(pool):
    """Stop a pool at once on an error or Ctrl-C: cancel what has not started, end our running workers."""
    # taken first: shutdown() forgets them. A running simulation cannot be cancelled; without
    # terminate() the exit would wait for it
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()


def run_one(spec):
    """Simulate one run of :func:`run_specs`.

    Parameters
    ----------
    spec : dict
        One entry of :func:`run_specs`.

    Returns
    -------
    result : SimulationResult or None
        None when the controller could not be built or the simulation raised
        (the reason is in ``extra["error"]``).
    extra : dict
        ``n_validations``, ``n_fallbacks`` (validated estimator), ``error``.
    """
    from ..simulate import simulate

    extra = {"error": None, "n_validations": None, "n_fallbacks": None}
    try:
        sc = _scenario(spec)
        ctl = _controller(spec, sc)
        res = simulate(sc, ctl)
    except Exception as exc:  # reported in metrics.json and report.md, never hidden
        extra["error"] = f"{type(exc).__name__}: {exc}"
        return None, extra
    est = getattr(ctl, "estimator", None)
    if est is not None and hasattr(est, "n_validations"):
        extra["n_validations"] = int(est.n_validations)
        extra["n_fallbacks"] = int(est.n_fallbacks)
    return res, extra


def _f(x):
    """float or None (JSON has no NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _stored_rows(res):
    """Stored strips (status UPDATED) since the last reset, at each sample: an LP size proxy."""
    upd = (res.status == 0).sum(axis=1).astype(np.int64)
    out = np.cumsum(upd)
    ts = res.scenario.sample_time
    for tr in res.reset_times:
        k = int(round(tr / ts))
        if 0 < k < out.size:
            out[k:] -= out[k - 1]
    return out


def _lp_flops(res):
    """Estimated flops of each LP centre computation.

    A simplex iteration on an LP with ``K`` rows and ``c`` columns costs about
    ``2 K c`` flops (dense pricing and ratio test). The Chebyshev LP has
    ``c = n + 1 = 5`` columns, the tie-break LP ``2 n + 1 = 9``; we charge
    ``2 K 7`` per iteration (HiGHS reports the iterations of both stages together),
    with ``K = 8 + 2 m`` rows and ``m`` the strips stored since the last reset,
    plus one more such pass per computation for the certificate (the
    incremental LP checks its answer against every stored row; a warm start
    may need no pivot at all). An order-of-magnitude estimate: neither HiGHS
    nor the compiled simplex counts its flops.
    """
    cc = res.centre_costs
    if cc["time"].size == 0:
        return np.zeros(0)
    rows = _stored_rows(res)
    k = np.clip(np.rint(cc["time"] / res.scenario.sample_time).astype(np.int64), 0, rows.size - 1)
    K = 8.0 + 2.0 * rows[k]
    its = np.maximum(cc["iterations"], 0).astype(float)
    return (its + 1.0) * 2.0 * K * 7.0


def run_metrics(spec, res, extra):
    """The metrics of one run (the ``runs`` entries of ``metrics.json``).

    Parameters
    ----------
    spec : dict
        The run (:func:`run_specs`).
    res : SimulationResult or None
    extra : dict
        From :func:`run_one`.

    Returns
    -------
    dict
        Keys: ``controller``, ``estimator``, ``actuator_hz``, ``torque_data``,
        ``uses_torque_data``, ``t_final``, ``shortened``, ``stable`` (no blow-up:
        the simulation reached its horizon), ``tracks`` (no blow-up and the max
        tracking error after 1 s below :data:`TRACKING_MAX_ERROR_DEG` on both
        joints; ``null`` when the horizon ends at 1 s), ``message``,
        ``falsifications_per_interval`` (10 ints; ``null`` for intervals not
        simulated), ``theta_rel_error_end_of_interval`` (10, relative error
        :math:`\\lVert\\theta-\\theta^*\\rVert/\\lVert\\theta^*\\rVert` at the last
        sample before each switch), ``theta_settle_time_per_interval`` (10, s
        after the switch from which the error stays below
        ``config.REPRODUCE_CONVERGED_REL_ERROR``; ``null`` if never),
        ``rms_tracking_error`` (2, rad), ``rms_tracking_error_after_1s`` (2),
        ``max_tracking_error_after_1s`` (2, rad), ``peak_torque`` (2, N m,
        commanded), ``rms_torque`` (2), ``peak_applied_torque`` (2),
        ``empty_set_samples``, ``centre_computations``, ``centre_wall_s_total``,
        ``centre_wall_ms_mean``, ``lp_iterations_total``, ``kflop_per_ms``
        (ellipsoid: counted; LP: estimated, see ``_lp_flops``; else ``null``),
        ``kflop_per_ms_kind``, ``n_validations``, ``n_fallbacks``, ``wall_time_s``,
        ``error``.
    """
    m = {key: spec[key] for key in ("controller", "estimator", "actuator_hz", "torque_data",
                                    "t_final", "shortened")}
    m["switch_times"] = spec.get("switch_times", "known")
    m["scenario"] = spec.get("scenario", "paper")
    m["auto_reset"] = bool(spec.get("auto_reset") or m["switch_times"] == "unknown")
    m["uses_torque_data"] = spec["controller"] not in ("slotine-li", "computed-torque")
    nul2, nul10 = [None, None], [None] * _N_INTERVALS
    if res is None:
        m.update(stable=False, tracks=False, message=extra.get("error"), falsifications_per_interval=nul10,
                 theta_rel_error_end_of_interval=nul10, theta_settle_time_per_interval=nul10,
                 rms_tracking_error=nul2, rms_tracking_error_after_1s=nul2,
                 max_tracking_error_after_1s=nul2, max_tracking_error_per_interval=nul10, peak_torque=nul2, rms_torque=nul2,
                 peak_applied_torque=nul2, empty_set_samples=None, centre_computations=None,
                 centre_wall_s_total=None, centre_wall_ms_mean=None, lp_iterations_total=None,
                 kflop_per_ms=None, kflop_per_ms_kind=None, wall_time_s=None, theta_rel_error_median_after_1s=None,
                 theta_rel_error_max_after_1s=None, estimator_compute_s=None, switch_detection_delay_samples=None,
                 **extra)
        return m
    sc = res.scenario
    ts = sc.sample_time
    n = res.n_samples
    rel = res.relative_parameter_error()
    fals, ends, settle = [], [], []
    ftimes = np.asarray(res.falsification_times)
    thr = config.REPRODUCE_CONVERGED_REL_ERROR
    for i in range(_N_INTERVALS):
        a = int(round(i * PAPER["interval_s"] / ts))
        b = int(round((i + 1) * PAPER["interval_s"] / ts))
        if b > n:  # interval not completely simulated
            fals.append(None)
            ends.append(None)
            settle.append(None)
            continue
        t0, t1 = a * ts, b * ts
        fals.append(int(((ftimes >= t0 - 1e-12) & (ftimes < t1 - 1e-12)).sum()))
        ends.append(_f(rel[b - 1]))
        seg = rel[a:b]
        bad = np.flatnonzero(~(seg < thr))
        if bad.size == 0:
            settle.append(0.0)
        elif bad[-1] == b - a - 1:
            settle.append(None)
        else:
            settle.append(float((bad[-1] + 1) * ts))
    after = res.t >= 1.0 - 1e-12
    err = res.error
    m["stable"] = bool(res.stable)
    m["message"] = res.message
    m["falsifications_per_interval"] = fals
    m["theta_rel_error_end_of_interval"] = ends
    m["theta_settle_time_per_interval"] = settle
    m["rms_tracking_error"] = [_f(v) for v in np.sqrt(np.mean(err ** 2, axis=0))] if n else nul2
    if after.any() and res.stable:
        m["rms_tracking_error_after_1s"] = [_f(v) for v in np.sqrt(np.mean(err[after] ** 2, axis=0))]
        m["max_tracking_error_after_1s"] = [_f(v) for v in np.abs(err[after]).max(axis=0)]
    else:  # an unstable run has no meaningful steady error
        m["rms_tracking_error_after_1s"] = nul2
        m["max_tracking_error_after_1s"] = nul2
    me = m["max_tracking_error_after_1s"]
    if not m["stable"]:
        m["tracks"] = False
    elif None in me:  # no sample after the start-up transient
        m["tracks"] = None
    else:
        m["tracks"] = bool(max(me) < math.radians(TRACKING_MAX_ERROR_DEG))
    per = []
    for i in range(_N_INTERVALS):
        a_, b_ = int(round(i * PAPER["interval_s"] / ts)), int(round((i + 1) * PAPER["interval_s"] / ts))
        per.append(_f(np.abs(err[a_:b_]).max()) if b_ <= n else None)
    m["max_tracking_error_per_interval"] = per
    m["peak_torque"] = [_f(v) for v in np.abs(res.u_commanded).max(axis=0)] if n else nul2
    m["rms_torque"] = [_f(v) for v in np.sqrt(np.mean(res.u_commanded ** 2, axis=0))] if n else nul2
    m["peak_applied_torque"] = [_f(v) for v in np.abs(res.u_applied).max(axis=0)] if n else nul2
    m["empty_set_samples"] = int(res.inconsistent_times.size)
    cc = res.centre_costs
    walls = cc["wall_s"][np.isfinite(cc["wall_s"])]
    m["centre_computations"] = int(cc["time"].size)
    m["centre_wall_s_total"] = _f(walls.sum()) if walls.size else None
    m["centre_wall_ms_mean"] = _f(1e3 * walls.mean()) if walls.size else None
    its = cc["iterations"][cc["iterations"] >= 0]
    m["lp_iterations_total"] = int(its.sum()) if its.size else None
    sim_ms = n * ts * 1e3
    if spec["estimator"] == "ellipsoid" and np.isfinite(res.estimator_flops).any():
        m["kflop_per_ms"] = _f(np.nansum(res.estimator_flops) / sim_ms / 1e3)
        m["kflop_per_ms_kind"] = "counted (Fogel-Huang updates, every sample)"
    elif spec["estimator"] == "lp" and cc["time"].size:
        m["kflop_per_ms"] = _f(_lp_flops(res).sum() / sim_ms / 1e3)
        m["kflop_per_ms_kind"] = "estimated (LP iterations x rows x columns)"
    else:
        m["kflop_per_ms"] = None
        m["kflop_per_ms_kind"] = None
    if after.any() and res.stable:
        m["theta_rel_error_median_after_1s"] = _f(np.median(rel[after]))
        m["theta_rel_error_max_after_1s"] = _f(rel[after].max())
    else:
        m["theta_rel_error_median_after_1s"] = m["theta_rel_error_max_after_1s"] = None
    costs = np.concatenate([cc["feed_wall_s"], cc["wall_s"]]) if cc["time"].size else np.zeros(0)
    costs = costs[np.isfinite(costs)]
    m["estimator_compute_s"] = _f(costs.sum()) if costs.size else None
    if m["switch_times"] == "unknown":
        # how late each jump was found: the first empty set at or after the switch, within its interval
        incons = np.rint(np.asarray(res.inconsistent_times) / ts).astype(np.int64)
        delays = []
        for ks in sc.switch_samples():
            if ks >= n:
                break
            hit = incons[(incons >= ks) & (incons < ks + int(round(PAPER["interval_s"] / ts)))]
            delays.append(int(hit[0] - ks) if hit.size else None)
        m["switch_detection_delay_samples"] = delays
    else:
        m["switch_detection_delay_samples"] = None
    m["n_validations"] = extra.get("n_validations")
    m["n_fallbacks"] = extra.get("n_fallbacks")
    m["wall_time_s"] = _f(res.wall_time_s)
    m["error"] = extra.get("error")
    return m


def set_snapshots(res, interval=1, instants=(5, 30, 495), dims=((0, 1), (2, 3)), dbar=(2.0, 4.0)):
    """Ellipsoid, parallelotope and exact polytope on the same data, projected to 2-D at a few instants.

    The strips of one load interval of ``res`` (from the reset at its start) are
    fed to an :class:`~setmembership.estimators.ellipsoid.EllipsoidEstimator`
    (started as the controller restarts it: the smallest ball centred at the
    parameter in the loop that contains the prior box), to a
    :class:`~setmembership.estimators.parallelotope.ParallelotopeEstimator`
    (from the prior box) and to a
    :class:`~setmembership.estimators.polytope.PolytopeEstimator`; after
    ``instants`` samples both sets are projected onto ``dims``.

    Parameters
    ----------
    res : SimulationResult
    interval : int
        Load interval (0.5 s each).
    instants : sequence of int
        Numbers of samples after the reset.
    dims : sequence of (int, int)
    dbar : array_like (2,)
        Strip half-widths.

    Returns
    -------
    list of dict
        ``time``, ``samples``, ``dims``, ``ellipse`` (boundary, (m, 2)),
        ``polygon`` (vertices, (p, 2)), ``parallelotope`` (vertices, (q, 2)), ``truth``, ``ell_centre``, ``lp_centre``,
        ``volume_ratio`` (4-D, ellipsoid / polytope; None when not computable).
    """
    from ..control import physical_prior
    from ..estimators.base import prior_ball
    from ..estimators.ellipsoid import EllipsoidEstimator
    from ..estimators.parallelotope import ParallelotopeEstimator
    from ..estimators.polytope import PolytopeEstimator
    from ..plants.two_link import TwoLinkArm
    from ..sets import Box, Polytope

    lo, up = physical_prior()
    ts = res.scenario.sample_time
    a = int(round(interval * PAPER["interval_s"] / ts))
    b = min(res.n_samples, int(round((interval + 1) * PAPER["interval_s"] / ts)))
    if b <= a:
        return []
    ell = EllipsoidEstimator(*prior_ball(lo, up, res.theta[a]), on_inconsistent="status")
    poly = PolytopeEstimator(Box(lo, up), on_inconsistent="status")
    par = ParallelotopeEstimator.from_box(lo, up, on_inconsistent="status")
    Phi, y = TwoLinkArm().record(res.q[a:b], res.qd[a:b], res.qdd[a:b], res.torque_data[a:b])
    bounds = np.tile(np.asarray(dbar, dtype=float), b - a)
    out, fed = [], 0
    for k in sorted(int(i) for i in instants):
        k = min(k, b - a)
        rows = slice(2 * fed, 2 * k)
        ell.update_batch(Phi[rows], y[rows], bounds[rows])
        poly.update_batch(Phi[rows], y[rows], bounds[rows])
        par.update_batch(Phi[rows], y[rows], bounds[rows])
        fed = k
        # the ellipsoid contains the exact set: strips containing it are redundant (the set is
        # unchanged; this only makes the projection LPs smaller)
        poly.prune(ellipsoid=ell.ellipsoid())
        P = Polytope(poly.A, poly.b)
        lp_c, _ = poly.chebyshev_center(reference=ell.center)
        try:
            vr = float(ell.ellipsoid().volume() / P.volume())
        except Exception:  # degenerate / too many vertices: leave it out
            vr = None
        truth = res.theta_true[a + k - 1]
        for d in dims:
            d = list(d)
            out.append({"time": float(res.t[a + k - 1]), "samples": k, "dims": d,
                        "ellipse": ell.ellipsoid().project(d).boundary(120),
                        "polygon": P.project(d).boundary(200), "parallelotope": par.shadow(d),
                        "truth": truth[d], "ell_centre": ell.center[d],
                        "lp_centre": lp_c[d], "volume_ratio": vr})
    return out


# ---------------------------------------------------------------------------
# claims
# ---------------------------------------------------------------------------


def _find(runs, controller, estimator=None, hz=None, torque="applied", switch_times="known", scenario="paper",
          auto_reset=None):
    for r in runs:
        if (r["controller"] == controller and r["estimator"] == estimator and r["actuator_hz"] == hz
                and r["torque_data"] == torque and r.get("switch_times", "known") == switch_times
                and r.get("scenario", "paper") == scenario
                and (auto_reset is None or bool(r.get("auto_reset")) == auto_reset)):
            return r
    return None


def _deg(x, fmt="{:.2f}"):
    return "n/a" if x is None else fmt.format(math.degrees(x))


def _act(hz):
    return "ideal" if hz is None else f"{hz} Hz"


def _num(x, fmt="{:.3g}"):
    return "n/a" if x is None else fmt.format(x)


def _vals(lst):
    return [v for v in (lst or []) if v is not None]


def _worst(r, key):
    v = _vals(r[key]) if r else []
    return max(v) if v else None


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and its verdict, computed from the runs' metrics.

    Attributes
    ----------
    claim : str
        The claim, as the paper makes it (or as this library adds it).
    paper : str
        What the paper says (the figure or number).
    measured : str
        Our numbers, in words.
    verdict : str
        ``"reproduced"``, ``"partly"``, ``"not reproduced"`` or ``"not measured"``.
    why : str
        The reason for the verdict, in plain words.
    """

    claim: str
    paper: str
    measured: str
    verdict: str
    why: str

    def as_dict(self):
        """The claim as the plain dict stored in ``metrics.json``."""
        return {"claim": self.claim, "paper": self.paper, "measured": self.measured, "verdict": self.verdict,
                "why": self.why}


def _claim_fig4_tracking_order(runs):
    """Fig. 4: the ordering of the tracking errors."""
    # Fig. 4 ordering of the tracking errors
    order = [("unfalsified", "lp", None), ("unfalsified", "lp", 20), ("unfalsified", "lp", 5),
             ("slotine-li", None, None), ("slotine-li", None, 20)]
    names = ["LP ideal", "LP 20 Hz", "LP 5 Hz", "SL ideal", "SL 20 Hz"]
    errs, rmss = [], []
    for c, e, hz in order:
        r = _find(runs, c, e, hz)
        v = _vals(r["max_tracking_error_after_1s"]) if r else []
        w = _vals(r["rms_tracking_error_after_1s"]) if r else []
        errs.append(max(v) if len(v) == 2 else None)
        rmss.append(max(w) if len(w) == 2 else None)
    measured = ("max |e| after 1 s (worse joint): " + ", ".join(
        f"{nm} {_num(None if v is None else math.degrees(v), '{:.2f}')}" for nm, v in zip(names, errs))
        + " deg; RMS after 1 s: " + ", ".join(
        f"{nm} {_num(None if v is None else math.degrees(v), '{:.2f}')}" for nm, v in zip(names, rmss)) + " deg")
    if any(v is None for v in errs):
        verdict, why = "not measured", "a run is missing or blew up"
    else:
        # the claimed chain: LP ideal < LP 20 Hz < LP 5 Hz < each Slotine-Li run
        relations = [(0, 1), (1, 2)] + [(i, j) for i in range(3) for j in (3, 4)]
        failed = [(names[i], names[j]) for i, j in relations if not errs[i] < errs[j]]
        n_ok = len(relations) - len(failed)
        if not failed:
            verdict, why = "reproduced", "the unfalsified errors grow with the actuator lag and all stay below Slotine-Li's"
        else:
            verdict = "partly" if n_ok >= len(relations) / 2 else "not reproduced"
            why = (f"{n_ok} of {len(relations)} claimed orderings hold; not: "
                   + ", ".join(f"{a} < {b}" for a, b in failed))
            bad5 = [f for f in failed if f[0] == "LP 5 Hz"]
            if bad5:
                r5 = _find(runs, "unfalsified", "lp", 5)
                seg = r5.get("max_tracking_error_per_interval") or []
                worst = max(range(len(seg)), key=lambda i: seg[i] if seg[i] is not None else -1) if seg else None
                if worst is not None and seg[worst] is not None:
                    why += (f" (the 5 Hz run's largest error, {math.degrees(seg[worst]):.1f} deg, is in interval "
                            f"{worst}, just after a {'heavy-to-light' if worst % 2 == 0 else 'light-to-heavy'} "
                            "switch)")
    return Claim("Fig. 4: smallest tracking errors for unfalsified (ideal < 20 Hz < 5 Hz), then Slotine-Li (ideal, 20 Hz)",
        "ordering as stated", measured, verdict,
        why + "; measured after the 1 s start-up transient, applied torque data")
    return None

def _claim_fig4_torques_not_larger(runs):
    """Fig. 4: the unfalsified peak torques are not larger than Slotine-Li's."""
    # torques not larger
    pairs, bigger, rows = [], 0, []
    for hz in (None, 20):
        u = _find(runs, "unfalsified", "lp", hz)
        s = _find(runs, "slotine-li", None, hz)
        if u and s and None not in u["peak_torque"] and None not in s["peak_torque"]:
            for j in range(2):
                pairs.append((u["peak_torque"][j], s["peak_torque"][j]))
                bigger += u["peak_torque"][j] > s["peak_torque"][j]
            rows.append(f"{_act(hz)}: LP {u['peak_torque'][0]:.0f}/{u['peak_torque'][1]:.0f} vs "
                        f"SL {s['peak_torque'][0]:.0f}/{s['peak_torque'][1]:.0f} N m")
    if not pairs:
        verdict, why = "not measured", "runs missing"
    elif bigger == 0:
        verdict, why = "reproduced", "the unfalsified peak torques are not larger than Slotine-Li's on either joint"
    elif bigger < len(pairs):
        verdict, why = "partly", f"{bigger} of {len(pairs)} joint/actuator pairs have a larger unfalsified peak"
    else:
        verdict, why = "not reproduced", "the unfalsified peak torques are larger"
    return Claim("Fig. 4: the unfalsified controller does it without larger torques", "not larger",
        "peak commanded torque joint 1/2: " + "; ".join(rows), verdict, why)
    return None

def _claim_fig5_square_waves(runs):
    """Fig. 5: the unfalsified estimates converge in every interval, for every actuator."""
    # Fig. 5 crisp square waves for all actuators
    conv = config.REPRODUCE_CONVERGED_REL_ERROR
    rows, ok_act, settle_all = [], 0, []
    n_act = 0
    for hz in _ACTUATORS:
        r = _find(runs, "unfalsified", "lp", hz)
        if r is None:
            continue
        n_act += 1
        ends = r["theta_rel_error_end_of_interval"]
        v = _vals(ends)
        good = bool(r["stable"] and v and max(v) < conv)
        ok_act += bool(good)
        settle_all += _vals(r["theta_settle_time_per_interval"])
        rows.append(f"{_act(hz)} max {_num(100 * max(v) if v else None, '{:.2f}')} %")
    never = sum(1 for hz in _ACTUATORS for s in ((_find(runs, "unfalsified", "lp", hz) or {}).get(
        "theta_settle_time_per_interval") or []) if s is None)
    measured = ("end-of-interval parameter error: " + ", ".join(rows)
                + f"; settling below {100 * conv:g} %: median "
                + _num(1e3 * float(np.median(settle_all)) if settle_all else None, "{:.0f}") + " ms after the switch")
    if n_act == 0:
        verdict, why = "not measured", "runs missing"
    elif ok_act == n_act and never == 0:
        verdict, why = "reproduced", (f"every interval ends within {100 * conv:g} % of the true parameters "
                                      "for all three actuators (applied torque data)")
    elif ok_act > 0:
        verdict, why = "partly", f"{ok_act} of {n_act} actuators converge in every interval"
    else:
        verdict, why = "not reproduced", "no actuator converges in every interval"
    return Claim("Fig. 5: unfalsified estimates follow the true parameters as crisp square waves, the same for all actuators",
        "crisp square waves", measured, verdict, why)
    return None

def _claim_fig5_slotine_li_sluggish(runs):
    """Fig. 5: Slotine-Li never reaches the true parameters."""
    # Slotine-Li sluggish
    slug = config.REPRODUCE_SLUGGISH_REL_ERROR
    rows, all_slow, n = [], True, 0
    for hz in (None, 20):
        r = _find(runs, "slotine-li", None, hz)
        if r is None:
            continue
        v = _vals(r["theta_rel_error_end_of_interval"])
        if not v:
            continue
        n += 1
        all_slow &= min(v) > slug
        rows.append(f"{_act(hz)} min {100 * min(v):.0f} %")
    if n == 0:
        verdict, why = "not measured", "runs missing"
    elif all_slow:
        verdict, why = "reproduced", (f"Slotine-Li's end-of-interval error never drops below {100 * slug:g} %: "
                                      "its gradient adaptation is far slower than the 0.5 s load switches")
    else:
        verdict, why = "not reproduced", f"Slotine-Li gets within {100 * slug:g} % in some interval"
    return Claim("Fig. 5: Slotine-Li estimates are sluggish and never reach the true parameters", "never reach",
        "end-of-interval parameter error: " + ", ".join(rows), verdict, why)
    return None

def _claim_fig6_falsifications(runs):
    """Fig. 6: 6-18 LP solves per load interval."""
    # Fig. 6 falsifications per interval
    lo_f, hi_f = PAPER["falsifications_per_interval"]
    rows, inside, total, outside, out_idx = [], 0, 0, [], []
    for hz in _ACTUATORS:
        r = _find(runs, "unfalsified", "lp", hz)
        if r is None:
            continue
        v = r["falsifications_per_interval"]
        vv = _vals(v)
        if not vv:
            continue
        inside += sum(lo_f <= c <= hi_f for c in vv)
        total += len(vv)
        out_i = [i for i, c in enumerate(v) if c is not None and not lo_f <= c <= hi_f]
        out_idx += out_i
        if out_i:
            outside.append(f"{_act(hz)}: intervals {', '.join(f'{i} ({v[i]})' for i in out_i)}")
        rows.append(f"{_act(hz)} {min(vv)}-{max(vv)} (median {np.median(vv):g})")
    light_after_heavy = sum(1 for i in out_idx if i % 2 == 0 and i > 0)
    n_out = total - inside
    if total == 0:
        verdict, why = "not measured", "runs missing"
    elif inside == total:
        verdict, why = "reproduced", f"every interval has {lo_f}-{hi_f} LP solves"
    else:
        verdict = "partly" if inside >= total / 2 else "not reproduced"
        why = (f"{inside} of {total} intervals are in {lo_f}-{hi_f}; outside: " + "; ".join(outside)
               + f" ({light_after_heavy} of {n_out} are light-load intervals after a heavy one; interval 0 is "
               "the start, odd intervals carry the heavy load)")
    return Claim("Fig. 6: 6-18 falsifications (LP solves) per 0.5 s interval", f"{lo_f}-{hi_f}",
        "LP centre, applied torque: " + "; ".join(rows), verdict, why)
    return None

def _claim_fig6_computing_load(runs):
    """Fig. 6: the computing load in kflop per ms."""
    # Fig. 6 computing load
    lp = [r for r in (_find(runs, "unfalsified", "lp", hz) for hz in _ACTUATORS) if r and r["kflop_per_ms"] is not None]
    el = [r for r in (_find(runs, "unfalsified", "ellipsoid", hz) for hz in _ACTUATORS)
          if r and r["kflop_per_ms"] is not None]
    target, fac = PAPER["kflop_per_ms"], config.REPRODUCE_LOAD_FACTOR
    if lp:
        lp_v = [r["kflop_per_ms"] for r in lp]
        wall = [r["centre_wall_s_total"] / r["t_final"] * 1e3 for r in lp if r["centre_wall_s_total"] is not None]
        measured = (f"LP (estimated): {min(lp_v):.2f}-{max(lp_v):.2f} kflop/ms; LP wall time "
                    f"{_num(min(wall) if wall else None, '{:.2f}')}-{_num(max(wall) if wall else None, '{:.2f}')} "
                    "ms per s simulated")
        if el:
            measured += "; ellipsoid (counted): " + ", ".join(f"{r['kflop_per_ms']:.2f}" for r in el) + " kflop/ms"
        within = [target / fac <= v <= target * fac for v in lp_v]
        if all(within):
            verdict, why = "reproduced", f"same order of magnitude (within a factor {fac:g})"
        elif any(within):
            verdict, why = "partly", f"some actuators within a factor {fac:g}"
        else:
            verdict, why = "not reproduced", (f"the estimate is more than a factor {fac:g} away; the paper's flop "
                                              "count depends on its LP code, which it does not describe, and "
                                              "HiGHS counts no flops (ours is an estimate from iterations and LP size)")
    else:
        measured, verdict, why = "n/a", "not measured", "LP runs missing"
    return Claim("Fig. 6: average load about 0.8 kflop per ms of simulated time", f"{target} kflop/ms", measured,
        verdict, why)
    return None

def _claim_slotine_li_unstable_5hz(runs):
    """Slotine-Li with the 5 Hz actuator blows up."""
    # Slotine-Li unstable at 5 Hz
    r = _find(runs, "slotine-li", None, 5)
    if r is None:
        return Claim("Slotine-Li with the 5 Hz actuator is unstable", "unstable", "n/a", "not measured", "run missing")
    else:
        return Claim("Slotine-Li with the 5 Hz actuator is unstable", "unstable",
            "stable" if r["stable"] else f"unstable ({r['message']})",
            "reproduced" if not r["stable"] else "not reproduced",
            "the 5 Hz lag destabilises the PD-plus-adaptation loop (K_D = 100)" if not r["stable"]
            else "it stayed bounded over the horizon")
    return None

def _claim_commanded_torque_reading(runs):
    """The commanded torque as data (the other reading of the paper)."""
    # the other reading of the torque data
    conv = config.REPRODUCE_CONVERGED_REL_ERROR
    rows, conv_n, tot = [], 0, 0
    for hz in (20, 5):
        rr = _find(runs, "unfalsified", "lp", hz, "commanded")
        if rr is None:
            continue
        v = _vals(rr["theta_rel_error_end_of_interval"])
        tot += 1
        ok = bool(v) and max(v) < conv
        conv_n += ok
        me = _vals(rr["max_tracking_error_after_1s"])
        state = ("blew up" if not rr["stable"] else
                 f"no blow-up, max |e| after 1 s {math.degrees(max(me)):.0f} deg"
                 + ("" if rr.get("tracks") is None else (", tracks" if rr["tracks"] else ", does not track"))
                 if me else "no blow-up")
        rows.append(f"{_act(hz)}: {rr['empty_set_samples']} empty-set samples, end error max "
                    f"{_num(100 * max(v) if v else None, '{:.0f}')} %, {state}")
    if tot:
        verdict = "reproduced" if conv_n == tot else ("partly" if conv_n else "not reproduced")
        n_div = sum(1 for hz in (20, 5) if (_find(runs, "unfalsified", "lp", hz, "commanded") or {}).get("stable") is False)
        n_lost = sum(1 for hz in (20, 5) if (_find(runs, "unfalsified", "lp", hz, "commanded") or {}).get("stable")
                     and (_find(runs, "unfalsified", "lp", hz, "commanded") or {}).get("tracks") is False)
        why = ("with a lagging actuator the commanded torque differs from the applied one by far more than "
               "dbar, so every parameter is falsified (empty set); the controller reports it and falls back "
               "to a safe fixed parameter ("
               + ("no blow-up" if n_div == 0 else f"{n_div} run(s) blew up anyway")
               + "), but the estimates do not converge"
               + (f" and {n_lost} run(s) lose the trajectory (max |e| after 1 s above "
                  f"{TRACKING_MAX_ERROR_DEG:g} deg)" if n_lost else "")
               if conv_n < tot else "the claims also hold with the commanded torque as data")
        return Claim("Fig. 5 under the other reading: commanded torque as data (lagging actuators)",
            "(not stated: the paper does not say which torque is data)", "; ".join(rows), verdict, why)
    return None

def _claim_ellipsoid_and_validated(runs):
    """The ellipsoid and validated centres in place of the LP (this library's proposal)."""
    # the library's proposal
    conv = config.REPRODUCE_CONVERGED_REL_ERROR
    rows, ok_n, tot = [], 0, 0
    for est in ("ellipsoid", "validated"):
        for hz in _ACTUATORS:
            rr = _find(runs, "unfalsified", est, hz)
            if rr is None:
                continue
            tot += 1
            v = _vals(rr["theta_rel_error_end_of_interval"])
            ok = bool(rr["stable"] and v and max(v) < conv)
            ok_n += ok
            fb = "" if rr.get("n_fallbacks") is None else f", LP fallbacks {rr['n_fallbacks']}/{rr['n_validations']}"
            rows.append(f"{est} {_act(hz)}: max {_num(100 * max(v) if v else None, '{:.2f}')} %{fb}")
    if tot:
        verdict = "reproduced" if ok_n == tot else ("partly" if ok_n else "not reproduced")
        return Claim("Fig. 5 with the ellipsoid / validated centre instead of the LP (this library's proposal)",
            "(not in the paper; this library's proposal: the recursive ellipsoid instead of the LP)",
            "end-of-interval parameter error: " + "; ".join(rows), verdict,
            f"{ok_n} of {tot} runs converge within {100 * conv:g} % in every interval")
    return None

def _claim_unknown_switch_times(runs):
    """Without known switch times: the ellipsoid restarted when its set empties."""
    # without known switch times (the ellipsoid; a load jump shows as an empty set and restarts it)
    conv = config.REPRODUCE_CONVERGED_REL_ERROR
    rows, ok_n, tot, notes, delays = [], 0, 0, [], []
    for hz in _ACTUATORS:
        ru = _find(runs, "unfalsified", "ellipsoid", hz, switch_times="unknown")
        rk = _find(runs, "unfalsified", "ellipsoid", hz)
        if ru is None:
            continue
        tot += 1
        v = _vals(ru["theta_rel_error_end_of_interval"])
        me = _vals(ru["max_tracking_error_after_1s"])
        ok = bool(ru["stable"] and v and max(v) < conv)
        ok_n += ok
        delays += _vals(ru.get("switch_detection_delay_samples"))
        known = ""
        if rk is not None and _vals(rk["max_tracking_error_after_1s"]):
            known = (f" (known: {math.degrees(max(_vals(rk['max_tracking_error_after_1s']))):.2f} deg, "
                     f"{sum(_vals(rk['falsifications_per_interval']))} falsifications, end error max "
                     f"{_num(100 * max(_vals(rk['theta_rel_error_end_of_interval'])), '{:.2f}')} %)")
        rows.append(f"{_act(hz)}: max |e| after 1 s "
                    + (f"{math.degrees(max(me)):.2f} deg" if me else "-")
                    + f", {sum(_vals(ru['falsifications_per_interval']))} falsifications, "
                    f"{ru['empty_set_samples']} empty sets, end error max "
                    f"{_num(100 * max(v) if v else None, '{:.2f}')} %" + known)
        if not ok:
            notes.append(_act(hz))
    if tot:
        verdict = "reproduced" if ok_n == tot else ("partly" if ok_n else "not reproduced")
        found = ((f"; each jump found {min(delays)}" + ("" if min(delays) == max(delays) else f"-{max(delays)}")
                  + " samples after the switch (0: at the first sample of the new load)") if delays else "")
        return Claim("Fig. 5 without known switch times (the ellipsoid, restarted when the data empty its set)",
            "(not in the paper, which resets the estimator at the known switch times)", "; ".join(rows) + found,
            verdict, f"{ok_n} of {tot} runs end every interval within {100 * conv:g} %"
            + (f"; not: {', '.join(notes)}" if notes else "")
            + "; at a restart the estimator takes the offending sample and re-applies the most recent ones "
              "(newest first, up to the first one inconsistent with it), and its centre enters the loop at once")
    return None

def _claim_slowly_varying_payload(runs):
    """A slowly varying payload: a drift bound against auto_reset."""
    # a slowly varying payload (not in the paper): drift bound against auto_reset, the floor
    rows, ok_n, tot, med, n_measured = [], 0, 0, [], 0
    for hz in _ACTUATORS:
        rd = _find(runs, "unfalsified", "ellipsoid-drift", hz, switch_times="none", scenario="payload")
        ra = _find(runs, "unfalsified", "ellipsoid", hz, switch_times="none", scenario="payload", auto_reset=True)
        rt = _find(runs, "computed-torque", None, hz, switch_times="none", scenario="payload")
        if rd is None or ra is None:
            continue
        tot += 1
        ed, ea = _worst(rd, "max_tracking_error_after_1s"), _worst(ra, "max_tracking_error_after_1s")
        et = _worst(rt, "max_tracking_error_after_1s") if rt else None
        n_measured += ed is not None and ea is not None
        ok = bool(rd["stable"] and rd["empty_set_samples"] == 0 and ed is not None and ea is not None and ed < ea)
        ok_n += ok
        if rd["theta_rel_error_median_after_1s"] is not None:
            med.append(rd["theta_rel_error_median_after_1s"])

        def part(name, r):
            return (f"{name} max |e| {_deg(_worst(r, 'max_tracking_error_after_1s'))} deg "
                    f"(RMS {_deg(_worst(r, 'rms_tracking_error_after_1s'), '{:.3f}')}), "
                    f"{sum(_vals(r['falsifications_per_interval']))} falsifications, {r['empty_set_samples']} "
                    f"empty sets, parameter error median/max "
                    f"{_num(None if r['theta_rel_error_median_after_1s'] is None else 100 * r['theta_rel_error_median_after_1s'], '{:.1f}')}/"
                    f"{_num(None if r['theta_rel_error_max_after_1s'] is None else 100 * r['theta_rel_error_max_after_1s'], '{:.0f}')} %")

        rows.append(f"{_act(hz)}: " + part("drift bound", rd) + "; " + part("auto_reset only", ra)
                    + f"; true parameter max |e| {_deg(et)} deg")
    if tot and n_measured == 0:
        return Claim("Slowly varying payload: with a drift bound the unfalsified ellipsoid follows the payload without "
            "empty sets and tracks better than with auto_reset alone",
            "(not in the paper: payload 2 -> 20 kg ramp plus 2 sin(pi t) kg, after 1 s)", "; ".join(rows),
            "not measured", "the horizon ends at 1 s: nothing after the start-up")
    elif tot:
        verdict = "reproduced" if ok_n == tot else ("partly" if ok_n else "not reproduced")
        return Claim("Slowly varying payload: with a drift bound the unfalsified ellipsoid follows the payload without "
            "empty sets and tracks better than with auto_reset alone",
            "(not in the paper: payload 2 -> 20 kg ramp plus 2 sin(pi t) kg, after 1 s)", "; ".join(rows), verdict,
            f"{ok_n} of {tot} actuators: no empty set and a smaller max |e| than auto_reset (the known-parameter "
            "computed torque is the floor)"
            + (f"; the parameter in the loop is only as good as the excitation: median error "
               f"{100 * min(med):.1f}-{100 * max(med):.1f} %, with excursions in the poorly excited directions"
               if med else ""))
    return None

def _claim_exact_polytope_as_lp(runs):
    """The exact recursive polytope decides like the LP over all strips."""
    # the exact recursive polytope in the loop against the LP over all strips
    rows, same_n, tot, ratios = [], 0, 0, []
    for hz in _ACTUATORS:
        rx = _find(runs, "unfalsified", "exact", hz)
        rl = _find(runs, "unfalsified", "lp", hz)
        if rx is None or rl is None:
            continue
        tot += 1
        fx, fl = rx["falsifications_per_interval"], rl["falsifications_per_interval"]
        same = bool(rx["stable"] and rl["stable"] and fx == fl and _vals(fx))
        same_n += same
        cx, cl = rx.get("estimator_compute_s"), rl.get("estimator_compute_s")
        ratio = cx / cl if cx is not None and cl else None
        if ratio is not None:
            ratios.append(ratio)
        rows.append(f"{_act(hz)}: same falsification counts per interval {'yes' if same else 'no'}"
                    + ("" if same else f" (exact {_vals(fx)}, LP {_vals(fl)})")
                    + f", max |e| after 1 s exact {_deg(_worst(rx, 'max_tracking_error_after_1s'))} / LP "
                    f"{_deg(_worst(rl, 'max_tracking_error_after_1s'))} deg, estimator compute exact "
                    f"{_num(cx, '{:.2f}')} s / LP {_num(cl, '{:.2f}')} s (ratio {_num(ratio, '{:.2f}')})")
    if tot:
        verdict = "reproduced" if same_n == tot else ("partly" if same_n else "not reproduced")
        return Claim("The exact recursive polytope in the loop decides like the LP over all strips",
            "(not in the paper: the same set kept as facets and vertices, its Chebyshev centre)", "; ".join(rows),
            verdict, f"{same_n} of {tot} actuators have the LP's falsification counts in every interval"
            + (f"; its compute (strips fed plus centres, wall clock) is {min(ratios):.2f}-{max(ratios):.2f} times "
               "the LP's" if ratios else ""))
    return None


#: The claim rules, in the order of the report: each takes the runs and returns a
#: :class:`Claim`, or ``None`` when none of its runs is there.
CLAIM_RULES = (
    _claim_fig4_tracking_order,
    _claim_fig4_torques_not_larger,
    _claim_fig5_square_waves,
    _claim_fig5_slotine_li_sluggish,
    _claim_fig6_falsifications,
    _claim_fig6_computing_load,
    _claim_slotine_li_unstable_5hz,
    _claim_commanded_torque_reading,
    _claim_ellipsoid_and_validated,
    _claim_unknown_switch_times,
    _claim_slowly_varying_payload,
    _claim_exact_polytope_as_lp,
)


#: Keys of a run's metrics that say which run it is (read by every claim to find its runs);
#: a claim that reads any other key of a perturbed run depends on the draw.
_RUN_IDENTITY = frozenset(("controller", "estimator", "actuator_hz", "torque_data", "switch_times", "scenario",
                           "auto_reset", "shortened", "t_final", "label", "draw"))


class _ReadLog(dict):
    """A run's metrics that notes in ``log`` whether a claim read a measured value of it."""

    def __init__(self, metrics, log):
        super().__init__(metrics)
        self._log = log

    def __getitem__(self, key):
        if key not in _RUN_IDENTITY:
            self._log.add(key)
        return super().__getitem__(key)

    def get(self, key, default=None):
        if key not in _RUN_IDENTITY:
            self._log.add(key)
        return super().get(key, default)


def claims_over_draws(runs, drawn):
    """The verdict of every claim on every draw of the cheap runs.

    Parameters
    ----------
    runs : list of dict
        The nominal runs (:func:`run_metrics` entries), as for :func:`evaluate_claims`.
    drawn : list of dict
        One entry per perturbed draw (:func:`draw_perturbation`, draws 1, 2, ...):
        run index -> the metrics of that run in that draw. Runs without a
        draw (the LP-based ones) are taken as they are.

    Returns
    -------
    list of dict or None
        For each claim :func:`evaluate_claims` returns, in its order: ``None``
        when the claim reads no measured value of a drawn run (it depends on
        no draw), else ``{"draws": D, "verdicts": [...]}`` with the verdict on
        the nominal run first and then one per perturbed draw.
    """
    indices = set().union(*(d.keys() for d in drawn)) if drawn else set()
    out = []
    for rule in CLAIM_RULES:
        log = set()
        watched = [_ReadLog(r, log) if i in indices else r for i, r in enumerate(runs)]
        nominal = rule(watched)
        if nominal is None:
            continue
        if not log or not drawn:
            out.append(None)
            continue
        verdicts = [nominal.verdict]
        for d in drawn:
            claim = rule([d.get(i, r) for i, r in enumerate(runs)])
            verdicts.append("not measured" if claim is None else claim.verdict)
        out.append({"draws": len(verdicts), "verdicts": verdicts})
    return out


def _over_draws(entry):
    """Words for the verdicts of one claim over the draws (``claims_over_draws``)."""
    if entry is None:
        return "nominal only (reads no drawn run)"
    counts = {}
    for v in entry["verdicts"]:
        counts[v] = counts.get(v, 0) + 1
    if len(counts) == 1:
        return f"{next(iter(counts))} in all {entry['draws']} draws"
    order = ("reproduced", "partly", "not reproduced", "not measured")
    return ", ".join(f"{counts[v]} {v}" for v in order if v in counts) + f" (of {entry['draws']} draws)"


def evaluate_claims(runs):
    """Each claim of the paper (its simulation section) with a verdict computed from ``runs``.

    Parameters
    ----------
    runs : list of dict
        Entries of :func:`run_metrics`.

    Returns
    -------
    list of dict
        ``claim``, ``paper`` (what the paper says), ``measured`` (text with our
        numbers), ``verdict`` (``"reproduced"``, ``"partly"``, ``"not reproduced"``,
        ``"not measured"``) and ``why`` (plain words): :meth:`Claim.as_dict`
        of each rule of :data:`CLAIM_RULES` that has its runs.

    Notes
    -----
    A new claim is one more function ``runs -> Claim | None`` appended to
    :data:`CLAIM_RULES`; the report and the README block list whatever the rules return.
    """
    return [claim.as_dict() for claim in (rule(runs) for rule in CLAIM_RULES) if claim is not None]


# ---------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------

def _setup_points(runs):
    shortened = sorted({_label(r) for r in runs if r.get("shortened")})
    pts = [
        ("Sampling period", "not stated", "1 ms (1 kHz), zero-order hold, 4 RK4 steps per sample"),
        ("Which torque is data", "not stated",
         "default: the torque the actuator applies at the joints (u_a, without the disturbance); the commanded "
         "torque u is run too (`torque_data = \"commanded\"`). With the ideal actuator both are the same signal"),
        ("Prior Theta0", "box [-100, 100]^4",
         "the box with th1 >= 0.2 and th2 >= 0.1 (excludes theta = 0, whose u = 0 is never falsified, and "
         "non-positive inertias); centres are clipped into it"),
        ("Ellipsoid reset at a switch", "(the paper has no ellipsoid)",
         "the smallest ball centred at the parameter in the loop that contains the prior box (a ball centred "
         "at the box centre makes the first centres ~(50, 50, 0, 0) and blows the arm up)"),
        ("Acceleration qdd", "measured",
         "taken exactly from the true dynamics at the sample (no differentiation noise)"),
        ("LP optimum not unique", "not discussed",
         "among centres within 1e-6 of the optimal radius, the one closest (L1) to the current theta"),
        ("Disturbance bound, gain, delay", "dbar = (2, 4), lam = 20, 1 ms",
         "as stated; the true parameter is never falsified by the disturbance (|d| <= (1, 2) < dbar)"),
        ("Kalman baseline", "not in the paper",
         "random-walk-free Kalman filter (recursive least squares) on the same strips, certainty "
         "equivalence (new estimate every sample)"),
    ]
    if any(r.get("switch_times") == "unknown" for r in runs):
        pts.append(("Switch times unknown", "(not in the paper)",
                    "no reset at the switches; a strip that empties the ellipsoid restarts it from the prior (the "
                    "ball around the parameter in the loop) with that sample, then re-applies up to "
                    f"{config.AUTO_RESET_REPLAY_SAMPLES} of the most recent samples, newest first, up to the first "
                    "one inconsistent with it; the restarted set's centre enters the loop after the computation "
                    "delay (`auto_reset=True`)"))
    if any(r.get("scenario") == "payload" for r in runs):
        from ..simulate import payload_drift_bound, payload_scenario

        sc = payload_scenario(t_final=max(r["t_final"] for r in runs if r.get("scenario") == "payload"))
        delta = payload_drift_bound(sc)
        pts.append(("Slowly varying payload", "(not in the paper)",
                    "end-effector mass me(t) = 2 + 3.6 t + 2 sin(pi t) kg with Ie = 0.125 me (the paper's ratio), "
                    "a new true parameter every sample, no resets; the ellipsoid's drift bound per sample is "
                    f"{config.PAYLOAD_DRIFT_MARGIN:g} times the largest change of each parameter between two samples "
                    "(|dtheta/dme| max |dme/dt| Ts through the arm's parameter map): delta = ("
                    + ", ".join(f"{d:.2e}" for d in delta) + "); computed torque with the true parameter of every "
                    "sample is the floor"))
    if shortened:
        pts.append(("Shortened runs (time budget)", "-",
                    f"{SHORT_T_FINAL:g} s instead of 5 s: " + ", ".join(shortened)
                    + " (same data as the applied-torque run for the ideal actuator; intervals not simulated "
                      "are null in metrics.json)"))
    return pts


def _scenario_name(r):
    if r.get("scenario", "paper") == "payload":
        return "slowly varying payload" + (", auto_reset" if r.get("auto_reset") else "")
    if r.get("switch_times", "known") == "unknown":
        return "load switches, times unknown"
    return "load switches"


def _md_escape(s):
    return str(s).replace("|", "\\|").replace("\n", " ")


def claims_table(claims):
    """The claims as a Markdown table (the part of the report the README quotes).

    Parameters
    ----------
    claims : list of dict
        From :func:`evaluate_claims`.

    Returns
    -------
    str
    """
    drawn = any("over_draws" in c for c in claims)
    lines = ["| Claim of the paper | Paper | Measured here | Verdict | " + ("Over the draws | " if drawn else "")
             + "Why |", "|---|---|---|---|---|" + ("---|" if drawn else "")]
    for c in claims:
        cells = [c[k] for k in ("claim", "paper", "measured", "verdict")]
        if drawn:
            cells.append(_over_draws(c.get("over_draws")))
        lines.append("| " + " | ".join(_md_escape(x) for x in cells + [c["why"]]) + " |")
    return "\n".join(lines)


def _spread_table(metrics):
    """Markdown lines: each drawn run's worst max |e| after 1 s and falsifications over the draws."""
    info = metrics.get("draws") or {}
    if info.get("count", 1) < 2 or not info.get("runs"):
        return []
    runs = metrics["runs"]
    lines = ["## The cheap runs over the draws", "",
             f"Each run simulated by the compiled loop is drawn {info['count']} times (draw 0 nominal, the others "
             "with drawn disturbance phases and half-widths scaled by 1 + u "
             f"{config.REPRODUCE_DRAW_BOUND_PERTURBATION:g}, seed {info['seed']}; "
             "`setmembership.experiments.paper.draw_perturbation`): median [range] over the draws.", "",
             "| Run | max \\|e\\| after 1 s, worse joint (deg): nominal | median [range] "
             "| Falsifications: nominal | median [range] | Runs with empty sets |", "|---|---|---|---|---|---|"]
    for j, i in enumerate(info["runs"]):
        every = [runs[i]] + [d[j] for d in info["drawn_runs"]]
        err = [_worst(r, "max_tracking_error_after_1s") for r in every]
        fal = [sum(_vals(r["falsifications_per_interval"])) for r in every]
        empty = sum(1 for r in every if r["empty_set_samples"])

        def spread(vals, fmt):
            vals = [v for v in vals if v is not None]
            if not vals:
                return "-"
            return f"{fmt(float(np.median(vals)))} [{fmt(min(vals))}, {fmt(max(vals))}]"

        deg = lambda v: f"{math.degrees(v):.2f}"  # noqa: E731
        lines.append("| " + " | ".join([
            _md_escape(_label(runs[i])), _deg(err[0]), spread(err, deg),
            str(fal[0]) if runs[i]["controller"] == "unfalsified" else "-",
            spread(fal, lambda v: f"{v:g}") if runs[i]["controller"] == "unfalsified" else "-",
            f"{empty} of {len(every)}"]) + " |")
    return lines + [""]


def render_report(metrics):
    """``report.md`` text from the content of ``metrics.json``.

    Parameters
    ----------
    metrics : dict
        With ``runs`` (list of :func:`run_metrics` entries), ``claims``,
        ``wall_time_s``, ``quick``, ``workers``.

    Returns
    -------
    str
    """
    runs = metrics["runs"]
    claims = metrics["claims"]
    counts = {}
    for c in claims:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    lines = ["# Reproduction of the unfalsified adaptive control of a two-link arm", "",
             f"Paper: {PAPER_REFERENCE}.", ""]
    if metrics.get("quick"):
        lines += [f"**Quick smoke run** ({SHORT_T_FINAL:g} s horizon, fewer runs): the verdicts below are NOT "
                  "those of the paper's 5 s scenario; run `setmembership reproduce` without `--quick`.", ""]
    warm = metrics.get("warm_up_s")
    info = metrics.get("draws") or {}
    drawn = (f" (and {info['count'] - 1} perturbed draws of the {len(info['runs'])} cheap ones)"
             if info.get("count", 1) > 1 and info.get("runs") else "")
    lines += [f"{len(runs)} simulated runs{drawn}, total wall time {metrics['wall_time_s']:.1f} s "
              f"({metrics['workers']} worker process(es)"
              + ("" if warm is None else f"; of which {warm:.1f} s warm-up: numba compilation or cache loading, "
                 "not charged to any run")
              + "). Verdicts are computed from `metrics.json` "
              "by `setmembership.experiments.paper.evaluate_claims`: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
              + ".", "", "## The paper's claims", "", claims_table(claims), "",
              "## Where the paper is ambiguous, and the reading taken", "",
              "| Setup point | Paper | Reading taken here |", "|---|---|---|"]
    for a, b, c in _setup_points(runs):
        lines.append(f"| {_md_escape(a)} | {_md_escape(b)} | {_md_escape(c)} |")
    lines += [""] + _spread_table(metrics)
    lines += ["## All runs", "",
              f"*No blow-up*: the simulation reached its horizon (states and torques stayed below the "
              f"simulator's limits). *Tracks*: no blow-up and max \\|e\\| after the 1 s start-up below "
              f"{TRACKING_MAX_ERROR_DEG:g} deg on both joints (`TRACKING_MAX_ERROR_DEG` in "
              "`setmembership.experiments.paper`; \"-\": horizon of 1 s, nothing after the start-up). *Wall*: the run's own "
              "time, after the warm-up.", "",
              "| Controller | Centre | Scenario | Actuator | Torque data | Horizon (s) | No blow-up | Tracks "
              "| max \\|e\\| after 1 s (deg) "
              "| Peak torque (N m) | Falsifications / 0.5 s | End-of-interval error max (%) | Empty-set samples "
              "| Wall (s) |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        me = _vals(r["max_tracking_error_after_1s"])
        pk = _vals(r["peak_torque"])
        fl = _vals(r["falsifications_per_interval"])
        ee = _vals(r["theta_rel_error_end_of_interval"])
        td = r["torque_data"] if r["uses_torque_data"] else f"({r['torque_data']}, unused)"
        lines.append("| " + " | ".join([
            r["controller"], r["estimator"] or "-", _scenario_name(r), _act(r["actuator_hz"]), td, f"{r['t_final']:g}",
            "yes" if r["stable"] else "**no**",
            "-" if r.get("tracks") is None else ("yes" if r["tracks"] else "**no**"),
            "/".join(f"{math.degrees(v):.2f}" for v in me) if len(me) == 2 else "-",
            "/".join(f"{v:.0f}" for v in pk) if pk else "-",
            (f"{min(fl)}-{max(fl)}" if fl else "-") if r["controller"] == "unfalsified" else "-",
            f"{100 * max(ee):.2f}" if ee else "-",
            str(r["empty_set_samples"]) if r["empty_set_samples"] is not None else "-",
            _num(r["wall_time_s"], "{:.2f}")]) + " |")
    unstable = [r for r in runs if not r["stable"]]
    if unstable:
        lines += ["", "Runs that blew up or failed:", ""]
        lines += [f"* {_label(r)}: {r['message']}" for r in unstable]
    lost = [r for r in runs if r["stable"] and r.get("tracks") is False]
    if lost:
        lines += ["", f"Runs with no blow-up that do not track (max \\|e\\| after 1 s above "
                      f"{TRACKING_MAX_ERROR_DEG:g} deg):", ""]
        lines += [f"* {_label(r)}: max \\|e\\| after 1 s "
                  + "/".join(f"{math.degrees(v):.0f}" for v in _vals(r["max_tracking_error_after_1s"])) + " deg"
                  for r in lost]
    if metrics.get("figure_note"):
        lines += ["", f"**{metrics['figure_note']}**"]
    about = {"fig4_tracking.png": "joint tracking errors and commanded torques (Fig. 4)",
             "fig5_parameters.png": "the four parameter estimates against the true square wave (Fig. 5)",
             "fig6_falsifications.png": "falsification times, counts per interval and the cost of each centre "
                                        "computation (Fig. 6)",
             "sets_projections.png": "ellipsoid against polytope, 2-D projections at a few instants",
             "payload.png": "slowly varying payload: true and estimated parameters over time, tracking errors "
                            "(drift bound, auto_reset only, true parameter)"}
    written = [f for f in metrics.get("files", []) if f in about]  # only what this run wrote
    lines += ["", "## Figures", ""]
    lines += [f"* `{f}` -- {about[f]}" for f in written] or ["No figures were written in this run."]
    lines += ["", "`null` in `metrics.json` means \"does not exist\" (interval not simulated, run that blew up, "
              "no such cost): JSON has no NaN. Its `units` table gives the unit of every number (angles in "
              "radians and parameter errors as fractions there, degrees and percent here).", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return _f(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def reproduce(out="results", quick=False, progress=None, workers=None, figures=True, draws=None, seed=0):
    """Run the paper's scenario for every controller and write figures, ``metrics.json``, ``report.md``.

    The files are written into a temporary directory next to ``out`` that
    replaces ``out`` as a whole once everything is written (see the module
    docstring); on any error or interruption ``out`` is left as it was.

    Parameters
    ----------
    out : str or path
        Output directory (created with its parents; an existing one may hold
        only :data:`OUTPUT_FILES` and is replaced).
    quick : bool
        Short smoke run (:data:`SHORT_T_FINAL` horizon, fewer runs, no pool).
    progress : callable, optional
        ``progress(done, total, label)``, called after each run (``done`` and
        ``total`` in simulated seconds).
    workers : int, optional
        Worker processes for the LP/validated/Kalman runs
        (default ``config.REPRODUCE_WORKERS`` or ``min(2, os.cpu_count())``;
        1 runs everything in this process).
    figures : bool
        Write the PNG figures (needs matplotlib).
    draws : int, optional
        Draws of each cheap (compiled-loop) run, the nominal one included
        (default ``config.REPRODUCE_DRAWS``, ``config.REPRODUCE_QUICK_DRAWS``
        when ``quick``; 1: the nominal runs only). Every claim that reads a
        cheap run is also judged on each perturbed draw
        (:func:`draw_perturbation`, :func:`claims_over_draws`); the LP-based
        runs are run once, nominal.
    seed : int
        Seed of the perturbed draws.

    Returns
    -------
    dict
        The content of ``metrics.json`` (``units``, ``runs``, ``claims`` --
        each with ``over_draws``, ``None`` when it reads no drawn run --,
        ``draws`` (``count``, ``seed``, the indices of the drawn ``runs``, each
        draw's ``perturbation`` and the ``drawn_runs``' metrics per perturbed
        draw), ``wall_time_s``, ``warm_up_s``, ``tracking_max_error_deg``,
        ``quick``, ``workers``, ``files``).

    Raises
    ------
    ValueError
        If ``workers`` or ``draws`` is not a positive integer, or ``seed`` a
        non-negative one.
    setmembership.experiments.compare.OutputDirError
        If ``out`` cannot be written or holds other files (checked before any
        computation).
    """
    from .output import OutputDirectory

    t_start = time.perf_counter()
    if workers is None:
        workers = config.REPRODUCE_WORKERS or min(2, os.cpu_count() or 1)
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers}")
    workers = int(workers)
    draws = _draw_count(draws, quick)
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    if quick:
        workers = 1
    with OutputDirectory(out, OUTPUT_FILES) as tmp:  # fails here, before computing, if out is not writable
        metrics = _reproduce_into(tmp, t_start, quick, progress, workers, figures, draws, int(seed))
    return metrics


def _reproduce_into(tmp, t_start, quick, progress, workers, figures, draws, seed):
    specs = run_specs(quick=quick)
    light = [i for i, s in enumerate(specs) if not s["heavy"]]
    drawn_specs = [(d, i, dict(specs[i], **draw_perturbation(d, seed))) for d in range(1, draws) for i in light]
    total = sum(s["t_final"] for s in specs) + sum(s["t_final"] for _, _, s in drawn_specs)
    done = 0.0
    results = [None] * len(specs)
    drawn = [{} for _ in range(1, draws)]

    def finished(i, item):
        nonlocal done
        results[i] = item
        done += specs[i]["t_final"]
        if progress is not None:
            progress(done, total, _label(specs[i]))

    def run_draws():  # the cheap runs' perturbed draws, in this process (while the pool runs the LP ones)
        nonlocal done
        for d, i, spec in drawn_specs:
            drawn[d - 1][i] = dict(run_metrics(spec, *run_one(spec)), draw=d)
            done += spec["t_final"]
            if progress is not None:
                progress(done, total, f"{_label(spec)}, draw {d}")

    if progress is not None:
        progress(0.0, total, "warm-up")
    heavy = [i for i, s in enumerate(specs) if s["heavy"]]
    # every kind, in this process: forked workers inherit the compiled code, others find it in the cache
    # (on a cold cache, a helper process compiles part of it beside this one)
    warm_s = _warm_up_shared(dict.fromkeys(_kind(s) for s in specs), workers)
    if progress is not None:
        progress(0.0, total, "simulating")  # the rate (and ETA) counts from here
    for i in light:
        finished(i, run_one(specs[i]))
    if workers > 1 and len(heavy) > 1:
        from concurrent.futures import as_completed

        kinds = list(dict.fromkeys(_kind(specs[i]) for i in heavy))
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init, initargs=(kinds,))
        try:
            futs = {pool.submit(run_one, specs[i]): i for i in heavy}
            run_draws()
            for fut in as_completed(futs):
                finished(futs[fut], fut.result())
        except BaseException:
            _stop_pool(pool)
            raise
        pool.shutdown()
    else:
        for i in heavy:
            finished(i, run_one(specs[i]))
        run_draws()

    runs = [dict(run_metrics(specs[i], *results[i]), draw=0) for i in range(len(specs))]
    claims = evaluate_claims(runs)
    for claim, entry in zip(claims, claims_over_draws(runs, drawn)):
        claim["over_draws"] = entry
    files = ["metrics.json", "report.md"]
    figure_note = None
    if figures:
        from .. import plotting

        if not plotting.available():
            figures = False
            figure_note = plotting.MISSING_NOTE
    if figures:

        if progress is not None:
            progress(done, total, "figures")
        by = {_label(specs[i]): results[i][0] for i in range(len(specs)) if results[i][0] is not None}
        ref = by.get("unfalsified/lp ideal applied")
        snaps = set_snapshots(ref) if ref is not None and ref.n_samples >= 1000 else []
        files += plotting.paper_figures(by, tmp, snaps)
    metrics = {"units": UNITS, "runs": runs, "claims": claims, "wall_time_s": time.perf_counter() - t_start,
               "warm_up_s": warm_s, "tracking_max_error_deg": TRACKING_MAX_ERROR_DEG, "quick": bool(quick),
               "workers": workers, "files": files, "figure_note": figure_note,
               "draws": {"count": draws, "seed": seed, "runs": [i for i in light] if draws > 1 else [],
                         "perturbation": [draw_perturbation(d, seed) for d in range(draws)],
                         "drawn_runs": [[drawn[d][i] for i in light] for d in range(draws - 1)]},
               "notes": "null means 'does not exist' (interval not simulated, run that blew up); JSON has no NaN; "
                        "units: see 'units'"}
    with open(os.path.join(tmp, "report.md"), "w") as fh:
        fh.write(render_report(metrics))
    metrics["wall_time_s"] = time.perf_counter() - t_start
    with open(os.path.join(tmp, "metrics.json"), "w") as fh:
        json.dump(metrics, fh, indent=1, default=_json_default, allow_nan=False)
    return metrics
