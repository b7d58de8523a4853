"""The planar two-link arm of Tsao and Safonov's paper (horizontal plane, no gravity).

Dynamics, with ``q`` the joint angles and ``theta`` the four lumped parameters:

.. math::

    H(\\theta, q)\\, \\ddot q + C(\\theta, q, \\dot q)\\, \\dot q = \\tau

    H_{11} = \\theta_1 + 2\\theta_3 \\cos q_2 + 2\\theta_4 \\sin q_2, \\quad
    H_{12} = H_{21} = \\theta_2 + \\theta_3 \\cos q_2 + \\theta_4 \\sin q_2, \\quad
    H_{22} = \\theta_2

    h = \\theta_3 \\sin q_2 - \\theta_4 \\cos q_2, \\qquad
    C = \\begin{pmatrix} -h \\dot q_2 & -h (\\dot q_1 + \\dot q_2) \\\\ h \\dot q_1 & 0 \\end{pmatrix}

and ``H qdd + C qd = Y(q, qd, qdd) theta`` with the 2x4 regressor ``Y``.

The module-level numba kernels are allocation-free, write into preallocated
``out`` arrays and return an ``int`` status (:data:`~setmembership.plants.base.OK`
or :data:`~setmembership.plants.base.SINGULAR_INERTIA`). They do no input
checking: pass C-contiguous float64 arrays of the documented shapes.
:class:`TwoLinkArm` wraps them with validation and returns new arrays.
"""

import math

import numba
import numpy as np

from .. import config
from .._validation import as_float_array, as_kernel_vector, as_nonnegative_scalar, as_vector
from .base import OK, SINGULAR_INERTIA, MechanicalPlantMethods

__all__ = [
    "inertia_into",
    "coriolis_into",
    "regressor_into",
    "slotine_li_regressor_into",
    "forward_dynamics_into",
    "regressor_stack_into",
    "theta_from_physical",
    "TwoLinkArm",
]


# ---------------------------------------------------------------------------
# numba kernels
# ---------------------------------------------------------------------------


@numba.njit(cache=True)
def inertia_into(theta, q, out):
    """Write the inertia matrix ``H(theta, q)`` into ``out``.

    Parameters
    ----------
    theta : ndarray, shape (4,)
    q : ndarray, shape (2,)
        Joint angles (only ``q[1]`` enters).
    out : ndarray, shape (2, 2)
        Overwritten with ``H``.

    Returns
    -------
    int
        ``OK``.
    """
    a = theta[2] * math.cos(q[1]) + theta[3] * math.sin(q[1])
    out[0, 0] = theta[0] + 2.0 * a
    out[0, 1] = theta[1] + a
    out[1, 0] = theta[1] + a
    out[1, 1] = theta[1]
    return OK


@numba.njit(cache=True)
def coriolis_into(theta, q, qd, out):
    """Write the Coriolis/centrifugal matrix ``C(theta, q, qd)`` into ``out``.

    ``C = [[-h qd2, -h (qd1 + qd2)], [h qd1, 0]]`` with
    ``h = th3 sin q2 - th4 cos q2``; ``dH/dt - 2C`` is skew-symmetric.

    Parameters
    ----------
    theta : ndarray, shape (4,)
    q, qd : ndarray, shape (2,)
    out : ndarray, shape (2, 2)

    Returns
    -------
    int
        ``OK``.
    """
    h = theta[2] * math.sin(q[1]) - theta[3] * math.cos(q[1])
    out[0, 0] = -h * qd[1]
    out[0, 1] = -h * (qd[0] + qd[1])
    out[1, 0] = h * qd[0]
    out[1, 1] = 0.0
    return OK


@numba.njit(cache=True)
def regressor_into(q, qd, qdd, out):
    """Write the regressor ``Y(q, qd, qdd)`` (``Y theta = H qdd + C qd``) into ``out``.

    ::

        Y11 = qdd1   Y12 = qdd2
        Y13 = (2 qdd1 + qdd2) cos q2 - (2 qd1 qd2 + qd2^2) sin q2
        Y14 = (2 qdd1 + qdd2) sin q2 + (2 qd1 qd2 + qd2^2) cos q2
        Y21 = 0      Y22 = qdd1 + qdd2
        Y23 = qdd1 cos q2 + qd1^2 sin q2
        Y24 = qdd1 sin q2 - qd1^2 cos q2

    Parameters
    ----------
    q, qd, qdd : ndarray, shape (2,)
    out : ndarray, shape (2, 4)

    Returns
    -------
    int
        ``OK``.
    """
    c = math.cos(q[1])
    s = math.sin(q[1])
    acc = 2.0 * qdd[0] + qdd[1]
    vel = 2.0 * qd[0] * qd[1] + qd[1] * qd[1]
    v1 = qd[0] * qd[0]
    out[0, 0] = qdd[0]
    out[0, 1] = qdd[1]
    out[0, 2] = acc * c - vel * s
    out[0, 3] = acc * s + vel * c
    out[1, 0] = 0.0
    out[1, 1] = qdd[0] + qdd[1]
    out[1, 2] = qdd[0] * c + v1 * s
    out[1, 3] = qdd[0] * s - v1 * c
    return OK


@numba.njit(cache=True)
def slotine_li_regressor_into(q, qd, qr_d, qr_dd, out):
    """Write the Slotine-Li regressor ``Y_r`` (``Y_r theta = H qr_dd + C(q, qd) qr_d``).

    ::

        Y_r11 = qr_dd1   Y_r12 = qr_dd2
        Y_r13 = (2 qr_dd1 + qr_dd2) cos q2 - (qd2 qr_d1 + (qd1 + qd2) qr_d2) sin q2
        Y_r14 = (2 qr_dd1 + qr_dd2) sin q2 + (qd2 qr_d1 + (qd1 + qd2) qr_d2) cos q2
        Y_r21 = 0        Y_r22 = qr_dd1 + qr_dd2
        Y_r23 = qr_dd1 cos q2 + qd1 qr_d1 sin q2
        Y_r24 = qr_dd1 sin q2 - qd1 qr_d1 cos q2

    With ``qr_d = qd`` and ``qr_dd = qdd`` it equals :func:`regressor_into`.

    Parameters
    ----------
    q, qd : ndarray, shape (2,)
        Measured state.
    qr_d, qr_dd : ndarray, shape (2,)
        Reference velocity and acceleration.
    out : ndarray, shape (2, 4)

    Returns
    -------
    int
        ``OK``.
    """
    c = math.cos(q[1])
    s = math.sin(q[1])
    acc = 2.0 * qr_dd[0] + qr_dd[1]
    vel = qd[1] * qr_d[0] + (qd[0] + qd[1]) * qr_d[1]
    v1 = qd[0] * qr_d[0]
    out[0, 0] = qr_dd[0]
    out[0, 1] = qr_dd[1]
    out[0, 2] = acc * c - vel * s
    out[0, 3] = acc * s + vel * c
    out[1, 0] = 0.0
    out[1, 1] = qr_dd[0] + qr_dd[1]
    out[1, 2] = qr_dd[0] * c + v1 * s
    out[1, 3] = qr_dd[0] * s - v1 * c
    return OK


@numba.njit(cache=True)
def forward_dynamics_into(theta, q, qd, tau, out):
    """Write the joint acceleration ``qdd = H^-1 (tau - C qd)`` into ``out``.

    The 2x2 inverse is written out by hand (no allocation).

    Parameters
    ----------
    theta : ndarray, shape (4,)
    q, qd, tau : ndarray, shape (2,)
    out : ndarray, shape (2,)

    Returns
    -------
    int
        ``OK``, or ``SINGULAR_INERTIA`` (``out`` untouched) when ``H`` is not
        positive definite (``H22 <= 0`` or ``det H <= 0``).
    """
    c = math.cos(q[1])
    s = math.sin(q[1])
    a = theta[2] * c + theta[3] * s
    h = theta[2] * s - theta[3] * c
    h11 = theta[0] + 2.0 * a
    h12 = theta[1] + a
    h22 = theta[1]
    det = h11 * h22 - h12 * h12
    if not (h22 > 0.0 and det > 0.0):
        return SINGULAR_INERTIA
    # C qd = [-h (2 qd1 qd2 + qd2^2), h qd1^2]
    r0 = tau[0] + h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1])
    r1 = tau[1] - h * qd[0] * qd[0]
    out[0] = (h22 * r0 - h12 * r1) / det
    out[1] = (h11 * r1 - h12 * r0) / det
    return OK


@numba.njit(cache=True)
def regressor_stack_into(q, qd, qdd, out):
    """Stack the regressors of a record: rows ``2k, 2k+1`` are ``Y(q[k], qd[k], qdd[k])``.

    Parameters
    ----------
    q, qd, qdd : ndarray, shape (N, 2)
    out : ndarray, shape (2 N, 4)

    Returns
    -------
    int
        ``OK``.
    """
    for k in range(q.shape[0]):
        regressor_into(q[k], qd[k], qdd[k], out[2 * k : 2 * k + 2])
    return OK


# ---------------------------------------------------------------------------
# physical parameters
# ---------------------------------------------------------------------------



def theta_from_physical(me, Ie, *, m1=1.0, l1=1.0, I1=0.12, lc1=0.5, lce=0.6, delta_e=math.pi / 6):
    """Lumped parameters ``theta`` of the arm from its physical description.

    .. math::

        \\theta_1 = I_1 + m_1 l_{c1}^2 + I_e + m_e l_{ce}^2 + m_e l_1^2, \\quad
        \\theta_2 = I_e + m_e l_{ce}^2,

        \\theta_3 = m_e l_1 l_{ce} \\cos\\delta_e, \\quad
        \\theta_4 = m_e l_1 l_{ce} \\sin\\delta_e

    Parameters
    ----------
    me, Ie : float
        Mass and inertia (about its centre of mass) of link 2 with its end
        effector lumped in.
    m1, l1, I1, lc1 : float, optional
        Mass, length, inertia and centre-of-mass distance of link 1
        (defaults: the paper's arm, 1, 1, 0.12, 0.5).
    lce : float, optional
        Distance from joint 2 to the centre of mass of link 2 (default 0.6).
    delta_e : float, optional
        Angle (radians) of that centre of mass from the link-2 axis (default
        30 deg), measured towards negative ``q2``: the centre of mass of link 2
        lies at angle ``q1 + q2 - delta_e``, so ``H12 = th2 + me l1 lce cos(q2 - delta_e)``.

    Returns
    -------
    theta : ndarray, shape (4,)

    Raises
    ------
    ValueError
        A mass, inertia or length is negative or not finite (the message names it).
    """
    me = as_nonnegative_scalar(me, "me")
    Ie = as_nonnegative_scalar(Ie, "Ie")
    m1 = as_nonnegative_scalar(m1, "m1")
    l1 = as_nonnegative_scalar(l1, "l1")
    I1 = as_nonnegative_scalar(I1, "I1")
    lc1 = as_nonnegative_scalar(lc1, "lc1")
    lce = as_nonnegative_scalar(lce, "lce")
    delta_e = float(as_float_array(delta_e, "delta_e", ndim=0))
    th2 = Ie + me * lce**2
    th1 = I1 + m1 * lc1**2 + th2 + me * l1**2
    r = me * l1 * lce
    return np.array([th1, th2, r * math.cos(delta_e), r * math.sin(delta_e)])



def _state(x, name):
    return as_vector(x, name, 2)


class TwoLinkArm(MechanicalPlantMethods):
    """Tsao and Safonov's two-link planar arm as a :class:`~setmembership.plants.base.MechanicalPlant`.

    Stateless: every method takes the parameter ``theta`` (shape (4,)) and the
    joint state explicitly, validates its arguments (``ValueError`` naming the
    argument) and returns new float64 arrays. Hot loops should call the
    module-level kernels (:func:`regressor_into`, :func:`forward_dynamics_into`,
    ...) directly.

    Attributes
    ----------
    n_params : int
        4.
    n_outputs : int
        2 (one strip per joint and sample).
    n_dof : int
        2.
    parameter_names : tuple of str
        ``("theta1", "theta2", "theta3", "theta4")``.
    LIGHT_LOAD : ndarray, shape (4,)
        ``theta_from_physical(me=2, Ie=0.25)`` = ``[3.34, 0.97, 1.0392..., 0.6]``
        (read-only).
    HEAVY_LOAD : ndarray, shape (4,)
        ``theta_from_physical(me=20, Ie=2.5)`` = ``[30.07, 9.7, 10.3923..., 6.0]``
        (read-only).
    """

    n_params = 4
    n_outputs = 2
    n_dof = 2
    #: Names of the entries of ``theta`` (the lumped parameters of the module docstring).
    parameter_names = ("theta1", "theta2", "theta3", "theta4")

    theta_from_physical = staticmethod(theta_from_physical)
    _regressor_stack = staticmethod(regressor_stack_into)

    def __repr__(self):
        return "TwoLinkArm()"

    # -- dynamics -----------------------------------------------------------

    def inertia(self, theta, q):
        """Inertia matrix ``H(theta, q)``, shape (2, 2)."""
        th, q = as_kernel_vector(theta, "theta", 4), _state(q, "q")
        out = np.empty((2, 2))
        inertia_into(th, q, out)
        return out

    def coriolis(self, theta, q, qd):
        """Coriolis/centrifugal matrix ``C(theta, q, qd)``, shape (2, 2)."""
        th, q, qd = as_kernel_vector(theta, "theta", 4), _state(q, "q"), _state(qd, "qd")
        out = np.empty((2, 2))
        coriolis_into(th, q, qd, out)
        return out

    def regressor(self, q, qd, qdd):
        """Regressor ``Y(q, qd, qdd)``, shape (2, 4), with ``Y theta = H qdd + C qd``."""
        q, qd, qdd = _state(q, "q"), _state(qd, "qd"), _state(qdd, "qdd")
        out = np.empty((2, 4))
        regressor_into(q, qd, qdd, out)
        return out

    def slotine_li_regressor(self, q, qd, qr_d, qr_dd):
        """Slotine-Li regressor ``Y_r``, shape (2, 4), with ``Y_r theta = H qr_dd + C(q, qd) qr_d``."""
        q, qd = _state(q, "q"), _state(qd, "qd")
        qr_d, qr_dd = _state(qr_d, "qr_d"), _state(qr_dd, "qr_dd")
        out = np.empty((2, 4))
        slotine_li_regressor_into(q, qd, qr_d, qr_dd, out)
        return out

    def forward_dynamics(self, theta, q, qd, tau):
        """Joint acceleration ``qdd = H(theta, q)^-1 (tau - C(theta, q, qd) qd)``, shape (2,).

        Raises
        ------
        ValueError
            Bad input, or ``theta`` gives an inertia matrix that is not positive
            definite at ``q``.
        """
        th, q, qd, tau = as_kernel_vector(theta, "theta", 4), _state(q, "q"), _state(qd, "qd"), _state(tau, "tau")
        out = np.empty(2)
        if forward_dynamics_into(th, q, qd, tau, out) != OK:
            raise ValueError(f"theta = {th.tolist()} gives an inertia matrix that is not positive definite at q = {q.tolist()}")
        return out

    # -- physical priors ----------------------------------------------------

    @staticmethod
    def is_physical(theta):
        """Whether ``H(theta, q)`` is positive definite for every ``q``.

        ``det H = th1 th2 - th2^2 - (th3 cos q2 + th4 sin q2)^2``, whose minimum
        over ``q2`` is ``th1 th2 - th2^2 - th3^2 - th4^2``; so the condition is

        .. math::

            \\theta_2 > 0, \\qquad (\\theta_1 - \\theta_2)\\,\\theta_2 > \\theta_3^2 + \\theta_4^2

        (a rotated second-order cone: the physical parameters form a convex set).

        Returns
        -------
        bool
        """
        th = as_kernel_vector(theta, "theta", 4)
        return bool(th[1] > 0.0 and (th[0] - th[1]) * th[1] > th[2] ** 2 + th[3] ** 2)

    @staticmethod
    def physical_prior_box(bound=config.PRIOR_BOUND, min_inertia=config.PRIOR_MIN_INERTIA):
        """A prior box that excludes the impossible parameters a box can exclude.

        Positive definiteness of ``H`` (see :meth:`is_physical`) implies
        ``th2 > 0`` and ``th1 - th2 > 0`` (indeed ``th1 - th2 = I1 + m1 lc1^2 +
        me l1^2``). The box is the paper's ``[-bound, bound]^4`` with the lower
        bounds ``th2 >= min_inertia`` and ``th1 >= 2 min_inertia``; it excludes
        ``theta = 0`` (the freeze trap: ``u = 0`` is never falsified). It still
        contains non-physical points (large ``|th3|, |th4|``); use
        :meth:`physical_prior_polytope` for the extra cut ``th1 - th2 >=
        min_inertia`` and :meth:`is_physical` to check a centre.

        Parameters
        ----------
        bound : float
            Half edge of the box (default ``config.PRIOR_BOUND`` = 100).
        min_inertia : float
            Smallest admitted ``th2`` and ``th1 - th2`` (default
            ``config.PRIOR_MIN_INERTIA``).

        Returns
        -------
        lower, upper : ndarray, shape (4,)
        """
        bound = float(as_float_array(bound, "bound", ndim=0))
        min_inertia = float(as_float_array(min_inertia, "min_inertia", ndim=0))
        if not min_inertia > 0.0:
            raise ValueError(f"min_inertia must be > 0, got {min_inertia}")
        if not bound > 2.0 * min_inertia:
            raise ValueError(f"bound must exceed 2 * min_inertia = {2 * min_inertia}, got {bound}")
        lower = np.array([2.0 * min_inertia, min_inertia, -bound, -bound])
        upper = np.full(4, bound)
        return lower, upper

    @staticmethod
    def safe_parameter(lower, upper):
        """The parameter an empty unfalsified set falls back to: the box's smallest-inertia point.

        ``(lower_1, lower_2, 0, 0)`` clipped into the box: a computed-torque law
        with underestimated inertias only has lower gains (see
        :class:`~setmembership.control.unfalsified.UnfalsifiedController`).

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
        return np.clip(np.array([lower[0], lower[1], 0.0, 0.0]), lower, upper)

    @staticmethod
    def payload_theta(me, Ie):
        """True parameter with end-effector payload ``me`` (mass) and ``Ie`` (inertia): :func:`theta_from_physical`.

        Parameters
        ----------
        me, Ie : float
            Mass and inertia of link 2 with its end effector lumped in.

        Returns
        -------
        ndarray, shape (4,)
        """
        return theta_from_physical(me, Ie)

    @staticmethod
    def physical_prior_polytope(bound=config.PRIOR_BOUND, min_inertia=config.PRIOR_MIN_INERTIA):
        """The prior box of :meth:`physical_prior_box` plus the cut ``th1 - th2 >= min_inertia``.

        Parameters
        ----------
        bound : float
            Half edge of the box ``[-bound, bound]^4``.
        min_inertia : float
            Smallest admitted inertia.

        Returns
        -------
        A : ndarray, shape (9, 4)
        b : ndarray, shape (9,)
            The polytope ``{theta : A theta <= b}``: eight box faces, then
            ``th2 - th1 <= -min_inertia``.
        """
        lower, upper = TwoLinkArm.physical_prior_box(bound, min_inertia)
        eye = np.eye(4)
        A = np.vstack([eye, -eye, [[-1.0, 1.0, 0.0, 0.0]]])
        b = np.concatenate([upper, -lower, [-float(min_inertia)]])
        return np.ascontiguousarray(A), b


def _preset(**kw):
    th = theta_from_physical(**kw)
    th.setflags(write=False)
    return th


TwoLinkArm.LIGHT_LOAD = _preset(me=2.0, Ie=0.25)
TwoLinkArm.HEAVY_LOAD = _preset(me=20.0, Ie=2.5)
