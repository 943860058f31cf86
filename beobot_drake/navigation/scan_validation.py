"""Checking an LRF scan before it updates the grid map (§3.2.2).

Beam classes, following REP-117 (``+inf``: no return within range, ``-inf``:
too close, NaN: erroneous):

* hit: finite, ``range_min <= r < upper`` and ``r > 0``. The endpoint is an
  obstacle, and the ray up to it is free space.
* no return: ``r >= upper``, including ``+inf``. Nothing within range, so the
  ray is free out to the map edge but holds no obstacle. ``upper`` is the
  scan's ``range_max``, or a tighter caller limit. CARMEN logs store the
  device maximum (50, 81.83, 81.91 m) for such beams.
* dropped: NaN, ``-inf``, ``r <= 0`` (the URG "no data" code) and
  ``r < range_min``. Such a beam cannot be placed and clears nothing.

``dropped`` counts every beam without an endpoint, so it includes the
no-return beams. ``no_return`` counts those alone. A scan whose geometry
cannot be trusted is refused with ``ScanError``: non-finite angle fields,
bad range limits, a ranges array that is not 1-D, or a beam count that is
not the expected one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from beobot_drake.messages import Immutable, LaserScan


class ScanError(ValueError):
    """A laser scan the grid map refuses (the message names the field and value)."""


@dataclass(frozen=True)
class ValidBeams(Immutable):
    """A scan's usable beams in the sensor frame (x forward, y left, metres).

    ``points`` (N, 2) are the hit endpoints and ``clear_dirs`` (M, 2) the unit
    directions of the no-return beams. ``dropped`` counts the beams without an
    endpoint (no-return beams included).
    """

    points: np.ndarray = field(repr=False)
    clear_dirs: np.ndarray = field(repr=False)
    dropped: int

    @property
    def no_return(self) -> int:
        return len(self.clear_dirs)


def _finite_field(scan: LaserScan, name: str) -> float:
    value = getattr(scan, name)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ScanError(f"laser_scan.{name}: not a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ScanError(f"laser_scan.{name}: must be finite, got {value!r}")
    return x


def _ranges(scan: LaserScan, expected_beams: int, increment: float) -> np.ndarray:
    try:
        r = np.asarray(scan.ranges, dtype=float)
    except (TypeError, ValueError):
        raise ScanError(f"laser_scan.ranges: not a float array, got "
                        f"{type(scan.ranges).__name__}") from None
    if r.ndim != 1 or r.size == 0:
        raise ScanError(f"laser_scan.ranges: must be a non-empty 1-D array, got shape {r.shape}")
    if expected_beams > 0 and r.size != expected_beams:
        raise ScanError(f"laser_scan.ranges: expected {expected_beams} beams, got {r.size}")
    if (r.size - 1) * abs(increment) > 2.0 * math.pi + 1e-9:
        raise ScanError(f"laser_scan.angle_increment: {increment!r} rad over {r.size} beams "
                        "spans more than 360 degrees")
    return r


def validate_scan(scan: LaserScan, *, expected_beams: int = 0,
                  max_range: float = 0.0) -> ValidBeams:
    """Split ``scan`` into hit endpoints and no-return directions (sensor frame).

    ``expected_beams`` > 0 refuses scans of any other length. ``max_range`` > 0
    lowers the no-return limit below ``scan.range_max``. Raises ``ScanError``
    for a scan whose geometry cannot be trusted; any float values in
    ``ranges`` are accepted and classified.
    """
    angle_min = _finite_field(scan, "angle_min")
    increment = _finite_field(scan, "angle_increment")
    if increment == 0.0:
        raise ScanError("laser_scan.angle_increment: must be non-zero, got 0.0")
    range_min = _finite_field(scan, "range_min")
    if range_min < 0.0:
        raise ScanError(f"laser_scan.range_min: must be >= 0, got {scan.range_min!r}")
    try:
        range_max = float(scan.range_max)
    except (TypeError, ValueError):
        raise ScanError(f"laser_scan.range_max: not a number, got {scan.range_max!r}") from None
    if not range_max > range_min:
        raise ScanError(f"laser_scan.range_max: must be > range_min {range_min!r}, "
                        f"got {scan.range_max!r}")
    r = _ranges(scan, expected_beams, increment)
    upper = min(range_max, max_range) if max_range > 0.0 else range_max

    hit = (r >= range_min) & (r > 0.0) & (r < upper)
    no_return = (r >= upper) & ~hit
    angles = angle_min + increment * np.arange(r.size)
    a_hit, r_hit = angles[hit], r[hit]
    a_clear = angles[no_return]
    return ValidBeams(points=np.stack([r_hit * np.cos(a_hit), r_hit * np.sin(a_hit)], axis=1),
                      clear_dirs=np.stack([np.cos(a_clear), np.sin(a_clear)], axis=1),
                      dropped=int(r.size - np.count_nonzero(hit)))


# A finite range this far beyond the device's range_max is not a measurement.
_BEYOND_RANGE_FACTOR = 1.5


def check_scan_bounds(scan: LaserScan, *, num_beams: int, range_min: float, range_max: float,
                      max_invalid_fraction: float) -> None:
    """Refuse (``ScanError``) a scan outside the laser's declared physical bounds (issue 14).

    The beam count must be ``num_beams``; the scan's own limits must lie within
    the device's [``range_min``, ``range_max``]; and at most
    ``max_invalid_fraction`` of the beams may have no usable range: NaN, -inf,
    a range <= 0 (the URG "no data" code), below ``range_min``, or finite and
    far beyond ``range_max``. +inf and ranges at ``range_max`` are no-return
    beams, which are data (open space). A blind or covered laser reports all
    ranges 0 or NaN, and nothing else would stop a planner that trusts it.
    """
    r = _ranges(scan, num_beams, _finite_field(scan, "angle_increment"))
    tol = 1e-6 * max(1.0, range_max)
    scan_min, scan_max = _finite_field(scan, "range_min"), _finite_field(scan, "range_max")
    if not (range_min - tol <= scan_min and scan_max <= range_max + tol):
        raise ScanError(f"laser_scan.range_min/range_max: ({scan.range_min!r}, "
                        f"{scan.range_max!r}) outside the device's ({range_min}, {range_max})")
    finite = np.isfinite(r)
    with np.errstate(invalid="ignore"):
        usable = (r == np.inf) | (finite & (r > 0.0) & (r >= range_min)
                                  & (r <= _BEYOND_RANGE_FACTOR * range_max))
    invalid = r.size - int(np.count_nonzero(usable))
    if invalid > max_invalid_fraction * r.size:
        raise ScanError(f"laser_scan.ranges: {invalid} of {r.size} beams have no usable range "
                        f"(NaN, -inf, <= 0 or below range_min {range_min}): a blind or covered "
                        f"laser (limit {max_invalid_fraction:.0%})")
