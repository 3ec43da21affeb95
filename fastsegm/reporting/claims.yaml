# The paper's claims, as checks the report decides from each run's own numbers, per dataset. Edit
# the comparators and tolerances here; the report prints which numbers decided each. What each
# claim means and how a check is decided: docs/claims.md.
#
# Cells name the paper's methods (roles): `ours`, `ours_serial`, `oos` (protocols with the falkon
# head), `full`, `output_layers`, `store_features` (baselines) are benchmark configurations;
# `<baseline>@one_epoch` and `<baseline>@no_shuffle` the shuffling ablation (1 epoch with / without
# shuffling); `ours@no_shuffle` Ours without the Stage-2 shuffle; `ours@incremental` Ours taught
# object by object (its final model). Each is the cell of
# the method of the methods file that plays that role, so a method with another head (e.g. a ridge
# `ours_ridge`) is in the tables but never decides a claim.
# Values: mAP50_bbox, mAP50_segm, mAP70_bbox, mAP70_segm (percent), train_time_s, after_acquisition_s.
#
# Check kinds:
#   compare: left.value OP scale * right.value + offset   (offset: a number, "tol" or "-tol")
#   within:  |left.value - right.value| <= tol
#   highest: cell.value OP the largest value among `among`; "partial" while some of them have no data
#   stream:  at the stream time of `cell` with n_B = `n_B` (its stream run's time from the last frame to a
#            ready model, `cell@stream`; without one, its n_B point's time after acquisition), cell.value
#            OP the value of each baseline's trade-off point nearest in time; "partial" while a baseline
#            has no timed point
#   for_each: repeat the check with {method} replaced by each name.
#   interval: disjoint (compare / highest / stream checks of mAPs): the check that one mAP is higher (or
#            lower) than another also needs their bootstrap 95 % intervals over the test set not to overlap
#            (the higher one's low bound above the other's high bound); without intervals in the files it
#            is decided on the means alone. Checks that two numbers are close ("within", ">= ... - tol")
#            keep their tolerance: overlapping intervals cannot show that two mAPs are equal.
# mAPs are compared by their mean over trials, times by their median. A cell that stands in for a
# configuration that was not run (the largest n_B or budget filling the benchmark row) decides nothing.
# A claim holds when all its checks hold, does not hold when one fails, is "not run" when no check
# was decided, and "partial" otherwise. A verdict resting on one trial is printed with "n = 1".

tolerance:
  floor: 1.0            # points; tol = max(floor, the larger std of the two cells compared)
  std: larger           # larger | none (tol = floor)

claims:
  - id: "1"
    text: "Ours' segm50 >= output layers' segm50 - 3, and Ours' train time <= 1/5 of output layers'."
    checks:
      - {kind: compare, left: {cell: ours, value: mAP50_segm}, op: ">=", right: {cell: output_layers, value: mAP50_segm}, offset: -3}
      - {kind: compare, left: {cell: ours, value: train_time_s}, op: "<=", right: {cell: output_layers, value: train_time_s}, scale: 0.2}
  - id: "2"
    text: "Mask R-CNN (full) has the highest segm50 of all methods, and its train time is >= 2x Ours'."
    checks:
      - {kind: highest, cell: full, value: mAP50_segm, op: ">", among: [ours, ours_serial, oos, output_layers, store_features], interval: disjoint}
      - {kind: compare, left: {cell: full, value: train_time_s}, op: ">=", right: {cell: ours, value: train_time_s}, scale: 2}
  - id: "3"
    text: "Ours' segm50 >= O-OS' segm50 + tol, with train time <= 1.5x O-OS'."
    checks:
      - {kind: compare, left: {cell: ours, value: mAP50_segm}, op: ">=", right: {cell: oos, value: mAP50_segm}, offset: tol, interval: disjoint}
      - {kind: compare, left: {cell: ours, value: train_time_s}, op: "<=", right: {cell: oos, value: train_time_s}, scale: 1.5}
  - id: "4"
    text: "Ours Serial's segm50 >= Ours' segm50 - tol, and Serial's train time > Ours'."
    checks:
      - {kind: compare, left: {cell: ours_serial, value: mAP50_segm}, op: ">=", right: {cell: ours, value: mAP50_segm}, offset: -tol}
      - {kind: compare, left: {cell: ours_serial, value: train_time_s}, op: ">", right: {cell: ours, value: train_time_s}}
  - id: "5"
    text: "At Ours' time after acquisition with n_B = 2, Ours' segm50 exceeds every baseline's segm50 at the nearest budget."
    checks:
      - {kind: stream, cell: ours, n_B: 2, value: mAP50_segm, op: ">", baselines: [full, output_layers, store_features], interval: disjoint}
  - id: "6"
    text: "Trained one epoch without shuffling, each baseline loses >= 10 points segm50 against shuffled, while Ours without the Stage-2 shuffle stays within tol of Ours."
    checks:
      - {kind: compare, for_each: [full, output_layers], left: {cell: "{method}@no_shuffle", value: mAP50_segm}, op: "<=", right: {cell: "{method}@one_epoch", value: mAP50_segm}, offset: -10, interval: disjoint}
      - {kind: within, left: {cell: ours@no_shuffle, value: mAP50_segm}, right: {cell: ours, value: mAP50_segm}}
  - id: "7"
    text: "Incremental training after all objects is within tol of batch training on the same data."
    checks:
      - {kind: within, left: {cell: ours@incremental, value: mAP50_segm}, right: {cell: ours, value: mAP50_segm}}
