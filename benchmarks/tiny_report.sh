#!/usr/bin/env bash
# The tiny report, end to end, until the Snakemake workflow takes it over:
#   synthetic data + splits + tiny_c4 pre-trained on synth_feature   (tiny_prepare.sh)
#   Ours / Ours Serial / O-OS on synth_ycbv and synth_ho3d            (run_tiny_protocols.sh)
#   full / output layers / store features, ablation, budget points   (run_tiny_baselines.sh)
#   fastsegm report                                                   -> REPORT/report.md
#
#   bash benchmarks/tiny_report.sh [OUT] [REPORT]    # defaults results/tiny, paper_figures/tiny
#
# Every step whose output exists is skipped, so an interrupted run continues where it stopped.
set -euo pipefail

OUT=${1:-results/tiny}
REPORT=${2:-paper_figures/tiny}
HERE=$(dirname "$0")
export THREADS=${THREADS:-2} RUN=${RUN:-tiny}
began=$(date +%s)

METHOD_CONFIG=${METHOD_CONFIG:-workflow/config/method_tiny.yaml}
BASELINES_CONFIG=${BASELINES_CONFIG:-workflow/config/baselines_tiny.yaml}

mkdir -p "$OUT"
# The run's provenance (configs, git revision, library versions, device) as it started: the report's Inputs.
[ -f "$OUT/provenance.json" ] || python -c "import sys, yaml; from fastsegm.atomic import write_json; from fastsegm.provenance import collect; \
import torch; torch.set_num_threads(int(sys.argv[4])); \
config = {'scale': 'tiny', 'run': sys.argv[5], 'trials': 1, 'method': yaml.safe_load(open(sys.argv[2])), \
'baselines': yaml.safe_load(open(sys.argv[3]))}; write_json(sys.argv[1], collect(config, 0, 'cpu'))" \
    "$OUT/provenance.json" "$METHOD_CONFIG" "$BASELINES_CONFIG" "$THREADS" "$RUN"

CONFIG=$METHOD_CONFIG bash "$HERE/run_tiny_protocols.sh" "$OUT"
CONFIG=$BASELINES_CONFIG bash "$HERE/run_tiny_baselines.sh" "$OUT"
# The tables' row of each protocol is its benchmark n_B (the config's, read for synth_ycbv: the report
# takes one n_B per method, and method_tiny.yaml gives both datasets the same), as in the paper.
n_B_flags=$(python -c "import sys; from fastsegm.protocols.method_config import load_method_config, \
resolve_protocol_config as r; c = load_method_config(sys.argv[1]); \
print(' '.join(f'--n-B {p}={r(c, \"synth_ycbv\", p)[\"benchmark_n_B\"]}' for p in c['protocols']))" "$METHOD_CONFIG")
# shellcheck disable=SC2086
fastsegm -q report --results "$OUT" --out "$REPORT" --run "$RUN" $n_B_flags

echo "tiny report: $REPORT/report.md ($(( $(date +%s) - began )) s)"
