"""Sizes of the synthetic sets per scale: every number the generator uses to size its output.

`micro` is for the test suite (a handful of images per split, seconds to write and to train on);
`tiny` is the embedded default of the workflow (hundreds of images, a meaningful experiment on
two CPU cores). The split strides live in the manifests (data_manifests/synth_*.yaml); the counts
below are chosen so that those strides give the split sizes noted beside them.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Scale:
    """Sizes of one scale. Image sizes are (width, height) in pixels."""

    name: str
    # FEATURE-TASK (COCO JSON)
    feature_size: tuple[int, int]
    feature_images: int
    feature_objects: tuple[int, int]       # objects per image, inclusive range
    feature_radius: tuple[float, float]    # object radius as a fraction of the image width
    # YCB-like TARGET-TASK (BOP)
    ycbv_size: tuple[int, int]
    ycbv_train_scenes: int
    ycbv_train_frames: int                 # frames per train_real scene
    ycbv_test_scenes: int
    ycbv_test_frames: int                  # frames per test scene
    ycbv_keyframe_step: int                # frames 1, 1 + k, 1 + 2k, ... of a test scene are keyframes
    ycbv_objects: tuple[int, int]          # objects per scene, inclusive range
    # HO-3D-like TARGET-TASK (HO-3D v2)
    ho3d_size: tuple[int, int]             # rgb size; seg/ is written at half of it, as in HO-3D v2
    ho3d_train_frames: int                 # frames of a training-only sequence
    ho3d_val_frames: int                   # frames of a sequence that is both train and val
    ho3d_test_frames: int                  # frames per test sequence (three a class)
    ho3d_empty_frames: int                 # first frames of the first train sequence: object out of view


SCALES: dict[str, Scale] = {
    "micro": Scale(
        name="micro",
        feature_size=(128, 96),            # objects stay >= 16 px across at this width
        feature_images=24,
        feature_objects=(2, 4),
        feature_radius=(0.07, 0.16),       # 9-20 px radius at 128 px
        ycbv_size=(128, 96),
        ycbv_train_scenes=2,
        ycbv_train_frames=23,              # 46 frames, stride 5 -> 10 train images
        ycbv_test_scenes=2,
        ycbv_test_frames=26,               # keyframes 1, 10, 19 -> 6 test images; 46 others, val draws 40
        ycbv_keyframe_step=9,
        ycbv_objects=(3, 4),
        ho3d_size=(128, 96),               # seg 64x48
        ho3d_train_frames=1,               # 5 x 1 + 5 x 4 = 25 frames, stride 2 -> 13 (12 non-empty)
        ho3d_val_frames=4,                 # 5 x 4 = 20 frames, stride 5 -> 4 val images
        ho3d_test_frames=5,                # 15 x 5 = 75 frames, stride 5 -> 15 test images
        ho3d_empty_frames=1,
    ),
    "tiny": Scale(
        name="tiny",
        feature_size=(160, 120),
        feature_images=720,                # ~2500 instances, ~250 per feature class
        feature_objects=(2, 5),
        feature_radius=(0.06, 0.16),       # 10-26 px radius at 160 px
        ycbv_size=(160, 120),
        ycbv_train_scenes=20,
        ycbv_train_frames=50,              # 1000 frames, stride 5 -> 200 train images
        # All 12 of YCB-Video's test scene ids, 4 keyframes each (frames 1, 13, 25, 37) -> 48 test
        # images; 396 others, val draws 40. Frames of one scene share their objects, table and
        # light, so the test set's independent draws are its scenes: with 6 scenes of 8 keyframes
        # (the earlier split) the 95 % interval of Ours' mAP50 segm, scenes redrawn, was 25.6
        # points wide, with these 12 x 4 14.4 (docs/claims.md#the-test-splits). More images cost
        # time: prediction and scoring are per test image and model, about a third of a tiny
        # run's CPU time at 90 test images.
        ycbv_test_scenes=12,
        ycbv_test_frames=37,
        ycbv_keyframe_step=12,
        ycbv_objects=(3, 5),
        ho3d_size=(160, 120),              # seg 80x60
        ho3d_train_frames=40,              # 10 x 40 = 400 frames, stride 2 -> 200 (198 non-empty)
        ho3d_val_frames=40,                # 5 x 40 = 200 frames, stride 5 -> 40 val images
        # Three test sequences a class, each its own room, hand and path: 15 x 20 = 300 frames,
        # stride 5 -> 60. One of 50 frames a class earlier (50 images, five independent draws):
        # interval of Ours' mAP50 segm, sequences redrawn, 48.9 points wide, now 30.3.
        ho3d_test_frames=20,
        ho3d_empty_frames=4,
    ),
}


def get_scale(name: str) -> Scale:
    """The Scale called `name`; ValueError naming the known scales otherwise."""
    try:
        return SCALES[name]
    except KeyError:
        raise ValueError(f"unknown synthetic scale {name!r}; known: {sorted(SCALES)}") from None
