# HO-3D v2 (docs/data_formats.md#ho-3d-v2): <root>/train/<SEQ>/{rgb,seg,meta}, seg/ from
# HO3D_v2_segmentations_rendered.zip (320x240 JPEG, object blue). The paper's 9 classes.
name: ho3d
format: ho3d
description: HO-3D v2, 9 hand-held YCB objects; train every 2nd frame of 34 sequences, test/val every 5th
classes:
  1: 003_cracker_box
  2: 004_sugar_box
  3: 006_mustard_bottle
  4: 010_potted_meat_can
  5: 011_banana
  6: 021_bleach_cleanser
  7: 025_mug
  8: 035_power_drill
  9: 037_scissors
ho3d:
  train_dir: train
  mask_threshold: 100    # object pixels: blue channel >= 100 after resizing seg to the rgb size
  prefix_classes:        # alphabetic prefix of the sequence name, matched exactly
    ABF: 021_bleach_cleanser
    BB: 011_banana
    GPMF: 010_potted_meat_can
    GSF: 037_scissors
    MC: 003_cracker_box
    MDF: 035_power_drill
    ND: 035_power_drill
    SB: 021_bleach_cleanser
    ShSu: 004_sugar_box
    SiBF: 011_banana
    SiS: 004_sugar_box
    SM: 006_mustard_bottle
    SMu: 025_mug
    SS: 004_sugar_box
splits:
  train:                 # global stride 2 -> 20265 listed; empty masks dropped when loaded (20156)
    sequences: [ABF10, ABF11, ABF12, ABF13, BB10, BB11, BB12, BB13, GPMF10, GPMF11, GPMF12, GPMF13,
                GSF10, GSF11, GSF12, GSF13, MC1, MC2, MC4, MC5, MDF10, MDF11, MDF12, MDF13,
                ShSu10, ShSu12, ShSu13, ShSu14, SM2, SM3, SM4, SMu1, SMu40, SMu41]
    stride: 2
    drop_empty: true
  test:                  # -> 2020
    sequences: [ABF14, BB14, GPMF14, GSF14, MC6, MDF14, SiS1, SM5, SMu42]
    stride: 5
  val:                   # -> 2160; also training sequences, as in the paper
    sequences: [ABF13, BB13, GPMF13, GSF13, MC5, MDF13, ShSu14, SM4, SMu41]
    stride: 5
