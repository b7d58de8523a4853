"""The job of ``setmembership identify``: a log to guaranteed torque bands, its report and figures.

:func:`identify` runs the pipeline of :mod:`setmembership.identification`
(log -> strips -> smallest bound -> estimators -> predictions on the held-out
part) and returns an :class:`IdentificationResult`; :func:`write_outputs` writes
``identify.json``, ``report.md``, ``widths.md`` and one figure per joint into a
directory that is replaced as a whole.
"""

import json
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from .. import config
from ..identification import (ESTIMATORS, SmallestBound, Strips, _LP_PREDICTED, _positive, fit_estimators,
                              log_to_strips, predict_intervals, smallest_bound)
from ..plants.base import parameter_names

__all__ = ["IdentificationResult", "identify", "write_outputs", "render_report", "render_widths", "OUTPUT_FILES"]

#: Most joints the command writes a figure for (``joint<j>.png``).
_MAX_FIGURES = 32

#: Files :func:`write_outputs` may write.
OUTPUT_FILES = ("identify.json", "report.md", "widths.md") + tuple(f"joint{j}.png" for j in range(1, _MAX_FIGURES + 1))


@dataclass
class IdentificationResult:
    """Everything :func:`identify` computed (see :meth:`summary` for the JSON form).

    Attributes
    ----------
    names : tuple of str
        Parameter names.
    train, test : Strips
    bound : SmallestBound
        On the training strips.
    margin : float
    bounds_train, bounds_test : ndarray
        ``margin * s * c_j`` per row.
    fit : dict
        Per estimator: cost and statuses of the training updates.
    predictions : dict
        Per estimator: :class:`Prediction` on the held-out rows.
    estimators : dict
        The estimators after the training strips.
    timings : dict
        Wall time per stage (s).
    settings : dict
        The arguments.
    """

    names: tuple
    train: Strips
    test: Strips
    bound: SmallestBound
    margin: float
    bounds_train: np.ndarray
    bounds_test: np.ndarray
    fit: dict
    predictions: dict
    estimators: dict
    timings: dict
    settings: dict

    def width_table(self):
        """Per estimator and joint: median width, median and max ratio to the exact set, coverage.

        Ratios are taken on the rows where the exact set was predicted.

        Returns
        -------
        dict
            ``{name: {"median_width": [...], "ratio_median": [...], "ratio_max": [...],
            "ratio_median_all": float, "coverage": [...], "coverage_all": float}}``.
        """
        d = self.test.n_dof
        ex = self.predictions.get("polytope")
        out = {}
        for name, p in self.predictions.items():
            joint = p.rows % d
            row = {"median_width": [], "ratio_median": [], "ratio_max": [], "coverage": []}
            ratios_all = []
            if ex is not None:
                pos = {int(r): i for i, r in enumerate(p.rows)}
                sel = np.array([pos[int(r)] for r in ex.rows if int(r) in pos], dtype=int)
                ew = ex.width[[i for i, r in enumerate(ex.rows) if int(r) in pos]]
                ratio = p.width[sel] / np.maximum(ew, 1e-300)
                rj = p.rows[sel] % d
            for j in range(d):
                mask = joint == j
                row["median_width"].append(float(np.median(p.width[mask])) if mask.any() else math.nan)
                row["coverage"].append(float(p.inside[mask].mean()) if mask.any() else math.nan)
                if ex is not None and (rj == j).any():
                    row["ratio_median"].append(float(np.median(ratio[rj == j])))
                    row["ratio_max"].append(float(ratio[rj == j].max()))
                else:
                    row["ratio_median"].append(math.nan)
                    row["ratio_max"].append(math.nan)
            if ex is not None and sel.size:
                ratios_all = ratio
            row["ratio_median_all"] = float(np.median(ratios_all)) if len(ratios_all) else math.nan
            row["coverage_all"] = float(p.inside.mean())
            row["median_width_all"] = float(np.median(p.width))
            out[name] = row
        return out

    def summary(self):
        """A JSON-ready dict: settings, preprocessing, bound, fits, widths and coverage, timings, with units."""
        b = self.bound
        d = self.test.n_dof
        return {
            "units": {"torque": "N m (N for prismatic joints)", "time": "s", "rate": "Hz", "width": "N m",
                      "bound": "N m", "ratio": "1", "coverage": "fraction of held-out torques",
                      "theta": "SI: kg, kg m, kg m^2 (rigid-body), N m s/rad (viscous), N m (Coulomb, offset), "
                               "kg m^2 (armature)"},
            "settings": self.settings,
            "preprocessing": self.train.record.as_dict(),
            "n_params": len(self.names),
            "parameter_names": list(self.names),
            "n_train_strips": int(self.train.y.size),
            "n_test_strips": int(self.test.y.size),
            "joint_scales_Nm": self.train.scales.tolist(),
            "smallest_bound": {"s": b.s, "s_lp": b.s_lp, "margin": self.margin,
                               "bound_per_joint_Nm": (self.margin * b.s * self.train.scales).tolist(),
                               "active": [{"joint": a["joint"], "samples": a["samples"],
                                           "times_s": [float(self.train.t[k]) for k in a["samples"]],
                                           "signs": a["signs"], "worst": a["worst"]} for a in b.active],
                               "wall_s": b.wall_s},
            "minimax_theta": dict(zip(self.names, b.theta.tolist())),
            "fit": self.fit,
            "widths": self.width_table(),
            "prediction_wall_s": {k: p.wall_s for k, p in self.predictions.items()},
            "prediction_rows": {k: int(p.rows.size) for k, p in self.predictions.items()},
            "n_dof": d,
            "timings_s": self.timings,
        }


def identify(plant, log, *, cutoff=config.IDENTIFY_CUTOFF_HZ, split=config.IDENTIFY_SPLIT,
             margin=config.IDENTIFY_MARGIN, estimators=ESTIMATORS, lower=None, upper=None,
             exact_rows=config.IDENTIFY_EXACT_ROWS, decimate=None, order=config.IDENTIFY_FILTER_ORDER, passes=1):
    """From a log to guaranteed torque bands on its held-out part.

    :func:`log_to_strips`; the first ``split`` of the samples (in time) for
    training, the rest held out; :func:`smallest_bound` on the training strips
    (within the prior box); bounds ``margin * s * c_j``; :func:`fit_estimators`;
    :func:`predict_intervals` on every held-out row (the exact set on
    ``exact_rows`` rows spread evenly over them).

    Parameters
    ----------
    plant : MechanicalPlant
    log : RobotLog
    cutoff : float
        Low-pass cut-off (Hz).
    split : float
        Share of the samples used for training, in (0, 1).
    margin : float
        Bound used, as a multiple of the smallest consistent bound (> 0).
    estimators : sequence of str
        Any of :data:`ESTIMATORS`.
    lower, upper : array_like, optional
        The prior box (default ``plant.physical_prior_box(config.IDENTIFY_PRIOR_RELATIVE,
        config.IDENTIFY_PRIOR_ABSOLUTE)`` for a URDF arm; required otherwise).
    exact_rows : int
        Held-out rows the exact set is predicted on, about (whole samples,
        every joint, spread evenly; 0: none).
    decimate : int, optional
        As for :func:`log_to_strips`.
    order : int
        Butterworth order.
    passes : int
        Passes of the recursive estimators over the training strips (see
        :func:`fit_estimators`).

    Returns
    -------
    IdentificationResult
    """
    margin = _positive(margin, "margin")
    names = tuple(estimators)
    for n in names:
        if n not in ESTIMATORS:
            raise ValueError(f"unknown estimator {n!r}; expected some of {', '.join(ESTIMATORS)}")
    if lower is None or upper is None:
        if not hasattr(plant, "n_base"):
            raise ValueError("lower and upper (the prior box) are needed for this plant")
        lower, upper = plant.physical_prior_box(config.IDENTIFY_PRIOR_RELATIVE, config.IDENTIFY_PRIOR_ABSOLUTE)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    timings = {}
    t0 = time.perf_counter()
    strips = log_to_strips(plant, log, cutoff, decimate=decimate, order=order)
    train, test = strips.split(split)
    timings["strips"] = time.perf_counter() - t0
    d = plant.n_dof
    sb = smallest_bound(train.Phi, train.y, train.scales, lower=lower, upper=upper, n_dof=d)
    timings["smallest_bound"] = sb.wall_s
    g_train = margin * sb.s * np.tile(train.scales, train.y.size // d)
    g_test = margin * sb.s * np.tile(train.scales, test.y.size // d)
    t0 = time.perf_counter()
    ests, fit = fit_estimators(train.Phi, train.y, g_train, lower, upper, names, passes=passes, witness=sb.theta)
    timings["estimators"] = time.perf_counter() - t0
    for n, f in fit.items():
        timings[f"fit_{n}"] = f["wall_s"]
    n_test = test.t.size  # the exact set on whole samples (every joint), spread evenly over the held-out part
    k = min(int(math.ceil(int(exact_rows) / d)), n_test)
    samples = np.unique(np.linspace(0, n_test - 1, k).round().astype(int)) if k > 0 else np.zeros(0, int)
    ex_rows = (samples[:, None] * d + np.arange(d)).reshape(-1)
    t0 = time.perf_counter()
    ests_pred = {n: e for n, e in ests.items() if n not in _LP_PREDICTED or ex_rows.size}
    preds = predict_intervals(ests_pred, test.Phi, test.y, g_test, exact_rows=ex_rows)
    timings["predictions"] = time.perf_counter() - t0
    for n, p in preds.items():
        timings[f"predict_{n}"] = p.wall_s
    settings = {"cutoff_hz": float(cutoff), "split": float(split), "margin": margin, "estimators": list(names),
                "exact_rows": int(ex_rows.size), "order": int(order), "passes": int(passes), "source": log.meta.get("source", ""),
                "plant": repr(plant)}
    return IdentificationResult(names=parameter_names(plant), train=train, test=test, bound=sb, margin=margin,
                                bounds_train=g_train, bounds_test=g_test, fit=fit, predictions=preds,
                                estimators=ests, timings=timings, settings=settings)


def render_report(result):
    """The Markdown report of an :class:`IdentificationResult` (and the widths table as its last section).

    Parameters
    ----------
    result : IdentificationResult

    Returns
    -------
    report, widths : str
    """
    s = result.summary()
    d = s["n_dof"]
    pre = s["preprocessing"]
    sb = s["smallest_bound"]
    lines = ["# Bounded-error identification", "",
             f"Log: {s['settings']['source'] or '(in memory)'}; plant: {s['settings']['plant']}.", "",
             "## Preprocessing", "",
             f"{pre['n_raw']} samples, intervals {1e3 * pre['dt_raw'][0]:.3g} / {1e3 * pre['dt_raw'][1]:.3g} / "
             f"{1e3 * pre['dt_raw'][2]:.3g} ms (min / median / max); resampled at {1e3 * pre['dt']:.3g} ms; "
             f"zero-phase Butterworth low-pass, order {pre['order']}, cut-off {pre['cutoff_hz']:g} Hz, on q, qd, "
             f"tau; velocities {pre['velocities']}, accelerations {pre['accelerations']}; "
             f"{pre['edge_samples']} samples dropped at each end; decimation {pre['decimation']} "
             f"({pre['rate_hz']:.4g} Hz); {pre['n_samples']} samples.", "",
             f"{s['n_train_strips']} training strips, {s['n_test_strips']} held-out strips, "
             f"{s['n_params']} parameters.", "",
             "## Smallest consistent bound", "",
             f"s* = {sb['s']:.6g} (LP {sb['s_lp']:.6g}) times the joint scales (least-squares residual standard "
             f"deviations); bound used: {sb['margin']:g} s*.", "",
             "| joint | scale (N m) | bound (N m) | active samples | worst residual / s* |",
             "|---|---|---|---|---|"]
    for j in range(d):
        a = sb["active"][j]
        lines.append(f"| {j + 1} | {s['joint_scales_Nm'][j]:.4g} | {sb['bound_per_joint_Nm'][j]:.4g} | "
                     f"{len(a['samples'])} | {a['worst']:.3f} |")
    lines += ["", "## Training", "", "| estimator | us per strip | inconsistent | updated |", "|---|---|---|---|"]
    for n, f in s["fit"].items():
        lines.append(f"| {n} | {f['us_per_strip']:.1f} | {f['inconsistent']} | {f['updated']} |")
    widths = render_widths(result)
    lines += ["", "## Held-out predictions", "", widths, "", "## Time per stage", "",
              "| stage | s |", "|---|---|"]
    lines += [f"| {k} | {v:.3f} |" for k, v in s["timings_s"].items()]
    return "\n".join(lines) + "\n", widths + "\n"


def render_widths(result):
    """The table of median interval widths per joint, their ratio to the exact set's and the coverage (Markdown).

    Parameters
    ----------
    result : IdentificationResult

    Returns
    -------
    str
    """
    tab = result.width_table()
    d = result.test.n_dof
    head = "| estimator | " + " | ".join(f"joint {j + 1}" for j in range(d)) + " | all |"
    lines = ["Median width of the guaranteed interval (N m), its median ratio to the exact set's on the rows "
             "where that was computed, and the share of measured torques inside the interval widened by the "
             "bound.", "", head, "|---" * (d + 2) + "|"]
    for n, row in tab.items():
        lines.append(f"| {n} width | " + " | ".join(f"{w:.3g}" for w in row["median_width"])
                     + f" | {row['median_width_all']:.3g} |")
        lines.append(f"| {n} / exact | " + " | ".join(f"{w:.3g}" for w in row["ratio_median"])
                     + f" | {row['ratio_median_all']:.3g} |")
        lines.append(f"| {n} coverage | " + " | ".join(f"{w:.3f}" for w in row["coverage"])
                     + f" | {row['coverage_all']:.3f} |")
    return "\n".join(lines)


def write_outputs(result, out, figures=True):
    """Write ``identify.json``, ``report.md``, ``widths.md`` and ``joint<j>.png`` into the directory ``out``.

    The directory is replaced as a whole (:class:`setmembership.experiments.output.OutputDirectory`).

    Parameters
    ----------
    result : IdentificationResult
    out : str or path
    figures : bool

    Returns
    -------
    list of str
        The files written.
    """
    from .output import OutputDirectory

    summary = result.summary()
    report, widths = render_report(result)
    files = ["identify.json", "report.md", "widths.md"]
    with OutputDirectory(out, OUTPUT_FILES) as tmp:
        with open(os.path.join(tmp, "identify.json"), "w", encoding="utf-8") as f:
            json.dump(_finite(summary), f, indent=1, default=_json_default)
        with open(os.path.join(tmp, "report.md"), "w", encoding="utf-8") as f:
            f.write(report)
        with open(os.path.join(tmp, "widths.md"), "w", encoding="utf-8") as f:
            f.write(widths)
        if figures:
            from ..plotting import identify_figures

            files += identify_figures(result, tmp, max_joints=_MAX_FIGURES)
    return files


def _finite(x):
    """``x`` with every NaN or infinite float replaced by None (strict JSON)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
