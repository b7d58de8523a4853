"""Tsao and Safonov's load-switching experiment on a real robot arm from its URDF (``setmembership robot``).

Tsao and Safonov's scenario (unfalsified computed-torque control, the load
switching every 0.5 s, the estimator reset at the known switch times) on an arm
of ``example-robot-data`` through Pinocchio
(:class:`~setmembership.plants.urdf.URDFArm`; the UR5 has 6 joints and 36
base parameters). The payload is a rigid mass on the last body, turned into base
parameters by the plant; the true dynamics is Pinocchio's ``aba`` on the
loaded model. The controllers:

* the unfalsified controller with the recursive ellipsoid (Fogel-Huang, one
  update per strip, the centre is free);
* with the validated centre (the ellipsoid centre checked against the stored
  strips, the Chebyshev LP when it fails);
* with the LP centre (the paper's Chebyshev LP over all strips since the reset);
* computed torque with the true parameter of every sample: the floor.

Reported per controller (:func:`run_robot`): tracking errors, falsifications
per interval, controller compute time per sample and per falsification, and
the real-time factor (controller compute time / simulated time). The LP runs
are the expensive ones; they are simulated over a shorter horizon
(``lp_t_final``) and the table says so.

A second, short experiment has a slowly varying payload instead of the
switches (:func:`robot_payload_scenario`: the mass ramps up with a sinusoid on
top, a new true parameter every sample): the unfalsified ellipsoid with the
drift bound of :func:`setmembership.simulate.payload_drift_bound`, the
ellipsoid with ``auto_reset`` only, and computed torque with the true
parameter (:func:`robot_payload_controllers`).

Compute time. For the LP and the validated centre it is the measured wall time
of the centre computations plus that of feeding the strips to the estimator
(``centre_costs``). The ellipsoid's work runs inside the compiled data step;
its cost is measured by replaying the run's strips through the same estimator
(``update_batch``, the same kernel) and timing that. The simulation of the
plant (Pinocchio, Python) is never counted: a real controller does not
simulate its arm.
"""

import json
import math
import os
import time

import numpy as np

__all__ = ["robot_scenario", "robot_controllers", "robot_payload_scenario", "robot_payload_controllers",
           "run_robot", "render_table", "ROBOT_DEFAULTS", "OUTPUT_FILES"]

#: The experiment's settings per robot: disturbance amplitude per joint (N m, the
#: strips' half-widths are twice these, as the paper's ``dbar = 2 |d|``), its
#: frequencies (Hz), the configuration the trajectory swings around (rad), the payload
#: (kg, centre of mass in the last joint's frame, m).
ROBOT_DEFAULTS = {
    "ur5": dict(disturbance=[1.0, 1.0, 0.5, 0.1, 0.1, 0.02], frequencies=[10.0, 6.5, 8.0, 12.0, 9.0, 11.0],
                offset=[0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0],
                payload=5.0, payload_com=[0.0, 0.0, 0.05]),
    "panda": dict(disturbance=[1.0, 1.0, 0.5, 0.5, 0.1, 0.1, 0.02],
                  frequencies=[10.0, 6.5, 8.0, 12.0, 9.0, 11.0, 7.5],
                  offset=[0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0], payload=3.0, payload_com=[0.0, 0.0, 0.05]),
}

#: Files :func:`run_robot` writes.
OUTPUT_FILES = ("robot_metrics.json", "robot_table.md", "robot_tracking.png", "robot_falsifications.png",
                "robot_payload.png")

_CONTROLLERS = ("ellipsoid", "validated", "lp", "true-parameter")
_PAYLOAD_CONTROLLERS = ("ellipsoid-drift", "ellipsoid-auto-reset", "true-parameter")


def _settings(name):
    if name in ROBOT_DEFAULTS:
        return ROBOT_DEFAULTS[name]
    return ROBOT_DEFAULTS["ur5"]


def robot_scenario(arm, t_final=2.0, payload=None, payload_com=None, interval=0.5, substeps=2, settings=None):
    """The load-switching scenario on ``arm``: no payload, then ``payload`` kg, alternating every ``interval`` s.

    Parameters
    ----------
    arm : URDFArm
    t_final : float
        Horizon (s).
    payload : float, optional
        Payload mass (kg); default from :data:`ROBOT_DEFAULTS`.
    payload_com : array_like (3,), optional
        Its centre of mass in the last joint's frame (m).
    interval : float
        Time between load switches (s).
    substeps : int
        RK4 steps per 1 ms sample.
    settings : dict, optional
        Overrides of :data:`ROBOT_DEFAULTS` for this arm.

    Returns
    -------
    Scenario
    """
    from .simulate import Scenario

    cfg = dict(_settings(arm.model.name))
    if len(cfg["disturbance"]) != arm.n_dof:  # an arm without its own defaults
        cfg.update(disturbance=[0.5] * arm.n_dof, frequencies=list(7.0 + np.arange(arm.n_dof)),
                   offset=[0.0] * arm.n_dof)
    cfg.update(settings or {})
    if payload is not None:
        cfg["payload"] = float(payload)
    if payload_com is not None:
        cfg["payload_com"] = list(payload_com)
    n_switch = int(math.ceil(t_final / interval - 1e-9)) - 1
    switch_times = interval * np.arange(1, n_switch + 1)
    payloads = [{"mass": 0.0} if i % 2 == 0 else {"mass": cfg["payload"], "com": cfg["payload_com"]}
                for i in range(n_switch + 1)]
    return Scenario(plant=arm, t_final=t_final, substeps=substeps, switch_times=switch_times, payloads=payloads,
                    q0=cfg["offset"], trajectory_offset=cfg["offset"], trajectory_amplitude=0.3,
                    disturbance_amplitude=cfg["disturbance"], disturbance_frequency=cfg["frequencies"],
                    name=f"{arm.model.name}: payload 0 / {cfg['payload']:g} kg every {interval:g} s")


def robot_controllers(arm, scenario):
    """The four controllers of the experiment, as ``{name: controller}`` (fresh estimators).

    Parameters
    ----------
    arm : URDFArm
    scenario : Scenario
        From :func:`robot_scenario` (its disturbance sets the strips' half-widths).

    The strips' half-widths are twice the disturbance amplitudes; the prior box
    is :meth:`URDFArm.physical_prior_box` around the URDF's parameters; the
    unfalsified controllers start from the URDF's (unloaded) parameters.
    """
    from .control import ComputedTorqueController, UnfalsifiedController
    from .estimators.ellipsoid import EllipsoidEstimator
    from .estimators.polytope import PolytopeEstimator
    from .estimators.validated import ValidatedEstimator
    from .sets import Box

    lo, up = arm.physical_prior_box()
    dbar = 2.0 * np.asarray(scenario.disturbance_amplitude)
    kw = dict(dbar=dbar, plant=arm, prior_box=(lo, up))
    return {
        "ellipsoid": UnfalsifiedController(EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), **kw),
        "validated": UnfalsifiedController(ValidatedEstimator(Box(lo, up), on_inconsistent="status"), **kw),
        "lp": UnfalsifiedController(PolytopeEstimator(Box(lo, up), on_inconsistent="status"), **kw),
        "true-parameter": ComputedTorqueController(None, plant=arm),
    }


def robot_payload_scenario(arm, t_final=2.0, payload=None, payload_com=None, wobble=0.2, frequency=1.0,
                           substeps=2, settings=None):
    """A slowly varying payload on ``arm``: :math:`m(t) = m_p (t / T + w \\sin 2\\pi f t)`, clipped at 0.

    The mass ramps from 0 to ``payload`` over the horizon ``T`` with a
    sinusoid of relative amplitude ``w`` on top, held at its centre of mass
    ``payload_com`` on the last body; a new true parameter
    (``arm.payload_theta``) at every sample, nothing is reset. Trajectory and
    disturbance as in :func:`robot_scenario`.

    Parameters
    ----------
    arm : URDFArm
    t_final : float
        Horizon ``T`` (s).
    payload : float, optional
        :math:`m_p` (kg); default from :data:`ROBOT_DEFAULTS`.
    payload_com : array_like (3,), optional
    wobble, frequency : float
        :math:`w` and :math:`f` (Hz).
    substeps : int
    settings : dict, optional
        Overrides of :data:`ROBOT_DEFAULTS` for this arm.

    Returns
    -------
    Scenario
    """
    from .simulate import Scenario

    base = robot_scenario(arm, t_final=t_final, payload=payload, payload_com=payload_com, substeps=substeps,
                          settings=settings)
    cfg = dict(_settings(arm.model.name))
    cfg.update(settings or {})
    mp = float(cfg["payload"] if payload is None else payload)
    com = list(cfg["payload_com"] if payload_com is None else payload_com)
    N = base.n_samples
    t = base.sample_time * np.arange(N)
    mass = np.maximum(mp * (t / base.t_final + float(wobble) * np.sin(2.0 * math.pi * float(frequency) * t)), 0.0)
    rate = mp * (1.0 / base.t_final + 2.0 * math.pi * float(frequency) * abs(float(wobble)))
    return Scenario(plant=arm, t_final=base.t_final, substeps=base.substeps, switch_times=t[1:],
                    payloads=[{"mass": float(m), "com": com} for m in mass], reset_on_switch=False,
                    q0=base.q0, trajectory_offset=base.trajectory_offset, trajectory_amplitude=base.trajectory_amplitude,
                    disturbance_amplitude=base.disturbance_amplitude,
                    disturbance_frequency=base.disturbance_frequency,
                    name=f"{arm.model.name}: payload ramp 0 -> {mp:g} kg over {base.t_final:g} s with "
                         f"{100 * float(wobble):g} % at {float(frequency):g} Hz, |dm/dt| <= {rate:.2f} kg/s")


def robot_payload_controllers(arm, scenario):
    """The controllers of the slowly varying payload experiment, as ``{name: controller}``.

    ``"ellipsoid-drift"``: the unfalsified ellipsoid with the drift bound
    :func:`setmembership.simulate.payload_drift_bound` of ``scenario`` (1.5
    times the largest change of each base parameter between two samples);
    ``"ellipsoid-auto-reset"``: without a drift bound, ``auto_reset=True``;
    ``"true-parameter"``: computed torque with the true parameter of every
    sample (the floor). Strips and prior as in :func:`robot_controllers`.

    Parameters
    ----------
    arm : URDFArm
    scenario : Scenario
        From :func:`robot_payload_scenario` (its true parameters give the
        drift bound, its disturbance the strips' half-widths).

    Returns
    -------
    dict
    """
    from .control import ComputedTorqueController, UnfalsifiedController
    from .estimators.ellipsoid import EllipsoidEstimator
    from .simulate import payload_drift_bound

    lo, up = arm.physical_prior_box()
    dbar = 2.0 * np.asarray(scenario.disturbance_amplitude)
    kw = dict(dbar=dbar, plant=arm, prior_box=(lo, up))
    delta = payload_drift_bound(scenario)
    return {
        "ellipsoid-drift": UnfalsifiedController(
            EllipsoidEstimator.from_box(lo, up, on_inconsistent="status", drift=delta), **kw),
        "ellipsoid-auto-reset": UnfalsifiedController(
            EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), auto_reset=True, **kw),
        "true-parameter": ComputedTorqueController(None, plant=arm),
    }


def _replay_cost(res, controller):
    """Wall time (s) of the ellipsoid's updates of run ``res``, replayed through a fresh copy of its estimator."""
    est = controller.estimator.copy()
    est.reset()
    n = res.scenario.n_dof
    Phi = np.ascontiguousarray(np.stack([res.scenario.plant.regressor(q, qd, qdd) for q, qd, qdd in
                                         zip(res.q, res.qd, res.qdd)]).reshape(-1, est.n_params))
    y = np.ascontiguousarray(res.torque_data.reshape(-1))
    b = np.ascontiguousarray(np.tile(controller.dbar, res.n_samples))
    seen = (res.status.reshape(-1) >= 0)
    Phi, y, b = Phi[seen], y[seen], b[seen]
    est.update_batch(Phi[:2 * n], y[:2 * n], b[:2 * n])  # compiled before the timing
    est.reset()
    t0 = time.perf_counter()
    est.update_batch(Phi, y, b)
    return time.perf_counter() - t0, int(Phi.shape[0])


def _metrics(name, res, controller, t_final_full):
    sc = res.scenario
    ts = sc.sample_time
    n = res.n_samples
    sim_s = n * ts
    err = res.error
    after = res.t >= 0.5 - 1e-12
    m = {"controller": name, "t_final": sc.t_final, "shortened": sc.t_final < t_final_full,
         "stable": bool(res.stable), "message": res.message, "samples": n,
         "rms_tracking_error": [float(v) for v in np.sqrt(np.mean(err ** 2, axis=0))],
         "max_tracking_error_after_first_interval":
             [float(v) for v in np.abs(err[after]).max(axis=0)] if after.any() else None,
         "falsifications_per_interval": [int(s["falsifications"]) for s in res.segments()],
         "theta_rel_error_end_of_interval": [float(s["final_error"]) for s in res.segments()],
         "empty_set_samples": int(res.inconsistent_times.size), "wall_time_s": float(res.wall_time_s)}
    n_fals = int(res.falsification_times.size)
    cc = res.centre_costs
    if name == "true-parameter":
        compute = 0.0
        per_fals = None
        m["compute_kind"] = "none (the true parameter is given)"
    elif name == "ellipsoid":
        compute, rows = _replay_cost(res, controller)
        per_fals = compute / n_fals if n_fals else None
        m["compute_kind"] = (f"ellipsoid updates replayed ({rows} strips, "
                             f"{1e6 * compute / max(rows, 1):.2f} us per strip); the centre is free")
    else:
        walls = cc["wall_s"][np.isfinite(cc["wall_s"])]
        feeds = cc["feed_wall_s"][np.isfinite(cc["feed_wall_s"])]
        compute = float(walls.sum() + feeds.sum())
        per_fals = float(walls.sum()) / n_fals if n_fals else None
        m["compute_kind"] = "measured: centre computations plus feeding the strips"
        m["centre_wall_ms_max"] = float(1e3 * walls.max()) if walls.size else None
    m["falsifications"] = n_fals
    m["compute_s"] = float(compute)
    m["compute_us_per_sample"] = float(1e6 * compute / n) if n else None
    m["compute_ms_per_falsification"] = None if per_fals is None else float(1e3 * per_fals)
    m["real_time_factor"] = float(compute / sim_s) if sim_s else None
    est = getattr(controller, "estimator", None)
    if est is not None and hasattr(est, "n_fallbacks"):
        m["n_validations"] = int(est.n_validations)
        m["n_fallbacks"] = int(est.n_fallbacks)
    return m


def _payload_metrics(name, res):
    """Metrics of a slowly varying payload run (no intervals: one segment per sample)."""
    err = res.error
    after = res.t >= 0.5 - 1e-12
    rel = res.relative_parameter_error()
    ok = after.any() and res.stable
    return {"controller": name, "t_final": res.scenario.t_final, "stable": bool(res.stable), "message": res.message,
            "samples": res.n_samples,
            "rms_tracking_error": [float(v) for v in np.sqrt(np.mean(err ** 2, axis=0))],
            "max_tracking_error_after_first_interval":
                [float(v) for v in np.abs(err[after]).max(axis=0)] if ok else None,
            "falsifications": int(res.falsification_times.size),
            "empty_set_samples": int(res.inconsistent_times.size),
            "theta_rel_error_median_after_first_interval": float(np.median(rel[after])) if ok else None,
            "theta_rel_error_max_after_first_interval": float(rel[after].max()) if ok else None,
            "wall_time_s": float(res.wall_time_s)}


def _fmt(x, fmt):
    return "-" if x is None else fmt.format(x)


def render_table(metrics):
    """The Markdown table of :func:`run_robot`'s metrics (what ``robot_table.md`` holds).

    Parameters
    ----------
    metrics : dict
        As returned by :func:`run_robot` (or read from ``robot_metrics.json``).

    Returns
    -------
    str
    """
    runs = metrics["runs"]
    lines = [f"Robot: {metrics['robot']} ({metrics['n_dof']} joints, {metrics['n_params']} base parameters); "
             f"{metrics['scenario']}; 1 kHz; strips' half-widths {metrics['dbar']} N m.", "",
             "| controller | horizon (s) | stable | RMS tracking error, worst joint (mrad) "
             "| max error after 0.5 s, worst joint (mrad) | falsifications per interval "
             "| compute per sample (us) | compute per falsification (ms) | real-time factor |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m in runs:
        rms = max(m["rms_tracking_error"]) * 1e3
        mx = None if m["max_tracking_error_after_first_interval"] is None else \
            max(m["max_tracking_error_after_first_interval"]) * 1e3
        fals = ", ".join(str(v) for v in m["falsifications_per_interval"])
        lines.append(f"| {m['controller']} | {m['t_final']:g}{' (shortened)' if m['shortened'] else ''} "
                     f"| {'yes' if m['stable'] else 'no'} | {rms:.2f} | {_fmt(mx, '{:.2f}')} | {fals} "
                     f"| {_fmt(m['compute_us_per_sample'], '{:.3g}')} "
                     f"| {_fmt(m['compute_ms_per_falsification'], '{:.3g}')} "
                     f"| {_fmt(m['real_time_factor'], '{:.3g}')} |")
    lines += ["", "Compute: " + "; ".join(f"{m['controller']}: {m['compute_kind']}" for m in runs) + ".",
              "Real-time factor = controller compute time / simulated time (above 1: the controller cannot keep "
              "up with the 1 kHz loop); the simulation of the arm itself is not counted.", ""]
    pay = metrics.get("payload")
    if pay:
        lines += [f"Slowly varying payload: {pay['scenario']}; drift bound per sample: 1.5 times the largest change "
                  "of each base parameter between two samples (largest entry "
                  f"{max(pay['drift']):.3g}). Parameter errors are relative, after the first 0.5 s.", "",
                  "| controller | horizon (s) | stable | RMS tracking error, worst joint (mrad) "
                  "| max error after 0.5 s, worst joint (mrad) | falsifications | empty-set samples "
                  "| parameter error median / max (%) |", "|---|---|---|---|---|---|---|---|"]
        for m in pay["runs"]:
            mx = m["max_tracking_error_after_first_interval"]
            med, top = m["theta_rel_error_median_after_first_interval"], m["theta_rel_error_max_after_first_interval"]
            par = "-" if m["controller"] == "true-parameter" or med is None else f"{100 * med:.1f} / {100 * top:.0f}"
            lines.append(f"| {m['controller']} | {m['t_final']:g} | {'yes' if m['stable'] else 'no'} "
                         f"| {1e3 * max(m['rms_tracking_error']):.2f} | {_fmt(None if mx is None else 1e3 * max(mx), '{:.2f}')} "
                         f"| {m['falsifications'] if m['controller'] != 'true-parameter' else '-'} "
                         f"| {m['empty_set_samples']} | {par} |")
        lines.append("")
    return "\n".join(lines)


def _figures(out, results, metrics, payload_results=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def tracking_figure(runs, title, path, ncol, log_parameter_error):
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for name, res in runs.items():
            axes[0].plot(res.t, 1e3 * np.linalg.norm(res.error, axis=1), label=name, lw=0.8)
            if name != "true-parameter":
                axes[1].plot(res.t, res.relative_parameter_error(), label=name, lw=0.8)
        axes[0].set_ylabel("|q_d - q| (mrad)")
        axes[0].set_yscale("log")
        axes[1].set_ylabel("relative parameter error")
        if log_parameter_error:
            axes[1].set_yscale("log")
        axes[1].set_xlabel("t (s)")
        for ax in axes:
            ax.grid(alpha=0.3)
        axes[0].legend(loc="lower right", ncol=ncol, fontsize=8)
        fig.suptitle(title, fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(out, path), dpi=110)
        plt.close(fig)

    tracking_figure(results, f"{metrics['robot']}: tracking error and parameter error ({metrics['scenario']})",
                    "robot_tracking.png", 4, False)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    names = [m["controller"] for m in metrics["runs"] if m["controller"] != "true-parameter"]
    width = 0.8 / max(len(names), 1)
    for i, m in enumerate(mm for mm in metrics["runs"] if mm["controller"] in names):
        f = m["falsifications_per_interval"]
        ax.bar(np.arange(len(f)) + (i - (len(names) - 1) / 2) * width, f, width, label=m["controller"])
    ax.set_xlabel("interval (0.5 s each)")
    ax.set_ylabel("falsifications")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "robot_falsifications.png"), dpi=110)
    plt.close(fig)
    if payload_results:
        tracking_figure(payload_results, f"{metrics['robot']}: {metrics['payload']['scenario']}",
                        "robot_payload.png", 3, True)


def run_robot(name="ur5", out="results_robot", t_final=2.0, lp_t_final=0.6, figures=True, progress=None,
              controllers=_CONTROLLERS, payload_t_final=None):
    """Run the load-switching experiment on a robot of ``example-robot-data`` and write its outputs.

    Parameters
    ----------
    name : str
        A key of :data:`setmembership.plants.urdf.EXAMPLE_ROBOTS` (``"ur5"``).
    out : str or path
        Output directory, as for ``setmembership reproduce``: created with its
        parents, replaced as a whole once the new run is complete; an existing
        one must hold only files of :data:`OUTPUT_FILES`.
    t_final : float
        Horizon of the ellipsoid and true-parameter runs (s).
    lp_t_final : float
        Horizon of the validated-centre and LP runs (s; at most ``t_final``):
        their LPs grow with the strips since the last reset.
    figures : bool
        Write the PNG figures (needs matplotlib).
    progress : callable, optional
        ``progress(text)`` before each run.
    controllers : sequence of str
        A subset of ``("ellipsoid", "validated", "lp", "true-parameter")``.
    payload_t_final : float, optional
        Horizon of the slowly varying payload experiment (s,
        :func:`robot_payload_scenario`, :func:`robot_payload_controllers`;
        default ``t_final``); 0 skips it.

    Returns
    -------
    dict
        The metrics (also in ``robot_metrics.json``).
    """
    from .plants.urdf import URDFArm

    for c in controllers:
        if c not in _CONTROLLERS:
            raise ValueError(f"controllers must be among {_CONTROLLERS}, got {c!r}")
    t_final = float(t_final)
    lp_t_final = min(float(lp_t_final), t_final)
    if not (t_final > 0 and lp_t_final > 0):
        raise ValueError("t_final and lp_t_final must be > 0")
    payload_t_final = t_final if payload_t_final is None else float(payload_t_final)
    if not (payload_t_final >= 0 and math.isfinite(payload_t_final)):
        raise ValueError(f"payload_t_final must be finite and >= 0, got {payload_t_final}")
    from .compare import OutputDirectory

    arm = URDFArm.from_example(name)
    with OutputDirectory(out, OUTPUT_FILES) as tmp:  # fails here, before computing, if out is not usable
        return _run_into(tmp, arm, name, t_final, lp_t_final, figures, progress, controllers, payload_t_final)


def _run_into(out, arm, name, t_final, lp_t_final, figures, progress, controllers, payload_t_final=0.0):
    from .simulate import simulate

    t_start = time.perf_counter()
    full = robot_scenario(arm, t_final=t_final)
    short = robot_scenario(arm, t_final=lp_t_final)
    # warm-up: compile (or load from numba's cache) the data steps and the LP code, untimed
    warm = robot_scenario(arm, t_final=0.01)
    for c, ctl in robot_controllers(arm, warm).items():
        if c in controllers:
            simulate(warm, ctl)
    results, runs = {}, []
    for c in controllers:
        sc = short if c in ("validated", "lp") else full
        if progress is not None:
            progress(f"{name}: {c}, {sc.t_final:g} s")
        ctl = robot_controllers(arm, sc)[c]
        res = simulate(sc, ctl)
        results[c] = res
        runs.append(_metrics(c, res, ctl, t_final))
    payload_results = {}
    payload = None
    if payload_t_final > 0:
        from .simulate import payload_drift_bound

        warm = robot_payload_scenario(arm, t_final=0.01)
        for ctl in robot_payload_controllers(arm, warm).values():
            simulate(warm, ctl)
        psc = robot_payload_scenario(arm, t_final=payload_t_final)
        pruns = []
        for c, ctl in robot_payload_controllers(arm, psc).items():
            if progress is not None:
                progress(f"{name}: slowly varying payload, {c}, {psc.t_final:g} s")
            res = simulate(psc, ctl)
            payload_results[c] = res
            pruns.append(_payload_metrics(c, res))
        payload = {"scenario": psc.name, "drift": [float(v) for v in payload_drift_bound(psc)], "runs": pruns}
    files = [f for f in OUTPUT_FILES if (figures or not f.endswith(".png"))
             and (payload is not None or f != "robot_payload.png")]
    metrics = {"robot": name, "n_dof": arm.n_dof, "n_params": arm.n_params, "scenario": full.name,
               "dbar": [float(v) for v in 2.0 * full.disturbance_amplitude], "sample_time_s": full.sample_time,
               "runs": runs, "payload": payload, "wall_time_s": time.perf_counter() - t_start, "files": files}
    with open(os.path.join(out, "robot_metrics.json"), "w") as fh:
        json.dump(metrics, fh, indent=1)
    with open(os.path.join(out, "robot_table.md"), "w") as fh:
        fh.write(render_table(metrics))
    if figures:
        _figures(out, results, metrics, payload_results)
    return metrics
