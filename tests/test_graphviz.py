"""``beobot simulate --graphviz FILE`` writes the closed loop's diagram (Fig. 2's structure)."""

from beobot_drake.cli import main


def test_graphviz_names_the_station_and_the_brain(tmp_path) -> None:
    dot = tmp_path / "loop.dot"
    code = main(["simulate", "--driver", "autonomous", "--oracle", "road,location",
                 "--duration", "0.5", "--out", str(tmp_path / "run"), "--no-progress",
                 "--set", "station.camera.enabled=false", "--graphviz", str(dot)])
    assert code == 0
    text = dot.read_text()
    assert text.lstrip().startswith("digraph")
    for name in ("closed_loop", "sim_station", "brain", "path_planner", "goal_manager",
                 "oracle_road", "motor_command", "laser_scan"):
        assert name in text, name
    # It ran as usual after writing the file.
    assert (tmp_path / "run" / "summary.json").is_file()
