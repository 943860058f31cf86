"""The manual driver's parameters (§4: the route-following stand-in for the human driver).

``config.py`` puts ``ManualDriverConfig`` in the ``Scenario`` tree as
``manual_driver``. No ``from __future__ import annotations``:
``yaml_load_typed`` needs real types.
"""

from dataclasses import dataclass, field

from beobot_drake.timing_config import Timing


@dataclass
class ManualDriverConfig:
    """Route-following driver standing in for the human driver of §4."""

    lookahead_m: float = 2.5
    cruise_speed: float = 0.8
    # Lateral offset from the road centre the driver keeps (§4.1 shifted runs).
    lateral_offset_m: float = 0.0
    # Run the brain's localization (odometry, vision, MCL) beside the driver,
    # as §4.1 evaluates it on driven routes; the summary then has loc_error_*.
    localize: bool = True
    # Runs one transport hop after each scan (20 Hz, the motor command rate);
    # with the LRF off it falls back to a 20 Hz period (§3.2.3 last paragraph).
    timing: Timing = field(default_factory=lambda: Timing(after="lrf"))
