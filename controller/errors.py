"""Exceptions of the controller package, all under one root, :class:`VKCError`."""

from __future__ import annotations


class VKCError(Exception):
    """Root of every error this package raises on purpose."""


class ModelError(VKCError):
    """The robot model file is missing, unreadable, malformed, or lacks something the controller needs."""


class JointMismatchError(ModelError):
    """A joint is present in one model and missing in the other (names the joint)."""


class InputError(VKCError, ValueError):
    """A configuration, reference, wrench or option is NaN/inf, of the wrong shape, or out of its domain."""


class TaskError(InputError):
    """The task given to a controller is of an unknown kind or is malformed."""


class ConfigError(VKCError, ValueError):
    """A controller configuration value is invalid (names the field and the value)."""
