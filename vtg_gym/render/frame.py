"""A rendered camera frame before weather: colour, linear depth and what each pixel shows."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from vtg_gym.bullet import pybullet as p

from vtg_gym.render.ground import LOT, MARKING, ROAD, SIDEWALK  # noqa: F401  (re-exported classes)
from vtg_gym.sensors.camera import Lighting

#: Surface classes beyond the ground's (LOT, ROAD, SIDEWALK, MARKING = 0..3).
OBJECT, SKY = 4, 5


@dataclass
class Frame:
    """rgb: uint8 HxWx3; depth_m: float32 HxW along the optical axis (``far`` for the sky);
    surface: uint8 HxW class per pixel (LOT, ROAD, SIDEWALK, MARKING, OBJECT, SKY); body: int32 HxW, the
    PyBullet body drawn at each pixel (-1 for the sky and the cast ground), when rendered with bodies."""

    rgb: np.ndarray
    depth_m: np.ndarray
    surface: np.ndarray
    body: np.ndarray | None = None


@lru_cache(maxsize=32)
def ground_shade(lighting: Lighting) -> np.ndarray:
    """The factor (per RGB channel) by which TinyRenderer shades an upward-facing surface under
    ``lighting``, measured by rendering one such quad (so the cast ground matches the 3D geometry)."""
    c = p.connect(p.DIRECT)
    try:
        vs = p.createVisualShape(p.GEOM_BOX, halfExtents=[50, 50, 0.01], rgbaColor=[0.5, 0.5, 0.5, 1], physicsClientId=c)
        p.createMultiBody(0, -1, vs, basePosition=[0, 0, -0.01], physicsClientId=c)
        view = p.computeViewMatrix([0, 0, 5], [0, 0.001, 0], [0, 1, 0], physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(20, 1.0, 0.1, 20, physicsClientId=c)
        _, _, rgba, _, _ = p.getCameraImage(8, 8, view, proj, renderer=p.ER_TINY_RENDERER, shadow=0,
                                            flags=p.ER_NO_SEGMENTATION_MASK, lightDirection=list(lighting.direction),
                                            lightColor=list(lighting.color), lightAmbientCoeff=lighting.ambient,
                                            lightDiffuseCoeff=lighting.diffuse,
                                            lightSpecularCoeff=lighting.specular, physicsClientId=c)
        px = np.asarray(rgba, np.float32).reshape(8, 8, 4)[4, 4, :3]
    finally:
        p.disconnect(c)
    return px / (0.5 * 255.0)
