"""One root for everything `training` refuses: bad configuration, bad run folders, unknown algorithms or envs."""

from __future__ import annotations


class TrainingError(Exception):
    """Root of the training errors; the CLI prints ``str(err)`` on one line and exits with status 2."""


class ConfigError(TrainingError):
    """A hyperparameter file, an override, an algorithm or an env id is invalid (the message names the bad value)."""


class RunDirError(TrainingError):
    """A run folder is missing, corrupt, locked, already used (without ``--resume``) or conflicts with the request."""


class MissingExtraError(TrainingError):
    """A command needs an optional extra that is not installed; the message names the extra and how to install it."""


#: the modules each optional extra of pyproject.toml brings that ``training`` imports
EXTRA_MODULES = {
    "train": ("torch", "stable_baselines3", "sb3_contrib"),
    "search": ("ray",),
}


def require_extra(extra: str, what: str) -> None:
    """Raise :class:`MissingExtraError` (one line, naming ``extra``) unless every module of ``extra`` imports.

    ``what`` names the command or feature that needs it (``"vkc-train"``, ``"python -m training.search"``)."""
    import importlib

    for name in EXTRA_MODULES[extra]:
        try:
            importlib.import_module(name)
        except ImportError:
            raise MissingExtraError(
                f"{what} needs the {extra!r} extra (module {name!r} is missing): pip install 'vkc-gym[{extra}]'"
                f" (pip install -e '.[{extra}]' in a checkout)"
            ) from None
