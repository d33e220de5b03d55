"""The safe-stop: while the model is unsure of its plan, brake to a stop along the plan's path.

Issue 9's part 4 (past the paper): a plan flagged as uncertain is not followed at speed. The vehicle
keeps the plan's path and brakes along it at ``decel_m_s2``; when the uncertainty falls back below
the threshold it drives on. Two readings of "unsure" can trigger it, either one stops:

* ``sigma_m``: the plan's own predicted standard deviation (VTGNet's data uncertainty), mean over x
  and y of the 22 points;
* ``spread_m``: the spread of several plans of the same scene (a deep ensemble's,
  ``agents.driving.ensemble``, or Monte Carlo dropout's, ``agents.driving.mc_dropout``): the model
  uncertainty, which warned of the road departures where sigma did not
  (``experiments/results/ensemble/``).

    stop = SafeStop(sigma_m=0.0, spread_m=1.36)
    if stop.triggered(sigma=1.1, spread=1.5):            # True: the spread exceeds 1.36 m
        speeds = stop.speeds(speed_m_s=8.0, points=22)   # 8 m/s braking at 4 m/s^2 to 0 along the plan
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.closed_loop.tracker import point_times


@dataclass(frozen=True)
class SafeStop:
    """sigma_m: stop while the predicted sigma exceeds this [m] (0: off). spread_m: stop while the
    plans' spread exceeds this [m] (0: off). decel_m_s2: the braking the stop plans [m/s^2]."""

    sigma_m: float = 0.0
    spread_m: float = 0.0
    decel_m_s2: float = 4.0

    def __post_init__(self) -> None:
        for name, value in (("safe_stop_sigma_m", self.sigma_m), ("safe_stop_spread_m", self.spread_m)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0 (0: off), got {value}")
        if not self.decel_m_s2 > 0:
            raise ValueError(f"the safe-stop's deceleration must be > 0 m/s^2, got {self.decel_m_s2}")

    def triggered(self, sigma: float | None, spread: float | None) -> bool:
        """Whether to stop at this step: a threshold that is on, exceeded by its reading (a reading of
        None, e.g. a model without uncertainty, never triggers)."""
        return bool((self.sigma_m and sigma is not None and sigma > self.sigma_m)
                    or (self.spread_m and spread is not None and spread > self.spread_m))

    def speeds(self, speed_m_s: float, points: int) -> np.ndarray:
        """[points] speeds [m/s] at the plan's point times that brake from ``speed_m_s`` to rest."""
        return np.maximum(speed_m_s - self.decel_m_s2 * point_times(points), 0.0)
