"""The brake watch in the closed loop: one trunk pass a control step, the probability of "brake hard now".

    watch = BrakeWatch.load("runs/brake/best.pt")          # its threshold chosen on validation episodes
    watch.reset()                                           # at each episode's start
    p = watch.update(image, speed_m_s=8.0, command=2)       # camera uint8 [H,W,3], any size
    if watch.alarm(p, speed_m_s=8.0, dt_s=1 / 15): ...     # p above the threshold while moving

It keeps the last ``lag_steps + 1`` maps; before as many frames have been seen, the earliest stands in
for the missing ones. Below ``MIN_SPEED_M_S`` (the samples it was not trained on) it does not alarm
anew, but an alarm holds for ``hold_s`` after its probability last exceeded the threshold, so a vehicle
it brought to rest waits that long before the plan may drive on (rather than creeping forward the
moment it slows below the watch's speed range).
"""

from __future__ import annotations

import os
from collections import deque

import numpy as np
import torch

from agents.brake.checkpoint import load_brake_net
from agents.brake.labels import MIN_SPEED_M_S
from agents.brake.model import BrakeNet
from agents.data.frames import to_model_frames


class BrakeWatch:
    """A trained ``BrakeNet`` and its decision ``threshold`` (a probability in (0, 1))."""

    def __init__(self, net: BrakeNet, threshold: float, hold_s: float = 0.0):
        if not 0.0 < threshold < 1.0:
            raise ValueError(f"the brake watch's threshold is a probability in (0, 1), got {threshold}")
        if not hold_s >= 0.0:
            raise ValueError(f"the brake watch's hold must be >= 0 s, got {hold_s}")
        self.net, self.threshold, self.hold_s = net.eval(), float(threshold), float(hold_s)
        self.since_s = float("inf")  # since the probability last exceeded the threshold while moving [s]
        self.size = (net.config.input_height, net.config.input_width)
        self.maps: deque[torch.Tensor] = deque(maxlen=net.config.lag_steps + 1)
        self.last_p: float | None = None

    @classmethod
    def load(cls, checkpoint: str | os.PathLike, threshold: float = 0.0, hold_s: float = 0.0) -> "BrakeWatch":
        """The watch of ``checkpoint`` (``agents.brake.train``'s best.pt); ``threshold`` 0: its own."""
        net, own, _ = load_brake_net(checkpoint)
        return cls(net, threshold or own, hold_s)

    def reset(self) -> None:
        self.maps.clear()
        self.last_p = None
        self.since_s = float("inf")

    @torch.no_grad()
    def update(self, image: np.ndarray, speed_m_s: float, command: int) -> float:
        """The probability that the expert would brake hard now, from this step's camera image."""
        frame = to_model_frames(np.asarray(image)[None], *self.size)
        self.maps.append(self.net.maps(frame))
        logit = self.net.head(self.maps[-1], self.maps[0], torch.tensor([float(speed_m_s)]), torch.tensor([int(command)]))
        self.last_p = float(torch.sigmoid(logit)[0])
        return self.last_p

    def alarm(self, p: float, speed_m_s: float, dt_s: float) -> bool:
        """Whether to brake at this control step (``dt_s`` long): ``p`` above the threshold while moving
        at ``speed_m_s``, or such a step less than ``hold_s`` ago."""
        if speed_m_s >= MIN_SPEED_M_S and p > self.threshold:
            self.since_s = 0.0
            return True
        self.since_s += dt_s
        return self.since_s < self.hold_s
