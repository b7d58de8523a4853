"""Former home of the ``compare`` job, now :mod:`setmembership.experiments.compare` (this name is a deprecated alias)."""

import sys
import warnings

from .experiments import compare as _moved

warnings.warn("setmembership.compare moved to setmembership.experiments.compare; the old name will be removed",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
