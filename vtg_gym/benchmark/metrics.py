"""Per-task aggregates of benchmark episodes and the paper's Table IV layout."""

from __future__ import annotations

import math
from typing import Any

from vtg_gym.benchmark.tasks import GROUPS, TASKS
from vtg_gym.outcome import Outcome

COLLISION_KINDS = ("static", "vehicle", "pedestrian")


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a success rate (well-behaved at 0% and 100%, unlike the normal one)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def sign_test(better: int, worse: int) -> float:
    """Two-sided exact sign test (McNemar's exact test) of two agents driven on the same episodes.

    ``better`` and ``worse`` count the episodes that one agent succeeded on and the other failed, each
    way round; episodes both passed or both failed say nothing about which is better. Returns the
    probability, were both equally good, of a split at least this uneven (1.0 when none differ).
    """
    if better < 0 or worse < 0:
        raise ValueError(f"episode counts must be >= 0, got better={better}, worse={worse}")
    n = better + worse
    tail = sum(math.comb(n, k) for k in range(min(better, worse) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def aggregate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """``{"success_rate", "episodes", "ci95", "route_completion", "collisions", "timeouts", ...}`` of one task."""
    n = len(rows)
    wins = sum(1 for r in rows if r["outcome"] == Outcome.SUCCESS)
    lo, hi = wilson_interval(wins, n)
    return {
        "success_rate": wins / n if n else 0.0,
        "episodes": n,
        "successes": wins,
        "ci95": [lo, hi],
        "route_completion": sum(float(r["route_completion"]) for r in rows) / n if n else 0.0,
        "collisions": {k: sum(1 for r in rows if r["outcome"] == Outcome.COLLISION and r["collision"] == k)
                       for k in COLLISION_KINDS},
        "timeouts": sum(1 for r in rows if r["outcome"] == Outcome.TIMEOUT),
        "off_route": sum(1 for r in rows if r["outcome"] == Outcome.OFF_ROUTE),
        "mean_time_s": sum(float(r["time_s"]) for r in rows) / n if n else 0.0,
    }


def format_table(agent: str, results: dict[str, dict[str, Any]]) -> str:
    """Success rates [%] in the layout of the paper's Table IV, then a detail line per task."""
    cells = []
    for group in GROUPS:
        for traffic in ("Empty", "Dynamic"):
            name = next(n for n, t in TASKS.items() if t.group == group and n.endswith(traffic))
            r = results.get(name)
            cells.append(f"{100 * r['success_rate']:.1f}" if r else "-")
    w = 9
    lines = [
        f"{'':<14}" + "".join(f"{g:^{2 * w}}" for g in GROUPS),
        f"{'Traffic':<14}" + "".join(f"{t:>{w}}" for _ in GROUPS for t in ("Empty", "Dynamic")),
        f"{agent:<14}" + "".join(f"{c:>{w}}" for c in cells),
        "",
        f"{'task':<28}{'success %':>10}{'95% CI':>16}{'episodes':>9}{'route %':>9}{'static':>7}{'vehicle':>8}"
        f"{'ped.':>6}{'timeout':>8}{'off':>5}",
    ]
    for name, r in results.items():
        lo, hi = r["ci95"]
        c = r["collisions"]
        lines.append(f"{name:<28}{100 * r['success_rate']:>10.1f}{f'[{100 * lo:.1f}, {100 * hi:.1f}]':>16}"
                     f"{r['episodes']:>9d}{100 * r['route_completion']:>9.1f}{c['static']:>7d}{c['vehicle']:>8d}"
                     f"{c['pedestrian']:>6d}{r['timeouts']:>8d}{r.get('off_route', 0):>5d}")
    return "\n".join(lines)
