"""The incremental LP (setmembership.lp) against cold HiGHS solves on the same rows, in one run.

    python benchmarks/lp_incremental.py [--samples 1000] [--highs-resolves 25] [--highs-big 10]

1. UR5 replay (36 parameters): the strips of the LP controller's closed loop (the
   library's UR5 from its URDF, ``robot_scenario``, by default without a load switch
   within the 1 s, so that the estimator keeps all 6000 strips, 12 072 half-spaces),
   added sample by sample; at each falsification of the current Chebyshev centre the
   centre is solved again, warm, and (on an evenly spaced subset of the re-solves, and
   of those above 6000 rows) cold by HiGHS over the same rows.
   Per re-solve median and 99th percentile, and the radius difference, relative,
   next to the certificate's tolerance.
2. The exact interval hull (72 LPs) after the replay: PolytopeEstimator.interval_hull
   (incremental) against 72 cold HiGHS solves.
3. predict_interval of the all-strips polytope at 10k strips x 64 parameters per row
   (a random 64-parameter linear model).

4. The closed loops (``robot_scenario``, ``robot_controllers``): the LP and validated
   controllers on the UR5 (1 s) and the Panda (0.6 s), real-time factor = measured
   compute (centre computations plus feeding the strips) / simulated time, after a
   short warm-up run of each (compilation and cache loading out of the timing).

Targets: re-solve >= 100x faster than cold HiGHS (median); hull >= 20x;
predict_interval <= 50 ms per row; real-time factor <= 1.
"""

import argparse
import time

import numpy as np


def ur5_strips(n_samples, interval=None):
    from setmembership.plants.urdf import URDFArm
    from setmembership.experiments.robot import robot_controllers, robot_scenario
    from setmembership.simulate import simulate

    arm = URDFArm.from_example("ur5")
    t_final = n_samples * 1e-3
    # no load switch within the horizon by default: the estimator keeps every strip (up to 12k half-spaces)
    sc = robot_scenario(arm, t_final=t_final, interval=2 * t_final if interval is None else interval)
    ctrl = robot_controllers(arm, sc)["lp"]
    t0 = time.perf_counter()
    res = simulate(sc, ctrl)
    wall = time.perf_counter() - t0
    est = ctrl.estimator
    phi, lo, hi = est.strips
    return arm, est, phi, lo, hi, wall, res


def highs_cheb(An, bn):
    from scipy.optimize import linprog

    n = An.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    t = time.perf_counter()
    r = linprog(c, A_ub=np.hstack([An, np.ones((An.shape[0], 1))]), b_ub=bn, bounds=[(None, None)] * (n + 1),
                method="highs", options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    return time.perf_counter() - t, r


def replay(est, phi, lo, hi):
    from setmembership.lp.halfspaces import HalfspaceLP

    n = phi.shape[1]
    L, U = est._prior_lower, est._prior_upper
    H = HalfspaceLP(n)
    H.add(est._prior_A / np.linalg.norm(est._prior_A, axis=1)[:, None],
          est._prior_b / np.linalg.norm(est._prior_A, axis=1))
    nr = np.linalg.norm(phi, axis=1)
    x = None
    ours, sizes, radii = [], [], []
    for k in range(phi.shape[0]):
        rows = []
        rhs = []
        if np.isfinite(hi[k]):
            rows.append(phi[k] / nr[k])
            rhs.append(hi[k] / nr[k])
        if np.isfinite(lo[k]):
            rows.append(-phi[k] / nr[k])
            rhs.append(-lo[k] / nr[k])
        H.add(np.array(rows), np.array(rhs))
        if x is not None and lo[k] <= phi[k] @ x <= hi[k]:
            continue
        t = time.perf_counter()
        out = H.chebyshev(L, U)
        ours.append(time.perf_counter() - t)
        assert out is not None, "not certified"
        x, r, sol = out
        sizes.append(H.m)
        radii.append(r)
    return H, np.array(ours), np.array(sizes), np.array(radii)


def closed_loops(runs):
    """``[(robot, controller, t_final, real-time factor, falsifications, HiGHS fallbacks)]``."""
    from setmembership.plants.urdf import URDFArm
    from setmembership.experiments.robot import _run_metrics, robot_controllers, robot_scenario
    from setmembership.simulate import simulate

    out = []
    for robot, t_final in runs:
        arm = URDFArm.from_example(robot)
        for name in ("lp", "validated"):
            for t in (0.52, t_final):  # warm-up (past the load switch at 0.5 s), then the measurement
                sc = robot_scenario(arm, t_final=t)
                ctrl = robot_controllers(arm, sc)[name]
                res = simulate(sc, ctrl)
            m = _run_metrics(name, res, ctrl, 0.5, False)
            est = ctrl.estimator
            pe = getattr(est, "polytope_estimator", est)
            out.append((robot, name, t_final, m["real_time_factor"], m["falsifications"], pe.n_lp_fallbacks))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--interval", type=float, default=None,
                    help="load switch interval (s) of the replayed loop (default: none within the horizon)")
    ap.add_argument("--highs-resolves", type=int, default=25)
    ap.add_argument("--highs-big", type=int, default=10, help="cold HiGHS solves among the re-solves above 6000 rows")
    ap.add_argument("--predict-strips", type=int, default=10000)
    ap.add_argument("--predict-rows", type=int, default=10)
    ap.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop real-time factors")
    args = ap.parse_args(argv)
    from setmembership import config

    rows = []
    arm, est, phi, lo, hi, wall, res = ur5_strips(args.samples, args.interval)
    print(f"UR5 LP closed loop, {args.samples} samples: {wall:.2f} s wall ({wall / (args.samples * 1e-3):.2f} x real "
          f"time), {res.falsification_times.size} falsifications, {est.n_strips} stored strips, "
          f"{est.n_lp_fallbacks} HiGHS fallbacks")
    # warm-up compile, then the replay
    replay(est, phi[:20], lo[:20], hi[:20])
    H, ours, sizes, radii = replay(est, phi, lo, hi)
    print(f"replay: {ours.size} re-solves, rows {sizes.min()}..{sizes.max()}")
    # cold HiGHS on an evenly spaced subset of the re-solves (rebuild the rows of that moment)
    pick = np.linspace(0, ours.size - 1, min(args.highs_resolves, ours.size)).astype(int)
    bigs = np.flatnonzero(sizes > 6000)  # and some of the re-solves above 6000 rows, evenly spaced
    if bigs.size:
        pick = np.r_[pick, bigs[np.linspace(0, bigs.size - 1, min(args.highs_big, bigs.size)).astype(int)]]
    pick = np.unique(pick)
    An_all, bn_all = H.rows
    t_highs, rel = [], []
    for i in pick:
        m = sizes[i]
        th, r = highs_cheb(An_all[:m], bn_all[:m])
        t_highs.append(th)
        rel.append(abs(r.x[-1] - radii[i]) / abs(r.x[-1]))
    t_highs = np.array(t_highs)
    big = sizes[pick] > 6000
    rows.append(("re-solve, ours (all re-solves)", np.median(ours) * 1e3, np.percentile(ours, 99) * 1e3, ""))
    rows.append(("re-solve, ours (the HiGHS subset)", np.median(ours[pick]) * 1e3, np.percentile(ours[pick], 99) * 1e3,
                 ""))
    rows.append(("re-solve, cold HiGHS (subset)", np.median(t_highs) * 1e3, np.percentile(t_highs, 99) * 1e3,
                 f"{np.median(t_highs) / np.median(ours):.0f}x (target >= 100x)"))
    if big.any():
        allbig = sizes > 6000
        rows.append((f"  above 6000 rows, ours ({int(allbig.sum())} re-solves)", np.median(ours[allbig]) * 1e3,
                     np.percentile(ours[allbig], 99) * 1e3, ""))
        rows.append((f"  above 6000 rows, cold HiGHS ({int(big.sum())} of the subset)", np.median(t_highs[big]) * 1e3,
                     np.percentile(t_highs[big], 99) * 1e3,
                     f"{np.median(t_highs[big]) / np.median(ours[pick][big]):.0f}x (same re-solves)"))
    print(f"radius |ours - HiGHS| / HiGHS: max {max(rel):.2e} (certificate tolerance "
          f"{config.LP_PRIMAL_RTOL:g} relative)")
    # exact hull after the replay, through the estimator
    from setmembership import Box, PolytopeEstimator

    pe = PolytopeEstimator(Box(est._prior_lower, est._prior_upper), on_inconsistent="status")
    pe.update_batch(phi, 0.5 * (lo + hi), 0.5 * (hi - lo))
    pe.chebyshev_center()
    t = time.perf_counter()
    hl, hu = pe.interval_hull()
    t_hull = time.perf_counter() - t
    An, bn = pe._halfspaces(normalise=True)
    from setmembership.lp.highs import support_lp

    n = An.shape[1]
    t = time.perf_counter()
    ref = np.empty((2, n))
    for j in range(n):
        for s, sign in enumerate((1.0, -1.0)):
            e = np.zeros(n)
            e[j] = sign
            ref[s, j] = sign * support_lp(e, An, bn, 1e-9).value
    t_hull_h = time.perf_counter() - t
    width_err = float(np.max(np.abs(np.r_[hu - ref[0], hl - ref[1]]) / (1 + np.abs(ref[0] - ref[1]).max())))
    rows.append((f"interval_hull n={n}, {An.shape[0]} rows: ours", t_hull * 1e3, np.nan, ""))
    rows.append(("interval_hull: 72 cold HiGHS", t_hull_h * 1e3, np.nan, f"{t_hull_h / t_hull:.0f}x (target >= 20x)"))
    print(f"hull: largest |ours - HiGHS| / (1 + width) = {width_err:.2e}; fallbacks {pe.n_lp_fallbacks}")
    # predict_interval at 10k strips x 64 parameters
    rng = np.random.default_rng(0)
    n = 64
    theta = rng.normal(size=n)
    P = rng.normal(size=(args.predict_strips, n))
    y = P @ theta + rng.uniform(-1, 1, size=args.predict_strips)
    pe = PolytopeEstimator(Box(-10 * np.ones(n), 10 * np.ones(n)), on_inconsistent="status")
    pe.update_batch(P, y, 1.0)
    Q = rng.normal(size=(args.predict_rows + 1, n))
    pe.predict_interval(Q[0])  # builds the LP rows (once) and compiles
    t = time.perf_counter()
    plo, phi_ = pe.predict_interval(Q[1:])
    t_pred = (time.perf_counter() - t) / args.predict_rows
    An, bn = pe._halfspaces(normalise=True)
    t = time.perf_counter()
    up_h = support_lp(Q[1], An, bn, 1e-9).value
    t_pred_h = time.perf_counter() - t
    rows.append((f"predict_interval, {pe.n_constraints} rows x {n}: ours per row", t_pred * 1e3, np.nan,
                 "target <= 50 ms"))
    rows.append(("predict_interval: one cold HiGHS bound (of 2 per row)", t_pred_h * 1e3, np.nan,
                 f"{2 * t_pred_h / t_pred:.0f}x"))
    print(f"predict: ours {phi_[0]:.9g} vs HiGHS {up_h:.9g}; fallbacks {pe.n_lp_fallbacks}; "
          f"row store {pe._lp.lp.nbytes / 1e6:.1f} MB")
    print()
    print(f"{'measure':58s} {'median ms':>11s} {'p99 ms':>9s}  note")
    for name, a, b, note in rows:
        bs = "" if np.isnan(b) else f"{b:9.2f}"
        print(f"{name:58s} {a:11.2f} {bs:>9s}  {note}")
    if not args.no_closed_loop:
        print()
        print(f"{'closed loop':32s} {'real-time factor':>17s} {'falsifications':>15s} {'HiGHS fallbacks':>16s}"
              "  (target: factor <= 1)")
        for robot, name, t_final, rtf, nf, nfb in closed_loops([("ur5", 1.0), ("panda", 0.6)]):
            print(f"{robot + ' ' + name + f' {t_final:g} s':32s} {rtf:17.2f} {nf:15d} {nfb:16d}")


if __name__ == "__main__":
    main()
