"""Kidnapped robot: teleport the robot along the route and time the re-localization.

§5.3.1 names slow recovery from a wrong location as a weakness. This runs
the full vision brain on a route, picks the robot up at ``--at`` seconds and
puts it down ``--jump`` metres further along the route (the wheels and the
odometry see nothing), then reports how long and how far it drove until the
§4.1 localization error stayed below ``--tolerance`` for 3 s.

    .venv/bin/python examples/kidnap_recovery.py --route ATHL --at 20 --jump 40
"""

import argparse
import json

import numpy as np

from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.apps.training_job import ensure_artifacts
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.robot import set_start_pose
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.loaded_world import load_world

HOLD_S = 3.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--route", default="ATHL")
    p.add_argument("--at", type=float, default=20.0, help="kidnap time (sim s)")
    p.add_argument("--jump", type=float, default=40.0, help="metres along the route")
    p.add_argument("--tolerance", type=float, default=2.0, help="recovered below this (m)")
    p.add_argument("--max-time", type=float, default=120.0)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    scenario = load_scenario(None, ["driver=autonomous", f"route={args.route}",
                                    f"random_seed={args.seed}"])
    world = load_world(scenario.world.campus)
    station = MakeStation(scenario, world=world)
    loop = MakeLoop(station, scenario=scenario, world=world,
                    artifacts=ensure_artifacts(scenario, world))
    sim = make_simulator(loop, scenario)
    sim.AdvanceTo(args.at)
    st = loop.station_system
    truth = st.GetOutputPort("ground_truth").Eval(st.GetMyContextFromRoot(sim.get_context()))
    s_now = loop.route.project([truth.x, truth.y])[0]
    (x, y), heading = loop.route.point_at(s_now + args.jump)
    plant = loop.station.handles.body.GetParentPlant()
    set_start_pose(plant, plant.GetMyMutableContextFromRoot(sim.get_mutable_context()),
                   float(x), float(y), heading)
    recovered_at = None
    t = args.at
    while t < args.at + args.max_time:
        t += 0.5
        sim.AdvanceTo(t)
        rows = [r for r in loop.brain_log.rows if r[0] > t - HOLD_S]
        gt = loop.station.ground_truth_log.array()
        times = np.array([r[0] for r in rows])
        est = np.array([r[1] for r in rows])
        true_s = loop.route.project(np.c_[np.interp(times, gt[:, 0], gt[:, 1]),
                                          np.interp(times, gt[:, 0], gt[:, 2])])[0]
        err = np.abs(world.topo.graph_distance(loop.route, np.nan_to_num(est), true_s))
        if t - args.at >= HOLD_S and np.all(err < args.tolerance):
            recovered_at = t - HOLD_S
            break
    gt = loop.station.ground_truth_log.array()
    after = gt[gt[:, 0] >= args.at]
    upto = after[after[:, 0] <= (recovered_at if recovered_at else t)]
    steps = np.linalg.norm(np.diff(upto[:, 1:3], axis=0), axis=1)
    driven = float(steps[steps < 1.0].sum())  # the teleport itself is not driving
    print(json.dumps({"route": args.route, "kidnap_at_s": args.at, "jump_m": args.jump,
                      "recovered": recovered_at is not None,
                      "recovery_time_s": None if recovered_at is None
                      else round(recovered_at - args.at, 2),
                      "recovery_distance_m": round(driven, 2),
                      "tolerance_m": args.tolerance}))


if __name__ == "__main__":
    main()
