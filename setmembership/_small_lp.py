"""Former home of the compiled dense LP solver, now :mod:`setmembership.lp.dense` (this name is a deprecated alias)."""

import sys
import warnings

from .lp import dense as _moved

warnings.warn("setmembership._small_lp moved to setmembership.lp.dense; the old name will be removed",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
