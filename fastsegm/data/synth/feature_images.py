"""FEATURE-TASK images: the pre-training set, several objects of the feature classes per image.

As in COCO, the images are varied: each has its own background kind and colours, its own light,
unannotated clutter, and its objects take any size, rotation, elongation and position (cut by the
border too).
Colours vary more within a class than in the targets, and a third of the instances have their
colour channels permuted, so that a network trained on this set has to encode shape and texture,
not only colour: the target classes reuse the same colours on other shapes.
"""

from __future__ import annotations

import numpy as np

from fastsegm.data.synth.backgrounds import feature_background
from fastsegm.data.synth.catalogue import Appearance
from fastsegm.data.synth.clutter import random_clutter
from fastsegm.data.synth.frames import Frame, Instance, rotation_z
from fastsegm.data.synth.render import CameraLook, Placement, base_colours, draw_scene, finish_image, frame_matrix

COLOUR_JITTER = 30.0          # per-channel, grey levels
PERMUTE_PROBABILITY = 0.35    # instances whose colours get their RGB channels permuted
MIN_VISIBLE_PIXELS = 12       # smaller visible fragments are left unannotated (and rare)
CLUTTER_MAX = 3               # unannotated clutter items per image: 0..CLUTTER_MAX
CLUTTER_RADIUS = (0.05, 0.14)  # clutter size, fraction of the image width


def feature_image(rng: np.random.Generator, classes: tuple[Appearance, ...], width: int, height: int,
                  n_objects: int, radius_range: tuple[float, float]) -> Frame:
    """Render one FEATURE-TASK image with `n_objects` objects (classes drawn with replacement).

    radius_range: object radius as a fraction of `width`. Returns a Frame whose instances are the
    objects with at least MIN_VISIBLE_PIXELS visible pixels, in drawing order (translations are
    zero: this set has no 3-D pose).
    """
    background = feature_background(rng, width, height)
    clutter = random_clutter(rng, int(rng.integers(0, CLUTTER_MAX + 1)), width, height, CLUTTER_RADIUS)
    placements, class_ids, centres = [], [], []
    for _ in range(n_objects):
        class_id = int(rng.integers(1, len(classes) + 1))
        appearance = classes[class_id - 1]
        radius = float(rng.uniform(*radius_range) * width)
        for _ in range(20):  # overlap a little, never bury an object under another
            centre = (float(rng.uniform(0.05, 0.95) * width), float(rng.uniform(0.05, 0.95) * height))
            if all(np.hypot(centre[0] - x, centre[1] - y) >= 0.75 * (radius + r) for x, y, r in centres):
                break
        centres.append((*centre, radius))
        stretch = float(np.exp(rng.uniform(-0.25, 0.25)))
        squash = (appearance.elongation * stretch, 1.0 / stretch)
        matrix = frame_matrix(radius, float(rng.uniform(0, 2 * np.pi)), squash, float(rng.uniform(0.75, 1.0)))
        colours = base_colours(appearance, rng, COLOUR_JITTER)
        if rng.random() < PERMUTE_PROBABILITY:
            colours = colours[:, rng.permutation(3)]
        placements.append(Placement(appearance, centre, matrix, colours, float(rng.uniform(0, 1)),
                                    shade=float(rng.uniform(0.0, 0.4))))
        class_ids.append(class_id)
    light = (float(np.cos(a := rng.uniform(0, 2 * np.pi))), float(np.sin(a)))
    canvas, owner, full = draw_scene(background, clutter + placements, light)
    look = CameraLook(cast=tuple(rng.uniform(0.92, 1.08, size=3).tolist()), gain=float(rng.uniform(0.8, 1.15)),
                      blur=int(rng.random() < 0.3), noise=float(rng.uniform(1.0, 4.0)))
    image = finish_image(canvas, look, rng)
    instances = []
    for index, class_id in enumerate(class_ids, start=len(clutter)):
        visible = owner == index
        if visible.sum() >= MIN_VISIBLE_PIXELS:
            instances.append(Instance(class_id, visible, full[index], rotation_z(0.0), np.zeros(3)))
    return Frame(image=image, instances=instances)
