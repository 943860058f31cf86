"""Salient landmark matching module (§3.1, Figs. 4-5): about 3 s per search, skip when busy.

Triggered after the features module; a trigger that arrives while a search
is running is dropped (Fig. 5: 0.33 Hz). The search is
``beobot_drake.perception.landmark_matcher.match_landmark``, ordered by the
latest MCL ``location`` and ``segment_likelihood`` (either may be missing;
the latter port may stay unconnected).

Odometry offset (§3.1: "the system stores the accumulated odometry during
the landmark-matching process" and "adds the longitudinal movement offset
before sending the resulting location"). ``LandmarkMatch.offset_m`` is what
MCL adds, along the route, to the landmark's recorded position to get the
robot's position when it reads the match. It is the sum of

- the query camera's distance ahead of the landmark's recording position,
  from the match's scale (``MatchResult.view_offset_m``), and
- the distance driven from the frame's acquisition (``stamp``) to the
  release: the odometry speed at trigger times (trigger − stamp + the mean
  latency). The latency actually drawn is only known to the base class
  after ``compute``, so this is a prediction; its error, speed x latency
  jitter (0.66 m/s x 0.5 s ~ 0.3 m), is small next to Eq. 4's σ (5% of the
  map diagonal).

A search that finds nothing publishes nothing; the memory holds the matcher
busy until trigger + ``miss_hold_s`` (0.5 s), and triggers before then
return at once. A found match takes the declared ~3 s latency.
"""

import math

from beobot_drake.messages import LandmarkMatch, LocationEstimate, Odometry, SegmentLikelihood
from beobot_drake.perception.landmark_config import LandmarkConfig
from beobot_drake.perception.landmark_database import LandmarkDatabase
from beobot_drake.perception.landmark_matcher import match_landmark
from beobot_drake.perception.visual_features import VisualFeatures
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class LandmarkMatcher(TimedModule):
    """Outputs ``landmark_match`` (localization.observations.LandmarkMatch).

    ``timing`` is ``config.timing`` resolved to a period by the schedule.

    .. pydrake_system::

        name: LandmarkMatcher
        input_ports:
        - visual_features
        - odometry
        - location
        - segment_likelihood
        output_ports:
        - landmark_match
    """

    NAME = "landmark_matcher"
    SUBSYSTEM = "localization"
    OUTPUT = "landmark_match"

    def __init__(self, *, database: LandmarkDatabase, config: LandmarkConfig, timing: Timing,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        self._db = database
        self._config = config
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed)
        for name in ("visual_features", "odometry", "location", "segment_likelihood"):
            self.DeclareTimedAbstractInput(name)

    def initial_memory(self) -> float:
        """Time until which a search that found nothing keeps the matcher busy."""
        return -math.inf

    def compute(self, t: float, inputs: dict, memory: float,
                rng: None) -> tuple[LandmarkMatch | None, float]:
        features: VisualFeatures | None = inputs["visual_features"]
        if features is None or t < memory:
            return None, memory
        location: LocationEstimate | None = inputs["location"]
        segments: SegmentLikelihood | None = inputs["segment_likelihood"]
        found = match_landmark(features, self._db, self._config, location=location,
                               segment_likelihood=segments)
        latency = self.timing.latency.mean
        if found is None:
            return None, t + self._config.miss_hold_s
        odometry: Odometry | None = inputs["odometry"]
        driven = 0.0 if odometry is None else odometry.v * (t - features.stamp + latency)
        db, lm = self._db, found.landmark
        return LandmarkMatch(stamp=features.stamp, landmark_id=int(db.ids[lm]),
                             segment_id=str(db.segment_ids[lm]), x=float(db.xy[lm, 0]),
                             y=float(db.xy[lm, 1]), offset_m=found.view_offset_m + driven,
                             score=found.score), memory
