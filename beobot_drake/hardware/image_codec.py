"""Camera frames as Drake's ``lcmt_image_array`` (DESIGN.md "Hardware deployment").

Frames travel in Drake's own image message so Drake's tools (``drake-lcm-spy``,
``LcmImageArrayToImages``) read them. ``ImageArrayEncoder`` wraps pydrake's
``ImageToLcmImageArrayT``; ``check_image_array`` validates a received message
completely before any C++ code touches it, because Drake's C++ deserializer
aborts the process on a truncated message instead of raising. A zlib frame is
inflated at most to the declared frame size plus one byte (issue 14: a 972 kB
message that inflates to 1 GB stalled the loop for 4.8 s and grew the process
to 2 GB), and a frame with ``min_contrast`` > 0 must span that many grey levels
(``plausibility.ImageBounds``: a black or covered camera is dropped).
"""

import zlib
from dataclasses import dataclass, field

import numpy as np
from drake import lcmt_image, lcmt_image_array
from pydrake.systems.lcm import _Serializer_
from pydrake.systems.sensors import ImageRgb8U, ImageToLcmImageArrayT, PixelType

from beobot_drake.hardware.converters import MessageRejected, decode_lcm
from beobot_drake.hardware.plausibility import ImageBounds, Implausible
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.messages import Image, Immutable

_CHANNELS = {lcmt_image.PIXEL_FORMAT_RGB: 3, lcmt_image.PIXEL_FORMAT_RGBA: 4}
_COMPRESSIONS = (lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED, lcmt_image.COMPRESSION_METHOD_ZLIB)


@dataclass(frozen=True)
class RawImageArray(Immutable):
    """A validated ``lcmt_image_array``: its bytes, stamp (diagram time) and sequence."""

    stamp: float
    seq: int
    data: bytes = field(repr=False)


class ImageArrayEncoder:
    """RGB uint8 (height, width, 3) frames -> ``lcmt_image_array`` bytes."""

    def __init__(self, width: int, height: int, *, compress: bool = False) -> None:
        self._shape = (height, width, 3)
        self._system = ImageToLcmImageArrayT(do_compress=compress)
        self._port = self._system.DeclareImageInputPort[PixelType.kRgb8U]("color")
        self._context = self._system.CreateDefaultContext()
        self._image = ImageRgb8U(width, height)
        self._serializer = _Serializer_[lcmt_image_array]()

    def encode(self, rgb: np.ndarray, *, utime: int, seq: int) -> bytes:
        if rgb.shape != self._shape or rgb.dtype != np.uint8:
            raise ValueError(f"ImageArrayEncoder: frame is {rgb.dtype} {rgb.shape}, expected "
                             f"uint8 {self._shape}")
        self._image.mutable_data[:] = rgb
        self._port.FixValue(self._context, self._image)
        self._context.SetTime(utime * 1e-6)
        data = self._serializer.Serialize(
            self._system.image_array_t_msg_output_port().EvalAbstract(self._context))
        # The system stamps with the context time in float seconds; put the exact
        # microseconds and the sequence number in the headers.
        msg = lcmt_image_array.decode(data)
        msg.header.utime = msg.images[0].header.utime = utime
        msg.header.seq = msg.images[0].header.seq = seq
        return msg.encode()


def check_image_array(data: bytes, channel: str, clock: StationClock, *, width: int,
                      height: int, min_contrast: int = 0) -> tuple[RawImageArray, int]:
    """Validate one RGB(A) uint8 ``width`` x ``height`` frame, raw or zlib-compressed."""
    msg = decode_lcm(lcmt_image_array, data, channel)
    if msg.num_images != 1:
        raise MessageRejected(channel, "num_images", msg.num_images, "expected exactly 1")
    img = msg.images[0]
    if (img.width, img.height) != (width, height):
        raise MessageRejected(channel, "images[0].width x height", (img.width, img.height),
                              f"the station expects {width} x {height}")
    if img.channel_type != lcmt_image.CHANNEL_TYPE_UINT8:
        raise MessageRejected(channel, "images[0].channel_type", img.channel_type,
                              "only CHANNEL_TYPE_UINT8 is accepted")
    if img.pixel_format not in _CHANNELS:
        raise MessageRejected(channel, "images[0].pixel_format", img.pixel_format,
                              "only PIXEL_FORMAT_RGB or PIXEL_FORMAT_RGBA is accepted")
    stride = width * _CHANNELS[img.pixel_format]
    if img.row_stride != stride:
        raise MessageRejected(channel, "images[0].row_stride", img.row_stride,
                              f"expected {stride}")
    if img.compression_method not in _COMPRESSIONS:
        raise MessageRejected(channel, "images[0].compression_method", img.compression_method,
                              "only NOT_COMPRESSED or ZLIB is accepted")
    pixels = _pixels(img, channel, stride * height)
    if len(pixels) != stride * height:
        raise MessageRejected(channel, "images[0].data", f"{len(pixels)} pixel bytes",
                              f"expected {stride * height}")
    if min_contrast > 0:
        rgb = np.frombuffer(pixels, np.uint8).reshape(height, width, -1)[..., :3]
        try:
            ImageBounds(width, height, min_contrast).check(Image(0.0, rgb))
        except Implausible as err:
            raise MessageRejected(channel, f"images[0].{err.field}", err.value,
                                  str(err).partition(": ")[2]) from None
    if msg.header.utime < 0:
        raise MessageRejected(channel, "header.utime", msg.header.utime, "must be >= 0")
    return RawImageArray(clock.to_time(msg.header.utime), msg.header.seq, data), msg.header.seq


def _pixels(img: lcmt_image, channel: str, expected: int) -> bytes:
    """The frame's pixel bytes; zlib data is inflated to at most ``expected`` + 1 bytes."""
    if img.compression_method == lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED:
        return img.data
    inflater = zlib.decompressobj()
    try:
        pixels = inflater.decompress(img.data, expected + 1)
    except zlib.error as err:
        raise MessageRejected(channel, "images[0].data", f"{len(img.data)} bytes",
                              f"not valid zlib data: {err}") from None
    if len(pixels) > expected or inflater.unconsumed_tail:
        raise MessageRejected(channel, "images[0].data", f"{len(img.data)} zlib bytes",
                              f"inflate to more than the {expected} bytes of a "
                              f"{img.width} x {img.height} frame")
    return pixels
