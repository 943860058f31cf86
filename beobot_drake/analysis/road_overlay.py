"""Road recognition overlay for the dashboard and debugging (Fig. 16, lower left).

Draws, on a copy of the frame: the calibrated horizon (thin grey), the road
lines (red, from the bottom point through the support point to the horizon),
the VP (green disk) and the lateral position (blue stub on the image bottom,
shifted by the lateral deviation in pixels from the image centre).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from beobot_drake.perception.road.edges import check_rgb
from beobot_drake.perception.road.road_lines import x_at_row
from beobot_drake.perception.road.road_messages import RoadLines

_GREEN, _RED, _BLUE, _GREY = (0, 220, 0), (230, 40, 30), (30, 90, 255), (160, 160, 160)
_STUB_PX = 24


def _pt(x: float, y: float) -> tuple[int, int]:
    return int(round(x)), int(round(y))


def draw_road_overlay(rgb: np.ndarray, road: RoadLines, lateral_px: float = 0.0) -> np.ndarray:
    """A uint8 RGB copy of ``rgb`` with the VP, road lines and lateral stub drawn."""
    check_rgb(rgb, "draw_road_overlay: rgb")
    out = np.ascontiguousarray(rgb).copy()
    h, w = out.shape[:2]
    horizon = road.horizon_row
    cv2.line(out, _pt(0, horizon), _pt(w - 1, horizon), _GREY, 1)
    for line in road.lines:
        top = x_at_row(line, horizon)
        cv2.line(out, _pt(line[0], line[1]), _pt(top, horizon), _RED, 2, cv2.LINE_AA)
    if road.has_vp:
        cv2.circle(out, _pt(*road.vp), 5, _GREEN, -1, cv2.LINE_AA)
    if math.isfinite(lateral_px):
        x = 0.5 * (w - 1) + lateral_px
        cv2.line(out, _pt(x, h - 1), _pt(x, h - 1 - _STUB_PX), _BLUE, 4)
    return out
