"""A camera's intrinsics, mounting pitch and horizon row: the calibration road recognition needs.

§3.2.1 votes for the VP on "the manually calibrated horizon line", and the
VP column becomes a heading through the lens (0.16875 deg/px for the
paper's 60 deg lens). On a new robot both come from this record, which
``beobot calibrate-camera`` writes and ``beobot road`` (and later the
hardware station) reads. It is a flat YAML mapping:

    image_width: 960        # input frames, pixels (required)
    image_height: 540
    fx: 831.4               # intrinsics in input pixels (default: a 60 deg lens,
    fy: 831.4               #   square pixels, principal point at the centre)
    cx: 479.5
    cy: 269.5
    pitch_deg: -3.6         # mounting pitch, positive nose down (optional)
    horizon_row: 137.0      # horizon in the 320x240 working image (optional)
    horizon_row_input: 308.8  # the same in input pixels (optional)
    calibration: {...}      # how it was measured (free-form, optional)

A level pinhole camera pitched down by theta sees the horizon of a flat
ground at v = cy - fy tan(theta). The horizon row, when given, wins; else
it follows from the pitch; else the camera is level (v = cy). Given both,
they must agree within ``AGREE_PX``. Frames are resized to the working
320x240 (``WORK_SIZE``) by area averaging, so a pixel centre x maps to
(x + 0.5) s - 0.5 in the other image, s the size ratio.

No Drake here: the loader checks every field itself, and a bad one raises
``CameraCalibrationError`` naming the file, the field and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

WORK_SIZE = (320, 240)
# The sim camera's lens (station.camera.fov_deg, §4).
DEFAULT_FOV_DEG = 60.0
AGREE_PX = 1.0
_FLOATS = ("fx", "fy", "cx", "cy", "pitch_deg", "horizon_row", "horizon_row_input")
_FIELDS = ("image_width", "image_height") + _FLOATS + ("calibration",)


class CameraCalibrationError(ValueError):
    """A camera YAML is missing, malformed or inconsistent."""


def to_input(x: float, scale: float) -> float:
    """A working-image pixel coordinate in an image ``scale`` times larger (pixel centres)."""
    return (x + 0.5) * scale - 0.5


def to_work(x: float, scale: float) -> float:
    """Inverse of ``to_input``."""
    return (x + 0.5) / scale - 0.5


@dataclass(frozen=True)
class CameraCalibration:
    """Intrinsics (input pixels), pitch (deg, + down) and horizon (working rows) of a camera."""

    image_width: int
    image_height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pitch_deg: float | None = None
    horizon_row: float | None = None
    calibration: dict = field(default_factory=dict)

    @property
    def scale(self) -> tuple[float, float]:
        """(sx, sy): input pixels per working pixel, horizontally and vertically."""
        return self.image_width / WORK_SIZE[0], self.image_height / WORK_SIZE[1]

    @property
    def fov_deg(self) -> float:
        """Horizontal field of view of the lens."""
        return math.degrees(2.0 * math.atan(0.5 * self.image_width / self.fx))

    def horizon_input(self) -> float:
        """The horizon row in input pixels."""
        if self.horizon_row is not None:
            return to_input(self.horizon_row, self.scale[1])
        return horizon_from_pitch(self.cy, self.fy, self.pitch_deg or 0.0)

    def horizon_work(self) -> float:
        """The horizon row in the 320x240 working image (road.geometry.horizon_row)."""
        if self.horizon_row is not None:
            return self.horizon_row
        return to_work(self.horizon_input(), self.scale[1])

    def pitch(self) -> float:
        """Mounting pitch (deg, + nose down): given, or from the horizon."""
        if self.pitch_deg is not None:
            return self.pitch_deg
        return pitch_from_horizon(self.cy, self.fy, self.horizon_input())

    def for_size(self, width: int, height: int, source: str = "camera") -> CameraCalibration:
        """The same camera at another frame size (same aspect ratio): intrinsics scaled.

        Raises ``CameraCalibrationError`` naming ``source`` if the aspect differs.
        """
        if (width, height) == (self.image_width, self.image_height):
            return self
        if abs(width * self.image_height - height * self.image_width) > 0.01 * width * height:
            raise CameraCalibrationError(
                f"{source}: image_width x image_height = {self.image_width}x{self.image_height} "
                f"but the frames are {width}x{height}: another aspect ratio; calibrate this "
                "camera mode")
        s = width / self.image_width
        return CameraCalibration(width, height, self.fx * s, self.fy * s,
                                 to_input(self.cx, s), to_input(self.cy, s),
                                 self.pitch_deg, self.horizon_row, dict(self.calibration))


def horizon_from_pitch(cy: float, fy: float, pitch_deg: float) -> float:
    """Row of a flat ground's horizon for a camera pitched ``pitch_deg`` down."""
    return cy - fy * math.tan(math.radians(pitch_deg))


def pitch_from_horizon(cy: float, fy: float, horizon_row: float) -> float:
    """Pitch (deg, + nose down) that puts the horizon at ``horizon_row`` (same pixels as cy)."""
    return math.degrees(math.atan((cy - horizon_row) / fy))


def default_calibration(width: int, height: int,
                        fov_deg: float = DEFAULT_FOV_DEG) -> CameraCalibration:
    """A level camera with the sim camera's lens: square pixels, centred principal point."""
    fx = 0.5 * width / math.tan(0.5 * math.radians(fov_deg))
    return CameraCalibration(width, height, fx, fx, 0.5 * (width - 1), 0.5 * (height - 1))


def _number(path: str, key: str, value: object, *, integer: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok and integer:
        ok = isinstance(value, int) or float(value).is_integer()
    if not ok or not math.isfinite(float(value)):
        kind = "a whole number" if integer else "a finite number"
        raise CameraCalibrationError(f"{path}: {key} = {value!r}: must be {kind}")
    return float(value)


def load_camera_calibration(path: str | Path) -> CameraCalibration:
    """Read and check a camera YAML (module docstring); errors name file, field and value."""
    src = str(path)
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise CameraCalibrationError(f"{src}: cannot read the camera file: "
                                     f"{err.strerror or err}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise CameraCalibrationError(f"{src}: not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise CameraCalibrationError(f"{src}: expected a mapping of camera fields "
                                     f"({', '.join(_FIELDS)}), got {data!r}")
    return calibration_from_dict(data, src)


def calibration_from_dict(data: dict, src: str = "camera") -> CameraCalibration:
    """``load_camera_calibration`` on an already parsed mapping."""
    unknown = sorted(str(k) for k in data if k not in _FIELDS)
    if unknown:
        raise CameraCalibrationError(f"{src}: {unknown[0]} = {data[unknown[0]]!r}: unknown "
                                     f"field (known: {', '.join(_FIELDS)})")
    for key in ("image_width", "image_height"):
        if key not in data:
            raise CameraCalibrationError(f"{src}: {key}: missing (the input frames' size)")
        if _number(src, key, data[key], integer=True) < 1:
            raise CameraCalibrationError(f"{src}: {key} = {data[key]!r}: must be >= 1")
    width, height = int(data["image_width"]), int(data["image_height"])
    v = {k: _number(src, k, data[k]) for k in _FLOATS if data.get(k) is not None}
    base = default_calibration(width, height)
    fx, fy = v.get("fx", base.fx), v.get("fy", v.get("fx", base.fy))
    for key, value in (("fx", fx), ("fy", fy)):
        if not value > 0:
            raise CameraCalibrationError(f"{src}: {key} = {value!r}: must be > 0 (pixels)")
    cx, cy = v.get("cx", base.cx), v.get("cy", base.cy)
    if not (0 <= cx <= width - 1 and 0 <= cy <= height - 1):
        raise CameraCalibrationError(f"{src}: (cx, cy) = ({cx!r}, {cy!r}): must lie in the "
                                     f"{width}x{height} image")
    pitch = v.get("pitch_deg")
    if pitch is not None and not -60.0 < pitch < 60.0:
        raise CameraCalibrationError(f"{src}: pitch_deg = {pitch!r}: must be in (-60, 60)")
    meta = data.get("calibration") or {}
    if not isinstance(meta, dict):
        raise CameraCalibrationError(f"{src}: calibration = {meta!r}: must be a mapping")
    horizon = v.get("horizon_row")
    if horizon is None and "horizon_row_input" in v:
        horizon = to_work(v["horizon_row_input"], height / WORK_SIZE[1])
    cal = CameraCalibration(width, height, fx, fy, cx, cy, pitch, horizon, dict(meta))
    _check_consistent(cal, v, src)
    return cal


def _check_consistent(cal: CameraCalibration, v: dict, src: str) -> None:
    if cal.horizon_row is not None and not -WORK_SIZE[1] <= cal.horizon_row <= 2 * WORK_SIZE[1]:
        raise CameraCalibrationError(f"{src}: horizon_row = {cal.horizon_row!r}: must be a "
                                     f"row of the {WORK_SIZE[0]}x{WORK_SIZE[1]} working image "
                                     "(or near it)")
    sy = cal.scale[1]
    if "horizon_row" in v and "horizon_row_input" in v:
        got = to_input(v["horizon_row"], sy)
        if abs(got - v["horizon_row_input"]) > AGREE_PX * sy:
            raise CameraCalibrationError(
                f"{src}: horizon_row_input = {v['horizon_row_input']!r}: disagrees with "
                f"horizon_row = {v['horizon_row']!r} (that is {got:.1f} input px)")
    if cal.horizon_row is not None and cal.pitch_deg is not None:
        from_pitch = to_work(horizon_from_pitch(cal.cy, cal.fy, cal.pitch_deg), sy)
        if abs(from_pitch - cal.horizon_row) > AGREE_PX:
            raise CameraCalibrationError(
                f"{src}: pitch_deg = {cal.pitch_deg!r}: puts the horizon at working row "
                f"{from_pitch:.1f}, but horizon_row = {cal.horizon_row!r}; give one of them, "
                "or both consistent")


def calibration_to_dict(cal: CameraCalibration) -> dict:
    """The YAML mapping of ``cal`` (pitch and both horizon rows filled in)."""
    out = {"image_width": cal.image_width, "image_height": cal.image_height,
           "fx": round(cal.fx, 3), "fy": round(cal.fy, 3), "cx": round(cal.cx, 3),
           "cy": round(cal.cy, 3), "pitch_deg": round(cal.pitch(), 4),
           "horizon_row": round(cal.horizon_work(), 3),
           "horizon_row_input": round(cal.horizon_input(), 3)}
    if cal.calibration:
        out["calibration"] = dict(cal.calibration)
    return out


def save_camera_calibration(cal: CameraCalibration, path: str | Path) -> Path:
    """Write ``cal`` as a camera YAML that ``load_camera_calibration`` reads back."""
    out = Path(path)
    header = ("# Camera calibration (beobot calibrate-camera; README \"Deploy on a robot\").\n"
              "# Intrinsics in input pixels; pitch_deg positive nose down; horizon_row in the\n"
              "# 320x240 working image, horizon_row_input in input pixels.\n")
    out.write_text(header + yaml.safe_dump(calibration_to_dict(cal), sort_keys=False))
    return out
