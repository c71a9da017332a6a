"""Controller room: the file handshake, RAPID semantics and the IRB 120's motion (no MuJoCo, no OpenCV)."""

from controller.errors import (
    ConfigurationError,
    ControllerError,
    JointLimitError,
    KinematicsError,
    ModelError,
    OutsideReachError,
)

__all__ = [
    "ConfigurationError",
    "ControllerError",
    "JointLimitError",
    "KinematicsError",
    "ModelError",
    "OutsideReachError",
]
