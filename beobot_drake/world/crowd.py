"""Pedestrians and service vehicles around the robot (DESIGN.md "World", Table I, §4.2).

A fixed pool of people and service vehicles is kept around the robot, within
``spawn_radius_m``. The number active follows the route's Table I density in
people per metre of road: the expected count is density x road length inside
the radius, capped by the pool. People walk along the road polylines in both
directions (speed ~ N(1.3, 0.2) m/s), some cross the road, some walk in groups
of two or three. A member leaving the radius is recycled: it respawns on a road
in the outer ring of the radius, ahead of or behind the robot, entering the
disk at the rate a uniform crowd would cross its moving edge.

People notice the robot, since it is slow and conspicuous (§4.2: "pedestrians
are aware of it approaching them"), and step aside with a social-force rule
(Helbing and Molnar 1995, velocity form). They react late, only within
``reaction_distance_m`` of the robot centre, so the robot must still avoid
them. They avoid service vehicles the same way, and each other lightly.
Golf-cart sized service vehicles drive slowly along the right road edge and
stop for anything in their way.

The whole state is one flat float vector (``state_size``), so a Drake system
keeps it in discrete state. Randomness inside ``step`` comes from a Generator
derived from (stream key, step index) held in that vector: the same seed gives
the same run however often a caller evaluates outputs. Pure numpy, no Drake.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beobot_drake.world.crowd_proximity import CrowdProximityLog
from beobot_drake.world.crowd_snapshot import CrowdSnapshot
from beobot_drake.world.world_config import CROWDS, ROUTES, CrowdConfig

# Table I: pedestrian density, persons per metre of road.
TABLE1_DENSITY: dict[tuple[str, str], float] = {
    ("LIBR", "low"): 0.19, ("LIBR", "high"): 0.97,
    ("PROF", "low"): 0.06, ("PROF", "high"): 0.36,
    ("ATHL", "low"): 0.04, ("ATHL", "high"): 0.43,
}

# Header of the state vector.
H_STEP, H_KEY, H_CLOCK, H_U_PEOPLE, H_U_VEHICLES, H_U_AGE, H_POPULATED = range(7)
HEADER_SIZE = 7
# One row per person.
PERSON_FIELDS = ("active", "x", "y", "vx", "vy", "seg", "dir", "lane", "speed", "mode",
                 "leader", "slot")
(P_ACTIVE, P_X, P_Y, P_VX, P_VY, P_SEG, P_DIR, P_LANE, P_SPEED, P_MODE, P_LEADER,
 P_SLOT) = range(len(PERSON_FIELDS))
# One row per vehicle.
VEHICLE_FIELDS = ("active", "x", "y", "yaw", "speed", "cruise", "seg", "dir")
V_ACTIVE, V_X, V_Y, V_YAW, V_SPEED, V_CRUISE, V_SEG, V_DIR = range(len(VEHICLE_FIELDS))
WALK, CROSS = 0.0, 1.0

PERSON_RADIUS_M = 0.25
# Half diagonal of the 60 x 60 cm chassis (§3.2): the robot as a circle.
ROBOT_RADIUS_M = 0.42
VEHICLE_HALF_LENGTH_M = 1.2
VEHICLE_HALF_WIDTH_M = 0.6
# A circle around the cart for people stepping aside from it.
VEHICLE_RADIUS_M = 1.2
SPAWN_CLEARANCE_M = 3.0
# People keep this far from the road edge.
EDGE_MARGIN_M = 0.4
# Respawns land in the ring [RESPAWN_RING * radius, radius]: far enough that
# nobody pops up next to the robot.
RESPAWN_RING = 0.8
EXIT_HYSTERESIS_M = 1.0
# The active-count dither (floor(lambda + u)) is redrawn this often; its
# average is then lambda, without people blinking in and out every step.
COUNT_DITHER_PERIOD_S = 10.0
GROUP_PROB = 0.3
GROUP_SPACING_M = 0.7
GROUP_GAIN = 1.0
CROSS_SPAWN_PROB = 0.15
CROSS_RATE_PER_S = 1.0 / 60.0
# While crossing, a person still drifts along the road at this fraction of speed.
CROSS_ALONG = 0.3
CROSS_DONE_M = 0.3
SPEED_MIN, SPEED_MAX = 0.5, 2.2
# Helbing's relaxation time: how fast the actual velocity follows the desired one.
RELAX_TIME_S = 0.5
LANE_GAIN = 0.5
LANE_SPEED_MAX = 0.4
# Step-aside: the lateral speed ramps from 0 at reaction_distance to ASIDE_SPEED
# ASIDE_RAMP_M closer; with the relaxation lag a person met head-on clears
# only part of the robot's width, so the robot must still avoid.
ASIDE_SPEED = 1.0
ASIDE_RAMP_M = 1.5
# A robot standing still is an obstacle people see coming: they walk around it
# from as far as they would around anything in their way, not at the last moment.
STOPPED_ROBOT_SPEED = 0.1
STOPPED_ROBOT_REACTION_M = 4.0
MIN_CLOSING_SPEED = 0.05
# People step aside for each other earlier but more gently than for the robot,
# and a light repulsion A exp(-gap / B) keeps them from overlapping.
PP_REACTION_M = 3.0
PP_ASIDE_SPEED = 0.5
PP_ASIDE_RAMP_M = 1.5
PP_STRENGTH = 0.3
PP_RANGE_M = 0.3
PP_CUTOFF_M = 1.5
MAX_PERSON_SPEED = 2.5
VEHICLE_SPEED_STD = 0.2
VEHICLE_SPEED_MIN = 0.8
# Gap between the cart's side and the road edge.
VEHICLE_EDGE_GAP_M = 0.3
VEHICLE_ACCEL = 1.0
VEHICLE_YIELD_SPEED = 0.3
VEHICLE_YIELD_EXTRA_M = 2.0
VEHICLE_YAW_RATE = 0.8
VEHICLE_LOOKAHEAD_M = 3.0
# A cart stops when anything is this far ahead of its front bumper, in its lane.
VEHICLE_BRAKE_DIST_M = 3.0
VEHICLE_BRAKE_HALF_WIDTH_M = VEHICLE_HALF_WIDTH_M + 0.5
VEHICLE_EXIT_HYSTERESIS_M = 3.0


def table1_density(route: str, crowd: str) -> float:
    """Table I pedestrian density (persons per metre) of ``route`` under ``crowd``."""
    if route not in ROUTES:
        raise ValueError(f"route = {route!r}: unknown route; valid routes: {', '.join(ROUTES)}")
    if crowd not in CROWDS:
        raise ValueError(f"crowd = {crowd!r}: must be one of {', '.join(CROWDS)}")
    return TABLE1_DENSITY[(route, crowd)]


def _as_roads(roads: list[tuple[np.ndarray, float]]) -> list[tuple[np.ndarray, float]]:
    out = []
    for i, item in enumerate(roads):
        try:
            pts, width = item
        except (TypeError, ValueError):
            raise ValueError(f"roads[{i}] = {item!r}: expected (points (N, 2), width)") from None
        pts = np.asarray(pts, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
            raise ValueError(f"roads[{i}] points: expected finite (N >= 2, 2), got shape "
                             f"{pts.shape}")
        if not (float(width) > 2.0 * EDGE_MARGIN_M and math.isfinite(float(width))):
            raise ValueError(f"roads[{i}] width = {width!r}: must be > {2 * EDGE_MARGIN_M} m")
        out.append((pts, float(width)))
    if not out:
        raise ValueError("roads: need at least one road polyline")
    return out


class _RoadNet:
    """Road polylines as straight segments, with continuations at polyline ends."""

    def __init__(self, roads: list[tuple[np.ndarray, float]]) -> None:
        a, b, w, first, last = [], [], [], [], []
        for pts, width in roads:
            first.append(len(a))
            for p, q in zip(pts[:-1], pts[1:], strict=True):
                if np.hypot(*(q - p)) > 1e-9:
                    a.append(p)
                    b.append(q)
                    w.append(width)
            last.append(len(a) - 1)
            if last[-1] < first[-1]:
                raise ValueError(f"roads[{len(first) - 1}]: all points coincide")
        self.a = np.array(a)
        self.d = np.array(b) - self.a
        self.length = np.hypot(self.d[:, 0], self.d[:, 1])
        self.t = self.d / self.length[:, None]
        self.n = np.stack([-self.t[:, 1], self.t[:, 0]], axis=1)
        self.width = np.array(w)
        self.usable = 0.5 * self.width - EDGE_MARGIN_M
        self._link(first, last)

    def _link(self, first: list[int], last: list[int]) -> None:
        """``cont[2 s + end]``: (segment, dir) pairs to go on with past that end of ``s``."""
        n_seg = len(self.a)
        cont: list[list[tuple[int, int]]] = [[] for _ in range(2 * n_seg)]
        for s in range(n_seg):
            cont[2 * s + 1].append((s + 1, 1))
            cont[2 * s].append((s - 1, -1))
        owner = np.zeros(n_seg, dtype=int)
        for k, (f, la) in enumerate(zip(first, last, strict=True)):
            owner[f:la + 1] = k
            cont[2 * la + 1].clear()
            cont[2 * f].clear()
        for k, (f, la) in enumerate(zip(first, last, strict=True)):
            closed = np.allclose(self.a[f], self.a[la] + self.d[la])
            for end_seg, end, q in ((la, 1, self.a[la] + self.d[la]), (f, 0, self.a[f])):
                if closed:
                    cont[2 * end_seg + end].append((f, 1) if end == 1 else (la, -1))
                tau = np.clip(np.einsum("ij,ij->i", q - self.a, self.t), 0.0, self.length)
                dist = np.hypot(*(self.a + self.t * tau[:, None] - q).T)
                reach = 0.5 * np.maximum(self.width, self.width[end_seg])
                for j in np.flatnonzero((dist < reach) & (owner != k)):
                    if tau[j] > reach[j]:
                        cont[2 * end_seg + end].append((j, -1))
                    if tau[j] < self.length[j] - reach[j]:
                        cont[2 * end_seg + end].append((j, 1))
        k_max = max(1, max(len(c) for c in cont))
        self.cont_seg = np.full((2 * n_seg, k_max), -1, dtype=int)
        self.cont_dir = np.ones((2 * n_seg, k_max))
        self.cont_count = np.array([len(c) for c in cont])
        for i, c in enumerate(cont):
            for k, (s, dr) in enumerate(c):
                self.cont_seg[i, k] = s
                self.cont_dir[i, k] = dr

    def _disk(self, c: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
        """Per segment, the parameter interval [lo, hi] in [0, 1] inside the disk (c, r)."""
        f = self.a - c
        qa = self.length ** 2
        qb = 2.0 * np.einsum("ij,ij->i", self.d, f)
        qc = np.einsum("ij,ij->i", f, f) - r * r
        disc = qb * qb - 4.0 * qa * qc
        root = np.sqrt(np.maximum(disc, 0.0))
        lo = np.clip((-qb - root) / (2.0 * qa), 0.0, 1.0)
        hi = np.clip((-qb + root) / (2.0 * qa), 0.0, 1.0)
        hi = np.where(disc > 0.0, np.maximum(hi, lo), lo)
        return lo, hi

    def length_within(self, c: np.ndarray, r: float) -> float:
        """Road length (m) inside the disk; crossing roads count once per road."""
        lo, hi = self._disk(c, r)
        return float(np.sum((hi - lo) * self.length))

    def sample(self, c: np.ndarray, r_in: float, r_out: float,
               rng: np.random.Generator) -> tuple[int, float] | None:
        """A uniform (segment, parameter) on road centrelines in the ring; None if no road."""
        o1, o2 = self._disk(c, r_out)
        i1, i2 = self._disk(c, r_in)
        inner = i2 > i1
        i1 = np.where(inner, np.clip(i1, o1, o2), o2)
        i2 = np.where(inner, np.clip(i2, o1, o2), o2)
        lo = np.concatenate([o1, i2])
        hi = np.concatenate([i1, o2])
        w = np.maximum(hi - lo, 0.0) * np.tile(self.length, 2)
        total = w.sum()
        if total <= 1e-9:
            return None
        k = int(np.searchsorted(np.cumsum(w), rng.random() * total, side="right"))
        k = min(k, len(w) - 1)
        return k % len(self.a), float(lo[k] + (hi[k] - lo[k]) * rng.random())

    def nearest(self, p: np.ndarray) -> int:
        """The segment closest to point ``p``."""
        tau = np.clip(np.einsum("ij,ij->i", p - self.a, self.t), 0.0, self.length)
        return int(np.argmin(np.hypot(*(self.a + self.t * tau[:, None] - p).T)))

    def frame(self, seg: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, ...]:
        """Tangent, left normal, along-track and lateral coordinates of ``pos`` on ``seg``."""
        t, n = self.t[seg], self.n[seg]
        rel = pos - self.a[seg]
        return t, n, np.einsum("ij,ij->i", rel, t), np.einsum("ij,ij->i", rel, n)

    def advance(self, seg: np.ndarray, direction: np.ndarray, along: np.ndarray,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(seg, dir) after members past their segment's end take a random continuation.

        At a dead end they turn back rather than vanish in view of the camera.
        """
        seg, direction = seg.copy(), direction.copy()
        past = np.where(direction > 0, along > self.length[seg], along < 0.0)
        for i in np.flatnonzero(past):
            row = 2 * seg[i] + (1 if direction[i] > 0 else 0)
            count = self.cont_count[row]
            if count == 0:
                direction[i] = -direction[i]
                continue
            k = int(rng.integers(count))
            seg[i], direction[i] = self.cont_seg[row, k], self.cont_dir[row, k]
        return seg, direction


class CrowdModel:
    """Pool of people and service vehicles around the robot (Table I, §4.2).

    ``roads`` are road polylines with widths, ``[(points (N, 2), width m), ...]``.
    ``density_per_m`` is people per metre of road (see ``table1_density``);
    ``vehicle_density_per_m`` carts per metre, capped by ``vehicle_pool_size``.
    """

    def __init__(self, roads: list[tuple[np.ndarray, float]], *, density_per_m: float,
                 pool_size: int = 40, vehicle_pool_size: int = 2, spawn_radius_m: float = 30.0,
                 walking_speed_mean: float = 1.3, walking_speed_std: float = 0.2,
                 reaction_distance_m: float = 2.5, vehicle_density_per_m: float = 0.01,
                 vehicle_speed_mean: float = 1.5, cross_rate_per_s: float = CROSS_RATE_PER_S,
                 group_prob: float = GROUP_PROB) -> None:
        checks = [
            ("density_per_m", density_per_m, density_per_m >= 0.0, ">= 0"),
            ("pool_size", pool_size, pool_size >= 0, ">= 0"),
            ("vehicle_pool_size", vehicle_pool_size, vehicle_pool_size >= 0, ">= 0"),
            ("spawn_radius_m", spawn_radius_m, spawn_radius_m > 2 * SPAWN_CLEARANCE_M,
             f"> {2 * SPAWN_CLEARANCE_M}"),
            ("walking_speed_mean", walking_speed_mean, walking_speed_mean > 0.0, "> 0"),
            ("walking_speed_std", walking_speed_std, walking_speed_std >= 0.0, ">= 0"),
            ("reaction_distance_m", reaction_distance_m, reaction_distance_m >= 0.0, ">= 0"),
            ("vehicle_density_per_m", vehicle_density_per_m, vehicle_density_per_m >= 0.0,
             ">= 0"),
            ("vehicle_speed_mean", vehicle_speed_mean, vehicle_speed_mean > 0.0, "> 0"),
            ("cross_rate_per_s", cross_rate_per_s, cross_rate_per_s >= 0.0, ">= 0"),
            ("group_prob", group_prob, 0.0 <= group_prob <= 1.0, "in [0, 1]"),
        ]
        for name, value, ok, rule in checks:
            if not (ok and math.isfinite(value)):
                raise ValueError(f"crowd_model.{name} = {value!r}: must be {rule}")
        self.roads = _RoadNet(_as_roads(roads))
        self.density_per_m = float(density_per_m)
        self.pool_size = int(pool_size)
        self.vehicle_pool_size = int(vehicle_pool_size)
        self.spawn_radius_m = float(spawn_radius_m)
        self.walking_speed = (float(walking_speed_mean), float(walking_speed_std))
        self.reaction_distance_m = float(reaction_distance_m)
        self.vehicle_density_per_m = float(vehicle_density_per_m)
        self.vehicle_speed_mean = float(vehicle_speed_mean)
        self.cross_rate_per_s = float(cross_rate_per_s)
        self.group_prob = float(group_prob)
        self._p0 = HEADER_SIZE
        self._v0 = self._p0 + self.pool_size * len(PERSON_FIELDS)
        self.state_size = self._v0 + self.vehicle_pool_size * len(VEHICLE_FIELDS)
        # Side log for the evaluation (closest approach, time near people); never read here.
        self.proximity = CrowdProximityLog()

    @classmethod
    def from_config(cls, roads: list[tuple[np.ndarray, float]], config: CrowdConfig,
                    route: str, crowd: str, **kwargs: float) -> CrowdModel:
        """Build from ``CrowdConfig``; a non-positive ``density_per_m`` takes Table I's."""
        density = config.density_per_m if config.density_per_m > 0 else table1_density(route,
                                                                                         crowd)
        return cls(roads, density_per_m=density, pool_size=config.pool_size,
                   vehicle_pool_size=config.vehicle_pool_size,
                   spawn_radius_m=config.spawn_radius_m,
                   walking_speed_mean=config.walking_speed_mean,
                   walking_speed_std=config.walking_speed_std,
                   reaction_distance_m=config.reaction_distance_m, **kwargs)

    # --- state layout -------------------------------------------------------------------
    def people(self, state: np.ndarray) -> np.ndarray:
        """(P, len(PERSON_FIELDS)) view of the person rows of ``state``."""
        return state[self._p0:self._v0].reshape(self.pool_size, len(PERSON_FIELDS))

    def vehicles(self, state: np.ndarray) -> np.ndarray:
        """(V, len(VEHICLE_FIELDS)) view of the vehicle rows of ``state``."""
        return state[self._v0:].reshape(self.vehicle_pool_size, len(VEHICLE_FIELDS))

    def clock(self, state: np.ndarray) -> float:
        """Time of ``state``: the last step's ``now``, else the sum of all ``dt`` so far."""
        return float(state[H_CLOCK])

    def initial_state(self, rng: np.random.Generator,
                      robot_xy: np.ndarray | None = None) -> np.ndarray:
        """An empty pool keyed from ``rng``; given ``robot_xy`` it is populated at once."""
        state = np.zeros(self.state_size)
        state[H_KEY] = float(rng.integers(2 ** 52))
        state[H_U_PEOPLE], state[H_U_VEHICLES] = rng.random(2)
        self.people(state)[:, P_LEADER] = -1.0
        self.vehicles(state)[:, V_DIR] = 1.0
        self.people(state)[:, P_DIR] = 1.0
        return state if robot_xy is None else self.populate(state, robot_xy)

    def _rng(self, state: np.ndarray, salt: int) -> np.random.Generator:
        return np.random.default_rng([int(state[H_KEY]), int(state[H_STEP]), salt])

    def place_person(self, state: np.ndarray, index: int, xy: np.ndarray,
                     vel: np.ndarray) -> np.ndarray:
        """A copy of ``state`` with person ``index`` walking alone at ``xy`` with ``vel``.

        A zero ``vel`` makes a person who stands still until something approaches.
        """
        if not 0 <= index < self.pool_size:
            raise ValueError(f"person index = {index!r}: pool has {self.pool_size} people")
        state = np.array(state, dtype=float)
        xy, vel = np.asarray(xy, dtype=float), np.asarray(vel, dtype=float)
        seg = self.roads.nearest(xy)
        t, n = self.roads.t[seg], self.roads.n[seg]
        direction = 1.0 if vel @ t >= 0.0 else -1.0
        speed = float(np.hypot(*vel))
        lateral = float((xy - self.roads.a[seg]) @ n)
        self.people(state)[index] = [1.0, xy[0], xy[1], vel[0], vel[1], seg, direction,
                                     direction * lateral, speed, WALK, -1.0, 0.0]
        return state

    # --- spawning -------------------------------------------------------------------------
    def _target(self, density: float, length: float, u: float, cap: int) -> int:
        return min(cap, int(math.floor(density * length + u)))

    def _draw_entry(self, robot: np.ndarray, robot_vel: np.ndarray | None, speed: float,
                    rng: np.random.Generator) -> tuple[int, np.ndarray, float] | None:
        """(seg, centreline point, dir) where a member moving at ``speed`` joins.

        ``robot_vel`` None: first population, anywhere in the radius, either way.
        Otherwise a respawn in the outer ring, entering the disk: the direction is
        kept with probability proportional to its inward speed relative to the
        moving robot, which is the flux a uniform crowd brings across the edge.
        """
        first = robot_vel is None
        r_in = SPAWN_CLEARANCE_M if first else RESPAWN_RING * self.spawn_radius_m
        top = 1.0 if first else speed + float(np.hypot(*robot_vel))
        for _ in range(16):
            hit = self.roads.sample(robot, r_in, self.spawn_radius_m, rng)
            if hit is None:
                return None
            seg, tau = hit
            centre = self.roads.a[seg] + self.roads.d[seg] * tau
            direction = 1.0 if rng.random() < 0.5 else -1.0
            inward = 1.0
            if not first:
                to_robot = robot - centre
                rel = direction * speed * self.roads.t[seg] - robot_vel
                inward = float(rel @ to_robot) / max(float(np.hypot(*to_robot)), 1e-9)
            if rng.random() * top < inward:
                return seg, centre, direction
        return None

    def _plan_group(self, robot: np.ndarray, robot_vel: np.ndarray | None, size: int,
                    speed: float, rng: np.random.Generator
                    ) -> tuple[int, np.ndarray, float, float, float] | None:
        """(seg, member positions, dir, lane, mode) for a new group, clear of the robot."""
        for _ in range(4):
            entry = self._draw_entry(robot, robot_vel, speed, rng)
            if entry is None:
                return None
            seg, centre, direction = entry
            usable, n = self.roads.usable[seg], self.roads.n[seg]
            e = rng.uniform(-1.0, 1.0) * usable
            if size == 3:
                e = float(np.clip(e, -usable + GROUP_SPACING_M, usable - GROUP_SPACING_M))
            mode, lane = WALK, direction * e
            if rng.random() < CROSS_SPAWN_PROB:
                e = usable if e >= 0.0 else -usable
                mode, lane = CROSS, -direction * e
            # Members abreast: the second towards the road centre, the third outside.
            inward = -np.sign(e) or 1.0
            lateral = e + GROUP_SPACING_M * inward * np.array([0.0, 1.0, -1.0][:size])
            members = centre[None, :] + lateral[:, None] * n[None, :]
            if np.all(np.hypot(*(members - robot).T) >= SPAWN_CLEARANCE_M):
                return seg, members, direction, lane, mode
        return None

    def _spawn_people(self, state: np.ndarray, robot: np.ndarray, robot_vel: np.ndarray | None,
                      length: float, rng: np.random.Generator) -> None:
        ppl = self.people(state)
        target = self._target(self.density_per_m, length, state[H_U_PEOPLE], self.pool_size)
        mu, sd = self.walking_speed
        while True:
            free = np.flatnonzero(ppl[:, P_ACTIVE] < 0.5)
            deficit = min(target - (self.pool_size - len(free)), len(free))
            if deficit <= 0:
                return
            size = 1
            if deficit >= 2 and rng.random() < self.group_prob:
                size = min(deficit, 2 + int(rng.integers(2)))
            speed = float(np.clip(rng.normal(mu, sd), SPEED_MIN, SPEED_MAX))
            plan = self._plan_group(robot, robot_vel, size, speed, rng)
            if plan is None:
                return
            seg, members, direction, lane, mode = plan
            v = speed * direction * self.roads.t[seg]
            n = self.roads.n[seg]
            leader = int(free[0])
            for k, p in enumerate(members):
                # The slot is the offset to the left of the leader's walking direction.
                slot = direction * float((p - members[0]) @ n)
                ppl[free[k]] = [1.0, p[0], p[1], v[0], v[1], seg, direction, lane, speed, mode,
                                -1.0 if k == 0 else leader, slot]

    def _vehicle_lateral(self, seg: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Lateral offset of a cart keeping to the right edge of its direction of travel."""
        off = 0.5 * self.roads.width[seg] - VEHICLE_HALF_WIDTH_M - VEHICLE_EDGE_GAP_M
        return -direction * np.maximum(off, 0.0)

    def _spawn_vehicles(self, state: np.ndarray, robot: np.ndarray,
                        robot_vel: np.ndarray | None, length: float,
                        rng: np.random.Generator) -> None:
        veh = self.vehicles(state)
        target = self._target(self.vehicle_density_per_m, length, state[H_U_VEHICLES],
                              self.vehicle_pool_size)
        missing = max(0, target - int(veh[:, V_ACTIVE].sum()))
        for i in np.flatnonzero(veh[:, V_ACTIVE] < 0.5)[:missing]:
            cruise = max(VEHICLE_SPEED_MIN, rng.normal(self.vehicle_speed_mean,
                                                       VEHICLE_SPEED_STD))
            entry = self._draw_entry(robot, robot_vel, cruise, rng)
            if entry is None:
                return
            seg, centre, direction = entry
            pos = centre + self.roads.n[seg] * self._vehicle_lateral(seg, direction)
            if np.hypot(*(pos - robot)) < SPAWN_CLEARANCE_M + VEHICLE_HALF_LENGTH_M:
                continue
            tx, ty = direction * self.roads.t[seg]
            veh[i] = [1.0, pos[0], pos[1], math.atan2(ty, tx), cruise, cruise, seg, direction]

    def populate(self, state: np.ndarray, robot_xy: np.ndarray) -> np.ndarray:
        """Fill the pool to the expected count on roads in the radius, clear of the robot."""
        state = np.array(state, dtype=float)
        rng = self._rng(state, 1)
        robot = np.asarray(robot_xy, dtype=float)
        length = self.roads.length_within(robot, self.spawn_radius_m)
        self._spawn_people(state, robot, None, length, rng)
        self._spawn_vehicles(state, robot, None, length, rng)
        state[H_POPULATED] = 1.0
        return state

    # --- dynamics -------------------------------------------------------------------------
    def step(self, state: np.ndarray, dt: float, robot_xy: np.ndarray, robot_yaw: float,
             robot_v: float, rng: np.random.Generator | None = None,
             now: float | None = None) -> np.ndarray:
        """The state ``dt`` seconds later, given the robot pose and forward speed.

        ``rng`` overrides the Generator derived from (stream key, step index), which
        is what makes a run repeatable however often outputs are evaluated. ``now``
        sets the clock of the new state (a simulator's event time); by default the
        clock advances by ``dt``.
        """
        state = np.array(state, dtype=float)
        robot = np.asarray(robot_xy, dtype=float)
        if state[H_POPULATED] < 0.5:
            state = self.populate(state, robot)
        rng = self._rng(state, 0) if rng is None else rng
        state[H_U_AGE] += dt
        if state[H_U_AGE] >= COUNT_DITHER_PERIOD_S:
            state[H_U_AGE] = 0.0
            state[H_U_PEOPLE], state[H_U_VEHICLES] = rng.random(2)
        robot_vel = float(robot_v) * np.array([math.cos(robot_yaw), math.sin(robot_yaw)])
        self._step_people(state, dt, robot, robot_vel, rng)
        self._step_vehicles(state, dt, robot, float(robot_v), rng)
        length = self.roads.length_within(robot, self.spawn_radius_m)
        self._spawn_people(state, robot, robot_vel, length, rng)
        self._spawn_vehicles(state, robot, robot_vel, length, rng)
        state[H_STEP] += 1.0
        state[H_CLOCK] = state[H_CLOCK] + dt if now is None else now
        ppl = self.people(state)
        self.proximity.observe(state[H_CLOCK], dt, robot, robot_yaw,
                               ppl[ppl[:, P_ACTIVE] > 0.5][:, [P_X, P_Y]])
        return state

    def _obstacles(self, state: np.ndarray, robot: np.ndarray,
                   robot_v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Movers people step aside from: the robot, then active carts (pos, vel, radius)."""
        veh = self.vehicles(state)
        on = veh[:, V_ACTIVE] > 0.5
        yaw, speed = veh[on, V_YAW], veh[on, V_SPEED]
        pos = np.vstack([robot[None, :], veh[on][:, [V_X, V_Y]]])
        vel = np.vstack([robot_v[None, :],
                         np.stack([speed * np.cos(yaw), speed * np.sin(yaw)], axis=1)])
        radius = np.concatenate([[ROBOT_RADIUS_M], np.full(int(on.sum()), VEHICLE_RADIUS_M)])
        return pos, vel, radius

    def _robot_reaction(self, robot_v: np.ndarray) -> float:
        """Late for a moving robot (it must still avoid people), early for a stopped one."""
        if np.hypot(robot_v[0], robot_v[1]) < STOPPED_ROBOT_SPEED:
            return max(self.reaction_distance_m, STOPPED_ROBOT_REACTION_M)
        return self.reaction_distance_m

    def _step_people(self, state: np.ndarray, dt: float, robot: np.ndarray,
                     robot_v: np.ndarray, rng: np.random.Generator) -> None:
        ppl = self.people(state)
        act = np.flatnonzero(ppl[:, P_ACTIVE] > 0.5)
        if len(act) == 0:
            return
        rows = ppl[act]
        # Followers whose leader has gone walk on alone from where they are.
        lead = rows[:, P_LEADER].astype(int)
        orphan = (lead >= 0) & (ppl[np.maximum(lead, 0), P_ACTIVE] < 0.5)
        rows[orphan, P_LEADER] = -1.0
        pos, vel = rows[:, [P_X, P_Y]], rows[:, [P_VX, P_VY]]
        seg, direction = rows[:, P_SEG].astype(int), rows[:, P_DIR]
        t, n, _, e = self.roads.frame(seg, pos)
        speed = rows[:, P_SPEED]
        e_goal = direction * rows[:, P_LANE]
        crossing = rows[:, P_MODE] == CROSS
        lateral = np.where(crossing, np.sign(e_goal - e) * speed,
                           np.minimum(np.maximum(LANE_GAIN * (e_goal - e), -LANE_SPEED_MAX),
                                      LANE_SPEED_MAX))
        along = np.where(crossing, CROSS_ALONG, 1.0) * speed * direction
        v_des = along[:, None] * t + lateral[:, None] * n
        # Group members walk abreast of their leader.
        follow = np.flatnonzero(rows[:, P_LEADER] >= 0)
        if len(follow):
            row_of = np.zeros(self.pool_size, dtype=int)
            row_of[act] = np.arange(len(act))
            lk = row_of[rows[follow, P_LEADER].astype(int)]
            lv = v_des[lk]
            lv_n = np.hypot(lv[:, 0], lv[:, 1])[:, None]
            side = np.stack([-lv[:, 1], lv[:, 0]], axis=1) / np.maximum(lv_n, 1e-6)
            goal = pos[lk] + rows[follow, P_SLOT][:, None] * side
            pull = GROUP_GAIN * (goal - pos[follow])
            v_des[follow] = lv + _clip_norm(pull, LANE_SPEED_MAX * 2.0)
            rows[follow, P_SEG], rows[follow, P_DIR] = rows[lk, P_SEG], rows[lk, P_DIR]
            rows[follow, P_LANE] = rows[lk, P_LANE]
        o_pos, o_vel, o_rad = self._obstacles(state, robot, robot_v)
        n_o, n_p = len(o_pos), len(pos)
        # The reaction distance is from the robot's centre; for a cart, from a
        # robot-sized circle inside the cart's edge. Other people come last.
        movers = _Movers(
            pos=np.vstack([o_pos, pos]), vel=np.vstack([o_vel, vel]),
            shrink=np.concatenate([o_rad - ROBOT_RADIUS_M, np.zeros(n_p)]),
            reaction=np.concatenate([[self._robot_reaction(robot_v)],
                                     np.full(n_o - 1, self.reaction_distance_m),
                                     np.full(n_p, PP_REACTION_M)]),
            speed=np.concatenate([np.full(n_o, ASIDE_SPEED), np.full(n_p, PP_ASIDE_SPEED)]),
            ramp=np.concatenate([np.full(n_o, ASIDE_RAMP_M), np.full(n_p, PP_ASIDE_RAMP_M)]))
        aside, reacting = _social_force(pos, vel, movers, n_o)
        v_des += aside
        v_des = _clip_norm(v_des, MAX_PERSON_SPEED)
        vel = vel + (v_des - vel) * min(1.0, dt / RELAX_TIME_S)
        pos = pos + vel * dt
        rows[:, P_X], rows[:, P_Y], rows[:, P_VX], rows[:, P_VY] = pos[:, 0], pos[:, 1], \
            vel[:, 0], vel[:, 1]
        alone = rows[:, P_LEADER] < 0
        seg = rows[:, P_SEG].astype(int)
        direction = rows[:, P_DIR]
        _, _, s_along, e = self.roads.frame(seg, pos)
        usable = self.roads.usable[seg]
        # A person pushed aside keeps the new line instead of stepping back in front.
        keep = reacting & alone & ~crossing
        rows[keep, P_LANE] = np.minimum(np.maximum(direction[keep] * e[keep], -usable[keep]),
                                        usable[keep])
        done = crossing & (np.abs(direction * rows[:, P_LANE] - e) < CROSS_DONE_M)
        rows[done, P_MODE] = WALK
        start = alone & ~crossing & (rng.random(len(act)) < self.cross_rate_per_s * dt)
        far_side = -np.sign(e[start]) * rng.uniform(0.3, 0.9, int(start.sum())) * usable[start]
        rows[start, P_LANE] = direction[start] * np.where(far_side == 0.0, usable[start], far_side)
        rows[start, P_MODE] = CROSS
        new_seg, new_dir = self.roads.advance(seg, direction, s_along, rng)
        rows[alone, P_SEG], rows[alone, P_DIR] = new_seg[alone], new_dir[alone]
        gone = (np.hypot(*(pos - robot).T) > self.spawn_radius_m + EXIT_HYSTERESIS_M)
        rows[gone, P_ACTIVE] = 0.0
        ppl[act] = rows

    def _step_vehicles(self, state: np.ndarray, dt: float, robot: np.ndarray,
                       robot_speed: float, rng: np.random.Generator) -> None:
        veh = self.vehicles(state)
        act = np.flatnonzero(veh[:, V_ACTIVE] > 0.5)
        if len(act) == 0:
            return
        rows = veh[act]
        ppl = self.people(state)
        others = np.vstack([robot[None, :], ppl[ppl[:, P_ACTIVE] > 0.5][:, [P_X, P_Y]],
                            rows[:, [V_X, V_Y]]])
        seg, direction = rows[:, V_SEG].astype(int), rows[:, V_DIR]
        pos = rows[:, [V_X, V_Y]]
        t, n, s_along, _ = self.roads.frame(seg, pos)
        # Pure pursuit of a point ahead on the cart's lane.
        goal = (self.roads.a[seg] + t * (s_along + direction * VEHICLE_LOOKAHEAD_M)[:, None]
                + n * self._vehicle_lateral(seg, direction)[:, None] - pos)
        turn = np.arctan2(goal[:, 1], goal[:, 0]) - rows[:, V_YAW]
        turn = (turn + np.pi) % (2.0 * np.pi) - np.pi
        max_turn = VEHICLE_YAW_RATE * dt
        yaw = rows[:, V_YAW] + np.minimum(np.maximum(turn, -max_turn), max_turn)
        h = np.column_stack([np.cos(yaw), np.sin(yaw)])
        rel = others[None, :, :] - pos[:, None, :]
        fwd = rel[..., 0] * h[:, None, 0] + rel[..., 1] * h[:, None, 1]
        lat = rel[..., 1] * h[:, None, 0] - rel[..., 0] * h[:, None, 1]
        in_lane = (fwd > 0.1) & (np.abs(lat) < VEHICLE_BRAKE_HALF_WIDTH_M)
        blocked = np.any(in_lane & (fwd < VEHICLE_HALF_LENGTH_M + VEHICLE_BRAKE_DIST_M), axis=1)
        # A cart facing a waiting robot backs off until it is well clear:
        # stopping alone would deadlock with a robot that waits for the cart.
        # It backs straight out, over a wider zone than it brakes for, so that
        # turning while reversing cannot swing it back into the robot's path.
        yields = ((abs(robot_speed) < STOPPED_ROBOT_SPEED) & (fwd[:, 0] > 0.1)
                  & (np.abs(lat[:, 0]) < VEHICLE_BRAKE_HALF_WIDTH_M + VEHICLE_YIELD_EXTRA_M)
                  & (fwd[:, 0] < VEHICLE_HALF_LENGTH_M + VEHICLE_BRAKE_DIST_M
                     + VEHICLE_YIELD_EXTRA_M))
        yaw = np.where(yields, rows[:, V_YAW], yaw)
        h = np.column_stack([np.cos(yaw), np.sin(yaw)])
        want = np.where(yields, -VEHICLE_YIELD_SPEED, np.where(blocked, 0.0, rows[:, V_CRUISE]))
        dv = VEHICLE_ACCEL * dt
        speed = rows[:, V_SPEED] + np.minimum(np.maximum(want - rows[:, V_SPEED], -dv), dv)
        pos = pos + speed[:, None] * h * dt
        along = np.einsum("ij,ij->i", pos - self.roads.a[seg], t)
        seg, direction = self.roads.advance(seg, direction, along, rng)
        far = np.hypot(*(pos - robot).T) > self.spawn_radius_m + VEHICLE_EXIT_HYSTERESIS_M
        rows[:, V_ACTIVE] = (~far).astype(float)
        rows[:, V_X], rows[:, V_Y], rows[:, V_YAW], rows[:, V_SPEED] = (pos[:, 0], pos[:, 1],
                                                                          yaw, speed)
        rows[:, V_SEG], rows[:, V_DIR] = seg, direction
        veh[act] = rows

    # --- output ---------------------------------------------------------------------------
    def snapshot(self, state: np.ndarray, stamp: float | None = None) -> CrowdSnapshot:
        """Active people as (x, y, radius) circles and carts as oriented boxes.

        ``stamp`` defaults to the state's clock (the time of the last step).
        """
        ppl, veh = self.people(state), self.vehicles(state)
        p = ppl[ppl[:, P_ACTIVE] > 0.5]
        v = veh[veh[:, V_ACTIVE] > 0.5]
        people = np.column_stack([p[:, P_X], p[:, P_Y], np.full(len(p), PERSON_RADIUS_M)])
        cos, sin = np.cos(v[:, V_YAW]), np.sin(v[:, V_YAW])
        vehicles = np.column_stack([v[:, V_X], v[:, V_Y], v[:, V_YAW],
                                    np.full(len(v), VEHICLE_HALF_LENGTH_M),
                                    np.full(len(v), VEHICLE_HALF_WIDTH_M)])
        return CrowdSnapshot(
            stamp=self.clock(state) if stamp is None else float(stamp),
            people=people, people_vel=p[:, [P_VX, P_VY]].copy(), vehicles=vehicles,
            vehicles_vel=np.column_stack([v[:, V_SPEED] * cos, v[:, V_SPEED] * sin]))


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    norm = np.hypot(v[:, 0], v[:, 1])
    return v * np.minimum(1.0, limit / np.maximum(norm, 1e-9))[:, None]


@dataclass(frozen=True)
class _Movers:
    """Whatever people step aside from, one row each, with its reaction rule."""

    pos: np.ndarray
    vel: np.ndarray
    shrink: np.ndarray
    reaction: np.ndarray
    speed: np.ndarray
    ramp: np.ndarray


def _social_force(pos: np.ndarray, vel: np.ndarray, movers: _Movers,
                  n_obstacles: int) -> tuple[np.ndarray, np.ndarray]:
    """Social-force change of desired velocity of people at ``pos`` (§4.2); who reacted.

    A mover closer than its ``reaction`` distance (centre distance less
    ``shrink``) and closing in pushes a person perpendicular to their relative
    velocity, away from its line of approach, at up to its ``speed``, reached
    ``ramp`` metres inside the reaction distance. Dead ahead, people keep to
    their right of the relative motion, so two walkers meeting head-on part.
    Movers after the first ``n_obstacles`` are the people themselves, who also
    repel each other lightly, A exp(-gap / B), so they do not overlap.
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
    close = (m >= n_obstacles) & (c < PP_CUTOFF_M)
    push = PP_STRENGTH * np.exp(-np.maximum(c - 2.0 * PERSON_RADIUS_M, 0.0) / PP_RANGE_M)
    np.add.at(dv, i[close], (push[close] / c[close])[:, None] * d[close])
    closing = np.einsum("ij,ij->i", d, u) / c
    keep = closing > MIN_CLOSING_SPEED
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
