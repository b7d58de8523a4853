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
5. :func:`identify` runs it all and :func:`write_outputs` writes
   ``identify.json``, ``report.md``, ``widths.md`` and one figure per joint
   (the command ``setmembership identify LOG``).

:func:`synthetic_log` makes a log of a URDF arm with the library's own
dynamics (Pinocchio through :class:`~setmembership.plants.urdf.URDFArm`):
unmodelled friction and torque ripple (model error), sensor noise,
quantisation and irregular sampling.
"""

import dataclasses
import json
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
    "IdentificationResult",
    "check_log",
    "load_log",
    "save_log",
    "synthetic_log",
    "log_to_strips",
    "residual_scales",
    "smallest_bound",
    "fit_estimators",
    "predict_intervals",
    "identify",
    "write_outputs",
    "render_report",
    "render_widths",
    "ESTIMATORS",
    "OUTPUT_FILES",
]

#: Estimators :func:`fit_estimators` knows, in report order. ``"polytope"`` is the
#: exact set (all strips, :class:`~setmembership.PolytopeEstimator`): its interval
#: is two LPs over all strips per row, the reference of the width ratios. ``"pooled"``
#: (:class:`~setmembership.PooledParallelotopeEstimator`) is recursive, but its interval
#: is two small LPs per row: it is predicted on the exact set's rows only.
ESTIMATORS = ("ellipsoid", "parallelotope", "pooled", "validated", "polytope")
#: Estimators predicted on the exact set's rows only (an LP per row).
_LP_PREDICTED = ("pooled", "polytope")

#: Most joints the command writes a figure for (``joint<j>.png``).
_MAX_FIGURES = 32

#: Files :func:`write_outputs` may write.
OUTPUT_FILES = ("identify.json", "report.md", "widths.md") + tuple(f"joint{j}.png" for j in range(1, _MAX_FIGURES + 1))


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

@dataclass
class IdentificationResult:
    """Everything :func:`identify` computed (see :meth:`summary` for the JSON form).

    Attributes
    ----------
    names : tuple of str
        Parameter names.
    train, test : Strips
    bound : SmallestBound
        On the training strips.
    margin : float
    bounds_train, bounds_test : ndarray
        ``margin * s * c_j`` per row.
    fit : dict
        Per estimator: cost and statuses of the training updates.
    predictions : dict
        Per estimator: :class:`Prediction` on the held-out rows.
    estimators : dict
        The estimators after the training strips.
    timings : dict
        Wall time per stage (s).
    settings : dict
        The arguments.
    """

    names: tuple
    train: Strips
    test: Strips
    bound: SmallestBound
    margin: float
    bounds_train: np.ndarray
    bounds_test: np.ndarray
    fit: dict
    predictions: dict
    estimators: dict
    timings: dict
    settings: dict

    def width_table(self):
        """Per estimator and joint: median width, median and max ratio to the exact set, coverage.

        Ratios are taken on the rows where the exact set was predicted.

        Returns
        -------
        dict
            ``{name: {"median_width": [...], "ratio_median": [...], "ratio_max": [...],
            "ratio_median_all": float, "coverage": [...], "coverage_all": float}}``.
        """
        d = self.test.n_dof
        ex = self.predictions.get("polytope")
        out = {}
        for name, p in self.predictions.items():
            joint = p.rows % d
            row = {"median_width": [], "ratio_median": [], "ratio_max": [], "coverage": []}
            ratios_all = []
            if ex is not None:
                pos = {int(r): i for i, r in enumerate(p.rows)}
                sel = np.array([pos[int(r)] for r in ex.rows if int(r) in pos], dtype=int)
                ew = ex.width[[i for i, r in enumerate(ex.rows) if int(r) in pos]]
                ratio = p.width[sel] / np.maximum(ew, 1e-300)
                rj = p.rows[sel] % d
            for j in range(d):
                mask = joint == j
                row["median_width"].append(float(np.median(p.width[mask])) if mask.any() else math.nan)
                row["coverage"].append(float(p.inside[mask].mean()) if mask.any() else math.nan)
                if ex is not None and (rj == j).any():
                    row["ratio_median"].append(float(np.median(ratio[rj == j])))
                    row["ratio_max"].append(float(ratio[rj == j].max()))
                else:
                    row["ratio_median"].append(math.nan)
                    row["ratio_max"].append(math.nan)
            if ex is not None and sel.size:
                ratios_all = ratio
            row["ratio_median_all"] = float(np.median(ratios_all)) if len(ratios_all) else math.nan
            row["coverage_all"] = float(p.inside.mean())
            row["median_width_all"] = float(np.median(p.width))
            out[name] = row
        return out

    def summary(self):
        """A JSON-ready dict: settings, preprocessing, bound, fits, widths and coverage, timings, with units."""
        b = self.bound
        d = self.test.n_dof
        return {
            "units": {"torque": "N m (N for prismatic joints)", "time": "s", "rate": "Hz", "width": "N m",
                      "bound": "N m", "ratio": "1", "coverage": "fraction of held-out torques",
                      "theta": "SI: kg, kg m, kg m^2 (rigid-body), N m s/rad (viscous), N m (Coulomb, offset), "
                               "kg m^2 (armature)"},
            "settings": self.settings,
            "preprocessing": self.train.record.as_dict(),
            "n_params": len(self.names),
            "parameter_names": list(self.names),
            "n_train_strips": int(self.train.y.size),
            "n_test_strips": int(self.test.y.size),
            "joint_scales_Nm": self.train.scales.tolist(),
            "smallest_bound": {"s": b.s, "s_lp": b.s_lp, "margin": self.margin,
                               "bound_per_joint_Nm": (self.margin * b.s * self.train.scales).tolist(),
                               "active": [{"joint": a["joint"], "samples": a["samples"],
                                           "times_s": [float(self.train.t[k]) for k in a["samples"]],
                                           "signs": a["signs"], "worst": a["worst"]} for a in b.active],
                               "wall_s": b.wall_s},
            "minimax_theta": dict(zip(self.names, b.theta.tolist())),
            "fit": self.fit,
            "widths": self.width_table(),
            "prediction_wall_s": {k: p.wall_s for k, p in self.predictions.items()},
            "prediction_rows": {k: int(p.rows.size) for k, p in self.predictions.items()},
            "n_dof": d,
            "timings_s": self.timings,
        }


def identify(plant, log, *, cutoff=config.IDENTIFY_CUTOFF_HZ, split=config.IDENTIFY_SPLIT,
             margin=config.IDENTIFY_MARGIN, estimators=ESTIMATORS, lower=None, upper=None,
             exact_rows=config.IDENTIFY_EXACT_ROWS, decimate=None, order=config.IDENTIFY_FILTER_ORDER, passes=1):
    """From a log to guaranteed torque bands on its held-out part.

    :func:`log_to_strips`; the first ``split`` of the samples (in time) for
    training, the rest held out; :func:`smallest_bound` on the training strips
    (within the prior box); bounds ``margin * s * c_j``; :func:`fit_estimators`;
    :func:`predict_intervals` on every held-out row (the exact set on
    ``exact_rows`` rows spread evenly over them).

    Parameters
    ----------
    plant : MechanicalPlant
    log : RobotLog
    cutoff : float
        Low-pass cut-off (Hz).
    split : float
        Share of the samples used for training, in (0, 1).
    margin : float
        Bound used, as a multiple of the smallest consistent bound (> 0).
    estimators : sequence of str
        Any of :data:`ESTIMATORS`.
    lower, upper : array_like, optional
        The prior box (default ``plant.physical_prior_box(config.IDENTIFY_PRIOR_RELATIVE,
        config.IDENTIFY_PRIOR_ABSOLUTE)`` for a URDF arm; required otherwise).
    exact_rows : int
        Held-out rows the exact set is predicted on, about (whole samples,
        every joint, spread evenly; 0: none).
    decimate : int, optional
        As for :func:`log_to_strips`.
    order : int
        Butterworth order.
    passes : int
        Passes of the recursive estimators over the training strips (see
        :func:`fit_estimators`).

    Returns
    -------
    IdentificationResult
    """
    margin = _positive(margin, "margin")
    names = tuple(estimators)
    for n in names:
        if n not in ESTIMATORS:
            raise ValueError(f"unknown estimator {n!r}; expected some of {', '.join(ESTIMATORS)}")
    if lower is None or upper is None:
        if not hasattr(plant, "n_base"):
            raise ValueError("lower and upper (the prior box) are needed for this plant")
        lower, upper = plant.physical_prior_box(config.IDENTIFY_PRIOR_RELATIVE, config.IDENTIFY_PRIOR_ABSOLUTE)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    timings = {}
    t0 = time.perf_counter()
    strips = log_to_strips(plant, log, cutoff, decimate=decimate, order=order)
    train, test = strips.split(split)
    timings["strips"] = time.perf_counter() - t0
    d = plant.n_dof
    sb = smallest_bound(train.Phi, train.y, train.scales, lower=lower, upper=upper, n_dof=d)
    timings["smallest_bound"] = sb.wall_s
    g_train = margin * sb.s * np.tile(train.scales, train.y.size // d)
    g_test = margin * sb.s * np.tile(train.scales, test.y.size // d)
    t0 = time.perf_counter()
    ests, fit = fit_estimators(train.Phi, train.y, g_train, lower, upper, names, passes=passes, witness=sb.theta)
    timings["estimators"] = time.perf_counter() - t0
    for n, f in fit.items():
        timings[f"fit_{n}"] = f["wall_s"]
    n_test = test.t.size  # the exact set on whole samples (every joint), spread evenly over the held-out part
    k = min(int(math.ceil(int(exact_rows) / d)), n_test)
    samples = np.unique(np.linspace(0, n_test - 1, k).round().astype(int)) if k > 0 else np.zeros(0, int)
    ex_rows = (samples[:, None] * d + np.arange(d)).reshape(-1)
    t0 = time.perf_counter()
    ests_pred = {n: e for n, e in ests.items() if n not in _LP_PREDICTED or ex_rows.size}
    preds = predict_intervals(ests_pred, test.Phi, test.y, g_test, exact_rows=ex_rows)
    timings["predictions"] = time.perf_counter() - t0
    for n, p in preds.items():
        timings[f"predict_{n}"] = p.wall_s
    settings = {"cutoff_hz": float(cutoff), "split": float(split), "margin": margin, "estimators": list(names),
                "exact_rows": int(ex_rows.size), "order": int(order), "passes": int(passes), "source": log.meta.get("source", ""),
                "plant": repr(plant)}
    return IdentificationResult(names=parameter_names(plant), train=train, test=test, bound=sb, margin=margin,
                                bounds_train=g_train, bounds_test=g_test, fit=fit, predictions=preds,
                                estimators=ests, timings=timings, settings=settings)


def render_report(result):
    """The Markdown report of an :class:`IdentificationResult` (and the widths table as its last section).

    Parameters
    ----------
    result : IdentificationResult

    Returns
    -------
    report, widths : str
    """
    s = result.summary()
    d = s["n_dof"]
    pre = s["preprocessing"]
    sb = s["smallest_bound"]
    lines = ["# Bounded-error identification", "",
             f"Log: {s['settings']['source'] or '(in memory)'}; plant: {s['settings']['plant']}.", "",
             "## Preprocessing", "",
             f"{pre['n_raw']} samples, intervals {1e3 * pre['dt_raw'][0]:.3g} / {1e3 * pre['dt_raw'][1]:.3g} / "
             f"{1e3 * pre['dt_raw'][2]:.3g} ms (min / median / max); resampled at {1e3 * pre['dt']:.3g} ms; "
             f"zero-phase Butterworth low-pass, order {pre['order']}, cut-off {pre['cutoff_hz']:g} Hz, on q, qd, "
             f"tau; velocities {pre['velocities']}, accelerations {pre['accelerations']}; "
             f"{pre['edge_samples']} samples dropped at each end; decimation {pre['decimation']} "
             f"({pre['rate_hz']:.4g} Hz); {pre['n_samples']} samples.", "",
             f"{s['n_train_strips']} training strips, {s['n_test_strips']} held-out strips, "
             f"{s['n_params']} parameters.", "",
             "## Smallest consistent bound", "",
             f"s* = {sb['s']:.6g} (LP {sb['s_lp']:.6g}) times the joint scales (least-squares residual standard "
             f"deviations); bound used: {sb['margin']:g} s*.", "",
             "| joint | scale (N m) | bound (N m) | active samples | worst residual / s* |",
             "|---|---|---|---|---|"]
    for j in range(d):
        a = sb["active"][j]
        lines.append(f"| {j + 1} | {s['joint_scales_Nm'][j]:.4g} | {sb['bound_per_joint_Nm'][j]:.4g} | "
                     f"{len(a['samples'])} | {a['worst']:.3f} |")
    lines += ["", "## Training", "", "| estimator | us per strip | inconsistent | updated |", "|---|---|---|---|"]
    for n, f in s["fit"].items():
        lines.append(f"| {n} | {f['us_per_strip']:.1f} | {f['inconsistent']} | {f['updated']} |")
    widths = render_widths(result)
    lines += ["", "## Held-out predictions", "", widths, "", "## Time per stage", "",
              "| stage | s |", "|---|---|"]
    lines += [f"| {k} | {v:.3f} |" for k, v in s["timings_s"].items()]
    return "\n".join(lines) + "\n", widths + "\n"


def render_widths(result):
    """The table of median interval widths per joint, their ratio to the exact set's and the coverage (Markdown).

    Parameters
    ----------
    result : IdentificationResult

    Returns
    -------
    str
    """
    tab = result.width_table()
    d = result.test.n_dof
    head = "| estimator | " + " | ".join(f"joint {j + 1}" for j in range(d)) + " | all |"
    lines = ["Median width of the guaranteed interval (N m), its median ratio to the exact set's on the rows "
             "where that was computed, and the share of measured torques inside the interval widened by the "
             "bound.", "", head, "|---" * (d + 2) + "|"]
    for n, row in tab.items():
        lines.append(f"| {n} width | " + " | ".join(f"{w:.3g}" for w in row["median_width"])
                     + f" | {row['median_width_all']:.3g} |")
        lines.append(f"| {n} / exact | " + " | ".join(f"{w:.3g}" for w in row["ratio_median"])
                     + f" | {row['ratio_median_all']:.3g} |")
        lines.append(f"| {n} coverage | " + " | ".join(f"{w:.3f}" for w in row["coverage"])
                     + f" | {row['coverage_all']:.3f} |")
    return "\n".join(lines)


def write_outputs(result, out, figures=True):
    """Write ``identify.json``, ``report.md``, ``widths.md`` and ``joint<j>.png`` into the directory ``out``.

    The directory is replaced as a whole (:class:`setmembership.experiments.output.OutputDirectory`).

    Parameters
    ----------
    result : IdentificationResult
    out : str or path
    figures : bool

    Returns
    -------
    list of str
        The files written.
    """
    from .experiments.output import OutputDirectory

    summary = result.summary()
    report, widths = render_report(result)
    files = ["identify.json", "report.md", "widths.md"]
    with OutputDirectory(out, OUTPUT_FILES) as tmp:
        with open(os.path.join(tmp, "identify.json"), "w", encoding="utf-8") as f:
            json.dump(_finite(summary), f, indent=1, default=_json_default)
        with open(os.path.join(tmp, "report.md"), "w", encoding="utf-8") as f:
            f.write(report)
        with open(os.path.join(tmp, "widths.md"), "w", encoding="utf-8") as f:
            f.write(widths)
        if figures:
            from .plotting import identify_figures

            files += identify_figures(result, tmp, max_joints=_MAX_FIGURES)
    return files


def _finite(x):
    """``x`` with every NaN or infinite float replaced by None (strict JSON)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
