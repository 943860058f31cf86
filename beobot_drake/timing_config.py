"""Module timing records (DESIGN.md "Timing model"): ``Latency`` and ``Timing``.

Kept apart from ``config.py`` so that every package's config dataclasses can
use them while ``config.py`` assembles those into the ``Scenario`` tree. No
``from __future__ import annotations``: ``yaml_load_typed`` needs real types.
"""

from dataclasses import dataclass, field

LATENCY_KINDS = ("fixed", "normal", "measured")
BUSY_POLICIES = ("skip", "pipeline")


@dataclass
class Latency:
    """Module latency (DESIGN.md "Timing model").

    ``fixed``: ``mean`` seconds. ``normal``: N(mean, std) clipped at ``min``.
    ``measured``: the wall time of the compute times ``scale``; ``mean`` is
    then only the nominal value used for static ``after:`` offsets.
    """

    kind: str = "fixed"
    mean: float = 0.0
    std: float = 0.0
    min: float = 0.0
    scale: float = 1.0

    def min_bound(self) -> float:
        """The shortest latency this can give (a measured one: 0)."""
        if self.kind == "fixed":
            return self.mean
        return self.min if self.kind == "normal" else 0.0


@dataclass
class Timing:
    """When a TimedModule runs: periodic (``period``, ``offset``) or ``after``."""

    period: float = 0.0
    offset: float = 0.0
    after: str = ""
    latency: Latency = field(default_factory=Latency)
    busy_policy: str = "skip"
    # Pipeline only: results allowed in flight at once.
    max_in_flight: int = 1
    # Publish/subscribe hop added to derived ``after:`` offsets; a zero hop
    # would make the consumer read the pre-release value (Drake semantics).
    transport_delay: float = 0.001
    # Variable latencies are released on this tick.
    release_tick: float = 0.001


def periodic(hz: float, latency: float = 0.0, offset: float = 0.0) -> Timing:
    """A periodic ``Timing`` at ``hz`` with a fixed latency."""
    return Timing(period=1.0 / hz, offset=offset, latency=Latency(mean=latency))
