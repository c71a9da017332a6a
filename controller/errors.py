"""Controller room: the one root exception of the package and its named subclasses."""

from __future__ import annotations


class ControllerError(Exception):
    """Root of every error raised by the `controller` package."""


class KinematicsError(ControllerError):
    """A kinematic request that cannot be met."""


class OutsideReachError(KinematicsError):
    """The pose is geometrically out of the arm's reach (IRC5 event 50050, ERR_OUTSIDE_REACH)."""

    event_code = 50050


class JointLimitError(KinematicsError):
    """The pose is reachable only with a joint outside its limits (IRC5 event 50027)."""

    event_code = 50027


class ConfigurationError(KinematicsError):
    """No solution with the requested confdata (IRC5 event 50080, position not compatible)."""

    event_code = 50080


class ModelError(ControllerError):
    """The robot description file is missing, unreadable or lacks a required element."""


class RapidDataError(ControllerError):
    """A RAPID data value that is malformed or not allowed (for example ERR_ILLQUAT)."""
