"""Table III: driving style, the mean and std of |acceleration| per weather, data vs VTGNet.

    python -m experiments.table3 --data DATA      |      python -m experiments.table3 --fast

"Training data" is the ground-truth future of every training-split sample, "test data" that of the
test split, "VTGNet" the generated trajectories on the test split. Writes OUT/table3.md and .csv.
"""

from __future__ import annotations

import numpy as np

from agents.metrics import driving_style
from experiments.study import open_data, parse_study, predictions_for, write


def main(argv: list[str] | None = None) -> None:
    cfg = parse_study(argv, "python -m experiments.table3", __doc__)
    data = open_data(cfg)
    pred = predictions_for("vtgnet", cfg, data)
    train = data.split("train")
    futures = np.concatenate([ep.windows.future[ep.windows.valid] for ep in train])
    v0 = np.concatenate([ep.windows.motions[ep.windows.valid][:, -1, 2] for ep in train])
    weather = np.concatenate([[ep.weather] * int(ep.windows.valid.sum()) for ep in train]).astype(object)
    dt = pred.point_dt
    cols = {
        "Training data": driving_style(futures, v0, weather, dt),
        "Test data": driving_style(pred.target, pred.v0, pred.weather, dt),
        "VTGNet": driving_style(pred.trajectory, pred.v0, pred.weather, dt),
    }
    names = sorted(set().union(*cols.values()))
    lines = ["# Table III: driving style, |acceleration| mean ± std (m/s^2)", "",
             "| Environments | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    csv = ["weather," + ",".join(f"{c.lower().replace(' ', '_')}_{s}" for c in cols for s in ("mean", "std"))]
    for w in names:
        cells = [f"{cols[c][w][0]:.2f} ± {cols[c][w][1]:.2f}" if w in cols[c] else "-" for c in cols]
        lines.append(f"| {w} | " + " | ".join(cells) + " |")
        csv.append(w + "," + ",".join(f"{cols[c][w][0]:.4f},{cols[c][w][1]:.4f}" if w in cols[c] else ","
                                      for c in cols))
    md = "\n".join(lines) + "\n"
    write(cfg, "table3.md", md)
    write(cfg, "table3.csv", "\n".join(csv) + "\n")
    print(md)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
