# YCB-Video as distributed by the BOP challenge (ycbv_train_real + ycbv_test_all),
# docs/data_formats.md#bop-ycb-video.
# <root>/train_real/<scene>/ (80 scenes 0-47, 60-91), <root>/test/<scene>/ (12 scenes 48-59), and the
# keyframe list of the original YCB-Video release at <root>/image_sets/keyframe.txt (or --keyframes).
name: ycbv
format: bop
description: YCB-Video (BOP layout), 21 objects; train = every 10th train_real frame, test = keyframes
classes:                 # obj_id of scene_gt.json -> class name
  1: 002_master_chef_can
  2: 003_cracker_box
  3: 004_sugar_box
  4: 005_tomato_soup_can
  5: 006_mustard_bottle
  6: 007_tuna_fish_can
  7: 008_pudding_box
  8: 009_gelatin_box
  9: 010_potted_meat_can
  10: 011_banana
  11: 019_pitcher_base
  12: 021_bleach_cleanser
  13: 024_bowl
  14: 025_mug
  15: 035_power_drill
  16: 036_wood_block
  17: 037_scissors
  18: 040_large_marker
  19: 051_large_clamp
  20: 052_extra_large_clamp
  21: 061_foam_brick
bop:
  train_dir: train_real
  test_dir: test
  image_ext: png
splits:
  train:                 # global stride 10 over all train_real frames -> 11320 of 113198
    dir: train_real
    scenes: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19,
             20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39,
             40, 41, 42, 43, 44, 45, 46, 47, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71,
             72, 73, 74, 75, 76, 77, 78, 79, 80, 81, 82, 83, 84, 85, 86, 87, 88, 89, 90, 91]
    stride: 10
  test:                  # the 2949 keyframes
    dir: test
    keyframes: true
  val:                   # 1000 seeded random non-keyframes of the test scenes (or --val-list)
    dir: test
    scenes: [48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59]
    random: 1000
    seed: 0
    exclude_keyframes: true
