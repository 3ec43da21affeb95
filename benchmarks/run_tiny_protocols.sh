#!/usr/bin/env bash
# Tiny scale, end to end: synthetic data, splits, pre-training of tiny_c4 on synth_feature, then
# Ours, Ours Serial and O-OS on synth_ycbv and synth_ho3d (trial 0, seed 0), each evaluated on the
# test split at its benchmark n_B, and the same protocols on a randomly initialised tiny_c4.
#
#   benchmarks/run_tiny_protocols.sh [OUT]      # default OUT=results/tiny_protocols
#   THREADS=2 CONFIG=workflow/config/method_tiny.yaml benchmarks/run_tiny_protocols.sh
#
# Steps whose output exists are skipped (delete OUT to start over). OUT/wall_seconds.csv holds the
# wall clock of every command; OUT/summary.csv and the printout the numbers of the report.
set -euo pipefail

OUT=${1:-results/tiny_protocols}
THREADS=${THREADS:-2}
CONFIG=${CONFIG:-workflow/config/method_tiny.yaml}
SEED=0
FS="fastsegm -q"
mkdir -p "$OUT"

timed() {  # timed LABEL COMMAND...: run it, append "LABEL,seconds" to wall_seconds.csv
    local label=$1; shift
    local began; began=$(date +%s.%N)
    "$@"
    echo "$label,$(echo "$(date +%s.%N) - $began" | bc)" >> "$OUT/wall_seconds.csv"
}

benchmark_n_B() {  # benchmark_n_B DATASET PROTOCOL
    python -c "import sys; from fastsegm.protocols.method_config import load_method_config, resolve_protocol_config as r; \
print(r(load_method_config(sys.argv[1]), sys.argv[2], sys.argv[3])['benchmark_n_B'])" "$CONFIG" "$1" "$2"
}

# 1. Data and splits.
if [ ! -f "$OUT/data/synth.done" ]; then
    timed synth $FS synth --scale tiny --seed 0 --out "$OUT/data"
    touch "$OUT/data/synth.done"
fi
for dataset in synth_feature synth_ycbv synth_ho3d; do
    [ -f "$OUT/splits/$dataset/test.txt" ] || \
        $FS splits --dataset "$dataset" --root "$OUT/data/$dataset" --out "$OUT/splits/$dataset"
done

# 2. Pre-training on the FEATURE-TASK (PretrainConfig defaults: the models engineer's tiny setting).
mkdir -p "$OUT/models"
if [ ! -f "$OUT/models/tiny_c4.pt" ]; then
    timed pretrain $FS pretrain --preset tiny_c4 --dataset synth_feature --root "$OUT/data/synth_feature" \
        --split "$OUT/splits/synth_feature/train.txt" --out "$OUT/models/tiny_c4.pt" --seed 0 --threads "$THREADS"
fi
[ -f "$OUT/models/random_init.pt" ] || \
    python benchmarks/tiny_protocols_summary.py random-init --like "$OUT/models/tiny_c4.pt" \
        --out "$OUT/models/random_init.pt" --seed 0

# 3. The three protocols on both targets (pre-trained network), then on the random network.
for tag in pretrained random; do
    model="$OUT/models/tiny_c4.pt"
    [ "$tag" = random ] && model="$OUT/models/random_init.pt"
    for dataset in synth_ycbv synth_ho3d; do
        gt="$OUT/gt/$dataset/test.json"
        [ -f "$gt" ] || $FS export-gt --dataset "$dataset" --root "$OUT/data/$dataset" \
            --split "$OUT/splits/$dataset/test.txt" --out "$gt"
        for protocol in ours ours_serial oos; do
            train="$OUT/train/$dataset/$protocol"
            [ "$tag" = random ] && train="$OUT/train_random/$dataset/$protocol"
            if [ ! -f "$train/timing.csv" ]; then
                timed "train_${tag}_${dataset}_${protocol}" $FS train --protocol "$protocol" --model "$model" \
                    --dataset "$dataset" --root "$OUT/data/$dataset" --split "$OUT/splits/$dataset/train.txt" \
                    --config "$CONFIG" --trial 0 --seed "$SEED" --out "$train" --run tiny --threads "$THREADS"
            fi
            n=$(benchmark_n_B "$dataset" "$protocol")
            metrics="$OUT/metrics/$tag/$dataset/${protocol}_nB$n.json"
            if [ ! -f "$metrics" ]; then
                mkdir -p "$(dirname "$metrics")"
                pred="$OUT/predictions/$tag/$dataset/${protocol}_nB$n.json"
                timed "predict_${tag}_${dataset}_${protocol}" $FS predict --model "$train/model_nB$n.pt" \
                    --dataset "$dataset" --root "$OUT/data/$dataset" --split "$OUT/splits/$dataset/test.txt" \
                    --out "$pred" --threads "$THREADS"
                $FS evaluate --gt "$gt" --pred "$pred" --out "$metrics" --no-coco \
                    --meta run=tiny --meta dataset="$dataset" --meta method="$protocol" --meta trial=0 \
                    --meta seed="$SEED" --meta n_B="$n" --meta shuffle=true
            fi
        done
    done
done

# 4. The numbers.
python benchmarks/tiny_protocols_summary.py summary --out "$OUT" --config "$CONFIG" --threads "$THREADS"
echo "wall clock per command (s):"
cat "$OUT/wall_seconds.csv"
