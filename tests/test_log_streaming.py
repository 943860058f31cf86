"""A run's big side logs stream to disk (issue 14 §5): same outputs, bounded memory.

The timing trace appends its settled rows to trace.csv in chunks
(``TimingTrace(path)``), the ground-truth log spools to a temporary file
(``RowSpool``). The streamed file must be the in-memory one byte for byte and
memory must stay flat however long the run.
"""

import dataclasses
import gc
import json
import tracemalloc

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from beobot_drake import timing_trace
from beobot_drake.analysis.trace_io import load_trace
from beobot_drake.apps.simulate_job import SimulateOptions, simulate
from beobot_drake.row_spool import RowSpool
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Latency, Timing
from beobot_drake.timing_trace import TimingTrace, TraceRow


def _replay(trace: TimingTrace, n: int) -> None:
    """Triggers of three modules: one released a few rows later (pending meanwhile, with a
    wait added while pending), one dropped, one whose compute published nothing."""
    for seq in range(n):
        t = seq * 0.01
        trace.trigger(TraceRow("slow", "brain", "out", seq, t, "pending", latency_s=0.03,
                               wall_s=0.001 * seq, inputs={"a": t - 0.1}, sources={"lrf": t}))
        trace.trigger(TraceRow("drop", "brain", "out", seq, t, "dropped"))
        none = TraceRow("none", "station", "x", seq, t, "pending")
        trace.trigger(none)
        none.status = "none"
        trace.discard("none", seq)
        if seq >= 3:
            pending = next(r for r in trace.rows if r.module == "slow" and r.seq == seq - 3)
            pending.wait_s += 0.5 if seq % 7 == 0 else 0.0
            trace.release("slow", seq - 3, t)


@pytest.mark.parametrize("chunk", [1, 5, 64])
def test_a_streamed_trace_is_the_in_memory_file_byte_for_byte(tmp_path, chunk):
    memory, streamed = TimingTrace(), TimingTrace(tmp_path / "streamed.csv", chunk_rows=chunk)
    for trace in (memory, streamed):
        _replay(trace, 200)
    assert len(streamed.rows) < chunk + 4 * 3  # only the rows a pending one holds back
    memory.write_csv(tmp_path / "memory.csv")
    assert streamed.released_count("slow") == len(memory.released("slow")) == 197
    assert streamed.waits() == memory.waits() and memory.waits()["slow"].count > 10
    streamed.write_csv(tmp_path / "streamed.csv")
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "memory.csv").read_bytes()
    streamed.write_csv(tmp_path / "copy.csv")  # another path: the same file
    assert (tmp_path / "copy.csv").read_bytes() == (tmp_path / "memory.csv").read_bytes()


def test_row_spool_gives_back_every_row_bit_for_bit():
    rng = np.random.default_rng(0)
    rows = rng.normal(size=(1000, 6)) * 10.0 ** rng.integers(-300, 300, size=(1000, 6))
    spool = RowSpool(6, chunk_rows=64)
    for r in rows:
        spool.append(tuple(float(v) for v in r))
    assert len(spool) == 1000
    np.testing.assert_array_equal(spool.array(), rows)
    spool.append((1.0,) * 6)  # still appendable after a read
    assert spool.array().shape == (1001, 6)
    with pytest.raises(ValueError, match="a row of 2 values, expected 6"):
        spool.append((1.0, 2.0))
    assert RowSpool(3).array().shape == (0, 3)


class _Null(TimedModule):
    """A 1 kHz module with a release latency: every trigger is a pending trace row."""

    def __init__(self, trace: TimingTrace):
        super().__init__(name="null", subsystem="bench", output_name="out",
                         timing=Timing(period=0.001, latency=Latency(mean=0.0005)),
                         model_value=0.0, trace=trace)

    def compute(self, t, inputs, memory, rng):
        return t, memory


def _growth_bytes(trace: TimingTrace) -> int:
    """Traced heap growth between 0.5 s and 1.5 s of a 1 kHz TimedModule writing ``trace``."""
    b = DiagramBuilder()
    b.AddSystem(_Null(trace))
    sim = Simulator(b.Build())
    sim.AdvanceTo(0.5)
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        sim.AdvanceTo(1.5)
        gc.collect()
        return tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()


def test_a_streamed_trace_keeps_memory_flat(tmp_path):
    held = _growth_bytes(TimingTrace())
    # At most a chunk of rows (about 700 B each) is held, whatever the run's length.
    streamed = _growth_bytes(TimingTrace(tmp_path / "trace.csv", chunk_rows=32))
    assert held > 500_000, held  # 1,000 rows: the trace is what grows
    assert streamed < 40_000, f"{streamed} B over 1 sim s with a streamed trace"


def test_a_run_streams_its_trace_and_its_summary_counts_every_row(tmp_path, monkeypatch):
    monkeypatch.setattr(timing_trace, "CHUNK_ROWS", 50)  # many chunks in a short run
    scenario = load_scenario(None, ["station.camera.enabled=false", "oracles=[road,location]",
                                    "driver=autonomous", "duration=3"])
    summary = simulate(scenario, SimulateOptions(out=str(tmp_path / "run"), progress=False))
    trace = load_trace(tmp_path / "run" / "trace.csv")
    for module in trace.modules():
        seqs = np.sort(trace.seq[trace.module == module])
        np.testing.assert_array_equal(seqs, np.arange(len(seqs)), err_msg=module)
    assert len(trace) > 10 * 50
    released = trace.status == "released"
    assert summary["lrf_scans"] == int(np.sum(released & (trace.module == "lrf"))) > 0
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert on_disk["lrf_scans"] == summary["lrf_scans"]
    assert summary["distance_m"] > 0.5  # the spooled ground truth reached the metrics


def test_waits_are_plain_figures_in_the_summary():
    trace = TimingTrace()
    trace.trigger(TraceRow("m", "brain", "out", 0, 0.0, "dropped", wait_s=0.25))
    assert {k: dataclasses.asdict(w) for k, w in trace.waits().items()} == {
        "m": {"count": 1, "total_s": 0.25, "max_s": 0.25}}
