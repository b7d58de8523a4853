"""Ellipsoid, parallelotope and exact polytope: how much accuracy does each recursion give up?

:func:`compare` runs random trials of a plant with bounded noise. In each trial
the same strips are fed to an
:class:`~setmembership.estimators.ellipsoid.EllipsoidEstimator` (Fogel-Huang
min-volume), a :class:`~setmembership.estimators.parallelotope.ParallelotopeEstimator`
(Vicino-Zappa, O(n^2) per strip), an
:class:`~setmembership.estimators.exact_polytope.ExactPolytopeEstimator` (the
exact set kept as facets and vertices) and a
:class:`~setmembership.estimators.polytope.PolytopeEstimator` (every strip
stored, LP answers: the reference for the exact set), and it measures

* the volume ratio of each outer bound to the exact set (exact polytope
  volume, :meth:`setmembership.sets.Polytope.volume`, in low dimension);
* the interval-hull width ratio per parameter of the ellipsoid, the
  parallelotope and the recursive exact polytope against the LP hull of the
  exact set (>= 1 for the outer bounds, 1 up to the tolerances for the exact
  recursion), at checkpoints along the record;
* the relative error :math:`\\lVert c - \\theta\\rVert / \\lVert\\theta\\rVert` of
  three centres: the ellipsoid centre, the LP inscribed-ball (Chebyshev) centre
  and the midpoint of the polytope's interval hull;
* whether each set contains the true parameter;
* the time per sample of each estimator (all fed with ``update_batch``, so that
  the recursions run in one numba loop), of one LP centre over all strips and of
  the Chebyshev centre over the recursive polytope's facets.

Plants: ``"arx"`` -- a 4-parameter ARX model (``na = nb = 2``, random stable
poles, random input, uniform equation error ``|v| <= noise``); ``"arm"`` -- the
two-link arm's regressor at random states (a random load ``me``, ``Ie``), the
joint torques with uniform noise ``|v_i| <= noise``.

Timing. The first call of a numba kernel in a process compiles it (or loads
it from the cache) and the first LP imports scipy; :func:`run_trial` therefore
runs a small untimed trial of the same plant once per process
(:func:`warm_up`) before it times anything, whatever the executor.

Trials are independent and seeded deterministically (trial ``i`` uses
``numpy.random.default_rng([seed, i])``), so the results do not depend on the
executor or on the order in which trials finish.

Executors. Any :class:`concurrent.futures.Executor` works: the default is a
:class:`~concurrent.futures.ProcessPoolExecutor`; on a cluster pass e.g.
``distributed.Client(...).get_executor()`` (dask.distributed) or another
``concurrent.futures``-compatible executor (Ray provides one in recent
versions); :class:`SerialExecutor` runs in the calling process. The trial
function :func:`run_trial` is a plain module-level function of plain
arguments, so it pickles to any worker that can import ``setmembership``.
"""

import json
import math
import os
import time

import numpy as np

from .output import (InterruptedAfterCommit, OutputDirError, OutputDirectory, SerialExecutor,  # noqa: F401
                     run_trials)

# OutputDirectory, OutputDirError, InterruptedAfterCommit and SerialExecutor are imported here from
# .output for the callers that found them in this module first.
__all__ = ["PLANTS", "DEFAULT_NOISE", "UNITS", "OUTPUT_FILES", "warm_up", "run_trial", "compare", "write_outputs", "DRIFT_PLANTS", "DRIFT_MOTIONS", "DRIFT_DEFAULT_NOISE",
           "DRIFT_ESTIMATORS", "DRIFT_UNITS", "drift_estimators", "drift_warm_up", "run_drift_trial", "compare_drift",
           "render_drift_table"]

#: Plants :func:`compare` knows.
PLANTS = ("arx", "arm")

#: Default noise bound per plant (ARX: output units; arm: N m).
DEFAULT_NOISE = {"arx": 0.1, "arm": 2.0}

#: Units of the numbers in ``compare.json`` (the ``units`` entry of :func:`compare`'s result).
UNITS = {
    "noise": "output units (arx) or N m (arm); a bound on |v|",
    "theta": "parameter units (arm: kg m^2)",
    "volume_ratio": "ratio, ellipsoid / polytope (4-D volume)",
    "volume_ratio_parallelotope": "ratio, parallelotope / polytope (4-D volume)",
    "width_ratio": "ratio, ellipsoid / polytope interval-hull width, per parameter",
    "width_ratio_parallelotope": "ratio, parallelotope / polytope interval-hull width, per parameter",
    "width_ratio_exact_polytope": "ratio, recursive exact polytope / LP polytope interval-hull width, per parameter",
    "exact_polytope_vertices": "count (vertices of the recursive polytope at the end of the record)",
    "exact_polytope_facets": "count (facets of the recursive polytope at the end of the record)",
    "centre_error": "fraction, |c - theta| / |theta|",
    "ellipsoid_s_per_sample": "s per sample (wall clock, after the warm-up)",
    "polytope_s_per_sample": "s per sample (wall clock, after the warm-up)",
    "parallelotope_s_per_sample": "s per sample (wall clock, after the warm-up)",
    "exact_polytope_s_per_sample": "s per sample (wall clock, after the warm-up)",
    "lp_centre_s": "s per LP centre over all stored strips (wall clock, after the warm-up)",
    "exact_centre_s": "s per Chebyshev centre over the recursive polytope's facets (wall clock, after the warm-up)",
    "checkpoints": "samples",
    "wall_time_s": "s (wall clock)",
}

#: The files :func:`write_outputs` writes (an existing output directory may hold only these).
OUTPUT_FILES = ("compare.json", "compare.png")

#: Samples of the untimed warm-up trial (enough to reach every checkpoint code path).
_WARM_UP_SAMPLES = 12

#: Plants already warmed up in this process (module state: each worker process has its own).
_WARM = set()


def _checkpoints(samples):
    pts = sorted({int(round(x)) for x in np.geomspace(10, samples, 8) if 10 <= x <= samples} | {samples})
    return [p for p in pts if p >= 2]


def _arx_data(rng, samples, noise):
    from ..plants.arx import ARXModel

    model = ARXModel(2, 2)
    # random stable poles (real or a complex pair), random zeros' gains
    r = rng.uniform(0.3, 0.9)
    w = rng.uniform(0.0, math.pi)
    a = np.array([-2.0 * r * math.cos(w), r * r])
    b = rng.uniform(0.5, 1.5, size=2) * rng.choice([-1.0, 1.0], size=2)
    theta = np.concatenate([a, b])
    u = rng.uniform(-1.0, 1.0, size=samples + model.n_lag)
    v = rng.uniform(-noise, noise, size=u.size)
    y = model.simulate(theta, u, v)
    Phi, yy = model.record(u, y)
    Phi, yy = Phi[:samples], yy[:samples]
    lower, upper = np.full(4, -10.0), np.full(4, 10.0)
    return theta, Phi, yy, np.full(yy.size, float(noise)), lower, upper, 1


def _arm_data(rng, samples, noise):
    from ..plants.two_link import TwoLinkArm, theta_from_physical

    arm = TwoLinkArm()
    me = rng.uniform(1.0, 20.0)
    theta = theta_from_physical(me=me, Ie=0.125 * me)
    q = rng.uniform(-math.pi, math.pi, size=(samples, 2))
    qd = rng.uniform(-2.0, 2.0, size=(samples, 2))
    qdd = rng.uniform(-5.0, 5.0, size=(samples, 2))
    tau = np.array([arm.inverse_dynamics(theta, q[k], qd[k], qdd[k]) for k in range(samples)])
    tau += rng.uniform(-noise, noise, size=tau.shape)
    Phi, y = arm.record(q, qd, qdd, tau)
    lower, upper = TwoLinkArm.physical_prior_box()
    return theta, Phi, y, np.full(y.size, float(noise)), lower, upper, 2


def warm_up(plant):
    """Run one small untimed trial of ``plant`` once per process, so that no timing includes compilation.

    The first call of each numba kernel in a process compiles it (or loads it
    from the on-disk cache) and the first LP imports scipy; a worker process
    starts cold even when its parent is warm (unless it was forked from it
    after the parent's warm-up).

    Parameters
    ----------
    plant : {"arx", "arm"}

    Returns
    -------
    float
        Seconds spent (0 if this process was already warm for ``plant``).
    """
    if plant in _WARM:
        return 0.0
    t0 = time.perf_counter()
    n = _WARM_UP_SAMPLES
    _trial(plant, n, DEFAULT_NOISE[plant], 0, 1, _checkpoints(n), ())
    _WARM.add(plant)
    return time.perf_counter() - t0


def run_trial(plant, samples, noise, seed, trial, checkpoints, projection_dims=((0, 1), (2, 3))):
    """One random trial (module-level so that any executor can pickle it).

    Calls :func:`warm_up` first (once per process), so that the times measured
    exclude compilation.

    Parameters
    ----------
    plant : {"arx", "arm"}
    samples : int
        Samples in the record (the arm gives two strips per sample).
    noise : float
        Noise bound.
    seed, trial : int
        The trial's generator is ``numpy.random.default_rng([seed, trial])``.
    checkpoints : sequence of int
        Sample counts at which the interval-hull widths are compared.
    projection_dims : sequence of (int, int)
        Projections returned for plotting (trial 0 only).

    Returns
    -------
    dict
        Plain lists and floats: ``theta``, ``width_ratio`` (checkpoints x n),
        ``volume_ratio`` (None when not computable), ``centre_error``
        (``ellipsoid``, ``lp_chebyshev``, ``hull_midpoint``), ``contains_ellipsoid``,
        ``contains_polytope``, ``ellipsoid_s_per_sample``, ``polytope_s_per_sample``,
        ``lp_centre_s``, ``projection`` (trial 0).
    """
    warm_up(plant)
    return _trial(plant, samples, noise, seed, trial, checkpoints, projection_dims)


def _trial(plant, samples, noise, seed, trial, checkpoints, projection_dims):

    from ..estimators.ellipsoid import EllipsoidEstimator
    from ..estimators.exact_polytope import ExactPolytopeEstimator
    from ..estimators.parallelotope import ParallelotopeEstimator
    from ..estimators.polytope import PolytopeEstimator
    from ..sets import Box, Polytope

    rng = np.random.default_rng([int(seed), int(trial)])
    data = _arx_data if plant == "arx" else _arm_data
    theta, Phi, y, bounds, lower, upper, rows_per_sample = data(rng, int(samples), float(noise))
    ell = EllipsoidEstimator.from_box(lower, upper, on_inconsistent="status")
    par = ParallelotopeEstimator.from_box(lower, upper, on_inconsistent="status")
    exact = ExactPolytopeEstimator.from_box(lower, upper, on_inconsistent="status")
    poly = PolytopeEstimator(Box(lower, upper), on_inconsistent="status")
    ests = (ell, par, exact, poly)
    ratios, ratios_par, ratios_exact, fed = [], [], [], 0
    t = [0.0] * len(ests)
    for cp in checkpoints:
        rows = slice(fed * rows_per_sample, cp * rows_per_sample)
        for i, est in enumerate(ests):
            t0 = time.perf_counter()
            est.update_batch(Phi[rows], y[rows], bounds[rows])  # the recursions: one numba loop each
            t[i] += time.perf_counter() - t0
        fed = cp
        pl, pu = poly.interval_hull()
        pw = np.maximum(pu - pl, 1e-300)
        for out, est in ((ratios, ell), (ratios_par, par), (ratios_exact, exact)):
            lo, hi = est.interval_hull()
            out.append(((hi - lo) / pw).tolist())
    t0 = time.perf_counter()
    cheb, _ = poly.chebyshev_center()
    t_lp = time.perf_counter() - t0
    t0 = time.perf_counter()
    exact.chebyshev_center()
    t_exact_centre = time.perf_counter() - t0
    mid = poly.minimax_center()
    P = Polytope(poly.A, poly.b)
    vr = vr_par = None
    try:
        vp = P.volume()
        if vp > 0:
            vr = float(ell.ellipsoid().volume() / vp)
            vr_par = float(par.volume() / vp)
    except Exception:  # too many vertices / degenerate: not computable here
        pass
    nrm = float(np.linalg.norm(theta))
    out = {
        "trial": int(trial), "theta": theta.tolist(), "width_ratio": ratios,
        "width_ratio_parallelotope": ratios_par, "width_ratio_exact_polytope": ratios_exact,
        "volume_ratio": vr, "volume_ratio_parallelotope": vr_par,
        "centre_error": {"ellipsoid": float(np.linalg.norm(ell.center - theta) / nrm),
                         "lp_chebyshev": float(np.linalg.norm(cheb - theta) / nrm),
                         "hull_midpoint": float(np.linalg.norm(mid - theta) / nrm)},
        "contains_ellipsoid": bool(ell.contains(theta)), "contains_polytope": bool(poly.contains(theta)),
        "contains_parallelotope": bool(par.contains(theta)),
        "contains_exact_polytope": bool(exact.contains(theta)),
        "exact_polytope_vertices": exact.n_vertices, "exact_polytope_facets": exact.n_facets,
        "ellipsoid_s_per_sample": t[0] / samples, "parallelotope_s_per_sample": t[1] / samples,
        "exact_polytope_s_per_sample": t[2] / samples, "polytope_s_per_sample": t[3] / samples,
        "lp_centre_s": t_lp, "exact_centre_s": t_exact_centre, "projection": None,
    }
    if trial == 0 and projection_dims:
        proj = []
        for d in projection_dims:
            d = list(d)
            proj.append({"dims": d, "samples": int(samples),
                         "ellipse": ell.ellipsoid().project(d).boundary(120).tolist(),
                         "parallelotope": par.shadow(d).tolist(),
                         "polygon": P.project(d).boundary(200).tolist(),
                         "truth": theta[d].tolist()})
        out["projection"] = proj
    return out


def _run_arguments(trials, samples, noise, seed, workers):
    """The checked ``(trials, samples, noise)`` of a comparison (``seed`` and ``workers`` checked too)."""
    trials, samples = int(trials), int(samples)
    if trials < 1 or samples < 2:
        raise ValueError("trials must be >= 1 and samples >= 2")
    noise = float(noise)
    if not (noise > 0 and math.isfinite(noise)):
        raise ValueError(f"noise must be a positive finite number, got {noise}")
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")  # numpy seeds are >= 0
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers}")
    return trials, samples, noise


def compare(plant="arx", trials=20, samples=200, noise=None, seed=0, executor=None, workers=None,
            progress=None):
    """Ellipsoid, parallelotope and exact polytope over random trials, on any ``concurrent.futures`` executor.

    Parameters
    ----------
    plant : {"arx", "arm"}
    trials : int
        Number of random trials.
    samples : int
        Samples per trial.
    noise : float, optional
        Noise bound (default :data:`DEFAULT_NOISE`).
    seed : int
        Seed of the trials (trial ``i`` uses ``default_rng([seed, i])``).
    executor : concurrent.futures.Executor, optional
        Where the trials run. Default: a :class:`ProcessPoolExecutor` with
        ``workers`` processes, created and shut down here. A caller-supplied
        executor (e.g. ``distributed.Client().get_executor()``) is used as is
        and not shut down.
    workers : int, optional
        Processes of the default pool.
    progress : callable, optional
        ``progress(done, total, text)`` after each finished trial.

    Returns
    -------
    dict
        ``units`` (:data:`UNITS`), ``plant``, ``trials``, ``samples``, ``noise``, ``seed``, ``checkpoints``,
        ``summary`` (medians / extremes: ``volume_ratio_median``,
        ``volume_ratio_parallelotope_median``, ``width_ratio_median``,
        ``width_ratio_min``, ``width_ratio_parallelotope_median``,
        ``width_ratio_exact_polytope_median`` / ``_min`` / ``_max``,
        ``centre_error_median``, ``contains_ellipsoid``, ``contains_polytope``,
        ``contains_parallelotope``, ``contains_exact_polytope`` (all trials),
        ``exact_polytope_vertices_max``, ``exact_polytope_facets_median``,
        ``ellipsoid_s_per_sample``, ``parallelotope_s_per_sample``,
        ``exact_polytope_s_per_sample``, ``polytope_s_per_sample``,
        ``lp_centre_s``, ``exact_centre_s``), ``width_ratio_vs_samples``,
        ``width_ratio_parallelotope_vs_samples``,
        ``width_ratio_exact_polytope_vs_samples`` (``median``, ``min``, ``max``
        per checkpoint and parameter), ``projection`` (trial 0), ``per_trial``
        (every trial's result without the projection), ``wall_time_s``.
    """
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
    trials, samples, noise = _run_arguments(trials, samples, DEFAULT_NOISE[plant] if noise is None else noise,
                                            seed, workers)
    cps = _checkpoints(samples)
    t_start = time.perf_counter()
    if executor is None:
        # warm up here first: forked workers of our own pool inherit the compiled kernels
        warm_up(plant)
    results = [None] * trials
    if progress is not None:
        progress(0, trials, "trials")  # the rate (and time left) counts from here, after the warm-up
    run_trials(executor, workers, results, progress,
               lambda ex, i: ex.submit(run_trial, plant, samples, noise, seed, i, cps))
    W = np.array([r["width_ratio"] for r in results], dtype=float)  # trials x checkpoints x n
    Wp = np.array([r["width_ratio_parallelotope"] for r in results], dtype=float)
    Wx = np.array([r["width_ratio_exact_polytope"] for r in results], dtype=float)
    vr = [r["volume_ratio"] for r in results if r["volume_ratio"] is not None]
    vrp = [r["volume_ratio_parallelotope"] for r in results if r["volume_ratio_parallelotope"] is not None]
    ce = {k: float(np.median([r["centre_error"][k] for r in results]))
          for k in ("ellipsoid", "lp_chebyshev", "hull_midpoint")}

    def med(key):
        return float(np.median([r[key] for r in results]))

    summary = {
        "volume_ratio_median": float(np.median(vr)) if vr else None,
        "volume_ratio_computed_trials": len(vr),
        "volume_ratio_parallelotope_median": float(np.median(vrp)) if vrp else None,
        "width_ratio_median": np.median(W[:, -1], axis=0).tolist(),
        "width_ratio_min": W[:, -1].min(axis=0).tolist(),
        "width_ratio_max": W[:, -1].max(axis=0).tolist(),
        "width_ratio_parallelotope_median": np.median(Wp[:, -1], axis=0).tolist(),
        "width_ratio_parallelotope_min": Wp[:, -1].min(axis=0).tolist(),
        "width_ratio_exact_polytope_median": np.median(Wx[:, -1], axis=0).tolist(),
        "width_ratio_exact_polytope_min": Wx[:, -1].min(axis=0).tolist(),
        "width_ratio_exact_polytope_max": Wx[:, -1].max(axis=0).tolist(),
        "centre_error_median": ce,
        "contains_ellipsoid": all(r["contains_ellipsoid"] for r in results),
        "contains_polytope": all(r["contains_polytope"] for r in results),
        "contains_parallelotope": all(r["contains_parallelotope"] for r in results),
        "contains_exact_polytope": all(r["contains_exact_polytope"] for r in results),
        "exact_polytope_vertices_max": max(r["exact_polytope_vertices"] for r in results),
        "exact_polytope_facets_median": med("exact_polytope_facets"),
        "ellipsoid_s_per_sample": med("ellipsoid_s_per_sample"),
        "parallelotope_s_per_sample": med("parallelotope_s_per_sample"),
        "exact_polytope_s_per_sample": med("exact_polytope_s_per_sample"),
        "polytope_s_per_sample": med("polytope_s_per_sample"),
        "lp_centre_s": med("lp_centre_s"),
        "exact_centre_s": med("exact_centre_s"),
    }
    per_trial = [{k: v for k, v in r.items() if k != "projection"} for r in results]
    return {
        "units": UNITS, "plant": plant, "trials": trials, "samples": samples, "noise": noise, "seed": int(seed),
        "checkpoints": cps, "summary": summary,
        "width_ratio_vs_samples": {"median": np.median(W, axis=0).tolist(), "min": W.min(axis=0).tolist(),
                                   "max": W.max(axis=0).tolist()},
        "width_ratio_parallelotope_vs_samples": {"median": np.median(Wp, axis=0).tolist(),
                                                 "min": Wp.min(axis=0).tolist(), "max": Wp.max(axis=0).tolist()},
        "width_ratio_exact_polytope_vs_samples": {"median": np.median(Wx, axis=0).tolist(),
                                                  "min": Wx.min(axis=0).tolist(), "max": Wx.max(axis=0).tolist()},
        "projection": results[0]["projection"], "per_trial": per_trial,
        "wall_time_s": time.perf_counter() - t_start,
    }


def write_outputs(result, out, figures=True):
    """Write ``compare.json`` (and ``compare.png``) of a :func:`compare` result into ``out``.

    The files are written into a temporary directory that then replaces ``out``
    as a whole (:class:`OutputDirectory`): ``out`` never mixes two runs, and an
    interrupted write leaves it as it was.

    Parameters
    ----------
    result : dict
        From :func:`compare`.
    out : str
        Directory (created with its parents; an existing one may hold only
        :data:`OUTPUT_FILES` and is replaced).
    figures : bool
        Also write ``compare.png`` (needs matplotlib).

    Returns
    -------
    list of str
        File names written.

    Raises
    ------
    OutputDirError
        If ``out`` cannot be written or holds other files.
    """
    with OutputDirectory(out, OUTPUT_FILES) as tmp:
        with open(os.path.join(tmp, "compare.json"), "w") as fh:
            json.dump(result, fh, indent=1, allow_nan=False)
        files = ["compare.json"]
        if figures and result.get("mode") != "drift":  # the figure is of the constant-parameter comparison
            from ..plotting import compare_figure

            files.append(compare_figure(result, os.path.join(tmp, "compare.png")))
    return files


# ---------------------------------------------------------------------------
# A drifting parameter: every estimator with a drift step against the exact trajectory set

#: Plants of the drift comparison: ``"regression"`` -- n = 4 Gaussian regressors
#: (the setting of the published drift figures); ``"arm"`` -- the two-link arm's
#: regressor at random states, two rows (joint torques) per sample.
DRIFT_PLANTS = ("regression", "arm")

#: How the parameter moves: ``"walk"`` -- a random walk, every step uniform in the
#: drift box; ``"ramp"`` -- a straight line at the largest speed the bound allows
#: (a corner of the box per step, the signs drawn once).
DRIFT_MOTIONS = ("walk", "ramp")

#: Default noise bound per plant of the drift comparison.
DRIFT_DEFAULT_NOISE = {"regression": 0.1, "arm": 2.0}

#: The estimators the drift comparison tries, in order: (name, class path, constructor keywords).
#: Each takes part when its class has a ``predict`` method (the drift step); the
#: others are listed as skipped, with the reason.
DRIFT_ESTIMATORS = (
    ("ellipsoid min-volume", "setmembership.estimators.ellipsoid.EllipsoidEstimator", {"method": "min-volume"}),
    ("ellipsoid min-trace", "setmembership.estimators.ellipsoid.EllipsoidEstimator", {"method": "min-trace"}),
    ("parallelotope", "setmembership.estimators.parallelotope.ParallelotopeEstimator", {}),
    ("exact polytope", "setmembership.estimators.exact_polytope.ExactPolytopeEstimator", {}),
    ("polytope", "setmembership.estimators.polytope.PolytopeEstimator", {}),
    ("validated", "setmembership.estimators.validated.ValidatedEstimator", {}),
)

#: Units of the numbers of a drift comparison (its ``units`` entry).
DRIFT_UNITS = {
    "noise": "output units (regression) or N m (arm); a bound on |v|",
    "drift": "parameter units per sample (arm: kg m^2); half-widths of the box bounding theta_{k+1} - theta_k",
    "theta": "parameter units (arm: kg m^2), the parameter at each checkpoint",
    "width_ratio": "ratio, estimator / exact trajectory set interval-hull width, per checkpoint and parameter",
    "mean_width_ratio": "ratio, mean over trials, checkpoints and parameters of width_ratio",
    "mean_width_ratio_last": "ratio, mean over trials and parameters of width_ratio at the last checkpoint",
    "truth_inside": "fraction of (trial, checkpoint) pairs whose set contains the true parameter",
    "outer_bound": "fraction of (trial, checkpoint) pairs whose interval hull contains the exact one",
    "s_per_sample": "s per sample (wall clock, after the warm-up; drift step and update)",
    "exact_lp_s": "s per interval hull of the exact trajectory set (2n LPs over the samples so far)",
    "checkpoints": "samples",
    "wall_time_s": "s (wall clock)",
}


def _drift_checkpoints(samples):
    return sorted({max(2, int(round(samples * f))) for f in (0.25, 0.5, 0.75, 1.0)})


def _drift_data(plant, rng, samples, noise, delta, motion):
    """The parameter trajectory (samples x n), the rows, the prior box and the rows per sample."""
    n = 4
    steps = (rng.uniform(-1.0, 1.0, size=(samples - 1, n)) if motion == "walk"
             else np.tile(rng.choice([-1.0, 1.0], size=n), (samples - 1, 1))) * delta
    if plant == "regression":
        theta0 = rng.uniform(-1.0, 1.0, n)
    else:
        from ..plants.two_link import theta_from_physical

        me = rng.uniform(1.0, 20.0)
        theta0 = theta_from_physical(me=me, Ie=0.125 * me)
    theta = np.empty((samples, n))
    theta[0] = theta0
    theta[1:] = theta0 + np.cumsum(steps, axis=0)
    if plant == "regression":
        Phi = rng.normal(size=(samples, n))
        y = np.einsum("ij,ij->i", Phi, theta) + rng.uniform(-noise, noise, samples)
        return theta, Phi, y, np.full(samples, float(noise)), -5.0 * np.ones(n), 5.0 * np.ones(n), 1
    from ..plants.two_link import TwoLinkArm

    arm = TwoLinkArm()
    q = rng.uniform(-math.pi, math.pi, size=(samples, 2))
    qd = rng.uniform(-2.0, 2.0, size=(samples, 2))
    qdd = rng.uniform(-5.0, 5.0, size=(samples, 2))
    tau = np.array([arm.inverse_dynamics(theta[k], q[k], qd[k], qdd[k]) for k in range(samples)])
    tau += rng.uniform(-noise, noise, size=tau.shape)
    Phi, y = arm.record(q, qd, qdd, tau)
    lower, upper = TwoLinkArm.physical_prior_box()
    return theta, Phi, y, np.full(y.size, float(noise)), lower, upper, 2


def _import(path):
    import importlib

    module, name = path.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)


def drift_estimators(lower, upper):
    """The estimators of :data:`DRIFT_ESTIMATORS` that have a drift step, started from the box.

    Parameters
    ----------
    lower, upper : array_like, shape (n,)
        The prior box.

    Returns
    -------
    used : list of (str, estimator)
        Name and a fresh estimator (``on_inconsistent="status"``) of each class
        with a ``predict`` method.
    skipped : dict
        Name -> reason, for the others.
    """
    from ..sets import Box

    used, skipped = [], {}
    for name, path, kwargs in DRIFT_ESTIMATORS:
        try:
            cls = _import(path)
        except (ImportError, AttributeError) as exc:
            skipped[name] = f"not available ({exc})"
            continue
        if not callable(getattr(cls, "predict", None)):
            skipped[name] = "no drift step (the class has no predict method)"
            continue
        if hasattr(cls, "from_box"):
            est = cls.from_box(lower, upper, on_inconsistent="status", **kwargs)
        else:
            est = cls(Box(lower, upper), on_inconsistent="status", **kwargs)
        used.append((name, est))
    return used, skipped


def _drift_option(est):
    """Whether ``est`` takes the drift as an option applied by ``update_batch(..., rows_per_sample=k)``."""
    import inspect

    prop = getattr(type(est), "drift", None)
    if not (isinstance(prop, property) and prop.fset is not None):
        return False
    try:
        return "rows_per_sample" in inspect.signature(est.update_batch).parameters
    except (TypeError, ValueError):
        return False


def _feed(est, Phi, y, b, rps, delta, first, batch):
    """Samples ``first..`` of the rows into ``est``, each after a drift step (none before sample 0)."""
    if batch:
        if first == 0:
            est.update_batch(Phi[:rps], y[:rps], b[:rps])
            Phi, y, b = Phi[rps:], y[rps:], b[rps:]
            est.drift = delta
        if Phi.shape[0]:
            est.update_batch(Phi, y, b, rows_per_sample=rps)
        return
    for s in range(0, Phi.shape[0], rps):
        if first + s // rps > 0:
            est.predict(delta)
        est.update_batch(Phi[s:s + rps], y[s:s + rps], b[s:s + rps])


def drift_warm_up(plant):
    """:func:`warm_up` for the drift comparison: one small untimed trial per process and plant.

    Parameters
    ----------
    plant : {"regression", "arm"}

    Returns
    -------
    float
        Seconds spent (0 if this process was already warm for ``plant``).
    """
    key = ("drift", plant)
    if key in _WARM:
        return 0.0
    t0 = time.perf_counter()
    _drift_trial(plant, 12, DRIFT_DEFAULT_NOISE[plant], 1e-3, "walk", 0, 1, _drift_checkpoints(12))
    _WARM.add(key)
    return time.perf_counter() - t0


def run_drift_trial(plant, samples, noise, drift, motion, seed, trial, checkpoints):
    """One trial of the drift comparison (module-level so that any executor can pickle it).

    Parameters
    ----------
    plant : {"regression", "arm"}
    samples : int
    noise : float
    drift : float or array_like (4,)
        Half-widths of the drift box per sample.
    motion : {"walk", "ramp"}
    seed, trial : int
        The trial's generator is ``numpy.random.default_rng([seed, trial])``.
    checkpoints : sequence of int
        Sample counts at which the sets are compared with the exact trajectory set.

    Returns
    -------
    dict
        ``theta`` (checkpoints x n), ``exact_width`` (checkpoints x n),
        ``exact_lp_s``, ``methods`` (name -> ``width_ratio``, ``truth_inside``,
        ``outer_bound`` per checkpoint, ``s_per_sample``), ``skipped``.
    """
    drift_warm_up(plant)
    return _drift_trial(plant, samples, noise, drift, motion, seed, trial, checkpoints)


def _drift_trial(plant, samples, noise, drift, motion, seed, trial, checkpoints):
    from .._validation import as_drift
    from ..trajectory import trajectory_interval_hull

    rng = np.random.default_rng([int(seed), int(trial)])
    delta = as_drift(drift, 4, "drift")
    theta, Phi, y, b, lower, upper, rps = _drift_data(plant, rng, int(samples), float(noise), delta, motion)
    used, skipped = drift_estimators(lower, upper)
    batch = {name: _drift_option(est) for name, est in used}
    out = {name: {"width_ratio": [], "truth_inside": [], "outer_bound": [], "s_per_sample": 0.0}
           for name, _ in used}
    exact_w, th_cp, t_lp, fed = [], [], 0.0, 0
    for cp in checkpoints:
        rows = slice(fed * rps, cp * rps)
        for name, est in used:
            t0 = time.perf_counter()
            _feed(est, Phi[rows], y[rows], b[rows], rps, delta, fed, batch[name])
            out[name]["s_per_sample"] += time.perf_counter() - t0
        fed = cp
        t0 = time.perf_counter()
        lo, hi = trajectory_interval_hull(Phi[:cp * rps], y[:cp * rps], b[:cp * rps], delta, lower, upper,
                                          rows_per_sample=rps)
        t_lp += time.perf_counter() - t0
        width = np.maximum(hi - lo, 1e-300)
        truth = theta[cp - 1]
        exact_w.append(width.tolist())
        th_cp.append(truth.tolist())
        for name, est in used:
            elo, ehi = est.interval_hull()
            slack = 1e-9 * (1.0 + np.abs(lo) + np.abs(hi))
            o = out[name]
            o["width_ratio"].append(((ehi - elo) / width).tolist())
            o["truth_inside"].append(bool(est.contains(truth)))
            o["outer_bound"].append(bool((elo <= lo + slack).all() and (ehi >= hi - slack).all()))
    for name in out:
        out[name]["s_per_sample"] /= samples
    return {"trial": int(trial), "theta": th_cp, "exact_width": exact_w, "exact_lp_s": t_lp / len(checkpoints),
            "methods": out, "skipped": skipped, "batch": batch}


def compare_drift(plant="regression", drift=0.005, motion="walk", trials=10, samples=300, noise=None, seed=0,
                  executor=None, workers=None, progress=None):
    r"""Every estimator with a drift step against the exact set of a drifting parameter.

    In each trial a parameter moves inside the drift box,
    :math:`\theta_{k+1} - \theta_k \in [-\delta, \delta]` (a random walk or a
    ramp, :data:`DRIFT_MOTIONS`), the plant measures it with bounded noise, and
    every estimator of :data:`DRIFT_ESTIMATORS` whose class has ``predict``
    gets the same rows, a drift step before every sample after the first (the
    prior box bounds :math:`\theta_1`). At a few checkpoints the interval hull
    of each is compared with that of the exact set, the trajectory linear
    program over all samples so far
    (:func:`setmembership.trajectory.trajectory_interval_hull`, 2n LPs in
    :math:`Nn` variables: keep ``samples`` moderate).

    Parameters
    ----------
    plant : {"regression", "arm"}
        See :data:`DRIFT_PLANTS`.
    drift : float or array_like (4,)
        Half-widths :math:`\delta` of the drift box per sample.
    motion : {"walk", "ramp"}
    trials, samples : int
        Random trials; samples per trial (>= 2).
    noise : float, optional
        Noise bound (default :data:`DRIFT_DEFAULT_NOISE`).
    seed : int
        Trial ``i`` uses ``default_rng([seed, i])``.
    executor, workers, progress
        As in :func:`compare`.

    Returns
    -------
    dict
        ``mode`` ("drift"), ``units`` (:data:`DRIFT_UNITS`), ``plant``, ``motion``, ``drift``, ``trials``,
        ``samples``, ``noise``, ``seed``, ``checkpoints``, ``summary`` (per estimator:
        ``mean_width_ratio``, ``mean_width_ratio_last``, ``width_ratio_vs_samples`` (mean per
        checkpoint), ``truth_inside``, ``outer_bound``, ``s_per_sample`` (median over trials),
        ``drift_option``), ``skipped`` (estimator -> reason), ``exact_lp_s`` (median), ``per_trial``,
        ``wall_time_s``.
    """
    from .._validation import as_drift

    if plant not in DRIFT_PLANTS:
        raise ValueError(f"plant must be one of {DRIFT_PLANTS} with a drift bound, got {plant!r}")
    if motion not in DRIFT_MOTIONS:
        raise ValueError(f"motion must be one of {DRIFT_MOTIONS}, got {motion!r}")
    delta = as_drift(drift, 4, "drift")
    if not delta.any():
        raise ValueError("drift must be positive in some entry (a zero drift is the constant-parameter compare)")
    trials, samples, noise = _run_arguments(trials, samples,
                                            DRIFT_DEFAULT_NOISE[plant] if noise is None else noise, seed, workers)
    cps = _drift_checkpoints(samples)
    t_start = time.perf_counter()
    if executor is None:
        drift_warm_up(plant)
    results = [None] * trials
    if progress is not None:
        progress(0, trials, "trials")
    run_trials(executor, workers, results, progress,
               lambda ex, i: ex.submit(run_drift_trial, plant, samples, noise, delta, motion, seed, i, cps))
    summary = {}
    for name in results[0]["methods"]:
        W = np.array([r["methods"][name]["width_ratio"] for r in results], dtype=float)  # trials x cps x n
        inside = np.array([r["methods"][name]["truth_inside"] for r in results], dtype=bool)
        outer = np.array([r["methods"][name]["outer_bound"] for r in results], dtype=bool)
        summary[name] = {
            "mean_width_ratio": float(W.mean()),
            "mean_width_ratio_last": float(W[:, -1].mean()),
            "width_ratio_vs_samples": W.mean(axis=(0, 2)).tolist(),
            "truth_inside": float(inside.mean()),
            "outer_bound": float(outer.mean()),
            "s_per_sample": float(np.median([r["methods"][name]["s_per_sample"] for r in results])),
            "drift_option": bool(results[0]["batch"][name]),
        }
    return {
        "mode": "drift", "units": DRIFT_UNITS, "plant": plant, "motion": motion, "drift": delta.tolist(),
        "trials": trials, "samples": samples, "noise": noise, "seed": int(seed), "checkpoints": cps,
        "summary": summary, "skipped": results[0]["skipped"],
        "exact_lp_s": float(np.median([r["exact_lp_s"] for r in results])),
        "per_trial": results, "wall_time_s": time.perf_counter() - t_start,
    }


def render_drift_table(result):
    """The printed table of a :func:`compare_drift` result (plain text, units in the header).

    Parameters
    ----------
    result : dict
        From :func:`compare_drift`.

    Returns
    -------
    str
    """
    d = result["drift"]
    dtxt = f"{d[0]:g}" if len(set(d)) == 1 else "[" + ", ".join(f"{v:g}" for v in d) + "]"
    lines = [f"{result['plant']}: {result['trials']} trials x {result['samples']} samples, noise {result['noise']:g}, "
             f"drift box {dtxt} per sample ({'random walk' if result['motion'] == 'walk' else 'ramp'}), "
             f"checkpoints {', '.join(str(c) for c in result['checkpoints'])}",
             f"  {'estimator':<22} {'width ratio':>11} {'at last':>8} {'truth inside':>12} {'outer bound':>11} "
             f"{'us/sample':>10}",
             f"  {'':<22} {'(mean, x)':>11} {'(x)':>8} {'(fraction)':>12} {'(fraction)':>11} {'(us)':>10}"]
    for name, s in result["summary"].items():
        lines.append(f"  {name:<22} {s['mean_width_ratio']:>11.3f} {s['mean_width_ratio_last']:>8.3f} "
                     f"{s['truth_inside']:>12.3f} {s['outer_bound']:>11.3f} {1e6 * s['s_per_sample']:>10.1f}")
    for name, why in result["skipped"].items():
        lines.append(f"  skipped: {name} -- {why}")
    lines.append(f"  exact trajectory set: {1e3 * result['exact_lp_s']:.1f} ms per interval hull (2n LPs)")
    return "\n".join(lines)
