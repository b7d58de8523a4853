"""Validation at the public boundary: one place, clear messages naming the argument.

Every public function converts its array arguments here, once, to C-contiguous
float64 so that exactly one numba specialisation is ever compiled, and rejects
non-finite values, wrong shapes and non-positive bounds with a ``ValueError``
that names the argument (and the row, for batches).
"""

import numpy as np

from . import config

__all__ = [
    "as_float_array",
    "as_vector",
    "as_matrix",
    "as_positive",
    "as_spd_matrix",
    "as_kernel_vector",
    "as_nonnegative_scalar",
    "first_bad_row",
]


def as_float_array(x, name, ndim=None, finite=True):
    """Return ``x`` as a C-contiguous float64 array, or raise ``ValueError``.

    Parameters
    ----------
    x : array_like
        The user's value.
    name : str
        The argument's name, used in the message.
    ndim : int or tuple of int, optional
        Accepted number(s) of dimensions. No silent reshaping is done.
    finite : bool
        Reject NaN and infinity.
    """
    if isinstance(x, np.ndarray) and x.dtype == np.float64 and x.flags.c_contiguous:
        arr = x
    else:
        try:
            arr = np.asarray(x, dtype=np.float64)
            if not arr.flags.c_contiguous:  # ascontiguousarray alone would turn 0-d into 1-D
                arr = np.ascontiguousarray(arr)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} cannot be converted to a float array: {exc}") from None
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            want = " or ".join(f"{d}-D" for d in allowed)
            raise ValueError(f"{name} must be {want}, got shape {arr.shape}")
    if finite and not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = f" at index {tuple(int(i) for i in bad)}" if arr.ndim else ""
        raise ValueError(f"{name} must be finite (no NaN or inf); found {arr[tuple(bad)]}{where}")
    return arr


def as_vector(x, name, n=None):
    """A finite 1-D float64 array, of length ``n`` if given."""
    arr = as_float_array(x, name, ndim=1)
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must have length {n}, got {arr.shape[0]}")
    return arr


def as_matrix(x, name, shape=None):
    """A finite 2-D float64 array, of ``shape`` if given (``None`` entries are free)."""
    arr = as_float_array(x, name, ndim=2)
    if shape is not None:
        for axis, want in enumerate(shape):
            if want is not None and arr.shape[axis] != want:
                raise ValueError(f"{name} must have shape {tuple('any' if s is None else s for s in shape)}, got {arr.shape}")
    return arr


def as_kernel_vector(x, name, n=None):
    """A finite 1-D float64 array that a numba kernel can take as its one specialisation.

    Like :func:`as_vector`, but a read-only array (e.g. a preset) is copied:
    numba compiles a separate specialisation for read-only arrays.
    """
    arr = as_vector(x, name, n)
    return arr if arr.flags.writeable else arr.copy()


def as_nonnegative_scalar(x, name):
    """A finite Python float ``>= 0``, or ``ValueError`` naming the argument."""
    v = float(as_float_array(x, name, ndim=0))
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def as_positive(x, name, ndim=None):
    """A finite float64 array (or 0-d) whose entries are all strictly positive."""
    arr = as_float_array(x, name, ndim=ndim)
    if not (arr > 0).all():
        bad = np.argwhere(~(arr > 0))[0]
        where = f" at index {tuple(int(i) for i in bad)}" if arr.ndim else ""
        raise ValueError(f"{name} must be strictly positive; found {arr[tuple(bad)]}{where}")
    return arr


def as_spd_matrix(x, name, n=None):
    """A symmetric positive definite float64 matrix (checked by Cholesky)."""
    arr = as_matrix(x, name, (n, n) if n is not None else None)
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be square, got shape {arr.shape}")
    scale = np.abs(arr).max() if arr.size else 1.0
    if np.abs(arr - arr.T).max() > config.SPD_SYMMETRY_RTOL * max(scale, np.finfo(float).tiny):
        raise ValueError(f"{name} must be symmetric")
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        raise ValueError(f"{name} must be positive definite") from None
    return np.ascontiguousarray(0.5 * (arr + arr.T))


def first_bad_row(Phi, y, bounds):
    """Index of the first row with a non-finite entry or a non-positive bound, and why.

    Returns ``(-1, "")`` when every row is valid.
    """
    bad_phi = ~np.isfinite(Phi).all(axis=1)
    bad_y = ~np.isfinite(y)
    bad_b = ~(np.isfinite(bounds) & (bounds > 0))
    bad = bad_phi | bad_y | bad_b
    if not bad.any():
        return -1, ""
    i = int(np.argmax(bad))
    if bad_phi[i]:
        return i, "phi"
    if bad_y[i]:
        return i, "y"
    return i, "bound"
