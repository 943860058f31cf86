"""What the run summary says about each fault and about a safety stop (issue 14).

Inputs are side logs, no Drake: the watchdog's status changes
(``SafetyRow``, from ``systems/safety_log.py``), the ground-truth log
``(t, x, y, yaw, v, omega)`` rows and the brain log rows ``(t, s, valid,
goal mode, turning, stop, plan mode)``. Per fault the report gives when the
robot noticed it (the watchdog flagged the sensor stale or rejected its data,
or the brain's guidance left the mode it had at the fault's start, within
the fault's time and ``GRACE_S`` after), the time
spent in each watchdog state from the fault's start to the end of the run,
and the outcome: a safe stop (speed 0 by when, how long after noticing), or
driving on.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from beobot_drake.faults.fault_spec import FaultSpec
from beobot_drake.hardware.safety_messages import STATE_NAMES, STATE_OK, STATE_STALE

STOPPED_MPS = 0.02
ERROR_CHARS = 160
KIDNAP_STEP_M = 1.0
# What happens this long (s) after a fault ends is still its doing (the watchdog's
# window is at most 0.5 s).
GRACE_S = 1.0
# Why a required sensor may be missing from the station altogether.
MISSING_WHY = {"laser_scan": "station.lrf.enabled = false: no LRF guards against collisions",
               "low_laser_scan": "station.low_lrf.enabled = false",
               "imu": "no IMU on the station", "wheel_encoders": "no encoders on the station"}


@dataclass(frozen=True)
class SafetyRow:
    """The watchdog's status at ``t``: state, stale sensors, rejected count per channel."""

    t: float
    state: int
    stale: tuple[str, ...]
    rejected: tuple[tuple[str, int], ...]
    last_error: str = ""

    def same_as(self, other: SafetyRow) -> bool:
        return (self.state, self.stale, self.rejected) == (other.state, other.stale,
                                                           other.rejected)


def stop_reason(row: SafetyRow | None, faults: tuple[FaultSpec, ...],
                missing: tuple[str, ...]) -> str:
    """``safe_stop: ...`` naming the stale sensors and the fault (or the cause) of each."""
    if row is None or row.state != STATE_STALE:
        return ""
    causes = []
    for port in row.stale:
        specs = [f.spec for f in faults if f.port == port and f.active(row.t)]
        why = (f"fault {', '.join(specs)}" if specs else MISSING_WHY.get(port, "")
               if port in missing else "no accepted data within its staleness window")
        causes.append(f"{port} lost ({why})")
    return "safe_stop: " + "; ".join(causes)


def _state_at(rows: list[SafetyRow], t: float) -> SafetyRow | None:
    i = int(np.searchsorted([r.t for r in rows], t, side="right")) - 1
    return rows[i] if i >= 0 else None


def _rejected(row: SafetyRow | None, port: str) -> int:
    return dict(row.rejected).get(port, 0) if row is not None else 0


def state_durations(rows: list[SafetyRow], t0: float, t1: float) -> dict[str, float]:
    """Seconds in each watchdog state (``STATE_NAMES``) within [t0, t1]."""
    out: Counter[str] = Counter()
    for i, r in enumerate(rows):
        a = max(r.t, t0)
        b = min(rows[i + 1].t if i + 1 < len(rows) else t1, t1)
        if b > a:
            out[STATE_NAMES[r.state]] += b - a
    return {k: round(v, 3) for k, v in sorted(out.items())}


def _error(row: SafetyRow, port: str) -> str:
    """``port``'s part of the watchdog's joined ``last_error``, at most ``ERROR_CHARS``."""
    mine = [e for e in row.last_error.split("; ") if e.startswith(f"{port}:")]
    return (mine[-1] if mine else row.last_error)[:ERROR_CHARS]


def _noticed(f: FaultSpec, rows: list[SafetyRow], brain_rows: list[tuple],
             t_end: float) -> tuple[float, str]:
    """(time, by whom) the fault was first noticed; (nan, "") if never."""
    before = _state_at(rows, f.start - 1e-9)
    for r in rows:
        rejected = _rejected(r, f.port) > _rejected(before, f.port)
        if f.start <= r.t <= f.end + GRACE_S and (f.port in r.stale or rejected):
            watchdog = (r.t, "watchdog: " + (f"{f.port} stale" if f.port in r.stale else
                                             f"{f.port} data rejected ({_error(r, f.port)})"))
            break
    else:
        watchdog = (math.nan, "")
    mode0 = next((b[3] for b in brain_rows if b[0] >= f.start), "")
    brain = next(((b[0], f"brain: guidance {mode0 or 'none'} -> {b[3] or 'none'}")
                  for b in brain_rows if f.start <= b[0] <= min(t_end, f.end + GRACE_S)
                  and b[3] != mode0),
                 (math.nan, ""))
    if math.isnan(watchdog[0]) or (not math.isnan(brain[0]) and brain[0] < watchdog[0]):
        return brain
    return watchdog


def fault_report(faults: tuple[FaultSpec, ...], rows: list[SafetyRow], gt: np.ndarray,
                 brain_rows: list[tuple], t_end: float) -> list[dict]:
    """One summary entry per fault (see the module docstring)."""
    out = []
    for f in faults:
        end = min(f.end, t_end)
        entry: dict = {"spec": f.spec, "start_s": f.start,
                       "end_s": None if math.isinf(f.end) else f.end}
        if f.start >= t_end:
            out.append(entry | {"outcome": "not reached (the run ended first)"})
            continue
        t_seen, by = _noticed(f, rows, brain_rows, t_end)
        entry |= {"noticed_s": None if math.isnan(t_seen) else round(t_seen, 3),
                  "noticed_by": by,
                  "reaction_s": None if math.isnan(t_seen) else round(t_seen - f.start, 3),
                  "watchdog_states_s": state_durations(rows, f.start, t_end)}
        window = [b[3] for b in brain_rows if f.start <= b[0] < end and b[3]]
        if window:
            entry["guidance_modes"] = {k: round(v / len(window), 3)
                                       for k, v in sorted(Counter(window).items())}
        out.append(entry | _outcome(f, rows, np.reshape(gt, (-1, 6)), t_end))
    return out


def _outcome(f: FaultSpec, rows: list[SafetyRow], gt: np.ndarray, t_end: float) -> dict:
    """``outcome`` text and its figures: a watchdog stop (when, speed 0 when, resumed when)
    or the distance driven during the fault."""
    inside = gt[(gt[:, 0] >= f.start) & (gt[:, 0] <= min(f.end, t_end))]
    steps = np.hypot(*np.diff(inside[:, 1:3], axis=0).T) if len(inside) > 1 else np.zeros(0)
    # A kidnap's jump is no driving: steps longer than a ground-truth sample can drive.
    driven = float(np.sum(steps[steps < KIDNAP_STEP_M]))
    out: dict = {"driven_during_fault_m": round(driven, 2)}
    if f.kind == "kidnap":
        carried = float(np.max(steps, initial=0.0))
        return out | {"safe_stop": False, "outcome": f"carried {carried:.1f} m at "
                      f"{f.start:.2f} s, unseen by the odometry; drove on {driven:.1f} m"}
    stops = [r.t for r in rows if f.start <= r.t <= f.end + GRACE_S and r.state == STATE_STALE]
    if not stops:
        return out | {"safe_stop": False, "outcome": f"drove on: {driven:.1f} m during the fault"}
    still = gt[(gt[:, 0] >= stops[0]) & (np.abs(gt[:, 4]) < STOPPED_MPS)]
    resumed = [r.t for r in rows if r.t > stops[0] and r.state == STATE_OK]
    out |= {"safe_stop": True, "watchdog_stop_s": round(stops[0], 3),
            "speed_zero_s": round(float(still[0, 0]), 3) if len(still) else None,
            "resumed_s": round(resumed[0], 3) if resumed else None}
    text = f"safe stop: watchdog stop at {stops[0]:.2f} s"
    if len(still):
        text += f", speed 0 at {still[0, 0]:.2f} s ({still[0, 0] - f.start:.2f} s after the start"
        text += " of the fault)"
    return out | {"outcome": text + (f", resumed at {resumed[0]:.2f} s" if resumed
                                     else ", stopped to the end")}
