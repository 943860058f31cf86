"""``simulate --export tum,mcap --video``: the files a user opens in evo, ROS 2 tools or a
video player (issue 12, "Exports"), read back with those tools' own readers."""

import json
import math

import cv2
import numpy as np
import pytest
from evo.tools.file_interface import read_tum_trajectory_file
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from beobot_drake.analysis.export_mcap import TOPICS
from beobot_drake.analysis.export_tum import format_tum
from beobot_drake.apps.export_job import parse_exports
from beobot_drake.cli import main

DURATION_S = 6.0
CAMERA_DURATION_S = 3.0
TRUTH_HZ = 30.0  # sim.ground_truth_period
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
# topic -> nominal rate (Hz) of the blind run: station sensors, odometry, planner, MCL.
RATES = {"/scan": 20, "/imu": 50, "/odom": 15, "/cmd_vel": 20, "/localization/pose": 30,
         "/ground_truth/odom": 30}


def _simulate(out, duration, *extra) -> dict:
    code = main(["simulate", "--driver", "autonomous", "--oracle", "road,location",
                 "--duration", str(duration), "--out", str(out), "--no-progress", *extra])
    assert code == 0
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def blind_run(tmp_path_factory):
    """A camera-off run with both exports (the oracles localize: no training needed)."""
    out = tmp_path_factory.mktemp("exports") / "blind"
    summary = _simulate(out, DURATION_S, "--export", "tum,mcap",
                        "--set", "station.camera.enabled=false")
    return out, summary


@pytest.fixture(scope="module")
def camera_run(tmp_path_factory):
    """A short camera-on run with the bag and the whole-run video."""
    out = tmp_path_factory.mktemp("exports") / "camera"
    summary = _simulate(out, CAMERA_DURATION_S, "--export", "mcap", "--video")
    return out, summary


def _bag(path) -> dict[str, list[tuple[float, object]]]:
    """topic -> [(record time s, message)] read with rosbags' reader."""
    out: dict[str, list] = {}
    with Reader(path) as reader:
        assert reader.connections, "the bag has no topics"
        for conn in reader.connections:
            out.setdefault(conn.topic, [])
            assert conn.msgtype == TOPICS[conn.topic], conn.topic
        for conn, t, raw in reader.messages():
            out[conn.topic].append((t * 1e-9, TYPESTORE.deserialize_cdr(raw, conn.msgtype)))
    return out


def _stamp(msg) -> float:
    header = msg.header if hasattr(msg, "header") else msg.transforms[0].header
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def test_parse_exports_names_the_bad_one():
    assert parse_exports("tum, MCAP,tum") == ("tum", "mcap")
    with pytest.raises(ValueError, match="unknown export rosbag.*tum, mcap"):
        parse_exports("tum,rosbag")
    with pytest.raises(ValueError, match="unknown export"):
        parse_exports(" , ")


def test_format_tum_is_a_planar_yaw():
    text = format_tum(np.array([0.5]), np.array([[1.0, 2.0]]), np.array([math.pi / 2]))
    t, x, y, z, qx, qy, qz, qw = (float(v) for v in text.splitlines()[1].split())
    assert (t, x, y, z, qx, qy) == (0.5, 1.0, 2.0, 0.0, 0.0, 0.0)
    assert (qz, qw) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)), abs=1e-9)


def test_tum_files_load_in_evo(blind_run):
    out, summary = blind_run
    assert summary["exports"]["tum"] == ["trajectory_truth.tum", "trajectory_estimate.tum"]
    truth = read_tum_trajectory_file(str(out / "trajectory_truth.tum"))
    est = read_tum_trajectory_file(str(out / "trajectory_estimate.tum"))
    # The truth log: every 1/30 s from 0 to the end, inclusive.
    n_truth = round(DURATION_S * TRUTH_HZ) + 1
    assert truth.num_poses == n_truth
    np.testing.assert_allclose(truth.timestamps, np.arange(n_truth) / TRUTH_HZ, atol=1e-6)
    # MCL's 30 Hz samples, all valid with the location oracle (the first at 1/30 s).
    assert n_truth - 2 <= est.num_poses <= n_truth
    assert np.all(np.diff(est.timestamps) > 0)
    assert 0.0 < est.timestamps[0] < 0.1 and est.timestamps[-1] <= DURATION_S + 1e-6
    # The oracle's location mapped to the plane lies on the truth (the robot keeps to the
    # road centre here), at the same times; the robot moved.
    idx = np.searchsorted(truth.timestamps, est.timestamps - 1e-6)
    gap = np.linalg.norm(est.positions_xyz[:, :2] - truth.positions_xyz[idx, :2], axis=1)
    assert np.median(gap) < 0.3
    assert np.linalg.norm(truth.positions_xyz[-1] - truth.positions_xyz[0]) > 2.0
    np.testing.assert_allclose(np.linalg.norm(est.orientations_quat_wxyz, axis=1), 1.0)


def test_mcap_bag_reads_back(blind_run):
    out, summary = blind_run
    bag_dir = out / "rosbag"
    assert [p.suffix for p in bag_dir.glob("*.mcap")] == [".mcap"]
    assert "storage_identifier: mcap" in (bag_dir / "metadata.yaml").read_text()
    bag = _bag(bag_dir)
    assert set(bag) == set(TOPICS)
    assert {k: len(v) for k, v in bag.items()} == summary["exports"]["mcap"]["messages"]
    for topic, hz in RATES.items():
        n = len(bag[topic])
        assert abs(n - DURATION_S * hz) <= 1, (topic, n)
        stamps = np.array([_stamp(m) for _, m in bag[topic]]) if topic != "/cmd_vel" else None
        if stamps is None:
            continue
        record = np.array([t for t, _ in bag[topic]])
        assert np.all(np.diff(stamps) > 0), topic
        # Recorded after acquisition, within one period of it.
        assert np.all(record >= stamps - 1e-9) and np.all(record - stamps < 1.0 / hz), topic
    scan_stamps = np.array([_stamp(m) for _, m in bag["/scan"]])
    np.testing.assert_allclose(scan_stamps, np.arange(len(scan_stamps)) * 0.05, atol=1e-6)
    scan = bag["/scan"][0][1]
    assert len(scan.ranges) == 1081 and scan.header.frame_id == "laser"
    assert scan.angle_max == pytest.approx(scan.angle_min + 1080 * scan.angle_increment)
    assert bag["/camera/image/compressed"] == []  # the camera is off
    # The TF tree: odom -> base_link per odometry, map -> odom per location, the truth.
    edges = {(tf.header.frame_id, tf.child_frame_id)
             for _, m in bag["/tf"] + bag["/tf_static"] for tf in m.transforms}
    assert {("map", "odom"), ("odom", "base_link"), ("map", "base_link_truth"),
            ("base_link", "laser"), ("base_link", "camera"),
            ("camera", "camera_optical")} == edges
    # map -> odom -> base_link puts the robot where the location says it is.
    odom = bag["/odom"][-1][1].pose.pose.position
    map_odom = [m.transforms[0] for _, m in bag["/tf"]
                if m.transforms[0].child_frame_id == "odom"][-1].transform.translation
    truth = bag["/ground_truth/odom"][-1][1].pose.pose.position
    assert math.hypot(odom.x + map_odom.x - truth.x, odom.y + map_odom.y - truth.y) < 0.5


def test_camera_bag_and_video(camera_run):
    out, summary = camera_run
    bag = _bag(out / "rosbag")
    frames = bag["/camera/image/compressed"]
    # Every third frame of the 30 Hz camera: 10 Hz.
    assert abs(len(frames) - CAMERA_DURATION_S * 10) <= 1
    stamps = np.array([_stamp(m) for _, m in frames])
    np.testing.assert_allclose(np.diff(stamps), 0.1, atol=1e-6)
    image = cv2.imdecode(frames[-1][1].data, cv2.IMREAD_COLOR)
    assert image.shape == (240, 320, 3) and image.std() > 5.0
    assert frames[0][1].header.frame_id == "camera_optical"
    # The video: a dashboard every 0.5 s from 0 to the end, inclusive.
    video = summary["exports"]["video"]
    expected = round(CAMERA_DURATION_S / 0.5) + 1
    assert video["frames"] == expected
    cap = cv2.VideoCapture(str(out / video["path"]))
    assert cap.isOpened()
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(2.0)  # real time
    count = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        count += 1
        assert frame.shape[1] > 1000  # the Fig. 16 dashboard, not a thumbnail
    cap.release()
    assert count == expected
    # The whole-run video keeps no PNGs.
    assert not (out / "frames").exists() and not (out / ".video_frames").exists()


def test_video_needs_the_brain(tmp_path, capsys):
    code = main(["simulate", "--driver", "manual", "--duration", "1", "--video",
                 "--out", str(tmp_path / "m"), "--no-progress",
                 "--set", "manual_driver.localize=false"])
    assert code == 2
    assert "--video" in capsys.readouterr().err


def test_a_run_without_localization_exports_the_truth(tmp_path):
    out = tmp_path / "driven"
    assert main(["simulate", "--driver", "manual", "--duration", "2", "--export", "tum,mcap",
                 "--out", str(out), "--no-progress",
                 "--set", "manual_driver.localize=false"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exports"]["tum"] == ["trajectory_truth.tum"]
    assert not (out / "trajectory_estimate.tum").exists()
    counts = summary["exports"]["mcap"]["messages"]
    assert counts["/localization/pose"] == counts["/odom"] == 0
    assert counts["/cmd_vel"] == 40 and counts["/scan"] == 40  # the driver's 20 Hz, the LRF
