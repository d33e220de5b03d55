"""Released checkpoints: a trained model's weights in half precision, ready for the benchmark.

    python -m agents.release runs/vtgnet/best.pt agents/checkpoints/vtgnet.pt

A release keeps what rebuilds and verifies the model (name, config, weights, digest) and drops the
training state (optimiser, RNG, history). Floating-point weights are stored as float16, which halves
the file; ``load_model`` loads them into the float32 model as any checkpoint (weights-only, the
digest checked). ``RELEASED`` names the checkpoints this repository ships, for ``--agent NAME``
without a checkpoint.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from agents.train.checkpoint import CheckpointError, FORMAT, VERSION, atomic_save, read_checkpoint, state_digest

#: The released checkpoints, relative to this package: the default of ``--agent vtgnet`` / ``cilrs``.
CHECKPOINT_DIR = Path(__file__).resolve().parent / "checkpoints"
RELEASED = {
    "vtgnet": CHECKPOINT_DIR / "vtgnet.pt",
    "cilrs": CHECKPOINT_DIR / "cilrs.pt",
    "cilrs_pp": CHECKPOINT_DIR / "cilrs_pp.pt",
    "frame_planner": CHECKPOINT_DIR / "frame_planner.pt",
    "hazard_net": CHECKPOINT_DIR / "hazard_net.pt",
}


def released(name: str) -> Path:
    """The path of released checkpoint ``name``; a clear error if this copy lacks it."""
    if name not in RELEASED:
        raise ValueError(f"no released checkpoint {name!r}; released: {sorted(RELEASED)}")
    path = RELEASED[name]
    if not path.is_file():
        raise CheckpointError(f"the released {name} checkpoint {path} is missing from this installation; "
                              "pass a checkpoint of your own (see agents/README.md)")
    return path


def export_release(src: str | os.PathLike, dst: str | os.PathLike, note: str = "") -> Path:
    """Write ``src``'s model as a half-precision release at ``dst``; returns ``dst``."""
    doc = read_checkpoint(src)
    state = {k: (v.half() if v.is_floating_point() else v) for k, v in doc["state_dict"].items()}
    train = doc.get("train") or {}
    info = {"released_from": Path(src).name, "note": note, "best_val": float(train.get("best_val", float("nan"))),
            "step": int(train.get("step", 0)), "epoch": int(train.get("epoch", 0))}
    # The split's ratios and seed travel with the release, so agents.evaluate and experiments.uncertainty
    # score the same test / validation episodes as the training run did (its data paths stay behind).
    kept = {k: v for k, v in (train.get("config") or {}).items() if k in ("split", "seed")}
    if kept:
        info["config"] = kept
    out = {"format": FORMAT, "version": VERSION, "model": doc["model"], "state_dict": state,
           "digest": state_digest(doc["model"]["name"], doc["model"]["config"], state), "train": info}
    return atomic_save(out, Path(dst))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.release", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", help="a checkpoint written by python -m agents.train (best.pt)")
    p.add_argument("out", help="the release file to write")
    p.add_argument("--note", default="", help="a line saying how the model was trained")
    args = p.parse_args(argv)
    try:
        path = export_release(args.checkpoint, args.out, args.note)
    except CheckpointError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
