#!/usr/bin/env bash
# Tiny scale, end to end: synthetic data, splits, pre-training of tiny_c4 on synth_feature, then
# Ours, Ours Serial and O-OS on synth_ycbv and synth_ho3d (trial 0, seed 0), every model of their
# n_B sweeps evaluated on the test split, Ours without the Stage-2 shuffle at its benchmark n_B,
# and the same three protocols on a randomly initialised tiny_c4 (the control; RANDOM_INIT=0 skips it).
#
#   benchmarks/run_tiny_protocols.sh [OUT]      # default OUT=results/tiny
#   THREADS=2 CONFIG=workflow/config/method_tiny.yaml benchmarks/run_tiny_protocols.sh
#
# Steps whose output exists are skipped (delete OUT to start over). OUT/wall_seconds.csv holds the
# wall clock of every command; OUT/summary.csv and the printout the numbers of the report.
set -euo pipefail

OUT=${1:-results/tiny}
THREADS=${THREADS:-2}
CONFIG=${CONFIG:-workflow/config/method_tiny.yaml}
RUN=${RUN:-tiny}
RANDOM_INIT=${RANDOM_INIT:-1}   # 0: skip the random-init control runs
SEED=0
FS="fastsegm -q"
HERE=$(dirname "$0")
mkdir -p "$OUT"

benchmark_n_B() {  # benchmark_n_B DATASET PROTOCOL
    python -c "import sys; from fastsegm.protocols.method_config import load_method_config, resolve_protocol_config as r; \
print(r(load_method_config(sys.argv[1]), sys.argv[2], sys.argv[3])['benchmark_n_B'])" "$CONFIG" "$1" "$2"
}

# 1. Data, splits, pre-training (shared with run_tiny_baselines.sh), and the random-init twin.
source "$HERE/tiny_prepare.sh"
tiny_prepare
[ -f "$OUT/models/random_init.pt" ] || \
    python "$HERE/tiny_protocols_summary.py" random-init --like "$OUT/models/tiny_c4.pt" \
        --out "$OUT/models/random_init.pt" --seed 0

# 2. The three protocols on both targets (pre-trained network), then on the random network. The
# random network's runs are named run=${RUN}_random_init, so `fastsegm report --run $RUN` leaves
# them out of the tables. Every model of an n_B sweep is evaluated (the trade-off curves); Ours
# also runs without the Stage-2 shuffle (the shuffling ablation), on the same feature cache.
evaluate_models() {  # evaluate_models TAG DATASET TRAIN_DIR: score every model_nB*.pt there
    local tag=$1 dataset=$2 train=$3 model n name
    for model in "$train"/model_nB*.pt; do
        n=${model##*_nB}; n=${n%.pt}
        name="$(basename "$train")_nB$n"
        score_model "${tag}_${dataset}_$name" "$dataset" "$model" "$OUT/predictions/$tag/$dataset/$name.json" \
            "$OUT/metrics/$tag/$dataset/$name.json" "$train/meta_nB$n.json"
    done
}

for tag in pretrained random; do
    [ "$tag" = random ] && [ "$RANDOM_INIT" = 0 ] && continue
    model="$OUT/models/tiny_c4.pt" run=$RUN trains="$OUT/train"
    [ "$tag" = random ] && model="$OUT/models/random_init.pt" run=${RUN}_random_init trains="$OUT/train_random"
    for dataset in synth_ycbv synth_ho3d; do
        export_test_gt "$dataset"
        common=(--model "$model" --dataset "$dataset" --root "$OUT/data/$dataset"
                --split "$OUT/splits/$dataset/train.txt" --config "$CONFIG" --trial 0 --seed "$SEED"
                --run "$run" --threads "$THREADS")
        for protocol in ours ours_serial oos; do
            train="$trains/$dataset/$protocol"
            [ -f "$train/timing.csv" ] || timed "train_${tag}_${dataset}_${protocol}" $FS train \
                --protocol "$protocol" "${common[@]}" --out "$train"
            evaluate_models "$tag" "$dataset" "$train"
        done
        [ "$tag" = random ] && continue
        n=$(benchmark_n_B "$dataset" ours)
        train="$trains/$dataset/ours_no_shuffle"
        [ -f "$train/timing.csv" ] || timed "train_${tag}_${dataset}_ours_no_shuffle" $FS train \
            --protocol ours "${common[@]}" --no-stage2-shuffle --n-b "$n" --cache "$trains/$dataset/ours/cache" \
            --out "$train"
        evaluate_models "$tag" "$dataset" "$train"
    done
done

# 3. The numbers.
python "$HERE/tiny_protocols_summary.py" summary --out "$OUT" --config "$CONFIG" --threads "$THREADS" \
    $([ "$RANDOM_INIT" = 0 ] && echo --no-random)
echo "wall clock per command (s):"
cat "$OUT/wall_seconds.csv"
