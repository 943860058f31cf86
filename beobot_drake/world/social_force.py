"""The social-force rule by which people step aside (Helbing and Molnar 1995, velocity form; §4.2).

People notice what approaches them (the robot, service carts, each other)
and change their desired velocity to step out of its way; the parameters are
``CrowdConfig``'s. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beobot_drake.world.crowd_state import PERSON_RADIUS_M
from beobot_drake.world.world_config import CrowdConfig


def clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    """Rows of ``v`` (N, 2) scaled down to a norm of at most ``limit``."""
    norm = np.hypot(v[:, 0], v[:, 1])
    return v * np.minimum(1.0, limit / np.maximum(norm, 1e-9))[:, None]


@dataclass(frozen=True)
class Movers:
    """Whatever people step aside from, one row each, with its reaction rule."""

    pos: np.ndarray
    vel: np.ndarray
    shrink: np.ndarray
    reaction: np.ndarray
    speed: np.ndarray
    ramp: np.ndarray


def social_force(pos: np.ndarray, vel: np.ndarray, movers: Movers, n_obstacles: int,
                 config: CrowdConfig) -> tuple[np.ndarray, np.ndarray]:
    """Social-force change of desired velocity of people at ``pos`` (§4.2); who reacted.

    A mover closer than its ``reaction`` distance (centre distance less
    ``shrink``) and closing in pushes a person perpendicular to their relative
    velocity, away from its line of approach, at up to its ``speed``, reached
    ``ramp`` metres inside the reaction distance. Dead ahead, people keep to
    their right of the relative motion, so two walkers meeting head-on part.
    Movers after the first ``n_obstacles`` are the people themselves, who also
    repel each other lightly, A exp(-gap / B) (``config.pp_strength``,
    ``pp_range_m``, within ``pp_cutoff_m``), so they do not overlap.
    """
    d = pos[None, :, :] - movers.pos[:, None, :]
    centre_dist = np.hypot(d[..., 0], d[..., 1])
    dist = centre_dist - movers.shrink[:, None]
    near = dist < movers.reaction[:, None]
    np.fill_diagonal(near[n_obstacles:], False)
    dv = np.zeros_like(pos)
    reacting = np.zeros(len(pos), dtype=bool)
    m, i = np.nonzero(near)
    if len(m) == 0:
        return dv, reacting
    d, u = d[m, i], movers.vel[m] - vel[i]
    c = np.maximum(centre_dist[m, i], 1e-6)
    close = (m >= n_obstacles) & (c < config.pp_cutoff_m)
    push = config.pp_strength * np.exp(-np.maximum(c - 2.0 * PERSON_RADIUS_M, 0.0)
                                        / config.pp_range_m)
    np.add.at(dv, i[close], (push[close] / c[close])[:, None] * d[close])
    closing = np.einsum("ij,ij->i", d, u) / c
    keep = closing > config.min_closing_speed
    m, i, d, u = m[keep], i[keep], d[keep], u[keep]
    u_hat = u / np.maximum(np.hypot(u[:, 0], u[:, 1]), 1e-6)[:, None]
    perp = d - np.einsum("ij,ij->i", d, u_hat)[:, None] * u_hat
    perp_n = np.hypot(perp[:, 0], perp[:, 1])
    right = np.column_stack([-u_hat[:, 1], u_hat[:, 0]])
    side = np.where((perp_n > 1e-3)[:, None], perp / np.maximum(perp_n, 1e-6)[:, None], right)
    gain = movers.speed[m] * np.minimum(
        np.maximum((movers.reaction[m] - dist[m, i]) / movers.ramp[m], 0.0), 1.0)
    np.add.at(dv, i, gain[:, None] * side)
    reacting[i] = True
    return dv, reacting
