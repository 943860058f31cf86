"""Campus world query speed: the footprint index (LRF and collisions) and the topological
map (localization and evaluation).

Both are called every step: the LRF queries the footprint index for what lies
within its 30 m range at the scan plane (20 Hz), and MCL and the §4.1
evaluation project onto the route, look points up and take graph distances
(30 Hz). Targets (formerly wall-clock assertions in tests/test_campus.py and
tests/test_topological_map.py): at most 0.3 ms per footprint query and 1 ms
per set of route queries (project + point_at + graph_distance).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from beobot_drake.world.loaded_world import load_world

TARGET_FOOTPRINT_QUERY_MS = 0.3
TARGET_ROUTE_QUERIES_MS = 1.0
LRF_Z = 0.60  # the scan plane's height (m)
LRF_RANGE_M = 30.0


def _median_ms(fn: Callable[[int], object], n: int) -> float:
    times = []
    for i in range(n):
        start = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def run(n: int = 2000) -> dict:
    world = load_world("models/campus/campus.yaml")
    libr = world.route("LIBR")
    # Along LIBR's centre, where the robot drives: what the LRF sees.
    pts, _ = libr.point_at(np.linspace(0.0, libr.length, n))
    footprint_ms = _median_ms(
        lambda i: world.footprints.query(pts[i, 0], pts[i, 1], LRF_RANGE_M, LRF_Z), n)
    prof = world.route("PROF")
    s = np.linspace(10.0, prof.length - 50.0, n)
    xy, _ = prof.point_at(s)

    def route_queries(i: int) -> None:
        prof.project(xy[i])
        prof.point_at(s[i])
        world.topo.graph_distance(prof, s[i], s[i] + 40.0)

    route_ms = _median_ms(route_queries, n)
    return {"footprint_query_ms": footprint_ms,
            "footprint_query_target_ms": TARGET_FOOTPRINT_QUERY_MS,
            "route_queries_ms": route_ms,
            "route_queries_target_ms": TARGET_ROUTE_QUERIES_MS}


if __name__ == "__main__":
    print(run())
