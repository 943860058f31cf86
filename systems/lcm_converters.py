"""Converter systems between LCM subscribers/publishers and station message ports.

``ReceivedMessage`` unwraps a subscriber's ``Received`` (see
``systems/lcm_serializers.py``) to the newest valid message, ``default``
before the first (and, with a finite ``max_age``, once the newest is older
than that by its stamp). ``MessageEncoder`` turns a message port into bytes
for an ``LcmPublisherSystem`` with a ``BytesSerializer``; ``encode(value, t)``
is given the publish time ``t``. Both outputs are computed on demand with
explicit prerequisites, so they add no state and no algebraic loops.
"""

import math
from collections.abc import Callable

from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from beobot_drake.hardware.inbox import Received


class ReceivedMessage(LeafSystem):
    """``Received`` -> its newest valid message on port ``output_name``.

    .. pydrake_system::

        name: ReceivedMessage
        input_ports:
        - received
        output_ports:
        - <output_name>
    """

    def __init__(self, *, output_name: str, model_value: object = None, default: object = None,
                 max_age: float = math.inf) -> None:
        super().__init__()
        self.set_name(f"{output_name}_from_lcm")
        self._default = default
        self._max_age = max_age
        self._in = self.DeclareAbstractInputPort("received", Value[object](Received(output_name)))
        prereqs = {self._in.ticket()}
        if math.isfinite(max_age):
            prereqs.add(self.time_ticket())
        self.DeclareAbstractOutputPort(output_name, lambda: Value[object](model_value),
                                       self._calc, prerequisites_of_calc=prereqs)

    def _calc(self, context, output) -> None:
        msg = self._in.Eval(context).message
        if msg is None or context.get_time() - msg.stamp > self._max_age:
            msg = self._default
        output.set_value(msg)


class MessageEncoder(LeafSystem):
    """A message port -> the bytes ``encode(value, t)`` returns, for an LCM publisher.

    .. pydrake_system::

        name: MessageEncoder
        input_ports:
        - message
        output_ports:
        - bytes
    """

    def __init__(self, *, name: str, encode: Callable[[object, float], bytes],
                 model_value: object = None) -> None:
        super().__init__()
        self.set_name(name)
        self._encode = encode
        self._in = self.DeclareAbstractInputPort("message", Value[object](model_value))
        self.DeclareAbstractOutputPort("bytes", lambda: Value[object](b""), self._calc,
                                       prerequisites_of_calc={self._in.ticket(),
                                                              self.time_ticket()})

    def _calc(self, context, output) -> None:
        value = self._in.Eval(context)
        t = context.get_time()
        if value is None:
            raise RuntimeError(f"{self.get_name()}: nothing to publish at t = {t:.6f} s: the "
                               "publisher runs before its source's first sample (check its "
                               "publish offset)")
        output.set_value(self._encode(value, t))
