"""Closed-loop simulation of any mechanical plant under the library's controllers.

One loop for every :class:`~setmembership.plants.base.MechanicalPlant`
(:class:`~setmembership.plants.two_link.TwoLinkArm`,
:class:`~setmembership.plants.single_link.SingleLink`,
:class:`~setmembership.plants.urdf.URDFArm`, a user's plant), per controller
sample :math:`t_k = k T_s` (1 kHz by default):

1. the true parameter switches if a switch time has come (piecewise-constant
   load, e.g. a payload change); a commanded estimator reset (the paper's known
   switch times) happens; a pending centre whose computation delay has elapsed
   enters the loop (:func:`setmembership.control.switching.begin_sample`);
2. the controller computes :math:`u_k` from the measured :math:`q, \\dot q`:
   computed torque :math:`u = Y(q, \\dot q, v)\\,\\theta` with
   :math:`v = \\ddot q_d + 2\\lambda\\dot e + \\lambda^2 e` and the parameter in
   the loop (only the plant's regressor is needed), or Slotine-Li (needs the
   plant's optional ``slotine_li_regressor``);
3. :math:`u_k` is held (zero-order hold) over :math:`[t_k, t_{k+1})` and fed to a
   first-order actuator per joint, :math:`\\tau_i \\dot u_{a,i} = u_i - u_{a,i}`
   (``tau_i = 0``: ideal, :math:`u_a = u`); the joints receive
   :math:`u_a + d(t)` with the disturbance :math:`d_i = A_i \\sin 2\\pi f_i t`
   (the paper's :math:`[\\sin 20\\pi t, 2\\sin 13\\pi t]` on the two-link arm);
4. the acceleration at the sample, :math:`\\ddot q_k`, is taken from the true
   dynamics (the paper assumes a measured acceleration; here it is exact, so the
   only uncertainty in the data is the disturbance and the torque choice below);
5. the estimator sees one strip per joint, :math:`|y_i - Y_i(q_k, \\dot q_k, \\ddot q_k)\\theta|
   \\le \\bar d_i`, with the torque data :math:`y` chosen by ``torque_data``:

   * ``"applied"`` (default): the actuator output :math:`u_a(t_k)`, the torque the
     actuator actually delivers at the joint (what a joint torque sensor on the
     actuator measures). The external disturbance is *not* included: it is the
     unknown-but-bounded noise (:math:`|d_i| \\le (1, 2) < \\bar d = (2, 4)` in
     the paper), so the true parameter is never falsified. This is the reading
     under which the paper's claims reproduce; with the ideal actuator it
     equals the commanded torque, exactly the paper's data.
   * ``"commanded"``: the controller's :math:`u_k`. With actuator lag
     :math:`u - u_a` is far larger than :math:`\\bar d`: the unfalsified set
     becomes empty (reported, never diverges: see
     :class:`~setmembership.control.unfalsified.UnfalsifiedController`).
   * ``"joint"``: :math:`u_a + d`, the total joint torque; the true parameter
     then has zero residual (an idealised torque sensor seeing the disturbance).

6. the plant is integrated to :math:`t_{k+1}` with ``substeps`` fixed RK4 steps
   (state :math:`q, \\dot q, u_a`; the disturbance is evaluated inside the steps).

The switching rule (falsification test, delay, freeze after an empty set,
resets) is :mod:`setmembership.control.switching`, the same compiled steps the
controller's Python API runs, on the controller's own state: the controller
keeps its records whichever loop ran.

Two loops run this, chosen by the plant:

* **Compiled** (the library's plants with numba kernels: the two-link arm and
  the single link): the whole loop is one numba function (:func:`_run_kernel`).
  With a :class:`~setmembership.estimators.base.CompiledEstimator` (the
  ellipsoid) the Fogel-Huang update (:func:`setmembership.kernels.ud_update`)
  runs inside it too, and the 5 s paper scenario takes a few milliseconds.
* **Python around the dynamics** (every other plant, e.g. a
  :class:`~setmembership.plants.urdf.URDFArm` whose dynamics is Pinocchio's
  C++): Python calls the plant's regressor and forward dynamics, and the same
  compiled data step as the compiled loop (falsification test, the ellipsoid
  update, the switching decision) for the rest.

With an estimator whose centre needs Python (the polytope's LP, the validated
estimator, the Kalman filter) either loop hands over at each falsification
(and each commanded reset): the strips recorded since the previous hand-over
are fed in one ``update_batch`` call, the centre is computed, and the loop
resumes. The Kalman baseline with ``switching="every-sample"`` hands over at
every sample (filterpy runs in Python: about 0.1-0.2 ms per sample).

A blow-up (non-finite or huge state or torque, or a non-positive-definite true
inertia) stops the loop: the result has ``stable=False``, the arrays are
truncated to the samples actually simulated, and ``message`` says when and why.

Monte Carlo on a cluster. A closed-loop run is one picklable call,
``simulate(scenario, controller)``; for many runs, submit it to any
:class:`concurrent.futures.Executor` (a process pool, or a ``dask.distributed``
``Client.get_executor()``): see the docs page on robots.
"""

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np

from .kernels import parallelotope as pk
from . import config, kernels
from ._validation import as_float_array, as_matrix, as_positive, as_vector
from .control import switching as sw
from .control.computed_torque import ComputedTorqueController, computed_torque_into
from .control.slotine_li import SlotineLiController, slotine_li_into
from .control.unfalsified import UnfalsifiedController, ellipsoid_update_flops, parallelotope_update_flops
from .estimators.base import prior_ball_radius2
from .estimators.parallelotope import ParallelotopeEstimator
from .sets import Ellipsoid
from .plants.base import OK
from .plants.single_link import SingleLink, single_link_forward_dynamics_into, single_link_regressor_into
from .plants.two_link import TwoLinkArm, forward_dynamics_into, regressor_into

__all__ = [
    "TORQUE_DATA",
    "Scenario",
    "paper_scenario",
    "payload_scenario",
    "payload_profile",
    "payload_drift_bound",
    "SimulationResult",
    "simulate",
    "SimulationError",
    "actuator_tau",
    "compiled_plant",
]

#: Accepted values of ``Scenario.torque_data`` (see the module docstring).
TORQUE_DATA = ("applied", "commanded", "joint")

_TORQUE_CODE = {"applied": 0, "commanded": 1, "joint": 2}

# controller modes of the loops
_MODE_EXTERNAL = 0    # unfalsified, centre computed in Python at falsifications
_MODE_ELLIPSOID = 1   # unfalsified, Fogel-Huang update inside the compiled data step
_MODE_SLOTINE_LI = 2
_MODE_FIXED = 3       # computed torque, fixed parameter
_MODE_ORACLE = 4      # computed torque with the true parameter of each sample (the floor)
_MODE_PARALLELOTOPE = 5  # unfalsified, the parallelotope's update and centre inside the compiled data step

# events returned by the loops
_EV_END = 0
_EV_FALSIFIED = 1
_EV_RESET = 2
_EV_BLOWUP_TORQUE = 3
_EV_BLOWUP_STATE = 4
_EV_SINGULAR = 5

# the library's plants whose numba kernels are compiled into _run_kernel (by exact type:
# a subclass may change the dynamics)
_PLANT_TWO_LINK = 0
_PLANT_SINGLE_LINK = 1
_COMPILED_PLANTS = {TwoLinkArm: _PLANT_TWO_LINK, SingleLink: _PLANT_SINGLE_LINK}


def compiled_plant(plant):
    """Whether ``plant`` runs in the fully compiled loop (its kernels are compiled into it).

    True for :class:`~setmembership.plants.two_link.TwoLinkArm` and
    :class:`~setmembership.plants.single_link.SingleLink`; every other plant
    runs the loop with Python around its dynamics.

    Why not a registry that any numba plant could join: the loop would have to
    take the plant's compiled functions as arguments, and numba neither caches
    a function whose arguments are other compiled functions nor lets a cached
    loop call functions chosen at run time, so every run would compile the
    whole loop again, which costs more than the Python calls it saves. A plant
    joins the compiled loop in this module instead: a ``_PLANT_*`` code in
    ``_COMPILED_PLANTS`` and a branch in each of ``_plant_forward``,
    ``_plant_regressor`` and ``_plant_computed_torque``.

    Parameters
    ----------
    plant : object
        A plant.

    Returns
    -------
    bool
    """
    return type(plant) in _COMPILED_PLANTS


class SimulationError(RuntimeError):
    """Raised by :meth:`SimulationResult.raise_if_unstable` for a simulation that blew up."""


def actuator_tau(hz):
    """Time constant of the paper's first-order actuator with corner ``hz``.

    :math:`\\tau = 1/(2\\pi f)`: 20 Hz gives :math:`1/(40\\pi)`, 5 Hz :math:`1/(10\\pi)`.
    ``None`` or 0 gives 0 (ideal actuator).
    """
    if hz is None or hz == 0:
        return 0.0
    hz = float(as_positive(hz, "actuator_hz", ndim=0))
    return 1.0 / (2.0 * math.pi * hz)


# ---------------------------------------------------------------------------
# scenario
# ---------------------------------------------------------------------------


def _sized(value, name, n, default):
    """``value`` (scalar broadcast) or ``default`` as a float vector of length ``n``."""
    if value is None:
        value = default
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    return as_vector(arr, name, n).copy()


@dataclass
class Scenario:
    """A closed-loop experiment with a mechanical plant.

    Vectors per joint have the plant's ``n_dof`` entries (a scalar is
    broadcast); ``None`` takes the default. The defaults are Tsao and Safonov's
    for the two-link arm (``q0 = (0.4, 0.4)``, ``q_d = (30, 45) deg (1 - cos
    2 pi t)``, ``d = (sin 20 pi t, 2 sin 13 pi t)``), and for other plants
    ``q0 = 0``, amplitude 0.3 rad, no disturbance.

    Parameters
    ----------
    t_final : float
        Horizon (s); ``round(t_final / sample_time)`` samples are simulated.
    sample_time : float
        Controller sampling period :math:`T_s` (s).
    substeps : int
        RK4 steps per sampling period.
    actuator_tau : array_like (n_dof,)
        Actuator time constants per joint (s); 0 is the ideal actuator.
    q0, qd0 : array_like (n_dof,)
        Initial positions (rad) and velocities (rad/s).
    trajectory_amplitude : array_like (n_dof,)
        :math:`a` in :math:`q_d = q_{off} + a (1 - \\cos 2\\pi f t)` (rad).
    trajectory_frequency : float
        :math:`f` (Hz).
    disturbance_amplitude, disturbance_frequency : array_like (n_dof,)
        :math:`d_i = A_i \\sin(2\\pi f_i t + \\phi_i)`.
    disturbance_phase : array_like (n_dof,)
        :math:`\\phi_i` (rad), default 0 (e.g. perturbed trials of the same experiment).
    switch_times : array_like (S,)
        Times of the load switches (s, increasing, rounded to samples).
    thetas : array_like (S + 1, n_params), optional
        True parameter before the first switch, then after each switch
        (default: from ``payloads``; else the two-link arm's light load, or the
        plant's own ``theta``).
    reset_on_switch : bool
        Reset the unfalsified controller's estimator at every switch time (the
        paper's known switch times).
    torque_data : str
        Torque the estimator sees, one of :data:`TORQUE_DATA`.
    name : str
        Label used in reports.
    plant : MechanicalPlant, optional
        The plant (default: Tsao and Safonov's two-link arm).
    payloads : sequence, optional
        Instead of ``thetas``: one payload per segment (``S + 1``), each a dict
        of keyword arguments (or a tuple of arguments) of
        ``plant.payload_theta`` (e.g. ``URDFArm.payload_theta(mass, com,
        inertia)``: a changed mass and inertia of the last body, turned into
        base parameters by the plant).
    trajectory_offset : array_like (n_dof,)
        :math:`q_{off}` (rad), default 0.
    """

    t_final: float = 5.0
    sample_time: float = config.DEFAULT_SAMPLE_TIME
    substeps: int = 4
    actuator_tau: np.ndarray = None
    q0: np.ndarray = None
    qd0: np.ndarray = None
    trajectory_amplitude: np.ndarray = None
    trajectory_frequency: float = 1.0
    disturbance_amplitude: np.ndarray = None
    disturbance_frequency: np.ndarray = None
    switch_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    thetas: np.ndarray = None
    reset_on_switch: bool = True
    torque_data: str = "applied"
    name: str = "custom"
    plant: object = None
    payloads: object = None
    trajectory_offset: np.ndarray = None
    disturbance_phase: np.ndarray = None

    def __post_init__(self):
        if self.plant is None:
            self.plant = TwoLinkArm()
        plant = self.plant
        for attr in ("n_dof", "n_params", "regressor", "forward_dynamics"):
            if not hasattr(plant, attr):
                raise ValueError(f"plant must be a MechanicalPlant (it has no '{attr}'), got {type(plant).__name__}")
        n = int(plant.n_dof)
        if int(getattr(plant, "nq", n)) != n:
            raise ValueError(f"plant must have as many positions as velocities (nq = {plant.nq}, n_dof = {n}): "
                             "the tracking error q_d - q needs it")
        paper = type(plant) is TwoLinkArm
        self.t_final = float(as_positive(self.t_final, "t_final", ndim=0))
        self.sample_time = float(as_positive(self.sample_time, "sample_time", ndim=0))
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {self.substeps}")
        self.substeps = int(self.substeps)
        self.actuator_tau = _sized(self.actuator_tau, "actuator_tau", n, 0.0)
        if (self.actuator_tau < 0).any():
            raise ValueError(f"actuator_tau must be >= 0, got {self.actuator_tau}")
        self.q0 = _sized(self.q0, "q0", n, [0.4, 0.4] if paper else 0.0)
        self.qd0 = _sized(self.qd0, "qd0", n, 0.0)
        self.trajectory_amplitude = _sized(self.trajectory_amplitude, "trajectory_amplitude", n,
                                           np.radians([30.0, 45.0]) if paper else 0.3)
        self.trajectory_offset = _sized(self.trajectory_offset, "trajectory_offset", n, 0.0)
        self.trajectory_frequency = float(as_float_array(self.trajectory_frequency, "trajectory_frequency", ndim=0))
        self.disturbance_amplitude = _sized(self.disturbance_amplitude, "disturbance_amplitude", n,
                                            [1.0, 2.0] if paper else 0.0)
        self.disturbance_frequency = _sized(self.disturbance_frequency, "disturbance_frequency", n,
                                            [10.0, 6.5] if paper else 10.0)
        self.disturbance_phase = _sized(self.disturbance_phase, "disturbance_phase", n, 0.0)
        self.switch_times = as_vector(np.atleast_1d(np.asarray(self.switch_times, dtype=float)),
                                      "switch_times").copy()
        if self.switch_times.size and (np.diff(self.switch_times) <= 0).any():
            raise ValueError("switch_times must be strictly increasing")
        n_seg = self.switch_times.size + 1
        if self.payloads is not None:
            if self.thetas is not None:
                raise ValueError("give thetas or payloads, not both")
            if not hasattr(plant, "payload_theta"):
                raise ValueError(f"payloads need plant.payload_theta; {type(plant).__name__} has none")
            payloads = list(self.payloads)
            if len(payloads) != n_seg:
                raise ValueError(f"payloads must have len(switch_times) + 1 = {n_seg} entries, got {len(payloads)}")
            self.thetas = np.array([plant.payload_theta(**p) if isinstance(p, dict) else plant.payload_theta(*p)
                                    for p in payloads], dtype=float)
        if self.thetas is None:
            if paper:
                self.thetas = np.array([TwoLinkArm.LIGHT_LOAD])
            elif getattr(plant, "theta", None) is not None:
                self.thetas = np.atleast_2d(np.asarray(plant.theta, dtype=float))
            else:
                raise ValueError(f"thetas (or payloads) are required for {type(plant).__name__}")
        self.thetas = as_matrix(np.atleast_2d(np.asarray(self.thetas, dtype=float)), "thetas",
                                (n_seg, int(plant.n_params))).copy()
        is_physical = getattr(plant, "is_physical", None)
        if is_physical is not None:
            for i, th in enumerate(self.thetas):
                if not is_physical(th):
                    raise ValueError(f"thetas[{i}] is not physical (inertia not positive definite): {th}")
        if self.torque_data not in TORQUE_DATA:
            raise ValueError(f"torque_data must be one of {TORQUE_DATA}, got {self.torque_data!r}")
        self.reset_on_switch = bool(self.reset_on_switch)

    @property
    def n_dof(self):
        """Joints of the plant."""
        return int(self.plant.n_dof)

    @property
    def n_samples(self):
        """Number of controller samples."""
        return int(round(self.t_final / self.sample_time))

    def switch_samples(self):
        """Sample indices of the switch times (rounded)."""
        return np.rint(self.switch_times / self.sample_time).astype(np.int64)

    def segment_bounds(self):
        """``(start, stop)`` sample indices of the constant-load segments."""
        edges = [0] + [int(k) for k in self.switch_samples() if 0 < k < self.n_samples] + [self.n_samples]
        return [(edges[i], edges[i + 1]) for i in range(len(edges) - 1)]

    def desired(self, t):
        """Desired trajectory ``(q_des, qd_des, qdd_des)`` at time(s) ``t``, each (..., n_dof)."""
        t = np.asarray(t, dtype=float)[..., None]
        w = 2.0 * math.pi * self.trajectory_frequency
        a = self.trajectory_amplitude
        return (self.trajectory_offset + a * (1.0 - np.cos(w * t)), a * w * np.sin(w * t),
                a * w * w * np.cos(w * t))

    def disturbance(self, t):
        """Disturbance ``d(t)``, shape (..., n_dof)."""
        t = np.asarray(t, dtype=float)[..., None]
        return self.disturbance_amplitude * np.sin(2.0 * math.pi * self.disturbance_frequency * t
                                                   + self.disturbance_phase)

    def theta_true(self, t):
        """True parameter at time(s) ``t``, shape (..., n_params)."""
        k = np.rint(np.asarray(t, dtype=float) / self.sample_time).astype(np.int64)
        idx = np.searchsorted(self.switch_samples(), k, side="right")
        return self.thetas[idx]


def paper_scenario(actuator_hz=None, torque_data="applied", t_final=5.0, sample_time=config.DEFAULT_SAMPLE_TIME,
                   substeps=4):
    """Tsao and Safonov's simulation on the two-link arm.

    Light load (``me = 2``) first, switching to the heavy load (``me = 20``)
    and back every 0.5 s, the estimator reset at every switch; ``q(0) = (0.4,
    0.4)``; ``q_d = (30, 45) deg (1 - cos 2 pi t)``; ``d = (sin 20 pi t,
    2 sin 13 pi t)``.

    Parameters
    ----------
    actuator_hz : None, float
        Actuator corner frequency (``None``: ideal; the paper uses 20 and 5).
    torque_data : str
        One of :data:`TORQUE_DATA`.
    t_final, sample_time : float
        Horizon and sampling period (s).
    substeps : int
        RK4 steps per sample.

    Returns
    -------
    Scenario
    """
    n_switch = int(math.ceil(t_final / 0.5 - 1e-9)) - 1
    switch_times = 0.5 * np.arange(1, n_switch + 1)
    thetas = np.array([TwoLinkArm.LIGHT_LOAD if i % 2 == 0 else TwoLinkArm.HEAVY_LOAD
                       for i in range(n_switch + 1)])
    tau = actuator_tau(actuator_hz)
    label = "ideal" if not tau else f"{actuator_hz:g} Hz"
    return Scenario(t_final=t_final, sample_time=sample_time, substeps=substeps,
                    actuator_tau=np.full(2, tau), switch_times=switch_times, thetas=thetas,
                    torque_data=torque_data, name=f"paper ({label} actuator, {torque_data} torque)")


def payload_profile(t, me0=2.0, me1=20.0, t_ramp=5.0, amplitude=2.0, frequency=0.5):
    """A slowly varying payload mass: a ramp plus a sinusoid, :math:`m_e(t) = m_0 + (m_1 - m_0) t/T + A\\sin 2\\pi f t`.

    Parameters
    ----------
    t : array_like
        Times (s).
    me0, me1 : float
        Mass at the start and (without the sinusoid) at ``t_ramp`` (kg).
    t_ramp : float
        Duration of the ramp (s).
    amplitude, frequency : float
        :math:`A` (kg) and :math:`f` (Hz) of the sinusoid.

    Returns
    -------
    me : ndarray
        Masses (kg), same shape as ``t``.
    me_rate_max : float
        A bound on :math:`|\\dot m_e|`: :math:`|m_1 - m_0|/T + 2\\pi f A` (kg/s).
    """
    t = np.asarray(t, dtype=float)
    me = me0 + (me1 - me0) * t / t_ramp + amplitude * np.sin(2.0 * math.pi * frequency * t)
    return me, abs(me1 - me0) / t_ramp + 2.0 * math.pi * frequency * abs(amplitude)


def payload_drift_bound(scenario, margin=config.PAYLOAD_DRIFT_MARGIN):
    """Drift bound per sample of a scenario whose true parameter changes at every sample.

    :math:`\\delta_j = \\text{margin} \\cdot \\max_k |\\theta^*_{k+1, j} - \\theta^*_{k, j}|`,
    the largest change of each parameter between consecutive samples. For a
    payload entering the parameters through the plant's parameter map
    :math:`\\theta = g(m_e)` (``payload_theta``; linear in the mass for the
    two-link arm: :math:`\\partial\\theta/\\partial m_e = (l_{ce}^2 + l_1^2 + c,\\ l_{ce}^2 + c,\\
    l_1 l_{ce}\\cos\\delta_e,\\ l_1 l_{ce}\\sin\\delta_e)` with :math:`c = dI_e/dm_e`), this is
    :math:`|\\partial\\theta_j/\\partial m_e| \\max|\\dot m_e| T_s` up to the sampling of the
    maximum; ``margin > 1`` covers that.

    Parameters
    ----------
    scenario : Scenario
        One segment per sample (:func:`payload_scenario`).
    margin : float
        Factor ``>= 1``.

    Returns
    -------
    ndarray (n_params,)
    """
    th = np.asarray(scenario.thetas, dtype=float)
    if th.shape[0] < 2:
        return np.zeros(th.shape[1])
    return float(margin) * np.abs(np.diff(th, axis=0)).max(axis=0)


def payload_scenario(actuator_hz=None, t_final=5.0, plant=None, profile=None, ie_per_kg=0.125,
                     sample_time=config.DEFAULT_SAMPLE_TIME, substeps=4, **payload_kwargs):
    """Tsao and Safonov's two-link arm with a slowly varying payload instead of the load switches.

    The end-effector mass follows :func:`payload_profile` (default: a ramp from
    2 to 20 kg over 5 s plus :math:`2 \\sin \\pi t` kg), with the inertia
    :math:`I_e = 0.125\\, m_e` (the ratio of the paper's two loads); the true
    parameter is ``plant.payload_theta`` of the mass at each sample (one
    segment per sample, nothing is reset). Trajectory, disturbance and
    actuators as in :func:`paper_scenario`.

    Parameters
    ----------
    actuator_hz : None, float
        Actuator corner frequency (``None``: ideal).
    t_final : float
        Horizon (s).
    plant : TwoLinkArm, optional
        Default: the paper's arm.
    profile : callable, optional
        ``profile(t) -> (me, me_rate_max)``; default :func:`payload_profile`
        with ``payload_kwargs``.
    ie_per_kg : float
        :math:`I_e / m_e`.
    sample_time : float
    substeps : int
    **payload_kwargs
        Passed to :func:`payload_profile`.

    Returns
    -------
    Scenario
        With ``reset_on_switch=False``; its name says the profile.
    """
    plant = TwoLinkArm() if plant is None else plant
    N = int(round(t_final / sample_time))
    t = sample_time * np.arange(N)
    if profile is None:
        me, rate = payload_profile(t, **payload_kwargs)
    else:
        me, rate = profile(t)
    me = np.asarray(me, dtype=float)
    if not (np.isfinite(me).all() and (me >= 0).all()):
        raise ValueError("profile: the payload mass must be finite and >= 0 at every sample")
    thetas = np.array([plant.payload_theta(m, ie_per_kg * m) for m in me])
    tau = actuator_tau(actuator_hz)
    label = "ideal" if not tau else f"{actuator_hz:g} Hz"
    return Scenario(t_final=t_final, sample_time=sample_time, substeps=substeps, actuator_tau=np.full(2, tau),
                    switch_times=t[1:], thetas=thetas, reset_on_switch=False, plant=plant,
                    name=f"slowly varying payload ({label} actuator, me {me.min():.1f}-{me.max():.1f} kg, "
                         f"|dme/dt| <= {rate:.2f} kg/s)")


# ---------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------


@dataclass
class SimulationResult:
    """Time series and events of one closed-loop simulation.

    Arrays have one row per simulated controller sample (``N``; fewer than
    ``scenario.n_samples`` when the simulation blew up).

    Attributes
    ----------
    t : ndarray (N,)
        Sample times.
    q, qd, qdd : ndarray (N, n_dof)
        Joint angles, velocities and the accelerations used in the regressor.
    q_des : ndarray (N, n_dof)
        Desired angles.
    error : ndarray (N, n_dof)
        Tracking error :math:`e = q_d - q`.
    u_commanded : ndarray (N, n_dof)
        Controller output :math:`u_k`.
    u_applied : ndarray (N, n_dof)
        Actuator output :math:`u_a(t_k)` (without the disturbance).
    disturbance : ndarray (N, n_dof)
        :math:`d(t_k)`; the joints receive ``u_applied + disturbance``.
    torque_data : ndarray (N, n_dof)
        The torque the estimator saw (see ``scenario.torque_data``).
    theta : ndarray (N, n_params)
        Parameter in the loop at each sample (Slotine-Li: :math:`\\hat\\theta_k`).
    theta_true : ndarray (N, n_params)
        True parameter.
    status : ndarray of int8 (N, n_dof)
        Estimator status of the strips (one per joint) of each sample (:class:`Status`
        codes); -1 for strips the estimator never received (data discarded by
        a reset before they were needed, or a controller without estimator).
    falsified : ndarray of bool (N,)
        Whether the parameter in the loop was falsified by the sample.
    falsification_times : ndarray
        Times at which a new centre computation was started.
    centre_costs : dict of ndarray
        One entry per centre computation: ``time``, ``wall_s`` (NaN when not
        measured individually: the ellipsoid centre is free, its cost is the
        per-sample update), ``iterations`` (LP iterations, -1 without LP),
        ``flops`` (estimated; NaN when not counted), ``feed_wall_s``.
    estimator_flops : ndarray (N,)
        Estimated flops of the estimator work per sample (ellipsoid only; NaN
        otherwise).
    inconsistent_times : ndarray
        Samples at which a strip missed the unfalsified set (empty set).
    reset_times : ndarray
        Commanded estimator resets.
    stable : bool
        False when the simulation blew up.
    message : str
        What happened (blow-up time and cause, empty-set reports).
    wall_time_s : float
        Wall time of :func:`simulate` (s).
    scenario : Scenario
    controller : str
        ``repr`` of the controller.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_des: np.ndarray
    error: np.ndarray
    u_commanded: np.ndarray
    u_applied: np.ndarray
    disturbance: np.ndarray
    torque_data: np.ndarray
    theta: np.ndarray
    theta_true: np.ndarray
    status: np.ndarray
    falsified: np.ndarray
    falsification_times: np.ndarray
    centre_costs: dict
    estimator_flops: np.ndarray
    inconsistent_times: np.ndarray
    reset_times: np.ndarray
    stable: bool
    message: str
    wall_time_s: float
    scenario: Scenario
    controller: str

    @property
    def n_samples(self):
        """Number of simulated samples."""
        return int(self.t.shape[0])

    def relative_parameter_error(self):
        """:math:`\\lVert\\theta_k - \\theta^*_k\\rVert / \\lVert\\theta^*_k\\rVert` per sample."""
        return np.linalg.norm(self.theta - self.theta_true, axis=1) / np.linalg.norm(self.theta_true, axis=1)

    def segments(self):
        """Per constant-load segment: a dict with ``start``, ``stop`` (times),
        ``final_error`` (relative parameter error at the segment's last sample),
        ``falsifications`` (centre computations started in the segment),
        ``rms_error`` (RMS tracking error per joint), ``max_abs_torque``
        (per joint) and ``inconsistent`` (empty-set samples)."""
        out = []
        rel = self.relative_parameter_error()
        ts = self.scenario.sample_time
        ftimes = np.asarray(self.falsification_times)
        itimes = np.asarray(self.inconsistent_times)
        for a, b in self.scenario.segment_bounds():
            b = min(b, self.n_samples)
            if b <= a:
                break
            t0, t1 = a * ts, b * ts
            sel = slice(a, b)
            out.append({
                "start": t0, "stop": t1,
                "final_error": float(rel[b - 1]),
                "falsifications": int(((ftimes >= t0 - 1e-12) & (ftimes < t1 - 1e-12)).sum()),
                "rms_error": np.sqrt(np.mean(self.error[sel] ** 2, axis=0)),
                "max_abs_torque": np.abs(self.u_commanded[sel]).max(axis=0),
                "inconsistent": int(((itimes >= t0 - 1e-12) & (itimes < t1 - 1e-12)).sum()),
            })
        return out

    def raise_if_unstable(self):
        """Raise :class:`SimulationError` with :attr:`message` when the simulation blew up."""
        if not self.stable:
            raise SimulationError(self.message)
        return self


# ---------------------------------------------------------------------------
# loop data: constant descriptions + preallocated buffers
# ---------------------------------------------------------------------------
#
# The loops work on a few bundles, built once per call of simulate() by the small
# helpers below: constant descriptions of the experiment and of the controller,
# and preallocated estimator, loop-state and record buffers; the switching rule's
# state is the controller's own (control.switching.SwitchState). They are named
# tuples of scalars and C-contiguous arrays (numba compiles one specialisation; the
# arrays inside are modified in place).


class _ScenarioConstants(NamedTuple):
    """Constants of the experiment (from :class:`Scenario` and ``config``)."""

    plant: int                # _PLANT_* (compiled loop only)
    dof: tuple                # (0,) * n_dof: the number of joints as part of the type, so that the
                              # compiled loops over joints have constant trip counts (unrolled)
    n_samples: int            # number of controller samples
    ts: float                 # sampling period (s)
    n_sub: int                # RK4 steps per sample
    tau: np.ndarray           # (n,) actuator time constants (0: ideal)
    traj_amp: np.ndarray      # (n,) desired trajectory amplitude
    traj_off: np.ndarray      # (n,) desired trajectory offset
    traj_w: float             # desired trajectory angular frequency (rad/s)
    dist_amp: np.ndarray      # (n,) disturbance amplitudes
    dist_w: np.ndarray        # (n,) disturbance angular frequencies (rad/s)
    dist_ph: np.ndarray       # (n,) disturbance phases (rad)
    switch_k: np.ndarray      # (S,) int64 samples of the load switches
    thetas_true: np.ndarray   # (S + 1, p) true parameter per segment
    max_state: float          # blow-up threshold on |q|, |qd|, |u_a|
    max_torque: float         # blow-up threshold on |u|


class _ControllerSettings(NamedTuple):
    """Settings of the controller in the loop (unused fields hold harmless defaults)."""

    mode: int                     # _MODE_*
    torque_code: int              # _TORQUE_CODE of scenario.torque_data
    lam: float                    # computed-torque gain
    dbar: np.ndarray              # (n,) disturbance bounds of the strips
    fals_tol: float               # relative tolerance of the falsification test
    always_switch: bool           # switching == "every-sample"
    delay_k: int                  # computation delay (samples, >= 1)
    auto_reset: bool              # restart the ellipsoid when its set becomes empty
    replay_k: int                 # ... and re-apply up to this many recent samples (newest first)
    recentre: bool                # ellipsoid restart: ball around theta instead of the prior
    reset_k: np.ndarray           # (R,) int64 samples of the commanded estimator resets
    clip_lo: np.ndarray           # (p,) prior box: centres are clipped to [clip_lo, clip_hi]
    clip_hi: np.ndarray           # (p,)
    fallback_theta: np.ndarray    # (p,) safe parameter after an empty set
    flops_updated: float          # estimated flops of a strip that changed the ellipsoid
    flops_noinfo: float           # ... of one that did not
    sl_lam: np.ndarray            # Slotine-Li gains
    sl_kd: np.ndarray
    sl_gamma: np.ndarray


class _EllipsoidState(NamedTuple):
    """The in-loop ellipsoid estimator: state (modified in place), prior and settings."""

    c: np.ndarray         # (p,) centre (the estimator's own array)
    ud: np.ndarray        # (p, p) U-D factor of the shape (the estimator's own array)
    aux: np.ndarray       # (1,) Dasgupta-Huang scale
    work: np.ndarray      # kernels.workspace(p)
    prior_c: np.ndarray   # (p,) centre after a reset
    prior_ud: np.ndarray  # (p, p) factor after a reset
    drift: np.ndarray     # (p,) drift box applied before each sample's strips (zeros: none)
    method: int           # kernels.METHOD_CODES
    tighten: bool
    inflation: float


class _ParallelotopeState(NamedTuple):
    """The in-loop parallelotope estimator (:mod:`setmembership.kernels.parallelotope`): live state, prior, drift."""

    state: np.ndarray     # packed state [R | l | h | M | H | aux | counts | work] (the estimator's own array)
    prior: np.ndarray     # packed prefix after a reset
    inflation: float
    drifting: bool        # a drift step (par_predict) before each sample's strips
    kind: int             # drift set: kernels.parallelotope.DRIFT_BOX or DRIFT_ELLIPSOID
    delta: np.ndarray     # (p,) the box's half-widths
    W: np.ndarray         # (p, p) the ellipsoid's shape
    centre: np.ndarray    # (p,) scratch for the centre


class _LoopState(NamedTuple):
    """Plant state and schedule positions shared by the loops and the Python driver (in place)."""

    x: np.ndarray           # (3 n,) plant state [q, qd, u_a]
    segment: np.ndarray     # (1,) int64 index of the current true parameter
    next_reset: np.ndarray  # (1,) int64 index of the next commanded reset


class _Records(NamedTuple):
    """Recorded time series, one row per sample (names as in :class:`SimulationResult`)."""

    t: np.ndarray             # (N,)
    q: np.ndarray             # (N, n)
    qd: np.ndarray            # (N, n)
    qdd: np.ndarray           # (N, n)
    q_des: np.ndarray         # (N, n)
    u_commanded: np.ndarray   # (N, n)
    u_applied: np.ndarray     # (N, n)
    disturbance: np.ndarray   # (N, n)
    torque_data: np.ndarray   # (N, n)
    theta: np.ndarray         # (N, p)
    theta_true: np.ndarray    # (N, p)
    status: np.ndarray        # (N, n) int8, -1 until the estimator saw the strip
    phi: np.ndarray           # (N, n, p) regressors
    falsified: np.ndarray     # (N,) bool
    flops: np.ndarray         # (N,) NaN unless counted


def _scenario_constants(scenario):
    """The :class:`_ScenarioConstants` of ``scenario``."""
    return _ScenarioConstants(
        plant=_COMPILED_PLANTS.get(type(scenario.plant), -1), dof=(0,) * scenario.n_dof,
        n_samples=scenario.n_samples,
        ts=scenario.sample_time, n_sub=scenario.substeps, tau=scenario.actuator_tau,
        traj_amp=scenario.trajectory_amplitude, traj_off=scenario.trajectory_offset,
        traj_w=2.0 * math.pi * scenario.trajectory_frequency, dist_amp=scenario.disturbance_amplitude,
        dist_w=2.0 * math.pi * scenario.disturbance_frequency, dist_ph=scenario.disturbance_phase,
        switch_k=scenario.switch_samples(),
        thetas_true=np.ascontiguousarray(scenario.thetas),
        max_state=config.SIM_MAX_STATE, max_torque=config.SIM_MAX_TORQUE)


def _ellipsoid_state(est, p):
    """The in-loop view of the compiled estimator ``est`` (shares its live state arrays);
    ``None``: inert placeholders for the other modes."""
    if est is None:
        dummy = np.zeros(p)
        dummy2 = np.eye(p)
        return _EllipsoidState(c=dummy.copy(), ud=dummy2.copy(), aux=np.ones(1), work=kernels.workspace(p),
                               prior_c=dummy, prior_ud=dummy2, drift=np.zeros(p), method=0, tighten=True,
                               inflation=0.0)
    prior = est.copy()
    prior.reset()
    c, ud, aux = est.kernel_state()
    prior_c, prior_ud, _ = prior.kernel_state()
    drift = getattr(est, "drift", None)
    return _EllipsoidState(c=c, ud=ud, aux=aux, work=kernels.workspace(p),
                           prior_c=prior_c.copy(), prior_ud=prior_ud.copy(),
                           drift=np.zeros(p) if drift is None else np.ascontiguousarray(drift, dtype=np.float64),
                           method=kernels.METHOD_CODES[est.method], tighten=bool(est.tighten),
                           inflation=float(est.inflation))


def _parallelotope_state(est, p):
    """The in-loop view of the parallelotope ``est`` (shares its live state); ``None`` for ``est=None``.

    The loops take ``None`` for a run without the in-loop parallelotope: numba
    prunes the ``par is None`` branches when it compiles them, so such a run
    does not compile the parallelotope's step (:func:`_par_data_step` and its
    kernels), which is a specialisation of its own.
    """
    if est is None:
        return None
    state, prior, inflation, drift = est.loop_state()
    kind, delta, W = (pk.DRIFT_BOX, np.zeros(p), np.zeros((p, p))) if drift is None else drift
    return _ParallelotopeState(state=state, prior=np.ascontiguousarray(prior), inflation=inflation,
                               drifting=drift is not None, kind=int(kind),
                               delta=np.ascontiguousarray(delta, dtype=np.float64),
                               W=np.ascontiguousarray(W, dtype=np.float64), centre=np.zeros(p))


def _controller_setup(controller, scenario):
    """Restart ``controller`` and describe it to the loops.

    Returns ``(unf, theta, ctrl, ell, par, sws)``: the unfalsified controller (or
    ``None``), the parameter array in the loop (Slotine-Li: the controller's own
    :math:`\\hat\\theta`, updated in place), the :class:`_ControllerSettings`,
    the :class:`_EllipsoidState`, the :class:`_ParallelotopeState` and the
    switching state (the unfalsified controller's own; a private one for the
    other controllers).

    In the compiled data step: an ellipsoid (a
    :class:`~setmembership.estimators.base.CompiledEstimator` without an
    ellipsoidal drift set) and a :class:`ParallelotopeEstimator` (by exact
    type; any drift set; not with ``auto_reset``, whose restarts run in
    Python), each with its own centre (``centre="auto"`` or ``"center"``).
    Every other estimator, or another centre, runs in external mode.
    """
    plant = scenario.plant
    n, p = int(plant.n_dof), int(plant.n_params)
    settings = dict(mode=_MODE_FIXED, torque_code=_TORQUE_CODE[scenario.torque_data], lam=20.0,
                    dbar=np.ones(n), fals_tol=0.0, always_switch=False, delay_k=1, auto_reset=False,
                    replay_k=0, recentre=False, reset_k=np.zeros(0, dtype=np.int64), clip_lo=np.full(p, -np.inf),
                    clip_hi=np.full(p, np.inf), fallback_theta=np.zeros(p), flops_updated=0.0,
                    flops_noinfo=0.0, sl_lam=np.ones(n), sl_kd=np.ones(n), sl_gamma=np.ones(p))
    unf = None
    est = None
    par_est = None
    if isinstance(controller, UnfalsifiedController):
        unf = controller
        if int(unf.n_params) != p or int(unf.n_dof) != n:
            raise ValueError(f"controller is built for {unf.n_dof} joints and {unf.n_params} parameters, "
                             f"the scenario's plant has {n} and {p}")
        unf.restart()
        unf.reserve(scenario.n_samples)
        N = scenario.n_samples
        switch_k = scenario.switch_samples()
        settings.update(lam=unf.lam, dbar=unf.dbar, fals_tol=unf.falsification_tol,
                        delay_k=max(1, int(math.ceil(unf.delay / scenario.sample_time - 1e-9))),
                        always_switch=unf.switching == "every-sample", auto_reset=unf.auto_reset,
                        replay_k=unf.replay_samples,
                        clip_lo=unf.prior_lower, clip_hi=unf.prior_upper, fallback_theta=unf.fallback_theta(),
                        flops_updated=ellipsoid_update_flops(p, True), flops_noinfo=ellipsoid_update_flops(p, False))
        if scenario.reset_on_switch:
            settings["reset_k"] = np.ascontiguousarray(switch_k[(switch_k > 0) & (switch_k < N)])
        # the compiled loop's drift step is the box's (kernels.ud_predict_box); an ellipsoid
        # with an ellipsoidal drift bound runs through its own update calls instead
        own_centre = unf._centre_method() == "center"
        if unf.compiled and own_centre and not isinstance(getattr(unf.estimator, "drift", None), Ellipsoid):
            est = unf.estimator
            settings.update(mode=_MODE_ELLIPSOID, recentre=unf.ellipsoid_reset == "recentre")
        elif type(unf.estimator) is ParallelotopeEstimator and own_centre and not unf.auto_reset:
            par_est = unf.estimator
            settings.update(mode=_MODE_PARALLELOTOPE, flops_updated=parallelotope_update_flops(p, True),
                            flops_noinfo=parallelotope_update_flops(p, False))
        else:
            settings["mode"] = _MODE_EXTERNAL
        sws = unf.state
    elif isinstance(controller, SlotineLiController):
        if not hasattr(plant, "slotine_li_regressor"):
            raise ValueError(f"the Slotine-Li controller needs the plant's Slotine-Li regressor (an optional "
                             f"member of a mechanical plant, slotine_li_regressor); {type(plant).__name__} has none")
        if int(controller.theta.shape[0]) != p or int(controller.lam.shape[0]) != n:
            raise ValueError(f"controller is built for {controller.lam.shape[0]} joints and "
                             f"{controller.theta.shape[0]} parameters, the plant has {n} and {p}")
        controller.reset()
        settings.update(mode=_MODE_SLOTINE_LI, sl_lam=controller.lam, sl_kd=controller.kd,
                        sl_gamma=controller.gamma)
        sws = sw.new_switch_state(controller.theta)
        sws = sws._replace(theta=controller.theta)  # updated in place by the loop
    elif isinstance(controller, ComputedTorqueController):
        settings["lam"] = controller.lam
        if controller.theta is None:  # the true parameter, sample by sample
            settings["mode"] = _MODE_ORACLE
            sws = sw.new_switch_state(scenario.thetas[0])
        else:
            if int(controller.theta.shape[0]) != p:
                raise ValueError(f"controller has {controller.theta.shape[0]} parameters, the plant {p}")
            sws = sw.new_switch_state(controller.theta)
    else:
        raise ValueError("controller must be an UnfalsifiedController, SlotineLiController or "
                         f"ComputedTorqueController, got {type(controller).__name__}")
    return unf, sws.theta, _ControllerSettings(**settings), _ellipsoid_state(est, p), \
        _parallelotope_state(par_est, p), sws


def _loop_state(scenario):
    """Initial :class:`_LoopState`: plant at ``(q0, qd0)``, actuators at rest."""
    n = scenario.n_dof
    return _LoopState(x=np.concatenate([scenario.q0, scenario.qd0, np.zeros(n)]),
                      segment=np.zeros(1, dtype=np.int64), next_reset=np.zeros(1, dtype=np.int64))


def _record_buffers(N, n, p):
    """Empty :class:`_Records` for ``N`` samples, ``n`` joints, ``p`` parameters."""
    return _Records(t=np.zeros(N), q=np.zeros((N, n)), qd=np.zeros((N, n)), qdd=np.zeros((N, n)),
                    q_des=np.zeros((N, n)), u_commanded=np.zeros((N, n)), u_applied=np.zeros((N, n)),
                    disturbance=np.zeros((N, n)), torque_data=np.zeros((N, n)), theta=np.zeros((N, p)),
                    theta_true=np.zeros((N, p)), status=np.full((N, n), -1, dtype=np.int8),
                    phi=np.zeros((N, n, p)), falsified=np.zeros(N, dtype=np.bool_), flops=np.full(N, np.nan))


# ---------------------------------------------------------------------------
# compiled pieces shared by both loops
# ---------------------------------------------------------------------------
#
# Inlined into _run_kernel (inline="always"): passing the bundles to a per-sample
# helper costs reference counting on each call (measured several times slower on
# the 5 s paper scenario); _run_python calls the same functions, compiled on their own.


@numba.njit(cache=True, inline="always")
def _restart_ellipsoid(c, ud, aux, prior_c, prior_ud, recentre, theta, lo, hi):
    """Reset the in-loop ellipsoid ``(c, ud, aux)``: to its prior, or (``recentre``) to the smallest
    ball centred at ``theta`` that contains the box ``[lo, hi]`` (estimators.base.prior_ball)."""
    p = c.shape[0]
    if recentre:
        r2 = prior_ball_radius2(lo, hi, theta, config.PRIOR_BALL_MARGIN)
        for i in range(p):
            c[i] = theta[i]
            for j in range(p):
                ud[i, j] = r2 if i == j else 0.0  # a ball: U = I, D = r2
    else:
        for i in range(p):
            c[i] = prior_c[i]
            for j in range(p):
                ud[i, j] = prior_ud[i, j]
    aux[0] = 1.0


@numba.njit(cache=True)
def _restart_and_replay(k, row, ts, PHI, YD, dbar, c, ud, aux, work, drift, prior_c, prior_ud, recentre, theta, lo,
                        hi, method, tighten, inflation, replay_k, f, incons_log, status_row):
    """Automatic restart at row ``row`` of sample ``k`` (its strip missed the set), with re-application.

    The ellipsoid goes back to its prior (:func:`_restart_ellipsoid`) and takes

    1. (with a drift bound, the sample's drift step, as every sample has) the
       offending strip (status ``RESET``, or ``INCONSISTENT`` if it misses
       the prior too), then the other rows of sample ``k`` in order (an
       inconsistent one is skipped and logged);
    2. samples ``k - 1, k - 2, ...`` (at most ``replay_k``, none taken before
       the last reset or restart: :func:`~setmembership.control.switching.replay_allowed`),
       each as a whole (:func:`~setmembership.kernels.ud_update_rows` with
       rollback; with a drift bound its drift step first,
       :func:`~setmembership.kernels.ud_update_rows_drift`: going back in time
       the parameter moves within the same symmetric bound), stopping at the
       first sample that is inconsistent with the restarted set: that sample
       predates the jump, and so do the older ones.

    Not inlined: it runs at restarts only, and allocates its status scratch
    there. Writes ``status_row`` (sample ``k``), sets ``f.replay_from`` to
    ``k ts``. Returns the numbers of strips that changed the ellipsoid and of
    those that did not (for the flop count).
    """
    t = k * ts
    n = PHI.shape[1]
    _restart_ellipsoid(c, ud, aux, prior_c, prior_ud, recentre, theta, lo, hi)
    drifting = False
    for j in range(drift.shape[0]):
        if drift[j] > 0.0:
            drifting = True
    if drifting:  # the sample's drift step, as in the loop (and in the estimator's update_batch)
        kernels.ud_predict_box(ud, drift, method, inflation, work)
    n_upd = 0
    n_noinfo = 0
    phi = PHI[k]
    y = YD[k]
    # the strips as 'A'-layout views (x[::1]): the estimators' own specialisation of the kernels
    # (the user's arrays, any strides), not a second one for C arrays (see _data_step)
    st = kernels.ud_update(c, ud, aux, phi[row, ::1], y[row], dbar[row], method, tighten, inflation, work)
    status_row[row] = kernels.RESET if st != kernels.INCONSISTENT else kernels.INCONSISTENT
    if st != kernels.INCONSISTENT:
        n_upd += 1
    else:
        n_noinfo += 1
    for i in range(n):
        if i == row:
            continue
        st = kernels.ud_update(c, ud, aux, phi[i, ::1], y[i], dbar[i], method, tighten, inflation, work)
        status_row[i] = st
        if st == kernels.INCONSISTENT:
            sw.log_inconsistent(f, incons_log, t)
        if st == kernels.UPDATED:
            n_upd += 1
        else:
            n_noinfo += 1
    stats = np.empty(n, dtype=np.int8)
    # True, but not a compile-time constant: literal arguments would compile the rows kernels a second
    # time (a Literal[bool] specialisation) beside the estimators' own
    yes = stats.shape[0] >= 0
    zero = k - k  # the same for the drift phase (an int64, as the estimator passes it)
    j = k - 1
    while j >= 0 and j >= k - replay_k and sw.replay_allowed(f, j * ts):
        if drifting:
            stop = kernels.ud_update_rows_drift(c, ud, aux, PHI[j][::1], YD[j][::1], dbar[::1], drift, n, zero,
                                                method, tighten, inflation, yes, yes, stats, work)
        else:
            stop = kernels.ud_update_rows(c, ud, aux, PHI[j][::1], YD[j][::1], dbar[::1], method, tighten,
                                          inflation, yes, yes, stats, work)
        if stop >= 0:
            break
        for i in range(n):
            if stats[i] == kernels.UPDATED:
                n_upd += 1
            else:
                n_noinfo += 1
        j -= 1
    f.replay_from = t
    return n_upd, n_noinfo


@numba.njit(cache=True)
def _begin_sample(k, t, mode, switch_k, segment, reset_k, next_reset, recentre, clip_lo, clip_hi,
                  ell_c, ell_ud, ell_aux, prior_c, prior_ud, par_state, par_prior, theta, pending_theta, f, reset_log):
    """Start of sample ``k``: true-parameter switch, commanded reset, due centre (both loops).

    A reset puts a compiled estimator back to its prior: the ellipsoid as
    :func:`_restart_ellipsoid`, the parallelotope to its prior box (as
    ``ParallelotopeEstimator.reset``; its status counts are kept).

    Returns ``_EV_RESET`` when a reset must be done in Python (external mode;
    the reset index is not advanced), else ``_EV_END``.
    """
    while segment[0] < switch_k.shape[0] and switch_k[segment[0]] <= k:
        segment[0] += 1
    if next_reset[0] < reset_k.shape[0] and reset_k[next_reset[0]] <= k:
        if mode == _MODE_EXTERNAL:
            return _EV_RESET
        if mode == _MODE_ELLIPSOID:
            _restart_ellipsoid(ell_c, ell_ud, ell_aux, prior_c, prior_ud, recentre, theta, clip_lo, clip_hi)
            sw.reset_event(f, reset_log, t)
        elif mode == _MODE_PARALLELOTOPE:
            for j in range(par_prior.shape[0]):
                par_state[j] = par_prior[j]
            sw.reset_event(f, reset_log, t)
        next_reset[0] += 1
    if mode == _MODE_EXTERNAL or mode == _MODE_ELLIPSOID or mode == _MODE_PARALLELOTOPE:
        sw.begin_sample(theta, pending_theta, f, t)
    return _EV_END


@numba.njit(cache=True, inline="always")
def _data_step(k, ts, PHI, YD, opts, dbar, clip_lo, clip_hi, fallback, ell_c, ell_ud, ell_aux, ell_work, ell_drift,
               prior_c, prior_ud, theta, pending_theta, f, fals_log, incons_log, centre_log, status_row, flops_rec):
    """The estimator and the switching rule on sample ``k`` (time ``k ts``), strips ``(PHI[k], YD[k])`` (both loops).

    ``opts`` is the tuple of scalars ``(mode, fals_tol, always_switch, delay_k,
    auto_reset, recentre, flops_updated, flops_noinfo, method, tighten,
    inflation, replay_k)`` (:func:`_step_options`): scalars travel in one tuple, which
    keeps the arguments below numba's limit for inlining. ``PHI`` and ``YD``
    are the recorded regressors and torque data of all samples up to ``k``
    (an automatic restart re-applies recent ones, :func:`_restart_and_replay`).

    Falsification test; in ellipsoid mode the Fogel-Huang updates (none while
    frozen after an empty set: statuses stay -1) and the whole switching
    decision; in external mode only whether a centre is wanted.

    Returns
    -------
    (bool, int)
        Whether the parameter in the loop was falsified, and
        ``switching.NEED_CENTRE`` when Python must compute a centre (external
        mode), else ``switching.NOTHING``.
    """
    mode, fals_tol, always_switch, delay_k, auto_reset, recentre, flops_updated, flops_noinfo, method, tighten, \
        inflation, replay_k = opts
    if mode != _MODE_EXTERNAL and mode != _MODE_ELLIPSOID:
        return False, sw.NOTHING
    t = k * ts
    phi = PHI[k]
    y = YD[k]
    fals = sw.sample_falsified(theta, f, phi, y, dbar, fals_tol)
    if mode == _MODE_EXTERNAL:
        if sw.wants_centre(f, fals, always_switch):
            return fals, sw.NEED_CENTRE
        return fals, sw.NOTHING
    fl = 0.0
    empty_now = False
    if not f.frozen:
        # the drift step of a drifting parameter (an estimator with a drift option); nothing for zero drift
        kernels.ud_predict_box(ell_ud, ell_drift, method, inflation, ell_work)
        for i in range(phi.shape[0]):
            # phi[i, ::1]: an 'A'-layout view, the layout of the estimators' entry points (which take
            # the user's arrays with any strides), so that the kernel is compiled once for both
            st = kernels.ud_update(ell_c, ell_ud, ell_aux, phi[i, ::1], y[i], dbar[i], method, tighten, inflation,
                                   ell_work)
            if st == kernels.INCONSISTENT:
                empty_now = True
                sw.log_inconsistent(f, incons_log, t)
                if auto_reset:
                    # restart from the prior with this sample (offending strip first), then the
                    # most recent samples newest first: the rest of this sample's rows are done
                    n_upd, n_noinfo = _restart_and_replay(k, i, ts, PHI, YD, dbar, ell_c, ell_ud, ell_aux,
                                                          ell_work, ell_drift, prior_c, prior_ud, recentre,
                                                          theta, clip_lo, clip_hi, method, tighten, inflation,
                                                          replay_k, f, incons_log, status_row)
                    fl += n_upd * flops_updated + n_noinfo * flops_noinfo
                    break
            status_row[i] = st
            if st == kernels.UPDATED or st == kernels.RESET:
                fl += flops_updated
            else:
                fl += flops_noinfo
    flops_rec[k] = fl
    f.flops += fl
    act = sw.after_data(pending_theta, f, fals_log, t, fals, empty_now, always_switch, auto_reset, fallback)
    if act == sw.NEED_CENTRE:
        nf = f.n_fals
        flops = fals_log[nf - 1, 1] if fals else math.nan
        sw.accept_centre(pending_theta, f, centre_log, t, ell_c, clip_lo, clip_hi, (k + delay_k) * ts, flops,
                         math.nan, -1.0, math.nan)
    return fals, sw.NOTHING


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _par_sample(state, p, phi, y, dbar, inflation, drifting, kind, delta, W, status_row):
    """One sample's strips on the packed parallelotope ``state``: the drift step (if ``drifting``), then each row.

    The kernels' views of the packed state are made here, in a function
    without reference counting like the kernels themselves (views returned
    to a reference-counted caller would be released there). Writes
    ``status_row``; returns the numbers of rows that updated the set, gave
    no information (or were unresolved), and were inconsistent.
    """
    R, lo, hi, M, H, aux, counts, work = pk._unpack(state, p)
    if drifting:
        pk.par_predict(R, lo, hi, M, H, kind, delta, W, work)
    n_upd = 0
    n_noinfo = 0
    n_incons = 0
    for i in range(phi.shape[0]):
        st = pk.par_update(R, lo, hi, M, H, aux, phi[i], y[i], dbar[i], inflation, work)
        status_row[i] = st
        if st == kernels.UPDATED:
            n_upd += 1
        elif st == kernels.INCONSISTENT:
            n_incons += 1
        else:
            n_noinfo += 1
    return n_upd, n_noinfo, n_incons


@numba.njit(cache=True)
def _par_data_step(k, ts, PHI, YD, opts, dbar, clip_lo, clip_hi, fallback, par_state, par_infl, par_drifting,
                   par_kind, par_delta, par_W, par_centre, theta, pending_theta, f, fals_log, incons_log, centre_log,
                   status_row, flops_rec):
    """:func:`_data_step` for the parallelotope (:mod:`setmembership.kernels.parallelotope`), both loops.

    The falsification test; unless frozen, the drift step
    (:func:`~setmembership.kernels.parallelotope.par_predict`, with a drift
    set) and one :func:`~setmembership.kernels.parallelotope.par_update` per
    strip, in the order ``ParallelotopeEstimator.update_batch`` applies them;
    the switching decision; the centre
    (:func:`~setmembership.kernels.parallelotope.par_center`, the estimator's
    ``center``) when one is wanted. Not inlined (the kernels dominate). Returns
    as :func:`_data_step`.
    """
    _m, fals_tol, always_switch, delay_k, _a, _r, flops_updated, flops_noinfo, _me, _ti, _ie, _rk = opts
    t = k * ts
    phi = PHI[k]
    y = YD[k]
    p = par_centre.shape[0]
    fals = sw.sample_falsified(theta, f, phi, y, dbar, fals_tol)
    fl = 0.0
    empty_now = False
    if not f.frozen:
        n_upd, n_noinfo, n_incons = _par_sample(par_state, p, phi, y, dbar, par_infl, par_drifting, par_kind,
                                                par_delta, par_W, status_row)
        fl = n_upd * flops_updated + (n_noinfo + n_incons) * flops_noinfo
        if n_incons > 0:
            empty_now = True
            sw.log_inconsistent(f, incons_log, t)
    flops_rec[k] = fl
    f.flops += fl
    act = sw.after_data(pending_theta, f, fals_log, t, fals, empty_now, always_switch, False, fallback)
    if act == sw.NEED_CENTRE:
        nf = f.n_fals
        flops = fals_log[nf - 1, 1] if fals else math.nan
        if not pk.packed_center(par_state, p, par_centre):
            for j in range(p):
                par_centre[j] = math.nan
        sw.accept_centre(pending_theta, f, centre_log, t, par_centre, clip_lo, clip_hi, (k + delay_k) * ts, flops,
                         math.nan, -1.0, math.nan)
    return fals, sw.NOTHING


@numba.njit(cache=True)
def _begin_sample_py(k, sc, ctrl, ell, par, sws, ls):
    """:func:`_begin_sample` on the bundles (for the loop with Python around the dynamics)."""
    if par is None:  # pruned at compile time, as in _run_kernel
        par_state = par_prior = ell.work[:0]
    else:
        par_state, par_prior = par.state, par.prior
    return _begin_sample(k, k * sc.ts, ctrl.mode, sc.switch_k, ls.segment, ctrl.reset_k, ls.next_reset,
                         ctrl.recentre, ctrl.clip_lo, ctrl.clip_hi, ell.c, ell.ud, ell.aux, ell.prior_c,
                         ell.prior_ud, par_state, par_prior, sws.theta, sws.pending_theta, sws.flags[0],
                         sws.reset_log)


@numba.njit(cache=True, inline="always")
def _step_options(ctrl, ell):
    """The scalar settings of :func:`_data_step`, as one tuple."""
    return (ctrl.mode, ctrl.fals_tol, ctrl.always_switch, ctrl.delay_k, ctrl.auto_reset, ctrl.recentre,
            ctrl.flops_updated, ctrl.flops_noinfo, ell.method, ell.tighten, ell.inflation, ctrl.replay_k)


@numba.njit(cache=True)
def _data_step_py(k, PHI, YD, sc, ctrl, ell, par, sws, status_row, flops_rec):
    """:func:`_data_step` (:func:`_par_data_step`) on the bundles (for the loop with Python around the dynamics)."""
    if par is not None:  # parallelotope mode (pruned at compile time otherwise, as in _run_kernel)
        return _par_data_step(k, sc.ts, PHI, YD, _step_options(ctrl, ell), ctrl.dbar, ctrl.clip_lo, ctrl.clip_hi,
                              ctrl.fallback_theta, par.state, par.inflation, par.drifting, par.kind, par.delta,
                              par.W, par.centre, sws.theta, sws.pending_theta, sws.flags[0], sws.fals_log,
                              sws.incons_log, sws.centre_log, status_row, flops_rec)
    return _data_step(k, sc.ts, PHI, YD, _step_options(ctrl, ell), ctrl.dbar, ctrl.clip_lo, ctrl.clip_hi,
                      ctrl.fallback_theta, ell.c, ell.ud, ell.aux, ell.work, ell.drift, ell.prior_c, ell.prior_ud,
                      sws.theta,
                      sws.pending_theta, sws.flags[0], sws.fals_log, sws.incons_log, sws.centre_log, status_row,
                      flops_rec)


# ---------------------------------------------------------------------------
# the compiled loop (plants with numba kernels)
# ---------------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _plant_forward(plant, theta, q, qd, tau, out):
    """Forward dynamics of the compiled plant ``plant`` (a _PLANT_* code). Returns a plant status."""
    if plant == _PLANT_TWO_LINK:
        return forward_dynamics_into(theta, q, qd, tau, out)
    return single_link_forward_dynamics_into(theta, q, qd, tau, out)


@numba.njit(cache=True, inline="always")
def _plant_regressor(plant, q, qd, qdd, out):
    """Regressor ``Y(q, qd, qdd)`` of the compiled plant ``plant``."""
    if plant == _PLANT_TWO_LINK:
        return regressor_into(q, qd, qdd, out)
    return single_link_regressor_into(q, qd, qdd, out)


@numba.njit(cache=True, inline="always")
def _plant_computed_torque(plant, theta, q, qd, qdes, qddes, qdddes, lam, work, yv, v, out):
    """Computed torque ``Y(q, qd, v) theta``, ``v = qdd_d + 2 lam e' + lam^2 e``, into ``out``.

    The two-link arm has it written out as ``H(theta, q) v + C(theta, q, qd) qd``
    (:func:`~setmembership.control.computed_torque.computed_torque_into`, the
    same law); other plants go through their regressor.
    """
    if plant == _PLANT_TWO_LINK:
        return computed_torque_into(theta, q, qd, qdes, qddes, qdddes, lam, work, out)
    lam2 = lam * lam
    n = q.shape[0]
    for i in range(n):
        v[i] = qdddes[i] + 2.0 * lam * (qddes[i] - qd[i]) + lam2 * (qdes[i] - q[i])
    _plant_regressor(plant, q, qd, v, yv)
    for i in range(n):
        acc = 0.0
        for j in range(theta.shape[0]):
            acc += yv[i, j] * theta[j]
        out[i] = acc
    return OK


@numba.njit(cache=True)
def _derivative(plant, dof, theta_true, tau, xs, uk, t, dist_amp, dist_w, dist_ph, vq, vqd, vtau, vqdd, dx):
    """State derivative of [q, qd, u_a] at time t with held command uk. Returns a plant status."""
    n = len(dof)
    for i in range(n):
        vq[i] = xs[i]
        vqd[i] = xs[n + i]
    for i in range(n):
        vtau[i] = xs[2 * n + i] + dist_amp[i] * math.sin(dist_w[i] * t + dist_ph[i])
    st = _plant_forward(plant, theta_true, vq, vqd, vtau, vqdd)
    for i in range(n):
        dx[i] = xs[n + i]
        dx[n + i] = vqdd[i]
    for i in range(n):
        if tau[i] > 0.0:
            dx[2 * n + i] = (uk[i] - xs[2 * n + i]) / tau[i]
        else:
            dx[2 * n + i] = 0.0
    return st


@numba.njit(cache=True)
def _rk4_interval(plant, dof, theta_true, tau, x, uk, t0, ts, n_sub, dist_amp, dist_w, dist_ph, rk, vq, vqd, vtau,
                  vqdd):
    """Integrate x over [t0, t0 + ts] with n_sub RK4 steps. Returns a plant status."""
    h = ts / n_sub
    k1 = rk[0]
    k2 = rk[1]
    k3 = rk[2]
    k4 = rk[3]
    xs = rk[4]
    m = 3 * len(dof)
    for s in range(n_sub):
        t = t0 + s * h
        st = _derivative(plant, dof, theta_true, tau, x, uk, t, dist_amp, dist_w, dist_ph, vq, vqd, vtau, vqdd, k1)
        if st != OK:
            return st
        for j in range(m):
            xs[j] = x[j] + 0.5 * h * k1[j]
        st = _derivative(plant, dof, theta_true, tau, xs, uk, t + 0.5 * h, dist_amp, dist_w, dist_ph, vq, vqd, vtau, vqdd, k2)
        if st != OK:
            return st
        for j in range(m):
            xs[j] = x[j] + 0.5 * h * k2[j]
        st = _derivative(plant, dof, theta_true, tau, xs, uk, t + 0.5 * h, dist_amp, dist_w, dist_ph, vq, vqd, vtau, vqdd, k3)
        if st != OK:
            return st
        for j in range(m):
            xs[j] = x[j] + h * k3[j]
        st = _derivative(plant, dof, theta_true, tau, xs, uk, t + h, dist_amp, dist_w, dist_ph, vq, vqd, vtau, vqdd, k4)
        if st != OK:
            return st
        for j in range(m):
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    return OK


@numba.njit(cache=True)
def _run_kernel(k, sc, ctrl, ell, par, sws, ls, rec):
    """Advance the compiled closed loop from sample k until an event needs Python.

    Parameters
    ----------
    k : int
        First sample to simulate.
    sc : _ScenarioConstants
    ctrl : _ControllerSettings
    ell : _EllipsoidState
        Updated in place (ellipsoid mode only).
    par : _ParallelotopeState
        Updated in place (parallelotope mode only).
    sws : SwitchState
        The switching rule's state (the controller's own), updated in place.
    ls : _LoopState
        Plant state and schedule positions (updated in place).
    rec : _Records
        Row ``j`` of every series is written at sample ``j``.

    Returns
    -------
    (next_k, event)
    """
    # Long on purpose: this is the compiled per-sample loop (reference, plant sub-steps, data row,
    # estimator step, switching rule); the steps are helpers (_begin_sample, _data_step, _rk4_interval,
    # ...), and what stays here is binding the bundles' fields to locals and the event exits to Python.
    # Every field used in the loop is bound to a local once per call: a bundle passed to a
    # per-sample helper (or a field read in the loop) costs reference counting on each use,
    # which made the 5 s paper scenario several times slower; the helpers take plain locals.
    plant, n_samples, ts, n_sub = sc.plant, sc.n_samples, sc.ts, sc.n_sub
    max_state, max_torque = sc.max_state, sc.max_torque
    tau, traj_amp, traj_off, traj_w, dist_amp, dist_w = sc.tau, sc.traj_amp, sc.traj_off, sc.traj_w, \
        sc.dist_amp, sc.dist_w
    dist_ph = sc.dist_ph
    thetas_true, switch_k = sc.thetas_true, sc.switch_k
    mode, torque_code, lam = ctrl.mode, ctrl.torque_code, ctrl.lam
    sl_lam, sl_kd, sl_gamma = ctrl.sl_lam, ctrl.sl_kd, ctrl.sl_gamma
    dbar, recentre, reset_k, clip_lo, clip_hi = ctrl.dbar, ctrl.recentre, ctrl.reset_k, ctrl.clip_lo, ctrl.clip_hi
    fallback = ctrl.fallback_theta
    ell_c, ell_ud, ell_aux, ell_work, prior_c, prior_ud = ell.c, ell.ud, ell.aux, ell.work, ell.prior_c, \
        ell.prior_ud
    ell_drift = ell.drift
    # par is None (a run without the in-loop parallelotope) is a compile-time fact: numba prunes
    # the other branch, and such a specialisation compiles nothing of the parallelotope's step
    if par is None:
        par_state = par_prior = ell_work[:0]
    else:
        par_state, par_prior, par_infl, par_drifting = par.state, par.prior, par.inflation, par.drifting
        par_kind, par_delta, par_W, par_centre = par.kind, par.delta, par.W, par.centre
    theta, pending_theta, f = sws.theta, sws.pending_theta, sws.flags[0]
    fals_log, incons_log, reset_log, centre_log = sws.fals_log, sws.incons_log, sws.reset_log, sws.centre_log
    next_reset = ls.next_reset
    opts = _step_options(ctrl, ell)
    n_switch, n_reset = switch_k.shape[0], reset_k.shape[0]
    unfalsified = mode == _MODE_EXTERNAL or mode == _MODE_ELLIPSOID
    parallelotope = mode == _MODE_PARALLELOTOPE
    x = ls.x
    # every record bound to a local once per call (a field access in the loop costs reference counting)
    T, Q, QD, QDD, QDES = rec.t, rec.q, rec.qd, rec.qdd, rec.q_des
    UCMD, UAPP, DIST, YD = rec.u_commanded, rec.u_applied, rec.disturbance, rec.torque_data
    TH, THTRUE, ST, PHI, FALS, FLOPS = rec.theta, rec.theta_true, rec.status, rec.phi, rec.falsified, rec.flops
    segment = ls.segment
    dof = sc.dof
    n = len(dof)
    p = theta.shape[0]
    # scratch, allocated once per call, never per sample
    q = np.empty(n)
    qd = np.empty(n)
    qdes = np.empty(n)
    qddes = np.empty(n)
    qdddes = np.empty(n)
    u = np.empty(n)
    ua = np.empty(n)
    tj = np.empty(n)
    qdd = np.empty(n)
    thdot = np.empty(p)
    work3 = np.empty((2, n, n))
    yv = np.empty((n, p))
    v = np.empty(n)
    yr = np.empty((n, p))
    qr = np.empty((2, n))
    rk = np.empty((5, 3 * n))
    vq = np.empty(n)
    vqd = np.empty(n)
    vtau = np.empty(n)
    vqdd = np.empty(n)
    y = np.empty(n)
    while k < n_samples:
        t = k * ts
        # most samples have nothing to begin with: test that here, without the call's argument traffic
        if (segment[0] < n_switch and switch_k[segment[0]] <= k) or (next_reset[0] < n_reset and
                                                                     reset_k[next_reset[0]] <= k) \
                or f.pending:
            if _begin_sample(k, t, mode, switch_k, segment, reset_k, next_reset, recentre, clip_lo, clip_hi,
                             ell_c, ell_ud, ell_aux, prior_c, prior_ud, par_state, par_prior, theta,
                             pending_theta, f, reset_log) == _EV_RESET:
                return k, _EV_RESET
        th_true = thetas_true[segment[0]]
        if mode == _MODE_ORACLE:
            for j in range(p):
                theta[j] = th_true[j]
        for i in range(n):
            q[i] = x[i]
            qd[i] = x[n + i]
        wt = traj_w * t
        cw = math.cos(wt)
        sw_ = math.sin(wt)
        for i in range(n):
            qdes[i] = traj_off[i] + traj_amp[i] * (1.0 - cw)
            qddes[i] = traj_amp[i] * traj_w * sw_
            qdddes[i] = traj_amp[i] * traj_w * traj_w * cw
        if mode == _MODE_SLOTINE_LI:
            slotine_li_into(theta, q, qd, qdes, qddes, qdddes, sl_lam, sl_kd, sl_gamma, yr, qr, u, thdot)
        else:
            _plant_computed_torque(plant, theta, q, qd, qdes, qddes, qdddes, lam, work3, yv, v, u)
        for i in range(n):
            if not abs(u[i]) <= max_torque:
                return k, _EV_BLOWUP_TORQUE
        for i in range(n):
            if tau[i] > 0.0:
                ua[i] = x[2 * n + i]
            else:
                ua[i] = u[i]
                x[2 * n + i] = u[i]
            tj[i] = ua[i] + dist_amp[i] * math.sin(dist_w[i] * t + dist_ph[i])
        if _plant_forward(plant, th_true, q, qd, tj, qdd) != OK:
            return k, _EV_SINGULAR
        phi = PHI[k]
        _plant_regressor(plant, q, qd, qdd, phi)
        for i in range(n):
            if torque_code == 0:
                y[i] = ua[i]
            elif torque_code == 1:
                y[i] = u[i]
            else:
                y[i] = tj[i]
        # records
        T[k] = t
        for i in range(n):
            Q[k, i] = q[i]
            QD[k, i] = qd[i]
            QDD[k, i] = qdd[i]
            QDES[k, i] = qdes[i]
            UCMD[k, i] = u[i]
            UAPP[k, i] = ua[i]
            DIST[k, i] = tj[i] - ua[i]
            YD[k, i] = y[i]
        for j in range(p):
            TH[k, j] = theta[j]
            THTRUE[k, j] = th_true[j]
        act = sw.NOTHING
        if unfalsified:
            fals, act = _data_step(k, ts, PHI, YD, opts, dbar, clip_lo, clip_hi, fallback, ell_c, ell_ud, ell_aux,
                                   ell_work, ell_drift, prior_c, prior_ud, theta, pending_theta, f, fals_log,
                                   incons_log, centre_log, ST[k], FLOPS)
            FALS[k] = fals
        elif parallelotope:
            if par is not None:
                fals, act = _par_data_step(k, ts, PHI, YD, opts, dbar, clip_lo, clip_hi, fallback, par_state,
                                           par_infl, par_drifting, par_kind, par_delta, par_W, par_centre, theta,
                                           pending_theta, f, fals_log, incons_log, centre_log, ST[k], FLOPS)
                FALS[k] = fals
        if mode == _MODE_SLOTINE_LI:
            for j in range(p):
                theta[j] += ts * thdot[j]
        # integrate to t_{k+1}
        st = _rk4_interval(plant, dof, th_true, tau, x, u, t, ts, n_sub, dist_amp, dist_w, dist_ph, rk, vq, vqd, vtau,
                           vqdd)
        k += 1
        if st != OK:
            return k, _EV_SINGULAR
        for j in range(3 * n):
            if not abs(x[j]) <= max_state:
                return k, _EV_BLOWUP_STATE
        if act == sw.NEED_CENTRE:
            return k, _EV_FALSIFIED
    return k, _EV_END


# ---------------------------------------------------------------------------
# the loop with Python around the dynamics (any other plant, e.g. Pinocchio's)
# ---------------------------------------------------------------------------


def _dynamics_function(plant, theta):
    """``f(q, qd, tau) -> qdd`` of the true dynamics with parameter ``theta``.

    A plant may offer a fast, unvalidated ``dynamics_function(theta)`` (an
    optional member: :class:`~setmembership.plants.urdf.URDFArm` returns
    Pinocchio's ``aba`` on the model of that parameter); otherwise its
    validated ``forward_dynamics``.
    """
    fast = getattr(plant, "dynamics_function", None)
    if fast is not None:
        return fast(theta)
    return lambda q, qd, tau: plant.forward_dynamics(theta, q, qd, tau)


def _run_python(k, sc, ctrl, ell, par, sws, ls, rec, plant, dyn_cache):
    """:func:`_run_kernel` with Python around the plant's dynamics; the same events.

    The per-sample estimator and switching work is the compiled
    :func:`_begin_sample` and :func:`_data_step`, exactly as in the compiled loop.
    """
    n_samples, ts, n_sub = sc.n_samples, sc.ts, sc.n_sub
    tau, amp, off, w = sc.tau, sc.traj_amp, sc.traj_off, sc.traj_w
    dist_amp, dist_w, dist_ph = sc.dist_amp, sc.dist_w, sc.dist_ph
    mode, lam = ctrl.mode, ctrl.lam
    n = tau.shape[0]
    x = ls.x
    lagging = tau > 0.0
    inv_tau = np.where(lagging, 1.0 / np.where(lagging, tau, 1.0), 0.0)
    slotine = mode == _MODE_SLOTINE_LI
    regressor = plant.regressor
    h = ts / n_sub

    def deriv(f, xs, uk, t):
        qdd = f(xs[:n], xs[n:2 * n], xs[2 * n:] + dist_amp * np.sin(dist_w * t + dist_ph))
        return np.concatenate([xs[n:2 * n], qdd, (uk - xs[2 * n:]) * inv_tau])

    while k < n_samples:
        t = k * ts
        if _begin_sample_py(k, sc, ctrl, ell, par, sws, ls) == _EV_RESET:
            return k, _EV_RESET
        seg = int(ls.segment[0])
        th_true = sc.thetas_true[seg]
        f = dyn_cache.get(seg)
        if f is None:
            f = dyn_cache[seg] = _dynamics_function(plant, th_true)
        theta = sws.theta
        if mode == _MODE_ORACLE:
            theta[:] = th_true
        q = x[:n].copy()
        qd = x[n:2 * n].copy()
        cw, sw_ = math.cos(w * t), math.sin(w * t)
        qdes = off + amp * (1.0 - cw)
        qddes = amp * w * sw_
        qdddes = amp * w * w * cw
        if slotine:
            e = q - qdes
            s = (qd - qddes) + ctrl.sl_lam * e
            yr = plant.slotine_li_regressor(q, qd, qddes - ctrl.sl_lam * e, qdddes - ctrl.sl_lam * (qd - qddes))
            u = yr @ theta - ctrl.sl_kd * s
            thdot = -ctrl.sl_gamma * (yr.T @ s)
        else:
            v = qdddes + 2.0 * lam * (qddes - qd) + lam * lam * (qdes - q)
            u = regressor(q, qd, v) @ theta
        if not (np.abs(u) <= sc.max_torque).all():
            return k, _EV_BLOWUP_TORQUE
        ua = np.where(lagging, x[2 * n:], u)
        x[2 * n:] = ua
        tj = ua + dist_amp * np.sin(dist_w * t + dist_ph)
        try:
            qdd = np.asarray(f(q, qd, tj), dtype=float)
        except ValueError:
            return k, _EV_SINGULAR
        rec.phi[k] = regressor(q, qd, qdd)
        y = ua if ctrl.torque_code == 0 else (u if ctrl.torque_code == 1 else tj)
        y = np.ascontiguousarray(y, dtype=float)
        rec.t[k] = t
        rec.q[k], rec.qd[k], rec.qdd[k], rec.q_des[k] = q, qd, qdd, qdes
        rec.u_commanded[k], rec.u_applied[k], rec.disturbance[k], rec.torque_data[k] = u, ua, tj - ua, y
        rec.theta[k], rec.theta_true[k] = theta, th_true
        fals, act = _data_step_py(k, rec.phi, rec.torque_data, sc, ctrl, ell, par, sws, rec.status[k], rec.flops)
        rec.falsified[k] = fals
        if slotine:
            theta += ts * thdot
        try:
            for i in range(n_sub):
                t0 = t + i * h
                k1 = deriv(f, x, u, t0)
                k2 = deriv(f, x + 0.5 * h * k1, u, t0 + 0.5 * h)
                k3 = deriv(f, x + 0.5 * h * k2, u, t0 + 0.5 * h)
                k4 = deriv(f, x + h * k3, u, t0 + h)
                x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        except ValueError:
            return k + 1, _EV_SINGULAR
        k += 1
        if not (np.abs(x) <= sc.max_state).all():
            return k, _EV_BLOWUP_STATE
        if act == sw.NEED_CENTRE:
            return k, _EV_FALSIFIED
    return k, _EV_END


# ---------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------


def simulate(scenario, controller, progress=None):
    """Run the closed loop of ``scenario`` under ``controller``.

    Parameters
    ----------
    scenario : Scenario
        The experiment (see :func:`paper_scenario`); its ``plant`` chooses the
        loop (compiled for :func:`compiled_plant`, Python around the dynamics
        otherwise).
    controller : UnfalsifiedController, SlotineLiController or ComputedTorqueController
        Built for the scenario's plant. Restarted first
        (:meth:`UnfalsifiedController.restart`, Slotine-Li back to
        :math:`\\hat\\theta(0)`) and left in its final state: its records
        (falsification times, centre costs, inconsistency and reset times) are
        those of this run, and its estimator holds the data since the last reset.
    progress : callable, optional
        Called as ``progress(k, n_samples)`` each time the loop returns to Python.

    Returns
    -------
    SimulationResult
        With ``stable=False`` and an explanatory ``message`` if the simulation
        blew up (no exception is raised; see :meth:`SimulationResult.raise_if_unstable`).
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    t_wall = time.perf_counter()
    plant = scenario.plant
    N = scenario.n_samples
    ts = scenario.sample_time
    n, p = scenario.n_dof, int(plant.n_params)
    sc = _scenario_constants(scenario)
    unf, _, ctrl, ell, par, sws = _controller_setup(controller, scenario)
    ls = _loop_state(scenario)
    rec = _record_buffers(N, n, p)
    mode = ctrl.mode
    if compiled_plant(plant):
        run = _run_kernel
    else:
        dyn_cache = {}

        def run(k, sc, ctrl, ell, par, sws, ls, rec):
            return _run_python(k, sc, ctrl, ell, par, sws, ls, rec, plant, dyn_cache)

    k = 0
    fed = 0  # external mode: samples before this index have been fed to the estimator
    event = _EV_END
    while True:
        if unf is not None:
            sws = unf.state  # the controller's Python side may have grown its logs
        k, event = run(k, sc, ctrl, ell, par, sws, ls, rec)
        if progress is not None:
            progress(int(k), N)
        if event == _EV_FALSIFIED:
            kf = k - 1
            tf = float(rec.t[kf])
            tf0 = time.perf_counter()
            n_empty = int(unf.state.flags["n_incons"][0])
            st = unf.feed(rec.phi[fed:kf + 1].reshape(-1, p), rec.torque_data[fed:kf + 1].reshape(-1),
                          np.repeat(rec.t[fed:kf + 1], n))
            rec.status[fed:kf + 1] = st.reshape(-1, n)
            fed = kf + 1
            feed_wall = time.perf_counter() - tf0
            s = unf.state
            if int(s.flags["n_incons"][0]) > n_empty:
                if ctrl.auto_reset:
                    # the estimator restarted on the new data: its centre replaces the parameter in the loop
                    sw.restart_centre(s.flags[0], s.fals_log, tf, bool(rec.falsified[kf]))
                    unf.compute_centre(tf, (kf + ctrl.delay_k) * ts, feed_wall_s=feed_wall)
                    continue
                # empty set: safe parameter from the next sample on, switching suspended
                sw.enter_fallback(s.pending_theta, s.flags[0], tf, ctrl.fallback_theta, ctrl.auto_reset)
                continue
            sw.start_centre(s.flags[0], s.fals_log, tf, bool(rec.falsified[kf]))
            unf.compute_centre(tf, (kf + ctrl.delay_k) * ts, feed_wall_s=feed_wall)
            continue
        if event == _EV_RESET:
            unf.reset(k * ts)
            fed = k
            ls.next_reset[0] += 1
            continue
        break

    # samples [0, k) are fully recorded, whatever stopped the loop
    n_done = n_rec = int(k)
    stable = event == _EV_END
    t_event = n_done * ts
    if event == _EV_BLOWUP_TORQUE:
        message = (f"blow-up at t = {t_event:.4f} s (sample {n_done}): commanded torque "
                   f"exceeds {sc.max_torque:g} or is not finite")
    elif event == _EV_BLOWUP_STATE:
        message = (f"blow-up at t = {t_event:.4f} s (sample {n_done}): state "
                   f"|q|, |qd| or actuator torque exceeds {sc.max_state:g} or is not finite")
    elif event == _EV_SINGULAR:
        message = f"stopped at t = {t_event:.4f} s (sample {n_done}): true inertia not positive definite"
    else:
        message = "completed"

    T, ST = rec.t, rec.status
    keys = ("time", "wall_s", "iterations", "flops", "feed_wall_s")
    if unf is not None:
        if mode == _MODE_EXTERNAL and fed < n_rec and not unf.frozen:
            # hand the remaining data to the estimator (final state = all data since the last
            # reset); skipped after an empty set: those data are contradictory (statuses -1)
            st = unf.feed(rec.phi[fed:n_rec].reshape(-1, p), rec.torque_data[fed:n_rec].reshape(-1),
                          np.repeat(T[fed:n_rec], n))
            ST[fed:n_rec] = st.reshape(-1, n)
        if mode == _MODE_ELLIPSOID or mode == _MODE_PARALLELOTOPE:
            # the compiled loop called the kernels directly: the estimator's counters get its statuses
            live = getattr(unf.estimator, "kernel_counts", None)
            if live is not None:
                fed_codes = ST[:n_rec][ST[:n_rec] >= 0]
                live()[:] += np.bincount(fed_codes, minlength=kernels.N_COUNTS)[:kernels.N_COUNTS]
        ftimes = np.asarray(unf.falsification_times, dtype=float)
        arrays = unf.centre_cost_arrays()
        centre_costs = {key: arrays[key] for key in keys}
        incons = np.asarray(unf.inconsistent_times, dtype=float)
        resets = np.asarray(unf.reset_times, dtype=float)
        if incons.size:
            message += (f"; the unfalsified set became empty at {incons.size} samples (first at "
                        f"t = {incons[0]:.4f} s): "
                        + ("estimator restarted from the prior each time (with the most recent samples), its centre "
                              "put in the loop" if unf.auto_reset
                           else "offending strips skipped, parameter in the loop kept"))
    else:
        ftimes = np.zeros(0)
        centre_costs = {key: np.zeros(0, dtype=np.int64 if key == "iterations" else float) for key in keys}
        incons = np.zeros(0)
        resets = np.zeros(0)

    r = slice(0, n_rec)
    return SimulationResult(
        t=rec.t[r].copy(), q=rec.q[r].copy(), qd=rec.qd[r].copy(), qdd=rec.qdd[r].copy(),
        q_des=rec.q_des[r].copy(), error=rec.q_des[r] - rec.q[r], u_commanded=rec.u_commanded[r].copy(),
        u_applied=rec.u_applied[r].copy(), disturbance=rec.disturbance[r].copy(),
        torque_data=rec.torque_data[r].copy(), theta=rec.theta[r].copy(), theta_true=rec.theta_true[r].copy(),
        status=rec.status[r].copy(), falsified=rec.falsified[r].copy(), falsification_times=ftimes,
        centre_costs=centre_costs, estimator_flops=rec.flops[r].copy(), inconsistent_times=incons,
        reset_times=resets, stable=bool(stable), message=message,
        wall_time_s=time.perf_counter() - t_wall, scenario=scenario, controller=repr(controller))
