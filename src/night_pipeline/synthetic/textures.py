"""Procedural textures of the synthetic drive: RGB uint8 albedo, an alpha for cut-out shapes,
and an emission map for what glows at night (lamp heads, lit windows, car lights).

Every function takes a ``numpy.random.Generator`` so the world is reproducible from a seed.
Facades are drawn with many corners and strokes (windows, bricks, posters with text) so
ORB finds enough features on them, as on real streets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

SIGN_DESIGNS = ("speed_limit", "warning", "stop", "info", "priority", "no_entry")


@dataclass
class Texture:
    """Albedo (H, W, 3) uint8, optional alpha (H, W) uint8, optional emission (H, W) uint8."""

    albedo: np.ndarray
    alpha: np.ndarray | None = None
    emission: np.ndarray | None = None
    pyramid: list = field(default_factory=list, repr=False)

    def level(self, k: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Mip level ``k`` (0 is full size), built lazily, as (albedo, alpha, emission)."""
        if not self.pyramid:
            self.pyramid.append((self.albedo, self.alpha, self.emission))
        while len(self.pyramid) <= k:
            prev = self.pyramid[-1]
            if min(prev[0].shape[:2]) < 8:
                return prev
            self.pyramid.append(tuple(None if a is None else cv2.pyrDown(a) for a in prev))
        return self.pyramid[k]


def _noise(rng: np.random.Generator, h: int, w: int, scale: float, amp: float) -> np.ndarray:
    """Smooth value noise in [-amp, amp] with features about ``scale`` pixels wide."""
    gh, gw = max(2, int(h / scale) + 2), max(2, int(w / scale) + 2)
    coarse = rng.uniform(-amp, amp, size=(gh, gw)).astype(np.float32)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)


def _finish(img: np.ndarray) -> np.ndarray:
    return np.clip(img, 0, 255).astype(np.uint8)


def asphalt(rng: np.random.Generator, size_px: tuple[int, int], px_per_m: float,
            lane_width_m: float, dash_phase_m: float) -> Texture:
    """Road surface of ``size_px = (length, width)`` along +u (length) and across +v (width), with
    lane markings."""
    length_px, width_px = size_px
    h, w = width_px, length_px
    base = rng.uniform(70, 95)
    img = base + _noise(rng, h, w, 30, 10) + _noise(rng, h, w, 3, 8) + rng.normal(0, 6, (h, w))
    img = np.repeat(img[..., None], 3, axis=2).astype(np.float32)
    # cracks and patches give the road some texture of its own
    for _ in range(int(rng.integers(3, 9))):
        p = rng.uniform([0, 0], [w, h]).astype(int)
        q = p + rng.normal(0, 40, 2).astype(int)
        cv2.line(img, tuple(int(v) for v in p), tuple(int(v) for v in q), (45, 45, 45), 2)
    for _ in range(int(rng.integers(1, 4))):
        c = rng.uniform([0, 0], [w, h]).astype(int)
        ax = rng.uniform(10, 50, 2).astype(int)
        val = float(base + rng.uniform(-20, 20))
        cv2.ellipse(img, (int(c[0]), int(c[1])), (int(ax[0]), int(ax[1])), float(rng.uniform(0, 180)),
                    0, 360, (val, val, val), -1)
    lw = max(2, int(0.12 * px_per_m))
    centre = h // 2
    dash, gap = 3.0, 6.0
    s = -dash_phase_m
    while s * px_per_m < w:
        a, b = int(max(0, s * px_per_m)), int(min(w, (s + dash) * px_per_m))
        if b > a:
            img[centre - lw // 2: centre + lw // 2 + 1, a:b] = 225
        s += dash + gap
    edge = int(round((h / px_per_m / 2 - lane_width_m) * px_per_m))
    for row in (max(0, edge), min(h - lw, h - edge - lw)):
        img[row: row + lw, :] = 215
    return Texture(_finish(img))


def sidewalk(rng: np.random.Generator, length_px: int, width_px: int, px_per_m: float) -> Texture:
    """Paving slabs with joints and a kerb line."""
    h, w = width_px, length_px
    img = rng.uniform(120, 150) + _noise(rng, h, w, 20, 12) + rng.normal(0, 5, (h, w))
    img = np.repeat(img[..., None], 3, axis=2).astype(np.float32)
    slab = int(px_per_m * rng.uniform(0.6, 1.0))
    for x in range(int(rng.integers(0, slab)), w, slab):
        cv2.line(img, (x, 0), (x, h), (90, 90, 90), 1)
    for y in range(0, h, slab):
        cv2.line(img, (0, y), (w, y), (90, 90, 90), 1)
    img[: max(2, int(0.15 * px_per_m)), :] = 185
    return Texture(_finish(img))


def facade(rng: np.random.Generator, width_px: int, height_px: int, px_per_m: float,
           lit_window_share: float) -> Texture:
    """A building front: wall, windows in a grid, a door, posters and signs with text."""
    h, w = height_px, width_px
    wall = rng.uniform(60, 200, 3)
    img = np.empty((h, w, 3), np.float32)
    img[:] = wall
    img += _noise(rng, h, w, 40, 18)[..., None] + rng.normal(0, 4, (h, w, 1))
    emission = np.zeros((h, w), np.uint8)
    if rng.random() < 0.5:  # brick courses
        course = max(3, int(0.08 * px_per_m))
        mortar = wall * 0.7
        for i, y in enumerate(range(0, h, course)):
            cv2.line(img, (0, y), (w, y), mortar.tolist(), 1)
            off = (i % 2) * course
            for x in range(off, w, course * 3):
                cv2.line(img, (x, y), (x, y + course), mortar.tolist(), 1)
    floor_h = px_per_m * rng.uniform(2.8, 3.4)
    win_w = px_per_m * rng.uniform(0.8, 1.5)
    win_h = px_per_m * rng.uniform(1.0, 1.7)
    pitch = win_w + px_per_m * rng.uniform(0.8, 2.0)
    frame_col = (wall * rng.uniform(0.3, 1.4)).clip(0, 255).tolist()
    glass = rng.uniform(20, 70)
    n_floors = max(1, int(h / floor_h))
    for f in range(1, n_floors):
        y0 = int(h - f * floor_h - win_h - 0.3 * px_per_m)
        if y0 < 0:
            break
        x = px_per_m * rng.uniform(0.5, 1.5)
        while x + win_w < w - 0.3 * px_per_m:
            p0, p1 = (int(x), y0), (int(x + win_w), int(y0 + win_h))
            g = float(glass + rng.uniform(-15, 15))
            cv2.rectangle(img, p0, p1, (g, g, g * 1.1), -1)
            cv2.rectangle(img, p0, p1, frame_col, max(2, int(0.08 * px_per_m)))
            cv2.line(img, ((p0[0] + p1[0]) // 2, p0[1]), ((p0[0] + p1[0]) // 2, p1[1]), frame_col, 2)
            if rng.random() < 0.4:  # curtains make windows differ
                cv2.rectangle(img, p0, (p1[0], p0[1] + int(win_h * rng.uniform(0.2, 0.6))),
                              rng.uniform(80, 230, 3).tolist(), -1)
            if rng.random() < lit_window_share:
                emission[p0[1] + 3: p1[1] - 2, p0[0] + 3: p1[0] - 2] = int(rng.uniform(90, 200))
            x += pitch
    img = _finish(img)  # OpenCV draws text on 8-bit images only
    # ground floor: a door and a shop front with posters and lettering
    gy = int(h - 0.1 * px_per_m)
    dx = int(rng.uniform(0.1, 0.8) * w)
    cv2.rectangle(img, (dx, int(gy - 2.2 * px_per_m)), (int(dx + 1.1 * px_per_m), gy),
                  rng.uniform(20, 120, 3).tolist(), -1)
    font = cv2.FONT_HERSHEY_SIMPLEX
    letters = "ABCDEFGHKLMNOPRSTUVWXYZ0123456789"
    for _ in range(int(rng.integers(2, 5))):
        pw, ph = int(px_per_m * rng.uniform(0.6, 1.6)), int(px_per_m * rng.uniform(0.8, 1.4))
        px0 = int(rng.uniform(0, max(1, w - pw)))
        py0 = int(gy - rng.uniform(1.0, 2.6) * px_per_m)
        cv2.rectangle(img, (px0, py0), (px0 + pw, py0 + ph), rng.uniform(0, 255, 3).tolist(), -1)
        for _ in range(int(rng.integers(2, 6))):
            c = rng.uniform([px0, py0], [px0 + pw, py0 + ph]).astype(int)
            r = int(rng.uniform(3, max(4, pw / 4)))
            cv2.circle(img, (int(c[0]), int(c[1])), r, rng.uniform(0, 255, 3).tolist(), -1)
        text = "".join(rng.choice(list(letters), size=int(rng.integers(2, 5))))
        cv2.putText(img, text, (px0 + 2, py0 + ph - 4), font, max(0.3, ph / 60), (15, 15, 15), 2)
    if rng.random() < 0.7:  # a shop sign across the front
        sy = int(gy - 3.0 * px_per_m)
        sx = int(rng.uniform(0, w * 0.4))
        cv2.rectangle(img, (sx, sy), (int(min(w - 1, sx + w * 0.5)), int(sy + 0.6 * px_per_m)),
                      rng.uniform(150, 255, 3).tolist(), -1)
        text = "".join(rng.choice(list(letters), size=int(rng.integers(4, 8))))
        cv2.putText(img, text, (sx + 4, int(sy + 0.5 * px_per_m)), font, 0.02 * px_per_m,
                    (10, 10, 10), 2)
        if rng.random() < 0.5:
            emission[sy: int(sy + 0.6 * px_per_m), sx: int(min(w - 1, sx + w * 0.5))] = 60
    return Texture(_finish(img), None, emission)


def _digits_text(rng: np.random.Generator) -> str:
    return str(int(rng.choice([20, 30, 40, 50, 60, 70, 80, 90, 100, 120])))


def sign_face(rng: np.random.Generator, design: str, size_px: int = 128) -> tuple[Texture, str]:
    """A traffic-sign face with an alpha of its shape; returns the texture and its label text.

    Designs differ by shape; faces of one design differ by number, symbol or text.
    """
    if design not in SIGN_DESIGNS:
        raise ValueError(f"unknown sign design {design!r}; known: {', '.join(SIGN_DESIGNS)}")
    s = size_px
    img = np.zeros((s, s, 3), np.uint8)
    alpha = np.zeros((s, s), np.uint8)
    c = s // 2
    font = cv2.FONT_HERSHEY_DUPLEX
    red, white, black, blue, yellow = (200, 30, 30), (245, 245, 245), (15, 15, 15), (30, 70, 190), (
        240, 200, 30)

    def text_centred(text, scale, colour, thickness):
        (tw, th), _ = cv2.getTextSize(text, font, scale, thickness)
        cv2.putText(img, text, (c - tw // 2, c + th // 2), font, scale, colour, thickness, cv2.LINE_AA)

    if design == "speed_limit":
        cv2.circle(alpha, (c, c), c - 2, 255, -1)
        cv2.circle(img, (c, c), c - 2, red, -1)
        cv2.circle(img, (c, c), int(c * 0.78), white, -1)
        label = _digits_text(rng)
        text_centred(label, s / 80 if len(label) < 3 else s / 110, black, max(2, s // 30))
    elif design == "warning":
        pts = np.array([[c, 4], [s - 4, s - 10], [4, s - 10]], np.int32)
        cv2.fillPoly(alpha, [pts], 255)
        cv2.fillPoly(img, [pts], red)
        inner = ((pts - [c, (s + 2) // 2 + 8]) * 0.7 + [c, (s + 2) // 2 + 8]).astype(np.int32)
        cv2.fillPoly(img, [inner], white)
        symbol = str(rng.choice(["!", "curve", "person", "zigzag", "deer"]))
        cy = int(s * 0.62)
        if symbol == "!":
            cv2.line(img, (c, int(s * 0.42)), (c, int(s * 0.66)), black, max(3, s // 18))
            cv2.circle(img, (c, int(s * 0.74)), max(2, s // 28), black, -1)
        elif symbol == "curve":
            cv2.ellipse(img, (c + s // 10, cy + s // 10), (s // 7, s // 5), 0, 180, 270, black, s // 18)
        elif symbol == "person":
            cv2.circle(img, (c, int(s * 0.45)), s // 18, black, -1)
            cv2.line(img, (c, int(s * 0.5)), (c, int(s * 0.65)), black, s // 20)
            cv2.line(img, (c, int(s * 0.65)), (c - s // 12, int(s * 0.76)), black, s // 24)
            cv2.line(img, (c, int(s * 0.65)), (c + s // 12, int(s * 0.76)), black, s // 24)
        elif symbol == "zigzag":
            zz = np.array([[c - s // 10, int(s * 0.78)], [c + s // 14, int(s * 0.62)],
                           [c - s // 14, int(s * 0.55)], [c + s // 10, int(s * 0.42)]], np.int32)
            cv2.polylines(img, [zz], False, black, s // 22)
        else:
            cv2.ellipse(img, (c, cy + s // 14), (s // 7, s // 14), 0, 0, 360, black, -1)
            cv2.line(img, (c + s // 8, cy), (c + s // 6, int(s * 0.45)), black, s // 30)
        label = f"warning:{symbol}"
    elif design == "stop":
        ang = np.radians(22.5 + 45 * np.arange(8))
        pts = np.stack([c + (c - 3) * np.cos(ang), c + (c - 3) * np.sin(ang)], 1).astype(np.int32)
        cv2.fillPoly(alpha, [pts], 255)
        cv2.fillPoly(img, [pts], white)
        cv2.fillPoly(img, [((pts - c) * 0.9 + c).astype(np.int32)], red)
        label = str(rng.choice(["STOP", "HALT"]))
        text_centred(label, s / 110, white, max(2, s // 32))
        label = f"stop:{label}"
    elif design == "info":
        cv2.rectangle(alpha, (4, 16), (s - 4, s - 16), 255, -1)
        cv2.rectangle(img, (4, 16), (s - 4, s - 16), blue, -1)
        cv2.rectangle(img, (8, 20), (s - 8, s - 20), white, 2)
        label = str(rng.choice(["P", "H", "i", "A1", "B7", "EXIT", "MAIN", "OAK"]))
        text_centred(label, s / (50 + 25 * len(label)), white, max(2, s // 36))
        label = f"info:{label}"
    elif design == "priority":
        pts = np.array([[c, 3], [s - 3, c], [c, s - 3], [3, c]], np.int32)
        cv2.fillPoly(alpha, [pts], 255)
        cv2.fillPoly(img, [pts], white)
        cv2.fillPoly(img, [((pts - c) * 0.72 + c).astype(np.int32)], yellow)
        n = int(rng.integers(0, 3))
        for k in range(n):
            cv2.line(img, (c - s // 6, c - s // 10 + k * s // 8), (c + s // 6, c - s // 10 + k * s // 8),
                     black, 2)
        label = f"priority:{n}"
    else:  # no_entry: red disc with a white bar, bar count varies
        cv2.circle(alpha, (c, c), c - 2, 255, -1)
        cv2.circle(img, (c, c), c - 2, red, -1)
        bars = int(rng.integers(1, 3))
        for k in range(bars):
            y = c + (k - (bars - 1) / 2) * s * 0.22
            cv2.rectangle(img, (int(s * 0.2), int(y - s * 0.07)), (int(s * 0.8), int(y + s * 0.07)),
                          white, -1)
        label = f"no_entry:{bars}"
    return Texture(_finish(img), alpha), f"{design}:{label}" if design == "speed_limit" else label


def plain(colour, h: int = 16, w: int = 16, rng: np.random.Generator | None = None,
          grain: float = 0.0) -> Texture:
    """A uniform surface (poles, sign backs, lamp arms), optionally with grain."""
    img = np.empty((h, w, 3), np.float32)
    img[:] = colour
    if rng is not None and grain:
        img += rng.normal(0, grain, (h, w, 1))
    return Texture(_finish(img))


def lamp_head(size_px: int = 32) -> Texture:
    """The underside of a lamp head: a housing around an emitting lens."""
    img = np.full((size_px, size_px * 2, 3), 70, np.float32)
    emission = np.zeros((size_px, size_px * 2), np.uint8)
    cv2.ellipse(img, (size_px, size_px // 2), (size_px - 4, size_px // 3), 0, 0, 360, (230, 230, 210), -1)
    cv2.ellipse(emission, (size_px, size_px // 2), (size_px - 4, size_px // 3), 0, 0, 360, 255, -1)
    return Texture(_finish(img), None, emission)


def car_side(rng: np.random.Generator, body, length_px: int, height_px: int) -> Texture:
    """Side of a car: body, windows, two wheels."""
    h, w = height_px, length_px
    img = np.empty((h, w, 3), np.float32)
    img[:] = body
    img += rng.normal(0, 3, (h, w, 1))
    alpha = np.zeros((h, w), np.uint8)
    cv2.rectangle(alpha, (0, int(h * 0.35)), (w - 1, int(h * 0.85)), 255, -1)
    roof = np.array([[int(w * 0.2), int(h * 0.36)], [int(w * 0.3), 0], [int(w * 0.75), 0],
                     [int(w * 0.85), int(h * 0.36)]], np.int32)
    cv2.fillPoly(alpha, [roof], 255)
    cv2.fillPoly(img, [roof], body)
    win = ((roof - [w // 2, int(h * 0.18)]) * 0.82 + [w // 2, int(h * 0.2)]).astype(np.int32)
    cv2.fillPoly(img, [win], (35, 40, 45))
    cv2.line(img, (w // 2, 0), (w // 2, int(h * 0.36)), body, 3)
    for cx in (int(w * 0.2), int(w * 0.8)):
        cv2.circle(alpha, (cx, int(h * 0.8)), int(h * 0.2), 255, -1)
        cv2.circle(img, (cx, int(h * 0.8)), int(h * 0.2), (20, 20, 20), -1)
        cv2.circle(img, (cx, int(h * 0.8)), int(h * 0.1), (150, 150, 150), -1)
    cv2.line(img, (0, int(h * 0.55)), (w, int(h * 0.55)), (np.asarray(body) * 0.6).tolist(), 2)
    return Texture(_finish(img), alpha)


def car_end(rng: np.random.Generator, body, width_px: int, height_px: int, front: bool) -> Texture:
    """Front or back of a car; its lights emit at night (headlights bright, tail lights dimmer)."""
    h, w = height_px, width_px
    img = np.empty((h, w, 3), np.float32)
    img[:] = body
    img += rng.normal(0, 3, (h, w, 1))
    alpha = np.zeros((h, w), np.uint8)
    cv2.rectangle(alpha, (0, int(h * 0.35)), (w - 1, int(h * 0.95)), 255, -1)
    cv2.rectangle(alpha, (int(w * 0.12), 0), (int(w * 0.88), int(h * 0.36)), 255, -1)
    cv2.rectangle(img, (int(w * 0.16), int(h * 0.04)), (int(w * 0.84), int(h * 0.33)), (35, 40, 45), -1)
    emission = np.zeros((h, w), np.uint8)
    light = (240, 240, 220) if front else (200, 20, 20)
    for x0 in (int(w * 0.05), int(w * 0.77)):
        p0, p1 = (x0, int(h * 0.45)), (x0 + int(w * 0.18), int(h * 0.58))
        cv2.rectangle(img, p0, p1, light, -1)
        cv2.rectangle(emission, p0, p1, 255 if front else 150, -1)
    cv2.rectangle(img, (int(w * 0.35), int(h * 0.7)), (int(w * 0.65), int(h * 0.8)), (230, 230, 230), -1)
    img = _finish(img)
    cv2.putText(img, "".join(rng.choice(list("ABCDEFGH0123456789"), 4)), (int(w * 0.36), int(h * 0.79)),
                cv2.FONT_HERSHEY_PLAIN, max(0.3, w / 200), (10, 10, 10), 1)
    return Texture(_finish(img), alpha, emission)


def pedestrian(rng: np.random.Generator, width_px: int = 40, height_px: int = 140) -> Texture:
    """A person seen from the front or back: head, torso, legs, arms."""
    w, h = width_px, height_px
    img = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w), np.uint8)
    skin = rng.uniform(90, 220)
    top, legs = rng.uniform(20, 235, 3), rng.uniform(20, 160, 3)
    c = w // 2
    parts = [
        ("circle", (c, int(h * 0.07)), int(h * 0.065), (skin, skin * 0.85, skin * 0.75)),
        ("rect", (int(w * 0.22), int(h * 0.14)), (int(w * 0.78), int(h * 0.52)), top),
        ("rect", (int(w * 0.05), int(h * 0.16)), (int(w * 0.2), int(h * 0.48)), top),
        ("rect", (int(w * 0.8), int(h * 0.16)), (int(w * 0.95), int(h * 0.48)), top),
        ("rect", (int(w * 0.25), int(h * 0.52)), (int(w * 0.47), int(h * 0.98)), legs),
        ("rect", (int(w * 0.53), int(h * 0.52)), (int(w * 0.75), int(h * 0.98)), legs),
    ]
    for kind, a, b, colour in parts:
        col = np.asarray(colour, dtype=float).tolist()
        if kind == "circle":
            cv2.circle(img, a, b, col, -1)
            cv2.circle(alpha, a, b, 255, -1)
        else:
            cv2.rectangle(img, a, b, col, -1)
            cv2.rectangle(alpha, a, b, 255, -1)
    return Texture(_finish(img + rng.normal(0, 3, (h, w, 1))), alpha)


def bicycle(rng: np.random.Generator, width_px: int = 120, height_px: int = 80) -> Texture:
    """A bicycle from the side: two wheels, frame, saddle, handlebar."""
    w, h = width_px, height_px
    img = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w), np.uint8)
    frame = rng.uniform(30, 230, 3).tolist()
    r = int(h * 0.3)
    wheels = [(r + 2, h - r - 2), (w - r - 2, h - r - 2)]
    for cx, cy in wheels:
        for target, col in ((img, (25, 25, 25)), (alpha, 255)):
            cv2.circle(target, (cx, cy), r, col, max(2, h // 16))
            cv2.line(target, (cx - r, cy), (cx + r, cy), col, 1)
            cv2.line(target, (cx, cy - r), (cx, cy + r), col, 1)
    pedal = (w // 2 - 4, h - r - 2)
    seat = (int(w * 0.42), int(h * 0.25))
    bar = (int(w * 0.7), int(h * 0.2))
    for p, q in ((wheels[0], pedal), (pedal, seat), (seat, wheels[0]), (pedal, bar), (seat, bar),
                 (bar, wheels[1])):
        cv2.line(img, p, q, frame, max(2, h // 20))
        cv2.line(alpha, p, q, 255, max(2, h // 20))
    cv2.line(img, (seat[0] - 8, seat[1]), (seat[0] + 8, seat[1]), (20, 20, 20), 4)
    cv2.line(alpha, (seat[0] - 8, seat[1]), (seat[0] + 8, seat[1]), 255, 4)
    return Texture(_finish(img), alpha)


def tree(rng: np.random.Generator, width_px: int = 120, height_px: int = 200) -> Texture:
    """A tree billboard: trunk and a leafy crown with holes."""
    w, h = width_px, height_px
    img = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w), np.uint8)
    cv2.rectangle(img, (w // 2 - w // 16, int(h * 0.55)), (w // 2 + w // 16, h - 1), (70, 50, 35), -1)
    cv2.rectangle(alpha, (w // 2 - w // 16, int(h * 0.55)), (w // 2 + w // 16, h - 1), 255, -1)
    for _ in range(40):
        c = rng.normal([w / 2, h * 0.35], [w / 6, h / 8]).astype(int)
        r = int(rng.uniform(w / 12, w / 6))
        g = rng.uniform(40, 120)
        cv2.circle(img, (int(c[0]), int(c[1])), r, (g * 0.6, g, g * 0.5), -1)
        cv2.circle(alpha, (int(c[0]), int(c[1])), r, 255, -1)
    return Texture(_finish(img + rng.normal(0, 6, (h, w, 1))), alpha)


def to_gray(texture: Texture) -> Texture:
    """Turn an RGB texture into a one-channel one in place (luminance, as a mono camera sees)."""
    if texture.albedo.ndim == 3:
        texture.albedo = cv2.cvtColor(texture.albedo, cv2.COLOR_RGB2GRAY)
        texture.pyramid = []
    return texture
