"""``traffic="dynamic"``: vehicles and pedestrians that move by themselves (the ``Traffic`` protocol).

Per control step (``tick``, before the physics substeps) pedestrians move first (``Crowd``), then the
vehicles (``VehicleFleet``) against the new pedestrian state and the ego vehicle's pose and speed,
then the PyBullet bodies are synced (``AgentBodies``). Everything random flows from the generator
given to ``reset``; nothing else is random.

Spawning happens only in ``reset``: agents start anywhere in the town except within
``SpawnRules.ego_clearance_m`` of the ego, on the ego's first 2 s of path, or overlapping another
agent (and, with ``SpawnRules.out_of_view``, only outside the camera's view). During an episode
nobody spawns, despawns or jumps: vehicles drive on forever through the (closed) road graph,
pedestrians walk closed loops round the blocks, so nothing ever appears or vanishes in view of the
camera.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from vtg_gym.town import Town
from vtg_gym.traffic import obb
from vtg_gym.traffic.base import Obstacle
from vtg_gym.traffic.bodies import PARK_XY, AgentBodies
from vtg_gym.traffic.config import DynamicTrafficConfig, PedestrianBehaviour
from vtg_gym.traffic.junctions import connector_geometry
from vtg_gym.traffic.network import LaneNetwork
from vtg_gym.traffic.obb import vehicle_footprint
from vtg_gym.traffic.pedestrians import Crowd
from vtg_gym.traffic.sidewalks import SidewalkNetwork
from vtg_gym.traffic.vehicles import VehicleFleet
from vtg_gym.collision import CollisionClass

EGO_LANE_MAX_OFFSET_M = 2.5
PATH_LENGTH_M = 40.0  # how far ahead a vehicle's ``Obstacle.path`` reaches [m]
PATH_STEP_M = 1.0  # spacing of its points [m]



@lru_cache(maxsize=8)
def _town_parts(town: Town, turn_lateral_accel_m_s2: float,
                pedestrian: PedestrianBehaviour) -> tuple[LaneNetwork, object, SidewalkNetwork]:
    """The per-town precomputation (lanes, junction conflicts, sidewalks), shared by envs in a process."""
    net = LaneNetwork(town, turn_lateral_accel_m_s2)
    return net, connector_geometry(town), SidewalkNetwork(town, pedestrian, net.lane_s)


def road_km(town: Town) -> float:
    return sum(r.length for r in town.layout.roads) / 1000.0


class DynamicTraffic:
    """Vehicles and pedestrians for one PyBullet client; ``density`` 0..1 (see ``traffic.config``)."""

    def __init__(self, client: int, town: Town, density: float = 0.5, config: DynamicTrafficConfig | None = None):
        self.cfg = cfg = config or DynamicTrafficConfig()
        self.client = client
        self.town = town
        self.density = density
        n_veh, n_ped = cfg.counts(density, road_km(town))
        self.net, geo, self.walks = _town_parts(town, cfg.vehicle.turn_lateral_accel_m_s2, cfg.pedestrian)
        self.bodies = AgentBodies(client, n_veh, n_ped, seed=town.scenery_seed)
        looks = self.bodies.looks
        self.fleet = VehicleFleet(self.net, geo, cfg.vehicle, np.array([lk.length for lk in looks[:n_veh]]),
                                  np.array([lk.width for lk in looks[:n_veh]]))
        self.crowd = Crowd(self.walks, self.net, cfg.pedestrian, cfg.safety, n_ped, density)
        self.n_vehicles, self.n_pedestrians = n_veh, n_ped
        self.body_classes: dict[int, CollisionClass] = {}
        for k, body in enumerate(self.bodies.ids):
            self.body_classes[body] = CollisionClass.VEHICLE if k < n_veh else CollisionClass.PEDESTRIAN
        self._radius = np.array([3.0] * n_veh + [1.0] * n_ped)
        self._ego = obb.Footprints.empty()
        self.ego_length_m, self.ego_width_m = cfg.ego_length_m, cfg.ego_width_m
        self.view_half_angle_rad = cfg.view_half_angle_rad

    def set_ego_vehicle(self, spec) -> None:
        """Keep the gaps to the ego's own footprint (``vehicle_footprint(spec)``) rather than the
        generic ``DynamicTrafficConfig.ego_length_m`` x ``ego_width_m``; the world calls this once."""
        self.ego_length_m, self.ego_width_m = vehicle_footprint(spec)

    def set_camera(self, camera) -> None:
        """Hide only what the ego's camera cannot see: the view wedge's half angle becomes the camera's
        horizontal half field of view plus ``view_margin_rad``, never less than ``view_half_angle_rad``
        (which also covers the chase camera); the world calls this once."""
        self.view_half_angle_rad = max(self.cfg.view_half_angle_rad,
                                       math.radians(camera.fov_deg) / 2 + self.cfg.view_margin_rad)

    # -- Traffic protocol ----------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, ego_xy: np.ndarray, ego_yaw: float, ego_path: np.ndarray) -> None:
        seeds = rng.integers(2**63, size=2)
        self.bodies.park()
        ego = self._ego_footprint(ego_xy, ego_yaw, 0.0)
        allowed = None
        if self.cfg.spawn.out_of_view:
            def allowed(xy, r) -> bool:
                return not self._in_view(np.asarray(xy)[None], np.array([r]), ego_xy, ego_yaw)[0]
        self.fleet.reset(np.random.default_rng(seeds[0]), ego, ego_path, self.cfg.spawn, allowed)
        self.crowd.reset(np.random.default_rng(seeds[1]), np.asarray(ego_xy, dtype=float)[:2], self.cfg.spawn, allowed)
        self._sync(ego_xy, ego_yaw)

    def tick(self, dt: float, ego_xy: np.ndarray, ego_yaw: float, ego_speed: float) -> None:
        ego = self._ego_footprint(ego_xy, ego_yaw, ego_speed)
        self.crowd.step(dt, self.fleet, ego, float(ego_speed), lambda: self._ego_lane(ego_xy, ego_yaw))
        self.fleet.step(dt, ego, self.crowd.on_road(), self.crowd.crossings_in_use())
        self._sync(ego_xy, ego_yaw)

    def obstacles(self) -> list[Obstacle]:
        out = []
        f = self.fleet
        paths = f.paths(PATH_LENGTH_M, PATH_STEP_M)
        for k, i in enumerate(np.flatnonzero(f.active)):
            c, s = np.cos(f.yaw[i]), np.sin(f.yaw[i])
            out.append(Obstacle(CollisionClass.VEHICLE, (float(f.xy[i, 0]), float(f.xy[i, 1])), float(f.yaw[i]),
                                (float(c * f.v[i]), float(s * f.v[i])), float(f.length[i]), float(f.width[i]),
                                tuple(map(tuple, paths[k].tolist()))))
        w = self.crowd
        for i in np.flatnonzero(w.active):
            out.append(Obstacle(CollisionClass.PEDESTRIAN, (float(w.xy[i, 0]), float(w.xy[i, 1])), float(w.yaw[i]),
                                (float(w.velocity[i, 0]), float(w.velocity[i, 1])), 0.30, 0.50))
        return out

    def close(self) -> None:
        self.bodies.remove()
        self.body_classes = {}

    # -- helpers -------------------------------------------------------------------------------------
    def _ego_footprint(self, xy, yaw: float, speed: float) -> obb.Footprints:
        xy = np.asarray(xy, dtype=float)[:2]
        v = np.array([np.cos(yaw), np.sin(yaw)]) * speed
        self._ego = obb.Footprints(xy, yaw, self.ego_length_m / 2, self.ego_width_m / 2, v)
        return self._ego

    def _ego_lane(self, xy, yaw: float) -> tuple[int, float] | None:
        """The lane (road lane or connector) the ego is driving on, as (lane, s), or None."""
        where = self.net.locate(xy, yaw, EGO_LANE_MAX_OFFSET_M)
        if where is not None:
            return where
        lane, idx, dist = self.town.graph.nearest(np.asarray(xy, dtype=float)[:2], yaw, max_heading_error=0.6)
        if dist > EGO_LANE_MAX_OFFSET_M:
            return None
        return lane, float(self.net.lanes[lane].s[idx])

    def _sync(self, ego_xy, ego_yaw: float) -> None:
        f, w = self.fleet, self.crowd
        xy = np.concatenate([np.where(f.active[:, None], f.xy, PARK_XY), np.where(w.active[:, None], w.xy, PARK_XY)])
        yaw = np.concatenate([f.yaw, w.yaw])
        active = np.concatenate([f.active, w.active])
        if len(xy) == 0:
            return
        ego_xy = np.asarray(ego_xy, dtype=float)[:2]
        show = self._in_view(xy, self._radius, ego_xy, ego_yaw)
        near = np.linalg.norm(xy - ego_xy, axis=1) < self.cfg.sync_radius_m
        self.bodies.sync(xy, yaw, show & active, near & active)

    def _in_view(self, xy: np.ndarray, radius: np.ndarray, ego_xy, ego_yaw: float) -> np.ndarray:
        """Which discs the renderer must draw: those touching the view wedge of the ego's cameras."""
        cfg = self.cfg
        ego_xy = np.asarray(ego_xy, dtype=float)[:2]
        eye = ego_xy - np.array([np.cos(ego_yaw), np.sin(ego_yaw)]) * cfg.view_back_m
        return in_wedge(xy, radius, eye, float(ego_yaw), self.view_half_angle_rad, cfg.view_far_m + cfg.view_back_m)


def in_wedge(xy: np.ndarray, radius: np.ndarray, eye: np.ndarray, yaw: float, half_angle: float,
             far: float) -> np.ndarray:
    """Which discs (centre xy, radius) touch the view wedge with apex ``eye``, heading ``yaw``, half
    angle ``half_angle`` and the far plane ``far`` ahead of the apex."""
    rel = xy - eye
    dist = np.hypot(rel[:, 0], rel[:, 1])
    ang = np.abs((np.arctan2(rel[:, 1], rel[:, 0]) - yaw + np.pi) % (2 * np.pi) - np.pi)
    outside = ang - half_angle
    beside = dist * np.sin(np.clip(outside, 0.0, np.pi / 2))  # distance to the nearer edge of the wedge
    edge = np.where(outside <= 0, 0.0, np.where(outside < np.pi / 2, beside, dist))
    depth = rel[:, 0] * np.cos(yaw) + rel[:, 1] * np.sin(yaw)  # along the view axis: the far plane is flat
    return (depth < far + radius) & (edge < radius)
