#!/usr/bin/env python3
"""Open a Meshcat replay (``beobot simulate --record replay.html``) in headless Chromium
and check from screenshots that the campus and the robot are drawn, not a blank or an
error page.

    .venv/bin/python scripts/check_replay_browser.py out/replay.html --png out/replay.png

Chromium is Debian's ``chromium`` package (``apt-get install chromium``). The
page's three.js scene renders with WebGL on the CPU (SwiftShader), so no GPU
is needed. Two screenshots of copies of the page are taken with the camera
kept on the robot (a few lines of script added to the copies): one with the
robot, one with the robot hidden.

- The campus: the first screenshot has many colours (facades, road, sky); a
  blank page, an error page or a black WebGL canvas has a few.
- The robot: the two screenshots differ where the robot is drawn.

Exit status 0 when both pass, 1 when one does not, 2 when the browser fails.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

# Quantized colours (32 levels per channel) a drawn scene has at least; an error page
# has about 10, a white or black page 1.
MIN_COLOURS = 200
# No one colour may cover more of the page than this (a blank background would).
MAX_DOMINANT_FRACTION = 0.85
# Share of the pixels the robot must change (60 x 60 cm, 1.2 m tall, seen from ~4 m).
MIN_ROBOT_FRACTION = 0.002
ROBOT_PREFIX = "beobot"  # Meshcat path /drake/<visualizer prefix>/<model instance>
# Once the replay is loaded: stop its animation at the end (each played frame costs a
# CPU render, and headless Chromium's virtual time waits for it), then put the camera
# 2.5 m behind-left of and 2 m above the robot, in three.js' y-up world.
AIM_SCRIPT = """<script>
(function () {
  function robot() {
    const drake = viewer.scene_tree.children["drake"];
    for (const layer of Object.values(drake ? drake.children : {})) {
      const key = Object.keys(layer.children).find(k => k.startsWith("%(prefix)s"));
      if (key) return layer.children[key].object;
    }
    return null;
  }
  const timer = setInterval(function () {
    const model = robot();
    let mesh = null;
    if (model) model.traverse(o => { if (!mesh && o.isMesh) mesh = o; });
    if (!mesh || !(viewer.animator.duration > 0)) return;
    clearInterval(timer);
    viewer.animator.pause();
    viewer.animator.seek(viewer.animator.duration);
    model.visible = %(visible)s;
    const cam = viewer.camera, target = mesh.position.clone();
    mesh.getWorldPosition(target);
    const eye = target.clone();
    eye.x -= 2.5; eye.y += 2.0; eye.z += 2.5;
    cam.position.copy(cam.parent.worldToLocal(eye));
    viewer.controls.target.copy(cam.parent.worldToLocal(target.clone()));
    viewer.controls.update();
    viewer.set_dirty();
  }, 250);
})();
</script>
"""
WINDOW = (1280, 800)
BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def chromium_command(browser: str, page: Path, png: Path, profile: Path,
                     budget_ms: int) -> list[str]:
    """Headless Chromium that loads ``page``, runs it ``budget_ms`` of virtual time and
    writes a screenshot; no network, sync or first-run chatter."""
    return [browser, "--headless", "--no-sandbox", "--disable-gpu",
            # WebGL on the CPU: newer Chromium needs this once the GPU is off.
            "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
            "--disable-quic", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--hide-scrollbars",
            f"--user-data-dir={profile}", f"--screenshot={png}",
            f"--window-size={WINDOW[0]},{WINDOW[1]}", f"--virtual-time-budget={budget_ms}",
            page.resolve().as_uri()]


def aimed_copy(html: Path, out: Path, *, robot_visible: bool) -> Path:
    """A copy of the replay whose camera follows the robot (hidden if not ``robot_visible``)."""
    text = html.read_text()
    if "</body>" not in text:
        raise ValueError(f"{html}: not a Meshcat static HTML page (no </body>)")
    script = AIM_SCRIPT % {"prefix": ROBOT_PREFIX, "visible": str(robot_visible).lower()}
    # The last one: the page's bundled JavaScript holds the string too.
    at = text.rindex("</body>")
    out.write_text(text[:at] + script + text[at:])
    return out


def changed_fraction(a: Path, b: Path) -> float:
    """Share of pixels that differ by more than 30 levels in some channel."""
    pa = np.asarray(Image.open(a).convert("RGB"), np.int16)
    pb = np.asarray(Image.open(b).convert("RGB"), np.int16)
    if pa.shape != pb.shape:
        return 1.0
    return float((np.abs(pa - pb).max(axis=2) > 30).mean())


def screenshot_stats(png: Path) -> dict:
    """Distinct quantized colours, the largest colour's share, mean and spread of grey."""
    rgb = np.asarray(Image.open(png).convert("RGB"))
    q = (rgb // 8).reshape(-1, 3).astype(np.int32)
    codes = q[:, 0] * 1024 + q[:, 1] * 32 + q[:, 2]
    _, counts = np.unique(codes, return_counts=True)
    grey = rgb.mean(axis=2)
    return {"width": rgb.shape[1], "height": rgb.shape[0], "colours": int(len(counts)),
            "dominant_fraction": float(counts.max() / codes.size),
            "grey_mean": float(grey.mean()), "grey_std": float(grey.std())}


def verdict(stats: dict) -> list[str]:
    """The reasons the screenshot looks blank (empty when it passes)."""
    problems = []
    if stats["colours"] < MIN_COLOURS:
        problems.append(f"only {stats['colours']} colours (< {MIN_COLOURS})")
    if stats["dominant_fraction"] > MAX_DOMINANT_FRACTION:
        problems.append(f"one colour covers {100 * stats['dominant_fraction']:.0f}% of the page")
    if stats["grey_std"] < 10.0:
        problems.append(f"flat page (grey std {stats['grey_std']:.1f})")
    return problems


def screenshot(browser: str, page: Path, png: Path, budget_ms: int,
               timeout: float) -> str | None:
    """Take one screenshot; the error text when the browser fails."""
    png.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        cmd = chromium_command(browser, page, png, Path(profile), budget_ms)
        # Its own process group, so a timeout ends the GPU and renderer processes too.
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True, start_new_session=True)
        try:
            _, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            return f"{browser} took over {timeout:.0f} s"
    if not png.is_file():
        return f"{browser} wrote no screenshot (exit {proc.returncode})\n{stderr[-2000:]}"
    return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("html", type=Path, help="the Meshcat static HTML replay")
    p.add_argument("--png", type=Path, help="where to keep the screenshot (default: beside "
                                           "the HTML, .png)")
    p.add_argument("--browser", help="Chromium executable (default: the first on PATH of "
                                     + ", ".join(BROWSERS) + ")")
    p.add_argument("--budget-ms", type=int, default=15000,
                   help="virtual time the page runs before the screenshot (default 15000)")
    p.add_argument("--timeout", type=float, default=120.0, help="wall seconds (default 120)")
    args = p.parse_args(argv)
    if not args.html.is_file():
        print(f"check_replay_browser: no such file {args.html}", file=sys.stderr)
        return 2
    browser = args.browser or next((b for b in BROWSERS if shutil.which(b)), None)
    if browser is None:
        print("check_replay_browser: no Chromium on PATH (apt-get install chromium)",
              file=sys.stderr)
        return 2
    png = args.png or args.html.with_suffix(".png")
    png.parent.mkdir(parents=True, exist_ok=True)
    hidden_png = png.with_name(png.stem + "_no_robot.png")
    with tempfile.TemporaryDirectory(prefix="replay-check-") as tmp:
        for visible, shot in ((True, png), (False, hidden_png)):
            page = aimed_copy(args.html, Path(tmp) / f"replay_{visible}.html",
                              robot_visible=visible)
            error = screenshot(browser, page, shot, args.budget_ms, args.timeout)
            if error is not None:
                print(f"check_replay_browser: {error}", file=sys.stderr)
                return 2
    stats = screenshot_stats(png)
    problems = verdict(stats)
    robot = changed_fraction(png, hidden_png)
    print(f"robot: {100 * robot:.2f}% of the pixels change when it is hidden ({hidden_png})")
    if robot < MIN_ROBOT_FRACTION:
        problems.append(f"the robot is not drawn (hiding it changes {100 * robot:.2f}% "
                        f"< {100 * MIN_ROBOT_FRACTION:.1f}% of the pixels)")
    print(f"screenshot {png}: {stats['width']}x{stats['height']}, {stats['colours']} colours, "
          f"largest colour {100 * stats['dominant_fraction']:.0f}%, grey mean "
          f"{stats['grey_mean']:.0f} std {stats['grey_std']:.0f}")
    if problems:
        print("FAIL: " + "; ".join(problems))
        return 1
    print("OK: the replay draws the campus and the robot")
    return 0


if __name__ == "__main__":
    sys.exit(main())
