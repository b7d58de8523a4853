"""Linear-in-parameter plants: the protocol, the two-link arm, a single link, ARX models.

Every plant gives, per sample, a regressor matrix ``Phi`` (``n_outputs x
n_params``) and a measured output ``y`` with ``y = Phi theta + v``, ``|v| <= bound``
(see :mod:`setmembership.plants.base`), so any estimator is driven by any plant::

    Phi, y = plant.measurement(*sample)
    estimator.update(Phi, y, bound)

``URDFArm`` (n-link arms from a URDF, :mod:`setmembership.plants.urdf`) needs the
optional ``pin`` package (extra ``robots``); it is imported on first access of
``setmembership.plants.URDFArm`` and is not part of ``__all__``.
"""

from .arx import ARXModel, arx_record_into, arx_regressor_into, arx_simulate_into
from .base import OK, SINGULAR_INERTIA, LinearInParameterPlant, MechanicalPlant, parameter_names, stack_measurements
from .single_link import (
    SingleLink,
    single_link_forward_dynamics_into,
    single_link_regressor_into,
    single_link_regressor_stack_into,
)
from .two_link import (
    TwoLinkArm,
    coriolis_into,
    forward_dynamics_into,
    inertia_into,
    regressor_into,
    regressor_stack_into,
    slotine_li_regressor_into,
    theta_from_physical,
)

__all__ = [
    # protocol
    "LinearInParameterPlant",
    "MechanicalPlant",
    "stack_measurements",
    "parameter_names",
    "OK",
    "SINGULAR_INERTIA",
    # two-link arm
    "TwoLinkArm",
    "theta_from_physical",
    "inertia_into",
    "coriolis_into",
    "regressor_into",
    "slotine_li_regressor_into",
    "forward_dynamics_into",
    "regressor_stack_into",
    # single link
    "SingleLink",
    "single_link_regressor_into",
    "single_link_forward_dynamics_into",
    "single_link_regressor_stack_into",
    # ARX
    "ARXModel",
    "arx_regressor_into",
    "arx_record_into",
    "arx_simulate_into",
]


def __getattr__(name):
    if name == "URDFArm":
        from .urdf import URDFArm

        return URDFArm
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
