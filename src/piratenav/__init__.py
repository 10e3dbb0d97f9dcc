"""piratenav: simulator and hierarchical RL navigation for PIRATE-like pipe-inspection robots."""

from piratenav.tasks import TASKS, TOP_LEVEL

__version__ = "0.1.0"

#: The top level's environment (§4.4): Gymnasium id and ``module:class``. Not a row of the
#: task table: it runs the tasks' policies as options.
TOP_LEVEL_ENV = (TOP_LEVEL.env_id, TOP_LEVEL.env)
#: The learned exploration top level's environment (§4.5): one step per decision at a mapped
#: junction of a closed network (``piratenav.missions.explore_env``).
EXPLORE_ENV = ("piratenav/Explore-v0", "piratenav.missions.explore_env:ExploreEnv")


def _register_envs() -> None:
    """Register every task of :data:`piratenav.tasks.TASKS`, :data:`TOP_LEVEL_ENV` and
    :data:`EXPLORE_ENV` with
    Gymnasium (lazily: the env modules load on ``gym.make``)."""
    try:
        import gymnasium
    except ImportError:  # the simulator and generator work without Gymnasium
        return
    for row in TASKS:
        if row.env_id not in gymnasium.registry:
            gymnasium.register(id=row.env_id, entry_point=row.env)
    for env_id, entry in (TOP_LEVEL_ENV, EXPLORE_ENV):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry)


_register_envs()
