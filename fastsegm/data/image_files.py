"""Reading image files with errors that name the file: RGB images, 8-bit masks, header sizes.

PIL decodes PNG and JPEG; a missing file raises FileNotFoundError, anything PIL cannot decode
(truncated, not an image) raises ValueError, both with the path in the message.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

_DECODE_ERRORS = (OSError, UnidentifiedImageError, SyntaxError, ValueError, EOFError)


def _open(path: Path, what: str) -> Image.Image:
    try:
        return Image.open(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: {what} file is missing") from None
    except _DECODE_ERRORS as exc:
        raise ValueError(f"{path}: cannot read {what} (damaged, truncated or not an image): "
                         f"{exc}") from None


def _decoded(image: Image.Image, path: Path, what: str) -> Image.Image:
    try:
        image.load()
    except _DECODE_ERRORS as exc:
        raise ValueError(f"{path}: {what} is damaged or truncated: {exc}") from None
    return image


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """Decode an image file as (H, W, 3) uint8 RGB (grey or palette images are converted).

    Raises FileNotFoundError if missing, ValueError if truncated or not an image.
    """
    path = Path(path)
    with _open(path, "image") as image:
        image = _decoded(image, path, "image")
        if image.mode != "RGB":
            image = image.convert("RGB")
        # np.array, not np.asarray: PIL's buffer is read-only, and torch (and augmentations)
        # want a writable array.
        return np.array(image)


def read_channel(path: str | os.PathLike, channel: str, size: tuple[int, int] | None = None
                 ) -> np.ndarray:
    """One channel ('R', 'G', 'B') of an image as (H, W) uint8, optionally resized bilinearly.

    size: (width, height) to resize to (PIL BILINEAR), or None for the file's own size.
    Raises FileNotFoundError if missing, ValueError if truncated or not an image.
    """
    path = Path(path)
    with _open(path, "image") as image:
        image = _decoded(image, path, "image")
        if image.mode != "RGB":
            image = image.convert("RGB")
        band = image.getchannel(channel)
        if size is not None and band.size != tuple(size):
            # Resizing the one channel we need gives the same values as resizing RGB (the filter
            # is per channel) at a third of the cost.
            band = band.resize(tuple(size), Image.Resampling.BILINEAR)
        return np.asarray(band)


def read_mask(path: str | os.PathLike, out: np.ndarray | None = None) -> np.ndarray:
    """Decode a single-channel mask image as (H, W) bool (non-zero = object).

    Non-zero rather than 255 so that masks stored as 0/1 are not silently read as empty.
    out: optional (H, W) bool array to write into (readers fill one (N, H, W) block in place
    instead of stacking N copies); its shape is the size the mask must have.
    Raises FileNotFoundError if missing, ValueError if truncated, not an image, not one channel
    or not of `out`'s size.
    """
    path = Path(path)
    with _open(path, "mask") as image:
        image = _decoded(image, path, "mask")
        if image.mode not in ("L", "1", "P", "I", "I;16"):
            raise ValueError(f"{path}: mask must be a single-channel image, got mode {image.mode}")
        values = np.asarray(image)
    if out is None:
        return values != 0
    if values.shape != out.shape:
        raise ValueError(f"{path}: mask is {values.shape[1]}x{values.shape[0]} but its image is "
                         f"{out.shape[1]}x{out.shape[0]}")
    return np.not_equal(values, 0, out=out)


def image_size(path: str | os.PathLike) -> tuple[int, int]:
    """(width, height) from the file header only (no pixel is decoded).

    Raises FileNotFoundError if missing, ValueError if the header is unreadable.
    """
    path = Path(path)
    with _open(path, "image") as image:
        return image.size


def verify_image(path: str | os.PathLike) -> tuple[int, int]:
    """Fully decode an image to prove it is intact; returns its (width, height).

    Raises FileNotFoundError if missing, ValueError if truncated or damaged.
    """
    path = Path(path)
    with _open(path, "image") as image:
        _decoded(image, path, "image")
        return image.size
