"""Localization speed: ms per MCL update (N = 100) and per fused-odometry update.

§3.1: "the localization computation itself takes less than 1 ms"; the
project's target is 0.5 ms per MCL update. ``run()`` times, on the ATHL
route: a motion-only update (odometry), an update with a segment likelihood
(Eq. 1, the 30 Hz case), one that adds a landmark match (Eq. 4), each with
the estimate and the resampling test, and one Kalman update of the
odometry filter (encoders + IMU). Medians over many repetitions.
"""

import time

import numpy as np

from beobot_drake.localization.localization_config import MclConfig, OdometryConfig
from beobot_drake.localization.mcl import TopologicalMcl
from beobot_drake.localization.odometry_filter import OdometryFilter, OdometryState
from beobot_drake.messages import EncoderReading, ImuReading, LandmarkMatch, SegmentLikelihood
from beobot_drake.world.loaded_world import load_world


def _median_ms(fn, n: int) -> float:
    times = []
    for i in range(n):
        start = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def mcl_ms(n: int = 3000) -> dict:
    """Median ms per MCL update for the three observation mixes."""
    world = load_world("models/campus/campus.yaml")
    route = world.route("ATHL")
    ids = tuple(world.topo.segments)
    rng = np.random.default_rng(0)
    mcl = TopologicalMcl(route, MclConfig())
    state = {"p": mcl.initial(rng, 50.0)}
    probs = rng.dirichlet(np.ones(len(ids)))
    lik = SegmentLikelihood(0.0, ids, probs)
    xy, _ = route.point_at(52.0)
    match = LandmarkMatch(0.0, 0, route.segments[0], float(xy[0]), float(xy[1]), 2.0, 0.9)
    heading = float(route.headings[0])

    def step(**obs):
        def run(i: int) -> None:
            _, state["p"] = mcl.update(state["p"], rng, i / 30.0, **obs)
        return run

    return {
        "mcl_motion_ms": _median_ms(step(delta_d=0.05, heading=heading), n),
        "mcl_segment_ms": _median_ms(step(delta_d=0.05, heading=heading, segments=lik), n),
        "mcl_segment_landmark_ms": _median_ms(
            step(delta_d=0.05, heading=heading, segments=lik, landmark=match), n),
    }


def odometry_ms(n: int = 5000) -> float:
    """Median ms per odometry filter update (encoders + fresh IMU)."""
    f = OdometryFilter(OdometryConfig())
    state = {"s": f.update(OdometryState(), EncoderReading(0.0, 0, 0), ImuReading(0.0, 0.1, 0.0))}

    def run(i: int) -> None:
        t = (i + 1) / 15.0
        state["s"] = f.update(state["s"], EncoderReading(t, 400 * (i + 1), 410 * (i + 1)),
                              ImuReading(t, 0.1, 0.01))

    return _median_ms(run, n)


def run() -> dict:
    out = mcl_ms()
    out["odometry_ms"] = odometry_ms()
    out["mcl_target_ms"] = 0.5
    return out


if __name__ == "__main__":
    print(run())
