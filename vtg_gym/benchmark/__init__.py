"""``python -m vtg_gym.benchmark``: the AddNoise closed-loop benchmark (paper section V-A2, Table IV).

Six tasks (``vtg_gym.benchmark.tasks``): the training car in Town01, the new motorcycle in Town01, the
motorcycle in the new Town02, each with empty and dynamic traffic; 60 goal-directed episodes per task,
12 per weather. ``AddNoise`` perturbs the agent's steering every 5 s for 0.2-1.0 s.

**Success**: the goal is reached (within ``goal_tolerance_m`` = 2 m) before the time limit, with no
collision (and without leaving the route by more than 15 m). **Time limit**: route length at 15 km/h
plus 20 s (``DriveConfig.time_limit_s``). CARLA's benchmarks set the time budget as the time to drive
the optimal route at a low reference speed (10 km/h in the CoRL 2017 benchmark), which an agent that
keeps to its lane and does not stall always meets. We keep the env's 15 km/h because the routes here
are 200-500 m (CARLA's are up to 1.5 km), so the fixed 20 s matter more: they cover pulling away
from rest and a stop for a crossing pedestrian, while a stalled or wandering agent still times out.

Agents come from the registry of ``vtg_gym.agent`` (``--agent expert`` or ``--agent pkg.module:factory``).
The same ``--seed`` gives the same routes, traffic and noise to every agent. Outputs: ``results.json``
(``{task: {"success_rate", "episodes", "ci95", "route_completion", "collisions", "timeouts", ...}}``),
``episodes.csv`` and the table in the paper's layout. Reruns skip finished episodes.
"""

from vtg_gym.benchmark.metrics import aggregate, format_table, wilson_interval
from vtg_gym.benchmark.tasks import TASKS, Task, task_episodes

__all__ = ["TASKS", "Task", "aggregate", "format_table", "task_episodes", "wilson_interval", "main"]


def main(argv=None) -> int:
    from vtg_gym.benchmark.cli import main as _main

    return _main(argv)
