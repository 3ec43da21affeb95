"""Drawing placed objects onto an image, and the camera effects applied to a finished image.

Objects are painted back to front (painter's algorithm); an instance-id map records which object
owns each pixel, so visible masks are exact and consistent with the image. Each object is only
evaluated on the window of its bounding disc.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from PIL import Image, ImageFilter

from fastsegm.data.synth.catalogue import COLOURS, Appearance
from fastsegm.data.synth.shapes import circumscribed_radius, shape_mask, texture_weight


@dataclasses.dataclass
class Placement:
    """One object (or one hand part) as it appears in one image.

    centre: (x, y) in pixels (continuous; pixel (c, r) covers [c, c + 1) x [r, r + 1)).
    matrix: (2, 2) map from the object frame (u, v) to pixel offsets from `centre`: rotation,
        size, elongation and foreshortening in one (see `frame_matrix`).
    colours: (2, 3) float32 RGB in [0, 255] (after per-instance colour jitter).
    phase: texture offset in [0, 1). shade: strength of the directional shading.
    """

    appearance: Appearance
    centre: tuple[float, float]
    matrix: np.ndarray
    colours: np.ndarray
    phase: float = 0.0
    shade: float = 0.25

    def extent(self) -> float:
        """Radius in pixels of a disc around `centre` that contains the whole outline."""
        stretch = float(np.sqrt(np.square(self.matrix).sum()))  # Frobenius >= spectral norm: safe
        return stretch * circumscribed_radius(self.appearance.shape) + 1.0


def frame_matrix(radius: float, angle: float, squash: tuple[float, float] = (1.0, 1.0),
                 tilt: float = 1.0) -> np.ndarray:
    """Object frame -> pixel offsets: scale the axes by `squash`, rotate by `angle` (radians),
    scale by `radius` (pixels), then compress image rows by `tilt` (a camera looking down at a
    slant). Returns (2, 2) float64."""
    cos, sin = np.cos(angle), np.sin(angle)
    rotation = np.array([[cos, -sin], [sin, cos]])
    return radius * np.diag([1.0, tilt]) @ rotation @ np.diag(squash)


def base_colours(appearance: Appearance, rng: np.random.Generator, jitter: float) -> np.ndarray:
    """The class's two colours with a per-instance jitter of up to `jitter` per channel, (2, 3)."""
    colours = np.array([COLOURS[name] for name in appearance.colours], dtype=np.float32)
    colours += rng.uniform(-jitter, jitter, size=colours.shape).astype(np.float32)
    return np.clip(colours, 0.0, 255.0)


def _window(placement: Placement, width: int, height: int) -> tuple[int, int, int, int] | None:
    reach = placement.extent()
    x, y = placement.centre
    x0, x1 = max(int(np.floor(x - reach)), 0), min(int(np.ceil(x + reach)), width)
    y0, y1 = max(int(np.floor(y - reach)), 0), min(int(np.ceil(y + reach)), height)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, y0, x1, y1


def draw_object(canvas: np.ndarray, owner: np.ndarray, index: int, placement: Placement,
                light: tuple[float, float]) -> np.ndarray:
    """Paint one object over `canvas` and claim its pixels in `owner`.

    canvas: (H, W, 3) float32, modified in place. owner: (H, W) int16 instance-id map (-1 = none),
    modified in place. index: the id written into `owner`. light: unit (x, y) direction the light
    comes from, for the shading. Returns the object's full silhouette, (H, W) bool (what lies
    inside the image, whether or not later objects cover it).
    """
    height, width = owner.shape
    full = np.zeros((height, width), dtype=bool)
    window = _window(placement, width, height)
    if window is None:
        return full
    x0, y0, x1, y1 = window
    xs = np.arange(x0, x1, dtype=np.float32) + 0.5 - placement.centre[0]
    ys = np.arange(y0, y1, dtype=np.float32) + 0.5 - placement.centre[1]
    dx, dy = np.meshgrid(xs, ys)
    inverse = np.linalg.inv(placement.matrix).astype(np.float32)
    u = inverse[0, 0] * dx + inverse[0, 1] * dy
    v = inverse[1, 0] * dx + inverse[1, 1] * dy
    appearance = placement.appearance
    inside = shape_mask(appearance.shape, u, v)
    if not inside.any():
        return full
    weight = texture_weight(appearance.texture, appearance.shape, u, v, appearance.frequency,
                            placement.phase)[..., None]
    colour = placement.colours[0] * (1.0 - weight) + placement.colours[1] * weight
    shading = 1.0 + placement.shade * (dx * light[0] + dy * light[1]) / placement.extent()
    colour = colour * shading[..., None]
    region = canvas[y0:y1, x0:x1]
    region[inside] = colour[inside]
    owner[y0:y1, x0:x1][inside] = index
    full[y0:y1, x0:x1] = inside
    return full


def draw_scene(background: np.ndarray, placements: list[Placement], light: tuple[float, float],
               ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Paint `placements` (back to front) over a copy of `background`.

    background: (H, W, 3) float32. Returns (image (H, W, 3) float32, owner (H, W) int16 with the
    index in `placements` of the visible object per pixel or -1, full silhouettes: one (H, W) bool
    per placement).
    """
    canvas = background.copy()
    owner = np.full(background.shape[:2], -1, dtype=np.int16)
    full = [draw_object(canvas, owner, i, placement, light) for i, placement in enumerate(placements)]
    return canvas, owner, full


@dataclasses.dataclass(frozen=True)
class CameraLook:
    """What the camera and the light do to a finished image (the domain of a data set).

    cast: per-channel gain (colour of the light). gain: overall brightness. vignette: darkening
    at the corners (0 = none). blur: box-blur radius in pixels (0 = sharp). noise: std of the
    Gaussian sensor noise, in grey levels. saturation: 1 keeps colours, < 1 washes them out.
    """

    cast: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gain: float = 1.0
    vignette: float = 0.0
    blur: int = 0
    noise: float = 2.0
    saturation: float = 1.0


@functools.lru_cache(maxsize=8)
def _noise_bank(height: int, width: int) -> np.ndarray:
    # Unit Gaussian noise twice the image size, drawn once: each image adds a random crop of it.
    # Drawing fresh normals per image costs more than all of the image's other effects together.
    bank = np.random.default_rng(20220101).standard_normal(size=(2 * height, 2 * width, 3), dtype=np.float32)
    bank.flags.writeable = False
    return bank


def finish_image(image: np.ndarray, look: CameraLook, rng: np.random.Generator) -> np.ndarray:
    """Apply `look` to a float (H, W, 3) image in [0, 255]; returns (H, W, 3) uint8.

    Light (saturation, cast, gain, vignette) first, then the lens blur, then sensor noise.
    """
    height, width = image.shape[:2]
    if look.saturation != 1.0:
        grey = ((image[..., 0] + image[..., 1] + image[..., 2]) / np.float32(3))[..., None]  # .mean(axis=2) is slow
        image = grey + np.float32(look.saturation) * (image - grey)
    image = image * (np.asarray(look.cast, dtype=np.float32) * np.float32(look.gain))
    if look.vignette:
        ys = (np.arange(height, dtype=np.float32) + 0.5) / height - 0.5
        xs = (np.arange(width, dtype=np.float32) + 0.5) / width - 0.5
        radius2 = xs[None, :] ** 2 + ys[:, None] ** 2
        image = image * (1.0 - np.float32(look.vignette) * radius2 / 0.5)[..., None]
    image = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    if look.blur:
        image = np.asarray(Image.fromarray(image).filter(ImageFilter.BoxBlur(look.blur)))
    if look.noise:
        top, left = int(rng.integers(0, height + 1)), int(rng.integers(0, width + 1))
        noise = _noise_bank(height, width)[top:top + height, left:left + width]
        image = np.clip(np.rint(image + np.float32(look.noise) * noise), 0, 255).astype(np.uint8)
    return image
