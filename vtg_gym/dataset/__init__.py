"""Recorded driving episodes: ``load(path)`` a dataset, ``write_episode`` one atomically.

See ``vtg_gym.dataset.schema`` for every field and its unit.
"""

from vtg_gym.dataset.schema import EPISODE_ATTRS, FINAL_FIELDS, OPTIONAL_STEP_FIELDS, OUTCOMES, STEP_FIELDS, Field
from vtg_gym.dataset.store import (
    Dataset,
    DatasetError,
    Episode,
    create,
    episode_ids,
    episode_path,
    load,
    read_attrs,
    read_meta,
    remove_stale_temporaries,
    write_episode,
)

__all__ = [
    "EPISODE_ATTRS", "OUTCOMES", "STEP_FIELDS", "OPTIONAL_STEP_FIELDS", "Field", "Dataset", "DatasetError", "Episode",
    "FINAL_FIELDS", "create", "episode_ids", "episode_path", "load", "read_attrs", "read_meta",
    "remove_stale_temporaries", "write_episode",
]
