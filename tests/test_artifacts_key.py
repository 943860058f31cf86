"""The vision-artifact cache key: what training depends on, and nothing else."""

from beobot_drake.apps.deploy_job import with_measured_latencies
from beobot_drake.diagrams.loop import brain_scenario
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.vision_artifacts import artifacts_key


def test_timing_what_ifs_reuse_the_trained_artifacts(world) -> None:
    base = artifacts_key(load_scenario(None, []), world)
    for overlay in ("station.camera.timing.period=0.0666", "station.camera.timing.latency.mean=0",
                    "localization.landmarks.timing.latency.mean=6",
                    "localization.features.timing.latency.mean=0.05"):
        assert artifacts_key(load_scenario(None, [overlay]), world) == base, overlay


def test_a_setting_training_depends_on_changes_the_key(world) -> None:
    base = artifacts_key(load_scenario(None, []), world)
    assert artifacts_key(load_scenario(None, ["station.camera.fov_deg=50"]), world) != base
    assert artifacts_key(load_scenario(None, ["localization.training.spacing_m=2.0"]),
                         world) != base


def test_deploy_and_camera_switches_reuse_the_trained_artifacts(world) -> None:
    # deploy rewrites every brain timing to `measured` and runs the brain as the driver;
    # neither the camera's on/off switch nor when frames come changes a trained file.
    s = load_scenario(None, [])
    base = artifacts_key(s, world)
    assert artifacts_key(brain_scenario(with_measured_latencies(s)), world) == base
    assert artifacts_key(load_scenario(None, ["station.camera.enabled=false"]), world) == base
