"""A run's dashboard frames (Fig. 16) as an MP4, so a user can watch the run.

The frames are the PNGs ``systems/dashboard_recorder.py`` writes at a fixed
sim-time period; played at ``1 / period`` frames per second the video runs
in real time. OpenCV's ``VideoWriter`` with the ``mp4v`` codec needs no
system encoder. A frame of another size than the first is resized to it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2

FOURCC = "mp4v"


def write_video(frames: Sequence[str | Path], path: str | Path, fps: float) -> int:
    """Encode the image files ``frames`` (in order) into the MP4 ``path``; returns the
    number of frames written."""
    if not frames:
        raise ValueError(f"write_video: no frames for {path}")
    if not fps > 0:
        raise ValueError(f"write_video: fps must be > 0, got {fps!r}")
    first = _read(frames[0])
    height, width = first.shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*FOURCC), float(fps),
                             (width, height))
    if not writer.isOpened():
        raise RuntimeError(f"write_video: OpenCV cannot open {path} for {FOURCC}")
    try:
        for i, frame in enumerate(frames):
            image = first if i == 0 else _read(frame)
            if image.shape[:2] != (height, width):
                image = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)
            writer.write(image)
    finally:
        writer.release()
    return len(frames)


def _read(path: str | Path):
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"write_video: cannot read frame {path}")
    return image
