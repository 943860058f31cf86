"""The station's wheel encoders: cumulative ticks read on demand (§3.1).

The encoders are declared at 80 kHz (§3.1) but not simulated edge by edge:
``wheel_encoders`` is computed from the drive's cumulative wheel angles
(left, right; rad) whenever a consumer evaluates it, stamped with the context
time, which is what reading the counters at that instant gives. Not a
TimedModule: it has no rate of its own.
"""

from __future__ import annotations

import zlib

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from beobot_drake.messages import EncoderReading
from beobot_drake.sensors.encoder_model import EncoderModel
from beobot_drake.sensors.sensor_config import EncoderConfig


class WheelEncoders(LeafSystem):
    """Quantized cumulative wheel ticks with a per-run wheel scale error.

    .. pydrake_system::

        name: WheelEncoders
        input_ports:
        - wheel_angles
        output_ports:
        - wheel_encoders
    """

    def __init__(self, *, config: EncoderConfig, seed: int = 0) -> None:
        super().__init__()
        self.set_name("wheel_encoders")
        # Same seeding scheme as TimedModule: (scenario seed, module name).
        rng = np.random.default_rng((int(seed), zlib.crc32(b"wheel_encoders")))
        self._model = EncoderModel(config, rng)
        self._angles = self.DeclareVectorInputPort("wheel_angles", 2)
        self.DeclareAbstractOutputPort(
            "wheel_encoders", lambda: Value[object](EncoderReading(0.0, 0, 0)), self._calc,
            # Time too: the stamp is the read time even when the wheels stand still.
            prerequisites_of_calc={self.input_port_ticket(self._angles.get_index()),
                                   self.time_ticket()})

    def _calc(self, context, output) -> None:
        left, right = self._angles.Eval(context)
        ticks = self._model.ticks(float(left), float(right))
        output.set_value(EncoderReading(context.get_time(), *ticks))
