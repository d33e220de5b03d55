"""The interface between the world and the other road users, and the empty traffic."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from vtg_gym.collision import CollisionClass


@dataclass(frozen=True)
class Obstacle:
    """Another road user as the (privileged) expert sees it: pose and footprint in the world frame."""

    kind: CollisionClass  # VEHICLE or PEDESTRIAN
    position: tuple[float, float]  # centre [m]
    yaw: float  # heading [rad]
    velocity: tuple[float, float]  # [m/s]
    length: float  # along yaw [m]
    width: float  # [m]
    #: Where its centre will drive next, as (x, y) points along its lane plan from its centre [m], up to
    #: where it must stop (a junction connector it holds no grant for, a crossing in use) or its look-ahead;
    #: () when unknown (pedestrians, scripted traffic): then only its velocity tells where it goes.
    path: tuple[tuple[float, float], ...] = ()


class Traffic(Protocol):
    """Other road users. ``body_classes`` maps each PyBullet body it owns to its collision class."""

    body_classes: dict[int, CollisionClass]

    def set_ego_vehicle(self, spec) -> None:
        """Learn the ego's ``VehicleSpec`` (called once by the world, before any reset), e.g. to keep
        gaps to its real footprint."""

    def set_camera(self, camera) -> None:
        """Learn the ego's front ``CameraConfig`` (called once by the world, before any reset), e.g. to
        hide from the renderer only the road users outside its field of view."""

    def reset(self, rng: np.random.Generator, ego_xy: np.ndarray, ego_yaw: float, ego_path: np.ndarray) -> None:
        """Respawn everyone for a new episode; nothing inside the ego or on ``ego_path`` (its first 2 s)."""

    def tick(self, dt: float, ego_xy: np.ndarray, ego_yaw: float, ego_speed: float) -> None:
        """Advance everyone by ``dt`` seconds (called once per control step, before physics)."""

    def obstacles(self) -> list[Obstacle]:
        """Everyone's current pose, velocity and footprint."""

    def close(self) -> None:
        """Remove everything from the client."""


class EmptyTraffic:
    """No other road users."""

    def __init__(self, client: int, town, density: float = 0.0):
        self.body_classes: dict[int, CollisionClass] = {}

    def set_ego_vehicle(self, spec) -> None:
        pass

    def set_camera(self, camera) -> None:
        pass

    def reset(self, rng, ego_xy, ego_yaw, ego_path) -> None:
        pass

    def tick(self, dt, ego_xy, ego_yaw, ego_speed) -> None:
        pass

    def obstacles(self) -> list[Obstacle]:
        return []

    def close(self) -> None:
        pass
