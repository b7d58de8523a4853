"""Former home of the ``robot`` job, now :mod:`setmembership.experiments.robot` (this name is a deprecated alias)."""

import sys
import warnings

from .experiments import robot as _moved

warnings.warn("setmembership.robot moved to setmembership.experiments.robot; the old name will be removed",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
