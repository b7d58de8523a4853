"""The linear-in-parameter plant protocol.

Every plant in :mod:`setmembership.plants` is *linear in its parameters*: for
each sample it gives a regressor matrix ``Phi`` (``n_outputs x n_params``) and a
measured output ``y`` (``n_outputs``) with

.. math::

    y = \\Phi \\, \\theta + v, \\qquad |v_i| \\le \\gamma_i .

Each row of ``Phi`` with its entry of ``y`` is one strip of the set-membership
estimators, so an estimator is driven by *any* plant without plant-specific
code::

    Phi, y = plant.measurement(*sample)      # Phi (n_outputs, n_params), y (n_outputs,)
    statuses = estimator.update(Phi, y, bound)

    Phi, y = plant.record(*signals)          # whole record, rows stacked sample by sample
    statuses = estimator.update_batch(Phi, y, bound)

The protocol is a :class:`typing.Protocol` (structural typing), not an abstract
base class: a user's plant needs no inheritance from this library, only the
attributes and methods below. ``isinstance(obj, LinearInParameterPlant)`` checks
that they are present (not their signatures).

What ``sample`` and ``signals`` are depends on the kind of plant:

* mechanical plants (:class:`MechanicalPlant`: the two-link arm, the single
  link): ``sample = (q, qd, qdd, tau)`` with vectors of length ``n_dof``, and
  ``Phi = regressor(q, qd, qdd)``, ``y = tau``. The true dynamics for
  simulation is ``forward_dynamics(theta, q, qd, tau) -> qdd``.
* input-output models (:class:`~setmembership.plants.arx.ARXModel`):
  ``sample = (y_past, u_past, y)``; the true dynamics is
  ``simulate(theta, u, noise) -> y``.

Numba kernels of mechanical plants share one signature so that a jitted
simulator can take them interchangeably::

    regressor_into(q, qd, qdd, out)              out (n_dof, n_params)
    forward_dynamics_into(theta, q, qd, tau, out) out (n_dof,)

and return an ``int`` status: :data:`OK` or :data:`SINGULAR_INERTIA`.
"""

from typing import Protocol, runtime_checkable

import numpy as np

from .._validation import as_kernel_vector, as_matrix, as_vector

__all__ = [
    "OK",
    "SINGULAR_INERTIA",
    "LinearInParameterPlant",
    "MechanicalPlant",
    "stack_measurements",
    "parameter_names",
]

#: Kernel status: the output was written.
OK = 0
#: Kernel status: the inertia matrix of the given parameter is not positive
#: definite (the forward dynamics is undefined or unphysical); ``out`` untouched.
SINGULAR_INERTIA = 1


@runtime_checkable
class LinearInParameterPlant(Protocol):
    """A plant whose output is linear in the parameter vector ``theta``.

    Attributes
    ----------
    n_params : int
        Length ``n`` of ``theta``.
    n_outputs : int
        Rows ``m`` of the regressor matrix per sample (one strip each).

    Methods
    -------
    measurement(*sample) -> (Phi, y)
        One sample: ``Phi`` of shape ``(n_outputs, n_params)``, ``y`` of shape
        ``(n_outputs,)``, both new float64 arrays, with ``y = Phi theta + v``.
    record(*signals) -> (Phi, y)
        A whole record: ``Phi`` of shape ``(N * n_outputs, n_params)`` and ``y``
        of shape ``(N * n_outputs,)``, the rows of sample ``k`` at
        ``k * n_outputs ... (k + 1) * n_outputs - 1``.
    """

    n_params: int
    n_outputs: int

    def measurement(self, *sample):  # pragma: no cover - protocol
        ...

    def record(self, *signals):  # pragma: no cover - protocol
        ...


@runtime_checkable
class MechanicalPlant(LinearInParameterPlant, Protocol):
    """A rigid-body plant ``H(theta, q) qdd + n(theta, q, qd) = tau`` linear in ``theta``.

    Attributes
    ----------
    n_dof : int
        Number of joints; ``q``, ``qd``, ``qdd`` and ``tau`` have this length
        and ``n_outputs == n_dof``.

    Methods
    -------
    regressor(q, qd, qdd) -> ndarray, shape (n_dof, n_params)
        ``Y`` with ``Y theta = tau`` (the inverse dynamics).
    forward_dynamics(theta, q, qd, tau) -> ndarray, shape (n_dof,)
        ``qdd`` produced by torque ``tau`` (the true dynamics for simulation).
    measurement(q, qd, qdd, tau) -> (Phi, y)
        ``(regressor(q, qd, qdd), tau)``.
    record(q, qd, qdd, tau) -> (Phi, y)
        Arrays of shape ``(N, n_dof)``; rows stacked sample by sample.
    """

    n_dof: int

    def regressor(self, q, qd, qdd):  # pragma: no cover - protocol
        ...

    def forward_dynamics(self, theta, q, qd, tau):  # pragma: no cover - protocol
        ...


def parameter_names(plant):
    """The names of the entries of ``theta`` of ``plant``, for reports.

    Every plant of the library has a ``parameter_names`` attribute (a tuple of
    ``n_params`` strings); the protocol does not require it, so a user's plant
    without one gets ``("theta1", ..., "theta<n>")``.

    Parameters
    ----------
    plant : LinearInParameterPlant

    Returns
    -------
    tuple of str, length ``plant.n_params``

    Raises
    ------
    ValueError
        The plant's ``parameter_names`` does not have ``n_params`` entries.
    """
    n = int(plant.n_params)
    names = getattr(plant, "parameter_names", None)
    if names is None:
        return tuple(f"theta{i + 1}" for i in range(n))
    names = tuple(str(x) for x in names)
    if len(names) != n:
        raise ValueError(f"plant.parameter_names has {len(names)} entries; expected n_params = {n}")
    return names


def stack_measurements(plant, samples):
    """Stack ``plant.measurement(*s)`` over an iterable of samples.

    Parameters
    ----------
    plant : LinearInParameterPlant
        Any plant of the protocol.
    samples : iterable of tuple
        Each item is the argument tuple of ``plant.measurement``.

    Returns
    -------
    Phi : ndarray, shape (N * plant.n_outputs, plant.n_params)
        Regressor rows, sample by sample.
    y : ndarray, shape (N * plant.n_outputs,)
        Measured outputs.

    Notes
    -----
    A convenience for plain Python loops; the plants' ``record`` methods do the
    same for whole arrays in numba.
    """
    n, m = int(plant.n_params), int(plant.n_outputs)
    phis, ys = [], []
    for s in samples:
        Phi, y = plant.measurement(*s)
        if Phi.shape != (m, n) or y.shape != (m,):
            raise ValueError(
                f"plant.measurement returned shapes {Phi.shape}, {y.shape}; expected {(m, n)}, {(m,)}"
            )
        phis.append(Phi)
        ys.append(y)
    if not phis:
        return np.empty((0, n)), np.empty(0)
    return np.ascontiguousarray(np.vstack(phis)), np.ascontiguousarray(np.concatenate(ys))


class MechanicalPlantMethods:
    """The protocol methods every mechanical plant shares, written once.

    A plant class sets ``n_params``, ``n_dof``, a ``regressor(q, qd, qdd)``
    method and ``_regressor_stack`` (its numba kernel
    ``(Q, QD, QDD, out)`` filling ``out`` of shape ``(N n_dof, n_params)``, as a
    ``staticmethod``), and inherits :meth:`inverse_dynamics`,
    :meth:`measurement` and :meth:`record`.
    """

    def inverse_dynamics(self, theta, q, qd, qdd):
        """Torque ``tau = Y(q, qd, qdd) theta`` of parameter ``theta``, shape (n_dof,).

        Parameters
        ----------
        theta : array_like, shape (n_params,)
        q, qd, qdd : array_like, shape (n_dof,)
            Joint positions, velocities and accelerations.
        """
        th = as_kernel_vector(theta, "theta", self.n_params)
        return self.regressor(q, qd, qdd) @ th

    def measurement(self, q, qd, qdd, tau):
        """One sample as strips: ``(Phi, y) = (regressor(q, qd, qdd), tau)``.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n_dof,)
            Joint positions, velocities and accelerations.
        tau : array_like, shape (n_dof,)
            The torque the estimator should see (commanded or applied: the
            caller's choice).

        Returns
        -------
        Phi : ndarray, shape (n_dof, n_params)
        y : ndarray, shape (n_dof,)
            A copy of ``tau``.
        """
        Phi = self.regressor(q, qd, qdd)
        return Phi, as_vector(tau, "tau", self.n_dof).copy()

    def record(self, q, qd, qdd, tau):
        """A whole record as strips.

        Parameters
        ----------
        q, qd, qdd, tau : array_like, shape (N, n_dof)
            One sample per row.

        Returns
        -------
        Phi : ndarray, shape (N n_dof, n_params)
            Rows ``n_dof k ... n_dof k + n_dof - 1`` are the regressor of sample ``k``.
        y : ndarray, shape (N n_dof,)
            ``tau`` flattened sample by sample.
        """
        d = self.n_dof
        q = as_matrix(q, "q", (None, d))
        n = q.shape[0]
        qd = as_matrix(qd, "qd", (n, d))
        qdd = as_matrix(qdd, "qdd", (n, d))
        tau = as_matrix(tau, "tau", (n, d))
        out = np.empty((d * n, self.n_params))
        self._regressor_stack(q, qd, qdd, out)
        return out, tau.reshape(-1).copy()
