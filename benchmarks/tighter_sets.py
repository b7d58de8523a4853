"""Tighter recursive sets at high n: candidates measured on the identification strips, against the exact set.

The strips are those of ``benchmarks/identify.py`` (the Panda's synthetic log,
43 base + 21 friction parameters, about 10k training strips, bound 1.05 times
the smallest consistent one). The exact set's interval (the all-strips
polytope, two LPs per row) is computed on ``--exact-rows`` held-out rows; every
candidate is predicted on the same rows and reported as the median (and mean)
of its width over the exact width, with its cost per strip, all in one run:

1. the library's parallelotope and ellipsoid, re-fed the strips (passes 1..P,
   later passes in a random order): width ratio and cost per strip;
2. numpy prototypes of the parallelotope (generator form, the strip
   intersection of Bravo, Alamo and Camacho): the volume rule (the library's),
   a rule that keeps its best directions in the regressors' metric (replace the
   generator whose replacement minimises ``tr(T' S T)``, ``S`` the running
   second moment of the regressors), and three parallelotopes with cooperative
   clipping (each strip clipped to the intersection of their extents; they
   replace the generator of the largest, 2nd and 3rd largest ``|a_j|``), the
   intersection of their intervals being the prediction;
3. with ``--zonotope``: a zonotope of ``2n`` generators (spare generators
   filled by the F-radius-optimal strip intersection of Alamo, Bravo and
   Camacho, then the candidate that minimises ``tr(G' S G)``), numpy, slow;
4. the intersection of the library's parallelotope and ellipsoid intervals;
5. the library's :class:`~setmembership.PooledParallelotopeEstimator` (the
   parallelotope plus the ``K`` deepest strips it was cut by, clipped; an LP over
   them per prediction) for ``K`` = n, 3n and 8n (the default), timed against the
   parallelotope in the same run;
6. with ``--kstrip K``: a polytope of at most ``K`` strips (limited
   complexity), extents by exact LPs (HiGHS), a cutting strip clipped to the
   extent and stored, the least recently active strip (zero multipliers in the
   support LPs for longest) dropped when full; on the first ``--kstrip-rows``
   strips (0: all; about 0.1-0.2 s per strip).

Run from the repository root: ``python benchmarks/tighter_sets.py [--exact-rows 28]
[--passes 6] [--zonotope] [--kstrip 192 --kstrip-rows 0]``.
"""

import argparse
import time

import numpy as np

from setmembership import config
from setmembership.estimators import EllipsoidEstimator, ParallelotopeEstimator, PooledParallelotopeEstimator
from setmembership.experiments.identify import identify
from setmembership.identification import synthetic_log
from setmembership.plants.urdf import URDFArm


def strips(exact_rows):
    """Training strips, the prior box, held-out rows and the exact set's interval on them."""
    arm = URDFArm.from_example("panda", friction=("viscous", "coulomb", "offset"))
    log = synthetic_log(arm, duration=21.0, seed=0)
    res = identify(arm, log, margin=1.05, exact_rows=exact_rows, estimators=("parallelotope", "polytope"))
    lower, upper = arm.physical_prior_box(config.IDENTIFY_PRIOR_RELATIVE, config.IDENTIFY_PRIOR_ABSOLUTE)
    ex = res.predictions["polytope"]
    return dict(Phi=res.train.Phi, y=res.train.y, g=res.bounds_train, Pt=res.test.Phi[ex.rows],
                exw=ex.upper - ex.lower, lower=np.asarray(lower, float), upper=np.asarray(upper, float))


def ratio(w, exw):
    r = w / exw
    return float(np.median(r)), float(np.mean(r))


# ------------------------------------------------------------------ library estimators, several passes
def library_passes(d, passes, rows):
    rng = np.random.default_rng(0)
    m = d["y"].size
    out = {}
    for name, cls in (("parallelotope", ParallelotopeEstimator), ("ellipsoid", EllipsoidEstimator)):
        est = cls.from_box(d["lower"], d["upper"], on_inconsistent="status")
        wall = 0.0
        for p in range(1, passes + 1):
            perm = np.arange(m) if p == 1 else rng.permutation(m)
            t0 = time.perf_counter()
            est.update_batch(d["Phi"][perm], d["y"][perm], bounds=d["g"][perm])
            wall += time.perf_counter() - t0
            lo, hi = est.predict_interval(d["Pt"])
            rows.append((f"{name}, {p} pass{'es' if p > 1 else ''}", *ratio(hi - lo, d["exw"]), 1e6 * wall / (p * m)))
            if p == 1:
                out[name] = (lo, hi)
    return out


def pooled(d, rows, factors=(1, 3, 8), reps=2):
    """The pooled parallelotope for ``keep = f n``, and the parallelotope, timed interleaved (best of ``reps``)."""
    m, n = d["Phi"].shape
    args = (d["Phi"], d["y"])
    best = {}
    for _ in range(reps):
        for f in (0,) + tuple(factors):
            if f == 0:
                est = ParallelotopeEstimator.from_box(d["lower"], d["upper"], on_inconsistent="status")
            else:
                est = PooledParallelotopeEstimator.from_box(d["lower"], d["upper"], keep=f * n,
                                                            on_inconsistent="status")
            t0 = time.perf_counter()
            est.update_batch(*args, bounds=d["g"])
            wall = time.perf_counter() - t0
            if f not in best or wall < best[f][0]:
                best[f] = (wall, est)
    base = best[0][0]
    for f in factors:
        wall, est = best[f]
        t0 = time.perf_counter()
        lo, hi = est.predict_interval(d["Pt"])
        pw = time.perf_counter() - t0
        rows.append((f"pooled parallelotope, keep {f}n = {f * n} strips ({1e3 * pw / d['Pt'].shape[0]:.0f} ms per "
                     f"prediction, first one builds the LP; update {wall / base:.1f}x the parallelotope's)",
                     *ratio(hi - lo, d["exw"]), 1e6 * wall / m))
    rows.append(("parallelotope (same run as the pooled rows)", float("nan"), float("nan"), 1e6 * base / m))


# ------------------------------------------------------------------ numpy prototypes (generator form)
def _init(d, r):
    n = d["Phi"].shape[1]
    G = np.zeros((n, r))
    G[:, :n] = np.diag(0.5 * (d["upper"] - d["lower"]))
    return 0.5 * (d["upper"] + d["lower"]), G


def _choose(rule, a, sg, G, S_reg):
    if rule.startswith("rank"):
        j = int(np.argsort(-np.abs(a))[int(rule[4:])])
        return j if sg < abs(a[j]) else -1
    if rule == "vol":
        j = int(np.argmax(np.abs(a)))
        return j if sg < abs(a[j]) else -1
    # "metric": minimise tr(G+' S G+) over the candidates (replace generator j): closed form per j
    S = G.T @ S_reg @ G
    Sa = S @ a
    dS = np.diag(S)
    with np.errstate(divide="ignore", invalid="ignore"):
        crit = np.trace(S) - 2 * Sa / a + dS * (a @ a + sg * sg) / a ** 2
    crit[~np.isfinite(crit)] = np.inf
    j = int(np.argmin(crit))
    return j if crit[j] < np.trace(S) else -1


def generator_sets(d, rules, r=None, passes=1, coop=False):
    """Parallelotopes (``r = n``) or zonotopes (``r > n``) in generator form ``p + G xi``, one per rule."""
    Phi, y, g = d["Phi"], d["y"], d["g"]
    m, n = Phi.shape
    r = n if r is None else r
    sets = [list(_init(d, r)) + [n] for _ in rules]
    S_reg = np.diag(1e-6 / (0.5 * (d["upper"] - d["lower"])) ** 2)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    results = []
    for ps in range(passes):
        order = np.arange(m) if ps == 0 else rng.permutation(m)
        for i in order:
            phi = Phi[i]
            S_reg += np.outer(phi, phi)
            A = [phi @ s[1] for s in sets]
            yh = [phi @ s[0] for s in sets]
            sw = [np.abs(a).sum() for a in A]
            glo = max(yh[k] - sw[k] for k in range(len(sets)))
            ghi = min(yh[k] + sw[k] for k in range(len(sets)))
            for k, (rule, s) in enumerate(zip(rules, sets)):
                elo, ehi = (glo, ghi) if coop else (yh[k] - sw[k], yh[k] + sw[k])
                lo, hi = max(y[i] - g[i], elo), min(y[i] + g[i], ehi)
                if lo <= yh[k] - sw[k] and hi >= yh[k] + sw[k]:
                    continue
                dd, sg, a = 0.5 * (lo + hi), 0.5 * (hi - lo), A[k]
                p, G, used = s
                if used < r:  # a spare generator: the F-radius-optimal lambda, no generator dropped
                    lam = G @ a / (a @ a + sg * sg)
                    s[0] = p + lam * (dd - yh[k])
                    s[1] = G - np.outer(lam, a)
                    s[1][:, used] = sg * lam
                    s[2] = used + 1
                    continue
                j = _choose(rule, a, sg, G, S_reg)
                if j < 0:
                    continue
                lam = G[:, j] / a[j]
                s[0] = p + lam * (dd - yh[k])
                s[1] = G - np.outer(lam, a)
                s[1][:, j] = sg * lam
        wall = time.perf_counter() - t0
        iv = []
        for s in sets:
            c = d["Pt"] @ s[0]
            h = np.abs(d["Pt"] @ s[1]).sum(1)
            iv.append((c - h, c + h))
        lo = np.max([v[0] for v in iv], 0)
        hi = np.min([v[1] for v in iv], 0)
        results.append((hi - lo, 1e6 * wall / ((ps + 1) * m)))
    return results


# ------------------------------------------------------------------ the K-strip polytope, exact LPs
def kstrip(d, K, rows_used):
    from scipy.optimize import linprog

    Phi, y, g, lower, upper = d["Phi"], d["y"], d["g"], d["lower"], d["upper"]
    m, n = Phi.shape
    m = m if rows_used <= 0 else min(m, rows_used)
    bnds = list(zip(lower, upper))
    R, L, H, act = np.zeros((0, n)), np.zeros(0), np.zeros(0), np.zeros(0)

    def extent(phi):
        if R.shape[0] == 0:
            return phi @ np.where(phi > 0, lower, upper), phi @ np.where(phi > 0, upper, lower), None
        A, b = np.vstack([R, -R]), np.concatenate([H, -L])
        r1 = linprog(phi, A_ub=A, b_ub=b, bounds=bnds, method="highs-ds")
        r2 = linprog(-phi, A_ub=A, b_ub=b, bounds=bnds, method="highs-ds")
        k = R.shape[0]
        u = sum(np.abs(x.ineqlin.marginals[:k]) + np.abs(x.ineqlin.marginals[k:]) for x in (r1, r2))
        return r1.fun, -r2.fun, u

    t0 = time.perf_counter()
    cuts = 0
    for i in range(m):
        e0, e1, u = extent(Phi[i])
        if u is not None:
            act[u > 1e-12] = i
        lo, hi = max(y[i] - g[i], e0), min(y[i] + g[i], e1)
        if lo <= e0 + 1e-9 * (abs(e0) + 1) and hi >= e1 - 1e-9 * (abs(e1) + 1):
            continue
        cuts += 1
        if R.shape[0] >= K:
            j = int(np.argmin(act))
            R, L, H, act = np.delete(R, j, 0), np.delete(L, j), np.delete(H, j), np.delete(act, j)
        R, L, H, act = np.vstack([R, Phi[i]]), np.append(L, lo), np.append(H, hi), np.append(act, i)
    wall = time.perf_counter() - t0
    w = np.array([b - a for a, b, _ in (extent(p) for p in d["Pt"])])
    return w, 1e6 * wall / m, m, cuts


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exact-rows", type=int, default=28)
    ap.add_argument("--passes", type=int, default=6)
    ap.add_argument("--zonotope", action="store_true", help="also the 2n-generator zonotope (numpy, minutes)")
    ap.add_argument("--kstrip", type=int, default=0, help="also the polytope of at most K strips (exact LPs)")
    ap.add_argument("--kstrip-rows", type=int, default=0, help="strips fed to it (0: all)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    d = strips(args.exact_rows)
    m, n = d["Phi"].shape
    print(f"{m} training strips x {n} parameters, exact interval on {d['exw'].size} held-out rows "
          f"({time.perf_counter() - t0:.0f} s)")
    rows = []
    lib = library_passes(d, args.passes, rows)
    lo = np.maximum(lib["parallelotope"][0], lib["ellipsoid"][0])
    hi = np.minimum(lib["parallelotope"][1], lib["ellipsoid"][1])
    rows.append(("parallelotope and ellipsoid intervals intersected, 1 pass", *ratio(hi - lo, d["exw"]), float("nan")))
    pooled(d, rows)
    for label, rules, kw in (("numpy parallelotope, volume rule", ["vol"], {}),
                             ("numpy parallelotope, regressor-metric rule", ["metric"], {}),
                             ("numpy 3 parallelotopes, cooperative clipping", ["vol", "rank1", "rank2"],
                              {"coop": True})):
        for p, (w, us) in enumerate(generator_sets(d, rules, passes=2, **kw), 1):
            rows.append((f"{label}, {p} pass{'es' if p > 1 else ''}", *ratio(w, d["exw"]), us))
    if args.zonotope:
        (w, us), = generator_sets(d, ["metric"], r=2 * n)
        rows.append((f"numpy zonotope of {2 * n} generators, 1 pass", *ratio(w, d["exw"]), us))
    if args.kstrip:
        w, us, used, cuts = kstrip(d, args.kstrip, args.kstrip_rows)
        rows.append((f"polytope of <= {args.kstrip} strips, exact LPs (HiGHS), {used} strips, {cuts} stored",
                     *ratio(w, d["exw"]), us))
    print(f"\n| candidate | median width / exact | mean | us per strip |\n|---|---|---|---|")
    for label, med, mean, us in rows:
        print(f"| {label} | {med:.2f} | {mean:.2f} | {us:.1f} |")


if __name__ == "__main__":
    main()
