"""Former home of the parallelotope kernels, now :mod:`setmembership.kernels.parallelotope` (this name is a deprecated alias)."""

import sys
import warnings

from .kernels import parallelotope as _moved

warnings.warn("setmembership._parallelotope_kernels moved to setmembership.kernels.parallelotope; the old name will be removed",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
