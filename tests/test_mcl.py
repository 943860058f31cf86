"""Monte-Carlo localization on the topological map (§3.1, Eqs. 1 and 4).

The truth is a simulated drive along the real ATHL route of the campus map;
the observations are made from it here: fused odometry at 15 Hz (2% distance
noise, 2° heading noise), gist segment likelihoods at 30 Hz over all the
map's segments (softmax of a +2 logit on the true segment plus N(0, 1)
logit noise: the true segment is the top one in only about 64% of the
frames), and landmark matches every 3 s at the true position ± 0.3 m,
published 3 s after their frame with the odometry offset (§3.1). Errors are
graph distances between the estimate and the truth (§4.1), averaged over
30-sample windows as in DESIGN.md "Evaluation".
"""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from beobot_drake.localization.localization_config import MclConfig
from beobot_drake.localization.mcl import Particles, TopologicalMcl
from beobot_drake.messages import LandmarkMatch, Odometry, SegmentLikelihood
from beobot_drake.systems.mcl import MonteCarloLocalizer
from beobot_drake.timing_config import periodic
from beobot_drake.world.loaded_world import LoadedWorld
from beobot_drake.world.topological_map import Route, TopologicalMap

RATE = 30  # MCL steps per second
LANDMARK_PERIOD = 3 * RATE  # steps between landmark frames, and their matching latency
WINDOW = 30  # samples per error window


@pytest.fixture(scope="module")
def route(world: LoadedWorld) -> Route:
    return world.route("ATHL")


@pytest.fixture(scope="module")
def segment_ids(world: LoadedWorld) -> tuple[str, ...]:
    """Every segment of the map: the classifier's classes."""
    return tuple(world.topo.segments)


@dataclass
class Run:
    topo: TopologicalMap
    route: Route
    s_true: np.ndarray
    s_est: np.ndarray
    segment_true: np.ndarray
    segment_est: np.ndarray

    @property
    def errors(self) -> np.ndarray:
        return self.topo.graph_distance(self.route, self.s_est, self.s_true)

    def window_errors(self) -> np.ndarray:
        n = len(self.s_true) // WINDOW * WINDOW
        return self.errors[:n].reshape(-1, WINDOW).mean(axis=1)


def truth(route: Route, steps: int, start_s: float, kidnap_step: int | None,
          kidnap_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc length per step at 0.8 m/s ± 20% (slow sine), teleported once if asked,
    and the distance driven (the odometry's truth)."""
    t = np.arange(steps) / RATE
    ds = 0.8 / RATE * (1.0 + 0.2 * np.sin(t / 7.0))
    s = start_s + np.cumsum(ds)
    if kidnap_step is not None:
        s[kidnap_step:] += kidnap_m
    return np.clip(s, 0.0, route.length), np.cumsum(ds)


def simulate(world: LoadedWorld, seed: int, seconds: float, *, config: MclConfig | None = None,
             landmarks: bool = True, start_s: float = 0.0, kidnap_step: int | None = None,
             kidnap_m: float = 0.0, wrong: dict[int, float] | None = None) -> Run:
    """``wrong`` maps a landmark frame's number (0, 1, ...) to how far (m) its match
    is put from the truth: a look-alike."""
    route, segment_ids = world.route("ATHL"), tuple(world.topo.segments)
    steps = int(seconds * RATE)
    s_true, driven = truth(route, steps, start_s, kidnap_step, kidnap_m)
    rng = np.random.default_rng(seed)
    mcl = TopologicalMcl(route, config or MclConfig())
    particles = mcl.initial(rng, start_s)
    k_true, _ = route.segment_at(s_true)
    xy_true, heading_true = route.point_at(s_true)
    true_col = np.array([segment_ids.index(route.segments[k]) for k in k_true])
    logits = rng.standard_normal((steps, len(segment_ids)))
    logits[np.arange(steps), true_col] += 2.0
    probs = np.exp(logits)
    probs /= probs.sum(axis=1, keepdims=True)
    odo, odo_prev = 0.0, 0.0
    pending: list[tuple[float, np.ndarray, str, float]] = []
    s_est = np.empty(steps)
    k_est = np.empty(steps, dtype=int)
    for i in range(steps):
        t = i / RATE
        delta_d = heading = None
        if i % 2 == 0:
            step_d = driven[i] - (driven[i - 2] if i >= 2 else 0.0)
            odo += step_d * (1.0 + 0.02 * rng.standard_normal())
            delta_d, odo_prev = odo - odo_prev, odo
            heading = heading_true[i] + math.radians(2.0) * rng.standard_normal()
        match = None
        if landmarks:
            if i % LANDMARK_PERIOD == 0:
                s_seen = s_true[i] + (wrong or {}).get(i // LANDMARK_PERIOD, 0.0)
                xy_seen = route.point_at(s_seen)[0] if s_seen != s_true[i] else xy_true[i]
                pending.append((t, xy_seen + 0.3 * rng.standard_normal(2),
                                route.segments[route.segment_at(s_seen)[0]], odo))
            if pending and i - round(pending[0][0] * RATE) >= LANDMARK_PERIOD:
                t0, xy, sid, odo0 = pending.pop(0)
                match = LandmarkMatch(t0, i, sid, float(xy[0]), float(xy[1]), odo - odo0, 0.9)
        est, particles = mcl.update(particles, rng, t, delta_d=delta_d, heading=heading,
                                    segments=SegmentLikelihood(t, segment_ids, probs[i]),
                                    landmark=match)
        s_est[i], k_est[i] = est.s, est.segment
    return Run(world.topo, route, s_true, s_est, k_true, k_est)


def converged_window(window_err: np.ndarray, start: int, tol: float, hold: int = 10) -> int:
    """First window from ``start`` after which ``hold`` windows all stay below ``tol``."""
    ok = window_err < tol
    for i in range(start, len(ok) - hold + 1):
        if ok[i:i + hold].all():
            return i
    raise AssertionError(f"never converged to < {tol} m; window errors from {start}: "
                         f"{np.round(window_err[start:], 1)}")


def travelled(run: Run, from_window: int, to_window: int) -> float:
    """Distance driven between two windows (the kidnap itself excluded)."""
    s = run.s_true
    a, b = from_window * WINDOW, to_window * WINDOW
    steps = np.diff(s[a:b + 1])
    return float(np.sum(steps[np.abs(steps) < 1.0]))


def test_converges_from_the_known_start(world):
    run = simulate(world, seed=1, seconds=330.0)
    err = run.errors
    print(f"known start: median {np.median(err):.2f} m, p90 {np.percentile(err, 90):.2f} m "
          f"over {run.s_true[-1]:.0f} m")
    assert np.median(err) < 0.5
    assert np.median(run.window_errors()) < 0.5


def convergence_distances(runs: list[Run], start: int, tol: float) -> list[float]:
    """Distance driven from window ``start`` until converged, inf if never."""
    out = []
    for run in runs:
        try:
            out.append(travelled(run, start, converged_window(run.window_errors(), start, tol)))
        except AssertionError:
            out.append(math.inf)
    return out


def test_recovers_from_a_kidnap(world):
    # §4.1 reports that the system "cannot quickly correct a sizeable steady-state error":
    # with σ = 5% of the map diagonal (16 m here) a cloud that collapsed 10 m off the
    # truth moves slowly. So four seeded runs, of which at least three must recover.
    kidnap_window = 100
    runs = [simulate(world, seed=seed, seconds=280.0, kidnap_step=kidnap_window * WINDOW,
                     kidnap_m=60.0) for seed in range(4)]
    assert all(r.window_errors()[kidnap_window] > 50.0 for r in runs)  # they did get lost
    d5 = convergence_distances(runs, kidnap_window, tol=5.0)
    d2 = convergence_distances(runs, kidnap_window, tol=2.0)
    print(f"kidnap by 60 m: driven until within 5 m {np.round(d5, 1)}, "
          f"within 2 m {np.round(d2, 1)} m")
    assert sum(d < 120.0 for d in d2) >= 3


def test_tracks_the_segment_without_landmarks(world):
    run = simulate(world, seed=3, seconds=300.0, landmarks=False)
    hit = np.mean(run.segment_est == run.segment_true)
    print(f"no landmarks: right segment in {100 * hit:.1f}% of the steps, "
          f"median error {np.median(run.errors):.2f} m")
    assert hit >= 0.90


def test_uniform_initialization_converges(world):
    runs = [simulate(world, seed=seed, seconds=300.0, config=MclConfig(init_mode="uniform"))
            for seed in range(4)]
    assert all(r.window_errors()[0] > 5.0 for r in runs)  # they did start spread out
    dist = convergence_distances(runs, 0, tol=2.0)
    print(f"uniform initialization: driven until within 2 m {np.round(dist, 1)} m")
    assert sum(d < 200.0 for d in dist) >= 3


def test_same_seed_same_run(world):
    a, b = simulate(world, seed=5, seconds=20.0), simulate(world, seed=5, seconds=20.0)
    c = simulate(world, seed=6, seconds=20.0)
    np.testing.assert_array_equal(a.s_est, b.s_est)
    assert not np.array_equal(a.s_est, c.s_est)


def test_particles_are_immutable_and_crossing_keeps_excess(route):
    rng = np.random.default_rng(0)
    mcl = TopologicalMcl(route, MclConfig(motion_sigma_m=0.0, dead_reckoning_fraction=0.0))
    boundary = route.segment_s[1]
    p0 = mcl.initial(rng, boundary - 1.0)
    with pytest.raises(ValueError):
        p0.s[0] = 3.0
    p1 = mcl.move(p0, 3.0, None, rng)
    k, frac = mcl.segment_fraction(p1)
    # 2 m of excess carry into segment 1, normalized by its length (§3.1).
    np.testing.assert_allclose(frac, 2.0 / (route.segment_s[2] - boundary))
    assert (k == 1).all() and (p0.s == boundary - 1.0).all()
    # Past the goal, "we leave the particle at the end".
    end = mcl.move(p1, 1e4, None, rng)
    assert (end.s == route.length).all()


def test_eq1_and_eq4_weights(route, segment_ids):
    mcl = TopologicalMcl(route, MclConfig())
    s = np.array([10.0, 150.0, 150.0, 250.0])
    p = Particles(s, np.full(4, 0.25))
    probs = np.zeros(len(segment_ids))
    probs[segment_ids.index(route.segments[0])] = 0.6
    probs[segment_ids.index(route.segments[1])] = 0.3
    probs[segment_ids.index(route.segments[2])] = 0.1
    w = mcl.weigh_segments(p, SegmentLikelihood(0.0, segment_ids, probs)).w
    # Eq. 1: φ_k / Σφ · φ_k = φ_k² for a normalized likelihood.
    np.testing.assert_allclose(w, np.array([0.36, 0.09, 0.09, 0.01]) / 0.55)
    xy, _ = route.point_at(148.0)
    match = LandmarkMatch(0.0, 7, route.segments[1], float(xy[0]), float(xy[1]), 2.0, 0.9)
    assert mcl.landmark_location(match) == pytest.approx(150.0, abs=1e-6)
    w4 = mcl.weigh_landmark(p, match).w
    sigma = math.hypot(mcl.landmark_sigma, 0.1)  # offset 2 m: dead-reckoning 10 cm
    eps = mcl.config.landmark_outlier_prob
    expected = np.array([eps + (1 - eps) * math.erfc(abs(x - 150.0) / (sigma * math.sqrt(2)))
                         for x in s])
    np.testing.assert_allclose(w4, expected / expected.sum())
    other = LandmarkMatch(0.0, 8, "LIBR_1", 0.0, 0.0, 0.0, 0.9)
    assert mcl.weigh_landmark(p, other) is p  # a landmark off this route says nothing here
    with pytest.raises(ValueError, match="ATHL_1"):
        mcl.weigh_segments(p, SegmentLikelihood(0.0, ("LIBR_1",), np.array([1.0])))


def test_bad_config_is_rejected(route):
    with pytest.raises(ValueError, match="init_mode"):
        TopologicalMcl(route, MclConfig(init_mode="gps"))
    with pytest.raises(ValueError, match="num_particles"):
        TopologicalMcl(route, MclConfig(num_particles=1))
    with pytest.raises(ValueError, match="estimate_mode = 'mean'"):
        TopologicalMcl(route, MclConfig(estimate_mode="mean"))


def test_system_applies_each_observation_once(route, segment_ids):
    builder = DiagramBuilder()
    mcl = builder.AddSystem(MonteCarloLocalizer(
        route=route, config=MclConfig(init_mode="uniform"), timing=periodic(30.0), seed=3))
    odo = builder.AddSystem(ConstantValueSource(Value[object](
        Odometry(0.0, float(route.headings[0]), 0.0, 0.0, 0.0, 0.0, 0.0))))
    # A mild likelihood: one application leaves the effective sample size above N / 2.
    phi = np.full(len(segment_ids), 0.08)
    phi[segment_ids.index(route.segments[0])] = 0.12
    seg = builder.AddSystem(ConstantValueSource(Value[object](
        SegmentLikelihood(0.0, segment_ids, phi / phi.sum()))))
    builder.Connect(odo.get_output_port(), mcl.GetInputPort("odometry"))
    builder.Connect(seg.get_output_port(), mcl.GetInputPort("segment_likelihood"))
    sim = Simulator(builder.Build())
    sim.AdvanceTo(1.0)  # 30 triggers
    ctx = mcl.GetMyContextFromRoot(sim.get_context())
    p = mcl.particles(ctx)
    k, _ = route.segment_at(p.s)
    # Eq. 1 applied exactly once (not 30 times): weights ∝ φ_k².
    expected = np.where(k == 0, 0.12, 0.08) ** 2
    np.testing.assert_allclose(p.w, expected / expected.sum())
    est = mcl.GetOutputPort("location").Eval(ctx).value
    assert est.segment == 0 and not est.valid  # spread out: not converged


def test_cluster_mean_estimate_is_more_accurate_than_the_best_particle(world):
    # Right after a match the best particle is the one nearest the match, with
    # the match's own error; the cluster's weighted mean also keeps the odometry.
    best, mean = (np.median(simulate(world, seed=seed, seconds=200.0,
                                     config=MclConfig(estimate_mode=mode)).window_errors())
                  for seed, mode in ((0, "best_particle"), (0, "cluster_mean")))
    print(f"window error median: best particle {best:.3f} m, cluster mean {mean:.3f} m")
    assert mean < 0.75 * best


def test_look_alike_matches_do_not_move_a_converged_cloud(world):
    # ATHL's full run: landmark #1471 matched 4.7 m and then 8.2 m after where it
    # was recorded, 4 s apart, and the estimate jumped 6.9 m back for 8 s. The
    # same two wrong matches here, at frames 20 and 21 (t = 60 and 63 s).
    wrong = {20: -4.7, 21: -8.2}
    runs = {eps: simulate(world, seed=seed, seconds=90.0, wrong=wrong,
                          config=MclConfig(landmark_outlier_prob=eps))
            for seed, eps in ((1, 0.02), (1, 0.0))}
    worst = {eps: float(r.window_errors()[60:].max()) for eps, r in runs.items()}
    print(f"worst window error after the look-alikes: robust {worst[0.02]:.2f} m, "
          f"Eq. 4 as written {worst[0.0]:.2f} m")
    assert worst[0.0] > 4.0  # the paper's Eq. 4 follows the look-alike
    assert worst[0.02] < 1.0
