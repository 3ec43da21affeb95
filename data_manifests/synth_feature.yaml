# The synthetic FEATURE-TASK (tiny scale's stand-in for COCO), written by `fastsegm synth` as
# COCO instances JSON: <root>/annotations.json + <root>/images/. Classes and their looks:
# fastsegm/data/synth/catalogue.py (FEATURE_CLASSES); disjoint from the synthetic targets' classes.
name: synth_feature
format: coco
description: synthetic FEATURE-TASK, 10 shape x texture classes on varied backgrounds (pre-training only)
classes:                 # COCO category_id -> class name
  1: striped_disc
  2: checkered_box
  3: dotted_triangle
  4: yellow_star
  5: blue_ring
  6: halved_cross
  7: gridded_hexagon
  8: striped_capsule
  9: bordered_crescent
  10: ringed_diamond
coco:
  annotations: annotations.json
  images_dir: images
splits:
  train:                 # tiny: images 1-680 of 720; micro (24 images): all of them
    first: 680
  val:                   # tiny: the last 40, disjoint from train; micro: all (a smoke test only)
    last: 40
  test:                  # as val: the feature task is only trained on, its test is a sanity check
    last: 40
