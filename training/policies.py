"""The residual starts at zero: an untrained deterministic policy outputs exactly the zero action.

The env maps a zero action to multipliers of exactly 1 on every controller weight group, i.e. the analytic controller.
So the policy's deterministic output must be exactly 0 for every observation before training:

- SAC: the mean layer ``actor.mu`` (weights and bias) is zeroed, so ``tanh(μ) = tanh(0) = 0``; the log-std layer gets
  zero weights and bias ``log(residual_init_std)``, a state-independent initial exploration std (pre-tanh).
- TD3: the last linear layer of ``actor.mu`` (before its tanh) is zeroed, and the target actor copies it.
- PPO and RecurrentPPO (``ppo_lstm``): ``action_net`` is zeroed (mean 0); ``log_std`` is set to
  ``log(residual_init_std)``.

Zeroing only the last layer keeps the hidden layers' random features, so gradients reach the last layer from the
first update and the residual grows from zero (the usual residual-RL initialisation).
"""

from __future__ import annotations

import math

import torch


@torch.no_grad()
def zero_residual_(model, init_std: float | None = None) -> None:
    """Make ``model``'s deterministic action exactly zero (in place); see the module docstring per algorithm."""
    from stable_baselines3 import PPO, SAC, TD3

    if isinstance(model, SAC):
        actor = model.policy.actor
        if actor.use_sde:
            raise ValueError("zero_residual_ does not support SAC with use_sde=True")
        actor.mu.weight.zero_()
        actor.mu.bias.zero_()
        if init_std is not None:
            actor.log_std.weight.zero_()
            actor.log_std.bias.fill_(math.log(init_std))
    elif isinstance(model, TD3):
        last = [m for m in model.policy.actor.mu if isinstance(m, torch.nn.Linear)][-1]
        last.weight.zero_()
        last.bias.zero_()
        model.policy.actor_target.load_state_dict(model.policy.actor.state_dict())
    elif isinstance(model, PPO) or _is_recurrent_ppo(model):
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()
        if init_std is not None:
            model.policy.log_std.fill_(math.log(init_std))
    else:
        raise TypeError(f"zero_residual_ supports SAC, TD3, PPO and RecurrentPPO, got {type(model).__name__}")


def _is_recurrent_ppo(model) -> bool:
    try:
        from sb3_contrib import RecurrentPPO
    except ImportError:  # sb3-contrib absent: no model can be one
        return False
    return isinstance(model, RecurrentPPO)
