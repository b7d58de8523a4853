"""A rejected batch (an invalid row after valid ones) leaves every estimator exactly as it was.

Every row of a batch is checked before the first update, so a NaN, an inf or a
bad bound in a late row must leave the state and the counts unchanged, bit for
bit, under every inconsistency policy. The batch kernels once counted the
statuses of rows they never wrote (scratch from ``np.empty``) and used them as
indices: the counts grew and the heap was written. The scratch is filled with
junk before each call here so that such a read would show.
"""

import pickle

import numpy as np
import pytest

from setmembership import (EllipsoidEstimator, ExactPolytopeEstimator, ParallelotopeEstimator, PolytopeEstimator,
                           ValidatedEstimator)
from setmembership.sets import Box, Ellipsoid

N_PARAMS = 3
THETA = np.array([0.3, -0.2, 0.5])
POLICIES = ("raise", "status", "reset")
DRIFTS = {"none": None, "box": 1e-3, "ellipsoid": Ellipsoid(np.zeros(N_PARAMS), 1e-6 * np.eye(N_PARAMS))}


def _record(m, seed=0):
    rng = np.random.default_rng(seed)
    Phi = rng.normal(size=(m, N_PARAMS))
    y = Phi @ THETA + rng.uniform(-0.1, 0.1, m)
    return Phi, y


def _bad_batches(m):
    """(name, Phi, y, bound) with a fault in the last row; one also has an inconsistent row early."""
    Phi, y = _record(m, seed=1)
    out = []
    P = Phi.copy()
    P[m - 1, 0] = np.nan
    out.append(("nan phi", P, y, 0.1))
    P = Phi.copy()
    P[m - 1, 2] = np.inf
    out.append(("inf phi", P, y, 0.1))
    Y = y.copy()
    Y[m - 1] = -np.inf
    out.append(("inf y", Phi, Y, 0.1))
    b = np.full(m, 0.1)
    b[m - 1] = 0.0
    out.append(("zero bound", Phi, y, b))
    b = np.full(m, 0.1)
    b[m - 1] = np.nan
    Y = y.copy()
    Y[3] += 1e3  # inconsistent with everything: the policy's path, had the batch been accepted
    out.append(("nan bound after an inconsistent row", Phi, Y, b))
    return out


def _snapshot(est):
    if isinstance(est, EllipsoidEstimator):
        return (est._state[:est._n_state].tobytes(), est._counts.tobytes(), est._prior.tobytes())
    if isinstance(est, ValidatedEstimator):
        d = {k: v for k, v in est.__dict__.items() if k not in ("_backup", "_backup_counts",
                                                                "ellipsoid_estimator", "polytope_estimator")}
        return (_snapshot(est.ellipsoid_estimator), pickle.dumps(est.polytope_estimator), pickle.dumps(d))
    return pickle.dumps(est)


def _junk(m):
    # int8 scratch of the same size, full of a status code that does not exist
    for _ in range(3):
        junk = np.full(m, 100, np.int8)
        del junk


def _assert_rejected_unchanged(est, m=400, repeats=12):
    Phi, y = _record(60)
    est.update_batch(Phi, y, 0.1)  # some history first
    before = _snapshot(est)
    counts = dict(est.counts)
    for _ in range(repeats):
        for name, P, Y, b in _bad_batches(m):
            _junk(m)
            with pytest.raises(ValueError):
                est.update_batch(P, Y, b)
            assert est.counts == counts, name
            assert _snapshot(est) == before, name
    # and the estimator still works
    est.update_batch(*_record(20, seed=5), 0.1)


@pytest.mark.parametrize("drift", list(DRIFTS))
@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("method", ["min-volume", "min-trace", "dasgupta-huang"])
def test_ellipsoid_rejected_batch(method, policy, drift):
    est = EllipsoidEstimator.from_box(-np.ones(N_PARAMS), np.ones(N_PARAMS), method=method,
                                      on_inconsistent=policy, drift=DRIFTS[drift])
    _assert_rejected_unchanged(est, m=2000, repeats=8)


@pytest.mark.parametrize("drift", list(DRIFTS))
@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("method", ["min-volume", "dasgupta-huang"])
def test_validated_rejected_batch(method, policy, drift):
    est = ValidatedEstimator(Box(-np.ones(N_PARAMS), np.ones(N_PARAMS)), method=method, on_inconsistent=policy,
                             drift=DRIFTS[drift])
    _assert_rejected_unchanged(est, repeats=4)


@pytest.mark.parametrize("drift", ["none", "box"])
@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("make", [
    lambda **kw: ParallelotopeEstimator(-np.ones(N_PARAMS), np.ones(N_PARAMS), **kw),
    lambda **kw: PolytopeEstimator(Box(-np.ones(N_PARAMS), np.ones(N_PARAMS)), **kw),
    lambda **kw: ExactPolytopeEstimator(-np.ones(N_PARAMS), np.ones(N_PARAMS), **kw),
], ids=["parallelotope", "polytope", "exact-polytope"])
def test_polytopes_rejected_batch(make, policy, drift):
    est = make(on_inconsistent=policy, drift=DRIFTS[drift])
    _assert_rejected_unchanged(est, repeats=3)


def test_kernel_counts_only_written_statuses():
    """The packed rows kernel on a batch rejected at its last row: counts untouched whatever the scratch held."""
    from setmembership import kernels

    est = EllipsoidEstimator.from_box(-np.ones(N_PARAMS), np.ones(N_PARAMS), on_inconsistent="status")
    Phi, y = _record(500)
    Phi[-1, 1] = np.nan
    state = est._state
    for fill in (0, 5, 100, -100, 127):
        statuses = np.full(500, fill, np.int8)
        counts = state[est._n_state:est._n_state + kernels.N_COUNTS].copy()
        stop = kernels._packed_update_rows(state, Phi, y, np.full(500, 0.1), statuses, *est._rows_args)
        assert stop == 499 and statuses[499] == kernels.INVALID_INPUT
        np.testing.assert_array_equal(state[est._n_state:est._n_state + kernels.N_COUNTS], counts)


def test_empty_batch_writes_no_status():
    from setmembership import kernels

    n = N_PARAMS
    c, ud, aux = np.zeros(n), np.eye(n), np.ones(1)
    work = kernels.workspace(n)
    st = np.zeros(0, np.int8)
    empty = np.zeros((0, n))
    assert kernels.ud_update_rows_drift(c, ud, aux, empty, np.zeros(0), np.zeros(0), -np.ones(n), 1, 0,
                                        kernels.MIN_VOLUME, True, 0.0, True, True, st, work) == -1
    assert kernels.ellipsoid_update_rows(c, -np.eye(n), aux, empty, np.zeros(0), np.zeros(0), kernels.MIN_VOLUME,
                                         True, 0.0, True, True, st, work) == -1
