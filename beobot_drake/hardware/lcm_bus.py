"""Open an LCM bus, or fail saying why.

pydrake's ``DrakeLcm`` does not raise when its URL cannot be opened (an
unknown provider, a bad multicast address, a missing log file): LCM prints an
error and the bus stays dead, so ``beobot deploy`` ran its brain on it and
reported the motor commands it "sent". The Python ``lcm.LCM`` binding does
raise on the same URLs, so a throw-away instance checks the URL first.
"""

import lcm
from pydrake.lcm import DrakeLcm, DrakeLcmParams


class BusError(OSError):
    """An LCM URL that cannot serve as the bus asked for."""


def open_bus(params: DrakeLcmParams, *, live: bool = True) -> DrakeLcm:
    """A ``DrakeLcm`` on ``params``; ``live`` refuses ``file://`` logs (no robot talks on a
    log).

    Raises ``BusError`` naming the URL when LCM cannot open it.
    """
    url = params.lcm_url
    if live and url.startswith("file://"):
        raise BusError(f"LCM URL {url!r}: a file:// URL is a log, not a live bus; record a "
                       "bus with `beobot record LOG`, play a log with `beobot replay LOG`")
    try:
        lcm.LCM(url)
    except RuntimeError:
        raise BusError(f"LCM URL {url!r}: LCM cannot open this bus (its reason is printed "
                       "above); e.g. udpm://239.255.76.67:7667?ttl=0 for the robot's "
                       "multicast bus, memq:// for one process") from None
    return DrakeLcm(params)
