"""A one-degree-of-freedom link with viscous and Coulomb friction and gravity.

.. math::

    J \\ddot q + b \\dot q + f_c\\, \\mathrm{sign}(\\dot q) + m g l \\sin q = u,
    \\qquad \\theta = [J, b, f_c, mgl],

so the regressor row is ``[qdd, qd, sign(qd), sin q]``. ``q = 0`` is the link
hanging straight down (gravity pulls back towards it when ``mgl > 0``);
``sign(0) = 0`` (Coulomb friction is not modelled at rest: no stiction).

Kernels follow the mechanical-plant signature of
:mod:`setmembership.plants.base` with ``n_dof = 1``: ``q``, ``qd``, ``qdd``,
``tau`` are arrays of shape (1,), the regressor has shape (1, 4).
"""

import math

import numba
import numpy as np

from .. import config
from .._validation import as_float_array, as_kernel_vector, as_nonnegative_scalar, as_vector
from .base import OK, SINGULAR_INERTIA, MechanicalPlantMethods

__all__ = [
    "single_link_regressor_into",
    "single_link_forward_dynamics_into",
    "single_link_regressor_stack_into",
    "SingleLink",
]


@numba.njit(cache=True)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@numba.njit(cache=True)
def single_link_regressor_into(q, qd, qdd, out):
    """Write the regressor row ``[qdd, qd, sign(qd), sin q]`` into ``out``.

    Parameters
    ----------
    q, qd, qdd : ndarray, shape (1,)
    out : ndarray, shape (1, 4)

    Returns
    -------
    int
        ``OK``.
    """
    out[0, 0] = qdd[0]
    out[0, 1] = qd[0]
    out[0, 2] = _sign(qd[0])
    out[0, 3] = math.sin(q[0])
    return OK


@numba.njit(cache=True)
def single_link_forward_dynamics_into(theta, q, qd, tau, out):
    """Write ``qdd = (tau - b qd - fc sign(qd) - mgl sin q) / J`` into ``out``.

    Parameters
    ----------
    theta : ndarray, shape (4,)
        ``[J, b, fc, mgl]``.
    q, qd, tau : ndarray, shape (1,)
    out : ndarray, shape (1,)

    Returns
    -------
    int
        ``OK``, or ``SINGULAR_INERTIA`` (``out`` untouched) when ``J <= 0``.
    """
    if not theta[0] > 0.0:
        return SINGULAR_INERTIA
    out[0] = (tau[0] - theta[1] * qd[0] - theta[2] * _sign(qd[0]) - theta[3] * math.sin(q[0])) / theta[0]
    return OK


@numba.njit(cache=True)
def single_link_regressor_stack_into(q, qd, qdd, out):
    """Stack the regressor rows of a record: row ``k`` from sample ``k``.

    Parameters
    ----------
    q, qd, qdd : ndarray, shape (N, 1)
    out : ndarray, shape (N, 4)

    Returns
    -------
    int
        ``OK``.
    """
    for k in range(q.shape[0]):
        single_link_regressor_into(q[k], qd[k], qdd[k], out[k : k + 1])
    return OK



def _state(x, name):
    return as_vector(x, name, 1)



class SingleLink(MechanicalPlantMethods):
    """One link with friction and gravity as a :class:`~setmembership.plants.base.MechanicalPlant`.

    Stateless; all joint quantities are arrays of shape (1,) (strict shapes, as
    for the two-link arm with ``n_dof = 1``).

    Attributes
    ----------
    n_params : int
        4 (``[J, b, fc, mgl]``).
    n_outputs : int
        1.
    n_dof : int
        1.
    parameter_names : tuple of str
        ``("J", "b", "fc", "mgl")``: inertia, viscous and Coulomb friction, gravity torque amplitude.
    """

    n_params = 4
    n_outputs = 1
    n_dof = 1
    #: Names of the entries of ``theta``.
    parameter_names = ("J", "b", "fc", "mgl")
    _regressor_stack = staticmethod(single_link_regressor_stack_into)

    def __repr__(self):
        return "SingleLink()"

    @staticmethod
    def theta_from_physical(mass, com_distance, inertia_com=0.0, viscous=0.0, coulomb=0.0, g=config.STANDARD_GRAVITY):
        """``theta = [J, b, fc, mgl]`` from the physical description.

        .. math::

            J = I_c + m l^2, \\qquad mgl = m g l

        Parameters
        ----------
        mass : float
            Link mass ``m`` (>= 0).
        com_distance : float
            Distance ``l`` from the joint to the centre of mass (>= 0).
        inertia_com : float, optional
            Inertia about the centre of mass ``I_c`` (>= 0).
        viscous, coulomb : float, optional
            Friction coefficients ``b`` and ``fc`` (>= 0).
        g : float, optional
            Gravity (default ``config.STANDARD_GRAVITY``).

        Returns
        -------
        theta : ndarray, shape (4,)
        """
        m = as_nonnegative_scalar(mass, "mass")
        l = as_nonnegative_scalar(com_distance, "com_distance")
        ic = as_nonnegative_scalar(inertia_com, "inertia_com")
        b = as_nonnegative_scalar(viscous, "viscous")
        fc = as_nonnegative_scalar(coulomb, "coulomb")
        g = as_nonnegative_scalar(g, "g")
        return np.array([ic + m * l * l, b, fc, m * g * l])

    def regressor(self, q, qd, qdd):
        """Regressor ``[[qdd, qd, sign(qd), sin q]]``, shape (1, 4)."""
        q, qd, qdd = _state(q, "q"), _state(qd, "qd"), _state(qdd, "qdd")
        out = np.empty((1, 4))
        single_link_regressor_into(q, qd, qdd, out)
        return out

    def forward_dynamics(self, theta, q, qd, tau):
        """Acceleration ``qdd = (tau - b qd - fc sign(qd) - mgl sin q) / J``, shape (1,).

        Raises
        ------
        ValueError
            Bad input, or ``J = theta[0] <= 0``.
        """
        th, q, qd, tau = as_kernel_vector(theta, "theta", 4), _state(q, "q"), _state(qd, "qd"), _state(tau, "tau")
        out = np.empty(1)
        if single_link_forward_dynamics_into(th, q, qd, tau, out) != OK:
            raise ValueError(f"theta[0] (the inertia J) must be > 0, got {th[0]}")
        return out

    @staticmethod
    def is_physical(theta):
        """Whether ``theta = [J, b, fc, mgl]`` is physical: ``J > 0``, ``b, fc >= 0``.

        Parameters
        ----------
        theta : array_like, shape (4,)

        Returns
        -------
        bool
        """
        th = as_kernel_vector(theta, "theta", 4)
        return bool(th[0] > 0.0 and th[1] >= 0.0 and th[2] >= 0.0)

    @staticmethod
    def safe_parameter(lower, upper):
        """The parameter an empty unfalsified set falls back to: the box's lower corner (least inertia, no friction).

        Parameters
        ----------
        lower, upper : array_like, shape (4,)
            The prior box.

        Returns
        -------
        ndarray, shape (4,)
        """
        lower = as_kernel_vector(lower, "lower", 4)
        upper = as_kernel_vector(upper, "upper", 4)
        return np.clip(lower.copy(), lower, upper)

    @classmethod
    def payload_theta(cls, mass, com_distance, inertia_com=0.0, viscous=0.0, coulomb=0.0):
        """True parameter of the link carrying ``mass``: :meth:`theta_from_physical` (standard gravity).

        Parameters
        ----------
        mass, com_distance, inertia_com, viscous, coulomb : float
            As for :meth:`theta_from_physical`.

        Returns
        -------
        ndarray, shape (4,)
        """
        return cls.theta_from_physical(mass, com_distance, inertia_com, viscous, coulomb)

    @staticmethod
    def physical_prior_box(bound=config.PRIOR_BOUND, min_inertia=config.PRIOR_MIN_INERTIA):
        """Prior box ``J in [min_inertia, bound]``, ``b, fc, mgl in [0, bound]``.

        Friction coefficients and ``mgl`` (with ``q = 0`` hanging down) are
        non-negative; ``J >= min_inertia > 0`` keeps the forward dynamics
        defined and excludes ``theta = 0``.

        Returns
        -------
        lower, upper : ndarray, shape (4,)
        """
        bound = float(as_float_array(bound, "bound", ndim=0))
        min_inertia = float(as_float_array(min_inertia, "min_inertia", ndim=0))
        if not min_inertia > 0.0:
            raise ValueError(f"min_inertia must be > 0, got {min_inertia}")
        if not bound > min_inertia:
            raise ValueError(f"bound must exceed min_inertia = {min_inertia}, got {bound}")
        return np.array([min_inertia, 0.0, 0.0, 0.0]), np.full(4, bound)
