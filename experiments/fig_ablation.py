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
from experiments.study import ABLATIONS, open_data, parse_study, predictions_for, write  # noqa: E402

ERRORS = ("e_v", "e_acc", "e_ad", "e_x", "e_y", "e_fd")
NAMES = {"vtgnet": "M0 (VTGNet)", "m1": "M1", "m2": "M2", "m3": "M3"}


def main(argv: list[str] | None = None) -> None:
    cfg = parse_study(argv, "python -m experiments.fig_ablation", __doc__.split("\n")[0])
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
    fig.tight_layout()
    path = Path(cfg.out) / "fig10_ablation.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")
    md = "# Ablations (Fig. 10)\n\n" + markdown_table(rows, ERRORS, first="Model") + "\n"
    write(cfg, "ablation.md", md)
    print(md)


if __name__ == "__main__":
    main()
