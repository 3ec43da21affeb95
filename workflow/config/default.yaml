# The tiny scale, the workflow's embedded default: `snakemake --cores 2` builds paper_figures/tiny/
# from nothing on 2 CPU cores. Synthetic datasets in the real formats, a tiny_c4 Mask R-CNN
# pre-trained on the synthetic FEATURE-TASK inside the DAG, then every method of the paper on both
# synthetic TARGET-TASKs. Every key is described, with its default, in
# workflow/schemas/config.schema.yaml; docs/workflow.md explains the grid, and
# docs/method.md#departures lists where the tiny values below depart from the paper's.

# Outputs go to results/tiny/ and paper_figures/tiny/.
run: tiny

# Synthetic data (`fastsegm synth`); real data: synthetic.enabled false and datasets.<name>.root.
synthetic: {enabled: true, scale: tiny, seed: 0}
feature_dataset: synth_feature
target_datasets: [synth_ycbv, synth_ho3d]

# The FEATURE-TASK network: tiny_c4 pre-trained on synth_feature (PretrainConfig's defaults are the
# tiny scale's: fastsegm pretrain --help).
pretrain:
  preset: tiny_c4
  seed: 0
  settings:
    # At most 30 detections per test image (the paper's 100): an image holds at most 5 objects. On
    # synth_ycbv, Ours and full fine-tuning scored within 0.05 mAP with 100 and with 20, and Ours
    # predicted twice as fast with 20 (a mask per kept detection; the baselines keep ~21 anyway).
    # The network's own setting, so the kernel heads and the fine-tuned baselines on it keep as
    # many (docs/method.md#departures).
    # 64 RoIs per training image for the RoI heads' losses (tiny_c4's default: 128): every sampled
    # RoI runs through res5. After 700 steps with 128 RoIs the validation loss was still falling;
    # 1400 steps with 128 lifted Ours by 14 points on synth_ycbv and 7 on synth_ho3d at twice the
    # time, and 1400 steps with 64 (PretrainConfig's default steps) keep that gain on average at 1.2x
    # the time (three pre-training seeds each, docs/claims.md#pre-training-longer). Training
    # only; the fine-tuned baselines set their own count (baseline_settings).
    preset_options: {box_detections_per_img: 30, box_batch_size_per_image: 64}
    # The learning curve (results/tiny/models/pretrain_curve.csv, a figure of the report): the
    # validation losses on the 40 val images every 100 steps, outside the training clock.
    val_every: 100

# The bootstrap intervals of every test mAP redraw whole test videos (BOP scenes, HO-3D
# sequences), not single frames: the frames of one video err together, so redrawn one by one they
# give too narrow an interval (docs/evaluation.md#bootstrap-intervals-over-test-images). The
# synthetic test splits have 12 scenes and three sequences a class; the schema's default, image,
# suits a split with one video a class (the real HO-3D's).
bootstrap_unit: sequence

# Torch threads per job: one per job lets Snakemake run two jobs side by side on 2 cores.
threads: {pretrain: 2, train: 1, finetune: 1, predict: 1}

# The rows of the tables, in table order.
methods:
  ours:           {protocol: ours, head: falkon, label: Ours, color: "#d62728"}
  ours_serial:    {protocol: ours_serial, head: falkon, label: Ours Serial, color: "#ff7f0e"}
  oos:            {protocol: oos, head: falkon, label: O-OS, color: "#9467bd"}
  # Ours with other heads on the same features (docs/heads.md): the heads table and figure, three
  # trials like FALKON's rows (no claim uses them; a trial's Train Time was 7-11 s, 2026-12-21).
  # At the benchmark n_B only: the heads table compares them there, and each sweep point would
  # cost a prediction pass over the test images.
  ours_ridge:       {protocol: ours, head: ridge, label: Ours (ridge), color: "#8c564b", settings: {n_B: [10]}}
  ours_memory_bank: {protocol: ours, head: memory_bank, label: Ours (memory bank), color: "#e377c2",
                     settings: {n_B: [10]}}
  full:           {baseline: full, label: Mask R-CNN (full), color: "#1f77b4"}
  output_layers:  {baseline: output_layers, label: Mask R-CNN (output layers), color: "#2ca02c"}
  # Store features trains what output layers trains, from stored maps (the same numbers, less
  # time); no claim uses it, only the trade-off curves: one trial.
  store_features: {baseline: store_features, label: Mask R-CNN (store features), color: "#17becf", trials: 1}

# Ablations: the 1-epoch / stream-order shuffling ablation, the random-init control, Ours taught
# object by object (claim 7 and the false positives of Sec. VIII), Ours trained from a stream (the
# stream table and claim 5) and Ours trained on masks made from depth (synth_ho3d only: the set
# with depth frames).
variants:
  no_shuffle: [ours, full, output_layers]
  random_init: [ours]
  incremental: [ours]
  stream: [ours]
  depth_masks: [ours]

# The stream variant: the training frames at 10 per second, twice what the paper's robot sees
# (3) but the same share of the extraction's speed (about 20 frames per second on one core here
# against the paper's 14.7 on a GPU: the stream takes 20 s, not 67 s, of a core's time per trial).
stream: {rate_fps: 10, n_B: 2}

# Three trials of everything the tables and claims use; the budget curves and the control, which
# no claim decides on, run one, and so does the incremental replay: it scores the model after
# every object (about two minutes a trial on synth_ycbv), so claim 7 is decided on n = 1. The
# depth-mask variant decides no claim: one trial.
trials: 3
variant_trials: {budgets: 1, random_init: 1, incremental: 1, depth_masks: 1}

# The kernel-head methods' n_B sweep (the trade-off curves) and the n_B of the tables.
n_B: [2, 5, 10]
benchmark_n_B: 10
# The baselines' time budgets (seconds of training clock) for the trade-off curves.
budgets_s: [2, 5, 10]

protocol_settings:
  defaults:
    # Minibootstrap batch size: 500, not the paper's 2000. With 200 training images, n_B = 10 at
    # BS 2000 would ask 100 negatives per image and classifier (the paper's 11320 images ask 2).
    BS: 500
    extraction: {r: 0.3, float16: true}
    heads:
      # Nystrom centres below the paper's 1000 / 1000 / 500: a classifier sees a few thousand
      # samples here, and with M = 1000 the first fit interpolates its negatives so closely that
      # the Minibootstrap prunes nearly all of them as easy. sigma / lambda: tuned (below).
      rpn: {M: 300, sigma: 5, lambda: 1.0e-3}
      detection: {M: 300, sigma: 10, lambda: 1.0e-3}
      segmentation: {M: 200, sigma: 20, lambda: 1.0e-3}
  datasets:
    # Keyed by protocol (a method's own settings go in its methods row). Serial re-extracts F_d,
    # F_s per n_B (its proposals come from the On-line RPN of that n_B) and O-OS has no On-line
    # RPN: both run at the benchmark n_B, as the paper reports them.
    synth_ycbv:
      ours_serial: {n_B: [10]}
      oos: {n_B: [10]}
    synth_ho3d:
      ours_serial: {n_B: [10]}
      oos: {n_B: [10]}

# sigma / lambda per module, for each method on its own proposals, on the validation split.
tuning:
  enabled: true
  # Every kernel-head method, the other heads too: each on its own proposals and with its own
  # parameters (the FALKON methods: sigma below; ridge and the memory bank: their grids below).
  methods: [ours, ours_serial, oos, ours_ridge, ours_memory_bank]
  # Three widths per module, one lambda: in the earlier 4 x 3 sigma x lambda grid of this scale
  # lambda mattered far less than sigma, and each grid point costs a fit and a validation pass.
  sigma: [5, 10, 20]
  lambda: [1.0e-3]
  # The other heads' own parameters (two values each; three cost a memory-bank tuning job 114 s).
  grids:
    ridge: {penalty: [1.0e-3, 1.0]}
    memory_bank: {top_k: [1, 10]}
  n_B: 5

# The Mask R-CNN baselines at tiny scale (workflow/config/paper.yaml has the paper's; these
# depart from them because a tiny run has a few hundred steps instead of tens of thousands).
baseline_settings:
  lr: 0.01
  momentum: 0.9
  weight_decay: 1.0e-4
  batch_size: 1
  warmup_epochs: 0.1
  warmup_start_factor: 0.3333333333333333
  # One rule for weights and biases (paper.yaml: the authors' 2x LR, no decay, for biases): LR
  # 0.01 was chosen without the factor, and biases at 0.02 are untried at this scale.
  bias_lr_factor: 1
  bias_weight_decay: null
  # The authors' RPN training selection and box NMS: nothing about them is a size the tiny scale
  # must change, and the kernel heads' detections use NMS 0.3 too.
  rpn_pre_nms_top_n_train: 1000
  rpn_post_nms_top_n_train: 300
  box_nms_thresh: 0.3
  # 128 RoIs per training image (tiny_c4's default; the network was pre-trained with 64): 64
  # trained full fine-tuning 1.6x faster, but with 64 RoIs and 3 epochs of output layers the
  # baselines lost 4.6 (full) and 1.7 (output layers) points mAP50 segm on synth_ycbv and 10.2 and
  # 10.5 on synth_ho3d (3 trials, 2026-12-20).
  box_batch_size_per_image: 128
  epochs:
    synth_ycbv: {full: 2, output_layers: 4, store_features: 4}
    synth_ho3d: {full: 2, output_layers: 4, store_features: 4}
  checkpoint_every: 100

# The spread benchmark, `snakemake --cores 2 spread` (never part of `rule all`): tiny_c4
# pre-trained with each seed, Ours and the baselines trained on each network, then every mAP's
# spread across pre-training seeds and across trials, and each claim's verdict under each seed, in
# results/tiny/spread.csv, spread_claims.csv and spread.md (docs/workflow.md). Seed 0 is this run
# itself (pretrain.seed); seeds 1 and 2 are runs tiny_p1, tiny_p2 (results/tiny_p{s}/) of the
# methods and variants that decide claims 1-7: the five of claims 1-4, store features for claim
# 5's budget curve, the shuffling ablation (claim 6), the stream and the budget curves (claim 5)
# and the incremental replay (claim 7). The other heads, the random-init control and the depth
# masks decide no claim. After the tiny report: about two hours on 2 cores (measured 2026-12-21).
spread:
  pretrain_seeds: [0, 1, 2]
  methods: [ours, ours_serial, oos, full, output_layers, store_features]
  variants: [no_shuffle, budgets, stream, incremental]
