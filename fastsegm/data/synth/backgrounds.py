"""Procedural backgrounds of the three domains.

The FEATURE-TASK images get varied backgrounds (gradients, colour clouds, tiles, fabric, soft
blobs), as COCO's are varied. The targets get one look each, unlike the feature task's: a wooden
table under a wall for the YCB-like scenes (seen by a moving camera, so the table moves with the
view), an indoor room with shelves and books for the HO-3D-like sequences. Backgrounds carry no
object of the vocabulary: whatever is textured in them is low-contrast or not a closed shape, so
pre-training cannot learn that an object shape is background.
"""

from __future__ import annotations

import dataclasses

import numpy as np


def _grid(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    xs = np.arange(width, dtype=np.float32) + 0.5
    ys = np.arange(height, dtype=np.float32) + 0.5
    return np.meshgrid(xs, ys)


def _colour_cloud(rng: np.random.Generator, x: np.ndarray, y: np.ndarray, scale: float,
                  amplitude: float, waves: int = 4) -> np.ndarray:
    # A smooth random field per channel: a sum of plane waves with random directions.
    field = np.zeros(x.shape + (3,), dtype=np.float32)
    for _ in range(waves):
        angle = rng.uniform(0, 2 * np.pi)
        freq = rng.uniform(0.5, 2.0) * 2 * np.pi / scale
        # float32 coefficients: numpy float64 scalars would turn the whole field into float64.
        fx, fy = np.float32(freq * np.cos(angle)), np.float32(freq * np.sin(angle))
        wave = np.sin(fx * x + fy * y + np.float32(rng.uniform(0, 2 * np.pi)))
        field += wave[..., None] * rng.uniform(-1.0, 1.0, size=3).astype(np.float32)
    return field * np.float32(amplitude / waves)


def feature_background(rng: np.random.Generator, width: int, height: int) -> np.ndarray:
    """One varied FEATURE-TASK background, (H, W, 3) float32 in [0, 255]."""
    x, y = _grid(width, height)
    base = rng.uniform(30, 225, size=3).astype(np.float32)
    kind = rng.integers(5)
    if kind == 0:  # linear gradient between two colours
        other = rng.uniform(30, 225, size=3).astype(np.float32)
        angle = rng.uniform(0, 2 * np.pi)
        ramp = (np.cos(angle) * x / width + np.sin(angle) * y / height) * 0.7 + 0.5
        image = base + (other - base) * np.clip(ramp, 0, 1)[..., None]
    elif kind == 1:  # colour clouds
        image = base + _colour_cloud(rng, x, y, width, 70.0)
    elif kind == 2:  # large tiles with grout lines
        tile = rng.uniform(0.15, 0.4) * width
        cells = np.floor(x / tile) + 7 * np.floor(y / tile)
        shade = np.sin(cells * 12.9898) * 0.5
        grout = (np.mod(x, tile) < 2) | (np.mod(y, tile) < 2)
        image = base * (1.0 + 0.12 * shade)[..., None]
        image[grout] *= 0.7
    elif kind == 3:  # fabric: fine low-contrast weave
        period = rng.uniform(3.0, 6.0)
        weave = np.sin(2 * np.pi * x / period) * np.sin(2 * np.pi * y / period)
        image = base * (1.0 + 0.08 * weave)[..., None] + _colour_cloud(rng, x, y, width, 25.0)
    else:  # soft blobs of other colours
        image = np.broadcast_to(base, x.shape + (3,)).copy()
        for _ in range(rng.integers(3, 8)):
            cx, cy = rng.uniform(0, width), rng.uniform(0, height)
            sigma = rng.uniform(0.1, 0.35) * width
            blob = np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * sigma * sigma))
            colour = rng.uniform(30, 225, size=3).astype(np.float32)
            image += (colour - image) * (0.8 * blob)[..., None]
    return np.clip(image, 0, 255).astype(np.float32)


@dataclasses.dataclass(frozen=True)
class TableLook:
    """A wooden table under a wall, fixed for one YCB-like scene (world units: pixels at zoom 1)."""

    wood: tuple[float, float, float]
    wall: tuple[float, float, float]
    horizon: float        # table edge, in pixels above the image centre at zoom 1
    grain_period: float   # pixels between grain lines
    grain_wave: float     # amplitude of the grain's waviness, pixels
    grain_angle: float    # radians
    seed: int             # fixes the grain's random phases


def random_table(rng: np.random.Generator, width: int, height: int) -> TableLook:
    """Draw a table look: light oak to dark walnut, a beige-to-grey wall."""
    wood = np.array([176.0, 128.0, 80.0]) * rng.uniform(0.65, 1.15) + rng.uniform(-12, 12, size=3)
    wall = np.array([170.0, 162.0, 150.0]) * rng.uniform(0.7, 1.15) + rng.uniform(-10, 10, size=3)
    return TableLook(
        wood=tuple(np.clip(wood, 0, 255).tolist()), wall=tuple(np.clip(wall, 0, 255).tolist()),
        horizon=float(rng.uniform(0.3, 0.6) * height),  # the wall fills at most the top 20 %
        grain_period=float(rng.uniform(0.04, 0.08) * width),
        grain_wave=float(rng.uniform(0.04, 0.1) * width), grain_angle=float(rng.uniform(-0.3, 0.3)),
        seed=int(rng.integers(2**31)))


def table_background(look: TableLook, width: int, height: int, shift: tuple[float, float],
                     zoom: float, roll: float, tilt: float = 1.0) -> np.ndarray:
    """The table as the camera sees it: (H, W, 3) float32.

    shift: displacement (pixels at zoom 1) of the table plane; zoom: its magnification; roll:
    camera roll (radians); tilt: compression of image rows (as `render.frame_matrix`). The image
    of table point p is centre + tilt_rows(rotate(roll, zoom * (p + shift))). The same look with
    the same arguments gives the same image.
    """
    x, y = _grid(width, height)
    cx, cy = width / 2.0, height / 2.0
    ox, oy = x - np.float32(cx), (y - np.float32(cy)) / np.float32(tilt)
    # float32 scalars keep the whole field in float32 (numpy scalars would promote it).
    cos, sin = np.float32(np.cos(-roll) / zoom), np.float32(np.sin(-roll) / zoom)
    wx = cos * ox - sin * oy - np.float32(shift[0])
    wy = sin * ox + cos * oy - np.float32(shift[1])
    phases = np.random.default_rng(look.seed).uniform(0, 2 * np.pi, size=3).astype(np.float32)
    ga, gc = np.float32(np.sin(look.grain_angle)), np.float32(np.cos(look.grain_angle))
    along, across = gc * wx + ga * wy, -ga * wx + gc * wy
    period = np.float32(look.grain_period)
    wave = np.float32(look.grain_wave) * np.sin(along / (np.float32(3.1) * period) + phases[0])
    grain = np.sin(np.float32(2 * np.pi) * (across + wave) / period + phases[1])
    streak = np.sin(np.float32(2 * np.pi) * across / (np.float32(7.3) * period) + phases[2])
    wood = np.asarray(look.wood, dtype=np.float32)
    # Grain stays faint and wavy so the table is not mistaken for a striped object.
    table = wood * (1.0 + np.float32(0.045) * grain + np.float32(0.07) * streak)[..., None]
    horizon = np.float32(look.horizon)
    wall = np.asarray(look.wall, dtype=np.float32) * (1.0 - np.float32(0.15 / height) * (wy + horizon))[..., None]
    return np.where((wy < -horizon)[..., None], wall, table).astype(np.float32)


@dataclasses.dataclass(frozen=True)
class RoomLook:
    """An indoor room behind a hand-held object, fixed for one HO-3D-like sequence."""

    image: np.ndarray     # (H, W, 3) float32, rendered once per sequence (the camera is static)


def random_room(rng: np.random.Generator, width: int, height: int) -> RoomLook:
    """Draw a room: a cool grey wall, shelves, muted books, a dark desk along the bottom."""
    x, y = _grid(width, height)
    wall = np.array([120.0, 128.0, 138.0]) * rng.uniform(0.6, 1.1)
    image = np.broadcast_to(wall.astype(np.float32), x.shape + (3,)).copy()
    image += _colour_cloud(rng, x, y, width * 1.5, 18.0)
    for _ in range(rng.integers(1, 3)):  # shelf boards
        top = rng.uniform(0.1, 0.6) * height
        board = (y > top) & (y < top + rng.uniform(0.03, 0.06) * height)
        image[board] = image[board] * 0.55
        # books standing on the board: muted rectangles
        left = rng.uniform(0, 0.3) * width
        while left < width:
            book_w = rng.uniform(0.02, 0.06) * width
            book_h = rng.uniform(0.08, 0.16) * height
            book = (x > left) & (x < left + book_w) & (y < top) & (y > top - book_h)
            muted = rng.uniform(50, 150, size=3).astype(np.float32)
            image[book] = muted
            left += book_w + rng.uniform(0.0, 0.15) * width
    desk_top = rng.uniform(0.78, 0.9) * height
    desk = y > desk_top
    image[desk] = np.array([70.0, 62.0, 58.0], dtype=np.float32) * rng.uniform(0.8, 1.2)
    return RoomLook(image=np.clip(image, 0, 255).astype(np.float32))
