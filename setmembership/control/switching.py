"""The unfalsified switching rule, written once as compiled steps over a named state.

Tsao and Safonov's rule: keep the parameter in the loop until the newest sample
falsifies it (:math:`|y_i - Y_i\\theta| > \\bar d_i` for some row); then start
computing a new centre of the unfalsified set, which enters the loop after a
computation delay; while a computation is pending, further falsifications start
no new one. When the set becomes empty, a safe parameter enters at the next
sample and switching and data are frozen until the next reset; with
``auto_reset`` the estimator restarts on the new data instead and its centre
is computed at once (:func:`restart_centre`).

The steps are inlined into the compiled loop (``inline="always"``: a call
that passes the state's arrays costs reference counting on every sample, which
made the 5 s paper scenario several times slower). Both the Python controller
(:meth:`~setmembership.control.unfalsified.UnfalsifiedController.observe`) and
the compiled closed loop (:func:`setmembership.simulate.simulate`) call the
numba functions below on the same :class:`SwitchState`; the controller owns
the state, so its records (falsifications, empty sets, resets, centre costs)
are written by whichever path ran. Each sample::

    f = s.flags[0]                                      # the named scalars (a record)
    begin_sample(s.theta, s.pending_theta, f, t)        # a due centre enters the loop
    ...  u = computed torque with s.theta ...
    fals = sample_falsified(s.theta, f, Phi, y, dbar, tol)
    ...  the estimator sees the strips unless f.frozen; log_inconsistent if one empties it ...
    action = after_data(s.pending_theta, f, s.fals_log, t, fals, empty_now, always_switch, auto_reset, fallback)
    if action == NEED_CENTRE:
        ...  centre c of the estimator ...
        accept_centre(s.pending_theta, f, s.centre_log, t, c, lower, upper, t + delay, ...)

and :func:`reset_event` at a commanded reset. The steps take the state's arrays
(not the bundle), so that the compiled loop passes only what each step needs;
the scalars are the named fields of the record ``s.flags[0]`` (:data:`FLAGS_DTYPE`),
passed as the record itself (a pointer into ``s.flags``: no reference counting). :func:`after_data` is made of
:func:`enter_fallback`, :func:`wants_centre` and :func:`start_centre`; a loop
that feeds the estimator only when a centre is needed (the LP) calls these
parts itself. Times are seconds; the compiled loop passes ``k * ts``.
"""

import math
from typing import NamedTuple

import numba
import numpy as np

from .. import config

__all__ = ["SwitchState", "new_switch_state", "grow_switch_state", "begin_sample", "is_falsified",
           "sample_falsified", "wants_centre", "start_centre", "log_inconsistent", "enter_fallback",
           "after_data", "accept_centre", "reset_event", "replay_allowed", "restart_centre", "NOTHING", "NEED_CENTRE", "FALLBACK",
           "CENTRE_COLUMNS", "FLAGS_DTYPE"]

#: :func:`after_data` result: nothing to do.
NOTHING = 0
#: :func:`after_data` result: compute a centre and pass it to :func:`accept_centre`.
NEED_CENTRE = 1
#: :func:`after_data` result: the set is empty, the safe parameter was scheduled.
FALLBACK = 2

#: Columns of ``SwitchState.centre_log``.
CENTRE_COLUMNS = ("time", "flops", "wall_s", "iterations", "feed_wall_s", "ok")
_C_T, _C_FLOPS, _C_WALL, _C_ITER, _C_FEED, _C_OK = range(6)


#: The scalars of the switching state, one record (``SwitchState.flags[0]``).
FLAGS_DTYPE = np.dtype([
    ("pending", np.bool_),      # a computed parameter waits for its due time
    ("frozen", np.bool_),       # switching and data suspended after an empty set (until a reset)
    ("due", np.float64),        # time (s) at which the pending parameter enters
    ("flops", np.float64),      # estimator flops since the previous falsification
    ("n_falsified", np.int64),  # samples that falsified the parameter in the loop
    ("n_fals", np.int64),       # valid rows of fals_log
    ("n_incons", np.int64),     # ... of incons_log
    ("n_reset", np.int64),      # ... of reset_log
    ("n_centre", np.int64),     # ... of centre_log
    ("replay_from", np.float64),  # time (s) of the last reset or restart: an automatic restart
                                  # re-applies recent samples only from here on (see replay_start)
], align=True)


class SwitchState(NamedTuple):
    """State of the switching rule (arrays, modified in place by the compiled steps).

    The scalars are the named fields of the record ``flags[0]``
    (:data:`FLAGS_DTYPE`); the logs have a capacity (rows), ``flags[0].n_*``
    say how many rows are valid.
    """

    theta: np.ndarray          # (n,) parameter in the loop
    pending_theta: np.ndarray  # (n,) computed parameter waiting for its due time
    flags: np.ndarray          # (1,) FLAGS_DTYPE
    fals_log: np.ndarray       # (cap, 2) [time, flops since the previous one] of each falsification
    incons_log: np.ndarray     # (cap,) sample times with an empty set
    reset_log: np.ndarray      # (cap,) times of commanded resets
    centre_log: np.ndarray     # (cap, 6) one row per centre computation, columns CENTRE_COLUMNS


def new_switch_state(theta, capacity=64):
    """A fresh :class:`SwitchState` with ``theta`` in the loop and logs of ``capacity`` rows."""
    theta = np.array(theta, dtype=float, copy=True).reshape(-1)
    cap = max(int(capacity), 1)
    return SwitchState(theta=theta, pending_theta=np.zeros_like(theta), flags=np.zeros(1, dtype=FLAGS_DTYPE),
                       fals_log=np.zeros((cap, 2)), incons_log=np.zeros(cap), reset_log=np.zeros(cap),
                       centre_log=np.zeros((cap, 6)))


def grow_switch_state(s, extra):
    """``s`` if its logs have room for ``extra`` more rows each, else a larger copy."""
    f = s.flags[0]
    need = max(int(f["n_fals"]), int(f["n_incons"]), int(f["n_reset"]), int(f["n_centre"])) + int(extra)
    cap = s.incons_log.shape[0]
    if need <= cap:
        return s
    new = new_switch_state(s.theta, max(need, 2 * cap))
    for name in SwitchState._fields:
        old, arr = getattr(s, name), getattr(new, name)
        if old.shape == arr.shape:
            arr[...] = old
        else:
            arr[:old.shape[0]] = old
    return new


@numba.njit(cache=True, inline="always")
def begin_sample(theta, pending_theta, f, t):
    """At sample time ``t``: a pending parameter whose due time has come enters the loop.

    Parameters
    ----------
    theta, pending_theta : float64 arrays (n,)
        ``SwitchState.theta`` and ``.pending_theta`` (modified in place).
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    t : float
        Sample time (s).

    Returns
    -------
    bool
        Whether a parameter entered.
    """
    if f.pending and t >= f.due - config.DUE_TIME_TOL:
        for j in range(theta.shape[0]):
            theta[j] = pending_theta[j]
        f.pending = False
        return True
    return False


@numba.njit(cache=True, inline="always")
def is_falsified(theta, Phi, y, dbar, tol):
    """Whether ``theta`` violates a strip of this sample: :math:`|y_i - \\Phi_i\\theta| > \\bar d_i (1 + tol)`.

    Parameters
    ----------
    theta : float64 array (n,)
    Phi : float64 array (m, n)
    y, dbar : float64 arrays (m,)
    tol : float

    Returns
    -------
    bool
    """
    fals = False
    for i in range(Phi.shape[0]):
        r = y[i]
        for j in range(Phi.shape[1]):
            r -= Phi[i, j] * theta[j]
        if abs(r) > dbar[i] * (1.0 + tol):
            fals = True
    return fals


@numba.njit(cache=True, inline="always")
def sample_falsified(theta, f, Phi, y, dbar, tol):
    """:func:`is_falsified` for the parameter in the loop, counted in ``f.n_falsified``.

    Parameters
    ----------
    theta : float64 array (n,)
        The parameter in the loop.
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    Phi : float64 array (m, n)
        The sample's regressor rows.
    y, dbar : float64 arrays (m,)
        Torque data and the strips' half-widths.
    tol : float
        Relative slack of the test.

    Returns
    -------
    bool
    """
    fals = is_falsified(theta, Phi, y, dbar, tol)
    if fals:
        f.n_falsified += 1
    return fals


@numba.njit(cache=True, inline="always")
def wants_centre(f, fals, always_switch):
    """Whether a new centre is to be computed: falsified (or ``always_switch``), nothing pending, not frozen.

    Parameters
    ----------
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]``.
    fals : bool
        Whether the sample falsified the parameter in the loop.
    always_switch : bool
        Certainty equivalence: a centre after every sample.

    Returns
    -------
    bool
    """
    return (fals or always_switch) and not f.pending and not f.frozen


@numba.njit(cache=True, inline="always")
def start_centre(f, fals_log, t, fals):
    """A centre computation starts at ``t``; a falsification is logged with the flops since the previous one.

    Parameters
    ----------
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    fals_log : float64 array (cap, 2)
        ``SwitchState.fals_log``.
    t : float
        Sample time.
    fals : bool
        Whether it was triggered by a falsification (only then is it logged).

    Returns
    -------
    float
        The flops logged (NaN when ``fals`` is False).
    """
    if not fals:
        return math.nan
    n = f.n_fals
    fl = f.flops
    fals_log[n, 0] = t
    fals_log[n, 1] = fl
    f.n_fals = n + 1
    f.flops = 0.0
    return fl


@numba.njit(cache=True, inline="always")
def log_inconsistent(f, incons_log, t):
    """Log an empty set at sample time ``t`` (once per sample time).

    Parameters
    ----------
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    incons_log : float64 array (cap,)
        ``SwitchState.incons_log``.
    t : float
        Sample time.
    """
    n = f.n_incons
    if n == 0 or incons_log[n - 1] != t:
        incons_log[n] = t
        f.n_incons = n + 1


@numba.njit(cache=True, inline="always")
def enter_fallback(pending_theta, f, t, fallback, auto_reset):
    """Empty set at ``t``: ``fallback`` enters at the next sample; without ``auto_reset`` freeze until a reset.

    Parameters
    ----------
    pending_theta : float64 array (n,)
        ``SwitchState.pending_theta`` (modified in place).
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    t : float
        Sample time.
    fallback : float64 array (n,)
        The safe parameter.
    auto_reset : bool
        Whether the estimator restarted itself (then no freeze).
    """
    for j in range(pending_theta.shape[0]):
        pending_theta[j] = fallback[j]
    f.pending = True
    f.due = t
    if not auto_reset:
        f.frozen = True


@numba.njit(cache=True, inline="always")
def restart_centre(f, fals_log, t, fals):
    """Empty set at ``t`` with ``auto_reset``: the restarted set's centre is wanted at once.

    The estimator restarted from its prior with this sample (and re-applied
    the most recent ones), so its centre rests on data of the new load only:
    it replaces the parameter in the loop after the computation delay, exactly
    as after a commanded reset at a known switch time. A centre of the old data
    still pending is dropped (those data were just contradicted). The
    falsification is logged when the sample falsified the parameter in the loop.

    Parameters
    ----------
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    fals_log : float64 array (cap, 2)
        ``SwitchState.fals_log``.
    t : float
        Sample time.
    fals : bool
        Whether the sample falsified the parameter in the loop.
    """
    f.pending = False
    start_centre(f, fals_log, t, fals)


@numba.njit(cache=True, inline="always")
def after_data(pending_theta, f, fals_log, t, fals, empty_now, always_switch, auto_reset, fallback):
    """The switching decision once the sample's strips were given to the estimator.

    Parameters
    ----------
    pending_theta : float64 array (n,)
        ``SwitchState.pending_theta`` (modified in place).
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    fals_log : float64 array (cap, 2)
        ``SwitchState.fals_log``.
    t : float
        Sample time.
    fals : bool
        :func:`sample_falsified` of this sample.
    empty_now : bool
        Whether a strip of this sample emptied the estimator's set (logged by
        the caller with :func:`log_inconsistent`).
    always_switch : bool
        Certainty equivalence (a new centre every sample) instead of falsification.
    auto_reset : bool
        Whether the estimator restarted itself after the empty set (then
        switching goes on; otherwise it freezes until the next reset).
    fallback : float64 array (n,)
        Safe parameter scheduled after an empty set (enters at the next sample).

    Returns
    -------
    int
        :data:`FALLBACK` (empty set without ``auto_reset``: :func:`enter_fallback`
        done), :data:`NEED_CENTRE` (:func:`wants_centre`, or an empty set with
        ``auto_reset``: :func:`restart_centre`; :func:`start_centre` done:
        compute a centre and pass it to :func:`accept_centre`) or :data:`NOTHING`.
    """
    if empty_now:
        if auto_reset:
            restart_centre(f, fals_log, t, fals)
            return NEED_CENTRE
        enter_fallback(pending_theta, f, t, fallback, auto_reset)
        return FALLBACK
    if wants_centre(f, fals, always_switch):
        start_centre(f, fals_log, t, fals)
        return NEED_CENTRE
    return NOTHING


@numba.njit(cache=True, inline="always")
def accept_centre(pending_theta, f, centre_log, t, c, lower, upper, due, flops, wall, iterations, feed_wall):
    """Log a centre computed at ``t``; if finite, clip it into ``[lower, upper]`` and schedule it at ``due``.

    Parameters
    ----------
    pending_theta : float64 array (n,)
        ``SwitchState.pending_theta`` (modified in place).
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    centre_log : float64 array (cap, 6)
        ``SwitchState.centre_log``.
    t : float
        Time of the computation.
    c : float64 array (n,)
        The estimator's centre.
    lower, upper : float64 arrays (n,)
        The prior box.
    due : float
        Time from which the centre is used.
    flops, wall, iterations, feed_wall : float
        Costs logged with it (estimated flops, wall time in s, LP iterations
        or -1, wall time of feeding the strips in s; NaN when not measured).

    Returns
    -------
    bool
        Whether the centre was finite (otherwise the parameter in the loop is kept).
    """
    ok = True
    for j in range(c.shape[0]):
        if not abs(c[j]) < math.inf:
            ok = False
    n = f.n_centre
    centre_log[n, _C_T] = t
    centre_log[n, _C_FLOPS] = flops
    centre_log[n, _C_WALL] = wall
    centre_log[n, _C_ITER] = iterations
    centre_log[n, _C_FEED] = feed_wall
    centre_log[n, _C_OK] = 1.0 if ok else 0.0
    f.n_centre = n + 1
    if ok:
        for j in range(c.shape[0]):
            v = c[j]
            if v < lower[j]:
                v = lower[j]
            if v > upper[j]:
                v = upper[j]
            pending_theta[j] = v
        f.pending = True
        f.due = due
    return ok


@numba.njit(cache=True, inline="always")
def replay_allowed(f, t_sample):
    """Whether an automatic restart may re-apply the sample taken at ``t_sample``.

    After an automatic restart (``auto_reset``: a strip emptied the set, the
    estimator went back to its prior and took the offending strip), the most
    recent samples are re-applied, newest first: the samples between a load
    jump and its detection belong to the new load. Only samples taken since the
    last reset or restart (``f.replay_from``) qualify: older ones were
    discarded on purpose or belong to an earlier load.

    Parameters
    ----------
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]``.
    t_sample : float
        Time of the candidate sample (s).

    Returns
    -------
    bool
    """
    return t_sample >= f.replay_from - config.DUE_TIME_TOL


@numba.njit(cache=True, inline="always")
def reset_event(f, reset_log, t):
    """A commanded reset at ``t`` (the estimator's data were discarded): unfreeze, log it.

    The samples before ``t`` are no longer re-applied by an automatic restart
    (``f.replay_from = t``, see :func:`replay_allowed`).

    Parameters
    ----------
    f : FLAGS_DTYPE record
        ``SwitchState.f[0]`` (modified in place).
    reset_log : float64 array (cap,)
        ``SwitchState.reset_log``.
    t : float
        Time of the reset.
    """
    f.frozen = False
    f.replay_from = t
    n = f.n_reset
    reset_log[n] = t
    f.n_reset = n + 1
