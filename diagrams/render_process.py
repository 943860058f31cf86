"""RenderProcess: the station camera rendered in a worker process (DESIGN.md "Parallel execution").

The camera render is the largest single cost of a run (~14 ms a frame on
llvmpipe) and, done at the trigger, it sits on the simulator's critical path.
A real camera delivers a frame about one frame period after exposure
(``CameraConfig.timing``), so the frame triggered at t may be rendered while
the simulator advances, as long as it is ready at t + latency. The render
cannot move to a thread: RenderEngineVtk's EGL context is bound to the thread
that made it, and a render holds the GIL. So a process of its own builds the
station's scene (``PoseRenderer.for_station``) and draws each snapshot the
camera sends it: the robot pose and the crowd's state at the trigger. The
frame is the one the station's own RgbdSensor would draw at that instant,
pixel for pixel (``tests/test_parallel_execution.py``).

The process ends with the run (``close``), at interpreter exit, and by
itself when its pipe closes, i.e. whenever the simulating process dies, even
by SIGKILL: it never outlives the run.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import threading
import traceback
import weakref

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from beobot_drake.config import Scenario

# Set before the worker imports numpy/OpenCV: one thread each, the render has the core.
_WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
_READY_TIMEOUT_S = 300.0


def _serve(conn, scenario_yaml: str, env: dict[str, str]) -> None:
    """The worker: build the scene, then answer (x, y, yaw, crowd_state) with RGB bytes.

    The scenario comes as its typed YAML: Drake's config structs in it do not pickle.
    """
    os.environ.update(env)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml)
        from beobot_drake.diagrams.pose_renderer import PoseRenderer
        from beobot_drake.world.loaded_world import load_world

        renderer = PoseRenderer.for_station(scenario, load_world(scenario.world.campus))
        conn.send(("ready", None))
    except Exception:  # noqa: BLE001 - the parent raises it with the worker's traceback
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):
            return  # the simulating process is gone
        if request is None:
            return
        try:
            rgb = renderer.render_snapshot(*request)
        except Exception:  # noqa: BLE001 - the parent raises it with the worker's traceback
            conn.send_bytes(("render failed:\n" + traceback.format_exc()).encode())
            return
        try:
            conn.send_bytes(rgb.tobytes())
        except (BrokenPipeError, OSError):
            return


def _stop(conn, proc) -> None:
    """Ask the worker to stop, then terminate it if it does not (idempotent)."""
    try:
        conn.send(None)
    except (BrokenPipeError, OSError):
        pass
    proc.join(timeout=5.0)
    if proc.is_alive():
        proc.terminate()
        proc.join(timeout=5.0)
    conn.close()


class RenderProcess:
    """Client of one render worker process; ``render_snapshot`` as ``PoseRenderer``'s.

    The worker starts at ``start()`` or at the first render, not at
    construction, so a station that is built but never run costs no process.
    It ends at ``close()`` or at interpreter exit.
    """

    def __init__(self, scenario: Scenario) -> None:
        cam = scenario.station.camera
        self._shape = (cam.height, cam.width, 3)
        self._scenario = scenario
        self._lock = threading.Lock()
        self._conn = self._proc = None
        self._finalizer: weakref.finalize | None = None
        self._ready = False
        self._closed = False

    def start(self) -> None:
        """Start the worker (it builds its scene while the caller goes on); idempotent."""
        with self._lock:
            self._start()

    def _start(self) -> None:
        if self._proc is not None:
            return
        if self._closed:
            raise RuntimeError("RenderProcess: start after close()")
        ctx = mp.get_context("spawn")  # Drake and VTK are not fork-safe
        self._conn, child = ctx.Pipe()
        env = {**_WORKER_ENV, "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS", "")}
        env = {k: v for k, v in env.items() if v}
        self._proc = ctx.Process(target=_serve, args=(child, yaml_dump_typed(self._scenario), env),
                                 name="beobot-render", daemon=True)
        self._proc.start()
        child.close()
        # Runs at close() or at exit, whichever is first.
        self._finalizer = weakref.finalize(self, _stop, self._conn, self._proc)

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def wait_ready(self) -> None:
        """Start the worker if needed and block until it has built its scene."""
        with self._lock:
            self._start()
            if not self._ready:
                self._await_ready()

    def _await_ready(self) -> None:
        if not self._conn.poll(_READY_TIMEOUT_S):
            raise RuntimeError(f"render worker (pid {self.pid}) did not start within "
                               f"{_READY_TIMEOUT_S:.0f} s")
        kind, detail = self._conn.recv()
        if kind != "ready":
            raise RuntimeError(f"render worker (pid {self.pid}) failed to start:\n{detail}")
        self._ready = True

    def render_snapshot(self, x: float, y: float, yaw: float,
                        crowd_state: np.ndarray | None) -> np.ndarray:
        """The station camera's frame from (x, y, yaw) with the crowd in ``crowd_state``."""
        with self._lock:
            self._start()
            if not self._ready:
                self._await_ready()
            self._conn.send((float(x), float(y), float(yaw),
                             None if crowd_state is None else np.asarray(crowd_state)))
            try:
                data = self._conn.recv_bytes()
            except EOFError:
                raise RuntimeError(f"render worker (pid {self.pid}) died") from None
        if len(data) != int(np.prod(self._shape)):
            raise RuntimeError(f"render worker (pid {self.pid}): "
                               f"{data[:2000].decode(errors='replace')}")
        return np.frombuffer(data, np.uint8).reshape(self._shape)

    def cpu_s(self) -> float:
        """CPU seconds the worker has used so far (user + system, all its threads)."""
        try:
            with open(f"/proc/{self.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except (OSError, TypeError):
            return 0.0
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def peak_rss_mb(self) -> float:
        """The worker's peak resident memory so far (MiB; 0 before it starts or once it ends)."""
        try:
            with open(f"/proc/{self.pid}/status") as f:
                kib = next(int(line.split()[1]) for line in f if line.startswith("VmHWM"))
        except (OSError, StopIteration, TypeError):
            return 0.0
        return kib / 1024.0

    def close(self) -> None:
        """End the worker (idempotent)."""
        with self._lock:
            self._closed = True
            if self._finalizer is not None:
                self._finalizer()
