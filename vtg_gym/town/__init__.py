"""Towns: specs (``assets/towns``), their ground layout and road graph, and their scenery."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from vtg_gym.town.layout import TownLayout, build_layout
from vtg_gym.town.scenery import Prop, place_scenery
from vtg_gym.town.spec import TownSpec, available_towns, load_town_spec


@dataclass(frozen=True, eq=False)
class Town:
    """Everything about a town that does not depend on PyBullet: spec, layout, road graph, props.
    (Compared and hashed by identity: ``load_town`` returns one object per name and seed.)"""

    spec: TownSpec
    layout: TownLayout
    props: tuple[Prop, ...]
    scenery_seed: int

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def graph(self):
        return self.layout.graph


@lru_cache(maxsize=8)
def load_town(name: str, scenery_seed: int = 0) -> Town:
    """Build a town from its spec; the same name and seed always give the same town."""
    spec = load_town_spec(name)
    layout = build_layout(spec)
    return Town(spec, layout, tuple(place_scenery(layout, scenery_seed)), scenery_seed)


__all__ = ["Town", "TownLayout", "TownSpec", "Prop", "available_towns", "load_town", "load_town_spec"]
