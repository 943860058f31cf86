"""The whole system's speed: station + autonomous brain with vision, closed loop.

The paper ran its system on 16 cores; the goals here (issue 13) are RTF >= 2
on 2 cores and <= 0.6 CPU-s per sim-s. Runs ATHL with the rendered camera,
road recognition, vision localization and local navigation, inline and
parallel in the same bench run (``benchmarks/loop_cost.py``): RTF, CPU-s per
sim-s with its breakdown, the waits, the peak RSS, and each module's median
compute against its declared latency (Figs. 5, 10, 12, 14).
"""

from benchmarks.loop_cost import compare


def run(sim_seconds: float = 60.0, route: str = "ATHL") -> dict:
    return compare(["driver=autonomous", f"route={route}", f"duration={sim_seconds}"])
