"""Fig. 7: displacement error of each generated waypoint vs preview time, mean and std band.

    python -m experiments.fig_displacement --data DATA      |      ... --fast

Writes OUT/fig7_displacement.png and OUT/displacement.csv.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from agents.metrics import displacement_by_horizon  # noqa: E402
from experiments.study import (BASELINES, DISPLAY, open_data, parse_study, predictions_for,  # noqa: E402
                               save_figure, write)


def main(argv: list[str] | None = None) -> None:
    cfg = parse_study(argv, "python -m experiments.fig_displacement", __doc__)
    data = open_data(cfg)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    csv = ["model,preview_s,mean_m,std_m"]
    for name in BASELINES:
        p = predictions_for(name, cfg, data)
        t, mean, std = displacement_by_horizon(p.trajectory, p.target, p.point_dt)
        line, = ax.plot(t, mean, label=DISPLAY[name])
        ax.fill_between(t, mean - std, mean + std, color=line.get_color(), alpha=0.15)
        csv += [f"{name},{a:.4f},{b:.4f},{c:.4f}" for a, b, c in zip(t, mean, std)]
    ax.set_xlabel("preview time (s)")
    ax.set_ylabel("displacement error (m)")
    ax.legend(fontsize=8)
    ax.set_title("Displacement error vs preview time" + (" (--fast)" if cfg.fast else ""))
    save_figure(fig, Path(cfg.out) / "fig7_displacement.png")
    write(cfg, "displacement.csv", "\n".join(csv) + "\n")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
