#!/usr/bin/env bash
# Tiny scale, the Mask R-CNN baselines (full, output layers, store features) on synth_ycbv and
# synth_ho3d, from the tiny_c4 pre-trained on synth_feature (seed 0, trial 0):
#   - the selected model: up to the config's epochs, the epoch with the best validation mAP50 segm
#     kept; its first epoch saved on the way (the shuffled side of the 1-epoch ablation);
#   - 1 epoch in stream order (--no-shuffle; RunMeta variant no_shuffle): the other side;
#   - the time-budget points of the trade-off curves (the config's time_budgets).
# Each model is predicted and evaluated on the test split; metrics JSON and timing CSVs land under
# OUT, where `fastsegm report --results OUT` finds them.
#
#   benchmarks/run_tiny_baselines.sh [OUT]      # default OUT=results/tiny
#   THREADS=2 CONFIG=workflow/config/baselines_tiny.yaml benchmarks/run_tiny_baselines.sh
#
# Data, splits and the pre-trained model come from benchmarks/tiny_prepare.sh (run here if missing).
# Steps whose output exists are skipped (delete OUT/finetune to start the baselines over).
set -euo pipefail

OUT=${1:-results/tiny}
THREADS=${THREADS:-2}
CONFIG=${CONFIG:-workflow/config/baselines_tiny.yaml}
RUN=${RUN:-tiny}
SEED=0
FS="fastsegm -q"
HERE=$(dirname "$0")
source "$HERE/tiny_prepare.sh"
tiny_prepare

budgets=$(python -c "import sys, yaml; print(','.join(f'{b:g}' for b in yaml.safe_load(open(sys.argv[1]))['time_budgets']))" "$CONFIG")

evaluate_model() {  # evaluate_model DATASET MODEL.pt: score it with the RunMeta JSON beside it
    local dataset=$1 model=$2
    local stem; stem=$(basename "$model" .pt)
    local folder; folder=$(dirname "$model")
    local meta="$folder/$stem.meta.json"
    [ "$stem" = model ] && meta="$folder/meta.json"
    local name; name="$(basename "$folder")_$stem"
    score_model "$name" "$dataset" "$model" "$OUT/predictions/finetune/$dataset/$name.json" \
        "$folder/metrics_$stem.json" "$meta"
}

for dataset in synth_ycbv synth_ho3d; do
    export_test_gt "$dataset"
    common=(--model "$OUT/models/tiny_c4.pt" --dataset "$dataset" --root "$OUT/data/$dataset"
            --train "$OUT/splits/$dataset/train.txt" --config "$CONFIG" --trial 0 --seed "$SEED"
            --run "$RUN" --threads "$THREADS")
    for baseline in full output_layers store_features; do
        base="$OUT/finetune/$dataset/$baseline"
        [ -f "$base/model.pt" ] || timed "finetune_${dataset}_${baseline}" $FS finetune --baseline "$baseline" \
            "${common[@]}" --val "$OUT/splits/$dataset/val.txt" --one-epoch-snapshot --out "$base"
        evaluate_model "$dataset" "$base/model.pt"
        evaluate_model "$dataset" "$base/one_epoch.pt"

        stream="$OUT/finetune/$dataset/${baseline}_no_shuffle"
        [ -f "$stream/model.pt" ] || timed "finetune_${dataset}_${baseline}_no_shuffle" $FS finetune \
            --baseline "$baseline" "${common[@]}" --epochs 1 --no-shuffle --variant no_shuffle --out "$stream"
        evaluate_model "$dataset" "$stream/model.pt"

        curve="$OUT/finetune/$dataset/${baseline}_budgets"
        [ -f "$curve/model.pt" ] || timed "finetune_${dataset}_${baseline}_budgets" $FS finetune \
            --baseline "$baseline" "${common[@]}" --time-budget "$budgets" --out "$curve"
        for model in "$curve"/budget_*s.pt; do
            evaluate_model "$dataset" "$model"
        done
    done
done

python "$HERE/tiny_baselines_summary.py" --out "$OUT"
