"""Weather: five named presets (``presets``) and the image-space effects that turn a rendered frame into
the observation under one of them (``effects.WeatherRenderer``): sky, wet road, fog from depth, sun,
rain on the lens and a colour grade. ``stats`` measures images; ``vtg_gym.tools.weather_contact_sheet`` pictures them all.
"""

from vtg_gym.weather.effects import WeatherRenderer
from vtg_gym.weather.presets import WEATHERS, WeatherPreset, get_weather, register_weather

__all__ = ["WEATHERS", "WeatherPreset", "WeatherRenderer", "get_weather", "register_weather"]
