"""TimedModule semantics (DESIGN.md "Timing model") and the static schedule."""

from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.schedule import ModuleTiming, ScheduleError, build_schedule, format_schedule
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Latency, Timing
from beobot_drake.timing_trace import TimingTrace


@dataclass(frozen=True)
class Tick:
    stamp: float
    n: int


class Source(TimedModule):
    """Publishes its trigger time as the acquisition stamp."""

    def __init__(self, **kw):
        super().__init__(subsystem="station", output_name="out", stamped_output=False, **kw)

    def initial_memory(self):
        return 0

    def compute(self, t, inputs, memory, rng):
        return Tick(t, memory + 1), memory + 1


class Follower(TimedModule):
    """Reads an upstream value and republishes its counter."""

    def __init__(self, **kw):
        super().__init__(subsystem="test", output_name="out", **kw)
        self.DeclareTimedAbstractInput("upstream")

    def compute(self, t, inputs, memory, rng):
        up = inputs["upstream"]
        return (None if up is None else up.n), memory


def _run(systems_and_links, t_end):
    b = DiagramBuilder()
    added = [b.AddSystem(s) for s in systems_and_links[0]]
    for src, dst, port in systems_and_links[1]:
        b.Connect(added[src].get_output_port(0), added[dst].GetInputPort(port))
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(t_end)
    return d, sim


def _timing(period, latency=0.0, policy="skip", offset=0.0, kind="fixed", max_in_flight=1,
            std=0.0):
    return Timing(period=period, offset=offset,
                  latency=Latency(kind=kind, mean=latency, std=std),
                  busy_policy=policy, max_in_flight=max_in_flight)


def test_release_exactly_at_trigger_plus_latency():
    trace = TimingTrace()
    src = Source(name="src", timing=_timing(0.1, latency=0.037, offset=0.02), trace=trace)
    b = DiagramBuilder()
    b.AddSystem(src)
    d = b.Build()
    sim = Simulator(d)
    ctx = src.GetMyContextFromRoot(sim.get_mutable_context())
    port = src.get_output_port(0)
    release = 0.02 + 0.1 * 3 + 0.037  # the fourth trigger's release
    sim.AdvanceTo(release - 2e-9)
    assert port.Eval(ctx).n == 3
    sim.AdvanceTo(release + 2e-9)
    out = port.Eval(ctx)
    assert out.n == 4
    assert abs(out.stamp - (0.02 + 0.3)) < 1e-12
    rel = trace.released("src")
    assert all(abs(r.release_t - r.trigger_t - 0.037) < 1e-9 for r in rel)


def test_release_without_an_event_shows_the_same_values_to_discrete_consumers():
    """``release_event=False``: the output is computed from the queue and the time.

    An event exactly at the release time still reads the old value (as with an
    update event there), the first one after it the new value, and the trace
    records release = trigger + latency.
    """
    trace = TimingTrace()
    src = Source(name="src", timing=_timing(0.1, latency=0.05), trace=trace,
                 release_event=False)
    at = Follower(name="at", timing=_timing(0.1, offset=0.05), trace=trace)
    after = Follower(name="after", timing=_timing(0.1, offset=0.051), trace=trace)
    _run(([src, at, after], [(0, 1, "upstream"), (0, 2, "upstream")]), 1.0)
    assert all(abs(r.release_t - r.trigger_t - 0.05) < 1e-9 for r in trace.released("src"))
    seen_at = [r.inputs.get("upstream") for r in trace.rows if r.module == "at"]
    seen_after = [r.inputs.get("upstream") for r in trace.rows if r.module == "after"]
    # At 0.15 s "at" still reads the frame triggered at 0.0; "after", at 0.151, the one at 0.1.
    assert seen_at[1] == pytest.approx(0.0) and seen_after[1] == pytest.approx(0.1)


def test_variable_latency_released_on_tick_at_sampled_time():
    trace = TimingTrace()
    src = Source(name="src", timing=_timing(0.05, latency=0.02, kind="normal", std=0.005),
                 trace=trace, seed=3)
    _run(([src], []), 2.0)
    rel = trace.released("src")
    assert len(rel) > 30
    lat = np.array([r.release_t - r.trigger_t for r in rel])
    assert np.allclose(lat, [r.latency_s for r in rel], atol=1e-9)
    assert lat.std() > 1e-3  # the sampled latency really varies
    ticks = np.array([r.release_t for r in rel]) / 0.001
    assert np.allclose(ticks, np.round(ticks), atol=1e-6)


def test_skip_drops_triggers_while_busy():
    trace = TimingTrace()
    slow = Source(name="landmarks", timing=_timing(1 / 30, latency=3.0), trace=trace)
    _run(([slow], []), 10.0)
    rel = trace.released("landmarks")
    trig = [r.trigger_t for r in rel]
    assert np.allclose(trig, [0.0, 3.0, 6.0], atol=1e-9)
    assert np.allclose([r.release_t for r in rel], [3.0, 6.0, 9.0], atol=1e-9)
    dropped = [r for r in trace.rows if r.status == "dropped"]
    pending = [r for r in trace.rows if r.status == "pending"]
    assert [r.trigger_t for r in pending] == pytest.approx([9.0])  # releases at 12 s
    assert len(trace.rows) == 300  # 30 Hz for 10 s
    assert len(dropped) == 300 - 4


def test_pipeline_keeps_every_result_in_order():
    trace = TimingTrace()
    src = Source(name="src", timing=_timing(0.1), trace=trace)
    pipe = Follower(name="pipe", timing=_timing(0.1, latency=0.25, policy="pipeline",
                                                 offset=0.001, max_in_flight=3), trace=trace)
    seen = []

    class Probe(TimedModule):
        def __init__(self):
            super().__init__(name="probe", timing=_timing(0.01, offset=0.0005),
                             subsystem="test", output_name="out")
            self.DeclareTimedAbstractInput("x")

        def compute(self, t, inputs, memory, rng):
            if inputs["x"] is not None and (not seen or seen[-1] != inputs["x"]):
                seen.append(inputs["x"])
            return None, memory

    _run(([src, pipe, Probe()], [(0, 1, "upstream"), (1, 2, "x")]), 3.0)
    rel = trace.released("pipe")
    triggers = [r.trigger_t for r in trace.rows if r.module == "pipe"]
    assert len(rel) == sum(t + 0.25 < 3.0 for t in triggers)
    assert all(r.status != "dropped" for r in trace.rows if r.module == "pipe")
    assert np.allclose([r.release_t - r.trigger_t for r in rel], 0.25, atol=1e-9)
    assert seen == list(range(1, len(seen) + 1))
    assert len(seen) == len(rel)


def test_pipeline_rejected_when_queue_too_short():
    with pytest.raises(ScheduleError, match="max_in_flight >= 3"):
        build_schedule([ModuleTiming("p", _timing(0.1, latency=0.25, policy="pipeline"),
                                     "test", "out")])


def test_after_chain_offsets_and_fresh_data():
    a = Timing(period=0.05, offset=0.01, latency=Latency(mean=0.003))
    b_ = Timing(after="a", latency=Latency(mean=0.040), transport_delay=0.001)
    c = Timing(after="b", latency=Latency(mean=0.0), transport_delay=0.002)
    entries = build_schedule([ModuleTiming("c", c, "s", "o"), ModuleTiming("a", a, "s", "o"),
                              ModuleTiming("b", b_, "s", "o")])
    by = {e.name: e for e in entries}
    assert by["b"].period == pytest.approx(0.05)
    assert by["b"].offset == pytest.approx(0.01 + 0.003 + 0.001)
    assert by["c"].offset == pytest.approx(0.014 + 0.040 + 0.002)
    assert by["c"].trigger == "after:b"
    table = format_schedule(entries)
    assert "after:b" in table and "40.0 ms" in table

    trace = TimingTrace()
    src = Source(name="a", timing=by["a"].resolved_timing(a), trace=trace)
    fol = Follower(name="b", timing=by["b"].resolved_timing(b_), trace=trace)
    _run(([src, fol], [(0, 1, "upstream")]), 1.0)
    rows = [r for r in trace.rows if r.module == "b" and r.status == "released"]
    # Each follower trigger reads the upstream value released one hop earlier.
    for r in rows:
        assert r.inputs["upstream"] == pytest.approx(r.trigger_t - 0.004, abs=1e-9)
        assert r.sources == {"upstream": pytest.approx(r.trigger_t - 0.004, abs=1e-9)}


def test_validator_rejects_cycle():
    x = Timing(after="y")
    y = Timing(after="z")
    z = Timing(after="x")
    with pytest.raises(ScheduleError, match=r"cycle: x -> y -> z -> x"):
        build_schedule([ModuleTiming(n, t, "s", "o") for n, t in (("x", x), ("y", y),
                                                                   ("z", z))])


def test_validator_rejects_period_mismatch_and_unknown_upstream():
    up = Timing(period=0.05)
    down = Timing(period=0.1, after="up")
    with pytest.raises(ScheduleError, match=r"period 0.1 s does not match the period 0.05 s"):
        build_schedule([ModuleTiming("up", up, "s", "o"), ModuleTiming("down", down, "s", "o")])
    with pytest.raises(ScheduleError, match="no such module"):
        build_schedule([ModuleTiming("down", Timing(after="ghost"), "s", "o")])


def test_same_seed_same_noise():
    def latencies(seed):
        trace = TimingTrace()
        _run(([Source(name="s", timing=_timing(0.05, 0.02, kind="normal", std=0.005),
                      trace=trace, seed=seed)], []), 1.0)
        return [r.latency_s for r in trace.rows if r.status != "dropped"]

    assert latencies(1) == latencies(1)
    assert latencies(1) != latencies(2)
