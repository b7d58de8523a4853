"""Every linear program of the library, in one package.

* :mod:`setmembership.lp.dual_simplex` -- the incremental, warm-started simplex over a
  growing store of half-spaces (numba), the default LP of the all-strips polytope and
  the validated estimator;
* :mod:`setmembership.lp.halfspaces` -- the LPs of a polytope given by half-spaces on
  top of it: Chebyshev centre and its tie-break, certified support bounds;
* :mod:`setmembership.lp.centre` -- the tie-broken Chebyshev centre of a small polytope
  given anew at each call (the exact polytope's facets, the parallelotope's 2n rows) in
  one compiled call on the same simplex kernel and certificate;
* :mod:`setmembership.lp.certify` -- the certificates (primal and dual feasibility,
  duality gap, Farkas, rays), the one certifier of every LP answer;
* :mod:`setmembership.lp.dense` -- deprecated (the former dense simplex of the centres,
  imported only on request, with a warning);
* :mod:`setmembership.lp.highs` -- the HiGHS wrappers (:func:`scipy.optimize.linprog`),
  the counted fallback of every LP that cannot be certified.

The tolerances are in :mod:`setmembership.config` (``LP_*``, ``SMALL_LP_*``).
"""

from . import centre, certify, dual_simplex, halfspaces, highs

__all__ = ["centre", "certify", "dual_simplex", "halfspaces", "highs"]


def __getattr__(name):
    # the deprecated dense simplex, imported (and warned about) only when asked for
    if name == "dense":
        import importlib

        return importlib.import_module(".dense", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
