"""piratenav: simulator and hierarchical RL navigation for PIRATE-like pipe-inspection robots."""

from piratenav.tasks import TASKS

__version__ = "0.1.0"


def _register_envs() -> None:
    """Register every task of :data:`piratenav.tasks.TASKS` with Gymnasium (lazily: the env
    modules load on ``gym.make``)."""
    try:
        import gymnasium
    except ImportError:  # the simulator and generator work without Gymnasium
        return
    for row in TASKS:
        if row.env_id not in gymnasium.registry:
            gymnasium.register(id=row.env_id, entry_point=row.env)
    # the top level's environment (§4.4): options over the tasks' policies, not a task row
    if "piratenav/Traverse-v0" not in gymnasium.registry:
        gymnasium.register(id="piratenav/Traverse-v0",
                           entry_point="piratenav.hierarchy.traverse_env:TraverseEnv")


_register_envs()
