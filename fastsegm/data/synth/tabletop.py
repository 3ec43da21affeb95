"""YCB-like tabletop video scenes: a few objects on a table, a hand-held camera moving around them.

Objects stand at different depths, so when the camera translates they shift by different amounts
(parallax) and occlusions change from frame to frame; when it moves forward or back they grow or
shrink; its roll rotates the whole view. Some scenes hide one object completely behind a nearer
one at the start (a BOP instance with no visible pixel, which readers must skip), and parallax
reveals it gradually. Unannotated flat clutter (papers, stains) lies on the table.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fastsegm.data.synth.backgrounds import random_table, table_background
from fastsegm.data.synth.catalogue import Appearance
from fastsegm.data.synth.clutter import random_clutter
from fastsegm.data.synth.frames import Frame, Instance, rotation_x, rotation_z, smooth_path
from fastsegm.data.synth.render import CameraLook, Placement, base_colours, draw_scene, finish_image, frame_matrix
from fastsegm.data.synth.shapes import circumscribed_radius, inscribed_radius

FOCAL_PER_WIDTH = 1.25   # focal length in pixels per pixel of image width
TABLE_DEPTH = 1.2        # metres from the first camera position to the table plane
NEAR_DEPTH = 0.5         # depth of the occluder in a scene that hides an object (close: strong parallax)
DEPTH_RANGE = (0.74, 1.0)
RADIUS_RANGE = (0.085, 0.14)   # object radius at the first frame, fraction of the image width
OCCLUDER_RADIUS = 0.15
HIDE_PROBABILITY = 0.3   # scenes other than the first that hide an object
CLUTTER_COUNT = (1, 3)   # unannotated flat clutter items on the table per scene, inclusive
CLUTTER_RADIUS = (0.05, 0.12)   # their size, fraction of the image width


@dataclasses.dataclass
class _SceneObject:
    class_id: int
    appearance: Appearance
    position: np.ndarray   # (X, Y, Z) metres, camera frame of the first frame
    size: float            # metres per unit of the object frame
    yaw: float
    squash: tuple[float, float]
    colours: np.ndarray
    phase: float


def _squash(rng: np.random.Generator, appearance: Appearance, spread: float) -> tuple[float, float]:
    s = float(np.exp(rng.uniform(-spread, spread)))
    return (appearance.elongation * s, 1.0 / s)


def _new_object(rng, class_id, appearance, centre, radius, depth, focal, width, height, spread=0.12):
    position = np.array([(centre[0] - width / 2) * depth / focal, (centre[1] - height / 2) * depth / focal, depth])
    return _SceneObject(class_id, appearance, position, radius * depth / focal, float(rng.uniform(0, 2 * np.pi)),
                        _squash(rng, appearance, spread), base_colours(appearance, rng, 12.0),
                        float(rng.uniform(0, 1)))


def _place_objects(rng: np.random.Generator, chosen: list[tuple[int, Appearance]], width: int, height: int,
                   hide: bool) -> list[_SceneObject]:
    focal = FOCAL_PER_WIDTH * width
    objects: list[_SceneObject] = []
    centres: list[tuple[float, float, float]] = []
    rest = list(chosen)
    if hide:
        # The occluder is the nearest, largest object; the hidden one sits right behind it.
        occ_id, occ_app = rest.pop(0)
        hid_id, hid_app = rest.pop(0)
        centre = (rng.uniform(0.35, 0.65) * width, rng.uniform(0.45, 0.7) * height)
        occluder = _new_object(rng, occ_id, occ_app, centre, OCCLUDER_RADIUS * width, NEAR_DEPTH,
                               focal, width, height, spread=0.05)
        depth = NEAR_DEPTH + rng.uniform(0.25, 0.4)
        hidden = _new_object(rng, hid_id, hid_app, centre, 1.0, depth, focal, width, height, spread=0.05)
        reach = OCCLUDER_RADIUS * width * inscribed_radius(occ_app.shape) * min(occluder.squash)
        radius = 0.8 * reach / (circumscribed_radius(hid_app.shape) * max(hidden.squash))
        hidden.size = radius * depth / focal
        objects += [occluder, hidden]
        centres.append((centre[0], centre[1], OCCLUDER_RADIUS * width))
    for class_id, appearance in rest:
        radius = rng.uniform(*RADIUS_RANGE) * width
        for _ in range(30):  # objects may overlap a little, not sit on top of each other
            centre = (rng.uniform(0.2, 0.8) * width, rng.uniform(0.3, 0.8) * height)
            if all(np.hypot(centre[0] - x, centre[1] - y) >= 0.8 * (radius + r) for x, y, r in centres):
                break
        centres.append((centre[0], centre[1], radius))
        objects.append(_new_object(rng, class_id, appearance, centre, radius, rng.uniform(*DEPTH_RANGE),
                                   focal, width, height))
    return objects


def _choose_classes(rng: np.random.Generator, classes: tuple[Appearance, ...], count: int,
                    hide: bool) -> list[tuple[int, Appearance]]:
    ids = list(range(1, len(classes) + 1))
    if hide:
        occluders = [i for i in ids if inscribed_radius(classes[i - 1].shape) >= 0.7]
        first = int(rng.choice(occluders))
        others = [int(i) for i in rng.permutation([i for i in ids if i != first])[: count - 1]]
        picked = [first] + others
    else:
        picked = [int(i) for i in rng.permutation(ids)[:count]]
    return [(i, classes[i - 1]) for i in picked]


def tabletop_scene(rng: np.random.Generator, classes: tuple[Appearance, ...], n_objects: int,
                   n_frames: int, width: int, height: int, hide: bool | None = None,
                   ) -> tuple[np.ndarray, list[Frame]]:
    """Render one scene.

    classes: the data set's classes (class id = position + 1). n_objects: distinct classes in the
    scene (at most len(classes)). hide: whether one object starts fully hidden (None: draw it with
    HIDE_PROBABILITY). Returns (cam_K (3, 3), frames); each frame's instances list the scene's
    objects in one fixed order, hidden or not, with translations in metres.
    """
    if n_objects > len(classes) or n_objects < (2 if hide else 1):
        raise ValueError(f"a tabletop scene needs 1..{len(classes)} objects (2+ to hide one), got {n_objects}")
    if hide is None:
        hide = bool(rng.random() < HIDE_PROBABILITY)
    focal = FOCAL_PER_WIDTH * width
    cam_k = np.array([[focal, 0.0, width / 2.0], [0.0, focal, height / 2.0], [0.0, 0.0, 1.0]])
    objects = _place_objects(rng, _choose_classes(rng, classes, n_objects, hide), width, height, hide)
    table = random_table(rng, width, height)
    # Flat clutter lying on the table, in table coordinates (the first view, zoom 1).
    clutter = random_clutter(rng, int(rng.integers(CLUTTER_COUNT[0], CLUTTER_COUNT[1] + 1)), width, height,
                             CLUTTER_RADIUS)
    light = tuple(np.array([np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a)]).tolist())
    # The camera path starts at the first view (all offsets 0), so the hidden object is hidden there.
    tx = smooth_path(rng, n_frames, rng.uniform(0.06, 0.12))
    if hide:  # a sideways drift: parallax uncovers the hidden object over the scene
        tx = tx + rng.choice([-1.0, 1.0]) * rng.uniform(0.08, 0.12) * np.linspace(0.0, 1.0, n_frames)
    ty = smooth_path(rng, n_frames, rng.uniform(0.03, 0.07))
    tz = smooth_path(rng, n_frames, rng.uniform(0.05, 0.15))
    roll = smooth_path(rng, n_frames, rng.uniform(0.05, 0.25))
    tilt = 1.0 - np.abs(smooth_path(rng, n_frames, rng.uniform(0.0, 0.15)))
    cast = (1.08 + rng.uniform(-0.03, 0.03), 1.0, 0.84 + rng.uniform(-0.04, 0.04))  # warm indoor light
    gain = rng.uniform(0.85, 1.05)
    frames = []
    for t in range(n_frames):
        zoom = TABLE_DEPTH / (TABLE_DEPTH - tz[t])
        shift = (-focal * tx[t] / TABLE_DEPTH, -focal * ty[t] / TABLE_DEPTH)
        background = table_background(table, width, height, shift, zoom, roll[t], tilt[t])
        view = np.diag([1.0, tilt[t]]) @ rotation_z(roll[t])[:2, :2] * zoom
        on_table = [dataclasses.replace(
            part, centre=tuple((np.array([width / 2, height / 2]) + view @ (
                np.array(part.centre) - [width / 2, height / 2] + shift)).tolist()),
            matrix=view @ part.matrix) for part in clutter]
        camera_rotation = rotation_z(roll[t])
        placements, depths, poses = [], [], []
        for obj in objects:
            rel = obj.position - np.array([tx[t], ty[t], tz[t]])
            rel = camera_rotation @ rel
            centre = (width / 2 + focal * rel[0] / rel[2], height / 2 + tilt[t] * focal * rel[1] / rel[2])
            matrix = frame_matrix(focal * obj.size / rel[2], obj.yaw + roll[t], obj.squash, tilt[t])
            placements.append(Placement(obj.appearance, centre, matrix, obj.colours, obj.phase))
            depths.append(rel[2])
            poses.append((rotation_x(np.arccos(tilt[t])) @ rotation_z(obj.yaw + roll[t]), rel))
        order = sorted(range(len(objects)), key=lambda i: -depths[i])  # far to near
        canvas, owner, full = draw_scene(background, on_table + [placements[i] for i in order], light)
        look = CameraLook(cast=cast, gain=gain * (1.0 + rng.uniform(-0.03, 0.03)), vignette=0.35, blur=1,
                          noise=3.0, saturation=0.85)
        image = finish_image(canvas, look, rng)
        drawn_at = {obj_index: k for k, obj_index in enumerate(order, start=len(on_table))}
        instances = [Instance(obj.class_id, owner == drawn_at[i], full[drawn_at[i]], poses[i][0], poses[i][1])
                     for i, obj in enumerate(objects)]
        frames.append(Frame(image=image, instances=instances))
    return cam_k, frames
