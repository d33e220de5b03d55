"""``--keep`` for the result tables (``experiments.table4``, ``experiments.rl_table``): the rows already
in a table whose models this machine may no longer have stay, from their committed results.

A row ``LABEL`` of ``OUT/<table>`` is kept when ``OUT/LABEL/results.json`` and ``run.json`` exist and it
is not run again; a kept row measured with another number of episodes per task is an error (one table,
one episode count).
"""

from __future__ import annotations

import json
from pathlib import Path


def table_labels(table: Path) -> list[str]:
    """The first-column labels of a markdown table's rows, in order, once each (headers and rules skipped;
    italic reference rows such as the paper's are not labels)."""
    labels: list[str] = []
    if not table.exists():
        return labels
    for line in table.read_text().splitlines():
        if not line.startswith("| "):
            continue
        label = line.split("|")[1].strip()
        if label and not label.startswith(("*", "-")) and label not in labels:
            labels.append(label)
    return labels


def run_episodes_per_task(run_json: Path) -> int | None:
    """Episodes per task recorded in a row's run.json (rl_table writes it at the top, table4 under
    ``benchmark``)."""
    doc = json.loads(run_json.read_text())
    return doc.get("episodes_per_task", doc.get("benchmark", {}).get("episodes_per_task"))


def kept_rows(out: Path, table_name: str, given, episodes_per_task: int) -> list[str]:
    """The rows of ``OUT/table_name`` (in its order) that have results in ``OUT/LABEL`` and are not in
    ``given``; raises ``ValueError`` for a row of another episode count."""
    labels = [label for label in table_labels(out / table_name)
              if label not in given and (out / label / "results.json").is_file()
              and (out / label / "run.json").is_file()]
    for label in labels:
        n = run_episodes_per_task(out / label / "run.json")
        if n != episodes_per_task:
            raise ValueError(f"--keep: row {label!r} in {out} has {n} episodes per task, not {episodes_per_task}")
    return labels


def table_order(out: Path, table_name: str, labels) -> list[str]:
    """``labels`` in the order the existing table lists them; labels it lacks come after, as given."""
    existing = [label for label in table_labels(out / table_name) if label in labels]
    return existing + [label for label in labels if label not in existing]
