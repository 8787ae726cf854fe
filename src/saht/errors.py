"""The documented errors of saht: every failure a user can cause is one of these."""

from __future__ import annotations

from saht.spaces import SpaceError

__all__ = ["SahtError", "ConfigError", "EnvironmentFailure", "CheckpointError", "SpaceError"]


class SahtError(Exception):
    """Base class of saht's own errors."""


class ConfigError(SahtError, ValueError):
    """A configuration value, key or combination is invalid.

    The message names the key and the allowed values.
    """


class EnvironmentFailure(SahtError, RuntimeError):
    """An environment raised, or returned a NaN, infinite, wrong-shaped or unknown outcome."""


class CheckpointError(SahtError, RuntimeError):
    """A checkpoint file is corrupt, missing or of an incompatible format version."""
