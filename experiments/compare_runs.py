"""Compare benchmark runs episode by episode: which agent is better, and is the difference noise?

    python -m experiments.compare_runs --run released=experiments/results/table4/vtgnet \
        new=RUNS/table4/vtgnet [more=DIR ...] [--out comparison.md]

Two runs of the same benchmark seed drive the same episodes (the same route, weather, vehicle and
noise), so their success rates differ only by what the agents do. Each run is compared with the first
one given (the reference), task by task and over all tasks: the episodes it succeeded on that the
reference failed ("better"), the other way round ("worse"), and the two-sided exact sign test's p of
that split (``vtg_gym.benchmark.metrics.sign_test``). At 60 episodes per task a cell's 95% interval is
about +-12 points, so two rows several points apart are often a split like 34 to 31 (p = 0.80).

A run is any directory with the ``episodes.csv`` the benchmark writes: a run directory of
``python -m vtg_gym.benchmark`` or ``experiments.table4``'s ``RUNS/<agent>``, or a committed results
directory such as ``experiments/results/table4/vtgnet``. Episodes are matched by (task, index) and
must have the same episode seed and weather (town, vehicle, traffic) in both runs: runs of different
benchmark seeds are refused, and so are runs of a different ``--episodes-per-task``, which spreads a
task's episodes over the weathers differently (episode 4 of a 20-episode task drives in the second
weather, of a 60-episode task in the first). Where
one run has episodes the other lacks (an unfinished run, other tasks), only those both drove are
compared, and the output says how many each has.
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass
from pathlib import Path

from vtg_gym.benchmark.metrics import sign_test

#: The comparison row over every task both runs drove.
ALL = "all"
#: The ``episodes.csv`` columns besides the seed that make an episode: paired episodes must agree on each.
CONDITIONS = ("weather", "town", "vehicle", "traffic")


#: The columns of a benchmark's ``episodes.csv`` that pairing reads.
EPISODE_COLUMNS = ("task", "index", "success")


def episode_rows(run: Path) -> dict[tuple[str, str], dict[str, str]]:
    """(task, episode index) -> that episode's row of the run's ``episodes.csv``."""
    path = run / "episodes.csv"
    if not path.is_file():
        raise ValueError(f"{run} holds no episodes.csv: give a benchmark run or results directory")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in EPISODE_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path} is not a benchmark's episodes.csv: it lacks the column(s) {missing} "
                             f"(has {reader.fieldnames or 'no header'})")
        rows = {(row["task"], row["index"]): row for row in reader}
    if not rows:
        raise ValueError(f"{path} holds no episodes")
    return rows


def succeeded(row: dict[str, str]) -> bool:
    """Whether the episode of an ``episodes.csv`` row reached the goal."""
    return row["success"] == "True"


def episode_successes(run: Path) -> dict[tuple[str, str], bool]:
    """(task, episode index) -> success, of the episodes a benchmark run wrote to its ``episodes.csv``."""
    return {key: succeeded(row) for key, row in episode_rows(run).items()}


def paired(reference: dict[tuple[str, str], bool], other: dict[tuple[str, str], bool]) -> dict[str, float]:
    """``other`` against ``reference`` on the episodes both drove: episodes, better, worse, sign-test p."""
    shared = reference.keys() & other.keys()
    better = sum(1 for k in shared if other[k] and not reference[k])
    worse = sum(1 for k in shared if reference[k] and not other[k])
    return {"episodes": len(shared), "better": better, "worse": worse, "p": sign_test(better, worse)}


def format_p(p: float) -> str:
    """A p-value to three decimals, or ``< 0.001``."""
    return f"{p:.3f}" if p >= 0.001 else "< 0.001"


def check_same_episode(reference: dict, other: dict, who: str, what: str) -> None:
    """ValueError unless two records of one (task, index), each an ``episodes.csv`` row or an episode
    file's document, have the same episode seed and conditions (``CONDITIONS``, where both have them)."""
    a, b = reference.get("seed"), other.get("seed")
    if str(a) != str(b):
        raise ValueError(f"{who} drove another episode as {what} (episode seed {b}, the reference's {a}): compare "
                         "runs of the same benchmark seed")
    for field in CONDITIONS:
        a, b = reference.get(field), other.get(field)
        if a is not None and b is not None and str(a) != str(b):
            hint = (" (a task's episodes are spread over the five weathers by --episodes-per-task, so episode i of "
                    "a 20-episode run is not episode i of a 60-episode one): compare runs of the same "
                    "--episodes-per-task" if field == "weather" else ": compare runs of the same benchmark options")
            raise ValueError(f"{who} drove {what} in another {field} ({b}, the reference's {a}){hint}")


def shared_episodes(reference: dict[tuple[str, str], dict[str, str]],
                    other: dict[tuple[str, str], dict[str, str]], name: str) -> list[tuple[str, str]]:
    """The (task, index) keys both runs drove, in the reference's order; ValueError where an episode's
    seed differs (the runs drove different episodes) or none is shared."""
    shared = [k for k in reference if k in other]
    if not shared:
        raise ValueError(f"run {name!r} shares no (task, episode index) with the reference")
    for key in shared:
        check_same_episode(reference[key], other[key], f"run {name!r}", f"{key[0]} #{key[1]}")
    return shared


def compare(reference: dict[tuple[str, str], dict[str, str]], other: dict[tuple[str, str], dict[str, str]],
            name: str) -> dict[str, dict[str, float]]:
    """Task (and ``ALL``) -> episodes, reference and other success rates, better, worse, p."""
    shared = shared_episodes(reference, other, name)
    ref_ok = {k: succeeded(reference[k]) for k in shared}
    oth_ok = {k: succeeded(other[k]) for k in shared}
    table = {}
    for task in list(dict.fromkeys(task for task, _ in shared)) + [ALL]:
        keys = [k for k in shared if task in (ALL, k[0])]
        ref, oth = {k: ref_ok[k] for k in keys}, {k: oth_ok[k] for k in keys}
        table[task] = {"reference_success": sum(ref.values()) / len(keys),
                       "success": sum(oth.values()) / len(keys), **paired(ref, oth)}
    return table


def render(reference: str, name: str, table: dict[str, dict[str, float]]) -> str:
    """One comparison as a Markdown table."""
    lines = [f"## {name} against {reference} (the same episodes)", "",
             f"| task | episodes | {reference} success % | {name} success % | better | worse | p |",
             "|---|---|---|---|---|---|---|"]
    for task, d in table.items():
        label = f"**{task}**" if task == ALL else task
        lines.append(f"| {label} | {d['episodes']} | {100 * d['reference_success']:.1f} | {100 * d['success']:.1f} "
                     f"| {d['better']} | {d['worse']} | {format_p(d['p'])} |")
    return "\n".join(lines + ["", "better: episodes it succeeded on that the reference failed; worse: the other "
                              "way round; p: two-sided exact sign test.", ""])


@dataclass
class CompareConfig:
    """Paired comparison of benchmark runs of the same seed."""

    run: tuple[str, ...]
    """NAME=DIR of each run (a directory holding the benchmark's episodes.csv); the first is the reference."""
    out: str = ""
    """Also write the tables to this Markdown file ('' = print only)."""

    def __post_init__(self) -> None:
        names = []
        for r in self.run:
            name, sep, path = r.partition("=")
            if not sep or not name or not path:
                raise ValueError(f"--run takes NAME=DIR, got {r!r}")
            names.append(name)
        if len(names) < 2:
            raise ValueError(f"--run needs a reference and at least one run to compare, got {len(names)}")
        if len(set(names)) != len(names):
            raise ValueError(f"run names must differ, got {names}")

    @property
    def runs(self) -> dict[str, Path]:
        """Run name -> directory (``~`` expanded), the reference first."""
        pairs = (r.partition("=") for r in self.run)
        return {name: Path(path).expanduser() for name, _, path in pairs}


def compare_runs(cfg: CompareConfig) -> str:
    """Every run against the reference; returns (and writes to ``cfg.out``) the Markdown."""
    rows = {name: episode_rows(path) for name, path in cfg.runs.items()}
    reference, *others = rows
    parts = []
    for name in others:
        table = compare(rows[reference], rows[name], name)
        parts.append(render(reference, name, table))
        if table[ALL]["episodes"] < max(len(rows[reference]), len(rows[name])):  # an unfinished run, other tasks
            parts.append(f"Only the {table[ALL]['episodes']} episodes both drove are compared: {reference} has "
                         f"{len(rows[reference])}, {name} {len(rows[name])}.\n")
    text = "\n".join(parts)
    if cfg.out:
        Path(cfg.out).parent.mkdir(parents=True, exist_ok=True)
        Path(cfg.out).write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    from agents.dataclass_cli import parse

    cfg = parse(CompareConfig, argv, prog="python -m experiments.compare_runs")
    try:
        print(compare_runs(cfg))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
