"""Simulation: the MuJoCo world of a pipe network with the PIRATE in it (thesis §2.9)."""

from piratenav.sim.world import World, build_world, health_check, place_robot

__all__ = ["World", "build_world", "health_check", "place_robot"]
