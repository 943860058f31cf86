"""Lighting presets for the campus renderer (DESIGN.md "World", Table I of §4).

Each preset is a list of world-frame directional lights (a sun and sky fill
lights; Drake's default camera headlamp renders side walls black) plus a sky
background color. ``lighting_for`` maps Table I's condition for a route and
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


def _sky(intensity: float, color: tuple[float, float, float]) -> list[LightParameter]:
    """Sky fill: four lights from the horizon quarters and one from the zenith, so that no
    wall facing away from the sun renders black (VTK has no ambient term here)."""
    return [_light(az, 35.0, intensity, color) for az in (45.0, 135.0, 225.0, 315.0)] + [
        _light(0.0, 90.0, intensity, color)]


def lighting_preset(name: str) -> LightingPreset:
    """The named preset; raises ``ValueError`` naming the valid presets."""
    if name == "sunny":
        lights = [_light(200.0, 60.0, 0.8, (1.0, 0.97, 0.9)), *_sky(0.2, (0.85, 0.9, 1.0))]
        return LightingPreset(name, lights, (0.55, 0.72, 0.95))
    if name == "cloudy":
        return LightingPreset(name, _sky(0.3, (0.93, 0.94, 0.96)), (0.75, 0.77, 0.8))
    if name == "late_afternoon":
        lights = [_light(250.0, 15.0, 0.85, (1.0, 0.8, 0.6)), *_sky(0.17, (0.75, 0.8, 0.95))]
        return LightingPreset(name, lights, (0.92, 0.8, 0.68))
    if name == "training":
        lights = [_light(180.0, 50.0, 0.5), *_sky(0.24, (1.0, 1.0, 1.0))]
        return LightingPreset(name, lights, (0.65, 0.78, 0.92))
    raise ValueError(f"unknown lighting preset {name!r}; valid: {', '.join(PRESETS)}")


def lighting_for(route: str, crowd: str) -> str:
    """Table I's lighting condition for ``route`` and ``crowd`` as a preset name."""
    try:
        return _TABLE_I[(route, crowd)]
    except KeyError:
        raise ValueError(f"no Table I condition for route {route!r}, crowd {crowd!r}; "
                         "routes LIBR, PROF, ATHL, crowds low, high") from None
