"""Town specifications: the road network and the look of a town, loaded from ``assets/towns/*.json``.

A town is a set of junction nodes joined by straight two-lane roads (one lane each way, right-hand
traffic). Everything else (road surface, kerbs, sidewalks, buildings, roadside props) is derived from
the spec and a seed by ``vtg_gym.town.layout`` and ``vtg_gym.town.scenery``, deterministically.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache

from vtg_gym.assets_path import ASSETS_DIR, asset
from vtg_gym.strict import check_keys, from_dict

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class TownStyle:
    """Appearance and roadside furniture of a town. Colours are RGB in 0..1; lengths in metres."""

    road_color: RGB = (0.23, 0.23, 0.25)
    marking_color: RGB = (0.92, 0.92, 0.88)
    edge_line_color: RGB = (0.92, 0.92, 0.88)
    sidewalk_color: RGB = (0.62, 0.60, 0.56)
    kerb_color: RGB = (0.75, 0.74, 0.70)
    lot_color: RGB = (0.33, 0.50, 0.25)
    building_colors: tuple[RGB, ...] = ((0.70, 0.45, 0.35), (0.80, 0.76, 0.62), (0.55, 0.55, 0.60))
    roof_color: RGB = (0.30, 0.25, 0.25)
    building_height_m: tuple[float, float] = (6.0, 18.0)
    building_width_m: tuple[float, float] = (10.0, 22.0)
    building_setback_m: float = 2.0
    lamp_spacing_m: float = 30.0
    lamp_color: RGB = (0.25, 0.27, 0.30)
    pole_spacing_m: float = 45.0
    pole_color: RGB = (0.50, 0.40, 0.30)
    tree_spacing_m: float = 18.0
    tree_trunk_color: RGB = (0.35, 0.25, 0.15)
    tree_crown_colors: tuple[RGB, ...] = ((0.18, 0.42, 0.16), (0.25, 0.48, 0.18))
    fence_probability: float = 0.35
    fence_color: RGB = (0.55, 0.55, 0.58)


@dataclass(frozen=True)
class TownSpec:
    """The road network of a town. Node positions in metres (x east, y north)."""

    name: str
    description: str
    nodes: dict[str, tuple[float, float]]
    roads: tuple[tuple[str, str], ...]
    lane_width_m: float = 3.5
    sidewalk_width_m: float = 3.0
    kerb_height_m: float = 0.15
    junction_half_size_m: float = 10.0
    style: TownStyle = field(default_factory=TownStyle)

    def __post_init__(self) -> None:
        for u, v in self.roads:
            for n in (u, v):
                if n not in self.nodes:
                    raise ValueError(f"town {self.name}: road {u}-{v} names unknown node {n!r}; nodes are {sorted(self.nodes)}")
            if u == v:
                raise ValueError(f"town {self.name}: road {u}-{v} is a loop")
        degree = {n: 0 for n in self.nodes}
        for u, v in self.roads:
            degree[u] += 1
            degree[v] += 1
        bad = sorted(n for n, d in degree.items() if d < 2)
        if bad:
            raise ValueError(f"town {self.name}: nodes {bad} have fewer than 2 roads (dead ends are not supported)")

    @property
    def road_width_m(self) -> float:
        return 2.0 * self.lane_width_m


def available_towns() -> list[str]:
    """Names of the towns shipped in ``assets/towns``."""
    return sorted(p.stem for p in (ASSETS_DIR / "towns").glob("*.json"))


@lru_cache(maxsize=None)
def load_town_spec(name: str) -> TownSpec:
    """Load a town spec by name (e.g. ``"Town01"``); unknown names list the valid ones."""
    towns = available_towns()
    if name not in towns:
        raise ValueError(f"unknown town {name!r}; valid towns are {towns}")
    data = json.loads(asset("towns", f"{name}.json").read_text())
    check_keys(TownSpec, data, f"town spec {name}")
    style = from_dict(TownStyle, _tuples(data.pop("style", {})), f"town spec {name}.style")
    nodes = {k: (float(x), float(y)) for k, (x, y) in data.pop("nodes").items()}
    roads = tuple((u, v) for u, v in data.pop("roads"))
    return TownSpec(nodes=nodes, roads=roads, style=style, **data)


def _tuples(d: dict) -> dict:
    """JSON lists -> tuples, recursively, so specs are hashable and immutable."""
    def conv(v):
        return tuple(conv(x) for x in v) if isinstance(v, list) else v
    return {k: conv(v) for k, v in d.items()}
