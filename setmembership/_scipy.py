"""Former home of the scipy wrappers and the HiGHS LP layer, now :mod:`setmembership.lp.highs` (an alias)."""

import sys

from .lp import highs as _highs

sys.modules[__name__] = _highs
