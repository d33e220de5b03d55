"""The traffic kinds an env can be built with, by name (``DriveConfig.traffic``).

``TRAFFIC_KINDS`` is the one table; ``register_traffic`` adds a kind of one's own (a class taking
``(client, town, density)`` that follows the ``Traffic`` protocol of ``vtg_gym.traffic.base``), for
example a test's scripted traffic.
"""

from __future__ import annotations

from vtg_gym.traffic.base import EmptyTraffic
from vtg_gym.traffic.dynamic import DynamicTraffic

#: Traffic kinds by name: ``empty`` (no other road users) and ``dynamic`` (vehicles and pedestrians).
TRAFFIC_KINDS: dict[str, type] = {"empty": EmptyTraffic, "dynamic": DynamicTraffic}


def register_traffic(name: str, cls: type, *, overwrite: bool = False) -> None:
    """Make ``DriveConfig(traffic=name)`` build ``cls(client, town, density)``.
    Registering a taken name raises ValueError unless ``overwrite=True``."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"traffic name must be a non-empty string, got {name!r}")
    if name in TRAFFIC_KINDS and not overwrite and TRAFFIC_KINDS[name] is not cls:
        raise ValueError(f"traffic {name!r} is already registered (as {TRAFFIC_KINDS[name].__name__}); "
                         f"pass overwrite=True to replace it")
    TRAFFIC_KINDS[name] = cls


def make_traffic(name: str, client: int, town, density: float):
    """The traffic of kind ``name`` in PyBullet client ``client`` on ``town`` at ``density``."""
    if name not in TRAFFIC_KINDS:
        raise ValueError(f"unknown traffic {name!r}; valid choices are {sorted(TRAFFIC_KINDS)}")
    return TRAFFIC_KINDS[name](client, town, density)
