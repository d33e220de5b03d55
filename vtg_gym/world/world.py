"""The physical world of one env: a PyBullet client holding a town, the ego vehicle, other road
users and the front camera. It knows nothing of routes, rewards or agents."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vtg_gym.bullet import pybullet as p

from vtg_gym.render.frame import OBJECT, SKY, Frame, ground_shade
from vtg_gym.render.ground import GroundCaster, ground_map
from vtg_gym.render.labels import semantic_labels
from vtg_gym.sensors.camera import Camera, CameraConfig, Lighting, mount_pose
from vtg_gym.town import Town
from vtg_gym.traffic.kinds import make_traffic
from vtg_gym.vehicles.spec import VehicleSpec
from vtg_gym.vehicles.vehicle import Vehicle, VehicleState
from vtg_gym.weather.effects import WeatherRenderer
from vtg_gym.collision import CollisionClass
from vtg_gym.world.static_scene import StaticScene

GRAVITY = 9.81


@dataclass(frozen=True)
class Contact:
    """The most severe contact of the ego vehicle during a control step."""

    kind: CollisionClass
    body: int  # PyBullet body id of the other party (-1 for none)


class World:
    def __init__(self, town: Town, vehicle: VehicleSpec, camera: CameraConfig, physics_hz: int, traffic: str,
                 traffic_density: float):
        self.client = p.connect(p.DIRECT)
        c = self.client
        p.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        p.setTimeStep(1.0 / physics_hz, physicsClientId=c)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
        self.physics_hz = physics_hz
        self.town = town
        self.scene = StaticScene(c, town)
        self.ego = Vehicle(c, vehicle, np.zeros(2), 0.0)
        self.camera = Camera(c, camera)
        self.ground = GroundCaster(ground_map(town), camera.height, camera.width, camera.fov_deg, camera.far_m)
        self.traffic = make_traffic(traffic, c, town, traffic_density)
        self.traffic.set_ego_vehicle(vehicle)
        self.traffic.set_camera(camera)
        self._static = self.scene.static_bodies

    def reset(self, rng: np.random.Generator, xy: np.ndarray, yaw: float, ego_path: np.ndarray) -> None:
        self.ego.reset(xy, yaw)
        self.traffic.reset(rng, xy, yaw, ego_path)
        p.stepSimulation(physicsClientId=self.client)  # settle contacts

    def step(self, steer: float, throttle: float, brake: float, dt: float) -> Contact:
        """Apply a control for ``dt`` seconds: traffic moves, then physics substeps at ``physics_hz``."""
        state = self.ego.state()
        self.traffic.tick(dt, state.position[:2], state.yaw, state.speed)
        self.ego.apply_control(steer, throttle, brake, dt)
        worst = Contact(CollisionClass.NONE, -1)
        n = max(1, int(round(dt * self.physics_hz)))
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)
            contact = self._ego_contact()
            if contact.kind > worst.kind:
                worst = contact
        return worst

    def _ego_contact(self) -> Contact:
        worst = Contact(CollisionClass.NONE, -1)
        classes = self.traffic.body_classes
        for cp in p.getContactPoints(bodyA=self.ego.body, physicsClientId=self.client):
            other = cp[2]
            if other in self._static:
                kind = CollisionClass.STATIC
            else:
                kind = classes.get(other, CollisionClass.NONE)
            if kind > worst.kind:
                worst = Contact(kind, other)
        return worst

    def ego_state(self) -> VehicleState:
        return self.ego.state()

    def render(self, weather: WeatherRenderer) -> np.ndarray:
        """The front camera image of the ego vehicle under ``weather`` (uint8 HxWx3)."""
        state = self.ego.state()
        pose = mount_pose(state.position, state.rotation, self.ego.spec.camera)
        return weather.apply(self.render_frame(self.camera, self.ground, pose, weather.preset.lighting), pose)

    def render_labelled(self, weather: WeatherRenderer) -> tuple[np.ndarray, np.ndarray]:
        """The front camera image (as ``render``) and its per-pixel semantic classes (uint8 HxW,
        ``vtg_gym.render.labels.SEMANTIC_CLASSES``): the same frame, so both show the same instant."""
        state = self.ego.state()
        pose = mount_pose(state.position, state.rotation, self.ego.spec.camera)
        frame = self.render_frame(self.camera, self.ground, pose, weather.preset.lighting, bodies=True)
        labels = semantic_labels(frame, self.traffic.body_classes)
        return weather.apply(frame, pose), labels

    def render_frame(self, camera: Camera, ground: GroundCaster, pose, lighting: Lighting,
                     bodies: bool = False) -> Frame:
        """Render 3D geometry with TinyRenderer, then cast the ground into the pixels left empty; with
        ``bodies`` the frame also holds the PyBullet body drawn at each pixel."""
        cfg = camera.config
        self.scene.update_visibility(pose.eye[:2], pose.yaw, np.radians(cfg.fov_deg) / 2 + 0.35, cfg.far_m)
        rgb, depth, body = camera.render(pose, lighting, bodies)
        empty = depth >= cfg.far_m * 0.999
        surface = np.where(empty, SKY, OBJECT).astype(np.uint8)
        idx, ground_rgb, ground_depth, cls = ground.cast(pose.eye, pose.forward, pose.up, empty, ground_shade(lighting))
        rgb.reshape(-1, 3)[idx] = ground_rgb
        depth.reshape(-1)[idx] = ground_depth
        surface.reshape(-1)[idx] = cls
        if body is not None:
            body.reshape(-1)[idx] = -1
        return Frame(rgb, depth, surface, body)

    def close(self) -> None:
        if self.client is not None:
            self.traffic.close()
            p.disconnect(physicsClientId=self.client)
            self.client = None
