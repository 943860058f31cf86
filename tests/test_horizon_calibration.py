"""Horizon calibration (§3.2.1's "manually calibrated horizon line", measured), the camera
YAML and its errors, and the VP row estimate (``road.geometry.vp_row: estimate``)."""

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from beobot_drake.cli import main
from beobot_drake.datasets.shared_data import shared_data_dir
from beobot_drake.perception.road.camera_calibration import (
    CameraCalibration,
    CameraCalibrationError,
    default_calibration,
    horizon_from_pitch,
    load_camera_calibration,
    pitch_from_horizon,
    save_camera_calibration,
)
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.horizon_calibration import estimate_horizon, robust_row
from beobot_drake.perception.road.line_crossings import crossing_vp, line_crossings
from beobot_drake.perception.road.line_tracker import track_sequence
from beobot_drake.perception.road.road_config import RoadConfig
from beobot_drake.perception.road.synthetic_road import PinholeView, Stripe, render_road

W, H = 320, 240
VIDEO = shared_data_dir() / "images" / "udacity_lanelines" / "test_videos" / "solidWhiteRight.mp4"
# A lane (solid stripes at +-1.8 m) and the road's edges (+-5.4 m), 1.5 m camera height.
STRIPES = (Stripe(1.8), Stripe(-1.8), Stripe(5.4), Stripe(-5.4))
# Canny (7x7 Sobel) puts the edges of a 2 px far stripe slightly outside it, which
# lifts the lines' crossing: measured +0.7 px without noise, +1.3 px with noise 3.
HORIZON_TOL_PX = 2.0


def _edge_maps(frames: list[np.ndarray], config: RoadConfig) -> list:
    return [compute_edge_map(f, k / 30.0, config.canny) for k, f in enumerate(frames)]


def _pitched_clip(pitch_deg: float, n: int = 10) -> list[np.ndarray]:
    """A straight road driven with a little yaw and lateral wander."""
    return [render_road(PinholeView(pitch_deg=pitch_deg, yaw_deg=yaw, offset_m=off), STRIPES,
                        seed=k)
            for k, (yaw, off) in enumerate(zip(np.linspace(-3, 3, n), np.linspace(-0.4, 0.4, n),
                                               strict=True))]


def _converging_lines(vp: tuple[float, float], bottoms: tuple[float, float],
                      width_px: float = 4.0) -> np.ndarray:
    """Two bright painted lines from the VP to the image bottom, on a dark frame.

    Each is a wedge, zero wide at the VP and ``width_px`` at the bottom, as a
    painted stripe is in perspective: both its edges pass through the VP (a
    line of constant image width has edges that do not). Filled at 4x and
    area-averaged down.
    """
    img = np.full((H * 4, W * 4), 40, dtype=np.uint8)
    for xb in bottoms:
        corners = [vp, (xb - 0.5 * width_px, H - 0.5), (xb + 0.5 * width_px, H - 0.5)]
        pts = np.array([[((x + 0.5) * 4 - 0.5) * 16, ((y + 0.5) * 4 - 0.5) * 16]
                        for x, y in corners])
        cv2.fillPoly(img, [np.rint(pts).astype(np.int32)], 210, cv2.LINE_8, shift=4)
    small = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
    return np.repeat(small[:, :, None], 3, axis=2)


def test_two_converging_lines_give_their_vp_row_within_2px() -> None:
    true_row = 131.3
    frames = [_converging_lines((u, true_row), (u - 150, u + 140))
              for u in np.linspace(140, 180, 8)]
    cfg = RoadConfig()
    est = estimate_horizon(_edge_maps(frames, cfg), cfg, start_row=cfg.geometry.horizon_row)
    assert est.frames_used == len(frames)
    assert abs(est.row - true_row) <= HORIZON_TOL_PX, est.row
    assert est.mad_px < 1.0


@pytest.mark.parametrize("pitch_deg", [-3.0, 0.0, 3.0])
def test_pitched_camera_horizon_and_pitch_recovered(pitch_deg: float) -> None:
    view = PinholeView(pitch_deg=pitch_deg)
    cfg = RoadConfig()
    est = estimate_horizon(_edge_maps(_pitched_clip(pitch_deg), cfg), cfg,
                           start_row=cfg.geometry.horizon_row)
    print(f"\npitch {pitch_deg:+.0f} deg: horizon true {view.horizon_row:.2f}, "
          f"estimated {est.row:.2f} (MAD {est.mad_px:.2f} px, {est.iterations} iterations)")
    assert abs(est.row - view.horizon_row) <= HORIZON_TOL_PX
    pitch = pitch_from_horizon(view.cy, view.fx, est.row)
    assert abs(pitch - pitch_deg) <= math.degrees(math.atan(HORIZON_TOL_PX / view.fx))


def test_too_few_crossings_is_a_clear_error() -> None:
    cfg = RoadConfig()
    blank = [np.full((H, W, 3), 90, dtype=np.uint8)] * 6
    with pytest.raises(ValueError, match="frames had two road lines"):
        estimate_horizon(_edge_maps(blank, cfg), cfg, start_row=119.5)


def test_line_crossings_skip_near_parallel_pairs_and_take_the_median() -> None:
    vp = (150.0, 120.0)

    def through(xb: float) -> list[float]:  # (x_bottom, 239, x at row 140, 140)
        return [xb, 239.0, vp[0] + (xb - vp[0]) * 20.0 / 119.0, 140.0]

    lines = np.array([through(20.0), through(300.0), through(303.0)])
    pts = line_crossings(lines)
    assert len(pts) == 2  # 300 and 303 are 1 deg apart: skipped
    assert crossing_vp(lines) == pytest.approx(vp)
    assert math.isnan(crossing_vp(lines[:1])[1])
    med, mad, iqr = robust_row(np.array([1.0, 2.0, 3.0, np.nan, 100.0]))
    assert med == 2.5 and mad == pytest.approx(1.4826) and iqr == pytest.approx(25.5)


def test_vp_row_estimate_follows_a_pitched_camera_fixed_does_not() -> None:
    view = PinholeView(pitch_deg=-3.0)  # horizon at row 134.0
    frames = [render_road(PinholeView(pitch_deg=-3.0, yaw_deg=1.0), STRIPES, seed=k)
              for k in range(14)]
    rows = {}
    for mode in ("fixed", "estimate"):
        cfg = RoadConfig()
        cfg.geometry.horizon_row = view.horizon_row - 6.0  # calibrated 6 px off
        cfg.geometry.vp_row = mode
        out = list(track_sequence(((k / 30.0, f) for k, f in enumerate(frames)), cfg))
        assert out[-1].has_vp and len(out[-1].lines) >= 2, mode
        rows[mode] = out[-1].vp[1]
    assert rows["fixed"] == view.horizon_row - 6.0
    assert abs(rows["estimate"] - view.horizon_row) <= HORIZON_TOL_PX, rows


# --- the camera YAML -------------------------------------------------------------------


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "cam.yaml"
    path.write_text(text)
    return path


def test_camera_yaml_round_trip_and_pitch_horizon_relation(tmp_path: Path) -> None:
    base = default_calibration(960, 540)
    cal = CameraCalibration(960, 540, base.fx, base.fy, base.cx, base.cy, horizon_row=137.0,
                            calibration={"frames": 3})
    back = load_camera_calibration(save_camera_calibration(cal, tmp_path / "c.yaml"))
    assert back.horizon_work() == pytest.approx(137.0, abs=1e-3)
    assert back.horizon_input() == pytest.approx((137.0 + 0.5) * 2.25 - 0.5, abs=1e-3)
    assert back.pitch() == pytest.approx(cal.pitch(), abs=1e-3)
    assert back.calibration == {"frames": 3}
    # A pitch alone gives the horizon: cy - fy tan(pitch).
    only_pitch = load_camera_calibration(_write(tmp_path, "image_width: 320\n"
                                                "image_height: 240\npitch_deg: 3.0\n"))
    assert only_pitch.horizon_work() == pytest.approx(
        horizon_from_pitch(119.5, only_pitch.fy, 3.0))
    assert only_pitch.fov_deg == pytest.approx(60.0)
    # The same camera at twice the size keeps its horizon in the working image.
    assert back.for_size(1920, 1080).horizon_work() == pytest.approx(137.0, abs=1e-3)


@pytest.mark.parametrize("text, names", [
    ("image_width: 960\nimage_height: [540\n", ["not valid YAML"]),
    ("- 1\n- 2\n", ["expected a mapping"]),
    ("image_height: 540\n", ["image_width", "missing"]),
    ("image_width: 960\nimage_height: 540\nfx: abc\n", ["fx", "'abc'", "finite number"]),
    ("image_width: 960\nimage_height: 540\nfx: -5\n", ["fx", "-5", "> 0"]),
    ("image_width: 960.5\nimage_height: 540\n", ["image_width", "960.5", "whole number"]),
    ("image_width: 960\nimage_height: 540\nhorizon_rw: 130\n", ["horizon_rw", "unknown"]),
    ("image_width: 960\nimage_height: 540\ncx: 2000\n", ["(cx, cy)", "2000"]),
    ("image_width: 960\nimage_height: 540\npitch_deg: 5\nhorizon_row: 137\n",
     ["pitch_deg = 5", "horizon_row = 137"]),
    ("image_width: 960\nimage_height: 540\nhorizon_row: .nan\n", ["horizon_row", "nan"]),
])
def test_camera_yaml_errors_name_file_field_and_value(tmp_path: Path, text: str,
                                                      names: list[str]) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(CameraCalibrationError) as err:
        load_camera_calibration(path)
    message = str(err.value)
    assert message.startswith(str(path)), message
    for name in names:
        assert name in message, message


def test_camera_yaml_missing_file_and_other_aspect(tmp_path: Path) -> None:
    with pytest.raises(CameraCalibrationError, match="nope.yaml: cannot read"):
        load_camera_calibration(tmp_path / "nope.yaml")
    cal = default_calibration(960, 540)
    with pytest.raises(CameraCalibrationError, match="640x480"):
        cal.for_size(640, 480, "cam.yaml")


def test_road_cli_refuses_a_malformed_camera_yaml(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path, "image_width: 960\nimage_height: 540\nfy: zero\n")
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "a.png"), np.zeros((540, 960, 3), np.uint8))
    assert main(["road", str(frames), "--camera", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "fy = 'zero'" in err


# --- on the real udacity video ---------------------------------------------------------


def test_calibrate_camera_on_the_udacity_video(tmp_path: Path, capsys) -> None:
    assert VIDEO.is_file(), f"{VIDEO}: missing (the shared data set is required)"
    out = tmp_path / "cam.yaml"
    assert main(["calibrate-camera", str(VIDEO), "--out", str(out)]) == 0
    print(capsys.readouterr().out)
    cal = load_camera_calibration(out)
    assert (cal.image_width, cal.image_height) == (960, 540)
    assert 0.0 < cal.horizon_work() < H - 1 and 0.0 < cal.horizon_input() < 540 - 1
    assert math.isfinite(cal.pitch()) and abs(cal.pitch()) < 20.0
    # The six udacity photographs (the same camera) put it at 136.8 by hand
    # (tests/test_road_real.py); the calibration measured 135.5 on the video.
    assert abs(cal.horizon_work() - 136.8) <= 4.0
    record = cal.calibration
    assert record["frames"] == 221 and record["frames_used"] >= 200
    assert 0.0 < record["mad_px"] < 4.0
    # beobot road reads it back.
    assert main(["road", str(VIDEO), "--camera", str(out), "--out", str(tmp_path / "road"),
                 "--max-frames", "5", "--no-video"]) == 0
    assert f"{cal.horizon_work():.2f} from {out}" in capsys.readouterr().out
