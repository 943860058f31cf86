"""Fault specs, their data transforms, the kidnap pose and the fault report (issue 14).

Pure functions, no Drake: ``beobot_drake/faults/``.
"""

import math

import numpy as np
import pytest

from beobot_drake.faults.fault_report import SafetyRow, fault_report, state_durations, stop_reason
from beobot_drake.faults.fault_spec import FaultSpecError, parse_fault, parse_faults
from beobot_drake.faults.kidnap import kidnap_pose
from beobot_drake.faults.transforms import faulted
from beobot_drake.hardware.safety_messages import STATE_DEGRADED, STATE_OK, STATE_STALE
from beobot_drake.messages import EncoderReading, Image, ImuReading, LaserScan


def test_specs_parse_with_defaults_and_durations():
    f = parse_fault("camera:black@120+30")
    assert (f.kind, f.mode, f.start, f.end, f.port) == ("camera", "black", 120.0, 150.0,
                                                        "camera_image")
    assert parse_fault("imu:bias=30@60").end == math.inf
    assert parse_fault("imu:bias@60").value == 30.0
    assert parse_fault("encoders:slip@1").value == 20.0
    assert parse_fault("lrf:short=100@2").value == 100.0
    over = parse_fault("landmark_matcher:overrun@60+20")
    assert (over.kind, over.value, over.port) == ("landmark_matcher", 5.0, "")
    assert parse_fault("kidnap:move=-15@30").value == -15.0


@pytest.mark.parametrize("spec, part", [
    ("camera@1", "expected KIND:MODE@START"),
    ("camera:pink@1", "mode 'pink' of camera: valid modes are lost, black, frozen"),
    ("sonar:lost@1", "kind 'sonar'"),
    ("imu:bias=x@1", "value of bias 'x' is not a number"),
    ("lrf:lost@-1", "start '-1' must be >= 0"),
    ("lrf:lost@1+0", "duration '0' must be > 0"),
    ("lrf:lost@1+nan", "duration 'nan' must be finite"),
    ("camera:black=3@1", "mode 'black' takes no value"),
    ("lrf:short=2.5@1", "a beam count >= 1"),
    ("kidnap:move@1", "kidnap needs a distance"),
    ("kidnap:move=5@1+2", "a kidnap is instantaneous"),
    ("grid_map:overrun=0.5@1", "a factor >= 1"),
])
def test_a_bad_spec_names_the_spec_and_the_bad_part(spec, part):
    with pytest.raises(FaultSpecError, match=f"--fault '{spec[:8]}.*{part[:12]}"):
        parse_fault(spec)
    with pytest.raises(FaultSpecError) as err:
        parse_fault(spec)
    assert part in str(err.value)


def test_two_faults_of_one_sensor_may_not_overlap():
    parse_faults(["lrf:lost@1+2", "lrf:nan@3+2", "imu:lost@1+9"])
    with pytest.raises(FaultSpecError, match="'lrf:lost@1\\+2' and 'lrf:nan@2': two faults"):
        parse_faults(["lrf:lost@1+2", "lrf:nan@2"])


def _scan(stamp: float) -> LaserScan:
    return LaserScan(stamp, -2.0, 0.004, np.full(1081, 4.0), 0.1, 30.0)


def test_sensor_transforms_act_only_while_the_fault_lasts():
    f = parse_fault("lrf:zero@1+1")
    before, inside, after = _scan(0.5), _scan(1.5), _scan(2.5)
    assert faulted(f, before, 0.5, None, None) is before
    assert not np.any(faulted(f, inside, 1.5, before, None).ranges)
    assert faulted(f, after, 2.5, before, inside) is after
    nan = faulted(parse_fault("lrf:nan@1"), inside, 1.5, before, None)
    assert np.all(np.isnan(nan.ranges)) and nan.stamp == 1.5
    assert len(faulted(parse_fault("lrf:short@1"), inside, 1.5, before, None).ranges) == 5
    # Lost: the last message before the fault stays (no new stamp arrives).
    assert faulted(parse_fault("lrf:lost@1+1"), inside, 1.5, before, None) is before


def test_camera_imu_and_encoder_transforms():
    rng = np.random.default_rng(0)
    frame0, frame1 = (Image(t, rng.integers(0, 255, (4, 4, 3), dtype=np.uint8))
                      for t in (1.0, 1.5))
    black = faulted(parse_fault("camera:black@1"), frame1, 1.5, frame0, None)
    assert black.stamp == 1.5 and not black.rgb.any()
    frozen = faulted(parse_fault("camera:frozen@1"), frame1, 1.5, frame0, None)
    assert frozen.stamp == 1.5 and np.array_equal(frozen.rgb, frame0.rgb)

    imu0, imu1 = ImuReading(1.0, 3.0, 0.2), ImuReading(1.5, 3.1, -0.4)
    biased = faulted(parse_fault("imu:bias=30@1"), imu1, 1.5, imu0, None)
    assert biased.heading == pytest.approx(math.remainder(3.1 + math.radians(30), 2 * math.pi))
    assert faulted(parse_fault("imu:stuck@1"), imu1, 1.5, imu0, None).yaw_rate == 0.2

    slip = parse_fault("encoders:slip@1+1")
    start, mid, end = (EncoderReading(t, n, n) for t, n in ((1.0, 1000), (1.5, 2000),
                                                            (2.0, 3000)))
    assert faulted(slip, mid, 1.5, start, None) == EncoderReading(1.5, 2200, 2000)
    # After the slip the left counter keeps the ticks it gained.
    later = EncoderReading(3.0, 5000, 5000)
    assert faulted(slip, later, 3.0, start, end) == EncoderReading(3.0, 5400, 5000)
    reset = parse_fault("encoders:reset@1+1")
    assert faulted(reset, later, 3.0, start, end) == EncoderReading(3.0, 4000, 4000)
    # At the start instant, before the capture, the data passes unchanged.
    assert faulted(reset, start, 1.0, None, None) is start


def test_kidnap_carries_the_robot_along_the_route_keeping_its_offsets(world):
    route = world.route("ATHL")
    (x, y), h = route.point_at(20.0)
    left = np.array([-math.sin(h), math.cos(h)])
    x, y = np.array([x, y]) + 0.5 * left
    nx, ny, nyaw = kidnap_pose(route, x, y, h + 0.1, 13.0)
    s, lateral = route.project([nx, ny])[:2]
    assert (s, lateral) == pytest.approx((33.0, 0.5), abs=1e-6)
    assert math.remainder(nyaw - route.point_at(33.0)[1], 2 * math.pi) == pytest.approx(0.1)
    assert route.project(kidnap_pose(route, x, y, h, -50.0)[:2])[0] == pytest.approx(0.0)


def test_the_report_says_when_the_fault_was_noticed_and_what_followed():
    rows = [SafetyRow(0.0, STATE_OK, (), (("laser_scan", 0),)),
            SafetyRow(2.05, STATE_OK, (), (("laser_scan", 1),), "laser_scan: ranges = x"),
            SafetyRow(2.15, STATE_STALE, ("laser_scan",), (("laser_scan", 3),)),
            SafetyRow(4.2, STATE_OK, (), (("laser_scan", 40),))]
    gt = np.array([[t, 0.8 * min(t, 2.5), 0.0, 0.0, 0.8 if t < 3.0 else 0.0, 0.0]
                   for t in np.arange(0.0, 6.0, 0.1)])
    brain = [(t, 0.0, True, "road", False, False, "path") for t in np.arange(0.0, 6.0, 0.1)]
    f = parse_faults(["lrf:zero@2+2"])
    (entry,) = fault_report(f, rows, gt, brain, 6.0)
    assert entry["noticed_s"] == 2.05 and entry["reaction_s"] == pytest.approx(0.05)
    assert entry["noticed_by"].startswith("watchdog: laser_scan data rejected")
    assert entry["safe_stop"] and entry["watchdog_stop_s"] == 2.15
    assert entry["speed_zero_s"] == pytest.approx(3.0) and entry["resumed_s"] == 4.2
    assert entry["watchdog_states_s"] == {"ok": pytest.approx(1.95), "stop": pytest.approx(2.05)}
    assert state_durations(rows, 0.0, 6.0)["stop"] == pytest.approx(2.05)
    assert fault_report(parse_faults(["imu:lost@9"]), rows, gt, brain, 6.0)[0]["outcome"] \
        == "not reached (the run ended first)"


def test_the_stop_reason_names_the_fault_or_the_missing_sensor():
    lost = SafetyRow(5.0, STATE_STALE, ("laser_scan",), ())
    assert stop_reason(lost, parse_faults(["lrf:nan@3"]), ()) == \
        "safe_stop: laser_scan lost (fault lrf:nan@3)"
    assert "station.lrf.enabled = false" in stop_reason(lost, (), ("laser_scan",))
    assert stop_reason(SafetyRow(5.0, STATE_DEGRADED, ("camera_image",), ()), (), ()) == ""
