"""The robot's camera calibration on the hardware path (issue 15, README "Deploy on a robot").

``beobot calibrate-camera`` writes a camera YAML; ``beobot deploy --camera``
(or ``hardware.camera_calibration``) gives it to the hardware loop, whose
brain's road modules then vote for the VP on its horizon (§3.2.1). A bad
file stops deploy before it runs, naming the setting, the file and the field.
"""

import argparse
import math
from pathlib import Path

import pytest
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.primitives import ConstantValueSource

from beobot_drake.apps.deploy_cli import add_subcommands
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.messages import MotorCommand
from beobot_drake.perception.road.camera_calibration import (
    CameraCalibration,
    CameraCalibrationError,
    default_calibration,
    save_camera_calibration,
)
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.synthetic_road import PinholeView, Stripe, render_road
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.systems.road_full import RoadFull
from beobot_drake.timing_config import periodic

# A camera pitched 3 deg nose down, as calibrate-camera would find it: its horizon is
# at row 105.0 of 240, 14.5 rows above the level sim camera's 119.5 (the YAML keeps 3
# decimals).
VIEW = PinholeView(pitch_deg=3.0)


def _yaml(tmp_path: Path, width: int = 640, height: int = 480) -> Path:
    """cam.yaml of a 640x480 camera whose horizon is VIEW's (working rows)."""
    base = default_calibration(width, height)
    cal = CameraCalibration(width, height, base.fx, base.fy, base.cx, base.cy,
                            horizon_row=VIEW.horizon_row, calibration={"frames": 40})
    return save_camera_calibration(cal, tmp_path / "cam.yaml")


class RoadBrain:
    """A brain factory with the real full road module built from the scenario it is given,
    and a standing motor command (the loop needs one)."""

    def __init__(self) -> None:
        self.full: RoadFull | None = None

    def __call__(self, builder, scenario, world, trace):
        self.full = builder.AddSystem(RoadFull(timing=periodic(15.0),
                                                     config=scenario.road, trace=trace))
        stop = builder.AddSystem(ConstantValueSource(AbstractValue.Make(
            MotorCommand(0.0, 0.0, 0.0))))
        return {}, stop.get_output_port()

    def vp_row(self) -> float:
        """The module's VP row on a frame of VIEW's road (on its horizon, road.geometry)."""
        frame = render_road(VIEW, (Stripe(1.8), Stripe(-1.8), Stripe(5.4), Stripe(-5.4)))
        em = compute_edge_map(frame, 0.0, self.full._config.canny)
        road, _ = self.full.compute(0.0, {"edge_map": em}, math.nan, None)
        assert road.has_vp and len(road.lines) >= 2
        return road.vp[1]


def _loop(overlays: list[str]) -> tuple[RoadBrain, object]:
    brain = RoadBrain()
    station = MakeStation(load_scenario(None, overlays), hardware=True, lcm=DrakeLcm("memq://"))
    loop = MakeLoop(station, brain, scenario=load_scenario(None, overlays), world=None)
    return brain, loop


def test_the_camera_yaml_sets_the_road_modules_horizon_on_the_hardware_path(tmp_path):
    default, _ = _loop([])
    assert default.vp_row() == 119.5
    brain, loop = _loop([f"hardware.camera_calibration={_yaml(tmp_path)}"])
    # 640x480 calibrated, 320x240 station camera: the same horizon in its rows.
    assert loop.scenario.road.geometry.horizon_row == pytest.approx(VIEW.horizon_row, abs=1e-3)
    assert brain.vp_row() == pytest.approx(VIEW.horizon_row, abs=1e-3)


def _deploy(argv: list[str], brain=None) -> int:
    parser = argparse.ArgumentParser(prog="beobot")
    add_subcommands(parser.add_subparsers(dest="command", required=True), brain or RoadBrain())
    args = parser.parse_args(["deploy", "--lcm-url", "memq://", "--duration", "0.05"] + argv)
    return args.handler(args)


def test_deploy_camera_option_reaches_the_road_modules(tmp_path):
    brain = RoadBrain()
    assert _deploy(["--camera", str(_yaml(tmp_path)), "--out", str(tmp_path / "out")],
                   brain) == 0
    assert brain.vp_row() == pytest.approx(VIEW.horizon_row, abs=1e-3)


@pytest.mark.parametrize("text, names", [
    ("image_width: 640\nimage_height: 480\nfy: zero\n", ["fy = 'zero'"]),
    ("image_width: 640\nimage_height: 480\nhorizon_rw: 130\n", ["horizon_rw", "unknown"]),
    ("image_width: 640\nimage_height: 360\nhorizon_row: 120\n", ["640x360", "320x240"]),
    ("image_width: 640\nimage_height: 480\nhorizon_row: 230\n", ["horizon row 230.00",
                                                                  "[0, 218]"]),
])
def test_a_bad_camera_yaml_stops_deploy_naming_file_and_field(tmp_path, capsys, text, names):
    path = tmp_path / "cam.yaml"
    path.write_text(text)
    assert _deploy(["--camera", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    for name in ["hardware.camera_calibration", str(path)] + names:
        assert name in err, err
    assert not (tmp_path / "out").exists()
    with pytest.raises(CameraCalibrationError, match="nope.yaml: cannot read"):
        _loop([f"hardware.camera_calibration={tmp_path / 'nope.yaml'}"])
