"""Which samples are the expert's stops: the vehicle moves and the trajectory label comes to rest.

One definition for training (``python -m agents.train --stop-oversample``) and for the open-loop
study of stops (``python -m experiments.stop_response``), so the samples a model is trained harder
on are the ones the study counts.
"""

from __future__ import annotations

import numpy as np

MOVING_SPEED_M_S = 3.0
"""A sample counts as moving when its current speed is above this [m/s]."""
STOP_SPEED_M_S = 1.5
"""A trajectory stops when its speed at the last point (3 s ahead) is below this [m/s]."""


def stop_samples(current_speed: np.ndarray, label_end_speed: np.ndarray,
                 moving_speed: float = MOVING_SPEED_M_S, stop_speed: float = STOP_SPEED_M_S) -> np.ndarray:
    """[N] bool: moving (``current_speed`` [N] above ``moving_speed``) and the label's speed 3 s ahead
    (``label_end_speed`` [N]) below ``stop_speed``, both in m/s."""
    return (np.asarray(current_speed) > moving_speed) & (np.asarray(label_end_speed) < stop_speed)
