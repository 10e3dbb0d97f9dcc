"""What the robot senses and what the tasks measure (§2.8, §4.2, §5.1.4).

:class:`Sensors` reads one :class:`SensorReading` from a running :class:`~piratenav.sim.world.World`:
proprioception (joint angles and velocities, wheel speeds and positions, orientations of the
seven modules), the robot's pose in the pipe (roll angle θ of §4.2, the element the front is in
and its progress along that element's centreline), exploration (§5.1.4), the clamping distances
of §4.2, and — when a camera is attached — the 64×64 depth image and its colour coding (§2.8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from piratenav.pipes.planning import ExplorationTracker
from piratenav.pipes.route import roll_angle
from piratenav.robot import names as N
from piratenav.sim.camera import CameraConfig, DepthCamera, colorize
from piratenav.sim.world import World


@dataclass(frozen=True)
class PipePose:
    """Where the front of the robot is: element, path (a tee's run 0 / branch 1), arclength
    along it, progress 0..1 along the element, distance from the centreline, the pipe axis
    there (oriented with the robot's heading) and the roll angle θ about it (rad, (−π, π])."""

    element: int
    path: int
    s: float
    progress: float
    off_axis: float
    axis: np.ndarray
    roll: float


@dataclass(frozen=True)
class SensorReading:
    """One reading. Units: rad, rad/s, m; quaternions (w, x, y, z)."""

    time: float
    joint_angles: np.ndarray  # (6,) JOINTS
    joint_velocities: np.ndarray  # (6,)
    wheel_speeds: np.ndarray  # (6,) wheel spin rates
    wheel_positions: np.ndarray  # (6, 3) world, back -> front (§4.2 p^0..p^5)
    module_quats: np.ndarray  # (7, 4) world orientation of each section, back -> front
    front: PipePose
    clamp_back: float  # §4.2 ‖p0 − p2‖
    clamp_front: float  # ‖p3 − p5‖
    visited: frozenset[int]
    exploration: float  # 0..1 of the network's elements visited (§5.1.4)
    depth: np.ndarray | None = None  # (H, W) float32, m
    image: np.ndarray | None = None  # (H, W, 3) uint8 colour-coded depth, near yellow far blue


class Sensors:
    """Reads a :class:`SensorReading` from ``world`` each call; keeps the exploration record."""

    def __init__(self, world: World, camera: CameraConfig | None = CameraConfig()) -> None:
        self.world = world
        self.camera = DepthCamera(world.network, camera) if camera is not None else None
        self.tracker = ExplorationTracker(world.network)
        m = world.model
        self._joint_qpos = world.joint_qpos
        self._joint_dof = world.joint_dof
        self._wheel_dof = world.wheel_dof
        self._wheel_bodies = world.wheel_bodies
        self._sections = np.array([world.bodies[s] for s in N.SECTIONS])
        self._front_site = world.sites[N.FRONT_TIP]
        self._camera_id = world.cameras[N.CAMERA]
        self._model = m

    def reset(self) -> None:
        """Forget the exploration record (a new episode in the same network)."""
        self.tracker = ExplorationTracker(self.world.network)

    def pose(self) -> PipePose:
        """The front tip's :class:`PipePose`."""
        d = self.world.data
        loc, tangent, length = self.world.network.locate_tangent(d.site_xpos[self._front_site])
        mat = d.cam_xmat[self._camera_id]  # row-major 3x3: forward = -column 2, up = column 1
        fx, fy, fz = -mat[2], -mat[5], -mat[8]
        tx, ty, tz = float(tangent[0]), float(tangent[1]), float(tangent[2])
        if tx * fx + ty * fy + tz * fz < 0.0:
            tx, ty, tz = -tx, -ty, -tz
        axis = np.array([tx, ty, tz])
        return PipePose(loc.element, loc.path, loc.s, loc.s / max(length, 1e-9), loc.distance,
                        axis, roll_angle((tx, ty, tz), (float(mat[1]), float(mat[4]), float(mat[7]))))

    def read(self, with_image: bool = True) -> SensorReading:
        d = self.world.data
        wheels = d.xpos[self._wheel_bodies].copy()
        pose = self.pose()
        self.tracker.mark(pose.element)
        depth = image = None
        if with_image and self.camera is not None:
            pos, forward, up = self.world.camera_pose()
            depth = self.camera.render(pos, forward, up)
            image = colorize(depth, self.camera.config.near, self.camera.config.far)
        return SensorReading(
            time=float(d.time),
            joint_angles=d.qpos[self._joint_qpos].copy(),
            joint_velocities=d.qvel[self._joint_dof].copy(),
            wheel_speeds=d.qvel[self._wheel_dof].copy(),
            wheel_positions=wheels,
            module_quats=d.xquat[self._sections].copy(),
            front=pose,
            clamp_back=math.dist(wheels[0], wheels[2]),
            clamp_front=math.dist(wheels[3], wheels[5]),
            visited=frozenset(self.tracker.visited),
            exploration=self.tracker.fraction,
            depth=depth,
            image=image,
        )


def euler_xyz(quat: np.ndarray) -> np.ndarray:
    """Euler angles (roll about X, pitch about Y, yaw about Z; rad) of a (w, x, y, z) quaternion,
    the orientation encoding the thesis's observations use (§4.3.3)."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    r = mat.reshape(3, 3)
    pitch = np.arcsin(np.clip(-r[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(r[2, 1], r[2, 2]), pitch, np.arctan2(r[1, 0], r[0, 0])])
