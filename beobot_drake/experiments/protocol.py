"""The paper's evaluation protocol (§4) as a list of ``TaskSpec``.

``paper``: the three routes of Fig. 15 and Table I (LIBR, PROF, ATHL) x the
two crowd levels (low, high) x the drivers (the autonomous brain for §4.2-4.3,
the manual driver with localization beside it for §4.1) x seeds 1..N, each
run over the whole route. Seed 0 tuned the defaults and is left out.

Plus the lateral-shift study of §4.1, Fig. 21: manual runs on LIBR's first
segment at ``manual_driver.lateral_offset_m`` = 0, 1.33, 2.33 and 3.33 m.
The paper drove 180 m of it; our LIBR's first segment is 152 m long up to its
-90 deg turn, so the study drives 185 s at the driver's 0.8 m/s (at most 148 m)
and never reaches the turn.

``quick``: the same grid on 60 s stretches that each hold a turn (a start
offset 25 m before the route's first turn: LIBR's -90 deg at 152 m, PROF's
+90 deg at 165 m, ATHL's -60 deg at 110 m), and the lateral study over its
first 60 s. For smoke tests and CI.
"""

from __future__ import annotations

from beobot_drake.experiments.task import TaskSpec

PROTOCOLS = ("paper", "quick")
PROTOCOL_ROUTES = ("LIBR", "PROF", "ATHL")
CROWD_LEVELS = ("low", "high")
PROTOCOL_DRIVERS = ("autonomous", "manual")
# Fixed by the grid itself: a --set on these would contradict the protocol.
GRID_KEYS = ("route", "crowd", "driver", "random_seed")

QUICK_DURATION_S = 60.0
# 25 m before each route's first turn (topological map, models/campus).
QUICK_START_OFFSET_M = {"LIBR": 127.0, "PROF": 140.0, "ATHL": 85.0}

LATERAL_ROUTE = "LIBR"
LATERAL_CROWD = "low"
LATERAL_OFFSETS_M = (0.0, 1.33, 2.33, 3.33)
LATERAL_DURATION_S = {"paper": 185.0, "quick": QUICK_DURATION_S}

STUDY_ROUTES = "routes"
STUDY_LATERAL = "lateral_shift"


class ProtocolError(ValueError):
    """An unknown protocol or driver, a bad seed count, or a --set that fights the grid."""


def evaluation_seeds(n: int) -> list[int]:
    """Seeds 1..n (seed 0 was the tuning seed)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ProtocolError(f"--seeds {n!r}: must be an integer >= 1 (seeds 1..N are run)")
    return list(range(1, n + 1))


def parse_drivers(text: str | None) -> tuple[str, ...]:
    """``'autonomous,manual'`` -> the drivers, in protocol order; None -> both."""
    if text is None:
        return PROTOCOL_DRIVERS
    names = [t.strip() for t in text.split(",") if t.strip()]
    for name in names:
        if name not in PROTOCOL_DRIVERS:
            raise ProtocolError(f"--drivers {text!r}: unknown driver {name!r}; "
                                f"valid: {', '.join(PROTOCOL_DRIVERS)}")
    if not names:
        raise ProtocolError(f"--drivers {text!r}: name at least one driver")
    return tuple(d for d in PROTOCOL_DRIVERS if d in names)


def check_user_overlays(overlays: list[str]) -> None:
    """Reject ``--set`` on the keys the protocol grid fixes (route, crowd, driver, seed)."""
    for item in overlays:
        key = item.split("=", 1)[0].strip()
        if key in GRID_KEYS:
            raise ProtocolError(f"--set {item!r}: {key} is fixed by the protocol grid; "
                                "use --drivers / --seeds, or `beobot sweep` for one route")


def _seeded(labels: dict, overlays: list[str], seeds: list[int]) -> list[TaskSpec]:
    return [TaskSpec(labels=dict(labels), seed=s, overlays=(*overlays, f"random_seed={s}"))
            for s in seeds]


def protocol_specs(protocol: str, n_seeds: int, drivers: tuple[str, ...] = PROTOCOL_DRIVERS,
                   user_overlays: list[str] | None = None) -> list[TaskSpec]:
    """Every run of ``protocol`` (``paper`` or ``quick``); ``user_overlays`` apply last."""
    if protocol not in PROTOCOLS:
        raise ProtocolError(f"--protocol {protocol!r}: unknown protocol; "
                            f"valid: {', '.join(PROTOCOLS)}")
    user = list(user_overlays or [])
    check_user_overlays(user)
    seeds = evaluation_seeds(n_seeds)
    specs: list[TaskSpec] = []
    for route in PROTOCOL_ROUTES:
        for crowd in CROWD_LEVELS:
            for driver in drivers:
                overlays = [f"route={route}", f"crowd={crowd}", f"driver={driver}"]
                if protocol == "quick":
                    overlays += [f"start_offset_m={QUICK_START_OFFSET_M[route]}",
                                 f"duration={QUICK_DURATION_S}"]
                labels = {"study": STUDY_ROUTES, "route": route, "crowd": crowd,
                          "driver": driver}
                specs += _seeded(labels, overlays + user, seeds)
    if "manual" in drivers:
        for offset in LATERAL_OFFSETS_M:
            overlays = [f"route={LATERAL_ROUTE}", f"crowd={LATERAL_CROWD}", "driver=manual",
                        f"duration={LATERAL_DURATION_S[protocol]}",
                        f"manual_driver.lateral_offset_m={offset}"]
            labels = {"study": STUDY_LATERAL, "route": LATERAL_ROUTE, "crowd": LATERAL_CROWD,
                      "driver": "manual", "lateral_offset_m": offset}
            specs += _seeded(labels, overlays + user, seeds)
    return specs
