"""Synthetic road frames from a pitched pinhole camera, for tests of calibration and dashes.

A flat road with painted stripes (solid or dashed) seen by a camera at
``height_m`` above it, pitched ``pitch_deg`` nose down and yawed
``yaw_deg`` (CCW) from the road direction, ``offset_m`` left of the lane
centre. A ground point (X forward, Y left) maps to

    u = cx + fx (P . x_c) / (P . z_c),  v = cy + fy (P . y_c) / (P . z_c)

with P = (X, Y, -h) and the optical axis z_c = (cos t, 0, -sin t) for
pitch t, so the horizon of the road (X -> infinity) is the row
cy - fy tan(t), the quantity ``horizon_calibration`` recovers. Stripes are
filled at 4x and area-averaged down (anti-aliased edges, as a real lens).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

_SS = 4  # supersampling factor


@dataclass(frozen=True)
class PinholeView:
    """A camera on a flat road: intrinsics (pixels) and pose."""

    width: int = 320
    height: int = 240
    fx: float = 160.0 / math.tan(math.radians(30.0))  # the sim camera's 60 deg lens
    cx: float = 159.5
    cy: float = 119.5
    height_m: float = 1.5
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    offset_m: float = 0.0

    @property
    def horizon_row(self) -> float:
        """Row of the road's horizon: cy - fy tan(pitch) (square pixels, fy = fx)."""
        return self.cy - self.fx * math.tan(math.radians(self.pitch_deg))

    def project(self, x_fwd: np.ndarray, y_left: np.ndarray) -> np.ndarray:
        """(N, 2) pixel (u, v) of ground points in road coordinates."""
        psi, t = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        y = np.asarray(y_left, dtype=float) - self.offset_m
        x = np.asarray(x_fwd, dtype=float)
        # Into the camera's heading: rotate the road by -yaw.
        xr = math.cos(psi) * x + math.sin(psi) * y
        yr = -math.sin(psi) * x + math.cos(psi) * y
        zr = np.full_like(xr, -self.height_m)
        depth = math.cos(t) * xr - math.sin(t) * zr
        right = -yr
        down = -math.sin(t) * xr - math.cos(t) * zr
        return np.column_stack([self.cx + self.fx * right / depth,
                                self.cy + self.fx * down / depth])


@dataclass(frozen=True)
class Stripe:
    """A painted line at ``y_m`` (left of the lane centre), dashed if ``dash_m`` > 0."""

    y_m: float
    width_m: float = 0.15
    dash_m: float = 0.0
    gap_m: float = 0.0
    phase_m: float = 0.0


def _stripe_polygons(stripe: Stripe, near_m: float, far_m: float) -> list[tuple[float, float]]:
    if stripe.dash_m <= 0:
        return [(near_m, far_m)]
    period = stripe.dash_m + stripe.gap_m
    start = near_m - (near_m - stripe.phase_m) % period
    out = []
    while start < far_m:
        a, b = max(start, near_m), min(start + stripe.dash_m, far_m)
        if b > a:
            out.append((a, b))
        start += period
    return out


def render_road(view: PinholeView, stripes: tuple[Stripe, ...], *, road_half_m: float = 6.0,
                noise: float = 3.0, seed: int = 0, far_m: float = 150.0) -> np.ndarray:
    """uint8 (H, W, 3) RGB frame: sky, grass, asphalt and the stripes, with pixel noise."""
    w, h = view.width * _SS, view.height * _SS
    img = np.full((h, w), 70, dtype=np.uint8)
    horizon = int(round((view.horizon_row + 0.5) * _SS))
    img[:max(0, min(h, horizon))] = 190

    def fill(y0: float, y1: float, x0: float, x1: float, value: int) -> None:
        xs = np.geomspace(x0, x1, 40)
        uv = np.vstack([view.project(xs, np.full_like(xs, y0)),
                        view.project(xs[::-1], np.full_like(xs, y1))])
        pts = np.rint(((uv + 0.5) * _SS - 0.5) * 16).astype(np.int32)
        cv2.fillPoly(img, [pts], int(value), lineType=cv2.LINE_8, shift=4)

    near = 1.0
    fill(-road_half_m, road_half_m, near, far_m, 95)
    for s in stripes:
        for a, b in _stripe_polygons(s, near, far_m):
            fill(s.y_m - 0.5 * s.width_m, s.y_m + 0.5 * s.width_m, a, b, 225)
    small = cv2.resize(img, (view.width, view.height), interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(seed)
    noisy = np.clip(small + rng.normal(0.0, noise, small.shape), 0, 255).astype(np.uint8)
    return np.repeat(noisy[:, :, None], 3, axis=2)
