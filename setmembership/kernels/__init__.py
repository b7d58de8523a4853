"""The compiled engines: numba kernels behind every recursive estimator.

One module per set family, each a set of small ``@numba.njit(cache=True)``
functions with explicit loops, no allocation in the hot path, and integer status
codes instead of exceptions (the state arrays change only when a kernel returns
:data:`UPDATED`):

* :mod:`setmembership.kernels.ellipsoid` -- the U-D factored ellipsoid update
  (Fogel-Huang minimal volume, minimal trace, Dasgupta-Huang), its drift steps
  and the packed entry points the estimator calls; its names are also
  available here, as ``setmembership.kernels.NAME``, so that a user's own
  ``@numba.njit`` loop can run an estimator with no Python in between::

      import numba
      import numpy as np
      from setmembership import kernels

      @numba.njit
      def run(center, ud, aux, Phi, y, bound, work):
          for k in range(Phi.shape[0]):
              status = kernels.ud_update(center, ud, aux, Phi[k], y[k], bound,
                                         kernels.MIN_VOLUME, True, 1e-10, work)
              if status == kernels.INCONSISTENT:
                  return k
          return -1

* :mod:`setmembership.kernels.parallelotope` -- the Vicino-Zappa parallelotope
  update and its drift step;
* :mod:`setmembership.kernels.pool` -- the pool of deepest strips of the
  pooled parallelotope, around the parallelotope's update;
* :mod:`setmembership.kernels.vertex` -- the double-description cut of the
  exact recursive polytope (facets, vertices and their incidence).

The linear programs (the incremental simplex, the centres, HiGHS wrappers) are not here: they
live with the other LP code.
"""

from . import ellipsoid as _ellipsoid
from . import parallelotope, pool, vertex  # noqa: F401  (submodules, imported for ``kernels.parallelotope``)
from .ellipsoid import *  # noqa: F401,F403
from .ellipsoid import __all__ as _ellipsoid_all

# ``setmembership.kernels`` was one module before it became this package: every name it had
# (the private packed entry points the estimators call included) stays reachable here.
globals().update({k: v for k, v in vars(_ellipsoid).items() if not k.startswith("__") and k not in globals()})

__all__ = list(_ellipsoid_all)
