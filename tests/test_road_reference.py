"""Road recognition gives the outputs recorded before its speed-up (§3.2.1; issue 15).

``data/road_reference_udacity.json`` holds what the full pipeline (coverage
and dashed fitness) and the line tracker produced on real udacity frames at
commit 1abfc5b, before ``road_lines`` searched, refitted and scored all of
a frame's lines at once and ``group_segments`` scanned in plain floats. The
video frames include 0, 21 and 22, where a line through integer Hough end
points crosses the image side at a half row: summing a segment's moments in
any other order (closed form, say) rounds that row the other way and moves
the VP. Values must agree to 1e-9 px, the line counts and ids exactly.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from beobot_drake.datasets.footage import open_footage, to_working_rgb
from beobot_drake.datasets.shared_data import shared_data_dir
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.line_tracker import LineTracker, TrackerState
from beobot_drake.perception.road.road_config import RoadConfig
from beobot_drake.perception.road.road_lines import recognize_road
from beobot_drake.perception.road.road_messages import RoadLines

REFERENCE = Path(__file__).parent / "data" / "road_reference_udacity.json"
DATA = shared_data_dir() / "images" / "udacity_lanelines"
TOL_PX = 1e-9


@pytest.fixture(scope="module")
def reference() -> dict:
    return json.loads(REFERENCE.read_text())


@pytest.fixture(scope="module")
def video() -> list[np.ndarray]:
    path = DATA / "test_videos" / "solidWhiteRight.mp4"
    assert path.is_file(), f"{path}: missing (the shared data set is required)"
    return [to_working_rgb(f.bgr) for f in open_footage(str(path))]


@pytest.fixture(scope="module")
def photos() -> dict[str, np.ndarray]:
    folder = DATA / "test_images"
    assert folder.is_dir(), f"{folder}: missing (the shared data set is required)"
    return {f.name: to_working_rgb(f.bgr) for f in open_footage(str(folder))}


def _config(horizon_row: float, fitness_mode: str = "coverage") -> RoadConfig:
    cfg = RoadConfig()
    cfg.geometry.horizon_row = horizon_row
    cfg.full.lines.fitness_mode = fitness_mode
    return cfg


def _assert_same(road: RoadLines, expected: dict, what: str) -> None:
    lines = np.array(expected["lines"]).reshape(-1, 4)
    assert road.lines.shape == lines.shape, \
        f"{what}: {len(road.lines)} lines, recorded {len(lines)}"
    assert np.allclose(road.lines, lines, rtol=0.0, atol=TOL_PX), f"{what}: lines moved"
    assert np.allclose(road.scores, expected["scores"], rtol=0.0, atol=TOL_PX), f"{what}: scores"
    if math.isnan(expected["vp_u"]):
        assert not road.has_vp, f"{what}: a VP where none was recorded"
    else:
        assert abs(road.vp[0] - expected["vp_u"]) <= TOL_PX, \
            f"{what}: VP {road.vp[0]!r}, recorded {expected['vp_u']!r}"


@pytest.mark.parametrize("mode", ["coverage", "dashes"])
def test_full_pipeline_matches_recording(reference: dict, video: list[np.ndarray],
                                         photos: dict[str, np.ndarray], mode: str) -> None:
    cfg = _config(reference["horizon_row"], mode)
    recorded = reference["full" if mode == "coverage" else "dashes"]
    frames = {f"video:{k}": video[k] for k in reference["video_frames"]}
    frames.update({f"photo:{name}": rgb for name, rgb in photos.items()})
    assert set(frames) == set(recorded), f"{REFERENCE}: frames {sorted(recorded)}"
    for name, rgb in frames.items():
        em = compute_edge_map(rgb, 0.0, cfg.canny)
        _assert_same(recognize_road(em, cfg.geometry, cfg.full, cfg.tracking), recorded[name],
                     f"{mode} {name}")


def test_tracker_matches_recording(reference: dict, video: list[np.ndarray]) -> None:
    """The full pipeline on every frame, its result handed to the tracker every other one."""
    cfg = _config(reference["horizon_row"])
    tracker, state, prev = LineTracker(cfg.geometry, cfg.tracking, cfg.full.lines), \
        TrackerState(), math.nan
    for k, expected in enumerate(reference["tracker"]):
        em = compute_edge_map(video[k], k / 25.0, cfg.canny)
        full = recognize_road(em, cfg.geometry, cfg.full, cfg.tracking, prev)
        prev = full.vp[0] if full.has_vp else prev
        state, road = tracker.step(state, em, full if k % 2 == 0 else None)
        _assert_same(road, expected, f"tracker frame {k}")
        assert road.ids.tolist() == expected["ids"], f"tracker frame {k}: ids"
    assert any(len(e["lines"]) >= 4 for e in reference["tracker"]), "recording tracks nothing"
