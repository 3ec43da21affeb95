# Sourced by the tiny-scale scripts (run_tiny_protocols.sh, run_tiny_baselines.sh): the steps they
# share. Expects OUT, THREADS and FS (the fastsegm command) to be set; defines
#   timed LABEL CMD...         run CMD, append "LABEL,seconds" to OUT/wall_seconds.csv
#   tiny_prepare               synthetic data (tiny scale, seed 0), splits, tiny_c4 pre-trained on
#                              synth_feature (PretrainConfig defaults) -> OUT/models/tiny_c4.pt
#   export_test_gt DATASET     OUT/gt/DATASET/test.json
#   score_model LABEL DATASET MODEL PRED METRICS META
#                              predict the test split with MODEL into PRED, score it against the GT
#                              with the RunMeta in META into METRICS (skipped when METRICS exists)
# Each step is skipped when its output exists.

timed() {
    local label=$1; shift
    local began; began=$(date +%s%N)
    "$@"
    local ms=$(( ($(date +%s%N) - began) / 1000000 ))
    printf '%s,%d.%03d\n' "$label" $((ms / 1000)) $((ms % 1000)) >> "$OUT/wall_seconds.csv"
}

tiny_prepare() {
    mkdir -p "$OUT/models"
    if [ ! -f "$OUT/data/synth.done" ]; then
        timed synth $FS synth --scale tiny --seed 0 --out "$OUT/data"
        touch "$OUT/data/synth.done"
    fi
    for dataset in synth_feature synth_ycbv synth_ho3d; do
        [ -f "$OUT/splits/$dataset/test.txt" ] || \
            $FS splits --dataset "$dataset" --root "$OUT/data/$dataset" --out "$OUT/splits/$dataset"
    done
    if [ ! -f "$OUT/models/tiny_c4.pt" ]; then
        timed pretrain $FS pretrain --preset tiny_c4 --dataset synth_feature --root "$OUT/data/synth_feature" \
            --split "$OUT/splits/synth_feature/train.txt" --out "$OUT/models/tiny_c4.pt" --seed 0 \
            --threads "$THREADS"
    fi
}

export_test_gt() {
    local dataset=$1 gt="$OUT/gt/$1/test.json"
    [ -f "$gt" ] || $FS export-gt --dataset "$dataset" --root "$OUT/data/$dataset" \
        --split "$OUT/splits/$dataset/test.txt" --out "$gt"
}

score_model() {
    local label=$1 dataset=$2 model=$3 pred=$4 metrics=$5 meta=$6
    [ -f "$metrics" ] && return 0
    mkdir -p "$(dirname "$pred")" "$(dirname "$metrics")"
    timed "predict_$label" $FS predict --model "$model" --dataset "$dataset" --root "$OUT/data/$dataset" \
        --split "$OUT/splits/$dataset/test.txt" --out "$pred" --threads "$THREADS"
    $FS evaluate --gt "$OUT/gt/$dataset/test.json" --pred "$pred" --out "$metrics" --meta-json "$meta" --no-coco
}
