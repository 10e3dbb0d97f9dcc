"""The PIRATE robot model (thesis §2.7): configuration, MJCF names and the MjSpec builder."""

from piratenav.robot import names
from piratenav.robot.model import (
    RobotConfig,
    RobotHandles,
    add_robot,
    clamp_pose,
    clamp_targets,
    fit_half_angle,
    posture_frame,
    station_offsets,
)

__all__ = [
    "RobotConfig",
    "RobotHandles",
    "add_robot",
    "clamp_pose",
    "clamp_targets",
    "fit_half_angle",
    "names",
    "posture_frame",
    "station_offsets",
]
