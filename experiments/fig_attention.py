"""Fig. 13: VTGNet's attention over the 12 past steps, (a) turning at an intersection and (b) lane
following: one typical test sample each (with its 12 frames), and the mean over all such samples.

    python -m experiments.fig_attention --data DATA      |      python -m experiments.fig_attention --fast

Writes OUT/fig13_attention.png and OUT/attention.csv (mean attention per step and category).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from agents.trajectory.spec import PAST_OFFSETS  # noqa: E402
from agents.viz.drawings import draw_attention  # noqa: E402
from experiments.samples import RawImages, category_masks, typical  # noqa: E402
from experiments.study import open_data, parse_study, predictions_for, save_figure, write  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    cfg = parse_study(argv, "python -m experiments.fig_attention", __doc__)
    data = open_data(cfg)
    pred = predictions_for("vtgnet", cfg, data)
    masks = category_masks(pred)
    groups = {"(a) turning": masks["turn left"] | masks["turn right"], "(b) lane following": masks["lane keeping"]}
    images = RawImages(data)
    fig = plt.figure(figsize=(10, 5.2))
    csv = ["category,samples," + ",".join(f"step_{k + 1}" for k in range(12))]
    for col, (title, mask) in enumerate(groups.items()):
        i = typical(pred, mask)
        ax = fig.add_subplot(2, 2, col + 1)
        if i is None:
            ax.set_title(f"{title}: no test samples")
            ax.axis("off")
            continue
        dt = data.episodes[int(pred.episode[i])].dt
        draw_attention(ax, pred.attention[i], dt, title=f"{title}: one sample")
        mean = pred.attention[mask].mean(axis=0)
        ax.plot(np.arange(1, 13), mean, "o-", color="black", ms=3, lw=1, label=f"mean of {int(mask.sum())}")
        ax.legend(fontsize=7)
        csv.append(f"{title},{int(mask.sum())}," + ",".join(f"{a:.4f}" for a in mean))
        strip = np.concatenate([images(int(pred.episode[i]), int(pred.step[i]) + o) for o in PAST_OFFSETS], axis=1)
        ax2 = fig.add_subplot(2, 2, col + 3)
        ax2.imshow(strip, aspect="auto")
        ax2.set_xticks((np.arange(12) + 0.5) * strip.shape[1] / 12)
        ax2.set_xticklabels([str(k + 1) for k in range(12)], fontsize=7)
        ax2.set_yticks([])
        ax2.set_title("the 12 input frames, oldest first", fontsize=8)
    save_figure(fig, Path(cfg.out) / "fig13_attention.png")
    write(cfg, "attention.csv", "\n".join(csv) + "\n")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
