# The micro scale: the test suite runs every rule of the DAG on a handful of synthetic images
# (tests/workflow). Results mean nothing at this size; the run checks the wiring, the files and
# the determinism. Every key is described in workflow/schemas/config.schema.yaml.
run: micro
synthetic: {enabled: true, scale: micro, seed: 0}
feature_dataset: synth_feature
target_datasets: [synth_ycbv]

pretrain:
  preset: tiny_c4
  seed: 0
  settings:
    # 100 steps (10.6 s for 150 measured): the micro run checks the plumbing, and its pre-training
    # is the one job nothing runs beside.
    iterations: 100
    batch_size: 2
    warmup_iterations: 10
    checkpoint_every: 1000
    # tiny_c4 at micro width: a fraction of a second per step on one core.
    preset_options: {width: 32, head_width: 64, bottleneck: 16, mask_width: 16,
                     rpn_post_nms_top_n_train: 100, box_batch_size_per_image: 32}

threads: {pretrain: 1, train: 1, finetune: 1, predict: 1}
# As the tiny scale: the bootstrap redraws test videos (two scenes here: the wiring, not the widths).
bootstrap_unit: sequence

methods:
  # Two trials of Ours (the mean +- std and per-trial seeds are wired), one of everything else:
  # each job costs seconds of torch start-up alone.
  ours:           {protocol: ours, head: falkon, label: Ours, trials: 2}
  ours_serial:    {protocol: ours_serial, head: falkon, label: Ours Serial}
  oos:            {protocol: oos, head: falkon, label: O-OS}
  full:           {baseline: full, label: Mask R-CNN (full)}
  output_layers:  {baseline: output_layers, label: Mask R-CNN (output layers)}
  store_features: {baseline: store_features, label: Mask R-CNN (store features)}
variants:
  no_shuffle: [ours, full]
  random_init: [ours]
  incremental: [ours]
  stream: [ours]
  # Runs where a target has depth frames (synth_ho3d); the micro run's synth_ycbv has none, so
  # tests/workflow checks its jobs with a dry run of a synth_ho3d micro config.
  depth_masks: [ours]
# Frames as fast as they are read: the micro stream measures, it does not wait.
stream: {rate_fps: null, n_B: 2}

trials: 1
variant_trials: {budgets: 1, random_init: 1, no_shuffle: 1, incremental: 1, stream: 1, depth_masks: 1}
n_B: [2, 3]
benchmark_n_B: 3
budgets_s: [0.5, 1]

protocol_settings:
  defaults:
    BS: 50
    heads: {rpn: {M: 100}, detection: {M: 100}, segmentation: {M: 100}}
  datasets:
    synth_ycbv:
      ours_serial: {n_B: [3]}
      oos: {n_B: [3]}

tuning:
  enabled: true
  methods: [ours]
  sigma: [10, 20]
  lambda: [1.0e-3]
  n_B: 2
  # 12 of the 40 validation images: the grid's seven validation passes were the micro run's
  # longest job (30 s of its 3 minutes).
  val_images: 12

baseline_settings:
  lr: 0.01
  warmup_epochs: 0.1
  bias_lr_factor: 1        # as default.yaml
  bias_weight_decay: null
  epochs: 1
  checkpoint_every: 1000
