"""Average the weights of checkpoints of one model: a "model soup" along one training run (SWA).

    python -m agents.average OUT.pt RUN/epoch_2.pt RUN/epoch_3.pt [...]

Closed-loop driving swings from epoch to epoch while the validation loss barely moves (VTGNet on this
suite: 50% on Train Empty after epoch 2, 5% after epoch 3); the uniform average of the weights of
several epochs of one run (Izmailov et al. 2018, stochastic weight averaging) lands in a flatter
place than any one of them. Every floating-point tensor is averaged (batch-norm statistics too);
batch-norm counters take the largest; the other tensors (flags) must agree and are kept. The
checkpoints must hold the same model with the same config; the result is a weights-only checkpoint
like ``best.pt``, loadable by ``--agent vtgnet --agent-kwargs '{"checkpoint": "OUT.pt"}'``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from agents.train.checkpoint import CheckpointError, read_checkpoint, save_state


def average_checkpoints(paths: list[str | Path], out: str | Path) -> Path:
    """Write the uniform weight average of ``paths`` (at least two) to ``out``."""
    if len(paths) < 2:
        raise ValueError(f"average needs at least two checkpoints, got {len(paths)}")
    docs = [read_checkpoint(p) for p in paths]
    first = docs[0]
    for p, d in zip(paths[1:], docs[1:]):
        if d["model"] != first["model"]:
            raise CheckpointError(f"{p} holds {d['model']['name']!r} with another config than {paths[0]}: "
                                  "only checkpoints of one model and config can be averaged")
        if set(d["state_dict"]) != set(first["state_dict"]):
            raise CheckpointError(f"{p} has other weights than {paths[0]}")
    state = {}
    for key, t in first["state_dict"].items():
        tensors = [d["state_dict"][key] for d in docs]
        if t.is_floating_point():
            state[key] = (torch.stack([x.double() for x in tensors]).mean(0)).to(t.dtype)
        elif key.endswith("num_batches_tracked"):  # a batch-norm counter: the longest run's
            state[key] = torch.stack(tensors).max(0).values
        else:
            if not all(torch.equal(x, t) for x in tensors[1:]):
                raise CheckpointError(f"non-float tensor {key!r} differs between the checkpoints")
            state[key] = t.clone()
    return save_state(out, first["model"]["name"], first["model"]["config"], state,
                      {"averaged_from": [str(p) for p in paths], "optimizer": None})


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m agents.average", description=__doc__.split("\n\n")[0])
    p.add_argument("out", help="the averaged checkpoint to write")
    p.add_argument("checkpoints", nargs="+", help="two or more checkpoints of one model and config")
    args = p.parse_args(argv)
    try:
        path = average_checkpoints(args.checkpoints, args.out)
    except (ValueError, CheckpointError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {path}: the mean of {len(args.checkpoints)} checkpoints")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
