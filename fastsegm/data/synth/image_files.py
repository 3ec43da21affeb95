"""Image files of the synthetic sets: PNG for images and masks, JPEG for HO-3D segmentations.

Both encoders are deterministic, so a rerun with the same seed writes byte-identical files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

PNG_LEVEL = 1          # zlib level: fast to write; the files are small anyway
JPEG_QUALITY = 90      # HO-3D v2's rendered segmentations are JPEGs too (so slightly noisy)


def save_png(path: Path, array: np.ndarray) -> None:
    """Save a uint8 (H, W) or (H, W, 3) array as PNG (the folder must exist)."""
    Image.fromarray(array).save(path, format="PNG", compress_level=PNG_LEVEL)


def save_jpeg(path: Path, array: np.ndarray) -> None:
    """Save a uint8 (H, W, 3) array as JPEG (the folder must exist).

    Chroma is not subsampled (4:4:4): the objects of the small synthetic images are a few tens of
    pixels across, and 4:2:0 would blur the blue/red edges over a larger share of them than it
    does on the real 320x240 segmentations.
    """
    Image.fromarray(array).save(path, format="JPEG", quality=JPEG_QUALITY, subsampling=0)
