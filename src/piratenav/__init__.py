"""piratenav: simulator and hierarchical RL navigation for PIRATE-like pipe-inspection robots."""

__version__ = "0.1.0"
