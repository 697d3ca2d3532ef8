"""Residual-policy training on the vkc_gym environments with Stable-Baselines3 (owns torch and SB3)."""
