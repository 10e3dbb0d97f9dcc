"""piratenav: simulator and hierarchical RL navigation for PIRATE-like pipe-inspection robots."""

__version__ = "0.1.0"

#: Gymnasium ids of the sub-policy environments -> entry points (see piratenav.envs).
ENV_IDS: dict[str, str] = {
    "piratenav/ClampDrive-v0": "piratenav.envs.clamp_drive:ClampDriveEnv",
    "piratenav/EnterTurn-v0": "piratenav.envs.enter_turn:EnterTurnEnv",
    "piratenav/BackTurn-v0": "piratenav.envs.back_turn:BackTurnEnv",
    "piratenav/Rotate-v0": "piratenav.envs.rotate:RotateEnv",
}


def _register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (lazily: the env modules load on ``gym.make``)."""
    try:
        import gymnasium
    except ImportError:  # the simulator and generator work without Gymnasium
        return
    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


_register_envs()
