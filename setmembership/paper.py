"""Former home of the ``paper`` job, now :mod:`setmembership.experiments.paper` (this name is a deprecated alias)."""

import sys
import warnings

from .experiments import paper as _moved

warnings.warn("setmembership.paper moved to setmembership.experiments.paper; the old name will be removed",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
