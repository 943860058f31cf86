"""``beobot driver sim``: the simulated station as its own process on the LCM bus.

Rehearse a deployment with no robot: this process runs the sim station
(``diagrams/sim_lcm_driver.py``) in real time, publishes camera, scan, IMU
and encoder messages, and drives from the ``MOTOR_COMMAND`` messages that
``beobot deploy`` sends.
"""

from __future__ import annotations

import time

from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.config import Scenario
from beobot_drake.diagrams.sim_lcm_driver import MakeSimDriver
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.lcm_bus import open_bus
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.world.loaded_world import load_world

CHUNK_S = 0.5


def run_sim_driver(scenario: Scenario, config: HardwareConfig, *, duration: float = 0.0,
                   realtime_rate: float = 1.0) -> dict:
    """Run until ``duration`` sim seconds (0: ``scenario.duration``, else until Ctrl-C)."""
    bus = open_bus(config.lcm)
    world = load_world(scenario.world.campus)
    clock = StationClock()
    driver = MakeSimDriver(scenario, world, bus, config=config, clock=clock)
    clock.start_now()
    sim = make_simulator(driver, scenario)
    sim.set_target_realtime_rate(realtime_rate)
    stop = duration or scenario.duration or float("inf")
    start = time.perf_counter()
    t = 0.0
    try:
        while t < stop:
            t = min(t + CHUNK_S, stop)
            sim.AdvanceTo(t)
    except KeyboardInterrupt:
        t = sim.get_context().get_time()
    commands = driver.motor_inbox.latest
    return {"sim_time_s": t, "wall_time_s": time.perf_counter() - start,
            "commands_received": commands.received, "commands_rejected": commands.rejected,
            "collisions": driver.station.collision_log.count(robot_at_fault=True)}
