"""Former home of the compiled dense LP solver, now :mod:`setmembership.lp.dense` (this name is an alias)."""

import sys

from .lp import dense as _dense

sys.modules[__name__] = _dense
