"""Summary figures from the brain's side log (§4): landmark matches against the truth."""

import csv

import numpy as np
import pytest

from beobot_drake.analysis.brain_summary import brain_summary
from beobot_drake.analysis.localization_metrics import (
    landmark_match_errors,
    write_landmark_matches,
)
from beobot_drake.localization.observations import match_arc_length
from beobot_drake.messages import LandmarkMatch
from beobot_drake.world.topological_map import Route


@pytest.fixture(scope="module")
def route(world) -> Route:
    return world.route("ATHL")


def _drive(route: Route, seconds: float, speed: float = 0.8) -> np.ndarray:
    """Ground-truth rows [t, x, y] of a drive along the route centre."""
    t = np.arange(0.0, seconds, 1.0 / 30.0)
    xy, _ = route.point_at(speed * t)
    return np.c_[t, xy]


def _match(route: Route, s_recorded: float, offset: float, stamp: float = 0.0,
           lm: int = 1) -> LandmarkMatch:
    (x, y), _ = route.point_at(s_recorded)
    seg = route.segments[int(route.segment_at(s_recorded)[0])]
    return LandmarkMatch(stamp, lm, seg, float(x), float(y), offset, 0.9)


def test_match_location_is_the_recording_spot_plus_the_offset(route) -> None:
    assert match_arc_length(route, _match(route, 40.0, 2.5)) == pytest.approx(42.5, abs=1e-6)
    off_route = LandmarkMatch(0.0, 3, "LIBR_1", 0.0, 0.0, 0.0, 0.9)
    assert match_arc_length(route, off_route) is None


def test_landmark_match_errors_against_the_truth_at_arrival(world, route) -> None:
    gt = _drive(route, 60.0)
    # At t = 20 s the robot is at s = 16 m: one good match (0.3 m), one look-alike
    # that puts it 6 m behind, and one off the route (left out).
    matches = [(20.0, _match(route, 14.0, 2.3, stamp=17.0)), (30.0, _match(route, 16.0, 2.0, lm=2)),
               (40.0, LandmarkMatch(37.0, 3, "LIBR_1", 0.0, 0.0, 0.0, 0.9))]
    err = landmark_match_errors(route, matches, gt)
    np.testing.assert_allclose(err, [0.3, 6.0], atol=1e-6)
    rows = [(t, 0.8 * t, True, "road", False, False, "path") for t in gt[:, 0]]
    summary = brain_summary(rows, gt, world.topo, route, matches)
    assert summary["landmark_matches"] == 2 and summary["landmark_match_outliers"] == 1
    assert summary["landmark_match_error_median_m"] == pytest.approx(3.15, abs=1e-6)
    assert "landmark_matches" not in brain_summary(rows, gt, world.topo, route)


def test_landmark_matches_csv_has_one_row_per_match_on_the_route(route, tmp_path) -> None:
    gt = _drive(route, 60.0)
    matches = [(20.0, _match(route, 14.0, 2.3, stamp=17.0)), (30.0, _match(route, 16.0, 2.0, lm=2)),
               (40.0, LandmarkMatch(37.0, 3, "LIBR_1", 0.0, 0.0, 0.0, 0.9))]
    path = tmp_path / "landmark_matches.csv"
    write_landmark_matches(path, route, matches, gt)
    rows = list(csv.DictReader(open(path)))
    assert [r["landmark_id"] for r in rows] == ["1", "2"]
    assert float(rows[1]["error_m"]) == pytest.approx(6.0, abs=1e-3)
    assert float(rows[0]["match_s_m"]) == pytest.approx(16.3, abs=1e-3)


def test_map_lateral_error_against_the_true_offset(world, route) -> None:
    # The robot drives 1.5 m left of the centre; the map-lateral log reads 1.7 m half the time
    # and is not valid the other half.
    t = np.arange(0.0, 20.0, 1.0 / 30.0)
    xy, h = route.point_at(0.8 * t)
    gt = np.c_[t, xy[:, 0] - 1.5 * np.sin(h), xy[:, 1] + 1.5 * np.cos(h)]
    rows = [(ti, 0.8 * ti, True, "road", False, False, "path",
             1.7 if i % 2 == 0 else float("nan")) for i, ti in enumerate(t)]
    out = brain_summary(rows, gt, world.topo, route)
    assert out["map_lateral_valid_fraction"] == pytest.approx(0.5, abs=0.01)
    assert out["map_lateral_error_median_m"] == pytest.approx(0.2, abs=1e-6)
    assert out["map_lateral_error_p95_m"] == pytest.approx(0.2, abs=1e-6)
