"""Deterministic procedural textures for the campus (DESIGN.md "World", §3.1, §3.2.1).

Landmark matching (§3.1, SIFT + salient regions) needs high-contrast detail
that does not repeat: a row of identical windows aliases. So each facade draws
bays of varied width, windows with their own frame, blinds, curtains and
lighting, doors with signs, posters and banners with letters (cv2.putText),
colored panels and murals, all from a seeded generator. Road recognition
(§3.2.1) needs a road surface that differs from its flanks; the surfaces here
are tileable (glTF REPEAT) and the edge lines and curbs are separate geometry.

Every function returns an RGB ``uint8`` array and depends only on its
arguments, so the generated campus is byte-identical on every run.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import cv2
import numpy as np

from beobot_drake.world.campus_spec import WALL_STYLES

# Tile size in metres of each road surface and ground (flank, plaza) texture.
ROAD_TILE_M = {"asphalt_dark": 4.0, "asphalt_light": 4.0, "concrete": 6.0, "brick": 3.0,
               "pavers": 3.0}
GROUND_TILE_M = {"grass": 5.0, "grass_dry": 5.0, "paving": 4.0, "mulch": 4.0, "plaza": 6.0}

_WORDS = (
    "LIBRARY", "HALL", "CENTER", "CAFE", "BOOKS", "EXIT", "LAB", "STUDENT", "UNION", "SCIENCE",
    "ARTS", "MUSIC", "LAW", "BUSINESS", "MEDIA", "GYM", "TICKETS", "OFFICE", "ROOM", "NORTH",
    "SOUTH", "EAST", "WEST", "INFO", "PARKING", "COFFEE", "PIZZA", "SALE", "OPEN", "TODAY",
    "CONCERT", "LECTURE", "SEMINAR", "CLUB", "FILM", "EXPO", "JAZZ", "TEAM", "GAME", "ATRIUM",
    "GALLERY", "RECITAL", "CAREERS", "HEALTH", "CLINIC", "POST", "BANK", "DELI", "SUSHI", "TACOS",
)
_POSTER_COLORS = ((230, 40, 40), (250, 200, 30), (30, 120, 220), (40, 170, 80), (240, 120, 20),
                  (150, 50, 170), (250, 250, 250), (20, 20, 20), (0, 170, 180), (230, 80, 160))
_FONTS = (cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_TRIPLEX,
          cv2.FONT_HERSHEY_COMPLEX)

Color = tuple[int, int, int]


def stable_seed(*parts: object) -> int:
    """A seed that depends only on ``parts`` (Python's ``hash`` is salted per process)."""
    return zlib.crc32("/".join(str(p) for p in parts).encode())


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write an RGB image as PNG (maximum compression; deterministic bytes)."""
    ok, data = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]),
                            [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise RuntimeError(f"{path}: PNG encoding failed")
    Path(path).write_bytes(data.tobytes())


def _shade(c: Color, f: float) -> Color:
    return tuple(int(np.clip(v * f, 0, 255)) for v in c)


def _pick(rng: np.random.Generator, seq):
    return seq[int(rng.integers(len(seq)))]


def _rect(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, color: Color) -> None:
    h, w = img.shape[:2]
    x0, x1 = max(0, x0), min(w, x1)
    y0, y1 = max(0, y0), min(h, y1)
    if x1 > x0 and y1 > y0:
        img[y0:y1, x0:x1] = color


def _text(img: np.ndarray, text: str, x0: int, y0: int, x1: int, y1: int, color: Color,
          font: int, thick: int = 1) -> None:
    """Fit ``text`` into the box (x0, y0)-(x1, y1), centred."""
    bw, bh = x1 - x0, y1 - y0
    if bw < 6 or bh < 5 or not text:
        return
    (tw, th), _ = cv2.getTextSize(text, font, 1.0, thick)
    scale = min(bw * 0.9 / tw, bh * 0.8 / th)
    if scale < 0.2:
        return
    (tw, th), _ = cv2.getTextSize(text, font, scale, thick)
    org = (x0 + (bw - tw) // 2, y0 + (bh + th) // 2)
    cv2.putText(img, text, org, font, scale, color, thick, cv2.LINE_AA)


def _label(rng: np.random.Generator) -> str:
    word = _pick(rng, _WORDS)
    r = rng.random()
    if r < 0.3:
        return f"{word} {int(rng.integers(1, 400))}"
    if r < 0.5:
        return f"{_pick(rng, _WORDS)} {word}"
    return word


def building_name(seed: int) -> str:
    """A name for a building's signs, e.g. ``"SCIENCE HALL 12"``."""
    rng = np.random.default_rng(seed)
    return f"{_pick(rng, _WORDS)} {_pick(rng, ('HALL', 'CENTER', 'BLDG', 'LIBRARY', 'HOUSE'))}" \
        f" {int(rng.integers(1, 99))}"


def _poster(img: np.ndarray, rng: np.random.Generator, x0: int, y0: int, x1: int,
            y1: int) -> None:
    """A poster: bright background, a shape and one to three lines of letters."""
    bg = _pick(rng, _POSTER_COLORS)
    fg = (20, 20, 20) if sum(bg) > 380 else (250, 250, 250)
    _rect(img, x0, y0, x1, y1, bg)
    w, h = x1 - x0, y1 - y0
    shape = int(rng.integers(3))
    accent = _pick(rng, _POSTER_COLORS)
    cx, cy = x0 + w // 2, y0 + int(h * 0.35)
    if shape == 0:
        cv2.circle(img, (cx, cy), max(2, int(min(w, h) * 0.22)), accent, -1, cv2.LINE_AA)
    elif shape == 1:
        pts = np.array([[x0 + w // 5, y0 + int(h * 0.55)], [cx, y0 + h // 10],
                        [x1 - w // 5, y0 + int(h * 0.55)]], np.int32)
        cv2.fillPoly(img, [pts], accent, cv2.LINE_AA)
    else:
        for i in range(3):
            yy = y0 + h // 8 + i * h // 8
            _rect(img, x0 + w // 8, yy, x1 - w // 8, yy + max(1, h // 16), accent)
    lines = int(rng.integers(1, 4))
    ty0 = y0 + int(h * 0.6)
    lh = max(1, (y1 - ty0) // lines)
    font = _pick(rng, _FONTS)
    for i in range(lines):
        _text(img, _label(rng), x0 + 1, ty0 + i * lh, x1 - 1, ty0 + (i + 1) * lh, fg, font)
    cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), _shade(bg, 0.5), 1)


def _wall(img: np.ndarray, rng: np.random.Generator, style: str, color: Color,
          k: float) -> None:
    h, w = img.shape[:2]
    img[:] = color
    if style == "brick":
        mortar = _shade(color, 1.25)
        course = max(3, int(round(0.3 * k)))
        for row, y in enumerate(range(0, h, course)):
            img[y, :] = mortar
            off = (row % 2) * course
            img[y:y + course, off::2 * course] = mortar
    elif style == "panels":
        x = 0
        while x < w:
            pw = int(k * rng.uniform(1.2, 3.0))
            y = 0
            while y < h:
                ph = int(k * rng.uniform(1.0, 2.5))
                _rect(img, x + 1, y + 1, x + pw, y + ph, _shade(color, rng.uniform(0.85, 1.12)))
                y += ph
            x += pw
    elif style == "glass":
        img[:] = _shade(color, 0.55)
        for _ in range(int(w * h / (k * k * 20)) + 1):
            x0, y0 = int(rng.integers(w)), int(rng.integers(h))
            _rect(img, x0, y0, x0 + int(k * rng.uniform(1, 4)), y0 + int(k * rng.uniform(1, 3)),
                  _shade(color, rng.uniform(0.7, 1.2)))
        step = max(4, int(1.5 * k))
        img[:, ::step] = (60, 60, 65)
        img[::step, :] = (60, 60, 65)


def _window(img: np.ndarray, rng: np.random.Generator, x0: int, y0: int, x1: int, y1: int,
            frame: Color) -> None:
    """One window with its own glass tone, blinds, curtains or light (no two alike)."""
    glass = _shade((70, 90, 110), rng.uniform(0.5, 1.4))
    r = rng.random()
    if r < 0.12:
        glass = (240, 210, 120)  # lit interior
    _rect(img, x0, y0, x1, y1, frame)
    fw = max(1, (x1 - x0) // 12)
    gx0, gy0, gx1, gy1 = x0 + fw, y0 + fw, x1 - fw, y1 - fw
    _rect(img, gx0, gy0, gx1, gy1, glass)
    if 0.12 <= r < 0.55:
        blind = _pick(rng, ((235, 235, 225), (200, 190, 160), (150, 150, 150), (90, 110, 150),
                            (200, 120, 80)))
        by = gy0 + int((gy1 - gy0) * rng.uniform(0.15, 1.0))
        _rect(img, gx0, gy0, gx1, by, blind)
        img[gy0:by:3, max(gx0, 0):max(gx1, 0)] = _shade(blind, 0.75)
    elif 0.55 <= r < 0.7:
        curtain = _pick(rng, _POSTER_COLORS)
        cw = int((gx1 - gx0) * rng.uniform(0.2, 0.45))
        _rect(img, gx0, gy0, gx0 + cw, gy1, curtain)
        if rng.random() < 0.5:
            _rect(img, gx1 - cw, gy0, gx1, gy1, curtain)
    elif 0.7 <= r < 0.76 and gx1 - gx0 > 8:
        _poster(img, rng, gx0 + 2, gy0 + 2, gx1 - 2, gy1 - 2)
    if rng.random() < 0.5 and gx1 - gx0 > 10:
        mid = (gx0 + gx1) // 2
        _rect(img, mid, gy0, mid + fw, gy1, frame)
    _rect(img, x0 - fw, y1, x1 + fw, y1 + max(1, fw), (215, 215, 210))


def _mural(img: np.ndarray, rng: np.random.Generator, x0: int, y0: int, x1: int, y1: int) -> None:
    for _ in range(int(rng.integers(6, 14))):
        pts = np.column_stack([rng.integers(x0, max(x0 + 1, x1), 5),
                               rng.integers(y0, max(y0 + 1, y1), 5)]).astype(np.int32)
        cv2.polylines(img, [pts], False, _pick(rng, _POSTER_COLORS),
                      int(rng.integers(2, 6)), cv2.LINE_AA)


def facade(seed: int, width_m: float, height_m: float, px_per_m: float, wall_style: str,
           palette: list[Color], accent: Color, name: str) -> np.ndarray:
    """A building's street facade, ``height_m`` x ``width_m`` at ``px_per_m``.

    Row 0 is the top of the wall. Bays have random widths; every window,
    poster, door and sign is drawn with its own random parameters.
    """
    if wall_style not in WALL_STYLES:
        raise ValueError(f"facade {name}: wall_style {wall_style!r} not in {WALL_STYLES}")
    rng = np.random.default_rng(seed)
    k = px_per_m
    h, w = max(8, int(round(height_m * k))), max(8, int(round(width_m * k)))
    img = np.zeros((h, w, 3), np.uint8)
    wall = _pick(rng, palette)
    _wall(img, rng, wall_style, wall, k)
    frame = _pick(rng, ((240, 240, 235), (45, 45, 50), accent, _shade(wall, 0.6)))
    ground_h = rng.uniform(3.8, 5.0)
    floor_h = rng.uniform(3.2, 4.0)
    n_upper = max(0, int((height_m - ground_h - 0.8) / floor_h))
    win_h = rng.uniform(0.45, 0.65)
    bays = []
    x = rng.uniform(0.5, 1.5)
    while x < width_m - 2.0:
        bw = min(rng.uniform(2.4, 4.6), width_m - 0.5 - x)
        bays.append((x, bw, rng.uniform(0.45, 0.75)))
        x += bw
    # Upper floors: one window per bay, width fixed per bay column, details per window.
    for f in range(n_upper):
        top = height_m - ground_h - (f + 1) * floor_h
        for bx, bw, frac in bays:
            ww = bw * frac
            wx0 = int((bx + (bw - ww) / 2) * k)
            wy0 = int((top + floor_h * (1 - win_h) / 2) * k)
            if rng.random() < 0.08:
                _rect(img, int(bx * k) + 2, int(top * k) + 2, int((bx + bw) * k) - 2,
                      int((top + floor_h) * k) - 2, _shade(accent, rng.uniform(0.8, 1.1)))
                continue
            _window(img, rng, wx0, wy0, wx0 + int(ww * k), wy0 + int(floor_h * win_h * k), frame)
        if wall_style == "plaster":
            _rect(img, 0, int((top + floor_h) * k) - 1, w, int((top + floor_h) * k) + 1,
                  _shade(wall, 0.8))
    # Ground floor: doors with signs, shop windows, posters.
    gy0 = int((height_m - ground_h) * k)
    _rect(img, 0, gy0 - max(2, int(0.25 * k)), w, gy0, _shade(accent, 0.9))
    n_doors = max(1, min(len(bays), int(rng.integers(1, 3))))
    door_bays = set(rng.choice(len(bays), size=n_doors, replace=False).tolist()) if bays else set()
    for i, (bx, bw, _) in enumerate(bays):
        x0, x1 = int(bx * k), int((bx + bw) * k)
        if i in door_bays:
            dw = min(bw - 0.4, rng.uniform(1.2, 2.4))
            dx0 = int((bx + (bw - dw) / 2) * k)
            dy0 = h - int(2.5 * k)
            _rect(img, dx0 - 2, dy0 - 2, dx0 + int(dw * k) + 2, h, (40, 40, 45))
            glass = _shade((80, 100, 110), rng.uniform(0.7, 1.3))
            _rect(img, dx0, dy0, dx0 + int(dw * k), h, glass)
            _rect(img, dx0 + int(dw * k) // 2, dy0, dx0 + int(dw * k) // 2 + 1, h, (40, 40, 45))
            sy1 = dy0 - int(0.3 * k)
            sy0 = sy1 - int(rng.uniform(0.6, 1.0) * k)
            bg = _pick(rng, _POSTER_COLORS)
            _rect(img, x0 + 2, sy0, x1 - 2, sy1, bg)
            _text(img, name if rng.random() < 0.5 else _label(rng), x0 + 2, sy0, x1 - 2, sy1,
                  (20, 20, 20) if sum(bg) > 380 else (250, 250, 250), _pick(rng, _FONTS), 2)
        else:
            kind = rng.random()
            if kind < 0.45:
                _window(img, rng, x0 + int(0.3 * k), h - int(3.2 * k), x1 - int(0.3 * k),
                        h - int(0.6 * k), frame)
            if kind < 0.85:
                pw = int(rng.uniform(0.6, 1.1) * k)
                ph = int(rng.uniform(0.9, 1.5) * k)
                px = x0 + int(rng.integers(0, max(1, x1 - x0 - pw)))
                py = h - int(rng.uniform(1.6, 2.6) * k)
                _poster(img, rng, px, py, px + pw, py + ph)
            else:
                _mural(img, rng, x0, gy0 + 2, x1, h)
    # Building name board near the roof and a vertical banner: unique, large letters.
    if height_m > 6.0:
        bw_ = min(w - 4, int(rng.uniform(0.3, 0.6) * w))
        bx0 = int(rng.integers(2, max(3, w - bw_ - 2)))
        by0 = int(0.3 * k)
        board = _pick(rng, ((250, 250, 250), (30, 30, 35), accent))
        _rect(img, bx0, by0, bx0 + bw_, by0 + int(1.0 * k), board)
        _text(img, name, bx0, by0, bx0 + bw_, by0 + int(1.0 * k),
              (20, 20, 20) if sum(board) > 380 else (250, 250, 250), _pick(rng, _FONTS), 2)
    if rng.random() < 0.6 and n_upper >= 2:
        bx = int(rng.uniform(0.1, 0.9) * w)
        bw_ = int(0.8 * k)
        by0 = int((height_m - ground_h - 2 * floor_h) * k)
        bg = _pick(rng, _POSTER_COLORS)
        _rect(img, bx, by0, bx + bw_, by0 + int(2.6 * k), bg)
        banner = np.ascontiguousarray(np.rot90(img[by0:by0 + int(2.6 * k), bx:bx + bw_]))
        _text(banner, _pick(rng, _WORDS), 0, 0, banner.shape[1], banner.shape[0],
              (20, 20, 20) if sum(bg) > 380 else (250, 250, 250), _pick(rng, _FONTS))
        img[by0:by0 + banner.shape[1], bx:bx + banner.shape[0]] = np.rot90(banner, -1)
    for _ in range(int(rng.integers(0, 3))):
        px = int(rng.integers(0, w))
        _rect(img, px, 0, px + max(1, int(0.12 * k)), h, (70, 70, 75))
    _rect(img, 0, 0, w, max(1, int(0.4 * k)), _shade(wall, 0.7))
    _rect(img, 0, h - max(1, int(0.3 * k)), w, h, _shade(wall, 0.55))
    return img


def side_wall(seed: int, wall_style: str, palette: list[Color], width_px: int,
              height_px: int, px_per_m: float) -> np.ndarray:
    """A plainer wall for a building's sides and back: a few windows, no signs."""
    rng = np.random.default_rng(seed)
    img = np.zeros((height_px, width_px, 3), np.uint8)
    _wall(img, rng, wall_style, palette[0], px_per_m)
    k = px_per_m
    for y in np.arange(1.0, height_px / k - 2.0, 3.6):
        for x in np.arange(1.0, width_px / k - 1.5, 3.0):
            _window(img, rng, int(x * k), int(y * k), int((x + 1.4) * k), int((y + 1.8) * k),
                    (220, 220, 215))
    return img


def road_surface(kind: str, size: int = 256) -> np.ndarray:
    """A tileable road surface covering ``ROAD_TILE_M[kind]`` metres per tile."""
    if kind not in ROAD_TILE_M:
        raise ValueError(f"road surface {kind!r} not in {sorted(ROAD_TILE_M)}")
    rng = np.random.default_rng(stable_seed("road", kind))
    k = size / ROAD_TILE_M[kind]
    base = {"asphalt_dark": (62, 62, 66), "asphalt_light": (118, 116, 112),
            "concrete": (170, 168, 160), "brick": (150, 70, 55), "pavers": (140, 138, 132)}[kind]
    img = np.zeros((size, size, 3), np.uint8)
    img[:] = base
    if kind.startswith("asphalt"):
        n = size * size // 40
        ys, xs = rng.integers(0, size, n), rng.integers(0, size, n)
        img[ys, xs] = np.clip(np.array(base) + rng.integers(-25, 26, (n, 1)), 0, 255)
        for _ in range(3):
            pts = np.cumsum(rng.integers(-6, 7, (12, 2)), axis=0) + rng.integers(0, size, 2)
            cv2.polylines(img, [np.mod(pts, size).astype(np.int32)], False,
                          _shade(base, 0.7), 1)
    elif kind == "concrete":
        step = size // 2
        img[::step, :] = _shade(base, 0.7)
        img[:, ::step] = _shade(base, 0.7)
        _rect(img, step + 2, 2, size - 1, step - 1, _shade(base, 0.95))
    else:
        bh = max(4, int(0.1 * k)) if kind == "brick" else max(4, int(0.2 * k))
        bw = 2 * bh
        for row, y in enumerate(range(0, size, bh)):
            off = (row % 2) * bh
            for x in range(-off, size, bw):
                _rect(img, x + 1, y + 1, x + bw, y + bh,
                      _shade(base, rng.uniform(0.94, 1.06)))
    return img


def ground_surface(kind: str, size: int = 256) -> np.ndarray:
    """A tileable flank surface (grass, dry grass, paving, mulch, plaza stone)."""
    if kind not in GROUND_TILE_M:
        raise ValueError(f"ground kind {kind!r} not in {sorted(GROUND_TILE_M)}")
    rng = np.random.default_rng(stable_seed("ground", kind))
    base = {"grass": (70, 130, 50), "grass_dry": (140, 140, 80), "paving": (185, 175, 160),
            "mulch": (95, 65, 45), "plaza": (205, 195, 175)}[kind]
    img = np.zeros((size, size, 3), np.uint8)
    img[:] = base
    if kind in ("grass", "grass_dry", "mulch"):
        n = size * size // 12
        ys, xs = rng.integers(0, size, n), rng.integers(0, size, n)
        img[ys, xs] = np.clip(np.array(base) + rng.integers(-30, 31, (n, 1)), 0, 255)
    else:
        step = size // (4 if kind == "paving" else 3)
        img[::step, :] = _shade(base, 0.75)
        img[:, ::step] = _shade(base, 0.75)
        if kind == "plaza":
            cv2.circle(img, (size // 2, size // 2), size // 3, _shade(base, 0.8), 2)
    return img


def canopy(seed: int, color: Color, size: int = 64) -> np.ndarray:
    """Leafy blotches for tree canopies."""
    rng = np.random.default_rng(seed)
    img = np.zeros((size, size, 3), np.uint8)
    img[:] = _shade(color, 1.3)
    for _ in range(size):
        c = _shade(color, rng.uniform(0.8, 1.7))
        cv2.circle(img, (int(rng.integers(size)), int(rng.integers(size))),
                   int(rng.integers(2, 6)), c, -1)
    return img
