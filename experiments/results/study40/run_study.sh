#!/bin/bash
# Regenerates this folder: collect the 40-episode dataset, train the 7 models (resumable: rerun after
# an interrupt), write Tables II and III and every figure into runs/study40. About 1 h 40 min on 2 cores.
set -e
cd "$(dirname "$0")/../../.."  # the repository root
python -m vtg_gym.collect --out data/study40 --episodes-per-weather 8 --route-length 200 400 --seed 1 \
    --workers 1 --resume
OPTS="--data data/study40 --out runs/study40 --input-height 44 --input-width 100 --width-mult 0.35 --epochs 8 --patience 3 --threads 1 --zero-init-heads --no-progress"
python -m experiments.table2 $OPTS        # trains CNN-FC, CNN-LSTM, CNNState-FC, VTGNet
python -m experiments.fig_ablation $OPTS  # trains M1-M3
python -m experiments.offline_study $OPTS # Table III and the remaining figures, from the same models
