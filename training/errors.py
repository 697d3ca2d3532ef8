"""One root for everything `training` refuses: bad configuration, bad run folders, unknown algorithms or envs."""

from __future__ import annotations


class TrainingError(Exception):
    """Root of the training errors; the CLI prints ``str(err)`` on one line and exits with status 2."""


class ConfigError(TrainingError):
    """A hyperparameter file, an override, an algorithm or an env id is invalid (the message names the bad value)."""


class RunDirError(TrainingError):
    """A run folder is missing, corrupt, locked, already used (without ``--resume``) or conflicts with the request."""
