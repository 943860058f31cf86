"""Dashed lane markings (``road.full.lines.fitness_mode: dashes``; not the paper's §3.2.1 test).

The paper's fitness (edge runs cover half the line) rejects a dashed
marking; the option passes evenly spaced dashes. The default stays the
paper's. Synthetic perspective frames (``synthetic_road``) and the real
udacity_lanelines photographs, whose one side is dashed.
"""

import cv2
import numpy as np
import pytest

from beobot_drake.datasets.footage import to_working_rgb
from beobot_drake.datasets.shared_data import shared_data_dir
from beobot_drake.perception.road.dash_fitness import dash_fitness, dash_runs
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.road_config import (
    DashFitnessConfig,
    RoadConfig,
    validate_road_config,
)
from beobot_drake.perception.road.road_lines import recognize_road, x_at_row
from beobot_drake.perception.road.synthetic_road import PinholeView, Stripe, render_road

IMAGES = shared_data_dir() / "images" / "udacity_lanelines" / "test_images"
# tests/test_road_real.py's calibration of the udacity camera.
UDACITY_HORIZON_ROW = 137.0
# Photographs with a dashed side, and that side ("left"/"right" of the VP).
DASHED_SIDE = {"solidWhiteRight.jpg": "left", "solidWhiteCurve.jpg": "left",
               "solidYellowLeft.jpg": "right", "solidYellowCurve.jpg": "right"}


def _config(mode: str, horizon: float | None = None) -> RoadConfig:
    cfg = RoadConfig()
    cfg.full.lines.fitness_mode = mode
    if horizon is not None:
        cfg.geometry.horizon_row = horizon
    return cfg


def _lines_on_side(rgb: np.ndarray, cfg: RoadConfig, side: str) -> tuple[int, float]:
    """Road lines whose bottom lies on ``side`` of the VP, and the VP column."""
    road = recognize_road(compute_edge_map(rgb, 0.0, cfg.canny), cfg.geometry, cfg.full,
                          cfg.tracking)
    if not len(road.lines):
        return 0, road.vp[0]
    xb = x_at_row(road.lines, road.height - 1)
    on = xb < road.vp[0] if side == "left" else xb > road.vp[0]
    return int(on.sum()), road.vp[0]


def test_the_default_is_the_papers_fitness() -> None:
    cfg = RoadConfig()
    assert cfg.full.lines.fitness_mode == "coverage" and cfg.geometry.vp_row == "fixed"
    cfg.full.lines.fitness_mode = "dashed"
    with pytest.raises(ValueError, match="full.lines.fitness_mode = 'dashed'"):
        validate_road_config(cfg)


@pytest.mark.parametrize("fx, dash_m, gap_m", [
    (160.0 / np.tan(np.radians(30.0)), 1.5, 3.0),  # the sim camera's 60 deg lens
    (500.0, 3.0, 6.0),                              # a 35 deg dashcam lens
])
@pytest.mark.parametrize("phase_m", [0.0, 1.0, 2.0, 3.0, 4.0])
def test_a_synthetic_dashed_line_passes_only_with_the_option(fx: float, dash_m: float,
                                                              gap_m: float,
                                                              phase_m: float) -> None:
    view = PinholeView(fx=fx)
    # Dashes on the left, a solid line on the right; the road's own edges far off.
    rgb = render_road(view, (Stripe(1.8, dash_m=dash_m, gap_m=gap_m, phase_m=phase_m),
                             Stripe(-1.8)), road_half_m=80.0, seed=int(phase_m))
    paper, _ = _lines_on_side(rgb, _config("coverage"), "left")
    dashed, vp_u = _lines_on_side(rgb, _config("dashes"), "left")
    assert paper == 0
    assert dashed >= 1
    assert abs(vp_u - view.cx) <= 3.0


@pytest.mark.parametrize("name", sorted(DASHED_SIDE))
def test_udacity_dashed_side_gets_a_road_line(name: str) -> None:
    path = IMAGES / name
    assert path.is_file(), f"{path}: missing (the shared data set is required)"
    rgb = to_working_rgb(cv2.imread(str(path)))
    side = DASHED_SIDE[name]
    paper, _ = _lines_on_side(rgb, _config("coverage", UDACITY_HORIZON_ROW), side)
    dashed, vp_u = _lines_on_side(rgb, _config("dashes", UDACITY_HORIZON_ROW), side)
    assert paper == 0, f"{name}: the paper's test already finds the {side} side"
    assert dashed >= 1, f"{name}: no road line on the dashed {side} side"
    assert 140.0 < vp_u < 180.0


def test_dash_runs_close_small_holes_and_drop_specks() -> None:
    hits = np.zeros(40, bool)
    hits[2:8] = hits[9:12] = True   # one dash with a 1-sample hole
    hits[20:21] = True              # a speck
    hits[30:36] = True
    starts, ends = dash_runs(hits, close_px=2, min_len=3)
    assert starts.tolist() == [2, 30] and ends.tolist() == [12, 36]


def test_dash_fitness_needs_regular_periods() -> None:
    cfg = DashFitnessConfig()
    rows = np.arange(100, dtype=float)  # without a horizon: periods in rows
    regular = np.zeros(100, bool)
    for s in (5, 30, 55, 80):
        regular[s:s + 8] = True
    assert dash_fitness(regular, rows, float("nan"), cfg) == pytest.approx(1.0)
    irregular = np.zeros(100, bool)
    for s in (5, 12, 60, 70):
        irregular[s:s + 5] = True
    assert dash_fitness(irregular, rows, float("nan"), cfg) == 0.0
    two = np.zeros(100, bool)
    two[10:18] = two[60:68] = True  # two dashes are no pattern (min_dashes 3)
    assert dash_fitness(two, rows, float("nan"), cfg) == 0.0
