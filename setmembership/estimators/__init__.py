"""Set-membership estimators, one module per family.

* :class:`EllipsoidEstimator` -- recursive outer-bounding ellipsoid (Fogel-Huang
  min-volume, min-trace, Dasgupta-Huang), O(n^2) per strip;
* :class:`PolytopeEstimator` -- the exact unfalsified polytope with LP centres;
* :class:`ParallelotopeEstimator` -- recursive outer-bounding parallelotope
  (Vicino-Zappa family), O(n^2) per strip, no LP;
* :class:`PooledParallelotopeEstimator` -- the parallelotope and a bounded pool of
  its deepest strips, O(n^2 + K) per strip, predictions by a small LP;
* :class:`ExactPolytopeEstimator` -- the exact feasible set kept minimal
  (facets and vertices), changed only by the strips that cut it;
* :class:`ValidatedEstimator` -- the ellipsoid every sample, its centre checked
  against the stored strips, the LP centre as the fallback;
* :class:`KalmanEstimator` -- a random-walk Kalman filter with the same
  interface, the certainty-equivalence baseline;
* :class:`LeastSquaresEstimator` -- recursive least squares in information form
  (the Kalman filter without process noise, by batches).

Every one satisfies the structural protocol :class:`Estimator`
(:mod:`setmembership.estimators.base`, with :func:`prior_ball`).
"""

from .base import CompiledEstimator, Estimator, prior_ball
from .ellipsoid import METHODS, EllipsoidEstimator
from .exact_polytope import ExactPolytopeEstimator
from .kalman import KalmanEstimator
from .least_squares import LeastSquaresEstimator
from .parallelotope import ParallelotopeEstimator
from .polytope import PolytopeEstimator
from .pooled import PooledParallelotopeEstimator
from .validated import ValidatedEstimator

__all__ = ["EllipsoidEstimator", "PolytopeEstimator", "ParallelotopeEstimator", "PooledParallelotopeEstimator",
           "ExactPolytopeEstimator", "ValidatedEstimator", "METHODS", "KalmanEstimator", "LeastSquaresEstimator",
           "Estimator", "CompiledEstimator", "prior_ball"]
