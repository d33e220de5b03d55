"""Open-loop trajectory metrics of the paper (section IV-A, Tables II and III, Fig. 7).

Trajectories are [N,22,3] arrays of future (x lateral [m], y longitudinal [m], v [m/s]) points,
``point_dt`` seconds apart (stride 2 at 15 Hz: 2/15 s). Accelerations are finite differences of the
speeds, starting from the current speed ``v0`` [N] (the last past motion) when given:

* ``accel``  Accel: mean |acceleration| of the generated trajectory [m/s^2] (smoothness)
* ``e_v``    E_v: mean |v - v'| [m/s]
* ``e_acc``  E_acc: mean |a - a'| [m/s^2]
* ``e_ad``   E_ad: mean L2 distance of the (x, y) points [m] (average displacement)
* ``e_x``    E_x: mean |x - x'| [m] (lateral)
* ``e_y``    E_y: mean |y - y'| [m] (longitudinal)
* ``e_fd``   E_fd: L2 distance of the last points [m] (final displacement)

Each is computed per sample and averaged over a group (overall, a weather, a command).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents.trajectory.spec import COMMANDS, POINT_DT_S

METRICS = ("accel", "e_v", "e_acc", "e_ad", "e_x", "e_y", "e_fd")
LABELS = {"accel": "Accel (m/s^2)", "e_v": "E_v (m/s)", "e_acc": "E_acc (m/s^2)", "e_ad": "E_ad (m)",
          "e_x": "E_x (m)", "e_y": "E_y (m)", "e_fd": "E_fd (m)"}


def accelerations(speeds: np.ndarray, v0: np.ndarray | None = None, point_dt: float = POINT_DT_S) -> np.ndarray:
    """[N,22] speeds -> [N,22] accelerations (from v0) or [N,21] (without v0) [m/s^2]."""
    v = np.asarray(speeds, dtype=np.float64)
    if v0 is not None:
        v = np.concatenate([np.asarray(v0, dtype=np.float64).reshape(-1, 1), v], axis=1)
    return np.diff(v, axis=1) / point_dt


def per_sample_metrics(pred: np.ndarray, target: np.ndarray, v0: np.ndarray | None = None,
                       point_dt: float = POINT_DT_S) -> dict[str, np.ndarray]:
    """Each metric of each sample: {name: [N]}."""
    pred, target = np.asarray(pred, np.float64), np.asarray(target, np.float64)
    if pred.shape != target.shape or pred.ndim != 3 or pred.shape[2] != 3:
        raise ValueError(f"pred and target must both be [N,K,3], got {pred.shape} and {target.shape}")
    a_pred = accelerations(pred[..., 2], v0, point_dt)
    a_true = accelerations(target[..., 2], v0, point_dt)
    disp = np.linalg.norm(pred[..., :2] - target[..., :2], axis=2)
    return {
        "accel": np.abs(a_pred).mean(axis=1),
        "e_v": np.abs(pred[..., 2] - target[..., 2]).mean(axis=1),
        "e_acc": np.abs(a_pred - a_true).mean(axis=1),
        "e_ad": disp.mean(axis=1),
        "e_x": np.abs(pred[..., 0] - target[..., 0]).mean(axis=1),
        "e_y": np.abs(pred[..., 1] - target[..., 1]).mean(axis=1),
        "e_fd": disp[:, -1],
    }


def summarize(per_sample: dict[str, np.ndarray], labels: np.ndarray | None = None,
              order: Sequence[str] | None = None) -> dict[str, dict[str, float]]:
    """Mean of each metric per group: {group: {metric: value, "n": samples}}; one "all" group without labels."""
    n = len(next(iter(per_sample.values())))
    labels = np.full(n, "all", dtype=object) if labels is None else np.asarray(labels, dtype=object)
    groups = list(order) if order is not None else sorted(set(labels.tolist()))
    out: dict[str, dict[str, float]] = {}
    for g in groups:
        sel = labels == g
        if sel.any():
            out[g] = {m: float(v[sel].mean()) for m, v in per_sample.items()}
            out[g]["n"] = int(sel.sum())
    return out


def command_names(command: np.ndarray) -> np.ndarray:
    return np.asarray([COMMANDS[int(c)] for c in command], dtype=object)


def driving_style(trajectories: np.ndarray, v0: np.ndarray | None = None, labels: np.ndarray | None = None,
                  point_dt: float = POINT_DT_S) -> dict[str, tuple[float, float]]:
    """Table III: mean and std of |acceleration| over every point of every trajectory, per group."""
    acc = np.abs(accelerations(np.asarray(trajectories)[..., 2], v0, point_dt))
    n = acc.shape[0]
    labels = np.full(n, "all", dtype=object) if labels is None else np.asarray(labels, dtype=object)
    return {g: (float(acc[labels == g].mean()), float(acc[labels == g].std()))
            for g in sorted(set(labels.tolist()))}


def displacement_by_horizon(pred: np.ndarray, target: np.ndarray, point_dt: float = POINT_DT_S
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fig. 7: preview time [s] of each point, mean and std over samples of its displacement error [m]."""
    disp = np.linalg.norm(np.asarray(pred)[..., :2] - np.asarray(target)[..., :2], axis=2)
    times = point_dt * np.arange(1, disp.shape[1] + 1)
    return times, disp.mean(axis=0), disp.std(axis=0)


def markdown_table(rows: dict[str, dict[str, float]], metrics: Sequence[str] = METRICS,
                   first: str = "", bold_best: bool = True) -> str:
    """Rows {name: {metric: value}} as a markdown table; the smallest value of each column in bold."""
    names = list(rows)
    best = {m: min(rows[r][m] for r in names) for m in metrics} if names else {}
    head = f"| {first} | " + " | ".join(LABELS.get(m, m) for m in metrics) + " |"
    lines = [head, "|" + "---|" * (len(metrics) + 1)]
    for r in names:
        cells = []
        for m in metrics:
            v = rows[r][m]
            s = f"{v:.3f}"
            cells.append(f"**{s}**" if bold_best and len(names) > 1 and v == best[m] else s)
        lines.append(f"| {r} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def csv_table(rows: dict[str, dict[str, float]], metrics: Sequence[str] = METRICS, first: str = "name") -> str:
    lines = [",".join([first, *metrics, "n"])]
    for r, vals in rows.items():
        lines.append(",".join([r, *(f"{vals[m]:.6g}" for m in metrics), str(int(vals.get("n", 0)))]))
    return "\n".join(lines) + "\n"


def constant_velocity(target: np.ndarray, v0: np.ndarray, point_dt: float) -> np.ndarray:
    """The not-learned reference: keep the current speed v0, straight ahead (x = 0, y = v0 t, v = v0)."""
    out = np.zeros_like(target, dtype=np.float64)
    t = point_dt * np.arange(1, target.shape[1] + 1)
    out[..., 1] = v0[:, None] * t[None]
    out[..., 2] = v0[:, None]
    return out
