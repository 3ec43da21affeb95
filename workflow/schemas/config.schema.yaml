$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  Configuration of the fastsegm workflow. Every key is described here with its default (the tiny
  scale's); unknown keys are rejected. `fastsegm.plan.check_config` applies it before any job runs,
  and the message of a bad value names the key. docs/workflow.md explains the grid.
type: object
additionalProperties: false
$defs:
  positive_int: {type: integer, minimum: 1}
  n_B_list:
    type: array
    items: {type: integer, minimum: 1}
    minItems: 1
  head_module:
    type: object
    description: Settings of one on-line module's learners (fastsegm.heads config).
    additionalProperties: false
    properties:
      classifier: {type: string, description: Registered head name (usually set by the method's `head` key).}
      sigma: {type: number, exclusiveMinimum: 0, description: Gaussian kernel width on the normalised features.}
      lambda: {type: number, minimum: 0, description: Classifier penalty (as in the falkon library).}
      M: {type: integer, minimum: 1, description: Nystrom centres.}
      maxiter: {type: integer, minimum: 1, description: Conjugate-gradient iterations.}
      center_selection: {type: string, enum: [balanced, uniform], description: How centres are drawn.}
      classifier_options: {type: object, description: Extra settings a registered head reads.}
      reg_lambda: {type: number, minimum: 0, description: RLS box-regressor penalty (RPN and detection).}
      easy_threshold: {type: number, description: Minibootstrap pruning threshold (score below = easy).}
      hard_threshold: {type: number, description: Minibootstrap hard-negative threshold (score above = hard).}
  protocol_section:
    type: object
    description: Settings of the kernel-head protocols (a method config section; fastsegm train --help).
    additionalProperties: false
    properties:
      BS: {$ref: "#/$defs/positive_int", description: Minibootstrap batch size (negatives per batch and classifier).}
      n_B: {$ref: "#/$defs/n_B_list", description: The n_B sweep (one extraction at the largest serves all).}
      benchmark_n_B: {$ref: "#/$defs/positive_int", description: The n_B the tables and claims report.}
      extraction:
        type: object
        description: Feature extraction and sampling settings (fastsegm extract).
        additionalProperties: false
        properties:
          r: {type: number, exclusiveMinimum: 0, maximum: 1, description: Fraction of mask pixels kept per instance.}
          float16: {type: boolean, description: Store the cache in float16.}
          shard_size: {$ref: "#/$defs/positive_int", description: Images per cache shard.}
          batch_size: {$ref: "#/$defs/positive_int", description: Images per forward pass.}
          rpn_pos_iou: {type: number, description: Anchor positive IoU (> 0.7).}
          rpn_neg_iou: {type: number, description: Anchor negative IoU (< 0.3).}
          rpn_reg_iou: {type: [number, "null"], description: Regression sample IoU (null = the positives).}
          det_pos_iou: {type: number, description: RoI positive IoU (> 0.6).}
          det_neg_iou: {type: number, description: RoI negative IoU (< 0.3).}
          det_positives:
            type: string
            enum: [iou, gt]
            description: >-
              The detection classifiers' positives (default iou): iou = the RoIs above det_pos_iou
              (the paper, also the regression samples); gt = the GT boxes only (the authors' code;
              the RoIs above det_pos_iou are then the regression samples alone).
          pre_nms_top_n: {$ref: "#/$defs/positive_int", description: Proposals before NMS.}
          post_nms_top_n: {$ref: "#/$defs/positive_int", description: Proposals after NMS.}
          nms_thresh: {type: number, description: Proposal NMS IoU.}
      heads:
        type: object
        description: Learners of the three on-line modules.
        additionalProperties: false
        properties:
          rpn: {$ref: "#/$defs/head_module"}
          detection: {$ref: "#/$defs/head_module"}
          segmentation: {$ref: "#/$defs/head_module"}
          normalization:
            type: object
            additionalProperties: false
            description: Feature normalisation (x - mu) * target_norm / m.
            properties:
              target_norm: {type: number, exclusiveMinimum: 0, description: "Norm the features are scaled to (default 20)."}
              centred: {type: boolean, description: "m from centred vectors (false: the authors' raw norm)."}
          seed: {type: [integer, "null"], description: Base seed of the classifiers (null = the trial's).}
  baseline_section:
    type: object
    description: Settings of the Mask R-CNN baselines (fastsegm finetune --help).
    additionalProperties: false
    properties:
      lr: {type: number, exclusiveMinimum: 0, description: SGD learning rate after the warm-up.}
      momentum: {type: number, minimum: 0, description: SGD momentum.}
      weight_decay: {type: number, minimum: 0, description: L2 weight decay.}
      batch_size: {$ref: "#/$defs/positive_int", description: Images per step.}
      warmup_iterations: {type: integer, minimum: 0, description: Linear warm-up steps.}
      warmup_epochs: {type: [number, "null"], minimum: 0, description: Warm-up as a fraction of an epoch (wins over warmup_iterations).}
      warmup_start_factor: {type: number, exclusiveMinimum: 0, maximum: 1, description: Warm-up starts at lr times this.}
      epochs:
        description: "Maximum epochs (the best validation epoch is kept): a number, or {dataset: {baseline: N}, default: N}."
        oneOf:
          - {$ref: "#/$defs/positive_int"}
          - type: object
            additionalProperties:
              oneOf:
                - {$ref: "#/$defs/positive_int"}
                - type: object
                  additionalProperties: {$ref: "#/$defs/positive_int"}
      budget_max_epochs: {$ref: "#/$defs/positive_int", description: Epoch cap of a time-budget run.}
      grad_clip_norm: {type: [number, "null"], description: Gradient-norm clipping (null = off).}
      checkpoint_every: {$ref: "#/$defs/positive_int", description: Iterations between resumable checkpoints.}
      store_dtype: {type: string, enum: [float32, float16, bfloat16], description: dtype of store_features' maps.}
      bias_lr_factor:
        type: number
        exclusiveMinimum: 0
        description: >-
          The biases train at lr times this (default 2, maskrcnn-benchmark's BIAS_LR_FACTOR, as
          the authors; default.yaml and micro.yaml set 1).
      bias_weight_decay:
        type: [number, "null"]
        minimum: 0
        description: >-
          Weight decay of the biases (default 0, maskrcnn-benchmark's WEIGHT_DECAY_BIAS, as the
          authors; null = weight_decay, what default.yaml and micro.yaml set).
      rpn_pre_nms_top_n_train:
        type: [integer, "null"]
        minimum: 1
        description: >-
          RPN proposals kept before NMS per training image, per level with FPN (default 1000, the
          authors'; null = the network's, torchvision's 2000 for the R-50 presets).
      rpn_post_nms_top_n_train:
        type: [integer, "null"]
        minimum: 1
        description: >-
          RPN proposals kept after NMS per training image (default 300, the authors'; null = the
          network's, torchvision's 2000 for the R-50 presets, 500 for tiny_c4).
      box_nms_thresh:
        type: [number, "null"]
        exclusiveMinimum: 0
        maximum: 1
        description: >-
          Per-class NMS IoU of the fine-tuned box predictor at test time (default 0.3, the
          authors' and the kernel heads'; null = the network's, torchvision's 0.5).
      box_batch_size_per_image:
        type: [integer, "null"]
        minimum: 1
        description: >-
          RoIs sampled per training image for the box and mask losses (default null = the
          network's: 512 for the R-50 presets, the authors' and torchvision's; 128 for tiny_c4).
properties:
  run:
    type: string
    pattern: "^[A-Za-z0-9_.-]+$"
    description: Name of the run; outputs go to results/{run}/ and paper_figures/{run}/.
    default: tiny
  seed:
    type: integer
    description: Seed of trial 0; trial t uses seed + t (its sampling, its order, its heads).
    default: 0
  synthetic:
    type: object
    additionalProperties: false
    description: Write the synthetic datasets with `fastsegm synth` instead of reading real data.
    default: {}
    properties:
      enabled: {type: boolean, default: true, description: Use synthetic datasets.}
      scale: {type: string, enum: [micro, tiny], default: tiny, description: Size of the synthetic sets.}
      seed: {type: integer, default: 0, description: Seed of the generator (deterministic output).}
  target_datasets:
    type: array
    items: {type: string}
    minItems: 1
    description: TARGET-TASK manifest names (data_manifests/<name>.yaml) to run.
    default: [synth_ycbv, synth_ho3d]
  feature_dataset:
    type: string
    description: FEATURE-TASK manifest name used for pre-training (unused when weights are given).
    default: synth_feature
  datasets:
    type: object
    description: "Per-dataset settings for real data, e.g. {ycbv: {root: /data/ycbv}}."
    default: {}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        root: {type: string, description: Dataset root folder.}
        keyframes: {type: string, description: YCB-Video keyframe list (image_sets/keyframe.txt).}
        val_list: {type: string, description: A published validation list to use instead of the seeded draw.}
  ycbv_root: {type: [string, "null"], default: null, description: "Shortcut for datasets.ycbv.root (`--config ycbv_root=DIR`)."}
  ho3d_root: {type: [string, "null"], default: null, description: "Shortcut for datasets.ho3d.root (`--config ho3d_root=DIR`)."}
  coco_weights: {type: [string, "null"], default: null, description: "Shortcut for pretrain.weights: the COCO Mask R-CNN weights file."}
  device: {type: [string, "null"], default: null, description: "torch device of every job (null: cuda when available, else cpu)."}
  bootstrap_unit:
    enum: [image, sequence]
    default: image
    description: >-
      What the bootstrap intervals of the test metrics redraw (`fastsegm evaluate --bootstrap-unit`):
      single test images, or whole videos (BOP scenes, HO-3D sequences), whose frames err together
      (docs/evaluation.md#bootstrap-intervals-over-test-images).
  threads:
    type: object
    additionalProperties: false
    description: Torch threads of one job of each step (Snakemake runs jobs side by side on the cores).
    default: {}
    properties:
      pretrain: {$ref: "#/$defs/positive_int", default: 2, description: Threads of the pre-training job (it runs alone).}
      train: {$ref: "#/$defs/positive_int", default: 1, description: Threads of a train_method / tune_method job.}
      finetune: {$ref: "#/$defs/positive_int", default: 1, description: Threads of a finetune_baseline job.}
      predict: {$ref: "#/$defs/positive_int", default: 1, description: Threads of a predict_models job.}
  pretrain:
    type: object
    additionalProperties: false
    description: The FEATURE-TASK network.
    default: {}
    properties:
      preset: {type: string, enum: [tiny_c4, r50_c4, r50_fpn], default: tiny_c4, description: Backbone preset.}
      weights: {type: [string, "null"], default: null, description: "A weights file used as the FEATURE-TASK model (no pre-training)."}
      require_weights: {type: boolean, default: false, description: "Stop unless a weights file is given (paper scale)."}
      seed: {type: integer, default: 0, description: Seed of the pre-training.}
      settings:
        type: object
        additionalProperties: false
        description: PretrainConfig fields (fastsegm pretrain --config).
        default: {}
        properties:
          iterations: {$ref: "#/$defs/positive_int", description: "Optimizer steps (default 1400)."}
          epochs: {type: [number, "null"], description: "Epochs instead of iterations (default null)."}
          batch_size: {$ref: "#/$defs/positive_int", description: "Images per step (default 4)."}
          lr: {type: number, exclusiveMinimum: 0, description: "AdamW learning rate after the warm-up (default 2e-3)."}
          weight_decay: {type: number, minimum: 0, description: "AdamW decoupled weight decay (default 1e-4)."}
          warmup_iterations: {type: integer, minimum: 0, description: "Linear warm-up steps (default 50)."}
          warmup_start_factor: {type: number, exclusiveMinimum: 0, maximum: 1, description: "Warm-up starts at lr times this (default 0.1)."}
          final_lr_factor: {type: number, minimum: 0, maximum: 1, description: "The cosine ends at lr times this (default 0.05)."}
          grad_clip_norm: {type: [number, "null"], description: "Gradient-norm clipping, null = off (default 10)."}
          hflip: {type: boolean, description: "Random horizontal flips of the FEATURE-TASK images (default true)."}
          checkpoint_every: {$ref: "#/$defs/positive_int", description: "Steps between resumable checkpoints (default 100)."}
          log_every: {$ref: "#/$defs/positive_int", description: "Steps between loss records (default 10)."}
          val_every: {type: [integer, "null"], minimum: 1, description: "Steps between validation-loss records on the FEATURE-TASK val split, the learning curve of pretrain_curve.csv (default null - at the end only)."}
          preset_options: {type: object, description: Options of the preset builder (widths, samplers).}
  methods:
    type: object
    minProperties: 1
    description: >-
      The rows of the tables, in table order: a kernel-head method ({protocol, head}) or a Mask R-CNN
      baseline ({baseline}); `label` and `color` are how the report shows it; `settings` overrides
      protocol_settings / baseline_settings for this method only.
    default:
      ours: {protocol: ours, head: falkon, label: Ours, color: "#d62728"}
      ours_serial: {protocol: ours_serial, head: falkon, label: Ours Serial, color: "#ff7f0e"}
      oos: {protocol: oos, head: falkon, label: O-OS, color: "#9467bd"}
      full: {baseline: full, label: Mask R-CNN (full), color: "#1f77b4"}
      output_layers: {baseline: output_layers, label: Mask R-CNN (output layers), color: "#2ca02c"}
      store_features: {baseline: store_features, label: Mask R-CNN (store features), color: "#17becf", trials: 1}
    propertyNames: {pattern: "^[a-z][a-z0-9_]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        protocol: {type: string, description: "ours, ours_serial, oos (or a plugin protocol)."}
        head: {type: string, description: "Registered classifier head of every module (default falkon)."}
        baseline: {type: string, enum: [full, output_layers, store_features], description: Which Mask R-CNN baseline the row runs.}
        label: {type: string, description: The method's name in tables and figures.}
        color: {type: string, description: Matplotlib colour of the method in figures.}
        settings: {type: object, description: Overrides of this method's settings (same keys as protocol_settings.defaults or baseline_settings).}
        trials: {$ref: "#/$defs/positive_int", description: "This method's trials (default: trials), e.g. fewer for a row no claim uses."}
      oneOf:
        - required: [protocol]
          not: {required: [baseline]}
        - required: [baseline]
          not: {anyOf: [{required: [protocol]}, {required: [head]}]}
      # A method's own settings are checked with the keys of its kind.
      if: {required: [protocol]}
      then: {properties: {settings: {$ref: "#/$defs/protocol_section"}}}
      else: {properties: {settings: {$ref: "#/$defs/baseline_section"}}}
  variants:
    type: object
    additionalProperties: false
    description: The ablations, each a list of methods it runs for.
    default: {no_shuffle: [ours, full, output_layers], random_init: [ours]}
    properties:
      no_shuffle:
        type: array
        items: {type: string}
        default: []
        description: "Kernel heads: negatives in stream order (no Stage-2 shuffle); baselines: 1 epoch in stream order."
      random_init:
        type: array
        items: {type: string}
        default: []
        description: The control on a randomly initialised network of the same preset (the features matter).
      incremental:
        type: array
        items: {type: string}
        default: []
        description: >-
          Methods of protocol ours also taught object by object (`fastsegm incremental`, Alg. 2 and 3),
          scored after each object and, at the end, against the same method trained in one batch (claim 7);
          after each object it also counts the old classes' false positives on the new one (Sec. VIII).
      stream:
        type: array
        items: {type: string}
        default: []
        description: >-
          Methods of protocol ours also trained from a stream (`fastsegm stream`, Sec. VII): the training
          frames arrive at `stream.rate_fps`, features are extracted while they arrive, and the time from the
          last frame to a ready model is measured (the stream table and claim 5 use it).
      depth_masks:
        type: array
        items: {type: string}
        default: []
        description: >-
          Kernel-head methods also trained on masks made from depth (`fastsegm depth-masks`: the closest
          blob, kept when coherent with its neighbours), scored on the true test masks; only on datasets
          with depth frames in HO-3D's layout.
  stream:
    type: object
    additionalProperties: false
    default: {}
    description: The stream variant's acquisition (docs/robot.md#stream-based-training).
    properties:
      rate_fps:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 3
        description: "Frames per second of the stream (the paper's robot: 3); null - as fast as frames are read."
      n_B:
        $ref: "#/$defs/positive_int"
        default: 2
        description: The Minibootstrap batches of the stream's model (the paper's stream setting, Sec. VII, n_B = 2).
      queue:
        $ref: "#/$defs/positive_int"
        default: 4
        description: Frames the acquisition queue holds; a full queue is extraction falling behind.
  trials:
    $ref: "#/$defs/positive_int"
    default: 3
    description: Trials of every configuration (each its own seed and extraction).
  variant_trials:
    type: object
    additionalProperties: false
    default: {budgets: 1, random_init: 1}
    description: Fewer trials for the configurations no claim decides on (the budget curves, the control).
    properties:
      base: {$ref: "#/$defs/positive_int", description: "Trials of the methods' own configurations (default: trials)."}
      no_shuffle: {$ref: "#/$defs/positive_int", description: "Trials of the no-shuffle ablation (default: trials)."}
      random_init: {$ref: "#/$defs/positive_int", description: "Trials of the random-init control (default: trials)."}
      incremental: {$ref: "#/$defs/positive_int", description: "Trials of the incremental replay (default: trials)."}
      stream: {$ref: "#/$defs/positive_int", description: "Trials of the stream runs (default: trials)."}
      depth_masks: {$ref: "#/$defs/positive_int", description: "Trials of the depth-mask variant (default: trials)."}
      budgets: {$ref: "#/$defs/positive_int", description: "Trials of the baselines' budget curves (default: trials)."}
  n_B:
    $ref: "#/$defs/n_B_list"
    default: [2, 5, 10]
    description: The kernel-head methods' n_B sweep (protocol_settings may override per dataset and protocol).
  benchmark_n_B:
    $ref: "#/$defs/positive_int"
    default: 10
    description: The n_B of the tables and claims (protocol_settings may override).
  budgets_s:
    type: array
    items: {type: number, exclusiveMinimum: 0}
    default: [2, 5, 10]
    description: Training-clock budgets (s) at which each baseline is evaluated for the trade-off curves ([] = none).
  protocol_settings:
    type: object
    additionalProperties: false
    default: {}
    description: "The kernel-head settings: defaults < datasets.D.all < datasets.D.<protocol> < methods.M.settings."
    properties:
      defaults: {$ref: "#/$defs/protocol_section", default: {}}
      datasets:
        type: object
        default: {}
        description: "Per dataset: `all` (every protocol) or a protocol's name -> settings that override defaults."
        additionalProperties:
          type: object
          additionalProperties: {$ref: "#/$defs/protocol_section"}
  baseline_settings:
    $ref: "#/$defs/baseline_section"
    default: {}
  contact_sheet:
    type: array
    items: {type: string}
    default: [ours, full]
    description: >-
      The methods whose test predictions the report draws side by side (first trial, benchmark
      configuration), one contact sheet per target dataset ([] = none).
  tuning:
    type: object
    additionalProperties: false
    default: {}
    description: Cross-validation of sigma / lambda per module, for each method, on the validation split.
    properties:
      enabled: {type: boolean, default: true, description: Tune (false - train with the settings as given).}
      methods:
        type: array
        items: {type: string}
        default: [ours, ours_serial, oos]
        description: The methods tuned (each on its own proposals).
      sigma: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1, default: [5, 10, 20], description: sigma grid.}
      lambda: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1, default: [1.0e-3], description: lambda grid.}
      grids:
        type: object
        default: {}
        description: >-
          The grid of each head other than falkon, by head name: its own parameters and their values,
          e.g. `memory_bank: {top_k: [1, 10]}` (docs/heads.md#tuning-a-head). A tuned method whose
          head is not falkon is searched over its head's grid (the product of the listed values)
          instead of sigma x lambda; a head without a grid here cannot be tuned.
        additionalProperties:
          type: object
          minProperties: 1
          additionalProperties: {type: array, minItems: 1}
      n_B: {type: [integer, "null"], minimum: 1, default: null, description: "n_B to tune at (null - the benchmark n_B)."}
      val_images:
        type: [integer, "null"]
        minimum: 1
        default: null
        description: "Validation images each grid point is scored on, evenly spaced over the split (null - all)."
      seed: {type: integer, default: 0, description: Seed of the tuning run's extraction.}
  spread:
    type: object
    additionalProperties: false
    default: {}
    description: "The `spread` target (not part of `rule all`): every mAP's spread across pre-training seeds and trials (docs/workflow.md)."
    properties:
      pretrain_seeds:
        type: [array, "null"]
        items: {type: integer}
        minItems: 1
        default: null
        description: "Pre-training seeds; several run the grid once per seed as run {run}_p{s} (null - just pretrain.seed: the run's own trials)."
      methods:
        type: [array, "null"]
        items: {type: string}
        default: null
        description: "The methods of each seed's grid (null - every method)."
      variants:
        type: [array, "null"]
        items: {type: string, enum: [no_shuffle, random_init, incremental, stream, depth_masks, budgets]}
        default: null
        description: "The ablations of each seed's grid besides the base configurations; budgets is the baselines' budget curve (null - every one)."
required: [run]
