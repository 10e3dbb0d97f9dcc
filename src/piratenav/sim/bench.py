"""The simulator's speed figures (``piratenav bench``), measured on one core.

* ``physics_steps_per_s``: raw physics steps (:meth:`~piratenav.sim.world.World.physics`) on an
  episode's model of a random network, timed call by call inside the control loop below (so
  both figures come from the same drive);
* ``physics_steps_per_control_step``: physics steps in one 20 Hz control step;
* ``control_steps_per_s``: control steps including the camera image and every sensor;
* ``control_overhead``: cost of a control step (physics, window upkeep, every sensor and the
  camera) over the raw physics it contains;
* ``camera_ms``: one 64×64 depth frame and its colour coding;
* ``build_ms``: network → compiled model and data (median).
"""

from __future__ import annotations

import platform
import time
from typing import Any

import numpy as np

from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate
from piratenav.sim.camera import colorize
from piratenav.sim.sensors import Sensors
from piratenav.sim.world import WindowConfig, build_world

CONTROL_HZ = 20.0


def run_benchmark(segments: int = 10, seed: int = 0, control_steps: int = 400, builds: int = 10,
                  windowed: bool = True, repeats: int = 5) -> dict[str, Any]:
    """Measure every figure on one network of ``segments`` segments (see module docstring);
    ``windowed``: simulate only the pipe near the robot (the default of the environments).

    The drive is repeated ``repeats`` times from a fresh model (the same deterministic rollout
    each time) and each rate is the median over the repeats, with its range alongside
    (``*_range``): on a shared or virtual machine one drive can land in a burst of noise."""
    cfg = NetworkConfig(segments=segments, p_wide_start=0.0)
    net = generate(cfg, np.random.default_rng(seed))
    window = WindowConfig() if windowed else None

    build_times = []
    for _ in range(builds):
        t0 = time.perf_counter()
        world = build_world(net, window=window)
        build_times.append(time.perf_counter() - t0)

    drives = [_drive(net, window, control_steps) for _ in range(max(1, repeats))]
    world, per_control = drives[-1]["world"], drives[-1]["per_control"]
    physics = [d["physics_rate"] for d in drives]
    control = [d["control_rate"] for d in drives]
    overhead = [d["overhead"] for d in drives]

    pos, forward, up = world.camera_pose()
    cam = drives[-1]["sensors"].camera
    assert cam is not None
    cam.render(pos, forward, up)
    t0 = time.perf_counter()
    for _ in range(control_steps):
        colorize(cam.render(pos, forward, up), cam.config.near, cam.config.far)
    camera_ms = 1000.0 * (time.perf_counter() - t0) / control_steps

    def span(values: list[float], digits: int) -> list[float]:
        return [round(min(values), digits), round(max(values), digits)]

    return {
        "machine": f"{platform.machine()} {platform.node()}",
        "network_segments": segments,
        "windowed": windowed,
        "network_elements": len(net.elements),
        "pipe_geoms": len(world.pipe_elements),
        "timestep": world.model.opt.timestep,
        "repeats": len(drives),
        "physics_steps_per_s": round(float(np.median(physics)), 1),
        "physics_steps_per_s_range": span(physics, 1),
        "physics_steps_per_control_step": per_control,
        "control_steps_per_s": round(float(np.median(control)), 1),
        "control_steps_per_s_range": span(control, 1),
        "control_overhead": round(float(np.median(overhead)), 3),
        "control_overhead_range": span(overhead, 3),
        "camera_ms": round(camera_ms, 3),
        "build_ms": round(1000.0 * float(np.median(build_times)), 2),
    }


def _drive(net: Any, window: WindowConfig | None, control_steps: int) -> dict[str, Any]:
    """One drive, timed twice over: the raw physics steps alone, and the whole control step
    (physics, window upkeep, every sensor and the camera)."""
    world = build_world(net, window=window)
    sensors = Sensors(world)
    per_control = int(round(1.0 / (CONTROL_HZ * world.model.opt.timestep)))
    world.set_wheel_speeds(3.0)
    world.step(n=200)  # settle the clamp so contacts are those of driving
    physics_s = 0.0
    t0 = time.perf_counter()
    for _ in range(control_steps):
        t1 = time.perf_counter()
        world.physics(per_control)
        physics_s += time.perf_counter() - t1
        if world.window is not None:
            world.follow_robot()
        sensors.read()
    total_s = time.perf_counter() - t0
    return {"world": world, "sensors": sensors, "per_control": per_control,
            "physics_rate": control_steps * per_control / physics_s,
            "control_rate": control_steps / total_s, "overhead": total_s / physics_s}
