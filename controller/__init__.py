"""Controller room: RAPID, the emulated IRC5, the robot's kinematics and motion, the transports (no MuJoCo,
no OpenCV)."""

from controller.errors import (
    ConfigurationError,
    ControllerError,
    JointLimitError,
    KinematicsError,
    ModelError,
    OutsideReachError,
    RapidDataError,
)

#: What a user imports, by the module that defines it.
_EXPORTS = {
    "IRC5": "controller.irc5",
    "EventCode": "controller.irc5",
    "RapidError": "controller.irc5",
    "RapidFileSource": "controller.irc5",
    "run_simpy": "controller.irc5",
    "run_wall": "controller.irc5",
    "Kinematics": "controller.kinematics",
    "MotionPlanner": "controller.motion",
    "MotionProfile": "controller.motion",
    "PROGRAMS": "controller.programs",
    "program": "controller.programs",
    "RobotDescription": "controller.robot",
    "default_robot": "controller.robot",
    "Consumer": "controller.transport.files",
    "JournaledConsumer": "controller.transport.files",
    "LinkNames": "controller.transport.files",
    "Producer": "controller.transport.files",
    "WallClock": "controller.transport.files",
    "format_frame": "controller.transport.files",
    "parse_frame": "controller.transport.files",
    "parse_pose_frame": "controller.transport.files",
    "Feedback": "controller.transport.base",
    "FrameSink": "controller.transport.base",
    "FrameSource": "controller.transport.base",
}

__all__ = sorted([*['ConfigurationError', 'ControllerError', 'JointLimitError', 'KinematicsError', 'ModelError', 'OutsideReachError', 'RapidDataError'], *_EXPORTS])


def __getattr__(name: str):
    """The public API, imported on first use (so that ``import controller.<room>`` loads only that room)."""
    import importlib

    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
