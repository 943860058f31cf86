"""Use 2, analyze timing: what if the LRF ran slower or faster?

Sweeps the LRF rate and reports the LRF -> motor command latency and the data
age the driver sees, from each run's timing trace (camera off for speed).

    .venv/bin/python examples/timing_whatif.py --rates 10 20 40
"""

import argparse

import numpy as np

from beobot_drake.apps.simulate_job import run_loop
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.loaded_world import load_world


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rates", type=float, nargs="+", default=[10.0, 20.0, 40.0])
    p.add_argument("--seconds", type=float, default=10.0)
    args = p.parse_args()
    print(f"{'LRF Hz':>7} {'commands':>9} {'LRF->motor median ms':>21} {'p95 ms':>7} {'RTF':>6}")
    for hz in args.rates:
        scenario = load_scenario(None, [
            f"duration={args.seconds}", "station.camera.enabled=false",
            f"station.lrf.timing.period={1.0 / hz}", "crowd=high"])
        world = load_world(scenario.world.campus)
        loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
        facts = run_loop(loop, scenario, progress=False)
        rows = [r for r in loop.trace.released("manual_driver") if "laser_scan" in r.sources]
        lat = 1e3 * np.array([r.release_t - r.sources["laser_scan"] for r in rows])
        print(f"{hz:7.1f} {len(rows):9d} {np.median(lat):21.2f} {np.percentile(lat, 95):7.2f} "
              f"{facts['rtf']:6.1f}")


if __name__ == "__main__":
    main()
