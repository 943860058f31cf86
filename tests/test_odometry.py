"""Fused odometry: Kalman filter of wheel encoders and IMU (§3.1).

Real data: the BreezySLAM rover logs carry raw wheel ticks; the expected
path length and heading change are computed here from the tick sums alone.
Synthetic data: a 100 m drive with turns, encoders quantized from the
integrated wheel angles (with a wheel-scale mismatch) and the project's
IMU model (compass bias 1°, gyro bias 0.05°/s, ImuConfig defaults).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource, Integrator

from beobot_drake.datasets.breezyslam_log import read_breezyslam_log
from beobot_drake.datasets.shared_data import shared_data_dir
from beobot_drake.localization.localization_config import OdometryConfig
from beobot_drake.localization.odometry_filter import (
    OdometryFilter,
    OdometryState,
    longitudinal_motion,
)
from beobot_drake.messages import EncoderReading, ImuReading
from beobot_drake.sensors.encoder_model import angle_to_ticks
from beobot_drake.sensors.imu_model import ImuModel
from beobot_drake.sensors.sensor_config import EncoderConfig, ImuConfig
from beobot_drake.systems.encoders import WheelEncoders
from beobot_drake.systems.odometry import FusedOdometry
from beobot_drake.timing_config import periodic

DATA = shared_data_dir()
BREEZY = OdometryConfig(ticks_per_rev=2000, wheel_radius=0.077, half_track=0.165)


def breezy_log(name: str):
    path = DATA / "lrf" / "breezyslam" / name
    assert path.is_file(), f"real data missing: {path} (see /work/shared/data/README.md)"
    return read_breezyslam_log(path)


def run_filter(config: OdometryConfig, encoders, imus=None):
    """Feed readings through the filter; returns the list of states after each update."""
    f = OdometryFilter(config)
    state, out = OdometryState(), []
    for i, enc in enumerate(encoders):
        state = f.update(state, enc, None if imus is None else imus[i])
        out.append(state)
    return out


@pytest.mark.parametrize("name", ["exp1.dat", "exp2.dat"])
def test_breezyslam_ticks_give_length_and_heading(name):
    log = breezy_log(name)
    states = run_filter(BREEZY, log.encoder_readings())
    # Independent of the filter: distances from the tick sums.
    m_per_tick = 2.0 * math.pi * 0.077 / 2000
    dl = (int(log.left_ticks[-1]) - int(log.left_ticks[0])) * m_per_tick
    dr = (int(log.right_ticks[-1]) - int(log.right_ticks[0])) * m_per_tick
    length = 0.5 * (dl + dr)
    turn = (dr - dl) / (2.0 * 0.165)
    per_scan = 0.5 * (np.diff(log.left_ticks) + np.diff(log.right_ticks)) * m_per_tick
    assert states[-1].distance == pytest.approx(length, rel=1e-9)
    heading = np.unwrap([s.heading for s in states])
    assert heading[-1] - heading[0] == pytest.approx(turn, rel=1e-9)
    xy = np.array([(s.x, s.y) for s in states])
    path = np.sum(np.hypot(*np.diff(xy, axis=0).T))
    assert path == pytest.approx(np.sum(np.abs(per_scan)), rel=1e-9)
    print(f"{name}: {length:.2f} m, heading change {math.degrees(turn):.1f} deg")
    assert length > 40.0  # the logs are real drives, not a standstill


def synthetic_drive(scale_left: float, scale_right: float, seed: int = 0):
    """100 m at 0.8 m/s with S-bends and a 90° turn; returns truth and sensor streams."""
    dt = 1e-3
    t = np.arange(0.0, 125.0, dt)
    v = np.full_like(t, 0.8)
    omega = 0.25 * np.sin(2 * np.pi * t / 20.0)
    omega[(t > 60.0) & (t < 63.14)] += 0.5  # ≈ 90° left
    yaw = 0.3 + np.concatenate([[0.0], np.cumsum(omega[:-1] * dt)])
    dist = np.concatenate([[0.0], np.cumsum(v[:-1] * dt)])
    r, b = 0.17, 0.26
    ang_l = np.concatenate([[0.0], np.cumsum((v - b * omega)[:-1] * dt)]) / r
    ang_r = np.concatenate([[0.0], np.cumsum((v + b * omega)[:-1] * dt)]) / r
    rng = np.random.default_rng(seed)
    imu_model = ImuModel(ImuConfig())
    imu_steps = np.arange(0, len(t), 20)  # 50 Hz
    imu = [imu_model.measure(float(t[i]), float(yaw[i]), float(omega[i]), np.zeros(2), rng)
           for i in imu_steps]
    odo_steps = np.arange(0, len(t), 66)  # ~15 Hz
    encs, imus = [], []
    for i in odo_steps:
        encs.append(EncoderReading(float(t[i]), angle_to_ticks(ang_l[i] * scale_left, 4096),
                                   angle_to_ticks(ang_r[i] * scale_right, 4096)))
        imus.append(imu[int(np.searchsorted(imu_steps, i, side="right")) - 1])
    return encs, imus, yaw[odo_steps], dist[odo_steps]


def heading_errors(states, yaw_true) -> np.ndarray:
    est = np.array([s.heading for s in states])
    return np.degrees(np.abs(np.angle(np.exp(1j * (est - yaw_true)))))


def test_fused_drift_over_100_m():
    # Wheel scales 1.006 / 1.000: the encoders alone turn 66° too far over 100 m.
    encs, imus, yaw, dist = synthetic_drive(1.006, 1.0)
    fused = run_filter(OdometryConfig(), encs, imus)
    enc_only = run_filter(OdometryConfig(initial_heading=float(yaw[0])), encs)
    err_fused, err_enc = heading_errors(fused, yaw), heading_errors(enc_only, yaw)
    dist_err = abs(fused[-1].distance - dist[-1]) / dist[-1]
    print(f"100 m drive: fused heading error max {err_fused.max():.2f} deg "
          f"(encoders alone {err_enc.max():.1f} deg), distance error {100 * dist_err:.2f}%")
    assert err_fused.max() < 2.0
    assert dist_err < 0.01
    assert err_enc.max() > 20.0  # the IMU is what keeps the heading


def test_encoder_only_mode():
    encs, _, yaw, dist = synthetic_drive(1.0, 1.0)
    states = run_filter(OdometryConfig(initial_heading=float(yaw[0])), encs)
    assert heading_errors(states, yaw).max() < 0.5
    assert states[-1].distance == pytest.approx(dist[-1], rel=1e-3)
    # A stale IMU is ignored: its compass would say 90° off.
    stale = ImuReading(-1.0, float(yaw[0]) + math.pi / 2, 0.0)
    with_stale = run_filter(OdometryConfig(initial_heading=float(yaw[0])), encs,
                            [stale] * len(encs))
    assert heading_errors(with_stale, yaw).max() < 0.5


def test_first_reading_and_counter_wrap():
    f = OdometryFilter(OdometryConfig())
    first = f.update(OdometryState(), EncoderReading(0.0, 2**32 - 10, 2**32 - 10),
                     ImuReading(0.0, 1.2, 0.0))
    assert (first.distance, first.x, first.y) == (0.0, 0.0, 0.0)
    assert first.heading == pytest.approx(1.2)  # the compass sets the start heading
    wrapped = f.update(first, EncoderReading(0.1, 5, 5), None)
    assert wrapped.distance == pytest.approx(15 * f.metres_per_tick)
    assert wrapped.v == pytest.approx(15 * f.metres_per_tick / 0.1)
    no_wrap = OdometryFilter(OdometryConfig(tick_wrap=0))
    s = no_wrap.update(no_wrap.update(OdometryState(), EncoderReading(0.0, 10, 10), None),
                       EncoderReading(0.1, 5, 5), None)
    assert s.distance == pytest.approx(-5 * no_wrap.metres_per_tick)  # reversing


def test_longitudinal_motion():
    assert longitudinal_motion(2.0, 0.3, None) == 2.0
    assert longitudinal_motion(2.0, 0.3, 0.3) == pytest.approx(2.0)
    np.testing.assert_allclose(longitudinal_motion(2.0, 0.0, np.array([math.pi / 3, math.pi])),
                               [1.0, -2.0])


def test_bad_config_and_malformed_log(tmp_path):
    with pytest.raises(ValueError, match="wheel_radius"):
        OdometryFilter(OdometryConfig(wheel_radius=0.0))
    line = breezy_log("exp1.dat").path
    tokens = Path(line).read_text().splitlines()[0].split()
    bad = tmp_path / "bad.dat"
    bad.write_text(" ".join(tokens) + "\n" + " ".join(tokens[:2] + ["12x"] + tokens[3:]) + "\n")
    with pytest.raises(ValueError, match=r"bad\.dat:2: field left_ticks.*'12x'"):
        read_breezyslam_log(bad)
    short = tmp_path / "short.dat"
    short.write_text(" ".join(tokens[:100]) + "\n")
    with pytest.raises(ValueError, match=r"short\.dat:1: expected 707 tokens"):
        read_breezyslam_log(short)
    with pytest.raises(FileNotFoundError, match="nope.dat"):
        read_breezyslam_log(tmp_path / "nope.dat")


def test_system_integrates_the_station_encoders():
    builder = DiagramBuilder()
    rate = builder.AddSystem(ConstantVectorSource([2.0, 2.0]))  # both wheels, rad/s
    angles = builder.AddSystem(Integrator(2))
    enc = builder.AddSystem(WheelEncoders(config=EncoderConfig(scale_error_std=0.0)))
    imu = builder.AddSystem(ConstantValueSource(Value[object](ImuReading(0.0, 0.7, 0.0))))
    odo = builder.AddSystem(FusedOdometry(config=OdometryConfig(), timing=periodic(15.0)))
    builder.Connect(rate.get_output_port(), angles.get_input_port())
    builder.Connect(angles.get_output_port(), enc.get_input_port())
    builder.Connect(enc.get_output_port(), odo.GetInputPort("wheel_encoders"))
    builder.Connect(imu.get_output_port(), odo.GetInputPort("imu"))
    sim = Simulator(builder.Build())
    sim.AdvanceTo(2.01)  # the trigger at 2.0 runs (updates at t_final do not)
    out = odo.GetOutputPort("odometry").Eval(odo.GetMyContextFromRoot(sim.get_context()))
    o = out.value
    assert o.stamp == pytest.approx(2.0) and out.stamp == pytest.approx(2.0)
    assert o.distance == pytest.approx(2.0 * 0.17 * 2.0, abs=1e-3)  # ω r t
    assert o.heading == pytest.approx(0.7)  # compass start, straight line
    assert o.v == pytest.approx(0.34, abs=0.01)
