"""Training losses of the trajectory models."""

from __future__ import annotations

import torch


def heteroscedastic_loss(pred: torch.Tensor, log_var: torch.Tensor, target: torch.Tensor,
                         beta: float = 0.0) -> torch.Tensor:
    """Kendall & Gal's data-uncertainty loss as the authors train it: the mean over every output
    (22 points x 3 values, and the batch) of 0.5 * (exp(-log_var) * (T - T')^2 + log_var).

    ``beta`` > 0 weights each term by sigma^(2 beta), held constant (the beta-NLL of Seitzer et al.
    2022): with the plain loss (beta 0) a sample the model finds hard can be explained away by a large
    sigma instead of fitted, which starves exactly the rare samples (turns, recoveries) of gradient;
    at beta 1 the trajectory's gradient is the squared error's, while sigma still learns the error."""
    nll = 0.5 * (torch.exp(-log_var) * (pred - target).square() + log_var)
    if beta:
        nll = nll * torch.exp(beta * log_var).detach()
    return nll.mean()


def squared_error_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The same loss with log_var = 0 (sigma = 1): mean of 0.5 * (T - T')^2. Models without an
    uncertainty head (the baselines, M1-M3) train with it."""
    return (0.5 * (pred - target).square()).mean()


def trajectory_loss(pred: torch.Tensor, log_var: torch.Tensor | None, target: torch.Tensor,
                    beta: float = 0.0) -> torch.Tensor:
    """Heteroscedastic loss (with ``beta``) when the model predicts ``log_var``, squared error otherwise."""
    if log_var is None:
        return squared_error_loss(pred, target)
    return heteroscedastic_loss(pred, log_var, target, beta)
