"""Training losses of the trajectory models."""

from __future__ import annotations

import torch


def heteroscedastic_loss(pred: torch.Tensor, log_var: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Kendall & Gal's data-uncertainty loss as the authors train it: the mean over every output
    (22 points x 3 values, and the batch) of 0.5 * (exp(-log_var) * (T - T')^2 + log_var)."""
    return (0.5 * (torch.exp(-log_var) * (pred - target).square() + log_var)).mean()


def squared_error_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The same loss with log_var = 0 (sigma = 1): mean of 0.5 * (T - T')^2. Models without an
    uncertainty head (the baselines, M1-M3) train with it."""
    return (0.5 * (pred - target).square()).mean()


def trajectory_loss(pred: torch.Tensor, log_var: torch.Tensor | None, target: torch.Tensor) -> torch.Tensor:
    """Heteroscedastic loss when the model predicts ``log_var``, squared error otherwise."""
    if log_var is None:
        return squared_error_loss(pred, target)
    return heteroscedastic_loss(pred, log_var, target)
