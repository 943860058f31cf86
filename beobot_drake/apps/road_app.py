"""``beobot road``: road recognition on real footage (§3.2.1, the lower-left panel of Fig. 16).

Each frame of a video, an image folder or a camera (``datasets.footage``)
is resized to the road module's 320x240 working size and goes through the
full recognition pipeline and the tracker (``perception.road.footage_road``).
The calibrated horizon and the lens come from ``--camera FILE.yaml``
(``camera_calibration``, written by ``beobot calibrate-camera``); without
it, the scenario's road settings (a level camera: the principal row) and a
60 deg lens. Writes into ``--out``:

- ``road.csv``: one row per frame: frame (file name, or index in a video),
  stamp (s), vp_u, vp_v (the input image's own pixels, empty without a VP),
  heading (rad, CCW, the filtered road direction relative to the camera
  axis: footage has no IMU; empty until the histogram filter is stable),
  lateral (m at ``road.heading.mm_per_px``, + left of the lock), confidence,
  n_lines, lines (``x_bottom y_bottom x_support y_support`` per line in input
  pixels, ``;``-separated), ms (wall time of
  edges + full recognition + tracking);
- ``road.mp4``: the frames with the horizon, the road lines, the VP and the
  lateral stub drawn (Fig. 16, lower left), at the input's aspect ratio;
- ``road_summary.json``: what the printed summary says.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import cv2
import numpy as np

from beobot_drake.analysis.road_overlay import draw_road_overlay
from beobot_drake.datasets.footage import Frame, open_footage, to_working_rgb
from beobot_drake.perception.road.camera_calibration import (
    WORK_SIZE,
    CameraCalibration,
    default_calibration,
    load_camera_calibration,
    to_input,
)
from beobot_drake.perception.road.footage_road import FootageRoad, FootageStep
from beobot_drake.perception.road.road_config import RoadConfig
from beobot_drake.scenario_loading import load_scenario

CSV_FIELDS = ("frame", "stamp", "vp_u", "vp_v", "heading", "lateral", "confidence",
              "n_lines", "lines", "ms")
# The video is drawn at this width (the input's aspect ratio), for a human to watch.
VIDEO_WIDTH = 640


def _fmt(x: float, digits: int = 2) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else ""


def csv_row(frame: Frame, step: FootageStep, scale: tuple[float, float]) -> dict:
    """road.csv's row of one frame: VP and lines in the input image's pixels."""
    sx, sy = scale
    road, est = step.road, step.estimate
    vp_u = to_input(road.vp[0], sx) if road.has_vp else math.nan
    vp_v = to_input(road.vp[1], sy) if road.has_vp else math.nan
    lines = ";".join(" ".join(_fmt(to_input(v, s), 1) for v, s in
                              zip(line, (sx, sy, sx, sy), strict=True))
                     for line in road.lines)
    return {"frame": frame.name, "stamp": f"{frame.stamp:.4f}", "vp_u": _fmt(vp_u),
            "vp_v": _fmt(vp_v), "heading": _fmt(est.heading if est.valid else math.nan, 4),
            "lateral": _fmt(est.lateral, 3), "confidence": _fmt(est.confidence, 3),
            "n_lines": len(road.lines), "lines": lines, "ms": _fmt(step.ms, 3)}


class _VideoOut:
    """The annotated MP4, opened on the first frame (its size is the input's aspect)."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path, self._fps, self._writer, self._size = path, fps, None, (0, 0)

    def write(self, annotated_rgb: np.ndarray, input_shape: tuple[int, ...]) -> None:
        if self._writer is None:
            h = 2 * round(0.5 * VIDEO_WIDTH * input_shape[0] / input_shape[1])
            self._size = (VIDEO_WIDTH, max(2, h))
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"),
                                           float(self._fps), self._size)
            if not self._writer.isOpened():
                raise RuntimeError(f"{self.path}: OpenCV cannot write an mp4v video")
        big = cv2.resize(annotated_rgb, self._size, interpolation=cv2.INTER_LINEAR)
        self._writer.write(np.ascontiguousarray(big[:, :, ::-1]))

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()


def road_config_for(args: argparse.Namespace, camera: CameraCalibration | None) -> RoadConfig:
    """The scenario's road settings (``--scenario``, ``--set road.*``), with the camera's
    horizon when ``--camera`` is given."""
    road = load_scenario(args.scenario, args.overlays).road
    if camera is not None:
        road.geometry.horizon_row = camera.horizon_work()
    return road


def road_main(args: argparse.Namespace) -> int:
    """Run ``beobot road`` (module docstring); returns the exit code."""
    footage = open_footage(args.source, args.device, args.fps, args.max_frames)
    camera = load_camera_calibration(args.camera) if args.camera else None
    config = road_config_for(args, camera)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    video = None if args.no_video else _VideoOut(out / "road.mp4", footage.fps)
    runner, cam, size = None, camera, None
    ms, with_vp, n = [], 0, 0
    try:
        with open(out / "road.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
            writer.writeheader()
            for frame in footage:
                h, w = frame.bgr.shape[:2]
                if size != (w, h):  # per size: a folder may mix them
                    size = (w, h)
                    cam = (camera.for_size(w, h, args.camera) if camera is not None
                           else default_calibration(w, h))
                if runner is None:
                    runner = FootageRoad(config, cam.fov_deg)
                rgb = to_working_rgb(frame.bgr, WORK_SIZE)
                step = runner.step(rgb, frame.stamp)
                writer.writerow(csv_row(frame, step, cam.scale))
                ms.append(step.ms)
                with_vp += step.road.has_vp
                n += 1
                if video is not None:
                    lateral_px = 1000.0 * step.estimate.lateral / config.heading.mm_per_px
                    video.write(draw_road_overlay(rgb, step.road, lateral_px), frame.bgr.shape)
    finally:
        if video is not None:
            video.close()
    summary = {"source": footage.source, "kind": footage.kind, "frames": n,
               "frames_with_vp": with_vp,
               "vp_rate": round(with_vp / n, 4) if n else 0.0,
               "median_ms_per_frame": round(float(np.median(ms)), 3) if ms else None,
               "p95_ms_per_frame": round(float(np.percentile(ms, 95)), 3) if ms else None,
               "horizon_row_work": config.geometry.horizon_row,
               "camera": args.camera, "csv": str(out / "road.csv"),
               "video": None if video is None else str(video.path)}
    (out / "road_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _print_summary(summary)
    return 0 if n else 1


def _print_summary(s: dict) -> None:
    rate = f"{100.0 * s['vp_rate']:.1f}%" if s["frames"] else "-"
    print(f"{'source':>22}: {s['source']} ({s['kind']})")
    print(f"{'frames':>22}: {s['frames']}")
    print(f"{'frames with a VP':>22}: {s['frames_with_vp']} ({rate})")
    print(f"{'median ms per frame':>22}: {s['median_ms_per_frame']} "
          f"(p95 {s['p95_ms_per_frame']}; edges + full + tracking, 320x240)")
    print(f"{'horizon row (320x240)':>22}: {s['horizon_row_work']:.2f}"
          + (f" from {s['camera']}" if s["camera"] else ""))
    print(f"{'wrote':>22}: {s['csv']}" + (f", {s['video']}" if s["video"] else ""))
