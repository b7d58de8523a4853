"""The computed-torque law of the seed paper for the two-link arm (SPEC §3).

For a candidate parameter :math:`\\theta`, tracking error :math:`e = q_d - q`
and design gain :math:`\\lambda > 0`

.. math::

    u = H(\\theta, q)\\,[\\ddot q_d + 2\\lambda \\dot e + \\lambda^2 e]
        + C(\\theta, q, \\dot q)\\,\\dot q .

With the true parameter the closed loop is :math:`\\ddot e + 2\\lambda\\dot e +
\\lambda^2 e = 0` (a double pole at :math:`-\\lambda`). The residual
:math:`u - Y(q, \\dot q, \\ddot q)\\,\\theta = H(\\theta, q)(v - \\ddot q)`, with
:math:`v` the bracket above, is the performance signal of unfalsified control:
it is zero exactly when the arm accelerates as the law intended.

:func:`computed_torque_into` is the allocation-free numba kernel (used by the
simulator's jitted loop); :func:`computed_torque` is the validated wrapper and
:class:`ComputedTorqueController` a fixed-parameter controller (the
non-adaptive baseline, e.g. with the true parameters).
"""

import numba
import numpy as np

from .._validation import as_positive, as_vector
from ..plants.two_link import coriolis_into, inertia_into

__all__ = ["computed_torque_into", "computed_torque", "ComputedTorqueController"]


@numba.njit(cache=True)
def computed_torque_into(theta, q, qd, q_des, qd_des, qdd_des, lam, work, out):
    """Computed-torque law, written into ``out``.

    Parameters
    ----------
    theta : float64 array (4,)
        Candidate parameter.
    q, qd : float64 arrays (2,)
        Joint angles and velocities.
    q_des, qd_des, qdd_des : float64 arrays (2,)
        Desired trajectory and its first two derivatives.
    lam : float
        Design gain :math:`\\lambda > 0`.
    work : float64 array (2, 2, 2)
        Scratch: ``work[0]`` receives :math:`H`, ``work[1]`` receives :math:`C`.
    out : float64 array (2,)
        Receives :math:`u`.

    Returns
    -------
    int
        0 (the plant kernels' ``OK``); the law needs no inverse, so it is
        defined for any ``theta``.
    """
    H = work[0]
    C = work[1]
    inertia_into(theta, q, H)
    coriolis_into(theta, q, qd, C)
    lam2 = lam * lam
    v0 = qdd_des[0] + 2.0 * lam * (qd_des[0] - qd[0]) + lam2 * (q_des[0] - q[0])
    v1 = qdd_des[1] + 2.0 * lam * (qd_des[1] - qd[1]) + lam2 * (q_des[1] - q[1])
    out[0] = H[0, 0] * v0 + H[0, 1] * v1 + C[0, 0] * qd[0] + C[0, 1] * qd[1]
    out[1] = H[1, 0] * v0 + H[1, 1] * v1 + C[1, 0] * qd[0] + C[1, 1] * qd[1]
    return 0


def computed_torque(theta, q, qd, q_des, qd_des, qdd_des, lam=20.0):
    """Computed-torque law :math:`u = H(\\theta,q)[\\ddot q_d + 2\\lambda\\dot e + \\lambda^2 e] + C\\dot q`.

    Parameters
    ----------
    theta : array_like (4,)
        Candidate parameter of the two-link arm (SPEC §2).
    q, qd : array_like (2,)
        Joint angles (rad) and velocities (rad/s).
    q_des, qd_des, qdd_des : array_like (2,)
        Desired angles, velocities and accelerations.
    lam : float
        Design gain :math:`\\lambda > 0` (1/s).

    Returns
    -------
    u : ndarray (2,)
        Joint torques.
    """
    theta = as_vector(theta, "theta", 4)
    q = as_vector(q, "q", 2)
    qd = as_vector(qd, "qd", 2)
    q_des = as_vector(q_des, "q_des", 2)
    qd_des = as_vector(qd_des, "qd_des", 2)
    qdd_des = as_vector(qdd_des, "qdd_des", 2)
    lam = float(as_positive(lam, "lam", ndim=0))
    out = np.empty(2)
    computed_torque_into(theta, q, qd, q_des, qd_des, qdd_des, lam, np.empty((2, 2, 2)), out)
    return out


class ComputedTorqueController:
    """Computed-torque control with a fixed parameter (no adaptation).

    The non-adaptive reference: with ``theta`` equal to the true parameter it
    is the ideal the adaptive controllers are measured against.

    Parameters
    ----------
    theta : array_like (4,)
        Parameter used in the law.
    lam : float
        Design gain :math:`\\lambda > 0`.
    """

    def __init__(self, theta, lam=20.0):
        self.theta = as_vector(theta, "theta", 4).copy()
        self.lam = float(as_positive(lam, "lam", ndim=0))

    def control(self, q, qd, q_des, qd_des, qdd_des):
        """Torque of the law for the current state (see :func:`computed_torque`).

        Parameters
        ----------
        q, qd : array_like (2,)
            Measured joint angles and velocities.
        q_des, qd_des, qdd_des : array_like (2,)
            Desired angles, velocities and accelerations.

        Returns
        -------
        u : ndarray (2,)
        """
        return computed_torque(self.theta, q, qd, q_des, qd_des, qdd_des, self.lam)

    def reset(self):
        """Nothing to reset (kept for the common controller interface)."""

    def __repr__(self):
        return f"ComputedTorqueController(theta={self.theta.tolist()}, lam={self.lam})"
