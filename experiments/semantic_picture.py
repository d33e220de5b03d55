"""A camera image and its semantic labels, one above the other (the README's picture).

    python -m experiments.semantic_picture [--seed 0] [--distance 10] [--out experiments/results/semantic_labels]

The first frame of an episode in dynamic traffic (Town01, the car), with one of the traffic's people
standing in the ego's lane ``distance`` metres ahead (as ``experiments.pedestrian_pixels`` places it),
rendered with its per-pixel classes (``vtg_gym.render.labels``); the labels are drawn in
``SEMANTIC_COLORS`` (pedestrians green, vehicles red, objects blue, sky light blue, road grey).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class SemanticPictureConfig:
    """Render one labelled frame to a PNG."""

    seed: int = 0
    """Episode seed (the scene)."""
    distance: float = 10.0
    """How far ahead of the camera the walker stands [m] (0: no walker placed)."""
    scale: int = 3
    """Each pixel drawn as scale x scale pixels."""
    out: str = "experiments/results/semantic_labels"
    """Directory for semantic_labels.png."""

    def __post_init__(self) -> None:
        if self.distance < 0 or self.scale < 1:
            raise ValueError(f"need --distance >= 0 and --scale >= 1, got {self.distance}, {self.scale}")


def main(argv: list[str] | None = None) -> int:
    from PIL import Image

    from agents.dataclass_cli import parse
    from experiments.pedestrian_pixels import Scene
    from vtg_gym.render.labels import SEMANTIC_COLORS, semantic_labels

    cfg = parse(SemanticPictureConfig, argv, prog="python -m experiments.semantic_picture")
    scene = Scene(cfg.seed)
    try:
        scene.place(cfg.distance or None)
        world = scene.base.world
        _, pose = scene.frame()
        frame = world.render_frame(world.camera, world.ground, pose, scene.base.weather.preset.lighting, bodies=True)
        labels = semantic_labels(frame, world.traffic.body_classes)
        image = scene.base.weather.apply(frame, pose)
    finally:
        scene.close()
    both = np.concatenate([image, SEMANTIC_COLORS[labels]], axis=0)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    h, w = both.shape[:2]
    Image.fromarray(both).resize((w * cfg.scale, h * cfg.scale), Image.NEAREST).save(out / "semantic_labels.png")
    print(f"wrote {out / 'semantic_labels.png'}")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
