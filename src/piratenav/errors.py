"""Errors that carry the name of the offending field, so the CLI can print one clear line."""

from __future__ import annotations


class PirateNavError(Exception):
    """Base of every error the project raises on purpose."""


class InputError(PirateNavError, ValueError):
    """Bad user input: a flag, a config value, a file. ``field`` names what was wrong."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


class GenerationError(PirateNavError, RuntimeError):
    """The generator could not build a network that satisfies its configuration."""
