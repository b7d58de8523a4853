#!/usr/bin/env python
"""Benchmarks of setmembership, every comparison measured side by side in one run.

Usage::

    python benchmarks/run.py              # full sizes (a few minutes)
    python benchmarks/run.py --smoke      # tiny sizes, a smoke test for CI
    python benchmarks/run.py --json out.json

Prints one table (markdown) and writes the numbers as JSON (default
``benchmarks/results.json``; with ``--smoke`` a file in the temporary directory).
Standard-library timers only (``time.perf_counter``); every timing is the best
of several repetitions. The process uses a fresh, private numba cache
(``NUMBA_CACHE_DIR``), so that the compiled code is the code of this checkout;
the start-up rows run fresh interpreters with their own caches.

Sections:

1. the ellipsoid update per strip in a numba batch (``ud_update_rows``, the
   factored shape) for n = 2, 4, 10, 40, 100, and the fitted growth exponent in n;
   and the library's kernel against a plain textbook Fogel-Huang kernel (no
   tightening, no rounding guards, the shape P itself; written below as the
   reference), the two timed interleaved on several data sets of cutting strips;
2. one arm sample (2 strips, n = 4) through the public ``EllipsoidEstimator.update``,
   through filterpy's ``KalmanFilter`` predict + update and through a plain-numpy
   implementation of the same ellipsoid update;
3. the LP (Chebyshev) centre of the exact polytope at 100, 1000, 5000 stored
   samples against one ellipsoid update, without and with the ellipsoid pre-filter
   (``PolytopeEstimator.prune(ellipsoid=...)``);
4. the closed loop: the 5 s paper scenario with the ellipsoid, the LP and Slotine-Li;
5. start-up: import and first update in a fresh process, empty and warm numba cache;
6. memory: the ellipsoid estimator against the polytope, with and without pruning;
7. exact sets: the ellipsoid, the parallelotope and the recursive exact polytope on
   the same random strips for n = 2, 4, 6, 8 (cost per strip, interval widths and
   volumes against the exact set, vertices and facets over time, where the
   complexity cap takes over), and the Chebyshev centre over the recursive
   polytope's facets against the all-strips LP;
8. the paper's 5 s closed loop (unfalsified control, Chebyshev centres, ideal and
   20 Hz actuator): the estimator's compute with the recursive exact polytope
   against the all-strips LP, the falsifications per interval of both runs.

``--section 8`` (repeatable) runs only the sections named; with ``--write-docs``
it then writes only those sections' tables (``docs/_generated/benchmark_section<N>.md``).
"""

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import warnings

# a fresh numba cache for this process, before numba is imported
_CACHE_DIR = tempfile.mkdtemp(prefix="sm-bench-numba-")
os.environ["NUMBA_CACHE_DIR"] = _CACHE_DIR

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import numba  # noqa: E402

import setmembership as sm  # noqa: E402
from setmembership import kernels  # noqa: E402
from setmembership.control import (ComputedTorqueController, SlotineLiController,  # noqa: E402
                                   UnfalsifiedController, physical_prior)
from setmembership.plants.two_link import TwoLinkArm  # noqa: E402
from setmembership.simulate import Scenario, paper_scenario, simulate  # noqa: E402

DBAR = np.array([2.0, 4.0])
ROWS = []     # (section, name, value, unit, note)
TARGETS = []  # (target, measured, met)


def row(section, name, value, unit, note=""):
    ROWS.append({"section": section, "name": name, "value": value, "unit": unit, "note": note})
    return value


def target(text, measured, met):
    TARGETS.append({"target": text, "measured": measured, "met": bool(met)})


def best_time(fn, number, repeat):
    """Best wall time of ``fn()`` per call over ``repeat`` runs of ``number`` calls."""
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def machine():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        cpu = platform.processor() or "unknown"
    import scipy
    try:
        import filterpy
        fp = filterpy.__version__
    except ImportError:
        fp = None
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numba": numba.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "filterpy": fp,
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE")}


# ---------------------------------------------------------------------------
# data: samples of the two-link arm under a fixed computed-torque controller
# ---------------------------------------------------------------------------


def arm_samples(n_samples):
    """``(Phi (N, 2, 4), y (N, 2))`` from a closed loop with the light load (consistent data)."""
    sc = Scenario(t_final=n_samples * 1e-3, thetas=[TwoLinkArm.LIGHT_LOAD], reset_on_switch=False)
    res = simulate(sc, ComputedTorqueController(TwoLinkArm.LIGHT_LOAD))
    arm = TwoLinkArm()
    Phi = np.array([arm.regressor(q, qd, qdd) for q, qd, qdd in zip(res.q, res.qd, res.qdd)])
    return Phi, np.ascontiguousarray(res.u_applied)


# ---------------------------------------------------------------------------
# 1. batch kernel
# ---------------------------------------------------------------------------


def bench_batch(ns, n_strips, repeat):
    sec = "1 batch kernel"
    rng = np.random.default_rng(1)
    out = {}
    for n in ns:
        N = max(200, n_strips // max(1, n // 10))
        theta = rng.uniform(-5, 5, n)
        Phi = rng.normal(size=(N, n))
        y = Phi @ theta + rng.uniform(-1.0, 1.0, N)
        b = np.ones(N)
        est = sm.EllipsoidEstimator.from_box(-10 * np.ones(n), 10 * np.ones(n), on_inconsistent="status")
        c0, P0, a0, work = est.center, est.ud, np.ones(1), kernels.workspace(n)
        st = np.empty(N, dtype=np.int8)
        args = [None]

        def setup():
            args[0] = (c0.copy(), P0.copy(), a0.copy())

        def run():
            c, P, a = args[0]
            kernels.ud_update_rows(c, P, a, Phi, y, b, kernels.MIN_VOLUME, True, config_inflation(),
                                   False, False, st, work)

        setup()
        run()  # compile / load
        best = math.inf
        for _ in range(repeat):
            setup()
            t0 = time.perf_counter()
            run()
            best = min(best, time.perf_counter() - t0)
        ns_strip = best / N * 1e9
        frac = float((st == kernels.UPDATED).mean())
        out[n] = ns_strip
        row(sec, f"ns per strip, n = {n}", round(ns_strip, 1), "ns",
            f"{N} strips from the prior, {100 * frac:.1f}% of them cut the ellipsoid")
    if len(ns) >= 2:
        x = np.log(np.array(list(out)))
        yv = np.log(np.array(list(out.values())))
        slope = float(np.polyfit(x, yv, 1)[0])
        big = [n for n in out if n >= 10]
        row(sec, "growth exponent (fit n = %s)" % ", ".join(map(str, out)), round(slope, 2), "",
            "t ~ n^p; the work is O(n^2), per-strip overhead dominates at small n")
        if len(big) >= 2:
            xb = np.log(np.array(big, dtype=float))
            yb = np.log(np.array([out[n] for n in big]))
            row(sec, "growth exponent (fit n = %s)" % ", ".join(map(str, big)),
                round(float(np.polyfit(xb, yb, 1)[0]), 2), "", "")
    # every strip cuts: blocks of 8 n strips, each block started from the prior (a user's jitted loop)
    n = 4 if 4 in ns else ns[0]
    N = n_strips
    theta = rng.uniform(-5, 5, n)
    Phi = rng.normal(size=(N, n))
    y = Phi @ theta + rng.uniform(-1.0, 1.0, N)
    b = np.ones(N)
    est = sm.EllipsoidEstimator.from_box(-10 * np.ones(n), 10 * np.ones(n))
    c0, P0 = est.center, est.ud
    st = np.empty(N, dtype=np.int8)
    c, P, a, work = c0.copy(), P0.copy(), np.ones(1), kernels.workspace(n)
    _blocks_from_prior(c0, P0, c, P, a, Phi, y, b, 8 * n, config_inflation(), work, st)
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        _blocks_from_prior(c0, P0, c, P, a, Phi, y, b, 8 * n, config_inflation(), work, st)
        best = min(best, time.perf_counter() - t0)
    frac = float((st == kernels.UPDATED).mean())
    row(sec, f"ns per strip, n = {n}, mostly cutting strips", round(best / N * 1e9, 1), "ns",
        f"jitted loop over ud_update, blocks of {8 * n} strips from the prior "
        f"(incl. the reset), {100 * frac:.0f}% cut")
    return out


def config_inflation():
    return sm.config.SAFETY_INFLATION


@numba.njit(cache=True)
def _blocks_from_prior(c0, P0, c, P, aux, Phi, y, b, block, inflation, work, statuses):
    n = c0.shape[0]
    for start in range(0, Phi.shape[0], block):
        for i in range(n):
            c[i] = c0[i]
            for j in range(n):
                P[i, j] = P0[i, j]
        aux[0] = 1.0
        for k in range(start, min(start + block, Phi.shape[0])):
            statuses[k] = kernels.ud_update(c, P, aux, Phi[k], y[k], b[k], kernels.MIN_VOLUME, True,
                                            inflation, work)
    return 0


@numba.njit(cache=True, error_model="numpy")
def _textbook_blocks(c0, P0, c, P, Phi, y, b, block, statuses, pphi):
    """The reference: the plain Fogel-Huang min-volume update as a textbook writes it
    (the shape P itself, no strip tightening, no rounding guards, no safeguards), in the
    same loop as :func:`_blocks_from_prior`."""
    n = c0.shape[0]
    for start in range(0, Phi.shape[0], block):
        for i in range(n):
            c[i] = c0[i]
            for j in range(n):
                P[i, j] = P0[i, j]
        for k in range(start, min(start + block, Phi.shape[0])):
            phi = Phi[k]
            eps = y[k]
            for j in range(n):
                eps -= phi[j] * c[j]
            G = 0.0
            for i in range(n):
                s = 0.0
                for j in range(n):
                    s += P[i, j] * phi[j]
                pphi[i] = s
                G += phi[i] * s
            if abs(eps) > b[k] + math.sqrt(G):
                statuses[k] = 2
                continue
            b2 = b[k] * b[k]
            g = G / b2
            e = eps * eps / b2
            c0_ = n * (1.0 - e) - g
            if not c0_ < 0.0:
                statuses[k] = 1
                continue
            a2 = (n - 1) * g * g
            a1 = (2.0 * n - 1.0 - g + e) * g
            sq = math.sqrt(a1 * a1 - 4.0 * a2 * c0_)
            rho = -2.0 * c0_ / (a1 + sq) if a1 > 0.0 else (sq - a1) / (2.0 * a2)
            denom = b2 + rho * G
            kk = rho / denom
            s2 = 1.0 + rho - rho * eps * eps / denom
            for i in range(n):
                c[i] += kk * eps * pphi[i]
            for i in range(n):
                ki = kk * pphi[i]
                for j in range(i, n):
                    v = s2 * (P[i, j] - ki * pphi[j])
                    P[i, j] = v
                    P[j, i] = v
            statuses[k] = 0
    return 0


def bench_textbook(n_strips, repeat, n=4):
    """The library's kernel against the textbook kernel, timed interleaved, several data sets."""
    sec = "1 batch kernel"
    datasets = [("noise 1, bound 1", 1.0, 1.0, 0.0), ("noise 0.1, bound 0.1", 0.1, 0.1, 0.0),
                ("nearly collinear columns", 1.0, 1.0, 1e-3), ("noise 0.5, bound 1", 0.5, 1.0, 0.0)]
    worst = 0.0
    for name, noise, bound, collinear in datasets:
        rng = np.random.default_rng(len(name))
        theta = rng.uniform(-5, 5, n)
        Phi = rng.normal(size=(n_strips, n))
        if collinear:
            Phi[:, -1] = Phi[:, 0] * (1 + collinear * rng.normal(size=n_strips))
        y = Phi @ theta + rng.uniform(-noise, noise, n_strips)
        b = np.full(n_strips, bound)
        est = sm.EllipsoidEstimator.from_box(-10 * np.ones(n), 10 * np.ones(n))
        c0, ud0, P0 = est.center, est.ud, est.shape
        c, ud, P, aux = c0.copy(), ud0.copy(), P0.copy(), np.ones(1)
        st_ours, st_ref = np.empty(n_strips, np.int8), np.empty(n_strips, np.int8)
        work, pphi = kernels.workspace(n), np.empty(n)
        ours = (lambda: _blocks_from_prior(c0, ud0, c, ud, aux, Phi, y, b, 8 * n, config_inflation(), work, st_ours))
        ref = (lambda: _textbook_blocks(c0, P0, c, P, Phi, y, b, 8 * n, st_ref, pphi))
        ours()
        ref()
        t_ours = t_ref = math.inf
        for _ in range(repeat):  # interleaved: the machine's load hits both alike
            t0 = time.perf_counter()
            ref()
            t_ref = min(t_ref, time.perf_counter() - t0)
            t0 = time.perf_counter()
            ours()
            t_ours = min(t_ours, time.perf_counter() - t0)
        ratio = t_ours / t_ref
        worst = max(worst, ratio)
        row(sec, f"library / textbook kernel, {name}", round(ratio, 2), "x",
            f"{t_ours / n_strips * 1e9:.1f} vs {t_ref / n_strips * 1e9:.1f} ns per strip, n = {n}, "
            f"blocks of {8 * n} strips from the prior, {100 * float((st_ours == 0).mean()):.0f}% cut")
    row(sec, "library / textbook kernel, worst data set", round(worst, 2), "x",
        "the library's kernel keeps the factor, tightens the strip and bounds rounding")
    return worst


# ---------------------------------------------------------------------------
# 2. one arm sample: public update vs filterpy vs numpy
# ---------------------------------------------------------------------------


def numpy_min_volume_update(c, P, phi, y, gamma, inflation):
    """The min-volume Fogel-Huang update with strip tightening, in plain numpy (no rounding guard)."""
    n = c.shape[0]
    eps = y - phi @ c
    Pphi = P @ phi
    G = phi @ Pphi
    sg = math.sqrt(G)
    if abs(eps) > gamma + sg:
        return c, P, 2
    lo, hi = max(eps - gamma, -sg), min(eps + gamma, sg)
    eps, gamma = 0.5 * (hi + lo), max(0.5 * (hi - lo), sm.config.MIN_STRIP_RATIO * sg)
    g, e = G / gamma ** 2, eps ** 2 / gamma ** 2
    c0 = n * (1.0 - e) - g
    if not c0 < 0.0:
        return c, P, 1
    a2, a1 = (n - 1) * g * g, (2.0 * n - 1.0 - g + e) * g
    sq = math.sqrt(a1 * a1 - 4.0 * a2 * c0)
    rho = -2.0 * c0 / (a1 + sq) if a1 > 0.0 else (sq - a1) / (2.0 * a2)
    D = gamma ** 2 + rho * G
    s2 = 1.0 + rho - rho * eps ** 2 / D
    return c + (rho * eps / D) * Pphi, (s2 * (1.0 + inflation)) * (P - (rho / D) * np.outer(Pphi, Pphi)), 0


def bench_sample(Phi, Y, number, repeat):
    sec = "2 one arm sample"
    lower, upper = -100 * np.ones(4), 100 * np.ones(4)
    samples = [(np.ascontiguousarray(Phi[k]), np.ascontiguousarray(Y[k])) for k in range(Phi.shape[0])]
    K = len(samples)
    proto = sm.EllipsoidEstimator.from_box(lower, upper, on_inconsistent="status")
    proto.copy().update(samples[0][0], samples[0][1], DBAR)  # compile / load

    def ell_run():
        est = proto.copy()
        upd = est.update
        for phi, y in samples:
            upd(phi, y, DBAR)
        return est

    t_ell = best_time(ell_run, number, repeat) / K
    row(sec, "public EllipsoidEstimator.update (2 strips)", round(t_ell * 1e6, 3), "us",
        f"n = 4, phi (2, 4), y and bound (2,) float64 arrays; mean over {K} consecutive arm samples")
    # 1-D strip
    rows1 = [(p[i].copy(), float(y[i])) for p, y in samples for i in range(2)]

    def ell1_run():
        est = proto.copy()
        upd = est.update
        for i, (phi, y) in enumerate(rows1):
            upd(phi, y, 2.0 if i % 2 == 0 else 4.0)

    t_ell1 = best_time(ell1_run, number, repeat) / len(rows1)
    row(sec, "public EllipsoidEstimator.update (1 strip, 1-D phi)", round(t_ell1 * 1e6, 3), "us", "")

    # plain numpy, same update
    infl = sm.config.SAFETY_INFLATION

    def np_run():
        c, P = proto.center.copy(), proto.shape.copy()
        for phi, y in samples:
            for i in range(2):
                c, P, _ = numpy_min_volume_update(c, P, phi[i], y[i], DBAR[i], infl)
        return c

    t_np = best_time(np_run, number, repeat) / K
    c_np = np_run()
    c_lib = ell_run().center
    agree = float(np.abs(c_np - c_lib).max() / (1.0 + np.abs(c_lib).max()))
    row(sec, "plain-numpy ellipsoid update (2 strips)", round(t_np * 1e6, 2), "us",
        f"same min-volume update; centre after {K} samples agrees to {agree:.1e} (relative)")
    row(sec, "ratio numpy / public update", round(t_np / t_ell, 1), "x", "")

    # filterpy
    t_kf = None
    try:
        from filterpy.kalman import KalmanFilter
    except ImportError:
        row(sec, "filterpy KalmanFilter", "n/a", "", "filterpy not installed")
    else:
        R = np.diag(DBAR ** 2 / 3.0)

        def kf_run():
            kf = KalmanFilter(dim_x=4, dim_z=2)
            kf.x = 0.5 * np.ones((4, 1))
            kf.P = np.eye(4) * 1e4
            kf.F = np.eye(4)
            kf.Q = np.zeros((4, 4))
            kf.R = R
            for phi, y in samples:
                kf.predict()
                kf.update(y, H=phi)

        t_kf = best_time(kf_run, number, repeat) / K
        row(sec, "filterpy KalmanFilter predict + update (2 rows)", round(t_kf * 1e6, 2), "us",
            "dim_x = 4, dim_z = 2, H = phi per sample")
        row(sec, "ratio filterpy / public update", round(t_kf / t_ell, 1), "x", "")
    return t_ell, t_kf, t_np


# ---------------------------------------------------------------------------
# 3. LP centre vs ellipsoid update, with and without the ellipsoid pre-filter
# ---------------------------------------------------------------------------


def bench_lp(Phi, Y, sizes, t_ell, repeat):
    sec = "3 LP centre"
    box = sm.Box(-100 * np.ones(4), 100 * np.ones(4))
    results = {}
    for S in sizes:
        P2, y2, b2 = Phi[:S].reshape(-1, 4), Y[:S].reshape(-1), np.tile(DBAR, S)
        poly = sm.PolytopeEstimator(box, on_inconsistent="status")
        poly.update_batch(P2, y2, b2)
        reps = repeat if S <= 1000 else max(1, repeat // 2)
        t_lp = best_time(poly.chebyshev_center, 1, reps)
        it = poly.last_solve.get("iterations")
        rows_lp = poly.n_constraints
        row(sec, f"Chebyshev centre, {S} samples", round(t_lp * 1e3, 2), "ms",
            f"{rows_lp} half-spaces ({poly.n_strips} strips stored), 2 HiGHS LPs, {it} iterations")
        row(sec, f"ratio LP / one ellipsoid update, {S} samples", round(t_lp / t_ell), "x",
            "one update = one 2-strip sample through the public update")
        ell = sm.EllipsoidEstimator.from_box(box.lower, box.upper, on_inconsistent="status")
        ell.update_batch(P2, y2, b2)
        pruned = poly.copy()
        t0 = time.perf_counter()
        pruned.prune(ellipsoid=ell)
        t_prune = time.perf_counter() - t0
        t_lp2 = best_time(pruned.chebyshev_center, 1, reps)
        row(sec, f"with ellipsoid pre-filter, {S} samples", round(t_lp2 * 1e3, 2), "ms",
            f"{pruned.n_constraints} of {rows_lp} half-spaces kept; prune took {t_prune * 1e3:.2f} ms")
        results[S] = (t_lp, t_lp2)
        if S == sizes[0]:
            exact = pruned.copy()
            t0 = time.perf_counter()
            exact.prune(exact=True)
            t_exact = time.perf_counter() - t0
            t_lp3 = best_time(exact.chebyshev_center, 1, reps)
            row(sec, f"after exact pruning (one LP per half-space), {S} samples", round(t_lp3 * 1e3, 2), "ms",
                f"{exact.n_constraints} of {rows_lp} half-spaces kept; prune took {t_exact:.2f} s")
    return results


# ---------------------------------------------------------------------------
# 4. closed loop
# ---------------------------------------------------------------------------


def bench_closed_loop(t_final, repeat):
    sec = "4 closed loop"
    sc = paper_scenario(t_final=t_final)
    box = sm.Box(*physical_prior())
    out = {}
    makers = {
        "ellipsoid": lambda: UnfalsifiedController(
            sm.EllipsoidEstimator.from_box(*physical_prior(), on_inconsistent="status")),
        "LP (polytope)": lambda: UnfalsifiedController(sm.PolytopeEstimator(box, on_inconsistent="status")),
        "Slotine-Li": lambda: SlotineLiController(),
    }
    for name, make in makers.items():
        ctl = make()
        simulate(Scenario(t_final=0.01), ctl)  # warm-up (compile / load)
        reps = repeat if name != "LP (polytope)" else 1
        best, res = math.inf, None
        for _ in range(reps):
            t0 = time.perf_counter()
            res = simulate(sc, ctl)
            best = min(best, time.perf_counter() - t0)
        extra = ""
        if name != "Slotine-Li":
            extra = f"; {len(res.falsification_times)} falsifications"
        row(sec, f"{t_final:g} s paper scenario, {name}", round(best, 4), "s",
            f"{res.n_samples} samples, {res.n_samples / best:,.0f} samples/s, stable={res.stable}{extra}")
        out[name] = best
    return out


# ---------------------------------------------------------------------------
# 5. start-up
# ---------------------------------------------------------------------------

_STARTUP = r"""
import time
t0 = time.perf_counter()
import numpy as np
import setmembership as sm
t1 = time.perf_counter()
est = sm.EllipsoidEstimator.from_box(-100 * np.ones(4), 100 * np.ones(4))
est.update(np.array([[1.0, 0.5, 0.2, 0.1], [0.0, 1.0, 0.3, 0.2]]), np.array([1.0, 2.0]), np.array([2.0, 4.0]))
t2 = time.perf_counter()
import sys
heavy = [m for m in ("scipy.optimize", "filterpy", "matplotlib") if m in sys.modules]
print(t1 - t0, t2 - t1, ",".join(heavy))
"""


def _fresh_process(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _STARTUP], env=env, cwd=ROOT, capture_output=True,
                         text=True, check=True)
    wall = time.perf_counter() - t0
    t_imp, t_first, heavy = (out.stdout.split() + [""])[:3]
    return wall, float(t_imp), float(t_first), heavy


def bench_startup(warm_repeats, cold=True):
    sec = "5 start-up"
    if not cold:  # smoke: only the warm case, in this process's cache (already holds the kernels)
        wall, t_imp, t_first, heavy = _fresh_process(_CACHE_DIR)
        row(sec, "warm cache: import + first update", round(t_imp + t_first, 3), "s",
            f"import {t_imp:.3f} s, first update {t_first:.3f} s; process wall {wall:.2f} s")
        return t_imp + t_first
    cache = tempfile.mkdtemp(prefix="sm-bench-startup-")
    try:
        wall, t_imp, t_first, heavy = _fresh_process(cache)
        row(sec, "empty cache: import + first update", round(t_imp + t_first, 3), "s",
            f"import {t_imp:.3f} s, first update {t_first:.3f} s (compiles); process wall {wall:.2f} s")
        best = None
        for _ in range(warm_repeats):
            r = _fresh_process(cache)
            if best is None or r[1] + r[2] < best[1] + best[2]:
                best = r
        wall, t_imp, t_first, heavy = best
        row(sec, "warm cache: import + first update", round(t_imp + t_first, 3), "s",
            f"import {t_imp:.3f} s, first update {t_first:.3f} s; process wall {wall:.2f} s; "
            f"imported eagerly: {heavy or 'none of scipy.optimize/filterpy/matplotlib'}")
        return t_imp + t_first
    finally:
        shutil.rmtree(cache, ignore_errors=True)


# ---------------------------------------------------------------------------
# 6. memory
# ---------------------------------------------------------------------------


def _ell_bytes(est):
    return sum(v.nbytes for v in vars(est).values() if isinstance(v, np.ndarray))


def _poly_bytes(poly):
    return sum(v.nbytes for v in vars(poly).values() if isinstance(v, np.ndarray))


def bench_memory(Phi, Y, checkpoints, chunk):
    import tracemalloc
    sec = "6 memory"
    box = sm.Box(-100 * np.ones(4), 100 * np.ones(4))
    est = sm.EllipsoidEstimator.from_box(box.lower, box.upper, on_inconsistent="status")
    poly = sm.PolytopeEstimator(box, on_inconsistent="status")
    pruned = sm.PolytopeEstimator(box, on_inconsistent="status")
    est.update(Phi[0], Y[0], DBAR)
    est.reset()
    ell_sizes, poly_sizes, pruned_sizes, pruned_rows, poly_rows = [], [], [], [], []
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    k = 0
    for S in checkpoints:
        for j in range(k, S):
            est.update(Phi[j], Y[j], DBAR)
        k = S
        ell_sizes.append(_ell_bytes(est))
    ell_growth = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    k = 0
    max_rows = 0
    for S in checkpoints:
        P2, y2 = Phi[k:S].reshape(-1, 4), Y[k:S].reshape(-1)
        poly.update_batch(P2, y2, np.tile(DBAR, S - k))
        for a in range(k, S, chunk):
            e = min(S, a + chunk)
            pruned.update_batch(Phi[a:e].reshape(-1, 4), Y[a:e].reshape(-1), np.tile(DBAR, e - a))
            est2 = _ellipsoid_on(Phi[:e], Y[:e], box)
            pruned.prune(ellipsoid=est2)
            max_rows = max(max_rows, pruned.n_constraints)
        k = S
        poly_sizes.append(_poly_bytes(poly))
        poly_rows.append(poly.n_constraints)
        pruned_sizes.append(_poly_bytes(pruned))
        pruned_rows.append(pruned.n_constraints)
    cps = ", ".join(map(str, checkpoints))
    row(sec, f"ellipsoid estimator arrays after {cps} samples", " / ".join(map(str, ell_sizes)), "bytes",
        f"tracemalloc: {ell_growth} bytes net growth over {checkpoints[-1]} updates")
    row(sec, f"polytope arrays after {cps} samples", " / ".join(map(str, poly_sizes)), "bytes",
        "half-spaces: " + " / ".join(map(str, poly_rows)))
    row(sec, f"polytope pruned by the ellipsoid every {chunk} samples", " / ".join(map(str, pruned_sizes)),
        "bytes", "half-spaces: " + " / ".join(map(str, pruned_rows)) + f" (max {max_rows})")
    return ell_sizes, poly_sizes, pruned_sizes


_ELL_CACHE = {}


def _ellipsoid_on(Phi, Y, box):
    """The ellipsoid estimator fed the first ``len(Phi)`` samples (incrementally, cached)."""
    est, k = _ELL_CACHE.get("est", (None, 0))
    if est is None or k > len(Phi):
        est, k = sm.EllipsoidEstimator.from_box(box.lower, box.upper, on_inconsistent="status"), 0
    if len(Phi) > k:
        est.update_batch(Phi[k:].reshape(-1, 4), Y[k:].reshape(-1), np.tile(DBAR, len(Phi) - k))
    _ELL_CACHE["est"] = (est, len(Phi))
    return est


# ---------------------------------------------------------------------------
# 7. exact sets: recursive exact polytope and parallelotope against the ellipsoid
# ---------------------------------------------------------------------------


def _random_strips(n, N, seed):
    """Random strips (``Phi`` normal, ``theta`` in [-1, 1], uniform noise |v| <= 0.1), prior box [-10, 10]^n."""
    rng = np.random.default_rng([7, n, seed])
    theta = rng.uniform(-1.0, 1.0, n)
    Phi = rng.normal(size=(N, n))
    y = Phi @ theta + rng.uniform(-0.1, 0.1, N)
    return theta, Phi, y


def bench_exact_sets(cases, checkpoints, repeat):
    """Ellipsoid, parallelotope and recursive exact polytope on the same random strips, per n.

    ``cases`` maps n to the number of strips. Per strip: the best of ``repeat``
    batch runs from the prior (the exact polytope's run includes every cut).
    Widths: interval-hull widths against the exact polytope's, mean over the
    parameters, at the end of the record. The exact polytope's vertices and facets
    are sampled at ``checkpoints`` (when reached).
    """
    sec = "7 exact sets"
    out = {}
    for n, N in cases.items():
        theta, Phi, y = _random_strips(n, N, 0)
        lo, hi = -10.0 * np.ones(n), 10.0 * np.ones(n)
        # warm-up (compilation) on a few strips
        for cls in (sm.EllipsoidEstimator, sm.ParallelotopeEstimator, sm.ExactPolytopeEstimator):
            cls.from_box(lo, hi, on_inconsistent="status").update_batch(Phi[:20], y[:20], 0.1)
        times, ests = {}, {}
        reps = repeat if n <= 6 else 1
        for name, cls in (("ellipsoid", sm.EllipsoidEstimator), ("parallelotope", sm.ParallelotopeEstimator),
                          ("exact", sm.ExactPolytopeEstimator)):
            best = math.inf
            for _ in range(reps):
                est = cls.from_box(lo, hi, on_inconsistent="status")
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # the cap's notice: read from .fallback
                    t0 = time.perf_counter()
                    codes = est.update_batch(Phi, y, 0.1)
                    best = min(best, time.perf_counter() - t0)
            times[name], ests[name] = best / N, est
            if name == "exact":
                cut = float((codes == sm.Status.UPDATED).mean())
        ex = ests["exact"]
        el, eu = ex.interval_hull()
        w = eu - el
        ratio = {k: float(np.mean((ests[k].interval_hull()[1] - ests[k].interval_hull()[0]) / w))
                 for k in ("ellipsoid", "parallelotope")}
        lv = {k: ests[k].log_volume() for k in ("ellipsoid", "parallelotope")}
        lvx = ex.log_volume() if ex.is_exact and n <= 8 else float("nan")
        fb = ex.fallback
        note = (f"{100 * cut:.1f} % of strips cut" if fb is None else
                f"cap: fell back to the parallelotope at strip {fb['at_strip']} ({fb['n_vertices']} vertices)")
        row(sec, f"n = {n}, {N} strips: per strip, ellipsoid / parallelotope / exact polytope",
            f"{times['ellipsoid'] * 1e9:.0f} / {times['parallelotope'] * 1e9:.0f} / {times['exact'] * 1e9:.0f}",
            "ns", f"batch, best of {reps}; {note}")
        row(sec, f"n = {n}, {N} strips: exact polytope per strip / ellipsoid per strip",
            round(times["exact"] / times["ellipsoid"], 1), "x")
        row(sec, f"n = {n}, {N} strips: interval width / exact, ellipsoid / parallelotope",
            f"{ratio['ellipsoid']:.1f} / {ratio['parallelotope']:.1f}", "x",
            "mean over the parameters" + ("" if ex.is_exact else " (against the fallen-back bound)"))
        if np.isfinite(lvx):
            row(sec, f"n = {n}, {N} strips: volume / exact, ellipsoid / parallelotope",
                f"{math.exp(lv['ellipsoid'] - lvx):.3g} / {math.exp(lv['parallelotope'] - lvx):.3g}", "x")
        # vertices and facets over time (a separate run, sampled at the checkpoints)
        track = sm.ExactPolytopeEstimator.from_box(lo, hi, on_inconsistent="status")
        done, seen, vmax = 0, [], 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            for cp in [c for c in checkpoints if c <= N] + ([N] if N not in checkpoints else []):
                for a in range(done, cp, 50):
                    track.update_batch(Phi[a:min(cp, a + 50)], y[a:min(cp, a + 50)], 0.1)
                    if track.is_exact:
                        vmax = max(vmax, track.n_vertices)
                done = cp
                seen.append(f"{cp}: {track.n_vertices}/{track.n_facets}" if track.is_exact else f"{cp}: fallback")
        row(sec, f"n = {n}: vertices/facets after k strips", "; ".join(seen), "count",
            f"most vertices seen (every 50 strips): {vmax}; {ex.nbytes} bytes of arrays at the end")
        out[n] = {"times": times, "ratio": ratio, "exact": ex}
    if 4 in out:
        r = out[4]["times"]["exact"] / out[4]["times"]["ellipsoid"]
        N4 = cases[4]
        full = N4 >= 5000  # the targets are stated for 5000 strips (fewer strips: more of them cut)
        if full:
            target(f"exact polytope per strip <= 5x the ellipsoid's (batch, n = 4, {N4} strips)", f"{r:.1f}x",
                   r <= 5)
        ex = out[4]["exact"]
        ex.chebyshev_center()
        t_c = best_time(ex.chebyshev_center, 1, 5)
        theta, Phi, y = _random_strips(4, N4, 0)
        poly = sm.PolytopeEstimator(sm.Box(-10.0 * np.ones(4), 10.0 * np.ones(4)), on_inconsistent="status")
        poly.update_batch(Phi, y, 0.1)
        t_lp = best_time(poly.chebyshev_center, 1, 2)
        row(sec, f"n = 4, {N4} strips: Chebyshev centre, recursive polytope / all-strips LP",
            f"{t_c * 1e3:.2f} / {t_lp * 1e3:.1f}", "ms",
            f"{ex.n_facets} facets / {poly.n_constraints} half-spaces; "
            f"arrays {ex.nbytes} / {_poly_bytes(poly)} bytes")
        if full:
            target(f"Chebyshev centre of the recursive polytope at {N4} strips <= 3 ms (n = 4)",
                   f"{t_c * 1e3:.2f} ms", t_c <= 3e-3)
    return out


# ---------------------------------------------------------------------------
# 8. the paper's closed loop with the exact recursive polytope
# ---------------------------------------------------------------------------


def _cpu_timed(cls):
    """``cls`` with the processor time of its ``update``/``update_batch``/``chebyshev_center`` summed in ``cpu_s``.

    Processor time (``time.process_time``) is what the estimator itself costs
    on a machine shared with other jobs, where the wall time the controller
    records also holds the waits for a core.
    """
    class CpuTimed(cls):
        cpu_s = 0.0

        def update(self, *args, **kwargs):
            t0 = time.process_time()
            try:
                return super().update(*args, **kwargs)
            finally:
                self.cpu_s += time.process_time() - t0

        def update_batch(self, *args, **kwargs):
            t0 = time.process_time()
            try:
                return super().update_batch(*args, **kwargs)
            finally:
                self.cpu_s += time.process_time() - t0

        def chebyshev_center(self, *args, **kwargs):
            t0 = time.process_time()
            try:
                return super().chebyshev_center(*args, **kwargs)
            finally:
                self.cpu_s += time.process_time() - t0

    CpuTimed.__name__ = cls.__name__
    return CpuTimed


def _loop_run(make, sc):
    """One closed-loop run: the result, the estimator's compute (strips fed + centres, wall) and the estimator."""
    est = make()
    res = simulate(sc, UnfalsifiedController(est))
    cc = res.centre_costs
    compute = float(np.nansum(cc["feed_wall_s"]) + np.nansum(cc["wall_s"]))
    return res, compute, est


def bench_exact_loop(t_final, repeat):
    """The paper's loop (unfalsified control, Chebyshev centres): exact recursive polytope vs all-strips LP.

    For the ideal actuator and the 20 Hz one: the estimator's compute in the run
    (the wall time of feeding the strips plus that of the centres, as recorded by
    the controller), best of ``repeat`` runs for the exact polytope, one run for
    the LP, interleaved in this process; falsification counts per 0.5 s interval
    (between load switches) and the tracking error of the two runs compared.
    """
    from setmembership.lp import centre as _centre_lp

    sec = "8 paper loop, exact polytope"
    lo, up = physical_prior()
    exact_cls, lp_cls = _cpu_timed(sm.ExactPolytopeEstimator), _cpu_timed(sm.PolytopeEstimator)
    makers = {
        "exact": lambda: exact_cls.from_box(lo, up, on_inconsistent="status"),
        "lp": lambda: lp_cls(sm.Box(lo, up), on_inconsistent="status"),
    }
    out = {}
    for hz in (None, 20):
        label = "ideal actuator" if hz is None else f"{hz} Hz actuator"
        sc = paper_scenario(actuator_hz=hz, torque_data="applied", t_final=t_final)
        for make in makers.values():  # warm-up (compilation)
            _loop_run(make, paper_scenario(actuator_hz=hz, torque_data="applied", t_final=min(0.2, t_final)))
        best, res_x, est_x = math.inf, None, None
        before = dict(_centre_lp.counters)
        for _ in range(repeat):
            res, compute, est = _loop_run(makers["exact"], sc)
            if compute < best:
                best, res_x, est_x = compute, res, est
        n_small = _centre_lp.counters["certified"] - before["certified"]
        n_highs = _centre_lp.counters["highs"] - before["highs"]
        res_l, compute_l, est_l = _loop_run(makers["lp"], sc)
        edges = 0.5 * np.arange(0, int(math.ceil(t_final / 0.5)) + 1)
        fx = np.histogram(res_x.falsification_times, edges)[0]
        fl = np.histogram(res_l.falsification_times, edges)[0]
        same = bool(np.array_equal(fx, fl))
        same_t = bool(np.array_equal(res_x.falsification_times, res_l.falsification_times))
        dtrack = float(np.abs(res_x.error - res_l.error).max())
        rms_x = np.degrees(np.sqrt(np.mean(res_x.error ** 2)))
        rms_l = np.degrees(np.sqrt(np.mean(res_l.error ** 2)))
        cc = res_x.centre_costs
        feed, cent = float(np.nansum(cc["feed_wall_s"])), float(np.nansum(cc["wall_s"]))
        row(sec, f"{t_final:g} s, {label}: estimator compute, exact polytope / all-strips LP",
            f"{best:.3f} / {compute_l:.3f}", "s",
            f"exact: strips fed {feed:.3f} s + {len(cc['wall_s'])} centres {cent:.3f} s (best of {repeat}); "
            f"LP one run")
        row(sec, f"{t_final:g} s, {label}: all-strips LP / exact polytope, estimator compute",
            round(compute_l / best, 1), "x", "measured in the same run")
        row(sec, f"{t_final:g} s, {label}: estimator processor time, exact polytope / all-strips LP",
            f"{est_x.cpu_s:.3f} / {est_l.cpu_s:.3f}", "s",
            "time.process_time of the estimator's calls (the exact run above), without the waits for a core")
        row(sec, f"{t_final:g} s, {label}: falsifications per 0.5 s interval equal",
            "yes" if same else "NO", "",
            f"exact {fx.tolist()}, LP {fl.tolist()}; same samples: {'yes' if same_t else 'no'}")
        row(sec, f"{t_final:g} s, {label}: tracking error, exact vs LP run", f"{dtrack:.2g}", "rad",
            f"largest difference; RMS {rms_x:.4f} / {rms_l:.4f} deg")
        row(sec, f"{t_final:g} s, {label}: centres by the compiled LP / by HiGHS",
            f"{n_small} / {n_highs}", "count",
            f"over {repeat} runs; {est_x.n_vertices} vertices, {est_x.n_facets} facets at the end")
        out[label] = {"exact": best, "lp": compute_l, "same": same, "exact_cpu": est_x.cpu_s}
        if t_final == 5.0:
            target(f"5 s paper loop ({label}): exact polytope's compute <= 0.3 s", f"{best:.3f} s", best <= 0.3)
            target(f"5 s paper loop ({label}): falsifications per interval as the all-strips LP",
                   "equal" if same else "different", same)
    return out


# ---------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------


def results_table():
    lines = ["| Section | Benchmark | Value | Unit | Notes |", "|---|---|---:|---|---|"]
    for r in ROWS:
        lines.append(f"| {r['section']} | {r['name']} | {r['value']} | {r['unit']} | {r['note']} |")
    return "\n".join(lines)


def targets_table():
    lines = ["| Target | Measured | Met |", "|---|---|---|"]
    for t in TARGETS:
        lines.append(f"| {t['target']} | {t['measured']} | {'yes' if t['met'] else 'NO'} |")
    return "\n".join(lines)


def print_table():
    print(results_table() + "\n\n" + targets_table())


def machine_line(info):
    return (f"{info['cpu']}, {info['cores']} cores, Python {info['python']}, numba {info['numba']}, "
            f"numpy {info['numpy']}, scipy {info['scipy']}, filterpy {info['filterpy']}")


def section_table(number):
    """The rows of one section (its number), as a markdown table."""
    lines = ["| Benchmark | Value | Unit | Notes |", "|---|---:|---|---|"]
    for r in ROWS:
        if r["section"].split()[0] == str(number):
            lines.append(f"| {r['name']} | {r['value']} | {r['unit']} | {r['note']} |")
    return "\n".join(lines)


#: Sections with a table of their own in docs/_generated/ (included by other pages).
SECTION_PAGES = (8,)


def write_section_docs(info, sections):
    out = os.path.join(ROOT, "docs", "_generated")
    os.makedirs(out, exist_ok=True)
    for number in sections:
        if number in SECTION_PAGES:
            path = os.path.join(out, f"benchmark_section{number}.md")
            with open(path, "w") as fh:
                fh.write(f"<!-- written by: python benchmarks/run.py --write-docs (section {number}) -->\n\n"
                         f"Measured on {machine_line(info)}:\n\n{section_table(number)}\n")
            print(f"written {path}")


def write_docs(info):
    """The tables of this run into docs/_generated/ (included by docs/performance.md)."""
    out = os.path.join(ROOT, "docs", "_generated")
    os.makedirs(out, exist_ok=True)
    write_section_docs(info, SECTION_PAGES)
    head = "<!-- written by: python benchmarks/run.py --write-docs -->\n\n"
    for name, text in (("benchmark_machine.md", f"**Machine of this run:** {machine_line(info)}.\n"),
                       ("benchmark_targets.md", targets_table() + "\n"),
                       ("benchmark_results.md", results_table() + "\n")):
        with open(os.path.join(out, name), "w") as fh:
            fh.write(head + text)
    print(f"written {out}/benchmark_*.md")
    readme = os.path.join(ROOT, "README.md")
    with open(readme) as fh:
        text = fh.read()
    begin, end = "<!-- benchmarks:begin -->", "<!-- benchmarks:end -->"
    if begin in text and end in text:
        block = (f"{begin}\n<!-- written by: python benchmarks/run.py --write-docs -->\n\n"
                 f"Measured on {machine_line(info)}:\n\n{targets_table()}\n{end}")
        text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
        with open(readme, "w") as fh:
            fh.write(text)
        print(f"written the targets into {readme}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="tiny sizes (CI smoke test)")
    parser.add_argument("--json", default=None, help="where to write the JSON results")
    parser.add_argument("--write-docs", action="store_true",
                        help="also write the tables into docs/_generated/ (for docs/performance.md)")
    parser.add_argument("--section", type=int, action="append", default=None,
                        help="run only this section (repeatable); with --write-docs, write only its table")
    args = parser.parse_args(argv)
    smoke = args.smoke
    only = set(args.section) if args.section else None
    t_start = time.perf_counter()
    info = machine()
    if smoke:
        ns, n_strips, rep = (2, 4), 2000, 3
        n_samples, lp_sizes, loop_t, checkpoints, chunk = 300, (20, 100), 0.2, (50, 100, 200), 50
        sample_number, sample_rep, warm = 1, 2, 1
        exact_cases, exact_checkpoints = {2: 500, 4: 500}, (100, 500)
    else:
        ns, n_strips, rep = (2, 4, 10, 40, 100), 20000, 30
        n_samples, lp_sizes, loop_t, checkpoints, chunk = 5000, (100, 1000, 5000), 5.0, (100, 1000, 5000), 100
        sample_number, sample_rep, warm = 3, 10, 3
        exact_cases, exact_checkpoints = {2: 5000, 4: 5000, 6: 5000, 8: 1000}, (100, 300, 1000, 3000, 5000)
    if only is not None:
        if 8 in only:
            bench_exact_loop(loop_t, 3)
        unknown = only - {8}
        if unknown:
            raise SystemExit(f"--section: only section 8 runs on its own, not {sorted(unknown)}")
        print_table()
        if args.write_docs:
            if smoke:
                raise SystemExit("--write-docs needs the full sizes (no --smoke)")
            write_section_docs(info, sorted(only))
        return 0
    Phi, Y = arm_samples(n_samples)

    batch = bench_batch(ns, n_strips, rep)
    textbook_ratio = bench_textbook(n_strips, rep)
    t_ell, t_kf, t_np = bench_sample(Phi[: min(2000, n_samples)], Y[: min(2000, n_samples)],
                                     sample_number, sample_rep)
    lp = bench_lp(Phi, Y, lp_sizes, t_ell, 3)
    loop = bench_closed_loop(loop_t, 3)
    startup = bench_startup(warm, cold=not smoke)
    bench_memory(Phi, Y, checkpoints, chunk)
    bench_exact_sets(exact_cases, exact_checkpoints, 3)
    bench_exact_loop(loop_t, 3)

    if 4 in batch:
        target("<= 40 ns per strip, batch kernel, n = 4", f"{batch[4]:.1f} ns", batch[4] <= 40)
    target("<= 1.3x the textbook kernel per strip (worst data set, n = 4)", f"{textbook_ratio:.2f}x",
           textbook_ratio <= 1.3)
    target("<= 2 us per 2-strip sample, public update", f"{t_ell * 1e6:.2f} us", t_ell <= 2e-6)
    if t_kf is not None:
        target(">= 20x faster than filterpy KalmanFilter", f"{t_kf / t_ell:.0f}x", t_kf / t_ell >= 20)
    if 1000 in lp:
        r = lp[1000][0] / t_ell
        target(">= 10000x cheaper than one LP re-solve at 1000 samples", f"{r:,.0f}x", r >= 1e4)
    if loop_t == 5.0:
        t = loop["ellipsoid"]
        target("5 s closed loop with the ellipsoid <= 0.3 s", f"{t:.3f} s", t <= 0.3)
    target("warm cache: import + first update <= 1.5 s", f"{startup:.2f} s", startup <= 1.5)

    print(f"setmembership benchmarks{' (smoke)' if smoke else ''}: {info['cpu']}, {info['cores']} cores, "
          f"Python {info['python']}, numba {info['numba']}, numpy {info['numpy']}, scipy {info['scipy']}, "
          f"filterpy {info['filterpy']}" + (f", OPENBLAS_CORETYPE={info['OPENBLAS_CORETYPE']}"
                                            if info["OPENBLAS_CORETYPE"] else ""))
    print()
    print_table()
    path = args.json or (os.path.join(tempfile.gettempdir(), "setmembership-bench-smoke.json") if smoke
                         else os.path.join(HERE, "results.json"))
    with open(path, "w") as fh:
        json.dump({"machine": info, "smoke": smoke, "rows": ROWS, "targets": TARGETS,
                   "wall_s": time.perf_counter() - t_start}, fh, indent=1)
    print(f"\nwritten {path} ({time.perf_counter() - t_start:.1f} s)")
    if args.write_docs:
        if smoke:
            raise SystemExit("--write-docs needs the full sizes (no --smoke)")
        write_docs(info)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    finally:
        shutil.rmtree(_CACHE_DIR, ignore_errors=True)
