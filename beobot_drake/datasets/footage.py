"""Real camera footage as frames: a video file, a folder of images, or a camera device.

What ``beobot road`` and ``beobot calibrate-camera`` read. A video is read
with OpenCV's ``VideoCapture`` and its frames are named by index, stamped
index / fps (the file's rate, or ``fps`` if it has none); a folder's images
(JPEG, PNG, BMP, TIFF, WebP) are taken in sorted file-name order, named by
file name and stamped index / ``fps``; a device is stamped by the wall
clock from its first frame. A source that cannot be read raises
``FootageError`` naming it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
DEFAULT_FPS = 30.0


class FootageError(ValueError):
    """Footage that does not exist or cannot be decoded."""


@dataclass(frozen=True)
class Frame:
    """One input frame: its name in road.csv, index, stamp (s) and BGR pixels."""

    name: str
    index: int
    stamp: float
    bgr: np.ndarray


class Footage:
    """Frames of one source, in order; ``kind`` is "video", "folder" or "device"."""

    def __init__(self, source: str, kind: str, fps: float, paths: list[Path] | None = None,
                 device: int | None = None, max_frames: int = 0) -> None:
        self.source, self.kind, self.fps = source, kind, fps
        self._paths = paths or []
        self._device = device
        self._max = max_frames

    def __iter__(self) -> Iterator[Frame]:
        frames = self._folder() if self.kind == "folder" else self._capture()
        for k, frame in enumerate(frames):
            if self._max and k >= self._max:
                break
            yield frame

    def _folder(self) -> Iterator[Frame]:
        for k, path in enumerate(self._paths):
            bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if bgr is None:
                raise FootageError(f"{path}: cannot decode the image")
            yield Frame(path.name, k, k / self.fps, bgr)

    def _capture(self) -> Iterator[Frame]:
        cap = _open_capture(self.source, self._device)
        start = time.monotonic()
        try:
            k = 0
            while True:
                ok, bgr = cap.read()
                if not ok or bgr is None:
                    if k == 0:
                        raise FootageError(f"{self.source}: OpenCV opened it but decoded no "
                                           "frame (not a video, or an unsupported codec)")
                    return
                stamp = time.monotonic() - start if self.kind == "device" else k / self.fps
                yield Frame(str(k), k, stamp, bgr)
                k += 1
        finally:
            cap.release()


def _open_capture(source: str, device: int | None) -> cv2.VideoCapture:
    cap = cv2.VideoCapture(device if device is not None else source)
    if not cap.isOpened():
        what = f"camera device {device}" if device is not None else source
        raise FootageError(f"{what}: OpenCV cannot open it as a video"
                           + ("" if device is not None else " (unreadable or not a video)"))
    return cap


def open_footage(source: str | None = None, device: int | None = None,
                 fps: float | None = None, max_frames: int = 0) -> Footage:
    """The footage at ``source`` (a video file or an image folder) or camera ``device``."""
    if (source is None) == (device is None):
        raise FootageError("footage: give a video file or image folder, or a camera device")
    if fps is not None and not fps > 0:
        raise FootageError(f"footage: fps = {fps!r}: must be > 0")
    if device is not None:
        return Footage(f"device {device}", "device", fps or DEFAULT_FPS, device=device,
                       max_frames=max_frames)
    path = Path(source)
    if path.is_dir():
        paths = sorted(p for p in path.iterdir()
                       if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
        if not paths:
            raise FootageError(f"{path}: no images in the folder (looked for "
                               f"{', '.join(IMAGE_SUFFIXES)})")
        return Footage(str(path), "folder", fps or DEFAULT_FPS, paths=paths,
                       max_frames=max_frames)
    if not path.is_file():
        raise FootageError(f"{path}: no such video file or image folder")
    cap = _open_capture(str(path), None)
    file_fps = cap.get(cv2.CAP_PROP_FPS)
    cap.release()
    rate = fps or (file_fps if file_fps and file_fps > 0 else DEFAULT_FPS)
    return Footage(str(path), "video", float(rate), max_frames=max_frames)


def to_working_rgb(bgr: np.ndarray, size: tuple[int, int] = (320, 240)) -> np.ndarray:
    """A frame resized to the road module's working size by area averaging, as RGB."""
    small = cv2.resize(bgr, size, interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(small[:, :, ::-1])
