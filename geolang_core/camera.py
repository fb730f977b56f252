"""Pinhole camera intrinsics, shared by the predictor, the generator and the ROS plumbing."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a ``width`` x ``height`` image (optical frame: x right, y down, z out).

    ``distortion`` holds plumb_bob coefficients (k1, k2, t1, t2, k3) when known; back-projection
    here ignores it (the D405's colour distortion is small at the image centre).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    distortion: tuple[float, ...] = field(default=())

    def __post_init__(self) -> None:
        values = (self.fx, self.fy, self.cx, self.cy)
        if not all(np.isfinite(v) for v in values) or self.fx <= 0 or self.fy <= 0:
            msg = f'invalid intrinsics fx={self.fx} fy={self.fy} cx={self.cx} cy={self.cy}'
            raise ValueError(msg)
        if self.width <= 0 or self.height <= 0:
            msg = f'invalid image size {self.width}x{self.height}'
            raise ValueError(msg)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the usual name
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_K(  # noqa: N802 (K is the camera matrix's usual name)
        cls, K: np.ndarray, width: int, height: int, distortion: tuple[float, ...] = ()
    ) -> CameraIntrinsics:
        """Build from a 3x3 (or flat 9) camera matrix."""
        K = np.asarray(K, dtype=float).reshape(3, 3)
        return cls(
            float(K[0, 0]),
            float(K[1, 1]),
            float(K[0, 2]),
            float(K[1, 2]),
            int(width),
            int(height),
            tuple(distortion),
        )

    @classmethod
    def parse(cls, text: str, width: int, height: int) -> CameraIntrinsics:
        """Parse ``"fx,fy,cx,cy"`` (the CLI's ``--intrinsics``)."""
        parts = [p for p in text.replace(' ', '').split(',') if p]
        if len(parts) != 4:
            msg = f'--intrinsics wants "fx,fy,cx,cy", got {text!r}'
            raise ValueError(msg)
        fx, fy, cx, cy = (float(p) for p in parts)
        return cls(fx, fy, cx, cy, int(width), int(height))

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera at another resolution (pixel-centre convention)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            self.fx * sx,
            self.fy * sy,
            (self.cx + 0.5) * sx - 0.5,
            (self.cy + 0.5) * sy - 0.5,
            width,
            height,
            self.distortion,
        )

    def backproject(self, u: float | np.ndarray, v: float | np.ndarray, z: float | np.ndarray) -> np.ndarray:
        """Pixel (u, v) at depth z (metres along the optical axis) -> point(s) (..., 3), optical frame."""
        u, v, z = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float), np.asarray(z, float))
        return np.stack([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], axis=-1)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Point(s) (..., 3) in the optical frame -> pixels (..., 2)."""
        p = np.asarray(points, float)
        z = p[..., 2]
        return np.stack([self.fx * p[..., 0] / z + self.cx, self.fy * p[..., 1] / z + self.cy], axis=-1)

    def to_dict(self) -> dict:
        return {
            'fx': self.fx,
            'fy': self.fy,
            'cx': self.cx,
            'cy': self.cy,
            'width': self.width,
            'height': self.height,
            'distortion': list(self.distortion),
        }

    @classmethod
    def from_dict(cls, data: dict) -> CameraIntrinsics:
        return cls(
            float(data['fx']),
            float(data['fy']),
            float(data['cx']),
            float(data['cy']),
            int(data['width']),
            int(data['height']),
            tuple(float(d) for d in data.get('distortion', ())),
        )


# D405 colour stream at 640x480 (typical factory values; realsense-ros publishes the real ones).
D405_640x480 = CameraIntrinsics(fx=433.0, fy=433.0, cx=320.0, cy=240.0, width=640, height=480)
