#!/usr/bin/env python
"""The ellipsoid strip kernel of this checkout against the same kernel at an earlier revision.

Usage::

    python benchmarks/kernel_revisions.py REV [REV_PATH]

``REV`` is a git revision of this repository and ``REV_PATH`` the file that
held the ellipsoid kernels there (default ``setmembership/kernels.py``; later
``setmembership/kernels/ellipsoid.py``). The old file is written into a
temporary package (its relative import of ``config`` pointed at this
checkout's), compiled beside the current kernels, and both are timed in one
process, repetitions interleaved, so that the machine's load hits both alike.

Measured, per n = 2, 4, 8, 36: ns per strip through ``ud_update_rows`` on
random strips from a wide prior (most of them do not cut once the set is
small), and through a jitted loop over ``ud_update`` in blocks of 8 n strips
each started from the prior (mostly cutting strips), with the fraction of
UPDATED strips of each version.
"""

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("NUMBA_CACHE_DIR", tempfile.mkdtemp(prefix="sm-rev-numba-"))

import numba  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

import setmembership as sm  # noqa: E402
from setmembership.kernels import ellipsoid as current  # noqa: E402


def load_revision(rev, path, src=None):
    """The kernel module of ``rev`` (its ``from . import config`` made absolute), imported."""
    if src is None:
        src = subprocess.run(["git", "show", f"{rev}:{path}"], cwd=ROOT, check=True,
                             capture_output=True, text=True).stdout
    src = src.replace("from . import config", "from setmembership import config")
    src = src.replace("from .. import config", "from setmembership import config")
    tmp = tempfile.mkdtemp(prefix="sm-rev-src-")
    name = "sm_kernels_" + "".join(ch for ch in rev if ch.isalnum())
    with open(os.path.join(tmp, name + ".py"), "w") as fh:
        fh.write(src)
    sys.path.insert(0, tmp)
    return __import__(name)


def make_blocks(mod):
    """A jitted loop over ``mod.ud_update``: blocks of strips, each block from the prior."""
    ud_update = mod.ud_update
    method = mod.MIN_VOLUME

    @numba.njit
    def blocks(c0, P0, c, P, aux, Phi, y, b, block, inflation, work, statuses):
        n = c0.shape[0]
        for start in range(0, Phi.shape[0], block):
            for i in range(n):
                c[i] = c0[i]
                for j in range(n):
                    P[i, j] = P0[i, j]
            aux[0] = 1.0
            for k in range(start, min(start + block, Phi.shape[0])):
                statuses[k] = ud_update(c, P, aux, Phi[k], y[k], b[k], method, True, inflation, work)
        return 0

    return blocks


def best_pair(fa, fb, repeat):
    """Best times of ``fa`` and ``fb``, alternated (a b b a ...) so that neither always runs first."""
    best = [math.inf, math.inf]
    fns = (fa, fb)
    for r in range(repeat):
        for k in ((0, 1) if r % 2 == 0 else (1, 0)):
            t0 = time.perf_counter()
            fns[k]()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best[0], best[1]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev")
    parser.add_argument("rev_path", nargs="?", default="setmembership/kernels.py")
    parser.add_argument("--strips", type=int, default=4000)
    parser.add_argument("--repeat", type=int, default=41)
    parser.add_argument("--n", type=int, action="append", help="sizes (default 2, 4, 8, 36)")
    args = parser.parse_args(argv)
    old = load_revision(args.rev, args.rev_path)
    mods = {"old": old, "new": current}
    blocks = {k: make_blocks(m) for k, m in mods.items()}
    inflation = sm.config.SAFETY_INFLATION
    print(f"| n | strips | {args.rev} ns/strip | this checkout ns/strip | ratio | UPDATED old / new |")
    print("|---|---|---|---|---|---|")
    for n in args.n or (2, 4, 8, 36):
        rng = np.random.default_rng(n)
        N = args.strips if n <= 8 else args.strips // 4
        theta = rng.uniform(-5, 5, n)
        Phi = rng.normal(size=(N, n))
        y = Phi @ theta + rng.uniform(-1.0, 1.0, N)
        b = np.ones(N)
        est = sm.EllipsoidEstimator.from_box(-10 * np.ones(n), 10 * np.ones(n))
        c0, ud0 = est.center, est.ud
        for label in ("random", "cutting"):
            runs, sts = {}, {}
            for k, m in mods.items():
                st = np.empty(N, np.int8)
                work = m.workspace(n)
                c, ud, aux = c0.copy(), ud0.copy(), np.ones(1)
                if label == "random":
                    def run(m=m, c=c, ud=ud, aux=aux, st=st, work=work):
                        c[:] = c0
                        ud[:] = ud0
                        aux[0] = 1.0
                        m.ud_update_rows(c, ud, aux, Phi, y, b, m.MIN_VOLUME, True, inflation,
                                         False, False, st, work)
                else:
                    def run(f=blocks[k], c=c, ud=ud, aux=aux, st=st, work=work):
                        f(c0, ud0, c, ud, aux, Phi, y, b, 8 * n, inflation, work, st)
                run()
                runs[k], sts[k] = run, st
            t_old, t_new = best_pair(runs["old"], runs["new"], args.repeat)
            up = "/".join(f"{100 * float((sts[k] == 0).mean()):.0f}%" for k in ("old", "new"))
            print(f"| {n} | {label} | {t_old / N * 1e9:.1f} | {t_new / N * 1e9:.1f} | "
                  f"{t_new / t_old:.2f} | {up} |", flush=True)


if __name__ == "__main__":
    main()
