"""Labelled camera frames along a route, for the training drive of §4.1 and perception tests.

§4.1 trains the segment classifier and the landmark database from images
taken while "manually driving the robot through all the paths". Here the
robot is placed at poses along the route centre, one every ``spacing_m``
metres of arc length, and the camera is rendered there by a
``FrameRenderer`` the caller passes in (the job layer and the tests pass
``diagrams/pose_renderer.PoseRenderer``; this module stays free of Drake).
Each frame is labelled with the topological-map segment id at its arc length
(``Route.segment_at``). Optional jitter (lateral offset and heading error
from a seeded generator) imitates a driver who does not hold the centre
exactly. With a crowd, pedestrians walk on between frames as if the robot
drove at ``speed_mps``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from beobot_drake.world.loaded_world import LoadedWorld


class FrameRenderer(Protocol):
    """The station camera at chosen robot poses, in a scene that may move on in time."""

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """(H, W, 3) of every frame."""

    def render(self, x: float, y: float, yaw: float, t: float | None = None) -> np.ndarray:
        """The uint8 frame seen from (x, y, yaw); ``t`` (s, increasing) advances the scene first."""


@dataclass(frozen=True)
class TrainingFrames:
    """Frames rendered along one route.

    ``images`` (N, H, W, 3) uint8; ``segment_ids[i]`` is the graph segment of
    frame i; ``s`` (N,) the arc length (m) of its route-centre point; ``poses``
    (N, 3) the camera body pose (x, y, yaw) actually rendered (with jitter).
    """

    route: str
    images: np.ndarray = field(repr=False)
    segment_ids: tuple[str, ...]
    s: np.ndarray = field(repr=False)
    poses: np.ndarray = field(repr=False)


def route_poses(world: LoadedWorld, route_name: str, spacing_m: float, *, offset_m: float = 0.0,
                rng: np.random.Generator | None = None, jitter_lateral_m: float = 0.0,
                jitter_heading_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """(s (N,), poses (N, 3), segment ids) every ``spacing_m`` from ``offset_m`` along a route.

    Jitter is Gaussian with the given standard deviations (lateral positive
    to the left of travel, REP-103) and needs ``rng``.
    """
    if not spacing_m > 0:
        raise ValueError(f"spacing_m must be > 0, got {spacing_m!r}")
    route = world.route(route_name)
    if not 0.0 <= offset_m <= route.length:
        raise ValueError(f"offset_m must lie in [0, {route.length:.2f}] (route {route_name}), "
                         f"got {offset_m!r}")
    s = np.arange(offset_m, route.length, spacing_m)
    xy, heading = route.point_at(s)
    lateral = np.zeros_like(s)
    dyaw = np.zeros_like(s)
    if jitter_lateral_m > 0 or jitter_heading_rad > 0:
        if rng is None:
            raise ValueError("route_poses: jitter needs a seeded rng")
        lateral = rng.normal(0.0, jitter_lateral_m, s.shape) if jitter_lateral_m > 0 else lateral
        dyaw = rng.normal(0.0, jitter_heading_rad, s.shape) if jitter_heading_rad > 0 else dyaw
    left = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
    poses = np.column_stack([xy + lateral[:, None] * left, heading + dyaw])
    k, _ = route.segment_at(s)
    return s, poses, tuple(route.segments[i] for i in k)


def render_route_frames(world: LoadedWorld, route_name: str, spacing_m: float,
                        renderer: FrameRenderer, *, seed: int, jitter_lateral_m: float = 0.0,
                        jitter_heading_rad: float = 0.0,
                        progress: Callable[[int, int], None] | None = None,
                        offset_m: float = 0.0, speed_mps: float = 0.7) -> TrainingFrames:
    """Render labelled frames every ``spacing_m`` metres along ``route_name`` (§4.1).

    ``renderer`` draws the scene (lighting, crowd, camera); ``seed`` seeds the
    pose jitter. The first frame is at arc length ``offset_m``. Between frames
    the scene (its crowd) moves on for ``spacing_m / speed_mps`` seconds
    (0.7 m/s: the paper's autonomous speed range, Table I).
    ``progress(done, total)`` is called after every frame.
    """
    if not speed_mps > 0:
        raise ValueError(f"speed_mps must be > 0, got {speed_mps!r}")
    rng = np.random.default_rng(seed)
    s, poses, labels = route_poses(world, route_name, spacing_m, offset_m=offset_m, rng=rng,
                                   jitter_lateral_m=jitter_lateral_m,
                                   jitter_heading_rad=jitter_heading_rad)
    images = np.empty((len(s), *renderer.image_shape), np.uint8)
    for i, (x, y, yaw) in enumerate(poses):
        images[i] = renderer.render(float(x), float(y), float(yaw),
                                    t=float(s[i] - s[0]) / speed_mps)
        if progress is not None:
            progress(i + 1, len(s))
    return TrainingFrames(route=route_name, images=images, segment_ids=labels, s=s, poses=poses)
