"""The whole offline study in one command: Tables II and III, Figs. 7, 8, 9, 10, 11 and 13.

    python -m experiments.offline_study --data DATA [--out runs/offline_study]   # the paper's study
    python -m experiments.offline_study --fast                                   # CI, a few minutes

Trains the 7 models once (resumable), then writes every table and figure into OUT.
"""

from __future__ import annotations

import sys

from experiments import fig_ablation, fig_attention, fig_displacement, fig_samples, table2, table3
from experiments.study import parse_study


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    parse_study(argv, "python -m experiments.offline_study", __doc__)  # its own --help; bad options fail here
    for script in (table2, table3, fig_displacement, fig_ablation, fig_samples, fig_attention):
        script.main(argv)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
