"""An agent factory for tests of checkpoint selection: the "checkpoint" file names how it drives."""

from pathlib import Path

import numpy as np

from vtg_gym.expert import ExpertAgent


class SteerLeft:
    """Full throttle, full left lock: off its route within seconds."""

    needs_camera = False

    def reset(self, env):
        pass

    def act(self, obs, info):
        return np.array([1.0, 1.0, 0.0], np.float32)


def from_file(checkpoint: str):
    """``checkpoint`` is a text file holding ``expert`` or ``steer_left``."""
    kind = Path(checkpoint).read_text().strip()
    return {"expert": ExpertAgent, "steer_left": SteerLeft}[kind]()


class LookAndSteerLeft(SteerLeft):
    """SteerLeft that asks for the camera (so a recorded video shows it beside the chase view) and
    checks it gets one."""

    needs_camera = True

    def act(self, obs, info):
        assert obs["image"].ndim == 3
        return super().act(obs, info)


def look_and_steer_left():
    return LookAndSteerLeft()
