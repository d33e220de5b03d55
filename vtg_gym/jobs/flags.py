"""Checks of the episode flags ``python -m vtg_gym.collect`` and ``python -m vtg_gym.benchmark`` share, made
before any worker starts: each raises a ValueError that names the flag."""

from __future__ import annotations

from vtg_gym.strict import finite
from vtg_gym.wrappers.add_noise import NoiseConfig

LONGEST_PERTURBATION_S = NoiseConfig.max_duration_s  # a period must leave room for the longest perturbation


def check_noise_period(period_s: float) -> float:
    """``--noise-period``: finite and longer than the longest perturbation [s]."""
    finite(period_s, "--noise-period", above=LONGEST_PERTURBATION_S)
    return float(period_s)


def check_route_length(low_m: float, high_m: float) -> tuple[float, float]:
    """``--route-length MIN MAX``: finite, with 0 < MIN <= MAX [m]."""
    finite(low_m, "--route-length MIN", above=0.0)
    finite(high_m, "--route-length MAX", above=0.0)
    if not low_m <= high_m:
        raise ValueError(f"--route-length: need 0 < MIN <= MAX, got {low_m} {high_m}")
    return float(low_m), float(high_m)
