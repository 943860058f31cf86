"""Gist segment classification module (§3.1, Eq. 1; Fig. 5).

Triggered after the features module (Fig. 5: under 1 ms). Reads the frame's
``VisualFeatures`` and publishes a ``localization.observations.
SegmentLikelihood`` (likelihood per graph segment, summing to 1, stamped with
the frame's acquisition time) for MCL's Eq. 1 and landmark search priming.
Nothing is published before the first features arrive. The classifier is a
trained ``perception.segment_classifier.SegmentClassifier``.
"""

from beobot_drake.messages import SegmentLikelihood
from beobot_drake.perception.segment_classifier import SegmentClassifier
from beobot_drake.perception.visual_features import VisualFeatures
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class SegmentClassifierSystem(TimedModule):
    """The segment likelihood from each frame's gist (§3.1, Eq. 1).

    .. pydrake_system::

        name: SegmentClassifierSystem
        input_ports:
        - visual_features
        output_ports:
        - segment_likelihood
    """

    NAME = "segment_classifier"
    SUBSYSTEM = "localization"
    OUTPUT = "segment_likelihood"

    def __init__(self, *, classifier: SegmentClassifier, timing: Timing,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)
        self._classifier = classifier
        self.DeclareTimedAbstractInput("visual_features")

    def compute(self, t: float, inputs: dict, memory: None,
                rng: None) -> tuple[SegmentLikelihood | None, None]:
        features: VisualFeatures | None = inputs["visual_features"]
        if features is None:
            return None, None
        return SegmentLikelihood(stamp=features.stamp,
                                 segment_ids=self._classifier.segment_ids,
                                 probs=self._classifier.likelihood(features.gist)), None
