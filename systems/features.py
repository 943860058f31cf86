"""Vision front end module: low-level features, gist and salient regions (§3.1, Figs. 3, 5).

Triggered after each camera frame; Fig. 5 gives the paper's module about
25 ms (``FeaturesConfig.timing``). ``camera_image`` is a ``messages.Image``;
``visual_features`` a ``perception.visual_features.VisualFeatures`` stamped
with the frame's acquisition time. Nothing is published before the first
frame. The algorithm is ``beobot_drake.perception.front_end``.
"""

from beobot_drake.messages import Image
from beobot_drake.perception.features_config import FeaturesConfig
from beobot_drake.perception.front_end import compute_visual_features
from beobot_drake.perception.visual_features import VisualFeatures
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class FeatureExtractor(TimedModule):
    """Low-level features, gist and salient regions of each camera frame (§3.1).

    .. pydrake_system::

        name: FeatureExtractor
        input_ports:
        - camera_image
        output_ports:
        - visual_features
    """

    NAME = "features"
    SUBSYSTEM = "localization"
    OUTPUT = "visual_features"

    def __init__(self, *, config: FeaturesConfig, timing: Timing,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)
        self._config = config
        self.DeclareTimedAbstractInput("camera_image")

    def compute(self, t: float, inputs: dict, memory: None,
                rng: None) -> tuple[VisualFeatures | None, None]:
        image: Image | None = inputs["camera_image"]
        if image is None:
            return None, None
        return compute_visual_features(image.rgb, image.stamp, self._config), None
