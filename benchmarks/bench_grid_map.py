"""Grid occupancy map speed: ms per 1081-beam scan (§3.2.2, Fig. 12: "less than 1 ms").

``run()`` drives the map along a simulated campus walkway: buildings 5-10 m to
both sides, trees, and 15 pedestrians. The robot moves at 0.85 m/s with one
scan every 50 ms. Each stage is timed separately, median over the scans:
validation, ray update, shift, blur (Eq. 8) and snapshot (D copy + blur +
message). ``low_update`` is the low laser's validation and ray update into
its layer (issue 17; 0.25 m, 10 m range). ``total`` is all of them, in the
order the GridMap system runs them.
"""

from __future__ import annotations

import math
import time

import numpy as np

from beobot_drake.config import StationConfig
from beobot_drake.messages import LaserScan
from beobot_drake.navigation.blur import blur_map
from beobot_drake.navigation.grid_config import GridMapConfig
from beobot_drake.navigation.grid_map import GridMapper
from beobot_drake.navigation.scan_validation import validate_scan
from beobot_drake.sensors.lrf_model import LrfModel
from beobot_drake.sensors.sensor_config import LrfConfig

SPEED = 0.85
PERIOD = 0.05


def _walkway(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Boxes [cx, cy, yaw, hx, hy] and circles [cx, cy, r] along a 60 m walkway on x."""
    side = np.where(np.arange(40) % 2 == 0, -1.0, 1.0)
    boxes = np.column_stack([rng.uniform(-5, 55, 40), side * rng.uniform(5, 10, 40),
                             rng.uniform(-0.2, 0.2, 40), rng.uniform(1, 6, 40),
                             np.full(40, 2.0)])
    trees = np.column_stack([np.arange(0, 60, 6.0), np.full(10, 2.5), np.full(10, 0.3)])
    people = np.column_stack([rng.uniform(2, 50, 15), rng.uniform(-1.8, 1.8, 15),
                              np.full(15, 0.25)])
    return boxes, np.vstack([trees, people])


def _scans(n: int, config: LrfConfig) -> list:
    rng = np.random.default_rng(0)
    boxes, circles = _walkway(rng)
    lrf = LrfModel(config)
    out = []
    for i in range(n):
        x = SPEED * PERIOD * i
        ranges = lrf.scan(np.array([x + 0.3, 0.0]), 0.02 * math.sin(i / 20), boxes, circles, rng)
        out.append(LaserScan(stamp=i * PERIOD, angle_min=lrf.angle_min,
                             angle_increment=lrf.angle_increment, ranges=ranges,
                             range_min=lrf.config.range_min, range_max=lrf.config.range_max))
    return out


def run(n: int = 300) -> dict:
    """Median ms per scan of each grid map stage and of the whole update."""
    cfg = GridMapConfig()
    scans = _scans(n, StationConfig().lrf)
    low_scans = _scans(n, StationConfig().low_lrf)
    mapper = GridMapper(cfg)
    mount = (cfg.lrf_mount_x, 0.0)
    low_mount = (cfg.low_lrf_mount_x, 0.0)
    stages = ("validate", "update", "move", "low_update", "blur", "snapshot", "total")
    times = {k: [] for k in stages}
    for i, scan in enumerate(scans):
        psi = 0.02 * math.sin(i / 20)
        t0 = time.perf_counter()
        beams = validate_scan(scan, expected_beams=cfg.expected_beams)
        t1 = time.perf_counter()
        mapper.move(SPEED * PERIOD, 0.0)
        t2 = time.perf_counter()
        obstacles = mapper.update(beams.points + mount, beams.clear_dirs, mount, psi)
        t3 = time.perf_counter()
        low = validate_scan(low_scans[i], expected_beams=cfg.low_expected_beams)
        mapper.update(low.points + low_mount, low.clear_dirs, low_mount, psi, low=True)
        t4 = time.perf_counter()
        mapper.snapshot(scan.stamp, 0.0, psi, obstacles)
        t5 = time.perf_counter()
        blur_map(mapper.occupancy, cfg.nsize)
        t6 = time.perf_counter()
        for k, dt in zip(stages, (t1 - t0, t3 - t2, t2 - t1, t4 - t3, t6 - t5, t5 - t4,
                                  t5 - t0), strict=True):
            times[k].append(dt)
    result = {f"{k}_ms": 1e3 * float(np.median(v)) for k, v in times.items()}
    result.update(calls=n, beams=len(scans[0].ranges), target_total_ms=1.0)
    return result


if __name__ == "__main__":
    print(run())
