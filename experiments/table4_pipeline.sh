#!/usr/bin/env bash
# Regenerates Table IV from nothing: collect -> train -> DAgger -> train -> release -> benchmark.
#
#   experiments/table4_pipeline.sh            # every stage, in order (each skipped once done)
#   experiments/table4_pipeline.sh fp_a cilrs # only these stages (two can run side by side, one per core)
#
# Data, models and logs go to $RUNS (default ~/vtg_runs), outside the work tree. Every stage is
# resumable: rerun the same command after an interruption (collect --resume, train --resume). A
# finished stage leaves $RUNS/done/STAGE, and its wall time is appended to $RUNS/times.txt.
# THREADS (default 1) is each training stage's torch threads; WORKERS (default 2) each collection's
# (and the benchmark's); EPISODES (default 60, the paper's) the grid's episodes per task.
# Training lengths (--max-steps) are sized for a 2-core CPU session (a frame-planner step of 64 frames
# at 64x144 takes about 1 s on one AVX2 core); more steps are better where there is time.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-$HOME/vtg_runs}
THREADS=${THREADS:-1}
WORKERS=${WORKERS:-2}
D=$RUNS/data
M=$RUNS/models
mkdir -p "$D" "$M" "$RUNS/done"

# The released input size: 64x144 frames (resized from the 88x200 camera), MobileNet-V2 width 0.5.
SIZE=(--input-height 64 --input-width 144 --width-mult 0.5)
FRAME=(--batch-size 64 --lr 3e-4 --patience 2 --threads "$THREADS")

collect() {  # collect OUT ARGS...: a collection, resumed if OUT exists. Every image also gets its
    # per-pixel semantic classes (--semantic: the same images, about a quarter more disk), so a frame
    # planner can train with --semantic-weight on any of them.
    local out=$1; shift
    local resume=(); [ -d "$out" ] && resume=(--resume)
    $PY -m vtg_gym.collect --out "$out" --workers "$WORKERS" --quiet --semantic "${resume[@]}" "$@"
}

dagger() {  # dagger OUT SEED CHECKPOINT: 40 episodes driven by CHECKPOINT's model, expert-labelled, the expert
    # taking over beyond 1 m off the lane centre (or where it brakes hard and the learner does not)
    collect "$1" --episodes-per-weather 8 --seed "$2" --agent vtgnet --agent-kwargs "{\"checkpoint\": \"$3\"}" \
        --takeover-offset 1.0
}

train() {  # train OUT ARGS...: a training run, resumed from OUT/last.pt if there is one
    local out=$1; shift
    local resume=(); [ -f "$out/last.pt" ] && resume=(--resume)
    $PY -m agents.train --out "$out" --no-progress "${resume[@]}" "$@"
}

stage_expert_a() {  # 200 expert episodes, AddNoise every 6 s (the paper's setting), 5 weathers
    collect "$D/expert_a" --episodes-per-weather 40 --seed 1
}
stage_expert_noisy() {  # 150 more, perturbed every 2.5 s: more recoveries, more states off the lane centre
    collect "$D/expert_noisy" --episodes-per-weather 30 --seed 2 --noise-period 2.5
}
stage_fp_a() {  # the frame planner on the expert's data: it trains the frame encoder every model starts from
    train "$M/fp_a" --model frame_planner --data "$D/expert_a" "${SIZE[@]}" "${FRAME[@]}" --max-steps 1400
}
stage_dagger_1() {  # DAgger: fp_a drives, the expert labels (and takes over beyond 1 m off the lane centre)
    dagger "$D/dagger_1" 11 "$M/fp_a/best.pt"
}
stage_fp_b() {  # the frame planner again, from fp_a's encoder, on everything
    train "$M/fp_b" --model frame_planner --data "$D/expert_a" "$D/expert_noisy" "$D/dagger_1" \
        --init-encoder "$M/fp_a/best.pt" "${SIZE[@]}" "${FRAME[@]}" --max-steps 2000
}
VTG=(--model vtgnet --init-encoder "$M/fp_b/best.pt" --freeze-trunk "${SIZE[@]}" --batch-size 64 --lr 3e-4
     --threads "$THREADS" --epochs 3 --patience 3 --seed 0 --zero-init-heads --history-dropout 0.5
     --feature-dropout 0.2 --attention-gain 12 --beta-nll 1 --clip-len 1 --keep-epochs)

soup() {  # soup DIR: the weights of DIR's epochs 2 and 3 averaged into DIR/soup23.pt
    $PY -m agents.average "$1/soup23.pt" "$1/epoch_2.pt" "$1/epoch_3.pt"
}

stage_vtgnet() {  # VTGNet: fp_b's frame encoder (it has seen the DAgger states), trunk frozen; the generators
    # train on every step's plan, 3 epochs of random samples (--clip-len 1) with beta-NLL 1: with the
    # paper's loss (beta 0) the model explains the recoveries away with a large sigma and plans 0.39 of
    # them (experiments/lateral_response.py); that model crashed on every Train Empty episode.
    train "$M/vtgnet" "${VTG[@]}" --data "$D/expert_a" "$D/expert_noisy" "$D/dagger_1"
    soup "$M/vtgnet"
}
stage_dagger_vtg() {  # DAgger driven by VTGNet itself (the soup of its epochs 2 and 3), expert-labelled
    dagger "$D/dagger_vtg" 12 "$M/vtgnet/soup23.pt"
}
stage_vtgnet_v() {  # VTGNet again, the same recipe, on everything (its own DAgger round included)
    train "$M/vtgnet_v" "${VTG[@]}" --data "$D/expert_a" "$D/expert_noisy" "$D/dagger_1" "$D/dagger_vtg"
    soup "$M/vtgnet_v"
}
stage_select_vtgnet() {  # choose VTGNet by driving (validation seed 100, not Table IV's 0): a lower
    # validation loss need not drive better (epoch 3: val 2.87 -> 2.30, Train Empty 50% -> 5%)
    $PY -m experiments.select_checkpoint --candidate v_soup23="$M/vtgnet_v/soup23.pt" \
        v_e3="$M/vtgnet_v/epoch_3.pt" soup23="$M/vtgnet/soup23.pt" --episodes-per-task 5 \
        --runs "$RUNS/select_vtgnet" --workers "$WORKERS" --copy-best "$M/vtgnet/selected.pt" --quiet
}
stage_expert_b() {  # 50 more expert episodes (expert_a's settings, another seed): the fine-tune's expert share
    collect "$D/expert_b" --episodes-per-weather 10 --seed 3
}
stage_dagger_vtg2() {  # a second DAgger round, driven by the selected VTGNet (fused), expert-labelled
    dagger "$D/dagger_vtg2" 13 "$M/vtgnet/selected.pt"
}
stage_vtgnet_ft() {  # the selected VTGNet fine-tuned on the new round and the new expert episodes: every weight
    # from selected.pt (--init-weights, its normalisations kept), trunk frozen, 2 epochs at 1e-4
    train "$M/vtgnet_ft" --model vtgnet --init-weights "$M/vtgnet/selected.pt" --freeze-trunk --data "$D/expert_b" \
        "$D/dagger_vtg2" --batch-size 64 --lr 1e-4 --epochs 2 --patience 3 --seed 0 --history-dropout 0.5 \
        --beta-nll 1 --clip-len 1 --keep-epochs --threads "$THREADS"
}
stage_select_ft() {  # keep the fine-tune only if it drives better on the validation seed
    $PY -m experiments.select_checkpoint --candidate selected="$M/vtgnet/selected.pt" \
        ft_e1="$M/vtgnet_ft/epoch_1.pt" ft_e2="$M/vtgnet_ft/epoch_2.pt" --episodes-per-task 10 \
        --runs "$RUNS/select_ft" --workers "$WORKERS" --copy-best "$M/vtgnet/final.pt" --quiet
}
stage_cilrs() {  # CILRS: the noise-free steps of the expert's data only (the paper's CILRS), from fp_a's encoder
    train "$M/cilrs" --model cilrs --data "$D/expert_a" "$D/expert_noisy" --init-encoder "$M/fp_a/best.pt" \
        "${SIZE[@]}" "${FRAME[@]}" --max-steps 1000
}
stage_cilrs_pp() {  # CILRS++: every step, perturbed and recovering ones too, with the expert's un-noised labels
    train "$M/cilrs_pp" --model cilrs_pp --data "$D/expert_a" "$D/expert_noisy" --init-encoder "$M/fp_a/best.pt" \
        "${SIZE[@]}" "${FRAME[@]}" --max-steps 1000
}
stage_release() {  # half-precision, weights-only copies into agents/checkpoints/
    $PY -m agents.release "$M/vtgnet/final.pt" agents/checkpoints/vtgnet.pt
    for name in cilrs cilrs_pp; do
        $PY -m agents.release "$M/$name/best.pt" "agents/checkpoints/$name.pt"
    done
    $PY -m agents.release "$M/fp_b/best.pt" agents/checkpoints/frame_planner.pt
}
stage_table4() {  # the grid: 60 episodes per task per agent, experiments/results/table4/
    $PY -m experiments.table4 --agents vtgnet expert cilrs_pp cilrs --episodes-per-task "${EPISODES:-60}" \
        --workers "$WORKERS" --runs "$RUNS/table4"
}
stage_heldout() {  # 20 expert episodes with a seed no model trained on (expert_a's settings): Table II, sigma
    collect "$D/heldout" --episodes-per-weather 4 --seed 21
}
stage_open_loop() {  # Table II on the held-out data: the released VTGNet against the constant-velocity reference
    $PY -m agents.evaluate --checkpoint agents/checkpoints/vtgnet.pt --data "$D/heldout" --split all \
        --out "$RUNS/open_loop"
    cp "$RUNS/open_loop/metrics.md" "$RUNS/open_loop/metrics.csv" experiments/results/vtgnet_open_loop/
}
stage_uncertainty() {  # sigma's threshold on the held-out data, failure capture on the grid's VTGNet run, and
    # the safe-stop on the first SAFE_EPISODES (default 20) episodes per task of the same grid
    local unc=(--data "$D/heldout" --split all --run "$RUNS/table4/vtgnet" --out experiments/results/uncertainty
               --signals sigma_lat_m plan_jump_m)
    $PY -m experiments.uncertainty "${unc[@]}"
    local t
    t=$($PY -c "import json; print(json.load(open('experiments/results/uncertainty/uncertainty.json'))['threshold_m'])")
    $PY -m vtg_gym.benchmark --agent vtgnet --agent-kwargs "{\"safe_stop_sigma_m\": $t}" --seed 0 \
        --episodes-per-task "${SAFE_EPISODES:-20}" --workers "$WORKERS" --out "$RUNS/safe_stop" --quiet
    $PY -m experiments.uncertainty "${unc[@]}" --safe-stop-run "$RUNS/safe_stop"
}

stage_stop_response() {  # open loop on the held-out data: does the released VTGNet plan the expert's stops, how late
    $PY -m experiments.stop_response --data "$D/heldout" --split all --out experiments/results/stop_response
}

ALL=(expert_a expert_noisy fp_a dagger_1 fp_b vtgnet dagger_vtg vtgnet_v select_vtgnet expert_b dagger_vtg2 vtgnet_ft
     select_ft cilrs cilrs_pp release table4
     heldout open_loop uncertainty stop_response)
STAGES=("${ALL[@]}")
[ $# -gt 0 ] && STAGES=("$@")
for s in "${STAGES[@]}"; do
    declare -F "stage_$s" > /dev/null || { echo "unknown stage $s; stages: ${ALL[*]}" >&2; exit 2; }
done
for s in "${STAGES[@]}"; do
    if [ -f "$RUNS/done/$s" ]; then echo "== $s: done before (rm $RUNS/done/$s to redo)"; continue; fi
    echo "== $s: $(date -u +%FT%TZ)"
    t0=$(date +%s)
    "stage_$s"
    t=$(( $(date +%s) - t0 ))
    echo "$s $t s ($(hostname), $(date -u +%F))" >> "$RUNS/times.txt"
    touch "$RUNS/done/$s"
    echo "== $s: done in $t s"
done
