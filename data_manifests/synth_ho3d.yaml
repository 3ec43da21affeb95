# The synthetic HO-3D-like TARGET-TASK, written by `fastsegm synth` in the HO-3D v2 layout:
# <root>/train/<SEQ>/{rgb,seg,meta}, seg/ at half the rgb size (JPEG, object blue, hand red).
# One hand-held object per sequence; sequence = prefix + number, as in the real set.
name: synth_ho3d
format: ho3d
description: synthetic HO-3D-like hand-held sequences, 5 classes; train every 2nd frame, test/val every 5th
classes:                 # objLabel of meta/*.pkl -> class name (a subset of synth_ycbv's)
  1: 101_checkered_disc
  2: 102_striped_box
  3: 104_dotted_hexagon
  4: 106_bordered_box
  5: 107_gridded_capsule
ho3d:
  train_dir: train
  mask_threshold: 100    # object pixels: blue channel >= 100 after resizing seg to the rgb size
  prefix_classes:        # alphabetic prefix of the sequence name, matched exactly (SB is not SBo)
    BX: 106_bordered_box
    CD: 101_checkered_disc
    DH: 104_dotted_hexagon
    GC: 107_gridded_capsule
    SB: 102_striped_box
    SBo: 102_striped_box
splits:
  train:                 # global stride 2: tiny 400 frames -> 200 (BX10 starts with 4 empty frames)
    sequences: [BX10, BX11, CD10, CD11, DH10, DH11, GC10, GC11, SB10, SBo11]
    stride: 2
    drop_empty: true
  test:                  # three sequences a class: tiny 300 frames -> 60, micro 75 -> 15
    sequences: [BX14, CD14, DH14, GC14, SB14, BX15, CD15, DH15, GC15, SB15,
                BX16, CD16, DH16, GC16, SB16]
    stride: 5
  val:                   # tiny 200 frames -> 40; also training sequences, as in the real split
    sequences: [BX11, CD11, DH11, GC11, SBo11]
    stride: 5
