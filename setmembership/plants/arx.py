"""ARX models: the classic bounded-noise identification problem.

Sign convention (as in ``A(z) y = B(z) u + v`` with monic ``A``):

.. math::

    y_k = -a_1 y_{k-1} - \\dots - a_{n_a} y_{k-n_a}
          + b_1 u_{k-d} + \\dots + b_{n_b} u_{k-d-n_b+1} + v_k,
    \\qquad |v_k| \\le \\gamma,

with input delay ``d`` (``delay``, default 1, so ``b_1`` multiplies
``u_{k-1}``). Parameters and regressor:

.. math::

    \\theta = [a_1, \\dots, a_{n_a}, b_1, \\dots, b_{n_b}], \\qquad
    \\varphi_k = [-y_{k-1}, \\dots, -y_{k-n_a}, u_{k-d}, \\dots, u_{k-d-n_b+1}],

so ``y_k = phi_k' theta + v_k``: one strip per sample (``n_outputs = 1``).
Samples before the start of a record are taken as zero (zero initial
conditions) wherever a record is simulated or turned into rows.
"""

import numbers

import numba
import numpy as np

from .._validation import as_float_array, as_kernel_vector, as_vector
from .base import OK

__all__ = [
    "arx_regressor_into",
    "arx_record_into",
    "arx_simulate_into",
    "ARXModel",
]


@numba.njit(cache=True)
def arx_regressor_into(y_past, u_past, out):
    """Write ``phi = [-y_past, u_past]`` into row 0 of ``out``.

    Parameters
    ----------
    y_past : ndarray, shape (na,)
        ``[y_{k-1}, ..., y_{k-na}]`` (newest first).
    u_past : ndarray, shape (nb,)
        ``[u_{k-d}, ..., u_{k-d-nb+1}]`` (newest first).
    out : ndarray, shape (1, na + nb)

    Returns
    -------
    int
        ``OK``.
    """
    na = y_past.shape[0]
    for i in range(na):
        out[0, i] = -y_past[i]
    for j in range(u_past.shape[0]):
        out[0, na + j] = u_past[j]
    return OK


@numba.njit(cache=True)
def arx_record_into(u, y, na, nb, delay, start, out):
    """Write the regressor rows of samples ``k = start, ..., N-1`` of a record into ``out``.

    Row ``k - start`` is ``phi_k``; values before index 0 are zero.

    Parameters
    ----------
    u, y : ndarray, shape (N,)
    na, nb, delay, start : int
    out : ndarray, shape (N - start, na + nb)

    Returns
    -------
    int
        ``OK``.
    """
    n = y.shape[0]
    for k in range(start, n):
        r = k - start
        for i in range(na):
            j = k - 1 - i
            out[r, i] = -y[j] if j >= 0 else 0.0
        for i in range(nb):
            j = k - delay - i
            out[r, na + i] = u[j] if j >= 0 else 0.0
    return OK


@numba.njit(cache=True)
def arx_simulate_into(theta, u, noise, na, nb, delay, out):
    """Simulate ``y_k = phi_k' theta + noise_k`` from zero initial conditions into ``out``.

    Parameters
    ----------
    theta : ndarray, shape (na + nb,)
    u, noise : ndarray, shape (N,)
    na, nb, delay : int
    out : ndarray, shape (N,)

    Returns
    -------
    int
        ``OK``.
    """
    n = u.shape[0]
    for k in range(n):
        acc = noise[k]
        for i in range(na):
            j = k - 1 - i
            if j >= 0:
                acc -= theta[i] * out[j]
        for i in range(nb):
            j = k - delay - i
            if j >= 0:
                acc += theta[na + i] * u[j]
        out[k] = acc
    return OK


def _int(x, name, minimum):
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {x!r}")
    x = int(x)
    if x < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {x}")
    return x


class ARXModel:
    """A SISO ARX model as a :class:`~setmembership.plants.base.LinearInParameterPlant`.

    See the module docstring for the sign convention:
    ``theta = [a_1..a_na, b_1..b_nb]``, ``phi_k = [-y_{k-1}.., u_{k-d}..]``.

    Parameters
    ----------
    na : int
        Number of output lags (``>= 0``).
    nb : int
        Number of input coefficients (``>= 0``; ``na + nb >= 1``).
    delay : int, optional
        Input delay ``d >= 0`` (default 1; ``0`` means direct feed-through ``b_1 u_k``).

    Attributes
    ----------
    n_params : int
        ``na + nb``.
    n_outputs : int
        1.
    n_lag : int
        ``max(na, delay + nb - 1)``: the first sample index whose regressor
        uses only measured data (default ``start`` of :meth:`record`).
    parameter_names : tuple of str
        ``("a1", ..., "a<na>", "b1", ..., "b<nb>")``.
    """

    n_outputs = 1

    def __init__(self, na, nb, delay=1):
        self.na = _int(na, "na", 0)
        self.nb = _int(nb, "nb", 0)
        self.delay = _int(delay, "delay", 0)
        if self.na + self.nb < 1:
            raise ValueError("na + nb must be >= 1")
        self.n_params = self.na + self.nb
        self.n_lag = max(self.na, self.delay + self.nb - 1)
        self.parameter_names = tuple(f"a{i + 1}" for i in range(self.na)) + tuple(f"b{i + 1}" for i in range(self.nb))

    def __repr__(self):
        return f"ARXModel(na={self.na}, nb={self.nb}, delay={self.delay})"

    def regressor(self, y_past, u_past):
        """Regressor ``[[-y_past..., u_past...]]``, shape (1, n_params).

        Parameters
        ----------
        y_past : array_like, shape (na,)
            ``[y_{k-1}, ..., y_{k-na}]`` (newest first).
        u_past : array_like, shape (nb,)
            ``[u_{k-d}, ..., u_{k-d-nb+1}]`` (newest first).
        """
        yp = as_vector(y_past, "y_past", self.na)
        up = as_vector(u_past, "u_past", self.nb)
        out = np.empty((1, self.n_params))
        arx_regressor_into(yp, up, out)
        return out

    def measurement(self, y_past, u_past, y):
        """One sample as a strip: ``(regressor(y_past, u_past), [y])``.

        Parameters
        ----------
        y_past, u_past : array_like
            As in :meth:`regressor`.
        y : float
            The measured ``y_k``.

        Returns
        -------
        Phi : ndarray, shape (1, n_params)
        y : ndarray, shape (1,)
        """
        Phi = self.regressor(y_past, u_past)
        yk = as_float_array(y, "y", ndim=0)
        return Phi, np.array([float(yk)])

    def record(self, u, y, start=None):
        """A whole input/output record as strips.

        Parameters
        ----------
        u, y : array_like, shape (N,)
            Input and measured output.
        start : int, optional
            First sample turned into a row (default :attr:`n_lag`, so that
            every row uses measured data only). With a smaller ``start`` the
            values before the record are taken as zero, which is exact for data
            from :meth:`simulate`.

        Returns
        -------
        Phi : ndarray, shape (N - start, n_params)
            Row ``i`` is ``phi_{start + i}``.
        y : ndarray, shape (N - start,)
            ``y[start:]``.
        """
        u = as_vector(u, "u")
        y = as_vector(y, "y", u.shape[0])
        n = u.shape[0]
        start = self.n_lag if start is None else _int(start, "start", 0)
        start = min(start, n)
        out = np.empty((n - start, self.n_params))
        arx_record_into(u, y, self.na, self.nb, self.delay, start, out)
        return out, y[start:].copy()

    def simulate(self, theta, u, noise=None):
        """Simulate the model from zero initial conditions.

        .. math::

            y_k = \\varphi_k' \\theta + v_k, \\quad y_j = u_j = 0 \\text{ for } j < 0

        Parameters
        ----------
        theta : array_like, shape (n_params,)
        u : array_like, shape (N,)
        noise : array_like, shape (N,), optional
            The equation error ``v`` (default zero).

        Returns
        -------
        y : ndarray, shape (N,)
        """
        th = as_kernel_vector(theta, "theta", self.n_params)
        u = as_vector(u, "u")
        v = np.zeros(u.shape[0]) if noise is None else as_vector(noise, "noise", u.shape[0])
        out = np.empty(u.shape[0])
        arx_simulate_into(th, u, v, self.na, self.nb, self.delay, out)
        return out
