"""The hazard watch in the closed loop: brake while a road user stands in the plan's path, too near.

Each control step the network labels the camera image; the lowest cell of each column of a watched
class (``classes``) above ``threshold`` is a foot on the road (``agents.hazard.ground``). A foot in the
corridor of the plan's path (``corridor.path_coordinates``: off the path by less than half the
vehicle's width plus ``lateral_margin_m``) and nearer to the vehicle's front than it needs to stop
``gap_m`` short at ``decel_m_s2`` after ``reaction_s`` is a hazard; ``confirm_steps`` steps in a row with
one raise the alarm, which holds ``hold_s`` after the last; one that has held the vehicle at rest for
``max_hold_s`` lets go until the hazard clears:

    watch = HazardWatch.load(HazardWatchOptions())   # the released network; checkpoint="runs/hazard/best.pt"
    watch.reset(episode)                          # the vehicle's size and camera (EpisodeDescription)
    if watch.update(image, plan[:, :2], speed_m_s=8.0, dt_s=1 / 15): ...   # brake

The watch knows the vehicle only as the tracker does: its public spec (width, length, camera mount).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from agents.data.frames import to_model_frames
from agents.hazard.checkpoint import load_hazard_net
from agents.hazard.corridor import path_coordinates, stopping_reach_m
from agents.hazard.ground import ground_grid
from agents.hazard.model import CLASSES, HazardNet
from agents.release import released


@dataclass
class HazardWatchOptions:
    """How the hazard watch decides (``TrajectoryAgent(hazard={...})`` takes these keys)."""

    checkpoint: str = ""
    """The hazard network (``python -m agents.hazard.train``'s best.pt; '' = the released one,
    ``agents/checkpoints/hazard_net.pt``)."""
    classes: tuple[str, ...] = ("pedestrian", "vehicle")
    """The road users it brakes for: ``pedestrian``, ``vehicle`` or both (a small walker far off is
    often taken for a vehicle, so both by default)."""
    threshold: float = 0.5
    """A cell shows a watched class when its probability exceeds this."""
    lateral_margin_m: float = 0.5
    """The corridor's half width beyond half the vehicle's width [m]."""
    reaction_s: float = 0.3
    """The reach: the distance covered in this time [s] ..."""
    decel_m_s2: float = 6.0
    """... plus the braking distance at this deceleration [m/s^2] ..."""
    gap_m: float = 3.0
    """... plus this gap [m], ahead of the vehicle's front."""
    min_height_m: float = 0.5
    """A find must rise at least this high above its foot [m] (its rows of cells against the rows a thing
    so tall spans at its distance): a flat false find on the road, a kerb's edge, is not a road user."""
    confirm_steps: int = 2
    """Control steps in a row with a hazard before the alarm."""
    hold_s: float = 0.5
    """The alarm holds this long after the last step with a hazard [s]."""
    max_hold_s: float = 5.0
    """Once the alarm has held the vehicle at rest this long [s], the watch lets go until a step without
    a hazard (0: never). A walker crossing in front clears a lane in about 3 s and does not start
    across while the ego is near (``vtg_gym.traffic.config.CrossingSafety.ego_near_m``), so what still
    stands there after a long stop is a false find, or someone waiting for the ego to go."""

    def __post_init__(self) -> None:
        self.classes = tuple(self.classes)
        bad = [c for c in self.classes if c not in CLASSES[1:]]
        if bad or not self.classes:
            raise ValueError(f"hazard classes {list(self.classes)}: choose among {list(CLASSES[1:])}")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"threshold is a probability in (0, 1), got {self.threshold}")
        for name in ("lateral_margin_m", "reaction_s", "gap_m", "hold_s", "max_hold_s", "min_height_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not self.decel_m_s2 > 0.0:
            raise ValueError(f"decel_m_s2 must be > 0, got {self.decel_m_s2}")
        if self.confirm_steps < 1:
            raise ValueError(f"confirm_steps must be >= 1, got {self.confirm_steps}")


#: Below this speed the vehicle counts as at rest for ``max_hold_s`` [m/s].
AT_REST_M_S = 0.5


class HazardWatch:
    """A trained ``HazardNet`` and the rule that turns its labels into an alarm (``HazardWatchOptions``).
    After ``update``: ``last_distance_m`` (the nearest foot in the corridor, ahead of the front [m], or
    None), ``last_hazard`` (whether that foot is within the reach), ``last_alarm`` and ``released`` (let
    go after ``max_hold_s`` at rest, until a step without a hazard)."""

    def __init__(self, net: HazardNet, options: HazardWatchOptions):
        self.net, self.options = net.eval(), options
        self.class_ids = [CLASSES.index(c) for c in options.classes]
        self.size = (net.config.input_height, net.config.input_width)
        self.grid = None
        self.reset_state()

    @classmethod
    def load(cls, options: HazardWatchOptions) -> "HazardWatch":
        net, _ = load_hazard_net(options.checkpoint or released("hazard_net"))
        return cls(net, options)

    def reset(self, episode) -> None:
        """Start an episode of ``episode``'s vehicle and camera (a ``vtg_gym.agent.EpisodeDescription``)."""
        self.grid = ground_grid(self.net.config.grid, episode.camera, episode.vehicle.camera)
        self.half_width_m = episode.vehicle.width_m / 2
        self.front_m = episode.vehicle.length_m / 2
        self.reset_state()

    def reset_state(self) -> None:
        self.streak, self.since_s, self.held_s, self.released = 0, float("inf"), 0.0, False
        self.last_distance_m: float | None = None
        self.last_hazard = self.last_alarm = False

    @torch.no_grad()
    def feet(self, image: np.ndarray) -> np.ndarray:
        """Ground points [M,2] (right, forward [m]) of the lowest watched cell of each column's runs of
        cells, those runs at least ``min_height_m`` tall."""
        p = self.net.probabilities(to_model_frames(np.asarray(image)[None], *self.size))[0]
        mask = (p[self.class_ids] > self.options.threshold).any(0).numpy()
        run = np.zeros(mask.shape, np.int32)  # rows of the run of watched cells ending at each cell
        run[0] = mask[0]
        for i in range(1, len(mask)):
            run[i] = (run[i - 1] + 1) * mask[i]
        bottom = mask & ~np.vstack([mask[1:], np.zeros((1, mask.shape[1]), bool)])  # the cell below is clear
        with np.errstate(invalid="ignore"):
            tall = run >= np.floor(self.grid.rows_spanned(self.options.min_height_m))
        keep = bottom & tall & np.isfinite(self.grid.forward_m)
        return np.stack([self.grid.right_m[keep], self.grid.forward_m[keep]], axis=1)

    def update(self, image: np.ndarray, path_xy: np.ndarray, speed_m_s: float, dt_s: float) -> bool:
        """Whether to brake at this control step (``dt_s`` long), from the camera ``image`` (uint8
        [H,W,3]) and the plan's path ``path_xy`` [P,2] (x right, y forward [m] from the origin)."""
        if self.grid is None:
            raise RuntimeError("call reset(episode) before update()")
        o = self.options
        along, offset = path_coordinates(self.feet(image), path_xy)
        ahead = along[offset <= self.half_width_m + o.lateral_margin_m] - self.front_m
        self.last_distance_m = float(ahead.min()) if len(ahead) else None
        reach = stopping_reach_m(speed_m_s, o.reaction_s, o.decel_m_s2, o.gap_m)
        self.last_hazard = self.last_distance_m is not None and self.last_distance_m <= reach
        self.streak = self.streak + 1 if self.last_hazard else 0
        if not self.last_hazard:
            self.released = False
        if self.streak >= o.confirm_steps and not self.released:
            self.since_s = 0.0
        else:
            self.since_s += dt_s
        self.last_alarm = self.since_s < o.hold_s or self.since_s == 0.0
        self.held_s = self.held_s + dt_s if self.last_alarm and speed_m_s < AT_REST_M_S else 0.0
        if o.max_hold_s and self.held_s >= o.max_hold_s:
            self.released, self.held_s, self.since_s, self.last_alarm = True, 0.0, float("inf"), False
        return self.last_alarm
