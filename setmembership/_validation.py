"""Validation at the public boundary: one place, clear messages naming the argument.

Every public function converts its array arguments here, once, to C-contiguous
float64 so that exactly one numba specialisation is ever compiled, and rejects
non-finite values, wrong shapes and non-positive bounds with a ``ValueError``
that names the argument (and the row, for batches).

What counts as a real number: Python ``int`` and ``float`` (also ``Fraction``
and ``Decimal``), numpy integer and floating values and arrays of them (and, in
arrays only, ``bool``, read as 0/1).
Rejected, with a ``ValueError`` naming the argument: complex values (even with
a zero imaginary part: dropping it silently would hide a bug), strings and
bytes (``"0.1"`` is not parsed), integers too large for a float64
(``10**400``), and numpy masked arrays (the mask would be ignored; fill or
compress them first). :func:`as_real_scalar` is the fast path for one number.
"""

import math
import numbers

import numpy as np

from . import config

__all__ = [
    "as_drift",
    "one_bound",
    "as_regressors",
    "raise_invalid_row",
    "as_float_array",
    "as_real_scalar",
    "as_vector",
    "as_matrix",
    "as_positive",
    "as_spd_matrix",
    "as_kernel_vector",
    "as_nonnegative_scalar",
    "first_bad_row",
]

_REAL_KINDS = "fiub"


def _reject(name, why):
    raise ValueError(f"{name} {why}")


def _check_object_array(arr, name):
    """Elements of an object array (e.g. huge Python ints) that no float64 holds."""
    for v in arr.flat:
        if isinstance(v, (str, bytes, bytearray)):
            _reject(name, f"must be numeric, got the string {v!r} (strings are not parsed)")
        if isinstance(v, (complex, np.complexfloating)) or (
                isinstance(v, numbers.Complex) and not isinstance(v, numbers.Real)):
            _reject(name, f"must be real, got a complex entry {v!r}")
        if v is None:
            _reject(name, "must be real, got a None entry")
        if isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_)) \
                and abs(int(v)) > 1.7976931348623157e308:
            _reject(name, f"is too large for a float64: an integer entry has {len(str(abs(int(v))))} digits")


def as_float_array(x, name, ndim=None, finite=True):
    """Return ``x`` as a C-contiguous float64 array, or raise ``ValueError``.

    Parameters
    ----------
    x : array_like
        The user's value: real numbers (see the module notes for what is rejected).
    name : str
        The argument's name, used in the message.
    ndim : int or tuple of int, optional
        Accepted number(s) of dimensions. No silent reshaping is done.
    finite : bool
        Reject NaN and infinity.

    Raises
    ------
    ValueError
        Naming ``name``: complex, string, masked or non-numeric input, integers
        beyond the float64 range, a wrong number of dimensions, non-finite
        values (with ``finite=True``).
    """
    if isinstance(x, np.ndarray) and x.dtype == np.float64 and x.flags.c_contiguous \
            and not isinstance(x, np.ma.MaskedArray):
        arr = x
    else:
        if isinstance(x, np.ma.MaskedArray):
            _reject(name, "must not be a masked array (its mask would be ignored); "
                          "use x.filled(...) or x.compressed() first")
        if isinstance(x, (str, bytes, bytearray)):
            _reject(name, f"must be numeric, got the {type(x).__name__} {x!r} (strings are not parsed)")
        try:
            raw = np.asarray(x)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f"{name} cannot be converted to a float array: {exc}") from None
        kind = raw.dtype.kind
        if kind == "c":
            _reject(name, "must be real, got a complex array (the imaginary part would be dropped)")
        if kind in "USa":
            _reject(name, "must be numeric, got strings (strings are not parsed)")
        if kind == "O":
            _check_object_array(raw, name)
        elif kind not in _REAL_KINDS:
            _reject(name, f"must be numeric, got dtype {raw.dtype}")
        try:
            with np.errstate(over="ignore"):
                arr = np.asarray(raw, dtype=np.float64)
            if not arr.flags.c_contiguous:  # ascontiguousarray alone would turn 0-d into 1-D
                arr = np.ascontiguousarray(arr)
        except (TypeError, ValueError, OverflowError) as exc:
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


def as_real_scalar(x, name, finite=True, positive=False):
    """One real number as a Python ``float``, cheaply, or ``ValueError`` naming the argument.

    Accepts a Python ``int`` or ``float``, a numpy integer or floating scalar and
    a 0-d real array. Rejects ``bool`` (``True`` for a number is almost always
    a mistake, e.g. a flag in the wrong position), complex values, strings and
    bytes, masked values, arrays with more than 0 dimensions (no silent
    reshaping) and integers beyond the float64 range. A plain ``float`` takes a
    fast path (a type check and, when asked, a finiteness test).

    Parameters
    ----------
    x : object
    name : str
        The argument's name, used in the message.
    finite : bool
        Reject NaN and infinity (default).
    positive : bool
        Require ``x > 0``.

    Returns
    -------
    float
    """
    if type(x) is float:
        v = x
    elif isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got the bool {x!r}")
    elif isinstance(x, (int, np.integer)):
        try:
            v = float(x)
        except OverflowError:
            raise ValueError(f"{name} is too large for a float64: {len(str(abs(int(x))))} digits") from None
    elif isinstance(x, np.floating):
        v = float(x)
    else:
        if isinstance(x, np.ndarray) and not isinstance(x, np.ma.MaskedArray):
            if x.ndim != 0:
                raise ValueError(f"{name} must be a scalar, got shape {x.shape}")
            if x.dtype.kind == "b":
                raise ValueError(f"{name} must be a real number, got a bool array")
            if x.dtype.kind in "fiu":
                return as_real_scalar(x[()], name, finite, positive)
        if isinstance(x, (complex, np.complexfloating)):
            raise ValueError(f"{name} must be real, got the complex value {x!r}")
        arr = as_float_array(x, name, finite=False)
        if arr.ndim != 0:
            raise ValueError(f"{name} must be a scalar, got shape {arr.shape}")
        if np.asarray(x).dtype.kind == "b":
            raise ValueError(f"{name} must be a real number, got the bool {x!r}")
        v = float(arr)
    if finite and not math.isfinite(v):
        raise ValueError(f"{name} must be finite (no NaN or inf); found {v}")
    if positive and not v > 0.0:
        raise ValueError(f"{name} must be strictly positive; found {v}")
    return v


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
    """A finite Python float ``>= 0``, or ``ValueError`` naming the argument (see :func:`as_real_scalar`)."""
    v = as_real_scalar(x, name)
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
    """A symmetric positive definite float64 matrix (checked by Cholesky), symmetrised.

    Asymmetry up to ``config.SPD_SYMMETRY_RTOL`` (relative) is accepted; the
    result is :math:`(A + A^\top)/2`, formed as ``A/2 + A'/2`` so that finite
    entries near the float64 limit do not overflow. A matrix whose Cholesky
    factor is not finite and positive is rejected, so no ``inf`` gets through.
    """
    arr = as_matrix(x, name, (n, n) if n is not None else None)
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be square, got shape {arr.shape}")
    scale = np.abs(arr).max() if arr.size else 1.0
    # halves first: a - a' overflows for entries near the float64 limit
    if np.abs(0.5 * arr - 0.5 * arr.T).max() > 0.5 * config.SPD_SYMMETRY_RTOL * max(scale, np.finfo(float).tiny):
        raise ValueError(f"{name} must be symmetric")
    # symmetrised as a/2 + a'/2: (a + a')/2 overflows for entries near the float64 limit
    sym = np.ascontiguousarray(0.5 * arr + 0.5 * arr.T)
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            L = np.linalg.cholesky(sym)
        except np.linalg.LinAlgError:
            raise ValueError(f"{name} must be positive definite") from None
    # a finite matrix whose Cholesky factor overflows (or is lost in rounding) is no use
    if not np.isfinite(L).all() or not (np.diag(L) > 0).all():
        raise ValueError(f"{name} is too large (or too badly scaled) for float64: its Cholesky factor "
                         "is not finite and positive")
    return sym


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


def raise_invalid_row(Phi, y, b, row=0, single=False, phi_name="phi", bound_name="bound"):
    """Raise the ``ValueError`` for a row that a kernel reported as invalid input (naming the argument).

    Parameters
    ----------
    Phi, y, b : ndarray
        The offending row (``Phi`` 2-D with one row, ``y`` and ``b`` 1-D).
    row : int
        Its index in the call (named unless ``single``).
    single : bool
        A one-strip call: no row index in the message.
    phi_name, bound_name : str
        The names of the regressor and bound arguments in the call.
    """
    where = "" if single else f" (row {row})"
    if not np.isfinite(Phi).all():
        raise ValueError(f"{phi_name} must be finite (no NaN or inf){where}")
    if not np.isfinite(y).all():
        raise ValueError(f"y must be finite (no NaN or inf){where}; got {y[0]}")
    raise ValueError(f"{bound_name} must be finite and strictly positive{where}; got {b[0]}")


def as_regressors(phi, n, name="phi"):
    """One regressor ``(n,)`` or a stack ``(m, n)`` as a finite float64 array (for ``predict_interval``).

    Parameters
    ----------
    phi : array_like
        The regressor(s).
    n : int
        Number of parameters.
    name : str
        The argument's name, used in the message.
    """
    Phi = as_float_array(phi, name, ndim=(1, 2))
    if Phi.shape[-1] != n:
        raise ValueError(f"{name} must have {n} entries per row, got {Phi.shape[-1]}")
    return Phi


def as_drift(value, n, name):
    """A drift box as a float64 (n,) array of finite entries >= 0 (a scalar applies to every entry)."""
    arr = as_float_array(value, name, ndim=(0, 1))
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape[0] != n:
        raise ValueError(f"{name} must be a scalar or have length {n}, got {arr.shape[0]}")
    if not (arr >= 0).all():
        raise ValueError(f"{name} must be >= 0 in every entry; found {arr[~(arr >= 0)][0]}")
    return arr.copy()


def one_bound(bound, bounds):
    """``bound``, or its earlier name ``bounds`` (exactly one of them)."""
    if bounds is None:
        if bound is None:
            raise TypeError("update_batch() needs the noise bound(s): bound=...")
        return bound
    if bound is not None:
        raise TypeError("update_batch() got both bound and bounds (the same argument); give one")
    return bounds


def __getattr__(name):
    # DriftSet and as_drift_set moved to setmembership.sets.drift (a drift bound is a set); the old names
    # keep working, with a warning, without _validation importing the sets (which import _validation)
    if name in ("DriftSet", "as_drift_set"):
        import warnings

        from .sets import drift

        warnings.warn(f"setmembership._validation.{name} moved to setmembership.sets.{name}", DeprecationWarning,
                      stacklevel=2)
        return getattr(drift, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
