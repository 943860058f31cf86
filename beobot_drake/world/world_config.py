"""World parameters: the campus file, its lighting, the crowd (Table I, DESIGN.md "World").

``ROUTES`` and ``CROWDS`` are the routes and crowd levels of Table I.
``config.py`` puts ``WorldConfig`` in the ``Scenario`` tree as ``world`` and
``CrowdConfig`` as ``crowd_model``. Each ``validate_*`` raises ``ValueError``
naming ``source``, the key and the value. No ``from __future__ import
annotations``: ``yaml_load_typed`` needs real types.
"""

import math
from dataclasses import dataclass

from beobot_drake.world.lighting import PRESETS

ROUTES = ("LIBR", "PROF", "ATHL")
CROWDS = ("low", "high")
# Empty takes the route's Table I lighting.
LIGHTINGS = ("",) + PRESETS


@dataclass
class CrowdConfig:
    """Pedestrians and service vehicles (Table I densities, DESIGN.md "World", §4.2).

    Every parameter of the crowd model (``world/crowd.py`` and its parts) is
    here. The bodies' sizes are not: the renderer, the LRF footprints and
    the metrics share them (``world/crowd_state.py``).
    """

    # People per metre of road; 0 or negative takes the Table I value.
    density_per_m: float = -1.0
    # 60 bodies cover LIBR high (0.97 people/m over ~60 m of road in range).
    pool_size: int = 60
    vehicle_pool_size: int = 2
    spawn_radius_m: float = 30.0
    walking_speed_mean: float = 1.3
    walking_speed_std: float = 0.2
    # People start stepping aside this close to the robot (late on purpose).
    reaction_distance_m: float = 2.5
    update_period: float = 1.0 / 30.0
    # Carts per metre of road, capped by vehicle_pool_size.
    vehicle_density_per_m: float = 0.01
    vehicle_speed_mean: float = 1.5

    # Spawning. Nobody appears closer to the robot than spawn_clearance_m;
    # respawns land in the ring [respawn_ring * spawn_radius_m, spawn_radius_m].
    spawn_clearance_m: float = 3.0
    respawn_ring: float = 0.8
    # A person is recycled this far beyond the spawn radius.
    exit_hysteresis_m: float = 1.0
    # The active-count dither (floor(lambda + u)) is redrawn this often; its
    # average is then lambda, without people blinking in and out every step.
    count_dither_period_s: float = 10.0
    group_prob: float = 0.3
    group_spacing_m: float = 0.7
    # Walking speeds are N(walking_speed_mean, walking_speed_std) clipped to these.
    speed_min: float = 0.5
    speed_max: float = 2.2
    max_person_speed: float = 2.5

    # Walking. People keep edge_margin_m from the road edge and steer onto
    # their lane at lane_gain (1/s), at most lane_speed_max sideways.
    edge_margin_m: float = 0.4
    lane_gain: float = 0.5
    lane_speed_max: float = 0.4
    # Followers are pulled to their place beside the leader at this gain (1/s).
    group_gain: float = 1.0
    # Crossing: the share of new people who start by crossing, the rate at
    # which a walker starts to cross, the along-road drift while crossing (a
    # fraction of speed), and how close to the far lane a crossing ends.
    cross_spawn_prob: float = 0.15
    cross_rate_per_s: float = 1.0 / 60.0
    cross_along: float = 0.3
    cross_done_m: float = 0.3
    # Helbing's relaxation time: how fast the actual velocity follows the desired one.
    relax_time_s: float = 0.5

    # Social force (Helbing and Molnar 1995). Step-aside: the lateral speed ramps
    # from 0 at the reaction distance to aside_speed aside_ramp_m closer; with the
    # relaxation lag a person met head-on clears only part of the robot's width,
    # so the robot must still avoid.
    aside_speed: float = 1.0
    aside_ramp_m: float = 1.5
    # A robot standing still is an obstacle people see coming: they walk around it
    # from as far as they would around anything in their way, not at the last moment.
    stopped_robot_speed: float = 0.1
    stopped_robot_reaction_m: float = 4.0
    # Only movers closing in faster than this (m/s) push.
    min_closing_speed: float = 0.05
    # People step aside for each other earlier but more gently than for the robot,
    # and a light repulsion A exp(-gap / B) (pp_strength, pp_range_m, within
    # pp_cutoff_m of centre distance) keeps them from overlapping.
    pp_reaction_m: float = 3.0
    pp_aside_speed: float = 0.5
    pp_aside_ramp_m: float = 1.5
    pp_strength: float = 0.3
    pp_range_m: float = 0.3
    pp_cutoff_m: float = 1.5

    # Service vehicles: cruise speed N(vehicle_speed_mean, vehicle_speed_std),
    # at least vehicle_speed_min; the gap between a cart's side and the road edge.
    vehicle_speed_std: float = 0.2
    vehicle_speed_min: float = 0.8
    vehicle_edge_gap_m: float = 0.3
    vehicle_accel: float = 1.0
    vehicle_yaw_rate: float = 0.8
    vehicle_lookahead_m: float = 3.0
    # A cart stops when anything is within vehicle_brake_dist_m of its front
    # bumper and within its half width plus vehicle_brake_margin_m of its axis.
    vehicle_brake_dist_m: float = 3.0
    vehicle_brake_margin_m: float = 0.5
    # A cart facing a waiting robot backs off at vehicle_yield_speed over a zone
    # vehicle_yield_extra_m wider and longer than the one it brakes for.
    vehicle_yield_speed: float = 0.3
    vehicle_yield_extra_m: float = 2.0
    vehicle_exit_hysteresis_m: float = 3.0


@dataclass
class WorldConfig:
    campus: str = "models/campus/campus.yaml"
    # Empty takes the route's Table I lighting.
    lighting: str = ""
    # Shadow maps cost about 5 ms per camera frame on llvmpipe.
    shadows: bool = False


def validate_world_config(config: WorldConfig, source: str = "world") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""
    if config.lighting not in LIGHTINGS:
        raise ValueError(f"{source}.lighting = {config.lighting!r}: must be one of {LIGHTINGS}")


def validate_crowd_config(config: CrowdConfig, source: str = "crowd_model") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""
    c = config
    checks = [
        ("pool_size", c.pool_size, c.pool_size >= 0, ">= 0"),
        ("vehicle_pool_size", c.vehicle_pool_size, c.vehicle_pool_size >= 0, ">= 0"),
        ("spawn_radius_m", c.spawn_radius_m, c.spawn_radius_m > 2 * c.spawn_clearance_m,
         f"> 2 * spawn_clearance_m = {2 * c.spawn_clearance_m}"),
        ("walking_speed_mean", c.walking_speed_mean, c.walking_speed_mean > 0.0, "> 0"),
        ("walking_speed_std", c.walking_speed_std, c.walking_speed_std >= 0.0, ">= 0"),
        ("reaction_distance_m", c.reaction_distance_m, c.reaction_distance_m >= 0.0, ">= 0"),
        ("vehicle_density_per_m", c.vehicle_density_per_m, c.vehicle_density_per_m >= 0.0,
         ">= 0"),
        ("vehicle_speed_mean", c.vehicle_speed_mean, c.vehicle_speed_mean > 0.0, "> 0"),
        ("cross_rate_per_s", c.cross_rate_per_s, c.cross_rate_per_s >= 0.0, ">= 0"),
        ("group_prob", c.group_prob, 0.0 <= c.group_prob <= 1.0, "in [0, 1]"),
        ("cross_spawn_prob", c.cross_spawn_prob, 0.0 <= c.cross_spawn_prob <= 1.0, "in [0, 1]"),
        ("respawn_ring", c.respawn_ring, 0.0 < c.respawn_ring <= 1.0, "in (0, 1]"),
        ("speed_min", c.speed_min, 0.0 < c.speed_min <= c.speed_max, "in (0, speed_max]"),
        ("relax_time_s", c.relax_time_s, c.relax_time_s > 0.0, "> 0"),
        ("count_dither_period_s", c.count_dither_period_s, c.count_dither_period_s > 0.0, "> 0"),
        ("aside_ramp_m", c.aside_ramp_m, c.aside_ramp_m > 0.0, "> 0"),
        ("pp_aside_ramp_m", c.pp_aside_ramp_m, c.pp_aside_ramp_m > 0.0, "> 0"),
        ("pp_range_m", c.pp_range_m, c.pp_range_m > 0.0, "> 0"),
        ("edge_margin_m", c.edge_margin_m, c.edge_margin_m >= 0.0, ">= 0"),
        ("update_period", c.update_period, c.update_period > 0.0, "> 0"),
    ]
    for name, value, ok, rule in checks:
        if not (ok and math.isfinite(value)):
            raise ValueError(f"{source}.{name} = {value!r}: must be {rule}")
