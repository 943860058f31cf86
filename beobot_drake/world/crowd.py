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

Every parameter is a field of ``CrowdConfig`` (``world/world_config.py``), so
``--set crowd_model.<field>=...`` reaches it. The parts live beside this file:
the state layout and body sizes (``crowd_state.py``), the road network
(``road_net.py``), the social force (``social_force.py``) and the carts'
driving (``service_vehicles.py``); this file keeps the pool, its spawning
and the people's walk.
"""

from __future__ import annotations

import math

import numpy as np

from beobot_drake.world.crowd_proximity import CrowdProximityLog
from beobot_drake.world.crowd_snapshot import CrowdSnapshot
from beobot_drake.world.crowd_state import (
    CROSS,
    H_CLOCK,
    H_KEY,
    H_POPULATED,
    H_STEP,
    H_U_AGE,
    H_U_PEOPLE,
    H_U_VEHICLES,
    HEADER_SIZE,
    P_ACTIVE,
    P_DIR,
    P_LANE,
    P_LEADER,
    P_MODE,
    P_SEG,
    P_SLOT,
    P_SPEED,
    P_VX,
    P_VY,
    P_X,
    P_Y,
    PERSON_FIELDS,
    PERSON_RADIUS_M,
    ROBOT_RADIUS_M,
    V_ACTIVE,
    V_DIR,
    V_SPEED,
    V_X,
    V_Y,
    V_YAW,
    VEHICLE_FIELDS,
    VEHICLE_HALF_LENGTH_M,
    VEHICLE_HALF_WIDTH_M,
    VEHICLE_RADIUS_M,
    WALK,
)
from beobot_drake.world.road_net import RoadNet, as_roads
from beobot_drake.world.service_vehicles import drive_vehicles, vehicle_lateral
from beobot_drake.world.social_force import Movers, clip_norm, social_force
from beobot_drake.world.world_config import CROWDS, ROUTES, CrowdConfig, validate_crowd_config

# Table I: pedestrian density, persons per metre of road.
TABLE1_DENSITY: dict[tuple[str, str], float] = {
    ("LIBR", "low"): 0.19, ("LIBR", "high"): 0.97,
    ("PROF", "low"): 0.06, ("PROF", "high"): 0.36,
    ("ATHL", "low"): 0.04, ("ATHL", "high"): 0.43,
}


def table1_density(route: str, crowd: str) -> float:
    """Table I pedestrian density (persons per metre) of ``route`` under ``crowd``."""
    if route not in ROUTES:
        raise ValueError(f"route = {route!r}: unknown route; valid routes: {', '.join(ROUTES)}")
    if crowd not in CROWDS:
        raise ValueError(f"crowd = {crowd!r}: must be one of {', '.join(CROWDS)}")
    return TABLE1_DENSITY[(route, crowd)]


class CrowdModel:
    """Pool of people and service vehicles around the robot (Table I, §4.2).

    ``roads`` are road polylines with widths, ``[(points (N, 2), width m), ...]``.
    ``config`` holds every other parameter (the defaults without one), and
    ``density_per_m`` is people per metre of road (see ``table1_density``;
    ``from_config`` resolves a Table I density).
    """

    def __init__(self, roads: list[tuple[np.ndarray, float]], config: CrowdConfig | None = None,
                 *, density_per_m: float) -> None:
        config = CrowdConfig() if config is None else config
        validate_crowd_config(config)
        if not (density_per_m >= 0.0 and math.isfinite(density_per_m)):
            raise ValueError(f"crowd_model.density_per_m = {density_per_m!r}: must be >= 0")
        self.config = config
        self.roads = RoadNet(as_roads(roads, config.edge_margin_m), config.edge_margin_m)
        self.density_per_m = float(density_per_m)
        self.pool_size = int(config.pool_size)
        self.vehicle_pool_size = int(config.vehicle_pool_size)
        self._p0 = HEADER_SIZE
        self._v0 = self._p0 + self.pool_size * len(PERSON_FIELDS)
        self.state_size = self._v0 + self.vehicle_pool_size * len(VEHICLE_FIELDS)
        # Side log for the evaluation (closest approach, time near people); never read here.
        self.proximity = CrowdProximityLog()

    @classmethod
    def from_config(cls, roads: list[tuple[np.ndarray, float]], config: CrowdConfig,
                    route: str, crowd: str) -> CrowdModel:
        """Build from ``CrowdConfig``; a non-positive ``density_per_m`` takes Table I's."""
        density = config.density_per_m if config.density_per_m > 0 else table1_density(route,
                                                                                         crowd)
        return cls(roads, config, density_per_m=density)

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
        c = self.config
        first = robot_vel is None
        r_in = c.spawn_clearance_m if first else c.respawn_ring * c.spawn_radius_m
        top = 1.0 if first else speed + float(np.hypot(*robot_vel))
        for _ in range(16):
            hit = self.roads.sample(robot, r_in, c.spawn_radius_m, rng)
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
        c = self.config
        for _ in range(4):
            entry = self._draw_entry(robot, robot_vel, speed, rng)
            if entry is None:
                return None
            seg, centre, direction = entry
            usable, n = self.roads.usable[seg], self.roads.n[seg]
            e = rng.uniform(-1.0, 1.0) * usable
            if size == 3:
                e = float(np.clip(e, -usable + c.group_spacing_m, usable - c.group_spacing_m))
            mode, lane = WALK, direction * e
            if rng.random() < c.cross_spawn_prob:
                e = usable if e >= 0.0 else -usable
                mode, lane = CROSS, -direction * e
            # Members abreast: the second towards the road centre, the third outside.
            inward = -np.sign(e) or 1.0
            lateral = e + c.group_spacing_m * inward * np.array([0.0, 1.0, -1.0][:size])
            members = centre[None, :] + lateral[:, None] * n[None, :]
            if np.all(np.hypot(*(members - robot).T) >= c.spawn_clearance_m):
                return seg, members, direction, lane, mode
        return None

    def _spawn_people(self, state: np.ndarray, robot: np.ndarray, robot_vel: np.ndarray | None,
                      length: float, rng: np.random.Generator) -> None:
        c = self.config
        ppl = self.people(state)
        target = self._target(self.density_per_m, length, state[H_U_PEOPLE], self.pool_size)
        mu, sd = c.walking_speed_mean, c.walking_speed_std
        while True:
            free = np.flatnonzero(ppl[:, P_ACTIVE] < 0.5)
            deficit = min(target - (self.pool_size - len(free)), len(free))
            if deficit <= 0:
                return
            size = 1
            if deficit >= 2 and rng.random() < c.group_prob:
                size = min(deficit, 2 + int(rng.integers(2)))
            speed = float(np.clip(rng.normal(mu, sd), c.speed_min, c.speed_max))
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

    def _spawn_vehicles(self, state: np.ndarray, robot: np.ndarray,
                        robot_vel: np.ndarray | None, length: float,
                        rng: np.random.Generator) -> None:
        c = self.config
        veh = self.vehicles(state)
        target = self._target(c.vehicle_density_per_m, length, state[H_U_VEHICLES],
                              self.vehicle_pool_size)
        missing = max(0, target - int(veh[:, V_ACTIVE].sum()))
        for i in np.flatnonzero(veh[:, V_ACTIVE] < 0.5)[:missing]:
            cruise = max(c.vehicle_speed_min, rng.normal(c.vehicle_speed_mean,
                                                       c.vehicle_speed_std))
            entry = self._draw_entry(robot, robot_vel, cruise, rng)
            if entry is None:
                return
            seg, centre, direction = entry
            pos = centre + self.roads.n[seg] * vehicle_lateral(self.roads, seg, direction, c)
            if np.hypot(*(pos - robot)) < c.spawn_clearance_m + VEHICLE_HALF_LENGTH_M:
                continue
            tx, ty = direction * self.roads.t[seg]
            veh[i] = [1.0, pos[0], pos[1], math.atan2(ty, tx), cruise, cruise, seg, direction]

    def populate(self, state: np.ndarray, robot_xy: np.ndarray) -> np.ndarray:
        """Fill the pool to the expected count on roads in the radius, clear of the robot."""
        c = self.config
        state = np.array(state, dtype=float)
        rng = self._rng(state, 1)
        robot = np.asarray(robot_xy, dtype=float)
        length = self.roads.length_within(robot, c.spawn_radius_m)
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
        c = self.config
        state = np.array(state, dtype=float)
        robot = np.asarray(robot_xy, dtype=float)
        if state[H_POPULATED] < 0.5:
            state = self.populate(state, robot)
        rng = self._rng(state, 0) if rng is None else rng
        state[H_U_AGE] += dt
        if state[H_U_AGE] >= c.count_dither_period_s:
            state[H_U_AGE] = 0.0
            state[H_U_PEOPLE], state[H_U_VEHICLES] = rng.random(2)
        robot_vel = float(robot_v) * np.array([math.cos(robot_yaw), math.sin(robot_yaw)])
        self._step_people(state, dt, robot, robot_vel, rng)
        self._step_vehicles(state, dt, robot, float(robot_v), rng)
        length = self.roads.length_within(robot, c.spawn_radius_m)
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
        c = self.config
        if np.hypot(robot_v[0], robot_v[1]) < c.stopped_robot_speed:
            return max(c.reaction_distance_m, c.stopped_robot_reaction_m)
        return c.reaction_distance_m

    def _step_people(self, state: np.ndarray, dt: float, robot: np.ndarray,
                     robot_v: np.ndarray, rng: np.random.Generator) -> None:
        c = self.config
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
                           np.minimum(np.maximum(c.lane_gain * (e_goal - e), -c.lane_speed_max),
                                      c.lane_speed_max))
        along = np.where(crossing, c.cross_along, 1.0) * speed * direction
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
            pull = c.group_gain * (goal - pos[follow])
            v_des[follow] = lv + clip_norm(pull, c.lane_speed_max * 2.0)
            rows[follow, P_SEG], rows[follow, P_DIR] = rows[lk, P_SEG], rows[lk, P_DIR]
            rows[follow, P_LANE] = rows[lk, P_LANE]
        o_pos, o_vel, o_rad = self._obstacles(state, robot, robot_v)
        n_o, n_p = len(o_pos), len(pos)
        # The reaction distance is from the robot's centre; for a cart, from a
        # robot-sized circle inside the cart's edge. Other people come last.
        movers = Movers(
            pos=np.vstack([o_pos, pos]), vel=np.vstack([o_vel, vel]),
            shrink=np.concatenate([o_rad - ROBOT_RADIUS_M, np.zeros(n_p)]),
            reaction=np.concatenate([[self._robot_reaction(robot_v)],
                                     np.full(n_o - 1, c.reaction_distance_m),
                                     np.full(n_p, c.pp_reaction_m)]),
            speed=np.concatenate([np.full(n_o, c.aside_speed), np.full(n_p, c.pp_aside_speed)]),
            ramp=np.concatenate([np.full(n_o, c.aside_ramp_m), np.full(n_p, c.pp_aside_ramp_m)]))
        aside, reacting = social_force(pos, vel, movers, n_o, c)
        v_des += aside
        v_des = clip_norm(v_des, c.max_person_speed)
        vel = vel + (v_des - vel) * min(1.0, dt / c.relax_time_s)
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
        done = crossing & (np.abs(direction * rows[:, P_LANE] - e) < c.cross_done_m)
        rows[done, P_MODE] = WALK
        start = alone & ~crossing & (rng.random(len(act)) < c.cross_rate_per_s * dt)
        far_side = -np.sign(e[start]) * rng.uniform(0.3, 0.9, int(start.sum())) * usable[start]
        rows[start, P_LANE] = direction[start] * np.where(far_side == 0.0, usable[start], far_side)
        rows[start, P_MODE] = CROSS
        new_seg, new_dir = self.roads.advance(seg, direction, s_along, rng)
        rows[alone, P_SEG], rows[alone, P_DIR] = new_seg[alone], new_dir[alone]
        gone = (np.hypot(*(pos - robot).T) > c.spawn_radius_m + c.exit_hysteresis_m)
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
        drive_vehicles(rows, others, robot, robot_speed, dt, self.roads, self.config, rng)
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
