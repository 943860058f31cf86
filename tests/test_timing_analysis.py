"""Trace analysis (DESIGN.md "Timing trace"): readers, statistics, charts and the CLI.

The synthetic run (10 s) has a 30 Hz camera, a 50 Hz IMU and a 20 Hz LRF; a
features module after the camera (25 ms); a 2.99 s skip-when-busy landmark
matcher and a localizer after it; an IMU-triggered road heading module; a grid
map after the LRF and a path planner after the grid map publishing motor_command.
Expected values below are closed forms of that schedule, not read back from code.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from beobot_drake.analysis.timeline_chart import chart_modules, draw_timelines
from beobot_drake.analysis.timing import chains, compute_vs_declared, data_age, rates
from beobot_drake.analysis.timing_report import format_report, timing_main
from beobot_drake.analysis.trace_io import (
    SCHEDULE_COLUMNS,
    TRACE_COLUMNS,
    TraceFileError,
    load_schedule,
    load_trace,
)
from beobot_drake.output_dir import COMPLETE_MARKER, StagedOutput

HOP = 0.001  # transport delay between an output and the module triggered by it
LANDMARK_LATENCY = 2.99
RUN_END = 10.0


def _row(module, subsystem, output, seq, trigger, release, status, latency, wall,
         inputs=None, sources=None):
    return {"module": module, "subsystem": subsystem, "output": output, "seq": seq,
            "trigger_t": repr(trigger), "release_t": "" if release is None else repr(release),
            "status": status, "latency_s": repr(latency),
            "wall_s": "" if wall is None else repr(wall),
            "inputs": json.dumps(inputs or {}), "sources": json.dumps(sources or {})}


def synthetic_rows(subsystems=("station", "localization", "road", "navigation")) -> list[dict]:
    rows = []
    for k in range(300):  # camera 30 Hz, zero latency
        t = k / 30
        rows.append(_row("camera", "station", "camera_image", k, t, t, "released", 0.0, 0.004,
                         sources={"camera_image": t}))
    for i in range(500):  # imu 50 Hz
        t = i / 50
        rows.append(_row("imu", "station", "imu", i, t, t, "released", 0.0, 0.0001,
                         sources={"imu": t}))
    for j in range(200):  # lrf 20 Hz
        t = j / 20
        rows.append(_row("lrf", "station", "laser_scan", j, t, t, "released", 0.0, 0.0002,
                         sources={"laser_scan": t}))
    busy_until = -1.0
    for k in range(300):
        cam = k / 30
        trig = cam + HOP
        # Wall time alternates 20 / 30 ms around the declared 25 ms: half exceed it.
        rows.append(_row("features", "localization", "features", k, trig, trig + 0.025,
                         "released", 0.025, 0.020 if k % 2 == 0 else 0.030,
                         {"camera_image": cam}, {"camera_image": cam}))
        t2 = trig + 0.025 + HOP
        if t2 >= busy_until:
            release = t2 + LANDMARK_LATENCY
            busy_until = release
            done = release <= RUN_END
            rows.append(_row("landmark", "localization", "landmark_match", k, t2,
                             release if done else None, "released" if done else "pending",
                             LANDMARK_LATENCY, 2.5, {"features": cam}, {"camera_image": cam}))
        else:
            rows.append(_row("landmark", "localization", "landmark_match", k, t2, None,
                             "dropped", LANDMARK_LATENCY, None))
        # The localizer has nothing to publish for the very first frame.
        rows.append(_row("localizer", "localization", "location", k, t2,
                         None if k == 0 else t2 + 0.001, "none" if k == 0 else "released",
                         0.001, 0.0005, {"features": cam}, {"camera_image": cam}))
    for i in range(500):  # road heading triggered by every IMU reading
        t = i / 50
        cam = ((3 * i) // 5) / 30  # newest camera frame at or before t
        rows.append(_row("road_heading", "road", "road_heading", i, t + HOP, t + HOP + 0.002,
                         "released", 0.002, 0.001, {"imu": t, "camera_image": cam},
                         {"imu": t, "camera_image": cam}))
    for j in range(200):
        lrf = j / 20
        grid_t = lrf + HOP
        # Newest road heading out by grid_t (released i/50 + 3 ms); none yet for j = 0.
        i = (5 * j) // 2 - (1 if j % 2 == 0 else 0)
        inputs, sources = {"laser_scan": lrf}, {"laser_scan": lrf}
        if i >= 0:
            inputs["road_heading"] = sources["imu"] = i / 50
        rows.append(_row("grid_map", "navigation", "grid_map", j, grid_t, grid_t + 0.001,
                         "released", 0.001, 0.0008, inputs, sources))
        plan_t = grid_t + 0.001 + HOP
        # Camera lineage via the localizer: newest frame whose location was out by plan_t.
        frames = [k for k in range(1, 300) if k / 30 + 2 * HOP + 0.026 <= plan_t]
        sources = {"laser_scan": lrf}
        if frames:
            sources["camera_image"] = frames[-1] / 30
        rows.append(_row("path_planner", "navigation", "motor_command", j, plan_t,
                         plan_t + 0.012, "released", 0.012, 0.011,
                         {"grid_map": lrf}, sources))
    return sorted((r for r in rows if r["subsystem"] in subsystems),
                  key=lambda r: float(r["trigger_t"]))


def write_trace(path: Path, rows: list[dict]) -> Path:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=TRACE_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return path


def write_schedule(path: Path) -> Path:
    entries = [
        ("camera", "station", "camera_image", "periodic", 1 / 30, 0.0, "fixed", 0.0, "skip"),
        ("features", "localization", "features", "after:camera", 1 / 30, HOP, "fixed", 0.025,
         "pipeline"),
        ("landmark", "localization", "landmark_match", "after:features", 1 / 30, 0.027,
         "fixed", LANDMARK_LATENCY, "skip"),
        ("path_planner", "navigation", "motor_command", "after:grid_map", 0.05, 0.003,
         "measured", 0.010, "skip"),
        ("odometry", "localization", "odometry", "periodic", 1 / 15, 0.0, "fixed", 0.001,
         "skip"),
    ]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SCHEDULE_COLUMNS)
        w.writerows([*e, HOP] for e in entries)
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("run")
    write_trace(d / "trace.csv", synthetic_rows())
    write_schedule(d / "schedule.csv")
    return d


@pytest.fixture(scope="module")
def trace(run_dir):
    return load_trace(run_dir / "trace.csv")


def test_load_keeps_every_row(trace):
    assert len(trace) == 300 + 500 + 200 + 3 * 300 + 500 + 2 * 200
    assert trace.refused == ()
    assert np.isnan(trace.release_t[trace.status != "released"]).all()
    assert trace.modules()[:3] == ["camera", "imu", "lrf"]


def test_data_age_per_consumer_input(trace):
    age = data_age(trace)
    assert age[("features", "camera_image")].count == 300
    assert age[("features", "camera_image")].max == pytest.approx(HOP)
    # The landmark matcher reads features of a frame taken 27 ms earlier; dropped
    # triggers read nothing, so only its 4 accepted triggers count.
    assert age[("landmark", "features")].count == 4
    assert age[("landmark", "features")].median == pytest.approx(0.027)
    # 50 Hz reader of a 30 Hz stream: ages cycle 0, 20, 6.7, 26.7, 13.3 ms (+ the hop).
    cam = age[("road_heading", "camera_image")]
    assert cam.count == 500
    assert cam.median == pytest.approx(HOP + 1 / 75)
    assert cam.p95 == pytest.approx(HOP + 2 / 75)
    assert cam.max == pytest.approx(HOP + 2 / 75)
    # 20 Hz grid map reading the 50 Hz road heading: 21 ms (99 even j), 11 ms (100 odd j).
    heading = age[("grid_map", "road_heading")]
    assert heading.count == 199
    assert heading.median == pytest.approx(0.011)
    assert heading.max == pytest.approx(0.021)


def test_chains(trace):
    c = chains(trace)
    assert set(c) == {"camera -> motor_command", "lrf -> motor_command", "camera -> location"}
    lrf = c["lrf -> motor_command"]
    assert lrf.latency.count == 200 and lrf.modules == ("path_planner",)
    assert lrf.latency.median == pytest.approx(0.015)
    assert lrf.latency.max == pytest.approx(0.015)
    # Planner at j/20 + 3 ms uses the frame located by then: 48.3 ms (j even), 65 ms (j odd);
    # j = 0, 1 have none yet (frame 0 published no location).
    cam = c["camera -> motor_command"]
    assert cam.latency.count == 198
    assert cam.latency.max == pytest.approx(0.065)
    assert cam.latency.median == pytest.approx((0.015 + 1 / 30 + 0.065) / 2)
    loc = c["camera -> location"]
    assert loc.latency.count == 299  # the "none" first frame published nothing
    assert loc.latency.median == pytest.approx(HOP + 0.025 + HOP + 0.001)


def test_chains_absent_when_sink_missing(tmp_path):
    rows = synthetic_rows(subsystems=("station", "road"))
    assert chains(_trace_of(rows, tmp_path)) == {}


def _trace_of(rows: list[dict], directory: Path):
    return load_trace(write_trace(directory / "trace.csv", rows))


def test_rates_and_drops(trace):
    r = rates(trace)
    assert r["camera"].triggers == 300 and r["camera"].output_hz == pytest.approx(30.0)
    assert r["imu"].output_hz == pytest.approx(50.0)
    lm = r["landmark"]
    # Accepted at frames 0, 90, 180, 270; the last is still in flight at 10 s.
    assert (lm.triggers, lm.released, lm.pending, lm.dropped) == (300, 3, 1, 296)
    assert lm.trigger_hz == pytest.approx(30.0)
    assert lm.output_hz == pytest.approx(1 / 3)
    assert r["localizer"].none == 1 and r["localizer"].released == 299


def test_compute_vs_declared(trace, run_dir):
    schedule = load_schedule(run_dir / "schedule.csv")
    c = compute_vs_declared(trace, schedule)
    assert c["features"].frac_over == pytest.approx(0.5)
    assert c["features"].wall.median == pytest.approx(0.025)
    assert c["features"].wall.p95 == pytest.approx(0.030)
    assert c["landmark"].wall.count == 4 and c["landmark"].frac_over == 0.0
    assert c["path_planner"].frac_over == 1.0  # 11 ms wall vs 10 ms declared
    assert c["path_planner"].latency_kind == "measured"
    assert np.isnan(c["grid_map"].declared_s)  # not in the schedule
    assert c["odometry"].wall.count == 0  # scheduled, never triggered
    # Declared 0 ms (instantaneous): no "over declared" fraction, even with wall time.
    assert c["camera"].wall.count > 0 and np.isnan(c["camera"].frac_over)


def _png(path: Path) -> np.ndarray:
    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and img.shape[1] == 1760
    return img[..., :3]


def test_charts_for_present_subsystems_only(tmp_path):
    trace = _trace_of(synthetic_rows(subsystems=("station", "localization")), tmp_path)
    paths = draw_timelines(trace, 0.0, 10.0, tmp_path / "tl")
    assert [p.name for p in paths] == ["timeline_fig05_localization.png",
                                       "timeline_fig14_all.png"]
    img = _png(paths[0])
    assert img.std() > 0.05
    # Maroon localization blocks (#800000) are drawn.
    maroon = (np.abs(img[..., 0] - 0.5) < 0.1) & (img[..., 1] < 0.15) & (img[..., 2] < 0.15)
    assert maroon.sum() > 500
    # Rows of Fig. 5: the camera feeding it, then the localization modules; no IMU or LRF.
    assert chart_modules(trace, "localization") == ["camera", "features", "landmark",
                                                    "localizer"]


def test_chart_rows_and_size(trace, tmp_path):
    paths = draw_timelines(trace, 2.0, 4.0, tmp_path)
    assert len(paths) == 4
    # Fig. 12: the three sensors, the road heading estimate, then the navigation modules.
    assert chart_modules(trace, "navigation") == ["camera", "imu", "lrf", "road_heading",
                                                  "grid_map", "path_planner"]
    all_rows = chart_modules(trace, None)
    assert all_rows[:3] == ["camera", "imu", "lrf"] and all_rows[-1] == "path_planner"
    img = _png(paths[-1])
    assert abs(img.shape[0] - (1.9 + 0.42 * 9) * 110) <= 1  # 9 rows
    with pytest.raises(ValueError, match="t1"):
        draw_timelines(trace, 4.0, 4.0, tmp_path)


def test_malformed_number_names_file_line_column(tmp_path):
    path = write_trace(tmp_path / "bad.csv", synthetic_rows(subsystems=("station",))[:10])
    lines = path.read_text().splitlines()
    cells = lines[4].split(",")
    cells[TRACE_COLUMNS.index("trigger_t")] = "0.1x"
    lines[4] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(TraceFileError) as e:
        load_trace(path)
    msg = str(e.value)
    assert "bad.csv:5:" in msg and "'trigger_t'" in msg and "0.1x" in msg
    lenient = load_trace(path, strict=False)
    assert len(lenient) == 9 and [r.line for r in lenient.refused] == [5]
    assert "REFUSED 1 malformed row(s): line 5" in format_report(lenient, None)


@pytest.mark.parametrize("mutate, expect", [
    (lambda r: r.update(inputs="{not json"), "'inputs': bad JSON"),
    (lambda r: r.update(sources='{"camera_image": "x"}'), "'sources': stamp of 'camera_image'"),
    (lambda r: r.update(status="late"), "'status': 'late'"),
    (lambda r: r.update(status="dropped"), "'release_t': must be empty"),
    (lambda r: r.update(release_t="-1.0"), "'release_t': -1.0 is before trigger_t"),
    (lambda r: r.update(seq="1.5"), "'seq'"),
])
def test_malformed_fields(tmp_path, mutate, expect):
    rows = synthetic_rows(subsystems=("station",))[:3]
    mutate(rows[1])
    path = write_trace(tmp_path / "t.csv", rows)
    with pytest.raises(TraceFileError, match=re.escape(f"t.csv:3: column {expect}")):
        load_trace(path)


def test_missing_column_and_bad_schedule(tmp_path):
    p = tmp_path / "trace.csv"
    p.write_text("module,subsystem,output,seq,trigger_t,release_t,status,latency_s,inputs\n")
    with pytest.raises(TraceFileError, match=r"trace.csv:1: header lacks column\(s\) "
                                             r"\['wall_s', 'sources'\]"):
        load_trace(p)
    s = write_schedule(tmp_path / "schedule.csv")
    s.write_text(s.read_text().replace("after:grid_map", "whenever"))
    with pytest.raises(TraceFileError, match=r"schedule.csv:5: column 'trigger'.*'whenever'"):
        load_schedule(s)


def test_cli_report_charts_and_json(run_dir, capsys):
    assert timing_main([str(run_dir / "trace.csv"), "--window", "1", "3", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    payload = json.loads(out[-1])
    assert payload["rates"]["landmark"]["dropped"] == 296
    assert payload["rates"]["landmark"]["output_hz"] == pytest.approx(1 / 3)
    assert payload["compute_vs_declared"]["features"]["frac_over"] == pytest.approx(0.5)
    assert payload["compute_vs_declared"]["grid_map"]["declared_s"] is None
    assert payload["data_age"]["grid_map"]["road_heading"]["max"] == pytest.approx(0.021)
    assert payload["window"] == [1.0, 3.0]
    assert sorted(Path(p).name for p in payload["charts"]) == sorted(
        f"timeline_fig{n}.png" for n in ("05_localization", "10_road", "12_navigation",
                                         "14_all"))
    assert all(Path(p).parent == run_dir / "timeline" for p in payload["charts"])
    text = "\n".join(out)
    for heading in ("Module rates", "Data age at consumers", "End-to-end latency chains",
                    "Compute vs declared latency"):
        assert heading in text
    assert "50.0%" in text  # features over its declared latency


def test_cli_errors_exit_2_without_traceback(tmp_path, capsys):
    path = write_trace(tmp_path / "broken.csv", synthetic_rows(subsystems=("station",))[:5])
    path.write_text(path.read_text().replace(",0.0,0.004,", ",zero,0.004,", 1))
    assert timing_main([str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "broken.csv:2:" in err and "'latency_s'" in err and "zero" in err
    assert timing_main([str(tmp_path / "nowhere.csv")]) == 2
    assert "nowhere.csv" in capsys.readouterr().err
    good = write_trace(tmp_path / "good.csv", synthetic_rows(subsystems=("station",))[:5])
    assert timing_main([str(good), "--schedule", str(tmp_path / "none.csv")]) == 2
    assert "none.csv" in capsys.readouterr().err
    assert timing_main([str(good), "--window", "3", "1"]) == 2
    assert "T1 must be after T0" in capsys.readouterr().err
    assert timing_main(["--window", "1"]) == 2  # argparse usage error


def test_cli_says_a_trace_cut_at_a_row_boundary_is_incomplete(tmp_path, capsys):
    out = tmp_path / "run"
    with StagedOutput(out) as stage:
        write_trace(stage.path / "trace.csv", synthetic_rows())
        (stage.path / COMPLETE_MARKER).write_text("{}")
        stage.commit()
    trace = out / "trace.csv"
    assert timing_main([str(trace)]) == 0
    assert "warning" not in capsys.readouterr().err
    lines = trace.read_text().splitlines(keepends=True)
    trace.write_text("".join(lines[:len(lines) // 2]))  # whole rows: the CSV still parses
    assert timing_main([str(trace)]) == 0
    err = capsys.readouterr().err
    assert f"beobot timing: warning: {trace}: incomplete: " in err and "bytes its run wrote" in err
    loose = write_trace(tmp_path / "loose.csv", synthetic_rows())
    assert timing_main([str(loose)]) == 0
    assert "whether it is complete is unknown" in capsys.readouterr().err
