"""n-link arms from a URDF description, through Pinocchio (optional extra ``robots``).

Requires the ``pin`` package (``pip install setmembership[robots]``); importing
this module without it raises ``ImportError`` with that hint.

Pinocchio's joint-torque regressor ``W(q, qd, qdd)`` (``nv x 10 n_bodies``) is
linear in the *standard* inertial parameters of every body (mass, first
moments, inertia tensor about the joint frame): ``tau = W pi``. Many columns of
``W`` are zero or linearly dependent for every motion, so ``pi`` is not
identifiable; an estimator fed with ``W`` would never shrink along those
directions. :class:`URDFArm` therefore works with the *base parameters*:

1. stack ``W`` at ``n_samples`` random states into ``W_s``;
2. QR with column pivoting, ``W_s P = Q R``; the numerical rank ``r`` is the
   number of ``|R_ii| > rank_rtol |R_00|``;
3. base columns ``b = P[:r]``, dependent columns ``d = P[r:]`` with
   ``W_d = W_b K``, ``K = R_11^{-1} R_12`` (least squares);
4. ``theta = pi_b + K pi_d`` (``r`` base parameters) and ``Y = W_b``, so that
   ``Y theta = W pi = tau`` for every motion.

The arm is then a :class:`~setmembership.plants.base.MechanicalPlant` with
``n_params = r``. The random states come from ``numpy.random.default_rng(seed)``
only (not from Pinocchio's own generator, which ignores any seed), so the
reduction, ``base_columns`` included, is the same on every build with the same
``seed`` and ``n_samples``.

Payloads. :meth:`URDFArm.payload_theta` adds a rigid payload (mass, centre of
mass, inertia) to the last body and returns the base parameters of the loaded
arm; the loaded model is kept, so that :meth:`URDFArm.dynamics_function` of
that parameter is Pinocchio's ``aba`` on it (the true dynamics a closed-loop
simulation integrates). :meth:`URDFArm.from_example` builds the arms shipped by
``example-robot-data`` (``"ur5"``: 36 base parameters; ``"panda"``: the 7-DOF
arm without its fingers).
"""

import importlib.metadata

import numpy as np
import scipy.linalg

from .. import config
from .._validation import as_float_array, as_matrix, as_vector

try:
    import pinocchio as _pin
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError(
        "setmembership.plants.urdf needs Pinocchio: pip install pin (or setmembership[robots])"
    ) from exc

__all__ = ["URDFArm", "EXAMPLE_ROBOTS", "FRICTION_TERMS"]

#: Robots of ``example-robot-data`` known to :meth:`URDFArm.from_example`: name ->
#: (URDF path inside the package's ``robots`` folder, joints locked at 0).
EXAMPLE_ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", ()),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", ()),
    "panda": ("panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2")),
    "z1": ("z1_description/urdf/z1.urdf", ()),
}


#: The friction terms :class:`URDFArm` can append, in column order.
FRICTION_TERMS = ("viscous", "coulomb", "offset")

#: Pinocchio's standard parameters of one body, in its order (names of the base parameters).
_STANDARD_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def _friction_terms(friction):
    if friction is None or friction is False:
        return ()
    if isinstance(friction, str):
        friction = (friction,)
    terms = tuple(friction)
    bad = [f for f in terms if f not in FRICTION_TERMS]
    if bad or len(set(terms)) != len(terms):
        raise ValueError(f"friction must be a subset of {FRICTION_TERMS} without repeats, got {friction!r}")
    return tuple(f for f in FRICTION_TERMS if f in terms)


def _example_urdf(relpath):
    """Path of a URDF shipped by the ``example-robot-data`` distribution (PyPI), or ImportError."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ImportError("URDFArm.from_example needs example-robot-data: pip install example-robot-data "
                          "(or setmembership[robots])") from None
    suffix = "robots/" + relpath
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith(suffix):
            return str(f.locate())
    raise ImportError(f"example-robot-data does not ship {relpath}")


class URDFArm:
    """A rigid-body arm built from a URDF, with its base-parameter regressor.

    Use :meth:`from_urdf_string` or :meth:`from_urdf_file`; the constructor
    takes a Pinocchio ``Model``.

    Parameters
    ----------
    model : pinocchio.Model
        The kinematic tree with its inertial parameters (the "true" plant).
    gravity : array_like, shape (3,), optional
        Linear gravity in the base frame (default: the model's, Pinocchio's
        default is ``[0, 0, -9.81]``). Gravity enters the regressor.
    reduce : bool, optional
        Work with the base parameters (default). With ``False``, ``theta`` is
        the full standard-parameter vector ``pi`` (10 per body) and the
        regressor is Pinocchio's, unidentifiable directions included.
    n_samples : int, optional
        Random states stacked for the rank-revealing QR.
    rank_rtol : float, optional
        Relative threshold on the diagonal of ``R`` (default
        ``config.BASE_PARAMETER_RTOL``).
    seed : int, optional
        Seed of the random states (the reduction is deterministic).
    friction : sequence of str, optional
        Friction terms per joint appended to the regressor, any of
        ``("viscous", "coulomb", "offset")`` (see the module docstring).
    armature : bool, optional
        Append a rotor-inertia column per joint (``qdd_j`` on row ``j``).
    coulomb_dead_band : float, optional
        Velocity below which the Coulomb column is 0 (default
        ``config.COULOMB_DEAD_BAND``).

    Attributes
    ----------
    n_params : int
        Number of base parameters ``r`` (or ``10 n_bodies`` without reduction)
        plus ``n_dof`` per friction term and for the armature.
    n_base : int
        Number of rigid-body (base) parameters ``r``; they come first in ``theta``.
    n_outputs, n_dof : int
        ``model.nv``.
    nq : int
        Length of ``q`` (``model.nq``; differs from ``nv`` for continuous joints).
    theta : ndarray, shape (n_params,)
        The base parameters of ``model``, then the nominal armature and friction values.
    friction : tuple of str
        The friction terms, in column order.
    armature : bool
    parameter_names : tuple of str
        One name per entry of ``theta``: ``"<joint>.<p>"`` for a base parameter
        (``p`` one of Pinocchio's ``m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz`` of
        the body moved by ``<joint>``; a trailing ``+`` when dependent standard
        parameters are lumped into it), ``"<kind>.<joint>"`` for the others.
    base_columns : ndarray of int, shape (r,)
        Columns of Pinocchio's regressor kept as the base regressor.
    dependent_columns : ndarray of int
        The others.
    K : ndarray, shape (r, len(dependent_columns))
        ``theta = pi[base_columns] + K pi[dependent_columns]``.
    """

    def __init__(self, model, *, gravity=None, reduce=True, n_samples=60, rank_rtol=None, seed=0,
                 friction=(), armature=False, coulomb_dead_band=None):
        self.friction = _friction_terms(friction)
        self.armature = bool(armature)
        band = config.COULOMB_DEAD_BAND if coulomb_dead_band is None else coulomb_dead_band
        self.coulomb_dead_band = float(as_float_array(band, "coulomb_dead_band", ndim=0))
        if not (self.coulomb_dead_band >= 0 and np.isfinite(self.coulomb_dead_band)):
            raise ValueError(f"coulomb_dead_band must be finite and >= 0, got {self.coulomb_dead_band}")
        self.model = model.copy()
        if gravity is not None:
            grav = self.model.gravity
            grav.linear = as_vector(gravity, "gravity", 3)
            self.model.gravity = grav
        self.data = self.model.createData()
        self.nq = int(self.model.nq)
        self.n_dof = self.n_outputs = int(self.model.nv)
        rtol = config.BASE_PARAMETER_RTOL if rank_rtol is None else float(as_float_array(rank_rtol, "rank_rtol", ndim=0))
        if not rtol > 0:
            raise ValueError(f"rank_rtol must be > 0, got {rtol}")
        self.full_theta = np.concatenate(
            [np.asarray(self.model.inertias[i].toDynamicParameters(), float) for i in range(1, self.model.njoints)]
        )
        n_full = self.full_theta.shape[0]
        if not reduce:
            self.base_columns = np.arange(n_full)
            self.dependent_columns = np.arange(0)
            self.K = np.zeros((n_full, 0))
        else:
            rng = np.random.default_rng(seed)
            rows = []
            lo = np.maximum(self.model.lowerPositionLimit, -np.pi)
            hi = np.minimum(self.model.upperPositionLimit, np.pi)
            neutral = _pin.neutral(self.model)
            for _ in range(int(n_samples)):
                # states from the seeded generator only: pin.randomConfiguration ignores any seed
                if self.nq == self.n_dof:
                    q = rng.uniform(lo, hi)
                else:  # continuous or floating joints: move away from the neutral configuration
                    q = _pin.integrate(self.model, neutral, rng.uniform(-np.pi, np.pi, self.n_dof))
                qd = rng.normal(size=self.n_dof)
                qdd = rng.normal(size=self.n_dof)
                rows.append(_pin.computeJointTorqueRegressor(self.model, self.data, q, qd, qdd))
            W = np.vstack(rows)
            _, R, perm = scipy.linalg.qr(W, mode="economic", pivoting=True)
            diag = np.abs(np.diag(R))
            r = int(np.sum(diag > rtol * diag[0])) if diag.size and diag[0] > 0 else 0
            if r == 0:
                raise ValueError("the URDF gives a regressor that is identically zero")
            self.base_columns = np.sort(perm[:r])
            self.dependent_columns = np.sort(perm[r:])
            Wb, Wd = W[:, self.base_columns], W[:, self.dependent_columns]
            self.K = np.linalg.lstsq(Wb, Wd, rcond=None)[0] if Wd.shape[1] else np.zeros((r, 0))
        self.n_base = int(self.base_columns.shape[0])
        self._extra = (("armature",) if self.armature else ()) + self.friction
        self.n_params = self.n_base + self.n_dof * len(self._extra)
        self.theta = np.concatenate([self.base_parameters(self.full_theta), self._nominal_extra(self.model)])
        self.parameter_names = self._names()
        self._true_models = {}  # theta bytes -> (model, data) whose aba is the true dynamics
        self._register(self.theta, self.model)

    # -- construction -------------------------------------------------------

    @classmethod
    def from_urdf_string(cls, xml, **kwargs):
        """Build from a URDF document held in the string ``xml`` (``**kwargs`` as for the constructor)."""
        if not isinstance(xml, str):
            raise ValueError(f"xml must be a str, got {type(xml).__name__}")
        try:
            model = _pin.buildModelFromXML(xml)
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError variants
            raise ValueError(f"xml is not a valid URDF: {exc}") from None
        return cls(model, **kwargs)

    @classmethod
    def from_example(cls, name, **kwargs):
        """One of the robots shipped by ``example-robot-data`` (offline; see :data:`EXAMPLE_ROBOTS`).

        Parameters
        ----------
        name : str
            ``"ur5"`` (6 DOF, 36 base parameters), ``"ur10"``, ``"panda"`` (the
            7-DOF arm, fingers locked and removed), ``"z1"``.
        **kwargs
            As for the constructor.

        Raises
        ------
        ValueError
            Unknown ``name``.
        ImportError
            ``example-robot-data`` is not installed.
        """
        if name not in EXAMPLE_ROBOTS:
            raise ValueError(f"name must be one of {sorted(EXAMPLE_ROBOTS)}, got {name!r}")
        relpath, locked = EXAMPLE_ROBOTS[name]
        model = _pin.buildModelFromUrdf(_example_urdf(relpath))
        if locked:
            ids = [model.getJointId(j) for j in locked]
            model = _pin.buildReducedModel(model, ids, _pin.neutral(model))
        model.name = name
        return cls(model, **kwargs)

    @classmethod
    def from_urdf_file(cls, path, **kwargs):
        """Build from the URDF file at ``path`` (``**kwargs`` as for the constructor)."""
        try:
            model = _pin.buildModelFromUrdf(str(path))
        except Exception as exc:
            raise ValueError(f"path does not hold a valid URDF: {exc}") from None
        return cls(model, **kwargs)

    def __repr__(self):
        extra = "".join(f", {k}" for k in self._extra)
        return f"URDFArm(name={self.model.name!r}, n_dof={self.n_dof}, n_params={self.n_params}{extra})"

    def _nominal_extra(self, model):
        values = {"armature": model.armature, "viscous": model.damping, "coulomb": model.friction,
                  "offset": np.zeros(self.n_dof)}
        return np.concatenate([np.asarray(values[k], float).reshape(-1)[: self.n_dof] for k in self._extra]
                              + [np.zeros(0)])

    def _names(self):
        joints = [str(self.model.names[i]) for i in range(1, self.model.njoints)]
        lumped = np.abs(self.K).max(axis=1) > 0 if self.K.shape[1] else np.zeros(self.n_base, bool)
        names = [f"{joints[c // 10]}.{_STANDARD_NAMES[c % 10]}" + ("+" if lumped[i] else "")
                 for i, c in enumerate(self.base_columns)]
        dof_names = joints if len(joints) == self.n_dof else [f"dof{j + 1}" for j in range(self.n_dof)]
        for kind in self._extra:
            names += [f"{kind}.{j}" for j in dof_names]
        return tuple(names)

    # -- parameters ---------------------------------------------------------

    def base_parameters(self, full_theta):
        """Base parameters ``pi_b + K pi_d`` of a full standard-parameter vector.

        Parameters
        ----------
        full_theta : array_like, shape (10 n_bodies,)
            Pinocchio's dynamic parameters, body by body
            ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``.

        Returns
        -------
        ndarray, shape (n_params,)
        """
        pi = as_vector(full_theta, "full_theta", self.full_theta.shape[0])
        return pi[self.base_columns] + self.K @ pi[self.dependent_columns]

    def _register(self, theta, model):
        theta = np.asarray(theta, dtype=float)
        if self.armature:  # the model's own armature is this parameter's (aba, rnea and crba use it)
            model = model.copy()
            model.armature = theta[self.n_base:self.n_base + self.n_dof].copy()
        self._true_models[theta.tobytes()] = (model, model.createData())

    def payload_theta(self, mass, com=(0.0, 0.0, 0.0), inertia=None):
        """Base parameters of the arm carrying a rigid payload on its last body.

        The payload (mass ``mass`` with centre of mass ``com`` and rotational
        inertia ``inertia`` about it, both in the last joint's frame) is added
        to the last body's inertia; the loaded model is kept, so that
        :meth:`dynamics_function` of the returned parameter is Pinocchio's
        ``aba`` on it.

        Parameters
        ----------
        mass : float
            Payload mass (kg, >= 0).
        com : array_like (3,)
            Its centre of mass in the last joint's frame (m).
        inertia : array_like (3, 3), optional
            Its inertia about its centre of mass (kg m^2, symmetric positive
            semidefinite); default 0 (a point mass).

        Returns
        -------
        ndarray (n_params,)
        """
        mass = float(as_float_array(mass, "mass", ndim=0))
        if not (mass >= 0.0 and np.isfinite(mass)):
            raise ValueError(f"mass must be finite and >= 0, got {mass}")
        com = as_vector(com, "com", 3)
        I = np.zeros((3, 3)) if inertia is None else as_matrix(inertia, "inertia", (3, 3))
        if not np.allclose(I, I.T) or np.linalg.eigvalsh(0.5 * (I + I.T)).min() < -1e-12:
            raise ValueError("inertia must be symmetric positive semidefinite")
        model = self.model.copy()
        last = model.njoints - 1
        model.inertias[last] = model.inertias[last] + _pin.Inertia(mass, com, 0.5 * (I + I.T))
        full = np.concatenate([np.asarray(model.inertias[i].toDynamicParameters(), float)
                               for i in range(1, model.njoints)])
        theta = np.concatenate([self.base_parameters(full), self.theta[self.n_base:]])
        self._register(theta, model)
        return theta

    def theta_with(self, theta=None, **terms):
        """A parameter with its armature or friction entries replaced, registered for :meth:`dynamics_function`.

        Parameters
        ----------
        theta : array_like, shape (n_params,), optional
            The parameter to start from (default :attr:`theta`); it must be the
            URDF's or one of :meth:`payload_theta` in its base part, so that
            its rigid-body model is known.
        **terms : array_like, shape (n_dof,) or float
            New values by kind: ``armature=``, ``viscous=``, ``coulomb=``,
            ``offset=`` (each one of this arm's terms).

        Returns
        -------
        ndarray, shape (n_params,)
        """
        th = self.theta.copy() if theta is None else as_vector(theta, "theta", self.n_params).copy()
        entry = self._model_of(th)
        if entry is None:
            raise ValueError("theta must be the URDF's parameter or one of payload_theta (its model is unknown)")
        for kind, value in terms.items():
            if kind not in self._extra:
                raise ValueError(f"{kind} is not a term of this arm (its terms: {self._extra})")
            v = np.broadcast_to(as_float_array(value, kind), (self.n_dof,))
            if not np.isfinite(v).all():
                raise ValueError(f"{kind} must be finite")
            i = self.n_base + self.n_dof * self._extra.index(kind)
            th[i:i + self.n_dof] = v
        self._register(th, entry[0])
        return th

    def _model_of(self, theta):
        """The registered (model, data) whose base part equals that of ``theta`` (extras ignored), or None."""
        entry = self._true_models.get(np.asarray(theta, dtype=float).tobytes())
        if entry is not None:
            return entry
        base = np.asarray(theta, dtype=float)[: self.n_base]
        for key, val in self._true_models.items():
            if np.array_equal(np.frombuffer(key)[: self.n_base], base):
                return val
        return None

    def with_payload(self, mass, com=(0.0, 0.0, 0.0), inertia=None):
        """This arm carrying a payload (see :meth:`payload_theta`): same base parameters, loaded model.

        Parameters
        ----------
        mass, com, inertia
            As for :meth:`payload_theta`.

        Returns
        -------
        URDFArm
            Its ``theta`` is the loaded arm's; its ``model`` the loaded model.
        """
        theta = self.payload_theta(mass, com, inertia)
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.model, _ = self._true_models[theta.tobytes()]
        new.data = new.model.createData()
        new.full_theta = np.concatenate([np.asarray(new.model.inertias[i].toDynamicParameters(), float)
                                         for i in range(1, new.model.njoints)])
        new.theta = theta
        new._true_models = dict(self._true_models)
        return new

    def physical_prior_box(self, relative=1.0, absolute=1.0):
        """A prior box around the URDF's nominal base parameters.

        ``theta +/- (relative |theta| + absolute)``: the URDF says what the arm
        roughly is, the box admits payloads and modelling errors of that size.

        Parameters
        ----------
        relative, absolute : float
            Half-width of the box per parameter (>= 0, not both 0).

        Returns
        -------
        lower, upper : ndarray (n_params,)
        """
        relative = float(as_float_array(relative, "relative", ndim=0))
        absolute = float(as_float_array(absolute, "absolute", ndim=0))
        if not (relative >= 0 and absolute >= 0 and relative + absolute > 0):
            raise ValueError("relative and absolute must be >= 0 and not both 0")
        half = relative * np.abs(self.theta) + absolute
        return self.theta - half, self.theta + half

    def safe_parameter(self, lower, upper):
        """The parameter an empty unfalsified set falls back to: the URDF's nominal base parameters (clipped).

        Parameters
        ----------
        lower, upper : array_like, shape (n_params,)
            The prior box.

        Returns
        -------
        ndarray, shape (n_params,)
        """
        lower = as_vector(lower, "lower", self.n_params)
        upper = as_vector(upper, "upper", self.n_params)
        return np.clip(self.theta, lower, upper)

    # -- dynamics -----------------------------------------------------------

    def dynamics_function(self, theta):
        """Fast forward dynamics ``f(q, qd, tau) -> qdd`` for parameter ``theta`` (no input checks).

        For the URDF's parameter and those of :meth:`payload_theta`:
        Pinocchio's articulated-body algorithm (``aba``) on that model. For any
        other ``theta``: :meth:`forward_dynamics` (inertia from the regressor).
        """
        entry = self._true_models.get(np.asarray(theta, dtype=float).tobytes())
        if entry is None:
            th = as_vector(theta, "theta", self.n_params).copy()
            return lambda q, qd, tau: self.forward_dynamics(th, q, qd, tau)
        model, data = entry
        aba = _pin.aba
        if not self.friction:
            return lambda q, qd, tau: aba(model, data, q, qd, tau)
        th = np.asarray(theta, dtype=float).copy()
        friction = self.friction_torque
        return lambda q, qd, tau: aba(model, data, q, qd, np.asarray(tau) - friction(th, qd))

    def friction_torque(self, theta, qd):
        """The friction part of the torque, ``f_v qd + f_c sgn_eps(qd) + tau_0``, shape (n_dof,) (no input checks).

        Parameters
        ----------
        theta : ndarray, shape (n_params,)
            Its friction entries are used.
        qd : ndarray, shape (n_dof,)
            Joint velocities.

        Returns
        -------
        ndarray, shape (n_dof,)
        """
        qd = np.asarray(qd, dtype=float)
        out = np.zeros(self.n_dof)
        for k, kind in enumerate(self._extra):
            if kind == "armature":
                continue
            p = theta[self.n_base + k * self.n_dof: self.n_base + (k + 1) * self.n_dof]
            out += p * self._friction_column(kind, qd)
        return out

    def _friction_column(self, kind, qd):
        if kind == "viscous":
            return qd
        if kind == "coulomb":
            return np.where(np.abs(qd) > self.coulomb_dead_band, np.sign(qd), 0.0)
        return np.ones_like(qd)  # offset


    def _state(self, q, qd):
        return as_vector(q, "q", self.nq), as_vector(qd, "qd", self.n_dof)

    def full_regressor(self, q, qd, qdd):
        """Pinocchio's joint-torque regressor ``W(q, qd, qdd)``, shape (n_dof, 10 n_bodies)."""
        q, qd = self._state(q, qd)
        qdd = as_vector(qdd, "qdd", self.n_dof)
        return np.array(_pin.computeJointTorqueRegressor(self.model, self.data, q, qd, qdd))

    def regressor(self, q, qd, qdd):
        """Base regressor ``Y(q, qd, qdd)`` (shape (n_dof, n_params)) with ``Y theta = tau``.

        The base columns, then ``diag(qdd)`` (armature), ``diag(qd)`` (viscous),
        ``diag(sgn_eps(qd))`` (Coulomb), the identity (offset), as configured.
        """
        q, qd = self._state(q, qd)
        qdd = as_vector(qdd, "qdd", self.n_dof)
        return self._regressor(q, qd, qdd)

    def _regressor(self, q, qd, qdd):
        """:meth:`regressor` without input checks (float64 vectors of the right lengths)."""
        W = np.array(_pin.computeJointTorqueRegressor(self.model, self.data, q, qd, qdd))
        if not self._extra:
            return np.ascontiguousarray(W[:, self.base_columns])
        out = np.zeros((self.n_dof, self.n_params))
        out[:, : self.n_base] = W[:, self.base_columns]
        idx = np.arange(self.n_dof)
        for k, kind in enumerate(self._extra):
            col = qdd if kind == "armature" else self._friction_column(kind, qd)
            out[idx, self.n_base + k * self.n_dof + idx] = col
        return out

    def inverse_dynamics(self, theta, q, qd, qdd):
        """Torque ``tau = Y(q, qd, qdd) theta``, shape (n_dof,)."""
        th = as_vector(theta, "theta", self.n_params)
        return self.regressor(q, qd, qdd) @ th

    def inertia(self, theta, q):
        """Joint-space inertia ``H(theta, q)`` from the regressor (columns ``Y(q, 0, e_j) theta - Y(q, 0, 0) theta``)."""
        th = as_vector(theta, "theta", self.n_params)
        q = as_vector(q, "q", self.nq)
        zero = np.zeros(self.n_dof)
        g = self.regressor(q, zero, zero) @ th
        H = np.empty((self.n_dof, self.n_dof))
        for j in range(self.n_dof):
            e = np.zeros(self.n_dof)
            e[j] = 1.0
            H[:, j] = self.regressor(q, zero, e) @ th - g
        return 0.5 * (H + H.T)

    def forward_dynamics(self, theta, q, qd, tau):
        """Joint acceleration for parameter ``theta``: ``H^-1 (tau - n(theta, q, qd))``.

        Works for any base-parameter vector (not only the URDF's): ``H`` and the
        bias ``n = Y(q, qd, 0) theta`` are built from the regressor.

        Raises
        ------
        ValueError
            Bad input, or ``H(theta, q)`` not positive definite.
        """
        th = as_vector(theta, "theta", self.n_params)
        q, qd = self._state(q, qd)
        tau = as_vector(tau, "tau", self.n_dof)
        H = self.inertia(th, q)
        bias = self.regressor(q, qd, np.zeros(self.n_dof)) @ th
        try:
            cho = scipy.linalg.cho_factor(H)
        except np.linalg.LinAlgError:
            raise ValueError(f"theta gives an inertia matrix that is not positive definite at q = {q.tolist()}") from None
        return scipy.linalg.cho_solve(cho, tau - bias)

    # -- protocol -----------------------------------------------------------

    def measurement(self, q, qd, qdd, tau):
        """One sample as strips: ``(regressor(q, qd, qdd), tau)``."""
        Phi = self.regressor(q, qd, qdd)
        return Phi, as_vector(tau, "tau", self.n_dof).copy()

    def record(self, q, qd, qdd, tau):
        """A whole record ``(q, qd, qdd, tau)`` (arrays of shape (N, nq) / (N, n_dof)); rows stacked sample by sample."""
        q = as_matrix(q, "q", (None, self.nq))
        n = q.shape[0]
        qd = as_matrix(qd, "qd", (n, self.n_dof))
        qdd = as_matrix(qdd, "qdd", (n, self.n_dof))
        tau = as_matrix(tau, "tau", (n, self.n_dof))
        Phi = np.empty((n * self.n_dof, self.n_params))
        for k in range(n):
            Phi[k * self.n_dof : (k + 1) * self.n_dof] = self._regressor(q[k], qd[k], qdd[k])
        return Phi, tau.reshape(-1).copy()
