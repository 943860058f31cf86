"""Station + manual driver, camera and LRF on, no localization beside it (issue 13).

Targets: RTF >= 3 and <= 0.33 CPU-s per sim-s on the 2-core machine, leaving
room for the brain. Inline against parallel in the same bench run.
"""

from benchmarks.loop_cost import compare


def run(sim_seconds: float = 60.0, route: str = "ATHL", crowd: str = "high") -> dict:
    return compare([f"route={route}", f"crowd={crowd}", f"duration={sim_seconds}",
                    "manual_driver.localize=false"])
