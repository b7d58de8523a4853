"""Outcomes of an estimator update and the error raised for inconsistent data."""

import enum

__all__ = ["Status", "InconsistentDataError", "INCONSISTENCY_POLICIES"]


class Status(enum.IntEnum):
    """What one strip did to an estimator.

    The integer values are the status codes returned by the numba kernels in
    :mod:`setmembership.kernels`.
    """

    #: The set shrank (or was replaced by a smaller outer bound).
    UPDATED = 0
    #: The strip contains the whole set: nothing was learnt, nothing changed.
    NO_INFORMATION = 1
    #: The strip misses the set: every parameter is falsified.
    INCONSISTENT = 2
    #: The set was reset to the prior because the strip was inconsistent
    #: (policy ``"reset"``), and the strip was then applied to the prior.
    RESET = 3
    #: The strip would cut the set, but not by more than the rounding error of
    #: float64 at the set's scales (e.g. regressor columns or prior widths that
    #: spread over more decades than float64 resolves). The set, still sound,
    #: was kept as it was. This is not a proof that the set is empty: under
    #: every ``on_inconsistent`` policy, ``"raise"`` included, it is returned
    #: and counted, never raised and never a reset (those are for strips
    #: proven inconsistent beyond rounding). (Code 4 is the kernels'
    #: invalid-input code, which the estimators turn into a ``ValueError``.)
    UNRESOLVED = 5

    # Printed by name (``UPDATED``), not as the bare integer IntEnum prints since Python 3.11.
    def __str__(self):
        return self.name

    def __format__(self, spec):
        return self.name if not spec else format(int(self), spec)


#: Accepted values of the ``on_inconsistent`` argument.
INCONSISTENCY_POLICIES = ("raise", "status", "reset")


class InconsistentDataError(RuntimeError):
    """The data falsify every parameter: the feasible set is empty.

    Parameters
    ----------
    message : str
        What happened (the exception text).
    row, residual, bound
        Stored as the attributes below.

    Attributes
    ----------
    row : int
        Index of the first offending row in the call that raised.
    residual : float
        Prediction error ``y - phi' c`` of that row at the current centre.
    bound : float
        The noise bound of that row.
    """

    def __init__(self, message, row=0, residual=float("nan"), bound=float("nan")):
        super().__init__(message)
        self.row = row
        self.residual = residual
        self.bound = bound
