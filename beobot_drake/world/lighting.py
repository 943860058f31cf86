"""Lighting presets for the campus renderer (DESIGN.md "World", Table I of §4).

Each preset is three world-frame directional lights (a sun and two sky fill
lights, or three sky lights when overcast; Drake's default camera headlamp
renders side walls black) plus a sky background color. Three lights 120 deg
apart in azimuth is the fewest that leave no wall facing any compass direction
unlit (a light reaches walls within 90 deg of its azimuth); each extra light
costs about 0.65 ms of CPU per 320x240 frame on Mesa, since VTK's PBR shader
evaluates every light for every fragment. ``lighting_for`` maps Table I's condition for a route and
crowd to a preset:

| route | crowd | Table I lighting | preset |
|---|---|---|---|
| LIBR | low | 4-6 p.m., partial sun | late_afternoon |
| LIBR | high | 12-2 p.m., sunny | sunny |
| PROF | low | 4-6 p.m., cloudy | cloudy |
| PROF | high | 12-2 p.m., sunny | sunny |
| ATHL | low | 4-6 p.m., clear sky | late_afternoon |
| ATHL | high | 11 a.m.-6 p.m., sunny | sunny |

``training`` is a neutral mid-day light for the training drive of §4.1.

No shadows: VTK fits a directional light's shadow map to the whole scene, so
over a campus about a kilometre across a 2048 px map shows no visible shadow
and costs about 5 ms per 320x240 frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydrake.geometry import LightParameter, Rgba

PRESETS = ("sunny", "cloudy", "late_afternoon", "training")
_TABLE_I = {
    ("LIBR", "low"): "late_afternoon", ("LIBR", "high"): "sunny",
    ("PROF", "low"): "cloudy", ("PROF", "high"): "sunny",
    ("ATHL", "low"): "late_afternoon", ("ATHL", "high"): "sunny",
}


@dataclass(frozen=True)
class LightingPreset:
    name: str
    lights: list[LightParameter]
    background: tuple[float, float, float]


def _light(azimuth_deg: float, elevation_deg: float, intensity: float,
           color: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> LightParameter:
    """A directional light coming from compass azimuth (CCW from +x) and elevation."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    toward = [-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el)]
    return LightParameter(type="directional", frame="world", direction=toward,
                          intensity=intensity, color=Rgba(*color, 1.0))


def _sky(azimuths_deg: tuple[float, ...], elevation_deg: float, intensity: float,
         color: tuple[float, float, float]) -> list[LightParameter]:
    """Sky fill lights, so that no wall facing away from the sun renders black (VTK has no
    ambient term here)."""
    return [_light(az, elevation_deg, intensity, color) for az in azimuths_deg]


def _sun_and_sky(sun_az: float, sun_el: float, sun_i: float, sun_color: tuple[float, float, float],
                 sky_i: float, sky_color: tuple[float, float, float]) -> list[LightParameter]:
    """The sun plus two sky lights 120 deg either side of it in azimuth."""
    return [_light(sun_az, sun_el, sun_i, sun_color),
            *_sky((sun_az - 120.0, sun_az + 120.0), 40.0, sky_i, sky_color)]


def lighting_preset(name: str) -> LightingPreset:
    """The named preset; raises ``ValueError`` naming the valid presets."""
    if name == "sunny":
        lights = _sun_and_sky(200.0, 60.0, 0.8, (1.0, 0.97, 0.9), 0.42, (0.85, 0.9, 1.0))
        return LightingPreset(name, lights, (0.55, 0.72, 0.95))
    if name == "cloudy":
        lights = _sky((30.0, 150.0, 270.0), 45.0, 0.47, (0.93, 0.94, 0.96))
        return LightingPreset(name, lights, (0.75, 0.77, 0.8))
    if name == "late_afternoon":
        lights = _sun_and_sky(250.0, 15.0, 0.85, (1.0, 0.8, 0.6), 0.40, (0.75, 0.8, 0.95))
        return LightingPreset(name, lights, (0.92, 0.8, 0.68))
    if name == "training":
        lights = _sun_and_sky(180.0, 50.0, 0.5, (1.0, 1.0, 1.0), 0.5, (1.0, 1.0, 1.0))
        return LightingPreset(name, lights, (0.65, 0.78, 0.92))
    raise ValueError(f"unknown lighting preset {name!r}; valid: {', '.join(PRESETS)}")


def lighting_for(route: str, crowd: str) -> str:
    """Table I's lighting condition for ``route`` and ``crowd`` as a preset name."""
    try:
        return _TABLE_I[(route, crowd)]
    except KeyError:
        raise ValueError(f"no Table I condition for route {route!r}, crowd {crowd!r}; "
                         "routes LIBR, PROF, ATHL, crowds low, high") from None


def lighting_or_table1(lighting: str, route: str, crowd: str) -> str:
    """``lighting`` (a preset name) if set, else Table I's condition for ``route`` and ``crowd``."""
    return lighting or lighting_for(route, crowd)
