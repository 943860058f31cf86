"""``beobot road`` on real footage (§3.2.1, Fig. 16 lower left): the udacity_lanelines
photographs (960x540) and video, and its refusal of bad input."""

import csv
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from beobot_drake.cli import main
from beobot_drake.datasets.footage import FootageError, open_footage
from beobot_drake.datasets.shared_data import shared_data_dir

DATA = shared_data_dir() / "images" / "udacity_lanelines"
IMAGES = DATA / "test_images"
VIDEO = DATA / "test_videos" / "solidWhiteRight.mp4"
IN_W, IN_H = 960, 540
VIDEO_FRAMES = 221


def _require(path: Path) -> None:
    assert path.exists(), f"{path}: missing (the shared data set ../shared/data is required)"


def _rows(out: Path) -> list[dict]:
    with open(out / "road.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _check_vp_rows(rows: list[dict]) -> None:
    for r in rows:
        assert r["vp_u"] and r["vp_v"], f"frame {r['frame']}: no VP"
        u, v = float(r["vp_u"]), float(r["vp_v"])
        # In the input's own pixels: a 960x540 frame's VP, not a 320x240 one.
        assert 0.0 <= u <= IN_W and 0.0 <= v <= IN_H, (r["frame"], u, v)
        for line in filter(None, r["lines"].split(";")):
            xb, yb, xs, ys = (float(t) for t in line.split())
            assert 0.0 <= yb <= IN_H and ys < yb, line


def test_road_on_the_image_folder(tmp_path: Path, capsys) -> None:
    _require(IMAGES)
    assert main(["road", str(IMAGES), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    rows = _rows(tmp_path)
    names = sorted(p.name for p in IMAGES.glob("*.jpg"))
    assert [r["frame"] for r in rows] == names
    _check_vp_rows(rows)
    # VP columns in input pixels sit near the middle of the 960 px frames.
    assert all(380.0 < float(r["vp_u"]) < 580.0 for r in rows)
    summary = json.loads((tmp_path / "road_summary.json").read_text())
    assert summary["frames"] == 6 and summary["frames_with_vp"] == 6
    assert "frames with a VP" in printed and "median ms per frame" in printed


def test_road_on_the_video_writes_csv_and_mp4(tmp_path: Path, capsys) -> None:
    _require(VIDEO)
    assert main(["road", str(VIDEO), "--out", str(tmp_path)]) == 0
    print(capsys.readouterr().out)
    rows = _rows(tmp_path)
    assert [r["frame"] for r in rows] == [str(k) for k in range(VIDEO_FRAMES)]
    stamps = np.array([float(r["stamp"]) for r in rows])
    assert stamps[1] == pytest.approx(1.0 / 25.0) and np.all(np.diff(stamps) > 0)
    _check_vp_rows(rows)
    # The tracker takes over from the full pipeline: its lines carry most frames.
    assert sum(int(r["n_lines"]) >= 1 for r in rows) >= 0.9 * VIDEO_FRAMES
    # The heading filter becomes stable (30 samples) and stays finite.
    headings = [float(r["heading"]) for r in rows if r["heading"]]
    assert len(headings) >= VIDEO_FRAMES - 40 and all(math.isfinite(h) for h in headings)
    cap = cv2.VideoCapture(str(tmp_path / "road.mp4"))
    assert cap.isOpened()
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == VIDEO_FRAMES
    ok, frame = cap.read()
    cap.release()
    assert ok and frame.shape[1] == 640 and frame.shape[0] == 360  # the input's 16:9


@pytest.mark.parametrize("make, expect", [
    (lambda d: d / "missing.mp4", "no such video file or image folder"),
    (lambda d: (d / "empty").mkdir() or d / "empty", "no images in the folder"),
    (lambda d: (d / "junk.mp4").write_bytes(b"not a video at all" * 50) and d / "junk.mp4",
     "junk.mp4"),
])
def test_road_refuses_bad_footage_naming_it(tmp_path: Path, capsys, make, expect) -> None:
    source = make(tmp_path)
    assert main(["road", str(source), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert expect in err and str(source.name) in err, err


def test_an_unreadable_image_in_a_folder_is_named(tmp_path: Path) -> None:
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((48, 64, 3), np.uint8))
    (tmp_path / "b.jpg").write_bytes(b"\xff\xd8 broken")
    frames = iter(open_footage(str(tmp_path)))
    assert next(frames).name == "a.png"
    with pytest.raises(FootageError, match="b.jpg: cannot decode"):
        next(frames)


def test_road_needs_a_source_or_a_device(capsys) -> None:
    assert main(["road"]) == 2
    assert "VIDEO_OR_FOLDER or --device" in capsys.readouterr().err
