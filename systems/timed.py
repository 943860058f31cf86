"""TimedModule: a LeafSystem that runs on a declared trigger with a latency.

DESIGN.md "Timing model". At trigger time t the module reads its inputs,
computes, and queues ``(t + latency, value)``; the value appears on its output
at the release time, stamped with the acquisition time of the source data it
came from. This is what makes the paper's multi-rate timelines (Figs. 5, 10,
12, 14; e.g. landmark matching at 0.33 Hz with a 3 s latency, §3.1) run in one
simulator.

Busy policies: ``skip`` drops a trigger while a result is still in flight;
``pipeline`` keeps up to ``max_in_flight`` results in flight and releases them
in trigger order (FIFO). Fixed latencies are released at ``offset + latency``;
variable ones (``normal``, ``measured``) are quantized up to ``release_tick``
and released at that time. A zero latency publishes inside the trigger
handler.

How a release reaches the output port:

- by an update event at the release time (fixed latencies with
  ``release_event=True``, the default): needed when a continuous-time system
  reads the output (the motor command into the plant), since the event ends
  an integration step exactly there;
- without an event (variable latencies, and fixed ones with
  ``release_event=False``): the output port is computed from the in-flight
  queue and the time, and shows an entry from the first instant after its
  release time; an event exactly at the release time still sees the old
  value, as it would with an update event there. Discrete consumers (every
  TimedModule) see the same values either way. Every event time stops the
  integrator and copies the diagram's abstract state (~0.2 ms here); a 1 kHz
  release tick would cost more than all the modules together.

Lineage: a module of subsystem ``station`` is a data source, so its output's
lineage is ``{output_name: trigger time}``; any other module's output inherits
the newest acquisition time per source from its inputs.

All handlers of one dispatch share one ``state`` (pydrake semantics), so they
read and write ``state``, never the context's state.

State lives in the Context (DESIGN.md "Parallel execution"): ``compute(t,
inputs, memory, rng) -> (value, memory)`` is a function of its arguments, the
memory is abstract state, and ``rng`` is the trigger's generator derived from
(seed, module name, trigger seq). So the compute may run on another core: with
a ``ComputePool`` attached (``attach_pool``), a module whose declared latency
is at least the pool's ``min_latency`` submits its compute at the trigger and
collects the result at the release (or at the next trigger, whose busy check
and memory need it). If the result is not ready the simulator waits, in wall
time only; the trace records the wait (``wait_s``). Inputs are read on the
simulator's thread at the trigger, so what the compute sees, and therefore
the run, is the same inline and in parallel.
"""

import copy
import math
import time
import zlib
from concurrent.futures import Future

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.systems.framework import EventStatus, InputPort, LeafSystem

from beobot_drake.messages import Immutable, Stamped, merge_sources
from beobot_drake.systems.compute_pool import ComputePool
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace, TraceRow

_EPS = 1e-9


def _due(release_t: float, t: float) -> bool:
    return release_t <= t + _EPS * max(1.0, abs(t))


def _released_before(release_t: float, t: float) -> bool:
    """Released strictly before ``t``: what an event at ``t`` sees (pre-update state)."""
    return release_t < t - _EPS * max(1.0, abs(t))


class _Pending:
    """A compute in flight on a pool worker; ``settle`` waits for it once and keeps the result.

    Shared, never copied, by Drake's deep copies of the state that holds it:
    every copy must see the one result.
    """

    __slots__ = ("_future", "_row", "_finish", "_settled", "value", "memory")

    def __init__(self, future: Future, row: TraceRow, finish) -> None:
        self._future, self._row, self._finish = future, row, finish
        self._settled = False
        self.value: object = None
        self.memory: object = None

    def settle(self) -> "_Pending":
        if not self._settled:
            if not self._future.done():  # the simulator waits: wall time only
                start = time.perf_counter()
                self._future.exception()
                self._row.wait_s += time.perf_counter() - start
            value, memory, wall, cpu = self._future.result()  # re-raises the compute's error
            self._row.wall_s += wall
            self._row.cpu_s += cpu
            self._settled = True
            self.memory = memory
            self.value = self._finish(value, self._row)
        return self

    def __copy__(self) -> "_Pending":
        return self

    def __deepcopy__(self, memo: dict) -> "_Pending":
        return self


def _settled(value: object) -> object:
    return value.settle().value if isinstance(value, _Pending) else value


def _settled_entries(entries: tuple) -> tuple:
    """``entries`` with every pending compute settled and the None results dropped."""
    if not any(isinstance(e[2], _Pending) for e in entries):
        return entries  # the inline case: nothing in flight to wait for
    out = tuple((r, s, _settled(v)) for r, s, v in entries)
    return tuple(e for e in out if e[2] is not None)


class _Queue:
    """The in-flight state: next trigger seq and entries ``(release_t, seq, output value)``.

    Drake deep-copies every abstract state of the diagram at each
    unrestricted-update time (DESIGN.md "Speed"); a plain nested tuple costs
    ~13 us per copy through ``copy.deepcopy``'s recursion. The queue is never
    mutated (each event stores a new one), so a copy shares it unless an entry
    holds a value that is not ``Immutable``. An entry's value may be a
    ``_Pending`` compute, which settles to None (nothing to release) or a value.
    """

    __slots__ = ("seq", "entries", "_shared")

    def __init__(self, seq: int, entries: tuple = ()) -> None:
        self.seq = seq
        self.entries = entries
        self._shared = all(isinstance(e[2], Immutable | _Pending) for e in entries)

    def __deepcopy__(self, memo: dict) -> "_Queue":
        if self._shared:
            return self
        return _Queue(self.seq, copy.deepcopy(self.entries, memo))



class TimedModule(LeafSystem):
    """Base class; subclasses declare inputs and implement ``compute``.

    ``NAME``, ``SUBSYSTEM`` and ``OUTPUT``: the module's schedule name, its
    subsystem (for the timeline charts) and its output port. A subclass
    declares them once, as class attributes, and the schedule reads them from
    the class before any module is built (``diagrams/module_registry.py``);
    the constructor's ``name``, ``subsystem`` and ``output_name`` override them.

    ``USES_RNG``: the subclass draws from the ``rng`` argument of ``compute``
    (otherwise it receives None, and no generator is made).

    .. pydrake_system::

        name: TimedModule
        input_ports:
        - (declared by the subclass)
        output_ports:
        - <output_name>
    """

    NAME = ""
    SUBSYSTEM = ""
    OUTPUT = ""
    USES_RNG = False

    def __init__(self, *, timing: Timing, name: str = "", subsystem: str = "",
                 output_name: str = "", model_value: object = None,
                 stamped_output: bool = True, trace: TimingTrace | None = None, seed: int = 0,
                 release_event: bool = True) -> None:
        super().__init__()
        name, subsystem = name or self.NAME, subsystem or self.SUBSYSTEM
        output_name = output_name or self.OUTPUT
        if not (name and subsystem and output_name):
            raise ValueError(f"{type(self).__name__}: a TimedModule needs a name, a subsystem "
                             "and an output (class NAME, SUBSYSTEM, OUTPUT or arguments)")
        if not timing.period > 0:
            raise ValueError(f"TimedModule {name!r}: period {timing.period!r} must be > 0 "
                             "(resolve `after:` with beobot_drake.schedule first)")
        self.set_name(name)
        self.timing = timing
        self.subsystem = subsystem
        self.output_name = output_name
        self._stamped = stamped_output
        self._trace = trace
        self._seed = (int(seed), zlib.crc32(name.encode()))
        self._inputs: list[tuple[str, InputPort]] = []
        self._pool: ComputePool | None = None
        # Overrun faults (issue 14): (start, end, latency factor) windows of trigger times.
        self._overruns: tuple[tuple[float, float, float], ...] = ()

        initial = Stamped(model_value, math.nan) if stamped_output else model_value
        self._out = self.DeclareAbstractState(Value[object](initial))
        # (next seq, in-flight entries): entry = (release_t, seq, output value).
        self._queue = self.DeclareAbstractState(Value[object](_Queue(0)))
        self._mem = self.DeclareAbstractState(Value[object](self.initial_memory()))

        lat = timing.latency
        self._fixed = lat.kind == "fixed"
        self._needs_rng = self.USES_RNG or lat.kind == "normal"
        self._release_event = self._fixed and release_event
        if self._release_event or (self._fixed and lat.mean == 0):
            self.DeclareStateOutputPort(output_name, self._out)
        else:
            self.DeclareAbstractOutputPort(
                output_name, lambda: Value[object](initial), self._calc_released,
                prerequisites_of_calc={self.abstract_state_ticket(self._out),
                                       self.abstract_state_ticket(self._queue),
                                       self.time_ticket()})
        # Declared before the trigger so a coincident release frees the module first.
        if self._release_event and lat.mean > 0:
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                timing.period, timing.offset + lat.mean, self._on_release)
        self.DeclarePeriodicUnrestrictedUpdateEvent(timing.period, timing.offset,
                                                    self._on_trigger)

    # ---- subclass API -------------------------------------------------------
    def DeclareTimedAbstractInput(self, name: str, model_value: object = None) -> InputPort:
        """An abstract input read at trigger time; ``model_value`` may be an AbstractValue."""
        model = model_value if isinstance(model_value, AbstractValue) else Value[object](
            model_value)
        port = self.DeclareAbstractInputPort(name, model)
        self._inputs.append((name, port))
        return port

    def DeclareTimedVectorInput(self, name: str, size: int) -> InputPort:
        """A vector input read at trigger time (passed to ``compute`` as an ndarray)."""
        port = self.DeclareVectorInputPort(name, size)
        self._inputs.append((name, port))
        return port

    def DeclareMemoryOutputPort(self, name: str, view, model_value: object = None) -> None:
        """An output ``view(memory)`` of the module's memory (e.g. MCL's particles).

        It shows the memory of the last trigger, as an inline compute leaves it;
        a compute in flight is waited for.
        """
        def calc(context, output) -> None:
            output.set_value(view(self.memory_in(context)))

        self.DeclareAbstractOutputPort(
            name, lambda: Value[object](model_value), calc,
            prerequisites_of_calc={self.abstract_state_ticket(self._mem)})

    def settle(self, context) -> None:
        """Wait for every compute still in flight in ``context`` (the end of a run), so that
        the trace records what each one published, as an inline run does."""
        for _, _, entry in context.get_abstract_state(self._queue).get_value().entries:
            _settled(entry)
        self.memory_in(context)

    def memory_in(self, context) -> object:
        """The module's memory in ``context`` (a compute in flight is waited for)."""
        return _settled_memory(context.get_abstract_state(self._mem).get_value())

    def initial_memory(self) -> object:
        """Per-module memory kept in abstract state between triggers (keep it small)."""
        return None

    def compute(self, t: float, inputs: dict[str, object], memory: object,
                rng: np.random.Generator | None) -> tuple[object, object]:
        """``(value to publish after the latency or None for nothing, new memory)``.

        A function of its arguments only: it may run on a worker thread.
        ``rng`` is the trigger's generator (None unless ``USES_RNG``).
        """
        raise NotImplementedError(f"{type(self).__name__} must implement the abstract compute()")

    def set_overruns(self, windows: tuple[tuple[float, float, float], ...]) -> None:
        """Multiply the latency of triggers at ``start <= t < end`` by ``factor``, per
        (start, end, factor) window: a module overrun fault (issue 14)."""
        self._overruns = tuple(windows)

    def attach_pool(self, pool: ComputePool | None) -> None:
        """Run this module's computes on ``pool`` if its latency allows (None: inline)."""
        lat = self.timing.latency
        asynchronous = (pool is not None and lat.kind != "measured"
                        and lat.min_bound() >= pool.min_latency)
        self._pool = pool if asynchronous else None

    @property
    def parallel(self) -> bool:
        """Whether the computes run on a ComputePool worker."""
        return self._pool is not None

    # ---- output and event handlers -----------------------------------------
    def _calc_released(self, context, output) -> None:
        """Release without an event: the newest entry released before now, else the last one."""
        t = context.get_time()
        value = context.get_abstract_state(self._out).get_value()
        for release_t, _, entry in context.get_abstract_state(self._queue).get_value().entries:
            if not _released_before(release_t, t):
                break
            entry = _settled(entry)
            if entry is not None:
                value = entry
        output.set_value(value)

    def _release_due(self, t: float, state) -> tuple[int, tuple]:
        q = state.get_abstract_state(self._queue).get_value()
        seq, queue = q.seq, q.entries
        n = 0
        while n < len(queue) and _due(queue[n][0], t):
            n += 1
        if n:
            released = None
            for release_t, s, entry in queue[:n]:
                entry = _settled(entry)
                if entry is None:
                    continue
                released = entry
                if self._trace is not None:
                    # Without a release event the output showed it from release_t on.
                    self._trace.release(self.get_name(), s,
                                        t if self._release_event else release_t)
            if released is not None:
                state.get_mutable_abstract_state(self._out).set_value(released)
            queue = queue[n:]
            state.get_mutable_abstract_state(self._queue).set_value(_Queue(seq, queue))
        return seq, queue

    def _on_release(self, context, state) -> EventStatus:
        self._release_due(context.get_time(), state)
        return EventStatus.Succeeded()

    def _read_inputs(self, context) -> tuple[dict[str, object], dict[str, float], dict]:
        values: dict[str, object] = {}
        stamps: dict[str, float] = {}
        lineage: dict[str, float] = {}
        for name, port in self._inputs:
            if not port.HasValue(context):
                values[name] = None
                continue
            v = port.Eval(context)
            if isinstance(v, Stamped):
                if math.isfinite(v.stamp):
                    stamps[name] = v.stamp
                    lineage = merge_sources(lineage, v.source_dict())
                v = v.value
            else:
                stamp = getattr(v, "stamp", None)
                if isinstance(stamp, float) and math.isfinite(stamp):
                    stamps[name] = stamp
                    lineage = merge_sources(lineage, {name: stamp})
            values[name] = v
        return values, stamps, lineage

    def _timed_compute(self, t: float, values: dict, memory: object,
                       rng: np.random.Generator | None) -> tuple[object, object, float, float]:
        start, cpu = time.perf_counter(), time.thread_time()
        value, memory = self.compute(t, values, memory, rng)
        return value, memory, time.perf_counter() - start, time.thread_time() - cpu

    def _finish(self, value: object, row: TraceRow) -> object:
        """The published form of a compute's ``value`` (None: nothing to release)."""
        if value is None:
            # No output: no lineage and no latency, as an inline compute records it.
            row.status, row.sources, row.latency_s = "none", {}, 0.0
            if self._trace is not None:
                self._trace.discard(row.module, row.seq)
            return None
        if self._stamped:
            stamp = getattr(value, "stamp", None)
            if not isinstance(stamp, float):
                stamp = max(row.sources.values())
            value = Stamped(value, stamp, tuple(sorted(row.sources.items())))
        return value

    def _on_trigger(self, context, state) -> EventStatus:
        t = context.get_time()
        seq, queue = self._release_due(t, state)
        # Whether the module is busy, and the memory the next compute starts from,
        # depend on the computes still in flight: settle them (the identity of
        # inline and parallel runs rests on it).
        queue = _settled_entries(queue)
        name = self.get_name()
        row = TraceRow(module=name, subsystem=self.subsystem, output=self.output_name,
                       seq=seq, trigger_t=t, status="pending")
        busy = len(queue) >= (self.timing.max_in_flight
                              if self.timing.busy_policy == "pipeline" else 1)
        if busy:
            row.status = "dropped"
            state.get_mutable_abstract_state(self._queue).set_value(_Queue(seq + 1, queue))
            if self._trace is not None:
                self._trace.trigger(row)
            return EventStatus.Succeeded()

        # Wall time includes reading inputs: for the camera that may be the render.
        start, cpu = time.perf_counter(), time.thread_time()
        values, row.inputs, lineage = self._read_inputs(context)
        memory = _settled_memory(state.get_abstract_state(self._mem).get_value())
        rng = np.random.default_rng((*self._seed, seq)) if self._needs_rng else None
        lat = self.timing.latency
        # A drawn latency comes first from the trigger's generator, so that the
        # release time is known before the compute (which may be in flight).
        latency = (max(lat.min, float(rng.normal(lat.mean, lat.std)))
                   if lat.kind == "normal" else lat.mean)
        # Station modules are the sources: their data is acquired at t.
        row.sources = ({self.output_name: t} if self.subsystem == "station"
                       else lineage or {self.output_name: t})
        if self._pool is not None:
            future = self._pool.submit(self._timed_compute, t, values, memory, rng)
            row.wall_s, row.cpu_s = time.perf_counter() - start, time.thread_time() - cpu
            result = pending = _Pending(future, row, self._finish)
            state.get_mutable_abstract_state(self._mem).set_value(pending)
        else:
            value, memory = self.compute(t, values, memory, rng)
            row.wall_s, row.cpu_s = time.perf_counter() - start, time.thread_time() - cpu
            state.get_mutable_abstract_state(self._mem).set_value(memory)
            if lat.kind == "measured":
                latency = row.wall_s * lat.scale
            result = self._finish(value, row)
            if result is None:
                state.get_mutable_abstract_state(self._queue).set_value(_Queue(seq + 1, queue))
                if self._trace is not None:
                    self._trace.trigger(row)
                return EventStatus.Succeeded()

        for start, end, factor in self._overruns:
            latency *= factor if start <= t < end else 1.0
        release_t = t + latency
        if not self._fixed:
            tick = self.timing.release_tick
            release_t = math.ceil(release_t / tick - _EPS) * tick
        if queue:
            release_t = max(release_t, queue[-1][0])  # FIFO: a pipeline keeps its order
        row.latency_s = release_t - t
        if self._trace is not None:
            self._trace.trigger(row)
        if _due(release_t, t):
            result = _settled(result)
            if result is not None:
                state.get_mutable_abstract_state(self._out).set_value(result)
                if self._trace is not None:
                    self._trace.release(name, seq, t)
        else:
            queue = queue + ((release_t, seq, result),)
        state.get_mutable_abstract_state(self._queue).set_value(_Queue(seq + 1, queue))
        return EventStatus.Succeeded()


def _settled_memory(memory: object) -> object:
    return memory.settle().memory if isinstance(memory, _Pending) else memory


def attach_pool(systems, pool: ComputePool | None) -> list[str]:
    """``attach_pool`` on every TimedModule of ``systems``; returns the names that run on it."""
    names = []
    for system in systems:
        if isinstance(system, TimedModule):
            system.attach_pool(pool)
            if system.parallel:
                names.append(system.get_name())
    return names
