"""Exports of a run (issue 12): TUM trajectories, a ROS 2 bag in MCAP, the dashboard video.

``simulate --export tum,mcap --video`` (and any runner that builds a
``Loop``) asks for them before the build, so the recorders they need
are added to the diagram (``dashboard_window``, ``needs_streams``), and
writes them into the run's output directory after the run
(``write_exports``):

- ``tum``: ``trajectory_truth.tum`` and ``trajectory_estimate.tum``
  (``analysis/export_tum.py``);
- ``mcap``: the rosbag2 directory ``rosbag/`` (``metadata.yaml`` and an
  ``.mcap`` file; ``analysis/export_mcap.py``);
- video: ``dashboard.mp4``, the Fig. 16 dashboard at 2 frames per sim
  second played in real time (``analysis/run_video.py``), of the
  ``--frames`` window if one is given, else of the whole run (its PNGs are
  then deleted).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

from beobot_drake.config import Scenario

EXPORTS = ("tum", "mcap")
BAG_DIR = "rosbag"
VIDEO_NAME = "dashboard.mp4"
VIDEO_FRAMES_DIR = ".video_frames"  # whole-run video frames, deleted once encoded


def parse_exports(text: str) -> tuple[str, ...]:
    """``tum,mcap`` -> ("tum", "mcap"); a ValueError names an unknown export."""
    names = tuple(dict.fromkeys(n.strip().lower() for n in text.split(",") if n.strip()))
    unknown = [n for n in names if n not in EXPORTS]
    if unknown or not names:
        raise ValueError(f"--export {text!r}: unknown export {', '.join(unknown) or '(none)'}; "
                         f"choose a comma list of {', '.join(EXPORTS)}")
    return names


def needs_streams(exports: tuple[str, ...]) -> bool:
    """The ROS 2 bag needs the sensor and brain messages recorded during the run."""
    return "mcap" in exports


def dashboard_window(scenario: Scenario, frames: tuple[float, float] | None,
                     video: bool) -> tuple[float, float] | None:
    """The dashboard recorder's window: ``--frames``, else the whole run for a video."""
    if video and scenario.driver != "autonomous":
        raise ValueError("--video shows the navigation brain's dashboard (Fig. 16): it needs "
                         "--driver autonomous")
    if frames is not None or not video:
        return frames
    return (0.0, math.inf)


def frames_dir(out: Path, frames: tuple[float, float] | None) -> Path:
    """Where the dashboard PNGs go: ``frames/``, or a scratch folder for a whole-run video."""
    return Path(out) / ("frames" if frames is not None else VIDEO_FRAMES_DIR)


def write_exports(loop, out: Path, exports: tuple[str, ...], video: bool) -> dict:
    """Write the requested exports of the finished ``loop`` (a ``Loop``) into ``out``;
    returns the summary's ``exports`` entry (files and counts)."""
    out = Path(out)
    done: dict = {}
    truth = loop.station.ground_truth_log.array()
    if "tum" in exports:
        from beobot_drake.analysis.export_tum import write_tum_pair

        rows = loop.brain_log.rows if loop.brain_log is not None else None
        done["tum"] = [p.name for p in write_tum_pair(out, truth, loop.route, rows)]
    if "mcap" in exports:
        done["mcap"] = _write_bag(loop, out / BAG_DIR, truth)
    if video:
        done["video"] = _write_video(loop, out)
    return {"exports": done} if done else {}


def _write_bag(loop, path: Path, truth) -> dict:
    from beobot_drake.analysis.export_mcap import bag_messages, write_mcap

    if loop.streams is None:
        raise ValueError("--export mcap: the run was built without a stream recorder "
                         "(MakeLoop(record_streams=True))")
    lrf = next((e for e in loop.schedule if e.name == "lrf"), None)
    messages = bag_messages(loop.streams.streams, truth, loop.route,
                            static_frames=_mounts(loop),
                            scan_time=lrf.period if lrf is not None else 0.0)
    if path.exists():
        shutil.rmtree(path)
    counts = write_mcap(path, messages)
    return {"path": path.name, "messages": counts}


def _mounts(loop) -> list:
    """base_link -> laser and camera (REP-103 x forward) -> camera_optical."""
    from beobot_drake.analysis.export_mcap import StaticFrame, camera_optical_frame

    frames = []
    handles = loop.station.handles
    for child, frame in (("laser", handles.lrf_frame), ("camera", handles.camera_frame)):
        pose = frame.GetFixedPoseInBodyFrame()
        q = pose.rotation().ToQuaternion()
        frames.append(StaticFrame("base_link", child, tuple(float(v) for v in pose.translation()),
                                  (q.x(), q.y(), q.z(), q.w())))
    return frames + [camera_optical_frame()]


def _write_video(loop, out: Path) -> dict:
    from beobot_drake.analysis.run_video import write_video
    from beobot_drake.diagrams.visualization import DASHBOARD_PERIOD_S

    recorder = loop.visuals.recorder if loop.visuals is not None else None
    dashboards = [p for p in (recorder.written if recorder is not None else ())
                  if p.name.startswith("dashboard_")]
    if not dashboards:
        raise ValueError("--video: the run drew no dashboard frames")
    n = write_video(dashboards, out / VIDEO_NAME, fps=1.0 / DASHBOARD_PERIOD_S)
    scratch = out / VIDEO_FRAMES_DIR
    if scratch.exists():
        shutil.rmtree(scratch)
    return {"path": VIDEO_NAME, "frames": n, "fps": 1.0 / DASHBOARD_PERIOD_S}


def export_files(exports: dict) -> str:
    """One line naming the files ``write_exports`` wrote."""
    names = list(exports.get("tum", ()))
    if "mcap" in exports:
        names.append(f"{exports['mcap']['path']}/ "
                     f"({sum(exports['mcap']['messages'].values())} messages)")
    if "video" in exports:
        names.append(f"{exports['video']['path']} ({exports['video']['frames']} frames)")
    return ", ".join(names)
