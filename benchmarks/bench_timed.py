"""TimedModule overhead per event (DESIGN.md "Speed": Python event overhead)."""

import time

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Latency, Timing
from beobot_drake.timing_trace import TimingTrace


class _Null(TimedModule):
    def __init__(self, latency: float, trace: TimingTrace | None):
        super().__init__(name=f"null_{latency}", subsystem="bench", output_name="out",
                         timing=Timing(period=0.001, latency=Latency(mean=latency)),
                         model_value=0.0, trace=trace)

    def compute(self, t, inputs, memory, rng):
        return t, memory


def _per_event_us(latency: float, traced: bool, sim_seconds: float = 5.0) -> float:
    b = DiagramBuilder()
    b.AddSystem(_Null(latency, TimingTrace() if traced else None))
    sim = Simulator(b.Build())
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(sim_seconds)
    wall = time.perf_counter() - start
    events = sim_seconds / 0.001 * (1 if latency == 0 else 2)  # trigger (+ release)
    return wall / events * 1e6


def run() -> dict:
    """Microseconds per TimedModule event, with and without the trace."""
    return {
        "timed_us_per_event_zero_latency": _per_event_us(0.0, traced=False),
        "timed_us_per_event_zero_latency_traced": _per_event_us(0.0, traced=True),
        "timed_us_per_event_with_release_traced": _per_event_us(0.0005, traced=True),
    }


if __name__ == "__main__":
    print(run())
