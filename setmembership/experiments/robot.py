"""Tsao and Safonov's load-switching experiment on a robot arm, over many perturbed runs (``setmembership robot``).

Tsao and Safonov's scenario (unfalsified computed-torque control, the load
switching every ``interval`` s, the estimator reset at the known switch times)
on an arm of ``example-robot-data`` through Pinocchio
(:class:`~setmembership.plants.urdf.URDFArm`; the UR5 has 6 joints and 36 base
parameters) or on the paper's two-link arm (``"two-link"``). The payload is a
rigid mass on the last body, turned into base parameters by the plant; the true
dynamics is Pinocchio's ``aba`` on the loaded model.

**The controllers** (:data:`CONTROLLERS`; :func:`robot_controllers`) differ in
the point of the unfalsified set that enters the loop after a falsification:

* ``"ellipsoid"``: the Fogel-Huang ellipsoid's centre, compiled in the loop;
* ``"parallelotope"``: the recursive parallelotope's centre, compiled in the loop;
* ``"parallelotope-chebyshev"``: the parallelotope's Chebyshev centre (a
  small LP over its ``2n`` faces), ties broken towards the parameter in the loop;
* ``"exact-polytope"``: the exact recursive polytope's Chebyshev centre (at
  most 16 parameters: the two-link arm);
* ``"validated"``: the ellipsoid centre checked against the stored strips, the
  Chebyshev LP when it fails;
* ``"lp"``: the Chebyshev LP over all strips since the reset, ties broken
  towards the parameter in the loop (the paper);
* ``"lp-ellipsoid"``: the same LP, ties broken towards the centre of an
  ellipsoid fed the same strips;
* ``"lp-rls"``: the point of the exact set (all strips since the reset)
  nearest in L1 to a least-squares estimate whose prior is shaped like a
  payload on the last body (:func:`payload_covariance`), restarted at every
  reset from the parameter in the loop: the estimate itself whenever the strips
  hold it (``centre="nearest"``; the default point for the robots);
* ``"lp-rls-early"``: the same, falsified when a residual exceeds
  :data:`EARLY_FALSIFICATION` of its half-width;
* ``"lp-kalman"``: the nearest point to a least-squares estimate with the
  box's prior;
* ``"rls"``, ``"kalman"``: those two estimates themselves in the loop (no set);
* ``"true-parameter"``: computed torque with the true parameter of every
  sample (the floor).

The LP-based ones (``"validated"``, ``"lp"``, ``"lp-ellipsoid"``, ``"lp-kalman"``)
solve LPs that grow with the strips since the last reset; they run over
``slow_t_final`` (``"lp-rls"`` rarely solves one: its estimate is mostly inside the set).

**Perturbed trials.** A closed loop with switching is chaotic: a change of the
noise bound by 1e-9 moves the falsification times and, after a few switches,
the whole run. Every controller therefore runs ``trials`` times
(:func:`trial_perturbation`): trial 0 is the nominal experiment; every other
trial draws, from ``(seed, trial)``, the disturbance phases (uniform in
:math:`[0, 2\\pi)`), a relative change of the strips' half-widths of at most
:data:`BOUND_PERTURBATION`, and the payload (mass times a factor uniform in
:data:`PAYLOAD_RANGE`, its centre of mass moved by up to 2 cm). Every
controller sees the same draws. The summary gives the median, the quartiles
and the range of every metric; the per-run numbers are kept in the JSON.

**Tracking.** A run *tracks* when it did not blow up and the largest tracking
error of every joint after the first interval stays below
:data:`TRACKING_MAX_ERROR_MRAD` (as ``reproduce`` judges the two-link runs with
its own threshold).

**Compute time.** For the compiled controllers the run's strips are replayed
through a copy of the estimator (the same kernels, ``update_batch``), with the
centre taken at each falsification, and timed; for the others it is the
measured wall time of the centre computations plus that of feeding the
strips. The plant's simulation is never counted. Trials run in parallel
(a process pool by default), so the timings are those of a loaded machine.

**The slowly varying payload** (:func:`robot_payload_scenario`,
:func:`robot_payload_controllers`): no switches, the mass ramps up with a
sinusoid on top, a new true parameter every sample, nothing is reset; drift
sets against ``auto_reset``.
"""

import json
import math
import os
import time

import numpy as np

__all__ = ["robot_scenario", "robot_controllers", "robot_payload_scenario", "robot_payload_controllers",
           "trial_perturbation", "payload_direction_drift", "prior_box", "run_robot", "run_robot_trial", "summarize", "render_table", "ROBOT_DEFAULTS",
           "ROBOTS", "CONTROLLERS", "DEFAULT_CONTROLLERS", "SLOW_CONTROLLERS", "PAYLOAD_CONTROLLERS",
           "PAYLOAD_PROFILES", "OUTPUT_FILES", "EARLY_FALSIFICATION", "payload_directions", "payload_covariance", "TRACKING_MAX_ERROR_MRAD", "GENERIC_DISTURBANCE_ACCELERATION", "BOUND_PERTURBATION", "PAYLOAD_RANGE"]

#: The experiment's settings per robot: disturbance amplitude per joint (N m, the
#: strips' half-widths are twice these, as the paper's ``dbar = 2 |d|``), its
#: frequencies (Hz), the configuration the trajectory swings around (rad), the payload
#: (kg, centre of mass in the last joint's frame, m), the prior box's relative and
#: absolute half-widths around the nominal parameters.
ROBOT_DEFAULTS = {
    "ur5": dict(disturbance=[1.0, 1.0, 0.5, 0.1, 0.1, 0.02], frequencies=[10.0, 6.5, 8.0, 12.0, 9.0, 11.0],
                offset=[0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0],
                payload=5.0, payload_com=[0.0, 0.0, 0.05], prior=(1.0, 1.0)),
    "panda": dict(disturbance=[1.0, 1.0, 0.5, 0.5, 0.1, 0.1, 0.02],
                  frequencies=[10.0, 6.5, 8.0, 12.0, 9.0, 11.0, 7.5],
                  offset=[0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0], payload=3.0, payload_com=[0.0, 0.0, 0.05],
                  prior=(1.0, 1.0)),
    # the paper's arm: its disturbance, q0 and trajectory; the payload is added to the end mass
    # me (inertia me / 8), 2 kg unloaded, 20 kg loaded (the paper's loads); the prior box around the light load, clipped at
    # the physical minima (the paper's [-100, 100]^4 box has its centre far from any arm)
    "two-link": dict(disturbance=[1.0, 2.0], frequencies=[10.0, 6.5], offset=[0.0, 0.0], payload=18.0,
                     payload_com=[0.0, 0.0, 0.0], prior=(10.0, 1.0)),
}

#: The robots :func:`run_robot` knows (``example-robot-data`` and the paper's arm).
ROBOTS = ("ur5", "ur10", "panda", "z1", "two-link")

#: The controllers of the load-switching experiment (see the module notes).
CONTROLLERS = ("ellipsoid", "parallelotope", "parallelotope-chebyshev", "exact-polytope", "validated", "lp", "lp-ellipsoid",
               "lp-rls", "lp-rls-early", "lp-kalman", "rls", "kalman", "true-parameter")
#: Run by default (real-time capable; ``"exact-polytope"`` is added for at most 16 parameters).
#: (The interval-hull midpoint of a parallelotope is its centre: the set is centrally symmetric.)
DEFAULT_CONTROLLERS = ("ellipsoid", "parallelotope", "lp-rls", "true-parameter")
#: The controllers whose LPs grow with the data: simulated over ``slow_t_final``.
SLOW_CONTROLLERS = ("validated", "lp", "lp-ellipsoid", "lp-kalman")
#: The controllers of the slowly varying payload experiment.
PAYLOAD_CONTROLLERS = ("ellipsoid-drift", "ellipsoid-auto-reset", "parallelotope-payload-drift",
                       "parallelotope-auto-reset", "true-parameter")
#: Payload profiles: the switching payload, the slowly varying one (ramp).
PAYLOAD_PROFILES = ("switch", "ramp")

#: A run tracks when its largest error after the first interval stays below this on every
#: joint (mrad; 1/12 of the trajectory's 0.6 rad swing).
TRACKING_MAX_ERROR_MRAD = 50.0
#: ``"lp-rls-early"`` declares the parameter in the loop falsified when a residual exceeds this
#: fraction of its strip's half-width (``falsification_tol = EARLY_FALSIFICATION - 1``): the
#: experiment's disturbance is half the half-width, so the true parameter is never falsified.
EARLY_FALSIFICATION = 0.75
#: Largest relative change of the strips' half-widths in a perturbed trial.
BOUND_PERTURBATION = 1e-9
#: Payload mass factor of a perturbed trial, uniform in this range.
PAYLOAD_RANGE = (0.9, 1.1)

#: Files :func:`run_robot` writes.
OUTPUT_FILES = ("robot_metrics.json", "robot_table.md", "robot_tracking.png", "robot_falsifications.png",
                "robot_boxplots.png", "robot_payload.png")

_SERIES_STEP = 5  # trial 0's time series are kept every this many samples (figures)
_WARM = set()
_ARMS = {}


def _settings(name):
    return ROBOT_DEFAULTS.get(name, ROBOT_DEFAULTS["ur5"])


def _arm(name):
    """The plant of ``name`` (cached per process)."""
    if name not in _ARMS:
        if name == "two-link":
            from ..plants.two_link import TwoLinkArm

            _ARMS[name] = TwoLinkArm()
        else:
            from ..plants.urdf import URDFArm

            _ARMS[name] = URDFArm.from_example(name)
    return _ARMS[name]


def _arm_name(arm):
    from ..plants.two_link import TwoLinkArm

    return "two-link" if isinstance(arm, TwoLinkArm) else arm.model.name


#: An arm without its own entry in :data:`ROBOT_DEFAULTS` gets a disturbance of this many
#: rad/s^2 on every joint, :math:`A_i = a\\,M_{ii}(q_0)` (the UR5's and the Panda's
#: amplitudes are 0.4 to 3 times their joints' inertias).
GENERIC_DISTURBANCE_ACCELERATION = 0.5


def _generic_settings(arm):
    """Settings for an arm without its own defaults, scaled to it.

    The trajectory swings from ``q0`` to ``q0 + 0.6`` rad; ``q0`` puts the
    swing in the middle of each joint's position limits (0 where a limit is
    not finite). The disturbance amplitudes are
    :data:`GENERIC_DISTURBANCE_ACCELERATION` times the joints' inertias at
    ``q0``: a fixed amplitude in N m (0.5 before) drives a light wrist or
    gripper joint of the Z1 (3e-4 kg m^2) at 1500 rad/s^2, and even computed
    torque with the true parameter then misses the trajectory by 350 mrad.
    """
    import pinocchio as pin

    n = arm.n_dof
    lo = np.asarray(arm.model.lowerPositionLimit[:n], dtype=float)
    hi = np.asarray(arm.model.upperPositionLimit[:n], dtype=float)
    finite = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e6)
    offset = np.where(finite, 0.5 * (lo + hi) - 0.3, 0.0)
    M = pin.crba(arm.model, arm.data, offset)
    amp = GENERIC_DISTURBANCE_ACCELERATION * np.diag(M)
    return {"disturbance": amp.tolist(), "frequencies": list(7.0 + np.arange(n)), "offset": offset.tolist()}


def _config(arm, settings):
    name = _arm_name(arm)
    cfg = dict(_settings(name))
    if name not in ROBOT_DEFAULTS:  # an arm without its own defaults
        cfg.update(_generic_settings(arm))
    cfg.update(settings or {})
    return cfg


def _payload(arm, mass, com):
    """One payload of ``arm``: ``payload_theta`` keyword arguments."""
    if _arm_name(arm) == "two-link":
        me = 2.0 + float(mass) if mass > 0 else 2.0  # the unloaded arm carries its 2 kg end mass
        return {"me": me, "Ie": me / 8.0}
    return {"mass": float(mass), "com": list(com)} if mass > 0 else {"mass": 0.0}


def prior_box(arm, prior=None):
    """The prior box of the experiment: nominal parameters +/- (relative ``|theta|`` + absolute), physical.

    Parameters
    ----------
    arm : URDFArm or TwoLinkArm
    prior : (float, float), optional
        ``(relative, absolute)``; default from :data:`ROBOT_DEFAULTS`.

    Returns
    -------
    lower, upper : ndarray
    """
    rel, ab = _config(arm, None)["prior"] if prior is None else prior
    if _arm_name(arm) == "two-link":
        th = arm.payload_theta(2.0, 0.25)
        half = rel * np.abs(th) + ab
        plo, _ = arm.physical_prior_box()
        return np.maximum(th - half, plo), th + half
    return arm.physical_prior_box(rel, ab)


def robot_scenario(arm, t_final=2.0, payload=None, payload_com=None, interval=0.5, substeps=2, settings=None,
                   phase=None):
    """The load-switching scenario on ``arm``: no payload, then ``payload`` kg, alternating every ``interval`` s.

    Parameters
    ----------
    arm : URDFArm or TwoLinkArm
    t_final : float
        Horizon (s).
    payload : float, optional
        Payload mass (kg); default from :data:`ROBOT_DEFAULTS` (the two-link
        arm: the end mass added to its 2 kg).
    payload_com : array_like (3,), optional
        Its centre of mass in the last joint's frame (m).
    interval : float
        Time between load switches (s).
    substeps : int
        RK4 steps per 1 ms sample.
    settings : dict, optional
        Overrides of :data:`ROBOT_DEFAULTS` for this arm.
    phase : array_like (n_dof,), optional
        Disturbance phases (rad), default 0.

    Returns
    -------
    Scenario
    """
    from ..simulate import Scenario

    cfg = _config(arm, settings)
    if payload is not None:
        cfg["payload"] = float(payload)
    if payload_com is not None:
        cfg["payload_com"] = list(payload_com)
    interval = float(interval)
    if not (interval > 0 and math.isfinite(interval)):
        raise ValueError(f"interval must be a positive number of seconds, got {interval}")
    n_switch = int(math.ceil(t_final / interval - 1e-9)) - 1
    switch_times = interval * np.arange(1, n_switch + 1)
    payloads = [_payload(arm, 0.0 if i % 2 == 0 else cfg["payload"], cfg["payload_com"])
                for i in range(n_switch + 1)]
    two_link = _arm_name(arm) == "two-link"
    extra = {} if two_link else dict(q0=cfg["offset"], trajectory_offset=cfg["offset"], trajectory_amplitude=0.3)
    return Scenario(plant=arm, t_final=t_final, substeps=substeps, switch_times=switch_times, payloads=payloads,
                    disturbance_amplitude=cfg["disturbance"], disturbance_frequency=cfg["frequencies"],
                    disturbance_phase=phase, name=f"payload 0 / {cfg['payload']:g} kg every {interval:g} s", **extra)


def _payload_scale(arm):
    """:math:`\\bar m` of the payload-shaped prior: ``config.PAYLOAD_PRIOR_MASS_FACTOR`` times the arm's nominal payload.

    The nominal payload is the robot's entry of :data:`ROBOT_DEFAULTS` (the
    UR5's 5 kg and the Panda's 3 kg are their rated payloads), not the
    scenario's draw.
    """
    from .. import config

    return config.PAYLOAD_PRIOR_MASS_FACTOR * float(_config(arm, None)["payload"])


def _unfalsified(arm, dbar, lo, up, estimator, **kw):
    from ..control import UnfalsifiedController

    return UnfalsifiedController(estimator, dbar=dbar, plant=arm, prior_box=(lo, up), **kw)


def payload_directions(arm):
    r"""How a payload on the last body moves the base parameters: one column per inertial parameter of the payload.

    A rigid payload adds its inertial parameters :math:`\pi` to the last
    body's, and the base parameters are linear in the bodies' parameters, so
    :math:`\theta(\pi) = \theta_0 + G\pi`. For a URDF arm :math:`\pi` is
    Pinocchio's ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``
    of the last body (10 columns; the friction and armature entries do not
    move); for the two-link arm :math:`\pi = (m_e, I_e)` (2 columns).

    Parameters
    ----------
    arm : URDFArm or TwoLinkArm

    Returns
    -------
    ndarray (n_params, k)
    """
    if _arm_name(arm) == "two-link":
        th = arm.payload_theta(2.0, 0.25)
        return np.stack([arm.payload_theta(3.0, 0.25) - th, arm.payload_theta(2.0, 1.25) - th], axis=1)
    model = arm.model
    full = np.concatenate([np.asarray(model.inertias[i].toDynamicParameters(), float) for i in range(1, model.njoints)])
    base = arm.base_parameters(full)
    G = np.zeros((arm.n_params, 10))
    for j in range(10):
        f = full.copy()
        f[full.shape[0] - 10 + j] += 1.0
        G[:base.shape[0], j] = arm.base_parameters(f) - base
    return G


def payload_covariance(arm, mass, reach=None, across=None):
    r"""A prior covariance of the base parameters shaped like a payload on the last body.

    .. math::

        P_0 = G\,\operatorname{diag}(s)^2\,G^\top + \epsilon^2 I, \qquad
        s = \bar m\,(1, \rho, \rho, \rho, \rho^2, \dots, \rho^2),

    with :math:`G` of :func:`payload_directions` (the two-link arm:
    :math:`s = \bar m\,(1, \rho^2)`), :math:`\bar m` = ``mass`` the standard
    deviation of the payload mass, :math:`\rho` = ``reach`` its extent and
    :math:`\epsilon` = ``across`` what the parameter may move across the
    payload's directions. A least-squares estimate restarted with this prior at
    a load switch explains the new data by a change of payload first: a few
    samples (6 or 7 strips each) determine the payload's 10 parameters, where a
    prior as wide as the box leaves 36 or 43 directions to a handful of strips.

    Parameters
    ----------
    arm : URDFArm or TwoLinkArm
    mass : float
        :math:`\bar m` (kg).
    reach : float, optional
        :math:`\rho` (m), default ``config.PAYLOAD_PRIOR_REACH``.
    across : float, optional
        :math:`\epsilon`, default ``config.PAYLOAD_PRIOR_ACROSS``.

    Returns
    -------
    ndarray (n_params, n_params)
    """
    from .. import config

    reach = config.PAYLOAD_PRIOR_REACH if reach is None else float(reach)
    across = config.PAYLOAD_PRIOR_ACROSS if across is None else float(across)
    mass = float(mass)
    if not (mass > 0 and reach > 0 and across > 0 and math.isfinite(mass + reach + across)):
        raise ValueError(f"mass, reach and across must be positive, got {mass!r}, {reach!r}, {across!r}")
    G = payload_directions(arm)
    if G.shape[1] == 2:
        sd = mass * np.array([1.0, reach * reach])
    else:
        sd = mass * np.array([1.0] + [reach] * 3 + [reach * reach] * 6)
    Gs = G * sd
    return Gs @ Gs.T + across * across * np.eye(arm.n_params)


def robot_controllers(arm, scenario, names=None, prior=None, bound_scale=1.0):
    """The controllers of the experiment, as ``{name: controller}`` (fresh estimators).

    Parameters
    ----------
    arm : URDFArm or TwoLinkArm
    scenario : Scenario
        From :func:`robot_scenario` (its disturbance sets the strips' half-widths).
    names : sequence of str, optional
        A subset of :data:`CONTROLLERS` (default all that apply: the exact
        polytope only up to 16 parameters).
    prior : (float, float), optional
        The prior box's ``(relative, absolute)`` half-widths (:func:`prior_box`).
    bound_scale : float
        Factor of the strips' half-widths (a perturbed trial's ``1 + eps``).

    The strips' half-widths are twice the disturbance amplitudes; the
    unfalsified controllers start from the nominal (unloaded) parameters.
    """
    from ..control import ComputedTorqueController
    from ..estimators.ellipsoid import EllipsoidEstimator
    from ..estimators.exact_polytope import ExactPolytopeEstimator
    from ..estimators.kalman import KalmanEstimator
    from ..estimators.least_squares import LeastSquaresEstimator
    from ..estimators.parallelotope import ParallelotopeEstimator
    from ..estimators.polytope import PolytopeEstimator
    from ..estimators.validated import ValidatedEstimator
    from ..sets import Box

    names = [c for c in CONTROLLERS if c != "exact-polytope" or arm.n_params <= 16] if names is None else names
    lo, up = prior_box(arm, prior)
    dbar = 2.0 * np.asarray(scenario.disturbance_amplitude) * float(bound_scale)
    theta0 = scenario.thetas[0] if _arm_name(arm) == "two-link" else None
    kw = dict(theta0=theta0, theta_fallback=theta0)
    mean = 0.5 * (lo + up)  # the references restart at the parameter in the loop at every reset

    def rls():  # least squares with the payload-shaped prior (restarted at every reset)
        return LeastSquaresEstimator(mean, payload_covariance(arm, _payload_scale(arm)))

    def kalman():  # least squares with the prior of the box
        return KalmanEstimator.from_box(lo, up, rows_per_sample=arm.n_dof)

    make = {
        "ellipsoid": lambda: _unfalsified(arm, dbar, lo, up,
                                          EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), **kw),
        "parallelotope": lambda: _unfalsified(arm, dbar, lo, up,
                                              ParallelotopeEstimator.from_box(lo, up, on_inconsistent="status"), **kw),
        "parallelotope-chebyshev": lambda: _unfalsified(
            arm, dbar, lo, up, ParallelotopeEstimator.from_box(lo, up, on_inconsistent="status"), centre="chebyshev",
            **kw),
        "exact-polytope": lambda: _unfalsified(arm, dbar, lo, up,
                                               ExactPolytopeEstimator(Box(lo, up), on_inconsistent="status"), **kw),
        "validated": lambda: _unfalsified(arm, dbar, lo, up, ValidatedEstimator(Box(lo, up), on_inconsistent="status"),
                                          **kw),
        "lp": lambda: _unfalsified(arm, dbar, lo, up, PolytopeEstimator(Box(lo, up), on_inconsistent="status"), **kw),
        "lp-ellipsoid": lambda: _unfalsified(
            arm, dbar, lo, up, PolytopeEstimator(Box(lo, up), on_inconsistent="status"),
            reference=EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), **kw),
        "rls": lambda: _unfalsified(arm, dbar, lo, up, rls(), **kw),
        "lp-rls": lambda: _unfalsified(arm, dbar, lo, up, PolytopeEstimator(Box(lo, up), on_inconsistent="status"),
                                       centre="nearest", reference=rls(), **kw),
        "lp-rls-early": lambda: _unfalsified(
            arm, dbar, lo, up, PolytopeEstimator(Box(lo, up), on_inconsistent="status"), centre="nearest",
            reference=rls(), falsification_tol=EARLY_FALSIFICATION - 1.0, **kw),
        "kalman": lambda: _unfalsified(arm, dbar, lo, up, kalman(), **kw),
        "lp-kalman": lambda: _unfalsified(arm, dbar, lo, up,
                                          PolytopeEstimator(Box(lo, up), on_inconsistent="status"),
                                          centre="nearest", reference=kalman(), **kw),
        "true-parameter": lambda: ComputedTorqueController(None, plant=arm),
    }
    out = {}
    for c in names:
        if c not in make:
            raise ValueError(f"controllers must be among {CONTROLLERS}, got {c!r}")
        out[c] = make[c]()
    return out


def robot_payload_scenario(arm, t_final=2.0, payload=None, payload_com=None, wobble=0.2, frequency=1.0,
                           substeps=2, settings=None, phase=None):
    """A slowly varying payload on ``arm``: :math:`m(t) = m_p (t / T + w \\sin 2\\pi f t)`, clipped at 0.

    The mass ramps from 0 to ``payload`` over the horizon ``T`` with a
    sinusoid of relative amplitude ``w`` on top, held at its centre of mass
    ``payload_com`` on the last body; a new true parameter
    (``arm.payload_theta``) at every sample, nothing is reset. Trajectory and
    disturbance as in :func:`robot_scenario`.

    Parameters
    ----------
    arm : URDFArm
    t_final : float
        Horizon ``T`` (s).
    payload : float, optional
        :math:`m_p` (kg); default from :data:`ROBOT_DEFAULTS`.
    payload_com : array_like (3,), optional
    wobble, frequency : float
        :math:`w` and :math:`f` (Hz).
    substeps : int
    settings : dict, optional
        Overrides of :data:`ROBOT_DEFAULTS` for this arm.
    phase : array_like (n_dof,), optional
        Disturbance phases (rad).

    Returns
    -------
    Scenario
    """
    from ..simulate import Scenario

    base = robot_scenario(arm, t_final=t_final, payload=payload, payload_com=payload_com, substeps=substeps,
                          settings=settings, phase=phase)
    cfg = _config(arm, settings)
    mp = float(cfg["payload"] if payload is None else payload)
    com = list(cfg["payload_com"] if payload_com is None else payload_com)
    N = base.n_samples
    t = base.sample_time * np.arange(N)
    mass = np.maximum(mp * (t / base.t_final + float(wobble) * np.sin(2.0 * math.pi * float(frequency) * t)), 0.0)
    rate = mp * (1.0 / base.t_final + 2.0 * math.pi * float(frequency) * abs(float(wobble)))
    return Scenario(plant=arm, t_final=base.t_final, substeps=base.substeps, switch_times=t[1:],
                    payloads=[_payload(arm, float(m), com) for m in mass], reset_on_switch=False,
                    q0=base.q0, trajectory_offset=base.trajectory_offset, trajectory_amplitude=base.trajectory_amplitude,
                    disturbance_amplitude=base.disturbance_amplitude,
                    disturbance_frequency=base.disturbance_frequency, disturbance_phase=base.disturbance_phase,
                    name=f"payload ramp 0 -> {mp:g} kg over {base.t_final:g} s with "
                         f"{100 * float(wobble):g} % at {float(frequency):g} Hz, |dm/dt| <= {rate:.2f} kg/s")


def payload_direction_drift(scenario, margin=None):
    """A drift set shaped like the payload's change: a thin ellipsoid along the payload's direction in theta.

    With a fixed centre of mass the base parameters are affine in the payload
    mass, :math:`\\theta(m) = \\theta(0) + m\\,g`, so a mass change moves
    :math:`\\theta` along :math:`\\pm g` only. With :math:`\\hat g` the unit
    direction of the scenario's largest parameter change, :math:`a` the largest
    change per sample along it times ``1 + margin``, and :math:`\\epsilon`
    the largest change across it plus ``1e-6`` :math:`a` (so that the set is
    sound and :math:`W` positive definite), the drift set is
    :math:`\\{d : d^\\top W^{-1} d \\le 1\\}` with
    :math:`W = a^2 \\hat g \\hat g^\\top + \\epsilon^2 I`. Its support along
    a strip's normal :math:`r` is at most :math:`a |r^\\top \\hat g| + \\epsilon
    |r|`: the parallelotope's drift step (its ``predict``) widens only the strips whose
    normals see the payload, where the box bound of
    :func:`setmembership.simulate.payload_drift_bound` widens every one.

    Parameters
    ----------
    scenario : Scenario
        From :func:`robot_payload_scenario` (its true parameters, one per sample).
    margin : float, optional
        Relative margin (default ``config.PAYLOAD_DRIFT_MARGIN``).

    Returns
    -------
    Ellipsoid
    """
    from .. import config
    from ..sets import Ellipsoid

    margin = config.PAYLOAD_DRIFT_MARGIN if margin is None else float(margin)
    th = np.asarray(scenario.thetas, dtype=float)
    p = th.shape[1]
    step = np.diff(th, axis=0)
    if not step.size or not np.abs(step).max() > 0:
        raise ValueError("scenario: its true parameter does not move (no drift to shape)")
    far = th - th[0]
    u = far[np.argmax(np.linalg.norm(far, axis=1))]
    g = u / np.linalg.norm(u)
    along = step @ g
    across = float(np.linalg.norm(step - along[:, None] * g[None, :], axis=1).max())
    a = (1.0 + margin) * float(np.abs(along).max())
    eps = (1.0 + margin) * across + 1e-6 * a
    return Ellipsoid(np.zeros(p), a * a * np.outer(g, g) + eps * eps * np.eye(p))


def robot_payload_controllers(arm, scenario, names=None, prior=None, bound_scale=1.0):
    """The controllers of the slowly varying payload experiment, as ``{name: controller}``.

    ``"ellipsoid-drift"``: the unfalsified ellipsoid with the box drift bound
    :func:`setmembership.simulate.payload_drift_bound` of ``scenario`` (1.5
    times the largest change of each base parameter between two samples);
    ``"ellipsoid-auto-reset"``: without a drift bound, ``auto_reset=True`` (a
    restart from the most recent samples when the set empties);
    ``"parallelotope-payload-drift"``: the parallelotope with the drift set
    shaped like the payload's change (:func:`payload_direction_drift`), in the
    compiled loop; ``"parallelotope-auto-reset"``: the parallelotope with
    ``auto_reset``; ``"true-parameter"``: the floor. Strips and prior as in
    :func:`robot_controllers`.

    Parameters
    ----------
    arm : URDFArm or TwoLinkArm
    scenario : Scenario
        From :func:`robot_payload_scenario`.
    names : sequence of str, optional
        A subset of :data:`PAYLOAD_CONTROLLERS` (default all).
    prior : (float, float), optional
    bound_scale : float

    Returns
    -------
    dict
    """
    from ..control import ComputedTorqueController
    from ..estimators.ellipsoid import EllipsoidEstimator
    from ..estimators.parallelotope import ParallelotopeEstimator
    from ..simulate import payload_drift_bound

    lo, up = prior_box(arm, prior)
    dbar = 2.0 * np.asarray(scenario.disturbance_amplitude) * float(bound_scale)
    theta0 = scenario.thetas[0] if _arm_name(arm) == "two-link" else None
    kw = dict(theta0=theta0, theta_fallback=theta0)
    make = {
        "ellipsoid-drift": lambda: _unfalsified(arm, dbar, lo, up, EllipsoidEstimator.from_box(
            lo, up, on_inconsistent="status", drift=payload_drift_bound(scenario)), **kw),
        "ellipsoid-auto-reset": lambda: _unfalsified(
            arm, dbar, lo, up, EllipsoidEstimator.from_box(lo, up, on_inconsistent="status"), auto_reset=True, **kw),
        "parallelotope-payload-drift": lambda: _unfalsified(arm, dbar, lo, up, ParallelotopeEstimator.from_box(
            lo, up, on_inconsistent="status", drift=payload_direction_drift(scenario)), **kw),
        "parallelotope-auto-reset": lambda: _unfalsified(
            arm, dbar, lo, up, ParallelotopeEstimator.from_box(lo, up, on_inconsistent="status"), auto_reset=True,
            **kw),
        "true-parameter": lambda: ComputedTorqueController(None, plant=arm),
    }
    out = {}
    for c in (PAYLOAD_CONTROLLERS if names is None else names):
        if c not in make:
            raise ValueError(f"payload controllers must be among {PAYLOAD_CONTROLLERS}, got {c!r}")
        out[c] = make[c]()
    return out


def trial_perturbation(arm, trial, seed=0, payload=None):
    """The perturbation of trial ``trial``: disturbance phases, half-width factor, payload.

    Trial 0 is the nominal experiment (phases 0, factor 1, the default
    payload). Trial ``i > 0`` draws from ``numpy.random.default_rng((seed, i))``:
    phases uniform in :math:`[0, 2\\pi)`, the factor ``1 + BOUND_PERTURBATION
    u`` with ``u`` uniform in [-1, 1], the mass times a factor uniform in
    :data:`PAYLOAD_RANGE` and (URDF arms) the centre of mass moved by up to
    2 cm per axis.

    Parameters
    ----------
    arm : URDFArm or TwoLinkArm
    trial, seed : int
    payload : float, optional
        Nominal mass (default from :data:`ROBOT_DEFAULTS`).

    Returns
    -------
    dict
        ``phase`` (list), ``bound_scale``, ``payload``, ``payload_com`` (list).
    """
    cfg = _config(arm, None)
    mass = float(cfg["payload"] if payload is None else payload)
    com = np.asarray(cfg["payload_com"], dtype=float)
    if trial == 0:
        return {"phase": [0.0] * arm.n_dof, "bound_scale": 1.0, "payload": mass, "payload_com": com.tolist()}
    rng = np.random.default_rng((int(seed), int(trial)))
    phase = rng.uniform(0.0, 2.0 * math.pi, arm.n_dof)
    scale = 1.0 + BOUND_PERTURBATION * rng.uniform(-1.0, 1.0)
    mass = mass * rng.uniform(*PAYLOAD_RANGE)
    shift = rng.uniform(-0.02, 0.02, 3)
    if _arm_name(arm) != "two-link":
        com = com + shift
    return {"phase": phase.tolist(), "bound_scale": float(scale), "payload": float(mass), "payload_com": com.tolist()}


# --------------------------------------------------------------------------- one run


def _replay_cost(res, controller):
    """Wall time (s) of the compiled estimator's work in run ``res``, replayed through a fresh copy.

    The strips are fed in the run's order (``update_batch``: the loop's
    kernels), the estimator is reset at the run's resets and its centre is
    taken at each falsification (free for the ellipsoid, one solve for the
    parallelotope). Returns ``(seconds, strips)``.
    """
    est = controller.estimator.copy()
    est.reset()
    sc = res.scenario
    n, p = sc.n_dof, est.n_params
    ts = sc.sample_time
    Phi = np.ascontiguousarray(np.stack([sc.plant.regressor(q, qd, qdd) for q, qd, qdd in
                                         zip(res.q, res.qd, res.qdd)]))
    y = np.ascontiguousarray(res.torque_data)
    b = np.ascontiguousarray(np.broadcast_to(controller.dbar, y.shape))
    kw = {"rows_per_sample": n} if getattr(est, "drift", None) is not None else {}
    seen = res.status >= 0
    events = sorted({int(round(t / ts)) + 1 for t in res.falsification_times} |
                    {int(round(t / ts)) for t in res.reset_times} | {res.n_samples})
    resets = {int(round(t / ts)) for t in res.reset_times}
    falsified = {int(round(t / ts)) + 1 for t in res.falsification_times}
    est.update_batch(Phi[0].reshape(-1, p), y[0], b[0], **kw)  # compiled before the timing
    _ = est.center
    est.reset()
    rows = 0
    total = 0.0
    start = 0
    for stop in events:
        if stop > start:
            keep = seen[start:stop].all(axis=1)
            P = np.ascontiguousarray(Phi[start:stop][keep].reshape(-1, p))
            Y = np.ascontiguousarray(y[start:stop][keep].reshape(-1))
            B = np.ascontiguousarray(b[start:stop][keep].reshape(-1))
            t0 = time.perf_counter()
            if P.shape[0]:
                est.update_batch(P, Y, B, **kw)
            if stop in falsified:
                _ = est.center
            total += time.perf_counter() - t0
            rows += P.shape[0]
        if stop in resets:
            est.reset()
        start = max(start, stop)
    return total, rows


def _worst(values, scale=1e3):
    return None if values is None else float(scale * max(values))


def _run_metrics(name, res, controller, interval, compiled_cost):
    """The numbers of one run (per joint in rad; the worst joint in mrad)."""
    sc = res.scenario
    n = res.n_samples
    sim_s = n * sc.sample_time
    err = res.error
    after = res.t >= interval - 1e-12
    ok = bool(after.any())
    rms_after = [float(v) for v in np.sqrt(np.mean(err[after] ** 2, axis=0))] if ok else None
    max_after = [float(v) for v in np.abs(err[after]).max(axis=0)] if ok else None
    m = {"controller": name, "t_final": sc.t_final, "stable": bool(res.stable), "message": res.message,
         "samples": n, "rms_tracking_error": [float(v) for v in np.sqrt(np.mean(err ** 2, axis=0))],
         "rms_tracking_error_after_first_interval": rms_after,
         "max_tracking_error_after_first_interval": max_after,
         "rms_after_mrad": _worst(rms_after), "max_after_mrad": _worst(max_after),
         "tracks": bool(res.stable and ok and 1e3 * max(max_after) < TRACKING_MAX_ERROR_MRAD),
         "falsifications": int(res.falsification_times.size),
         "empty_set_samples": int(res.inconsistent_times.size), "wall_time_s": float(res.wall_time_s)}
    if sc.reset_on_switch:
        m["falsifications_per_interval"] = [int(s["falsifications"]) for s in res.segments()]
    rel = res.relative_parameter_error()
    m["theta_rel_error_median_after_first_interval"] = float(np.median(rel[after])) if ok else None
    cc = res.centre_costs
    if name == "true-parameter":
        compute = 0.0
        m["compute_kind"] = "none (the true parameter is given)"
    elif compiled_cost:
        compute, rows = _replay_cost(res, controller)
        m["compute_kind"] = f"compiled updates and centres replayed ({rows} strips)"
    else:
        walls = cc["wall_s"][np.isfinite(cc["wall_s"])]
        total_feed = getattr(controller, "feed_wall_s", None)
        if total_feed is None:
            feeds = cc["feed_wall_s"][np.isfinite(cc["feed_wall_s"])]
            total_feed = feeds.sum()
        compute = float(walls.sum() + total_feed)
        m["compute_kind"] = "measured: centre computations plus feeding the strips (all of them)"
    m["compute_s"] = float(compute)
    m["compute_us_per_sample"] = float(1e6 * compute / n) if n else None
    m["real_time_factor"] = float(compute / sim_s) if sim_s else None
    est = getattr(controller, "estimator", None)
    if est is not None and hasattr(est, "n_fallbacks"):
        m["n_validations"] = int(est.n_validations)
        m["n_fallbacks"] = int(est.n_fallbacks)
    return m


def _build(name, profile, controller, trial, seed, options):
    arm = _arm(name)
    pert = trial_perturbation(arm, trial, seed, options.get("payload"))
    t_final = options["slow_t_final"] if controller in SLOW_CONTROLLERS else options["t_final"]
    if profile == "switch":
        sc = robot_scenario(arm, t_final=t_final, payload=pert["payload"], payload_com=pert["payload_com"],
                            interval=options["interval"], phase=pert["phase"])
        ctl = robot_controllers(arm, sc, [controller], options.get("prior"), pert["bound_scale"])[controller]
    else:
        sc = robot_payload_scenario(arm, t_final=t_final, payload=pert["payload"], payload_com=pert["payload_com"],
                                    phase=pert["phase"])
        ctl = robot_payload_controllers(arm, sc, [controller], options.get("prior"), pert["bound_scale"])[controller]
    return arm, pert, sc, ctl


def run_robot_trial(name, profile, controller, trial, seed, options):
    """One perturbed run (module-level so that any executor can pickle it).

    Parameters
    ----------
    name : str
        A robot of :data:`ROBOTS`.
    profile : str
        ``"switch"`` (:func:`robot_scenario`) or ``"ramp"`` (:func:`robot_payload_scenario`).
    controller : str
        Of :data:`CONTROLLERS` or :data:`PAYLOAD_CONTROLLERS`.
    trial, seed : int
        :func:`trial_perturbation`.
    options : dict
        ``t_final``, ``slow_t_final``, ``interval`` (s), ``payload`` (kg or
        None), ``prior`` (``(relative, absolute)`` or None).

    Returns
    -------
    dict
        The run's metrics, ``trial``, the ``perturbation``; trial 0 also its
        time series (``series``: ``t``, tracking error norm in mrad, relative
        parameter error, every few samples).
    """
    from ..simulate import _MODE_ELLIPSOID, _MODE_PARALLELOTOPE, _controller_setup, simulate

    key = (name, profile, controller)
    if key not in _WARM:  # compile (or load from numba's cache) untimed, once per process
        opts = dict(options, t_final=0.02, slow_t_final=0.02)
        simulate(*_build(name, profile, controller, 0, seed, opts)[2:])
        _WARM.add(key)
    arm, pert, sc, ctl = _build(name, profile, controller, trial, seed, options)
    compiled = hasattr(ctl, "estimator") and _controller_setup(ctl, sc)[2].mode in (_MODE_ELLIPSOID,
                                                                                   _MODE_PARALLELOTOPE)
    res = simulate(sc, ctl)
    interval = options["interval"] if profile == "switch" else min(options["interval"], sc.t_final / 2)
    m = _run_metrics(controller, res, ctl, interval, compiled)
    m["trial"] = int(trial)
    m["perturbation"] = pert
    if trial == 0:
        s = slice(0, res.n_samples, _SERIES_STEP)
        rel = res.relative_parameter_error()
        m["series"] = {"t": res.t[s].tolist(), "error_norm_mrad": (1e3 * np.linalg.norm(res.error[s], axis=1)).tolist(),
                       "theta_rel_error": rel[s].tolist()}
    return m


# --------------------------------------------------------------------------- summaries

_SUMMARY_KEYS = ("rms_after_mrad", "max_after_mrad", "falsifications", "empty_set_samples", "compute_us_per_sample",
                 "real_time_factor", "theta_rel_error_median_after_first_interval")


def _stats(values):
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not v.size:
        return None
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "min": float(v.min()), "max": float(v.max()),
            "n": int(v.size)}


def summarize(runs):
    """Median, quartiles and range of every metric over the trials of each controller.

    Parameters
    ----------
    runs : list of dict
        :func:`run_robot_trial` results.

    Returns
    -------
    dict
        ``{controller: {metric: {"median", "q1", "q3", "min", "max", "n"}, "runs": K,
        "tracking_runs": k, "stable_runs": s, "t_final": T}}`` in the order of first appearance.
    """
    out = {}
    for name in dict.fromkeys(r["controller"] for r in runs):
        rs = [r for r in runs if r["controller"] == name]
        d = {key: _stats([r.get(key) for r in rs]) for key in _SUMMARY_KEYS}
        d.update(runs=len(rs), tracking_runs=sum(bool(r["tracks"]) for r in rs),
                 stable_runs=sum(bool(r["stable"]) for r in rs), t_final=rs[0]["t_final"])
        if all("falsifications_per_interval" in r for r in rs):
            width = max(len(r["falsifications_per_interval"]) for r in rs)
            per = np.array([r["falsifications_per_interval"] + [np.nan] * (width - len(r["falsifications_per_interval"]))
                            for r in rs], dtype=float)
            d["falsifications_per_interval_median"] = [float(v) for v in np.nanmedian(per, axis=0)]
        out[name] = d
    return out


def _fmt(x, fmt):
    return "-" if x is None else fmt.format(x)


def _med_range(st, fmt="{:.3g}"):
    if st is None:
        return "-"
    if st["n"] == 1:
        return fmt.format(st["median"])
    return f"{fmt.format(st['median'])} [{fmt.format(st['min'])}, {fmt.format(st['max'])}]"


def _table(summary, floor_name="true-parameter"):
    floor = summary.get(floor_name, {}).get("rms_after_mrad")
    lines = ["| controller | horizon (s) | runs | tracks | RMS error after the first interval, worst joint (mrad) "
             "| x floor | max error after the first interval, worst joint (mrad) | falsifications "
             "| empty-set samples | compute per sample (us) | real-time factor |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, d in summary.items():
        rms = d["rms_after_mrad"]
        ratio = "-" if rms is None or not floor or name == floor_name else f"{rms['median'] / floor['median']:.3g}"
        cps = d["compute_us_per_sample"]
        rtf = d["real_time_factor"]
        lines.append(f"| {name} | {d['t_final']:g} | {d['runs']} | {d['tracking_runs']}/{d['runs']} "
                     f"| {_med_range(rms)} | {ratio} | {_med_range(d['max_after_mrad'])} "
                     f"| {_med_range(d['falsifications'], '{:.0f}')} | {_med_range(d['empty_set_samples'], '{:.0f}')} "
                     f"| {_fmt(None if cps is None else cps['median'], '{:.3g}')} "
                     f"| {_fmt(None if rtf is None else rtf['median'], '{:.3g}')} |")
    return lines


def render_table(metrics):
    """The Markdown tables of :func:`run_robot`'s metrics (what ``robot_table.md`` holds).

    Parameters
    ----------
    metrics : dict
        As returned by :func:`run_robot` (or read from ``robot_metrics.json``).

    Returns
    -------
    str
    """
    lines = [f"Robot: {metrics['robot']} ({metrics['n_dof']} joints, {metrics['n_params']} base parameters); "
             f"1 kHz; strips' half-widths {metrics['dbar']} N m; prior box: nominal parameters +/- "
             f"({metrics['prior'][0]:g} |theta| + {metrics['prior'][1]:g}); {metrics['trials']} runs per controller "
             f"(trial 0 nominal; the others with drawn disturbance phases, half-widths changed by up to "
             f"{BOUND_PERTURBATION:g} and payloads drawn, seed {metrics['seed']}).", "",
             f"Entries: median [min, max] over the runs. A run tracks when its largest error after the first "
             f"interval stays below {TRACKING_MAX_ERROR_MRAD:g} mrad on every joint. Real-time factor = controller "
             "compute time / simulated time (above 1: the controller cannot keep up with the 1 kHz loop; the "
             "simulation of the arm itself is not counted; runs in parallel worker processes).", ""]
    sw = metrics.get("switch")
    if sw:
        lines += [f"Load switching: {sw['scenario']}, the estimator reset at the switches.", ""]
        lines += _table(sw["summary"])
        lines += ["", "Compute: " + "; ".join(f"{c}: {k}" for c, k in sw["compute_kind"].items()) + ".", ""]
    pay = metrics.get("ramp")
    if pay:
        lines += [f"Slowly varying payload: {pay['scenario']}; nothing is reset; errors after the first "
                  f"{pay['interval']:g} s.", ""]
        lines += _table(pay["summary"])
        lines.append("")
    return "\n".join(lines)


# --------------------------------------------------------------------------- the command


def _check_options(name, controllers, trials, t_final, slow_t_final, interval, payload, prior, seed, workers):
    if name not in ROBOTS:
        raise ValueError(f"name must be one of {ROBOTS}, got {name!r}")
    for label, v in (("t_final", t_final), ("slow_t_final", slow_t_final), ("interval", interval)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{label} must be a positive number of seconds, got {v!r}")
    if int(trials) != trials or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if payload is not None and not (math.isfinite(payload) and payload > 0):
        raise ValueError(f"payload must be a positive mass (kg), got {payload!r}")
    if prior is not None:
        rel, ab = prior
        if not (rel >= 0 and ab >= 0 and rel + ab > 0 and math.isfinite(rel) and math.isfinite(ab)):
            raise ValueError(f"prior must be (relative, absolute) >= 0, not both 0, got {prior!r}")
    for c in controllers:
        if c not in CONTROLLERS and c not in PAYLOAD_CONTROLLERS:
            raise ValueError(f"controllers must be among {CONTROLLERS + PAYLOAD_CONTROLLERS[:-1]}, got {c!r}")


def run_robot(name="ur5", out="results_robot", controllers=None, trials=10, t_final=2.0, slow_t_final=0.6,
              interval=0.5, payload=None, profiles=PAYLOAD_PROFILES, prior=None, seed=0, workers=None,
              executor=None, figures=True, progress=None):
    """Run the experiment on a robot over perturbed trials and write its outputs.

    Parameters
    ----------
    name : str
        One of :data:`ROBOTS`.
    out : str or path
        Output directory, as for ``setmembership reproduce``: created with its
        parents, replaced as a whole once the new run is complete; an existing
        one must hold only files of :data:`OUTPUT_FILES`.
    controllers : sequence of str, optional
        Of :data:`CONTROLLERS` (the load-switching experiment) and
        :data:`PAYLOAD_CONTROLLERS` (the slowly varying payload; ``"true-parameter"``
        runs in both). Default: :data:`DEFAULT_CONTROLLERS` (and
        ``"exact-polytope"`` for at most 16 parameters), and every payload controller.
    trials : int
        Runs per controller (:func:`trial_perturbation`).
    t_final : float
        Horizon of the runs (s).
    slow_t_final : float
        Horizon of the :data:`SLOW_CONTROLLERS` runs (s, at most ``t_final``).
    interval : float
        Time between payload switches (s); errors are reported after the first interval.
    payload : float, optional
        Payload mass (kg), default from :data:`ROBOT_DEFAULTS`.
    profiles : sequence of str
        Of :data:`PAYLOAD_PROFILES`: which experiments run.
    prior : (float, float), optional
        Relative and absolute half-widths of the prior box (:func:`prior_box`).
    seed : int
        Seed of the perturbations.
    workers : int, optional
        Worker processes of the default executor (default: CPUs).
    executor : concurrent.futures.Executor, optional
        Where the runs go (default a :class:`~concurrent.futures.ProcessPoolExecutor`;
        any ``concurrent.futures`` executor, e.g. dask's ``Client.get_executor()``,
        or :class:`setmembership.experiments.output.SerialExecutor`).
    figures : bool
        Write the PNG figures (needs matplotlib).
    progress : callable, optional
        ``progress(done, total, text)`` after each run.

    Returns
    -------
    dict
        The metrics (also in ``robot_metrics.json``).
    """
    from .output import OutputDirectory, run_trials

    t_final, slow_t_final, interval = float(t_final), float(slow_t_final), float(interval)
    payload = None if payload is None else float(payload)
    prior = None if prior is None else (float(prior[0]), float(prior[1]))
    for p in profiles:
        if p not in PAYLOAD_PROFILES:
            raise ValueError(f"profiles must be among {PAYLOAD_PROFILES}, got {p!r}")
    arm = _arm(name) if name in ROBOTS else None
    if controllers is None:
        controllers = list(DEFAULT_CONTROLLERS) + list(PAYLOAD_CONTROLLERS)
        if arm is not None and arm.n_params <= 16:
            controllers.insert(2, "exact-polytope")
    controllers = list(dict.fromkeys(controllers))
    _check_options(name, controllers, trials, t_final, slow_t_final, interval, payload, prior, seed, workers)
    if "exact-polytope" in controllers and arm.n_params > 16:
        raise ValueError(f"controllers: exact-polytope needs at most 16 parameters ({name} has {arm.n_params}: the "
                         "prior box alone has 2^n vertices)")
    slow_t_final = min(slow_t_final, t_final)
    options = {"t_final": t_final, "slow_t_final": slow_t_final, "interval": interval, "payload": payload,
               "prior": prior}
    jobs = []
    if "switch" in profiles:
        jobs += [("switch", c, i) for c in controllers if c in CONTROLLERS for i in range(int(trials))]
    if "ramp" in profiles:
        jobs += [("ramp", c, i) for c in controllers if c in PAYLOAD_CONTROLLERS for i in range(int(trials))]
    if not jobs:
        raise ValueError("controllers: none of them runs in the chosen profiles")
    with OutputDirectory(out, OUTPUT_FILES) as tmp:  # fails here, before computing, if out is not usable
        t_start = time.perf_counter()
        results = [None] * len(jobs)

        def report(done, total, text):
            if progress is not None:
                prof, c, i = jobs[int(text.split()[-1])]
                progress(done, total, f"{name}: {prof}, {c}, trial {i}")

        run_trials(executor, workers, results, report,
                   lambda ex, j: ex.submit(run_robot_trial, name, jobs[j][0], jobs[j][1], jobs[j][2], seed, options))
        cfg = _config(arm, None)
        metrics = {"robot": name, "n_dof": arm.n_dof, "n_params": arm.n_params,
                   "dbar": [float(v) for v in 2.0 * np.asarray(cfg["disturbance"])], "sample_time_s": 1e-3,
                   "trials": int(trials), "seed": int(seed), "prior": list(prior or cfg["prior"]),
                   "tracking_max_error_mrad": TRACKING_MAX_ERROR_MRAD, "bound_perturbation": BOUND_PERTURBATION,
                   "payload_range": list(PAYLOAD_RANGE), "options": options}
        for prof in profiles:
            runs = sorted((r for (p, _, _), r in zip(jobs, results) if p == prof),
                          key=lambda r: (r["controller"] == "true-parameter", controllers.index(r["controller"]),
                                         r["trial"]))
            if not runs:
                continue
            mass = cfg["payload"] if payload is None else payload
            sc_name = (robot_scenario(arm, t_final=t_final, payload=mass, interval=interval).name if prof == "switch"
                       else robot_payload_scenario(arm, t_final=t_final, payload=mass).name)
            metrics[prof] = {"scenario": sc_name, "interval": interval, "summary": summarize(runs),
                             "compute_kind": {r["controller"]: r["compute_kind"] for r in runs if r["trial"] == 0},
                             "runs": [{k: v for k, v in r.items() if k != "series"} for r in runs],
                             "series": {r["controller"]: r["series"] for r in runs if "series" in r}}
        metrics["wall_time_s"] = time.perf_counter() - t_start
        files = ["robot_metrics.json", "robot_table.md"]
        if figures:
            from ..plotting import robot_figures

            files += robot_figures(metrics, tmp)
        metrics["files"] = files
        with open(os.path.join(tmp, "robot_metrics.json"), "w") as fh:
            json.dump(metrics, fh, indent=1)
        with open(os.path.join(tmp, "robot_table.md"), "w") as fh:
            fh.write(render_table(metrics))
    return metrics
