"""piratenav: simulator and hierarchical RL navigation for PIRATE-like pipe-inspection robots."""

from piratenav.tasks import TASKS, TOP_LEVEL

__version__ = "0.1.0"

#: The top level's environment (§4.4): Gymnasium id and ``module:class``. Not a row of the
#: task table: it runs the tasks' policies as options.
TOP_LEVEL_ENV = (TOP_LEVEL.env_id, TOP_LEVEL.env)


def _register_envs() -> None:
    """Register every task of :data:`piratenav.tasks.TASKS` and :data:`TOP_LEVEL_ENV` with
    Gymnasium (lazily: the env modules load on ``gym.make``)."""
    try:
        import gymnasium
    except ImportError:  # the simulator and generator work without Gymnasium
        return
    for row in TASKS:
        if row.env_id not in gymnasium.registry:
            gymnasium.register(id=row.env_id, entry_point=row.env)
    if TOP_LEVEL_ENV[0] not in gymnasium.registry:
        gymnasium.register(id=TOP_LEVEL_ENV[0], entry_point=TOP_LEVEL_ENV[1])


_register_envs()
