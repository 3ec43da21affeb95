"""The visual vocabulary of the synthetic objects: shape families and surface textures.

An object is drawn in its own normalised frame (u, v), where its outline fits the unit disc
(u right, v down, as image rows). A shape is a predicate on (u, v); a texture maps (u, v) to a
two-colour mix weight in {0, 1}. Because both live in the object's frame, the texture moves,
rotates and foreshortens with the object, as a printed label does on a real box or can.

Every function takes numpy arrays of any (equal) shape and is vectorised; nothing loops over
pixels.
"""

from __future__ import annotations

import numpy as np

SQRT3 = float(np.sqrt(3.0))


def _disc(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u * u + v * v <= 1.0


def _box(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.maximum(np.abs(u), np.abs(v)) <= 0.8


def _triangle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # Equilateral, circumradius 1, apex up (towards negative v, the top of the image).
    return (v <= 0.5) & (SQRT3 * u - v <= 1.0) & (-SQRT3 * u - v <= 1.0)


def _star(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # Five points; the radius falls from 1 at a point to 0.42 between two points.
    angle = np.arctan2(u, -v)  # 0 at the top point
    phase = np.mod(angle * (5.0 / (2.0 * np.pi)), 1.0)
    tip = np.abs(2.0 * phase - 1.0)  # 1 between points, 0 at a point
    radius = 1.0 - 0.58 * tip
    return u * u + v * v <= radius * radius


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    au, av = np.abs(u), np.abs(v)
    return ((au <= 0.32) & (av <= 0.95)) | ((av <= 0.32) & (au <= 0.95))


def _ring(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    r2 = u * u + v * v
    return (r2 <= 1.0) & (r2 >= 0.5 * 0.5)


def _hexagon(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    au, av = np.abs(u), np.abs(v)
    return (av <= SQRT3 / 2.0) & (SQRT3 * au + av <= SQRT3)


def _crescent(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return (u * u + v * v <= 1.0) & ((u - 0.5) ** 2 + v * v > 0.78 ** 2)


def _capsule(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # A bar of half-width 0.42 with round ends, overall half-length 1.
    au, av = np.abs(u), np.abs(v)
    body = (au <= 0.58) & (av <= 0.42)
    ends = (au - 0.58) ** 2 + av * av <= 0.42 ** 2
    return body | ends


def _diamond(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.abs(u) + np.abs(v) <= 1.0


#: shape name -> (predicate, inscribed radius, circumscribed radius) in the object frame.
#: The radii let a scene hide one object exactly behind another (a hidden BOP instance).
SHAPES: dict[str, tuple] = {
    "disc": (_disc, 1.0, 1.0),
    "box": (_box, 0.8, 0.8 * np.sqrt(2.0)),
    "triangle": (_triangle, 0.5, 1.0),
    "star": (_star, 0.42, 1.0),
    "cross": (_cross, 0.32, 1.0),
    "ring": (_ring, 0.0, 1.0),  # the hole shows what lies behind: never an occluder
    "hexagon": (_hexagon, SQRT3 / 2.0, 1.0),
    "crescent": (_crescent, 0.0, 1.0),
    "capsule": (_capsule, 0.42, 1.0),
    "diamond": (_diamond, 1.0 / np.sqrt(2.0), 1.0),
}


def shape_mask(shape: str, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Boolean mask of `shape` at object-frame coordinates (u, v) (arrays of equal shape)."""
    try:
        predicate = SHAPES[shape][0]
    except KeyError:
        raise ValueError(f"unknown shape {shape!r}; known: {sorted(SHAPES)}") from None
    return predicate(u, v)


def inscribed_radius(shape: str) -> float:
    """Radius of the largest disc centred at the origin inside `shape` (0 if it has a hole)."""
    return float(SHAPES[shape][1])


def circumscribed_radius(shape: str) -> float:
    """Radius of the smallest disc centred at the origin containing `shape`."""
    return float(SHAPES[shape][2])


def _bands(x: np.ndarray, frequency: float, phase: float) -> np.ndarray:
    # Alternating bands, `frequency` bands per unit length of the object frame.
    return np.mod(x * (frequency / 2.0) + phase, 1.0) < 0.5


def texture_weight(texture: str, shape: str, u: np.ndarray, v: np.ndarray,
                   frequency: float, phase: float) -> np.ndarray:
    """Mix weight in {0, 1} of the second colour, at object-frame coordinates (u, v).

    frequency: bands (or cells) per unit length of the object frame, so a disc with frequency 3
    shows about six bands across. phase: offset in [0, 1) of the pattern within the object.
    Returns a float32 array of the shape of u.
    """
    if texture == "plain":
        weight = np.zeros(np.shape(u), dtype=bool)
    elif texture == "stripes":
        weight = _bands(u, frequency, phase)
    elif texture == "checker":
        weight = _bands(u, frequency, phase) ^ _bands(v, frequency, phase)
    elif texture == "dots":
        cell = 2.0 / frequency
        du = np.mod(u + phase * cell, cell) / cell - 0.5
        dv = np.mod(v + phase * cell, cell) / cell - 0.5
        weight = du * du + dv * dv < 0.3 ** 2
    elif texture == "rings":
        weight = _bands(np.sqrt(u * u + v * v), frequency, phase)
    elif texture == "halves":
        weight = u > 0.0
    elif texture == "grid":
        cell = 2.0 / frequency
        weight = (np.mod(u + phase * cell, cell) < 0.28 * cell) | (np.mod(v + phase * cell, cell) < 0.28 * cell)
    elif texture == "border":
        # The outline band: points of the shape outside the same shape shrunk by 35 %.
        weight = ~shape_mask(shape, u / 0.65, v / 0.65)
    else:
        raise ValueError(f"unknown texture {texture!r}; known: {sorted(TEXTURES)}")
    return weight.astype(np.float32)


#: Every texture `texture_weight` draws.
TEXTURES: tuple[str, ...] = ("plain", "stripes", "checker", "dots", "rings", "halves", "grid", "border")
