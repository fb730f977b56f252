"""D405-like depth corruption: z-dependent noise, edge dropouts, small holes, mm quantisation."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class DepthNoise:
    """Stereo depth error grows with z^2; the D405 is ~0.5 mm RMS at 10 cm, a few mm at 50 cm."""

    linear: float = 0.001  # sigma = linear * z + quadratic * z^2 (metres)
    quadratic: float = 0.004
    correlated_fraction: float = 0.5  # share of the variance in a smooth, patchy component
    min_range: float = 0.07  # the D405's minimum depth
    max_range: float = 1.2  # farther is reported missing
    edge_step: float = 0.01  # a jump of this many metres between neighbours is an edge
    edge_dropout: float = 0.6  # probability an edge pixel is lost
    holes_per_image: float = 8.0  # Poisson mean of small invalid blobs
    hole_radius: tuple[int, int] = (2, 7)


def d405_depth_mm(
    depth_m: np.ndarray, rng: np.random.Generator, noise: DepthNoise | None = None
) -> np.ndarray:
    """Clean metric depth (H, W) -> uint16 millimetres with D405-like noise; missing pixels are 0."""
    noise = noise or DepthNoise()
    z = np.asarray(depth_m, dtype=np.float64)
    h, w = z.shape
    sigma = noise.linear * z + noise.quadratic * z * z
    white = rng.standard_normal((h, w))
    coarse = cv2.resize(
        rng.standard_normal((h // 16 + 1, w // 16 + 1)), (w, h), interpolation=cv2.INTER_LINEAR
    )
    coarse /= max(coarse.std(), 1e-6)
    a = np.sqrt(noise.correlated_fraction)
    noisy = z + sigma * (a * coarse + np.sqrt(1.0 - a * a) * white)

    invalid = (z < noise.min_range) | (z > noise.max_range)
    # Stereo matching fails at depth discontinuities.
    jump = np.zeros((h, w), dtype=bool)
    jump[:, 1:] |= np.abs(np.diff(z, axis=1)) > noise.edge_step
    jump[1:, :] |= np.abs(np.diff(z, axis=0)) > noise.edge_step
    jump = cv2.dilate(jump.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    invalid |= jump & (rng.uniform(size=(h, w)) < noise.edge_dropout)
    holes = np.zeros((h, w), dtype=np.uint8)
    for _ in range(int(rng.poisson(noise.holes_per_image))):
        centre = (int(rng.integers(w)), int(rng.integers(h)))
        axes = (int(rng.integers(*noise.hole_radius)), int(rng.integers(*noise.hole_radius)))
        cv2.ellipse(holes, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
    invalid |= holes.astype(bool)

    mm = np.rint(noisy * 1000.0)
    mm[invalid] = 0
    return np.clip(mm, 0, 65535).astype(np.uint16)
