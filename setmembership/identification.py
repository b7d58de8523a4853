r"""Bounded-error identification from a measured robot log, with guaranteed torque predictions.

The path from a log of joint positions, (optionally) velocities and torques to
guaranteed torque bands on held-out data:

1. :func:`load_log` reads an NPZ (arrays ``t`` (N,), ``q``, ``tau`` and
   optionally ``qd``, each (N, n_dof)) or a CSV (header ``t, q1..qn,
   [qd1..qdn,] tau1..taun``); :func:`check_log` rejects non-monotonic time,
   NaN/inf and wrong column counts with a one-line :class:`ValueError` naming the
   column and the row.
2. :func:`log_to_strips` turns it into strips of any
   :class:`~setmembership.plants.base.MechanicalPlant`: linear resampling to a
   uniform grid, a zero-phase Butterworth low-pass (``scipy.signal.butter`` and
   ``sosfiltfilt``) applied alike to ``q``, ``qd`` and ``tau`` (the same filter on
   both sides of :math:`\tau = Y(q, \dot q, \ddot q)\,\theta` keeps the relation
   up to the filter's effect on the nonlinear terms), central differences for
   the velocities (when the log has none) and the accelerations, the filter's
   edge transients dropped, decimation. It returns :class:`Strips` (``Phi``,
   ``y``, per-joint scales and a :class:`Preprocessing` record).
3. :func:`smallest_bound` solves the L-infinity fit

   .. math::

       s^\star = \min_{\theta, s} s \quad\text{s.t.}\quad
       |y_i - \varphi_i^\top\theta| \le s\, c_{j(i)}, \qquad
       \theta \in [\underline\theta, \overline\theta]

   (one LP; ``c_j`` the scale of joint ``j``): every bound
   :math:`\gamma_i = \mu\, s^\star c_{j(i)}` with a margin :math:`\mu > 1` leaves a
   non-empty set, every :math:`\mu < 1` empties it.
4. :func:`fit_estimators` feeds the training strips with that bound to the
   estimators; :func:`predict_intervals` gives each one's guaranteed interval
   of :math:`\varphi^\top\theta` on the held-out rows; widened by
   :math:`\pm\gamma` it must contain the measured torque if the bound holds on
   the held-out part too (the coverage says whether it did).
5. :func:`setmembership.experiments.identify.identify` runs it all and
   :func:`~setmembership.experiments.identify.write_outputs` writes
   ``identify.json``, ``report.md``, ``widths.md`` and one figure per joint
   (the command ``setmembership identify LOG``).

:func:`synthetic_log` makes a log of a URDF arm with the library's own
dynamics (Pinocchio through :class:`~setmembership.plants.urdf.URDFArm`):
unmodelled friction and torque ripple (model error), sensor noise,
quantisation and irregular sampling.
"""

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from . import config
from .plants.base import parameter_names

__all__ = [
    "RobotLog",
    "Preprocessing",
    "Strips",
    "SmallestBound",
    "Prediction",
    "check_log",
    "load_log",
    "save_log",
    "synthetic_log",
    "log_to_strips",
    "residual_scales",
    "smallest_bound",
    "fit_estimators",
    "predict_intervals",
    "ESTIMATORS",
]

#: Estimators :func:`fit_estimators` knows, in report order. ``"polytope"`` is the
#: exact set (all strips, :class:`~setmembership.PolytopeEstimator`): its interval
#: is two LPs over all strips per row, the reference of the width ratios. ``"pooled"``
#: (:class:`~setmembership.PooledParallelotopeEstimator`) is recursive, but its interval
#: is two small LPs per row: it is predicted on the exact set's rows only.
ESTIMATORS = ("ellipsoid", "parallelotope", "pooled", "validated", "polytope")
#: Estimators predicted on the exact set's rows only (an LP per row).
_LP_PREDICTED = ("pooled", "polytope")



# ---------------------------------------------------------------------------
# logs
# ---------------------------------------------------------------------------

@dataclass
class RobotLog:
    """A measured (or simulated) log: times, joint positions, optional velocities, torques.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times (s), strictly increasing, not necessarily uniform.
    q : ndarray, shape (N, n_dof)
        Joint positions (rad or m).
    tau : ndarray, shape (N, n_dof)
        Joint torques (N m or N).
    qd : ndarray, shape (N, n_dof), or None
        Joint velocities, if measured.
    meta : dict
        Anything known about the log (for a synthetic log: the true parameter).
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    qd: np.ndarray = None
    meta: dict = field(default_factory=dict)

    @property
    def n_dof(self):
        """Number of joints."""
        return int(self.q.shape[1])


def _bad_entry(name, arr, columns):
    """First non-finite entry of ``arr`` as ``(column name, row, value)``, or None."""
    bad = ~np.isfinite(arr)
    if not bad.any():
        return None
    flat = int(np.flatnonzero(bad.reshape(bad.shape[0], -1).any(axis=1))[0])
    row = arr[flat].reshape(-1)
    col = int(np.flatnonzero(~np.isfinite(row))[0])
    return (columns[col] if columns else name), flat, row[col]


def check_log(t, q, tau, qd=None, n_dof=None, min_samples=8):
    """Validate a log; a bad one gets a one-line ``ValueError`` naming the column and the row.

    Columns are named as in the CSV format (``t``, ``q1..qn``, ``qd1..qdn``,
    ``tau1..taun``); rows count the samples from 0.

    Parameters
    ----------
    t : array_like, shape (N,)
    q, tau : array_like, shape (N, n_dof)
    qd : array_like, shape (N, n_dof), optional
    n_dof : int, optional
        The robot's number of joints (checked against the columns).
    min_samples : int
        Fewest samples accepted.

    Returns
    -------
    RobotLog
    """
    arrays = {}
    for name, a in (("t", t), ("q", q), ("qd", qd), ("tau", tau)):
        if a is None:
            continue
        try:
            arrays[name] = np.array(a, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be an array of real numbers") from None
    t = arrays["t"]
    if t.ndim != 1:
        raise ValueError(f"t must be one column (shape (N,)), got shape {t.shape}")
    N = t.shape[0]
    if N < min_samples:
        raise ValueError(f"the log has {N} samples; at least {min_samples} are needed")
    width = None
    for name in ("q", "qd", "tau"):
        if name not in arrays:
            continue
        a = arrays[name]
        if a.ndim == 1:
            a = arrays[name] = a[:, None]
        if a.ndim != 2 or a.shape[0] != N:
            raise ValueError(f"{name} must have one row per sample of t ({N}), got shape {a.shape}")
        if width is None:
            width = a.shape[1]
        elif a.shape[1] != width:
            raise ValueError(f"{name} has {a.shape[1]} columns, q has {width}")
    if n_dof is not None and width != int(n_dof):
        raise ValueError(f"q has {width} columns; the robot has {int(n_dof)} joints")
    for name, a in arrays.items():
        cols = ["t"] if name == "t" else [f"{name}{j + 1}" for j in range(width)]
        bad = _bad_entry(name, a, cols)
        if bad is not None:
            raise ValueError(f"{bad[0]} row {bad[1]} is {bad[2]} (every entry must be finite)")
    dt = np.diff(t)
    if (dt <= 0).any():
        k = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise ValueError(f"t row {k} is not after row {k - 1} ({t[k]!r} <= {t[k - 1]!r}): time must increase")
    return RobotLog(t=t, q=arrays["q"], tau=arrays["tau"], qd=arrays.get("qd"))


def _read_csv(path, n_dof):
    with open(path, encoding="utf-8") as f:
        header = f.readline()
    names = [h.strip() for h in header.strip().split(",")]
    if not names or names[0] != "t":
        raise ValueError(f"{path}: the first line must be the header t, q1..qn, [qd1..qdn,] tau1..taun")
    n = sum(1 for h in names if h.startswith("q") and not h.startswith("qd"))
    if n_dof is not None and n != int(n_dof):
        raise ValueError(f"{path}: the header has {n} position columns (q1..q{n}); the robot has {int(n_dof)} joints")
    want = ["t"] + [f"q{j}" for j in range(1, n + 1)]
    has_qd = any(h.startswith("qd") for h in names)
    want += [f"qd{j}" for j in range(1, n + 1)] if has_qd else []
    want += [f"tau{j}" for j in range(1, n + 1)]
    if names != want:
        missing = [w for w in want if w not in names]
        what = f"lacks {missing[0]}" if missing else f"has {names} instead of {want}"
        raise ValueError(f"{path}: the header {what} (expected t, q1..q{n}, [qd1..qd{n},] tau1..tau{n})")
    with open(path, encoding="utf-8") as f:
        next(f)
        rows = []
        for k, line in enumerate(f):
            if not line.strip():
                continue
            cells = line.split(",")
            if len(cells) != len(names):
                raise ValueError(f"{path}: row {k} has {len(cells)} columns; the header has {len(names)}")
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                j = next(i for i, c in enumerate(cells) if not _is_float(c))
                raise ValueError(f"{path}: {names[j]} row {k} is not a number ({cells[j].strip()!r})") from None
    data = np.array(rows, dtype=np.float64).reshape(-1, len(names))
    q = data[:, 1:1 + n]
    qd = data[:, 1 + n:1 + 2 * n] if has_qd else None
    return data[:, 0], q, qd, data[:, -n:]


def _is_float(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def load_log(path, n_dof=None):
    """Read a log from an NPZ or a CSV file and validate it (:func:`check_log`).

    * NPZ: arrays ``t`` (N,), ``q`` (N, n_dof), ``tau`` (N, n_dof), optionally
      ``qd`` (N, n_dof).
    * CSV: a header line ``t,q1,...,qn,tau1,...,taun`` or
      ``t,q1,...,qn,qd1,...,qdn,tau1,...,taun``, then one sample per line.

    Parameters
    ----------
    path : str or path
        File name; the format follows the suffix (``.npz`` or ``.csv``).
    n_dof : int, optional
        The robot's number of joints (checked).

    Returns
    -------
    RobotLog
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such file")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except Exception as exc:  # zipfile / numpy errors of a broken file
            raise ValueError(f"{path}: not a readable NPZ file ({exc})") from None
        for k in ("t", "q", "tau"):
            if k not in arrays:
                raise ValueError(f"{path}: no array {k!r} (an NPZ log holds t, q, tau and optionally qd)")
        t, q, qd, tau = arrays["t"], arrays["q"], arrays.get("qd"), arrays["tau"]
    elif ext == ".csv":
        t, q, qd, tau = _read_csv(path, n_dof)
    else:
        raise ValueError(f"{path}: unknown log format {ext!r} (expected .npz or .csv)")
    log = check_log(t, q, tau, qd, n_dof=n_dof)
    log.meta["source"] = os.path.basename(path)
    return log


def save_log(path, log):
    """Write ``log`` as NPZ or CSV (by the suffix of ``path``), in the format :func:`load_log` reads.

    Parameters
    ----------
    path : str or path
    log : RobotLog
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npz":
        arrays = {"t": log.t, "q": log.q, "tau": log.tau}
        if log.qd is not None:
            arrays["qd"] = log.qd
        np.savez_compressed(path, **arrays)
    elif ext == ".csv":
        n = log.n_dof
        cols = [log.t[:, None], log.q] + ([log.qd] if log.qd is not None else []) + [log.tau]
        head = ["t"] + [f"q{j}" for j in range(1, n + 1)]
        head += [f"qd{j}" for j in range(1, n + 1)] if log.qd is not None else []
        head += [f"tau{j}" for j in range(1, n + 1)]
        np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(head), comments="", fmt="%.17g")
    else:
        raise ValueError(f"{path}: unknown log format {ext!r} (expected .npz or .csv)")


# ---------------------------------------------------------------------------
# a synthetic log
# ---------------------------------------------------------------------------

def _synthetic_truth(arm, rng, payload):
    """True parameter of a synthetic log: a payload on the last body, random friction within typical ranges."""
    theta = arm.payload_theta(payload, com=(0.0, 0.0, 0.05)) if payload > 0 else arm.theta.copy()
    terms = {}
    d = arm.n_dof
    if "viscous" in arm.friction:
        terms["viscous"] = rng.uniform(0.05, 0.5, d)
    if "coulomb" in arm.friction:
        terms["coulomb"] = rng.uniform(0.1, 0.8, d)
    if "offset" in arm.friction:
        terms["offset"] = rng.uniform(-0.3, 0.3, d)
    if arm.armature:
        terms["armature"] = rng.uniform(0.01, 0.1, d)
    return arm.theta_with(theta, **terms)


def synthetic_log(arm=None, robot="panda", duration=21.0, rate=1000.0, seed=0, *, payload=1.0,
                  jitter=0.3, dropout=0.01, max_gap=8.8e-3, stribeck=0.3, ripple=0.1,
                  q_noise=2e-5, qd_noise=2e-3, tau_noise=0.05, q_step=2 * math.pi / 2 ** 20, tau_step=0.01,
                  velocities=True, amplitude=0.4, substep=5e-4):
    r"""A robot log from the library's own dynamics, with model error, noise, quantisation and irregular sampling.

    The arm follows a multisine reference (three sines per joint, random
    phases) under PD control with the URDF's nominal inverse dynamics as
    feed-forward; its true dynamics is that of ``arm`` with a payload and
    random friction (:meth:`~setmembership.plants.urdf.URDFArm.dynamics_function`)
    plus two terms the model cannot represent:

    .. math::

        \tau_{\text{err}, j} = f_{s,j}\, e^{-(\dot q_j / v_s)^2}\,\mathrm{sgn}(\dot q_j)
                               + r_j \sin(6 q_j)

    (a Stribeck bump, ``stribeck`` N m, ``v_s = 0.1`` rad/s; a torque ripple,
    ``ripple`` N m). The torque is held between samples and the state
    integrated by RK4 with steps of at most ``substep``. Sample intervals are
    ``(1 +/- jitter) / rate`` with a dropout probability ``dropout`` per sample
    (the next interval then up to ``max_gap``). Measurements get uniform
    noise (``q_noise``, ``qd_noise``, ``tau_noise``) and are quantised
    (``q_step``: a 20-bit encoder; ``tau_step``).

    Parameters
    ----------
    arm : URDFArm, optional
        The model (its friction terms and armature are those of the truth);
        default ``URDFArm.from_example(robot, friction=("viscous", "coulomb", "offset"))``.
    robot : str
        Example robot, when ``arm`` is not given.
    duration, rate : float
        Length (s) and mean sampling rate (Hz) of the log.
    seed : int
        Seed of everything random (the log is a function of the arguments).
    payload : float
        Mass (kg) on the last body of the truth (not in the URDF).
    jitter, dropout, max_gap : float
        Irregular sampling (see above).
    stribeck, ripple : float
        Amplitudes of the model error (N m).
    q_noise, qd_noise, tau_noise : float
        Half-widths of the uniform measurement noise.
    q_step, tau_step : float
        Quantisation steps (0: none).
    velocities : bool
        Whether the log has ``qd``.
    amplitude : float
        Amplitude of the reference per joint (rad).
    substep : float
        Largest RK4 step (s).

    Returns
    -------
    RobotLog
        ``meta["theta"]`` is the true parameter (model error aside), with
        ``meta["parameter_names"]``, ``meta["robot"]``.
    """
    from .plants.urdf import URDFArm

    if arm is None:
        arm = URDFArm.from_example(robot, friction=("viscous", "coulomb", "offset"))
    rng = np.random.default_rng(seed)
    d = arm.n_dof
    theta = _synthetic_truth(arm, rng, payload)
    f_true = arm.dynamics_function(theta)
    nominal = arm.theta
    # sample times
    n_est = int(duration * rate * 1.2) + 10
    dts = (1.0 + rng.uniform(-jitter, jitter, n_est)) / rate
    gaps = rng.random(n_est) < dropout
    dts[gaps] = rng.uniform(2.0 / rate, max_gap, int(gaps.sum()))
    t = np.concatenate([[0.0], np.cumsum(dts)])
    t = t[t <= duration]
    # reference: three sines per joint
    lo = np.maximum(arm.model.lowerPositionLimit[:d], -np.pi)
    hi = np.minimum(arm.model.upperPositionLimit[:d], np.pi)
    centre = 0.5 * (lo + hi)
    freq = rng.uniform(0.1, 0.6, (3, d))
    phase = rng.uniform(0, 2 * np.pi, (3, d))
    amp = np.minimum(amplitude, 0.25 * (hi - lo)) / 3.0

    def ref(tt):
        w = 2 * np.pi * freq
        arg = w * tt + phase
        return (centre + amp * np.sin(arg).sum(axis=0), (amp * w * np.cos(arg)).sum(axis=0),
                (-amp * w * w * np.sin(arg)).sum(axis=0))

    fs, vs = np.full(d, float(stribeck)), 0.1
    rip = np.full(d, float(ripple))

    def accel(x, tau):
        q, qd = x[:d], x[d:]
        err = fs * np.exp(-(qd / vs) ** 2) * np.sign(qd) + rip * np.sin(6.0 * q)
        return np.concatenate([qd, f_true(q, qd, tau - err)])

    import pinocchio as pin

    kp, kd = 400.0, 40.0
    model, data = arm.model, arm.model.createData()  # the URDF's nominal model: the feed-forward
    x = np.concatenate(ref(0.0)[:2])
    Q, QD, TAU = np.empty((t.size, d)), np.empty((t.size, d)), np.empty((t.size, d))
    for k in range(t.size):
        qr, qdr, qddr = ref(t[k])
        q, qd = x[:d], x[d:]
        tau = (pin.rnea(model, data, qr, qdr, qddr + kp * (qr - q) + kd * (qdr - qd))
               + arm.friction_torque(nominal, qdr))
        Q[k], QD[k], TAU[k] = q, qd, tau
        if k + 1 == t.size:
            break
        h_all = t[k + 1] - t[k]
        m = max(1, int(math.ceil(h_all / substep)))
        h = h_all / m
        for _ in range(m):
            k1 = accel(x, tau)
            k2 = accel(x + 0.5 * h * k1, tau)
            k3 = accel(x + 0.5 * h * k2, tau)
            k4 = accel(x + h * k3, tau)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def measure(a, noise, step):
        out = a + rng.uniform(-noise, noise, a.shape) if noise > 0 else a.copy()
        return np.round(out / step) * step if step > 0 else out

    log = RobotLog(t=t, q=measure(Q, q_noise, q_step), tau=measure(TAU, tau_noise, tau_step),
                   qd=measure(QD, qd_noise, 0.0) if velocities else None)
    log.meta.update(theta=theta, parameter_names=list(parameter_names(arm)), robot=arm.model.name,
                    source=f"synthetic_log(robot={arm.model.name!r}, duration={duration:g}, seed={seed})")
    return log


# ---------------------------------------------------------------------------
# log -> strips
# ---------------------------------------------------------------------------

@dataclass
class Preprocessing:
    """What :func:`log_to_strips` did to a log (all times in s, rates in Hz).

    Attributes
    ----------
    n_raw : int
        Samples in the log.
    dt_raw : tuple of float
        Smallest, median and largest sample interval of the log.
    dt : float
        Interval of the uniform grid (linear interpolation onto it).
    n_grid : int
        Samples on the grid.
    cutoff_hz : float
        Cut-off of the zero-phase Butterworth low-pass (``sosfiltfilt``,
        effective order twice ``order``), applied to q, qd and tau.
    order : int
    velocities : str
        ``"measured"`` (filtered) or ``"differentiated"`` (central differences of the filtered q).
    accelerations : str
        ``"differentiated"`` (central differences of the filtered velocities).
    edge_samples : int
        Grid samples dropped at each end (the filter's transients).
    decimation : int
        One grid sample kept in ``decimation``.
    rate_hz : float
        Sampling rate of the strips.
    n_samples, n_strips : int
        Samples kept and strips (``n_samples * n_dof``).
    """

    n_raw: int
    dt_raw: tuple
    dt: float
    n_grid: int
    cutoff_hz: float
    order: int
    velocities: str
    accelerations: str
    edge_samples: int
    decimation: int
    rate_hz: float
    n_samples: int
    n_strips: int

    def as_dict(self):
        """The record as a plain dict (for JSON)."""
        return dataclasses.asdict(self)


@dataclass
class Strips:
    """Strips of a log: ``y = Phi theta + v``, rows sample by sample (joint ``j`` of sample ``k`` at ``k n_dof + j``).

    Attributes
    ----------
    Phi : ndarray, shape (N n_dof, n_params)
    y : ndarray, shape (N n_dof,)
        Filtered measured torques.
    t : ndarray, shape (N,)
        Sample times.
    q, qd, qdd, tau : ndarray, shape (N, n_dof)
        The filtered signals the strips were built from.
    scales : ndarray, shape (n_dof,)
        Per-joint scales (:func:`residual_scales` of these strips).
    record : Preprocessing
    """

    Phi: np.ndarray
    y: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    scales: np.ndarray
    record: Preprocessing

    @property
    def n_dof(self):
        """Number of joints (rows per sample)."""
        return int(self.q.shape[1])

    def split(self, fraction):
        """``(first, rest)``: the first ``fraction`` of the samples in time and the others.

        ``first`` gets the scales of its own strips (:func:`residual_scales`),
        ``rest`` the same ones: the noise bound is chosen on the training
        part and applied to the held-out part.

        Parameters
        ----------
        fraction : float
            In (0, 1).
        """
        if not 0.0 < fraction < 1.0:
            raise ValueError(f"fraction must be in (0, 1), got {fraction}")
        N = self.t.shape[0]
        k = int(round(fraction * N))
        if not 0 < k < N:
            raise ValueError(f"split at {fraction} leaves no sample on one side of {N}")
        first = self._part(slice(0, k))
        return first, self._part(slice(k, N), first.scales)

    def _part(self, sl, scales=None):
        d = self.n_dof
        rows = slice(sl.start * d, sl.stop * d)
        Phi, y = self.Phi[rows], self.y[rows]
        return Strips(Phi=Phi, y=y, t=self.t[sl], q=self.q[sl], qd=self.qd[sl], qdd=self.qdd[sl], tau=self.tau[sl],
                      scales=residual_scales(Phi, y, d) if scales is None else scales.copy(), record=self.record)


def residual_scales(Phi, y, n_dof):
    r"""Per-joint scales: the standard deviation of the least-squares residual of each joint.

    .. math:: c_j = \mathrm{std}_k\,(y_{k n + j} - \varphi_{k n + j}^\top \hat\theta_{LS})

    A joint whose residual is zero (or a fit with fewer rows than parameters)
    falls back to the standard deviation of its torque, then to 1.

    Parameters
    ----------
    Phi : ndarray, shape (N n_dof, n_params)
    y : ndarray, shape (N n_dof,)
    n_dof : int

    Returns
    -------
    ndarray, shape (n_dof,)
    """
    Phi = np.asarray(Phi, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if Phi.shape[0] > Phi.shape[1]:
        from scipy.linalg import lstsq

        # columns scaled to unit norm, then complete orthogonal factorisation (gelsy): fast and rank-revealing
        nrm = np.sqrt((Phi * Phi).sum(axis=0))
        nrm = np.where(nrm > 0, nrm, 1.0)
        r = y - (Phi / nrm) @ lstsq(Phi / nrm, y, lapack_driver="gelsy", check_finite=False)[0]
    else:
        r = y
    c = r.reshape(-1, n_dof).std(axis=0)
    ys = y.reshape(-1, n_dof).std(axis=0)
    c = np.where(c > 1e-12 * (1.0 + ys), c, ys)
    return np.where(c > 0, c, 1.0)


def _positive(value, name):
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


def log_to_strips(plant, log, cutoff=config.IDENTIFY_CUTOFF_HZ, *, order=config.IDENTIFY_FILTER_ORDER, dt=None,
                  edge=None, decimate=None):
    r"""Strips of ``plant`` from a log: resample, zero-phase low-pass, differentiate, drop edges, decimate.

    Steps (each recorded in the returned :class:`Preprocessing`):

    1. linear interpolation of q, qd (if present) and tau onto the uniform grid
       ``t0, t0 + dt, ...`` (default ``dt``: the median interval of the log);
    2. ``sos = butter(order, cutoff, fs=1/dt)``, ``sosfiltfilt`` along time on
       q, qd and tau alike (zero phase: no delay between the signals);
    3. ``qd`` (if the log has none) and ``qdd`` by central differences
       (``numpy.gradient``) of the filtered signals;
    4. ``edge`` s dropped at each end (default ``config.IDENTIFY_EDGE_PERIODS /
       cutoff``), where the filter's transients sit;
    5. one sample kept in ``decimate`` (default: a rate of about
       ``config.IDENTIFY_RATE_PER_CUTOFF * cutoff``; the low-pass is the
       anti-aliasing filter);
    6. ``Phi, y = plant.record(q, qd, qdd, tau)``.

    Parameters
    ----------
    plant : MechanicalPlant
    log : RobotLog
    cutoff : float
        Low-pass cut-off (Hz), below the grid's Nyquist rate.
    order : int
        Butterworth order.
    dt : float, optional
        Grid interval (s).
    edge : float, optional
        Time dropped at each end (s).
    decimate : int, optional
        Decimation factor (>= 1).

    Returns
    -------
    Strips
    """
    from scipy.signal import butter, sosfiltfilt

    log = check_log(log.t, log.q, log.tau, log.qd, n_dof=plant.n_dof)
    cutoff = _positive(cutoff, "cutoff")
    order = int(order)
    if order < 1:
        raise ValueError(f"order must be >= 1, got {order}")
    t = log.t
    dts = np.diff(t)
    dt = float(np.median(dts)) if dt is None else _positive(dt, "dt")
    grid = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
    if cutoff >= 0.5 / dt:
        raise ValueError(f"cutoff {cutoff:g} Hz must be below the Nyquist rate of the grid ({0.5 / dt:g} Hz)")

    def resample(a):
        return np.column_stack([np.interp(grid, t, a[:, j]) for j in range(a.shape[1])])

    sos = butter(order, cutoff, fs=1.0 / dt, output="sos")
    n_edge = int(math.ceil((config.IDENTIFY_EDGE_PERIODS / cutoff if edge is None else float(edge)) / dt - 1e-9))
    if 2 * n_edge + 3 * order + 2 >= grid.size:
        raise ValueError(f"the log ({t[-1] - t[0]:g} s) is too short for cutoff {cutoff:g} Hz "
                         f"(the filter edges take {2 * n_edge * dt:g} s)")
    q = sosfiltfilt(sos, resample(log.q), axis=0)
    tau = sosfiltfilt(sos, resample(log.tau), axis=0)
    if log.qd is not None:
        qd, how = sosfiltfilt(sos, resample(log.qd), axis=0), "measured"
    else:
        qd, how = np.gradient(q, dt, axis=0), "differentiated"
    qdd = np.gradient(qd, dt, axis=0)
    if decimate is None:
        decimate = max(1, int(round(1.0 / (dt * config.IDENTIFY_RATE_PER_CUTOFF * cutoff))))
    decimate = int(decimate)
    if decimate < 1:
        raise ValueError(f"decimate must be >= 1, got {decimate}")
    keep = np.arange(n_edge, grid.size - n_edge, decimate)
    sig = [np.ascontiguousarray(a[keep]) for a in (q, qd, qdd, tau)]
    Phi, y = plant.record(*sig)
    rec = Preprocessing(n_raw=int(t.size), dt_raw=(float(dts.min()), float(np.median(dts)), float(dts.max())),
                        dt=dt, n_grid=int(grid.size), cutoff_hz=cutoff, order=order, velocities=how,
                        accelerations="differentiated", edge_samples=n_edge, decimation=decimate,
                        rate_hz=1.0 / (dt * decimate), n_samples=int(keep.size), n_strips=int(y.size))
    return Strips(Phi=Phi, y=y, t=grid[keep], q=sig[0], qd=sig[1], qdd=sig[2], tau=sig[3],
                  scales=residual_scales(Phi, y, plant.n_dof), record=rec)


# ---------------------------------------------------------------------------
# the smallest consistent bound
# ---------------------------------------------------------------------------

@dataclass
class SmallestBound:
    r"""The L-infinity fit of :func:`smallest_bound`.

    Attributes
    ----------
    s : float
        :math:`\max_i |y_i - \varphi_i^\top\theta^\star| / c_i`, evaluated at the
        returned parameter: the set at bounds ``s c`` holds ``theta`` (non-empty).
    theta : ndarray, shape (n_params,)
        The minimax parameter (inside the prior box, when one was given).
    s_lp : float
        The LP's optimal value (equal to ``s`` up to the solver's tolerance).
    scale : ndarray, shape (m,)
        Per-row scales ``c_i``.
    residual : ndarray, shape (m,)
        ``(y - Phi theta) / c``.
    active : list of dict
        Per joint: ``rows`` (rows whose residual reaches ``s`` within
        ``active_rtol`` or that carry a dual multiplier), ``samples``
        (``rows // n_dof``), ``signs`` and ``worst`` (the joint's own
        largest ``|residual|``, relative to ``s``).
    wall_s : float
    """

    s: float
    theta: np.ndarray
    s_lp: float
    scale: np.ndarray
    residual: np.ndarray
    active: list
    wall_s: float


def _row_scales(scale, m, n_dof):
    c = np.asarray(scale, dtype=np.float64).reshape(-1)
    if c.size == m:
        rows = c
    elif n_dof is not None and c.size == n_dof and m % n_dof == 0:
        rows = np.tile(c, m // n_dof)
    elif c.size == 1:
        rows = np.full(m, c[0])
    else:
        raise ValueError(f"scale must have one entry per row ({m}) or per joint, got {c.size}")
    if not (np.isfinite(rows).all() and (rows > 0).all()):
        raise ValueError("scale must be positive and finite")
    return rows


def _solve_lp(c, A_ub, b_ub, bounds):
    """The LP of :func:`smallest_bound`: HiGHS through the library's scipy wrapper (one place to reroute it)."""
    from .lp.highs import linprog, lp_options

    return linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs", options=lp_options())


def smallest_bound(Phi, y, scale=1.0, *, lower=None, upper=None, n_dof=None, active_rtol=1e-7):
    r"""The smallest noise bound the data admit: :math:`\min s` s.t. :math:`|y_i - \varphi_i^\top\theta| \le s\,c_i`.

    One LP in :math:`(\theta, s)` (HiGHS), on rows divided by their scales and
    variables scaled by powers of two. A bound :math:`\gamma_i = \mu\, s\, c_i`
    with :math:`\mu > 1` gives a non-empty set (it holds :attr:`SmallestBound.theta`);
    with :math:`\mu < 1` (below the LP's tolerance) the set is empty and the
    estimators report ``INCONSISTENT``. Choosing the margin: :math:`s` is the
    worst residual *on the training data*; held-out data, and a log of the same
    robot on another day, can exceed it, so the margin is what the user is
    ready to claim beyond it (``config.IDENTIFY_MARGIN``, 5 %, is a floor for
    rounding and the recursive estimators' inflation; the held-out coverage
    says whether it was enough).

    Parameters
    ----------
    Phi : array_like, shape (m, n)
    y : array_like, shape (m,)
    scale : float or array_like, shape (m,) or (n_dof,)
        Per-row scales, or per-joint scales (rows sample by sample, ``n_dof``
        given).
    lower, upper : array_like, shape (n,), optional
        A prior box on ``theta`` (both or neither).
    n_dof : int, optional
        Rows per sample (per-joint scales and the per-joint report; default 1).
    active_rtol : float
        Relative tolerance of the active-row report.

    Returns
    -------
    SmallestBound
    """
    t0 = time.perf_counter()
    Phi = np.ascontiguousarray(Phi, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64).reshape(-1)
    if Phi.ndim != 2 or Phi.shape[0] != y.size:
        raise ValueError(f"Phi must have shape (len(y), n), got {Phi.shape} for {y.size} outputs")
    if not (np.isfinite(Phi).all() and np.isfinite(y).all()):
        raise ValueError("Phi and y must be finite")
    m, n = Phi.shape
    d = 1 if n_dof is None else int(n_dof)
    c = _row_scales(scale, m, d)
    A, b = Phi / c[:, None], y / c
    rms = np.sqrt((A * A).mean(axis=0))
    D = np.where(rms > 0, 2.0 ** -np.round(np.log2(np.where(rms > 0, rms, 1.0))), 1.0)
    AD = A * D
    ones = np.ones((m, 1))
    A_ub = np.vstack([np.hstack([AD, -ones]), np.hstack([-AD, -ones])])
    b_ub = np.concatenate([b, -b])
    if (lower is None) != (upper is None):
        raise ValueError("give both lower and upper, or neither")
    if lower is None:
        bounds = [(None, None)] * n
        lo = hi = None
    else:
        lo = np.asarray(lower, dtype=np.float64).reshape(-1)
        hi = np.asarray(upper, dtype=np.float64).reshape(-1)
        if lo.size != n or hi.size != n or not (lo <= hi).all():
            raise ValueError(f"lower and upper must have {n} entries with lower <= upper")
        bounds = list(zip(lo / D, hi / D))
    bounds.append((0.0, None))
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    res = _solve_lp(cost, A_ub, b_ub, bounds)
    if res.status != 0 or res.x is None:
        raise RuntimeError(f"the L-infinity fit failed: {res.message}")
    theta = res.x[:n] * D
    if lo is not None:
        theta = np.clip(theta, lo, hi)
    r = b - A @ theta
    s = float(np.abs(r).max())
    marg = getattr(getattr(res, "ineqlin", None), "marginals", None)
    dual = np.zeros(m) if marg is None else np.abs(np.asarray(marg)[:m]) + np.abs(np.asarray(marg)[m:])
    act = (np.abs(r) >= s * (1.0 - active_rtol)) | (dual > 0)
    active = []
    for j in range(d):
        rows = np.flatnonzero(act[j::d]) * d + j
        worst = float(np.abs(r[j::d]).max()) / s if s > 0 else 0.0
        active.append({"joint": j, "rows": rows.tolist(), "samples": (rows // d).tolist(),
                       "signs": np.sign(r[rows]).astype(int).tolist(), "worst": worst})
    return SmallestBound(s=s, theta=theta, s_lp=float(res.x[n]), scale=c, residual=r, active=active,
                         wall_s=time.perf_counter() - t0)


# ---------------------------------------------------------------------------
# estimators and guaranteed predictions
# ---------------------------------------------------------------------------

def _make_estimator(name, lower, upper):
    from .estimators import (EllipsoidEstimator, ParallelotopeEstimator, PolytopeEstimator,
                             PooledParallelotopeEstimator, ValidatedEstimator)
    from .sets import Box

    if name == "ellipsoid":
        return EllipsoidEstimator.from_box(lower, upper, on_inconsistent="status")
    if name == "parallelotope":
        return ParallelotopeEstimator.from_box(lower, upper, on_inconsistent="status")
    if name == "pooled":
        return PooledParallelotopeEstimator.from_box(lower, upper, on_inconsistent="status")
    if name == "validated":
        return ValidatedEstimator(Box(lower, upper), on_inconsistent="status")
    if name == "polytope":
        return PolytopeEstimator(Box(lower, upper), on_inconsistent="status")
    raise ValueError(f"unknown estimator {name!r}; expected one of {ESTIMATORS}")


def fit_estimators(Phi, y, bounds, lower, upper, names=ESTIMATORS, passes=1, seed=0, witness=None):
    """Feed the strips ``|y - Phi theta| <= bounds`` to each named estimator (prior box ``[lower, upper]``).

    Each estimator runs with ``on_inconsistent="status"``, so a strip that
    misses its set is counted, not raised.

    With ``passes > 1`` the ellipsoid and the parallelotope see the strips
    again, in a random order (seeded by ``seed``) after the first pass in time
    order. A strip already used changes nothing in the exact set, so every
    pass keeps an outer bound of it; the recursive sets, which lose
    information at each step, usually get tighter (``benchmarks/identify.py
    --passes K`` measures by how much). The estimators that store the strips
    (``"validated"``, ``"polytope"``) take one pass.

    ``witness`` (e.g. the minimax parameter of :func:`smallest_bound`) is
    offered to the estimators that store the strips
    (:meth:`~setmembership.PolytopeEstimator.offer_witness`): if it satisfies
    every strip, checked exactly in floating point, their consistency is
    decided without a linear program; if not, by the LP as without it.

    Parameters
    ----------
    Phi : ndarray, shape (m, n)
    y, bounds : ndarray, shape (m,)
    lower, upper : ndarray, shape (n,)
    names : sequence of str
        Any of :data:`ESTIMATORS`.
    passes : int
        Passes over the strips of the recursive estimators (>= 1).
    seed : int
        Seed of the order of the passes after the first.
    witness : array_like, shape (n,), optional
        A parameter believed to lie in every strip and in the box.

    Returns
    -------
    estimators : dict
        Name -> the estimator after all strips.
    info : dict
        Name -> ``{"wall_s", "us_per_strip", "inconsistent", "updated"}``.
    """
    from .status import Status

    passes = int(passes)
    if passes < 1:
        raise ValueError(f"passes must be >= 1, got {passes}")
    ests, info = {}, {}
    for name in names:
        est = _make_estimator(name, lower, upper)
        t0 = time.perf_counter()
        if witness is not None and name in ("validated", "polytope"):
            (est.polytope_estimator if name == "validated" else est).offer_witness(witness)
        st = np.asarray(est.update_batch(Phi, y, bounds=bounds))
        rng = np.random.default_rng(seed)
        for _ in range(passes - 1 if name in ("ellipsoid", "parallelotope", "pooled") else 0):
            perm = rng.permutation(y.size)
            st = np.concatenate([st, np.asarray(est.update_batch(Phi[perm], y[perm], bounds=bounds[perm]))])
        wall = time.perf_counter() - t0
        ests[name] = est
        info[name] = {"wall_s": wall, "us_per_strip": 1e6 * wall / max(1, st.size),
                      "inconsistent": int((st == int(Status.INCONSISTENT)).sum()),
                      "updated": int((st == int(Status.UPDATED)).sum())}
    return ests, info


@dataclass
class Prediction:
    """Guaranteed torque intervals of one estimator on held-out rows.

    Attributes
    ----------
    rows : ndarray of int
        The held-out rows predicted.
    lower, upper : ndarray
        Range of ``phi' theta`` over the estimator's set, per row.
    bound : ndarray
        The noise bound of each row; the guaranteed interval of the measured
        torque is ``[lower - bound, upper + bound]``.
    inside : ndarray of bool
        Whether the measured torque lies in that interval.
    wall_s : float
    """

    rows: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    bound: np.ndarray
    inside: np.ndarray
    wall_s: float

    @property
    def width(self):
        """``upper - lower`` (the parameter uncertainty part of the interval)."""
        return self.upper - self.lower


def _interval(est, name, Phi):
    if name == "validated":
        return est.predict_interval(Phi, exact=False)  # its ellipsoid (no LP); exact=True is the polytope's
    return est.predict_interval(Phi)


def predict_intervals(estimators, Phi, y, bounds, rows=None, exact_rows=None):
    r"""Each estimator's guaranteed interval of the torque on held-out rows, and whether the measurement is inside.

    The interval of row ``i`` is :math:`[\min_\Theta \varphi_i^\top\theta - \gamma_i,
    \max_\Theta \varphi_i^\top\theta + \gamma_i]` over the estimator's set
    :math:`\Theta`: every parameter not falsified by the training data, with
    noise within the bound, gives a torque in it. ``"validated"`` is
    predicted over its ellipsoid (no LP; its exact interval is the polytope's).
    ``"polytope"`` (the exact set, two LPs over all training strips per row) and
    ``"pooled"`` (two LPs over its kept strips per row) are predicted on
    ``exact_rows`` only.

    Parameters
    ----------
    estimators : dict
        Name -> estimator (from :func:`fit_estimators`).
    Phi : ndarray, shape (m, n)
    y, bounds : ndarray, shape (m,)
    rows : array_like of int, optional
        Rows for the recursive estimators (default all).
    exact_rows : array_like of int, optional
        Rows for ``"polytope"`` and ``"pooled"`` (default ``rows``).

    Returns
    -------
    dict
        Name -> :class:`Prediction`.
    """
    rows = np.arange(y.size) if rows is None else np.asarray(rows, dtype=int)
    exact_rows = rows if exact_rows is None else np.asarray(exact_rows, dtype=int)
    out = {}
    for name, est in estimators.items():
        r = exact_rows if name in _LP_PREDICTED else rows
        t0 = time.perf_counter()
        lo, hi = _interval(est, name, Phi[r])
        wall = time.perf_counter() - t0
        lo, hi = np.atleast_1d(np.asarray(lo, float)), np.atleast_1d(np.asarray(hi, float))
        g = bounds[r]
        out[name] = Prediction(rows=r, lower=lo, upper=hi, bound=g,
                               inside=(y[r] >= lo - g) & (y[r] <= hi + g), wall_s=wall)
    return out


# ---------------------------------------------------------------------------
# the whole path
# ---------------------------------------------------------------------------


#: Names that moved to :mod:`setmembership.experiments.identify` (the command's job).
_MOVED_TO_THE_JOB = ("IdentificationResult", "identify", "write_outputs", "render_report", "render_widths",
                     "OUTPUT_FILES")


def __getattr__(name):
    # the old names of the job's parts keep working, with a warning
    if name in _MOVED_TO_THE_JOB:
        import warnings

        from .experiments import identify as job

        warnings.warn(f"setmembership.identification.{name} moved to setmembership.experiments.identify.{name}; "
                      "the old name will be removed", DeprecationWarning, stacklevel=2)
        return getattr(job, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
