"""Monte-Carlo localization module (§3.1, Eqs. 1 and 4; Fig. 5 last row) at 30 Hz.

Fig. 5: the localization module "processes observations from the components
as soon as they are available"; here it reads the latest value of each input
at its trigger and applies every new one exactly once (the memory keeps the
stamp of the last one used): fused odometry moves the particles by the
distance since the previous odometry, a segment likelihood applies Eq. 1, a
landmark match Eq. 4 (its location already carried forward by the matcher's
odometry offset). It publishes the estimate of every trigger; the algorithm
is ``beobot_drake.localization.mcl``. Any input may be missing. The
particles are created at the first trigger (``init_mode``) with the module's
seeded generator, which also draws all particle noise. ``particles`` shows the
particle set of the last trigger (None before the first), for the dashboard
and Meshcat.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from beobot_drake.localization.localization_config import MclConfig
from beobot_drake.localization.mcl import Particles, TopologicalMcl
from beobot_drake.messages import Immutable, LocationEstimate
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.topological_map import Route


@dataclass(frozen=True)
class MclMemory(Immutable):
    """Particles and what has been applied: last odometry distance and input stamps."""

    particles: Particles
    odo_distance: float | None = None
    odo_stamp: float = -math.inf
    segment_stamp: float = -math.inf
    landmark_stamp: float = -math.inf


def _new(value, last_stamp: float):
    """``value`` if it is newer than the last one applied, else None."""
    return value if value is not None and value.stamp > last_stamp else None


class MonteCarloLocalizer(TimedModule):
    """Particle filter on ``route``; outputs ``location`` (messages.LocationEstimate).

    .. pydrake_system::

        name: MonteCarloLocalizer
        input_ports:
        - odometry
        - segment_likelihood
        - landmark_match
        output_ports:
        - location
        - particles
    """

    NAME = "mcl"
    SUBSYSTEM = "localization"
    OUTPUT = "location"

    def __init__(self, *, route: Route, config: MclConfig, start_s: float = 0.0,
                 timing: Timing | None = None, trace: TimingTrace | None = None,
                 seed: int = 0, map_diagonal: float | None = None) -> None:
        self._mcl = TopologicalMcl(route, config, map_diagonal)
        self._start_s = start_s
        super().__init__(timing=timing or config.timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)  # read only by discrete modules
        for name in ("odometry", "segment_likelihood", "landmark_match"):
            self.DeclareTimedAbstractInput(name)
        self.DeclareMemoryOutputPort("particles", _particles)

    USES_RNG = True

    def compute(self, t: float, inputs: dict, memory: MclMemory | None,
                rng: np.random.Generator) -> tuple[LocationEstimate, MclMemory]:
        mem = memory or MclMemory(self._mcl.initial(rng, self._start_s))
        odo = _new(inputs["odometry"], mem.odo_stamp)
        seg = _new(inputs["segment_likelihood"], mem.segment_stamp)
        lm = _new(inputs["landmark_match"], mem.landmark_stamp)
        delta_d = heading = None
        if odo is not None:
            # The first odometry only sets the reference distance.
            if mem.odo_distance is not None:
                delta_d, heading = odo.distance - mem.odo_distance, odo.heading
            mem = replace(mem, odo_distance=odo.distance, odo_stamp=odo.stamp)
        if seg is not None:
            mem = replace(mem, segment_stamp=seg.stamp)
        if lm is not None:
            mem = replace(mem, landmark_stamp=lm.stamp)
        newest = max(mem.odo_stamp, mem.segment_stamp, mem.landmark_stamp)
        est, particles = self._mcl.update(
            mem.particles, rng, newest if math.isfinite(newest) else t,
            delta_d=delta_d, heading=heading, segments=seg, landmark=lm)
        return est, replace(mem, particles=particles)

    def particles(self, context) -> Particles | None:
        """The particle set in ``context`` (None before the first trigger)."""
        return _particles(self.memory_in(context))


def _particles(memory: MclMemory | None) -> Particles | None:
    return None if memory is None else memory.particles
