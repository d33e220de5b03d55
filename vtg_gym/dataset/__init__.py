"""Recorded driving episodes: ``load(path)`` a dataset, ``write_episode`` one atomically.

See ``vtg_gym.dataset.schema`` for every field and its unit.
"""

from vtg_gym.dataset.schema import EPISODE_ATTRS, OUTCOMES, STEP_FIELDS, Field
from vtg_gym.dataset.store import (
    Dataset,
    DatasetError,
    Episode,
    create,
    episode_ids,
    episode_path,
    load,
    write_episode,
)

__all__ = [
    "EPISODE_ATTRS", "OUTCOMES", "STEP_FIELDS", "Field", "Dataset", "DatasetError", "Episode",
    "create", "episode_ids", "episode_path", "load", "write_episode",
]
