"""Controller room: RAPID, the emulated IRC5, the robot's kinematics and motion, the transports (no MuJoCo,
no OpenCV)."""

import lazy_loader

from controller.errors import (
    ConfigurationError,
    ControllerError,
    JointLimitError,
    KinematicsError,
    ModelError,
    OutsideReachError,
    RapidDataError,
)

#: What a user imports, by the module that defines it, imported on first use (lazy-loader: so that
#: ``import controller.<room>`` loads only that room)
__getattr__, __dir__, _lazy_all = lazy_loader.attach(
    __name__,
    submod_attrs={
        "irc5": ["IRC5", "EventCode", "RapidError", "RapidFileSource", "run_simpy", "run_wall"],
        "kinematics": ["Kinematics"],
        "motion": ["MotionPlanner", "MotionProfile"],
        "programs": ["PROGRAMS", "program"],
        "robot": ["RobotDescription", "default_robot"],
        "transport.files": ["Consumer", "JournaledConsumer", "LinkNames", "Producer", "WallClock", "format_frame", "parse_frame", "parse_pose_frame"],
        "transport.base": ["Feedback", "FrameSink", "FrameSource"],
    },
)
__all__ = sorted([*['ConfigurationError', 'ControllerError', 'JointLimitError', 'KinematicsError', 'ModelError', 'OutsideReachError', 'RapidDataError'], *_lazy_all])
