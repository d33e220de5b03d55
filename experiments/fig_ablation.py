"""Fig. 10: error values of the ablated models M1-M3 and VTGNet (M0) on the test split.

    python -m experiments.fig_ablation --data DATA      |      python -m experiments.fig_ablation --fast

Writes OUT/fig10_ablation.png and OUT/ablation.md.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from agents.metrics import LABELS, markdown_table  # noqa: E402
from experiments.study import (ABLATIONS, open_data, parse_study, predictions_for, save_figure,  # noqa: E402
                               study_options, training_summary, write)

ERRORS = ("e_v", "e_acc", "e_ad", "e_x", "e_y", "e_fd")
NAMES = {"vtgnet": "M0 (VTGNet)", "m1": "M1", "m2": "M2", "m3": "M3"}


def main(argv: list[str] | None = None) -> None:
    cfg = parse_study(argv, "python -m experiments.fig_ablation", __doc__)
    data = open_data(cfg)
    rows = {NAMES[n]: predictions_for(n, cfg, data).metric_rows()["overall"]["all"] for n in ABLATIONS}
    fig, ax = plt.subplots(figsize=(8, 3.4))
    width = 0.8 / len(rows)
    x = np.arange(len(ERRORS))
    for i, (name, vals) in enumerate(rows.items()):
        ax.bar(x + (i - (len(rows) - 1) / 2) * width, [vals[m] for m in ERRORS], width, label=name)
    ax.set_xticks(x)
    ax.set_xticklabels([LABELS[m] for m in ERRORS])
    ax.set_ylabel("error")
    ax.set_title("Ablations: lower is better" + (" (--fast: pipeline check)" if cfg.fast else ""))
    ax.legend(fontsize=8)
    save_figure(fig, Path(cfg.out) / "fig10_ablation.png")
    values = [rows[NAMES[n]] for n in ABLATIONS]
    order = []
    for metric in ("e_ad", "e_fd"):
        holds = all(a[metric] < b[metric] for a, b in zip(values, values[1:]))
        got = " < ".join(sorted(rows, key=lambda r: rows[r][metric]))
        order.append(f"- {metric}: paper's ordering M0 < M1 < M2 < M3 {'holds' if holds else 'does NOT hold'}"
                     f" (measured: {got}); M0 best: {'yes' if min(rows, key=lambda r: rows[r][metric]) == NAMES['vtgnet'] else 'no'}")
    md = "\n".join(["# Ablations (Fig. 10)", "", markdown_table(rows, ("accel",) + ERRORS, first="Model"), "",
                    "## The paper's ordering", "", *order, "",
                    "## Training", "", study_options(cfg), "", training_summary(ABLATIONS, cfg), ""])
    write(cfg, "ablation.md", md)
    print(md)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
