"""Use 1, simulate: build the closed loop from Python and drive part of a route.

    .venv/bin/python examples/simulate_route.py --route LIBR --seconds 30
"""

import argparse

from beobot_drake.apps.simulate_job import run_loop
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.loaded_world import load_world


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--route", default="LIBR")
    p.add_argument("--crowd", default="high")
    p.add_argument("--seconds", type=float, default=30.0)
    args = p.parse_args()
    # The station and the manual driver alone; `beobot simulate --driver manual`
    # also localizes beside the driver (manual_driver.localize).
    scenario = load_scenario(None, [f"route={args.route}", f"crowd={args.crowd}",
                                    f"duration={args.seconds}", "manual_driver.localize=false"])
    world = load_world(scenario.world.campus)
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    facts = run_loop(loop, scenario, progress=True)
    log = loop.station.ground_truth_log.array()
    s_end = loop.route.project(log[-1, 1:3])[0]
    print(f"{args.route}: {s_end:.1f} of {loop.route.length:.1f} m in {facts['sim_time_s']:.0f} s "
          f"sim ({facts['rtf']:.2f}x real time); "
          f"{loop.station.collision_log.count(robot_at_fault=True)} collisions")


if __name__ == "__main__":
    main()
