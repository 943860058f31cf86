"""Station + manual driver real-time factor, camera and LRF on (issue 2 "Speed").

Target: RTF >= 3 on the 2-core machine, leaving room for the brain.
"""

import time

from beobot_drake.config import load_scenario
from beobot_drake.diagrams.closed_loop import BuildClosedLoop
from beobot_drake.simulate_job import run_loop
from beobot_drake.world.loaded_world import load_world


def run(sim_seconds: float = 60.0, route: str = "ATHL", crowd: str = "high") -> dict:
    """RTF of a closed-loop run and per-module wall cost from its trace."""
    # The station and the manual driver alone (no localization beside it).
    scenario = load_scenario(None, [f"route={route}", f"crowd={crowd}",
                                    f"duration={sim_seconds}", "manual_driver.localize=false"])
    start = time.perf_counter()
    loop = BuildClosedLoop(scenario, load_world(scenario.world.campus))
    build = time.perf_counter() - start
    facts = run_loop(loop, scenario, progress=False)

    def ms(module: str) -> float:
        rows = loop.trace.released(module)
        return 1e3 * sum(r.wall_s for r in rows) / max(len(rows), 1)

    return {
        "station_rtf": facts["rtf"],
        "station_sim_s": facts["sim_time_s"],
        "station_wall_s": facts["wall_time_s"],
        "station_build_s": build,
        "station_route": route,
        "station_crowd": crowd,
        "camera_module_ms_per_frame": ms("camera"),
        "lrf_module_ms_per_scan": ms("lrf"),
        "imu_module_ms": ms("imu"),
        "driver_module_ms": ms("manual_driver"),
    }


if __name__ == "__main__":
    print(run())
