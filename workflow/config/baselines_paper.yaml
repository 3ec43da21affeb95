# Mask R-CNN baselines at the paper's scale (SPEC.md s7, Sec. IV-A, App. C): the authors' settings.
# Read by `fastsegm finetune --config`; the tiny scale's counterpart is baselines_tiny.yaml.

# SGD learning rate after the warm-up (authors' config), no decay afterwards.
lr: 5.0e-4
# SGD momentum (authors' config).
momentum: 0.9
# L2 weight decay on every trained parameter (authors' config).
weight_decay: 1.0e-4
# Images per step (authors' config: 1).
batch_size: 1
# Linear warm-up over 500 iterations starting at lr / 3 (authors' config).
warmup_iterations: 500
warmup_start_factor: 0.3333333333333333
# Maximum epochs per dataset and baseline; the epoch with the best validation mAP50 segm is kept.
# YCB-Video: full 3, output layers 8; HO-3D: full 1, output layers 6 (SPEC.md s7). The paper gives
# no count for store features (it appears only in the time-budget curves of Sec. VII): it trains the
# same layers as output layers, so it gets the same count.
epochs:
  ycbv: {full: 3, output_layers: 8, store_features: 8}
  ho3d: {full: 1, output_layers: 6, store_features: 6}
# A resumable checkpoint every this many iterations (an epoch is 11320 / 20156 iterations).
checkpoint_every: 2000
# Budgets (seconds of training clock) of the trade-off curves (Fig. 6, 7), for the workflow to pass
# as `--time-budget`. The paper does not list
# them; its text quotes ~20 s (Ours at n_B = 2), ~50-75 s (full matching Ours) and 1 minute, so the
# curve is sampled from 15 s to 8 minutes on a doubling grid.
time_budgets: [15, 30, 60, 120, 240, 480]
