"""Control: what drives the simulated robot along a route, above the simulator.

* :mod:`~piratenav.control.monitor` — the episode monitor every run steps through (route
  progress, wrong branch, fall, jam, time limit, hooks for video frames and task checks);
* :mod:`~piratenav.control.moves` — the operator's manual moves (clamp, unclamp, drive);
* :mod:`~piratenav.control.rolling` — §4.2's clamp-swap-roll;
* :mod:`~piratenav.control.turning` — corners and tees, follow-the-leader;
* :mod:`~piratenav.control.scripted` — the scripted baseline along a route, :func:`run_scripted`;
* :mod:`~piratenav.control.config` — its numbers and what a run reports.
"""

from piratenav.control.config import RunResult, ScriptedConfig, ScriptedResult, check_run_options
from piratenav.control.monitor import (
    EpisodeMonitor,
    FrameCallback,
    Hook,
    RunStopped,
    default_time_limit,
)
from piratenav.control.moves import MoveController, posture
from piratenav.control.scripted import ScriptedController, run_scripted, start_run
from piratenav.control.turning import turn_path

__all__ = [
    "EpisodeMonitor", "FrameCallback", "Hook", "MoveController", "RunResult", "RunStopped",
    "ScriptedConfig", "ScriptedController", "ScriptedResult", "check_run_options",
    "default_time_limit", "posture", "run_scripted", "start_run", "turn_path",
]
