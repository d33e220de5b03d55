"""Train / validation / test split by episode (never by frame), seeded, stratified by a group key.

Each split gets its share of every group (weather by default) as closely as whole episodes allow,
while the split sizes match the ratios overall (largest-remainder rounding). Validation and test get
at least one episode each when there are at least three. Same episodes, ratios and seed: same split.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SPLITS = ("train", "val", "test")
#: What evaluation can score: a split, or "all" (every episode of a held-out dataset no model trained on).
EVAL_SPLITS = (*SPLITS, "all")


def split_sizes(n: int, ratios: Sequence[float]) -> list[int]:
    """Whole-episode sizes of each split for ``n`` episodes (largest remainder; val/test >= 1 if n >= 3)."""
    r = np.asarray(ratios, dtype=float)
    if r.shape != (3,) or (r < 0).any() or r.sum() <= 0:
        raise ValueError(f"split ratios must be three non-negative numbers, got {tuple(ratios)}")
    ideal = n * r / r.sum()
    sizes = np.floor(ideal).astype(int)
    for i in np.argsort(-(ideal - sizes), kind="stable")[: n - sizes.sum()]:
        sizes[i] += 1
    if n >= 3:
        for i in (1, 2):
            if sizes[i] == 0 and r[i] > 0:
                sizes[i] += 1
                sizes[int(np.argmax(sizes))] -= 1
    return sizes.tolist()


def split_episodes(groups: Sequence[str], ratios: Sequence[float] = (0.7, 0.1, 0.2), seed: int = 0) -> dict[str, list[int]]:
    """Assign episode indices 0..len(groups)-1 to train/val/test. ``groups[i]`` is episode i's stratum."""
    n = len(groups)
    rng = np.random.default_rng(seed)
    target = split_sizes(n, ratios)
    names = sorted(set(groups))
    members = {g: [i for i in range(n) if groups[i] == g] for g in names}
    for g in names:
        rng.shuffle(members[g])
    # Quota of each (group, split) pair, rounded so rows sum to group sizes and columns to targets.
    r = np.asarray(target, dtype=float) / max(n, 1)
    ideal = np.array([[len(members[g]) * x for x in r] for g in names]).reshape(len(names), 3)
    quota = np.floor(ideal).astype(int)
    row_left = np.array([len(members[g]) for g in names]) - quota.sum(axis=1)
    col_left = np.asarray(target) - quota.sum(axis=0)
    order = np.argsort(-(ideal - quota).ravel(), kind="stable")
    for _ in range(2):  # first by largest remainder, then fill whatever is left
        for flat in order:
            gi, si = divmod(int(flat), 3)
            if row_left[gi] > 0 and col_left[si] > 0:
                quota[gi, si] += 1
                row_left[gi] -= 1
                col_left[si] -= 1
        order = np.arange(quota.size)
    out: dict[str, list[int]] = {s: [] for s in SPLITS}
    for gi, g in enumerate(names):
        start = 0
        for si, s in enumerate(SPLITS):
            out[s] += members[g][start:start + quota[gi, si]]
            start += quota[gi, si]
    return {s: sorted(v) for s, v in out.items()}
