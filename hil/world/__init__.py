"""The SUMO world: the paper's intersection as plain files, its build, and its lane geometry."""

from hil.world.geometry import load_geometry
from hil.world.network import NetworkBuildError, build_network, default_build_dir
from hil.world.reference import (
    EGO_LEG,
    EGO_ROUTE,
    INTERSECTION_ID,
    LEGS,
    NETWORK_ID,
    REF_LAT_DEG,
    REF_LON_DEG,
    TLS_ID,
    Leg,
)

__all__ = [
    "EGO_LEG",
    "EGO_ROUTE",
    "INTERSECTION_ID",
    "LEGS",
    "NETWORK_ID",
    "REF_LAT_DEG",
    "REF_LON_DEG",
    "TLS_ID",
    "Leg",
    "NetworkBuildError",
    "build_network",
    "default_build_dir",
    "load_geometry",
]
