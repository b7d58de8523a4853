"""Controllers for the two-link arm: computed torque, unfalsified adaptive, Slotine-Li, Kalman baseline.

* :func:`computed_torque` / :class:`ComputedTorqueController` -- the law of SPEC §3
  with a fixed parameter;
* :class:`UnfalsifiedController` -- the seed paper's unfalsified adaptive
  controller on any estimator of the library;
* :class:`SlotineLiController` -- the paper's baseline (SPEC §4);
* :class:`KalmanEstimator` -- random-walk Kalman filter (filterpy) with the
  estimator interface, for a certainty-equivalence baseline.
"""

from .computed_torque import ComputedTorqueController, computed_torque, computed_torque_into
from .kalman import KalmanEstimator
from .slotine_li import SlotineLiController, slotine_li_into
from .unfalsified import (CENTRE_METHODS, SWITCHING_RULES, UnfalsifiedController,
                          ellipsoid_update_flops, physical_prior)

__all__ = [
    "computed_torque",
    "computed_torque_into",
    "ComputedTorqueController",
    "UnfalsifiedController",
    "physical_prior",
    "CENTRE_METHODS",
    "SWITCHING_RULES",
    "ellipsoid_update_flops",
    "SlotineLiController",
    "slotine_li_into",
    "KalmanEstimator",
]
