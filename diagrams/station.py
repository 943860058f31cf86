"""``MakeStation``: the sim or the hardware station behind one call (DESIGN.md "Station and
brain ports").

Both return an object with ``.diagram`` exporting the same brain ports
(``STATION_PORTS``); only the sim station adds ``ground_truth`` and its
evaluation ports. This mirrors manipulation's ``MakeHardwareStation(scenario,
meshcat, hardware=...)``; ``MakeLoop`` wires either to a brain.
"""

from pydrake.geometry import Meshcat
from pydrake.lcm import DrakeLcmInterface

from beobot_drake.config import Scenario
from beobot_drake.diagrams.hardware_station import HardwareStation, MakeHardwareStation
from beobot_drake.diagrams.sim_station import MakeSimStation, SimStation
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.loaded_world import LoadedWorld


def MakeStation(scenario: Scenario, *, hardware: bool = False,
                world: LoadedWorld | None = None,
                trace: TimingTrace | None = None, meshcat: Meshcat | None = None,
                lcm: DrakeLcmInterface | None = None,
                hardware_config: HardwareConfig | None = None,
                clock: StationClock | None = None) -> SimStation | HardwareStation:
    """The hardware station on ``lcm`` if ``hardware``, else the sim station on ``world``.

    ``world``, ``trace`` (default: a new in-memory one) and ``meshcat`` only
    apply to the sim station (its sensors are TimedModules); ``lcm``,
    ``hardware_config`` and ``clock`` only to the hardware station.
    """
    if hardware:
        return MakeHardwareStation(scenario, lcm, config=hardware_config, clock=clock)
    if world is None:
        raise ValueError("MakeStation: the sim station needs a world")
    return MakeSimStation(scenario, world, trace=trace if trace is not None else TimingTrace(),
                          meshcat=meshcat)
