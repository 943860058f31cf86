"""ROS occupancy maps as discrete maps D (§3.2.2 values), resampled to the local map's cells.

Two formats from ``../shared/data/maps``:
- ROS map_server maps: a PGM image plus a YAML file with ``image``,
  ``resolution``, ``origin`` [x, y, yaw], ``negate``, ``occupied_thresh`` and
  ``free_thresh``. As map_server does, a pixel p (0..maxval) has occupancy
  probability (maxval - p) / maxval, or p / maxval with ``negate``; above
  ``occupied_thresh`` it is occupied, below ``free_thresh`` free, otherwise
  unknown (the "trinary" mode, the only one these maps use).
- a raw costmap PGM (``willow_costmap.pgm``, navfn's test map): costs 0..254,
  lethal (254) is occupied, 255 (no information) unknown, any other cost free.
  The file has no YAML; its resolution defaults to the 5 cm of the Willow
  Garage map it was made from.

D uses -1 unknown, 0 free, 1 occupied; row 0 is the top of the image (the
largest y), as in the file. Any bad file or field raises ``MapFileError``
naming the file, the field and the value.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from beobot_drake.messages import Immutable
from beobot_drake.navigation.local_map import FREE, OCCUPIED, UNKNOWN

LOCAL_MAP_CELL = 0.15  # §3.2.2: 15 cm cells
LETHAL_COST = 254
NO_INFORMATION = 255


class MapFileError(ValueError):
    """A map file or one of its fields is missing or invalid."""


@dataclass(frozen=True)
class OccupancyGrid(Immutable):
    """A discrete map D (float32, rows x cols) at ``resolution`` m per cell.

    ``origin`` is the world pose (x, y, yaw) of the lower-left corner of the
    bottom-left cell, as in the map YAML.
    """

    occupancy: np.ndarray = field(repr=False)
    resolution: float
    origin: tuple[float, float, float]
    source: str


# Magic, width, height, maxval, separated by whitespace and "#" comments (netpbm's header).
_PGM_HEADER = re.compile(rb"(P[25])" + rb"(?:\s|#[^\n]*\n)+(\d+)" * 3 + rb"\s")


def read_pgm(path: str | Path) -> tuple[np.ndarray, int]:
    """(pixels, maxval) of a binary (P5) or ASCII (P2) PGM; uint8 or uint16, row 0 at the top.

    OpenCV decodes the pixels (unscaled: 0..maxval); the header is read here
    only for maxval, which OpenCV does not report, and for clear errors.
    """
    path = Path(path)
    if not path.is_file():
        raise MapFileError(f"{path}: map image not found")
    with path.open("rb") as f:
        head = f.read(4096)
    m = _PGM_HEADER.match(head)
    if m is None:
        raise MapFileError(f"{path}: header {head[:16]!r} is not a PGM (P5/P2) header")
    width, height, maxval = (int(v) for v in m.groups()[1:])
    if width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise MapFileError(f"{path}: header width={width}, height={height}, maxval={maxval} "
                           "out of range")
    pixels = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if pixels is None or pixels.shape != (height, width):
        raise MapFileError(f"{path}: pixel data does not hold the header's {width}x{height} "
                           "pixels (OpenCV could not decode it)")
    return pixels, maxval


def _field(cfg: dict, name: str, path: Path) -> object:
    if name not in cfg:
        raise MapFileError(f"{path}: field {name!r} is missing")
    return cfg[name]


def _number(cfg: dict, name: str, path: Path, lo: float, hi: float) -> float:
    value = _field(cfg, name, path)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            lo <= value <= hi) or not math.isfinite(value):
        raise MapFileError(f"{path}: field {name!r} = {value!r}: must be a number in "
                           f"[{lo}, {hi}]")
    return float(value)


def load_ros_map(yaml_path: str | Path) -> OccupancyGrid:
    """A map_server map (YAML + PGM) as D at its own resolution (see module doc)."""
    path = Path(yaml_path)
    if not path.is_file():
        raise MapFileError(f"{path}: map YAML not found")
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise MapFileError(f"{path}: malformed YAML: {err}") from None
    if not isinstance(cfg, dict):
        raise MapFileError(f"{path}: top level must be a mapping, got {type(cfg).__name__}")
    image = _field(cfg, "image", path)
    if not isinstance(image, str) or not image:
        raise MapFileError(f"{path}: field 'image' = {image!r}: must be a file name")
    resolution = _number(cfg, "resolution", path, 1e-6, 1e3)
    origin = _field(cfg, "origin", path)
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in origin)):
        raise MapFileError(f"{path}: field 'origin' = {origin!r}: must be [x, y, yaw]")
    negate = _field(cfg, "negate", path)
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapFileError(f"{path}: field 'negate' = {negate!r}: must be 0 or 1")
    occ_t = _number(cfg, "occupied_thresh", path, 0.0, 1.0)
    free_t = _number(cfg, "free_thresh", path, 0.0, 1.0)
    if free_t >= occ_t:
        raise MapFileError(f"{path}: field 'free_thresh' = {free_t!r}: must be below "
                           f"occupied_thresh = {occ_t!r}")
    mode = cfg.get("mode", "trinary")
    if mode != "trinary":
        raise MapFileError(f"{path}: field 'mode' = {mode!r}: only 'trinary' is supported")
    pixels, maxval = read_pgm(path.parent / image)
    p = pixels / maxval if negate else (maxval - pixels.astype(float)) / maxval
    d = np.full(p.shape, UNKNOWN, dtype=np.float32)
    d[p > occ_t] = OCCUPIED
    d[p < free_t] = FREE
    return OccupancyGrid(d, resolution, (float(origin[0]), float(origin[1]), float(origin[2])),
                         str(path))


def load_costmap(pgm_path: str | Path, resolution: float = 0.05,
                 lethal: int = LETHAL_COST) -> OccupancyGrid:
    """A raw 0..254 costmap PGM as D (see module doc); origin at (0, 0, 0)."""
    path = Path(pgm_path)
    if not resolution > 0:
        raise MapFileError(f"{path}: resolution = {resolution!r}: must be > 0")
    cost, _ = read_pgm(path)
    d = np.full(cost.shape, FREE, dtype=np.float32)
    d[cost >= lethal] = OCCUPIED
    d[cost == NO_INFORMATION] = UNKNOWN
    return OccupancyGrid(d, float(resolution), (0.0, 0.0, 0.0), str(path))


def resample(grid: OccupancyGrid, cell: float = LOCAL_MAP_CELL) -> OccupancyGrid:
    """``grid`` at ``cell`` m per cell, aligned at the origin (lower-left) corner.

    A coarse cell is occupied if any of its fine cells is, else free if any
    is free, else unknown: occupancy is never thinned away.
    """
    if not cell >= grid.resolution:
        raise MapFileError(f"{grid.source}: resample cell = {cell!r}: must be >= the map "
                           f"resolution {grid.resolution!r}")
    # Rank so that a maximum picks occupied over free over unknown.
    rank = np.where(grid.occupancy >= OCCUPIED, 2, np.where(grid.occupancy == FREE, 1, 0))
    rank = rank[::-1].astype(np.int8)  # row 0 at the bottom, where the origin is
    ratio = grid.resolution / cell

    def starts(n: int) -> np.ndarray:
        coarse = np.floor((np.arange(n) + 0.5) * ratio).astype(int)
        return np.flatnonzero(np.r_[True, coarse[1:] != coarse[:-1]])

    rank = np.maximum.reduceat(rank, starts(rank.shape[0]), axis=0)
    rank = np.maximum.reduceat(rank, starts(rank.shape[1]), axis=1)
    d = np.choose(rank[::-1], [np.float32(UNKNOWN), np.float32(FREE), np.float32(OCCUPIED)])
    return OccupancyGrid(d.astype(np.float32), float(cell), grid.origin, grid.source)
