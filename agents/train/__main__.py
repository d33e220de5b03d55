"""``python -m agents.train --model NAME --data PATH --out DIR [options]``; ``--model NAME --help``
lists the model's own options too."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from agents import registry
from agents.dataclass_cli import add_dataclass_arguments, build
from agents.train.checkpoint import CheckpointError
from agents.train.config import TrainConfig
from agents.train.loop import run_training
from vtg_gym.dataset import DatasetError


def make_parser(model: str | None) -> argparse.ArgumentParser:
    models = "\n".join(f"  {n:<12} {registry.get(n).summary}" for n in registry.names())
    parser = argparse.ArgumentParser(
        prog="python -m agents.train", description=TrainConfig.__doc__,
        epilog=f"models:\n{models}\n\n`--model NAME --help` also lists that model's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    train_fields = add_dataclass_arguments(parser.add_argument_group("training options"), TrainConfig)
    if model in registry.names():
        spec = registry.get(model)
        group = parser.add_argument_group(f"{model} model options ({spec.config_cls.__name__})")
        clash = set(train_fields) & {f for f in spec.config_cls.__dataclass_fields__}
        if clash:
            raise RuntimeError(f"model config fields {sorted(clash)} clash with training options")
        add_dataclass_arguments(group, spec.config_cls)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--model")
    known, _ = pre.parse_known_args(argv)
    parser = make_parser(known.model)
    ns = parser.parse_args(argv)
    cfg = build(TrainConfig, ns, parser)
    model_cfg = build(registry.get(cfg.model).config_cls, ns, parser)
    from vtg_gym.jobs.pool import interrupt_on_signals

    interrupt_on_signals()  # SIGTERM, and SIGINT in the background, stop it the way Ctrl-C does (last.pt kept)
    try:
        run_training(cfg, model_cfg)
    except (FileExistsError, CheckpointError, DatasetError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
