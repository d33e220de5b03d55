"""The five weathers of the paper's CARLA study, as named, documented presets.

A preset is made of

* a render-time part: TinyRenderer's directional light (``lighting``: direction towards the sun, its
  colour and the ambient / diffuse / specular shares), free to change per episode;
* image-space effects applied to every rendered frame by ``vtg_gym.weather.effects.WeatherRenderer``,
  using the frame's depth buffer and surface classes: the sky (``sky``), a wet road (``wet``),
  distance fog (``fog``), rain on the lens (``rain``) and a colour grade (``grade``).

Image-space lengths are fractions of the image height, so a preset looks the same at 88 x 200 as at
the contact sheet's size. Colours are linear-ish RGB in 0..1 (255 = 1).

| name | light | sky | fog (visibility) | road | lens | grade |
|---|---|---|---|---|---|---|
| ``clear_day`` | high white sun | blue gradient | light haze (~2 km) | dry | clean | neutral |
| ``clear_sunset`` | low orange sun | dusk blue to orange, horizon glow | warm haze (~800 m) | dry | clean | warm, darker |
| ``foggy_day`` | soft, flat | uniform grey | dense (~80 m) | dry | clean | desaturated, lifted |
| ``rainy_day`` | overcast | dark grey | rain haze (~300 m) | wet, reflecting | streaks, droplets | cool, desaturated |
| ``rainy_sunset`` | low warm sun under cloud | dark, orange horizon | rain haze (~250 m) | wet, reflecting | streaks, droplets | warm, dark |

Register your own with :func:`register_weather` (the env looks names up in :data:`WEATHERS`); the
benchmark's tasks keep :data:`PAPER_WEATHERS`, the five above.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vtg_gym.sensors.camera import Lighting

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Sky:
    """The colour of pixels that see no geometry within the camera's far plane.

    zenith: RGB at ``zenith_height`` above the horizon and higher.
    horizon: RGB at the horizon.
    zenith_height: height above the horizon, as a fraction of the image height, where the sky reaches
        ``zenith`` (the gradient eases in between; the horizon row is measured from the depth buffer).
    horizon_glow: RGB added in a band just above the horizon (sunset afterglow); 0 = none.
    horizon_glow_height: 1/e height of that band, as a fraction of the image height.
    sun_color: RGB of the sun disc; its glow uses the same hue. Drawn only when the renderer knows the
        camera pose (``WeatherRenderer.apply(frame, pose)``) and the sun is in view.
    sun_radius_deg: angular radius of the sun disc [deg] (the real sun: 0.27; drawn larger to stay
        visible at 88 x 200).
    sun_glow: peak brightness added by the glow around the sun (0..1 of full scale).
    sun_glow_deg: angular 1/e radius of that glow [deg].
    """

    zenith: RGB = (0.30, 0.52, 0.86)
    horizon: RGB = (0.72, 0.84, 0.96)
    zenith_height: float = 0.45
    horizon_glow: RGB = (0.0, 0.0, 0.0)
    horizon_glow_height: float = 0.08
    sun_color: RGB = (0.0, 0.0, 0.0)
    sun_radius_deg: float = 1.2
    sun_glow: float = 0.0
    sun_glow_deg: float = 9.0


@dataclass(frozen=True)
class Fog:
    """Distance fog from the depth buffer (the sky counts as ``far_m`` away).

    density_per_m: extinction coefficient [1/m]; a point at depth d keeps exp(-density * (d - start))
        of its own colour. Meteorological visibility (5 % contrast) is about 3 / density.
    start_m: clear air up to this depth [m].
    color: RGB the far field fades to (the sky light scattered by the fog).
    """

    density_per_m: float = 0.0
    start_m: float = 0.0
    color: RGB = (0.8, 0.8, 0.8)


@dataclass(frozen=True)
class WetRoad:
    """A wet road: darker, and reflecting the scene and the sky mirrored about the horizon.

    wetness: 0 (dry) to 1 (soaked); scales everything below. 0 disables the effect.
    darken: share of its own colour a soaked road loses (wet asphalt is darker).
    reflectivity: strength of the mirror reflection at grazing angles (at the horizon).
    min_reflection: strength of the reflection looking steeply down (near the car).
    grazing_falloff: the reflection fades from ``reflectivity`` to ``min_reflection`` with this 1/e
        distance below the horizon, as a fraction of the image height (Fresnel-like).
    smear: vertical smear of the reflection (a rough wet surface), fraction of the image height.
    sidewalk: wetness of sidewalks relative to the road (lots and grass do not reflect).
    sun_glare: peak brightness of the sun's glare streak on the wet road, relative to the sun colour
        (drawn when the sun is in view, i.e. when the renderer knows the camera pose).
    sun_glare_width: 1/e half-width of that streak, fraction of the image height.
    sun_glare_length: 1/e half-length of that streak around the sun's mirror image, fraction of the
        image height.
    """

    wetness: float = 0.0
    darken: float = 0.45
    reflectivity: float = 0.65
    min_reflection: float = 0.08
    grazing_falloff: float = 0.16
    smear: float = 0.03
    sidewalk: float = 0.5
    sun_glare: float = 0.9
    sun_glare_width: float = 0.035
    sun_glare_length: float = 0.3


@dataclass(frozen=True)
class Rain:
    """Rain seen by the camera: falling streaks and droplets on the lens. Their placement is drawn once
    per episode from the renderer's seed; the streaks fall by ``fall_per_frame`` each frame.

    streaks: number of rain streaks in view (0 = none).
    streak_length: (min, max) streak length, fraction of the image height.
    streak_width: streak width, fraction of the image height (at least one pixel is drawn).
    streak_angle_deg: slant of the streaks from vertical [deg]; positive leans to the right (wind).
    streak_opacity: (min, max) opacity of a streak at its brightest.
    streak_color: RGB of the streaks (lit water).
    fall_per_frame: downward motion of the streak layer per observation, fraction of the image height.
    droplets: number of water droplets on the lens (0 = none).
    droplet_radius: (min, max) droplet radius, fraction of the image height.
    droplet_opacity: how much of a droplet shows the refracted view instead of the scene behind it.
    droplet_magnification: a droplet shows the scene around it, inverted and magnified by this factor.
    """

    streaks: int = 0
    streak_length: tuple[float, float] = (0.10, 0.22)
    streak_width: float = 0.012
    streak_angle_deg: float = 10.0
    streak_opacity: tuple[float, float] = (0.12, 0.35)
    streak_color: RGB = (0.82, 0.84, 0.88)
    fall_per_frame: float = 0.37
    droplets: int = 0
    droplet_radius: tuple[float, float] = (0.025, 0.065)
    droplet_opacity: float = 0.85
    droplet_magnification: float = 2.0


@dataclass(frozen=True)
class Grade:
    """The final colour grade (a camera's response), applied last.

    Applied in this order: vignette, lift, saturation, gain, tone (see ``vtg_gym.weather.grade``).

    vignette: share of brightness lost in the image corners (0 = none).
    lift: RGB (0..1) the blacks are raised to: out = lift + (1 - lift) in; hazy, milky shadows.
    saturation: 1 keeps colours, 0 is grey, > 1 is more vivid.
    gain: per-channel multiplier (warm sunsets: red > 1, blue < 1).
    tone: mid-tone curve out = x (1 - tone + tone x) on 0..1, within -1..1; > 0 darkens the mid-tones
        and deepens shadows like a gamma > 1 (0.13 is about gamma 1.1), < 0 brightens them.
    """

    vignette: float = 0.0
    lift: RGB = (0.0, 0.0, 0.0)
    saturation: float = 1.0
    gain: RGB = (1.0, 1.0, 1.0)
    tone: float = 0.0


@dataclass(frozen=True)
class WeatherPreset:
    """A weather and time of day: the light for TinyRenderer and the image-space effects.

    name: the preset's name (what ``DriveConfig.weather`` and ``info["weather"]`` use).
    description: one sentence on what it looks like.
    lighting: TinyRenderer's directional light; ``direction`` points towards the sun (world frame,
        z up): a low sun has a small z.
    sky, fog, wet, rain, grade: see their classes.
    """

    name: str
    description: str
    lighting: Lighting = field(default_factory=Lighting)
    sky: Sky = field(default_factory=Sky)
    fog: Fog = field(default_factory=Fog)
    wet: WetRoad = field(default_factory=WetRoad)
    rain: Rain = field(default_factory=Rain)
    grade: Grade = field(default_factory=Grade)


CLEAR_DAY = WeatherPreset(
    "clear_day", "Clear noon: a high white sun, a blue sky and crisp, saturated colours.",
    lighting=Lighting(direction=(0.3, -0.4, 1.0), color=(1.0, 1.0, 0.97), ambient=0.55, diffuse=0.55, specular=0.05),
    sky=Sky(zenith=(0.28, 0.50, 0.86), horizon=(0.70, 0.82, 0.95)),
    fog=Fog(density_per_m=0.0015, start_m=20.0, color=(0.72, 0.80, 0.90)),
)

CLEAR_SUNSET = WeatherPreset(
    "clear_sunset", "Clear sky at sunset: a low orange sun, a dusk-blue sky glowing orange at the horizon, "
                    "long warm light on the facades and darker, warm shadows.",
    lighting=Lighting(direction=(-1.0, 0.35, 0.2), color=(1.0, 0.62, 0.32), ambient=0.42, diffuse=0.8, specular=0.08),
    sky=Sky(zenith=(0.20, 0.24, 0.46), horizon=(0.96, 0.56, 0.30), zenith_height=0.50,
            horizon_glow=(0.35, 0.14, 0.02), horizon_glow_height=0.07,
            sun_color=(1.0, 0.85, 0.55), sun_radius_deg=1.6, sun_glow=0.55, sun_glow_deg=10.0),
    fog=Fog(density_per_m=0.004, start_m=15.0, color=(0.80, 0.50, 0.32)),
    grade=Grade(saturation=1.1, gain=(1.08, 0.86, 0.68), tone=0.07, vignette=0.25),
)

FOGGY_DAY = WeatherPreset(
    "foggy_day", "Thick daytime fog: flat soft light; the far field fades to pale grey within a few tens of "
                 "metres and the sky is a uniform grey.",
    lighting=Lighting(direction=(0.2, -0.2, 1.0), color=(0.95, 0.95, 0.95), ambient=0.68, diffuse=0.3, specular=0.0),
    sky=Sky(zenith=(0.76, 0.77, 0.79), horizon=(0.80, 0.81, 0.82)),
    fog=Fog(density_per_m=0.04, start_m=3.0, color=(0.76, 0.77, 0.79)),
    grade=Grade(saturation=0.7, lift=(0.04, 0.04, 0.045)),
)

RAINY_DAY = WeatherPreset(
    "rainy_day", "Overcast with heavy rain: a dark grey sky, a dark wet road mirroring the scene, rain "
                 "streaks and droplets on the lens, cool desaturated colours.",
    lighting=Lighting(direction=(0.1, -0.3, 1.0), color=(0.85, 0.88, 0.92), ambient=0.52, diffuse=0.32, specular=0.25),
    sky=Sky(zenith=(0.36, 0.39, 0.44), horizon=(0.60, 0.62, 0.66), zenith_height=0.6),
    fog=Fog(density_per_m=0.010, start_m=5.0, color=(0.55, 0.57, 0.61)),
    wet=WetRoad(wetness=0.9),
    rain=Rain(streaks=120, droplets=22),
    grade=Grade(saturation=0.72, gain=(0.92, 0.96, 1.02), tone=0.1, vignette=0.15),
)

RAINY_SUNSET = WeatherPreset(
    "rainy_sunset", "Rain at sunset: a low warm sun under dark clouds, an orange band at the horizon mirrored "
                    "in the wet road, rain streaks and droplets on the lens, dark warm tones.",
    lighting=Lighting(direction=(-1.0, -0.45, 0.25), color=(0.95, 0.58, 0.35),
                      ambient=0.42, diffuse=0.6, specular=0.25),
    sky=Sky(zenith=(0.17, 0.17, 0.24), horizon=(0.78, 0.45, 0.28), zenith_height=0.45,
            horizon_glow=(0.25, 0.09, 0.02), horizon_glow_height=0.05,
            sun_color=(0.80, 0.52, 0.32), sun_radius_deg=2.5, sun_glow=0.45, sun_glow_deg=9.0),
    fog=Fog(density_per_m=0.012, start_m=5.0, color=(0.46, 0.34, 0.28)),
    wet=WetRoad(wetness=1.0),
    rain=Rain(streaks=100, droplets=20, streak_color=(0.88, 0.76, 0.62)),
    grade=Grade(saturation=0.95, gain=(1.05, 0.84, 0.68), tone=0.13, vignette=0.3),
)

#: Presets by name, in the paper's order; ``register_weather`` adds to it.
WEATHERS: dict[str, WeatherPreset] = {w.name: w for w in (CLEAR_DAY, CLEAR_SUNSET, FOGGY_DAY, RAINY_DAY, RAINY_SUNSET)}
#: The paper's five weathers, fixed: the benchmark's tasks drive in these whatever is registered.
PAPER_WEATHERS: tuple[str, ...] = tuple(WEATHERS)


def get_weather(name: str) -> WeatherPreset:
    """The preset called ``name``; an unknown name is an error that lists the valid ones."""
    if name not in WEATHERS:
        raise ValueError(f"unknown weather {name!r}; valid weathers are {list(WEATHERS)}")
    return WEATHERS[name]


def register_weather(preset: WeatherPreset) -> None:
    """Add (or replace) a preset so that envs accept its name (a user's own envs and collections; the
    benchmark's tasks keep ``PAPER_WEATHERS``). The paper's five cannot be replaced."""
    if preset.name in PAPER_WEATHERS:
        raise ValueError(f"{preset.name!r} is one of the paper's weathers {list(PAPER_WEATHERS)}, which the "
                         "benchmark fixes; register your preset under another name")
    WEATHERS[preset.name] = preset
