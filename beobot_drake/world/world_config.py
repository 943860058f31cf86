"""World parameters: the campus file, its lighting, the crowd (Table I, DESIGN.md "World").

``ROUTES`` and ``CROWDS`` are the routes and crowd levels of Table I.
``config.py`` puts ``WorldConfig`` in the ``Scenario`` tree as ``world`` and
``CrowdConfig`` as ``crowd_model``. Each ``validate_*`` raises ``ValueError``
naming ``source``, the key and the value. No ``from __future__ import
annotations``: ``yaml_load_typed`` needs real types.
"""

from dataclasses import dataclass

from beobot_drake.world.lighting import PRESETS

ROUTES = ("LIBR", "PROF", "ATHL")
CROWDS = ("low", "high")
# Empty takes the route's Table I lighting.
LIGHTINGS = ("",) + PRESETS


@dataclass
class CrowdConfig:
    """Pedestrians and service vehicles (Table I densities, DESIGN.md "World")."""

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
    if config.pool_size < 0:
        raise ValueError(f"{source}.pool_size = {config.pool_size!r}: must be >= 0")
