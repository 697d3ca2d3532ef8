"""Residual-policy training on the vkc_gym environments with Stable-Baselines3 (owns torch and SB3).

Public API (importing this package loads neither torch nor SB3; ``load_policy`` does, on first call):

- ``load_policy(run_dir, which="best") -> ResidualPolicy`` with ``predict(obs, deterministic=True) -> (action, state)``
  (``run_dir``: a ``vkc-train`` run folder or one that ``python -m rl_zoo3.train`` wrote);
- ``python -m training`` / ``vkc-train``: the training command (``training.__main__``);
- ``python -m training.bench``: training throughput.
"""

from __future__ import annotations

from training.errors import ConfigError, RunDirError, TrainingError

__all__ = ["ConfigError", "RunDirError", "TrainingError", "load_policy"]


def load_policy(run_dir, which: str = "best"):
    """The trained residual policy of ``run_dir`` (see ``training.load.load_policy``)."""
    from training.load import load_policy as _load_policy

    return _load_policy(run_dir, which)
