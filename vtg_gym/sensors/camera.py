"""The front RGB camera: a pinhole camera rigidly mounted on the vehicle, rendered headless with
PyBullet's TinyRenderer. It returns the raw RGB image and the linear depth in metres (the weather
effects need it for fog and for the sky)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from vtg_gym.bullet import pybullet as p

from vtg_gym.vehicles.spec import CameraMount


@dataclass(frozen=True)
class CameraConfig:
    """Front camera image and optics.

    height, width: image size in pixels (CIL used 88 x 200).
    fov_deg: horizontal field of view in degrees.
    near_m, far_m: clipping distances in metres; nothing farther than ``far_m`` is drawn.
    """

    height: int = 88
    width: int = 200
    fov_deg: float = 90.0
    near_m: float = 0.2
    far_m: float = 150.0

    def __post_init__(self) -> None:
        for name in ("height", "width"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f"camera {name} must be a whole number of pixels, got {value!r}")
        if not (8 <= self.height <= 1024 and 8 <= self.width <= 1024):
            raise ValueError(f"camera resolution must be within 8..1024 pixels per side, got {self.height}x{self.width}")
        if not 10.0 <= self.fov_deg <= 150.0:
            raise ValueError(f"camera fov_deg must be within 10..150 degrees, got {self.fov_deg}")
        if not 0 < self.near_m < self.far_m < math.inf:
            raise ValueError(f"camera clipping needs 0 < near_m < far_m (finite), got {self.near_m}, {self.far_m}")

    @property
    def vertical_fov_deg(self) -> float:
        return math.degrees(2 * math.atan(math.tan(math.radians(self.fov_deg) / 2) * self.height / self.width))

    def intrinsics(self) -> np.ndarray:
        """The 3x3 pinhole matrix K (pixels): u = fx X/Z + cx, v = fy Y/Z + cy, camera x right, y down."""
        fx = (self.width / 2) / math.tan(math.radians(self.fov_deg) / 2)
        return np.array([[fx, 0.0, self.width / 2], [0.0, fx, self.height / 2], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Lighting:
    """TinyRenderer's directional light: ``direction`` points towards the light."""

    direction: tuple[float, float, float] = (0.4, -0.5, 1.0)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: float = 0.55
    diffuse: float = 0.5
    specular: float = 0.05


@dataclass(frozen=True)
class CameraPose:
    eye: np.ndarray
    forward: np.ndarray
    up: np.ndarray

    @property
    def yaw(self) -> float:
        return math.atan2(self.forward[1], self.forward[0])


def mount_pose(origin: np.ndarray, rotation: np.ndarray, mount: CameraMount) -> CameraPose:
    """World pose of a camera mounted at ``mount`` on a body at ``origin`` with rotation matrix ``rotation``."""
    pitch = math.radians(mount.pitch_deg)
    eye = origin + rotation @ np.array([mount.forward_m, 0.0, mount.height_m])
    forward = rotation @ np.array([math.cos(pitch), 0.0, math.sin(pitch)])
    up = rotation @ np.array([-math.sin(pitch), 0.0, math.cos(pitch)])
    return CameraPose(eye, forward, up)


class Camera:
    def __init__(self, client: int, config: CameraConfig):
        self.client = client
        self.config = config
        self._proj = p.computeProjectionMatrixFOV(config.vertical_fov_deg, config.width / config.height,
                                                  config.near_m, config.far_m)

    def render(self, pose: CameraPose, lighting: Lighting,
               bodies: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Render (rgb uint8 HxWx3, depth float32 HxW in metres, ``far_m`` where nothing was drawn; body
        int32 HxW: the PyBullet body drawn at each pixel, -1 for none, only with ``bodies``, else None)."""
        c = self.config
        view = p.computeViewMatrix(pose.eye.tolist(), (pose.eye + pose.forward).tolist(), pose.up.tolist())
        _, _, rgba, depth, seg = p.getCameraImage(
            c.width, c.height, view, self._proj, renderer=p.ER_TINY_RENDERER, shadow=0,
            flags=0 if bodies else p.ER_NO_SEGMENTATION_MASK, lightDirection=list(lighting.direction),
            lightColor=list(lighting.color), lightAmbientCoeff=lighting.ambient,
            lightDiffuseCoeff=lighting.diffuse, lightSpecularCoeff=lighting.specular,
            physicsClientId=self.client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(c.height, c.width, 4)[:, :, :3]
        d = np.asarray(depth, dtype=np.float32).reshape(c.height, c.width)
        # TinyRenderer does not clip triangles at the near plane: a large static mesh triangle that
        # reaches behind the camera (a kerb beside a motorcycle) can leave NaN depth and black pixels.
        # Those pixels count as nothing drawn; the ground caster or the sky then fills them.
        d[~np.isfinite(d)] = 1.0
        depth_m = c.far_m * c.near_m / (c.far_m - (c.far_m - c.near_m) * d)
        body = np.asarray(seg, dtype=np.int32).reshape(c.height, c.width) if bodies else None
        return np.ascontiguousarray(rgb), depth_m, body
