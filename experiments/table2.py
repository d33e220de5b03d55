"""Table II: the models block (CNN-FC, CNN-LSTM, CNNState-FC, VTGNet on the test split) and the
environments block (VTGNet per weather), plus VTGNet per command.

    python -m experiments.table2 --data DATA [--out runs/offline_study]      # the study
    python -m experiments.table2 --fast                                      # CI: minutes, synthetic data

Writes OUT/table2.md and OUT/table2_{models,environments,commands}.csv, and prints whether the
paper's ordering holds (E_ad and E_fd: VTGNet < CNNState-FC < CNN-LSTM < CNN-FC).
"""

from __future__ import annotations

from agents.metrics import METRICS, csv_table, markdown_table
from experiments.study import (BASELINES, DISPLAY, dataset_summary, open_data, parse_study, predictions_for,
                               study_options, training_summary, write)

PAPER_ORDER = ("vtgnet", "cnnstate_fc", "cnn_lstm", "cnn_fc")  # best to worst E_ad in the paper


def ordering_report(overall: dict[str, dict[str, float]]) -> str:
    lines = []
    for metric in ("e_ad", "e_fd"):
        values = [overall[DISPLAY[n]][metric] for n in PAPER_ORDER]
        holds = all(a < b for a, b in zip(values, values[1:]))
        got = " < ".join(DISPLAY[n] for n in sorted(PAPER_ORDER, key=lambda n: overall[DISPLAY[n]][metric]))
        lines.append(f"- {metric}: paper's ordering {'holds' if holds else 'does NOT hold'} (measured: {got})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    cfg = parse_study(argv, "python -m experiments.table2", __doc__)
    data = open_data(cfg)
    preds = {n: predictions_for(n, cfg, data) for n in BASELINES}
    overall = {DISPLAY[n]: p.metric_rows()["overall"]["all"] for n, p in preds.items()}
    vtg = preds["vtgnet"].metric_rows()
    n_test = len(preds["vtgnet"].command)
    p = preds["vtgnet"]
    reference = {"constant velocity (not learned)": p.reference_rows()["all"]}
    md = "\n".join([
        f"# Table II (test split: {len(data.splits['test'])} episodes, {n_test} samples"
        f"{'; --fast: pipeline check only' if cfg.fast else ''})", "",
        "## Models", "", markdown_table(overall, METRICS, first="Models"), "",
        "## Environments (VTGNet)", "", markdown_table(vtg["weather"], METRICS, first="Environments"), "",
        "## Commands (VTGNet)", "", markdown_table(vtg["command"], METRICS, first="Commands"), "",
        "## The paper's ordering", "", ordering_report(overall), "",
        "## Reference: keep the current speed, straight ahead", "",
        markdown_table(reference, METRICS, first="Reference", bold_best=False), "",
        "## Dataset", "", f"{data.path}: {len(data.episodes)} episodes", "", dataset_summary(data), "",
        "## Training", "", study_options(cfg), "", training_summary(BASELINES, cfg), "",
    ])
    write(cfg, "table2.md", md)
    write(cfg, "table2_models.csv", csv_table(overall, first="model"))
    write(cfg, "table2_environments.csv", csv_table(vtg["weather"], first="weather"))
    write(cfg, "table2_commands.csv", csv_table(vtg["command"], first="command"))
    print(md)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
