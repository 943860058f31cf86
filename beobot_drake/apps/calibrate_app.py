"""``beobot calibrate-camera``: the horizon row and the camera pitch from a clip of straight road.

§3.2.1 votes for the VP on a "manually calibrated horizon line"; this
measures it instead (``perception.road.horizon_calibration``): the robust
crossing row of the road lines over the clip's frames, with its spread.
With the intrinsics (``--camera intrinsics.yaml``; default: the sim
camera's 60 deg lens at the frames' size) the row gives the mounting pitch,
theta = atan((cy - v) / fy), positive nose down. Writes the camera YAML
(``camera_calibration``) that ``beobot road --camera`` reads.

The clip's road lines are found with the dashed-marking fitness
(``road.full.lines.fitness_mode = dashes``) unless ``--set`` says
otherwise: lane dashes on one side and a solid line on the other give
crossings of well-separated lines, which the paper's test alone often
does not.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from beobot_drake.apps.road_app import road_config_for
from beobot_drake.datasets.footage import open_footage, to_working_rgb
from beobot_drake.perception.road.camera_calibration import (
    WORK_SIZE,
    CameraCalibration,
    default_calibration,
    load_camera_calibration,
    pitch_from_horizon,
    save_camera_calibration,
    to_input,
)
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.horizon_calibration import estimate_horizon


def calibrate_main(args: argparse.Namespace) -> int:
    """Run ``beobot calibrate-camera`` (module docstring); returns the exit code."""
    footage = open_footage(args.source, args.device, args.fps, args.max_frames)
    given = load_camera_calibration(args.camera) if args.camera else None
    config = road_config_for(args, None)
    if not any(o.strip().startswith("road.full.lines.fitness_mode") for o in args.overlays):
        config.full.lines.fitness_mode = "dashes"
    edge_maps, size = [], None
    for frame in footage:
        h, w = frame.bgr.shape[:2]
        if size is not None and size != (w, h):
            raise ValueError(f"{footage.source}: frame {frame.name} is {w}x{h}, the first was "
                             f"{size[0]}x{size[1]}: calibrate one camera mode at a time")
        size = (w, h)
        edge_maps.append(compute_edge_map(to_working_rgb(frame.bgr, WORK_SIZE), frame.stamp,
                                          config.canny))
    if size is None:
        raise ValueError(f"{footage.source}: no frames")
    base = given.for_size(*size, args.camera) if given else default_calibration(*size)
    level = CameraCalibration(base.image_width, base.image_height, base.fx, base.fy,
                              base.cx, base.cy)
    est = estimate_horizon(edge_maps, config, level.horizon_work())
    sy = level.scale[1]
    horizon_in = to_input(est.row, sy)
    pitch = pitch_from_horizon(level.cy, level.fy, horizon_in)
    # The spread in pitch: one MAD of the row, through the lens.
    pitch_mad = abs(pitch_from_horizon(level.cy, level.fy, horizon_in + est.mad_px * sy) - pitch)
    record = est.as_dict() | {
        "source": footage.source, "mad_px_input": round(est.mad_px * sy, 3),
        "iqr_px_input": round(est.iqr_px * sy, 3), "pitch_mad_deg": round(pitch_mad, 4),
        "intrinsics": args.camera or f"default {base.fov_deg:.0f} deg lens",
        "fitness_mode": config.full.lines.fitness_mode}
    cal = CameraCalibration(base.image_width, base.image_height, base.fx, base.fy, base.cx,
                            base.cy, pitch_deg=pitch, horizon_row=est.row, calibration=record)
    path = save_camera_calibration(cal, Path(args.out))
    print(f"{'frames':>24}: {est.frames} ({est.frames_used} with crossing road lines)")
    print(f"{'horizon row (320x240)':>24}: {est.row:.2f} (MAD {est.mad_px:.2f} px, "
          f"IQR {est.iqr_px:.2f} px)")
    print(f"{'horizon row (input)':>24}: {horizon_in:.2f} of {size[1]} "
          f"(MAD {est.mad_px * sy:.2f} px)")
    print(f"{'pitch (+ nose down)':>24}: {pitch:.3f} deg (MAD {pitch_mad:.3f} deg; "
          f"fy {level.fy:.1f}, cy {level.cy:.1f})")
    print(f"{'wrote':>24}: {path}")
    return 0 if math.isfinite(est.row) else 1
