"""Former home of the scipy wrappers and the HiGHS LP layer, now :mod:`setmembership.lp.highs` (this name is a deprecated alias)."""

import sys
import warnings

from .lp import highs as _moved

warnings.warn("setmembership._scipy moved to setmembership.lp.highs; the old name will be removed",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
