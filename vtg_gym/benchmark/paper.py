"""The paper's Table IV and its layout: the reference rows, the column order, and the success grid as
markdown (used by ``experiments.table4``, ``experiments.rl_table`` and the HTML report)."""

from __future__ import annotations

from typing import Any

from vtg_gym.benchmark.tasks import GROUPS, TASKS

#: Paper Table IV, success % over 60 episodes per task (CARLA, AddNoise).
PAPER_TABLE4 = {
    "VTGNet": (93.3, 75.0, 43.3, 40.0, 35.0, 33.3),
    "CILRS++": (95.0, 86.7, 15.0, 13.3, 23.3, 25.0),
    "CILRS": (1.7, 3.3, 8.3, 3.3, 10.0, 3.3),
}
#: Table IV's column order: (group, traffic) -> task name.
COLUMNS = [next(n for n, t in TASKS.items() if t.group == g and n.endswith(tr)) for g in GROUPS
           for tr in ("Empty", "Dynamic")]
SHORT = {"TrainingConditions": "Train", "NewVehicle": "NewVeh", "NewVehicleTown": "NewVeh&Town"}


def column_title(task: str) -> str:
    base, traffic = task.rsplit("-", 1)
    return f"{SHORT.get(base, base)} {traffic}"


def cell(r: dict | None) -> str:
    """``"93.3 [84, 98]"``: success % and its 95% interval, ``-`` when the task was not run."""
    if r is None:
        return "-"
    lo, hi = r["ci95"]
    return f"{100 * r['success_rate']:.1f} [{100 * lo:.0f}, {100 * hi:.0f}]"


def grid_markdown(results: dict[str, dict[str, Any]], paper: bool = True) -> list[str]:
    """Lines of the Table IV grid: one row per agent (``{agent: results.json}``), then the paper's."""
    head = "| agent | " + " | ".join(column_title(t) for t in COLUMNS) + " |"
    lines = [head, "|---" * (len(COLUMNS) + 1) + "|"]
    for agent, res in results.items():
        lines.append(f"| {agent} | " + " | ".join(cell(res.get(t)) for t in COLUMNS) + " |")
    if paper:
        for name, row in PAPER_TABLE4.items():
            lines.append(f"| *{name} (paper, CARLA)* | " + " | ".join(f"*{v:.1f}*" for v in row) + " |")
    return lines
