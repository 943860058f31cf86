"""The full brain closed loop on rendered frames: road recognition and vision localization.

No oracle: the road heading comes from the camera (§3.2.1) and the location
from fused odometry, gist segments and landmark matches (§3.1). The vision
artifacts come from a small training drive (ATHL only, a frame per metre)
built into a temporary cache, as ``beobot train`` would.
"""

import pytest

from beobot_drake.apps.simulate_job import _summary, run_loop
from beobot_drake.apps.training_job import ensure_artifacts
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.vision_artifacts import artifacts_dir

VISION_RUN = ["driver=autonomous", "route=ATHL", "duration=30", "random_seed=3",
              "localization.training.routes=[ATHL]", "localization.training.spacing_m=1.0"]


@pytest.fixture(scope="module")
def vision_run(world, tmp_path_factory):
    cache = tmp_path_factory.mktemp("artifacts")
    scenario = load_scenario(None, VISION_RUN + [f"localization.training.cache_dir={cache}"])
    artifacts = ensure_artifacts(scenario, world, progress=False)
    station = MakeStation(scenario, world=world)
    loop = MakeLoop(station, scenario=scenario, world=world, artifacts=artifacts)
    facts = run_loop(loop, scenario, progress=False)
    facts["setup_wall_s"] = 0.0
    return scenario, world, artifacts, loop, _summary(loop, scenario, facts)


def test_training_caches_artifacts_by_config(vision_run) -> None:
    scenario, world, artifacts, _, _ = vision_run
    assert artifacts.directory == artifacts_dir(scenario, world)
    assert len(artifacts.landmarks) > 200  # about one per metre of ATHL's 401 m
    assert set(artifacts.classifier.segment_ids) == set(world.route("ATHL").segments)
    again = ensure_artifacts(scenario, world, progress=False)
    assert again.directory == artifacts.directory
    cache = scenario.localization.training.cache_dir
    other = load_scenario(None, VISION_RUN + [f"localization.training.cache_dir={cache}",
                                              "localization.training.spacing_m=2.0"])
    assert artifacts_dir(other, world) != artifacts.directory


def test_every_vision_module_runs(vision_run) -> None:
    _, _, _, loop, summary = vision_run
    assert summary["oracles"] == []
    for module in ("road_canny", "road_tracking", "road_heading", "features",
                   "segment_classifier", "mcl", "grid_map", "path_planner"):
        assert loop.trace.released(module), module
    assert loop.trace.released("landmark_matcher"), "no landmark matched in 30 s"


def test_drives_on_the_road_and_localizes(vision_run) -> None:
    _, _, _, _, summary = vision_run
    assert summary["collisions"] == 0
    assert summary["progress_m"] > 18.0
    assert summary["guidance_modes"].get("road", 0.0) > 0.7
    assert summary["lateral_dev_median_m"] < 0.5
    assert summary["loc_valid_fraction"] > 0.9
    assert summary["loc_error_median_m"] < 1.0
    assert summary["loc_error_max_m"] < 3.0
    # The matches MCL received, located against the truth when they arrived.
    assert summary["landmark_matches"] >= 3
    assert summary["landmark_match_error_median_m"] < 1.5


def test_a_manual_drive_is_localized_from_vision(vision_run) -> None:
    # §4.1: localization is evaluated on a driven route. The manual driver steers
    # from ground truth; the localizer beside it sees only the station's sensors.
    scenario, world, artifacts, _, _ = vision_run
    manual = load_scenario(None, [*VISION_RUN[1:], "driver=manual", "duration=20",
                                  f"localization.training.cache_dir="
                                  f"{scenario.localization.training.cache_dir}"])
    station = MakeStation(manual, world=world)
    loop = MakeLoop(station, scenario=manual, world=world, artifacts=artifacts)
    facts = run_loop(loop, manual, progress=False)
    facts["setup_wall_s"] = 0.0
    summary = _summary(loop, manual, facts)
    for module in ("features", "segment_classifier", "mcl"):
        assert loop.trace.released(module), module
    assert not loop.trace.released("path_planner")  # the manual driver drove
    assert "guidance_modes" not in summary
    assert summary["loc_valid_fraction"] > 0.9
    assert summary["loc_error_median_m"] < 1.0
