"""Figures (the only module that imports matplotlib, lazily, with the Agg backend).

* :func:`paper_figures` -- the reproduction's figures (Fig. 4, 5, 6 of the paper,
  the ellipsoid-vs-polytope projections and the slowly varying payload), from
  the runs of :func:`setmembership.experiments.paper.reproduce`;
* :func:`compare_figure` -- the ellipsoid-vs-polytope comparison of
  :func:`setmembership.experiments.compare.compare`;
* :func:`robot_figures` -- the robot experiment of :func:`setmembership.experiments.robot.run_robot`
  (nominal run's time series, falsifications per interval, box plots over the runs);
* :func:`identify_figures` -- measured torque against each estimator's guaranteed
  band on the held-out part of a log (:func:`setmembership.experiments.identify.identify`).

Every function takes plain data (simulation results, dicts of arrays) and writes
PNG files; nothing here computes an estimate.
"""

import math
import os
import textwrap

import numpy as np

__all__ = ["paper_figures", "fig4_tracking", "fig5_parameters", "fig6_falsifications",
           "sets_projections", "payload_figure", "compare_figure", "robot_figures", "identify_figures", "available",
           "MISSING_NOTE"]

#: What a command says when it skips its figures because matplotlib is not installed.
MISSING_NOTE = "figures skipped: matplotlib is not installed (pip install \"setmembership[plot]\")"

_COLOURS = {"ideal": "tab:blue", "20 Hz": "tab:orange", "5 Hz": "tab:green"}
_PARAM_NAMES = [r"$\theta_1$ (kg m$^2$)", r"$\theta_2$ (kg m$^2$)", r"$\theta_3$ (kg m$^2$)",
                r"$\theta_4$ (kg m$^2$)"]


def available():
    """Whether matplotlib can be imported (without importing it).

    Returns
    -------
    bool
    """
    import importlib.util

    return importlib.util.find_spec("matplotlib") is not None


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return os.path.basename(path)


def _clip_note(ax, entries, unit, fmt="{:.0f}", head="", always=""):
    """Title ``ax`` with the curves that leave its y range, and their peaks (a clipped axis must say so).

    ``entries`` are ``(name, values)``; ``head`` qualifies the peaks (e.g. the
    window they are taken over) and ``always`` is said even if no peak is
    clipped. Returns the note ("" if there is nothing to say).
    """
    lo, hi = ax.get_ylim()
    out = []
    for name, v in entries:
        v = np.asarray(v, dtype=float)
        v = v[np.isfinite(v)]
        if v.size and (v.max() > hi or v.min() < lo):
            peak = v.max() if abs(v.max()) >= abs(v.min()) else v.min()
            out.append(f"{name} {fmt.format(peak)}")
    if not out and not always:
        return ""
    lim = f"\u00b1{hi:g}" if lo == -hi else f"{lo:g}..{hi:g}"
    note = f"axis clipped at {lim} {unit}" + (f"; {always}" if always else "")
    if out:
        note += f"; {head}peaks: " + ", ".join(out)
    # wrapped to the axes' width (about 19 characters per inch at 7 pt): a long list of peaks must not run off
    width = max(40, int(19 * ax.get_figure().get_figwidth() * ax.get_position().width))
    ax.set_title(textwrap.fill(note, width), fontsize=7, loc="left", color="0.3")
    return note


def _switch_lines(ax, t_end):
    for ts in np.arange(0.5, t_end - 1e-9, 0.5):
        ax.axvline(ts, color="0.85", lw=0.6, zorder=0)


def fig4_tracking(runs, path):
    """Fig. 4: joint tracking errors (deg) and commanded torques (N m).

    Parameters
    ----------
    runs : dict
        Label -> :class:`~setmembership.simulate.SimulationResult`; uses the LP
        unfalsified runs and Slotine-Li (applied torque data).
    path : str
        PNG file to write.

    Returns
    -------
    str
        The file name.
    """
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(9, 9.5), sharex=True)
    curves = [("unfalsified/lp ideal applied", "unfalsified (LP), ideal", "tab:blue", "-"),
              ("unfalsified/lp 20 Hz applied", "unfalsified (LP), 20 Hz", "tab:orange", "-"),
              ("unfalsified/lp 5 Hz applied", "unfalsified (LP), 5 Hz", "tab:green", "-"),
              ("slotine-li ideal applied", "Slotine-Li, ideal", "tab:red", "--"),
              ("slotine-li 20 Hz applied", "Slotine-Li, 20 Hz", "tab:purple", "--"),
              ("slotine-li 5 Hz applied", "Slotine-Li, 5 Hz (unstable)", "tab:brown", ":")]
    t_end = 0.0
    drawn = {j: [] for j in range(4)}  # per panel: (short name, values) for the clipping notes
    for key, name, col, ls in curves:
        r = runs.get(key)
        if r is None or r.n_samples == 0:
            continue
        t_end = max(t_end, r.t[-1])
        lab = name if r.stable else f"{name}: blew up at {r.t[-1]:.2f} s"
        short = name.replace(" (unstable)", "") + ("" if r.stable else " (blew up)")
        for j in range(2):
            axes[j].plot(r.t, np.degrees(r.error[:, j]), color=col, ls=ls, lw=0.9, label=lab)
            axes[2 + j].plot(r.t, r.u_commanded[:, j], color=col, ls=ls, lw=0.9, label=lab)
            drawn[j].append((short, np.degrees(r.error[r.t >= 1.0, j])))
            drawn[2 + j].append((short, r.u_commanded[:, j]))
    for j in range(2):
        axes[j].set_ylabel(f"error joint {j + 1} (deg)")
        axes[j].set_ylim(-8, 8)
        axes[2 + j].set_ylabel(f"torque joint {j + 1} (N m)")
    axes[2].set_ylim(-4000, 4000)
    axes[3].set_ylim(-1500, 1500)
    for j, ax in enumerate(axes):
        _switch_lines(ax, t_end)
        ax.grid(alpha=0.3)
        if j < 2:  # every run starts 23 deg off: name the peaks after the start-up only
            _clip_note(ax, drawn[j], "deg", fmt="{:.1f}", head="after 1 s, ",
                       always="the start-up (first 1 s) leaves the axis for every run")
        else:
            _clip_note(ax, drawn[j], "N m")
    fig.suptitle("Fig. 4: tracking errors $e = q_d - q$ and commanded torques (grey lines: load switches)",
                 fontsize=10)
    # the legend goes below the panels: inside, it hides the curves
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, ncol=3, loc="lower center")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, path)


def fig5_parameters(runs, path):
    """Fig. 5: the four parameter estimates against the true square wave.

    Left: the unfalsified controller with the LP centre (three actuators);
    right: Slotine-Li (ideal, 20 Hz).

    Parameters
    ----------
    runs : dict
        Label -> :class:`~setmembership.simulate.SimulationResult`.
    path : str
        PNG file to write.

    Returns
    -------
    str
        The file name.
    """
    plt = _plt()
    fig, axes = plt.subplots(4, 2, figsize=(10, 8.5), sharex=True)
    left = [("unfalsified/lp ideal applied", "ideal"), ("unfalsified/lp 20 Hz applied", "20 Hz"),
            ("unfalsified/lp 5 Hz applied", "5 Hz")]
    right = [("slotine-li ideal applied", "ideal"), ("slotine-li 20 Hz applied", "20 Hz"),
             ("slotine-li 5 Hz applied", "5 Hz")]
    clipped = False
    for col, group, title in ((0, left, "unfalsified, LP centre"), (1, right, "Slotine-Li")):
        truth = None
        absent = []  # a run left out must say why
        for key, act in group:
            r = runs.get(key)
            if r is None or r.n_samples == 0:
                absent.append(f"{act}: not simulated")
                continue
            if not r.stable:
                absent.append(f"{act}: blew up at {r.t[-1]:.2f} s")
                continue
            truth = r if truth is None or r.n_samples > truth.n_samples else truth
            for j in range(4):
                axes[j, col].plot(r.t, r.theta[:, j], color=_COLOURS[act], lw=1.0, label=f"estimate, {act}")
        if truth is not None:
            for j in range(4):
                axes[j, col].plot(truth.t, truth.theta_true[:, j], color="k", lw=1.0, ls="--", label="true")
        axes[0, col].set_title(title + (f"\n(not shown: {'; '.join(absent)})" if absent else ""), fontsize=10)
        for j in range(4):
            ax = axes[j, col]
            ax.grid(alpha=0.3)
            ax.set_ylabel(_PARAM_NAMES[j])
            lo, hi = (-1, 35) if j == 0 else (-1, 12) if j == 1 else (-4, 15)
            ax.set_ylim(lo, hi)
            for line in ax.get_lines():
                y = np.asarray(line.get_ydata(), dtype=float)
                clipped |= bool(y.size and (np.nanmax(y) > hi or np.nanmin(y) < lo))
        axes[-1, col].set_xlabel("time (s)")
        if axes[0, col].get_lines():
            axes[0, col].legend(fontsize=7, loc="upper right", ncol=2)
    fig.suptitle("Fig. 5: parameter in the loop vs the true parameter (load switches every 0.5 s)"
                 + ("\ny axes fixed to the true parameters' range: some estimates leave it" if clipped else ""),
                 fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


def fig6_falsifications(runs, path):
    """Fig. 6: falsification times, falsifications per interval, and the cost of each centre computation.

    Parameters
    ----------
    runs : dict
        Label -> :class:`~setmembership.simulate.SimulationResult`.
    path : str
        PNG file to write.

    Returns
    -------
    str
        The file name.
    """
    plt = _plt()
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(3, 1, figsize=(11, 9))
    rows = [("unfalsified/lp ideal applied", "LP, ideal"), ("unfalsified/lp 20 Hz applied", "LP, 20 Hz"),
            ("unfalsified/lp 5 Hz applied", "LP, 5 Hz"), ("unfalsified/ellipsoid ideal applied", "ellipsoid, ideal"),
            ("unfalsified/validated ideal applied", "validated, ideal")]
    present = [(k, n) for k, n in rows if runs.get(k) is not None]
    ax = axes[0]
    for i, (k, name) in enumerate(present):
        ft = runs[k].falsification_times
        ax.vlines(ft, i - 0.4, i + 0.4, color=f"C{i}", lw=0.8)
    ax.set_yticks(range(len(present)))
    ax.set_yticklabels([n for _, n in present], fontsize=8)
    ax.set_xlabel("time (s)")
    ax.set_title("falsification times (one tick = a new centre computation)", fontsize=10)
    t_end = max((runs[k].t[-1] for k, _ in present if runs[k].n_samples), default=5.0)
    _switch_lines(ax, t_end)
    ax.set_xlim(0, t_end)

    ax = axes[1]
    width = 0.8 / max(1, len(present))
    for i, (k, name) in enumerate(present):
        r = runs[k]
        ft = np.asarray(r.falsification_times)
        n_int = int(math.floor(r.n_samples * r.scenario.sample_time / 0.5 + 1e-9))
        counts = [int(((ft >= 0.5 * m) & (ft < 0.5 * (m + 1))).sum()) for m in range(n_int)]
        ax.bar(np.arange(n_int) + (i - (len(present) - 1) / 2) * width, counts, width, color=f"C{i}", label=name)
    ax.axhspan(6, 18, color="0.85", zorder=0, label="paper: 6-18")
    ax.set_xlabel("0.5 s interval (0 = light load, odd = heavy)")
    ax.set_ylabel("falsifications")
    # outside the axes: inside, the legend hid the tallest bars
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    ax.grid(alpha=0.3, axis="y")

    ax = axes[2]
    for i, (k, name) in enumerate(present):
        cc = runs[k].centre_costs
        w = cc["wall_s"]
        sel = np.isfinite(w)
        if sel.any():
            ax.semilogy(cc["time"][sel], 1e3 * w[sel], "o", ms=2.5, color=f"C{i}", label=f"{name} (wall)")
    handles, labels = ax.get_legend_handles_labels()
    for k, name in present:
        r = runs[k]
        if np.isfinite(r.estimator_flops).any():
            # ellipsoid: no LP, hence no dot; its cost is the per-sample update, a few hundred flops. Said in
            # the legend, outside the axes: as text inside, it covered the dots
            handles.append(Line2D([], [], ls="none"))
            labels.append(f"{name}: no LP;\nthe update costs {np.nanmean(r.estimator_flops):.0f} flop\n"
                          "per sample (counted)")
            break
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cost per centre (ms, wall)")
    ax.set_title("cost of each centre computation (LP: HiGHS wall time; validated: check + LP fallback)",
                 fontsize=10)
    ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    ax.grid(alpha=0.3)
    fig.suptitle("Fig. 6: falsifications and computing cost (applied torque data)", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


def sets_projections(snapshots, path):
    """Ellipsoid and parallelotope vs the exact polytope: 2-D projections at a few instants.

    Parameters
    ----------
    snapshots : list of dict
        From :func:`setmembership.experiments.paper.set_snapshots`: ``time``, ``samples``,
        ``dims``, ``ellipse`` (boundary points), ``polygon`` (vertices),
        ``parallelotope`` (vertices, optional), ``truth`` (2,), ``ell_centre``, ``lp_centre``.
    path : str

    Returns
    -------
    str
        The file name.
    """
    plt = _plt()
    times = sorted({s["time"] for s in snapshots})
    dims_all = sorted({tuple(s["dims"]) for s in snapshots})
    fig, axes = plt.subplots(len(dims_all), len(times), figsize=(3.4 * len(times), 3.2 * len(dims_all)),
                             squeeze=False)
    for s in snapshots:
        ax = axes[dims_all.index(tuple(s["dims"])), times.index(s["time"])]
        e, p = np.asarray(s["ellipse"]), np.asarray(s["polygon"])
        ax.plot(e[:, 0], e[:, 1], color="tab:blue", lw=1.2, label="ellipsoid (shadow)")
        if s.get("parallelotope") is not None:
            q = np.asarray(s["parallelotope"])
            qc = np.vstack([q, q[:1]])
            ax.plot(qc[:, 0], qc[:, 1], color="tab:green", lw=1.2, ls="--", label="parallelotope (shadow)")
        pc = np.vstack([p, p[:1]])
        ax.fill(pc[:, 0], pc[:, 1], color="tab:orange", alpha=0.35, label="exact polytope (shadow)")
        ax.plot(pc[:, 0], pc[:, 1], color="tab:orange", lw=1.0)
        ax.plot(*s["truth"], "k+", ms=10, mew=1.5, label="true")
        ax.plot(*s["ell_centre"], "o", color="tab:blue", ms=4, label="ellipsoid centre")
        ax.plot(*s["lp_centre"], "s", color="tab:red", ms=4, mfc="none", label="LP centre")
        i, j = s["dims"]
        ax.set_xlabel(rf"$\theta_{i + 1}$")
        ax.set_ylabel(rf"$\theta_{j + 1}$")
        ax.set_title(f"t = {s['time']:.3f} s ({s['samples']} samples)", fontsize=9)
        ax.grid(alpha=0.3)
        # zoom: the polytope with a margin, the ellipsoid may extend beyond
        lo, hi = p.min(axis=0), p.max(axis=0)
        span = np.maximum(hi - lo, 1e-3 * (1 + np.abs(hi)))
        elo, ehi = e.min(axis=0), e.max(axis=0)
        lo = np.minimum(lo - 0.3 * span, np.maximum(elo, lo - 3 * span))
        hi = np.maximum(hi + 0.3 * span, np.minimum(ehi, hi + 3 * span))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    # one legend below the panels: inside, it covered the sets
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, ncol=6, loc="lower center")
    fig.suptitle("Ellipsoid and parallelotope vs the exact polytope on the same data (heavy-load interval after "
                 "the reset at 0.5 s)\neach panel is zoomed on the polytope: the outer bounds may extend beyond it",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, path)


#: The runs of :func:`payload_figure` (labels as in ``setmembership.experiments.paper``), their names and styles.
PAYLOAD_CURVES = (("unfalsified/ellipsoid-drift {act} applied (slowly varying payload)", "ellipsoid, drift bound",
                   "tab:blue", "-", "drift"),
                  ("unfalsified/ellipsoid {act} applied (slowly varying payload, auto_reset)",
                   "ellipsoid, auto_reset only", "tab:orange", "-", "auto_reset"),
                  ("computed-torque {act} applied (slowly varying payload)", "true parameter (floor)", "k", ":",
                   "true"))


def payload_figure(runs, path, actuator="ideal"):
    """The slowly varying payload: true and estimated parameters over time, and the tracking errors.

    Top four panels: the parameter in the loop of the unfalsified ellipsoid with
    a drift bound and with ``auto_reset`` only, against the true parameter;
    bottom: the tracking error of each joint for both and for computed torque
    with the true parameter (the floor).

    Parameters
    ----------
    runs : dict
        Label -> :class:`~setmembership.simulate.SimulationResult` (labels of
        :data:`PAYLOAD_CURVES`).
    path : str
        PNG file to write.
    actuator : str
        ``"ideal"``, ``"20 Hz"`` or ``"5 Hz"``.

    Returns
    -------
    str or None
        The file name; None when none of the runs is there.
    """
    present = [(runs.get(key.format(act=actuator)), name, col, ls, short)
               for key, name, col, ls, short in PAYLOAD_CURVES]
    present = [c for c in present if c[0] is not None and c[0].n_samples]
    if not present:
        return None
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(10, 8.5), sharex=True)
    pax = [axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]]
    truth = max((c[0] for c in present), key=lambda r: r.n_samples)
    absent = [name for key, name, *_ in PAYLOAD_CURVES if runs.get(key.format(act=actuator)) is None]
    drawn = {j: [] for j in range(6)}
    for r, name, col, ls, short in present:
        lab = name if r.stable else f"{name}: blew up at {r.t[-1]:.2f} s"
        if short != "true":
            for j in range(4):
                pax[j].plot(r.t, r.theta[:, j], color=col, lw=0.8, label=lab)
                drawn[j].append((short, r.theta[r.t >= 1.0, j]))
        for j in range(2):
            axes[2, j].plot(r.t, np.degrees(r.error[:, j]), color=col, ls=ls, lw=0.8, label=lab)
            drawn[4 + j].append((short, np.degrees(r.error[r.t >= 1.0, j])))
    for j in range(4):
        pax[j].plot(truth.t, truth.theta_true[:, j], color="k", lw=1.0, ls="--", label="true")
        hi = float(truth.theta_true[:, j].max())
        lo = float(truth.theta_true[:, j].min())
        pad = 0.5 * (hi - lo) + 0.5
        pax[j].set_ylim(math.floor(lo - pad), math.ceil(hi + pad))
        pax[j].set_ylabel(_PARAM_NAMES[j])
        _clip_note(pax[j], drawn[j], "kg m$^2$", fmt="{:.1f}", head="after 1 s, ")
    for j in range(2):
        axes[2, j].set_ylabel(f"error joint {j + 1} (deg)")
        axes[2, j].set_ylim(-6, 6)
        _clip_note(axes[2, j], drawn[4 + j], "deg", fmt="{:.1f}", head="after 1 s, ",
                   always="the start-up (first 1 s) leaves the axis")
        axes[2, j].set_xlabel("time (s)")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Slowly varying payload ({actuator} actuator): parameter in the loop vs the true parameter, "
                 "and tracking errors" + (f"\n(not simulated: {', '.join(absent)})" if absent else ""), fontsize=10)
    handles, labels = axes[2, 0].get_legend_handles_labels()
    h2, l2 = pax[0].get_legend_handles_labels()
    for h, lab in zip(h2, l2):
        if lab not in labels:
            handles.append(h)
            labels.append(lab)
    fig.legend(handles, labels, fontsize=7, ncol=4, loc="lower center")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return _save(fig, path)


def paper_figures(runs, out, snapshots=None):
    """All figures of the reproduction.

    Parameters
    ----------
    runs : dict
        Label (as in ``setmembership.experiments.paper``) -> SimulationResult.
    out : str
        Directory.
    snapshots : list of dict, optional
        For :func:`sets_projections`.

    Returns
    -------
    list of str
        File names written.
    """
    files = [fig4_tracking(runs, os.path.join(out, "fig4_tracking.png")),
             fig5_parameters(runs, os.path.join(out, "fig5_parameters.png")),
             fig6_falsifications(runs, os.path.join(out, "fig6_falsifications.png"))]
    if snapshots:
        files.append(sets_projections(snapshots, os.path.join(out, "sets_projections.png")))
    payload = payload_figure(runs, os.path.join(out, "payload.png"))
    if payload is not None:
        files.append(payload)
    return files


def compare_figure(summary, path):
    """Ellipsoid, parallelotope and polytope over random trials: 2-D projections (trial 0) and width ratios vs samples.

    Parameters
    ----------
    summary : dict
        From :func:`setmembership.experiments.compare.compare`.
    path : str

    Returns
    -------
    str
        The file name.
    """
    plt = _plt()
    proj = summary.get("projection") or []
    ncol = max(1, len(proj)) + 1
    fig, axes = plt.subplots(1, ncol, figsize=(4.2 * ncol, 3.8))
    for ax, s in zip(axes[:-1], proj):
        e, p = np.asarray(s["ellipse"]), np.asarray(s["polygon"])
        ax.plot(e[:, 0], e[:, 1], color="tab:blue", lw=1.2, label="ellipsoid")
        if s.get("parallelotope"):
            q = np.asarray(s["parallelotope"])
            qc = np.vstack([q, q[:1]])
            ax.plot(qc[:, 0], qc[:, 1], color="tab:green", lw=1.2, ls="--", label="parallelotope")
        pc = np.vstack([p, p[:1]])
        ax.fill(pc[:, 0], pc[:, 1], color="tab:orange", alpha=0.35, label="polytope (exact)")
        ax.plot(*s["truth"], "k+", ms=10, mew=1.5, label="true")
        i, j = s["dims"]
        ax.set_xlabel(rf"$\theta_{i + 1}$")
        ax.set_ylabel(rf"$\theta_{j + 1}$")
        ax.set_title(f"trial 0 after {s['samples']} samples", fontsize=9)
        ax.grid(alpha=0.3)
    ax = axes[-1]
    ns = np.asarray(summary["checkpoints"])
    wr = np.asarray(summary["width_ratio_vs_samples"]["median"], dtype=float)  # (n_checkpoints, n)
    par = summary.get("width_ratio_parallelotope_vs_samples")
    wp = None if par is None else np.asarray(par["median"], dtype=float)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j in range(wr.shape[1]):
        c = colors[j % len(colors)]
        ax.semilogx(ns, wr[:, j], "o-", ms=3, color=c, label=rf"$\theta_{j + 1}$ ellipsoid")
        if wp is not None:
            ax.semilogx(ns, wp[:, j], "s--", ms=3, color=c, label=rf"$\theta_{j + 1}$ parallelotope")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("samples")
    ax.set_ylabel("interval width ratio\nto the exact polytope (median)")
    ax.set_title(f"{summary['plant']}, noise {summary['noise']:g}, {summary['trials']} trials", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, loc="best", ncol=2 if wp is not None else 1)
    if proj:
        # one legend below the projections: inside, it covered the polytope
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=8, ncol=4, loc="lower center",
                   bbox_to_anchor=(0.5 * (ncol - 1) / ncol, 0.0))
        fig.tight_layout(rect=(0, 0.08, 1, 1))
    else:
        fig.tight_layout()
    return _save(fig, path)


def _robot_series_figure(series, title, path):
    """Tracking error norm and relative parameter error of the nominal runs (one curve per controller)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, sr in series.items():
        t = np.asarray(sr["t"])
        axes[0].plot(t, np.maximum(np.asarray(sr["error_norm_mrad"]), 1e-2), label=name, lw=0.8)
        if name != "true-parameter":
            axes[1].plot(t, np.maximum(np.asarray(sr["theta_rel_error"]), 1e-4), label=name, lw=0.8)
    axes[0].set_ylabel("tracking error |q_d - q|, norm over\nthe joints (mrad; drawn >= 0.01)")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("relative parameter error\n|theta - theta_true| / |theta_true|\n(drawn >= 1e-4)")
    axes[1].set_yscale("log")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", ncol=3, fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def _robot_falsifications_figure(summary, interval, title, path):
    """Median falsifications per interval over the runs, one bar group per interval."""
    from matplotlib.ticker import MaxNLocator

    plt = _plt()
    names = [c for c, d in summary.items() if c != "true-parameter" and d.get("falsifications_per_interval_median")]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    width = 0.8 / max(len(names), 1)
    for i, c in enumerate(names):
        f = summary[c]["falsifications_per_interval_median"]
        ax.bar(np.arange(1, len(f) + 1) + (i - (len(names) - 1) / 2) * width, f, width, label=c)
    ax.set_xlabel(f"interval ({interval:g} s each)")
    ax.set_ylabel("falsifications in the interval\n(median over the runs)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    if names:
        ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def _robot_boxplots(metrics, path):
    """Box plots over the runs: RMS and max error after the first interval, per controller and experiment."""
    plt = _plt()
    profiles = [p for p in ("switch", "ramp") if metrics.get(p)]
    fig, axes = plt.subplots(len(profiles), 2, figsize=(10, 3.6 * len(profiles)), squeeze=False)
    labels = {"switch": "load switching", "ramp": "slowly varying payload"}
    for row, prof in enumerate(profiles):
        runs = metrics[prof]["runs"]
        names = list(dict.fromkeys(r["controller"] for r in runs))
        for col, (key, what) in enumerate((("rms_after_mrad", "RMS error"), ("max_after_mrad", "max error"))):
            ax = axes[row, col]
            data = [[r[key] for r in runs if r["controller"] == c and r[key] is not None] or [np.nan] for c in names]
            ax.boxplot(data, whis=(0, 100))
            ax.set_xticks(np.arange(1, len(names) + 1))
            ax.set_xticklabels(names, rotation=25, ha="right", fontsize=7)
            ax.set_yscale("log")
            ax.set_ylabel(f"{what} after the first interval,\nworst joint (mrad)", fontsize=8)
            if key == "max_after_mrad":
                ax.axhline(metrics["tracking_max_error_mrad"], color="grey", ls="--", lw=0.8)
            ax.set_title(f"{labels[prof]}: {what}, {metrics['trials']} runs each", fontsize=9)
            ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"{metrics['robot']}: spread over the perturbed runs (whiskers: min and max; dashed: the "
                 "tracking threshold)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def robot_figures(metrics, out):
    """The figures of :func:`setmembership.experiments.robot.run_robot`, written into ``out``.

    ``robot_tracking.png`` (the nominal run of each controller: tracking error
    norm and relative parameter error), ``robot_falsifications.png`` (median
    falsifications per interval), ``robot_boxplots.png`` (RMS and max error
    after the first interval over all runs) and, with the slowly varying
    payload, ``robot_payload.png``.

    Parameters
    ----------
    metrics : dict
        As returned by :func:`~setmembership.experiments.robot.run_robot`.
    out : str
        Directory.

    Returns
    -------
    list of str
        The files written.
    """
    robot = metrics["robot"]
    files = []
    sw = metrics.get("switch")
    if sw:
        files.append(_robot_series_figure(sw["series"], f"{robot}, nominal run: {sw['scenario']}",
                                          os.path.join(out, "robot_tracking.png")))
        files.append(_robot_falsifications_figure(
            sw["summary"], sw["interval"], f"{robot}: falsifications per interval ({sw['scenario']})",
            os.path.join(out, "robot_falsifications.png")))
    files.append(_robot_boxplots(metrics, os.path.join(out, "robot_boxplots.png")))
    pay = metrics.get("ramp")
    if pay:
        files.append(_robot_series_figure(pay["series"], f"{robot}, nominal run: {pay['scenario']}",
                                          os.path.join(out, "robot_payload.png")))
    return files


_BAND_COLOURS = {"ellipsoid": "tab:orange", "parallelotope": "tab:green", "validated": "tab:purple",
                 "polytope": "tab:red"}


def identify_figures(result, out, max_joints=32):
    """One figure per joint: the held-out measured torque against each estimator's guaranteed band.

    The band of a recursive estimator is drawn over every held-out sample; the
    exact set's (``"polytope"``, computed on a subsample of rows) as error bars.

    Parameters
    ----------
    result : setmembership.experiments.identify.IdentificationResult
    out : str or path
        Directory (exists).
    max_joints : int
        Figures for the first this many joints at most.

    Returns
    -------
    list of str
        File names written (``joint<j>.png``).
    """
    plt = _plt()
    test = result.test
    d = test.n_dof
    files = []
    for j in range(min(d, int(max_joints))):
        fig, ax = plt.subplots(figsize=(8, 3.6))
        t = test.t
        ax.plot(t, test.y[j::d], color="black", lw=0.8, label="measured (filtered)", zorder=5)
        order = sorted(result.predictions.items(), key=lambda kv: -float(np.median(kv[1].width)))  # widest first
        for k, (name, p) in enumerate(order):
            mask = p.rows % d == j
            if not mask.any():
                continue
            tt = t[p.rows[mask] // d]
            lo = p.lower[mask] - p.bound[mask]
            hi = p.upper[mask] + p.bound[mask]
            colour = _BAND_COLOURS.get(name, None)
            if name == "polytope":
                mid = 0.5 * (lo + hi)
                ax.errorbar(tt, mid, yerr=0.5 * (hi - lo), fmt="none", ecolor=colour, elinewidth=1.2, capsize=2,
                            label="exact set", zorder=6)
            else:  # outlines (dashed for the later ones: the validated estimator's band is its ellipsoid's)
                ax.fill_between(tt, lo, hi, color=colour, alpha=0.12, lw=0)
                style = "-" if k == 0 else (0, (4, 2 + k))
                ax.plot(tt, lo, color=colour, lw=0.9, ls=style, label=name)
                ax.plot(tt, hi, color=colour, lw=0.9, ls=style)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"tau{j + 1} (N m)")
        ax.set_title(f"joint {j + 1}: held-out torque and guaranteed bands (bound {result.margin:g} s*)")
        ax.legend(loc="upper right", fontsize=7, ncol=3)
        fig.tight_layout()
        files.append(_save(fig, os.path.join(out, f"joint{j + 1}.png")))
    return files
