"""MPC warning (Section 3.2): CasADi problem, IPOPT and QP paths, driver models."""

from rlrws.mpc.driver_models import DRIVER_MODELS, DriverModel, driver_model
from rlrws.mpc.settings import MpcSettings, MpcWeights
from rlrws.mpc.warning import MpcResult, MpcWarner

__all__ = [
    "DRIVER_MODELS",
    "DriverModel",
    "MpcResult",
    "MpcSettings",
    "MpcWarner",
    "MpcWeights",
    "driver_model",
]
