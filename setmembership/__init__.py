"""setmembership: recursive set-membership estimators and unfalsified adaptive control.

Data flow, one sub-package or module per step::

    plants (rows phi, output y, bound) -> estimators (update) -> sets -> centre
        -> control (unfalsified controller) -> simulate (closed loop) -> plants

The compiled engines are in ``kernels`` and ``lp``; the commands' jobs (the paper's
reproduction, comparisons, robot trials, identification from a log) in ``experiments``.

The numba kernels behind the ellipsoid estimators are in :mod:`setmembership.kernels`
for use inside users' own jitted loops; tolerances are in :mod:`setmembership.config`.
"""

from . import config, kernels
from .estimators import (METHODS, EllipsoidEstimator, Estimator, ExactPolytopeEstimator, KalmanEstimator,
                         LeastSquaresEstimator, ParallelotopeEstimator, PolytopeEstimator,
                         PooledParallelotopeEstimator, ValidatedEstimator, prior_ball)
from .sets import Box, Ellipsoid, Polytope
from .status import INCONSISTENCY_POLICIES, InconsistentDataError, Status

__version__ = "0.1.0"

__all__ = [
    "Status",
    "InconsistentDataError",
    "INCONSISTENCY_POLICIES",
    "EllipsoidEstimator",
    "PolytopeEstimator",
    "ParallelotopeEstimator",
    "PooledParallelotopeEstimator",
    "ExactPolytopeEstimator",
    "ValidatedEstimator",
    "METHODS",
    "KalmanEstimator",
    "LeastSquaresEstimator",
    "Estimator",
    "prior_ball",
    "Ellipsoid",
    "Polytope",
    "Box",
    "config",
    "kernels",
    "__version__",
]
