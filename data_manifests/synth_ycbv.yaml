# The synthetic YCB-like TARGET-TASK, written by `fastsegm synth` in the BOP layout of YCB-Video:
# <root>/train_real/<scene>/ (scene ids 0, 1, ...), <root>/test/<scene>/ (ids 48, 49, ...) and the
# keyframe list <root>/keyframe.txt in the original YCB-Video line format (0048/000001).
# Tabletop video scenes, 3-5 objects each, a moving camera, occlusions, some fully hidden instances.
name: synth_ycbv
format: bop
description: synthetic YCB-like tabletop videos, 7 classes; train = every 5th train_real frame, test = keyframes
classes:                 # obj_id of scene_gt.json -> class name (disjoint from synth_feature's)
  1: 101_checkered_disc
  2: 102_striped_box
  3: 103_orange_triangle
  4: 104_dotted_hexagon
  5: 105_halved_star
  6: 106_bordered_box
  7: 107_gridded_capsule
bop:
  train_dir: train_real
  test_dir: test
  image_ext: png
splits:
  train:                 # global stride 5 over all train_real frames: tiny 1000 -> 200, micro 46 -> 10
    dir: train_real
    scenes: all
    stride: 5
  test:                  # the keyframes: tiny 48 (12 scenes x 4), micro 6
    dir: test
    keyframes: true
  val:                   # 40 seeded random non-keyframes of the test scenes
    dir: test
    random: 40
    seed: 0
    exclude_keyframes: true
