"""Former home of the vertex (double-description) kernels, now :mod:`setmembership.kernels.vertex` (this name is a deprecated alias)."""

import sys
import warnings

from .kernels import vertex as _moved

warnings.warn("setmembership._vertex_kernels moved to setmembership.kernels.vertex; the old name will be removed",
              DeprecationWarning, stacklevel=2)
sys.modules[__name__] = _moved
