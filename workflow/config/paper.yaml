# The paper's experiments on the real datasets (YCB-Video and HO-3D), with torchvision's R-50-FPN
# Mask R-CNN pre-trained on COCO as the FEATURE-TASK network. Nothing is downloaded: give the data
# and the weights file on the command line (README.md, "Real data (paper scale)"):
#   snakemake --cores N --configfile workflow/config/paper.yaml \
#       --config ycbv_root=DIR ho3d_root=DIR coco_weights=FILE
# On a cluster add `--profile workflow/profiles/slurm`. Every key is described in
# workflow/schemas/config.schema.yaml; docs/workflow.md explains the grid,
# docs/method.md#hyper-parameters the settings, docs/data_formats.md#split-rules the splits.
run: paper
synthetic: {enabled: false}
target_datasets: [ycbv, ho3d]
datasets:
  ycbv: {}       # root: ycbv_root; keyframes: <root>/image_sets/keyframe.txt unless set here
  ho3d: {}       # root: ho3d_root
ycbv_root: null
ho3d_root: null
coco_weights: null   # maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth (torchvision's COCO_V1 weights)

# The COCO network is imported from the weights file, never trained here.
pretrain: {preset: r50_fpn, require_weights: true, seed: 0}
device: cuda
threads: {pretrain: 4, train: 4, finetune: 4, predict: 4}
# The bootstrap redraws test images: HO-3D's test split has one sequence per object, and
# redrawing videos would drop or repeat whole classes (docs/evaluation.md). The key holds for the
# whole run; YCB-Video's 12 test scenes alone would allow `sequence`.
bootstrap_unit: image

methods:
  ours:           {protocol: ours, head: falkon, label: Ours, color: "#d62728"}
  ours_serial:    {protocol: ours_serial, head: falkon, label: Ours Serial, color: "#ff7f0e"}
  oos:            {protocol: oos, head: falkon, label: O-OS, color: "#9467bd"}
  full:           {baseline: full, label: Mask R-CNN (full), color: "#1f77b4"}
  output_layers:  {baseline: output_layers, label: Mask R-CNN (output layers), color: "#2ca02c"}
  store_features: {baseline: store_features, label: Mask R-CNN (store features), color: "#17becf"}
variants:
  no_shuffle: [ours, full, output_layers]
  random_init: [ours]
  # The robot's setting (Sec. VII-VIII): Ours taught object by object (claim 7, the false
  # positives), from a 3 FPS stream (the stream table, claim 5), and on masks made from depth
  # (HO-3D only: YCB-Video's BOP layout is not read by `fastsegm depth-masks`).
  incremental: [ours]
  stream: [ours]
  depth_masks: [ours]
# The paper's stream: 3 frames per second, n_B = 2.
stream: {rate_fps: 3, n_B: 2}

# Three trials of every configuration, as the paper reports (mean +- std).
trials: 3
variant_trials: {budgets: 3, random_init: 1}
# Fig. 6, 7: Ours at n_B = 2..15; the tables at n_B 10 (YCB-Video) / 12 (HO-3D).
n_B: [2, 4, 6, 8, 10, 12, 15]
benchmark_n_B: 10
# The paper does not list its budgets; its text quotes ~20 s, ~50-75 s and 1 minute: a doubling
# grid from 15 s to 8 minutes samples the curves.
budgets_s: [15, 30, 60, 120, 240, 480]

protocol_settings:
  defaults:
    BS: 2000
    extraction: {r: 0.3, float16: true, shard_size: 250, batch_size: 1}
    heads:
      rpn: {M: 1000}
      detection: {M: 1000}
      segmentation: {M: 500}
  # The authors' sigma / lambda (cross-validated for their R-50-C4); with tuning enabled below they
  # are the starting point the tuned values replace.
  datasets:
    ycbv:
      ours:
        heads: {rpn: {lambda: 1.0e-3, sigma: 50}, detection: {lambda: 1.0e-5, sigma: 15},
                segmentation: {lambda: 1.0e-6, sigma: 10}}
      ours_serial:
        n_B: [8]
        benchmark_n_B: 8
        heads: {rpn: {lambda: 1.0e-3, sigma: 50}, detection: {lambda: 1.0e-5, sigma: 10},
                segmentation: {lambda: 1.0e-7, sigma: 25}}
      oos:
        n_B: [15]
        benchmark_n_B: 15
        heads: {detection: {lambda: 1.0e-5, sigma: 15}, segmentation: {lambda: 1.0e-6, sigma: 10}}
    ho3d:
      ours:
        benchmark_n_B: 12
        heads: {rpn: {lambda: 1.0e-4, sigma: 25}, detection: {lambda: 1.0e-4, sigma: 15},
                segmentation: {lambda: 1.0e-5, sigma: 5}}
      ours_serial:
        n_B: [7]
        benchmark_n_B: 7
        heads: {rpn: {lambda: 1.0e-4, sigma: 25}, detection: {lambda: 1.0e-4, sigma: 15},
                segmentation: {lambda: 1.0e-5, sigma: 5}}
      oos:
        n_B: [15]
        benchmark_n_B: 15
        heads: {detection: {lambda: 1.0e-5, sigma: 25}, segmentation: {lambda: 1.0e-6, sigma: 20}}

# sigma / lambda depend on the backbone: R-50-FPN is not the authors' R-50-C4, so each method is
# cross-validated on its validation split (the paper's Sec. IV-A procedure).
tuning:
  enabled: true
  methods: [ours, ours_serial, oos]
  sigma: [5, 10, 15, 25, 50]
  lambda: [1.0e-3, 1.0e-5, 1.0e-7]
  n_B: null

# The authors' Mask R-CNN settings (SGD, LR 5e-4, 500 warm-up iterations from 1/3, no decay) and,
# where the paper is silent, their maskrcnn-benchmark values (docs/method.md#baselines).
baseline_settings:
  lr: 5.0e-4
  momentum: 0.9
  weight_decay: 1.0e-4
  batch_size: 1
  warmup_iterations: 500
  warmup_start_factor: 0.3333333333333333
  # maskrcnn-benchmark's parameter groups: biases at 2x the LR, without weight decay.
  bias_lr_factor: 2
  bias_weight_decay: 0.0
  # The RPN's training-mode selection per image (torchvision's would be 2000 / 2000) and the box
  # predictor's test-time NMS (torchvision's 0.5), as in the authors' fine-tuning configs.
  rpn_pre_nms_top_n_train: 1000
  rpn_post_nms_top_n_train: 300
  box_nms_thresh: 0.3
  epochs:
    ycbv: {full: 3, output_layers: 8, store_features: 8}
    ho3d: {full: 1, output_layers: 6, store_features: 6}
  checkpoint_every: 2000
