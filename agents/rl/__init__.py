"""Reinforcement-learning baselines on the benchmark tasks (Stable-Baselines3)."""
