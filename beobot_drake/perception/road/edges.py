"""Canny edge map on luminance, the first stage of road recognition (§3.2.1, Fig. 6).

DESIGN.md "Defaults where the paper is silent": Sobel aperture 7, high
threshold 400 * 7^2 = 19600 and low = 0.4 x high (the original
implementation's values; the squared aperture keeps the 400 of a 3x3 Sobel
meaningful for the larger kernel's gain).
"""

from __future__ import annotations

import cv2
import numpy as np

from beobot_drake.perception.road.road_config import CannyConfig
from beobot_drake.perception.road.road_messages import NEAR_PAD, EdgeMap

# The scorer accepts an edgel one column either side of a line (rounding).
_NEAR_KERNEL = np.ones((1, 3), dtype=np.uint8)


def check_rgb(rgb: np.ndarray, what: str = "image") -> None:
    """Raise ``ValueError`` unless ``rgb`` is a uint8 (H, W, 3) image."""
    if not (isinstance(rgb, np.ndarray) and rgb.dtype == np.uint8 and rgb.ndim == 3
            and rgb.shape[2] == 3):
        desc = (f"{rgb.dtype} {rgb.shape}" if isinstance(rgb, np.ndarray)
                else type(rgb).__name__)
        raise ValueError(f"{what}: expected a uint8 (H, W, 3) RGB image, got {desc}")


def canny_edges(rgb: np.ndarray, config: CannyConfig) -> np.ndarray:
    """uint8 (H, W) Canny edge map (255 on edgels) of an RGB image's luminance."""
    check_rgb(rgb, "canny_edges: rgb")
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    high = config.high_threshold
    return cv2.Canny(gray, config.low_ratio * high, high, apertureSize=config.aperture,
                     L2gradient=config.l2_gradient)


def edge_map_from_edges(edges: np.ndarray, stamp: float) -> EdgeMap:
    """Wrap a uint8 (H, W) edge image (non-zero on edgels) as an ``EdgeMap``."""
    if edges.ndim != 2 or edges.dtype != np.uint8:
        raise ValueError(f"edge_map_from_edges: edges must be uint8 (H, W), got "
                         f"{edges.dtype} {edges.shape}")
    # 0/1 bytes, padded, read as bool: three OpenCV calls, no NumPy pass over the map.
    near = cv2.threshold(cv2.dilate(edges, _NEAR_KERNEL), 0, 1, cv2.THRESH_BINARY)[1]
    near = cv2.copyMakeBorder(near, 0, 0, NEAR_PAD, NEAR_PAD, cv2.BORDER_CONSTANT, value=0)
    return EdgeMap(stamp=float(stamp), edges=edges, near=near.view(bool))


def compute_edge_map(rgb: np.ndarray, stamp: float, config: CannyConfig) -> EdgeMap:
    """The ``EdgeMap`` message of a frame acquired at ``stamp``."""
    return edge_map_from_edges(canny_edges(rgb, config), stamp)
