"""Every linear program of the library, in one package.

* :mod:`setmembership.lp.dual_simplex` -- the incremental, warm-started simplex over a
  growing store of half-spaces (numba), the default LP of the all-strips polytope and
  the validated estimator;
* :mod:`setmembership.lp.halfspaces` -- the LPs of a polytope given by half-spaces on
  top of it: Chebyshev centre and its tie-break, certified support bounds;
* :mod:`setmembership.lp.certify` -- the certificates (primal and dual feasibility,
  duality gap, Farkas, rays);
* :mod:`setmembership.lp.dense` -- the small dense simplex of the exact polytope's centres;
* :mod:`setmembership.lp.highs` -- the HiGHS wrappers (:func:`scipy.optimize.linprog`),
  the counted fallback of every LP that cannot be certified.

The tolerances are in :mod:`setmembership.config` (``LP_*``, ``SMALL_LP_*``).
"""

from . import certify, dense, dual_simplex, halfspaces, highs

__all__ = ["certify", "dense", "dual_simplex", "halfspaces", "highs"]
