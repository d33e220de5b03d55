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

    stop = SafeStop(sigma_m=0.0, spread_m=1.36, max_hold_s=3.0)
    stop.reset()                                                      # at every episode's start
    if stop.update(sigma=1.1, spread=1.5, speed_m_s=8.0, dt_s=1 / 15):  # True: the spread exceeds 1.36 m
        speeds = stop.speeds(speed_m_s=8.0, points=22)   # 8 m/s braking at 4 m/s^2 to 0 along the plan

A stop that has held the vehicle at rest for ``max_hold_s`` lets go until the uncertainty falls below
its threshold once: a model unsure of a scene from a standstill would otherwise wait there for good
(the sigma safe-stop turned 24 of the 20-episode grid's episodes into timeouts, most of them the
motorcycle's, whose sigma runs high at rest: 57 of 120 reached the goal against 77 without a stop;
with a 3 s hold, 76. The spread's safe-stop with a 3 s hold: 80 against 77,
``experiments/results/ensemble/README.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agents.closed_loop.tracker import point_times


#: Below this speed the vehicle counts as held at rest by the stop [m/s].
REST_SPEED_M_S = 0.3
#: The braking the stop plans by default [m/s^2].
DECEL_M_S2 = 4.0


@dataclass
class SafeStop:
    """sigma_m: stop while the predicted sigma exceeds this [m] (0: off). spread_m: stop while the
    plans' spread exceeds this [m] (0: off). decel_m_s2: the braking the stop plans [m/s^2].
    max_hold_s: once the stop has held the vehicle at rest this long, it lets go and the plan is
    driven until the uncertainty falls below the threshold again: a state the model stays unsure of
    from a standstill (a vehicle whose sigma runs high at rest) is no reason to wait for good [s]
    (0: no limit, the stop holds as long as the uncertainty does)."""

    sigma_m: float = 0.0
    spread_m: float = 0.0
    decel_m_s2: float = DECEL_M_S2
    max_hold_s: float = 0.0
    held_s: float = field(default=0.0, init=False)      # at rest under this stop so far [s]
    released: bool = field(default=False, init=False)   # let go after max_hold_s, until the doubt clears

    def __post_init__(self) -> None:
        for name, value in (("safe_stop_sigma_m", self.sigma_m), ("safe_stop_spread_m", self.spread_m),
                            ("safe_stop_max_hold_s", self.max_hold_s)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0 (0: off), got {value}")
        if not self.decel_m_s2 > 0:
            raise ValueError(f"the safe-stop's deceleration must be > 0 m/s^2, got {self.decel_m_s2}")

    def triggered(self, sigma: float | None, spread: float | None) -> bool:
        """Whether the uncertainty calls for a stop: a threshold that is on, exceeded by its reading (a
        reading of None, e.g. a model without uncertainty, never triggers)."""
        return bool((self.sigma_m and sigma is not None and sigma > self.sigma_m)
                    or (self.spread_m and spread is not None and spread > self.spread_m))

    def reset(self) -> None:
        """A new episode: no stop held."""
        self.held_s, self.released = 0.0, False

    def update(self, sigma: float | None, spread: float | None, speed_m_s: float, dt_s: float) -> bool:
        """Whether to stop at this control step (``dt_s`` long, at ``speed_m_s``): ``triggered``, unless
        this stop has held the vehicle at rest for ``max_hold_s`` already."""
        if not self.triggered(sigma, spread):
            self.reset()
            return False
        if self.released:
            return False
        if speed_m_s < REST_SPEED_M_S:
            self.held_s += dt_s
        if self.max_hold_s and self.held_s >= self.max_hold_s:
            self.released = True
            return False
        return True

    def speeds(self, speed_m_s: float, points: int) -> np.ndarray:
        """[points] speeds [m/s] at the plan's point times that brake from ``speed_m_s`` to rest."""
        return np.maximum(speed_m_s - self.decel_m_s2 * point_times(points), 0.0)
