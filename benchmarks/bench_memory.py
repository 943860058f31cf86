"""Memory a run's logs add per simulated second, streamed to disk or held (issue 14 §5).

A camera-off autonomous run with the oracles: the traced Python heap between
10 s and 10 + ``sim_seconds`` s, once with the timing trace streamed to a
file (as ``beobot simulate`` runs) and once held in memory. Target: the
streamed run grows by at most a few kB per sim-s (the soak's flat memory).
"""

import gc
import tempfile
import tracemalloc
from pathlib import Path

from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.loaded_world import load_world

SETTLE_S = 10.0


def _growth_kb_per_s(sim_seconds: float, trace_path: Path | None) -> float:
    scenario = load_scenario(None, ["station.camera.enabled=false", "oracles=[road,location]",
                                    "driver=autonomous", "route=ATHL"])
    world = load_world(scenario.world.campus)
    station = MakeStation(scenario, world=world, trace=TimingTrace(trace_path))
    loop = MakeLoop(station, scenario=scenario, world=world)
    try:
        sim = make_simulator(loop, scenario)
        sim.AdvanceTo(SETTLE_S)
        gc.collect()
        tracemalloc.start()
        before = tracemalloc.get_traced_memory()[0]
        sim.AdvanceTo(SETTLE_S + sim_seconds)
        gc.collect()
        grown = tracemalloc.get_traced_memory()[0] - before
        tracemalloc.stop()
    finally:
        loop.station.close()
    return grown / 1024.0 / sim_seconds


def run(sim_seconds: float = 30.0) -> dict:
    """kB per sim-s of heap growth, trace streamed and trace held."""
    with tempfile.TemporaryDirectory() as tmp:
        streamed = _growth_kb_per_s(sim_seconds, Path(tmp) / "trace.csv")
    return {"sim_seconds": sim_seconds, "streamed_kb_per_sim_s": streamed,
            "held_kb_per_sim_s": _growth_kb_per_s(sim_seconds, None)}
