"""The episode camera as a pinhole model, from the episode attrs (``attrs["camera"]``).

Intrinsics: square pixels, focal length from the horizontal field of view, principal point at the
image centre (continuous pixel coordinates: pixel column i spans [i, i+1)). Extrinsics: the camera
sits ``mount_forward_m`` ahead of the vehicle's reference point and ``mount_height_m`` above the
ground, pitched by ``pitch_deg`` (negative looks down), no roll or yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Camera:
    height: int
    width: int
    fov_deg: float
    mount_forward_m: float = 0.0
    mount_height_m: float = 1.5
    pitch_deg: float = 0.0

    @classmethod
    def from_attrs(cls, attrs: dict[str, Any]) -> Camera:
        """From an episode's attrs (or its ``camera`` dict). Mount values missing from the attrs come
        from the vehicle's spec in ``vtg_gym.vehicles`` when ``attrs["vehicle"]`` names one (its
        origin is the centre of the wheelbase, on the ground), else the defaults above."""
        cam = attrs.get("camera", attrs)
        missing = [k for k in ("height", "width", "fov_deg") if k not in cam]
        if missing:
            raise ValueError(f"camera attrs lack {missing}: got {sorted(cam)}")
        mount = _vehicle_mount(attrs.get("vehicle"))
        mount.update({k: float(cam[k]) for k in ("mount_forward_m", "mount_height_m", "pitch_deg") if k in cam})
        return cls(int(cam["height"]), int(cam["width"]), float(cam["fov_deg"]), **mount)

    @property
    def focal_px(self) -> float:
        return (self.width / 2) / math.tan(math.radians(self.fov_deg) / 2)

    def intrinsics(self) -> np.ndarray:
        """3x3 camera matrix K."""
        f = self.focal_px
        return np.array([[f, 0, self.width / 2], [0, f, self.height / 2], [0, 0, 1.0]])

    def project(self, right: np.ndarray, forward: np.ndarray, up: np.ndarray | float = 0.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Body-frame points (x right, y forward, z up above the ground [m]) -> pixel u, v and whether
        each is in front of the camera."""
        r = np.asarray(right, dtype=np.float64)
        f = np.asarray(forward, dtype=np.float64) - self.mount_forward_m
        z = np.broadcast_to(np.asarray(up, dtype=np.float64), r.shape) - self.mount_height_m
        th = math.radians(self.pitch_deg)
        depth = f * math.cos(th) + z * math.sin(th)
        down = f * math.sin(th) - z * math.cos(th)
        front = depth > 0.1
        safe = np.where(front, depth, 1.0)
        k = self.intrinsics()
        return k[0, 0] * r / safe + k[0, 2], k[1, 1] * down / safe + k[1, 2], front


def _vehicle_mount(vehicle: Any) -> dict[str, float]:
    if not isinstance(vehicle, str):
        return {}
    try:
        from vtg_gym.vehicles.spec import VEHICLES
    except ImportError:
        return {}
    spec = VEHICLES.get(vehicle)
    if spec is None:
        return {}
    m = spec.camera
    return {"mount_forward_m": float(m.forward_m), "mount_height_m": float(m.height_m), "pitch_deg": float(m.pitch_deg)}
