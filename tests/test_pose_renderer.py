"""PoseRenderer: frames at chosen poses, the same scene the station's camera sees."""

import numpy as np
import pytest

from beobot_drake.diagrams.pose_renderer import PoseRenderer


@pytest.fixture(scope="module")
def renderer(world) -> PoseRenderer:
    return PoseRenderer(world, lighting="cloudy")


def test_same_pose_same_frame_and_road_below_horizon(renderer: PoseRenderer, world) -> None:
    route = world.route("ATHL")
    (x, y), h = route.point_at(15.0)
    a = renderer.render(float(x), float(y), h)
    b = renderer.render(float(x), float(y), h)
    assert a.shape == (240, 320, 3) and a.dtype == np.uint8
    np.testing.assert_array_equal(a, b)
    # Looking down the road centre, the bottom middle is asphalt: grey, low saturation.
    patch = a[200:240, 140:180].astype(float)
    assert patch.std(axis=2).mean() < 12.0


def test_turning_changes_the_view(renderer: PoseRenderer, world) -> None:
    route = world.route("ATHL")
    (x, y), h = route.point_at(15.0)
    a = renderer.render(float(x), float(y), h).astype(float)
    b = renderer.render(float(x), float(y), h + np.pi / 2).astype(float)
    assert np.abs(a - b).mean() > 10.0
