# The numbers of "Learn Fast, Segment Well" (Ceola et al., IEEE T-RO 2022), transcribed from the
# LaTeX tables of the paper. Mean +- std over 3 runs on a Quadro RTX 6000; mAPs in percent (PASCAL
# VOC 2007, 11-point), train times as printed in the paper. The report prints these beside every
# measured number; a synthetic dataset (synth_ycbv, synth_ho3d) is compared with its real counterpart.
#
# Each metric is [mean, std]. Tab. I-VI print the same numbers for the same method and dataset
# (Tab. I = rows of Tab. III and V, Tab. II = rows of Tab. IV and VI; checked against the LaTeX), so
# each method appears once per dataset under `benchmark`; `tables` says which paper table shows it.

source: "Ceola et al., Learn Fast, Segment Well: Fast Object Segmentation Learning on the iCub Robot, IEEE T-RO 2022"
hardware: "Quadro RTX 6000"
trials: 3

datasets:
  ycbv: "YCB-Video"
  ho3d: "HO-3D"

# Which real dataset's numbers a dataset of a run is compared with.
counterparts:
  ycbv: ycbv
  synth_ycbv: ycbv
  ho3d: ho3d
  synth_ho3d: ho3d

benchmark:
  ycbv:
    full:          {mAP50_bbox: [89.66, 0.47], mAP50_segm: [91.26, 0.56], mAP70_bbox: [84.67, 0.81], mAP70_segm: [80.26, 0.59], train_time: "1h 35m 42s"}
    output_layers: {mAP50_bbox: [84.51, 0.40], mAP50_segm: [81.70, 0.17], mAP70_bbox: [75.81, 0.30], mAP70_segm: [70.46, 0.24], train_time: "2h 57m 12s"}
    ours_serial:   {mAP50_bbox: [83.97, 0.59], mAP50_segm: [83.00, 0.78], mAP70_bbox: [75.06, 0.88], mAP70_segm: [69.12, 0.56], train_time: "24m 42s"}
    ours:          {mAP50_bbox: [83.66, 0.84], mAP50_segm: [83.06, 0.92], mAP70_bbox: [72.97, 1.02], mAP70_segm: [68.11, 0.29], train_time: "13m 53s"}
    oos:           {mAP50_bbox: [76.15, 0.31], mAP50_segm: [74.44, 0.11], mAP70_bbox: [68.06, 0.34], mAP70_segm: [63.90, 0.36], train_time: "11m 14s"}
  ho3d:
    full:          {mAP50_bbox: [92.21, 0.88], mAP50_segm: [90.70, 0.17], mAP70_bbox: [86.73, 0.71], mAP70_segm: [77.25, 0.62], train_time: "38m 38s"}
    output_layers: {mAP50_bbox: [88.05, 0.32], mAP50_segm: [86.11, 0.29], mAP70_bbox: [74.75, 0.19], mAP70_segm: [65.04, 0.62], train_time: "1h 50m 33s"}
    ours_serial:   {mAP50_bbox: [88.70, 0.43], mAP50_segm: [87.87, 0.37], mAP70_bbox: [71.65, 0.93], mAP70_segm: [64.76, 0.70], train_time: "37m 18s"}
    ours:          {mAP50_bbox: [83.63, 1.64], mAP50_segm: [84.50, 1.63], mAP70_bbox: [63.33, 1.65], mAP70_segm: [61.54, 0.33], train_time: "16m 51s"}
    oos:           {mAP50_bbox: [75.27, 0.26], mAP50_segm: [77.42, 0.45], mAP70_bbox: [57.89, 0.24], mAP70_segm: [57.86, 0.21], train_time: "13m 31s"}

# App. C (Tab. "1 Epoch" / "1 Epoch No Shuffling"): the baselines trained for one epoch with and
# without shuffling the input images. The paper's Ours row there is its benchmark row; the paper has
# no run of Ours without the Stage-2 shuffle.
shuffling:
  ycbv:
    full@one_epoch:           {mAP50_bbox: [89.21, 0.77], mAP50_segm: [90.75, 0.80], mAP70_bbox: [83.27, 0.54], mAP70_segm: [78.83, 1.70], train_time: "35m 8s"}
    output_layers@one_epoch:  {mAP50_bbox: [82.78, 0.50], mAP50_segm: [79.38, 0.40], mAP70_bbox: [75.04, 0.97], mAP70_segm: [68.42, 0.55], train_time: "26m 48s"}
    full@no_shuffle:          {mAP50_bbox: [46.29, 1.26], mAP50_segm: [43.93, 0.84], mAP70_bbox: [28.66, 1.89], mAP70_segm: [32.83, 1.37], train_time: "33m 41s"}
    output_layers@no_shuffle: {mAP50_bbox: [69.63, 0.48], mAP50_segm: [66.03, 0.68], mAP70_bbox: [38.48, 2.88], mAP70_segm: [54.70, 0.46], train_time: "26m 39s"}
  ho3d:
    full@one_epoch:           {mAP50_bbox: [92.21, 0.88], mAP50_segm: [90.70, 0.17], mAP70_bbox: [86.73, 0.71], mAP70_segm: [77.25, 0.62], train_time: "38m 38s"}
    output_layers@one_epoch:  {mAP50_bbox: [86.77, 0.68], mAP50_segm: [85.45, 0.64], mAP70_bbox: [70.57, 0.41], mAP70_segm: [63.57, 0.43], train_time: "17m 53s"}
    full@no_shuffle:          {mAP50_bbox: [6.72, 2.35],  mAP50_segm: [6.53, 2.33],  mAP70_bbox: [6.24, 2.21],  mAP70_segm: [6.01, 2.18],  train_time: "37m 30s"}
    output_layers@no_shuffle: {mAP50_bbox: [19.28, 2.33], mAP50_segm: [21.01, 0.75], mAP70_bbox: [11.03, 1.70], mAP70_segm: [16.74, 1.26], train_time: "17m 52s"}

# Stream setting (Sec. VII, Fig. 6, 7): the time after acquisition (feature extraction absorbed in
# the acquisition). The paper gives these numbers in the text ("~"), without std; points of the
# trade-off curves. HO-3D's are only shown in Fig. 7, not written.
stream:
  ycbv:
    ours:
      - {n_B: 2, after_acquisition_s: 20, mAP50_segm: [82.2, null], mAP70_segm: [67.9, null]}
    full:
      - {budget_s: 20, after_acquisition_s: 20, mAP50_segm: [53.9, null], mAP70_segm: [39.8, null]}
  ho3d: {}

# Seconds Mask R-CNN (full) needs to reach the accuracy of Ours (Sec. VII).
full_matches_ours_after_s: {ycbv: 75, ho3d: 50}

# Feature extraction frame rate of Ours (Sec. VII) and the frame rate of the training stream.
extraction_fps: {ycbv: {ours: 14.7}}
stream_fps: 3

# The per-dataset number of Minibootstrap batches of the paper; picks the benchmark configuration
# out of an n_B sweep when the methods file gives no benchmark_n_B and that value was run.
n_B:
  ycbv: {ours: 10, ours_serial: 8, oos: 15}
  ho3d: {ours: 12, ours_serial: 7, oos: 15}

# The paper's trade-off figure of each dataset (the report's figures are titled after them).
figures: {ycbv: "Fig. 6", ho3d: "Fig. 7"}

# Which paper table shows which rows, and in which order. Rows name the paper's methods (roles):
# each shows the method of the methods file that plays it.
tables:
  tab1_benchmark:       {paper: "Tab. I",   dataset: ycbv, title: "Benchmark on YCB-Video", rows: [full, output_layers, ours]}
  tab2_benchmark:       {paper: "Tab. II",  dataset: ho3d, title: "Benchmark on HO-3D", rows: [full, output_layers, ours]}
  tab3_rpn_adaptation:  {paper: "Tab. III", dataset: ycbv, title: "Region proposal adaptation on YCB-Video", rows: [full, oos, ours]}
  tab4_rpn_adaptation:  {paper: "Tab. IV",  dataset: ho3d, title: "Region proposal adaptation on HO-3D", rows: [full, oos, ours]}
  tab5_ours_vs_serial:  {paper: "Tab. V",   dataset: ycbv, title: "Ours vs Ours Serial on YCB-Video", rows: [output_layers, ours_serial, ours]}
  tab6_ours_vs_serial:  {paper: "Tab. VI",  dataset: ho3d, title: "Ours vs Ours Serial on HO-3D", rows: [output_layers, ours_serial, ours]}
  tabC1_shuffling:      {paper: "App. C, YCB-Video", dataset: ycbv, title: "Shuffling ablation on YCB-Video (1 epoch)", rows: [full@one_epoch, output_layers@one_epoch, full@no_shuffle, output_layers@no_shuffle, ours, ours@no_shuffle]}
  tabC2_shuffling:      {paper: "App. C, HO-3D", dataset: ho3d, title: "Shuffling ablation on HO-3D (1 epoch)", rows: [full@one_epoch, output_layers@one_epoch, full@no_shuffle, output_layers@no_shuffle, ours, ours@no_shuffle]}
