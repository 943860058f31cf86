"""``beobot soak``: full-route laps cycling LIBR, PROF, ATHL until a distance (issue 14 §5).

The paper drove its three routes for 10.11 km in all; ``--distance 10000``
does the same in one process, one full-route run (``simulate``) per lap, each
into ``OUT/lap_NNN_ROUTE/``. Laps are planned by route length until the sum
reaches the distance. Each lap reports whether it finished, its distance,
at-fault collisions, an error if it raised (the soak goes on with the next
lap) and the process's resident memory after it, so a leak shows as RSS that
climbs lap after lap. ``--crowd-factor F`` is the crowd stress: every lap in
the high crowd at F times its route's Table I density (the body pool scaled
to match). ``OUT/soak.json`` holds every lap and the totals; the exit code is
1 unless every lap finished without an error or an at-fault collision. The report is
written after every lap, so a soak cut short keeps the laps it ran.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

from beobot_drake.apps.simulate_job import SimulateOptions, simulate
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.termination import Terminated
from beobot_drake.world.crowd import table1_density
from beobot_drake.world.loaded_world import load_world
from beobot_drake.world.world_config import ROUTES, CrowdConfig


@dataclass
class Lap:
    """One full-route run of a soak."""

    lap: int
    route: str
    route_length_m: float
    finished: bool = False
    stop_reason: str = ""
    distance_m: float = 0.0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    collisions: int = 0
    error: str = ""
    rss_mb: float = 0.0


def rss_mb() -> float:
    """This process's resident memory now (MB), from /proc/self/status."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("/proc/self/status has no VmRSS line")


def plan_laps(distance_m: float, lengths: dict[str, float]) -> list[tuple[str, float]]:
    """(route, length) laps cycling ``ROUTES`` until their lengths sum to ``distance_m``."""
    if not (distance_m > 0 and math.isfinite(distance_m)):
        raise ValueError(f"--distance {distance_m!r}: must be a finite number of metres > 0")
    laps: list[tuple[str, float]] = []
    total = 0.0
    while total < distance_m:
        route = ROUTES[len(laps) % len(ROUTES)]
        laps.append((route, lengths[route]))
        total += lengths[route]
    return laps


def crowd_overlays(route: str, factor: float) -> list[str]:
    """The high crowd at ``factor`` x ``route``'s Table I density, the pool scaled with it."""
    if not (factor > 0 and math.isfinite(factor)):
        raise ValueError(f"--crowd-factor {factor!r}: must be a finite number > 0")
    pool = math.ceil(CrowdConfig().pool_size * max(1.0, factor))
    return ["crowd=high", f"crowd_model.density_per_m={factor * table1_density(route, 'high')!r}",
            f"crowd_model.pool_size={pool}"]


def _run_lap(lap: Lap, scenario_file: str | None, overlays: list[str], out: Path,
             progress: bool) -> None:
    start = time.perf_counter()
    try:
        scenario = load_scenario(scenario_file, overlays)
        s = simulate(scenario, SimulateOptions(out=str(out), progress=progress))
        lap.finished, lap.stop_reason = s["finished"], s["stop_reason"]
        lap.distance_m, lap.sim_time_s = s["distance_m"], s["sim_time_s"]
        lap.collisions = s["collisions"]
    except Terminated:
        raise  # SIGTERM ends the soak, not the lap
    except Exception as err:  # noqa: BLE001 - a soak records a lap's error and goes on
        lap.error = f"{type(err).__name__}: {err}"
        (out.parent / f"{out.name}.error.txt").write_text(traceback.format_exc())
    lap.wall_time_s = time.perf_counter() - start
    gc.collect()
    lap.rss_mb = rss_mb()


def soak(distance_m: float, out: str | Path, *, overlays: list[str] | None = None,
         scenario_file: str | None = None, crowd_factor: float | None = None,
         progress: bool = False) -> dict:
    """Run the laps of ``distance_m`` into ``out``; write and return ``soak.json``'s report."""
    out = Path(out)
    overlays = list(overlays or [])
    base = load_scenario(scenario_file, overlays)
    world = load_world(base.world.campus)
    laps = plan_laps(distance_m, {r: world.route(r).length for r in ROUTES})
    out.mkdir(parents=True, exist_ok=True)
    rss0 = rss_mb()
    done: list[Lap] = []
    for i, (route, length) in enumerate(laps, start=1):
        crowd = crowd_overlays(route, crowd_factor) if crowd_factor is not None else []
        lap = Lap(i, route, length)
        _run_lap(lap, scenario_file, [*overlays, f"route={route}", "duration=0", *crowd],
                 out / f"lap_{i:03d}_{route}", progress)
        done.append(lap)
        print(f"soak lap {i}/{len(laps)} {route}: "
              + (f"error {lap.error}" if lap.error else
                 f"{'finished' if lap.finished else lap.stop_reason}, {lap.distance_m:.1f} m "
                 f"in {lap.sim_time_s:.0f} s sim, {lap.collisions} at-fault collisions")
              + f"; RSS {lap.rss_mb:.0f} MB", flush=True)
        report = _report(done, distance_m, rss0, crowd_factor)  # written after every lap
        (out / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


def _report(laps: list[Lap], distance_m: float, rss0: float,
            crowd_factor: float | None) -> dict:
    rss = [lap.rss_mb for lap in laps]
    return {
        "distance_goal_m": distance_m, "crowd_factor": crowd_factor,
        "laps": [asdict(lap) for lap in laps],
        "laps_finished": sum(lap.finished for lap in laps), "laps_total": len(laps),
        "errors": sum(bool(lap.error) for lap in laps),
        "collisions": sum(lap.collisions for lap in laps),
        "distance_m": sum(lap.distance_m for lap in laps),
        "sim_time_s": sum(lap.sim_time_s for lap in laps),
        "wall_time_s": sum(lap.wall_time_s for lap in laps),
        "rss_before_mb": rss0, "rss_first_lap_mb": rss[0], "rss_last_lap_mb": rss[-1],
        # After the first lap (imports, caches, the world): what each further lap adds.
        "rss_growth_mb_per_lap": ((rss[-1] - rss[0]) / (len(rss) - 1)
                                  if len(rss) > 1 else 0.0),
        "ok": all(lap.finished and not lap.error and lap.collisions == 0 for lap in laps),
    }


def soak_main(args: argparse.Namespace) -> int:
    """``beobot soak``: 0 if every lap finished with no error and no at-fault collision."""
    report = soak(args.distance, args.out, overlays=args.overlays, scenario_file=args.scenario,
                  crowd_factor=args.crowd_factor, progress=not args.no_progress)
    print(f"soak: {report['laps_finished']}/{report['laps_total']} laps finished, "
          f"{report['errors']} errors, {report['collisions']} at-fault collisions, "
          f"{report['distance_m']:.0f} m in {report['sim_time_s']:.0f} s sim; RSS "
          f"{report['rss_first_lap_mb']:.0f} -> {report['rss_last_lap_mb']:.0f} MB "
          f"({report['rss_growth_mb_per_lap']:+.1f} MB per lap); {args.out}/soak.json")
    return 0 if report["ok"] else 1
