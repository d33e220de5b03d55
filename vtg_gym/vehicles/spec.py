"""Vehicle specifications: the documented physical numbers behind each URDF in ``assets/vehicles``.

Both vehicles are derived from PyBullet's racecar: a chassis, two rear wheels driven by motors and
two front wheels on steering hinges. The motorcycle is physically four-wheeled with a narrow track
(as CARLA's motorcycles are simulated with four-wheel physics) and is drawn as a two-wheeler.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class CameraMount:
    """Front camera pose relative to the vehicle origin (centre of the wheelbase, on the ground)."""

    forward_m: float
    height_m: float
    pitch_deg: float  # negative looks down


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle's geometry, mass and actuation limits (SI units)."""

    name: str
    description: str
    style: str  # how it is drawn: "car" or "motorcycle"
    length_m: float
    width_m: float
    body_height_m: float
    wheelbase_m: float
    track_m: float
    wheel_radius_m: float
    wheel_width_m: float
    mass_kg: float
    max_steer_deg: float
    steer_rate_deg_s: float
    max_accel_m_s2: float
    max_brake_m_s2: float
    coast_decel_m_s2: float
    top_speed_kmh: float
    color: RGB
    camera: CameraMount

    @property
    def max_steer_rad(self) -> float:
        return math.radians(self.max_steer_deg)

    @property
    def turning_radius_m(self) -> float:
        """Radius of the rear-axle path at full lock, bicycle model: wheelbase / tan(max steer)."""
        return self.wheelbase_m / math.tan(self.max_steer_rad)

    @property
    def top_speed_m_s(self) -> float:
        return self.top_speed_kmh / 3.6

    @property
    def urdf_name(self) -> str:
        return f"{self.name}.urdf"


CAR = VehicleSpec(
    name="car",
    description="A mid-size sedan: the training vehicle.",
    style="car",
    length_m=4.5, width_m=1.8, body_height_m=1.45,
    wheelbase_m=2.8, track_m=1.55, wheel_radius_m=0.33, wheel_width_m=0.22,
    mass_kg=1400.0,
    max_steer_deg=30.0, steer_rate_deg_s=120.0,
    max_accel_m_s2=3.0, max_brake_m_s2=8.0, coast_decel_m_s2=0.4,
    top_speed_kmh=120.0,
    color=(0.12, 0.28, 0.62),
    camera=CameraMount(forward_m=1.9, height_m=1.4, pitch_deg=-8.0),
)

MOTORCYCLE = VehicleSpec(
    name="motorcycle",
    description="A motorcycle with its rider: smaller, lighter, quicker, with a wider steering range "
                "and a tighter turning circle than the car (the paper's new vehicle).",
    style="motorcycle",
    length_m=2.2, width_m=0.8, body_height_m=1.1,
    wheelbase_m=1.5, track_m=0.9, wheel_radius_m=0.31, wheel_width_m=0.14,
    mass_kg=260.0,
    max_steer_deg=40.0, steer_rate_deg_s=180.0,
    max_accel_m_s2=5.0, max_brake_m_s2=7.0, coast_decel_m_s2=0.5,
    top_speed_kmh=150.0,
    color=(0.70, 0.10, 0.10),
    camera=CameraMount(forward_m=0.35, height_m=1.35, pitch_deg=-8.0),
)

VEHICLES: dict[str, VehicleSpec] = {v.name: v for v in (CAR, MOTORCYCLE)}


def get_vehicle_spec(name: str) -> VehicleSpec:
    if name not in VEHICLES:
        raise ValueError(f"unknown vehicle {name!r}; valid vehicles are {sorted(VEHICLES)}")
    return VEHICLES[name]


def register_vehicle(spec: VehicleSpec, *, overwrite: bool = False) -> None:
    """Add a vehicle (its URDF must exist in assets/vehicles, written by ``python -m vtg_gym.tools.write_urdfs``).
    Registering a taken name raises ValueError unless ``overwrite=True``."""
    if spec.name in VEHICLES and not overwrite and VEHICLES[spec.name] != spec:
        raise ValueError(f"vehicle {spec.name!r} is already registered; pass overwrite=True to replace it")
    VEHICLES[spec.name] = spec
