"""``make bench``: run every benchmark and write one JSON file.

Speed goals are checked here, not in tests (README "Standards").
"""

import argparse
import json
import os
import platform
import time
from pathlib import Path

from benchmarks import (
    bench_autonomous,
    bench_features,
    bench_grid_map,
    bench_landmarks,
    bench_localization,
    bench_low_sensing,
    bench_memory,
    bench_planner,
    bench_real_road,
    bench_replay,
    bench_road,
    bench_sensors,
    bench_station,
    bench_timed,
    bench_world,
)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="out/bench.json")
    p.add_argument("--sim-seconds", type=float, default=60.0)
    args = p.parse_args()
    results = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                           "platform": platform.platform()},
               "date": time.strftime("%Y-%m-%dT%H:%M:%S")}
    for name, fn in (("timed", bench_timed.run), ("sensors", bench_sensors.run),
                     ("low_sensing", bench_low_sensing.run),
                     ("station", lambda: bench_station.run(args.sim_seconds)),
                     ("grid_map", bench_grid_map.run), ("planner", bench_planner.run),
                     ("road", bench_road.run), ("real_road", bench_real_road.run),
                     ("features", bench_features.run),
                     ("landmarks", bench_landmarks.run),
                     ("localization", bench_localization.run),
                     ("world", bench_world.run), ("replay", bench_replay.run),
                     ("memory", lambda: bench_memory.run(min(args.sim_seconds, 30.0))),
                     ("autonomous", lambda: bench_autonomous.run(args.sim_seconds))):
        print(f"bench {name} ...", flush=True)
        results[name] = fn()
        print(json.dumps(results[name], indent=2), flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
