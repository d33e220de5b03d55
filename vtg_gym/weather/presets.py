"""The five weathers of the paper's CARLA study, as named presets.

A preset is made of render-time parameters (TinyRenderer's light) and image-space effects applied to
the rendered frame using its depth buffer (sky, distance fog, rain, colour grading), see
``vtg_gym.weather.effects``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vtg_gym.sensors.camera import Lighting

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class WeatherPreset:
    """A weather and time of day.

    lighting: the directional light (towards the sun) with ambient / diffuse / specular shares.
    sky_zenith, sky_horizon: sky colours (RGB 0..1) at the top of the image and at the horizon.
    fog_density: extinction per metre; pixel visibility is exp(-density * depth).
    fog_color: the colour distant objects fade to.
    rain: 0 (dry) to 1 (heavy): streaks on the lens and a darker, glossier road.
    wetness: 0..1, how much the road reflects (wet sheen) and darkens.
    grade_gain: per-channel multiplier of the final image (warm sunsets > 1 in red).
    grade_gamma: gamma applied after the gain (> 1 darkens mid-tones).
    """

    name: str
    description: str
    lighting: Lighting = field(default_factory=Lighting)
    sky_zenith: RGB = (0.35, 0.55, 0.85)
    sky_horizon: RGB = (0.75, 0.85, 0.95)
    fog_density: float = 0.0
    fog_color: RGB = (0.8, 0.8, 0.8)
    rain: float = 0.0
    wetness: float = 0.0
    grade_gain: RGB = (1.0, 1.0, 1.0)
    grade_gamma: float = 1.0


CLEAR_DAY = WeatherPreset(
    "clear_day", "Clear noon sky, high sun, crisp shadows of light.",
    lighting=Lighting(direction=(0.3, -0.4, 1.0), color=(1.0, 1.0, 0.97), ambient=0.55, diffuse=0.55, specular=0.05),
)
CLEAR_SUNSET = WeatherPreset(
    "clear_sunset", "Clear sky at sunset: a low, warm sun and an orange horizon.",
    lighting=Lighting(direction=(-1.0, 0.3, 0.25), color=(1.0, 0.72, 0.45), ambient=0.38, diffuse=0.6, specular=0.05),
    sky_zenith=(0.30, 0.32, 0.55), sky_horizon=(0.98, 0.60, 0.35),
    fog_density=0.002, fog_color=(0.85, 0.6, 0.45),
    grade_gain=(1.05, 0.86, 0.72), grade_gamma=1.15,
)
FOGGY_DAY = WeatherPreset(
    "foggy_day", "Daytime fog: the far field fades to grey within a few tens of metres.",
    lighting=Lighting(direction=(0.2, -0.2, 1.0), color=(0.95, 0.95, 0.95), ambient=0.65, diffuse=0.3, specular=0.0),
    sky_zenith=(0.72, 0.73, 0.75), sky_horizon=(0.78, 0.79, 0.80),
    fog_density=0.045, fog_color=(0.76, 0.77, 0.78),
)
RAINY_DAY = WeatherPreset(
    "rainy_day", "Overcast with heavy rain: a dark grey sky, a wet reflecting road, streaks on the lens.",
    lighting=Lighting(direction=(0.1, -0.3, 1.0), color=(0.85, 0.88, 0.92), ambient=0.5, diffuse=0.35, specular=0.2),
    sky_zenith=(0.42, 0.45, 0.50), sky_horizon=(0.58, 0.60, 0.64),
    fog_density=0.008, fog_color=(0.55, 0.57, 0.60),
    rain=0.8, wetness=0.8, grade_gain=(0.9, 0.93, 0.98), grade_gamma=1.1,
)
RAINY_SUNSET = WeatherPreset(
    "rainy_sunset", "Rain at sunset: low warm light under dark clouds, a wet road and lens streaks.",
    lighting=Lighting(direction=(-1.0, -0.4, 0.3), color=(0.95, 0.65, 0.45), ambient=0.35, diffuse=0.45, specular=0.2),
    sky_zenith=(0.25, 0.25, 0.35), sky_horizon=(0.75, 0.48, 0.35),
    fog_density=0.01, fog_color=(0.5, 0.42, 0.38),
    rain=0.7, wetness=0.9, grade_gain=(1.0, 0.82, 0.72), grade_gamma=1.25,
)

WEATHERS: dict[str, WeatherPreset] = {w.name: w for w in (CLEAR_DAY, CLEAR_SUNSET, FOGGY_DAY, RAINY_DAY, RAINY_SUNSET)}


def get_weather(name: str) -> WeatherPreset:
    if name not in WEATHERS:
        raise ValueError(f"unknown weather {name!r}; valid weathers are {list(WEATHERS)}")
    return WEATHERS[name]


def register_weather(preset: WeatherPreset) -> None:
    WEATHERS[preset.name] = preset
