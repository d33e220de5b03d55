"""The collector's final summary: episodes, frames, km, hours and expert successes, per weather."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

from vtg_gym.outcome import Outcome


def summarize(attrs: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Totals per weather and overall (key ``"all"``) from episode attributes."""
    rows: dict[str, dict[str, float]] = defaultdict(lambda: dict(episodes=0, frames=0, km=0.0, hours=0.0, successes=0))
    for a in attrs:
        for key in (a["weather"], "all"):
            r = rows[key]
            r["episodes"] += 1
            r["frames"] += int(a["steps"])
            r["km"] += float(a["distance_m"]) / 1000.0
            r["hours"] += float(a["duration_s"]) / 3600.0
            r["successes"] += int(a["outcome"] == Outcome.SUCCESS)
    return dict(rows)


def format_summary(rows: dict[str, dict[str, float]]) -> str:
    head = f"{'weather':<14} {'episodes':>8} {'frames':>9} {'km':>8} {'hours':>7} {'expert successes':>17}"
    lines = [head, "-" * len(head)]
    for key in sorted(k for k in rows if k != "all") + (["all"] if "all" in rows else []):
        r = rows[key]
        pct = 100.0 * r["successes"] / r["episodes"] if r["episodes"] else 0.0
        lines.append(f"{key:<14} {r['episodes']:>8d} {r['frames']:>9d} {r['km']:>8.2f} {r['hours']:>7.3f} "
                     f"{r['successes']:>7d} ({pct:5.1f}%)")
    return "\n".join(lines)
