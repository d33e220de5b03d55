"""The report's pictures (matplotlib, extra ``report``): success by task and by weather as bar charts,
each town's map with every failure where it ended, and the uncertainty before each failure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vtg_gym.benchmark.paper import COLUMNS, column_title
from vtg_gym.report.runs import Run
from vtg_gym.outcome import failure_class

#: Marker colour of each failure class on the maps.
FAILURE_COLORS = {"static": "#e07b00", "vehicle": "#d62728", "pedestrian": "#9467bd", "timeout": "#1f77b4",
                  "off_route": "#2ca02c"}
MARKERS = "osD^vP*X"


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise ImportError('the report needs matplotlib: pip install "vtg_gym[report]"') from e
    return plt


def success_bars(runs: list[Run], key: str, out: Path) -> Path:
    """Grouped bars of success % per ``key`` (``task`` or ``weather``), one colour per run."""
    plt = _plt()
    groups = COLUMNS if key == "task" else sorted({e[key] for r in runs for e in r.episodes})
    groups = [g for g in groups if any(e[key] == g for r in runs for e in r.episodes)]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(groups)), 3.2))
    width = 0.8 / max(len(runs), 1)
    for i, run in enumerate(runs):
        rates = []
        for g in groups:
            eps = [e for e in run.episodes if e[key] == g]
            rates.append(100.0 * sum(e["success"] for e in eps) / len(eps) if eps else np.nan)
        ax.bar(np.arange(len(groups)) + (i - (len(runs) - 1) / 2) * width, rates, width, label=run.label)
    ax.set_xticks(np.arange(len(groups)), [column_title(g).replace(" ", "\n", 1) if key == "task" else g for g in groups],
                  fontsize=8)
    ax.set_ylabel("success %")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=7, ncols=min(len(runs), 4))
    ax.set_title(f"success by {key}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def failure_map(runs: list[Run], town: str, out: Path) -> tuple[Path, int]:
    """The town's ground map with a marker where every failure of ``town`` ended (colour: its class;
    shape: its run). Returns the file and the number of markers."""
    plt = _plt()
    from vtg_gym.render.ground import RESOLUTIONS_M, ground_map
    from vtg_gym.town import load_town

    ground = ground_map(load_town(town))
    level = len(RESOLUTIONS_M) - 1
    img, res = ground.colors[level], RESOLUTIONS_M[level]
    extent = (ground.x0, ground.x0 + img.shape[1] * res, ground.y0, ground.y0 + img.shape[0] * res)
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.imshow(img, origin="lower", extent=extent)
    n = 0
    for i, run in enumerate(runs):
        for e in run.failures:
            if e["town"] != town:
                continue
            x, y = e["final_position"]
            cls = failure_class(e)
            ax.scatter([x], [y], s=46, c=FAILURE_COLORS.get(cls, "black"), marker=MARKERS[i % len(MARKERS)],
                       edgecolors="white", linewidths=0.8, zorder=3)
            n += 1
    handles = [plt.Line2D([], [], ls="", marker="o", color=c, label=k) for k, c in FAILURE_COLORS.items()]
    handles += [plt.Line2D([], [], ls="", marker=MARKERS[i % len(MARKERS)], color="gray", label=r.label)
                for i, r in enumerate(runs)]
    ax.legend(handles=handles, fontsize=7, loc="upper right")
    ax.set_title(f"{town}: where each failure ended ({n})", fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out, n


def sigma_before_failures(runs: list[Run], out: Path, seconds: float = 10.0) -> Path | None:
    """The predicted uncertainty (trace ``sigma_m``) over the last ``seconds`` of every failure of the
    runs that report one; None when none does."""
    curves = [(r.label, e) for r in runs for e in r.failures if any(v is not None for v in e["trace"].get("sigma_m", []))]
    if not curves:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3))
    for label, e in curves:
        t = np.asarray(e["trace"]["time_s"], float)
        s = np.array([np.nan if v is None else v for v in e["trace"]["sigma_m"]], float)
        keep = t >= t[-1] - seconds
        ax.plot(t[keep] - t[-1], s[keep], lw=0.8, color=FAILURE_COLORS.get(failure_class(e), "black"), alpha=0.8)
    ax.set_xlabel("time before the failure [s]")
    ax.set_ylabel("predicted sigma [m]")
    ax.set_title("uncertainty before each failure (colour: failure class)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
