"""Camera frames from ``lcmt_image_array`` to ``messages.Image`` via Drake's converter.

The chain is ``LcmSubscriberSystem`` (``InboxSerializer`` with
``check_image_array``) -> ``ImageArrayFromBytes`` -> pydrake's
``LcmImageArrayToImages`` -> ``ColorImageToMessage``. Only bytes that passed
``check_image_array`` reach Drake's C++ deserializer, which would abort the
process on a truncated message. ``camera_image`` is an ``Image`` (uint8
(240, 320, 3), stamp in diagram time), None before the first valid frame and,
with a finite ``max_age``, once the newest is older than that (a stale camera
reads as missing, issue 14: the brain's fallbacks of §3.2.3 take over).
"""

import math

import numpy as np
from drake import lcmt_image_array
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem
from pydrake.systems.lcm import _Serializer_
from pydrake.systems.sensors import ImageRgba8U

from beobot_drake.hardware.inbox import Received
from beobot_drake.messages import Image


class ImageArrayFromBytes(LeafSystem):
    """A validated ``RawImageArray`` -> Drake's C++ ``lcmt_image_array`` value.

    .. pydrake_system::

        name: ImageArrayFromBytes
        input_ports:
        - received
        output_ports:
        - image_array_t
    """

    def __init__(self, channel: str) -> None:
        super().__init__()
        self.set_name("camera_image_array")
        self._serializer = _Serializer_[lcmt_image_array]()
        self._in = self.DeclareAbstractInputPort("received", Value[object](Received(channel)))
        self.DeclareAbstractOutputPort("image_array_t", self._serializer.CreateDefaultValue,
                                       self._calc, prerequisites_of_calc={self._in.ticket()})

    def _calc(self, context, output) -> None:
        raw = self._in.Eval(context).message
        if raw is not None:
            self._serializer.Deserialize(raw.data, output)


class ColorImageToMessage(LeafSystem):
    """Drake's RGBA color image + the frame's stamp -> ``Image`` (RGB).

    .. pydrake_system::

        name: ColorImageToMessage
        input_ports:
        - color_image
        - received
        output_ports:
        - camera_image
    """

    def __init__(self, channel: str, width: int, height: int,
                 max_age: float = math.inf) -> None:
        super().__init__()
        self.set_name("camera_image_from_lcm")
        self._max_age = max_age
        self._color = self.DeclareAbstractInputPort(
            "color_image", Value[ImageRgba8U](ImageRgba8U(width, height)))
        self._in = self.DeclareAbstractInputPort("received", Value[object](Received(channel)))
        prereqs = {self._color.ticket(), self._in.ticket()}
        if math.isfinite(max_age):
            prereqs.add(self.time_ticket())
        self.DeclareAbstractOutputPort("camera_image", lambda: Value[object](None), self._calc,
                                       prerequisites_of_calc=prereqs)

    def _calc(self, context, output) -> None:
        raw = self._in.Eval(context).message
        if raw is None or context.get_time() - raw.stamp > self._max_age:
            output.set_value(None)
            return
        rgba = self._color.Eval(context).data
        output.set_value(Image(stamp=raw.stamp, rgb=np.ascontiguousarray(rgba[:, :, :3])))
