"""Gymnasium environments of the four sub-policies (thesis §4.2, §4.3, §5.3, §6.3–6.6).

``import piratenav`` registers them; ``gym.make(id, **options)`` builds one::

    piratenav/ClampDrive-v0   drive through a straight segment (§6.4, §5.3.2)
    piratenav/EnterTurn-v0    steer into the chosen outlet of a corner or tee (§4.3, §5.3.3)
    piratenav/BackTurn-v0     leave the bend the robot is in (§6.3, §5.3.1)
    piratenav/Rotate-v0       roll to a setpoint (§4.2, §6.5)

Observation — ``Dict``:

========== ====================== =======================================================
key        dtype, shape           meaning
========== ====================== =======================================================
``image``  uint8 (64, 64, 3)      colour-coded depth (§2.8): yellow near, blue far (1 m)
``state``  float32 (n,)           see the table of ``src/piratenav/envs/README.md``
``goal``   float32 (1,) or (3,)   the subgoal, where the task has one
========== ====================== =======================================================

``state`` fields, in order (every value clipped to its bounds):

======================= ===== ============ ======= ========================================
field                   size  bounds       unit    meaning
======================= ===== ============ ======= ========================================
``joint_angles``        6     [−π, π]      rad     bend_1, bend_2, roll, bend_3, bend_4, bend_5
``module_orientations`` 21    [−π, π]      rad     Euler XYZ (world) of sections 0–6, back → front
``previous_action``     n_a   [−1, 1]      1       the previous normalised action (0 after reset)
``wheel_speeds``        6     [−16, 16]    rad/s   wheels 0–5 (ClampDrive, EnterTurn, BackTurn)
``clamp_distances``     2     [0, 0.5]     m       ‖p0 − p2‖, ‖p3 − p5‖ (§4.2; every task)
``roll``                1     [−π, π]      rad     θ of the front about the pipe axis (Rotate)
``roll_back``           1     [−π, π]      rad     roll of the back half (Rotate)
``bend_offset``         3     [−2, 2]      m       junction − front tip, front frame (EnterTurn map)
``bend_in_axis``        3     [−1, 1]      1       incoming axis, front frame (EnterTurn map)
``bend_out_axis``       3     [−1, 1]      1       target outlet axis, front frame (EnterTurn map)
``turn_coordinates``    16    [−2, 2]      m       parts' coordinates along in/out (EnterTurn map)
======================= ===== ============ ======= ========================================

``goal`` fields: EnterTurn ``goal_binary`` (1, rad, ±π/2), ``goal_binary_index`` (1, 1 or 2),
``goal_direction`` (3, rad, Table 4.1 Euler vector), ``goal_position`` (3, m, target − front tip,
bounds ±2); Rotate ``goal_roll`` (1, rad, [−π, π]).

``info`` carries ``reward_<term>`` for every reward term (their sum is the reward),
``success`` (under the config's ``success_rule``: ``held``, the default, the goal reached with
the robot clamped; ``thesis``, the thesis's instant), ``success_thesis`` (the thesis's success was
met), ``wrong_target``, ``distance`` (m travelled by the front tip along the pipe),
``element`` (index of the element the front tip is in), ``exploration`` (% of the network's
elements visited, §5.1.4), ``failure``, ``roll``, ``sim_time``, ``steps``, the task's measures
and the episode's scenario: ``start``, ``wide``, ``reducer`` and ``configuration`` (what results
are split by: the bend kind, where the target outlet leads, the goal).
See ``src/piratenav/envs/README.md`` for actions, rewards, scenarios and options.

Each task is also usable on its own running simulation — :class:`Task` ``attach`` / ``observe``
/ ``apply`` / ``evaluate`` — for a top-level policy that runs frozen sub-policies as options.
"""

from piratenav.envs.back_turn import BackTurnConfig, BackTurnEnv, BackTurnTask, ExitGoal
from piratenav.envs.base import Evaluation, PirateEnv, StateField, Task
from piratenav.envs.clamp_drive import ClampDriveConfig, ClampDriveEnv, ClampDriveTask, SegmentGoal
from piratenav.envs.config import EnvConfig, RandomizationConfig, RewardWeights
from piratenav.envs.enter_turn import (
    EnterTurnConfig,
    EnterTurnEnv,
    EnterTurnTask,
    TurnGoal,
    turn_goal,
)
from piratenav.envs.rotate import RollGoal, RotateConfig, RotateEnv, RotateTask
from piratenav.tasks import TASKS

#: Gymnasium id -> env class, read from :data:`piratenav.tasks.TASKS`.
ENVS: dict[str, type[PirateEnv]] = {  # type: ignore[type-arg]
    t.env_id: t.load("env") for t in TASKS}

__all__ = [
    "ENVS", "BackTurnConfig", "BackTurnEnv", "BackTurnTask", "ClampDriveConfig", "ClampDriveEnv",
    "ClampDriveTask", "EnterTurnConfig", "EnterTurnEnv", "EnterTurnTask", "EnvConfig",
    "Evaluation", "ExitGoal", "PirateEnv", "RandomizationConfig", "RewardWeights", "RollGoal",
    "RotateConfig", "RotateEnv", "RotateTask", "SegmentGoal", "StateField", "Task", "TurnGoal",
    "turn_goal",
]
